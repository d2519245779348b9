"""
Which compiled kernels the solver has, and whether numba's disk cache holds them all.

The node asks before its first solve, so that a start that must compile first says so;
``python -m thickwrap_ros compile`` (``tools.compile``) fills the cache ahead, the 3-D
solver's kernels included.
"""

from __future__ import annotations

from . import jit

#: Seconds a full compile took on a 2-core machine with other work running (the node's
#: "about N s" at a first start).
COMPILE_ESTIMATE_S = 30.0


def load() -> list:
    """Import every module that defines a kernel; return ``jit.KERNELS``, then complete."""
    from . import emg, neural_activation, strand_gap, trajectory  # noqa: F401 - their kernels
    from .spatial import kernels as spatial, loop3d  # noqa: F401 - the 3-D solver's kernels

    return jit.KERNELS


#: Kernels of the 3-D solver (by module name): a node compiles them at start when its model
#: has a 3-D muscle, and the others when it has a planar one; ``compile`` fills them all.
SPATIAL = f'{__package__}.spatial.'


def pending(planar: bool = True, spatial: bool = False) -> list[str]:
    """
    Return the kernels numba would have to compile now (empty: the cache is complete).

    Those of the planar solver (all but ``SPATIAL``'s) and, or, those of the 3-D one.
    """
    if not jit.JIT:
        return []
    load()
    return [n for n in jit.uncached() if (spatial if n.startswith(SPATIAL) else planar)]


def estimate_s(planar: bool = True, spatial: bool = False) -> float:
    """Return the expected compile time of the pending kernels [s] (``pending``)."""
    return COMPILE_ESTIMATE_S * len(pending(planar, spatial)) / max(1, len(load()))

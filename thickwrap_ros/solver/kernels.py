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
    from .spatial import kernels as spatial  # noqa: F401 - the 3-D solver's kernels

    return jit.KERNELS


#: Kernels of the 3-D solver (by module name), which the node does not run yet: its start
#: neither compiles them nor waits for them; ``compile`` fills them with the rest.
SPATIAL = f'{__package__}.spatial.'


def pending(every: bool = False) -> list[str]:
    """
    Return the kernels numba would have to compile now (empty: the cache is complete).

    Those the node's start compiles (all but ``SPATIAL``'s), or ``every`` one (``compile``).
    """
    if not jit.JIT:
        return []
    load()
    return [n for n in jit.uncached() if every or not n.startswith(SPATIAL)]


def estimate_s() -> float:
    """Return the expected compile time of the pending kernels [s]."""
    return COMPILE_ESTIMATE_S * len(pending()) / max(1, len(load()))

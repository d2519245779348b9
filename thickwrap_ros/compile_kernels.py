"""
``python -m thickwrap_ros compile``: compile every solver kernel into numba's disk cache.

numba compiles a ``@jit`` function on its first call and caches the result beside the
module's source (or in ``NUMBA_CACHE_DIR``), keyed by the source file. Without this step
the first start of ``thickwrap_node`` after an install spends tens of seconds in numba's
compiler before it subscribes. ``scripts/setup.sh`` runs it after the colcon build, for the
installed tree the executables import from; on a ROS install it is the step after
``colcon build``.

The work is the node's, ``sweep``'s and ``process``'s own: every shipped preset is loaded and
checked as the node checks it (the trial solves), each muscle's channel answers a short
abduction cycle through the compiled per-sample call and the compiled trajectory loop
(lift-off and touchdown included), and the characteristic curves are swept. Afterwards
every kernel of ``solver.jit.KERNELS`` must be in the cache; one that is not is an error
(a kernel the warm-up misses would be compiled on a user's first sample).

When numba's cache already holds every kernel for the current sources, nothing is done.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from .solver import jit

#: The presets whose muscles the warm-up runs (config/).
PRESETS = ('shoulder.yaml', 'deltoid.yaml')
#: Seconds a full compile took on a 2-core machine with other work running (the node's
#: "about N s" at a first start).
COMPILE_ESTIMATE_S = 30.0


def load_kernels() -> None:
    """Import every module that defines a kernel, so that ``jit.KERNELS`` is complete."""
    from .solver import batch, strand_gap  # noqa: F401 - imported for their kernels


def pending() -> list[str]:
    """Return the kernels numba would have to compile now (empty: the cache is complete)."""
    if not jit.JIT:
        return []
    load_kernels()
    return jit.uncached()


def estimate_s() -> float:
    """Return the expected compile time of the pending kernels [s]."""
    total = max(1, len(jit.KERNELS))
    return COMPILE_ESTIMATE_S * len(jit.uncached()) / total


def _cycle(cfg, n: int = 200):
    """Return a 0 -> max -> 0 abduction over the muscle's range: (t, theta, theta_dot, u)."""
    lo, hi = cfg.joint.min_angle, cfg.joint.max_angle
    t = np.arange(n) * 0.01
    w = 2.0 * math.pi / (n * 0.01)
    theta = lo + (hi - lo) * (1.0 - np.cos(w * t)) / 2.0
    theta_dot = (hi - lo) * w * np.sin(w * t) / 2.0
    return t, theta, theta_dot, 0.5 * (1.0 - np.cos(w * t))


def warm_up(config_dir: str) -> int:
    """Run the node's, sweep's and process's kernels once on every preset; return muscles run."""
    from .characteristic import characteristic_curves
    from .config import load_model
    from .fast_channel import FastChannel
    from .solver import batch

    count = 0
    for preset in PRESETS:
        model = load_model(os.path.join(config_dir, preset))  # the node's trial solves
        for cfg in model.muscles:
            ch = cfg.channel()
            ch.warm_up()
            fast = FastChannel(ch)
            reason = fast.warm_up()
            if reason is not None:
                raise RuntimeError(f'the compiled per-sample call failed: {reason}')
            t, theta, theta_dot, u = _cycle(cfg)
            for k in range(len(t)):  # the node's path, sample by sample
                fast.step(t[k], theta[k], theta_dot[k], u[k])
            ch = cfg.channel()  # process' path: the trajectory loop with its fallback
            batch.run(ch, t, theta, np.full(len(t), math.nan), u,
                      fallback=lambda k: ch.step(t[k], theta[k], None, u[k]))
            characteristic_curves(cfg, n=25)
            count += 1
    return count


def compile_all(config_dir: str | None = None, out=sys.stderr) -> int:
    """Compile what is pending; print one line with the time taken. Return an exit code."""
    import thickwrap_ros

    where = os.path.dirname(os.path.abspath(thickwrap_ros.__file__))
    if not jit.JIT:
        print(f'solver kernels: numba is not installed or is disabled; nothing to compile '
              f'({where})', file=out)
        return 0
    todo = pending()
    if not todo:
        print(f'solver kernels: all {len(jit.KERNELS)} up to date in the cache ({where})',
              file=out)
        return 0
    if config_dir is None:
        from .config import default_config_path

        config_dir = os.path.dirname(default_config_path())
    t0 = time.perf_counter()
    warm_up(config_dir)
    missed = jit.uncached()
    if missed:
        print(f'solver kernels: not in the cache after the warm-up: {", ".join(missed)} (not '
              'reached by it, or a read-only cache folder: NUMBA_CACHE_DIR names a writable '
              'one)', file=out)
        return 1
    print(f'solver kernels: compiled {len(todo)} of {len(jit.KERNELS)} in '
          f'{time.perf_counter() - t0:.1f} s ({where})', file=out)
    return 0

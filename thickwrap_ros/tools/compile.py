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
(lift-off and touchdown included) with the contours the node draws, on each compiled
integrator, the characteristic curves are swept, a short record of raw EMG goes through
the live EMG chain and the neural activation, and the 3-D solver's compiled path runs over
a sphere and a cylinder (``solver.spatial.tracker3d.warm_up``). Afterwards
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

from ..solver import emg, jit, kernels
from ..solver.spatial import tracker3d

#: The presets whose muscles the warm-up runs (config/).
PRESETS = ('shoulder.yaml', 'deltoid.yaml', 'shoulder_outline.yaml')
#: The compiled integrators a node may be started with ('auto' is 'lean').
INTEGRATORS = ('auto', 'fast')


def warm_up(config_dir: str) -> int:
    """Run the node's, sweep's and process's kernels once on every preset; return muscles run."""
    from ..model.characteristic import characteristic_curves
    from ..model.motion import abduction
    from ..model.presets import load_model
    from ..solver.fast_channel import FastChannel

    count = 0
    for preset in PRESETS:
        model = load_model(os.path.join(config_dir, preset))  # the node's trial solves
        for cfg in model.muscles:
            t = np.arange(200) * 0.01  # one cycle over the joint's range, lift-off included
            theta, theta_dot, u = abduction(t, cfg.min_angle, cfg.max_angle, 0.5)
            for integrator in INTEGRATORS:
                ch = cfg.channel(integrator)
                ch.warm_up()
                pure = cfg.channel(integrator)  # the channel's own warm updates
                for k in range(5):
                    pure.step(t[k], theta[k], theta_dot[k], u[k])
                fast = FastChannel(ch)
                reason = fast.warm_up()
                if reason is not None:
                    raise RuntimeError(f'the compiled per-sample call failed: {reason}')
                for k in range(len(t)):  # the node's path, sample by sample, and its contour
                    r = fast.step(t[k], theta[k], theta_dot[k], u[k])
                    if r.ok and k % 20 == 0:
                        fast.model.contour(r.pose)
                # process' path: the trajectory loop with its fallback, velocities estimated
                FastChannel(cfg.channel(integrator)).run(t, theta, np.full(len(t), math.nan), u)
            characteristic_curves(cfg, n=25)
            count += 1
    emg.warm_up()  # the EMG chain and the neural activation
    tracker3d.warm_up()  # the 3-D solver's compiled path (sphere, cylinder)
    return count


def compile_all(config_dir: str | None = None, out=sys.stderr) -> int:
    """Compile what is pending; print one line with the time taken. Return an exit code."""
    import thickwrap_ros

    where = os.path.dirname(os.path.abspath(thickwrap_ros.__file__))
    if not jit.JIT:
        print(f'solver kernels: numba is not installed or is disabled; nothing to compile '
              f'({where})', file=out)
        return 0
    todo = kernels.pending(spatial=True)
    if not todo:
        print(f'solver kernels: all {len(jit.KERNELS)} up to date in the cache ({where})',
              file=out)
        return 0
    if config_dir is None:
        from ..model.presets import default_config_path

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


def add_parser(sub) -> None:
    """Register ``compile`` on the command line's subparsers."""
    kp = sub.add_parser('compile', help="compile the solver kernels into numba's cache")
    kp.set_defaults(func=lambda args: compile_all())

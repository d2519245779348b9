"""
The warm update of a wrapped pose: predictor, correction and velocity level in one call.

``warm`` is what the tracker does for a wrapped pose warm-started from the last one
(``tracker.Tracker``, ``trajectory.answer``: both call it, so both take the same step):

- with the lean integrator (``kernel.FixedStep.lean``), when the last two poses were wrapped
  and the angle steps are regular (same direction, ratio within [1/MAX_STEP_RATIO,
  MAX_STEP_RATIO]: no turning point, no gap in the stamps), the predictor is the cubic
  Hermite polynomial through the last two poses' (z, dz/dtheta) (``hermite``). One
  constraint evaluation there and one Newton step dz = -G_z^-1 g follow; the velocity level
  dz/dtheta = -G_z^-1 G_p (Eq. 6.45, 6.51) is taken at the predicted point. The step is
  accepted when ||dz||inf <= ONE_STEP_TOL (s_OA in units of l0, angles in rad); the end
  frames, s_OB and the wrap then follow at the corrected point (``corrected``). That step
  (``_one_step``) runs on plain tuples and allocates nothing;
- otherwise, or when that step is not accepted, the full damped Newton iteration
  ``fast.newton_of`` runs from the predictor (the Hermite one, or the linear
  z_prev + dz/dtheta (theta - theta_prev) of the fast path), and the velocity level is
  solved at its solution.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .drives import DriveState
from .fast import humerus_wrap, newton_of, NewtonSettings
from .jit import jit
from .kernel import constraint_terms, FixedStep, solve4, solve_small, WRAP_OK
from .lean import surface_frame
from .thickness import profile_point, ProfileArgs

#: Largest one-evaluation Newton step ||dz||inf accepted (s_OA / l0, angles in rad).
ONE_STEP_TOL = 1e-10
#: The Hermite predictor needs |theta - theta_1| / |theta_1 - theta_0| within
#: [1 / MAX_STEP_RATIO, MAX_STEP_RATIO], both steps in the same direction.
MAX_STEP_RATIO = 2.0
#: Status of a singular velocity-level system (besides WRAP_OK and the fast.NEWTON_* codes).
WARM_SINGULAR = 20


class Warm(NamedTuple):
    """A warm update (``warm_of``): ``fast.Newton``'s fields and the velocity level, as tuples."""

    status: int  # WRAP_OK, a fast.NEWTON_* code or WARM_SINGULAR
    iterations: int  # Newton steps (1 for the one-evaluation step)
    z: tuple  # 4 unknowns (s_OA, sigma_A, sigma_B, eps)
    dz: tuple  # 4: dz/dtheta
    g: tuple  # residual of the last evaluation (before the step for the one step)
    G_z: tuple  # its 4 rows
    G_p: tuple
    wrap: tuple  # wrap.Wrap at z
    drive_state: tuple  # DriveState at z


@jit
def regular(theta, th1, th0):
    """Tell whether theta continues the step th0 -> th1 (same direction, ratio bounded)."""
    d1 = th1 - th0
    d = theta - th1
    if not d * d1 > 0.0:
        return False
    r = d / d1
    return 1.0 / MAX_STEP_RATIO <= r <= MAX_STEP_RATIO


@jit
def hermite(theta, th1, z1, dz1, th0, z0, dz0):
    """
    Return the cubic Hermite polynomial through (th0, z0, dz0), (th1, z1, dz1) at theta (a tuple).

    With H = th1 - th0 and t = (theta - th0) / H:
    z = h00 z0 + h10 H dz0 + h01 z1 + h11 H dz1, h00 = 2t^3 - 3t^2 + 1, h10 = t^3 - 2t^2 + t,
    h01 = -2t^3 + 3t^2, h11 = t^3 - t^2.
    """
    H = th1 - th0
    t = (theta - th0) / H
    t2 = t * t
    t3 = t2 * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = (t3 - 2.0 * t2 + t) * H
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = (t3 - t2) * H
    return (h00 * z0[0] + h10 * dz0[0] + h01 * z1[0] + h11 * dz1[0],
            h00 * z0[1] + h10 * dz0[1] + h01 * z1[1] + h11 * dz1[1],
            h00 * z0[2] + h10 * dz0[2] + h01 * z1[2] + h11 * dz1[2],
            h00 * z0[3] + h10 * dz0[3] + h01 * z1[3] + h11 * dz1[3])


@jit
def corrected(surf, prof, w, z, dz):
    """
    Return the ``wrap.Wrap`` tuple ``w`` (evaluated at z - dz) moved to z.

    s_OB to first order, ds_OB = pull ds_OA - f_A pull dsigma_A + f_B dsigma_B + kappa_eps
    deps (``kernel.constraint_system``); the end frames and profile points anew at z.
    """
    s_ob, k_eps, k_v, pull, f_a, f_b, _, _, _, _ = w
    s_ob += pull * dz[0] - f_a * pull * dz[1] + f_b * dz[2] + k_eps * dz[3]
    fa = surface_frame(surf, z[1], math.cos(z[1]), math.sin(z[1]))
    fb = surface_frame(surf, z[2], math.cos(z[2]), math.sin(z[2]))
    pa = profile_point(prof, z[0], z[3])
    pb = profile_point(prof, s_ob, z[3])
    return (s_ob, k_eps, k_v, pull, f_a, f_b, fa, pa, fb, pb)


@jit
def _four(a):
    """Return the 4-vector a as a plain tuple."""
    return a[0], a[1], a[2], a[3]


@jit
def _velocity(status, its, z, ev):
    """``Warm`` of a Newton solve ``ev`` (``fast.Newton``): the velocity level solved at z."""
    rhs = np.empty((4, 1))
    for q in range(4):
        rhs[q, 0] = -ev.G_p[q]
    dz = (0.0, 0.0, 0.0, 0.0)
    if status == WRAP_OK:
        try:
            dz = _four(solve_small(ev.G_z, rhs)[:, 0])
        except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
            status = WARM_SINGULAR
    G_z = (_four(ev.G_z[0]), _four(ev.G_z[1]), _four(ev.G_z[2]), _four(ev.G_z[3]))
    return Warm(status, its, _four(z), dz, _four(ev.g), G_z, _four(ev.G_p), ev.wrap,
                ev.drive_state)


@jit
def _one_step(surf, prof, fixed, drive, theta, guess, max_wrap):
    """
    Take the one-evaluation step from the predictor ``guess`` (module docstring): ``Warm`` or None.

    None when the evaluation fails, G_z is singular or the step is not accepted. Plain
    tuples throughout (``fast.humerus_wrap``, ``kernel.constraint_terms``, ``kernel.solve4``):
    nothing is allocated.
    """
    status, w, ds = humerus_wrap(surf, prof, fixed, drive, theta, guess, max_wrap)
    if status != WRAP_OK:
        return None
    l0 = ProfileArgs(*prof).l0
    g, G_z, G_p = constraint_terms(w, guess[0], l0, ds)
    try:
        x, y = solve4(G_z, (-g[0], -g[1], -g[2], -g[3]), (-G_p[0], -G_p[1], -G_p[2], -G_p[3]))
    except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
        return None
    if not max(abs(x[0]) / l0, abs(x[1]), abs(x[2]), abs(x[3])) <= ONE_STEP_TOL:  # NaN too
        return None
    z = (guess[0] + x[0], guess[1] + x[1], guess[2] + x[2], guess[3] + x[3])
    d = DriveState(*ds)
    state = (d.o, d.do_dp, d.do_dq, d.i, d.di_dp, d.di_dq, z[3], d.deps_dp, d.deps_dq)
    return Warm(WRAP_OK, 1, z, y, g, G_z, G_p, corrected(surf, prof, w, z, x), state)


@jit
def warm_of(surf, prof, fixed, drive, theta, th1, z1, dz1, have0, th0, z0, dz0, settings):
    """
    Return the ``Warm`` update at theta from the last pose (th1, z1, dz1) (module docstring).

    ``have0``: the pose before it (th0, z0, dz0) was wrapped too. The poses' z and dz/dtheta
    as 4-vectors (arrays or tuples).
    """
    ns = NewtonSettings(*settings)
    if FixedStep(*fixed).lean and have0 and regular(theta, th1, th0):
        guess = hermite(theta, th1, z1, dz1, th0, z0, dz0)
        one = _one_step(surf, prof, fixed, drive, theta, guess, ns.max_wrap)
        if one is not None:
            return one
    else:
        d = theta - th1
        guess = (z1[0] + d * dz1[0], z1[1] + d * dz1[1], z1[2] + d * dz1[2], z1[3] + d * dz1[3])
    res = newton_of(surf, prof, fixed, drive, theta, np.array(guess), settings)
    return _velocity(res.status, res.iterations, res.z, res)


@jit
def warm(surf, prof, fixed, drive, theta, th1, z1, dz1, have0, th0, z0, dz0, settings):
    """Run ``warm_of``; return the fields of ``Warm`` as a plain tuple, vectors as arrays."""
    r = warm_of(surf, prof, fixed, drive, theta, th1, z1, dz1, have0, th0, z0, dz0, settings)
    return (r.status, r.iterations, np.array(r.z), np.array(r.dz), np.array(r.g),
            np.array(r.G_z), np.array(r.G_p), r.wrap, r.drive_state)

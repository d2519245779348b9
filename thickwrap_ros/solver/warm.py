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
  frames, s_OB and the wrap then follow at the corrected point (``corrected``);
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
from .fast import humerus_constraints, newton_of, NewtonSettings
from .jit import jit
from .kernel import FixedStep, solve_small, WRAP_OK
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
    """A warm update (``warm``): ``fast.Newton``'s fields and the velocity level."""

    status: int  # WRAP_OK, a fast.NEWTON_* code or WARM_SINGULAR
    iterations: int  # Newton steps (1 for the one-evaluation step)
    z: np.ndarray  # (4,) unknowns (s_OA, sigma_A, sigma_B, eps)
    dz: np.ndarray  # (4,) dz/dtheta
    g: np.ndarray  # residual of the last evaluation (before the step for the one step)
    G_z: np.ndarray
    G_p: np.ndarray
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
    Return the cubic Hermite polynomial through (th0, z0, dz0), (th1, z1, dz1) at theta.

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
    z = np.empty(4)
    for q in range(4):
        z[q] = h00 * z0[q] + h10 * dz0[q] + h01 * z1[q] + h11 * dz1[q]
    return z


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
def _velocity(status, its, z, ev):
    """``Warm`` of a Newton solve ``ev`` (``fast.Newton``): the velocity level solved at z."""
    rhs = np.empty((4, 1))
    for q in range(4):
        rhs[q, 0] = -ev.G_p[q]
    dz = np.zeros(4)
    if status == WRAP_OK:
        try:
            dz = solve_small(ev.G_z, rhs)[:, 0].copy()
        except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
            status = WARM_SINGULAR
    return Warm(status, its, z, dz, ev.g, ev.G_z, ev.G_p, ev.wrap, ev.drive_state)


@jit
def warm_of(surf, prof, fixed, drive, theta, th1, z1, dz1, have0, th0, z0, dz0, settings):
    """
    Return the ``Warm`` update at theta from the last pose (th1, z1, dz1) (module docstring).

    ``have0``: the pose before it (th0, z0, dz0) was wrapped too.
    """
    ns = NewtonSettings(*settings)
    if FixedStep(*fixed).lean and have0 and regular(theta, th1, th0):
        guess = hermite(theta, th1, z1, dz1, th0, z0, dz0)
        ev = humerus_constraints(surf, prof, fixed, drive, theta, guess, ns.max_wrap)
        if ev.status == WRAP_OK:
            rhs = np.empty((4, 2))
            for q in range(4):
                rhs[q, 0] = -ev.g[q]
                rhs[q, 1] = -ev.G_p[q]
            try:
                x = solve_small(ev.G_z, rhs)
                l0 = ProfileArgs(*prof).l0
                size = max(abs(x[0, 0]) / l0, abs(x[1, 0]), abs(x[2, 0]), abs(x[3, 0]))
                if size <= ONE_STEP_TOL:  # False for NaN
                    z = guess + x[:, 0]
                    w = corrected(surf, prof, ev.wrap, z, x[:, 0])
                    ds = DriveState(*ev.drive_state)
                    state = (ds.o, ds.do_dp, ds.do_dq, ds.i, ds.di_dp, ds.di_dq, z[3],
                             ds.deps_dp, ds.deps_dq)
                    return Warm(WRAP_OK, 1, z, x[:, 1].copy(), ev.g, ev.G_z, ev.G_p, w, state)
            except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
                pass
    else:
        guess = z1 + (theta - th1) * dz1
    res = newton_of(surf, prof, fixed, drive, theta, guess, settings)
    return _velocity(res.status, res.iterations, res.z, res)


@jit
def warm(surf, prof, fixed, drive, theta, th1, z1, dz1, have0, th0, z0, dz0, settings):
    """Run ``warm_of``; return the fields of ``Warm`` as a plain tuple (for Python)."""
    r = warm_of(surf, prof, fixed, drive, theta, th1, z1, dz1, have0, th0, z0, dz0, settings)
    return (r.status, r.iterations, r.z, r.dz, r.g, r.G_z, r.G_p, r.wrap, r.drive_state)

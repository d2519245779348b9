"""
The fast path: one compiled call per constraint evaluation and per Newton solve.

This module is the only caller of the compiled orchestration; everything else reaches the
fast path through it:

- ``constraints.evaluate`` (method 'fast' or 'lean') calls ``constraints``, which runs
  ``wrap_constraints``: ``end_wrap`` (the inner integration, ``kernel.erk_wrap``, or
  ``lean.lean_wrap`` when the settings say ``lean``; Eq. 6.47-6.50; the end frames and
  profile points, the pull transmission
  ds_OB/ds_OA = exp(kappa_v) rho_A/rho_B (ds/dphi)_B/(ds/dphi)_A, Eq. 6.44) and the
  constraints (``kernel.constraint_system``, Eq. 6.33-6.36). The same steps run in Python in
  ``wrap.integrate`` and ``constraints.evaluate`` on the reference path;
- ``pose.Model.newton`` (humerus drive) calls ``newton``, which runs ``pose.Model``'s damped
  Newton iteration (``newton_python``) compiled, ``newton_of``;
- ``warm.warm_of`` (the tracker's warm update, which the compiled trajectory loop calls too)
  calls ``newton_of`` and ``humerus_wrap`` from compiled code.

Compiled functions take their inputs as a few bundles, each a plain tuple in the order of the
NamedTuple that names it (the surface's ``kernel_args``, ``shapes.py``, ``Profile.kernel_args``,
``HumerusDrive.kernel_args``, ``DriveState.kernel_args``, ``wrap.SETTINGS`` for
``kernel.FixedStep``, a ``NewtonSettings`` tuple). Inside compiled code the bundles and
results are named (``FixedStep(*fixed)``, ``Evaluated``, ``Newton``), which numba compiles
away. Plain tuples cross the boundary because numba types a NamedTuple argument in Python
(about 0.6 us each) and boxes a NamedTuple result through its class; a plain tuple costs
neither.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import kernel, wrap
from .drives import DriveState, humerus_ends, HumerusArgs, ZERO
from .jit import jit
from .kernel import (
    constraint_system,
    erk_wrap,
    FixedStep,
    Rates,
    rates_from,
    solve_small,
    WRAP_ARC,
    WRAP_BAD_DENOMINATOR,
    WRAP_OK,
)  # fmt: skip
from .lean import lean_wrap, surface_frame
from .surface import Frame
from .thickness import profile_point, ProfileArgs, ProfilePoint

#: Status codes of ``newton_of`` besides WRAP_OK (success).
NEWTON_BAD_START, NEWTON_LEFT_DOMAIN, NEWTON_NOT_CONVERGED, NEWTON_SINGULAR = 10, 11, 12, 13


class NewtonSettings(NamedTuple):
    """Settings of the compiled Newton iteration (``pose.Model.newton_compiled``)."""

    tol: float  # stop when max|g| <= tol (absolute: pose.NEWTON_TOL * l0)
    max_iter: int  # iteration cap
    max_wrap: float  # largest |sigma_B - sigma_A| accepted (wrap.MAX_WRAP_SIGMA)
    min_damping: float  # smallest step factor of the line search (pose.MIN_DAMPING)


class Evaluated(NamedTuple):
    """One constraint evaluation (``wrap_constraints``)."""

    status: int  # WRAP_* code
    g: np.ndarray  # (4,) residual
    G_z: np.ndarray  # (4, 4) dg/dz
    G_p: np.ndarray  # (4,) dg/dp
    wrap: tuple  # wrap.Wrap as a plain tuple
    drive_state: tuple  # DriveState as a plain tuple


class Newton(NamedTuple):
    """A compiled Newton solve (``newton_of``): the last iterate and its evaluation."""

    status: int  # WRAP_OK on convergence, else a NEWTON_* code
    iterations: int  # iterations made; for NEWTON_BAD_START the WRAP_* reason
    z: np.ndarray  # (4,) unknowns (s_OA, sigma_A, sigma_B, q)
    g: np.ndarray
    G_z: np.ndarray
    G_p: np.ndarray
    wrap: object  # wrap.Wrap (a plain tuple inside compiled code)
    drive_state: object  # DriveState (a plain tuple inside compiled code)


# ------------------------------------------------------------------ compiled orchestration
@jit
def end_wrap(surf, prof, fixed, s_oa, sigma_a, sigma_b, eps):
    """
    Return (status, ``wrap.Wrap`` tuple) of the inner integration at strain eps (Eq. 6.47-6.50).

    The status is WRAP_BAD_DENOMINATOR when 1 + b dalpha/ds at either end is not above
    ``fixed``'s smallest denominator, or that of the integration. The end frames come from
    ``lean.surface_frame``, the one evaluation of the surface; the pull transmission is
    Eq. (6.44).
    """
    st = FixedStep(*fixed)
    fa = surface_frame(surf, sigma_a, math.cos(sigma_a), math.sin(sigma_a))
    pa = profile_point(prof, s_oa, eps)
    ra = Rates(*rates_from(fa, pa))
    status = WRAP_OK
    s_ob, k_eps, k_v = s_oa, 0.0, 0.0
    if ra.den <= st.min_den:
        status = WRAP_BAD_DENOMINATOR
    elif sigma_b != sigma_a:
        n = max(1, math.ceil(abs(sigma_b - sigma_a) / st.max_step))
        if st.lean:
            s_ob, k_eps, k_v, status = lean_wrap(surf, prof, fixed, sigma_a, sigma_b, s_oa, eps, n)
        else:
            s_ob, k_eps, k_v, status = erk_wrap(surf, prof, fixed, sigma_a, sigma_b, s_oa, eps, n)
    fb = surface_frame(surf, sigma_b, math.cos(sigma_b), math.sin(sigma_b))
    pb = profile_point(prof, s_ob, eps)
    rb = Rates(*rates_from(fb, pb))
    if status == WRAP_OK and rb.den <= st.min_den:
        status = WRAP_BAD_DENOMINATOR
    pull = math.exp(k_v) * Frame(*fa).rho / Frame(*fb).rho * rb.dsdphi / ra.dsdphi  # Eq. 6.44
    return status, (s_ob, k_eps, k_v, pull, ra.f, rb.f, fa, pa, fb, pb)  # wrap.Wrap's order


@jit
def wrap_constraints(surf, prof, fixed, s_oa, sigma_a, sigma_b, drive_state):
    """
    Evaluate ``constraints.evaluate`` in one compiled call; return ``Evaluated``.

    ``surf``, ``prof``, ``fixed``, ``drive_state``: bundles as in the module docstring; the
    strain is the drive state's; the status that of ``end_wrap``.
    """
    status, w = end_wrap(surf, prof, fixed, s_oa, sigma_a, sigma_b, DriveState(*drive_state).eps)
    g, G_z, G_p = constraint_system(w, s_oa, ProfileArgs(*prof).l0, drive_state)
    return Evaluated(status, g, G_z, G_p, w, drive_state)


@jit
def humerus_state(drive, theta, eps):
    """Return the humerus drive's ``DriveState`` tuple at theta (``HumerusDrive.evaluate``)."""
    i, di = humerus_ends(drive, theta)
    return (HumerusArgs(*drive).o, ZERO, ZERO, i, di, ZERO, eps, 0.0, 1.0)  # O fixed, q = eps


@jit
def humerus_constraints(surf, prof, fixed, drive, theta, z, max_wrap):
    """``wrap_constraints`` at unknowns z = (s_OA, sigma_A, sigma_B, eps) of the humerus drive."""
    state = humerus_state(drive, theta, z[3])
    arc_ok = abs(z[2] - z[1]) < max_wrap
    sigma_b = z[2] if arc_ok else z[1]
    ev = wrap_constraints(surf, prof, fixed, z[0], z[1], sigma_b, state)
    if not arc_ok:
        return Evaluated(WRAP_ARC, ev.g, ev.G_z, ev.G_p, ev.wrap, ev.drive_state)
    return ev


@jit
def humerus_wrap(surf, prof, fixed, drive, theta, z, max_wrap):
    """
    (status, wrap, drive state) of ``humerus_constraints``, without the constraints.

    For ``kernel.constraint_terms`` (``warm``): nothing is allocated.
    """
    state = humerus_state(drive, theta, z[3])
    arc_ok = abs(z[2] - z[1]) < max_wrap
    status, w = end_wrap(surf, prof, fixed, z[0], z[1], z[2] if arc_ok else z[1], z[3])
    return (status if arc_ok else WRAP_ARC), w, state


@jit
def max_abs(g):
    """Return max |g_k|, infinite when any g_k is not finite."""
    m = 0.0
    for k in range(g.shape[0]):
        if not math.isfinite(g[k]):
            return math.inf
        m = max(m, abs(g[k]))
    return m


@jit
def _newton(status, iterations, z, ev):
    return Newton(status, iterations, z, ev.g, ev.G_z, ev.G_p, ev.wrap, ev.drive_state)


@jit
def newton_of(surf, prof, fixed, drive, theta, z0, settings):
    """
    ``pose.Model.newton_python`` for the humerus drive, compiled; ``Newton``.

    The same damped Newton iteration on Eq. (6.33)-(6.36): full step, halved while max|g|
    does not decrease, down to ``settings``' smallest damping. The status is WRAP_OK on
    convergence, NEWTON_BAD_START (the WRAP_* reason in ``iterations``), NEWTON_LEFT_DOMAIN,
    NEWTON_NOT_CONVERGED or NEWTON_SINGULAR; z and the evaluation are the last iterate's.
    """
    ns = NewtonSettings(*settings)
    z = z0.copy()
    ev = humerus_constraints(surf, prof, fixed, drive, theta, z, ns.max_wrap)
    if ev.status != WRAP_OK:
        return _newton(NEWTON_BAD_START, ev.status, z, ev)
    norm = max_abs(ev.g)
    rhs = np.empty((4, 1))
    for it in range(1, ns.max_iter + 1):
        if norm <= ns.tol:
            return _newton(WRAP_OK, it - 1, z, ev)
        for k in range(4):
            rhs[k, 0] = -ev.g[k]
        try:
            dz = solve_small(ev.G_z, rhs)[:, 0]
        except Exception:  # noqa: BLE001 - numba catches Exception only; this is ZeroDivisionError
            return _newton(NEWTON_SINGULAR, it, z, ev)
        if not math.isfinite(max_abs(dz)):
            return _newton(NEWTON_SINGULAR, it, z, ev)
        step = 1.0
        while True:
            zt = z + step * dz
            evt = humerus_constraints(surf, prof, fixed, drive, theta, zt, ns.max_wrap)
            nt = max_abs(evt.g) if evt.status == WRAP_OK else math.inf
            if nt < norm or step < ns.min_damping:
                break
            step *= 0.5
        if not math.isfinite(nt):
            return _newton(NEWTON_LEFT_DOMAIN, it, z, ev)
        z, ev, norm = zt, evt, nt
    if norm <= ns.tol:
        return _newton(WRAP_OK, ns.max_iter, z, ev)
    return _newton(NEWTON_NOT_CONVERGED, ns.max_iter, z, ev)


@jit
def humerus_newton(surf, prof, fixed, drive, theta, z0, settings):
    """Run ``newton_of``; return the fields of ``Newton`` as a plain tuple (for Python)."""
    r = newton_of(surf, prof, fixed, drive, theta, z0, settings)
    return (r.status, r.iterations, r.z, r.g, r.G_z, r.G_p, r.wrap, r.drive_state)


# ------------------------------------------------------------------------------- glue
def raise_for_status(status: int, s: float, arc: float = math.nan) -> None:
    """
    Raise ArithmeticError with the reason of a WRAP_* status (nothing for WRAP_OK).

    s is the last centerline coordinate, arc = sigma_B - sigma_A.
    """
    if status == WRAP_ARC:
        wrap.check_arc(0.0, arc)
    if status != WRAP_OK:
        raise ArithmeticError(kernel.wrap_message(status, s))


def to_wrap(w: tuple) -> wrap.Wrap:
    """Return the ``wrap.Wrap`` of the plain tuple the compiled functions return."""
    s_ob, kappa_eps, kappa_v, pull, f_a, f_b, fa, pa, fb, pb = w
    return wrap.Wrap(
        s_ob, kappa_eps, kappa_v, pull, f_a, f_b,
        Frame(*fa), ProfilePoint(*pa), Frame(*fb), ProfilePoint(*pb),
    )  # fmt: skip


def constraints(surface, profile, s_oa, sigma_a, sigma_b, drive_state: DriveState,
                fixed: tuple = wrap.FIXED_SETTINGS) -> tuple:
    """
    Return (g, G_z, G_p, Wrap) of ``constraints.evaluate`` from one compiled call.

    ``fixed``: the integrator's settings (``wrap.SETTINGS``).
    """
    wrap.check_arc(sigma_a, sigma_b)
    ev = wrap_constraints(
        surface.kernel_args,
        profile.kernel_args,
        fixed,
        float(s_oa),
        float(sigma_a),
        float(sigma_b),
        drive_state.kernel_args,
    )
    raise_for_status(ev.status, to_wrap(ev.wrap).s_ob)
    return ev.g, ev.G_z, ev.G_p, to_wrap(ev.wrap)


def newton(surface, profile, drive, theta: float, z0, settings: tuple,
           fixed: tuple = wrap.FIXED_SETTINGS) -> Newton:
    """
    Run ``newton_of`` for a humerus drive; return ``Newton`` with Wrap and DriveState named.

    ``settings``: a ``NewtonSettings`` as a plain tuple; ``fixed``: the integrator's
    settings (``wrap.SETTINGS``).
    """
    status, its, z, g, G_z, G_p, w, ds = humerus_newton(
        surface.kernel_args,
        profile.kernel_args,
        fixed,
        drive.kernel_args,
        float(theta),
        np.array(z0, dtype=float),
        settings,
    )
    return Newton(status, its, z, g, G_z, G_p, to_wrap(w), DriveState(*ds))


def failure(result: Newton) -> str | None:
    """Say why a compiled Newton solve failed, in ``newton_python``'s words (None: it did not)."""
    status = result.status
    if status == WRAP_OK:
        return None
    if status == NEWTON_BAD_START:
        try:
            raise_for_status(result.iterations, result.wrap.s_ob, result.z[2] - result.z[1])
        except ArithmeticError as exc:
            return f'starting point outside the model: {exc}'
    if status == NEWTON_SINGULAR:
        return 'singular constraint Jacobian'
    if status == NEWTON_LEFT_DOMAIN:
        return 'Newton step left the domain of the model'
    norm = max(abs(float(v)) for v in result.g)
    return f'Newton did not converge: max|g| = {norm:.3e} after {result.iterations} iterations'

"""
The inner integration along the wrapped segment, sigma_A -> sigma_B (Eq. 6.47-6.50).

The centerline point P over the contact point Q(sigma) is

    r_P = x_Q + b [cos(alpha) e_n - sin(alpha) e_t] = x_Q + b e_C_perp     (Eq. 3.27)

and the wrapped centerline length s(sigma) obeys, at fixed time,

    ds/dsigma = f = dphi/dsigma (rho cos(alpha) + b) / (1 + b dalpha/ds)    (Eq. 4.20, 6.48)

Three quantities are carried along it:
- s, giving s_OB = s(sigma_B) with s(sigma_A) = s_OA;
- kappa_eps = ds/deps at fixed (s_OA, sigma_A, sigma): dz/dsigma = f_s z + f_eps, z(sigma_A) = 0
  (Eq. 6.47 second row). The thesis starts it at ds_OA/deps - f_A dsigma_A/deps (Eq. 6.50),
  the total derivative along its path; the partial used here composes with the same chain
  rule inside the constraint Jacobian of ``constraints.py``;
- kappa_v = int h dsigma with h = b rho' / (rho (rho cos(alpha) + b)) (Eq. 6.49; equal to
  the r rho'/(rho (rho + r)) of Eq. 3.55 with r = b / cos(alpha)). exp(kappa_v) is the
  surface-level velocity transmission u_B'/u_A' of Eq. (3.53), and the pull transmission
  ds_OB/ds_OA follows from it by Eq. (6.44).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp
from scipy.integrate._ivp import dop853_coefficients as _dop853

from . import kernel, lean, shapes
from .jit import jit
from .surface import Frame, Surface
from .thickness import Profile, profile_point, ProfilePoint

#: Relative and absolute tolerances of the inner integration (absolute in units of l0).
INNER_RTOL = 1e-12
INNER_ATOL = 1e-13
#: The denominator 1 + b dalpha/ds of Eq. (6.48) must stay above this.
MIN_DENOMINATOR = 1e-6
#: Largest wrapped arc, sigma_B - sigma_A [rad], the inner integration accepts.
MAX_WRAP_SIGMA = 2.0 * math.pi
#: Cap on right-hand-side evaluations of one inner integration.
MAX_RHS_CALLS = 20000
#: Largest step [rad of sigma] of the fast fixed-step path (eighth-order Dormand-Prince
#: tableau, the one scipy's DOP853 uses); its error against the reference is measured in
#: the tests (about 1e-14 of l0 on the thesis' cases).
FIXED_MAX_STEP = 0.1
_A = np.ascontiguousarray(_dop853.A[: _dop853.N_STAGES, : _dop853.N_STAGES])
_B = np.ascontiguousarray(_dop853.B)
_C = np.ascontiguousarray(_dop853.C[: _dop853.N_STAGES])
#: Largest step [rad of sigma] of the lean path (``lean.lean_wrap``, the same tableau); its
#: error against the reference is measured in the tests (docs/performance.md).
LEAN_MAX_STEP = 0.15
#: The fixed-step settings the compiled kernels take, plain tuples in the order of
#: ``kernel.FixedStep`` (max step, smallest denominator, A, B, C, lean): the generic tableau
#: loop of ``kernel.erk_wrap`` ('fast') and the straight-line stages of ``lean.lean_wrap``.
FIXED_SETTINGS = tuple(kernel.FixedStep(FIXED_MAX_STEP, MIN_DENOMINATOR, _A, _B, _C, False))
LEAN_SETTINGS = tuple(kernel.FixedStep(LEAN_MAX_STEP, MIN_DENOMINATOR, _A, _B, _C, True))

REFERENCE, FAST, LEAN, AUTO = 'reference', 'fast', 'lean', 'auto'
#: The fixed-step settings of each compiled integrator.
SETTINGS = {FAST: FIXED_SETTINGS, LEAN: LEAN_SETTINGS}


def choose(method: str, surface: Surface) -> str:
    """Resolve 'auto': the lean compiled kernel when numba is there (``shapes.COMPILED``)."""
    if method == AUTO:
        return LEAN if kernel.JIT and shapes.compiled(surface) else REFERENCE
    if method in SETTINGS and not shapes.compiled(surface):
        raise ValueError(f'the {method} inner integration supports the Ellipse and Outline '
                         'surfaces only')
    if method not in (FAST, LEAN, REFERENCE):
        raise ValueError(f'unknown integrator {method!r}; use auto, lean, fast or reference')
    return method


def fixed_steps(surface: Surface, profile: Profile, sigma_a, sigma_b, s_oa, eps, n=None,
                method: str = FAST):
    """
    (s_OB, kappa_eps, kappa_v) by the fixed-step kernel of ``method`` ('fast', 'lean').

    n steps; by default those of the method's largest step (``fixed_step_count``).
    """
    fixed = SETTINGS[method]
    if n is None:
        n = fixed_step_count(sigma_a, sigma_b, method)
    run = lean.lean_wrap if method == LEAN else kernel.erk_wrap
    s, z, kv, status = run(
        surface.kernel_args,
        profile.kernel_args,
        fixed,
        float(sigma_a),
        float(sigma_b),
        float(s_oa),
        float(eps),
        int(n),
    )
    if status != kernel.WRAP_OK:
        raise ArithmeticError(kernel.wrap_message(status, s))
    return s, z, kv


def fixed_step_count(sigma_a, sigma_b, method: str = FAST) -> int:
    """Count the steps of at most the method's largest step from sigma_A to sigma_B (>= 1)."""
    max_step = kernel.FixedStep(*SETTINGS[method]).max_step
    return max(1, math.ceil(abs(sigma_b - sigma_a) / max_step))


def rates(surface: Surface, profile: Profile, sigma: float, s: float,
          eps: float) -> kernel.Rates:
    """Right-hand side of Eq. (6.47) and its partial derivatives at one point."""
    return _rates_at(surface.frame(sigma), profile.at(s, eps), s)


def _rates_at(fr, p, s) -> kernel.Rates:
    r = kernel.Rates(*kernel.rates_from(tuple(fr), tuple(p)))
    if not r.den > MIN_DENOMINATOR:
        raise ArithmeticError(
            f'1 + b dalpha/ds = {r.den:.3g} <= 0 at s = {s:.6g}: the profile '
            'curves faster than the wrap can follow (Eq. 6.48)'
        )
    return r


class Wrap(NamedTuple):
    """
    Result of one inner integration.

    The compiled functions (``kernel.constraint_system``, ``fast.py``) take and return it as
    a plain tuple in this order, with the frames and profile points as plain tuples.
    """

    s_ob: float  # s at sigma_B
    kappa_eps: float  # partial s_OB / partial eps at fixed (s_OA, sigma_A, sigma_B)
    kappa_v: float  # int_A^B h dsigma (Eq. 6.49)
    ds_ob_ds_oa: float  # partial s_OB / partial s_OA = pull transmission (Eq. 6.44)
    f_a: float  # ds/dsigma at A
    f_b: float  # ds/dsigma at B
    frame_a: object  # surface Frame at sigma_A
    point_a: object  # ProfilePoint at (s_OA, eps)
    frame_b: object  # surface Frame at sigma_B
    point_b: object  # ProfilePoint at (s_OB, eps)

    @property
    def kernel_args(self) -> tuple:
        """Return this result as the plain tuple the compiled functions take."""
        return (
            *self[:6],
            tuple(self.frame_a), tuple(self.point_a), tuple(self.frame_b), tuple(self.point_b),
        )  # fmt: skip


def check_arc(sigma_a, sigma_b, max_wrap=MAX_WRAP_SIGMA):
    """Raise ArithmeticError when sigma_B - sigma_A lies outside (-max_wrap, max_wrap)."""
    # A negative arc (sigma_B < sigma_A) is the analytic continuation of the wrap past
    # lift-off; the solver uses its sign to detect that the muscle has left the surface.
    if not abs(sigma_b - sigma_a) < max_wrap:
        raise ArithmeticError(
            f'wrapped arc sigma_B - sigma_A = {sigma_b - sigma_a:.6g} outside '
            f'(-{max_wrap:.6g}, {max_wrap:.6g})'
        )


def integrate(
    surface: Surface,
    profile: Profile,
    sigma_a: float,
    sigma_b: float,
    s_oa: float,
    eps: float,
    method: str = AUTO,
    max_wrap: float = MAX_WRAP_SIGMA,
) -> Wrap:
    """
    Integrate Eq. (6.47) from sigma_A to sigma_B with the initial values of Eq. (6.50).

    ``method``: 'reference' (scipy DOP853, rtol INNER_RTOL), 'fast' (compiled fixed-step
    eighth-order Runge-Kutta), 'lean' (the same tableau, straight-line stages, LEAN_MAX_STEP)
    or 'auto'. ``max_wrap`` bounds sigma_B - sigma_A; a spiral
    (section 3.2.3) may pass it.
    """
    check_arc(sigma_a, sigma_b, max_wrap)
    fa, pa = surface.frame(sigma_a), profile.at(s_oa, eps)
    ra = _rates_at(fa, pa, s_oa)
    if sigma_b == sigma_a:
        return Wrap(s_oa, 0.0, 0.0, 1.0, ra.f, ra.f, fa, pa, fa, pa)
    method = choose(method, surface)
    if method in SETTINGS:
        s_ob, kappa_eps, kappa_v = fixed_steps(surface, profile, sigma_a, sigma_b, s_oa, eps,
                                               method=method)
    else:
        s_ob, kappa_eps, kappa_v = _solve_ivp(surface, profile, sigma_a, sigma_b, s_oa, eps)[:, -1]
    s_ob, kappa_eps, kappa_v = float(s_ob), float(kappa_eps), float(kappa_v)
    if not math.isfinite(s_ob + kappa_eps + kappa_v):
        raise ArithmeticError('inner integration produced a non-finite value')
    fb, pb = surface.frame(sigma_b), profile.at(s_ob, eps)
    rb = _rates_at(fb, pb, s_ob)
    pull = math.exp(kappa_v) * fa.rho / fb.rho * rb.dsdphi / ra.dsdphi  # Eq. (6.44)
    return Wrap(s_ob, kappa_eps, kappa_v, pull, ra.f, rb.f, fa, pa, fb, pb)


def wrapped_contour(surface: Surface, profile: Profile, sigma_a: float, sigma_b: float,
                    s_oa: float, eps: float, n: int, method: str = AUTO) -> np.ndarray:
    """
    Return the wrapped centerline and boundaries at n sigmas, sigma_A to sigma_B (Eq. 3.27).

    An array (4, n, 2): centerline r_P, outer boundary r_P + b e_C_perp, inner boundary
    r_P - b e_C_perp = x_Q (Appendix A), and s(sigma) in column 0 of the last. On a compiled
    integrator one call of ``points_along`` integrates s(sigma) interval by interval, in
    fixed steps of at most the method's largest step, and places the points; otherwise
    scipy's s(sigma) and ``centerline_points``.
    """
    check_arc(sigma_a, sigma_b, MAX_WRAP_SIGMA)
    method = choose(method, surface)
    sig = np.linspace(sigma_a, sigma_b, n)
    out = np.zeros((4, n, 2))
    if method not in SETTINGS or sigma_b == sigma_a:
        s_vals = (np.full(n, float(s_oa)) if sigma_b == sigma_a else
                  _solve_ivp(surface, profile, sigma_a, sigma_b, s_oa, eps, sig)[0])
        out[:3] = centerline_points(surface, profile, sigma_a, sigma_b, s_vals, eps)
        out[3, :, 0] = s_vals
        return out
    steps = max(1, math.ceil(fixed_step_count(sigma_a, sigma_b, method) / (n - 1)))
    status = points_along(surface.kernel_args, profile.kernel_args, SETTINGS[method], sig,
                          float(s_oa), float(eps), steps, out)
    if status != kernel.WRAP_OK:
        raise ArithmeticError(kernel.wrap_message(status, out[3, 0, 0]))
    return out


def compile_points(surface: Surface, profile: Profile, method: str) -> None:
    """Compile ``points_along`` ahead of a first contour: one point, nothing integrated."""
    points_along(surface.kernel_args, profile.kernel_args, SETTINGS[method], np.zeros(1), 0.0,
                 0.0, 1, np.zeros((4, 1, 2)))


@jit
def points_along(surf, prof, fixed, sig, s_oa, eps, steps, out):
    """
    Fill ``out`` (``wrapped_contour``'s (4, n, 2) array) at the sigmas ``sig``; return the status.

    s(sigma) runs from s_OA by ``steps`` fixed steps of the integrator of ``fixed`` (Eq.
    6.47) over each interval; at each sigma Q(sigma) and its frame (``shapes.frame``) and
    b, alpha at (s, eps) (``thickness.profile_point``) place the points of Eq. (3.27). On a
    failed step the status is the integrator's, and out[3, 0, 0] the s it reached.
    """
    is_lean = kernel.FixedStep(*fixed).lean
    s = s_oa
    for i in range(sig.shape[0]):
        if i > 0:
            if is_lean:
                s, _, _, status = lean.lean_wrap(surf, prof, fixed, sig[i - 1], sig[i], s, eps,
                                                 steps)
            else:
                s, _, _, status = kernel.erk_wrap(surf, prof, fixed, sig[i - 1], sig[i], s, eps,
                                                  steps)
            if status != kernel.WRAP_OK:
                out[3, 0, 0] = s
                return status
        fr = Frame(*shapes.frame(surf, sig[i]))
        p = ProfilePoint(*profile_point(prof, s, eps))
        px = p.cos_a * fr.nx - p.sin_a * fr.tx
        py = p.cos_a * fr.ny - p.sin_a * fr.ty
        out[0, i, 0], out[0, i, 1] = fr.x + p.b * px, fr.y + p.b * py
        out[1, i, 0], out[1, i, 1] = fr.x + 2.0 * p.b * px, fr.y + 2.0 * p.b * py
        out[2, i, 0], out[2, i, 1] = fr.x, fr.y
        out[3, i, 0] = s
    return kernel.WRAP_OK


def _solve_ivp(surface, profile, sigma_a, sigma_b, s_oa, eps, t_eval=None) -> np.ndarray:
    """Integrate the reference path: scipy DOP853 on (s, kappa_eps, kappa_v); y is (3, n)."""

    def rhs(sigma, y):
        r = rates(surface, profile, sigma, y[0], eps)
        return (r.f, r.f_s * y[1] + r.f_e, r.h)

    return reference_ivp(rhs, (sigma_a, sigma_b), (s_oa, 0.0, 0.0), profile.l0 * (1.0 + eps),
                         profile.l0, t_eval)


def reference_ivp(rhs, span, y0, length: float, l0: float, t_eval=None) -> np.ndarray:
    """
    Integrate y' = rhs(sigma, y) over ``span`` with scipy's DOP853 (the reference path).

    y[0] is the wrapped centerline coordinate s, which must stay on the muscle [0, length]
    (Eq. 6.47); the integration is refused past MAX_RHS_CALLS evaluations. Returns y (m, n)
    at the solver's steps, or at ``t_eval``.
    """
    calls = [0]

    def guarded(sigma, y):
        calls[0] += 1
        if calls[0] > MAX_RHS_CALLS:
            raise ArithmeticError('inner integration needs too many steps')
        if not 0.0 <= y[0] <= length:
            raise ArithmeticError(
                f'wrapped centerline s = {y[0]:.6g} leaves the muscle [0, {length:.6g}]'
            )
        return rhs(sigma, y)

    out = solve_ivp(guarded, span, y0, method='DOP853', rtol=INNER_RTOL, atol=INNER_ATOL * l0,
                    t_eval=t_eval)
    if out.status != 0:
        raise ArithmeticError(f'inner integration failed: {out.message}')
    return out.y


def centerline_points(
    surface: Surface,
    profile: Profile,
    sigma_a: float,
    sigma_b: float,
    s_vals: np.ndarray,
    eps: float,
) -> np.ndarray:
    """
    Return the wrapped centerline and boundaries where s(sigma) = s_vals (Eq. 3.27).

    Returns an array (3, n, 2): centerline r_P, outer boundary r_P + b e_C_perp and
    inner boundary r_P - b e_C_perp = x_Q (Appendix A).
    """
    n = len(s_vals)
    sig = np.linspace(sigma_a, sigma_b, n)
    out = np.empty((3, n, 2))
    for i, (sg, s) in enumerate(zip(sig, s_vals)):
        fr = surface.frame(sg)
        p = profile.at(s, eps)
        px = p.cos_a * fr.nx - p.sin_a * fr.tx
        py = p.cos_a * fr.ny - p.sin_a * fr.ty
        out[0, i] = (fr.x + p.b * px, fr.y + p.b * py)
        out[1, i] = (fr.x + 2.0 * p.b * px, fr.y + 2.0 * p.b * py)
        out[2, i] = (fr.x, fr.y)
    return out

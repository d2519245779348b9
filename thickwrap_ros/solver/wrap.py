"""The inner integration along the wrapped segment, sigma_A -> sigma_B (Eq. 6.47-6.50).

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

from .profile import Profile
from .surface import Surface

#: Relative and absolute tolerances of the inner integration (absolute in units of l0).
INNER_RTOL = 1e-12
INNER_ATOL = 1e-13
#: The denominator 1 + b dalpha/ds of Eq. (6.48) must stay above this.
MIN_DENOMINATOR = 1e-6
#: Largest wrapped arc, sigma_B - sigma_A [rad], the inner integration accepts.
MAX_WRAP_SIGMA = 2.0 * math.pi
#: Cap on right-hand-side evaluations of one inner integration.
MAX_RHS_CALLS = 20000


class Rates(NamedTuple):
    f: float       # ds/dsigma (Eq. 6.48)
    f_s: float     # partial f / partial s at fixed eps
    f_e: float     # partial f / partial eps at fixed s
    h: float       # d kappa_v / d sigma (Eq. 6.49)
    dsdphi: float  # ds/dphi (Eq. 6.43)


def rates(surface: Surface, profile: Profile, sigma: float, s: float, eps: float) -> Rates:
    """Right-hand side of Eq. (6.47) and its partial derivatives at one point."""
    fr = surface.frame(sigma)
    p = profile.at(s, eps)
    rho = fr.rho
    num = rho * p.cos_a + p.b
    den = 1.0 + p.b * p.a_s
    if not den > MIN_DENOMINATOR:
        raise ArithmeticError(f'1 + b dalpha/ds = {den:.3g} <= 0 at s = {s:.6g}: the profile '
                              'curves faster than the wrap can follow (Eq. 6.48)')
    num_s = -rho * p.sin_a * p.a_s + p.tan_a
    den_s = p.tan_a * p.a_s + p.b * p.a_ss
    num_e = -rho * p.sin_a * p.a_e + p.b_e
    den_e = p.b_e * p.a_s + p.b * p.a_se
    F = num / den
    return Rates(
        fr.dphi * F,
        fr.dphi * (num_s * den - num * den_s) / (den * den),
        fr.dphi * (num_e * den - num * den_e) / (den * den),
        p.b * fr.drho / (rho * num),
        F,
    )


class Wrap(NamedTuple):
    """Result of one inner integration."""

    s_ob: float          # s at sigma_B
    kappa_eps: float     # partial s_OB / partial eps at fixed (s_OA, sigma_A, sigma_B)
    kappa_v: float       # int_A^B h dsigma (Eq. 6.49)
    ds_ob_ds_oa: float   # partial s_OB / partial s_OA = pull transmission (Eq. 6.44)
    f_a: float           # ds/dsigma at A
    f_b: float           # ds/dsigma at B
    sol: object          # dense output s(sigma) (scipy OdeSolution) or None


def integrate(surface: Surface, profile: Profile, sigma_a: float, sigma_b: float,
              s_oa: float, eps: float, dense: bool = False,
              max_wrap: float = MAX_WRAP_SIGMA) -> Wrap:
    """Integrate Eq. (6.47) from sigma_A to sigma_B with the initial values of Eq. (6.50).

    ``max_wrap`` bounds sigma_B - sigma_A; a spiral (section 3.2.3) may pass it explicitly.
    """

    length = profile.l0 * (1.0 + eps)
    calls = [0]

    def rhs(sigma, y):
        calls[0] += 1
        if calls[0] > MAX_RHS_CALLS:
            raise ArithmeticError('inner integration needs too many steps')
        if not 0.0 <= y[0] <= length:
            raise ArithmeticError(f'wrapped centerline s = {y[0]:.6g} leaves the muscle [0, {length:.6g}]')
        r = rates(surface, profile, sigma, y[0], eps)
        return (r.f, r.f_s * y[1] + r.f_e, r.h)

    if not 0.0 <= sigma_b - sigma_a < max_wrap:
        raise ArithmeticError(f'wrapped arc sigma_B - sigma_A = {sigma_b - sigma_a:.6g} outside '
                              f'[0, {max_wrap:.6g})')
    ra = rates(surface, profile, sigma_a, s_oa, eps)
    if sigma_b == sigma_a:
        return Wrap(s_oa, 0.0, 0.0, 1.0, ra.f, ra.f, None)
    atol = INNER_ATOL * profile.l0
    out = solve_ivp(rhs, (sigma_a, sigma_b), (s_oa, 0.0, 0.0), method='DOP853',
                    rtol=INNER_RTOL, atol=atol, dense_output=dense)
    if out.status != 0:
        raise ArithmeticError(f'inner integration failed: {out.message}')
    s_ob, kappa_eps, kappa_v = out.y[:, -1]
    if not math.isfinite(s_ob + kappa_eps + kappa_v):
        raise ArithmeticError('inner integration produced a non-finite value')
    rb = rates(surface, profile, sigma_b, s_ob, eps)
    rho_a = surface.frame(sigma_a).rho
    rho_b = surface.frame(sigma_b).rho
    pull = math.exp(kappa_v) * rho_a / rho_b * rb.dsdphi / ra.dsdphi      # Eq. (6.44)
    return Wrap(float(s_ob), float(kappa_eps), float(kappa_v), pull, ra.f, rb.f,
                out.sol if dense else None)


def centerline_points(surface: Surface, profile: Profile, wrap: Wrap, sigma_a: float,
                      sigma_b: float, eps: float, n: int) -> np.ndarray:
    """Wrapped centerline, outer and inner boundary at n sigmas (Eq. 3.27, Appendix A).

    Returns an array (3, n, 2): centerline r_P, outer boundary r_P + b e_C_perp and
    inner boundary r_P - b e_C_perp = x_Q. Needs ``wrap`` from ``integrate(dense=True)``.
    """
    sig = np.linspace(sigma_a, sigma_b, n)
    s_vals = wrap.sol(sig)[0] if wrap.sol is not None else np.full(n, wrap.s_ob)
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

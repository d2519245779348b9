"""
The inner integration along the wrapped geodesic, sigma_A -> sigma_B (Eq. 6.47-6.50 in 3-D).

The thesis' centerline increment is the projection of dr_P on the cross-section's normal,
ds = dr_P . e_C (Eq. 3.19), with r_P = Q + b e_C_perp (Eq. 3.27). The algebra of Eq.
(3.20)-(3.22), with the surface tangent e_t replaced by a unit tangent e_t' of the surface
at Q, gives

    ds (1 + b dalpha/ds) = cos(alpha) dQ . e_t' + b dN . e_t'.

Along a geodesic of arc length u, dQ = t du and, with the outward normal N = -n,
dN = (kappa_n t - tau_g b) du (Darboux, ``surfaces``). e_t' is the tangential direction of
the bead centres C = Q + r N, r = b/cos(alpha) (Eq. 3.1):

    dC/du = (1 + r kappa_n) t - r tau_g b + r' N,   e_t' = cos(gamma) t + sin(gamma) b,
    tan(gamma) = -r tau_g / (1 + r kappa_n),

so that

    ds/du = cos(alpha) sqrt((1 + r kappa_n)^2 + (r tau_g)^2) / (1 + b dalpha/ds),

and dC/du is parallel to e_C = cos(alpha) e_t' + sin(alpha) N: the free line leaves along
the bead centres' path, as in the plane (Eq. 3.34). Where tau_g = 0 this is Eq. (6.48) with
rho = 1/kappa_n and dphi/du = kappa_n: cos(alpha)(1 + r kappa_n) = kappa_n (rho cos(alpha) + b).
For constant b (alpha = 0) on a cylinder, |dC/du| = ds/du: the centerline is the helix
Q + b N, a geodesic of the cylinder of radius R + b, i.e. the thin string on the inflated
obstacle.

In the chart's sigma (``geometry``): on a cylinder du/dsigma = |x'|/cos(beta),
kappa_n = k cos^2(beta), tau_g = k cos(beta) sin(beta), so with mu = 1 + r k and T = tan(beta)

    f = ds/dsigma = |x'(sigma)| cos(alpha) sqrt(mu^2 + T^2) / (1 + b dalpha/ds),

and on a sphere T = 0 (the planar circle case). The integrated states, y(sigma_A) =
(s_OA, 0, 1, 0, 0):

- s, giving s_OB;
- kappa_eps = ds/deps at fixed (s_OA, sigma_A, sigma, T): dz/dsigma = f_s z + f_eps (Eq. 6.47,
  second row, as the partial derivative; the chain-rule terms of Eq. 6.50 enter through the
  constraint Jacobian, ``constraints3d``);
- the pull transmission ds/ds_OA: dy/dsigma = f_s y; in the plane it equals
  exp(kappa_v) rho_A/rho_B (ds/dphi)_B/(ds/dphi)_A of Eq. (6.44), with kappa_v of Eq. (6.49);
- ds/dT at fixed (s_OA, sigma_A, sigma, eps): dz/dsigma = f_s z + f_T;
- l, the cross-section's arc length: dl/dsigma = |x'(sigma)| (the geodesic's axial rise is
  T l).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .geometry import Chart, rates
from ..surface import ellipse_frame, Frame
from ..wrap import MAX_WRAP_SIGMA, MIN_DENOMINATOR, reference_ivp


class Wrap3(NamedTuple):
    """Result of one inner integration (module docstring)."""

    s_ob: float
    kappa_eps: float  # partial s_OB / partial eps
    pull: float  # partial s_OB / partial s_OA
    kappa_T: float  # partial s_OB / partial T
    arc: float  # l(sigma_B) - l(sigma_A), the cross-section's arc length
    f_a: float  # ds/dsigma at A
    f_b: float  # ds/dsigma at B


def check_arc(sigma_a: float, sigma_b: float) -> None:
    """Return ArithmeticError when |sigma_B - sigma_A| is not below MAX_WRAP_SIGMA."""
    if not abs(sigma_b - sigma_a) < MAX_WRAP_SIGMA:
        raise ArithmeticError(
            f'wrapped arc sigma_B - sigma_A = {sigma_b - sigma_a:.6g} outside '
            f'(-{MAX_WRAP_SIGMA:.6g}, {MAX_WRAP_SIGMA:.6g})'
        )


def rate_at(chart: Chart, profile, sigma: float, s: float, eps: float, T: float):
    """``geometry.rates`` at one point; ArithmeticError when 1 + b dalpha/ds is not > 0."""
    r = rates(Frame(*ellipse_frame(chart.section, float(sigma))), profile.at(s, eps), T)
    if not r.den > MIN_DENOMINATOR:
        raise ArithmeticError(
            f'1 + b dalpha/ds = {r.den:.3g} <= 0 at s = {s:.6g}: the profile curves faster '
            'than the wrap can follow (Eq. 6.48)'
        )
    return r


def integrate(chart: Chart, profile, sigma_a: float, sigma_b: float, s_oa: float, eps: float,
              T: float, t_eval=None) -> Wrap3:
    """
    Integrate the five states of the module docstring from sigma_A to sigma_B (scipy DOP853).

    With ``t_eval`` the states at those sigmas are returned instead, as an array (5, n).
    """
    check_arc(sigma_a, sigma_b)
    length = profile.l0 * (1.0 + eps)
    ra = rate_at(chart, profile, sigma_a, s_oa, eps, T)

    def rhs(sigma, y):
        r = rate_at(chart, profile, sigma, y[0], eps, T)
        return (r.f, r.f_s * y[1] + r.f_e, r.f_s * y[2], r.f_s * y[3] + r.f_T, r.speed)

    y0 = (s_oa, 0.0, 1.0, 0.0, 0.0)
    if sigma_b == sigma_a:
        if t_eval is not None:
            return np.tile(np.array(y0)[:, None], (1, len(t_eval)))
        return Wrap3(s_oa, 0.0, 1.0, 0.0, 0.0, ra.f, ra.f)
    ys = reference_ivp(rhs, (sigma_a, sigma_b), y0, length, profile.l0, t_eval)
    if t_eval is not None:
        return ys
    y = [float(v) for v in ys[:, -1]]
    if not all(math.isfinite(v) for v in y):
        raise ArithmeticError('inner integration produced a non-finite value')
    if not 0.0 <= y[0] <= length:
        raise ArithmeticError(f'wrapped centerline s = {y[0]:.6g} leaves the muscle')
    rb = rate_at(chart, profile, sigma_b, y[0], eps, T)
    return Wrap3(y[0], y[1], y[2], y[3], y[4], ra.f, rb.f)

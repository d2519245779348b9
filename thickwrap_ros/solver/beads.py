"""Discrete reference: a chain of spherical beads inscribed in the muscle (section 3.2.1).

Bead i has radius r_i and centre r_i' = x_Q(sigma_i) + r_i e_n(sigma_i) (Eq. 3.6);
consecutive centres are Delta s_bar apart (Eq. 3.7), solved bead after bead by Newton
with the scalar Jacobian of Eq. (3.8)-(3.9). For a cone the inscribed radius is
r(s_bar) = b0/cos(alpha) + s_bar sin(alpha): the printed law r_i = r_1 + tan(alpha) s_bar_i
of section 3.2.1 has tan where the geometry (Fig. 3.2, Eq. 3.17) gives sin.
"""
from __future__ import annotations

import math

import numpy as np

from .surface import Surface

BEAD_NEWTON_TOL = 1e-13
BEAD_NEWTON_MAX_ITER = 50


def _centre(surface: Surface, sigma: float, r: float):
    fr = surface.frame(sigma)
    return fr.x + r * fr.nx, fr.y + r * fr.ny, fr


def chain(surface: Surface, radii, sigma_1: float, spacing: float) -> np.ndarray:
    """Surface coordinates sigma_i of a wrapped chain with the given radii (Eq. 3.7-3.9)."""
    sig = [float(sigma_1)]
    for k in range(1, len(radii)):
        px, py, fp = _centre(surface, sig[-1], radii[k - 1])
        r = radii[k]
        s = sig[-1] + spacing / (fp.rho + r) * fp.rho / fp.speed   # first guess: along the arc
        for _ in range(BEAD_NEWTON_MAX_ITER):
            cx, cy, fr = _centre(surface, s, r)
            dx, dy = cx - px, cy - py
            F = dx * dx + dy * dy - spacing * spacing                 # Eq. (3.7)
            dcx = fr.speed * fr.tx * (1.0 + r / fr.rho)              # Eq. (3.9): x_Q' + r e_n'
            dcy = fr.speed * fr.ty * (1.0 + r / fr.rho)
            J = 2.0 * (dx * dcx + dy * dcy)                           # Eq. (3.8)
            ds = -F / J
            s += ds
            if abs(ds) < BEAD_NEWTON_TOL:
                break
        else:
            raise ArithmeticError(f'bead {k + 1}: Newton did not converge')
        sig.append(s)
    return np.array(sig)


def cone_radii(b0: float, alpha: float, n: int, spacing: float) -> np.ndarray:
    """Inscribed radii of a cone: r = b0/cos(alpha) + s_bar sin(alpha), s_bar = (i-1) spacing."""
    return b0 / math.cos(alpha) + np.arange(n) * spacing * math.sin(alpha)


def transmission_shift(surface: Surface, radii, sigma_1: float, spacing: float,
                       d_sigma: float = 1e-4) -> float:
    """Method A: shift the first bead by d_sigma, recompute, ratio of surface arcs u_N'/u_1'."""
    base = chain(surface, radii, sigma_1, spacing)
    moved = chain(surface, radii, sigma_1 + d_sigma, spacing)
    return (_arc(surface, base[-1], moved[-1])) / _arc(surface, base[0], moved[0])


def _arc(surface: Surface, s0: float, s1: float, n: int = 8) -> float:
    # Gauss-Legendre arc length of the surface between two nearby coordinates
    x, w = np.polynomial.legendre.leggauss(n)
    mid, half = 0.5 * (s0 + s1), 0.5 * (s1 - s0)
    return half * sum(wi * surface.frame(mid + half * xi).speed for xi, wi in zip(x, w))


def transmission_pairwise(surface: Surface, radii, sigmas) -> float:
    """Method B: propagate centre velocities pair by pair (Eq. 3.43-3.44), scaled to the surface.

    The centre of bead i moves with v_i = u_i' (rho_i + r_i)/rho_i along e_t (the centre
    is x_Q + r e_n, and d e_n = e_t dphi). So u_{i+1}'/u_i' is the ratio of Eq. (3.44) times
    rho_{i+1} (rho_i + r_i) / (rho_i (rho_{i+1} + r_{i+1})); the printed Eq. (3.45) has
    this factor inverted.
    """
    ratio = 1.0
    for k in range(len(sigmas) - 1):
        ax, ay, fa = _centre(surface, sigmas[k], radii[k])
        bx, by, fb = _centre(surface, sigmas[k + 1], radii[k + 1])
        ex, ey = bx - ax, by - ay
        v = (fa.tx * ex + fa.ty * ey) / (fb.tx * ex + fb.ty * ey)                  # Eq. (3.44)
        ratio *= v * fb.rho * (fa.rho + radii[k]) / (fa.rho * (fb.rho + radii[k + 1]))
    return ratio

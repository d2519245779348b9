"""
Convex surface curves: the wrapping obstacle in the plane.

A surface is parametrised by a natural coordinate sigma that increases
counter-clockwise. The muscle lies on the outside, so the outward normal e_n is
the tangent e_t turned clockwise by 90 degrees, and phi (the angle of e_n)
increases with sigma.

Everything the wrap needs at a contact point Q(sigma) is returned by
``Surface.frame``: x_Q, e_t, e_n, |dx_Q/dsigma|, the curvature radius rho,
drho/dsigma and dphi/dsigma (Eq. 3.10, 3.21, 3.24-3.25, 4.1-4.2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import math
from typing import NamedTuple

import numpy as np

from .jit import jit

#: Kinds of the compiled surface bundle ``kernel_args`` = (kind, ellipse axes, outline
#: series), dispatched on in one place (``shapes.py``); the fields of the other kind are
#: placeholders of the same types, so that every kernel compiles once for both.
ELLIPSE, OUTLINE = 0, 1
NO_AXES = (1.0, 1.0)
NO_OUTLINE = (np.zeros((2, 4)), np.zeros((1, 2)))

#: Newton iterations of ``Ellipse.closest``, and the sigma step [rad] below which it stops.
CLOSEST_MAX_ITER = 50
CLOSEST_STEP_TOL = 1e-14


class Frame(NamedTuple):
    """Local geometry of the surface at Q(sigma)."""

    x: float  # x_Q, first component
    y: float  # x_Q, second component
    tx: float  # unit tangent e_t (direction of increasing sigma)
    ty: float
    nx: float  # outward unit normal e_n
    ny: float
    speed: float  # |dx_Q/dsigma| = J_u_sigma (Eq. 4.1)
    rho: float  # curvature radius (Eq. 3.24)
    drho: float  # d rho / d sigma (Eq. 3.59, corrected)
    dphi: float  # d phi / d sigma = speed / rho = J_phi_sigma (Eq. 3.21, 3.25, 4.2)


# ---- the compiled twin of ``Ellipse``: plain tuples in, plain tuples out, so numba can
# compile them and compiled callers pay nothing. ``surf`` is ``Ellipse.axes``; a
# compiled caller names the fields of a returned frame with ``Frame(*fr)``.


@jit
def ellipse_frame(surf, sigma):
    """Return the fields of ``Frame`` (a plain tuple, same order) on the ellipse surf at sigma."""
    return ellipse_frame_cs(surf, math.cos(sigma), math.sin(sigma))


@jit
def ellipse_curvature(surf, c, s):
    """
    Return (speed, rho, drho/dsigma, dphi/dsigma) of ``Frame`` on the ellipse surf.

    From c = cos(sigma), s = sin(sigma): speed lam = sqrt(a1^2 s^2 + a2^2 c^2),
    rho = lam^3 / (a1 a2) (Eq. 3.24), dphi/dsigma = a1 a2 / lam^2 (Eq. 3.25),
    drho/dsigma = 3 (a1^2 - a2^2) s c lam / (a1 a2) (Eq. 3.59).
    """
    a1, a2 = surf
    lam2 = a1 * a1 * s * s + a2 * a2 * c * c
    lam = math.sqrt(lam2)
    ab = a1 * a2
    return lam, lam2 * lam / ab, 3.0 * (a1 * a1 - a2 * a2) * s * c * lam / ab, ab / lam2


@jit
def ellipse_frame_cs(surf, c, s):
    """``ellipse_frame`` from c = cos(sigma) and s = sin(sigma) (Eq. 3.10, 3.24, 3.25, 3.59)."""
    a1, a2 = surf
    lam, rho, drho, dphi = ellipse_curvature(surf, c, s)
    return (
        a1 * c,
        a2 * s,
        -a1 * s / lam,
        a2 * c / lam,
        a2 * c / lam,
        a1 * s / lam,
        lam,
        rho,
        drho,
        dphi,
    )


@jit
def ellipse_contains(surf, x, y):
    """Tell whether (x, y) lies inside the ellipse surf (or on it)."""
    a1, a2 = surf
    return (x / a1) ** 2 + (y / a2) ** 2 <= 1.0


@jit
def ellipse_closest(surf, x, y):
    """
    Return (signed distance, sigma) of the point of the ellipse surf closest to (x, y).

    Newton on f(sigma) = |p - x_Q(sigma)|^2 / 2 from the point's elliptic angle, with
    f' = -(p - x_Q) . x_Q' and f'' = |x_Q'|^2 - (p - x_Q) . x_Q'' (x_Q of Eq. 3.10), and
    Gauss-Newton where f'' <= 0. The distance is negative for a point inside.
    """
    a1, a2 = surf
    s = math.atan2(y / a2, x / a1)
    for _ in range(CLOSEST_MAX_ITER):
        c, n = math.cos(s), math.sin(s)
        dx, dy = x - a1 * c, y - a2 * n
        f1 = dx * a1 * n - dy * a2 * c
        speed2 = (a1 * n) ** 2 + (a2 * c) ** 2
        f2 = speed2 + dx * a1 * c + dy * a2 * n
        step = f1 / (f2 if f2 > 0.0 else speed2)  # Gauss-Newton where f'' <= 0
        s -= step
        if abs(step) < CLOSEST_STEP_TOL:
            break
    d = math.hypot(x - a1 * math.cos(s), y - a2 * math.sin(s))
    return (-d if ellipse_contains(surf, x, y) else d), s


class Surface:
    """Interface of a smooth, strictly convex closed curve."""

    def frame(self, sigma: float) -> Frame:  # pragma: no cover - interface
        raise NotImplementedError

    def contains(self, x: float, y: float) -> bool:  # pragma: no cover - interface
        """Tell whether the point lies inside the curve (or on it)."""
        raise NotImplementedError

    def closest(self, x: float, y: float) -> tuple[float, float]:  # pragma: no cover - interface
        """(signed distance, sigma) of the closest surface point; negative inside."""
        raise NotImplementedError

    def segment_clears(self, p, q) -> bool:  # pragma: no cover - interface
        """Tell whether the straight segment p-q clears the surface (does not meet it)."""
        raise NotImplementedError

    def curve(self, n: int = 181):
        """Return the closed curve at n equal steps of sigma over [0, 2 pi], (n, 2) [m]."""
        return np.array([self.frame(s)[:2] for s in np.linspace(0.0, 2.0 * math.pi, n)])

    def tangent_sigma(self, x: float, y: float, leaving: bool) -> float:  # pragma: no cover
        """
        Coordinate of the tangent point of a line through an outside point.

        ``leaving=False``: the line runs from the point onto the surface and then
        continues counter-clockwise (the point is O, the tangent point is A).
        ``leaving=True``: the line leaves the surface, moving counter-clockwise,
        toward the point (the point is I, the tangent point is B).
        """
        raise NotImplementedError


@dataclass(frozen=True)
class Ellipse(Surface):
    """
    Ellipse centred at the origin with semi-axes a1 (along x) and a2 (along y).

    x_Q = (a1 cos sigma, a2 sin sigma), e_n = (a2 cos sigma, a1 sin sigma)/lambda
    with lambda = sqrt(a1^2 sin^2 sigma + a2^2 cos^2 sigma) (Eq. 3.10);
    rho = lambda^3/(a1 a2) (Eq. 3.24); dphi/dsigma = a1 a2/lambda^2 (Eq. 3.25).

    Departures from the printed text, checked against finite differences in the tests:
    - Eq. (3.11): d e_n/d sigma = (1/rho) (-a1 sin sigma, a2 cos sigma); the print swaps a1, a2.
    - Eq. (3.59): d rho/d sigma = 3 (a1^2 - a2^2) sin sigma cos sigma lambda/(a1 a2);
      the printed factor 3/2 should be 3.
    The circle is the case a1 = a2.
    """

    a1: float
    a2: float

    def __post_init__(self):
        for name in ('a1', 'a2'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'Ellipse.{name} must be a finite number > 0, got {v!r}')

    @cached_property
    def axes(self) -> tuple:
        """(a1, a2): the ellipse as ``ellipse_frame`` takes it."""
        return (float(self.a1), float(self.a2))

    @cached_property
    def kernel_args(self) -> tuple:
        """Return the compiled surface bundle (ELLIPSE, axes, NO_OUTLINE); see ``shapes.py``."""
        return (ELLIPSE, self.axes, NO_OUTLINE)

    def frame(self, sigma: float) -> Frame:
        return Frame(*ellipse_frame(self.axes, float(sigma)))

    def contains(self, x: float, y: float) -> bool:
        return ellipse_contains(self.axes, x, y)

    def closest(self, x: float, y: float) -> tuple[float, float]:
        # Newton on f(sigma) = |p - x_Q(sigma)|^2 / 2 (ellipse_closest, compiled: the free
        # strand's gap calls it about 90 times a sample)
        return ellipse_closest(self.axes, float(x), float(y))

    def segment_clears(self, p, q) -> bool:
        # in the affine image the surface is the unit circle: compare the segment's distance
        # from the origin with 1
        ux, uy = p[0] / self.a1, p[1] / self.a2
        vx, vy = q[0] / self.a1 - ux, q[1] / self.a2 - uy
        t = min(1.0, max(0.0, -(ux * vx + uy * vy) / (vx * vx + vy * vy)))
        return math.hypot(ux + t * vx, uy + t * vy) > 1.0

    def tangent_sigma(self, x: float, y: float, leaving: bool) -> float:
        # The affine map (x/a1, y/a2) takes the ellipse to the unit circle, keeps
        # tangency and keeps sigma as the polar angle there.
        u, v = x / self.a1, y / self.a2
        d = math.hypot(u, v)
        if d <= 1.0:
            raise ValueError('point lies inside the surface; no tangent exists')
        gamma = math.acos(1.0 / d)
        psi = math.atan2(v, u)
        return psi - gamma if leaving else psi + gamma


def circle(radius: float) -> Ellipse:
    """Return a circle of the given radius, centred at the origin."""
    return Ellipse(radius, radius)

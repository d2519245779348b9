"""
Convex wrapping surfaces in 3-D: sphere, circular cylinder, elliptic cylinder.

Each surface answers, at a point x on it and a unit tangent direction t there, the Darboux
frame of the geodesic through x along t (Scholz et al. 2015, section 2; do Carmo, section
4-4):

    t' = kappa_n n,    n' = -kappa_n t + tau_g b,    b' = -tau_g n,     b = t x n,

with n the unit normal pointing into the bone (the outward normal N = -n), so that the normal
curvature kappa_n = t . S t is > 0 on a convex surface; S is the shape operator
(dN = S dx) and the geodesic torsion is tau_g = n' . b = -(S t) . b. The planar solver
(``solver.surface``) uses the outward normal e_n: here N = e_n, n = -e_n.

Geodesics in closed form:

- sphere (centre c, radius R): great circles, x(u) = c + R (cos(u/R) N0 + sin(u/R) t0);
  kappa_n = 1/R, tau_g = 0, K = 1/R^2;
- circular cylinder (centre c, axis a, radius R): helices. With t0 = cos(beta) e_phi +
  sin(beta) a (e_phi = a x N, counter-clockwise about a), phi(u) = u cos(beta)/R and
  w(u) = w0 + u sin(beta); kappa_n = cos^2(beta)/R, tau_g = cos(beta) sin(beta)/R, K = 0;
- elliptic cylinder (centre c, axis a, major axis e1, semi-axes a1 along e1 and a2 along
  e2 = a x e1): developable, so a geodesic unrolls to a straight line in (arc length of
  the cross-section l, axial w): dl/du = cos(beta), dw/du = sin(beta) with beta constant;
  sigma(u) follows from dsigma/du = cos(beta)/|x'(sigma)| (integrated, the only step
  without a closed form); kappa_n = k(sigma) cos^2(beta), tau_g = k cos(beta) sin(beta),
  k = 1/rho of Eq. (3.24).

Jacobi fields along a geodesic (``jacobi``): the normal component j of a variation of
geodesics obeys j'' + K j = 0 (do Carmo, section 4-6; Scholz et al. 2015, Eq. 13-16). The
translational field has j(0) = 1, j'(0) = 0 and the rotational one j(0) = 0, j'(0) = 1:
(cos(u/R), R sin(u/R)) on the sphere and (1, u) on the developable cylinders.

Inputs are checked at construction: a point must be three finite numbers, a radius or a
semi-axis a finite number > 0, an axis a finite non-zero vector (normalised with a
``warnings.warn`` when it is not of unit length), the major axis of an elliptic cylinder
perpendicular to its axis. Each error names the field and the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from ..surface import ellipse_closest, ellipse_frame, Frame

#: An axis whose length differs from 1 by more than this is normalised with a warning.
UNIT_TOL = 1e-12
#: The major axis of an elliptic cylinder may lean off the plane normal to its axis by this
#: much (|e1 . a|, after normalisation); more is refused.
PERPENDICULAR_TOL = 1e-9
#: Tolerances of the elliptic cylinder's sigma(u) integration.
SHOOT_RTOL = 1e-13
SHOOT_ATOL = 1e-14


class SurfaceError(ValueError):
    """A surface's field is malformed; the message names the field and the reason."""


class GeodesicPoint(NamedTuple):
    """The Darboux frame of a geodesic at one point."""

    x: np.ndarray  # point on the surface
    t: np.ndarray  # unit tangent
    n: np.ndarray  # unit surface normal into the bone
    b: np.ndarray  # binormal t x n
    kappa_n: float  # normal curvature, > 0 on a convex surface
    tau_g: float  # geodesic torsion


class JacobiFields(NamedTuple):
    """The two normal Jacobi fields along a geodesic at arc length u, and their u-derivatives."""

    j_r: float  # translational: j(0) = 1, j'(0) = 0
    dj_r: float
    j_t: float  # rotational: j(0) = 0, j'(0) = 1
    dj_t: float


def vector(v, name: str) -> np.ndarray:
    """Return v as a float 3-vector; SurfaceError unless it is three finite numbers."""
    try:
        out = np.array(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SurfaceError(f'{name} must be three finite numbers, got {v!r}') from None
    if out.shape != (3,) or not np.all(np.isfinite(out)):
        raise SurfaceError(f'{name} must be three finite numbers, got {v!r}')
    return out


def unit(v, name: str) -> np.ndarray:
    """
    Return v normalised; SurfaceError for a zero or non-finite vector.

    A vector whose length is not 1 (to UNIT_TOL) is normalised with a warning that names it.
    """
    out = vector(v, name)
    norm = float(np.linalg.norm(out))
    if not (math.isfinite(norm) and norm > 0.0):
        raise SurfaceError(f'{name} must be a non-zero vector, got {v!r}')
    if abs(norm - 1.0) > UNIT_TOL:
        warnings.warn(f'{name} {[float(x) for x in out]} has length {norm:.6g}, not 1: normalised',
                      stacklevel=3)
    return out / norm


def positive(v, name: str) -> float:
    """Return v as a float; SurfaceError unless it is a finite number > 0."""
    try:
        out = float(v)
    except (TypeError, ValueError):
        raise SurfaceError(f'{name} must be a finite number > 0, got {v!r}') from None
    if not (math.isfinite(out) and out > 0.0):
        raise SurfaceError(f'{name} must be a finite number > 0, got {v!r}')
    return out


def cross(a, b) -> np.ndarray:
    """Return a x b of two 3-vectors (numpy's ``cross`` costs ten times as much per call)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]))


def perpendicular(a: np.ndarray) -> np.ndarray:
    """Return a unit vector perpendicular to the unit vector a (the world axis least along a)."""
    k = int(np.argmin(np.abs(a)))
    e = np.zeros(3)
    e[k] = 1.0
    e = e - (e @ a) * a
    return e / np.linalg.norm(e)


def darboux(x: np.ndarray, t: np.ndarray, N: np.ndarray, S: np.ndarray) -> GeodesicPoint:
    """
    Darboux frame at a surface point x, tangent t, outward normal N, shape operator S.

    t is projected onto the tangent plane and normalised; kappa_n = t . S t and
    tau_g = -(S t) . b with n = -N and b = t x n.
    """
    t = t - (t @ N) * N
    t = t / np.linalg.norm(t)
    n = -N
    b = cross(t, n)
    st = S @ t
    return GeodesicPoint(x, t, n, b, float(t @ st), float(-(st @ b)))


@dataclass(frozen=True, eq=False)
class Sphere:
    """Sphere of the given centre [m] and radius [m]."""

    centre: object
    radius: float

    def __post_init__(self):
        object.__setattr__(self, 'centre', vector(self.centre, 'sphere.centre'))
        object.__setattr__(self, 'radius', positive(self.radius, 'sphere.radius'))

    kind = 'sphere'

    def gaussian_curvature(self, x) -> float:
        """K = 1/R^2."""
        return 1.0 / self.radius ** 2

    def contains(self, x) -> bool:
        """Tell whether x lies inside the sphere or on it."""
        return bool(np.linalg.norm(np.asarray(x, float) - self.centre) <= self.radius)

    def closest(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        """(signed distance, closest surface point, outward normal there); negative inside."""
        d = np.asarray(x, float) - self.centre
        r = float(np.linalg.norm(d))
        N = d / r if r > 0.0 else np.array([0.0, 0.0, 1.0])
        return r - self.radius, self.centre + self.radius * N, N

    def shape_operator(self, x) -> np.ndarray:
        """Return dN = S dx with the outward normal N: S = I/R."""
        return np.eye(3) / self.radius

    def frame(self, x, t) -> GeodesicPoint:
        """Darboux frame of the geodesic through the surface point x along t."""
        _, q, N = self.closest(x)
        return darboux(q, np.asarray(t, float), N, self.shape_operator(q))

    def shoot(self, x0, t0, u: float) -> GeodesicPoint:
        """Return the great circle from x0 along t0, at arc length u."""
        g = self.frame(x0, t0)
        R = self.radius
        N0, c, s = -g.n, math.cos(u / R), math.sin(u / R)
        N = c * N0 + s * g.t
        t = -s * N0 + c * g.t
        return darboux(self.centre + R * N, t, N, self.shape_operator(None))

    def jacobi(self, x0, t0, u: float) -> JacobiFields:
        """Return j'' + j/R^2 = 0: (cos(u/R), -sin(u/R)/R) and (R sin(u/R), cos(u/R))."""
        R = self.radius
        return JacobiFields(math.cos(u / R), -math.sin(u / R) / R, R * math.sin(u / R),
                            math.cos(u / R))


@dataclass(frozen=True, eq=False)
class EllipticCylinder:
    """
    Elliptic cylinder: centre [m], axis (unit), major_axis (unit, perpendicular to axis).

    The cross-section is the planar ellipse of Eq. (3.10), x = a1 cos(sigma) e1 +
    a2 sin(sigma) e2 with e1 = major_axis and e2 = axis x e1, so sigma runs counter-clockwise
    about the axis, and a point is c + x + w axis.
    """

    centre: object
    axis: object
    major_axis: object
    a1: float
    a2: float

    kind = 'elliptic_cylinder'
    label = 'elliptic_cylinder'

    def __post_init__(self):
        lab = self.label
        object.__setattr__(self, 'centre', vector(self.centre, f'{lab}.centre'))
        a = unit(self.axis, f'{lab}.axis')
        object.__setattr__(self, 'axis', a)
        e1 = unit(self.major_axis, f'{lab}.major_axis')
        if abs(float(e1 @ a)) > PERPENDICULAR_TOL:
            raise SurfaceError(
                f'{lab}.major_axis {[float(x) for x in e1]} must be perpendicular to '
                f'{lab}.axis {[float(x) for x in a]} (cosine {float(e1 @ a):.3g}): the '
                'cylinder would be degenerate'
            )
        e1 = e1 - (e1 @ a) * a
        object.__setattr__(self, 'major_axis', e1 / np.linalg.norm(e1))
        object.__setattr__(self, 'a1', positive(self.a1, f'{lab}.a1'))
        object.__setattr__(self, 'a2', positive(self.a2, f'{lab}.a2'))

    @property
    def minor_axis(self) -> np.ndarray:
        """e2 = axis x e1."""
        return cross(self.axis, self.major_axis)

    @property
    def section(self) -> tuple[float, float]:
        """(a1, a2): the cross-section as ``solver.surface.ellipse_frame`` takes it."""
        return (self.a1, self.a2)

    def coordinates(self, x) -> tuple[float, float, float]:
        """(X, Y, w): x - c along e1, e2 and the axis."""
        d = np.asarray(x, float) - self.centre
        return float(d @ self.major_axis), float(d @ self.minor_axis), float(d @ self.axis)

    def point(self, sigma: float, w: float) -> np.ndarray:
        """Return the surface point at cross-section coordinate sigma and axial coordinate w."""
        fr = Frame(*ellipse_frame(self.section, float(sigma)))
        return self.centre + fr.x * self.major_axis + fr.y * self.minor_axis + w * self.axis

    def gaussian_curvature(self, x) -> float:
        """K = 0: the cylinder is developable."""
        return 0.0

    def contains(self, x) -> bool:
        """Tell whether x lies inside the cylinder or on it."""
        X, Y, _ = self.coordinates(x)
        return (X / self.a1) ** 2 + (Y / self.a2) ** 2 <= 1.0

    def closest(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        """(signed distance, closest surface point, outward normal there); negative inside."""
        X, Y, w = self.coordinates(x)
        d, sigma = ellipse_closest(self.section, X, Y)
        fr = Frame(*ellipse_frame(self.section, sigma))
        N = fr.nx * self.major_axis + fr.ny * self.minor_axis
        return float(d), self.point(sigma, w), N

    def sigma_of(self, x) -> float:
        """Return the cross-section coordinate sigma of the surface point closest to x."""
        X, Y, _ = self.coordinates(x)
        return float(ellipse_closest(self.section, X, Y)[1])

    def shape_operator_at(self, sigma: float) -> np.ndarray:
        """S = k(sigma) e_sigma e_sigma^T, k = 1/rho (Eq. 3.24); the axis is a flat direction."""
        fr = Frame(*ellipse_frame(self.section, float(sigma)))
        e = fr.tx * self.major_axis + fr.ty * self.minor_axis
        return np.outer(e, e) / fr.rho

    def shape_operator(self, x) -> np.ndarray:
        """Return dN = S dx with the outward normal N, at the surface point closest to x."""
        return self.shape_operator_at(self.sigma_of(x))

    def frame(self, x, t) -> GeodesicPoint:
        """Darboux frame of the geodesic through the surface point x along t."""
        sigma = self.sigma_of(x)
        _, q, N = self.closest(x)
        return darboux(q, np.asarray(t, float), N, self.shape_operator_at(sigma))

    def pitch(self, x, t) -> tuple[float, float, float]:
        """Return (sigma, w, beta) of x and t = cos(beta) e_sigma + sin(beta) a."""
        g = self.frame(x, t)
        sigma = self.sigma_of(x)
        fr = Frame(*ellipse_frame(self.section, sigma))
        e = fr.tx * self.major_axis + fr.ty * self.minor_axis
        beta = math.atan2(float(g.t @ self.axis), float(g.t @ e))
        return sigma, self.coordinates(g.x)[2], beta

    def shoot(self, x0, t0, u: float) -> GeodesicPoint:
        """
        Return the geodesic from x0 along t0 at arc length u.

        sigma(u) from dsigma/du = cos(beta)/|x'(sigma)| (scipy DOP853), w = w0 + u sin(beta).
        """
        sigma0, w0, beta = self.pitch(x0, t0)
        cb, sb = math.cos(beta), math.sin(beta)
        if u == 0.0 or cb == 0.0:
            sigma = sigma0
        else:
            sol = solve_ivp(
                lambda _, y: [cb / Frame(*ellipse_frame(self.section, y[0])).speed],
                (0.0, float(u)), [sigma0], method='DOP853', rtol=SHOOT_RTOL,
                atol=SHOOT_ATOL,
            )
            if sol.status != 0:
                raise ArithmeticError(f'{self.label}: geodesic shooting failed: {sol.message}')
            sigma = float(sol.y[0, -1])
        fr = Frame(*ellipse_frame(self.section, sigma))
        e = fr.tx * self.major_axis + fr.ty * self.minor_axis
        N = fr.nx * self.major_axis + fr.ny * self.minor_axis
        x = self.point(sigma, w0 + u * sb)
        return darboux(x, cb * e + sb * self.axis, N, self.shape_operator_at(sigma))

    def jacobi(self, x0, t0, u: float) -> JacobiFields:
        """Return j'' = 0 (K = 0): (1, 0) and (u, 1)."""
        return JacobiFields(1.0, 0.0, float(u), 1.0)


class Cylinder(EllipticCylinder):
    """
    Circular cylinder: centre [m], axis (unit), radius [m].

    It is the elliptic cylinder with a1 = a2 = radius and a major axis chosen perpendicular
    to the axis (``perpendicular``); helices are its geodesics in closed form.
    """

    kind = 'cylinder'
    label = 'cylinder'

    def __init__(self, centre, axis, radius):
        a = unit(axis, 'cylinder.axis')
        r = positive(radius, 'cylinder.radius')
        super().__init__(centre, a, perpendicular(a), r, r)

    @property
    def radius(self) -> float:
        return self.a1

    def shoot(self, x0, t0, u: float) -> GeodesicPoint:
        """Return the helix from x0 along t0 at u: phi = u cos(beta)/R, w = w0 + u sin(beta)."""
        g = self.frame(x0, t0)
        a, R = self.axis, self.radius
        N0 = -g.n
        e0 = cross(a, N0)
        cb, sb = float(g.t @ e0), float(g.t @ a)
        phi = u * cb / R
        N = math.cos(phi) * N0 + math.sin(phi) * e0
        e = -math.sin(phi) * N0 + math.cos(phi) * e0
        w0 = float((g.x - self.centre) @ a)
        x = self.centre + (w0 + u * sb) * a + R * N
        return darboux(x, cb * e + sb * a, N, np.outer(e, e) / R)


def build(spec: dict):
    """
    Build a surface from a model-file block: shape sphere, cylinder or elliptic_cylinder.

    sphere {centre, radius}; cylinder {centre, axis, radius}; elliptic_cylinder {centre,
    axis, major_axis, a1, a2}.
    """
    shape = spec.get('shape')
    fields = {
        'sphere': ('centre', 'radius'),
        'cylinder': ('centre', 'axis', 'radius'),
        'elliptic_cylinder': ('centre', 'axis', 'major_axis', 'a1', 'a2'),
    }
    if shape not in fields:
        raise SurfaceError(f'shape must be one of {sorted(fields)}, got {shape!r}')
    missing = [f for f in fields[shape] if f not in spec]
    if missing:
        raise SurfaceError(f'{shape}: missing field(s) {", ".join(missing)}')
    args = [spec[f] for f in fields[shape]]
    return {'sphere': Sphere, 'cylinder': Cylinder, 'elliptic_cylinder': EllipticCylinder}[
        shape](*args)

"""
A surface as the solver sees it: a planar cross-section swept along an axis or turned.

Every surface of ``surfaces`` is described to the solver by a ``Chart``: an orthonormal basis
(origin c, e1, e2, a) and the planar ellipse (a1, a2) of the thesis (Eq. 3.10) in the plane
(e1, e2), sigma running counter-clockwise about a. A point of the wrapped geodesic is

- on a cylinder (EXTRUDED): Q = c + x(sigma) e1 + y(sigma) e2 + w a, the geodesic a straight
  line of the development, w = w_A + T (l(sigma) - l(sigma_A)) with T = tan(beta) its pitch
  and l the arc length of the cross-section (``surfaces``);
- on a sphere (SPHERE): the great circle c + R (cos(sigma) e1 + sin(sigma) e2) of the plane
  normal to a. The plane is turned by a rotation q1 e1 + q2 e2 (Rodrigues) of the basis, so
  that dX/dq_i = e_i x X for every vector X of the frame at q = 0; the solver re-centres the
  chart after each Newton step (``solve3d``), so the derivative is only ever taken at q = 0.
  These derivatives are the sphere's Jacobi fields: the binormal component of
  dQ/dq1 is R sin(sigma), that of dQ/dq2 is -R cos(sigma), solutions of j'' + j/R^2 = 0.

Strand frame at a contact point (derivation in ``wrap3d``). With r = b/cos(alpha) the bead
radius (Eq. 3.1), k = 1/rho the curvature of the cross-section, mu = 1 + r k and

    e_t' = cos(beta') e_sigma + sin(beta') a,      tan(beta') = T / mu,

the tangential direction of the bead centres' path Q + r N, the cross-section vectors are

    e_C = cos(alpha) e_t' + sin(alpha) N,     e_C_perp = cos(alpha) N - sin(alpha) e_t',
    e_3 = e_C x e_C_perp = sin(beta') e_sigma - cos(beta') a,

the thesis' e_C, e_C_perp (Appendix A) with e_t turned by beta' about N. In the plane
(T = 0) beta' = 0 and e_3 = -a. ``end_frame`` returns them with their derivatives with
respect to (sigma, s, eps, x4, x5), x4, x5 = (T, w) on a cylinder and (q1, q2) on a sphere:

    de_sigma/dsigma = -phi' N, dN/dsigma = phi' e_sigma (phi' = dphi/dsigma, Eq. 3.21),
    de_C/dalpha = e_C_perp, de_C_perp/dalpha = -e_C,
    de_C/dbeta' = -cos(alpha) e_3, de_C_perp/dbeta' = sin(alpha) e_3, de_3/dbeta' = e_t',
    dbeta'/dmu = -T/(mu^2 + T^2), dbeta'/dT = mu/(mu^2 + T^2), dmu = k dr + r dk,
    dr = (b_x + r sin(alpha) alpha_x)/cos(alpha) for x = s, eps.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .surfaces import cross, EllipticCylinder, Sphere, SurfaceError
from ..surface import ellipse_frame, Frame

EXTRUDED, SPHERE = 0, 1
#: O, I and the sphere's centre count as collinear when |(O - c) x (I - c)| is below this
#: share of |O - c| |I - c|: the plane of the wrap is then undefined.
COLLINEAR_TOL = 1e-9


class Chart(NamedTuple):
    """A surface as the solver sees it (module docstring)."""

    kind: int  # EXTRUDED or SPHERE
    section: tuple  # (a1, a2) of the cross-section ellipse
    origin: np.ndarray  # c
    e1: np.ndarray
    e2: np.ndarray
    a: np.ndarray  # sigma runs counter-clockwise about a

    def point(self, sigma: float, w: float = 0.0) -> np.ndarray:
        """Q(sigma, w) = c + x e1 + y e2 + w a."""
        fr = Frame(*ellipse_frame(self.section, float(sigma)))
        return self.origin + fr.x * self.e1 + fr.y * self.e2 + w * self.a

    def planar(self, x) -> tuple[float, float, float]:
        """(x, y, w) of a point: its components along e1, e2 and a."""
        d = np.asarray(x, float) - self.origin
        return float(d @ self.e1), float(d @ self.e2), float(d @ self.a)

    def turned(self, q1: float, q2: float) -> 'Chart':
        """Return the chart turned by the rotation vector q1 e1 + q2 e2 (a sphere's retraction)."""
        v = q1 * self.e1 + q2 * self.e2
        angle = math.hypot(q1, q2)
        if angle == 0.0:
            return self
        u = v / angle

        def rot(x):
            c, s = math.cos(angle), math.sin(angle)
            return c * x + s * cross(u, x) + (1.0 - c) * (u @ x) * u

        e1, a = rot(self.e1), rot(self.a)
        e1 = e1 - (e1 @ a) * a
        e1 /= np.linalg.norm(e1)
        a /= np.linalg.norm(a)
        return Chart(self.kind, self.section, self.origin, e1, cross(a, e1), a)

    @property
    def kernel_args(self) -> tuple:
        """Return the chart as the compiled functions take it (``kernels``): plain floats."""
        return (
            int(self.kind), (float(self.section[0]), float(self.section[1])),
            tuple(float(v) for v in self.origin), tuple(float(v) for v in self.e1),
            tuple(float(v) for v in self.e2), tuple(float(v) for v in self.a),
        )  # fmt: skip


def extruded_chart(surface: EllipticCylinder, orientation: int = 1) -> Chart:
    """
    Return the chart of a cylinder; ``orientation`` -1 flips the axis (and e2).

    With -1 sigma runs the other way round.

    A wrap runs from A to B with sigma increasing: the strand passes counter-clockwise about
    the chart's a.
    """
    a = surface.axis * orientation
    e1 = surface.major_axis
    return Chart(EXTRUDED, surface.section, surface.centre, e1, cross(a, e1), a)


def sphere_chart(surface: Sphere, o, i, wrap_axis=None) -> Chart:
    """
    Return the chart of the great circle in the plane of O, I and the centre.

    The strand runs counter-clockwise about a = +-(O - c) x (I - c)/|...|: the shorter way
    round from O to I, or the way that turns counter-clockwise about ``wrap_axis`` when one
    is given (a . wrap_axis >= 0). e1 points from the centre toward O. SurfaceError when the
    three are collinear (the plane of the wrap is undefined).
    """
    c = surface.centre
    do, di = np.asarray(o, float) - c, np.asarray(i, float) - c
    m = cross(do, di)
    size = float(np.linalg.norm(m))
    if not size > COLLINEAR_TOL * float(np.linalg.norm(do)) * float(np.linalg.norm(di)):
        raise SurfaceError(
            'muscle.origin, the insertion and sphere.centre are collinear: the plane of the '
            'wrap is undefined'
        )
    a = m / size
    if wrap_axis is not None and float(a @ np.asarray(wrap_axis, float)) < 0.0:
        a = -a
    e1 = do / np.linalg.norm(do)
    r = surface.radius
    return Chart(SPHERE, (r, r), c, e1, cross(a, e1), a)


def chart_for(surface, o, i, wrap_axis=None) -> Chart:
    """
    Return the chart of ``surface`` for a strand from O to I.

    The strand turns counter-clockwise about ``wrap_axis``.

    A cylinder's default ``wrap_axis`` is its own axis; a sphere's is none (the shorter way).
    """
    if isinstance(surface, Sphere):
        return sphere_chart(surface, o, i, wrap_axis)
    if wrap_axis is None:
        return extruded_chart(surface, 1)
    return extruded_chart(surface, 1 if float(surface.axis @ np.asarray(wrap_axis)) >= 0.0
                          else -1)


class EndFrame(NamedTuple):
    """The strand at one end of the wrapped segment and its derivatives (module docstring)."""

    Q: np.ndarray  # contact point
    e_c: np.ndarray  # normal to the cross-section (along the free line)
    e_p: np.ndarray  # along the cross-section, Q -> P
    e_3: np.ndarray  # e_C x e_C_perp
    b: float  # half-thickness
    dQ: np.ndarray  # (3, 5) d/d(sigma, s, eps, x4, x5)
    de_c: np.ndarray
    de_p: np.ndarray
    de_3: np.ndarray
    db: np.ndarray  # (5,)
    speed: float  # |dx/dsigma|
    frame: tuple  # the cross-section's ``Frame`` at sigma
    point: tuple  # the profile's ``ProfilePoint`` at (s, eps)
    beta_t: float  # beta', the tilt of e_t' off e_sigma


class Section(NamedTuple):
    """The strand's cross-section at one point of the wrapped segment (``section``)."""

    frame: tuple  # the surface cross-section's ``Frame`` at sigma
    e_sig: np.ndarray  # the section's unit tangent
    N: np.ndarray  # the outward surface normal
    Q: np.ndarray  # contact point
    e_t: np.ndarray  # the contact curve's tangent, tilted by beta' off e_sig
    e_c: np.ndarray
    e_p: np.ndarray
    e_3: np.ndarray
    mu: float  # 1 + r k, with r = b / cos(alpha)
    d2: float  # mu^2 + T^2
    cb: float  # cos(beta')
    sb: float  # sin(beta')


def section(chart: Chart, sigma: float, w: float, T: float, point) -> Section:
    """Return the strand's cross-section frame at (sigma, w), pitch T (Eq. 3.27's e_C_perp)."""
    fr = Frame(*ellipse_frame(chart.section, float(sigma)))
    p = point
    e1, e2, a = chart.e1, chart.e2, chart.a
    e_sig = fr.tx * e1 + fr.ty * e2
    N = fr.nx * e1 + fr.ny * e2
    Q = chart.origin + fr.x * e1 + fr.y * e2 + w * a
    ca, sa = p.cos_a, p.sin_a
    mu = 1.0 + p.b / ca / fr.rho
    d2 = mu * mu + T * T
    d = math.sqrt(d2)
    cb, sb = mu / d, T / d
    et = cb * e_sig + sb * a
    e3 = sb * e_sig - cb * a
    return Section(fr, e_sig, N, Q, et, ca * et + sa * N, ca * N - sa * et, e3, mu, d2, cb, sb)


def end_frame(chart: Chart, sigma: float, w: float, T: float, point) -> EndFrame:
    """Return the strand frame at (sigma, w), pitch T, for the profile point (b, alpha, ...)."""
    p = point
    sec = section(chart, sigma, w, T, p)
    fr, e_sig, N, Q = sec.frame, sec.e_sig, sec.N, sec.Q
    et, ec, ep, e3 = sec.e_t, sec.e_c, sec.e_p, sec.e_3
    mu, d2, cb, sb = sec.mu, sec.d2, sec.cb, sec.sb
    e1, e2, a = chart.e1, chart.e2, chart.a
    k = 1.0 / fr.rho
    k_sig = -fr.drho / fr.rho ** 2
    dphi = fr.dphi
    ca, sa = p.cos_a, p.sin_a
    r = p.b / ca
    r_s = (p.tan_a + r * sa * p.a_s) / ca
    r_e = (p.b_e + r * sa * p.a_e) / ca
    bp_mu, bp_T = -T / d2, mu / d2
    bp = (bp_mu * r * k_sig, bp_mu * k * r_s, bp_mu * k * r_e, bp_T)
    ec_bp, ep_bp, e3_bp = -ca * e3, sa * e3, et
    dQ = np.zeros((3, 5))
    dC = np.zeros((3, 5))
    dP = np.zeros((3, 5))
    d3 = np.zeros((3, 5))
    # sigma: the cross-section turns (phi'), and beta' follows mu(k(sigma))
    dQ[:, 0] = fr.speed * e_sig
    dC[:, 0] = dphi * (sa * e_sig - ca * cb * N) + ec_bp * bp[0]
    dP[:, 0] = dphi * (ca * e_sig + sa * cb * N) + ep_bp * bp[0]
    d3[:, 0] = -dphi * sb * N + e3_bp * bp[0]
    # s and eps: alpha and beta' (through r)
    for col, a_x, bp_x in ((1, p.a_s, bp[1]), (2, p.a_e, bp[2])):
        dC[:, col] = ep * a_x + ec_bp * bp_x
        dP[:, col] = -ec * a_x + ep_bp * bp_x
        d3[:, col] = e3_bp * bp_x
    db = np.array([0.0, p.tan_a, p.b_e, 0.0, 0.0])
    if chart.kind == EXTRUDED:
        dC[:, 3] = ec_bp * bp[3]
        dP[:, 3] = ep_bp * bp[3]
        d3[:, 3] = e3_bp * bp[3]
        dQ[:, 4] = a
    else:  # turning the great-circle plane: dX/dq_i = e_i x X
        for col, g in ((3, e1), (4, e2)):
            dQ[:, col] = cross(g, Q - chart.origin)
            dC[:, col] = cross(g, ec)
            dP[:, col] = cross(g, ep)
            d3[:, col] = cross(g, e3)
    return EndFrame(Q, ec, ep, e3, p.b, dQ, dC, dP, d3, db, fr.speed, fr, p, math.atan2(sb, cb))


class Rates(NamedTuple):
    """ds/dsigma of the wrapped centerline and its partial derivatives (``wrap3d``)."""

    f: float  # ds/dsigma
    f_s: float  # at fixed (sigma, eps, T)
    f_e: float
    f_T: float
    speed: float  # dl/dsigma, the cross-section's arc length rate
    den: float  # 1 + b dalpha/ds (Eq. 6.48); must stay > 0


def rates(fr, p, T: float) -> Rates:
    """
    Return f = |x'| cos(alpha) sqrt(mu^2 + T^2)/(1 + b alpha_s), mu = 1 + k b/cos(alpha).

    The derivation is in ``wrap3d``.

    ``fr`` is the cross-section's Frame at sigma, ``p`` the ProfilePoint at (s, eps).
    """
    k = 1.0 / fr.rho
    ca, sa = p.cos_a, p.sin_a
    r = p.b / ca
    mu = 1.0 + r * k
    d = math.sqrt(mu * mu + T * T)
    den = 1.0 + p.b * p.a_s
    f = fr.speed * ca * d / den
    out = []
    for b_x, a_x, as_x in ((p.tan_a, p.a_s, p.a_ss), (p.b_e, p.a_e, p.a_se)):
        ca_x = -sa * a_x
        r_x = (b_x + r * sa * a_x) / ca
        d_x = mu * k * r_x / d
        den_x = b_x * p.a_s + p.b * as_x
        out.append(fr.speed * (ca_x * d + ca * d_x - ca * d * den_x / den) / den)
    f_T = fr.speed * ca * T / (d * den)
    return Rates(f, out[0], out[1], f_T, fr.speed, den)

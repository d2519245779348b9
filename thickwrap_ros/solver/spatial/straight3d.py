"""
The free straight strand in 3-D, compiled: its pose, its gap and its touching point.

``free3d``'s algebra in plain scalars, through ``solver.jit``, for the sphere and the
(elliptic) cylinder as a ``geometry.Chart`` describes them (``Chart.kernel_args``):

- ``closest``: the signed distance of a point from the surface, the closest surface point
  and the outward normal there (``Sphere.closest``, ``EllipticCylinder.closest``: the
  cross-section's closest point ``solver.surface.ellipse_closest`` on Eq. 3.10; on a circle,
  a1 = a2, in closed form);
- ``side``: the cross-section direction e_perp at a centerline point (``free3d._side``);
- ``gap``: the inner boundary's smallest signed distance from the surface (the boundary
  r - b e_perp, which on a wrapped segment is the contact curve: r_P = x_Q + b e_C_perp,
  Eq. 3.27), with a lower bound from the tube around the centerline; sampled at
  ``free3d.GAP_SAMPLES`` points and refined to ``free3d.GAP_S_TOL`` times the strand's
  length by scipy's bounded Brent method, step for step (``solver.brent``), as
  ``free3d.gap``;
- ``chart_at``: the chart of a cold solve at an angle (``Model3D.chart``; on a sphere the
  great-circle plane of O, I and the centre, ``geometry.sphere_chart``);
- ``touch_guess``: the unknowns of a zero-length wrap at the closest approach
  (``free3d.touch_guess``), the start of a touchdown's solve;
- ``straight``: the free strand at an angle as a ``kernels.Row``: l = |I - O|,
  eps = l/l0 - 1, e = (I - O)/l, dl/dtheta = e . dI/dtheta, the moment arm -dl/dtheta and
  the line-of-action arm -e . dI/dtheta, equal on a straight strand (Eq. 6.45, 6.51 with the
  wrapped segment of zero length), e_perp at the closest approach and the gap, or a lower
  bound of it from the last free pose where that keeps the strand certainly clear
  (``tube_loss``): a strand well clear of the surface costs no gap at all;
- ``gap_at``: the gap alone at an angle, the function whose root is a lift-off or a
  touchdown (``loop3d.locate``).
"""

from __future__ import annotations

import math

import numpy as np

from .free3d import GAP_S_TOL, GAP_SAMPLES, GAP_TOL
from .geometry import COLLINEAR_TOL
from .kernels import comb, cross, dot, EXTRUDED, joint_ends, OK, Row, sub, write_lines
from ..brent import minimum_start, minimum_step
from ..jit import jit, jit_inline
from ..surface import ellipse_closest, ellipse_frame, Frame
from ..thickness import largest_b, profile_point, ProfileArgs, strain_constants, strain_range_of

#: Statuses of ``straight`` and ``gap_at`` besides ``kernels.OK``: the strain outside the
#: profile's range (``free3d.check_strain``), and O, I and the sphere's centre collinear (the
#: plane of the wrap undefined, ``geometry.sphere_chart``).
STRAIN, COLLINEAR = 20, 21
#: The compiled path's e_perp falls back on e x a below this |N - (N . e) e| (``free3d._side``).
SIDE_TOL = 1e-12


@jit_inline
def norm(u):
    """Return |u| of a 3-tuple."""
    return math.sqrt(dot(u, u))


@jit_inline
def scaled(u, c):
    """Return c u of a 3-tuple."""
    return (c * u[0], c * u[1], c * u[2])


@jit
def closest(chart, x):
    """
    Return (signed distance of x, the closest surface point, the outward normal there).

    Negative inside. A sphere's chart: centre c, radius a1; N = (x - c)/|x - c| (+z at the
    centre). A cylinder's: x's cross-section coordinates (X, Y) along (e1, e2) and its axial
    w along a; the closest point of the ellipse (a1, a2) and its normal (Eq. 3.10), on a
    circle from (X, Y) itself.
    """
    kind, section, origin, e1, e2, a = chart
    d = sub(x, origin)
    if kind != EXTRUDED:
        r = norm(d)
        N = scaled(d, 1.0 / r) if r > 0.0 else (0.0, 0.0, 1.0)
        return r - section[0], comb(1.0, origin, section[0], N), N
    X, Y, w = dot(d, e1), dot(d, e2), dot(d, a)
    if section[0] == section[1]:
        h = math.hypot(X, Y)
        nx, ny = (X / h, Y / h) if h > 0.0 else (1.0, 0.0)
        dist, px, py = h - section[0], section[0] * nx, section[0] * ny
    else:
        dist, sigma = ellipse_closest(section, X, Y)
        fr = Frame(*ellipse_frame(section, sigma))
        nx, ny, px, py = fr.nx, fr.ny, fr.x, fr.y
    q = comb(px, e1, py, e2)
    return (dist, (origin[0] + q[0] + w * a[0], origin[1] + q[1] + w * a[1],
                   origin[2] + q[2] + w * a[2]), comb(nx, e1, ny, e2))


@jit_inline
def side(chart, r, e):
    """
    Return (e_perp at the centerline point r of a strand along e, r's signed distance, N).

    N the outward normal at the surface point closest to r; e_perp is N made perpendicular
    to e and turned to the side of e x a, e x a itself where N is along e (``free3d._side``).
    """
    dist, _, N = closest(chart, r)
    toward = cross(e, chart[5])
    p = comb(1.0, N, -dot(N, e), e)
    n = norm(p)
    if not n > SIDE_TOL:
        p, n = toward, norm(toward)
    return scaled(p, (1.0 if dot(p, toward) >= 0.0 else -1.0) / n), dist, N


@jit_inline
def _sample(chart, prof, o, e, eps, s):
    """
    Return the strand o + s e at s: (the inner boundary's signed distance, r's, d(d(r))/ds, b).

    r = o + s e its centerline point, the inner boundary point r - b e_perp (``side``);
    d(d(r))/ds = N . e, the outward normal at r's closest point along the strand.
    """
    r = comb(1.0, o, s, e)
    p, dist, N = side(chart, r, e)
    b = profile_point(prof, s, eps)[0]
    return closest(chart, comb(1.0, r, -b, p))[0], dist, dot(N, e), b


@jit
def boundary_gap(chart, prof, o, e, eps, s):
    """Return the signed distance of the inner boundary point at s of the strand o + s e."""
    return _sample(chart, prof, o, e, eps, s)[0]


@jit_inline
def _tube_piece(s0, d0, m0, b0, s1, d1, m1, b1, bulge):
    """
    Return a lower bound of d(r(s)) - |b(s)| over the piece [s0, s1] (``gap``'s tube).

    d(r(s)) is at least the larger of its tangents at s0 and s1, d0 + m0 (s - s0) and
    d1 + m1 (s - s1); |b(s)| at most its chord plus ``bulge`` (a quadratic's largest rise
    over its chord; the larger end value plus it where b < 0 at an end). Their difference is
    the larger of two lines, whose smallest value on the piece lies at an end or where they
    cross.
    """
    if b0 >= 0.0 and b1 >= 0.0:
        w0, w1 = b0, b1
    else:
        w0 = w1 = max(abs(b0), abs(b1))
    slope = (w1 - w0) / (s1 - s0)
    low = min(max(d0 - w0, d1 + m1 * (s0 - s1) - w0), max(d0 + m0 * (s1 - s0) - w1, d1 - w1))
    if m0 != m1:
        x = (d1 - d0 - m1 * s1 + m0 * s0) / (m0 - m1)
        if s0 < x < s1:
            low = min(low, d0 + m0 * (x - s0) - w0 - slope * (x - s0))
    return low - bulge


@jit
def gap(chart, prof, o, e, length, eps):
    """
    Return (gap, s at the closest approach, tube) of the straight strand o + s e, 0 <= s <= l.

    The gap: the smallest of ``free3d.GAP_SAMPLES`` equally spaced samples, refined between
    its neighbours by the bounded Brent search to ``free3d.GAP_S_TOL`` times the length; the
    refined point where it is lower (``free3d.gap``).

    tube: a lower bound of the tube clearance min_s (d(r(s)) - |b(s)|), r(s) = o + s e, which
    bounds the gap from below (e_perp is a unit vector and the signed distance d from a convex
    surface is 1-Lipschitz: d(r - b e_perp) >= d(r) - |b|). d(r(s)) is convex in s (the
    signed distance from a convex body is convex) with slope N . e, so it lies above its
    tangents at the samples; b(s) = G B(s/(1 + eps)) is a quadratic (``thickness``), at most
    |G c2| (h/(1 + eps))^2/4 above its chord on a piece of length h (``_tube_piece``).
    """
    h = length / (GAP_SAMPLES - 1)
    bulge = abs(strain_constants(prof, eps)[3] * ProfileArgs(*prof).c2) * (
        h / (1.0 + eps)) ** 2 / 4.0
    grid = np.linspace(0.0, length, GAP_SAMPLES)
    k, best, tube = 0, math.inf, math.inf
    d0 = m0 = b0 = 0.0
    for j in range(GAP_SAMPLES):
        g, d1, m1, b1 = _sample(chart, prof, o, e, eps, grid[j])
        if g < best:  # the first of equal minima, as numpy's argmin
            k, best = j, g
        if j > 0:
            tube = min(tube, _tube_piece(grid[j - 1], d0, m0, b0, grid[j], d1, m1, b1, bulge))
        d0, m0, b0 = d1, m1, b1
    done, x, st = minimum_start(grid[max(k - 1, 0)], grid[min(k + 1, GAP_SAMPLES - 1)],
                                GAP_S_TOL * length)
    while not done:
        done, x, st = minimum_step(st, boundary_gap(chart, prof, o, e, eps, x))
    if st.fx < best:
        return st.fx, x, tube
    return best, grid[k], tube


@jit
def chart_at(base, hint, o, i):
    """
    Return (whether it is defined, the chart of a cold solve for the strand O -> I).

    ``base``: the model's chart (``fast3d.base_chart``), a cylinder's as it is; a sphere's
    names its centre and radius, and the great circle's plane is that of O, I and the centre,
    a = +-(O - c) x (I - c)/|...|, counter-clockwise about ``hint`` = (given, wrap axis) when
    it is given, else the shorter way; e1 toward O (``geometry.sphere_chart``). Not defined
    where the three are collinear.
    """
    kind, section, c, _, _, _ = base
    if kind == EXTRUDED:
        return True, base
    do, di = sub(o, c), sub(i, c)
    m = cross(do, di)
    size = norm(m)
    ndo = norm(do)
    if not size > COLLINEAR_TOL * ndo * norm(di):
        return False, base
    a = scaled(m, 1.0 / size)
    if hint[0] and dot(a, hint[1]) < 0.0:
        a = scaled(a, -1.0)
    e1 = scaled(do, 1.0 / ndo)
    return True, (kind, section, c, e1, cross(a, e1), a)


@jit
def touch_guess(chart, prof, r, e, p, s, eps):
    """
    Return the unknowns of a zero-length wrap at the point r = o + s e of the strand, e_perp p.

    The surface point q closest to the inner boundary point r - b p, its sigma on the
    chart's section, sigma_A = sigma_B = sigma; on a cylinder also w_A = q . a and the pitch
    T = (e . a)/(e . e_sigma) of the strand over the development, 0 where e is across the
    section (``free3d.touch_guess``).
    """
    kind, section, origin, e1, e2, a = chart
    q = closest(chart, comb(1.0, r, -profile_point(prof, s, eps)[0], p))[1]
    d = sub(q, origin)
    sigma = math.atan2(dot(d, e2) / section[1], dot(d, e1) / section[0])
    if kind != EXTRUDED:
        return (s, sigma, sigma, eps, 0.0, 0.0)
    fr = Frame(*ellipse_frame(section, sigma))
    along = dot(e, comb(fr.tx, e1, fr.ty, e2))
    T = dot(e, a) / along if abs(along) > SIDE_TOL else 0.0
    return (s, sigma, sigma, eps, dot(d, a), T)


@jit
def strand(base, hint, prof, drive, theta):
    """
    Return (status, chart, O, I, dI/dtheta, l, eps, e) of the straight strand at theta.

    status ``kernels.OK``, COLLINEAR (no chart on a sphere, ``chart_at``) or STRAIN (eps
    outside the profile's range).
    """
    o, i, di = joint_ends(drive, theta)
    ok, chart = chart_at(base, hint, o, i)
    d = sub(i, o)
    length = norm(d)
    eps = length / ProfileArgs(*prof).l0 - 1.0
    e = (d[0] / length, d[1] / length, d[2] / length)
    lo, hi = strain_range_of(prof)
    status = OK if ok else COLLINEAR
    if ok and not lo < eps < hi:
        status = STRAIN
    return status, chart, o, i, di, length, eps, e


@jit
def gap_at(base, hint, prof, drive, theta):
    """Return the gap of the straight strand at theta; NaN where ``strand`` fails."""
    status, chart, o, _, _, length, eps, e = strand(base, hint, prof, drive, theta)
    if status != OK:
        return math.nan
    return gap(chart, prof, o, e, length, eps)[0]


@jit
def tube_loss(prof, i0, eps0, i1, eps1):
    """
    Return how much the tube clearance of the straight strand O -> I can shrink from I0 to I1.

    At u = s/l in [0, 1] the centerline is O + u (I - O) and the half-thickness G B(u l0)
    (s = (1 + eps) u l0, Eq. 6.53; G = scale g(eps), ``thickness``); d is 1-Lipschitz, so
    min_u (d(r(u)) - |b(u)|) falls by at most |I1 - I0| + max|B| |G1 - G0|
    (``solver.contact.clearance_loss`` in the plane, where e_perp is e turned and its change
    is bounded as well).
    """
    g0 = strain_constants(prof, eps0)[3]
    g1 = strain_constants(prof, eps1)[3]
    return norm(sub(i1, i0)) + largest_b(prof) * abs(g1 - g0)


@jit
def straight(base, hint, prof, drive, theta, last, out):
    """
    Write the free straight strand at theta into the ``kernels.Row`` out; return (status, gap).

    What ``free3d.straight``'s pose holds: z the touching point's unknowns (``touch_guess``),
    dz/dtheta = (0, 0, 0, dl/dtheta / l0, 0, 0), s_OB the closest approach s, B = A = o + s e
    on the strand, e_C = e at both ends, e_perp there, the chart at theta, no iterations, no
    residual; IN_CONTACT 0, GAP the gap and CLEARANCE the tube clearance's lower bound
    (``gap``).

    ``last``: (CLEARANCE, I, eps, s_OB) of the last free pose, CLEARANCE -inf where there is
    none. Where CLEARANCE less ``tube_loss`` stays at or above -GAP_TOL l0 the strand is
    certainly clear (the gap is at least the tube clearance) and the gap is not evaluated: GAP
    and CLEARANCE are then that bound and s_OB the last pose's. On a failure (``strand``'s
    status) only the strain is written (Z + 3) and the gap is NaN.
    """
    status, chart, o, i, di, length, eps, e = strand(base, hint, prof, drive, theta)
    out[Row.STATUS] = status
    out[Row.Z + 3] = eps
    if status != OK:
        return status, math.nan
    l0 = ProfileArgs(*prof).l0
    clearance, i_last, eps_last, s_last = last
    bound = clearance - tube_loss(prof, i_last, eps_last, i, eps)
    if bound >= -GAP_TOL * l0:
        g, s, tube = bound, min(s_last, length), bound
    else:
        g, s, tube = gap(chart, prof, o, e, length, eps)
    r = comb(1.0, o, s, e)
    p = side(chart, r, e)[0]
    z = touch_guess(chart, prof, r, e, p, s, eps)
    dl = dot(e, di)
    out[Row.ITERATIONS] = 0.0
    for q in range(6):
        out[Row.Z + q] = z[q]
        out[Row.DZ + q] = 0.0
    out[Row.DZ + 3] = dl / l0
    out[Row.S_OB] = s
    out[Row.RESIDUAL] = 0.0
    out[Row.LENGTH] = length
    out[Row.DLENGTH] = dl
    out[Row.LINE_ARM] = -dl
    write_lines(out, chart, i, di, e, r, r, e, p)
    out[Row.IN_CONTACT] = 0.0
    out[Row.GAP] = g
    out[Row.CLEARANCE] = tube
    return OK, g

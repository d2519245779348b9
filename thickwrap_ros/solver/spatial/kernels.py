"""
The compiled path of the 3-D solver: ``wrap3d`` and ``constraints3d`` in plain scalars.

The same algebra as the reference modules, through ``solver.jit`` (numba where it is
installed, plain Python where it is not), for every surface of ``surfaces``: the sphere's
great circle and the cylinders' cross-section are the planar ellipse (a1, a2) of the
thesis (Eq. 3.10; a1 = a2 = R on the sphere and the circular cylinder), taken from
``solver.surface.ellipse_frame``, so one set of kernels serves the sphere, the circular and
the elliptic cylinder. A surface crosses the boundary as ``geometry.Chart.kernel_args``, the
profile as ``Profile.kernel_args`` and the joint as ``joint_args``:

- ``section_rates``: f = ds/dsigma and its partial derivatives (``geometry.rates``);
- ``wrap``: the five states of ``wrap3d`` by the eighth-order Dormand-Prince tableau over
  equal steps (the tableau scipy's DOP853 uses, without its error control, as
  ``solver.kernel.erk_wrap``);
- ``end_frame``: the strand frame at one end and its derivatives (``geometry.end_frame``);
- ``evaluate``: the six end conditions, G_z and G_p (``constraints3d.evaluate``), with the
  sphere's chart turned by (q1, q2) first (``geometry.Chart.turned``);
- ``newton``: ``Model3D.newton``'s damped iteration (``solver.pose.damped_newton``);
  ``correct``: Newton and the velocity level dz/dtheta = -G_z^-1 G_p (Eq. 6.45, 6.51) at
  its solution; ``warm``: the tracker's warm step of a wrapped pose, the linear predictor
  z_prev + dz/dtheta (theta - theta_prev) or the Hermite one, and ``correct``.

The free straight strand is ``straight3d``'s, and the step over contact changes (lift-off,
touchdown) and the loop over a stream ``loop3d``'s.

Arrays that cross the boundary are laid out by named columns (``Row``).
"""

from __future__ import annotations

import enum
import math

import numpy as np

from ..fast import max_abs
from ..jit import jit, jit_inline
from ..kernel import FixedStep, solve_small
from ..lean import _rotations
from ..surface import ellipse_curvature, ellipse_frame, Frame
from ..thickness import point_at_strain, profile_point, ProfileArgs, ProfilePoint, strain_constants
from ..warm import ONE_STEP_TOL, regular

#: Chart kinds (``geometry.EXTRUDED``, ``geometry.SPHERE``).
EXTRUDED, SPHERE = 0, 1
#: Statuses of ``wrap``, ``evaluate``, ``newton`` and ``warm``.
OK, LEFT_MUSCLE, BAD_DENOMINATOR, NOT_FINITE, ARC = 0, 1, 2, 3, 4
BAD_START, LEFT_DOMAIN, NOT_CONVERGED, SINGULAR = 10, 11, 12, 13


class Row(enum.IntEnum):
    """Columns of a warm step's result row (``warm``)."""

    STATUS = 0
    ITERATIONS = 1
    Z = 2  # 6 columns: (s_OA, sigma_A, sigma_B, eps, z5, z6)
    DZ = 8  # 6 columns: dz/dtheta
    S_OB = 14
    RESIDUAL = 15  # max|g|
    LENGTH = 16  # l0 (1 + eps)
    DLENGTH = 17  # dl/dtheta = l0 deps/dtheta; the moment arm is -dl/dtheta
    LINE_ARM = 18  # -e_CB . dI/dtheta
    E1 = 19  # 3 columns each: the chart's basis (turned, on a sphere)
    E2 = 22
    A = 25
    I = 28  # noqa: E741 - the insertion
    DI = 31  # dI/dtheta
    E_CB = 34  # e_C at B
    R_B = 37  # centerline point B, Q_B + b e_C_perp
    R_A = 40
    E_CA = 43
    E_PB = 46  # e_C_perp at B
    IN_CONTACT = 49  # 1.0 wrapped, 0.0 the free straight strand (``straight3d``)
    GAP = 50  # the free strand's gap or its lower bound (0 wrapped)
    CLEARANCE = 51  # a lower bound of the free strand's tube clearance (-inf wrapped)
    TRANSITION = 52  # the angle of a lift-off or touchdown since the last sample, else NaN
    SIZE = 53


# ------------------------------------------------------------------- small vectors
@jit_inline
def dot(u, v):
    """Return u . v of 3-tuples."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@jit_inline
def cross(u, v):
    """Return u x v of 3-tuples."""
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


@jit_inline
def comb(p, u, q, v):
    """Return p u + q v of 3-tuples u, v."""
    return (p * u[0] + q * v[0], p * u[1] + q * v[1], p * u[2] + q * v[2])


@jit_inline
def sub(u, v):
    """Return u - v of 3-tuples."""
    return (u[0] - v[0], u[1] - v[1], u[2] - v[2])


# ----------------------------------------------------------------------- the joint
@jit
def rotate(v, axis, angle):
    """Rotate v by ``angle`` about the unit ``axis`` (Rodrigues, ``drive.rotate``)."""
    c, s = math.cos(angle), math.sin(angle)
    w = cross(axis, v)
    k = (1.0 - c) * dot(axis, v)
    return (c * v[0] + s * w[0] + k * axis[0], c * v[1] + s * w[1] + k * axis[1],
            c * v[2] + s * w[2] + k * axis[2])


@jit
def joint_ends(drive, theta):
    """
    Return (O, I, dI/dtheta) of ``drive.JointDrive`` at theta (``joint_args``).

    I = J + R(k theta) local, dI/dtheta = k axis x (I - J).
    """
    o, j, axis, local, k = drive
    d = rotate(local, axis, k * theta)
    i = (j[0] + d[0], j[1] + d[1], j[2] + d[2])
    w = cross(axis, d)
    return o, i, (k * w[0], k * w[1], k * w[2])


def joint_args(drive) -> tuple:
    """Return a ``JointDrive`` as ``joint_ends`` takes it: (O, J, axis, local, rhythm)."""
    vec = lambda v: tuple(float(x) for x in v)  # noqa: E731
    return (vec(drive.origin), vec(drive.centre), vec(drive.axis), vec(drive.local),
            float(drive.rhythm))


# ----------------------------------------------------------------------- the chart
@jit
def turned(chart, q1, q2):
    """
    Return the chart turned by the rotation vector q1 e1 + q2 e2 (``Chart.turned``).

    e1 and a are rotated (Rodrigues), e1 is made perpendicular to a again, both normalised,
    and e2 = a x e1.
    """
    kind, section, origin, e1, e2, a = chart
    angle = math.hypot(q1, q2)
    if angle == 0.0:
        return chart
    u = comb(q1 / angle, e1, q2 / angle, e2)
    f = rotate(e1, u, angle)
    g = rotate(a, u, angle)
    f = comb(1.0, f, -dot(f, g), g)
    nf = math.sqrt(dot(f, f))
    ng = math.sqrt(dot(g, g))
    f = (f[0] / nf, f[1] / nf, f[2] / nf)
    g = (g[0] / ng, g[1] / ng, g[2] / ng)
    return (kind, section, origin, f, cross(g, f), g)


# ---------------------------------------------------------------- inner integration
@jit_inline
def rates_of(speed, k, point, T):
    """
    (f, f_s, f_e, f_T, |x'|, 1 + b a_s) from |x'| and the curvature k = 1/rho (``geometry.rates``).

    f = |x'| cos(alpha) sqrt(mu^2 + T^2)/(1 + b alpha_s), mu = 1 + k b/cos(alpha), with
    its partial derivatives at fixed (sigma, T) or (sigma, s, eps) (``wrap3d``).
    """
    p = ProfilePoint(*point)
    ca, sa = p.cos_a, p.sin_a
    ica = 1.0 / ca
    r = p.b * ica
    mu = 1.0 + r * k
    d = math.sqrt(mu * mu + T * T)
    iden = 1.0 / (1.0 + p.b * p.a_s)
    f = speed * ca * d * iden
    mkd = mu * k / d
    # s: (b_s, a_s, a_ss) = (tan_a, a_s, a_ss); eps: (b_e, a_e, a_se)
    d_x = mkd * (p.tan_a + r * sa * p.a_s) * ica
    den_x = p.tan_a * p.a_s + p.b * p.a_ss
    f_s = speed * (-sa * p.a_s * d + ca * d_x - ca * d * den_x * iden) * iden
    d_x = mkd * (p.b_e + r * sa * p.a_e) * ica
    den_x = p.b_e * p.a_s + p.b * p.a_se
    f_e = speed * (-sa * p.a_e * d + ca * d_x - ca * d * den_x * iden) * iden
    f_T = speed * ca * T * iden / d
    return f, f_s, f_e, f_T, speed, 1.0 + p.b * p.a_s


@jit
def section_rates(section, sigma, point, T):
    """``rates_of`` at sigma of the cross-section ellipse ``section`` (Eq. 3.10, 3.24)."""
    fr = Frame(*ellipse_frame(section, sigma))
    return rates_of(fr.speed, 1.0 / fr.rho, point, T)


@jit_inline
def _stage_rates(section, c, sn, pc, s, T):
    """
    ``rates_of`` at a stage: cos and sin of its sigma given, the profile by its strain's constants.

    On a circle (a1 = a2 = R: the sphere, the circular cylinder) |x'| = R and k = 1/R without
    the trigonometry; on an ellipse |x'| and rho from cos and sin (``ellipse_curvature``,
    Eq. 3.24).
    """
    if section[0] == section[1]:
        return rates_of(section[0], 1.0 / section[0], point_at_strain(pc, s), T)
    lam, rho, _, _ = ellipse_curvature(section, c, sn)
    return rates_of(lam, 1.0 / rho, point_at_strain(pc, s), T)


@jit
def wrap(section, prof, fixed, sigma_a, sigma_b, s_oa, eps, T):
    """
    Integrate the five states of ``wrap3d`` from sigma_A to sigma_B over equal steps.

    y = (s, kappa_eps, pull, kappa_T, l), y(sigma_A) = (s_OA, 0, 1, 0, 0):
    s' = f, kappa_eps' = f_s kappa_eps + f_e, pull' = f_s pull, kappa_T' = f_s kappa_T + f_T,
    l' = |x'| (``wrap3d``), by the tableau of ``fixed`` (``kernel.FixedStep``) with steps
    of at most its largest step. The strain's share of the profile is computed once
    (``thickness.strain_constants``), and cos and sin at a stage by rotation from the step's
    start (``lean._rotations``). Returns (status, s_OB, kappa_eps, pull, kappa_T, arc, f_A,
    f_B); status OK, LEFT_MUSCLE, BAD_DENOMINATOR or NOT_FINITE.
    """
    st = FixedStep(*fixed)
    A, B = st.A, st.B  # the nodes C enter through the rotations by c_j h
    length = ProfileArgs(*prof).l0 * (1.0 + eps)  # l = l0 (1 + eps)
    ra = section_rates(section, sigma_a, profile_point(prof, s_oa, eps), T)
    if not ra[5] > st.min_den:
        return BAD_DENOMINATOR, s_oa, 0.0, 1.0, 0.0, 0.0, ra[0], ra[0]
    if sigma_b == sigma_a:
        return OK, s_oa, 0.0, 1.0, 0.0, 0.0, ra[0], ra[0]
    n = max(1, math.ceil(abs(sigma_b - sigma_a) / st.max_step))
    h = (sigma_b - sigma_a) / n
    pc = strain_constants(prof, eps)
    rot = _rotations(h)
    m = B.shape[0]
    k = np.empty((4, m))  # stage slopes of s, kappa_eps, pull, kappa_T
    s, ze, zp, zt, arc = s_oa, 0.0, 1.0, 0.0, 0.0
    for step in range(n):
        sg = sigma_a + step * h
        if not (0.0 <= s <= length):
            return LEFT_MUSCLE, s, ze, zp, zt, arc, ra[0], ra[0]
        c0, s0 = math.cos(sg), math.sin(sg)
        dl = 0.0
        for j in range(m):
            ss, ye, yp, yt = s, ze, zp, zt
            for q in range(j):
                c = h * A[j, q]
                ss += c * k[0, q]
                ye += c * k[1, q]
                yp += c * k[2, q]
                yt += c * k[3, q]
            cr, sr = rot[j]
            f, f_s, f_e, f_T, speed, den = _stage_rates(section, c0 * cr - s0 * sr,
                                                        s0 * cr + c0 * sr, pc, ss, T)
            if not den > st.min_den:
                return BAD_DENOMINATOR, s, ze, zp, zt, arc, ra[0], ra[0]
            k[0, j] = f
            k[1, j] = f_s * ye + f_e
            k[2, j] = f_s * yp
            k[3, j] = f_s * yt + f_T
            dl += B[j] * speed
        for j in range(m):
            c = h * B[j]
            s += c * k[0, j]
            ze += c * k[1, j]
            zp += c * k[2, j]
            zt += c * k[3, j]
        arc += h * dl
    if not (math.isfinite(s) and math.isfinite(ze) and math.isfinite(zp) and math.isfinite(zt)):
        return NOT_FINITE, s, ze, zp, zt, arc, ra[0], ra[0]
    if not (0.0 <= s <= length):
        return LEFT_MUSCLE, s, ze, zp, zt, arc, ra[0], ra[0]
    rb = section_rates(section, sigma_b, profile_point(prof, s, eps), T)
    if not rb[5] > st.min_den:
        return BAD_DENOMINATOR, s, ze, zp, zt, arc, ra[0], rb[0]
    return OK, s, ze, zp, zt, arc, ra[0], rb[0]


# ------------------------------------------------------------------ the end frames
@jit
def end_frame(chart, sigma, w, T, point, D):
    """
    Return (Q, e_C, e_C_perp, e_3, b, |x'|) at (sigma, w), pitch T (``geometry.end_frame``).

    The derivatives with respect to v = (sigma, s, eps, x4, x5) are written into D (4, 5, 3):
    D[0] = dQ, D[1] = de_C, D[2] = de_C_perp, D[3] = de_3, D[q, v] the derivative along v;
    db = (0, tan(alpha), b_eps, 0, 0). The formulas are ``geometry``'s module docstring.
    """
    kind, section, origin, e1, e2, a = chart
    fr = Frame(*ellipse_frame(section, sigma))
    p = ProfilePoint(*point)
    k = 1.0 / fr.rho
    k_sig = -fr.drho / (fr.rho * fr.rho)
    dphi = fr.dphi
    e_sig = comb(fr.tx, e1, fr.ty, e2)
    N = comb(fr.nx, e1, fr.ny, e2)
    Q = (origin[0] + fr.x * e1[0] + fr.y * e2[0] + w * a[0],
         origin[1] + fr.x * e1[1] + fr.y * e2[1] + w * a[1],
         origin[2] + fr.x * e1[2] + fr.y * e2[2] + w * a[2])
    ca, sa = p.cos_a, p.sin_a
    r = p.b / ca
    r_s = (p.tan_a + r * sa * p.a_s) / ca
    r_e = (p.b_e + r * sa * p.a_e) / ca
    mu = 1.0 + r * k
    d2 = mu * mu + T * T
    d = math.sqrt(d2)
    cb, sb = mu / d, T / d
    bp_mu, bp_T = -T / d2, mu / d2
    bp0, bp1, bp2 = bp_mu * r * k_sig, bp_mu * k * r_s, bp_mu * k * r_e
    et = comb(cb, e_sig, sb, a)
    e3 = comb(sb, e_sig, -cb, a)
    ec = comb(ca, et, sa, N)
    ep = comb(ca, N, -sa, et)
    # de_C/dbeta' = -cos(alpha) e_3, de_C_perp/dbeta' = sin(alpha) e_3, de_3/dbeta' = e_t'
    for x in range(3):
        # sigma: the cross-section turns (phi'), and beta' follows mu(k(sigma))
        D[0, 0, x] = fr.speed * e_sig[x]
        D[1, 0, x] = dphi * (sa * e_sig[x] - ca * cb * N[x]) - ca * e3[x] * bp0
        D[2, 0, x] = dphi * (ca * e_sig[x] + sa * cb * N[x]) + sa * e3[x] * bp0
        D[3, 0, x] = -dphi * sb * N[x] + et[x] * bp0
        # s and eps: alpha and beta' (through r)
        D[0, 1, x] = 0.0
        D[1, 1, x] = ep[x] * p.a_s - ca * e3[x] * bp1
        D[2, 1, x] = -ec[x] * p.a_s + sa * e3[x] * bp1
        D[3, 1, x] = et[x] * bp1
        D[0, 2, x] = 0.0
        D[1, 2, x] = ep[x] * p.a_e - ca * e3[x] * bp2
        D[2, 2, x] = -ec[x] * p.a_e + sa * e3[x] * bp2
        D[3, 2, x] = et[x] * bp2
    if kind == EXTRUDED:  # (x4, x5) = (T, w)
        for x in range(3):
            D[0, 3, x] = 0.0
            D[1, 3, x] = -ca * e3[x] * bp_T
            D[2, 3, x] = sa * e3[x] * bp_T
            D[3, 3, x] = et[x] * bp_T
            D[0, 4, x] = a[x]
            D[1, 4, x] = 0.0
            D[2, 4, x] = 0.0
            D[3, 4, x] = 0.0
    else:  # (q1, q2): turning the great-circle plane, dX/dq_i = e_i x X
        rel = sub(Q, origin)
        for col in range(3, 5):
            g = e1 if col == 3 else e2
            for q, v in ((0, rel), (1, ec), (2, ep), (3, e3)):
                c = cross(g, v)
                D[q, col, 0] = c[0]
                D[q, col, 1] = c[1]
                D[q, col, 2] = c[2]
    return Q, ec, ep, e3, p.b, fr.speed


@jit_inline
def _along(D, q, v, u):
    """Return D[q, v] . u (a derivative of ``end_frame`` projected on the 3-tuple u)."""
    return D[q, v, 0] * u[0] + D[q, v, 1] * u[1] + D[q, v, 2] * u[2]


# ----------------------------------------------------------------- the constraints
@jit
def evaluate(chart, prof, fixed, drive, z, theta, max_wrap, D, g, G_z, G_p):
    """
    g, G_z and G_p of ``constraints3d.evaluate`` at z and theta, into g (6,), G_z (6, 6), G_p (6,).

    On a sphere with (q1, q2) = (z5, z6) != 0 the chart is turned by them first and they are
    set to 0 in z (in place). D is a (2, 4, 5, 3) workspace (``end_frame`` at A and B).
    Returns (status, chart, s_OB, A's (Q, e_C, e_C_perp, b), B's (Q, e_C, e_C_perp, b),
    O, I, dI/dtheta, slopes); slopes = (ds_OB/d(s_OA, sigma_A, sigma_B, eps, T),
    dw_B/d(sigma_A, sigma_B, T)); status OK, ARC (|sigma_B - sigma_A| not below max_wrap) or
    that of ``wrap``.
    """
    if chart[0] != EXTRUDED and (z[4] != 0.0 or z[5] != 0.0):
        chart = turned(chart, z[4], z[5])
        z[4] = 0.0
        z[5] = 0.0
    s_oa, sa, sb, eps = z[0], z[1], z[2], z[3]
    extruded = chart[0] == EXTRUDED
    T = z[5] if extruded else 0.0
    o, i, di = joint_ends(drive, theta)
    status = OK if abs(sb - sa) < max_wrap else ARC
    w = (OK, s_oa, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    if status == OK:
        w = wrap(chart[1], prof, fixed, sa, sb, s_oa, eps, T)
        status = w[0]
    _, s_ob, k_eps, pull, k_T, arc, f_a, f_b = w
    w_a = z[4] if extruded else 0.0
    w_b = w_a + T * arc
    l0 = ProfileArgs(*prof).l0
    Da, Db = D[0], D[1]
    pa = profile_point(prof, s_oa, eps)
    pb = profile_point(prof, s_ob, eps)
    Qa, eca, epa, e3a, ba, speed_a = end_frame(chart, sa, w_a, T, pa, Da)
    Qb, ecb, epb, e3b, bb, speed_b = end_frame(chart, sb, w_b, T, pb, Db)
    pa = ProfilePoint(*pa)
    pb = ProfilePoint(*pb)
    row = np.empty(5)

    # ---- end A, d_A = Q_A - O; v_A = (sigma_A, s_OA, eps, x4, x5)
    d = sub(Qa, o)
    g[0] = s_oa - dot(d, eca)
    g[1] = ba + dot(d, epa)
    g[2] = dot(d, e3a)
    dba = (0.0, pa.tan_a, pa.b_e, 0.0, 0.0)
    for r in range(3):
        for v in range(5):
            if r == 0:
                row[v] = -_along(Da, 0, v, eca) - _along(Da, 1, v, d)
            elif r == 1:
                row[v] = dba[v] + _along(Da, 0, v, epa) + _along(Da, 2, v, d)
            else:
                row[v] = _along(Da, 0, v, e3a) + _along(Da, 3, v, d)
        if r == 0:
            row[1] += 1.0
        G_z[r, 0] = row[1]
        G_z[r, 1] = row[0]
        G_z[r, 2] = 0.0
        G_z[r, 3] = row[2]
        G_z[r, 4] = row[4] if extruded else row[3]
        G_z[r, 5] = row[3] if extruded else row[4]
        G_p[r] = 0.0

    # ---- end B, d_B = I - Q_B; v_B = (sigma_B, s_OB, eps, x4, x5)
    d = sub(i, Qb)
    g[3] = dot(d, ecb) + s_ob - l0 * (1.0 + eps)
    g[4] = dot(d, epb) - bb
    g[5] = dot(d, e3b)
    dbb = (0.0, pb.tan_a, pb.b_e, 0.0, 0.0)
    for r in range(3):
        for v in range(5):
            if r == 0:
                row[v] = -_along(Db, 0, v, ecb) + _along(Db, 1, v, d)
            elif r == 1:
                row[v] = -_along(Db, 0, v, epb) + _along(Db, 2, v, d) - dbb[v]
            else:
                row[v] = -_along(Db, 0, v, e3b) + _along(Db, 3, v, d)
        if r == 0:
            row[1] += 1.0
            row[2] -= l0
        # z through v_B: s_OB = s_OB(s_OA, sigma_A, sigma_B, eps, T), w_B = w_A + T arc
        G_z[3 + r, 0] = row[1] * pull
        G_z[3 + r, 1] = -row[1] * f_a * pull
        G_z[3 + r, 2] = row[0] + row[1] * f_b
        G_z[3 + r, 3] = row[2] + row[1] * k_eps
        if extruded:
            G_z[3 + r, 1] -= row[4] * T * speed_a
            G_z[3 + r, 2] += row[4] * T * speed_b
            G_z[3 + r, 4] = row[4]
            G_z[3 + r, 5] = row[1] * k_T + row[3] + row[4] * arc
        else:
            G_z[3 + r, 4] = row[3]
            G_z[3 + r, 5] = row[4]
    G_p[3] = dot(ecb, di)
    G_p[4] = dot(epb, di)
    G_p[5] = dot(e3b, di)
    slopes = (pull, -f_a * pull, f_b, k_eps, k_T, -T * speed_a, T * speed_b, arc)
    return (status, chart, s_ob, (Qa, eca, epa, ba), (Qb, ecb, epb, bb), o, i, di, slopes)


# ------------------------------------------------------------------------- Newton
@jit
def newton(chart, prof, fixed, drive, theta, z0, settings, D):
    """
    ``Model3D.newton`` compiled: damped Newton on the six end conditions from z0.

    ``settings``: ``solver.fast.NewtonSettings`` (absolute tolerance, iteration cap, largest
    wrapped arc, smallest damping). The full step is halved while max|g| does not decrease,
    down to the smallest damping (``solver.pose.damped_newton``); on a sphere every evaluation
    turns the chart by (q1, q2) and sets them to 0 (``evaluate``). Returns (status,
    iterations, z, the last accepted ``evaluate`` result, g, G_z, G_p); status OK, BAD_START,
    SINGULAR, LEFT_DOMAIN or NOT_CONVERGED.
    """
    tol, max_iter, max_wrap, min_damping = settings
    z = z0.copy()
    g, G_z, G_p = np.empty(6), np.empty((6, 6)), np.empty(6)
    gt, G_zt, G_pt = np.empty(6), np.empty((6, 6)), np.empty(6)
    ev = evaluate(chart, prof, fixed, drive, z, theta, max_wrap, D, g, G_z, G_p)
    if ev[0] != OK:
        return BAD_START, 0, z, ev, g, G_z, G_p
    norm = max_abs(g)
    rhs = np.empty((6, 1))
    for it in range(1, max_iter + 1):
        if norm <= tol:
            return OK, it - 1, z, ev, g, G_z, G_p
        for q in range(6):
            rhs[q, 0] = -g[q]
        try:
            dz = solve_small(G_z, rhs)[:, 0]
        except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
            return SINGULAR, it, z, ev, g, G_z, G_p
        if not math.isfinite(max_abs(dz)):
            return SINGULAR, it, z, ev, g, G_z, G_p
        step = 1.0
        while True:
            zt = z + step * dz
            evt = evaluate(ev[1], prof, fixed, drive, zt, theta, max_wrap, D, gt, G_zt, G_pt)
            nt = max_abs(gt) if evt[0] == OK else math.inf
            if nt < norm or step < min_damping:
                break
            step *= 0.5
        if not math.isfinite(nt):
            return LEFT_DOMAIN, it, z, ev, g, G_z, G_p
        z, ev, norm = zt, evt, nt
        g, gt = gt, g
        G_z, G_zt = G_zt, G_z
        G_p, G_pt = G_pt, G_p
    if norm <= tol:
        return OK, max_iter, z, ev, g, G_z, G_p
    return NOT_CONVERGED, max_iter, z, ev, g, G_z, G_p


@jit_inline
def write_lines(out, chart, i, di, e_cb, r_b, r_a, e_ca, e_pb):
    """Write the chart's basis, I, dI/dtheta, B, A and the lines there into the ``Row`` out."""
    for x in range(3):
        out[Row.E1 + x] = chart[3][x]
        out[Row.E2 + x] = chart[4][x]
        out[Row.A + x] = chart[5][x]
        out[Row.I + x] = i[x]
        out[Row.DI + x] = di[x]
        out[Row.E_CB + x] = e_cb[x]
        out[Row.R_B + x] = r_b[x]
        out[Row.R_A + x] = r_a[x]
        out[Row.E_CA + x] = e_ca[x]
        out[Row.E_PB + x] = e_pb[x]


@jit
def _fill(out, its, z, dz, residual, s_ob, end_a, end_b, ch, i, di, l0):
    """Write a solved pose into the ``Row`` out: z, dz/dtheta, l, dl/dtheta, the lines."""
    out[Row.STATUS] = OK
    out[Row.ITERATIONS] = its
    for q in range(6):
        out[Row.Z + q] = z[q]
        out[Row.DZ + q] = dz[q]
    out[Row.S_OB] = s_ob
    out[Row.RESIDUAL] = residual
    out[Row.LENGTH] = l0 * (1.0 + z[3])
    out[Row.DLENGTH] = l0 * dz[3]
    qa, eca, epa, ba = end_a
    qb, ecb, epb, bb = end_b
    out[Row.LINE_ARM] = -dot(ecb, di)
    write_lines(out, ch, i, di, ecb, comb(1.0, qb, bb, epb), comb(1.0, qa, ba, epa), eca, epb)
    out[Row.IN_CONTACT] = 1.0
    out[Row.GAP] = 0.0
    out[Row.CLEARANCE] = -math.inf


@jit
def hermite(theta, th1, z1, dz1, th0, z0, dz0):
    """
    Return the cubic Hermite polynomial through (th0, z0, dz0), (th1, z1, dz1) at theta.

    ``solver.warm.hermite`` for the six unknowns: with H = th1 - th0, t = (theta - th0)/H,
    z = h00 z0 + h10 H dz0 + h01 z1 + h11 H dz1.
    """
    H = th1 - th0
    t = (theta - th0) / H
    t2 = t * t
    t3 = t2 * t
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = (t3 - 2.0 * t2 + t) * H
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = (t3 - t2) * H
    return h00 * z0 + h10 * dz0 + h01 * z1 + h11 * dz1


@jit
def one_step(chart, prof, fixed, drive, settings, theta, guess, D, out):
    """
    Take the one-evaluation step from the Hermite predictor ``guess`` (``solver.warm._one_step``).

    One evaluation at the guess, dz = -G_z^-1 g and the velocity level -G_z^-1 G_p there; the
    step is accepted when ||dz||inf <= ``solver.warm.ONE_STEP_TOL`` (s_OA and w_A in units
    of l0, angles and the pitch as they are). s_OB and e_C at B then follow to first order
    in dz (their derivatives of ``evaluate``: ds_OB/dz as in ``constraints3d``, de_C/dv_B of
    ``end_frame``). On a cylinder's chart only (a sphere's turns from pose to pose). Returns
    whether the step was taken (out filled).
    """
    max_wrap = settings[2]
    g, G_z, G_p = np.empty(6), np.empty((6, 6)), np.empty(6)
    z = guess.copy()
    ev = evaluate(chart, prof, fixed, drive, z, theta, max_wrap, D, g, G_z, G_p)
    if ev[0] != OK:
        return False
    rhs = np.empty((6, 2))
    for q in range(6):
        rhs[q, 0] = -g[q]
        rhs[q, 1] = -G_p[q]
    try:
        X = solve_small(G_z, rhs)
    except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
        return False
    l0 = ProfileArgs(*prof).l0
    x = X[:, 0]
    size = max(abs(x[0]) / l0, abs(x[1]), abs(x[2]), abs(x[3]), abs(x[4]) / l0, abs(x[5]))
    if not size <= ONE_STEP_TOL:  # NaN too
        return False
    _, ch, s_ob, end_a, end_b, o, i, di, w = ev
    # s_OB and e_C at B to first order: v_B = (sigma_B, s_OB, eps, T, w_B)
    ds = w[0] * x[0] + w[1] * x[1] + w[2] * x[2] + w[3] * x[3] + w[4] * x[5]
    dv = (x[2], ds, x[3], x[5], x[4] + w[5] * x[1] + w[6] * x[2] + w[7] * x[5])
    qb, ecb, epb, bb = end_b
    e = (ecb[0], ecb[1], ecb[2])
    e = (e[0] + D[1, 1, 0, 0] * dv[0] + D[1, 1, 1, 0] * dv[1] + D[1, 1, 2, 0] * dv[2]
         + D[1, 1, 3, 0] * dv[3] + D[1, 1, 4, 0] * dv[4],
         e[1] + D[1, 1, 0, 1] * dv[0] + D[1, 1, 1, 1] * dv[1] + D[1, 1, 2, 1] * dv[2]
         + D[1, 1, 3, 1] * dv[3] + D[1, 1, 4, 1] * dv[4],
         e[2] + D[1, 1, 0, 2] * dv[0] + D[1, 1, 1, 2] * dv[1] + D[1, 1, 2, 2] * dv[2]
         + D[1, 1, 3, 2] * dv[3] + D[1, 1, 4, 2] * dv[4])
    _fill(out, 1, z + x, X[:, 1], max_abs(g), s_ob + ds, end_a, (qb, e, epb, bb), ch, i, di,
          l0)
    return True


@jit
def correct(chart, prof, fixed, drive, settings, theta, z_0, D, out):
    """
    Solve the wrapped pose at theta by ``newton`` from z_0 on ``chart`` into the ``Row`` out.

    With the velocity level dz/dtheta = -G_z^-1 G_p (Eq. 6.45, 6.51) at the solution: the
    corrector of ``warm`` and of a touchdown's solve from the touching point (``loop3d``).
    Returns (status, the solution's chart); status OK, a ``newton`` status or SINGULAR.
    """
    status, its, z, ev, g, G_z, G_p = newton(chart, prof, fixed, drive, theta, z_0, settings, D)
    out[Row.STATUS] = status
    out[Row.ITERATIONS] = its
    if status != OK:
        return status, chart
    rhs = np.empty((6, 1))
    for q in range(6):
        rhs[q, 0] = -G_p[q]
    try:
        dz = solve_small(G_z, rhs)[:, 0]
    except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
        out[Row.STATUS] = SINGULAR
        return SINGULAR, chart
    _, ch, s_ob, end_a, end_b, o, i, di, _ = ev
    _fill(out, its, z, dz, max_abs(g), s_ob, end_a, end_b, ch, i, di, ProfileArgs(*prof).l0)
    return OK, ch


@jit
def warm(chart, prof, fixed, drive, settings, theta, th1, z1, dz1, have0, th0, z0, dz0, D,
         out):
    """
    Take the warm step of a wrapped pose at theta from the last one (th1, z1, dz1) into ``out``.

    On a cylinder's chart, when the pose before (th0, z0, dz0) was wrapped too (``have0``)
    and the angle steps are regular (``solver.warm.regular``), the cubic Hermite predictor
    and ``one_step``; otherwise, or when that step is not taken, the predictor
    z1 + dz1 (theta - th1) (``tracker3d``) or the Hermite one, ``newton`` from it on the last
    pose's chart, and the velocity level dz/dtheta = -G_z^-1 G_p (Eq. 6.45, 6.51) at its
    solution. ``out`` is a ``Row``: length l0 (1 + eps), dl/dtheta = l0 deps/dtheta, the
    line-of-action arm -e_CB . dI/dtheta and what ``solve3d.Pose3`` holds. Returns (status,
    the solution's chart); status OK, a ``newton`` status or SINGULAR.
    """
    if have0 and chart[0] == EXTRUDED and regular(theta, th1, th0):
        z_0 = hermite(theta, th1, z1, dz1, th0, z0, dz0)
        if one_step(chart, prof, fixed, drive, settings, theta, z_0, D, out):
            return OK, chart
    else:
        z_0 = z1 + (theta - th1) * dz1
    return correct(chart, prof, fixed, drive, settings, theta, z_0, D, out)

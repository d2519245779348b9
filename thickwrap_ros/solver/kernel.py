"""
Scalar numerical kernels shared by the reference and the fast path.

The compiled twins of the surface and the profile live beside their Python classes
(``surface.ellipse_frame``, ``outline.outline_frame``, chosen by the surface's kind in
``shapes.frame``; ``thickness.profile_point``, ``drives.humerus_ends``); this module
holds the rest of the one copy of the algebra both paths run:

- the right-hand side of the inner integration (Eq. 6.47-6.49), ``rates_from``;
- its fixed-step integration ``erk_wrap``, the fast twin of scipy's ``solve_ivp``;
- the boundary constraints and their derivatives (Eq. 6.33-6.36), ``constraint_terms`` (plain
  tuples) and ``constraint_system`` (arrays);
- the small dense solves of the Newton steps, ``solve_small`` (arrays) and ``solve4`` (the
  4 x 4 system with two right-hand sides as plain tuples).

They take and return plain floats and plain tuples, so that numba compiles them (``jit.JIT``
tells whether it did) and a call from compiled code costs nothing; inside, a tuple is named
by the NamedTuple it stands for (``Frame(*fr)``), which numba also compiles away. The
compiled orchestration of one constraint evaluation and of one Newton solve is in
``fast.py``.

Why a compiled fixed-step kernel, with the measurements behind the choice of tableau and
step: ``docs/performance.md``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import shapes
from .drives import DriveState
from .jit import JIT, jit  # noqa: F401 - JIT is part of this module's interface
from .surface import Frame
from .thickness import profile_point, ProfileArgs, ProfilePoint

#: Status codes of ``erk_wrap`` and ``fast.wrap_constraints``; WRAP_ARC: sigma_B - sigma_A
#: outside (-max_wrap, max_wrap) (``fast.humerus_newton``).
WRAP_OK, WRAP_LEFT_MUSCLE, WRAP_BAD_DENOMINATOR, WRAP_NOT_FINITE, WRAP_ARC = 0, 1, 2, 3, 4


def wrap_message(status: int, s: float) -> str:
    """Say why the inner integration failed with WRAP_* ``status`` (s: last centerline s)."""
    return {
        WRAP_LEFT_MUSCLE: f'wrapped centerline s = {s:.6g} leaves the muscle',
        WRAP_BAD_DENOMINATOR: '1 + b dalpha/ds <= 0 (Eq. 6.48)',
        WRAP_NOT_FINITE: 'inner integration produced a non-finite value',
    }[status]


class FixedStep(NamedTuple):
    """Settings of the fixed-step inner integration (``wrap.FIXED_SETTINGS``)."""

    max_step: float  # largest step [rad of sigma]
    min_den: float  # the denominator 1 + b dalpha/ds must stay above this (Eq. 6.48)
    A: np.ndarray  # Runge-Kutta tableau: stage coefficients (m, m)
    B: np.ndarray  # weights (m,)
    C: np.ndarray  # nodes (m,)
    lean: bool  # the straight-line stages of ``lean.lean_wrap`` (same tableau) in place of A, B, C


class Rates(NamedTuple):
    """The right-hand side of Eq. (6.47) at one point, and the denominator of Eq. (6.48)."""

    f: float  # ds/dsigma (Eq. 6.48)
    f_s: float  # partial f / partial s at fixed eps
    f_e: float  # partial f / partial eps at fixed s
    h: float  # d kappa_v / d sigma (Eq. 6.49)
    dsdphi: float  # ds/dphi (Eq. 6.43)
    den: float  # 1 + b dalpha/ds; D <= 0 is returned as is, callers reject it


@jit
def rate_terms(rho, point):
    """
    (N, D, dN/ds, dD/ds, dN/deps, dD/deps) of f = phi' N/D at a point (Eq. 6.43, 6.48).

    N = rho cos a + b, D = 1 + b a_s, from the curvature radius and a ``ProfilePoint`` tuple.
    """
    p = ProfilePoint(*point)
    num = rho * p.cos_a + p.b
    den = 1.0 + p.b * p.a_s
    num_s = -rho * p.sin_a * p.a_s + p.tan_a
    den_s = p.tan_a * p.a_s + p.b * p.a_ss
    num_e = -rho * p.sin_a * p.a_e + p.b_e
    den_e = p.b_e * p.a_s + p.b * p.a_se
    return num, den, num_s, den_s, num_e, den_e


@jit
def rates_from(frame, point):
    """
    Return the fields of ``Rates`` from a surface frame and a profile point (plain tuples).

    f = phi' N/D with N = rho cos a + b, D = 1 + b a_s (Eq. 6.43, 6.48); the partial
    derivatives follow by the quotient rule; h = b rho' / (rho N) (Eq. 6.49).
    """
    fr = Frame(*frame)
    p = ProfilePoint(*point)
    num, den, num_s, den_s, num_e, den_e = rate_terms(fr.rho, p)
    F = num / den
    return (
        fr.dphi * F,
        fr.dphi * (num_s * den - num * den_s) / (den * den),
        fr.dphi * (num_e * den - num * den_e) / (den * den),
        p.b * fr.drho / (fr.rho * num),
        F,
        den,
    )


@jit
def _rhs(surf, prof, eps, sigma, s, z):
    """(ds/dsigma, dz/dsigma, dkappa_v/dsigma, denominator) of Eq. (6.47) at (sigma, s, z)."""
    r = Rates(*rates_from(shapes.frame(surf, sigma), profile_point(prof, s, eps)))
    return r.f, r.f_s * z + r.f_e, r.h, r.den


@jit
def erk_wrap(surf, prof, fixed, sigma_a, sigma_b, s_oa, eps, n):
    """
    Integrate Eq. (6.47) by an explicit Runge-Kutta scheme over n equal steps.

    ``surf``, ``prof``: the surface's and the profile's ``kernel_args``; ``fixed``: a
    ``FixedStep`` tuple, used with the eighth-order tableau of Dormand and Prince that
    scipy's DOP853 uses, without its error control. Returns (s_OB, kappa_eps, kappa_v,
    status); status is one of the WRAP_* codes.
    """
    st = FixedStep(*fixed)
    A, B, C = st.A, st.B, st.C
    length = ProfileArgs(*prof).l0 * (1.0 + eps)  # l = l0 (1 + eps)
    h = (sigma_b - sigma_a) / n
    m = B.shape[0]
    ks = np.empty(m)
    kz = np.empty(m)
    kv = np.empty(m)
    s, z, v = s_oa, 0.0, 0.0
    for step in range(n):
        sg = sigma_a + step * h
        if not (0.0 <= s <= length):
            return s, z, v, WRAP_LEFT_MUSCLE
        for j in range(m):
            ss = s
            zz = z
            for q in range(j):
                ss += h * A[j, q] * ks[q]
                zz += h * A[j, q] * kz[q]
            ds, dz, dv, den = _rhs(surf, prof, eps, sg + C[j] * h, ss, zz)
            if den <= st.min_den:
                return s, z, v, WRAP_BAD_DENOMINATOR
            ks[j] = ds
            kz[j] = dz
            kv[j] = dv
        for j in range(m):
            s += h * B[j] * ks[j]
            z += h * B[j] * kz[j]
            v += h * B[j] * kv[j]
    if not (math.isfinite(s) and math.isfinite(z) and math.isfinite(v)):
        return s, z, v, WRAP_NOT_FINITE
    if not (0.0 <= s <= length):
        return s, z, v, WRAP_LEFT_MUSCLE
    return s, z, v, WRAP_OK


@jit
def solve_small(A, B):
    """
    Solve A X = B for a small dense A (Gaussian elimination, partial pivoting).

    numpy.linalg.solve costs about 15 us of call overhead on a 4 x 4 system, more than the
    rest of a warm Newton step. Returns X, or raises ZeroDivisionError when A is singular.
    """
    n = A.shape[0]
    M = A.copy()
    X = B.copy()
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(M[i, k]) > abs(M[p, k]):
                p = i
        if M[p, k] == 0.0 or not math.isfinite(M[p, k]):
            raise ZeroDivisionError('singular matrix')
        if p != k:
            for j in range(n):
                M[k, j], M[p, j] = M[p, j], M[k, j]
            for j in range(X.shape[1]):
                X[k, j], X[p, j] = X[p, j], X[k, j]
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k, n):
                M[i, j] -= f * M[k, j]
            for j in range(X.shape[1]):
                X[i, j] -= f * X[k, j]
    for k in range(n - 1, -1, -1):
        for j in range(X.shape[1]):
            acc = X[k, j]
            for i in range(k + 1, n):
                acc -= M[k, i] * X[i, j]
            X[k, j] = acc / M[k, k]
    return X


@jit
def _pivoted(k, a, b, c, d):
    """
    Rows (a, b, c, d) with a swapped for the one of largest |r_k|, the first of equals.

    ``solve_small``'s pivot at column k: a is the row k, b, c, d the rows below it (a row
    given twice at the end counts once, as the later copy is never the first of equals).
    """
    p, big = 0, abs(a[k])
    if abs(b[k]) > big:
        p, big = 1, abs(b[k])
    if abs(c[k]) > big:
        p, big = 2, abs(c[k])
    if abs(d[k]) > big:
        p = 3
    if p == 1:
        return b, a, c, d
    if p == 2:
        return c, b, a, d
    if p == 3:
        return d, b, c, a
    return a, b, c, d


@jit
def _eliminated(k, pivot, r):
    """
    Row r of the augmented system (a 6-tuple) less f times the pivot row, f = r_k / p_k.

    Raises ZeroDivisionError for a zero or non-finite pivot p_k (``solve_small``).
    """
    if not (pivot[k] != 0.0 and math.isfinite(pivot[k])):
        raise ZeroDivisionError('singular matrix')
    f = r[k] / pivot[k]
    return (r[0] - f * pivot[0], r[1] - f * pivot[1], r[2] - f * pivot[2],
            r[3] - f * pivot[3], r[4] - f * pivot[4], r[5] - f * pivot[5])


@jit
def _back(r0, r1, r2, r3, j):
    """Back substitution of column j of the eliminated rows (``solve_small``'s order)."""
    x3 = r3[j] / r3[3]
    x2 = (r2[j] - r2[3] * x3) / r2[2]
    x1 = (r1[j] - r1[2] * x2 - r1[3] * x3) / r1[1]
    return (r0[j] - r0[1] * x1 - r0[2] * x2 - r0[3] * x3) / r0[0], x1, x2, x3


@jit
def solve4(A, b, c):
    """
    Solve A x = b and A y = c for a 4 x 4 A given by rows; return (x, y) (plain tuples).

    ``solve_small``'s Gaussian elimination with partial pivoting, its operations in its
    order, on the rows of [A | b c] as tuples, which numba keeps in registers: nothing is
    allocated. Raises ZeroDivisionError when A is singular.
    """
    r0, r1, r2, r3 = (
        (A[0][0], A[0][1], A[0][2], A[0][3], b[0], c[0]),
        (A[1][0], A[1][1], A[1][2], A[1][3], b[1], c[1]),
        (A[2][0], A[2][1], A[2][2], A[2][3], b[2], c[2]),
        (A[3][0], A[3][1], A[3][2], A[3][3], b[3], c[3]),
    )
    r0, r1, r2, r3 = _pivoted(0, r0, r1, r2, r3)
    r1, r2, r3 = _eliminated(0, r0, r1), _eliminated(0, r0, r2), _eliminated(0, r0, r3)
    r1, r2, r3, _ = _pivoted(1, r1, r2, r3, r3)
    r2, r3 = _eliminated(1, r1, r2), _eliminated(1, r1, r3)
    r2, r3, _, _ = _pivoted(2, r2, r3, r3, r3)
    r3 = _eliminated(2, r2, r3)
    if not (r3[3] != 0.0 and math.isfinite(r3[3])):
        raise ZeroDivisionError('singular matrix')
    return _back(r0, r1, r2, r3, 4), _back(r0, r1, r2, r3, 5)


@jit
def _section(fr, ca, sa, dx, dy):
    """e_C, e_C_perp at frame fr for half-angle (cos, sin), and the projections of (dx, dy)."""
    ecx = ca * fr.tx + sa * fr.nx
    ecy = ca * fr.ty + sa * fr.ny
    epx = ca * fr.nx - sa * fr.tx
    epy = ca * fr.ny - sa * fr.ty
    return ecx, ecy, epx, epy, dx * ecx + dy * ecy, dx * epx + dy * epy


@jit
def constraint_terms(wrap, s_oa, l0, drive_state):
    """
    g, G_z and G_p of Eq. (6.33)-(6.36) as plain tuples (G_z by rows); see ``constraints.py``.

    ``wrap``: the inner integration as a plain tuple in the order of ``wrap.Wrap`` (frames and
    profile points as plain tuples); ``drive_state``: a ``DriveState`` as a plain tuple.
    s_OB depends on (s_OA, sigma_A, sigma_B, eps) through the inner integration:
    ds_OB/ds_OA = pull, ds_OB/dsigma_A = -f_A pull, ds_OB/dsigma_B = f_B,
    ds_OB/deps = kappa_eps.
    """
    s_ob, kappa_eps, _, pull, f_a, f_b, frame_a, point_a, frame_b, point_b = wrap
    fa, pa = Frame(*frame_a), ProfilePoint(*point_a)
    fb, pb = Frame(*frame_b), ProfilePoint(*point_b)
    ds = DriveState(*drive_state)
    eps = ds.eps
    do_dp_x, do_dp_y = ds.do_dp
    do_dq_x, do_dq_y = ds.do_dq
    di_dp_x, di_dp_y = ds.di_dp
    di_dq_x, di_dq_y = ds.di_dq
    e_p, e_q = ds.deps_dp, ds.deps_dq
    sob_soa, sob_siga, sob_sigb, sob_e = pull, -f_a * pull, f_b, kappa_eps

    # ---- end A, d_A = x_Q(sigma_A) - r_O
    ca, sa = pa.cos_a, pa.sin_a
    ecx, ecy, epx, epy, d_c, d_p = _section(fa, ca, sa, fa.x - ds.o[0], fa.y - ds.o[1])
    g0 = s_oa - d_c
    g1 = pa.b + d_p
    g1a_e = -pa.a_e * d_p
    g2a_e = pa.b_e - pa.a_e * d_c
    row0 = (1.0 - pa.a_s * d_p, -fa.speed * ca + fa.dphi * d_p, 0.0,
            g1a_e * e_q + ecx * do_dq_x + ecy * do_dq_y)
    row1 = (pa.tan_a - pa.a_s * d_c, -fa.speed * sa + fa.dphi * d_c, 0.0,
            g2a_e * e_q - epx * do_dq_x - epy * do_dq_y)
    p0 = g1a_e * e_p + ecx * do_dp_x + ecy * do_dp_y
    p1 = g2a_e * e_p - epx * do_dp_x - epy * do_dp_y

    # ---- end B, d_B = r_I - x_Q(sigma_B)
    cb, sb = pb.cos_a, pb.sin_a
    ecx, ecy, epx, epy, d_c, d_p = _section(fb, cb, sb, ds.i[0] - fb.x, ds.i[1] - fb.y)
    g1b_sob = 1.0 + pb.a_s * d_p
    g2b_sob = -pb.tan_a - pb.a_s * d_c
    g1b_e = pb.a_e * d_p - l0 + g1b_sob * sob_e
    g2b_e = -pb.a_e * d_c - pb.b_e + g2b_sob * sob_e
    row2 = (g1b_sob * sob_soa, g1b_sob * sob_siga,
            -fb.speed * cb - fb.dphi * d_p + g1b_sob * sob_sigb,
            g1b_e * e_q + ecx * di_dq_x + ecy * di_dq_y)
    row3 = (g2b_sob * sob_soa, g2b_sob * sob_siga,
            fb.speed * sb + fb.dphi * d_c + g2b_sob * sob_sigb,
            g2b_e * e_q + epx * di_dq_x + epy * di_dq_y)
    p2 = g1b_e * e_p + ecx * di_dp_x + ecy * di_dp_y
    p3 = g2b_e * e_p + epx * di_dp_x + epy * di_dp_y
    g = (g0, g1, d_c + s_ob - l0 * (1.0 + eps), d_p - pb.b)
    return g, (row0, row1, row2, row3), (p0, p1, p2, p3)


@jit
def constraint_system(wrap, s_oa, l0, drive_state):
    """``constraint_terms`` as arrays: g (4,), G_z (4, 4), G_p (4,)."""
    g, G_z, G_p = constraint_terms(wrap, s_oa, l0, drive_state)
    return np.array(g), np.array(G_z), np.array(G_p)

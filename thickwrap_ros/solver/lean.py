"""
The lean inner integration: scipy's DOP853 tableau as straight-line stages (Eq. 6.47-6.50).

``lean_wrap`` integrates the same system as ``kernel.erk_wrap`` with the same eighth-order
Dormand-Prince tableau over n equal steps, written out stage by stage:

- only the tableau's nonzero coefficients appear (of its 66 stage coefficients 55 are
  nonzero; 8 of its 12 weights), as compile-time constants taken from scipy's table;
- what depends on the strain alone is computed once per integration
  (``thickness.strain_constants``), the profile point from it (``thickness.point_at_strain``);
- cos and sin at a stage's node sigma + c_j h follow by rotation from those at the step's
  start, with the rotations by c_j h computed once per integration;
- a stage takes of the surface only what the rates use, rho, drho/dsigma and dphi/dsigma
  (``shapes.curvature_cs``: the ellipse from cos and sin, an outline from its series), and
  numba writes the stages into the step (``jit.jit_inline``): the stage values stay in
  registers, nothing is allocated or called but the outline's series.

The end frames are ``surface_frame`` (``shapes.frame_cs``). Why: ``docs/performance.md``.
"""

from __future__ import annotations

import math

from scipy.integrate._ivp import dop853_coefficients as _T

from .jit import jit, jit_inline
from .kernel import (
    FixedStep, rate_terms, WRAP_BAD_DENOMINATOR, WRAP_LEFT_MUSCLE, WRAP_NOT_FINITE, WRAP_OK,
)  # fmt: skip
from .shapes import curvature_cs, frame_cs
from .thickness import point_at_strain, ProfileArgs, ProfilePoint, strain_constants

#: Stages of the tableau.
STAGES = 12


def _row(j: int, columns: tuple) -> tuple:
    """Return the nonzero coefficients a_jq of stage j (0-based) at the given columns."""
    return tuple(float(_T.A[j, q]) for q in columns)


#: Nodes c_j, the nonzero stage coefficients by row (_A<j> for stage j, 1-based) and the
#: nonzero weights b_1, b_6 ... b_12, all from scipy's table.
_C = tuple(float(c) for c in _T.C[:STAGES])
_A2 = _row(1, (0,))
_A3 = _row(2, (0, 1))
_A4 = _row(3, (0, 2))
_A5 = _row(4, (0, 2, 3))
_A6 = _row(5, (0, 3, 4))
_A7 = _row(6, (0, 3, 4, 5))
_A8 = _row(7, (0, 3, 4, 5, 6))
_A9 = _row(8, (0, 3, 4, 5, 6, 7))
_A10 = _row(9, (0, 3, 4, 5, 6, 7, 8))
_A11 = _row(10, (0, 3, 4, 5, 6, 7, 8, 9))
_A12 = _row(11, (0, 3, 4, 5, 6, 7, 8, 9, 10))
_B = tuple(float(_T.B[j]) for j in (0, 5, 6, 7, 8, 9, 10, 11))


@jit
def surface_frame(surf, sigma, c, s):
    """
    Return the ``Frame`` fields of the surface ``surf`` at sigma, c = cos(sigma), s = sin(sigma).

    The end frames of the fast and the lean path (the stages take ``shapes.curvature_cs``).
    """
    return frame_cs(surf, sigma, c, s)


@jit_inline
def _stage(surf, pc, sigma, c0, s0, rot, s, z):
    """
    (ds/dsigma, dz/dsigma, dkappa_v/dsigma, denominator) of Eq. (6.47) at one stage.

    (c0, s0): cos and sin at the step's start, ``rot``: (cos, sin) of the stage's offset
    from it; ``kernel.rates_from`` with the quotients written as products. Inlined into
    ``lean_wrap`` (``jit.jit_inline``).
    """
    cr, sr = rot
    rho, drho, dphi = curvature_cs(surf, sigma, c0 * cr - s0 * sr, s0 * cr + c0 * sr)
    p = point_at_strain(pc, s)
    num, den, num_s, den_s, num_e, den_e = rate_terms(rho, p)
    iden = 1.0 / den
    F = num * iden
    dz = dphi * ((num_s - F * den_s) * z + (num_e - F * den_e)) * iden
    return dphi * F, dz, ProfilePoint(*p).b * drho / (rho * num), den


@jit
def _rotations(h):
    """Return (cos, sin) of c_j h for every stage j (the first is (1, 0))."""
    return (
        (1.0, 0.0),
        (math.cos(_C[1] * h), math.sin(_C[1] * h)),
        (math.cos(_C[2] * h), math.sin(_C[2] * h)),
        (math.cos(_C[3] * h), math.sin(_C[3] * h)),
        (math.cos(_C[4] * h), math.sin(_C[4] * h)),
        (math.cos(_C[5] * h), math.sin(_C[5] * h)),
        (math.cos(_C[6] * h), math.sin(_C[6] * h)),
        (math.cos(_C[7] * h), math.sin(_C[7] * h)),
        (math.cos(_C[8] * h), math.sin(_C[8] * h)),
        (math.cos(_C[9] * h), math.sin(_C[9] * h)),
        (math.cos(_C[10] * h), math.sin(_C[10] * h)),
        (math.cos(_C[11] * h), math.sin(_C[11] * h)),
    )


@jit
def lean_wrap(surf, prof, fixed, sigma_a, sigma_b, s_oa, eps, n):
    """
    ``kernel.erk_wrap`` as straight-line stages: (s_OB, kappa_eps, kappa_v, status).

    Same arguments, same tableau, same statuses (WRAP_*), the stages as in the module
    docstring.
    """
    min_den = FixedStep(*fixed).min_den
    pc = strain_constants(prof, eps)
    length = ProfileArgs(*prof).l0 * (1.0 + eps)  # l = l0 (1 + eps)
    h = (sigma_b - sigma_a) / n
    rot = _rotations(h)
    s, z, v = s_oa, 0.0, 0.0
    for step in range(n):
        sg = sigma_a + step * h
        if not (0.0 <= s <= length):
            return s, z, v, WRAP_LEFT_MUSCLE
        c, sn = math.cos(sg), math.sin(sg)
        f1, g1, v1, d1 = _stage(surf, pc, sg, c, sn, rot[0], s, z)
        ss = s + h * (_A2[0] * f1)
        zz = z + h * (_A2[0] * g1)
        f2, g2, v2, d2 = _stage(surf, pc, sg + h * _C[1], c, sn, rot[1], ss, zz)
        ss = s + h * (_A3[0] * f1 + _A3[1] * f2)
        zz = z + h * (_A3[0] * g1 + _A3[1] * g2)
        f3, g3, v3, d3 = _stage(surf, pc, sg + h * _C[2], c, sn, rot[2], ss, zz)
        ss = s + h * (_A4[0] * f1 + _A4[1] * f3)
        zz = z + h * (_A4[0] * g1 + _A4[1] * g3)
        f4, g4, v4, d4 = _stage(surf, pc, sg + h * _C[3], c, sn, rot[3], ss, zz)
        ss = s + h * (_A5[0] * f1 + _A5[1] * f3 + _A5[2] * f4)
        zz = z + h * (_A5[0] * g1 + _A5[1] * g3 + _A5[2] * g4)
        f5, g5, v5, d5 = _stage(surf, pc, sg + h * _C[4], c, sn, rot[4], ss, zz)
        ss = s + h * (_A6[0] * f1 + _A6[1] * f4 + _A6[2] * f5)
        zz = z + h * (_A6[0] * g1 + _A6[1] * g4 + _A6[2] * g5)
        f6, g6, v6, d6 = _stage(surf, pc, sg + h * _C[5], c, sn, rot[5], ss, zz)
        ss = s + h * (_A7[0] * f1 + _A7[1] * f4 + _A7[2] * f5 + _A7[3] * f6)
        zz = z + h * (_A7[0] * g1 + _A7[1] * g4 + _A7[2] * g5 + _A7[3] * g6)
        f7, g7, v7, d7 = _stage(surf, pc, sg + h * _C[6], c, sn, rot[6], ss, zz)
        ss = s + h * (_A8[0] * f1 + _A8[1] * f4 + _A8[2] * f5 + _A8[3] * f6 + _A8[4] * f7)
        zz = z + h * (_A8[0] * g1 + _A8[1] * g4 + _A8[2] * g5 + _A8[3] * g6 + _A8[4] * g7)
        f8, g8, v8, d8 = _stage(surf, pc, sg + h * _C[7], c, sn, rot[7], ss, zz)
        ss = s + h * (_A9[0] * f1 + _A9[1] * f4 + _A9[2] * f5 + _A9[3] * f6 + _A9[4] * f7
                      + _A9[5] * f8)
        zz = z + h * (_A9[0] * g1 + _A9[1] * g4 + _A9[2] * g5 + _A9[3] * g6 + _A9[4] * g7
                      + _A9[5] * g8)
        f9, g9, v9, d9 = _stage(surf, pc, sg + h * _C[8], c, sn, rot[8], ss, zz)
        ss = s + h * (_A10[0] * f1 + _A10[1] * f4 + _A10[2] * f5 + _A10[3] * f6 + _A10[4] * f7
                      + _A10[5] * f8 + _A10[6] * f9)
        zz = z + h * (_A10[0] * g1 + _A10[1] * g4 + _A10[2] * g5 + _A10[3] * g6 + _A10[4] * g7
                      + _A10[5] * g8 + _A10[6] * g9)
        f10, g10, v10, d10 = _stage(surf, pc, sg + h * _C[9], c, sn, rot[9], ss, zz)
        ss = s + h * (_A11[0] * f1 + _A11[1] * f4 + _A11[2] * f5 + _A11[3] * f6 + _A11[4] * f7
                      + _A11[5] * f8 + _A11[6] * f9 + _A11[7] * f10)
        zz = z + h * (_A11[0] * g1 + _A11[1] * g4 + _A11[2] * g5 + _A11[3] * g6 + _A11[4] * g7
                      + _A11[5] * g8 + _A11[6] * g9 + _A11[7] * g10)
        f11, g11, v11, d11 = _stage(surf, pc, sg + h * _C[10], c, sn, rot[10], ss, zz)
        ss = s + h * (_A12[0] * f1 + _A12[1] * f4 + _A12[2] * f5 + _A12[3] * f6 + _A12[4] * f7
                      + _A12[5] * f8 + _A12[6] * f9 + _A12[7] * f10 + _A12[8] * f11)
        zz = z + h * (_A12[0] * g1 + _A12[1] * g4 + _A12[2] * g5 + _A12[3] * g6 + _A12[4] * g7
                      + _A12[5] * g8 + _A12[6] * g9 + _A12[7] * g10 + _A12[8] * g11)
        f12, g12, v12, d12 = _stage(surf, pc, sg + h * _C[11], c, sn, rot[11], ss, zz)
        if min(d1, d2, d3, d4, d5, d6, d7, d8, d9, d10, d11, d12) <= min_den:
            return s, z, v, WRAP_BAD_DENOMINATOR
        s += h * (_B[0] * f1 + _B[1] * f6 + _B[2] * f7 + _B[3] * f8 + _B[4] * f9 + _B[5] * f10
                  + _B[6] * f11 + _B[7] * f12)
        z += h * (_B[0] * g1 + _B[1] * g6 + _B[2] * g7 + _B[3] * g8 + _B[4] * g9 + _B[5] * g10
                  + _B[6] * g11 + _B[7] * g12)
        v += h * (_B[0] * v1 + _B[1] * v6 + _B[2] * v7 + _B[3] * v8 + _B[4] * v9 + _B[5] * v10
                  + _B[6] * v11 + _B[7] * v12)
    if not (math.isfinite(s) and math.isfinite(z) and math.isfinite(v)):
        return s, z, v, WRAP_NOT_FINITE
    if not (0.0 <= s <= length):
        return s, z, v, WRAP_LEFT_MUSCLE
    return s, z, v, WRAP_OK

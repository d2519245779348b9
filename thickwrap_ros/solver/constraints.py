"""Boundary constraints g_A, g_B at the ends of the wrapped segment and their derivatives.

With the cross-section vectors of Appendix A,

    e_C      = cos(alpha) e_t + sin(alpha) e_n     (normal to the cross-section, along s)
    e_C_perp = cos(alpha) e_n - sin(alpha) e_t     (along the cross-section, Q -> P)

the four constraints are (Eq. 6.33-6.36)

    g1A = s_OA - (x_Q(sigma_A) - r_O) . e_C(sigma_A, s_OA, eps)
    g2A = b(s_OA) + (x_Q(sigma_A) - r_O) . e_C_perp(sigma_A, s_OA, eps)
    g1B = (r_I - x_Q(sigma_B)) . e_C(sigma_B, s_OB, eps) + s_OB - l0 (1 + eps)
    g2B = (r_I - x_Q(sigma_B)) . e_C_perp(sigma_B, s_OB, eps) - b(s_OB, eps)

i.e. the free line O->A has length s_OA and is normal to the cross-section at A, and the
free line B->I has the remaining length l - s_OB and is normal to the cross-section at B.

Derivatives used below: d e_C/d sigma = -phi' e_C_perp, d e_C_perp/d sigma = phi' e_C,
d e_C/d alpha = e_C_perp, d e_C_perp/d alpha = -e_C. s_OB depends on (s_OA, sigma_A,
sigma_B, eps) through the inner integration (``wrap.py``):

    ds_OB/ds_OA = pull transmission (Eq. 6.44), ds_OB/dsigma_A = -f_A ds_OB/ds_OA,
    ds_OB/dsigma_B = f_B, ds_OB/deps = kappa_eps.

The Jacobian with respect to the unknowns z = (s_OA, sigma_A, sigma_B, q) and the
derivative with respect to the driver p give the velocity-level equations of the
outer integration, dz/dp = -G_z^-1 G_p (Eq. 5.129, 6.38-6.39, 6.45, 6.51).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import wrap as wrap_mod
from .profile import Profile
from .surface import Surface


class Evaluation(NamedTuple):
    g: np.ndarray        # (4,) residual [g1A, g2A, g1B, g2B]
    G_z: np.ndarray      # (4, 4) dg/dz, z = (s_OA, sigma_A, sigma_B, q)
    G_p: np.ndarray      # (4,) dg/dp
    wrap: wrap_mod.Wrap
    eps: float
    drive_state: object


def _cross_section(fr, p):
    ecx = p.cos_a * fr.tx + p.sin_a * fr.nx
    ecy = p.cos_a * fr.ty + p.sin_a * fr.ny
    epx = p.cos_a * fr.nx - p.sin_a * fr.tx
    epy = p.cos_a * fr.ny - p.sin_a * fr.ty
    return ecx, ecy, epx, epy


def evaluate(surface: Surface, profile: Profile, drive, z, p: float,
             dense: bool = False) -> Evaluation:
    """Residual g, Jacobian G_z and driver derivative G_p at unknowns z and driver p."""
    s_oa, sig_a, sig_b, q = (float(v) for v in z)
    ds = drive.evaluate(p, q)
    eps = ds.eps
    l0 = profile.l0
    w = wrap_mod.integrate(surface, profile, sig_a, sig_b, s_oa, eps, dense=dense)
    s_ob = w.s_ob

    # ---- end A (Eq. 6.33-6.34)
    fa = surface.frame(sig_a)
    pa = profile.at(s_oa, eps)
    ecx, ecy, epx, epy = _cross_section(fa, pa)
    dx, dy = fa.x - ds.o[0], fa.y - ds.o[1]
    d_c = dx * ecx + dy * ecy
    d_p = dx * epx + dy * epy
    g1a = s_oa - d_c
    g2a = pa.b + d_p
    # partials: s_OA, sigma_A, eps (direct), r_O
    g1a_s = 1.0 - pa.a_s * d_p
    g1a_sig = -fa.speed * pa.cos_a + fa.dphi * d_p
    g1a_e = -pa.a_e * d_p
    g2a_s = pa.tan_a - pa.a_s * d_c
    g2a_sig = -fa.speed * pa.sin_a + fa.dphi * d_c
    g2a_e = pa.b_e - pa.a_e * d_c
    g1a_o = (ecx, ecy)
    g2a_o = (-epx, -epy)

    # ---- end B (Eq. 6.35-6.36), as functions of (sigma_B, s_OB, eps, r_I)
    fb = surface.frame(sig_b)
    pb = profile.at(s_ob, eps)
    ecx, ecy, epx, epy = _cross_section(fb, pb)
    dx, dy = ds.i[0] - fb.x, ds.i[1] - fb.y
    d_c = dx * ecx + dy * ecy
    d_p = dx * epx + dy * epy
    g1b = d_c + s_ob - l0 * (1.0 + eps)
    g2b = d_p - pb.b
    g1b_sob = 1.0 + pb.a_s * d_p
    g1b_sig = -fb.speed * pb.cos_a - fb.dphi * d_p
    g1b_e = pb.a_e * d_p - l0
    g2b_sob = -pb.tan_a - pb.a_s * d_c
    g2b_sig = fb.speed * pb.sin_a + fb.dphi * d_c
    g2b_e = -pb.a_e * d_c - pb.b_e
    g1b_i = (ecx, ecy)
    g2b_i = (epx, epy)

    # s_OB through the inner integration
    sob_soa = w.ds_ob_ds_oa
    sob_siga = -w.f_a * sob_soa
    sob_sigb = w.f_b
    sob_e = w.kappa_eps

    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1]

    # total derivative of eps with respect to q and p
    e_q, e_p = ds.deps_dq, ds.deps_dp
    G_z = np.array([
        [g1a_s, g1a_sig, 0.0, g1a_e * e_q + dot(g1a_o, ds.do_dq)],
        [g2a_s, g2a_sig, 0.0, g2a_e * e_q + dot(g2a_o, ds.do_dq)],
        [g1b_sob * sob_soa, g1b_sob * sob_siga, g1b_sig + g1b_sob * sob_sigb,
         (g1b_e + g1b_sob * sob_e) * e_q + dot(g1b_i, ds.di_dq)],
        [g2b_sob * sob_soa, g2b_sob * sob_siga, g2b_sig + g2b_sob * sob_sigb,
         (g2b_e + g2b_sob * sob_e) * e_q + dot(g2b_i, ds.di_dq)],
    ])
    G_p = np.array([
        g1a_e * e_p + dot(g1a_o, ds.do_dp),
        g2a_e * e_p + dot(g2a_o, ds.do_dp),
        (g1b_e + g1b_sob * sob_e) * e_p + dot(g1b_i, ds.di_dp),
        (g2b_e + g2b_sob * sob_e) * e_p + dot(g2b_i, ds.di_dp),
    ])
    return Evaluation(np.array([g1a, g2a, g1b, g2b]), G_z, G_p, w, eps, ds)

"""
Boundary constraints g_A, g_B at the ends of the wrapped segment and their derivatives.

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

from . import fast, kernel
from . import wrap as wrap_mod
from .surface import Surface
from .thickness import Profile


class Evaluation(NamedTuple):
    g: np.ndarray  # (4,) residual [g1A, g2A, g1B, g2B]
    G_z: np.ndarray  # (4, 4) dg/dz, z = (s_OA, sigma_A, sigma_B, q)
    G_p: np.ndarray  # (4,) dg/dp
    wrap: wrap_mod.Wrap
    eps: float
    drive_state: object


def evaluate(
    surface: Surface, profile: Profile, drive, z, p: float, method: str = wrap_mod.AUTO
) -> Evaluation:
    """
    Residual g, Jacobian G_z and driver derivative G_p at unknowns z and driver p.

    The scalar algebra is ``kernel.constraint_system``; the partial derivatives it uses:

    end A, d_A = x_Q(sigma_A) - r_O, with d_c = d_A . e_C, d_p = d_A . e_C_perp:
        dg1A/ds_OA = 1 - a_s d_p          dg1A/dsigma_A = -|x_Q'| cos a + phi' d_p
        dg2A/ds_OA = tan a - a_s d_c      dg2A/dsigma_A = -|x_Q'| sin a + phi' d_c
        dg1A/deps = -a_eps d_p            dg2A/deps = b_eps - a_eps d_c
        dg1A/dr_O = e_C                   dg2A/dr_O = -e_C_perp
    end B, d_B = r_I - x_Q(sigma_B):
        dg1B/ds_OB = 1 + a_s d_p          dg1B/dsigma_B = -|x_Q'| cos a - phi' d_p
        dg2B/ds_OB = -tan a - a_s d_c     dg2B/dsigma_B = |x_Q'| sin a + phi' d_c
        dg1B/deps = a_eps d_p - l0        dg2B/deps = -a_eps d_c - b_eps
        dg1B/dr_I = e_C                   dg2B/dr_I = e_C_perp
    and s_OB enters through the chain rule with the sensitivities of the module docstring.
    """
    s_oa, sig_a, sig_b, q = (float(v) for v in z)
    ds = drive.evaluate(p, q)
    method = wrap_mod.choose(method, surface)
    if method in wrap_mod.SETTINGS:
        g, G_z, G_p, w = fast.constraints(surface, profile, s_oa, sig_a, sig_b, ds,
                                          wrap_mod.SETTINGS[method])
        return Evaluation(g, G_z, G_p, w, ds.eps, ds)
    w = wrap_mod.integrate(surface, profile, sig_a, sig_b, s_oa, ds.eps, method)
    g, G_z, G_p = kernel.constraint_system(w.kernel_args, s_oa, profile.l0, ds.kernel_args)
    return Evaluation(g, G_z, G_p, w, ds.eps, ds)

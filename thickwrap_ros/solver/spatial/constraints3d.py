"""
The six end conditions of the wrapped strand in 3-D and their derivatives.

Unknowns z = (s_OA, sigma_A, sigma_B, eps, z5, z6): the thesis' four (Eq. 6.33-6.36, the
humerus drive's strain as the fourth, ``solver.drives.HumerusDrive``) and the geodesic's two
out-of-plane parameters, (w_A, T = tan(beta)) on a cylinder (axial start and pitch) and the
rotation (q1, q2) of the great-circle plane on a sphere (``geometry``). With the strand frame
(e_C, e_C_perp, e_3) of ``geometry.end_frame``:

    g1A = s_OA - (Q_A - O) . e_C(A)              g1B = (I - Q_B) . e_C(B) + s_OB - l0 (1 + eps)
    g2A = b(s_OA) + (Q_A - O) . e_C_perp(A)      g2B = (I - Q_B) . e_C_perp(B) - b(s_OB)
    g3A = (Q_A - O) . e_3(A)                     g3B = (I - Q_B) . e_3(B)

g1, g2 are Eq. (6.33)-(6.36); g3 = 0 keeps each free line in the plane of e_C and e_C_perp
(the osculating plane of the geodesic where tau_g = 0), the condition e . b = 0 of Scholz et
al. (2015). Together: O = P_A - s_OA e_C(A) and I = P_B + (l - s_OB) e_C(B).

Each end depends on its own variables v = (sigma, s, eps, x4, x5) (``geometry.end_frame``):

    dg1A/dv = [v = s] - dQ^T e_C - de_C^T d_A       dg1B/dv = -dQ^T e_C + de_C^T d_B + [v = s]
                                                              - l0 [v = eps]
    dg2A/dv = db + dQ^T e_C_perp + de_C_perp^T d_A  dg2B/dv = -dQ^T e_C_perp + de_C_perp^T d_B - db
    dg3A/dv = dQ^T e_3 + de_3^T d_A                 dg3B/dv = -dQ^T e_3 + de_3^T d_B

with d_A = Q_A - O, d_B = I - Q_B; v depends on z through the inner integration (``wrap3d``):
ds_OB/ds_OA = pull, ds_OB/dsigma_A = -f_A pull, ds_OB/dsigma_B = f_B, ds_OB/deps = kappa_eps,
ds_OB/dT = kappa_T, and on a cylinder w_B = w_A + T l_AB (dl/dsigma = |x'|). The driver enters
only through I: dg_B/dI = (e_C, e_C_perp, e_3)(B), so G_p = dg_B/dI . dI/dtheta.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import wrap3d
from .geometry import Chart, end_frame, EndFrame, EXTRUDED


class Evaluation3(NamedTuple):
    g: np.ndarray  # (6,) [g1A, g2A, g3A, g1B, g2B, g3B]
    G_z: np.ndarray  # (6, 6) dg/dz
    G_p: np.ndarray  # (6,) dg/dtheta
    wrap: wrap3d.Wrap3
    end_a: EndFrame
    end_b: EndFrame
    chart: Chart  # the chart the derivatives are taken in (q = 0 on a sphere)
    eps: float
    o: np.ndarray
    i: np.ndarray
    di: np.ndarray  # dI/dtheta


def ends_of(chart: Chart, profile, z, w: wrap3d.Wrap3) -> tuple[EndFrame, EndFrame]:
    """Return the end frames at A and B for unknowns z and the inner integration w."""
    s_oa, sa, sb, eps = (float(v) for v in z[:4])
    if chart.kind == EXTRUDED:
        w_a, T = float(z[4]), float(z[5])
        w_b = w_a + T * w.arc
    else:
        w_a = w_b = T = 0.0
    end_a = end_frame(chart, sa, w_a, T, profile.at(s_oa, eps))
    end_b = end_frame(chart, sb, w_b, T, profile.at(w.s_ob, eps))
    return end_a, end_b


def evaluate(chart: Chart, profile, drive, z, theta: float) -> Evaluation3:
    """Residual g, Jacobian G_z and driver derivative G_p at unknowns z and joint angle theta."""
    z = np.asarray(z, float)
    if chart.kind != EXTRUDED and (z[4] != 0.0 or z[5] != 0.0):
        chart = chart.turned(float(z[4]), float(z[5]))
        z = z.copy()
        z[4:] = 0.0
    s_oa, sa, sb, eps = (float(v) for v in z[:4])
    T = float(z[5]) if chart.kind == EXTRUDED else 0.0
    o, i, di = drive.ends(theta)
    w = wrap3d.integrate(chart, profile, sa, sb, s_oa, eps, T)
    end_a, end_b = ends_of(chart, profile, z, w)
    l0 = profile.l0
    g = np.empty(6)
    G_z = np.zeros((6, 6))
    G_p = np.zeros(6)

    # ---- end A, d_A = Q_A - O; v_A = (sigma_A, s_OA, eps, x4, x5)
    e = end_a
    d = e.Q - o
    g[0] = s_oa - d @ e.e_c
    g[1] = e.b + d @ e.e_p
    g[2] = d @ e.e_3
    dg = np.empty((3, 5))
    dg[0] = -(e.dQ.T @ e.e_c) - e.de_c.T @ d
    dg[0, 1] += 1.0
    dg[1] = e.db + e.dQ.T @ e.e_p + e.de_p.T @ d
    dg[2] = e.dQ.T @ e.e_3 + e.de_3.T @ d
    va = np.zeros((5, 6))
    va[0, 1] = va[1, 0] = va[2, 3] = 1.0
    if chart.kind == EXTRUDED:
        va[3, 5] = va[4, 4] = 1.0
    else:
        va[3, 4] = va[4, 5] = 1.0
    G_z[:3] = dg @ va

    # ---- end B, d_B = I - Q_B; v_B = (sigma_B, s_OB, eps, x4, x5)
    e = end_b
    d = i - e.Q
    g[3] = d @ e.e_c + w.s_ob - l0 * (1.0 + eps)
    g[4] = d @ e.e_p - e.b
    g[5] = d @ e.e_3
    dg[0] = -(e.dQ.T @ e.e_c) + e.de_c.T @ d
    dg[0, 1] += 1.0
    dg[0, 2] -= l0
    dg[1] = -(e.dQ.T @ e.e_p) + e.de_p.T @ d - e.db
    dg[2] = -(e.dQ.T @ e.e_3) + e.de_3.T @ d
    vb = np.zeros((5, 6))
    vb[0, 2] = vb[2, 3] = 1.0
    vb[1, :4] = (w.pull, -w.f_a * w.pull, w.f_b, w.kappa_eps)
    if chart.kind == EXTRUDED:
        vb[1, 5] = w.kappa_T
        vb[3, 5] = 1.0
        vb[4] = (0.0, -T * end_a.speed, T * end_b.speed, 0.0, 1.0, w.arc)
    else:
        vb[3, 4] = vb[4, 5] = 1.0
    G_z[3:] = dg @ vb
    G_p[3:] = (e.e_c @ di, e.e_p @ di, e.e_3 @ di)
    return Evaluation3(g, G_z, G_p, w, end_a, end_b, chart, eps, o, i, di)

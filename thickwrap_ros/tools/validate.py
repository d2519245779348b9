"""
The thesis' published numbers and closed forms, computed side by side with ours.

``rows()`` returns one row per reproduced number: what it is, the reference value, our
value and the difference. The reference is the thesis' (``source`` 'thesis': printed, or
its closed form evaluated), a target of ours (``source`` 'target': a self-consistency
bound such as integration against iteration, where the thesis prints its own accuracy),
or an identity (``source`` 'identity': the closed form is exact by construction, as
Eq. 3.68 on a circle, where rho' = 0 makes the integrand vanish). ``DEPARTURES`` lists
where the implementation departs from the printed text, and why.

``rows(points=N)`` (``validate --outline-points N``) runs the same checks with every ellipse
and circle given as N points of it, fitted by ``solver.outline`` (no smoothing).
"""

from __future__ import annotations

import json
import math
import sys
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipeinc

from ..solver import beads, outer, wrap
from ..solver.drives import StrainDrive
from ..solver.outline import Outline
from ..solver.pose import Model
from ..solver.surface import Ellipse, Surface
from ..solver.thickness import cone, curved_parabola


THESIS, TARGET, IDENTITY = 'thesis', 'target', 'identity'


class Row(NamedTuple):
    item: str
    reference: float
    ours: float
    tolerance: float  # how far apart the two may be (printed digits or integration error)
    source: str = THESIS  # where the reference comes from: THESIS, TARGET or IDENTITY

    @property
    def difference(self) -> float:
        return float(self.ours) - float(self.reference)

    @property
    def ok(self) -> bool:
        return bool(abs(self.difference) <= self.tolerance)


DEPARTURES = [
    'Eq. (3.11): d e_n/d sigma = (1/rho)(-a1 sin, a2 cos); the print swaps a1 and a2.',
    'Eq. (3.45): the contact-point scaling is rho_{i+1}(rho_i + r_i)/(rho_i(rho_{i+1} + '
    'r_{i+1})); '
    'the print has it inverted.',
    'Eq. (3.59): d rho/d sigma = 3 (a1^2 - a2^2) sin cos lambda/(a1 a2); the printed factor '
    '3/2 should be 3.',
    'Section 3.2.1: inscribed bead radius r = b0/cos(alpha) + s_bar sin(alpha), not tan(alpha).',
    'Section 3.3.4: the text says u_0/u_E; Table 3.1 lists u_E/u_0 (< 1, as rho falls from '
    'A to B).',
    'Sections 5.5 and 6.5: the printed start points of I are not on the eps = 0 solution; '
    'only their x (the slider line) is used, the slider coordinate is solved.',
    'Section 6.5: the text gives ds_O/deps = 1.0, Table 6.1 gives 5.0; the table value is used.',
    'Section 6.5: with b = 0 at O and b_E = 3.5265 at I (Eq. 5.84, s measured from O) and I on '
    'the vertical line x = -4.99, the free segment B -> I shortens as eps falls and vanishes '
    'at eps = 0.16608 (root of s_BI, validation.scenario_6_5_free_end_limit): below it the wrap '
    'would reach past the end of the muscle, so the comparison of Table 6.1 runs over eps '
    'in [0.2, 1] instead of [0, 1].',
    'Eq. (6.50): kappa_eps is integrated as the partial ds_OB/deps at fixed (s_OA, sigma_A); '
    'the chain-rule terms of Eq. (6.50) enter through the constraint Jacobian instead.',
]

#: Table 3.1: N, Delta s_bar, Bead A, Bead B, continuous (printed).
TABLE_3_1 = [
    (8, 29.231, 0.45413, 0.45413, 0.45108),
    (16, 13.67694, 0.45174, 0.45174, 0.45108),
    (32, 6.62157, 0.45124, 0.45123, 0.45108),
    (64, 3.258655, 0.45112, 0.45112, 0.45108),
    (128, 1.616548, 0.45109, 0.45109, 0.45108),
    (256, 0.80511, 0.45109, 0.45108, 0.45108),
]
TABLE_3_1_SURFACE = Ellipse(100.0, 50.0)
TABLE_3_1_B0 = 5.0
TABLE_3_1_ALPHA = math.radians(20.0)
PRINTED = 0.5e-5  # half a unit in the fifth printed digit


def ellipse_points(a1: float, a2: float, n: int, sampling: str = 'parameter') -> np.ndarray:
    """
    Return n points of the ellipse (a1 cos t, a2 sin t), (n, 2), counter-clockwise from t = 0.

    ``sampling``: at equal steps of t (``parameter``: one harmonic of the outline's series)
    or at equal arc lengths (``arc``, as a tracing gives; the arc from t = 0 is
    a2 E(t | 1 - a1^2 / a2^2), and each t is found by ``brentq`` to 1e-15).
    """
    if sampling == 'parameter':
        t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    elif sampling == 'arc':
        m = 1.0 - (a1 / a2) ** 2

        def arc(t):
            return a2 * ellipeinc(t, m)

        total = arc(2.0 * math.pi)
        t = np.array([0.0] + [brentq(lambda t, s=total * i / n: arc(t) - s, 0.0,
                                     2.0 * math.pi, xtol=1e-15) for i in range(1, n)])
    else:
        raise ValueError(f"sampling must be 'parameter' or 'arc', got {sampling!r}")
    return np.c_[a1 * np.cos(t), a2 * np.sin(t)]


def surface(a1: float, a2: float, points: int | None = None) -> Surface:
    """Return the ellipse (a circle when a1 = a2), or an outline of that many points of it."""
    if points is None:
        return Ellipse(a1, a2)
    return Outline(ellipse_points(a1, a2, points), smoothing=0.0)


def table_3_1(n: int, spacing: float, points: int | None = None) -> tuple[float, float, float]:
    """
    Bead A, bead B and continuous transmission u_E'/u_0' for one row of Table 3.1.

    The chain starts at the vertical apex (sigma = pi/2) and runs counter-clockwise; the
    continuous strand is integrated over the chain's own end points with b = b0 at the start.
    """
    surf = surface(TABLE_3_1_SURFACE.a1, TABLE_3_1_SURFACE.a2, points)
    radii = beads.cone_radii(TABLE_3_1_B0, TABLE_3_1_ALPHA, n, spacing)
    sig = beads.chain(surf, radii, math.pi / 2, spacing)
    a = beads.transmission_shift(surf, radii, math.pi / 2, spacing)
    b = beads.transmission_pairwise(surf, radii, sig)
    prof = cone(TABLE_3_1_B0, math.tan(TABLE_3_1_ALPHA), 1.0e4)
    w = wrap.integrate(surf, prof, sig[0], sig[-1], 0.0, 0.0)
    return a, b, math.exp(w.kappa_v)


def log_spiral(R: float, alpha: float, phi: float,
               points: int | None = None) -> tuple[float, float]:
    """Eq. (3.31) closed form and our integrated s(phi) for a cone b = s tan(alpha) on a circle."""
    prof = cone(0.0, math.tan(alpha), 1.0e6)
    w = wrap.integrate(surface(R, R, points), prof, 0.0, phi, 0.0, 0.0, wrap.REFERENCE, math.inf)
    closed = R * math.cos(alpha) ** 2 / math.sin(alpha) * (math.exp(math.tan(alpha) * phi) - 1.0)
    return closed, w.s_ob


def kink_angle(surface, profile, sigma_a: float, sigma_b: float, h: float = 1e-5):
    """Kink angle beta at B from our wrapped centerline, and Eq. (3.39) at the same point."""

    def point(sg):
        s = wrap.integrate(surface, profile, sigma_a, sg, 0.0, 0.0, wrap.REFERENCE, math.inf).s_ob
        fr, p = surface.frame(sg), profile.at(s, 0.0)
        return (
            np.array(
                [
                    fr.x + p.b * (p.cos_a * fr.nx - p.sin_a * fr.tx),
                    fr.y + p.b * (p.cos_a * fr.ny - p.sin_a * fr.ty),
                ]
            ),
            fr,
            p,
        )

    d = (point(sigma_b + h)[0] - point(sigma_b - h)[0]) / (2 * h)
    _, fr, p = point(sigma_b)
    e_c = np.array([p.cos_a * fr.tx + p.sin_a * fr.nx, p.cos_a * fr.ty + p.sin_a * fr.ny])
    e_p = np.array([p.cos_a * fr.nx - p.sin_a * fr.tx, p.cos_a * fr.ny - p.sin_a * fr.ty])
    ours = math.atan2(d @ e_p, d @ e_c)
    closed = math.atan(p.b * p.tan_a / (fr.rho * p.cos_a + p.b))  # Eq. (3.39)
    return closed, ours


def scenario_5_5(points: int | None = None) -> Model:
    """Section 5.5: curved muscle (5.84, 5.88) on the 4.2 x 3.0 ellipse, O fixed, I on a slider."""
    return Model(
        surface(4.2, 3.0, points),
        curved_parabola(1.058, 0.65, 15.0, 0.5),
        StrainDrive(o0=(4.66, 3.91), i0=(-4.99, -3.65), i_dir=(0.0, 1.0)),
    )


#: Start of the section 6.5 comparison: above the strain at which B -> I vanishes (0.166).
SCENARIO_6_5_EPS0 = 0.2


def scenario_6_5(points: int | None = None) -> Model:
    """Section 6.5: as 5.5 with l0 = 20, b_E0 = 3.5265; O on a horizontal slider, ds_O/deps = 5."""
    return Model(
        surface(4.2, 3.0, points),
        curved_parabola(3.5265, 0.65, 20.0, 0.5),
        StrainDrive(
            o0=(4.66, 3.91), i0=(-4.99, -6.71), i_dir=(0.0, 1.0), o_dir=(1.0, 0.0), rate_o=5.0
        ),
    )


#: Where ``scenario_6_5_free_end_limit`` stops short of s_BI = 0, relative to s_BI(eps_start).
FREE_END_LAST_GAP = 1e-12


def scenario_6_5_free_end_limit(eps_start: float = SCENARIO_6_5_EPS0, steps: int = 8) -> tuple:
    """
    Strain at which the free segment B -> I of section 6.5 vanishes: the root of s_BI(eps).

    s_BI = l0 (1 + eps) - s_OB falls steeply as eps approaches the root (about 200 per unit
    strain) and the model has no solution below it, so the root is found with s_BI as the
    driver: Newton on the four constraints (Eq. 6.33-6.36) together with s_BI = t, unknowns
    (s_OA, sigma_A, sigma_B, q, eps), continued in t from s_BI(eps_start) down in geometric
    steps. The extra row of the Jacobian is ds_BI/dz = -ds_OB/dz (the sensitivities of
    ``constraints.py``) and ds_BI/deps = l0 - kappa_eps. The last target is
    ``FREE_END_LAST_GAP`` s_BI(eps_start), not 0: at s_BI = 0 the wrapped centerline ends
    exactly at the muscle's end, and the last bit of rounding would decide whether the
    inner integration leaves the muscle. eps there differs from the root by about
    t / (ds_BI/deps), some 1e-14. Returns (eps at the root, the pose there).
    """
    model = scenario_6_5()
    l0 = model.profile.l0
    pose = model.solve(eps_start)
    x = np.append(pose.z, pose.p)
    s_bi0 = pose.s_bi
    for k in range(1, steps + 1):
        t = s_bi0 * (FREE_END_LAST_GAP if k == steps else 10.0 ** (-k))
        for _ in range(model.max_iter):
            ev = model.evaluate(x[:4], x[4])
            w = ev.wrap
            res = np.append(ev.g, l0 * (1.0 + x[4]) - w.s_ob - t)
            if np.max(np.abs(res)) <= model.tol * l0:
                break
            jac = np.zeros((5, 5))
            jac[:4, :4] = ev.G_z
            jac[:4, 4] = ev.G_p
            jac[4, :4] = (-w.ds_ob_ds_oa, w.f_a * w.ds_ob_ds_oa, -w.f_b, 0.0)
            jac[4, 4] = l0 - w.kappa_eps
            x = x - np.linalg.solve(jac, res)
        else:
            raise ArithmeticError(f'no convergence at s_BI = {t:.3g}')
    eps = float(x[4])
    return eps, model.pose(eps, x[:4], model.evaluate(x[:4], eps))


def integration_vs_iteration(
    model: Model, eps_start: float = 0.0, eps_end: float = 1.0, d_eps: float = 0.01
) -> float:
    """
    Max difference over the unknowns at eps_end: outer integration (b) vs Newton steps (a).

    The iteration takes equidistant Newton steps of d_eps, as in Tables 5.1 and 6.1; the
    integration runs ``outer.integrate`` without projection.
    """
    start = model.solve(eps_start)
    path = outer.integrate(model, start, eps_end)
    steps = int(round((eps_end - eps_start) / d_eps))
    h = (eps_end - eps_start) / steps
    pose = start
    for k in range(1, steps + 1):
        pose = model.solve(eps_start + k * h, guess=pose.z + h * pose.z_dot_array())
    return float(np.max(np.abs(path.z[-1] - pose.z)))


def rows(points: int | None = None) -> list[Row]:
    """Return the checks; ``points``: every surface as that many points of it (module doc)."""
    out = []
    for n, spacing, a_pr, b_pr, c_pr in TABLE_3_1:
        a, b, c = table_3_1(n, spacing, points)
        out.append(Row(f'Table 3.1 N={n} continuous', c_pr, c, PRINTED))
        out.append(Row(f'Table 3.1 N={n} bead B', b_pr, b, PRINTED))
        # Method A is a one-sided difference (d sigma = 1e-4): allow one unit in the last digit.
        out.append(Row(f'Table 3.1 N={n} bead A', a_pr, a, PRINTED + 1e-5))
    R, al = 2.0, math.radians(20.0)
    for phi in (0.5, 2.0, 5.0):
        closed, ours = log_spiral(R, al, phi, points)
        out.append(
            Row(
                f'Eq. (3.31) log spiral s(phi={phi}), R={R}, alpha=20deg',
                closed,
                ours,
                1e-9 * closed,
            )
        )
        out.append(
            Row(
                f'Eq. (3.36) s_bar(phi={phi}) = s/cos^2(alpha) (Eq. 3.17)',
                R / math.sin(al) * (math.exp(math.tan(al) * phi) - 1.0),
                ours / math.cos(al) ** 2,
                1e-9 * closed,
            )
        )
    w = wrap.integrate(surface(R, R, points), cone(0.3, math.tan(al), 100.0), 0.2, 2.5, 0.0, 0.0)
    out.append(
        Row(
            "Eq. (3.68) transmission of a cone on a circle (rho' = 0: identity)",
            1.0,
            math.exp(w.kappa_v),
            1e-12,
            IDENTITY,
        )
    )
    surf, rconst = surface(4.2, 3.0, points), 0.7
    s0, s1 = 0.3, 2.4
    w = wrap.integrate(surf, cone(rconst, 0.0, 100.0), s0, s1, 0.0, 0.0)
    r0, r1 = surf.frame(s0).rho, surf.frame(s1).rho
    out.append(
        Row(
            'Eq. (3.62) transmission of constant thickness on an ellipse',
            (r0 + rconst) * r1 / (r0 * (r1 + rconst)),
            math.exp(w.kappa_v),
            1e-10,
        )
    )
    closed, ours = kink_angle(surface(R, R, points), cone(0.5, math.tan(al), 1e6), 0.0, 1.5)
    out.append(Row('Eq. (3.39) kink angle beta [rad], cone on circle', closed, ours, 1e-7))
    closed, ours = kink_angle(surface(4.2, 3.0, points), cone(0.5, math.tan(al), 1e6), 0.4, 2.0)
    out.append(Row('Eq. (3.39) kink angle beta [rad], cone on ellipse', closed, ours, 1e-7))
    _, beta_far = kink_angle(surface(R, R, points), cone(0.5, math.tan(al), 1e12), 0.0, 60.0)
    out.append(
        Row('Eq. (3.42) kink angle limit beta -> alpha [rad] (phi = 60)', al, beta_far, 1e-6)
    )
    out.append(
        Row(
            'Table 5.1 integration vs iteration at eps = 1 (ours <= 1e-8)',
            0.0,
            integration_vs_iteration(scenario_5_5(points)),
            1e-8,
            TARGET,
        )
    )
    out.append(
        Row(
            f'Table 6.1 integration vs iteration, eps {SCENARIO_6_5_EPS0} -> 1 (ours <= 1e-8)',
            0.0,
            integration_vs_iteration(scenario_6_5(points), SCENARIO_6_5_EPS0),
            1e-8,
            TARGET,
        )
    )
    return out


def cmd_validate(args) -> int:
    table = rows(args.outline_points)
    if args.json:
        json.dump(
            {
                'rows': [
                    {
                        'item': r.item,
                        'reference': float(r.reference),
                        'source': r.source,
                        'ours': float(r.ours),
                        'difference': r.difference,
                        'tolerance': r.tolerance,
                        'ok': r.ok,
                    }
                    for r in table
                ],
                'departures': DEPARTURES,
            },
            sys.stdout,
            indent=1,
        )
        sys.stdout.write('\n')
    else:
        print(
            f'{"item":72s} {"reference":>14s} {"source":>8s} {"ours":>14s} {"difference":>11s}  ok'
        )
        for r in table:
            print(
                f'{r.item:72s} {r.reference:14.8g} {r.source:>8s} {r.ours:14.8g} '
                f'{r.difference:11.2e}  {"yes" if r.ok else "NO"}'
            )
        print(
            '\nreference: thesis = printed in the thesis or its closed form; target = our own '
            'bound (self-consistency); identity = exact by construction.'
        )
        print('\nDepartures from the printed text:')
        for d in DEPARTURES:
            print(f'  - {d}')
    return 0 if all(r.ok for r in table) else 1


def add_parser(sub) -> None:
    """Register ``validate`` on the command line's subparsers."""
    vp = sub.add_parser('validate', help='thesis numbers next to ours')
    vp.add_argument('--json', action='store_true')
    vp.add_argument('--outline-points', type=int, default=None, metavar='N',
                    help='give every ellipse and circle as N points of it (an outline)')
    vp.set_defaults(func=cmd_validate)

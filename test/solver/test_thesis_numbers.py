"""Table 3.1, the closed forms of Chapter 3 and Tables 5.1/6.1 (see also `validate`)."""

import math

import pytest

from thickwrap_ros.solver import wrap
from thickwrap_ros.solver.pose import SolveError
from thickwrap_ros.solver.surface import circle, Ellipse
from thickwrap_ros.solver.thickness import cone
from thickwrap_ros.tools import validate as v


@pytest.mark.parametrize('n,spacing,bead_a,bead_b,cont', v.TABLE_3_1)
def test_table_3_1(n, spacing, bead_a, bead_b, cont):
    a, b, c = v.table_3_1(n, spacing)
    assert round(c, 5) == cont  # continuous: all printed digits
    assert round(b, 5) == bead_b  # bead B: all printed digits
    assert abs(a - bead_a) <= 1.5e-5  # bead A: one-sided difference bias


def test_bead_methods_converge_to_continuous():
    diffs = []
    for n, spacing, *_ in v.TABLE_3_1:
        a, b, c = v.table_3_1(n, spacing)
        diffs.append(abs(b - c))
    assert all(d1 < d0 for d0, d1 in zip(diffs[:3], diffs[1:4]))
    assert diffs[-1] < 1e-5


@pytest.mark.parametrize('phi', [0.3, 1.5, 4.0])
def test_log_spiral(phi):
    closed, ours = v.log_spiral(3.0, math.radians(25), phi)
    assert ours == pytest.approx(closed, rel=1e-9)


def test_cone_on_circle_transmits_one():
    w = wrap.integrate(circle(1.5), cone(0.2, 0.5, 50.0), 0.3, 3.0, 0.0, 0.0)
    assert math.exp(w.kappa_v) == pytest.approx(1.0, abs=1e-13)


@pytest.mark.parametrize('r', [0.1, 0.7, 2.0])
def test_constant_thickness_closed_form(r):
    e = Ellipse(4.2, 3.0)
    w = wrap.integrate(e, cone(r, 0.0, 100.0), 0.2, 2.9, 0.0, 0.0)
    r0, r1 = e.frame(0.2).rho, e.frame(2.9).rho
    assert math.exp(w.kappa_v) == pytest.approx((r0 + r) * r1 / (r0 * (r1 + r)), rel=1e-10)


def test_pull_transmission_matches_eq_6_44_and_finite_differences():
    e = Ellipse(4.2, 3.0)
    prof = cone(0.3, 0.2, 30.0)
    h = 1e-6
    w = wrap.integrate(e, prof, 0.4, 2.2, 1.0, 0.0)
    wp = wrap.integrate(e, prof, 0.4, 2.2, 1.0 + h, 0.0)
    wm = wrap.integrate(e, prof, 0.4, 2.2, 1.0 - h, 0.0)
    assert (wp.s_ob - wm.s_ob) / (2 * h) == pytest.approx(w.ds_ob_ds_oa, rel=1e-6)
    wp = wrap.integrate(e, prof, 0.4, 2.2, 1.0, h)
    wm = wrap.integrate(e, prof, 0.4, 2.2, 1.0, -h)
    assert (wp.s_ob - wm.s_ob) / (2 * h) == pytest.approx(w.kappa_eps, rel=1e-6)


@pytest.mark.parametrize('surf,sb', [(circle(2.0), 1.5), (Ellipse(4.2, 3.0), 2.0)])
def test_kink_angle(surf, sb):
    closed, ours = v.kink_angle(surf, cone(0.5, math.tan(math.radians(20)), 1e6), 0.3, sb)
    assert ours == pytest.approx(closed, abs=1e-7)
    assert ours > 0


def test_kink_angle_limit():
    al = math.radians(20)
    betas = [
        v.kink_angle(circle(2.0), cone(0.5, math.tan(al), 1e12), 0.0, phi)[1]
        for phi in (5.0, 20.0, 60.0)
    ]
    assert betas[0] < betas[1] < betas[2] <= al + 1e-12
    assert betas[2] == pytest.approx(al, abs=1e-6)


def test_section_5_5_integration_agrees_with_iteration():
    assert v.integration_vs_iteration(v.scenario_5_5()) <= 1e-8


def test_section_6_5_integration_agrees_with_iteration():
    assert v.integration_vs_iteration(v.scenario_6_5(), v.SCENARIO_6_5_EPS0) <= 1e-8


def test_section_6_5_free_segment_vanishes_near_eps_0_166():
    eps0, pose = v.scenario_6_5_free_end_limit()
    assert eps0 == pytest.approx(0.166, abs=5e-4)
    assert abs(pose.s_bi) <= 1e-10 * pose.length and pose.residual <= 1e-10
    assert v.SCENARIO_6_5_EPS0 > eps0  # the comparison starts where B -> I exists
    model = v.scenario_6_5()
    # just above the root an ordinary position-level solve has a short, positive B -> I,
    # and s_BI grows with eps
    above = [model.solve(eps0 + d, guess=pose.z) for d in (1e-4, 1e-3)]
    assert 0.0 < above[0].s_bi < above[1].s_bi < 0.5
    # below it there is no solution with a free end, not even from the thin string
    with pytest.raises(SolveError):
        model.solve(eps0 - 1e-3)


def test_bead_methods_a_and_b_agree_as_spacing_shrinks():
    surf = v.TABLE_3_1_SURFACE
    diffs = []
    for n in (16, 64, 256):
        spacing = 29.231 * 7 / (n - 1)
        radii = v.beads.cone_radii(v.TABLE_3_1_B0, v.TABLE_3_1_ALPHA, n, spacing)
        sig = v.beads.chain(surf, radii, math.pi / 2, spacing)
        a = v.beads.transmission_shift(surf, radii, math.pi / 2, spacing, d_sigma=1e-6)
        b = v.beads.transmission_pairwise(surf, radii, sig)
        diffs.append(abs(a - b))
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[2] < 1e-6

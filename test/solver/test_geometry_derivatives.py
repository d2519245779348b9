"""Surface and profile derivatives against central finite differences."""

import math

import pytest

from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import cone, curved_parabola, deltoid_parabola

H = 1e-6


@pytest.mark.parametrize('sigma', [0.1, 0.9, 1.7, 2.6, 4.0, 5.5])
def test_ellipse_frame_matches_finite_differences(sigma):
    e = Ellipse(4.2, 3.0)
    f, fp, fm = e.frame(sigma), e.frame(sigma + H), e.frame(sigma - H)
    dx = ((fp.x - fm.x) / (2 * H), (fp.y - fm.y) / (2 * H))
    assert math.hypot(*dx) == pytest.approx(f.speed, rel=1e-8)
    assert (dx[0] / f.speed, dx[1] / f.speed) == pytest.approx((f.tx, f.ty), rel=1e-7, abs=1e-9)
    # outward normal: tangent turned clockwise, pointing away from the centre
    assert (f.nx, f.ny) == pytest.approx((f.ty, -f.tx), abs=1e-15)
    assert f.nx * f.x + f.ny * f.y > 0
    # d e_n / d sigma = dphi/dsigma e_t (corrected Eq. 3.11)
    dn = ((fp.nx - fm.nx) / (2 * H), (fp.ny - fm.ny) / (2 * H))
    assert dn == pytest.approx((f.dphi * f.tx, f.dphi * f.ty), rel=1e-7, abs=1e-9)
    # rho = speed / dphi, and d rho/d sigma (corrected Eq. 3.59)
    assert f.rho == pytest.approx(f.speed / f.dphi, rel=1e-12)
    assert (fp.rho - fm.rho) / (2 * H) == pytest.approx(f.drho, rel=1e-6, abs=1e-8)


def test_circle_has_constant_curvature():
    c = Ellipse(2.0, 2.0)
    for s in (0.0, 1.0, 3.0):
        f = c.frame(s)
        assert f.rho == pytest.approx(2.0) and f.drho == pytest.approx(0.0, abs=1e-15)


def test_tangent_sigma_gives_tangent_lines():
    e = Ellipse(4.2, 3.0)
    for pt, leaving in (((1.22, 3.04), False), ((-6.0, -9.0), True), ((5.0, 4.0), False)):
        s = e.tangent_sigma(*pt, leaving=leaving)
        f = e.frame(s)
        d = (f.x - pt[0], f.y - pt[1])
        assert d[0] * f.nx + d[1] * f.ny == pytest.approx(0.0, abs=1e-12)
        # direction of travel: O -> A continues along +e_t; B -> I leaves along +e_t
        sign = 1 if not leaving else -1
        assert sign * (d[0] * f.tx + d[1] * f.ty) > 0


PROFILES = [
    cone(0.3, math.tan(math.radians(15)), 10.0),
    curved_parabola(1.058, 0.65, 15.0, 0.5),
    curved_parabola(3.5265, 0.65, 20.0, 0.3),
    deltoid_parabola(0.0, 3.0, 16.0, 0.5),
    deltoid_parabola(0.2, 0.9, 5.0, 0.25),
]


@pytest.mark.parametrize('prof', PROFILES)
@pytest.mark.parametrize('s,eps', [(0.7, 0.0), (4.0, 0.2), (7.5, 0.4), (2.0, -0.1)])
def test_profile_derivatives_match_finite_differences(prof, s, eps):
    p = prof.at(s, eps)
    ps, ms = prof.at(s + H, eps), prof.at(s - H, eps)
    pe, me = prof.at(s, eps + H), prof.at(s, eps - H)
    alpha = lambda q: math.atan(q.tan_a)  # noqa: E731
    assert (ps.b - ms.b) / (2 * H) == pytest.approx(p.tan_a, rel=1e-7, abs=1e-9)
    assert (alpha(ps) - alpha(ms)) / (2 * H) == pytest.approx(p.a_s, rel=1e-6, abs=1e-9)
    assert (ps.a_s - ms.a_s) / (2 * H) == pytest.approx(p.a_ss, rel=1e-6, abs=1e-9)
    assert (pe.b - me.b) / (2 * H) == pytest.approx(p.b_e, rel=1e-7, abs=1e-9)
    assert (alpha(pe) - alpha(me)) / (2 * H) == pytest.approx(p.a_e, rel=1e-6, abs=1e-9)
    assert (pe.a_s - me.a_s) / (2 * H) == pytest.approx(p.a_se, rel=1e-6, abs=1e-9)


def test_stretch_models_follow_the_thesis():
    # Eq. (5.2): the cone's tan(alpha) falls as 1/(1+eps), b at s = 0 unchanged
    c = cone(0.0, 0.4, 10.0)
    assert c.at(3.0, 0.5).tan_a == pytest.approx(0.4 / 1.5)
    # Eq. (5.88): b_E(eps) = b_E0 (1 - 2 nu eps/(1+eps)) at the end s = l
    p = curved_parabola(1.0, 0.65, 15.0, 0.5)
    eps = 0.6
    assert p.at(15.0 * (1 + eps), eps).b == pytest.approx(1.0 - 2 * 0.5 * eps / (1 + eps))
    # Eq. (6.55): b^(s^) = (1 - nu eps) b(s^/(1+eps)); mid-thickness of the deltoid
    d = deltoid_parabola(0.0, 3.0, 16.0, 0.5)
    assert d.at(8.0 * 1.4, 0.4).b == pytest.approx(3.0 * (1 - 0.5 * 0.4))
    assert d.at(0.0, 0.3).b == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(
    'kwargs,match',
    [
        ({'b0': -0.1, 'bmax': 3.0, 'l0': 16.0, 'nu': 0.5}, 'thickness'),
        ({'b0': 0.0, 'bmax': 3.0, 'l0': 16.0, 'nu': 0.7}, 'nu'),
        ({'b0': 0.0, 'bmax': 3.0, 'l0': -1.0, 'nu': 0.5}, 'l0'),
    ],
)
def test_bad_profiles_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        deltoid_parabola(**kwargs)


def test_bad_ellipse_is_refused():
    with pytest.raises(ValueError, match='a1'):
        Ellipse(0.0, 1.0)

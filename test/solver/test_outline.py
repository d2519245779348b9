"""The outline surface: its fit against the analytic ellipse and circle, and its refusals."""

import math

import numpy as np
import pytest

from thickwrap_ros.solver import outline as ol
from thickwrap_ros.solver.outline import Outline, OutlineError
from thickwrap_ros.solver.surface import Ellipse

A1, A2 = 0.028416024388183508, 0.01947547661162372  # the shoulder preset's head


def ellipse_points(n, a1=A1, a2=A2, phase=0.1):
    t = phase + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[a1 * np.cos(t), a2 * np.sin(t)]


def noisy(points, sd, seed):
    """
    Move each point along the outward normal of its ellipse by N(0, sd).

    A segmentation's error lies across the boundary, not along it.
    """
    rng = np.random.default_rng(seed)
    n = points / np.array([A1**2, A2**2])
    n /= np.hypot(n[:, 0], n[:, 1])[:, None]
    return points + rng.normal(scale=sd, size=(len(points), 1)) * n


def bumpy_points(n):
    """Return n points of a convex head that is no ellipse (harmonics 1 to 4)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[A1 * np.cos(t) + 0.0015 * np.cos(3 * t),
                 A2 * np.sin(t) + 0.001 * np.sin(2 * t) + 0.0008 * np.cos(4 * t)]


def frame_errors(out, ref, samples=200):
    """Largest errors of the outline's frames against the analytic surface at the same point."""
    err = {'x': 0.0, 't': 0.0, 'rho': 0.0, 'drho': 0.0}
    for s in np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False):
        fr = out.frame(s)
        d, se = ref.closest(fr.x, fr.y)
        fe = ref.frame(se)
        err['x'] = max(err['x'], abs(d))
        err['t'] = max(err['t'], math.hypot(fr.tx - fe.tx, fr.ty - fe.ty))
        err['rho'] = max(err['rho'], abs(fr.rho - fe.rho) / fe.rho)
        # drho/d(arc) is free of the parametrisation: compare it in units of the curve
        err['drho'] = max(err['drho'], abs(fr.drho / fr.speed - fe.drho / fe.speed))
    return err


@pytest.mark.parametrize('n,tol', [(32, 2e-8), (64, 5e-10), (256, 1e-13)])
def test_interpolated_ellipse_lies_on_the_ellipse(n, tol):
    e = Ellipse(A1, A2)
    out = Outline(ellipse_points(n), smoothing=0.0)
    err = frame_errors(out, e)
    print(n, err)
    assert err['x'] < tol * A1
    assert err['t'] < 1e-6 * (32 / n) ** 5  # the tangent converges one order slower
    assert out.fitted.rms < 1e-12 * A1  # zero smoothing interpolates
    if n == 256:
        assert err['rho'] < 1e-6
        assert err['drho'] < 1e-4
    assert out.fitted.perimeter == pytest.approx(_ellipse_perimeter(A1, A2), rel=10 * tol)


def _ellipse_perimeter(a1, a2):
    x, w = np.polynomial.legendre.leggauss(200)
    t = np.pi * (x + 1.0)
    return float(np.pi * np.sum(w * np.hypot(a1 * np.sin(t), a2 * np.cos(t))))


def test_circle_points_give_the_circle():
    r = 0.02
    out = Outline(ellipse_points(64, r, r), smoothing=0.0)
    for s in np.linspace(0.0, 2.0 * np.pi, 37):
        fr = out.frame(s)
        assert math.hypot(fr.x, fr.y) == pytest.approx(r, rel=1e-9)
        assert fr.rho == pytest.approx(r, rel=1e-5)
        assert fr.speed / fr.rho == pytest.approx(fr.dphi, rel=1e-12)
        assert (fr.nx, fr.ny) == pytest.approx((fr.x / r, fr.y / r), abs=1e-8)


@pytest.mark.parametrize('sigma', [0.0, 0.7, 2.0, 3.9, 6.2, -1.0, 7.5])
def test_frame_matches_finite_differences(sigma):
    out = Outline(bumpy_points(90), smoothing=0.0)
    assert out.fitted.harmonics == 4
    h = 1e-5

    def at(s):
        return out.frame(s)

    f, fp, fm = at(sigma), at(sigma + h), at(sigma - h)
    assert f.speed == pytest.approx(math.hypot(fp.x - fm.x, fp.y - fm.y) / (2 * h), rel=1e-8)
    assert (f.tx, f.ty) == pytest.approx(((fp.x - fm.x) / (2 * h * f.speed),
                                          (fp.y - fm.y) / (2 * h * f.speed)), abs=1e-8)
    assert (f.nx, f.ny) == pytest.approx((f.ty, -f.tx))
    dphi = (math.atan2(fp.ny, fp.nx) - math.atan2(fm.ny, fm.nx) + math.pi) % (2 * math.pi)
    assert f.dphi == pytest.approx((dphi - math.pi) / (2 * h), rel=1e-6)
    assert f.rho == pytest.approx(f.speed / f.dphi, rel=1e-12)
    assert f.drho == pytest.approx((fp.rho - fm.rho) / (2 * h), rel=1e-5, abs=1e-9)


def test_periodic_across_the_first_point():
    out = Outline(ellipse_points(40), smoothing=0.0)
    a, b = out.frame(-1e-9), out.frame(2.0 * math.pi - 1e-9)
    assert tuple(a) == pytest.approx(tuple(b), rel=1e-12, abs=1e-15)
    lo, hi = out.frame(-1e-7), out.frame(1e-7)
    for k in range(10):  # C3 across the seam: every field continuous
        assert lo[k] == pytest.approx(hi[k], rel=1e-5, abs=1e-9)


def test_noisy_points_default_smoothing():
    clean = ellipse_points(90)
    out = Outline(noisy(clean, 1e-3, 7))
    assert 0.5e-3 < out.fitted.rms < 1.6e-3  # about the noise it was told to expect
    e = Ellipse(A1, A2)
    dev = max(abs(e.closest(*p)[0]) for p in out.curve(360))
    print('largest distance of the smoothed curve from the ellipse [m]:', dev)
    assert dev < 1e-3
    with pytest.raises(OutlineError, match='not convex'):
        Outline(noisy(clean, 1e-3, 8), smoothing=0.0)


def test_contains_closest_and_tangents_match_the_ellipse():
    e = Ellipse(A1, A2)
    out = Outline(ellipse_points(256), smoothing=0.0)
    rng = np.random.default_rng(1)
    for x, y in rng.uniform(-0.06, 0.06, size=(60, 2)):
        d, s = out.closest(x, y)
        de, se = e.closest(x, y)
        assert d == pytest.approx(de, abs=1e-10)
        assert out.contains(x, y) == e.contains(x, y)
        fr = out.frame(s)
        fe = e.frame(se)
        assert (fr.x, fr.y) == pytest.approx((fe.x, fe.y), abs=1e-10)
        if not e.contains(x, y):
            for leaving in (False, True):
                a = out.frame(out.tangent_sigma(x, y, leaving))
                b = e.frame(e.tangent_sigma(x, y, leaving))
                assert (a.x, a.y) == pytest.approx((b.x, b.y), abs=1e-9)
    for p, q in [((0.05, 0.0), (0.0, 0.05)), ((0.03, -0.03), (0.03, 0.03)),
                 ((0.0285, -0.05), (0.0285, 0.05)), ((0.0284, -0.05), (0.0284, 0.05))]:
        assert out.segment_clears(p, q) == e.segment_clears(p, q)


def test_centre_and_scale_place_the_points():
    pts = ellipse_points(64, 1.0, 0.7)
    out = Outline(pts, smoothing=0.0, centre=(0.01, -0.02), scale=0.025)
    e = Ellipse(0.025, 0.0175)
    for s in np.linspace(0.0, 6.0, 13):
        fr = out.frame(s)
        assert e.closest(fr.x - 0.01, fr.y + 0.02)[0] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(OutlineError, match='scale'):
        Outline(pts, scale=0.0)


# ---- refusals, each with its reason


def test_refuses_too_few_points():
    with pytest.raises(OutlineError, match='15 points; at least 16'):
        Outline(ellipse_points(15), smoothing=0.0)
    Outline(ellipse_points(16), smoothing=0.0)


def test_refuses_duplicate_points():
    pts = ellipse_points(40)
    pts[17] = pts[3]
    with pytest.raises(OutlineError, match='points 3 and 17 coincide'):
        Outline(pts, smoothing=0.0)
    closed = np.vstack([ellipse_points(40), ellipse_points(40)[:1]])
    with pytest.raises(OutlineError, match='points 0 and 40 coincide'):
        Outline(closed, smoothing=0.0)


def test_refuses_unordered_points():
    pts = ellipse_points(40)
    np.random.default_rng(2).shuffle(pts)
    with pytest.raises(OutlineError, match='out of order'):
        Outline(pts, smoothing=0.0)


def test_refuses_a_self_crossing_outline():
    pts = ellipse_points(40)
    pts[[10, 11]] = pts[[11, 10]]  # a small bow tie
    with pytest.raises(OutlineError, match='crosses itself: segment 9-10 meets segment 11-12'):
        Outline(pts, smoothing=0.0)
    t = 0.05 + np.linspace(0.0, 2.0 * np.pi, 60, endpoint=False)  # a figure eight
    eight = np.c_[0.03 * np.sin(t), 0.02 * np.sin(t) * np.cos(t)]
    with pytest.raises(OutlineError, match='crosses itself'):
        Outline(eight, smoothing=0.0)


def test_refuses_clockwise_points():
    with pytest.raises(OutlineError, match='clockwise'):
        Outline(ellipse_points(40)[::-1], smoothing=0.0)


def test_refuses_a_concave_outline_where_it_fails():
    t = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    r = 0.02 * (1.0 - 0.3 * np.cos(t) ** 8)  # a kidney, dented at 0 and 180 deg
    pts = np.c_[r * np.cos(t), r * np.sin(t)]
    with pytest.raises(OutlineError, match='not convex') as exc:
        Outline(pts, smoothing=0.0)
    deg = float(str(exc.value).split(' deg about')[0].rsplit(' ', 1)[1])
    assert min(abs(deg - 0.0), abs(deg - 180.0), abs(deg - 360.0)) < 12.0, str(exc.value)


def test_refuses_non_finite_and_malformed_points():
    pts = ellipse_points(20)
    pts[4, 1] = math.nan
    with pytest.raises(OutlineError, match='point 4 is not finite'):
        Outline(pts)
    with pytest.raises(OutlineError, match='pairs'):
        ol.check_points(np.zeros((20, 3)))
    with pytest.raises(OutlineError, match='smoothing'):
        Outline(ellipse_points(20), smoothing=-1.0)


def test_inside_point_has_no_tangent():
    out = Outline(ellipse_points(32), smoothing=0.0)
    with pytest.raises(ValueError, match='inside'):
        out.tangent_sigma(0.0, 0.0, False)

"""Position-level solves, their derivatives, the thin limit and the deltoid sweep."""

import math

import numpy as np
import pytest

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver import constraints, outer
from thickwrap_ros.solver.drives import CrankSliderDrive, HumerusDrive
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import cone, deltoid_parabola
from thickwrap_ros.solver.tracker import Tracker


@pytest.fixture(scope='module', params=['fast', 'reference'])
def deltoid(request):
    """Build the default deltoid, once per inner-integration path."""
    return load_muscles(thesis_config_path())[0].model(integrator=request.param)


def thin_string_length(a1, a2, o, i):
    """Two tangent lines plus the ellipse arc, by dense polyline quadrature."""
    e = Ellipse(a1, a2)
    sa = e.tangent_sigma(*o, leaving=False)
    sb = e.tangent_sigma(*i, leaving=True)
    while sb < sa:
        sb += 2 * math.pi
    t = np.linspace(sa, sb, 200001)
    pts = np.stack([a1 * np.cos(t), a2 * np.sin(t)], 1)
    arc = np.sum(np.hypot(*np.diff(pts, axis=0).T))
    return math.dist(o, pts[0]) + arc + math.dist(pts[-1], i)


@pytest.mark.parametrize('theta_deg', [0.0, 30.0, 75.0])
def test_thin_limit_is_the_classical_string(theta_deg):
    drive = HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125)
    m = Model(Ellipse(0.042, 0.030), deltoid_parabola(0.0, 0.0, 0.16, 0.5), drive)
    pose = m.solve(math.radians(theta_deg))
    ref = thin_string_length(0.042, 0.030, drive.o, drive.insertion(math.radians(theta_deg)))
    assert pose.length == pytest.approx(ref, rel=1e-9)
    # the wrapped centerline lies on the surface
    c = m.contour(pose)
    wrapped = c[0, 7:47]
    assert np.allclose(
        (wrapped[:, 0] / 0.042) ** 2 + (wrapped[:, 1] / 0.030) ** 2, 1.0, atol=1e-12
    )
    # and both moment arms coincide for a thin string
    smp = Tracker(m).update(math.radians(theta_deg))
    assert smp.moment_arm == pytest.approx(smp.line_of_action_moment_arm, rel=1e-9)


def fd_check(model, z, p, rel=1e-6):
    ev = constraints.evaluate(model.surface, model.profile, model.drive, z, p)
    for k in range(4):
        h = 1e-6 * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        gp = constraints.evaluate(model.surface, model.profile, model.drive, zp, p).g
        gm = constraints.evaluate(model.surface, model.profile, model.drive, zm, p).g
        np.testing.assert_allclose(
            ev.G_z[:, k], (gp - gm) / (2 * h), rtol=rel, atol=rel * np.abs(ev.G_z).max()
        )
    h = 1e-6
    gp = constraints.evaluate(model.surface, model.profile, model.drive, z, p + h).g
    gm = constraints.evaluate(model.surface, model.profile, model.drive, z, p - h).g
    np.testing.assert_allclose(
        ev.G_p, (gp - gm) / (2 * h), rtol=rel, atol=rel * np.abs(ev.G_p).max()
    )


def test_jacobians_match_finite_differences_deltoid(deltoid):
    pose = deltoid.solve(0.4)
    fd_check(deltoid, pose.z, 0.4)  # at the solution
    fd_check(deltoid, pose.z + np.array([1e-3, 0.05, -0.04, 0.02]), 0.4)  # and off it


def test_jacobians_match_finite_differences_other_drives():
    from thickwrap_ros.tools import validate as v

    m = v.scenario_6_5()
    pose = m.solve(0.5)
    fd_check(m, pose.z, 0.5)
    drive = CrankSliderDrive(centre=(1.0, 0.9), radius=0.4, i0=(-1.2, -0.6), strain=0.0)
    l0 = 1.05 * thin_string_length(1.0, 0.5, drive.evaluate(0.3, 0.0).o, drive.i0)
    crank = Model(Ellipse(1.0, 0.5), cone(0.02, 0.03, l0), drive)
    cp = crank.solve(0.3)
    fd_check(crank, cp.z, 0.3)


@pytest.mark.parametrize('theta', [0.0, 0.6, 1.3])
def test_moment_arm_is_minus_dl_dtheta(deltoid, theta):
    h = 1e-5
    pose = deltoid.solve(theta)
    lp = deltoid.solve(theta + h, guess=pose.z).length
    lm = deltoid.solve(theta - h, guess=pose.z).length
    assert -pose.dlength_dp == pytest.approx(-(lp - lm) / (2 * h), rel=1e-6)
    assert -pose.dlength_dp > 0  # shortening while abducting


def test_deltoid_sweep(deltoid):
    thetas = np.radians(np.linspace(0.0, 90.0, 46))
    tr = Tracker(deltoid)
    smp = [tr.update(t) for t in thetas]
    res = [s.pose.residual for s in smp]
    assert max(res) <= 1e-10
    length = np.array([s.pose.length for s in smp])
    assert np.all(np.diff(length) < 0)
    assert length[0] == pytest.approx(0.222, abs=2e-3) and length[-1] == pytest.approx(
        0.160, abs=1e-3
    )
    r = np.array([s.moment_arm for s in smp])
    # smooth: second differences small compared with first differences' scale
    d2 = np.abs(np.diff(r, 2))
    assert d2.max() < 0.05 * np.abs(np.diff(r)).max() + 1e-9
    # velocity-level integration against position-level solves
    path = outer.integrate(deltoid, smp[0].pose, thetas[-1], p_eval=thetas)
    z_iter = np.array([s.pose.z for s in smp])
    assert np.max(np.abs(path.z - z_iter)) <= 1e-8


def test_contour_is_consistent(deltoid):
    pose = deltoid.solve(0.5)
    c = deltoid.contour(pose)
    centre, outer_b, inner_b = c
    assert np.allclose(centre[0], pose.o) and np.allclose(centre[-1], pose.i, atol=1e-12)
    # the centerline is continuous: no step much longer than the average step
    steps = np.hypot(*np.diff(centre, axis=0).T)
    assert steps.max() < 4 * steps.mean()
    # the wrapped inner boundary lies on the ellipse; the outer one outside it
    e = deltoid.surface
    k = slice(8, 46)
    assert np.allclose((inner_b[k, 0] / e.a1) ** 2 + (inner_b[k, 1] / e.a2) ** 2, 1.0, atol=1e-12)
    assert np.all((outer_b[k, 0] / e.a1) ** 2 + (outer_b[k, 1] / e.a2) ** 2 > 1.0)
    # centerline midway between the boundaries
    assert np.allclose(centre, 0.5 * (outer_b + inner_b), atol=1e-15)


@pytest.mark.parametrize('method', ['fast', 'lean'])
def test_compiled_contour_is_the_interval_by_interval_integration(method):
    # wrap.wrapped_contour's one compiled call against the same fixed steps taken from
    # Python, one interval at a time, and the points of centerline_points; and against the
    # reference (scipy) path's contour
    from thickwrap_ros.solver import wrap

    m = load_muscles(thesis_config_path())[0].model(integrator=method)
    ref = load_muscles(thesis_config_path())[0].model(integrator='reference')
    for theta in (0.0, 0.6, 1.2):
        pose = m.solve(theta)
        n = 40
        sig = np.linspace(pose.sigma_a, pose.sigma_b, n)
        steps = max(1, math.ceil(wrap.fixed_step_count(pose.sigma_a, pose.sigma_b, method)
                                 / (n - 1)))
        s = [pose.s_oa]
        for k in range(n - 1):
            s.append(wrap.fixed_steps(m.surface, m.profile, sig[k], sig[k + 1], s[-1],
                                      pose.strain, steps, method)[0])
        by_hand = wrap.centerline_points(m.surface, m.profile, pose.sigma_a, pose.sigma_b,
                                         np.array(s), pose.strain)
        got = wrap.wrapped_contour(m.surface, m.profile, pose.sigma_a, pose.sigma_b, pose.s_oa,
                                   pose.strain, n, method)
        np.testing.assert_allclose(got[3, :, 0], s, rtol=0, atol=1e-15)
        np.testing.assert_allclose(got[:3], by_hand, rtol=0, atol=1e-15)
        np.testing.assert_allclose(m.contour(pose), ref.contour(ref.solve(theta)), rtol=0,
                                   atol=1e-9 * m.profile.l0)


def test_geometry_plot(deltoid, save_figure):
    """Draw the deltoid at three angles into $THICKWRAP_FIGURE_DIR (geometry_<path>.png)."""
    import os

    matplotlib = pytest.importorskip('matplotlib', reason='the figure needs matplotlib')

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 7))
    t = np.linspace(0, 2 * np.pi, 300)
    ax.plot(deltoid.surface.a1 * np.cos(t), deltoid.surface.a2 * np.sin(t), 'k-')
    for th, col in ((0.0, 'C0'), (0.8, 'C1'), (1.5, 'C2')):
        pose = deltoid.solve(th)
        c = deltoid.contour(pose)
        for k, ls in ((0, '-'), (1, ':'), (2, ':')):
            ax.plot(c[k, :, 0], c[k, :, 1], ls, color=col)
        j = deltoid.drive.j
        ax.plot([j[0], pose.i[0]], [j[1], pose.i[1]], '-', color=col, lw=3, alpha=0.4)
        # sign checks the picture makes visible: O top right, wrap over the top, I below J
        assert pose.o[0] > 0 and pose.o[1] > 0
        assert pose.sigma_a < math.pi / 2 + 0.1 < pose.sigma_b
        assert pose.i[1] < 0
    ax.set_aspect('equal')
    path = save_figure(fig, f'geometry_{deltoid.integrator}.png', dpi=80)
    plt.close(fig)
    assert os.path.getsize(path) > 1000

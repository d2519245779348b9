"""The humerus drive with an insertion offset: drive terms, Jacobians, moment arm, o = 0."""

import math

import numpy as np
import pytest

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver import constraints
from thickwrap_ros.solver.drives import DriveState, HumerusDrive, ZERO
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.tracker import line_of_action_moment_arm, Tracker

BASE = load_muscles(thesis_config_path())[0].model('fast')


def with_offset(offset, integrator='fast', rhythm=1.0):
    d = BASE.drive
    return Model(
        BASE.surface,
        BASE.profile,
        HumerusDrive(d.o, d.j, d.length_ji, offset, rhythm),
        integrator=integrator,
    )


@pytest.mark.parametrize('offset', [-0.012, 0.0, 0.007])
@pytest.mark.parametrize('theta', [-0.2, 0.0, 0.7, 1.6])
def test_drive_terms_match_finite_differences(offset, theta):
    drive = HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125, offset)
    ds = drive.evaluate(theta, 0.1)
    h = 1e-6
    ip, im = drive.insertion(theta + h), drive.insertion(theta - h)
    fd = ((ip[0] - im[0]) / (2 * h), (ip[1] - im[1]) / (2 * h))
    assert ds.di_dp == pytest.approx(fd, rel=1e-8, abs=1e-11)
    # I moves rigidly with the humerus: |I - J| = sqrt(d^2 + o^2), d along the axis
    rel = (ds.i[0] - drive.j[0], ds.i[1] - drive.j[1])
    assert math.hypot(*rel) == pytest.approx(math.hypot(0.1125, offset), rel=1e-14)
    axis = (-math.sin(theta), -math.cos(theta))
    assert rel[0] * axis[0] + rel[1] * axis[1] == pytest.approx(0.1125, rel=1e-14)
    # the other drive terms: O fixed, q is the strain
    assert (ds.do_dp, ds.do_dq, ds.di_dq) == (ZERO, ZERO, ZERO)
    assert (ds.eps, ds.deps_dp, ds.deps_dq) == (0.1, 0.0, 1.0)


def test_offset_points_toward_plus_x_with_the_arm_hanging():
    drive = HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125, 0.01)
    assert drive.insertion(0.0) == pytest.approx((-0.02 + 0.01, -0.1125), abs=1e-15)
    # at theta = 90 deg the humerus points to -x and the offset to -y
    assert drive.insertion(math.pi / 2) == pytest.approx((-0.02 - 0.1125, -0.01), abs=1e-15)


def fd_jacobians(model, z, p, rel=1e-6):
    ev = constraints.evaluate(model.surface, model.profile, model.drive, z, p, model.integrator)
    for k in range(4):
        h = 1e-6 * max(1.0, abs(z[k]))
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        gp = model.evaluate(zp, p).g
        gm = model.evaluate(zm, p).g
        np.testing.assert_allclose(
            ev.G_z[:, k], (gp - gm) / (2 * h), rtol=rel, atol=rel * np.abs(ev.G_z).max()
        )
    h = 1e-6
    fd = (model.evaluate(z, p + h).g - model.evaluate(z, p - h).g) / (2 * h)
    np.testing.assert_allclose(ev.G_p, fd, rtol=rel, atol=rel * np.abs(ev.G_p).max())


@pytest.mark.parametrize('integrator', ['fast', 'reference'])
@pytest.mark.parametrize('offset', [-0.01, 0.008])
def test_jacobians_with_offset_match_finite_differences(integrator, offset):
    model = with_offset(offset, integrator)
    pose = model.solve(0.5)
    fd_jacobians(model, pose.z, 0.5)
    fd_jacobians(model, pose.z + np.array([1e-3, 0.05, -0.04, 0.02]), 0.5)


@pytest.mark.parametrize('rhythm', [1.0, 0.67])
@pytest.mark.parametrize('offset', [-0.01, 0.008])
@pytest.mark.parametrize('theta', [0.1, 0.9])
def test_moment_arm_with_offset_is_minus_dl_dtheta(offset, theta, rhythm):
    model = with_offset(offset, rhythm=rhythm)
    h = 1e-5
    pose = model.solve(theta)
    lp = model.solve(theta + h, guess=pose.z).length
    lm = model.solve(theta - h, guess=pose.z).length
    assert -pose.dlength_dp == pytest.approx(-(lp - lm) / (2 * h), rel=1e-6)
    # the line-of-action arm is -e_CB . dI/dtheta (I turns about J)
    ip, im = model.drive.insertion(theta + h), model.drive.insertion(theta - h)
    di = ((ip[0] - im[0]) / (2 * h), (ip[1] - im[1]) / (2 * h))
    loa = line_of_action_moment_arm(pose, model.drive)
    assert loa == pytest.approx(-(pose.e_cb[0] * di[0] + pose.e_cb[1] * di[1]), rel=1e-8)


def test_offset_changes_the_geometry():
    a = Tracker(with_offset(0.0)).update(0.5)
    b = Tracker(with_offset(0.01)).update(0.5)
    assert abs(a.pose.length - b.pose.length) > 1e-3
    assert abs(a.moment_arm - b.moment_arm) > 1e-4


class ThesisHumerusDrive:
    """The drive as the thesis writes it, I = J + |JI| (-sin theta, -cos theta), no offset."""

    unknown_name = 'strain'

    def __init__(self, o, j, length_ji):
        self.o, self.j, self.length_ji = o, j, length_ji

    def evaluate(self, p, q):
        c, s = math.cos(p), math.sin(p)
        d, j = self.length_ji, self.j
        i = (j[0] - d * s, j[1] - d * c)
        return DriveState(self.o, ZERO, ZERO, i, (-d * c, d * s), ZERO, q, 0.0, 1.0)


@pytest.mark.parametrize('theta_deg', [-5.0, 0.0, 33.0, 80.0])
def test_zero_offset_is_bit_identical_to_the_thesis_drive(theta_deg):
    theta = math.radians(theta_deg)
    d = BASE.drive
    new = HumerusDrive(d.o, d.j, d.length_ji, 0.0)
    old = ThesisHumerusDrive(d.o, d.j, d.length_ji)
    assert new.evaluate(theta, 0.2) == old.evaluate(theta, 0.2)
    assert new.insertion(theta) == old.evaluate(theta, 0.0).i
    for integrator in ('fast', 'reference'):
        m_new = Model(BASE.surface, BASE.profile, new, integrator=integrator)
        m_old = Model(BASE.surface, BASE.profile, old, integrator=integrator)
        pose = m_new.solve(theta)
        guess = pose.z * (1.0 + 1e-3)
        za, eva, ita = m_new.newton_python(guess, theta)
        zb, evb, itb = m_old.newton_python(guess, theta)
        assert ita == itb
        np.testing.assert_array_equal(za, zb)
        np.testing.assert_array_equal(eva.G_p, evb.G_p)
        assert m_new.pose(theta, za, eva) == m_old.pose(theta, zb, evb)

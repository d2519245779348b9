"""Hill-type force model: curves, activation dynamics, and which lever the torque uses."""

import math

import numpy as np
import pytest

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.muscle import (
    Activation,
    active_force_length,
    force_velocity,
    HillParameters,
    muscle_force,
    passive_force_length,
)
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.surface import circle
from thickwrap_ros.solver.thickness import constant
from thickwrap_ros.solver.tracker import Tracker

HILL = load_muscles(thesis_config_path())[0].hill


def test_curves_at_their_defining_points():
    # the published fits pass within 1e-3 and 3e-3 of (1, 1), and within 0.011 of (-1, 0)
    assert active_force_length(1.0) == pytest.approx(1.0, abs=1e-3)
    grid = np.linspace(0.5, 1.5, 1001)
    assert abs(grid[np.argmax([active_force_length(x) for x in grid])] - 1.0) < 0.05  # peak near 1
    assert force_velocity(0.0) == pytest.approx(1.0, abs=3e-3)
    assert force_velocity(-1.0) == pytest.approx(0.0, abs=0.011)
    assert force_velocity(0.5) > 1.2  # eccentric enhancement
    assert passive_force_length(1.6) == pytest.approx(1.0, rel=1e-12)  # e0 = 0.6
    assert passive_force_length(1.0) == 0.0 and passive_force_length(0.8) == 0.0


def test_activation_step_response_time_constant():
    act = Activation(HILL)
    tau = HILL.activation_time_constant
    dt = tau / 100
    for _ in range(100):
        act.step(1.0, dt)
    assert act.a == pytest.approx(1 - math.exp(-1), rel=1e-12)
    down = Activation(HILL, a0=1.0)
    for _ in range(100):
        down.step(0.0, HILL.deactivation_time_constant / 100)
    assert down.a == pytest.approx(math.exp(-1), rel=1e-12)


def test_force_rises_with_activation():
    forces = [muscle_force(a, 0.19, 0.0, HILL).force for a in np.linspace(0, 1, 11)]
    assert all(f1 > f0 for f0, f1 in zip(forces, forces[1:]))
    zero = muscle_force(0.0, 0.19, 0.0, HILL)
    assert zero.force == zero.passive_force


def test_slack_muscle_gives_no_force():
    assert muscle_force(1.0, HILL.tendon_slack_length * 0.9, 0.0, HILL).force == 0.0


def test_torque_sign_and_continuity():
    model = load_muscles(thesis_config_path())[0].model()
    tr = Tracker(model)
    thetas = np.radians(np.linspace(0, 90, 91))
    torques = []
    for th in thetas:
        smp = tr.update(th, 1.3)
        hill = muscle_force(0.7, smp.pose.length, smp.length_rate, HILL)
        tau = hill.force * smp.moment_arm
        assert smp.moment_arm > 0 and tau > 0  # abducting
        torques.append(tau)
    jumps = np.abs(np.diff(torques))
    assert jumps.max() < 0.05 * max(torques)  # no jump at 1 deg steps


def constant_strand_on_circle(nu):
    """Build b = 5 mm on a 25 mm circle, O 4.2 cm from the centre, clear of the surface."""
    return Model(
        circle(0.025),
        constant(0.005, 0.16, nu),
        HumerusDrive((0.012, 0.040), (-0.012, 0.0), 0.11),
    )


@pytest.mark.parametrize('integrator', ['fast', 'reference'])
def test_arms_agree_for_constant_thickness_without_poisson(integrator):
    model = constant_strand_on_circle(0.0)
    model = Model(model.surface, model.profile, model.drive, integrator=integrator)
    assert math.dist(model.drive.o, (0.0, 0.0)) > 0.025 + 0.005
    tr = Tracker(model)
    wrapped = 0
    for th in np.radians([0.0, 20.0, 45.0, 70.0]):
        smp = tr.update(th)
        wrapped += smp.pose.in_contact and smp.pose.sigma_b - smp.pose.sigma_a > 0.05
        assert smp.moment_arm == pytest.approx(smp.line_of_action_moment_arm, rel=1e-9)
    assert wrapped == 4
    # with Poisson contraction the thickness changes with the strain, and the arms part
    smp = Tracker(constant_strand_on_circle(0.5)).update(0.0)
    assert abs(smp.moment_arm / smp.line_of_action_moment_arm - 1.0) > 1e-3


@pytest.mark.parametrize('theta_deg', [0.0, 45.0, 90.0])
def test_line_of_action_arm_is_minus_e_cb_dot_di_dtheta(theta_deg):
    model = load_muscles(thesis_config_path())[0].model()
    theta = math.radians(theta_deg)
    smp = Tracker(model).update(theta)
    h = 1e-6
    ip, im = model.drive.insertion(theta + h), model.drive.insertion(theta - h)
    di = ((ip[0] - im[0]) / (2 * h), (ip[1] - im[1]) / (2 * h))
    e = smp.pose.e_cb
    assert smp.line_of_action_moment_arm == pytest.approx(-(e[0] * di[0] + e[1] * di[1]), rel=1e-8)


@pytest.mark.parametrize('theta_deg', [0.0, 40.0, 90.0])
def test_deltoid_moment_arm_from_independent_solves(theta_deg):
    model = load_muscles(thesis_config_path())[0].model()
    theta = math.radians(theta_deg)
    h = 1e-5
    # three cold, independent position-level solves
    pose = model.solve(theta)
    lp = model.solve(theta + h).length
    lm = model.solve(theta - h).length
    r_fd = -(lp - lm) / (2 * h)
    r = -pose.dlength_dp
    assert r == pytest.approx(r_fd, rel=1e-6)
    loa = Tracker(model).update(theta).line_of_action_moment_arm
    assert 0.75 < r / loa < 0.87  # the two levers are not the same on the thick deltoid


def test_bad_parameters_refused():
    with pytest.raises(ValueError, match='max_isometric_force'):
        HillParameters(-1.0, 0.1, 0.1, 0.2, 10.0, 0.015, 0.06)

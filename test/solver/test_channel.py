"""The per-muscle channel: stream rules, velocity, activation and force, without ROS."""

import math

import pytest

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver.channel import MuscleChannel, Status
from thickwrap_ros.solver.muscle import Activation, muscle_force
from thickwrap_ros.solver.tracker import Tracker

CFG = load_muscles(thesis_config_path())[0]


@pytest.fixture()
def ch():
    return CFG.channel()


def test_ok_reading_matches_tracker_and_hill(ch):
    r = ch.step(10.0, 0.6, 0.5, 0.0)
    ref = Tracker(CFG.model()).update(0.6, 0.5)
    assert r.status == Status.OK and r.message == '' and r.ok
    assert r.length == pytest.approx(ref.pose.length, rel=1e-12)
    assert r.moment_arm == pytest.approx(ref.moment_arm, rel=1e-9)
    assert r.length_rate == pytest.approx(-ref.moment_arm * 0.5, rel=1e-9)
    hill = muscle_force(0.0, ref.pose.length, ref.length_rate, CFG.hill)
    assert r.force == pytest.approx(hill.force, rel=1e-12)
    assert r.torque == pytest.approx(hill.force * ref.moment_arm, rel=1e-12)
    assert (r.theta, r.theta_dot, r.t) == (0.6, 0.5, 10.0)


def test_stamp_back_restarts_the_stream(ch):
    for k in range(5):
        assert ch.step(1000.0 + 0.01 * k, 0.3 + 0.01 * k, None, 1.0).ok
    a_before = ch.activation.a
    assert a_before > 0.5
    r = ch.step(10.0, 0.8, None, 0.0)  # a bag loop or a simulator reset
    assert r.status == Status.OK and r.restarted
    assert r.theta_dot == 0.0  # no velocity across the restart
    assert r.activation == 0.0  # activation dynamics start over
    assert ch.restarts == 1
    fresh = CFG.channel().step(10.0, 0.8, None, 0.0)
    assert r.length == fresh.length and r.moment_arm == fresh.moment_arm
    assert not ch.step(10.01, 0.81, None, 0.0).restarted


def test_repeated_stamp_is_bad_input_and_changes_nothing(ch):
    assert ch.step(1.0, 0.5, None, 0.0).ok
    r = ch.step(1.0, 0.6, None, 0.0)
    assert r.status == Status.BAD_INPUT and 'repeats' in r.message
    assert ch.last_t == 1.0 and ch.last_theta == 0.5
    r = ch.step(1.01, 0.51, None, 0.0)
    assert r.ok and r.theta_dot == pytest.approx(1.0, rel=1e-9)


def test_velocity_estimate_and_limit(ch):
    assert ch.step(1.0, 0.5, None, 0.0).theta_dot == 0.0
    assert ch.step(1.1, 0.6, None, 0.0).theta_dot == pytest.approx(1.0)
    r = ch.step(1.2, 0.6, 60.0, 0.0)
    assert r.status == Status.BAD_INPUT and 'max_joint_velocity' in r.message
    assert r.length_rate == 0.0
    # a glitch that jumps the angle within a millisecond: the estimate is far beyond 50 rad/s
    r = ch.step(1.101, 1.5, None, 0.0)
    assert r.status == Status.BAD_INPUT
    assert ch.step(1.3, 0.7, None, 0.0).theta_dot == pytest.approx(0.5)


@pytest.mark.parametrize(
    'args, word',
    [
        ((math.nan, 0.5, None, 0.0), 'stamp'),
        ((math.inf, 0.5, None, 0.0), 'stamp'),
        ((1.0, math.nan, None, 0.0), 'position'),
        ((1.0, -math.inf, None, 0.0), 'position'),
        ((1.0, 0.5, math.nan, 0.0), 'velocity'),
        ((1.0, 0.5, None, math.nan), 'excitation'),
    ],
)
def test_non_finite_input_is_bad_input_with_finite_fields(ch, args, word):
    r = ch.step(*args)
    assert r.status == Status.BAD_INPUT and word in r.message
    numbers = (r.t, r.theta, r.theta_dot, r.excitation, r.activation, r.length, r.force)
    assert all(math.isfinite(v) for v in numbers)
    assert ch.last_t is None


def test_angle_outside_range_is_out_of_range_in_the_tracker_too(ch):
    r = ch.step(1.0, CFG.max_angle + 0.01, None, 0.0)
    assert r.status == Status.OUT_OF_RANGE and 'outside' in r.message
    tr = CFG.tracker()
    assert tr.try_update(CFG.min_angle - 0.01).status == 'OUT_OF_RANGE'
    assert tr.try_update(CFG.min_angle).status == 'OK'


def test_excitation_is_clamped_and_drives_first_order_activation(ch):
    r = ch.step(0.0, 0.5, 0.0, 7.0)
    assert r.excitation == 1.0 and r.activation == 0.0
    ref = Activation(CFG.hill)
    for k in range(1, 20):
        r = ch.step(0.001 * k, 0.5, 0.0, 1.0)
        ref.step(1.0, 0.001)
        assert r.activation == pytest.approx(ref.a, rel=1e-12)
    low = ch.step(0.5, 0.5, 0.0, -3.0)  # clamped to 0: activation decays
    assert low.excitation == 0.0 and low.activation < r.activation and low.force < r.force


def test_reset_forgets_everything(ch):
    ch.step(1.0, 0.5, None, 1.0)
    ch.step(1.1, 0.5, None, 1.0)
    ch.reset()
    r = ch.step(0.5, 0.5, None, 1.0)
    assert not r.restarted and r.activation == 0.0 and r.theta_dot == 0.0


def test_max_joint_velocity_must_be_positive():
    with pytest.raises(ValueError, match='max_joint_velocity'):
        MuscleChannel(CFG.model(), CFG.hill, 0.0, 1.0, 0.0)

"""joint.rhythm: the humerus turns by k theta; drive terms, the arm's factor k, the file key."""

import math

import numpy as np
import pytest

from thickwrap_ros.model import model_file as mf
from thickwrap_ros.model.presets import default_config_path, load_muscles, thesis_config_path
from thickwrap_ros.solver import jit
from thickwrap_ros.solver.channel import MuscleChannel
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.fast_channel import FastChannel
from thickwrap_ros.solver.fields import NUMERIC
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.tracker import line_of_action_moment_arm
import yaml

BASE = load_muscles(thesis_config_path())[0].model('fast')
SHOULDER = mf.load(default_config_path('shoulder.yaml'))


def as_file(model: mf.ModelFile) -> dict:
    return {'/**': {'ros__parameters': mf.nest(mf.flat(model))}}


def with_rhythm(k, offset=0.0):
    d = BASE.drive
    return Model(BASE.surface, BASE.profile, HumerusDrive(d.o, d.j, d.length_ji, offset, k))


@pytest.mark.parametrize('k', [0.6, 2.0 / 3.0, 1.0])
@pytest.mark.parametrize('theta', [-0.2, 0.0, 0.9, 2.0])
def test_drive_terms_match_finite_differences(k, theta):
    drive = HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125, -0.006, k)
    ds = drive.evaluate(theta, 0.1)
    h = 1e-6
    ip, im = drive.insertion(theta + h), drive.insertion(theta - h)
    fd = ((ip[0] - im[0]) / (2 * h), (ip[1] - im[1]) / (2 * h))
    assert ds.di_dp == pytest.approx(fd, rel=1e-8, abs=1e-11)
    assert math.hypot(*ds.di_dp) == pytest.approx(k * math.hypot(0.1125, 0.006), rel=1e-14)
    # the humerus stands at phi = k theta: I is where the k = 1 drive puts it at phi
    one = HumerusDrive(drive.o, drive.j, drive.length_ji, drive.offset)
    assert drive.insertion(theta) == one.insertion(k * theta)


def test_rhythm_one_is_the_drive_without_it():
    d = BASE.drive
    assert d.rhythm == 1.0
    for theta in (-0.1, 0.0, 0.6, 1.5):
        a = HumerusDrive(d.o, d.j, d.length_ji, 0.003, 1.0).evaluate(theta, 0.2)
        b = HumerusDrive(d.o, d.j, d.length_ji, 0.003).evaluate(theta, 0.2)
        assert a == b


@pytest.mark.parametrize('theta', [0.15, 0.9, 1.5])
def test_lengths_follow_k_theta_and_arms_scale_by_k(theta):
    """
    l_k(theta) = l_1(k theta); both arms about theta are k times those about phi.

    The finite-difference checks of -dl/dtheta and of the line-of-action arm with a rhythm
    are in test_insertion_offset.py.
    """
    k = 0.67
    rh, one = with_rhythm(k), with_rhythm(1.0)
    pose = rh.solve(theta)
    ref = one.solve(k * theta)
    assert pose.length == pytest.approx(ref.length, rel=1e-12)
    assert pose.dlength_dp == pytest.approx(k * ref.dlength_dp, rel=1e-10)
    loa = line_of_action_moment_arm(pose, rh.drive)
    assert loa == pytest.approx(k * line_of_action_moment_arm(ref, one.drive), rel=1e-10)


@pytest.mark.skipif(not jit.JIT, reason='the compiled loop needs numba')
def test_the_compiled_trajectory_path_takes_the_rhythm():
    k = 0.67
    hill = load_muscles(thesis_config_path())[0].hill
    t = 1.0 + np.arange(400) * 1e-3
    th = 0.3 + 0.5 * np.sin(2.0 * t)
    vel = np.gradient(th, t)
    u = np.full_like(t, 0.4)
    ref = MuscleChannel(with_rhythm(k), hill, -0.2, 1.9)
    want = [ref.step(t[i], th[i], vel[i], u[i]) for i in range(len(t))]
    ch = MuscleChannel(with_rhythm(k), hill, -0.2, 1.9)
    res = FastChannel(ch).run(t, th, vel, u)
    assert res.compiled.sum() > len(t) // 2
    for i, r in enumerate(want):
        assert r.ok
        for f in NUMERIC:
            a, b = res.column(f.name)[i], getattr(r, f.reading)
            assert abs(a - b) <= 1e-15 + 1e-12 * abs(b), (i, f.name, a, b)
    # and differs from the same stream without the rhythm
    plain = MuscleChannel(with_rhythm(1.0), hill, -0.2, 1.9).step(t[0], th[0], vel[0], u[0])
    assert abs(plain.moment_arm - want[0].moment_arm) > 1e-3


def test_the_file_key_is_optional_checked_and_written_back():
    data = as_file(SHOULDER)
    del data['/**']['ros__parameters']['joint']['rhythm']
    m = mf.parse(data)
    assert m.joint.rhythm == 1.0 and m.muscle('supraspinatus').drive().rhythm == 1.0
    assert 'rhythm' not in mf.dump(m)  # a file without it is written without it
    data['/**']['ros__parameters']['joint']['rhythm'] = None  # declared without a value
    assert mf.parse(data).joint.rhythm == 1.0
    data['/**']['ros__parameters']['joint']['rhythm'] = 0.65
    m = mf.parse(data)
    assert m.muscle('supraspinatus').drive().rhythm == 0.65
    assert mf.parse(as_file(m)).joint.rhythm == 0.65
    assert mf.parse(yaml.safe_load(mf.dump(m))).joint.rhythm == 0.65
    for bad, match in ((0.0, r'joint\.rhythm must lie in'), (1.5, r'joint\.rhythm must lie in'),
                       ('fast', r'joint\.rhythm must be a number')):
        data['/**']['ros__parameters']['joint']['rhythm'] = bad
        with pytest.raises(mf.ModelFileError, match=match):
            mf.parse(data)

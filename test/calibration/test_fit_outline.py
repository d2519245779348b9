"""fit frees an outline's centre and scale (its points are measured, not its place and size)."""

import os

import numpy as np
import pytest

from support import CONFIG
from thickwrap_ros.calibration import problem, report
from thickwrap_ros.calibration.targets import read_target
from thickwrap_ros.model import model_file as mf

OUTLINE = os.path.join(CONFIG, 'shoulder_outline.yaml')


def write_target(path, angles_deg, arm, length):
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('angle_deg,moment_arm_m,length_m\n')
        for a, r, length_ in zip(angles_deg, arm, length):
            fh.write(f'{a},{float(r)!r},{float(length_)!r}\n')


def test_outline_free_keys_and_bounds():
    model = mf.load(OUTLINE)
    prob = problem.Problem.make(model, ['middle_deltoid'],
                                ['humeral_head.centre', 'humeral_head.scale'])
    assert [p.name for p in prob.params] == [
        'humeral_head.centre[0]', 'humeral_head.centre[1]', 'humeral_head.scale']
    assert [(p.bound.low, p.bound.high) for p in prob.params] == [
        pytest.approx((-0.005, 0.005)), pytest.approx((-0.005, 0.005)),
        pytest.approx((0.85, 1.15))]
    moved = prob.model_at([0.001, -0.002, 1.1]).surfaces[0]
    assert moved.centre == (0.001, -0.002) and moved.scale == 1.1
    assert moved.points == model.surfaces[0].points  # the measured points stay
    with pytest.raises(mf.ModelFileError, match='humeral_head has the fields centre, scale'):
        problem.Problem.make(model, ['middle_deltoid'], ['humeral_head.smoothing'])


def test_fit_recovers_a_known_place_and_size_of_the_outline(tmp_path):
    model = mf.load(OUTLINE)
    free = ['humeral_head.centre', 'humeral_head.scale']
    prob = problem.Problem.make(model, ['middle_deltoid'], free)
    x_true = np.array([0.0015, -0.001, 1.04])
    truth = prob.model_at(x_true).muscle('middle_deltoid')
    angles = np.arange(0.0, 111.0, 10.0)
    s = problem.sweep(truth, np.radians(angles))
    path = str(tmp_path / 't.csv')
    write_target(path, angles, s.moment_arm, s.length)
    target = read_target(path)
    res = problem.fit_model(model, {'middle_deltoid': target}, free, max_nfev=60)
    np.testing.assert_allclose(res.x, x_true, rtol=0, atol=1e-6)
    assert report.errors(res.sweeps[0], target).arm_rms < 1e-7

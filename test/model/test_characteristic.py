"""Characteristic moment-arm curves: -dl/dtheta against finite differences, thin string."""

import os

import numpy as np
import pytest

from thickwrap_ros.model.characteristic import characteristic_curves
from thickwrap_ros.model.presets import load_muscles, thesis_config_path

SHOULDER_3D = os.path.join(os.path.dirname(thesis_config_path()), 'shoulder_3d.yaml')


def _length(spec, theta):
    return spec.tracker().update(theta).pose.length


@pytest.mark.parametrize('path', [thesis_config_path(), SHOULDER_3D], ids=['thesis', '3-D'])
def test_curves_match_finite_differences_of_the_length(path):
    cfg = load_muscles(path)[0]
    c = characteristic_curves(cfg, n=9)
    assert np.all(np.isfinite(c.moment_arm)) and np.all(np.isfinite(c.thin_string))
    np.testing.assert_allclose(c.theta[[0, -1]], [cfg.min_angle, cfg.max_angle])
    thin = cfg.thin()
    h = 1e-5
    for k in (1, 4, 7):
        th = float(c.theta[k])
        fd = -(_length(cfg, th + h) - _length(cfg, th - h)) / (2 * h)
        np.testing.assert_allclose(c.moment_arm[k], fd, rtol=1e-5)
        fd_thin = -(_length(thin, th + h) - _length(thin, th - h)) / (2 * h)
        np.testing.assert_allclose(c.thin_string[k], fd_thin, rtol=1e-5)


def test_thin_string_arm_equals_its_line_of_action_and_differs_from_the_thick_arm():
    cfg = load_muscles(thesis_config_path())[0]
    c = characteristic_curves(cfg, n=7)
    thin = cfg.thin()
    assert thin.model().profile.c0 == 0.0 and thin.model().profile.nu == 0.0
    tr = thin.tracker()
    for th, r in zip(c.theta, c.thin_string):
        s = tr.update(float(th))
        # for a thin inextensible string the two arms are one (tracker.line_of_action_...)
        np.testing.assert_allclose(s.line_of_action_moment_arm, r, rtol=1e-7)
    # thickness moves the line of action away from the joint: the thick arms are larger
    assert np.all(c.moment_arm > c.thin_string) and np.all(c.line_of_action > c.moment_arm)

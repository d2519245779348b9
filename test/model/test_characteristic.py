"""Characteristic moment-arm curves: -dl/dtheta against finite differences, thin string."""

import numpy as np

from thickwrap_ros.model.characteristic import characteristic_curves, thin_string_model
from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver.tracker import Tracker


def _length(model, theta):
    return Tracker(model).update(theta).pose.length


def test_curves_match_finite_differences_of_the_length():
    cfg = load_muscles(thesis_config_path())[0]
    c = characteristic_curves(cfg, n=9)
    assert np.all(np.isfinite(c.moment_arm)) and np.all(np.isfinite(c.thin_string))
    np.testing.assert_allclose(c.theta[[0, -1]], [cfg.min_angle, cfg.max_angle])
    model = cfg.model()
    thin = thin_string_model(model)
    h = 1e-5
    for k in (1, 4, 7):
        th = float(c.theta[k])
        fd = -(_length(model, th + h) - _length(model, th - h)) / (2 * h)
        np.testing.assert_allclose(c.moment_arm[k], fd, rtol=1e-5)
        fd_thin = -(_length(thin, th + h) - _length(thin, th - h)) / (2 * h)
        np.testing.assert_allclose(c.thin_string[k], fd_thin, rtol=1e-5)


def test_thin_string_arm_equals_its_line_of_action_and_differs_from_the_thick_arm():
    cfg = load_muscles(thesis_config_path())[0]
    c = characteristic_curves(cfg, n=7)
    thin = thin_string_model(cfg.model())
    assert thin.profile.c0 == 0.0 and thin.profile.nu == 0.0
    tr = Tracker(thin)
    for th, r in zip(c.theta, c.thin_string):
        s = tr.update(float(th))
        # for a thin inextensible string the two arms are one (tracker.line_of_action_...)
        np.testing.assert_allclose(s.line_of_action_moment_arm, r, rtol=1e-7)
    # thickness moves the line of action away from the joint: the thick arms are larger
    assert np.all(c.moment_arm > c.thin_string) and np.all(c.line_of_action > c.moment_arm)

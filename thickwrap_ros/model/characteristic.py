"""
Characteristic moment-arm curves of one muscle over its configured angle range (no ROS).

Three curves against the humerus angle theta, for the review recording's
moment-arm-against-angle view:

- ``moment_arm``: the thick muscle's power-consistent arm r = -dl/dtheta, from the
  velocity-level solution of the constraints Eq. (6.33)-(6.36) (``Tracker``; in 3-D the
  ``Tracker3D``'s, Eq. 6.45);
- ``line_of_action``: the lever of the free line B -> I about J
  (``tracker.line_of_action_moment_arm``);
- ``thin_string``: -dl/dtheta of a thin, inextensible string on the same geometry
  (``MuscleSpec.thin``: b = 0 and nu = 0), where both arms coincide.

A sweep is the muscle's tracker (``MuscleSpec.tracker``) run from ``min_angle`` to
``max_angle``; an angle where a solve fails is NaN, so a drawing breaks the curve there
instead of bridging the gap.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..solver.tracker import OK

#: Angles of a default sweep (about 0.01 rad apart over the deltoid's range).
DEFAULT_POINTS = 197


class Curves(NamedTuple):
    """Moment arms [m] at the angles ``theta`` [rad]; NaN where no solution was found."""

    theta: np.ndarray
    moment_arm: np.ndarray
    line_of_action: np.ndarray
    thin_string: np.ndarray


def sweep(tracker, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(-dl/dtheta, line-of-action arm) of a tracker along the angles ``theta``, NaN on failure."""
    r = np.full(len(theta), np.nan)
    loa = np.full(len(theta), np.nan)
    for k, th in enumerate(theta):
        out = tracker.try_update(float(th))
        if out.status == OK:
            r[k] = out.sample.moment_arm
            loa[k] = out.sample.line_of_action_moment_arm
    return r, loa


def characteristic_curves(cfg, n: int = DEFAULT_POINTS) -> Curves:
    """Sweep a ``model_file.MuscleSpec`` over [min_angle, max_angle]."""
    if n < 2:
        raise ValueError(f'a sweep needs at least 2 angles, got n={n}')
    theta = np.linspace(cfg.min_angle, cfg.max_angle, n)
    r, loa = sweep(cfg.tracker(), theta)
    thin, _ = sweep(cfg.thin().tracker(), theta)
    return Curves(theta, r, loa, thin)

"""
Characteristic moment-arm curves of one muscle over its configured angle range (no ROS).

Three curves against the humerus angle theta, for the review recording's
moment-arm-against-angle view:

- ``moment_arm``: the thick muscle's power-consistent arm r = -dl/dtheta, from the
  velocity-level solution of the constraints Eq. (6.33)-(6.36) (``Tracker``);
- ``line_of_action``: the lever of the free line B -> I about J
  (``tracker.line_of_action_moment_arm``);
- ``thin_string``: -dl/dtheta of a thin, inextensible string on the same geometry: the
  deltoid parabola of Eq. (6.52) with b0 = bmax = 0 and nu = 0, where both arms coincide.

A sweep is a ``Tracker`` run from ``min_angle`` to ``max_angle``; an angle where a solve
fails is NaN, so a drawing breaks the curve there instead of bridging the gap.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..solver.pose import Model
from ..solver.thickness import deltoid_parabola
from ..solver.tracker import OK, Tracker

#: Angles of a default sweep (about 0.01 rad apart over the deltoid's range).
DEFAULT_POINTS = 197


class Curves(NamedTuple):
    """Moment arms [m] at the angles ``theta`` [rad]; NaN where no solution was found."""

    theta: np.ndarray
    moment_arm: np.ndarray
    line_of_action: np.ndarray
    thin_string: np.ndarray


def thin_string_model(model: Model) -> Model:
    """Return the same surface, drive and l0 with zero thickness and no lateral contraction."""
    l0 = model.profile.l0
    return Model(model.surface, deltoid_parabola(0.0, 0.0, l0, 0.0), model.drive)


def sweep(model: Model, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(-dl/dtheta, line-of-action arm) of ``model`` along the angles ``theta``, NaN on failure."""
    tracker = Tracker(model)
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
    model = cfg.model()
    r, loa = sweep(model, theta)
    thin, _ = sweep(thin_string_model(model), theta)
    return Curves(theta, r, loa, thin)

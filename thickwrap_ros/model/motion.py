"""
The abduction cycle that the motion source, the demos, the benchmarks and the tests play.

    theta(t) = min + (max - min) (1 - cos(2 pi f t)) / 2,

from ``min`` up to ``max`` and back once a period 1/f, with its analytic velocity, and an
excitation (1 - cos(2 pi f t)) / 2 that follows the cycle (0 with the arm down, 1 at the
top). Works on floats and on numpy arrays alike.
"""

from __future__ import annotations

import numpy as np


def abduction(t, min_angle: float, max_angle: float, frequency_hz: float):
    """Return (theta [rad], theta_dot [rad/s], excitation [0..1]) of the cycle at t [s]."""
    w = 2.0 * np.pi * frequency_hz
    amp = max_angle - min_angle
    phase = 1.0 - np.cos(w * t)
    return min_angle + amp * phase / 2.0, amp * w * np.sin(w * t) / 2.0, phase / 2.0

"""What the benchmarks share: the preset they run, the node executable, the motion."""

from __future__ import annotations

import math
import os

import numpy as np

from ...model import motion
from ...model.presets import DEFAULT_CONFIG, default_config_path, THESIS_CONFIG


#: The preset the per-sample figures are measured on (one muscle, ``deltoid``), as before.
THESIS = default_config_path(THESIS_CONFIG)
#: The two-muscle shoulder preset (``process``'s figure).
SHOULDER = default_config_path(DEFAULT_CONFIG)


def node_executable() -> str:
    """thickwrap_node of the colcon install space (where ``ros2 run`` looks)."""
    from ament_index_python.packages import get_package_prefix

    return os.path.join(
        get_package_prefix('thickwrap_ros'), 'lib', 'thickwrap_ros', 'thickwrap_node'
    )


def abduction(rate_hz: float, seconds: float, freq: float = 0.5, top_deg: float = 80.0,
              bottom_deg: float = 0.0):
    """Return (theta, theta_dot) of the abduction cycle bottom -> top -> bottom at rate_hz."""
    t = np.arange(int(rate_hz * seconds)) / rate_hz
    theta, theta_dot, _ = motion.abduction(t, math.radians(bottom_deg), math.radians(top_deg),
                                           freq)
    return theta, theta_dot

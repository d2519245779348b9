"""
A joint sample from a ``sensor_msgs/JointState``'s arrays, as the node and ``process`` read it.

The joint is looked up by name, never by index (``sensor_msgs/JointState``'s convention: a
message may carry several joints, in any order, and its arrays may be empty). A message
that does not name the joint is another driver's; one that names it with arrays that do not
match is answered BAD_INPUT. Pure Python: the arrays may be a message's or a bag's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..solver.channel import MuscleChannel, Reading


class JointSample(NamedTuple):
    """The driving joint's entry of one JointState, or why it is unusable."""

    position: float
    velocity: float | None  # None: not published (or not finite); the channel estimates it
    error: str = ''  # non-empty: the message names the joint but cannot be used


def joint_sample(names, positions, velocities, joint_name: str) -> JointSample | None:
    """
    Look the joint up by name in a JointState's arrays.

    Returns None when the message does not name the joint (another driver's message, to
    be skipped), a ``JointSample`` with ``error`` set when it names the joint but its arrays
    do not match, and the position and velocity otherwise.
    """
    try:
        k = list(names).index(joint_name)
    except ValueError:
        return None
    if len(positions) != len(names):
        return JointSample(
            0.0, None, f'JointState has {len(names)} names but {len(positions)} positions'
        )
    velocity = None
    if len(velocities) == len(names):
        v = float(velocities[k])
        velocity = v if math.isfinite(v) else None
    return JointSample(float(positions[k]), velocity)


def answer(channel: MuscleChannel, js: JointSample, t: float, excitation: float) -> Reading:
    """Return the channel's reading for a JointSample (BAD_INPUT when its arrays mismatch)."""
    if js.error:
        return channel.refuse(t, js.error, excitation)
    return channel.step(t, js.position, js.velocity, excitation)

"""
The stream rules of a muscle channel: which sample is accepted, and at what joint speed.

One scalar function, ``check``, decides for the pure channel (``channel.MuscleChannel``)
and the compiled loop (``trajectory``) alike; the channel words the reasons. The
conventions are those of tf2's buffer for time that jumps back:

- a non-finite stamp is BAD_INPUT;
- a stamp equal to the previous one is BAD_INPUT (a repeated sample);
- a stamp older than the previous one means the stream restarted (a bag loop, a simulator
  reset, a driver restart): the channel resets and checks the sample again as the first of
  a new stream;
- a non-finite angle, excitation or given velocity is BAD_INPUT;
- without a given velocity it is the backward difference to the last accepted sample
  (zero for the first of a stream); beyond ``max_v`` [rad/s] the sample is BAD_INPUT.
"""

from __future__ import annotations

import math

from .jit import jit

#: Codes of ``check``.
ACCEPT, RESTART, REPEAT, BAD_STAMP, BAD_ANGLE, BAD_EXCITATION, BAD_VELOCITY, TOO_FAST = range(8)


@jit
def check(have_last, last_t, last_theta, t, theta, theta_dot, given, u, max_v):
    """
    Return (code, joint velocity, excitation clamped to [0, 1]) of one sample.

    ``have_last``: a sample was accepted before in this stream, at ``last_t``, ``last_theta``;
    ``given``: ``theta_dot`` was given with the sample (else it is estimated).
    """
    vel = 0.0
    uc = min(1.0, max(0.0, u)) if math.isfinite(u) else 0.0
    if not math.isfinite(t):
        return BAD_STAMP, vel, uc
    if have_last and t == last_t:
        return REPEAT, vel, uc
    if have_last and t < last_t:
        return RESTART, vel, uc
    if not math.isfinite(theta):
        return BAD_ANGLE, vel, uc
    if not math.isfinite(u):
        return BAD_EXCITATION, vel, uc
    if given:
        if not math.isfinite(theta_dot):
            return BAD_VELOCITY, vel, uc
        vel = theta_dot
    elif have_last:
        vel = (theta - last_theta) / (t - last_t)
    if abs(vel) > max_v:
        return TOO_FAST, vel, uc
    return ACCEPT, vel, uc

"""
``MuscleChannel.step`` for a live stream, with an ordinary sample in one compiled call.

The node answers a 1 kHz stream one sample at a time. Through the channel
(``solver.channel``) a sample crosses the tracker, the pose, the Hill model and the
activation in Python, about 70 us on a small machine; the batch path's compiled loop
(``solver.batch._trajectory``: stream rules, activation Eq. of ``muscle.Activation``, the
warm Newton corrector on Eq. (6.33)-(6.36), the velocity level Eq. (6.45), (6.51), the
Hill model) answers the same sample in one call of about 20 us when it is given arrays of
length one.

:class:`FastChannel` keeps the compiled state (last stamp, angle, activation, pose and
its derivative) between samples and mirrors the stamp, angle and activation into the
channel after every sample, so the channel stays the one owner of the stream: any sample
the compiled loop declines (the first of a stream, restarts, bad input, out of range,
free poses, contact changes, failed solves) goes through ``MuscleChannel.step`` itself,
with the tracker's last pose handed over first. A reset or a step of the channel made
elsewhere is noticed by the channel's last stamp and reloads the compiled state.
``test_fast_channel`` pins the readings to the pure channel (rtol 1e-12, status exact).
"""

from __future__ import annotations

import math

import numpy as np

from .solver import batch
from .solver.channel import MuscleChannel, Reading, Status
from .solver.pose import Pose


#: Why the compiled call could not be built in this process (``warm_up``), or None.
COMPILE_ERROR: str | None = None


def pose_of(row: np.ndarray, theta: float, o) -> Pose:
    """Return the tracker's Pose at ``theta`` of a pose row of the compiled call (NPOSE)."""
    o = tuple(map(float, o))
    return batch.BatchResult(np.ones(1, bool), {'theta': np.array([theta])}, row[None], o).pose(0)


class FastChannel:
    """One muscle's channel with the compiled per-sample path (see the module docstring)."""

    def __init__(self, channel: MuscleChannel):
        self.channel = channel
        self.compiled = 0  # samples answered by the compiled call
        self.fallbacks = 0  # samples answered by the channel
        self._fast = batch.compiled_ok(channel) and COMPILE_ERROR is None
        if not self._fast:
            return
        self._consts = batch._settings(channel)
        self._t, self._theta = np.zeros(1), np.zeros(1)
        self._theta_dot, self._u = np.zeros(1), np.zeros(1)
        self._usable = np.ones(1, dtype=np.bool_)
        self._out = np.zeros((1, len(batch.OUT_FIELDS)))
        self._poses = np.zeros((1, batch.NPOSE))
        self._row = None  # pose row of the last compiled sample, while the tracker lags
        self._reload()

    def warm_up(self) -> str | None:
        """
        Compile the call (a sample marked unusable: nothing is answered or changed).

        Return None, or why the compiled call cannot be built; then this and every later
        FastChannel of the process answer through the channel (numba can fail to write
        its on-disk cache after a partial upgrade of the sources, and raises then).
        """
        global COMPILE_ERROR
        if self._fast:
            self._usable[0] = False
            try:
                batch._trajectory(
                    self._t, self._theta, self._theta_dot, self._u, self._usable, 0,
                    self._state.copy(), self._out, self._poses, *self._consts,
                )  # fmt: skip
            except Exception as exc:  # noqa: BLE001 - numba's compile and cache errors
                COMPILE_ERROR = f'{type(exc).__name__}: {exc}'
                self._fast = False
            self._usable[0] = True
        return COMPILE_ERROR

    def _reload(self) -> None:
        """Take the compiled state from the channel (after it answered, or was reset)."""
        self._state = batch._state_of(self.channel)
        self._mark = self.channel.last_t
        self._row = None

    def pose_of(self, row: np.ndarray, theta: float) -> Pose:
        """Return the tracker's Pose of a pose row of the compiled call (``batch.NPOSE``)."""
        return pose_of(row, theta, self.channel.model.drive.o)

    def step(self, t: float, theta: float, theta_dot, excitation: float):
        """
        Answer one sample as ``MuscleChannel.step`` does; return (reading, pose).

        ``pose`` is the sample's tracker pose for a contour: a ``Pose``, or for a compiled
        sample a pose row that :meth:`pose_of` turns into one; None when not OK.
        """
        ch = self.channel
        if not self._fast:
            r = ch.step(t, theta, theta_dot, excitation)
            return r, (r.sample.pose if r.sample is not None else None)
        if ch.last_t is not self._mark:
            self._reload()  # the channel was reset or stepped elsewhere
        try:
            tf, thf, uf = float(t), float(theta), float(excitation)
            vf = math.nan if theta_dot is None else float(theta_dot)
        except (TypeError, ValueError):
            return self._fallback(t, theta, theta_dot, excitation)
        self._t[0], self._theta[0], self._theta_dot[0], self._u[0] = tf, thf, vf, uf
        state = self._state
        done = batch._trajectory(
            self._t, self._theta, self._theta_dot, self._u, self._usable, 0, state,
            self._out, self._poses, *self._consts,
        )  # fmt: skip
        if not done:
            return self._fallback(t, theta, theta_dot, excitation)
        self.compiled += 1
        ch.last_t = self._mark = float(state[1])
        ch.last_theta = float(state[2])
        ch.activation.a = float(state[3])
        ch.tracker.warm_solves += 1
        row = self._row = self._poses[0].copy()
        v = self._out[0].tolist()
        reading = Reading(
            Status.OK, '', tf, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9],
            True, v[10], v[11], v[12], v[13],
        )  # fmt: skip
        return reading, row

    def _fallback(self, t, theta, theta_dot, excitation):
        ch = self.channel
        if self._row is not None:  # hand the last compiled pose to the tracker
            ch.tracker.last = self.pose_of(self._row, float(self._state[5]))
        self.fallbacks += 1
        r = ch.step(t, theta, theta_dot, excitation)
        self._reload()
        return r, (r.sample.pose if r.sample is not None else None)

"""
One muscle's per-sample pipeline with its ordinary samples compiled: ``step`` and ``run``.

:class:`FastChannel` owns a pure :class:`~thickwrap_ros.solver.channel.MuscleChannel` and
answers as it does, sample for sample:

- ``step(t, theta, theta_dot, excitation[, activation])`` answers one live sample (the node);
- ``run(t, theta, theta_dot, excitation[, activation])`` answers a whole trajectory
  (``process``).

A given activation (not None, not NaN: the EMG chain's) drives the Hill model in place of
the first-order dynamics (``MuscleChannel.step``).

An ordinary sample of a stream (wrapped or free, warm-started, in range) is answered by
the compiled loop ``trajectory.answer``, which calls the channel's own formulas; every
other one (the first of a stream, restarts, bad input, out of range, contact changes,
failed solves) by the channel itself. The stream's state goes from the channel to
the loop (:meth:`_load`) and back (:meth:`_hand_over`) in one place each, so the two make
one stream; a reset or a step of the channel made elsewhere is noticed by its last stamp.
Where numba is missing, or compiling failed, every sample goes through the channel.

Every answer is a ``Reading``, whose ``pose`` is the tracker's ``Pose`` of an OK sample
(built from the compiled pose row only when asked for: a contour wants it at 30 Hz, not
at 1 kHz).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
import math

import numpy as np

from . import jit, tracker as tracker_mod, wrap
from .channel import MuscleChannel, Reading, Status
from .fields import NUMERIC, NUMERIC_READING, Out
from .pose import Model, Pose
from .trajectory import answer, Limits, PoseRow, Solver, State

#: Why the compiled call could not be built in this process (``warm_up``), or None.
COMPILE_ERROR: str | None = None
#: Samples per compiled call of ``run`` (and per step of a progress bar).
CHUNK = 65536


def compiled_ok(channel: MuscleChannel) -> bool:
    """Tell whether the channel's model runs on the compiled loop (shapes.COMPILED, humerus)."""
    model = channel.model
    return jit.JIT and isinstance(model, Model) and model.compiled_newton and COMPILE_ERROR is None


def settings(channel: MuscleChannel) -> tuple:
    """Return the (Solver, Limits, HillParameters) bundles of ``trajectory.answer``."""
    model, tr = channel.model, channel.tracker
    solver = Solver(
        model.surface.kernel_args, model.profile.kernel_args, model.fixed_settings,
        model.drive.kernel_args, tracker_mod.warm_settings(model),
    )  # fmt: skip
    limits = Limits(
        float(tr.min_angle), float(tr.max_angle), float(tr.max_jump),
        float(channel.max_joint_velocity), tracker_mod.RESIDUAL_LIMIT,
        bool(model.surface.contains(*model.drive.o)),
    )  # fmt: skip
    return tuple(solver), tuple(limits), channel.hill.kernel_args


def pose_of(row: np.ndarray, theta: float, o) -> Pose:
    """Return the tracker's Pose of a compiled sample's pose row (``trajectory.PoseRow``)."""
    v = row.tolist()
    z = v[PoseRow.Z:PoseRow.Z + 4]
    return Pose(
        p=float(theta), s_oa=z[0], sigma_a=z[1], sigma_b=z[2], q=z[3], s_ob=v[PoseRow.S_OB],
        strain=z[3], length=v[PoseRow.LENGTH], wrap_angle=v[PoseRow.WRAP_ANGLE],
        dz_dp=tuple(v[PoseRow.DZ:PoseRow.DZ + 4]), dlength_dp=v[PoseRow.DLENGTH],
        residual=v[PoseRow.RESIDUAL], iterations=int(v[PoseRow.ITERATIONS]),
        o=(float(o[0]), float(o[1])), i=tuple(v[PoseRow.I:PoseRow.I + 2]),
        e_cb=tuple(v[PoseRow.E_CB:PoseRow.E_CB + 2]), r_b=tuple(v[PoseRow.R_B:PoseRow.R_B + 2]),
        in_contact=bool(v[PoseRow.IN_CONTACT]), clearance=v[PoseRow.CLEARANCE],
    )  # fmt: skip


@dataclass
class Trajectory:
    """What ``FastChannel.run`` answered, as columns (one row per sample)."""

    values: np.ndarray  # (n, len(fields.NUMERIC)), columns ``fields.Out``
    status: np.ndarray  # uint8
    in_contact: np.ndarray  # bool
    restarted: np.ndarray  # bool
    messages: np.ndarray  # object (str)
    compiled: np.ndarray  # bool: answered by the compiled loop
    poses: np.ndarray  # (n, PoseRow.SIZE) for the compiled samples
    others: dict  # k -> Pose of the OK samples the channel answered
    o: tuple  # the muscle's origin, for the compiled samples' poses

    def column(self, name: str) -> np.ndarray:
        """Return the column of output field ``name`` (``fields.FIELDS``)."""
        if name == 'status':
            return self.status
        if name == 'in_contact':
            return self.in_contact
        if name == 'status_message':
            return self.messages
        return self.values[:, Out[name.upper()]]

    def pose(self, k: int) -> Pose | None:
        """Return the pose of sample k when it is OK (for its contour), else None."""
        if self.compiled[k]:
            return pose_of(self.poses[k], self.values[k, Out.JOINT_POSITION], self.o)
        return self.others.get(k)


class FastChannel:
    """One muscle's channel, its ordinary samples compiled (see the module docstring)."""

    def __init__(self, channel: MuscleChannel, compiled: bool = True):
        self.channel = channel
        self.compiled = 0  # samples answered by the compiled loop
        self.fallbacks = 0  # samples answered by the channel
        self._fast = compiled and compiled_ok(channel)
        self._row = None  # pose row of the last compiled sample, until the tracker takes it
        if not self._fast:
            return
        self._consts = settings(channel)
        self._o = tuple(map(float, channel.model.drive.o))
        self._t, self._theta = np.zeros(1), np.zeros(1)
        self._theta_dot, self._u, self._a = np.zeros(1), np.zeros(1), np.full(1, math.nan)
        self._usable = np.ones(1, dtype=np.bool_)
        self._out = np.zeros((1, len(NUMERIC)))
        self._poses = np.zeros((1, PoseRow.SIZE))
        self._load()

    @property
    def model(self):
        return self.channel.model

    @property
    def is_compiled(self) -> bool:
        """Tell whether ordinary samples go through the compiled loop."""
        return self._fast

    @property
    def tracker(self):
        return self.channel.tracker

    @property
    def restarts(self) -> int:
        return self.channel.restarts

    def reset(self) -> None:
        """Forget the stream (``MuscleChannel.reset``)."""
        self.channel.reset()
        self._row = None

    def continue_from(self, other: 'FastChannel') -> None:
        """Go on with another channel's stream and activation (a new geometry, a new pose)."""
        old, ch = other.channel, self.channel
        ch.activation.a, ch.last_t, ch.last_theta = old.activation.a, old.last_t, old.last_theta
        if self._fast:
            self._load()

    def warm_up(self) -> str | None:
        """
        Compile the loop and the contour's kernel (``wrap.compile_points``).

        The loop is called with a sample marked unusable: nothing is answered or changed.

        Return None, or why the compiled loop cannot be built; then this and every later
        FastChannel of the process answer through the channel (numba can fail to write
        its on-disk cache after a partial upgrade of the sources, and raises then).
        """
        global COMPILE_ERROR
        if self._fast:
            self._usable[0] = False
            try:
                answer(self._t, self._theta, self._theta_dot, self._u, self._a, self._usable,
                       0, self._state.copy(), self._out, self._poses, *self._consts)
                model = self.model
                wrap.compile_points(model.surface, model.profile, wrap.choose(
                    model.integrator, model.surface))
            except Exception as exc:  # noqa: BLE001 - numba's compile and cache errors
                COMPILE_ERROR = f'{type(exc).__name__}: {exc}'
                self._fast = False
            self._usable[0] = True
        return COMPILE_ERROR

    # ---------------------------------------------------------------- the hand-over
    def _load(self) -> None:
        """Take the stream's state from the channel (after it answered, or was reset)."""
        ch = self.channel
        s = np.zeros(State.SIZE)
        if ch.last_t is not None:
            s[State.HAVE_LAST], s[State.LAST_T] = 1.0, ch.last_t
            s[State.LAST_THETA] = ch.last_theta
        s[State.ACTIVATION] = ch.activation.a
        last = ch.tracker.last
        if last is not None:
            s[State.HAVE_POSE], s[State.POSE_THETA] = 1.0, last.p
            s[State.FREE] = 0.0 if last.in_contact else 1.0
            s[State.I:State.I + 2] = last.i
            s[State.CLEARANCE] = last.clearance
            s[State.Z:State.Z + 4] = last.z
            s[State.DZ:State.DZ + 4] = last.dz_dp
            if ch.tracker.previous is not None:
                th0, z0, dz0 = ch.tracker.previous
                s[State.HAVE_PREVIOUS], s[State.PREVIOUS_THETA] = 1.0, th0
                s[State.PREVIOUS_Z:State.PREVIOUS_Z + 4] = z0
                s[State.PREVIOUS_DZ:State.PREVIOUS_DZ + 4] = dz0
        self._state = s
        self._mark = ch.last_t
        self._row = None

    def _store(self, answered: int, row) -> None:
        """Give the channel the state the compiled loop left after ``answered`` samples."""
        ch, s = self.channel, self._state
        ch.last_t = self._mark = float(s[State.LAST_T])
        ch.last_theta = float(s[State.LAST_THETA])
        ch.activation.a = float(s[State.ACTIVATION])
        ch.tracker.warm_solves += answered
        self.compiled += answered
        self._row = row

    def _hand_over(self) -> None:
        """Before the channel answers: give its tracker the last compiled pose."""
        if self._row is not None:
            s, tr = self._state, self.channel.tracker
            tr.last = pose_of(self._row, s[State.POSE_THETA], self._o)
            tr.previous = None
            if s[State.HAVE_PREVIOUS]:
                tr.previous = (float(s[State.PREVIOUS_THETA]),
                               s[State.PREVIOUS_Z:State.PREVIOUS_Z + 4].copy(),
                               s[State.PREVIOUS_DZ:State.PREVIOUS_DZ + 4].copy())
            self._row = None

    def _channel_step(self, t, theta, theta_dot, excitation, error: str = '',
                      activation=None) -> Reading:
        self._hand_over()
        self.fallbacks += 1
        ch = self.channel
        if error:
            r = ch.refuse(t, error, excitation)
        else:
            r = ch.step(t, theta, theta_dot, excitation, activation)
        if self._fast:
            self._load()
        return r

    # ---------------------------------------------------------------- answers
    def refuse(self, t: float, message: str, excitation: float) -> Reading:
        """Return BAD_INPUT for a sample rejected before the channel (the channel's own)."""
        return self.channel.refuse(t, message, excitation)

    def step(self, t: float, theta: float, theta_dot, excitation: float,
             activation: float | None = None) -> Reading:
        """Answer one sample as ``MuscleChannel.step`` does (``theta_dot`` None: not given)."""
        if not self._fast:
            return self._channel_step(t, theta, theta_dot, excitation, activation=activation)
        if self.channel.last_t is not self._mark:
            self._load()  # the channel was reset or stepped elsewhere
        try:
            tf, thf, uf = float(t), float(theta), float(excitation)
            vf = math.nan if theta_dot is None else float(theta_dot)
            af = math.nan if activation is None else float(activation)
        except (TypeError, ValueError):
            return self._channel_step(t, theta, theta_dot, excitation, activation=activation)
        self._t[0], self._theta[0], self._theta_dot[0], self._u[0] = tf, thf, vf, uf
        self._a[0] = af
        if not answer(self._t, self._theta, self._theta_dot, self._u, self._a, self._usable, 0,
                      self._state, self._out, self._poses, *self._consts):
            return self._channel_step(t, theta, theta_dot, excitation, activation=activation)
        row = self._poses[0].copy()
        self._store(1, row)
        values = self._out[0].tolist()  # the float fields in Reading's order (fields.Out)
        return Reading(Status.OK, '', tf, *values, bool(row[PoseRow.IN_CONTACT]),
                       pose_of=partial(pose_of, row, values[Out.JOINT_POSITION], self._o))

    def run(self, t, theta, theta_dot, excitation, errors=None, progress=None,
            chunk: int = CHUNK, activation=None) -> Trajectory:
        """
        Answer a trajectory; ``theta_dot`` NaN means "not given" (estimated).

        ``activation``: None, or the given activation of every sample (NaN: the first-order
        dynamics of the excitation for that sample).
        ``errors``: {sample index: message} of samples refused before the channel (a
        JointState whose arrays do not match), answered BAD_INPUT with that message.
        ``progress(n)`` is called after every ``chunk`` of n samples. On return the channel's
        state is that after the last sample.
        """
        t = np.ascontiguousarray(t, dtype=float)
        n = len(t)
        theta = np.ascontiguousarray(theta, dtype=float)
        theta_dot = np.ascontiguousarray(theta_dot, dtype=float)
        u = np.ascontiguousarray(excitation, dtype=float)
        a_in = (np.full(n, math.nan) if activation is None
                else np.ascontiguousarray(activation, dtype=float))
        errors = errors or {}
        usable = np.ones(n, dtype=np.bool_)
        for k in errors:
            usable[k] = False
        out = Trajectory(
            np.zeros((n, len(NUMERIC))), np.zeros(n, np.uint8), np.zeros(n, bool),
            np.zeros(n, bool), np.full(n, '', dtype=object), np.zeros(n, bool),
            np.zeros((n, PoseRow.SIZE)), {}, self._o if self._fast else (),
        )
        for lo in range(0, n, chunk):
            hi = min(n, lo + chunk)
            k = lo
            while k < hi:
                stop = k
                if self._fast:
                    if self.channel.last_t is not self._mark:
                        self._load()
                    stop = answer(t[:hi], theta[:hi], theta_dot[:hi], u[:hi], a_in[:hi],
                                  usable[:hi], k, self._state, out.values, out.poses,
                                  *self._consts)
                    if stop > k:
                        out.compiled[k:stop] = True
                        out.in_contact[k:stop] = out.poses[k:stop, PoseRow.IN_CONTACT] != 0.0
                        self._store(stop - k, out.poses[stop - 1].copy())
                if stop >= hi:
                    break
                v = theta_dot[stop]
                r = self._channel_step(t[stop], theta[stop], None if math.isnan(v) else v,
                                       u[stop], errors.get(stop, ''), a_in[stop])
                out.values[stop] = [getattr(r, a) for a in NUMERIC_READING]
                out.status[stop], out.in_contact[stop] = int(r.status), r.in_contact
                out.restarted[stop], out.messages[stop] = r.restarted, r.message
                if r.ok:
                    out.others[stop] = r.pose
                k = stop + 1
            if progress is not None:
                progress(hi - lo)
        return out

"""
One muscle's per-sample pipeline: (t, theta, theta_dot, excitation) in, a ``Reading`` out.

``MuscleChannel`` is what the node, ``sweep`` and the offline tools all call. It owns the
state that a stream of samples carries from one sample to the next:

- the :class:`~thickwrap_ros.solver.tracker.Tracker` (warm-started poses), or for a 3-D
  model (``spatial.solve3d.Model3D``) the ``spatial.tracker3d.Tracker3D``;
- the first-order activation state (``muscle.Activation``), or, sample by sample, an
  activation given with the sample (the EMG chain's, ``emg``), which it then follows;
- the stamp and angle of the last accepted sample, for stamp order and the velocity
  estimate.

The stream rules are ``stream.check``'s (the conventions of tf2's buffer for time that
jumps back); on a stamp that goes back the channel resets its tracker, activation and
velocity estimate, marks the reading ``restarted`` and answers the sample as the first of a
new stream. An angle outside the tracker's range is ``OUT_OF_RANGE``.
Force and torque follow from the Hill model (``muscle.muscle_force``), with the torque
tau = F r, r = -dl/dtheta (see ``muscle``). Every numeric field of a ``Reading`` is finite;
fields a failed sample has no value for are 0.0.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math

from . import stream
from .muscle import Activation, HillParameters, muscle_force
from .pose import Model, Pose
from .spatial.solve3d import Model3D
from .spatial.tracker3d import integrator_of, Tracker3D
from .tracker import BAD_INPUT, OK, OUT_OF_RANGE, Sample, Tracker

#: Default largest joint speed accepted [rad/s]; faster input is BAD_INPUT.
MAX_JOINT_VELOCITY = 50.0
#: The warm-up's second angle, past mid-range [rad]: a warm step (a 1 kHz sample at 1 rad/s).
WARM_UP_STEP = 1e-3


class Status(enum.IntEnum):
    """Status of a reading; the values are those of ``thickwrap_msgs/MuscleState``."""

    OK = 0
    OUT_OF_RANGE = 1
    SOLVER_FAILED = 2
    BAD_INPUT = 3


_FROM_TRACKER = {OK: Status.OK, OUT_OF_RANGE: Status.OUT_OF_RANGE, BAD_INPUT: Status.BAD_INPUT}


@dataclass(slots=True)
class Reading:
    """
    The answer to one sample. SI units; every number finite (0.0 where undefined).

    Its fields are those of ``fields.FIELDS`` (by ``Field.reading``), with the stamp ``t``
    and the pose. The float fields follow ``t`` in table order (``fields.NUMERIC_READING``,
    a test pins it), so that the compiled loop's row ``fields.Out`` gives them positionally.
    A reading is not changed once made (it is not frozen: a frozen dataclass' constructor
    costs four times as much, on the node's per-sample path).
    """

    status: Status
    message: str
    t: float  # stamp [s]
    theta: float  # joint angle the reading is for [rad]
    theta_dot: float  # joint velocity used (given or estimated) [rad/s]
    length: float = 0.0  # centerline length [m]
    length_rate: float = 0.0  # dl/dt [m/s]
    moment_arm: float = 0.0  # -dl/dtheta [m]
    line_of_action_moment_arm: float = 0.0  # lever of the free line B -> I [m]
    strain: float = 0.0
    excitation: float = 0.0  # neural excitation u, 0..1
    activation: float = 0.0  # activation a after the first-order dynamics, 0..1
    force: float = 0.0  # Hill force along the tendon [N]
    passive_force: float = 0.0  # [N]
    torque: float = 0.0  # F * moment_arm [N m]
    normalized_fiber_length: float = 0.0
    wrap_angle: float = 0.0  # [rad]
    in_contact: bool = False
    restarted: bool = False  # this sample began a new stream (its stamp went back)
    sample: Sample | None = None  # the tracker's pose and joint quantities (channel, OK)
    pose_of: object = None  # a compiled OK sample: called with no argument, gives its Pose

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    @property
    def pose(self) -> Pose | None:
        """Return the pose of an OK sample (for its contour), None otherwise."""
        if self.sample is not None:
            return self.sample.pose
        return self.pose_of() if self.pose_of is not None else None


def _finite(x: float) -> float:
    return x if math.isfinite(x) else 0.0


class MuscleChannel:
    """The per-sample pipeline of one muscle; see the module docstring."""

    def __init__(
        self,
        model: Model,
        hill: HillParameters,
        min_angle: float,
        max_angle: float,
        max_joint_velocity: float = MAX_JOINT_VELOCITY,
        integrator: str = 'auto',
    ):
        """``integrator``: the model file's choice, which picks a 3-D model's warm step."""
        if not (math.isfinite(max_joint_velocity) and max_joint_velocity > 0.0):
            raise ValueError(f'max_joint_velocity must be > 0, got {max_joint_velocity!r}')
        if isinstance(model, Model3D):
            self.tracker = Tracker3D(model, min_angle=min_angle, max_angle=max_angle,
                                     integrator=integrator_of(integrator))
        else:
            self.tracker = Tracker(model, min_angle=min_angle, max_angle=max_angle)
        self.hill = hill
        self.max_joint_velocity = float(max_joint_velocity)
        self.activation = Activation(hill)
        self.last_t: float | None = None
        self.last_theta: float | None = None
        self.restarts = 0

    @property
    def model(self) -> Model:
        return self.tracker.model

    def reset(self) -> None:
        """Forget the stream: tracker, activation state and velocity estimate."""
        self.tracker.reset()
        self.activation = Activation(self.hill)
        self.last_t = None
        self.last_theta = None

    def warm_up(self) -> None:
        """
        Answer mid-range and a step on, 1 ms later, then forget the stream.

        Every compiled function a sample takes (the tracker's cold and warm step, the
        checks, the activation, the Hill model) is then loaded: a stream's first sample is a
        cold solve (about 0.7 ms), not also the loading of numba's cache (about 20 ms).
        """
        mid = 0.5 * (self.tracker.min_angle + self.tracker.max_angle)
        self.step(0.0, mid, None, 0.5)
        self.step(1e-3, mid + WARM_UP_STEP, None, 0.5)
        self.reset()

    def step(self, t: float, theta: float, theta_dot: float | None, excitation: float,
             activation: float | None = None) -> Reading:
        """
        Answer one sample; never raises for any float input.

        ``activation`` None or NaN: the activation follows the excitation through the
        first-order dynamics; otherwise it is that value, clamped to [0, 1] (the excitation
        is then only reported).
        """
        t, theta = float(t), float(theta)
        u = float(excitation)
        a_now = self.activation.a
        given = theta_dot is not None
        td = float(theta_dot) if given else math.nan
        code, theta_dot, uc = self._check(t, theta, td, given, u)
        restarted = False
        if code == stream.RESTART:
            self.reset()
            self.restarts += 1
            restarted = True
            a_now = self.activation.a
            code, theta_dot, uc = self._check(t, theta, td, given, u)
        if code != stream.ACCEPT:
            return self._fail(Status.BAD_INPUT, self._reason(code, t, theta, td, u, theta_dot),
                              t, theta, u, a_now)
        u = uc
        dt = t - self.last_t if self.last_t is not None else 0.0
        if activation is None or math.isnan(activation):
            act = self.activation.step(u, dt)
        else:
            act = self.activation.a = min(1.0, max(0.0, float(activation)))
        self.last_t, self.last_theta = t, theta
        res = self.tracker.try_update(theta, theta_dot)
        if res.sample is None:
            status = _FROM_TRACKER.get(res.status, Status.SOLVER_FAILED)
            return self._fail(status, res.message, t, theta, u, act, theta_dot, restarted)
        smp = res.sample
        p = smp.pose
        hill = muscle_force(act, p.length, smp.length_rate, self.hill)
        torque = hill.force * smp.moment_arm
        if not all(
            math.isfinite(v)
            for v in (hill.force, hill.passive_force, torque, hill.normalized_fiber_length)
        ):
            self.tracker.reset()
            return self._fail(
                Status.SOLVER_FAILED,
                'muscle model returned a non-finite value',
                t,
                theta,
                u,
                act,
                theta_dot,
                restarted,
            )
        return Reading(
            Status.OK, '', t, theta, theta_dot,
            p.length, smp.length_rate, smp.moment_arm, smp.line_of_action_moment_arm,
            p.strain, u, act, hill.force, hill.passive_force, torque,
            hill.normalized_fiber_length, p.wrap_angle, bool(p.in_contact), restarted, smp,
        )  # fmt: skip

    def _check(self, t, theta, theta_dot, given, u):
        """``stream.check`` against the channel's last accepted sample."""
        have = self.last_t is not None
        return stream.check(have, self.last_t if have else 0.0,
                            self.last_theta if have else 0.0, t, theta, theta_dot, given, u,
                            self.max_joint_velocity)

    def _reason(self, code: int, t, theta, theta_dot, u, velocity) -> str:
        """Say why ``stream.check`` refused a sample."""
        if code == stream.BAD_STAMP:
            return f'stamp is {t}'
        if code == stream.REPEAT:
            return f'stamp {t:.9f} s repeats the previous one'
        if code == stream.BAD_ANGLE:
            return f'joint position is {theta}'
        if code == stream.BAD_EXCITATION:
            return f'excitation is {u}'
        if code == stream.BAD_VELOCITY:
            return f'joint velocity is {theta_dot}'
        return (f'joint velocity {velocity:.4g} rad/s beyond max_joint_velocity '
                f'{self.max_joint_velocity} rad/s')

    def refuse(self, t: float, message: str, excitation: float) -> Reading:
        """Return a BAD_INPUT reading for a sample rejected before it reaches the channel."""
        return self._fail(Status.BAD_INPUT, message, t, 0.0, excitation, self.activation.a)

    @staticmethod
    def _fail(status, message, t, theta, u, act, theta_dot=0.0, restarted=False) -> Reading:
        return Reading(
            status, message, _finite(t), _finite(theta), _finite(theta_dot),
            excitation=min(1.0, max(0.0, _finite(u))), activation=_finite(act),
            restarted=restarted,
        )  # fmt: skip

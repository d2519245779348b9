"""
Following a moving humerus: warm-started solves over a stream of (theta, theta_dot).

Each update predicts the unknowns from the previous pose's velocity-level solution,
z(theta) ~ z_prev + dz/dtheta (theta - theta_prev), and corrects with Newton. It solves
cold when there is no previous pose, when the jump exceeds ``max_jump`` or when the warm
correction fails. Contact changes (touchdown, lift-off) are detected by the sign of the
wrapped arc and the gap, and located by root finding (``contact.locate_transition``).
``try_update`` never raises: it returns an ``Outcome`` with an explicit status.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from . import constraints, contact, fast, pose as pose_mod, warm, wrap
from .drives import DriveState, HumerusDrive
from .jit import jit
from .pose import Model, Pose, SolveError

#: Largest angle step [rad] that is still warm-started.
MAX_WARM_JUMP = math.radians(10.0)
#: Newton iterations allowed for a warm correction before falling back to a cold solve.
WARM_MAX_ITER = 8
#: A result whose max|g| exceeds RESIDUAL_LIMIT * l0 is reported as failed.
RESIDUAL_LIMIT = 1e-9

OK, OUT_OF_RANGE, SOLVER_FAILED, BAD_INPUT = 'OK', 'OUT_OF_RANGE', 'SOLVER_FAILED', 'BAD_INPUT'


@dataclass(frozen=True)
class Sample:
    """One tracked pose with the joint-level quantities."""

    pose: Pose
    theta: float
    moment_arm: float  # r = -dl/dtheta (velocity level)
    line_of_action_moment_arm: float  # (I - J) x e_CB: lever of the free line B -> I
    length_rate: float  # -r theta_dot (0 when theta_dot is unknown)
    cold: bool
    transition: float | None = None  # theta of a touchdown/lift-off since the last sample


@dataclass(frozen=True)
class Outcome:
    status: str
    message: str
    sample: Sample | None


def line_of_action_moment_arm(pose: Pose, drive: HumerusDrive) -> float:
    """
    Signed distance from J to the free line B -> I, positive when pulling abducts, times k.

    k = ``drive.rhythm`` is dphi/dtheta, so the value is -e_CB . dI/dtheta, the arm about
    the joint angle theta (k = 1: the distance itself). For a thin, inextensible string it
    equals -dl/dtheta; for a thick, stretching muscle the two differ because the wrap and
    the cross-section change with theta.
    """
    return lever(pose.i, drive.j, pose.e_cb, drive.rhythm)


@jit
def lever(i, j, e_cb, rhythm):
    """Return k (I - J) x e_CB: ``line_of_action_moment_arm`` from plain tuples."""
    return rhythm * ((i[0] - j[0]) * e_cb[1] - (i[1] - j[1]) * e_cb[0])


def warm_settings(model: Model) -> tuple:
    """Return the ``fast.NewtonSettings`` of a warm correction, as a plain tuple."""
    return tuple(fast.NewtonSettings(model.tol * model.profile.l0, WARM_MAX_ITER,
                                     wrap.MAX_WRAP_SIGMA, pose_mod.MIN_DAMPING))


class Tracker:
    """Warm-started solves over a stream of humerus angles."""

    def __init__(
        self,
        model: Model,
        max_jump: float = MAX_WARM_JUMP,
        min_angle: float = -math.inf,
        max_angle: float = math.inf,
    ):
        self._check_model(model)
        if not min_angle < max_angle:
            raise ValueError(f'min_angle {min_angle!r} must be < max_angle {max_angle!r}')
        self.model = model
        self.max_jump = max_jump
        self.min_angle = min_angle
        self.max_angle = max_angle
        self.last: Pose | None = None
        #: (theta, z, dz/dtheta) of the pose before ``last`` when it was wrapped, else None:
        #: the Hermite predictor's second point (``warm``)
        self.previous: tuple | None = None
        self.warm_solves = 0
        self.cold_solves = 0
        self.warm_failures = 0
        self.transitions: list[float] = []

    def reset(self) -> None:
        self.last = None
        self.previous = None

    def _warm_lean(self, theta: float, last: Pose) -> Pose:
        """Update a wrapped pose by ``warm.warm`` (the compiled loop's own step)."""
        model = self.model
        have0 = self.previous is not None
        th0, z0, dz0 = self.previous if have0 else (0.0, np.zeros(4), np.zeros(4))
        status, its, z, _, g, G_z, G_p, w, ds = warm.warm(
            model.surface.kernel_args, model.profile.kernel_args, model.fixed_settings,
            model.drive.kernel_args, float(theta), float(last.p), last.z,
            last.z_dot_array(), have0, float(th0), z0, dz0, warm_settings(model),
        )  # fmt: skip
        if status == warm.WARM_SINGULAR:
            raise SolveError('singular constraint Jacobian')
        if status != fast.WRAP_OK:
            raise SolveError(fast.failure(fast.Newton(status, its, z, g, G_z, G_p,
                                                      fast.to_wrap(w), DriveState(*ds))))
        ds = DriveState(*ds)
        ev = constraints.Evaluation(g, G_z, G_p, fast.to_wrap(w), ds.eps, ds)
        return model.pose(theta, z, ev, its)

    def _newton_pose(self, theta: float, guess) -> Pose:
        """Correct ``guess`` by the warm Newton iteration; return its pose."""
        z, ev, its = self.model.newton(guess, theta, max_iter=WARM_MAX_ITER)
        return self.model.pose(theta, z, ev, its)

    def _warm(self, theta: float, last: Pose) -> Pose:
        model = self.model
        if not last.in_contact:  # on the lean path the gap is bounded from the last pose
            free, g = contact.straight(model, theta, last if model.lean else None)
            if g >= -contact.GAP_TOL * model.profile.l0:
                return free
            pose = self._newton_pose(theta, free.z)  # touchdown: from the touching point
        elif model.lean:
            pose = self._warm_lean(theta, last)
        else:
            pose = self._newton_pose(theta, last.z + (theta - last.p) * last.z_dot_array())
        if pose.sigma_b < pose.sigma_a:  # lift-off: the wrap continued to a negative arc
            free, g = contact.straight(model, theta)
            if g >= -contact.GAP_TOL * model.profile.l0:
                return free
            raise SolveError('negative wrapped arc while the straight muscle cuts in')
        return pose

    # The hooks a tracker over another kind of model (``spatial.tracker3d``) replaces.
    #: Errors of a pose outside the model: the first is re-raised by a warm solve; each one
    #: is an OUT_OF_RANGE outcome.
    out_of_range: tuple = (contact.OutOfRange,)

    @staticmethod
    def _check_model(model) -> None:
        if not isinstance(model.drive, HumerusDrive):
            raise TypeError('Tracker needs a model driven by HumerusDrive')

    def _check(self, theta: float) -> None:
        contact.check_pose_inputs(self.model, theta)

    def _cold(self, theta: float) -> Pose:
        return contact.solve(self.model, theta)

    def _locate(self, theta_a: float, theta_b: float) -> float:
        return contact.locate_transition(self.model, theta_a, theta_b)

    @staticmethod
    def _angle(pose: Pose) -> float:
        return pose.p

    def _sample(self, pose: Pose, theta: float, theta_dot, cold: bool, transition) -> Sample:
        r = -pose.dlength_dp
        rate = -r * theta_dot if theta_dot is not None and math.isfinite(theta_dot) else 0.0
        return Sample(pose, theta, r, line_of_action_moment_arm(pose, self.model.drive), rate,
                      cold, transition)

    @staticmethod
    def _second_point(last: Pose | None) -> tuple | None:
        """Return ``previous`` for the next update: the pose before it, when it was wrapped."""
        if last is None or not last.in_contact:
            return None
        return (last.p, last.z, last.z_dot_array())

    @staticmethod
    def _values(smp: Sample) -> tuple:
        """Return the values of a sample that must be finite."""
        p = smp.pose
        return (p.length, smp.length_rate, smp.moment_arm, smp.line_of_action_moment_arm,
                p.strain, p.wrap_angle, p.residual)

    # ---------------------------------------------------------------- the loop
    def _solve(self, theta: float) -> tuple[Pose, bool]:
        last = self.last
        self._check(theta)
        if last is not None and abs(theta - self._angle(last)) <= self.max_jump:
            try:
                pose = self._warm(theta, last)
                self.warm_solves += 1
                return pose, False
            except self.out_of_range[0]:
                raise
            except (SolveError, ArithmeticError, ValueError):
                self.warm_failures += 1
        pose = self._cold(theta)
        self.cold_solves += 1
        return pose, True

    def update(self, theta: float, theta_dot: float | None = None) -> Sample:
        """Solve the pose at theta; raise SolveError (OutOfRange) or ValueError when impossible."""
        if not math.isfinite(theta):
            raise ValueError(f'theta must be finite, got {theta!r}')
        last = self.last
        pose, cold = self._solve(theta)
        transition = None
        if last is not None and last.in_contact != pose.in_contact:
            try:
                transition = self._locate(self._angle(last), theta)
                self.transitions.append(transition)
            except (ValueError, SolveError, ArithmeticError):
                transition = None
        self.last = pose
        self.previous = self._second_point(last)
        return self._sample(pose, theta, theta_dot, cold, transition)

    def try_update(self, theta: float, theta_dot: float | None = None) -> Outcome:
        """``update`` that never raises: every failure comes back as an explicit status."""
        try:
            theta = float(theta)
            if theta_dot is not None:
                theta_dot = float(theta_dot)
        except (TypeError, ValueError):
            return Outcome(BAD_INPUT, f'angle {theta!r} is not a number', None)
        if not math.isfinite(theta):
            return Outcome(BAD_INPUT, f'angle is {theta}', None)
        if not self.min_angle <= theta <= self.max_angle:
            self.reset()
            return Outcome(
                OUT_OF_RANGE,
                f'angle {theta:.4f} rad outside [{self.min_angle}, {self.max_angle}]',
                None,
            )
        try:
            smp = self.update(theta, theta_dot)
        except self.out_of_range as exc:
            self.reset()
            return Outcome(OUT_OF_RANGE, str(exc), None)
        except (SolveError, ArithmeticError, ValueError, ZeroDivisionError, OverflowError) as exc:
            self.reset()
            return Outcome(SOLVER_FAILED, f'no solution at {theta:.4f} rad: {exc}', None)
        if not all(math.isfinite(v) for v in self._values(smp)):
            self.reset()
            return Outcome(SOLVER_FAILED, 'solver returned a non-finite value', None)
        residual = smp.pose.residual
        if residual > RESIDUAL_LIMIT * self.model.profile.l0:
            self.reset()
            return Outcome(SOLVER_FAILED, f'residual {residual:.3g} above the limit', None)
        return Outcome(OK, '', smp)

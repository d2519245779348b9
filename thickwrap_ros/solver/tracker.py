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

from . import contact
from .drives import HumerusDrive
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
    j = drive.j
    dx, dy = pose.i[0] - j[0], pose.i[1] - j[1]
    return drive.rhythm * (dx * pose.e_cb[1] - dy * pose.e_cb[0])


class Tracker:
    """Warm-started solves over a stream of humerus angles."""

    def __init__(
        self,
        model: Model,
        max_jump: float = MAX_WARM_JUMP,
        min_angle: float = -math.inf,
        max_angle: float = math.inf,
    ):
        if not isinstance(model.drive, HumerusDrive):
            raise TypeError('Tracker needs a model driven by HumerusDrive')
        if not min_angle < max_angle:
            raise ValueError(f'min_angle {min_angle!r} must be < max_angle {max_angle!r}')
        self.model = model
        self.max_jump = max_jump
        self.min_angle = min_angle
        self.max_angle = max_angle
        self.last: Pose | None = None
        self.warm_solves = 0
        self.cold_solves = 0
        self.warm_failures = 0
        self.transitions: list[float] = []

    def reset(self) -> None:
        self.last = None

    def _warm(self, theta: float, last: Pose) -> Pose:
        model = self.model
        if not last.in_contact:
            free, g = contact.straight(model, theta)
            if g >= -contact.GAP_TOL * model.profile.l0:
                return free
            guess = free.z  # touchdown: start from the touching point
        else:
            guess = last.z + (theta - last.p) * last.z_dot_array()
        z, ev, its = model.newton(guess, theta, max_iter=WARM_MAX_ITER)
        pose = model.pose(theta, z, ev, its)
        if pose.sigma_b < pose.sigma_a:  # lift-off: the wrap continued to a negative arc
            free, g = contact.straight(model, theta)
            if g >= -contact.GAP_TOL * model.profile.l0:
                return free
            raise SolveError('negative wrapped arc while the straight muscle cuts in')
        return pose

    def _solve(self, theta: float) -> tuple[Pose, bool]:
        last = self.last
        contact.check_pose_inputs(self.model, theta)
        if last is not None and abs(theta - last.p) <= self.max_jump:
            try:
                pose = self._warm(theta, last)
                self.warm_solves += 1
                return pose, False
            except contact.OutOfRange:
                raise
            except (SolveError, ArithmeticError, ValueError):
                self.warm_failures += 1
        pose = contact.solve(self.model, theta)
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
                transition = contact.locate_transition(self.model, last.p, theta)
                self.transitions.append(transition)
            except (ValueError, SolveError, ArithmeticError):
                transition = None
        self.last = pose
        r = -pose.dlength_dp
        rate = -r * theta_dot if theta_dot is not None and math.isfinite(theta_dot) else 0.0
        return Sample(
            pose,
            theta,
            r,
            line_of_action_moment_arm(pose, self.model.drive),
            rate,
            cold,
            transition,
        )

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
        except contact.OutOfRange as exc:
            self.reset()
            return Outcome(OUT_OF_RANGE, str(exc), None)
        except (SolveError, ArithmeticError, ValueError, ZeroDivisionError, OverflowError) as exc:
            self.reset()
            return Outcome(SOLVER_FAILED, f'no solution at {theta:.4f} rad: {exc}', None)
        p = smp.pose
        values = (
            p.length,
            smp.length_rate,
            smp.moment_arm,
            smp.line_of_action_moment_arm,
            p.strain,
            p.wrap_angle,
            p.residual,
        )
        if not all(math.isfinite(v) for v in values):
            self.reset()
            return Outcome(SOLVER_FAILED, 'solver returned a non-finite value', None)
        if p.residual > RESIDUAL_LIMIT * self.model.profile.l0:
            self.reset()
            return Outcome(SOLVER_FAILED, f'residual {p.residual:.3g} above the limit', None)
        return Outcome(OK, '', smp)

"""Following a moving humerus: warm-started solves over a stream of (theta, theta_dot).

Each update predicts the unknowns from the previous pose's velocity-level solution,
z(theta) ~ z_prev + dz/dtheta (theta - theta_prev), and corrects with Newton. It solves
cold when there is no previous pose, when the jump exceeds ``max_jump`` or when the warm
correction fails.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .drives import HumerusDrive
from .pose import Model, Pose, SolveError

#: Largest angle step [rad] that is still warm-started.
MAX_WARM_JUMP = math.radians(10.0)
#: Newton iterations allowed for a warm correction before falling back to a cold solve.
WARM_MAX_ITER = 8


@dataclass(frozen=True)
class Sample:
    """One tracked pose with the joint-level quantities."""

    pose: Pose
    theta: float
    moment_arm: float                 # r = -dl/dtheta (velocity level)
    line_of_action_moment_arm: float  # (I - J) x e_CB: lever of the free line B -> I
    length_rate: float                # -r theta_dot (0 when theta_dot is unknown)
    cold: bool


def line_of_action_moment_arm(pose: Pose, j) -> float:
    """Signed distance from J to the free line B -> I, positive when pulling abducts.

    For a thin, inextensible string it equals -dl/dtheta; for a thick, stretching muscle
    the two differ because the wrap and the cross-section change with theta.
    """
    dx, dy = pose.i[0] - j[0], pose.i[1] - j[1]
    return dx * pose.e_cb[1] - dy * pose.e_cb[0]


class Tracker:
    def __init__(self, model: Model, max_jump: float = MAX_WARM_JUMP):
        if not isinstance(model.drive, HumerusDrive):
            raise TypeError('Tracker needs a model driven by HumerusDrive')
        self.model = model
        self.max_jump = max_jump
        self.last: Pose | None = None
        self.warm_solves = 0
        self.cold_solves = 0
        self.warm_failures = 0

    def reset(self) -> None:
        self.last = None

    def _solve(self, theta: float) -> tuple[Pose, bool]:
        last = self.last
        if last is not None and abs(theta - last.p) <= self.max_jump:
            guess = last.z + (theta - last.p) * last.z_dot_array()
            try:
                z, ev, its = self.model.newton(guess, theta, max_iter=WARM_MAX_ITER)
                self.warm_solves += 1
                return self.model.pose(theta, z, ev, its), False
            except (SolveError, ArithmeticError, ValueError):
                self.warm_failures += 1
        pose = self.model.solve(theta)
        self.cold_solves += 1
        return pose, True

    def update(self, theta: float, theta_dot: float | None = None) -> Sample:
        """Solve the pose at theta. Raises SolveError (or ValueError) when impossible."""
        if not math.isfinite(theta):
            raise ValueError(f'theta must be finite, got {theta!r}')
        pose, cold = self._solve(theta)
        self.last = pose
        r = -pose.dlength_dp
        rate = -r * theta_dot if theta_dot is not None and math.isfinite(theta_dot) else 0.0
        return Sample(pose, theta, r, line_of_action_moment_arm(pose, self.model.drive.j), rate, cold)

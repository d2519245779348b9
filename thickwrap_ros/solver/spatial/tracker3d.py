"""
Following the joint angle over a 3-D surface: warm-started solves with an explicit status.

Each update predicts the unknowns from the previous pose's velocity level,
z(theta) ~ z_prev + dz/dtheta (theta - theta_prev) (on a sphere the chart turns by the
predicted rotation), and corrects with Newton (``solve3d``). It solves cold when there is no
previous pose, when the step exceeds ``max_jump`` or when the warm correction fails.
Lift-off is the wrapped solution reaching sigma_B < sigma_A, touchdown the free strand's gap
falling below zero (``free3d``); both are located by root finding. The loop and its
statuses are ``solver.tracker.Tracker``'s (``try_update`` never raises); this module gives
its 3-D hooks.

With ``integrator='fast'`` the warm update is the compiled one (``loop3d.step``, through
``fast3d``), wrapped or free, across lift-off and touchdown, and the transition's angle is
located compiled too (``loop3d.locate``); ``run`` answers a stream of angles in the compiled
loop (``loop3d.track``). Cold starts and failed steps take the reference path either way.
"""

from __future__ import annotations

import math

import numpy as np

from . import fast3d, free3d
from .solve3d import Model3D, OutOfRange3, Pose3
from .surfaces import SurfaceError
from .. import jit
from ..pose import SolveError
from ..tracker import BAD_INPUT, OK, OUT_OF_RANGE, SOLVER_FAILED  # noqa: F401 - re-exported
from ..tracker import Sample, Tracker, WARM_MAX_ITER

#: The warm step's integrators: scipy's DOP853 on the reference path, or compiled.
REFERENCE, FAST = 'reference', 'fast'
INTEGRATORS = (REFERENCE, FAST)


def integrator_of(choice: str) -> str:
    """
    Return the 3-D warm step for a model file's ``integrator`` (the planar choice).

    'reference' keeps the reference path; 'auto', 'lean' and 'fast' take the compiled step
    where numba is available (``jit.JIT``).
    """
    return FAST if choice != REFERENCE and jit.JIT else REFERENCE


class Tracker3D(Tracker):
    """Warm-started solves over a stream of joint angles (the loop of ``solver.tracker``)."""

    out_of_range = (OutOfRange3, SurfaceError)  # SurfaceError: e.g. O, I, centre collinear

    def __init__(self, model, *args, integrator: str = REFERENCE, **kwargs):
        super().__init__(model, *args, **kwargs)
        if integrator not in INTEGRATORS:
            raise ValueError(f'unknown integrator {integrator!r}; use one of {INTEGRATORS}')
        self.integrator = integrator
        #: the compiled functions' bundles of the model (``fast3d.args``), on 'fast'
        self.bundles = fast3d.args(model, WARM_MAX_ITER) if integrator == FAST else None

    def run(self, theta) -> fast3d.Run:
        """Answer every angle of ``theta`` in turn (``fast3d.run``: compiled on 'fast')."""
        if self.integrator == FAST:
            return fast3d.run(self, theta)
        return fast3d.run_reference(self, theta)

    @staticmethod
    def _check_model(model) -> None:
        if not isinstance(model, Model3D):
            raise TypeError('Tracker3D needs a Model3D')

    def _warm(self, theta: float, last: Pose3) -> Pose3:
        model = self.model
        tol = free3d.GAP_TOL * model.profile.l0
        if self.integrator == FAST:
            return fast3d.step_pose(model, self.bundles, theta, last, self.previous)
        if not last.in_contact:
            free, g = free3d.straight(model, theta)
            if g >= -tol:
                return free
            z, ev, its = model.newton(free.chart, np.array(free.z), theta,
                                      max_iter=WARM_MAX_ITER)
        else:
            z0 = np.array(last.z) + (theta - last.theta) * np.array(last.dz_dtheta)
            z, ev, its = model.newton(last.chart, z0, theta, max_iter=WARM_MAX_ITER)
        return self._checked(theta, model.pose(theta, z, ev, its))

    def _checked(self, theta: float, pose: Pose3) -> Pose3:
        """Return the wrapped ``pose``, or the free strand where its arc turned negative."""
        model = self.model
        tol = free3d.GAP_TOL * model.profile.l0
        if pose.sigma_b < pose.sigma_a:
            free, g = free3d.straight(model, theta)
            if g >= -tol:
                return free
            raise SolveError('negative wrapped arc while the straight strand cuts in')
        free3d.check_strain(model, pose.strain)
        return pose

    def _check(self, theta: float) -> None:
        free3d.check_ends(self.model, theta)

    def _cold(self, theta: float) -> Pose3:
        return free3d.solve(self.model, theta)

    def _locate(self, theta_a: float, theta_b: float) -> float:
        if self.integrator == FAST:
            return fast3d.locate(self.bundles, theta_a, theta_b)
        return free3d.locate_transition(self.model, theta_a, theta_b)

    @staticmethod
    def _angle(pose: Pose3) -> float:
        return pose.theta

    def _sample(self, pose: Pose3, theta: float, theta_dot, cold: bool, transition) -> Sample:
        known = theta_dot is not None and math.isfinite(theta_dot)
        rate = pose.length_rate(theta_dot) if known else 0.0
        return Sample(pose, theta, pose.moment_arm, pose.line_of_action_moment_arm, rate, cold,
                      transition)

    def _second_point(self, last: Pose3 | None) -> tuple | None:
        """
        Return the pose before the next one, for the compiled step's Hermite predictor.

        (theta, z, dz/dtheta) of ``last`` when it was wrapped, on 'fast'; None otherwise: the
        reference warm step predicts linearly, from the last pose alone.
        """
        if self.integrator != FAST or last is None or not last.in_contact:
            return None
        return (last.theta, np.array(last.z), np.array(last.dz_dtheta))

    @staticmethod
    def _values(smp: Sample) -> tuple:
        p = smp.pose
        return (p.length, smp.length_rate, smp.moment_arm, smp.line_of_action_moment_arm,
                p.strain, p.residual)


def warm_up() -> None:
    """
    Run every compiled function of the 3-D path once (compiles them with numba).

    A strand over a sphere and over an oblique circular cylinder, each up across its
    lift-off and back down across its touchdown, through the per-sample step (the
    transitions located) and the compiled loop (``tools.compile``).
    """
    from .drive import JointDrive
    from .surfaces import Cylinder, Sphere
    from ..thickness import curved_parabola

    axis = np.array([0.15, 0.1, -1.0]) / math.sqrt(1.0325)
    ref = np.array([0.0, -1.0, 0.0]) + 0.0984135662610246 * axis  # made perpendicular to it
    drive = JointDrive([0.02, 0.045, 0.012], [-0.015, 0.0, -0.004], axis, 0.11, 0.005, 0.01,
                       ref / np.linalg.norm(ref))
    prof = curved_parabola(0.006, 0.65, 0.16, 0.3)
    theta = np.concatenate([np.arange(-0.2, 2.0, 0.05), np.arange(2.0, 0.9, -0.05)])
    tilted = np.array([0.2, 0.0, 1.0]) / math.sqrt(1.04)
    for surface, hint in ((Sphere([0.0, 0.0, 0.003], 0.03), None),
                          (Cylinder([0.0, 0.0, 0.0], tilted, 0.03), [0.0, 0.0, 1.0])):
        model = Model3D(surface, prof, drive, wrap_axis=hint)
        tracker = Tracker3D(model, integrator='fast')
        for th in theta:
            tracker.try_update(th)
        Tracker3D(model, integrator='fast').run(theta)

"""
The compiled path of the 3-D tracker: a ``Model3D``'s bundles and the compiled step's results.

``kernels``, ``straight3d`` and ``loop3d`` hold the compiled functions; this module turns a
``Model3D`` into the plain tuples they take (``args``), the compiled step's ``kernels.Row``
into a ``solve3d.Pose3`` (``step_pose``, which ``tracker3d.Tracker3D`` calls with
``integrator='fast'``, wrapped or free, across lift-off and touchdown; ``locate``, the angle
of such a transition), and runs the compiled loop over a stream of angles with the reference
tracker taking every sample the loop does not answer (``run``): the first one (a cold
solve), a failed or inaccurate step, and what ``loop3d`` lists.

The inner integration takes the planar fast path's fixed steps (``wrap.FIXED_SETTINGS``: the
DOP853 tableau, steps of at most ``wrap.FIXED_MAX_STEP``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import free3d, kernels, loop3d, straight3d
from .geometry import Chart, chart_for, SPHERE
from .solve3d import Model3D, Pose3
from .surfaces import Sphere
from ..fast import NewtonSettings
from ..pose import MIN_DAMPING, SolveError
from ..tracker import RESIDUAL_LIMIT
from ..wrap import FIXED_SETTINGS, MAX_WRAP_SIGMA

#: The fixed-step settings (``kernel.FixedStep``) of the compiled inner integration.
FIXED = FIXED_SETTINGS

#: Why a compiled step failed, by its ``kernels`` status.
MESSAGES = {
    kernels.BAD_START: 'starting point outside the model',
    kernels.SINGULAR: 'singular constraint Jacobian',
    kernels.LEFT_DOMAIN: 'Newton step left the domain of the model',
    kernels.NOT_CONVERGED: 'Newton did not converge',
    straight3d.COLLINEAR: "the origin, the insertion and the sphere's centre are collinear",
    loop3d.CUTS_IN: 'negative wrapped arc while the straight strand cuts in',
}


class Args(NamedTuple):
    """A ``Model3D`` as the compiled functions take it (``args``)."""

    prof: tuple  # Profile.kernel_args
    fixed: tuple  # FIXED
    drive: tuple  # kernels.joint_args
    settings: tuple  # fast.NewtonSettings
    base: tuple  # base_chart(model).kernel_args
    hint: tuple  # (given, the wrap axis): straight3d.chart_at


def base_chart(model: Model3D) -> Chart:
    """
    Return the chart ``straight3d.chart_at`` starts from: a cylinder's, or a sphere's centre.

    A cylinder's chart does not change with the angle (``geometry.chart_for``); a sphere's
    basis is made at each angle from O and I, so here it is the world's.
    """
    s = model.surface
    if isinstance(s, Sphere):
        return Chart(SPHERE, (s.radius, s.radius), s.centre, np.array([1.0, 0.0, 0.0]),
                     np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]))
    return chart_for(s, None, None, model.wrap_axis)


def args(model: Model3D, max_iter: int) -> Args:
    """Return the bundles of ``model``, Newton capped at ``max_iter`` iterations."""
    settings = tuple(NewtonSettings(model.tol * model.profile.l0, int(max_iter),
                                    MAX_WRAP_SIGMA, MIN_DAMPING))
    axis = model.wrap_axis
    hint = (axis is not None, tuple(float(v) for v in (axis if axis is not None else (0, 0, 0))))
    return Args(model.profile.kernel_args, FIXED, kernels.joint_args(model.drive), settings,
                base_chart(model).kernel_args, hint)


def chart_of(chart: Chart, row: np.ndarray) -> Chart:
    """Return ``chart`` with the basis of a result row (turned, on a sphere)."""
    R = kernels.Row
    e1 = np.array(row[R.E1:R.E1 + 3])
    e2 = np.array(row[R.E2:R.E2 + 3])
    a = np.array(row[R.A:R.A + 3])
    return Chart(chart.kind, chart.section, chart.origin, e1, e2, a)


def pose_of(model: Model3D, chart: Chart, theta: float, row: np.ndarray) -> Pose3:
    """Return the ``Pose3`` of an answered row (``kernels.Row``) on the last pose's chart."""
    R = kernels.Row

    def vec(col):
        return tuple(float(v) for v in row[col:col + 3])

    return Pose3(
        theta=float(theta),
        z=tuple(float(v) for v in row[R.Z:R.Z + 6]),
        chart=chart_of(chart, row),
        s_ob=float(row[R.S_OB]),
        strain=float(row[R.Z + 3]),
        length=float(row[R.LENGTH]),
        dz_dtheta=tuple(float(v) for v in row[R.DZ:R.DZ + 6]),
        dlength_dtheta=float(row[R.DLENGTH]),
        residual=float(row[R.RESIDUAL]),
        iterations=int(row[R.ITERATIONS]),
        o=tuple(float(v) for v in model.drive.origin), i=vec(R.I), di=vec(R.DI),
        e_cb=vec(R.E_CB), r_b=vec(R.R_B), r_a=vec(R.R_A), e_ca=vec(R.E_CA), e_pb=vec(R.E_PB),
        in_contact=bool(row[R.IN_CONTACT] == 1.0), clearance=float(row[R.CLEARANCE]),
    )


def step_pose(model: Model3D, bundles: Args, theta: float, last: Pose3,
              previous: tuple | None = None) -> Pose3:
    """
    Return the compiled warm update's pose at theta from ``last`` (``loop3d.step``).

    ``last`` wrapped or free, across lift-off and touchdown; ``previous``: (theta, z,
    dz/dtheta) of the wrapped pose before it, or None. OutOfRange3
    where the strain leaves the profile's range (``free3d.check_strain``), SolveError where
    the step fails (the reference path then solves cold).
    """
    row = np.empty(kernels.Row.SIZE)
    status = loop3d.step(bundles.base, bundles.hint, bundles.prof, bundles.fixed, bundles.drive,
                         bundles.settings, float(theta), state_of(last, previous),
                         np.empty((2, 4, 5, 3)), row)
    if status == straight3d.STRAIN:
        free3d.check_strain(model, float(row[kernels.Row.Z + 3]))
    if status != kernels.OK:
        raise SolveError(f'{MESSAGES.get(status, "compiled step failed")} (status {status})')
    return pose_of(model, last.chart, theta, row)


def locate(bundles: Args, theta0: float, theta1: float) -> float:
    """
    Return the angle of the lift-off or touchdown between theta0 and theta1 (``loop3d.locate``).

    SolveError where the straight strand's gap does not change sign between them or is not
    defined (``free3d.locate_transition`` raises there too).
    """
    t = loop3d.locate(bundles.base, bundles.hint, bundles.prof, bundles.drive, float(theta0),
                      float(theta1))
    if not math.isfinite(t):
        raise SolveError(f"no change of the gap's sign between {theta0:.6g} and "
                         f'{theta1:.6g} rad')
    return float(t)


def state_of(pose: Pose3, previous: tuple | None = None) -> np.ndarray:
    """Return the loop's state (``loop3d.Track``) of a pose and the wrapped one before it."""
    T = loop3d.Track
    state = np.zeros(T.SIZE)
    if previous is not None:
        state[T.HAVE_PREVIOUS] = 1.0
        state[T.PREVIOUS_THETA] = previous[0]
        state[T.PREVIOUS_Z:T.PREVIOUS_Z + 6] = previous[1]
        state[T.PREVIOUS_DZ:T.PREVIOUS_DZ + 6] = previous[2]
    state[T.THETA] = pose.theta
    state[T.Z:T.Z + 6] = pose.z
    state[T.DZ:T.DZ + 6] = pose.dz_dtheta
    state[T.E1:T.E1 + 3] = pose.chart.e1
    state[T.E2:T.E2 + 3] = pose.chart.e2
    state[T.A:T.A + 3] = pose.chart.a
    state[T.IN_CONTACT] = 1.0 if pose.in_contact else 0.0
    state[T.CLEARANCE] = -math.inf if pose.in_contact else pose.clearance
    state[T.I:T.I + 3] = pose.i
    return state


class Run(NamedTuple):
    """The answers of ``run``, one per angle (NaN where the status is not OK)."""

    length: np.ndarray
    dlength_dtheta: np.ndarray  # the moment arm is its negative
    line_of_action_moment_arm: np.ndarray
    status: list  # the tracker's statuses ('OK', ...)
    compiled: int  # samples the compiled loop answered
    in_contact: np.ndarray  # wrapped (True) or the free strand (False; also where not OK)
    transition: np.ndarray  # the angle of a lift-off or touchdown since the sample before


def limits_of(tracker) -> tuple:
    """Return ``kernels.track``'s limits for a tracker (``solver.tracker``'s)."""
    return (float(tracker.max_jump), RESIDUAL_LIMIT * tracker.model.profile.l0,
            float(tracker.min_angle), float(tracker.max_angle))


def _answer(tracker, theta: float, rows: np.ndarray, k: int) -> str:
    """Answer theta by ``tracker.try_update`` into rows[k]; return the status."""
    out = tracker.try_update(theta)
    if out.status == 'OK':
        R, smp = kernels.Row, out.sample
        rows[k, R.LENGTH] = smp.pose.length
        rows[k, R.DLENGTH] = smp.pose.dlength_dtheta
        rows[k, R.LINE_ARM] = smp.line_of_action_moment_arm
        rows[k, R.IN_CONTACT] = 1.0 if smp.pose.in_contact else 0.0
        rows[k, R.TRANSITION] = math.nan if smp.transition is None else smp.transition
    return out.status


def _result(rows: np.ndarray, status: list, compiled: int) -> Run:
    R = kernels.Row
    return Run(rows[:, R.LENGTH].copy(), rows[:, R.DLENGTH].copy(), rows[:, R.LINE_ARM].copy(),
               status, compiled, rows[:, R.IN_CONTACT] == 1.0, rows[:, R.TRANSITION].copy())


def run_reference(tracker, theta) -> Run:
    """``run`` by ``tracker.try_update`` alone, sample by sample."""
    theta = np.asarray(theta, float)
    rows = np.full((len(theta), kernels.Row.SIZE), math.nan)
    status = [_answer(tracker, th, rows, k) for k, th in enumerate(theta)]
    return _result(rows, status, 0)


def run(tracker, theta) -> Run:
    """
    Answer every angle of ``theta`` with ``tracker`` (a ``Tracker3D``): compiled where it can.

    Every sample after an answered one goes through ``loop3d.track``, wrapped or free, across
    lift-off and touchdown; the samples it does not answer through ``tracker.try_update``,
    whose pose then starts the loop again. The tracker's ``last`` pose, the wrapped one
    before it and its transitions are those of the answers.
    """
    theta = np.asarray(theta, float)
    n = len(theta)
    rows = np.full((n, kernels.Row.SIZE), math.nan)
    status = ['OK'] * n
    b = tracker.bundles
    limits = limits_of(tracker)
    compiled, k = 0, 0
    while k < n:
        last = tracker.last
        if last is not None:
            state = state_of(last, tracker.previous)
            stop = int(loop3d.track(b.base, b.hint, b.prof, b.fixed, b.drive, b.settings, limits,
                                    theta, k, state, rows))
            if stop > k:
                _handed_back(tracker, state, rows[k:stop], theta[stop - 1], last.chart)
                compiled += stop - k
                k = stop
                continue
        status[k] = _answer(tracker, theta[k], rows, k)
        k += 1
    return _result(rows, status, compiled)


def _handed_back(tracker, state: np.ndarray, rows: np.ndarray, theta: float,
                 chart: Chart) -> None:
    """Take the loop's answers ``rows`` and its ``state`` back into ``tracker``."""
    T = loop3d.Track
    tracker.warm_solves += len(rows)
    moved = rows[:, kernels.Row.TRANSITION]
    tracker.transitions.extend(float(t) for t in moved[np.isfinite(moved)])
    tracker.previous = None if state[T.HAVE_PREVIOUS] != 1.0 else (
        float(state[T.PREVIOUS_THETA]), state[T.PREVIOUS_Z:T.PREVIOUS_Z + 6].copy(),
        state[T.PREVIOUS_DZ:T.PREVIOUS_DZ + 6].copy())
    tracker.last = pose_of(tracker.model, chart, theta, rows[-1])

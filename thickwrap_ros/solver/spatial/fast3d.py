"""
The compiled path of the 3-D tracker: a ``Model3D``'s bundles and the warm step's results.

``kernels`` holds the compiled functions; this module turns a ``Model3D`` into the plain
tuples they take (``args``), a warm step's ``kernels.Row`` into a ``solve3d.Pose3``
(``warm_pose``, which ``tracker3d.Tracker3D`` calls with ``integrator='fast'``), and runs the
compiled loop over a stream of angles with the reference tracker taking every sample the
loop does not answer (``run``): the first one (a cold solve), lift-off, touchdown, a free
strand, a failed or inaccurate step.

The inner integration takes the planar fast path's fixed steps (``wrap.FIXED_SETTINGS``: the
DOP853 tableau, steps of at most ``wrap.FIXED_MAX_STEP``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import kernels
from .geometry import Chart
from .solve3d import Model3D, Pose3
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
}


class Args(NamedTuple):
    """A ``Model3D`` as the compiled functions take it (``args``)."""

    prof: tuple  # Profile.kernel_args
    fixed: tuple  # FIXED
    drive: tuple  # kernels.joint_args
    settings: tuple  # fast.NewtonSettings


def args(model: Model3D, max_iter: int) -> Args:
    """Return the bundles of ``model``, Newton capped at ``max_iter`` iterations."""
    settings = tuple(NewtonSettings(model.tol * model.profile.l0, int(max_iter),
                                    MAX_WRAP_SIGMA, MIN_DAMPING))
    return Args(model.profile.kernel_args, FIXED, kernels.joint_args(model.drive), settings)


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
    )


def warm_pose(model: Model3D, bundles: Args, theta: float, last: Pose3,
              previous: tuple | None = None) -> Pose3:
    """
    Return the compiled warm step's pose at theta from the wrapped pose ``last``.

    ``previous``: (theta, z, dz/dtheta) of the wrapped pose before it, or None
    (``kernels.warm``). SolveError when the step fails (the reference path then solves cold).
    """
    row = np.empty(kernels.Row.SIZE)
    have0 = previous is not None
    th0, z0, dz0 = previous if have0 else (0.0, np.zeros(6), np.zeros(6))
    status, _ = kernels.warm(
        last.chart.kernel_args, bundles.prof, bundles.fixed, bundles.drive, bundles.settings,
        float(theta), float(last.theta), np.array(last.z), np.array(last.dz_dtheta), have0,
        float(th0), np.array(z0, float), np.array(dz0, float), np.empty((2, 4, 5, 3)), row)
    if status != kernels.OK:
        raise SolveError(f'{MESSAGES.get(status, "compiled step failed")} (status {status})')
    return pose_of(model, last.chart, theta, row)


def state_of(pose: Pose3, previous: tuple | None = None) -> np.ndarray:
    """Return the loop's state (``kernels.Track``) of a wrapped pose and the one before."""
    T = kernels.Track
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
    return state


class Run(NamedTuple):
    """The answers of ``run``, one per angle (NaN where the status is not OK)."""

    length: np.ndarray
    dlength_dtheta: np.ndarray  # the moment arm is its negative
    line_of_action_moment_arm: np.ndarray
    status: list  # the tracker's statuses ('OK', ...)
    compiled: int  # samples the compiled loop answered


def limits_of(tracker) -> tuple:
    """Return ``kernels.track``'s limits for a tracker (``solver.tracker``'s)."""
    lo, hi = tracker.model.profile.strain_range()
    return (float(tracker.max_jump), float(lo), float(hi),
            RESIDUAL_LIMIT * tracker.model.profile.l0)


def _answer(tracker, theta: float, rows: np.ndarray, k: int) -> str:
    """Answer theta by ``tracker.try_update`` into rows[k]; return the status."""
    out = tracker.try_update(theta)
    if out.status == 'OK':
        rows[k, kernels.Row.LENGTH] = out.sample.pose.length
        rows[k, kernels.Row.DLENGTH] = out.sample.pose.dlength_dtheta
        rows[k, kernels.Row.LINE_ARM] = out.sample.line_of_action_moment_arm
    return out.status


def _result(rows: np.ndarray, status: list, compiled: int) -> Run:
    R = kernels.Row
    return Run(rows[:, R.LENGTH].copy(), rows[:, R.DLENGTH].copy(), rows[:, R.LINE_ARM].copy(),
               status, compiled)


def run_reference(tracker, theta) -> Run:
    """``run`` by ``tracker.try_update`` alone, sample by sample."""
    theta = np.asarray(theta, float)
    rows = np.full((len(theta), kernels.Row.SIZE), math.nan)
    status = [_answer(tracker, th, rows, k) for k, th in enumerate(theta)]
    return _result(rows, status, 0)


def run(tracker, theta) -> Run:
    """
    Answer every angle of ``theta`` with ``tracker`` (a ``Tracker3D``): compiled where it can.

    Wrapped samples that follow a wrapped one within the tracker's ``max_jump`` go through
    ``kernels.track``; every other sample through ``tracker.try_update``, whose pose then
    starts the loop again. The tracker's ``last`` pose is the last answer's.
    """
    theta = np.asarray(theta, float)
    n = len(theta)
    rows = np.full((n, kernels.Row.SIZE), math.nan)
    status = ['OK'] * n
    model = tracker.model
    bundles = tracker.bundles
    limits = limits_of(tracker)
    compiled, k = 0, 0
    while k < n:
        last = tracker.last
        if last is not None and last.in_contact and tracker.min_angle <= theta[k] <= \
                tracker.max_angle:
            chart = last.chart
            state = state_of(last, tracker.previous)
            stop = int(kernels.track(chart.kernel_args, bundles.prof, bundles.fixed,
                                     bundles.drive, bundles.settings, limits, theta, k, state,
                                     rows))
            if stop > k:
                compiled += stop - k
                tracker.warm_solves += stop - k
                T = kernels.Track
                tracker.previous = (float(state[T.PREVIOUS_THETA]),
                                    state[T.PREVIOUS_Z:T.PREVIOUS_Z + 6].copy(),
                                    state[T.PREVIOUS_DZ:T.PREVIOUS_DZ + 6].copy())
                tracker.last = pose_of(model, chart, theta[stop - 1], rows[stop - 1])
                k = stop
                continue
        status[k] = _answer(tracker, theta[k], rows, k)
        k += 1
    return _result(rows, status, compiled)

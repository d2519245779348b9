"""
The compiled step of the 3-D tracker over contact changes, and its loop over a stream.

``tracker3d.Tracker3D``'s warm update in plain scalars (``step``), for a wrapped and for a
free last pose alike:

- wrapped -> wrapped: ``kernels.warm``; the wrapped arc turning negative (sigma_B < sigma_A)
  is a lift-off, answered by the free straight strand (``straight3d.straight``) where it
  clears the surface (``free3d``: past lift-off the wrapped solution continues analytically
  with a negative arc, and the two coincide at the transition);
- free -> free: ``straight3d.straight`` while its gap stays above -GAP_TOL l0, bounded from
  the last free pose where it certainly does (its tube clearance, ``straight3d.straight``),
  so that a strand well clear of the surface costs no gap at all;
- free -> wrapped (touchdown, the gap below it): the wrapped solve from the touching point,
  ``straight3d.touch_guess``, by ``kernels.correct`` on the chart at that angle
  (``Tracker3D._warm``), accepted where its arc is not negative.

``locate`` finds the angle of a lift-off or touchdown between two samples: the root of the
straight strand's gap (``straight3d.gap_at``) to ``free3d.TRANSITION_TOL`` by Brent's
bracketed method (``solver.brent``), as ``free3d.locate_transition`` by scipy's ``brentq``.
Brent's method rather than bisection: the gap is smooth and has a simple root across a
transition, where the secant and inverse quadratic steps converge superlinearly: 5-6 gap
evaluations, the bracket's two ends included, from a bracket of 1 to 20 mrad on the test
sweeps, against bisection's 32 from 1 mrad (each gap is some 150 closest-point solves); and
it keeps the bracket (bisection where an interpolated step would leave it), so a root is
always found to the tolerance.

``track`` runs ``step`` over a stream of angles and stops at the first sample it does not
answer, for the reference path to take it (``fast3d.run``): an angle that is not finite,
out of the tracker's range or too far from the last, the insertion inside the surface, a
failed step (the reference then solves cold), a strain outside the profile's range, a
negative arc while the straight strand cuts in, an inaccurate or non-finite result.

Its state is laid out by named slots (``Track``), the rows by ``kernels.Row``.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from . import straight3d
from .free3d import GAP_TOL, TRANSITION_TOL
from .kernels import correct, dot, EXTRUDED, joint_ends, OK, Row, sub, warm
from ..brent import ROOT_RTOL, root_start, root_step
from ..jit import jit
from ..thickness import ProfileArgs, strain_range_of

#: ``step``'s statuses besides ``kernels``' and ``straight3d``'s: a negative wrapped arc
#: while the straight strand cuts into the surface (``Tracker3D._checked``).
CUTS_IN = 30
#: ``straight3d.straight``'s last pose where there is none to bound the gap from.
NO_CLEARANCE = (-math.inf, (0.0, 0.0, 0.0), 0.0, 0.0)


class Track(enum.IntEnum):
    """Slots of the state of ``step`` and ``track``: the last pose and the one before it."""

    THETA = 0
    Z = 1  # 6 slots
    DZ = 7  # 6 slots
    E1 = 13  # 3 slots each: its chart's basis
    E2 = 16
    A = 19
    HAVE_PREVIOUS = 22  # 1.0 when the pose before it was wrapped (``kernels.warm``)
    PREVIOUS_THETA = 23
    PREVIOUS_Z = 24  # 6 slots
    PREVIOUS_DZ = 30  # 6 slots
    IN_CONTACT = 36  # 1.0 when the last pose is wrapped, 0.0 the free strand
    CLEARANCE = 37  # the free pose's lower bound of its tube clearance (-inf: none)
    I = 38  # noqa: E741 - the free pose's insertion, 3 slots (``straight3d.straight``)
    SIZE = 41


@jit
def contains(chart, x):
    """
    Tell whether x lies inside the chart's surface or on it (``Sphere/EllipticCylinder.contains``).

    A sphere's chart is centred on it with a1 = a2 = R; a cylinder's (e1, e2) span its
    cross-section with a1 along e1.
    """
    kind, section, origin, e1, e2, a = chart
    d = sub(x, origin)
    if kind == EXTRUDED:
        return (dot(d, e1) / section[0]) ** 2 + (dot(d, e2) / section[1]) ** 2 <= 1.0
    return math.sqrt(dot(d, d)) <= section[0]


@jit
def step(base, hint, prof, fixed, drive, settings, theta, state, D, out):
    """
    Take the tracker's warm update at theta from the last pose of ``state`` into ``out``.

    ``base``, ``hint``: the model's chart and wrap axis (``straight3d.chart_at``); ``state``
    a ``Track`` vector (read only); ``D`` a (2, 4, 5, 3) workspace; ``out`` a ``kernels.Row``
    with TRANSITION NaN. Returns the status: OK, a ``kernels`` status (the wrapped step
    failed), ``straight3d.STRAIN`` (the strain outside the profile's range, Z + 3 holds it),
    ``straight3d.COLLINEAR`` or CUTS_IN.
    """
    out[Row.TRANSITION] = math.nan
    tol = GAP_TOL * ProfileArgs(*prof).l0
    lo, hi = strain_range_of(prof)
    kind, section, origin, _, _, _ = base
    if state[Track.IN_CONTACT] == 1.0:
        ch = (kind, section, origin,
              (state[Track.E1], state[Track.E1 + 1], state[Track.E1 + 2]),
              (state[Track.E2], state[Track.E2 + 1], state[Track.E2 + 2]),
              (state[Track.A], state[Track.A + 1], state[Track.A + 2]))
        status, _ = warm(ch, prof, fixed, drive, settings, theta, state[Track.THETA],
                         state[Track.Z:Track.Z + 6].copy(), state[Track.DZ:Track.DZ + 6].copy(),
                         state[Track.HAVE_PREVIOUS] == 1.0, state[Track.PREVIOUS_THETA],
                         state[Track.PREVIOUS_Z:Track.PREVIOUS_Z + 6].copy(),
                         state[Track.PREVIOUS_DZ:Track.PREVIOUS_DZ + 6].copy(), D, out)
        if status != OK:
            return status
        if out[Row.Z + 2] >= out[Row.Z + 1]:
            return OK if lo < out[Row.Z + 3] < hi else straight3d.STRAIN
        status, g = straight3d.straight(base, hint, prof, drive, theta, NO_CLEARANCE, out)
        if status != OK:  # lift-off
            return status
        return OK if g >= -tol else CUTS_IN
    last = (state[Track.CLEARANCE], (state[Track.I], state[Track.I + 1], state[Track.I + 2]),
            state[Track.Z + 3], state[Track.Z])  # its eps and s_OB: z's
    status, g = straight3d.straight(base, hint, prof, drive, theta, last, out)
    if status != OK or g >= -tol:
        return status
    # touchdown: the wrapped solve from the touching point, on the chart at theta
    ch = (kind, section, origin, (out[Row.E1], out[Row.E1 + 1], out[Row.E1 + 2]),
          (out[Row.E2], out[Row.E2 + 1], out[Row.E2 + 2]),
          (out[Row.A], out[Row.A + 1], out[Row.A + 2]))
    status, _ = correct(ch, prof, fixed, drive, settings, theta, out[Row.Z:Row.Z + 6].copy(),
                        D, out)
    if status != OK:
        return status
    if out[Row.Z + 2] < out[Row.Z + 1]:
        return CUTS_IN
    return OK if lo < out[Row.Z + 3] < hi else straight3d.STRAIN


@jit
def locate(base, hint, prof, drive, theta0, theta1):
    """
    Return the angle between theta0 and theta1 where the straight strand's gap crosses zero.

    NaN where the gaps at the two angles have the same sign or a gap is not defined
    (``straight3d.gap_at``): ``free3d.locate_transition`` raises there.
    """
    g0 = straight3d.gap_at(base, hint, prof, drive, theta0)
    g1 = straight3d.gap_at(base, hint, prof, drive, theta1)
    done, x, st = root_start(theta0, g0, theta1, g1, TRANSITION_TOL, ROOT_RTOL)
    while not done:
        done, x, st = root_step(st, straight3d.gap_at(base, hint, prof, drive, x))
    return x


@jit
def advance(state, theta, out):
    """Make the pose of the answered row ``out`` at theta the last one of ``state``."""
    state[Track.HAVE_PREVIOUS] = state[Track.IN_CONTACT]
    state[Track.PREVIOUS_THETA] = state[Track.THETA]
    for q in range(6):
        state[Track.PREVIOUS_Z + q] = state[Track.Z + q]
        state[Track.PREVIOUS_DZ + q] = state[Track.DZ + q]
        state[Track.Z + q] = out[Row.Z + q]
        state[Track.DZ + q] = out[Row.DZ + q]
    state[Track.THETA] = theta
    for x in range(3):
        state[Track.E1 + x] = out[Row.E1 + x]
        state[Track.E2 + x] = out[Row.E2 + x]
        state[Track.A + x] = out[Row.A + x]
        state[Track.I + x] = out[Row.I + x]
    state[Track.IN_CONTACT] = out[Row.IN_CONTACT]
    state[Track.CLEARANCE] = out[Row.CLEARANCE]


@jit
def track(base, hint, prof, fixed, drive, settings, limits, theta, k0, state, rows):
    """
    Run ``step`` on theta[k0], theta[k0 + 1], ... while each sample is an ordinary one.

    ``state``: the last pose and the one before it (``Track``), advanced after every
    answered sample; ``limits``: (largest warm step [rad], the largest residual, the
    tracker's angle range (min, max)). A sample is answered into
    rows[k] (``Row``, with the angle of a lift-off or touchdown since the last sample in
    TRANSITION, ``locate``) unless it is one of the module docstring's; the index of that
    sample is returned (len(theta) when all were answered).
    """
    max_jump, max_residual, min_angle, max_angle = limits
    D = np.empty((2, 4, 5, 3))
    for k in range(k0, theta.shape[0]):
        th = theta[k]
        th1 = state[Track.THETA]
        if not (math.isfinite(th) and min_angle <= th <= max_angle
                and abs(th - th1) <= max_jump):
            return k
        if contains(base, joint_ends(drive, th)[1]):
            return k
        out = rows[k]
        if step(base, hint, prof, fixed, drive, settings, th, state, D, out) != OK:
            return k
        if not out[Row.RESIDUAL] <= max_residual:
            return k
        for q in range(Row.CLEARANCE):  # every column but CLEARANCE and TRANSITION
            if not math.isfinite(out[q]):
                return k
        if out[Row.IN_CONTACT] != state[Track.IN_CONTACT]:
            out[Row.TRANSITION] = locate(base, hint, prof, drive, th1, th)
        advance(state, th, out)
    return theta.shape[0]

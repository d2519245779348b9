"""
The compiled per-sample loop: a stream's ordinary samples answered in one numba call.

``answer`` runs the pipeline of ``channel.MuscleChannel.step`` on samples k0, k0 + 1, ...
while each is an ordinary one, with the same formulas as the pure channel:

- the stream rules, ``stream.check``;
- the first-order activation, ``muscle.activation_step``, or a given activation (the EMG
  chain's, ``emg``) where ``a_in`` is not NaN;
- the tracker's warm update of a wrapped pose with its velocity level dz/dtheta
  (``warm.warm_of``, Eq. 6.33-6.36, 6.45, 6.51: the one-evaluation Hermite step on the
  lean integrator, the linear predictor and full Newton otherwise); the moment arm
  r = -dl/dtheta = -l0 deps/dtheta, the length rate -r theta_dot, the wrap angle and the
  free line (``pose.wrap_angle_of``, ``pose.free_line``), the line-of-action arm
  (``tracker.lever``);
- the rigid-tendon Hill model, ``muscle.hill_force``, and the torque F r.

A free pose that stays free (the strand clear of the surface, ``contact.straight_of``) is
answered here too. It stops at the first sample that needs the channel and returns its
index: the first of a stream and restarts (cold solves), repeated or bad input, angles out
of range, contact changes (lift-off, touchdown), failed or inaccurate solves, and samples
marked unusable.
``fast_channel.FastChannel`` owns the loop and hands the stream's state over both ways.

The arrays that cross the boundary are laid out by named columns: ``State`` (the stream's
state), ``PoseRow`` (a sample's pose) and ``fields.Out`` (a sample's outputs).
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple

from . import kernel, shapes, stream
from .contact import GAP_TOL, straight_of
from .drives import humerus_ends, HumerusArgs
from .fields import Out
from .jit import jit
from .kernel import FixedStep
from .muscle import activation_step, hill_force, HillTuple
from .pose import free_line, wrap_angle_of
from .thickness import ProfileArgs
from .tracker import lever
from .warm import warm_of
from .wrap import Wrap


class State(enum.IntEnum):
    """Slots of the stream state vector (the last accepted sample and its pose)."""

    HAVE_LAST = 0  # 1.0 once a sample was accepted
    LAST_T = 1  # its stamp [s]
    LAST_THETA = 2  # its angle [rad]
    ACTIVATION = 3  # the activation after it
    HAVE_POSE = 4  # 1.0 when it left a pose to warm-start from (wrapped or free)
    POSE_THETA = 5  # that pose's angle [rad]
    Z = 6  # 4 slots: (s_OA, sigma_A, sigma_B, eps)
    DZ = 10  # 4 slots: dz/dtheta
    HAVE_PREVIOUS = 14  # 1.0 when the pose before it was wrapped too (``warm.warm_of``)
    PREVIOUS_THETA = 15  # that pose's angle [rad]
    PREVIOUS_Z = 16  # 4 slots
    PREVIOUS_DZ = 20  # 4 slots
    FREE = 24  # 1.0 when the pose is the free straight strand (``contact.straight_of``)
    I = 25  # noqa: E741 - the insertion of the pose, 2 slots
    CLEARANCE = 27  # the free strand's gap or its lower bound
    SIZE = 28


class PoseRow(enum.IntEnum):
    """Columns of a compiled sample's pose row (what ``pose.Pose`` needs)."""

    Z = 0  # 4 columns: (s_OA, sigma_A, sigma_B, eps)
    DZ = 4  # 4 columns: dz/dtheta
    S_OB = 8
    RESIDUAL = 9
    ITERATIONS = 10
    WRAP_ANGLE = 11
    I = 12  # noqa: E741 - the insertion, 2 columns
    E_CB = 14  # 2 columns
    R_B = 16  # 2 columns
    LENGTH = 18
    DLENGTH = 19  # dl/dtheta
    IN_CONTACT = 20  # 1.0 wrapped, 0.0 the free strand
    CLEARANCE = 21  # the free strand's gap or its lower bound (0 wrapped)
    SIZE = 22


class Solver(NamedTuple):
    """The model as ``warm.warm_of`` takes it (each field a plain-tuple bundle)."""

    surf: tuple  # the surface's kernel_args (shapes.py)
    prof: tuple  # Profile.kernel_args
    fixed: tuple  # the integrator's wrap.SETTINGS (kernel.FixedStep)
    drive: tuple  # HumerusDrive.kernel_args
    newton: tuple  # fast.NewtonSettings of the tracker's warm correction


class Limits(NamedTuple):
    """The channel's and the tracker's acceptance rules."""

    min_angle: float  # [rad]
    max_angle: float  # [rad]
    max_jump: float  # largest warm-started angle step [rad]
    max_v: float  # largest joint speed [rad/s]
    residual_limit: float  # max|g| <= residual_limit * l0
    o_inside: bool  # the origin lies inside the surface (every sample OUT_OF_RANGE)


@jit
def answer(t, theta, theta_dot, u, a_in, usable, k0, state, out, poses, solver, limits,
           hill):
    """
    Answer samples k0, k0 + 1, ... until one needs the channel; return its index.

    ``theta_dot`` NaN: not given (estimated). ``a_in`` NaN: the activation follows the
    excitation u through the first-order dynamics; otherwise it is a_in, clamped to [0, 1].
    ``solver``, ``limits``: plain tuples in the order of ``Solver`` and ``Limits``; ``hill``:
    ``HillParameters.kernel_args``. ``state``
    (``State``) is read at the start and written at the end; ``out[k]`` (``fields.Out``)
    and ``poses[k]`` (``PoseRow``) are written for every sample answered.
    """
    sv, lim, hp = Solver(*solver), Limits(*limits), HillTuple(*hill)
    l0 = ProfileArgs(*sv.prof).l0
    drive = HumerusArgs(*sv.drive)
    o = drive.o
    have_last = state[State.HAVE_LAST] != 0.0
    last_t, last_theta = state[State.LAST_T], state[State.LAST_THETA]
    a = state[State.ACTIVATION]
    have_pose = state[State.HAVE_POSE] != 0.0
    p_prev = state[State.POSE_THETA]
    z_prev = state[State.Z:State.Z + 4].copy()
    dz_prev = state[State.DZ:State.DZ + 4].copy()
    have_before = state[State.HAVE_PREVIOUS] != 0.0
    p_before = state[State.PREVIOUS_THETA]
    z_before = state[State.PREVIOUS_Z:State.PREVIOUS_Z + 4].copy()
    dz_before = state[State.PREVIOUS_DZ:State.PREVIOUS_DZ + 4].copy()
    free = state[State.FREE] != 0.0
    i_prev = (state[State.I], state[State.I + 1])
    clearance = state[State.CLEARANCE]
    lean = FixedStep(*sv.fixed).lean
    k = k0
    while k < t.shape[0]:
        tk, th = t[k], theta[k]
        if not usable[k] or lim.o_inside:
            break
        given = not math.isnan(theta_dot[k])
        code, vel, uc = stream.check(have_last, last_t, last_theta, tk, th, theta_dot[k], given,
                                     u[k], lim.max_v)
        if code != stream.ACCEPT:
            break
        act = a
        if not math.isnan(a_in[k]):
            act = min(1.0, max(0.0, a_in[k]))
        elif have_last:
            act = activation_step(a, uc, tk - last_t, hp.activation_time_constant,
                                  hp.deactivation_time_constant)
        # ---- Tracker.try_update, warm only
        if not (lim.min_angle <= th <= lim.max_angle):
            break
        ip, _ = humerus_ends(sv.drive, th)
        if shapes.contains(sv.surf, ip[0], ip[1]):
            break  # insertion inside the surface: OUT_OF_RANGE
        if not have_pose or abs(th - p_prev) > lim.max_jump:
            break  # cold solve
        if free:  # the free strand stays clear (contact.straight)
            if lean:  # the gap bounded from the last pose (Tracker._warm)
                last = (i_prev, z_prev[3], clearance, z_prev[0], z_prev[1])
                ok, length, eps, e_cb, dlength, gap, s_ob, sigma, _ = straight_of(
                    sv.surf, sv.prof, sv.drive, th, last)
            else:
                ok, length, eps, e_cb, dlength, gap, s_ob, sigma, _ = straight_of(
                    sv.surf, sv.prof, sv.drive, th, None)
            if not (ok and gap >= -GAP_TOL * l0):
                break  # strain out of range, or touchdown: the channel
            z, dz = (s_ob, sigma, sigma, eps), (0.0, 0.0, 0.0, dlength / l0)
            its, in_contact = 0, False
            r_b = (o[0] + s_ob * e_cb[0], o[1] + s_ob * e_cb[1])
            wrap_angle, residual, new_clearance = 0.0, 0.0, gap
        else:
            res = warm_of(sv.surf, sv.prof, sv.fixed, sv.drive, th, p_prev, z_prev, dz_prev,
                          have_before, p_before, z_before, dz_before, sv.newton)
            if res.status != kernel.WRAP_OK:
                break  # warm failure: the channel's cold solve takes over
            z, dz, g, w = res.z, res.dz, res.g, Wrap(*res.wrap)
            its, in_contact = res.iterations, True
            # ---- Model.pose: the derived geometry
            if not math.isfinite(dz[0] + dz[1] + dz[2] + dz[3]):
                break
            if z[2] < z[1]:
                break  # lift-off
            wrap_angle = wrap_angle_of(w.frame_a, w.frame_b, z[1], z[2])
            e_cb, r_b = free_line(w.frame_b, w.point_b)
            eps = z[3]
            length = l0 * (1.0 + eps)
            dlength = l0 * (0.0 + 1.0 * dz[3])
            residual = max(abs(g[0]), abs(g[1]), abs(g[2]), abs(g[3]))
            s_ob, new_clearance = w.s_ob, 0.0
        r = -dlength
        rate = -r * vel
        loa = lever(ip, drive.j, e_cb, drive.rhythm)
        if not math.isfinite(length + rate + r + loa + eps + wrap_angle + residual):
            break
        if residual > lim.residual_limit * l0:
            break
        force, _, passive, _, l_norm, _, _ = hill_force(act, length, rate, hill)
        torque = force * r
        if not math.isfinite(force + passive + torque + l_norm):
            break
        # ---- accepted: commit the state and the rows
        have_last, last_t, last_theta, a = True, tk, th, act
        have_before, p_before = have_pose and not free, p_prev
        z_before[:] = z_prev
        dz_before[:] = dz_prev
        have_pose, p_prev, free = True, th, not in_contact
        i_prev, clearance = ip, new_clearance
        z_prev[:] = z
        dz_prev[:] = dz
        row = out[k]
        row[Out.JOINT_POSITION], row[Out.JOINT_VELOCITY] = th, vel
        row[Out.LENGTH], row[Out.LENGTH_RATE] = length, rate
        row[Out.MOMENT_ARM], row[Out.LINE_OF_ACTION_MOMENT_ARM] = r, loa
        row[Out.STRAIN], row[Out.EXCITATION], row[Out.ACTIVATION] = eps, uc, act
        row[Out.FORCE], row[Out.PASSIVE_FORCE], row[Out.TORQUE] = force, passive, torque
        row[Out.NORMALIZED_FIBER_LENGTH], row[Out.WRAP_ANGLE] = l_norm, wrap_angle
        pr = poses[k]
        pr[PoseRow.Z:PoseRow.Z + 4] = z
        pr[PoseRow.DZ:PoseRow.DZ + 4] = dz
        pr[PoseRow.S_OB], pr[PoseRow.RESIDUAL] = s_ob, residual
        pr[PoseRow.ITERATIONS], pr[PoseRow.WRAP_ANGLE] = its, wrap_angle
        pr[PoseRow.I], pr[PoseRow.I + 1] = ip[0], ip[1]
        pr[PoseRow.E_CB], pr[PoseRow.E_CB + 1] = e_cb[0], e_cb[1]
        pr[PoseRow.R_B], pr[PoseRow.R_B + 1] = r_b[0], r_b[1]
        pr[PoseRow.LENGTH], pr[PoseRow.DLENGTH] = length, dlength
        pr[PoseRow.IN_CONTACT] = 1.0 if in_contact else 0.0
        pr[PoseRow.CLEARANCE] = new_clearance
        k += 1
    state[State.HAVE_LAST] = 1.0 if have_last else 0.0
    state[State.LAST_T], state[State.LAST_THETA] = last_t, last_theta
    state[State.ACTIVATION] = a
    state[State.HAVE_POSE] = 1.0 if have_pose else 0.0
    state[State.POSE_THETA] = p_prev
    state[State.Z:State.Z + 4] = z_prev
    state[State.DZ:State.DZ + 4] = dz_prev
    state[State.HAVE_PREVIOUS] = 1.0 if have_before else 0.0
    state[State.PREVIOUS_THETA] = p_before
    state[State.PREVIOUS_Z:State.PREVIOUS_Z + 4] = z_before
    state[State.PREVIOUS_DZ:State.PREVIOUS_DZ + 4] = dz_before
    state[State.FREE] = 1.0 if free else 0.0
    state[State.I], state[State.I + 1] = i_prev
    state[State.CLEARANCE] = clearance
    return k

"""
A whole trajectory of (t, theta, theta_dot, excitation) through one muscle in compiled calls.

``run`` answers a recording's samples as ``MuscleChannel.step`` would, one sample after
another with the channel's state carried over, but the ordinary samples of a stream stay
inside one numba call (``_trajectory``):

- stream rules of the channel: stamp order, the backward-difference velocity estimate
  where none was given, the velocity limit;
- first-order activation dynamics (``muscle.Activation``, exact for a held excitation);
- the tracker's warm update of a wrapped pose (``tracker.Tracker._warm``): the predictor
  z_prev + dz/dtheta (theta - theta_prev) and the compiled Newton corrector
  ``fast.newton_of`` on Eq. (6.33)-(6.36);
- the velocity level dz/dtheta = -G_z^-1 G_p (Eq. 6.45, 6.51), the moment arm
  r = -dl/dtheta = -l0 deps/dtheta, the length rate -r theta_dot, the wrap angle and the
  line-of-action arm (``pose.Model.pose``, ``tracker.line_of_action_moment_arm``);
- the rigid-tendon Hill model (``muscle.muscle_force``) and the torque F r.

Every other sample leaves the compiled loop and goes through the caller's ``fallback``,
which answers it through the channel itself (``MuscleChannel.step``): the first sample of
a stream and restarts (cold solves), repeated or bad input, angles out of range, free
(unwrapped) poses and contact changes (touchdown, lift-off), failed or inaccurate solves,
and samples the caller marks unusable. The channel's state is handed over both ways, so
the two paths make one stream; a test pins the result to the channel sample by sample.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from . import fast, kernel, pose as pose_mod, tracker as tracker_mod, wrap
from .channel import MuscleChannel
from .drives import humerus_ends
from .muscle import FL_COEFFS, FV_COEFFS, PASSIVE_E0, PASSIVE_KPE
from .pose import Pose
from .surface import ellipse_contains, Frame
from .thickness import ProfilePoint

#: Per-sample outputs of ``_trajectory`` (columns of ``out``), named as ``Reading`` fields.
OUT_FIELDS = (
    'theta', 'theta_dot', 'excitation', 'activation', 'length', 'length_rate', 'moment_arm',
    'line_of_action_moment_arm', 'strain', 'wrap_angle', 'force', 'passive_force', 'torque',
    'normalized_fiber_length',
)  # fmt: skip
#: Columns of ``poses``: z (4), dz/dtheta (4), s_OB, residual, iterations, wrap angle,
#: I (2), e_CB (2), r_B (2), length, dl/dtheta.
NPOSE = 20
#: Channel state vector: have_last, last_t, last_theta, a, have_pose, p_prev, z (4), dz (4).
NSTATE = 14


class Solver(NamedTuple):
    """The model as ``fast.newton_of`` takes it (each field a plain-tuple bundle)."""

    surf: tuple  # Ellipse.kernel_args
    prof: tuple  # Profile.kernel_args
    fixed: tuple  # wrap.FIXED_SETTINGS (kernel.FixedStep)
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


class Hill(NamedTuple):
    """The Hill model's constants (``_muscle_force``)."""

    hill: np.ndarray  # F_max, l_opt, l_ts, pennation, v_max, tau_act, tau_deact
    fl: np.ndarray  # force-length Gaussians (3, 4)
    fv: np.ndarray  # force-velocity coefficients (4,)
    kpe: float  # passive shape factor
    e0: float  # passive strain at F_max


_FL = np.array(FL_COEFFS, dtype=float)
_FV = np.array(FV_COEFFS, dtype=float)


def available() -> bool:
    """Tell whether the compiled path exists (numba installed and not disabled)."""
    return kernel.JIT


@kernel.jit
def _muscle_force(a, length, rate, muscle):
    """``muscle.muscle_force``, same formulas: (F, F_passive, l~) along the tendon."""
    mu = Hill(*muscle)
    hill, fl, fv, kpe, e0 = mu.hill, mu.fl, mu.fv, mu.kpe, mu.e0
    f_max, l_opt, l_ts, penn, v_max = hill[0], hill[1], hill[2], hill[3], hill[4]
    along = length - l_ts
    if along <= 0.0:
        return 0.0, 0.0, 0.0
    width = l_opt * math.sin(penn)
    l_m = math.hypot(width, along)
    cos_phi = along / l_m
    v_m = rate * cos_phi
    l_norm = l_m / l_opt
    v_norm = v_m / (v_max * l_opt)
    a = min(1.0, max(0.0, a))
    f_l = 0.0
    for k in range(3):
        d = l_norm - fl[k, 1]
        w = fl[k, 2] + fl[k, 3] * l_norm
        f_l += fl[k, 0] * math.exp(-0.5 * (d * d) / (w * w))
    x = fv[1] * v_norm + fv[2]
    f_v = max(0.0, fv[0] * math.log(x + math.sqrt(x * x + 1.0)) + fv[3])
    f_pe = 0.0
    if l_norm > 1.0:
        f_pe = (math.exp(kpe * (l_norm - 1.0) / e0) - 1.0) / (math.exp(kpe) - 1.0)
    active = f_max * a * f_l * f_v * cos_phi
    passive = f_max * f_pe * cos_phi
    return active + passive, passive, l_norm


@kernel.jit
def _trajectory(t, theta, theta_dot, u, usable, k0, state, out, poses, solver, limits, muscle):
    """
    Answer samples k0, k0 + 1, ... until one needs the channel; return its index.

    ``solver``, ``limits``, ``muscle``: plain tuples in the order of ``Solver``, ``Limits``
    and ``Hill``.
    """
    sv, lim, mu = Solver(*solver), Limits(*limits), Hill(*muscle)
    l0 = sv.prof[3]  # Profile.kernel_args: (c0, c1, c2, l0, ...)
    j, rhythm = sv.drive[1], sv.drive[4]  # HumerusDrive.kernel_args: (O, J, |JI|, offset, k)
    hill = mu.hill
    n = t.shape[0]
    have_last = state[0] != 0.0
    last_t, last_theta, a = state[1], state[2], state[3]
    have_pose = state[4] != 0.0
    p_prev = state[5]
    z_prev = state[6:10].copy()
    dz_prev = state[10:14].copy()
    rhs = np.empty((4, 1))
    two_pi = 2.0 * math.pi
    k = k0
    while k < n:
        tk, th, uk, vk = t[k], theta[k], u[k], theta_dot[k]
        # ---- MuscleChannel.step: stream rules
        if not usable[k] or lim.o_inside or not math.isfinite(tk):
            break
        if have_last and not tk > last_t:
            break  # a repeat (BAD_INPUT) or a restart
        if not (math.isfinite(th) and math.isfinite(uk)):
            break
        uc = min(1.0, max(0.0, uk))
        if math.isnan(vk):
            vel = (th - last_theta) / (tk - last_t) if have_last else 0.0
        elif math.isfinite(vk):
            vel = vk
        else:
            break
        if abs(vel) > lim.max_v:
            break
        # ---- Activation.step
        act = a
        if have_last:
            dt = tk - last_t
            if dt > 0.0:
                tau = hill[5] if uc > a else hill[6]
                act = uc + (a - uc) * math.exp(-dt / tau)
        # ---- Tracker.try_update / update / _warm, in contact only
        if not (lim.min_angle <= th <= lim.max_angle):
            break
        ip, di = humerus_ends(sv.drive, th)
        if ellipse_contains(sv.surf, ip[0], ip[1]):
            break  # insertion inside the surface: OUT_OF_RANGE
        if not have_pose or abs(th - p_prev) > lim.max_jump:
            break  # cold solve
        guess = z_prev + (th - p_prev) * dz_prev
        res = fast.newton_of(sv.surf, sv.prof, sv.fixed, sv.drive, th, guess, sv.newton)
        if res.status != kernel.WRAP_OK:
            break  # warm failure: the channel's cold solve takes over
        z, g, G_z, G_p, w = res.z, res.g, res.G_z, res.G_p, res.wrap
        # frames at A and B, profile point at B (wrap.Wrap's order)
        fa_, fb_, pb_ = Frame(*w[6]), Frame(*w[8]), ProfilePoint(*w[9])
        # ---- Model.pose: velocity level and derived geometry
        for q in range(4):
            rhs[q, 0] = -G_p[q]
        try:
            dz = kernel.solve_small(G_z, rhs)[:, 0]
        except Exception:  # noqa: BLE001 - numba catches Exception only (ZeroDivisionError)
            break
        finite = True
        for q in range(4):
            if not math.isfinite(dz[q]):
                finite = False
        if not finite:
            break
        sa, sb, eps = z[1], z[2], z[3]
        if sb < sa:
            break  # lift-off
        d = math.atan2(fa_.nx * fb_.ny - fa_.ny * fb_.nx, fa_.nx * fb_.nx + fa_.ny * fb_.ny)
        wrap_angle = d + two_pi * round(((sb - sa) - d) / two_pi)
        e_x = pb_.cos_a * fb_.tx + pb_.sin_a * fb_.nx
        e_y = pb_.cos_a * fb_.ty + pb_.sin_a * fb_.ny
        rb_x = fb_.x + pb_.b * (pb_.cos_a * fb_.nx - pb_.sin_a * fb_.tx)
        rb_y = fb_.y + pb_.b * (pb_.cos_a * fb_.ny - pb_.sin_a * fb_.ty)
        length = l0 * (1.0 + eps)
        dlength = l0 * (0.0 + 1.0 * dz[3])
        residual = max(abs(g[0]), abs(g[1]), abs(g[2]), abs(g[3]))
        r = -dlength
        rate = -r * vel
        loa = rhythm * ((ip[0] - j[0]) * e_y - (ip[1] - j[1]) * e_x)
        if not (
            math.isfinite(length) and math.isfinite(rate) and math.isfinite(r)
            and math.isfinite(loa) and math.isfinite(eps) and math.isfinite(wrap_angle)
            and math.isfinite(residual)
        ):  # fmt: skip
            break
        if residual > lim.residual_limit * l0:
            break
        # ---- the Hill model
        force, passive, l_norm = _muscle_force(act, length, rate, muscle)
        torque = force * r
        if not (
            math.isfinite(force) and math.isfinite(passive) and math.isfinite(torque)
            and math.isfinite(l_norm)
        ):  # fmt: skip
            break
        # ---- accepted: commit the state and the row
        have_last, last_t, last_theta, a = True, tk, th, act
        have_pose, p_prev = True, th
        for q in range(4):
            z_prev[q] = z[q]
            dz_prev[q] = dz[q]
        row = out[k]
        row[0], row[1], row[2], row[3] = th, vel, uc, act
        row[4], row[5], row[6], row[7] = length, rate, r, loa
        row[8], row[9], row[10], row[11] = eps, wrap_angle, force, passive
        row[12], row[13] = torque, l_norm
        pr = poses[k]
        for q in range(4):
            pr[q] = z[q]
            pr[4 + q] = dz[q]
        pr[8], pr[9], pr[10], pr[11] = w[0], residual, res.iterations, wrap_angle
        pr[12], pr[13], pr[14], pr[15] = ip[0], ip[1], e_x, e_y
        pr[16], pr[17], pr[18], pr[19] = rb_x, rb_y, length, dlength
        k += 1
    state[0] = 1.0 if have_last else 0.0
    state[1], state[2], state[3] = last_t, last_theta, a
    state[4] = 1.0 if have_pose else 0.0
    state[5] = p_prev
    state[6:10] = z_prev
    state[10:14] = dz_prev
    return k


@dataclass
class BatchResult:
    """What ``run`` answered in compiled calls; the rest went through ``fallback``."""

    compiled: np.ndarray  # bool per sample: answered by the compiled path
    values: dict  # Reading field -> array (meaningful where ``compiled``)
    poses: np.ndarray  # (n, NPOSE), see NPOSE
    o: tuple
    calls: int = 0  # compiled calls made

    def pose(self, k: int) -> Pose:
        """Return the tracker's Pose of compiled sample k (for its contour)."""
        p = self.poses[k]
        return Pose(
            p=float(self.values['theta'][k]),
            s_oa=float(p[0]), sigma_a=float(p[1]), sigma_b=float(p[2]), q=float(p[3]),
            s_ob=float(p[8]), strain=float(p[3]), length=float(p[18]),
            wrap_angle=float(p[11]), dz_dp=tuple(float(v) for v in p[4:8]),
            dlength_dp=float(p[19]), residual=float(p[9]), iterations=int(p[10]),
            o=self.o, i=(float(p[12]), float(p[13])), e_cb=(float(p[14]), float(p[15])),
            r_b=(float(p[16]), float(p[17])), in_contact=True,
        )  # fmt: skip


def _state_of(ch: MuscleChannel) -> np.ndarray:
    s = np.zeros(NSTATE)
    if ch.last_t is not None:
        s[0], s[1], s[2] = 1.0, ch.last_t, ch.last_theta
    s[3] = ch.activation.a
    last = ch.tracker.last
    if last is not None and last.in_contact:
        s[4], s[5] = 1.0, last.p
        s[6:10] = last.z
        s[10:14] = last.dz_dp
    return s


def _settings(ch: MuscleChannel) -> tuple:
    """Return the (Solver, Limits, Hill) bundles of ``_trajectory``, as plain tuples."""
    model, tr, hill = ch.model, ch.tracker, ch.hill
    prof = model.profile
    newton = fast.NewtonSettings(
        model.tol * prof.l0, tracker_mod.WARM_MAX_ITER, wrap.MAX_WRAP_SIGMA, pose_mod.MIN_DAMPING
    )
    solver = Solver(
        model.surface.kernel_args, prof.kernel_args, wrap.FIXED_SETTINGS,
        model.drive.kernel_args, tuple(newton),
    )  # fmt: skip
    limits = Limits(
        float(tr.min_angle), float(tr.max_angle), float(tr.max_jump),
        float(ch.max_joint_velocity), tracker_mod.RESIDUAL_LIMIT,
        bool(model.surface.contains(*model.drive.o)),
    )  # fmt: skip
    muscle = Hill(
        np.array([
            hill.max_isometric_force, hill.optimal_fiber_length, hill.tendon_slack_length,
            hill.pennation_angle, hill.max_contraction_velocity,
            hill.activation_time_constant, hill.deactivation_time_constant,
        ]),
        _FL, _FV, PASSIVE_KPE, PASSIVE_E0,
    )  # fmt: skip
    return tuple(solver), tuple(limits), tuple(muscle)


def compiled_ok(ch: MuscleChannel) -> bool:
    """Tell whether the channel's model runs on the compiled Newton (ellipse, humerus)."""
    return available() and ch.model.compiled_newton


def run(ch: MuscleChannel, t, theta, theta_dot, excitation, fallback, usable=None):
    """
    Answer a trajectory on ``ch``; ``fallback(k)`` must answer sample k through ``ch``.

    ``theta_dot`` NaN means "not given" (the channel estimates it). Returns a
    :class:`BatchResult`; on return the channel's state is that after the last sample.
    """
    t = np.ascontiguousarray(t, dtype=float)
    n = len(t)
    theta = np.ascontiguousarray(theta, dtype=float)
    theta_dot = np.ascontiguousarray(theta_dot, dtype=float)
    u = np.ascontiguousarray(excitation, dtype=float)
    usable = np.ones(n, dtype=np.bool_) if usable is None else np.asarray(usable, np.bool_)
    out = np.zeros((n, len(OUT_FIELDS)))
    poses = np.zeros((n, NPOSE))
    done = np.zeros(n, dtype=bool)
    fast = compiled_ok(ch)
    consts = _settings(ch) if fast else None
    tr = ch.tracker
    o = tuple(map(float, ch.model.drive.o))
    calls = 0
    k = 0
    while k < n:
        stop = k
        if fast:
            state = _state_of(ch)
            stop = _trajectory(t, theta, theta_dot, u, usable, k, state, out, poses, *consts)
            calls += 1
            if stop > k:
                done[k:stop] = True
                tr.warm_solves += stop - k
                ch.last_t, ch.last_theta = float(state[1]), float(state[2])
                ch.activation.a = float(state[3])
                res = BatchResult(done, {}, poses, o)
                res.values['theta'] = out[:, 0]
                tr.last = res.pose(stop - 1)
        if stop >= n:
            break
        fallback(stop)
        k = stop + 1
    values = {f: out[:, c] for c, f in enumerate(OUT_FIELDS)}
    values['in_contact'] = np.ones(n, dtype=bool)
    return BatchResult(done, values, poses, o, calls)

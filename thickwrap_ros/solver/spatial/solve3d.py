"""
Solving one pose of the thick strand over a 3-D surface, and what a solved pose tells.

``Model3D.newton`` runs a damped Newton iteration on the six end conditions of
``constraints3d`` with their analytic Jacobian; on a sphere each step turns the chart by the
step's (q1, q2) and sets them back to 0 (a retraction: its first derivative is the Jacobian's
generator, so the iteration keeps Newton's convergence). Without a starting guess it starts
from the thin string (two tangent lines and the geodesic between them, exact for b = 0) and
follows the thickness up, b -> t b, t: 0 -> 1, as the planar solver (``solver.pose``).

Every solved ``Pose3`` carries the velocity-level solution dz/dtheta = -G_z^-1 G_p (Eq. 6.45,
6.51, with the strain as the fourth unknown as in the thesis' deltoid, section 6.6): the
length rate dl/dtheta = l0 deps/dtheta and the moment arm r = -dl/dtheta (the OpenSim
convention, tau = F r; MuJoCo's ``ten_moment`` is +dl/dq), and the line-of-action arm
-e_CB . dI/dtheta of the free line B -> I about the joint axis (``solver.tracker``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from . import constraints3d, wrap3d
from .drive import JointDrive
from .geometry import Chart, chart_for, end_frame, EXTRUDED, section
from .surfaces import EllipticCylinder, Sphere, SurfaceError, unit
from ..pose import (
    damped_newton, follow_thickness, NEWTON_MAX_ITER, NEWTON_TOL, Segments, SolveError,
    wrap_angle_of,
)
from ..surface import Ellipse, ellipse_frame, Frame
from ..thickness import Profile


class OutOfRange3(SolveError):
    """The pose lies outside what the model represents (the reason is the message)."""


@dataclass(frozen=True, eq=False)
class Pose3(Segments):
    """A solved configuration (SI units)."""

    theta: float
    z: tuple  # (s_OA, sigma_A, sigma_B, eps, z5, z6); on a sphere z5 = z6 = 0
    chart: Chart
    s_ob: float
    strain: float
    length: float  # l = l0 (1 + eps)
    dz_dtheta: tuple
    dlength_dtheta: float
    residual: float
    iterations: int
    o: tuple
    i: tuple
    di: tuple  # dI/dtheta
    e_cb: tuple  # unit direction of the free line B -> I
    r_b: tuple  # centerline point B
    r_a: tuple  # centerline point A
    e_ca: tuple  # unit direction of the free line O -> A
    e_pb: tuple  # e_C_perp at B (on a free strand: its cross-section direction)
    in_contact: bool = True
    #: a free strand's lower bound of its tube clearance min_s (d(r(s)) - b(s)), which bounds
    #: its gap from below (the compiled path's, ``straight3d.straight``); -inf where unknown
    clearance: float = -math.inf

    @property
    def moment_arm(self) -> float:
        """Return r = -dl/dtheta."""
        return -self.dlength_dtheta

    @property
    def line_of_action_moment_arm(self) -> float:
        """-e_CB . dI/dtheta: the lever of the free line B -> I about the joint axis."""
        return -float(np.dot(self.e_cb, self.di))

    @property
    def sigma_a(self) -> float:
        return self.z[1]

    @property
    def sigma_b(self) -> float:
        return self.z[2]

    @property
    def s_oa(self) -> float:
        """Return the arc length from O to A (a free strand: to its closest approach)."""
        return self.z[0]

    @property
    def wrap_angle(self) -> float:
        """
        Return phi_B - phi_A: the turn of the surface normal from A to B in the chart's section.

        The geodesic's normal is the cross-section's normal (a cylinder) or the great circle's
        (a sphere), so this is ``solver.pose.wrap_angle_of`` on the chart's ellipse; 0 on a
        free strand.
        """
        if not self.in_contact:
            return 0.0
        sa, sb = self.sigma_a, self.sigma_b
        return wrap_angle_of(ellipse_frame(self.chart.section, sa),
                             ellipse_frame(self.chart.section, sb), sa, sb)

    def length_rate(self, theta_dot: float) -> float:
        """dl/dt = (dl/dtheta) theta_dot."""
        return self.dlength_dtheta * theta_dot


def _norm(g) -> float:
    m = 0.0
    for v in g:
        if not math.isfinite(v):
            return math.inf
        m = max(m, abs(float(v)))
    return m


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        x = np.linalg.solve(A, b)
    except np.linalg.LinAlgError as exc:
        raise SolveError('singular constraint Jacobian') from exc
    if not np.all(np.isfinite(x)):
        raise SolveError('singular constraint Jacobian')
    return x


@dataclass(frozen=True, eq=False)
class Model3D:
    """A thick muscle (profile) over a 3-D surface with its ends given by a ``JointDrive``."""

    surface: object
    profile: Profile
    drive: JointDrive
    wrap_axis: object = None  # the strand turns counter-clockwise about it (geometry.chart_for)
    tol: float = NEWTON_TOL
    max_iter: int = NEWTON_MAX_ITER

    def __post_init__(self):
        if self.wrap_axis is not None:
            object.__setattr__(self, 'wrap_axis', unit(self.wrap_axis, 'muscle.wrap_axis'))
        if not isinstance(self.surface, (Sphere, EllipticCylinder)):
            raise SurfaceError(f'surface must be a Sphere, Cylinder or EllipticCylinder, got '
                               f'{type(self.surface).__name__}')
        if not isinstance(self.drive, JointDrive):
            raise SurfaceError(f'drive must be a JointDrive, got {type(self.drive).__name__}')
        if self.surface.contains(self.drive.origin):
            raise SurfaceError(
                f'muscle.origin {[float(v) for v in self.drive.origin]} lies inside the '
                f'{self.surface.kind}'
            )

    # ------------------------------------------------------------------ Newton
    def evaluate(self, chart: Chart, z, theta: float, profile: Profile | None = None):
        """``constraints3d.evaluate`` with this model's profile (or ``profile``)."""
        return constraints3d.evaluate(chart, profile or self.profile, self.drive, z, theta)

    def newton(self, chart: Chart, z0, theta: float, profile: Profile | None = None,
               max_iter: int | None = None):
        """Damped Newton on g(z, theta) = 0. Returns (z, evaluation, iterations)."""
        prof = profile or self.profile
        tol = self.tol * prof.l0
        z = np.array(z0, dtype=float)
        try:
            ev = self.evaluate(chart, z, theta, prof)
        except (ArithmeticError, ValueError) as exc:
            raise SolveError(f'starting point outside the model: {exc}') from exc
        return damped_newton(lambda zt, cur: self.evaluate(cur.chart, zt, theta, prof),
                             self._recentred(ev, z), ev, tol, max_iter or self.max_iter,
                             self._recentred, _solve, _norm)

    @staticmethod
    def _recentred(ev, z) -> np.ndarray:
        """Return z with (q1, q2) = 0 on a sphere: the evaluation's chart has taken them up."""
        if ev.chart.kind != EXTRUDED:
            z = np.array(z, dtype=float)
            z[4:] = 0.0
        return z

    # --------------------------------------------------------------- cold solve
    def chart(self, theta: float) -> Chart:
        """Return the chart of a cold solve at theta (``geometry.chart_for``)."""
        o, i, _ = self.drive.ends(theta)
        return chart_for(self.surface, o, i, self.wrap_axis)

    def thin_guess(self, chart: Chart, theta: float) -> np.ndarray:
        """
        Unknowns of the thin string: tangent points from O and to I, the geodesic between.

        In the chart's cross-section plane the tangent points are the planar ones
        (``solver.surface.Ellipse.tangent_sigma``); a cylinder is developable, so the thin
        string is a straight line of the development, and its pitch is the rise of I over O
        divided by the developed length. When the straight line clears the surface the guess
        is the analytic continuation with a negative arc, as in the plane.
        """
        o, i, _ = self.drive.ends(theta)
        ox, oy, ow = chart.planar(o)
        ix, iy, iw = chart.planar(i)
        ell = Ellipse(*chart.section)
        sa = ell.tangent_sigma(ox, oy, leaving=False)
        sb = ell.tangent_sigma(ix, iy, leaving=True)
        while sb < sa:
            sb += 2.0 * math.pi
        while sb - sa > 2.0 * math.pi:
            sb -= 2.0 * math.pi
        fa = Frame(*ellipse_frame(chart.section, sa))
        h_oa = math.hypot(fa.x - ox, fa.y - oy)
        if ell.segment_clears((ox, oy), (ix, iy)):
            sb -= 2.0 * math.pi
            run = math.hypot(ix - ox, iy - oy)
        else:
            fb = Frame(*ellipse_frame(chart.section, sb))
            thin = self.profile.scaled(0.0)
            arc = wrap3d.integrate(chart, thin, sa, sb, 0.0, 0.0, 0.0).arc
            run = h_oa + arc + math.hypot(ix - fb.x, iy - fb.y)
        T = (iw - ow) / run if chart.kind == EXTRUDED else 0.0
        scale = math.sqrt(1.0 + T * T)
        eps = run * scale / self.profile.l0 - 1.0
        z5, z6 = (ow + T * h_oa, T) if chart.kind == EXTRUDED else (0.0, 0.0)
        return np.array([h_oa * scale, sa, sb, eps, z5, z6])

    def cold(self, theta: float):
        """Solve from nothing: thin string, then continuation of the thickness."""
        chart = self.chart(theta)
        return follow_thickness(
            lambda z, ev, t: self.newton(ev.chart if ev else chart, z, theta,
                                         self.profile.scaled(t)),
            self.thin_guess(chart, theta))

    # ----------------------------------------------------------------- results
    def solve(self, theta: float, guess: Pose3 | None = None) -> Pose3:
        """Position-level solve at theta, warm from the velocity-level prediction of ``guess``."""
        if guess is None:
            z, ev, its = self.cold(theta)
        else:
            z0 = np.array(guess.z) + (theta - guess.theta) * np.array(guess.dz_dtheta)
            z, ev, its = self.newton(guess.chart, z0, theta)
        return self.pose(theta, z, ev, its)

    def pose(self, theta: float, z, ev: constraints3d.Evaluation3, iterations: int = 0) -> Pose3:
        """Return the pose of a converged evaluation and its velocity level -G_z^-1 G_p."""
        dz = _solve(ev.G_z, -ev.G_p)
        eb, ea = ev.end_b, ev.end_a
        return Pose3(
            theta=float(theta),
            z=tuple(float(v) for v in z),
            chart=ev.chart,
            s_ob=ev.wrap.s_ob,
            strain=ev.eps,
            length=self.profile.l0 * (1.0 + ev.eps),
            dz_dtheta=tuple(float(v) for v in dz),
            dlength_dtheta=float(self.profile.l0 * dz[3]),
            residual=_norm(ev.g),
            iterations=iterations,
            o=tuple(ev.o), i=tuple(ev.i), di=tuple(ev.di),
            e_cb=tuple(eb.e_c),
            r_b=tuple(eb.Q + eb.b * eb.e_p),
            r_a=tuple(ea.Q + ea.b * ea.e_p),
            e_ca=tuple(ea.e_c),
            e_pb=tuple(eb.e_p),
        )

    # ----------------------------------------------------------------- contour
    def contour(self, pose: Pose3, n_wrap: int = 40, n_free: int = 8) -> np.ndarray:
        """
        Centerline, outer and inner boundary from O to I in the plane of the strand: (3, n, 3).

        Free ends: straight along e_C with the cross-section +-b e_C_perp; wrapped part
        r_P = Q + b e_C_perp (Eq. 3.27) over the geodesic, e_C_perp tilted as in ``geometry``.
        """
        prof, eps = self.profile, pose.strain

        def free(start, e, e_p, s0, s1, n):
            out = np.empty((3, n, 3))
            for k, s in enumerate(np.linspace(s0, s1, n)):
                b = prof.at(float(s), eps).b
                c = np.asarray(start) + (s - s0) * np.asarray(e)
                out[:, k] = (c, c + b * e_p, c - b * e_p)
            return out

        if not pose.in_contact:
            e = np.asarray(pose.e_cb)
            return free(pose.o, e, np.asarray(pose.e_pb), 0.0, pose.length,
                        n_wrap + 2 * n_free - 2)  # as many points as a wrapped one
        chart = pose.chart
        s_oa, sa, sb = pose.z[:3]
        T = pose.z[5] if chart.kind == EXTRUDED else 0.0
        w_a = pose.z[4] if chart.kind == EXTRUDED else 0.0
        sig = np.linspace(sa, sb, n_wrap)
        y = wrap3d.integrate(chart, prof, sa, sb, s_oa, eps, T, t_eval=sig)

        mid = np.empty((3, n_wrap, 3))
        for k in range(n_wrap):
            pt = prof.at(y[0, k], eps)
            e = section(chart, sig[k], w_a + T * y[4, k], T, pt)
            mid[:, k] = (e.Q + pt.b * e.e_p, e.Q + 2.0 * pt.b * e.e_p, e.Q)
        ea = end_frame(chart, sa, w_a, T, prof.at(s_oa, eps))
        eb = end_frame(chart, sb, w_a + T * y[4, -1], T, prof.at(pose.s_ob, eps))
        head = free(pose.o, ea.e_c, ea.e_p, 0.0, s_oa, n_free)
        tail = free(pose.r_b, eb.e_c, eb.e_p, pose.s_ob, pose.length, n_free)
        return np.concatenate([head[:, :-1], mid, tail[:, 1:]], axis=1)

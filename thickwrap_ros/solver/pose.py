"""
Solving one pose at position level, and what a solved pose tells.

``Model.solve`` runs a Newton iteration on the four constraints of Eq. (6.33)-(6.36) with
the analytic Jacobian of ``constraints.py`` (the "iteration" method of Tables 5.1 and 6.1).
Without a starting guess it starts from the thin string (two tangent lines and the arc,
exact when b = 0) and follows the thickness up in a continuation b -> t b, t: 0 -> 1.

Every solved ``Pose`` carries the velocity-level solution dz/dp = -G_z^-1 G_p
(Eq. 6.45, 6.51), from which the moment arm r = -dl/dtheta is taken: it is the
implicit-function derivative of the position-level solution, not a finite difference.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from . import constraints, fast, kernel, wrap
from .drives import HumerusDrive
from .jit import jit
from .surface import Frame, Surface
from .thickness import Profile, profile_point, ProfilePoint

#: Newton stops when max|g| <= NEWTON_TOL * l0.
NEWTON_TOL = 1e-12
NEWTON_MAX_ITER = 30
#: Smallest damping factor of the Newton line search: the step is halved while max|g| does
#: not decrease, and taken as it is once the factor is below this.
MIN_DAMPING = 1e-3
#: Smallest thickness-continuation step before a cold solve gives up.
MIN_CONTINUATION_STEP = 1.0 / 256
CONTINUATION_STEPS = 4


class SolveError(RuntimeError):
    """The constraints could not be satisfied at this pose."""


def damped_newton(evaluate, z, ev, tol: float, cap: int, retract=None, solve=None,
                  norm_of=None):
    """
    Run Newton's method on g(z) = 0 (Eq. 6.44) from z and its evaluation ev.

    ``evaluate(z, current)`` returns the evaluation (with ``g`` and ``G_z``) at z, given the
    current one; ``retract(evaluation, z)``, when given, maps z after each step back onto its
    chart; ``solve(A, b)`` and ``norm_of(g)`` default to the planar 4 x 4 system's. A step is
    halved while max|g| does not decrease, and taken once the factor falls below
    MIN_DAMPING. Returns (z, evaluation, iterations); raises SolveError when max|g|
    stays above ``tol`` after ``cap`` iterations or a step leaves the model's domain.
    """
    solve, norm_of = solve or _solve, norm_of or _norm
    norm = norm_of(ev.g)
    for it in range(1, cap + 1):
        if norm <= tol:
            return z, ev, it - 1
        dz = solve(ev.G_z, -ev.g)
        step = 1.0
        while True:
            zt = z + step * dz
            try:
                evt = evaluate(zt, ev)
                nt = norm_of(evt.g)
            except (ArithmeticError, ValueError):
                nt = math.inf
            if nt < norm or step < MIN_DAMPING:
                break
            step *= 0.5
        if not math.isfinite(nt):
            raise SolveError('Newton step left the domain of the model')
        z, ev, norm = (retract(evt, zt) if retract else zt), evt, nt
    if norm <= tol:
        return z, ev, cap
    raise SolveError(f'Newton did not converge: max|g| = {norm:.3e} after {cap} iterations')


def follow_thickness(solve_at, z):
    """
    Solve the thin string from z, then follow the thickness up, b -> t b, t: 0 -> 1.

    ``solve_at(z, evaluation, t)`` runs Newton from z (and the last evaluation, None at
    first) on the profile scaled by t, returning (z, evaluation, iterations). A failed step
    is halved, down to MIN_CONTINUATION_STEP; a taken one doubles. Returns (z, evaluation,
    the iterations of all steps).
    """
    z, ev, total = solve_at(z, None, 0.0)
    t, step = 0.0, 1.0 / CONTINUATION_STEPS
    while t < 1.0:
        t_next = min(1.0, t + step)
        try:
            z_next, ev_next, its = solve_at(z, ev, t_next)
        except SolveError:
            step *= 0.5
            if step < MIN_CONTINUATION_STEP:
                raise
            continue
        total += its
        z, ev, t = z_next, ev_next, t_next
        step = min(2.0 * step, 1.0)
    return z, ev, total


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A x = b for the 4 x 4 constraint Jacobian (``kernel.solve_small``)."""
    try:
        x = kernel.solve_small(A, b.reshape(len(b), 1))[:, 0]
    except ZeroDivisionError as exc:
        raise SolveError('singular constraint Jacobian') from exc
    if not np.all(np.isfinite(x)):
        raise SolveError('singular constraint Jacobian')
    return x


def _norm(g: np.ndarray) -> float:
    return max(abs(float(g[0])), abs(float(g[1])), abs(float(g[2])), abs(float(g[3])))


@jit
def wrap_angle_of(fa, fb, sigma_a, sigma_b):
    """
    Return phi_B - phi_A, the rotation of the surface normal from A to B [rad].

    The angle between the normals at A and B (frames ``surface.Frame``), taken on the branch
    nearest to the wrapped arc sigma_B - sigma_A, so that it counts whole turns.
    """
    a, b = Frame(*fa), Frame(*fb)
    d = math.atan2(a.nx * b.ny - a.ny * b.nx, a.nx * b.nx + a.ny * b.ny)
    two_pi = 2.0 * math.pi
    return d + two_pi * round(((sigma_b - sigma_a) - d) / two_pi)


@jit
def free_line(fb, pb):
    """
    Return (e_CB, r_B): the free line's direction B -> I and the centerline point B.

    e_CB = cos(alpha) t + sin(alpha) n and r_B = x_Q + b (cos(alpha) n - sin(alpha) t) at B
    (Eq. 3.27 with the frame ``fb`` and the profile point ``pb`` of B).
    """
    f, p = Frame(*fb), ProfilePoint(*pb)
    e = (p.cos_a * f.tx + p.sin_a * f.nx, p.cos_a * f.ty + p.sin_a * f.ny)
    r_b = (f.x + p.b * (p.cos_a * f.nx - p.sin_a * f.tx),
           f.y + p.b * (p.cos_a * f.ny - p.sin_a * f.ty))
    return e, r_b


class Segments:
    """The arc lengths of a pose's three segments, from its s_oa, s_ob and length."""

    @property
    def s_ab(self) -> float:
        """Return the wrapped arc length from A to B (0 on a free strand)."""
        return self.s_ob - self.s_oa

    @property
    def s_bi(self) -> float:
        """Return the arc length from B to I."""
        return self.length - self.s_ob


@dataclass(frozen=True)
class Pose(Segments):
    """A solved configuration. Lengths in the units of the model (SI in the node)."""

    p: float  # driver value (theta [rad] for the humerus drive)
    s_oa: float
    sigma_a: float
    sigma_b: float
    q: float  # fourth unknown (strain for the humerus drive)
    s_ob: float
    strain: float
    length: float  # l = l0 (1 + eps)
    wrap_angle: float  # phi_B - phi_A, rotation of the surface normal [rad]
    dz_dp: tuple  # d(s_OA, sigma_A, sigma_B, q)/dp, velocity level
    dlength_dp: float  # dl/dp from the velocity-level equations
    residual: float  # max |g| at the solution
    iterations: int
    o: tuple
    i: tuple
    e_cb: tuple  # unit direction of the free line B -> I
    r_b: tuple  # centerline point B
    in_contact: bool = True
    #: the free strand's gap, or a lower bound of it (``contact.straight_of``); 0 wrapped
    clearance: float = 0.0

    @property
    def z(self) -> np.ndarray:
        return np.array([self.s_oa, self.sigma_a, self.sigma_b, self.q])

    def z_dot_array(self) -> np.ndarray:
        return np.array(self.dz_dp)


@dataclass(frozen=True)
class Model:
    """A thick muscle (profile) over a convex surface with ends given by a drive."""

    surface: Surface
    profile: Profile
    drive: object
    tol: float = NEWTON_TOL
    max_iter: int = NEWTON_MAX_ITER
    integrator: str = wrap.AUTO  # inner integration: 'auto', 'lean', 'fast' or 'reference'

    # ------------------------------------------------------------------ Newton
    @property
    def compiled_newton(self) -> bool:
        """
        Tell whether ``newton`` runs as one compiled call (``fast.newton``).

        That is the lean or the fast path (``shapes.COMPILED``) with the humerus drive.
        """
        return (
            isinstance(self.drive, HumerusDrive)
            and wrap.choose(self.integrator, self.surface) in wrap.SETTINGS
        )

    @property
    def lean(self) -> bool:
        """Tell whether warm updates take the lean one-evaluation step (``warm``)."""
        return (
            isinstance(self.drive, HumerusDrive)
            and wrap.choose(self.integrator, self.surface) == wrap.LEAN
        )

    @property
    def fixed_settings(self) -> tuple:
        """Return the compiled integrator's settings (``wrap.SETTINGS``) of this model."""
        return wrap.SETTINGS[wrap.choose(self.integrator, self.surface)]

    def newton(self, z0, p: float, profile: Profile | None = None, max_iter: int | None = None):
        """Damped Newton on g(z, p) = 0. Returns (z, evaluation, iterations)."""
        if self.compiled_newton:
            return self.newton_compiled(z0, p, profile, max_iter)
        return self.newton_python(z0, p, profile, max_iter)

    def newton_compiled(
        self, z0, p: float, profile: Profile | None = None, max_iter: int | None = None
    ):
        """``newton_python``'s iteration in one compiled call (``fast.newton``)."""
        prof = profile or self.profile
        cap = max_iter or self.max_iter
        # a fast.NewtonSettings, as the plain tuple the compiled call takes
        settings = (self.tol * prof.l0, cap, wrap.MAX_WRAP_SIGMA, MIN_DAMPING)
        res = fast.newton(self.surface, prof, self.drive, p, z0, settings, self.fixed_settings)
        if res.status != fast.WRAP_OK:
            raise SolveError(fast.failure(res))
        ds = res.drive_state
        ev = constraints.Evaluation(res.g, res.G_z, res.G_p, res.wrap, ds.eps, ds)
        return res.z, ev, res.iterations

    def newton_python(
        self, z0, p: float, profile: Profile | None = None, max_iter: int | None = None
    ):
        """Run damped Newton on ``constraints.evaluate`` (any drive, either path)."""
        prof = profile or self.profile
        tol = self.tol * prof.l0
        z = np.array(z0, dtype=float)
        try:
            ev = constraints.evaluate(self.surface, prof, self.drive, z, p, self.integrator)
        except (ArithmeticError, ValueError) as exc:
            raise SolveError(f'starting point outside the model: {exc}') from exc
        return damped_newton(
            lambda zt, _: constraints.evaluate(self.surface, prof, self.drive, zt, p,
                                               self.integrator),
            z, ev, tol, max_iter or self.max_iter)

    # --------------------------------------------------------------- cold solve
    def thin_guess(self, p: float, q_guess: float | None = None) -> np.ndarray:
        """
        Unknowns of the thin string: tangent points from O and to I, arc between.

        When the straight line O-I clears the surface the thin string does not wrap; the
        guess is then the analytic continuation with a small negative arc (see contact.py).
        """
        q = 0.0 if q_guess is None else q_guess
        ds = self.drive.evaluate(p, q)
        sa = self.surface.tangent_sigma(*ds.o, leaving=False)
        sb = self.surface.tangent_sigma(*ds.i, leaving=True)
        while sb < sa:
            sb += 2.0 * math.pi
        while sb - sa > 2.0 * math.pi:
            sb -= 2.0 * math.pi
        if self.surface.segment_clears(ds.o, ds.i):
            sb -= 2.0 * math.pi
        fa = self.surface.frame(sa)
        s_oa = math.hypot(fa.x - ds.o[0], fa.y - ds.o[1])
        if q_guess is None and self.drive.unknown_name == 'strain':
            if sb > sa:
                fb = self.surface.frame(sb)
                try:
                    arc = wrap.integrate(
                        self.surface, self.profile.scaled(0.0), sa, sb, 0.0, 0.0, self.integrator
                    ).s_ob
                except ArithmeticError as exc:
                    raise SolveError(f'no thin-string start: {exc}') from exc
                thin = s_oa + arc + math.hypot(ds.i[0] - fb.x, ds.i[1] - fb.y)
            else:
                thin = math.dist(ds.o, ds.i)
            q = thin / self.profile.l0 - 1.0
        return np.array([s_oa, sa, sb, q])

    def cold(self, p: float, q_guess: float | None = None):
        """Solve from nothing: thin string, then continuation of the thickness."""
        return follow_thickness(
            lambda z, _, t: self.newton(z, p, self.profile.scaled(t)), self.thin_guess(p, q_guess)
        )

    # ----------------------------------------------------------------- results
    def solve(self, p: float, guess=None) -> Pose:
        """Position-level solve at driver value p (warm from ``guess`` if given)."""
        if guess is None:
            z, ev, its = self.cold(p)
        else:
            z, ev, its = self.newton(guess, p)
        return self.pose(p, z, ev, its)

    def pose(self, p: float, z, ev: constraints.Evaluation, iterations: int = 0) -> Pose:
        dz = _solve(ev.G_z, -ev.G_p)
        ds = ev.drive_state
        deps = ds.deps_dp + ds.deps_dq * dz[3]
        s_oa, sa, sb, q = (float(v) for v in z)
        fa, fb = tuple(ev.wrap.frame_a), tuple(ev.wrap.frame_b)
        wrap_angle = wrap_angle_of(fa, fb, sa, sb)
        e_cb, r_b = free_line(fb, tuple(ev.wrap.point_b))
        return Pose(
            p=float(p),
            s_oa=s_oa,
            sigma_a=sa,
            sigma_b=sb,
            q=q,
            s_ob=ev.wrap.s_ob,
            strain=ev.eps,
            length=self.profile.l0 * (1.0 + ev.eps),
            wrap_angle=wrap_angle,
            dz_dp=tuple(float(v) for v in dz),
            dlength_dp=float(self.profile.l0 * deps),
            residual=_norm(ev.g),
            iterations=iterations,
            o=tuple(ds.o),
            i=tuple(ds.i),
            e_cb=e_cb,
            r_b=r_b,
        )

    def evaluate(self, z, p: float) -> constraints.Evaluation:
        return constraints.evaluate(self.surface, self.profile, self.drive, z, p, self.integrator)

    def residual(self, pose: Pose) -> float:
        return _norm(self.evaluate(pose.z, pose.p).g)

    # ----------------------------------------------------------------- contour
    def contour(self, pose: Pose, n_wrap: int = 40, n_free: int = 8) -> np.ndarray:
        """
        Centerline, outer and inner boundary from O to I: array (3, n, 2).

        Free ends: straight centerline along e_C with the cross-section +-b(s) e_C_perp
        normal to it; wrapped part by Eq. (3.27). Index 1 is the outer boundary (away from
        the surface), index 2 the inner one (on the surface in the wrapped part).
        """
        eps = pose.strain
        prof = self.profile

        def free(start, direction, s0, s1, n):
            ex, ey = direction
            s = np.linspace(s0, s1, n)
            args = prof.kernel_args
            b = np.array([profile_point(args, float(x), eps)[0] for x in s])  # ProfilePoint.b
            c = np.asarray(start, dtype=float) + np.outer(s - s0, (ex, ey))
            off = np.outer(b, (ey, -ex))  # b e_C_perp, e_C turned by -90 degrees
            return np.stack([c, c + off, c - off])

        if not pose.in_contact:  # free straight muscle (contact.py)
            return free(pose.o, pose.e_cb, 0.0, pose.length, n_wrap + 2 * n_free - 2)
        mid = wrap.wrapped_contour(self.surface, prof, pose.sigma_a, pose.sigma_b, pose.s_oa,
                                   eps, n_wrap, self.integrator)[:3]
        fa = self.surface.frame(pose.sigma_a)
        pa = prof.at(pose.s_oa, eps)
        e_ca = (pa.cos_a * fa.tx + pa.sin_a * fa.nx, pa.cos_a * fa.ty + pa.sin_a * fa.ny)
        head = free(pose.o, e_ca, 0.0, pose.s_oa, n_free)
        tail = free(pose.r_b, pose.e_cb, pose.s_ob, pose.length, n_free)
        return np.concatenate([head[:, :-1], mid, tail[:, 1:]], axis=1)

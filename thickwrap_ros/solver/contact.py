"""
Contact or not: the free straight muscle, the gap function, and the contact-aware solve.

When the thick muscle O -> I clears the surface it is a straight strand: centerline length
l = |I - O|, strain l/l0 - 1, direction e = (I - O)/l, cross-section along e_C_perp (e turned
by -90 degrees, away from a surface passed counter-clockwise). Its inner boundary is
r(s) - b(s) e_C_perp, and the gap is the smallest signed distance from that boundary to the
surface (negative when it cuts in).

The wrapped solution continues analytically past lift-off with a negative wrapped arc
sigma_B - sigma_A. At the transition the two configurations coincide: the wrapped segment
has zero length, O, A = B and I are collinear and the inner boundary touches the surface
tangentially (gap = 0). So length, moment arm and length rate are continuous across it.

Poses the model cannot represent raise ``OutOfRange`` with the reason.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from .drives import humerus_ends, HumerusArgs, HumerusDrive
from .jit import jit
from .pose import Model, Pose, SolveError
from .strand_gap import strand_gap
from .thickness import largest_b, ProfileArgs, strain_constants, strain_range_of

#: Samples along the straight muscle before the minimum gap is refined.
GAP_SAMPLES = 64
#: A gap above -GAP_TOL * l0 counts as not cutting into the surface.
GAP_TOL = 1e-9
#: The closest approach along the straight muscle is refined to GAP_S_TOL * its length.
GAP_S_TOL = 1e-12
#: A touchdown or lift-off is located to TRANSITION_TOL in the driver (rad for the humerus).
TRANSITION_TOL = 1e-12


class OutOfRange(SolveError):
    """The pose lies outside what the model represents (the reason is the message)."""


def check_pose_inputs(model: Model, p: float) -> None:
    """Raise OutOfRange for ends inside the surface."""
    ds = model.drive.evaluate(p, 0.0)
    if model.surface.contains(*ds.o):
        raise OutOfRange(f'origin O {tuple(round(v, 6) for v in ds.o)} lies inside the surface')
    if isinstance(model.drive, HumerusDrive) and model.surface.contains(*ds.i):
        raise OutOfRange(f'insertion I {tuple(round(v, 6) for v in ds.i)} lies inside the surface')


def _check_strain(model: Model, eps: float) -> None:
    lo, hi = model.profile.strain_range()
    if not lo < eps < hi:
        raise OutOfRange(f'strain {eps:.4f} outside the profile model range ({lo}, {hi})')


def gap(model: Model, o, i, eps: float) -> tuple[float, float, float]:
    """(gap, s at closest approach, sigma of the closest surface point) of the straight muscle."""
    surf = model.surface
    o = (float(o[0]), float(o[1]))
    i = (float(i[0]), float(i[1]))
    return strand_gap(
        surf.kernel_args, model.profile.kernel_args, o, i, float(eps), GAP_SAMPLES, GAP_S_TOL
    )


@jit
def straight_of(surf, prof, drive, theta, last):
    """
    Return the free straight strand of the humerus drive ``drive`` at theta (plain tuples).

    (in strain range, length, eps, e, dl/dtheta, gap, s at the closest approach, sigma of
    the closest surface point, I): l = |I - O|, eps = l/l0 - 1,
    e = (I - O)/l, dl/dtheta = e . dI/dtheta, and the gap of ``strand_gap``.
    ``last``: (I, eps, gap, s, sigma) of the last free pose when the gap may be bounded
    from it (``clearance``), or None. When the bound stays >= 0 the strand is certainly
    clear; the gap returned is then that bound, the closest approach the last pose's, and
    the gap is not evaluated.
    """
    o = HumerusArgs(*drive).o
    i, di = humerus_ends(drive, theta)
    length = math.hypot(i[0] - o[0], i[1] - o[1])
    eps = length / ProfileArgs(*prof).l0 - 1.0
    lo, hi = strain_range_of(prof)
    e = ((i[0] - o[0]) / length, (i[1] - o[1]) / length)
    dl = e[0] * di[0] + e[1] * di[1]
    if not lo < eps < hi:
        return False, length, eps, e, dl, 0.0, 0.0, 0.0, i
    if last is not None:
        i_last, eps_last, gap_last, s_last, sigma_last = last
        bound = gap_last - clearance_loss(prof, o, i_last, eps_last, i, eps)
        if bound >= 0.0:
            return True, length, eps, e, dl, bound, s_last, sigma_last, i
    g, s_min, sigma = strand_gap(surf, prof, o, i, eps, GAP_SAMPLES, GAP_S_TOL)
    return True, length, eps, e, dl, g, s_min, sigma, i


@jit
def clearance_loss(prof, o, i0, eps0, i1, eps1):
    """
    Return a bound on how much the gap of the straight strand O -> I can shrink from I0 to I1.

    The inner boundary at u = s/l in [0, 1] is C(u) = O + u (I - O) - G B(u l0) e_perp with
    G = scale g(eps) (``thickness``), and the signed distance to a convex surface is
    1-Lipschitz, so the gap falls by at most max_u |C1(u) - C0(u)| <=
    |dI| + max|B| (|dG| + |G0| 2 |dI| / l0_strand), with |de_perp| <= 2 |dI| / |I0 - O|.
    """
    g0 = strain_constants(prof, eps0)[3]  # scale g(eps)
    g1 = strain_constants(prof, eps1)[3]
    b_max = largest_b(prof)
    di = math.hypot(i1[0] - i0[0], i1[1] - i0[1])
    l_0 = math.hypot(i0[0] - o[0], i0[1] - o[1])
    return di + b_max * (abs(g1 - g0) + abs(g0) * 2.0 * di / l_0)


def straight(model: Model, p: float, last: Pose | None = None) -> tuple[Pose, float]:
    """
    Return the free straight configuration at driver p and its gap (humerus drive only).

    ``last``: the last free pose, when the gap may be bounded from it (``straight_of``); the
    pose's ``clearance`` is then that bound, else the gap.
    """
    drive = model.drive
    if not isinstance(drive, HumerusDrive):
        raise SolveError('the free straight configuration needs a humerus drive')
    ref = None
    if last is not None and not last.in_contact:
        ref = (last.i, last.strain, last.clearance, last.s_oa, last.sigma_a)
    ok, length, eps, e, dl, g, s_min, sigma, i = straight_of(
        model.surface.kernel_args, model.profile.kernel_args, drive.kernel_args, float(p), ref)
    if not ok:
        _check_strain(model, eps)
    o = drive.o
    r_b = (o[0] + s_min * e[0], o[1] + s_min * e[1])
    pose = Pose(
        p=float(p),
        s_oa=s_min,
        sigma_a=sigma,
        sigma_b=sigma,
        q=eps,
        s_ob=s_min,
        strain=eps,
        length=length,
        wrap_angle=0.0,
        dz_dp=(0.0, 0.0, 0.0, dl / model.profile.l0),
        dlength_dp=dl,
        residual=0.0,
        iterations=0,
        o=tuple(o),
        i=tuple(i),
        e_cb=e,
        r_b=r_b,
        in_contact=False,
        clearance=g,
    )
    return pose, g


def solve(model: Model, p: float, guess=None) -> Pose:
    """Solve wrapped when the muscle touches the surface, straight when it does not."""
    check_pose_inputs(model, p)
    tol = GAP_TOL * model.profile.l0
    try:
        pose = model.solve(p, guess=guess)
    except SolveError as exc:
        wrapped_error = exc
        pose = None
    if pose is not None and pose.sigma_b >= pose.sigma_a:
        _check_strain(model, pose.strain)
        return pose
    if isinstance(model.drive, HumerusDrive):
        free, g = straight(model, p)
        if g >= -tol:
            return free
        if pose is None:
            raise SolveError(
                f'muscle cuts into the surface (gap {g:.3g}) and the wrapped solve '
                f'failed: {wrapped_error}'
            )
    if pose is None:
        raise wrapped_error
    raise SolveError('wrapped solution has a negative arc but the straight muscle cuts in')


def locate_transition(model: Model, p0: float, p1: float) -> float:
    """Driver value between p0 and p1 where the straight muscle's gap crosses zero."""
    return brentq(lambda p: straight(model, p)[1], p0, p1, xtol=TRANSITION_TOL)

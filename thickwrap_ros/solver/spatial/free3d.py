"""
Contact or not in 3-D: the free straight strand, its gap, and the contact-aware solve.

When the strand O -> I clears the surface it is straight: l = |I - O|, eps = l/l0 - 1,
e = (I - O)/l, dl/dtheta = e . dI/dtheta and the moment arm -e . dI/dtheta equals the
line-of-action arm. Its thickness lies in the plane of e and the surface normal: at each s
the cross-section direction e_perp(s) is the outward normal N of the surface point closest
to the centerline point r(s), made perpendicular to e and turned to the side of e x a (a the
chart's axis, about which a touching strand would wrap counter-clockwise). In a
cross-section of a cylinder and in the great-circle plane of a sphere e_perp = e x a, the
planar solver's e turned by -90 degrees (``solver.contact``). The inner boundary is
r(s) - b(s) e_perp(s) and the gap is its smallest signed distance from the surface.

The wrapped solution continues analytically past lift-off with sigma_B < sigma_A; at the
transition the wrapped segment has zero length, O, A = B and I are collinear and the inner
boundary touches the surface (gap 0), so length, arm and rate are continuous across it.
Touchdown starts the wrapped solve at the touching point (``touch_guess``), and so does a
cold solve whose start from the thin string fails while the straight strand cuts in.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .geometry import Chart, EXTRUDED
from .solve3d import Model3D, OutOfRange3, Pose3
from ..pose import SolveError
from ..surface import ellipse_frame, Frame

#: Samples along the straight strand before the smallest gap is refined.
GAP_SAMPLES = 64
#: A gap above -GAP_TOL * l0 counts as not cutting into the surface.
GAP_TOL = 1e-9
#: The closest approach is refined to GAP_S_TOL times the strand's length.
GAP_S_TOL = 1e-12
#: A touchdown or lift-off is located to TRANSITION_TOL [rad].
TRANSITION_TOL = 1e-12


def check_strain(model: Model3D, eps: float) -> None:
    """OutOfRange3 when the strain is outside the profile's model range."""
    lo, hi = model.profile.strain_range()
    if not lo < eps < hi:
        raise OutOfRange3(f'strain {eps:.4f} outside the profile model range ({lo}, {hi})')


def check_ends(model: Model3D, theta: float) -> None:
    """OutOfRange3 when the insertion lies inside the surface at theta."""
    i = model.drive.insertion(theta)
    if model.surface.contains(i):
        raise OutOfRange3(f'insertion I {[round(float(v), 6) for v in i]} lies inside the '
                          f'{model.surface.kind} at theta = {theta:.6g} rad')


def _side(model: Model3D, chart: Chart, r: np.ndarray, e: np.ndarray):
    """(signed distance of r, the cross-section direction e_perp at r) (module docstring)."""
    d, _, N = model.surface.closest(r)
    side = np.cross(e, chart.a)
    p = N - (N @ e) * e
    n = float(np.linalg.norm(p))
    if not n > 1e-12:
        p, n = side, float(np.linalg.norm(side))
    p = p / n
    return (p if p @ side >= 0.0 else -p), d


def boundary_gap(model: Model3D, chart: Chart, o, e, eps: float, s: float) -> float:
    """Signed distance from the surface of the inner boundary point at s of the strand o + s e."""
    r = np.asarray(o) + s * e
    p, _ = _side(model, chart, r, e)
    b = model.profile.at(s, eps).b
    return model.surface.closest(r - b * p)[0]


def gap(model: Model3D, chart: Chart, o, i, eps: float) -> tuple[float, float]:
    """(gap, s at the closest approach) of the straight strand O -> I."""
    o, i = np.asarray(o, float), np.asarray(i, float)
    length = float(np.linalg.norm(i - o))
    e = (i - o) / length
    grid = np.linspace(0.0, length, GAP_SAMPLES)
    vals = [boundary_gap(model, chart, o, e, eps, float(s)) for s in grid]
    k = int(np.argmin(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, GAP_SAMPLES - 1)]
    res = minimize_scalar(lambda s: boundary_gap(model, chart, o, e, eps, s), bounds=(lo, hi),
                          method='bounded', options={'xatol': GAP_S_TOL * length})
    if res.fun < vals[k]:
        return float(res.fun), float(res.x)
    return float(vals[k]), float(grid[k])


def straight(model: Model3D, theta: float, chart: Chart | None = None) -> tuple[Pose3, float]:
    """Return the free straight strand at theta and its gap."""
    o, i, di = model.drive.ends(theta)
    chart = chart or model.chart(theta)
    length = float(np.linalg.norm(i - o))
    eps = length / model.profile.l0 - 1.0
    check_strain(model, eps)
    e = (i - o) / length
    dl = float(e @ di)
    g, s_min = gap(model, chart, o, i, eps)
    r = o + s_min * e
    p, _ = _side(model, chart, r, e)
    pose = Pose3(
        theta=float(theta), z=tuple(touch_guess(model, chart, o, e, s_min, eps)), chart=chart,
        s_ob=s_min, strain=eps, length=length,
        dz_dtheta=(0.0, 0.0, 0.0, dl / model.profile.l0, 0.0, 0.0), dlength_dtheta=dl,
        residual=0.0, iterations=0, o=tuple(o), i=tuple(i), di=tuple(di), e_cb=tuple(e),
        r_b=tuple(r), r_a=tuple(r), e_ca=tuple(e), e_pb=tuple(p), in_contact=False,
    )
    return pose, g


def touch_guess(model: Model3D, chart: Chart, o, e, s: float, eps: float) -> list:
    """Unknowns of a zero-length wrap at the strand's closest approach s (a touchdown's start)."""
    r = np.asarray(o) + s * e
    p, _ = _side(model, chart, r, e)
    q = model.surface.closest(r - model.profile.at(s, eps).b * p)[1]
    x, y, w = chart.planar(q)
    sigma = math.atan2(y / chart.section[1], x / chart.section[0])
    if chart.kind != EXTRUDED:
        return [s, sigma, sigma, eps, 0.0, 0.0]
    fr = Frame(*ellipse_frame(chart.section, sigma))
    e_sig = fr.tx * chart.e1 + fr.ty * chart.e2
    along = float(e @ e_sig)
    T = float(e @ chart.a) / along if abs(along) > 1e-12 else 0.0
    return [s, sigma, sigma, eps, w, T]


def solve(model: Model3D, theta: float, guess: Pose3 | None = None) -> Pose3:
    """Solve wrapped when the strand touches the surface, straight when it does not."""
    check_ends(model, theta)
    tol = GAP_TOL * model.profile.l0
    try:
        pose = model.solve(theta, guess if guess is not None and guess.in_contact else None)
    except SolveError as exc:
        wrapped_error, pose = exc, None
    if pose is not None and pose.sigma_b >= pose.sigma_a:
        check_strain(model, pose.strain)
        return pose
    free, g = straight(model, theta)
    if g >= -tol:
        return free
    touched = _from_touch(model, theta, free)
    if touched is not None:
        return touched
    if pose is None:
        raise SolveError(f'the strand cuts into the surface (gap {g:.3g}) and the wrapped '
                         f'solve failed: {wrapped_error}')
    raise SolveError('wrapped solution has a negative arc but the straight strand cuts in')


def _from_touch(model: Model3D, theta: float, free: Pose3) -> Pose3 | None:
    """
    Return the wrapped pose solved from the straight strand's touching point, or None.

    Near lift-off the thin string clears the surface while the thick strand still wraps it,
    so the cold start's continuation from the thin string can fail; the zero-length wrap at
    the straight strand's closest approach (``touch_guess``, the tracker's touchdown start)
    is then the nearer start.
    """
    try:
        z, ev, its = model.newton(free.chart, np.array(free.z), theta)
        pose = model.pose(theta, z, ev, its)
    except SolveError:
        return None
    if pose.sigma_b < pose.sigma_a:
        return None
    check_strain(model, pose.strain)
    return pose


def locate_transition(model: Model3D, t0: float, t1: float) -> float:
    """Return the angle between t0 and t1 where the straight strand's gap crosses zero."""
    return brentq(lambda t: straight(model, t)[1], t0, t1, xtol=TRANSITION_TOL)

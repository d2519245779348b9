"""
A bone outline from points: a smooth convex closed curve fitted to a measured outline.

The inner integration needs, along the contact curve, its position, tangent, normal, the
curvature radius rho, drho/dsigma and dphi/dsigma (Eq. 6.47-6.49, 3.21, 3.24-3.25), so any
smooth, strictly convex closed curve can be the wrapping surface. A lab has the humeral
head's outline from MRI, CT or ultrasound as points (x, y) in the model frame, counter-
clockwise; ``fit`` turns them into such a curve and ``outline_frame`` evaluates it with the
inputs and outputs of ``surface.ellipse_frame``.

The fit is a truncated Fourier series of both coordinates, point i at u_i = 2 pi i / n,

    x(u) = sum_{k=0..K} A_k cos(k u) + B_k sin(k u),

the trigonometric smoothing spline that minimises

    sum_i |p_i - x(u_i)|^2 + lam int |x'''(u) + x'(u)|^2 du,

whose Fourier coefficients are those of the points shrunk by 1 / (1 + lam' (k^3 - k)^2);
lam = 0 interpolates. The tail of harmonics whose amplitudes sum to less than ``TRUNCATION``
of the outline's size (or ``TAIL`` of the smoothing) is dropped.

Why this curve, by the checks of ``test/solver/test_outline*.py``:

- it is C-infinity: drho/dsigma (Eq. 6.49) holds x''', and the fixed-step eighth-order
  integration keeps its order. A periodic quintic smoothing spline (C4) was tried first:
  its fifth derivative jumps at every knot, which left the fixed-step moment arm 2e-9
  off the ellipse's at 256 points (the reference path 1e-10), and its rho' error (h^3)
  failed five of ``validate``'s tolerances (the circle's rho' = 0 identity of Eq. 3.68 by
  6e-8, Eq. 3.62 by 2e-8, the log spiral, Table 6.1);
- points of an ellipse or a circle at equal steps of its parameter are one harmonic
  exactly, so the sampled ellipse reproduces the ellipse to rounding at 32 points already;
- smoothing with a meaning: ``smoothing`` is the noise RMS [m] the points are expected to
  carry, and lam is chosen so that the RMS residual is ``DISCREPANCY`` times it (the
  discrepancy principle); the penalty is that of D^3 + D, which leaves an ellipse (k <= 1)
  unshrunk, so the size is not biased; the shrinking leaves few harmonics, and a frame
  costs one sine, one cosine and K rotations, near the ellipse's for small K;
- a truncated series of the radius about the centroid needs a star-shaped outline and its
  points at equal angles; the parametric series needs neither.

The points should be spread about evenly along the outline (a spacing that varies
smoothly is fine): u is their index. sigma = u is not the arc length; the frame carries
the metric |dx_Q/dsigma| the kernel needs (Eq. 4.1), and a period of 2 pi keeps every
angle-like bound of the solver (``wrap.MAX_WRAP_SIGMA``, the fixed step
``wrap.FIXED_MAX_STEP``) meaningful.

Refused, each with the reason: fewer than ``MIN_POINTS`` points, points that are not
finite, duplicate points, points out of order, an outline that crosses itself, points
running clockwise, and a fitted curve whose curvature is not positive everywhere (named by
its arc position and its angle about the centroid).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np
from scipy.optimize import brentq, minimize_scalar
from scipy.spatial import ConvexHull

from .jit import jit
from .surface import Frame, NO_AXES, OUTLINE, Surface

#: Fewest points an outline may have.
MIN_POINTS = 16
#: Most points an outline may have (the crossing check is quadratic in them).
MAX_POINTS = 10000
#: Default smoothing: the noise RMS of a segmentation [m].
DEFAULT_SMOOTHING = 1e-3
#: The tail of harmonics dropped moves the curve by at most TRUNCATION times the outline's
#: size, or TAIL times the smoothing when that is more.
TRUNCATION = 1e-13
TAIL = 1e-3
#: Two points closer than this share of the outline's diameter are duplicates.
DUPLICATE_TOL = 1e-9
#: The path through the points may be at most this many times the convex hull's perimeter;
#: longer, the points are out of order.
MAX_PATH_RATIO = 1.5
#: Curvature samples per harmonic (at least 256) of the convexity check.
CONVEXITY_SAMPLES = 16
#: The fit's RMS residual is DISCREPANCY times the smoothing. The sample RMS of a noise of
#: RMS sigma spreads about sigma by sigma / sqrt(2 n), 7.5 % on 90 points; a fit held to sigma
#: itself chases the noise whenever the sample lands above it.
DISCREPANCY = 1.25
#: Relative tolerance of the smoothing weight on the discrepancy.
SMOOTHING_RTOL = 1e-6
#: Curve points per harmonic (at least 64) of the table ``outline_closest`` starts from.
TABLE_PER_HARMONIC = 4
#: Newton iterations of ``outline_closest`` and the sigma step [rad] below which it stops.
CLOSEST_MAX_ITER = 50
CLOSEST_STEP_TOL = 1e-14
TWO_PI = 2.0 * math.pi


class OutlineError(ValueError):
    """An outline that cannot be a wrapping surface (the reason is the message)."""


# ---- the compiled evaluation: ``args`` is ``Outline.arrays`` = (coef, table);
# coef[k] = (A_k x, A_k y, B_k x, B_k y), table (T, 2) the curve at sigma = 2 pi j / T


@jit
def _derivatives(args, sigma):
    """x, x', x'', x''' of both coordinates at sigma (plain floats, x then y)."""
    coef = args[0]
    c1, s1 = math.cos(sigma), math.sin(sigma)
    x0, y0 = coef[0, 0], coef[0, 1]
    x1 = x2 = x3 = y1 = y2 = y3 = 0.0
    ck, sk = 1.0, 0.0
    for k in range(1, coef.shape[0]):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1  # cos(k sigma), sin(k sigma)
        ax, ay, bx, by = coef[k, 0], coef[k, 1], coef[k, 2], coef[k, 3]
        px, py = ax * ck + bx * sk, ay * ck + by * sk  # the harmonic
        qx, qy = bx * ck - ax * sk, by * ck - ay * sk  # its derivative / k
        kk = float(k)
        x0 += px
        y0 += py
        x1 += kk * qx
        y1 += kk * qy
        x2 -= kk * kk * px
        y2 -= kk * kk * py
        x3 -= kk * kk * kk * qx
        y3 -= kk * kk * kk * qy
    return x0, x1, x2, x3, y0, y1, y2, y3


@jit
def outline_frame(args, sigma):
    """
    Return the fields of ``Frame`` (a plain tuple, same order) on the outline at sigma.

    With v = |x'| and C = x' y'' - y' x'' (positive on a counter-clockwise convex curve):
    rho = v^3 / C (Eq. 3.24), dphi/dsigma = C / v^2 (Eq. 3.25),
    drho/dsigma = 3 v (x' . x'') / C - v^3 C' / C^2 with C' = x' y''' - y' x'''.
    """
    x, x1, x2, x3, y, y1, y2, y3 = _derivatives(args, sigma)
    v2 = x1 * x1 + y1 * y1
    v = math.sqrt(v2)
    cr = x1 * y2 - y1 * x2
    dcr = x1 * y3 - y1 * x3
    tx, ty = x1 / v, y1 / v
    rho = v2 * v / cr
    drho = 3.0 * v * (x1 * x2 + y1 * y2) / cr - v2 * v * dcr / (cr * cr)
    return (x, y, tx, ty, ty, -tx, v, rho, drho, cr / v2)


@jit
def outline_closest(args, x, y):
    """
    Return (signed distance, sigma) of the point of the outline closest to (x, y).

    From the nearest point of the table, Newton on f(sigma) = |p - x_Q(sigma)|^2 / 2 with
    f' = -(p - x_Q) . x_Q' and f'' = |x_Q'|^2 - (p - x_Q) . x_Q'', Gauss-Newton where
    f'' <= 0, each step kept within one table spacing so that it stays in the basin. The
    distance is negative inside (p - x_Q opposite to e_n).
    """
    table = args[1]
    m = table.shape[0]
    h = TWO_PI / m
    best, s = math.inf, 0.0
    for j in range(m):
        d = (x - table[j, 0]) ** 2 + (y - table[j, 1]) ** 2
        if d < best:
            best, s = d, j * h
    for _ in range(CLOSEST_MAX_ITER):
        qx, q1, q2, _, qy, r1, r2, _ = _derivatives(args, s)
        dx, dy = x - qx, y - qy
        f1 = -(dx * q1 + dy * r1)
        speed2 = q1 * q1 + r1 * r1
        f2 = speed2 - (dx * q2 + dy * r2)
        step = max(-h, min(h, f1 / (f2 if f2 > 0.0 else speed2)))
        s -= step
        if abs(step) < CLOSEST_STEP_TOL:
            break
    fr = outline_frame(args, s)
    dx, dy = x - fr[0], y - fr[1]
    d = math.hypot(dx, dy)
    return (-d if dx * fr[4] + dy * fr[5] < 0.0 else d), s


@jit
def outline_contains(args, x, y):
    """Tell whether (x, y) lies inside the outline (or on it)."""
    return outline_closest(args, x, y)[0] <= 0.0


# ---- the fit (numpy and scipy)


@dataclass(frozen=True)
class Fit:
    """A fitted outline: the Fourier coefficients of ``outline_frame`` and what the fit found."""

    coef: np.ndarray  # (K + 1, 4): A_k x, A_k y, B_k x, B_k y
    lam: float  # lam' of the shrinking 1 / (1 + lam' (k^3 - k)^2) (0: interpolation)
    rms: float  # RMS distance of the points to the fitted curve [m]
    max_distance: float  # largest distance of a point to the fitted curve [m]
    perimeter: float  # length of the fitted curve [m]
    centroid: tuple  # centroid of the points [m]

    @property
    def harmonics(self) -> int:
        """Return K, the highest harmonic kept."""
        return len(self.coef) - 1


def _angle_deg(c, x, y) -> float:
    return math.degrees(math.atan2(y - c[1], x - c[0])) % 360.0


def check_points(points) -> np.ndarray:
    """
    Return the points as an (n, 2) array, or raise OutlineError naming what is wrong.

    Checks, in this order: the shape, finite values, the count (MIN_POINTS to MAX_POINTS),
    duplicates, the order (the path through them at most MAX_PATH_RATIO times the convex
    hull's perimeter), crossings of the polygon through them, and the direction
    (counter-clockwise, the direction of sigma).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise OutlineError(f'outline points must be pairs (x, y), got an array of shape {p.shape}')
    n = len(p)
    if n < MIN_POINTS:
        raise OutlineError(f'outline has {n} points; at least {MIN_POINTS} are needed')
    if n > MAX_POINTS:
        raise OutlineError(f'outline has {n} points; at most {MAX_POINTS} are accepted')
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if len(bad):
        raise OutlineError(f'outline point {bad[0]} is not finite: {tuple(p[bad[0]])}')
    size = float(np.max(np.ptp(p, axis=0)))
    d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=2) if n <= 2000 else None
    tol = (DUPLICATE_TOL * size) ** 2
    if d2 is not None:
        d2[np.diag_indices(n)] = math.inf
        i, j = np.unravel_index(np.argmin(d2), d2.shape)
        if d2[i, j] <= tol:
            i, j = sorted((int(i), int(j)))
            raise OutlineError(
                f'outline points {i} and {j} coincide at ({p[i, 0]:.6g}, {p[i, 1]:.6g}); '
                'give each point once (the outline closes by itself)'
            )
    else:
        for i in range(n):
            dd = ((p[i + 1:] - p[i]) ** 2).sum(axis=1)
            if len(dd) and dd.min() <= tol:
                j = i + 1 + int(np.argmin(dd))
                raise OutlineError(
                    f'outline points {i} and {j} coincide at ({p[i, 0]:.6g}, {p[i, 1]:.6g}); '
                    'give each point once (the outline closes by itself)'
                )
    path = float(np.hypot(*(np.roll(p, -1, axis=0) - p).T).sum())
    hull = ConvexHull(p)
    hull_perimeter = hull.area  # in 2-D, ConvexHull.area is the perimeter
    if path > MAX_PATH_RATIO * hull_perimeter:
        raise OutlineError(
            f'outline points are out of order: the path through them is '
            f'{path / hull_perimeter:.2f} times the perimeter of their convex hull (at most '
            f'{MAX_PATH_RATIO}); give them in order around the outline'
        )
    crossing = _first_crossing(p)
    if crossing is not None:
        i, j, x, y = crossing
        c = p.mean(axis=0)
        raise OutlineError(
            f'outline crosses itself: segment {i}-{(i + 1) % n} meets segment '
            f'{j}-{(j + 1) % n} at ({x:.6g}, {y:.6g}), {_angle_deg(c, x, y):.1f} deg about '
            'the centroid'
        )
    q = np.roll(p, -1, axis=0)
    area = 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
    if area <= 0.0:
        raise OutlineError(
            'outline points run clockwise; give them counter-clockwise (the direction of sigma)'
        )
    return p


def _first_crossing(p: np.ndarray):
    """Return (i, j, x, y) of the first two non-adjacent polygon segments that cross, or None."""
    n = len(p)
    a, b = p, np.roll(p, -1, axis=0)
    d = b - a
    for i in range(n - 2):
        j = np.arange(i + 2, n if i > 0 else n - 1)
        if not len(j):
            continue
        den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
        w = a[j] - a[i]
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (w[:, 0] * d[j, 1] - w[:, 1] * d[j, 0]) / den
            s = (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / den
        hit = np.flatnonzero((den != 0.0) & (t >= 0.0) & (t <= 1.0) & (s >= 0.0) & (s <= 1.0))
        if len(hit):
            k = hit[0]
            x, y = a[i] + t[k] * d[i]
            return i, int(j[k]), float(x), float(y)
    return None


def fit(points, smoothing: float = DEFAULT_SMOOTHING) -> Fit:
    """
    Fit the trigonometric smoothing spline to checked points (``check_points``); see the module.

    ``smoothing`` [m]: the noise RMS the points carry (0 interpolates). Raises OutlineError
    for refused points and for a fitted curve that is not strictly convex.
    """
    if not (math.isfinite(smoothing) and smoothing >= 0.0):
        raise OutlineError(
            f'outline smoothing must be a finite number >= 0 [m], got {smoothing!r}'
        )
    p = check_points(points)
    n = len(p)
    spectrum = np.fft.fft(p, axis=0) / n  # (n, 2): the points' discrete Fourier coefficients
    k = np.abs(np.fft.fftfreq(n, 1.0 / n))  # |frequency| of each
    penalty = (k * (k * k - 1.0)) ** 2  # the symbol of D^3 + D: 0 for k = 0, 1 (an ellipse)
    power = np.sum(np.abs(spectrum) ** 2, axis=1)

    def excess(log_lam):  # RMS residual - DISCREPANCY smoothing, by Parseval
        w = 10.0**log_lam * penalty
        return math.sqrt(float(np.sum(power * (w / (1.0 + w)) ** 2))) - DISCREPANCY * smoothing

    lam = 0.0
    if smoothing > 0.0:
        lo, hi = -30.0, 10.0
        log_lam = hi if excess(hi) <= 0.0 else brentq(excess, lo, hi, rtol=SMOOTHING_RTOL)
        lam = 10.0**log_lam
    shrunk = spectrum / (1.0 + lam * penalty)[:, None]
    half = n // 2
    coef = np.zeros((half + 1, 4))
    coef[0, :2] = shrunk[0].real
    coef[1:, :2] = 2.0 * shrunk[1:half + 1].real
    coef[1:, 2:] = -2.0 * shrunk[1:half + 1].imag
    if n % 2 == 0:  # the Nyquist harmonic is shared by +-n/2: cos only, once
        coef[half, :2] = shrunk[half].real
        coef[half, 2:] = 0.0
    # drop the tail of harmonics whose amplitudes sum to at most tol: it moves the curve by no
    # more than that
    tol = max(TRUNCATION * float(np.max(np.ptp(p, axis=0))), TAIL * smoothing)
    tail = np.cumsum(np.hypot(np.hypot(*coef[:, :2].T), np.hypot(*coef[:, 2:].T))[::-1])[::-1]
    keep = max(2, int(np.searchsorted(-tail, -tol, side='right')))
    coef = np.ascontiguousarray(coef[:keep])
    centroid = tuple(float(v) for v in p.mean(axis=0))
    _check_convex(coef, centroid)
    args = (coef, _table(coef))
    dist = np.array([abs(outline_closest(args, float(x), float(y))[0]) for x, y in p])
    return Fit(coef, lam, float(np.sqrt(np.mean(dist**2))), float(dist.max()),
               _perimeter(coef), centroid)


def _evaluate(coef, sig):
    """Return x, x', x'', x''' (4, n, 2) of the series at the sigmas ``sig``."""
    k = np.arange(len(coef))[:, None]
    c, s = np.cos(k * sig[None, :]), np.sin(k * sig[None, :])  # (K + 1, n)
    a, b = coef[:, :2], coef[:, 2:]
    out = np.empty((4, len(sig), 2))
    out[0] = c.T @ a + s.T @ b
    out[1] = (k * s).T @ -a + (k * c).T @ b
    out[2] = -((k**2 * c).T @ a + (k**2 * s).T @ b)
    out[3] = (k**3 * s).T @ a - (k**3 * c).T @ b
    return out


def _table(coef) -> np.ndarray:
    """Return the curve at T = max(64, TABLE_PER_HARMONIC K) equal steps of sigma, (T, 2)."""
    m = max(64, TABLE_PER_HARMONIC * (len(coef) - 1))
    return np.ascontiguousarray(_evaluate(coef, np.arange(m) * (TWO_PI / m))[0])


def _check_convex(coef, centroid) -> None:
    """Raise OutlineError where the fitted curvature is not positive, or the curve winds twice."""
    m = max(256, CONVEXITY_SAMPLES * (len(coef) - 1))
    sig = np.arange(m) * (TWO_PI / m)
    q, q1, q2, _ = _evaluate(coef, sig)
    cross = q1[:, 0] * q2[:, 1] - q1[:, 1] * q2[:, 0]
    speed = np.hypot(q1[:, 0], q1[:, 1])
    step = TWO_PI / m
    if cross.min() <= 0.0:
        k = int(np.argmin(cross))
        x, y = q[k]
        arc = float(np.sum(speed[:k]) * step)
        raise OutlineError(
            f'outline is not convex: its fitted curvature is {cross[k] / speed[k] ** 3:.4g} 1/m '
            f'at arc {arc:.4g} m from the first point ({x:.6g}, {y:.6g}), '
            f'{_angle_deg(centroid, x, y):.1f} deg about the centroid (smooth more, or '
            'check the points)'
        )
    turning = float(np.sum(cross / speed**2) * step)  # int dphi/dsigma dsigma
    if abs(turning - TWO_PI) > 0.5:
        raise OutlineError(
            f'outline turns by {math.degrees(turning):.0f} deg in one round, not 360: '
            'it crosses itself'
        )


def _perimeter(coef) -> float:
    """Return the fitted curve's length [m] (the trapezoidal rule, spectrally exact here)."""
    m = max(512, 8 * len(coef))
    q1 = _evaluate(coef, np.arange(m) * (TWO_PI / m))[1]
    return float(np.sum(np.hypot(q1[:, 0], q1[:, 1])) * (TWO_PI / m))


@dataclass(frozen=True)
class Outline(Surface):
    """
    A wrapping surface fitted to outline points (x, y) [m], counter-clockwise (see the module).

    The points used are centre + scale * points; ``smoothing`` is the noise RMS [m]
    (0 interpolates). Construction fits and checks (``fit``), raising OutlineError.
    """

    points: tuple  # ((x, y), ...) as given [m]
    smoothing: float = DEFAULT_SMOOTHING
    centre: tuple = (0.0, 0.0)
    scale: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, 'points', tuple((float(x), float(y)) for x, y in self.points))
        object.__setattr__(self, 'centre', (float(self.centre[0]), float(self.centre[1])))
        if not (math.isfinite(self.scale) and self.scale > 0.0):
            raise OutlineError(f'outline scale must be a finite number > 0, got {self.scale!r}')
        if not all(math.isfinite(v) for v in self.centre):
            raise OutlineError(f'outline centre must be finite, got {self.centre!r}')
        self.fitted  # noqa: B018 - fit and check now, so a bad outline fails where it is made

    @cached_property
    def placed(self) -> np.ndarray:
        """Return the points in the model frame: centre + scale * points, (n, 2) [m]."""
        p = np.asarray(self.points, dtype=float).reshape(-1, 2)
        return np.asarray(self.centre) + self.scale * p

    @cached_property
    def fitted(self) -> Fit:
        """Return the fit (``fit``) of the placed points."""
        return fit(self.placed, self.smoothing)

    @cached_property
    def arrays(self) -> tuple:
        """Return (coef, table): the fitted series as ``outline_frame`` takes it."""
        return (self.fitted.coef, _table(self.fitted.coef))

    @cached_property
    def kernel_args(self) -> tuple:
        """Return the compiled surface bundle (OUTLINE, NO_AXES, arrays); see ``shapes.py``."""
        return (OUTLINE, NO_AXES, self.arrays)

    def frame(self, sigma: float) -> Frame:
        return Frame(*outline_frame(self.arrays, float(sigma)))

    def contains(self, x: float, y: float) -> bool:
        return bool(outline_contains(self.arrays, float(x), float(y)))

    def closest(self, x: float, y: float) -> tuple[float, float]:
        return outline_closest(self.arrays, float(x), float(y))

    def curve(self, n: int = 181) -> np.ndarray:
        """Return the closed curve at n equal steps of sigma over [0, 2 pi], (n, 2) [m]."""
        return _evaluate(self.fitted.coef, np.linspace(0.0, TWO_PI, n))[0]

    def segment_clears(self, p, q) -> bool:
        # the signed distance to a convex region is convex along a line: its minimum over
        # the segment decides
        px, py, qx, qy = float(p[0]), float(p[1]), float(q[0]), float(q[1])

        def dist(t):
            return self.closest(px + t * (qx - px), py + t * (qy - py))[0]

        res = minimize_scalar(dist, bounds=(0.0, 1.0), method='bounded',
                              options={'xatol': 1e-12})
        return min(res.fun, dist(0.0), dist(1.0)) > 0.0

    def tangent_sigma(self, x: float, y: float, leaving: bool) -> float:
        # the tangent points from p are the zeros of c(sigma) = e_t x (x_Q - p); on a convex
        # curve there are two: A (O -> A along +e_t, leaving=False) and B (B -> I along +e_t)
        if self.contains(x, y):
            raise ValueError('point lies inside the surface; no tangent exists')
        sign = -1.0 if leaving else 1.0

        def c(s):
            fr = self.frame(s)
            return fr.tx * (fr.y - y) - fr.ty * (fr.x - x)

        def along(s):
            fr = self.frame(s)
            return fr.tx * (fr.x - x) + fr.ty * (fr.y - y)

        grid = np.linspace(0.0, TWO_PI, len(self.arrays[1]) + 1)
        vals = [c(s) for s in grid]
        for k in range(len(grid) - 1):
            if vals[k] == 0.0 or vals[k] * vals[k + 1] < 0.0:
                s = grid[k] if vals[k] == 0.0 else brentq(c, grid[k], grid[k + 1], xtol=1e-15)
                if sign * along(s) > 0.0:
                    return float(s)
        raise ValueError('no tangent point found')  # pragma: no cover - convex curves have two

"""
The gap of a free straight strand over the surface, in one compiled call.

``contact.gap`` asks, for a muscle that clears the surface, how close its inner boundary
r(s) - b(s) e_perp comes to the surface: the smallest signed distance over s in [0, l],
where it is reached, and the surface point there. It samples ``samples`` points along the
strand and refines the smallest with a bounded Brent search. Each distance is a Newton
solve for the closest surface point (``shapes.closest``), and b(s) is the
stretched profile (``thickness.profile_point``), so one gap takes about 90 closest-point
solves.

In Python that costs 0.5-0.7 ms per sample: a muscle off the bone (the supraspinatus and
the middle deltoid of ``config/shoulder.yaml`` over most of their range) then took ten
times as long as a wrapped one, more than a 1 kHz stream allows. Compiled, the same
solves take a few microseconds. The refinement is scipy's bounded Brent method
(``scipy.optimize.minimize_scalar(method='bounded')``, i.e. ``fminbound``), transcribed
step for step so that it visits the same points and returns the same minimiser; numba
cannot call scipy's Python implementation.
"""

from __future__ import annotations

import math

import numpy as np

from . import shapes
from .jit import jit
from .thickness import profile_point

#: scipy's sqrt(machine epsilon) and golden section of ``_minimize_scalar_bounded``.
SQRT_EPS = math.sqrt(2.2e-16)
GOLDEN_MEAN = 0.5 * (3.0 - math.sqrt(5.0))
#: Evaluation cap of the bounded search (scipy's default ``maxiter``).
BRENT_MAX_EVALS = 500


@jit
def _boundary_distance(surf, prof, o, e, p, eps, s):
    b = profile_point(prof, s, eps)[0]
    return shapes.closest(surf, o[0] + s * e[0] - b * p[0], o[1] + s * e[1] - b * p[1])


@jit
def strand_gap(surf, prof, o, i, eps, samples, xatol_rel):
    """
    Return (gap, s at closest approach, sigma there) of the straight strand O -> I.

    ``surf`` and ``prof`` are the surface's and the profile's ``kernel_args``; the
    closest approach is refined to ``xatol_rel`` times the strand length.
    """
    length = math.hypot(i[0] - o[0], i[1] - o[1])
    e = ((i[0] - o[0]) / length, (i[1] - o[1]) / length)
    p = (e[1], -e[0])
    args = (surf, prof, o, e, p, eps)
    grid = np.linspace(0.0, length, samples)
    k, best = 0, math.inf
    for j in range(samples):
        d = _boundary_distance(*args, grid[j])[0]
        if d < best:  # the first of equal minima, as numpy's argmin
            k, best = j, d
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, samples - 1)]
    xatol = xatol_rel * length
    # scipy.optimize._optimize._minimize_scalar_bounded, step for step
    a, b = lo, hi
    fulc = a + GOLDEN_MEAN * (b - a)
    nfc, xf = fulc, fulc
    rat = e_step = 0.0
    x = xf
    fx = _boundary_distance(*args, x)[0]
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e_step) > tol1:  # parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            pp = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                pp = -pp
            q = abs(q)
            r = e_step
            e_step = rat
            if abs(pp) < abs(0.5 * q * r) and pp > q * (a - xf) and pp < q * (b - xf):
                rat = (pp + 0.0) / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    si = np.sign(xm - xf) + ((xm - xf) == 0)
                    rat = tol1 * si
            else:
                golden = True
        if golden:
            e_step = (a - xf) if xf >= xm else (b - xf)
            rat = GOLDEN_MEAN * e_step
        si = np.sign(rat) + (rat == 0)
        x = xf + si * max(abs(rat), tol1)
        fu = _boundary_distance(*args, x)[0]
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = SQRT_EPS * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= BRENT_MAX_EVALS:
            break
    s_min = xf if fx < best else grid[k]
    d, sigma = _boundary_distance(*args, s_min)
    return d, s_min, sigma

"""
Brent's bounded minimiser and bracketed root finder, for compiled callers.

numba caches no function that takes another compiled function as an argument, so neither
search calls the function it works on: each is a state (a ``NamedTuple``) and a step. The
caller evaluates the function at the point the step names and hands the value to the next
step, until the step says it is done (reverse communication):

    done, x, st = minimum_start(a, b, xatol)
    while not done:
        done, x, st = minimum_step(st, f(x))

- ``minimum_start``, ``minimum_step``: the smallest value of f on [a, b], scipy's bounded
  Brent method (``scipy.optimize.minimize_scalar(method='bounded')``, i.e. ``fminbound``)
  step for step, so that it visits the same points as the reference path and returns the
  same minimiser (``strand_gap``, ``spatial.straight3d``);
- ``root_start``, ``root_step``: a root of f between two points where its signs differ,
  Brent's method (Brent 1973, ch. 4): the secant or the inverse quadratic through the last
  three points where that step falls well inside the bracket, bisection where it does not,
  so it keeps the bracket and converges superlinearly on a smooth simple root
  (``spatial.loop3d.locate``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .jit import jit_inline

#: scipy's sqrt(machine epsilon) and golden section of ``_minimize_scalar_bounded``.
SQRT_EPS = math.sqrt(2.2e-16)
GOLDEN_MEAN = 0.5 * (3.0 - math.sqrt(5.0))
#: Evaluation cap of the bounded search (scipy's default ``maxiter``).
BRENT_MAX_EVALS = 500
#: Evaluation cap of the root search (scipy's ``brentq`` default ``maxiter``); a search that
#: reaches it is not converged and returns NaN.
ROOT_MAX_EVALS = 100
#: The root search's relative tolerance (scipy's ``brentq`` default, 4 machine epsilons).
ROOT_RTOL = 4.0 * 2.220446049250313e-16


class Bounded(NamedTuple):
    """State of the bounded search (scipy's names)."""

    a: float  # the interval still searched
    b: float
    xatol: float
    xf: float  # the best point so far and its value
    fx: float
    nfc: float  # the second best
    fnfc: float
    fulc: float  # the third
    ffulc: float
    rat: float  # the last step
    e_step: float  # the step before
    x: float  # the point being evaluated
    num: int  # evaluations so far


@jit_inline
def minimum_start(a, b, xatol):
    """Return (False, the first point, the state) of the search for min f on [a, b] to xatol."""
    fulc = a + GOLDEN_MEAN * (b - a)
    return False, fulc, Bounded(a, b, xatol, fulc, 0.0, fulc, 0.0, fulc, 0.0, 0.0, 0.0, fulc, 0)


@jit_inline
def minimum_step(st, fu):
    """
    Take f at the state's point; return (done, the next point, the new state).

    Done: the point is the minimiser, its value ``st.fx`` (scipy's ``res.x``, ``res.fun``).
    """
    a, b, xatol, xf, fx, nfc, fnfc, fulc, ffulc, rat, e_step, x, num = st
    if num == 0:
        fx = ffulc = fnfc = fu
    elif fu <= fx:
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
    num += 1
    xm = 0.5 * (a + b)
    tol1 = SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    if not abs(xf - xm) > (tol2 - 0.5 * (b - a)) or num >= BRENT_MAX_EVALS:
        return True, xf, Bounded(a, b, xatol, xf, fx, nfc, fnfc, fulc, ffulc, rat, e_step, xf,
                                 num)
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
    return False, x, Bounded(a, b, xatol, xf, fx, nfc, fnfc, fulc, ffulc, rat, e_step, x, num)


class Bracket(NamedTuple):
    """State of the root search: the bracket [cur, blk] and the point before cur."""

    pre: float  # the estimate before cur
    fpre: float
    cur: float  # the newest estimate, the end of the bracket with the smaller |f| once swapped
    fcur: float
    blk: float  # the bracket's other end: f(blk) and f(cur) differ in sign
    fblk: float
    spre: float  # the step before the last
    scur: float  # the last step
    xtol: float
    rtol: float
    evals: int


@jit_inline
def _root_next(st):
    """Return (done, the next point or the root, the state) from a bracket with f known at cur."""
    pre, fpre, cur, fcur, blk, fblk, spre, scur, xtol, rtol, evals = st
    if abs(fblk) < abs(fcur):  # cur: the end where |f| is smaller
        pre, cur, blk = cur, blk, cur
        fpre, fcur, fblk = fcur, fblk, fcur
    delta = 0.5 * (xtol + rtol * abs(cur))
    half = 0.5 * (blk - cur)
    if fcur == 0.0 or abs(half) < delta:
        return True, cur, Bracket(pre, fpre, cur, fcur, blk, fblk, spre, scur, xtol, rtol, evals)
    if evals >= ROOT_MAX_EVALS:
        return True, math.nan, st
    bisect = True
    if abs(spre) > delta and abs(fcur) < abs(fpre):
        if pre == blk:  # two points: the secant
            trial = -fcur * (cur - pre) / (fcur - fpre)
        else:  # three: the inverse quadratic through them
            dpre = (fpre - fcur) / (pre - cur)
            dblk = (fblk - fcur) / (blk - cur)
            trial = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        if 2.0 * abs(trial) < min(abs(spre), 3.0 * abs(half) - delta):
            spre, scur = scur, trial
            bisect = False
    if bisect:
        spre = scur = half
    x = cur + (scur if abs(scur) > delta else math.copysign(delta, half))
    return False, x, Bracket(cur, fcur, x, math.nan, blk, fblk, spre, scur, xtol, rtol, evals)


@jit_inline
def root_start(a, fa, b, fb, xtol, rtol):
    """
    Return (done, the next point or the root, the state) of the search between a and b.

    fa = f(a), fb = f(b). Done at once with the root a or b where f vanishes there, and with
    NaN where fa and fb have the same sign (no bracket) or either is not finite.
    """
    st = Bracket(a, fa, b, fb, a, fa, b - a, b - a, xtol, rtol, 2)
    if not (math.isfinite(fa) and math.isfinite(fb)) or fa * fb > 0.0:
        return True, math.nan, st
    if fa == 0.0:
        return True, a, st
    if fb == 0.0:
        return True, b, st
    return _root_next(st)


@jit_inline
def root_step(st, fx):
    """
    Take f at the point the last step named; return (done, the next point or the root, state).

    A value that is not finite ends the search with NaN.
    """
    pre, fpre, cur, _, blk, fblk, spre, scur, xtol, rtol, evals = st
    if not math.isfinite(fx):
        return True, math.nan, st
    if fx != 0.0 and (fx < 0.0) != (fpre < 0.0):  # the root lies between pre and x
        blk, fblk = pre, fpre
        spre = scur = cur - pre
    return _root_next(Bracket(pre, fpre, cur, fx, blk, fblk, spre, scur, xtol, rtol, evals + 1))

"""Brent's bounded minimiser and bracketed root finder in reverse communication (``brent``)."""

import math

import pytest
from scipy.optimize import brentq, minimize_scalar

from thickwrap_ros.solver.brent import (
    minimum_start, minimum_step, ROOT_MAX_EVALS, ROOT_RTOL, root_start, root_step,
)


def minimise(f, a, b, xatol):
    """Return (x, f(x), evaluations) of the bounded search driven from Python."""
    done, x, st = minimum_start(a, b, xatol)
    n = 0
    while not done:
        n += 1
        done, x, st = minimum_step(st, f(x))
    return x, st.fx, n


def root(f, a, b, xtol=1e-12):
    """Return (root, evaluations) of the root search driven from Python."""
    done, x, st = root_start(a, f(a), b, f(b), xtol, ROOT_RTOL)
    n = 2
    while not done:
        n += 1
        done, x, st = root_step(st, f(x))
    return x, n


CURVES = {
    'quartic': (lambda x: (x - 0.3) ** 4 + 0.1 * x, -1.0, 2.0),
    'cosine': (lambda x: -math.cos(3.0 * x) + 0.2 * x * x, -0.7, 0.9),
    'kink': (lambda x: abs(x - 0.123456789) + 1e-3 * x, 0.0, 1.0),
    'at the end': (lambda x: x, 0.25, 1.0),
}


@pytest.mark.parametrize('name', sorted(CURVES))
def test_the_bounded_search_is_scipys_step_for_step(name):
    f, a, b = CURVES[name]
    for xatol in (1e-5, 1e-12):
        x, fx, n = minimise(f, a, b, xatol)
        res = minimize_scalar(f, bounds=(a, b), method='bounded', options={'xatol': xatol})
        assert (x, fx, n) == (res.x, res.fun, res.nfev)


ROOTS = {
    'cubic': (lambda x: x ** 3 - 2.0 * x - 5.0, 2.0, 3.0),
    'steep': (lambda x: math.tanh(40.0 * (x - 0.7)), 0.0, 1.0),
    'shallow': (lambda x: 1e-9 * (x - 1.25) * (1.0 + x * x), 0.0, 2.0),
    'decreasing': (lambda x: math.exp(-x) - x, 0.0, 1.0),
}


@pytest.mark.parametrize('name', sorted(ROOTS))
def test_the_root_search_finds_the_root_to_its_tolerance(name):
    f, a, b = ROOTS[name]
    want = brentq(f, a, b, xtol=1e-15, rtol=ROOT_RTOL)
    for lo, hi in ((a, b), (b, a)):
        x, n = root(f, lo, hi)
        assert abs(x - want) <= 1e-12
        assert n < 60  # superlinear, far from the evaluation cap of bisection's 40 (+ 2)


def test_the_root_search_needs_a_bracket_and_finite_values():
    f, a, b = ROOTS['cubic']
    assert math.isnan(root(f, 3.0, 4.0)[0])  # the same sign at both ends
    assert root(lambda x: x - 0.5, 0.5, 1.0)[0] == 0.5  # a root at an end
    nan_inside = root(lambda x: math.nan if 0.4 < x < 0.6 else x - 0.5, 0.0, 1.0)[0]
    assert math.isnan(nan_inside)
    assert math.isnan(root(lambda x: math.nan, 0.0, 1.0)[0])


def test_a_search_that_does_not_converge_returns_nan():
    # a step at 1e-300 in [0, 1e300]: only bisection, some 2000 halvings to reach it
    x, n = root(lambda x: 1.0 if x > 1e-300 else -1.0, 0.0, 1e300, xtol=1e-320)
    assert math.isnan(x) and n == ROOT_MAX_EVALS

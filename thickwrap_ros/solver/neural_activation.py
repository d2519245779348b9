"""
Neural activation from excitation: the recursion of Lloyd & Besier (2003) and its shape.

The excitation e(t) in [0, 1] (``emg.py`` makes it from raw EMG) becomes the neural
activation u(t) through the second-order recursion of Lloyd & Besier (2003) (also in
Buchanan et al. 2004, "activation dynamics")::

    u(t) = alpha e(t - d) - beta1 u(t - 1) - beta2 u(t - 2)
    beta1 = C1 + C2,  beta2 = C1 C2,  -1 < C1, C2 < 0
    alpha = 1 + beta1 + beta2

where t counts samples and d is the electromechanical delay. alpha = 1 + beta1 + beta2 gives
unit gain at rest (a constant e gives u -> e), as CEINMS' ExponentialActivation.cpp
(``setFilterParameters``) sets it. The characteristic polynomial is (z + C1)(z + C2): the
poles are -C1 and -C2, in (0, 1).

The coefficients C1, C2 are given here by time constants tau1, tau2 in seconds, with
Ci = -exp(-T / tau_i) at the actual sample period T: the poles exp(-T / tau_i) are those of
the continuous two-pole lag 1 / ((1 + s tau1)(1 + s tau2)) mapped by z = exp(s T), so that
the same tau gives the same response in seconds at any sample rate.

The nonlinear shape of Lloyd & Besier (2003) (Buchanan et al. 2004) turns u into the muscle
activation a::

    a = (exp(A u) - 1) / (exp(A) - 1),   -3 < A < 0

computed as ``expm1(A u) / expm1(A)`` (no cancellation for small A u); for |A| < 1e-6 it is
a = u, the limit A -> 0 (the difference is at most |A| / 8, since
expm1(A u) / expm1(A) = u (1 + A (u - 1) / 2 + O(A^2))). A = 0 is accepted as that limit.

Time alignment. Fed e_k at step k, the recursion's output leads the continuous two-pole lag
by one sample for a smooth input: each first-order factor
u_k = (1 - p) e_k + p u_{k-1}, p = exp(-T / tau), weights the input over the lag interval
[mT, (m + 1) T] (its exact kernel mass p^m (1 - p)) at the interval's start m T instead of
its middle, a lead of T / 2 per factor, T for both. Left in place, 2 ms at 500 Hz is 2 % of
the final value on the steepest part of a 15 ms / 60 ms response, so that the response in
seconds would depend on the rate. ``NeuralActivation`` therefore delays its input by
``LEAD_SAMPLES`` = 1 sample more than the delay asked for (``compensate_lead``); the
remaining error is that of rounding d to whole samples (at most T / 2) and O((T / tau)^2).
(A sampled step e_k = 1, k >= 0, stands for a step at t = -T / 2, so the step response still
leads by T / 2.)

``neural_step`` and ``shape`` are the per-sample scalar operations, compiled by numba when it
is there (``jit.JIT``), plain Python otherwise; ``neural_run`` is the loop over a
(samples, channels) array, with the state carried in a (2, channels) array between calls.

References: D. G. Lloyd, T. F. Besier, "An EMG-driven musculoskeletal model to estimate
muscle forces and knee joint moments in vivo", J. Biomech. 36 (2003) 765-776.
T. S. Buchanan, D. G. Lloyd, K. Manal, T. F. Besier, "Neuromusculoskeletal modeling:
estimation of muscle forces and joint moments and movements from measurements of neural
command", J. Appl. Biomech. 20 (2004) 367-395.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .jit import jit

#: |A| below which the shape is the identity a = u (the A -> 0 limit).
SHAPE_LINEAR = 1e-6
#: Bounds of the shape factor A: (SHAPE_MIN, 0], 0 being the linear limit.
SHAPE_MIN = -3.0
#: Samples by which the recursion leads the continuous two-pole lag (module docstring).
LEAD_SAMPLES = 1


class Coefficients(NamedTuple):
    """Coefficients of the recursion at one sample rate (module docstring)."""

    alpha: float
    beta1: float
    beta2: float
    c1: float
    c2: float


def _real(name: str, value, unit: str) -> float:
    """Return ``value`` as a finite float, or raise ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f'{name} = {value!r} is not a number [{unit or "-"}]')
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f'{name} = {x}{" " + unit if unit else ""} is not finite')
    return x


def check_shape_factor(shape_factor, name: str = 'shape_factor') -> float:
    """Return A as a float when -3 < A <= 0; raise ValueError naming ``name`` otherwise."""
    a = _real(name, shape_factor, '')
    if not SHAPE_MIN < a <= 0.0:
        raise ValueError(f'{name} = {a:g} is outside (-3, 0]: the shape of Lloyd & Besier '
                         '(2003) needs -3 < A < 0 (0: linear)')
    return a


def from_poles(c1, c2, names: tuple[str, str] = ('C1', 'C2')) -> Coefficients:
    """
    Return the coefficients for C1, C2, each in (-1, 0); raise ValueError otherwise.

    beta1 = C1 + C2, beta2 = C1 C2, alpha = 1 + beta1 + beta2 (Lloyd & Besier 2003, with
    CEINMS' unit gain at rest). C >= 0 would make a pole -C <= 0 (an oscillating or
    vanishing term), C <= -1 a pole on or outside the unit circle (no rest, or unstable).
    """
    out = []
    for name, c in zip(names, (c1, c2)):
        x = _real(name, c, '')
        if not -1.0 < x < 0.0:
            raise ValueError(f'{name} = {x:g} is outside (-1, 0): the recursion of Lloyd & '
                             'Besier (2003) needs -1 < C < 0 (a pole -C in (0, 1))')
        out.append(x)
    c1, c2 = out
    beta1 = c1 + c2
    beta2 = c1 * c2
    return Coefficients(1.0 + beta1 + beta2, beta1, beta2, c1, c2)


def coefficients(tau1_s, tau2_s, rate_hz,
                 names: tuple[str, str, str] = ('tau1_s', 'tau2_s', 'rate_hz')) -> Coefficients:
    """
    Return the coefficients for time constants tau1, tau2 [s] at ``rate_hz`` [Hz].

    Ci = -exp(-T / tau_i), T = 1 / rate (module docstring). A tau so short or so long that
    Ci rounds to 0 or to -1 is refused, as is a non-positive or non-finite tau or rate.
    """
    rate = _real(names[2], rate_hz, 'Hz')
    if rate <= 0.0:
        raise ValueError(f'{names[2]} = {rate:g} Hz must be > 0')
    period = 1.0 / rate
    cs = []
    for name, tau in zip(names[:2], (tau1_s, tau2_s)):
        t = _real(name, tau, 's')
        if t <= 0.0:
            raise ValueError(f'{name} = {t:g} s must be > 0')
        c = -math.exp(-period / t)
        if not -1.0 < c < 0.0:
            raise ValueError(f'{name} = {t:g} s gives C = {c:g} at {rate:g} Hz, outside '
                             '(-1, 0): the time constant is too short or too long for the '
                             'sample period')
        cs.append(c)
    return from_poles(cs[0], cs[1], names=(f'C1 (from {names[0]})', f'C2 (from {names[1]})'))


@jit
def neural_step(e, u1, u2, alpha, beta1, beta2):
    """Return u_k = alpha e - beta1 u_{k-1} - beta2 u_{k-2} (Lloyd & Besier 2003)."""
    return alpha * e - beta1 * u1 - beta2 * u2


@jit
def shape(u, shape_factor):
    """
    Return a = (exp(A u) - 1) / (exp(A) - 1) (Lloyd & Besier 2003) for A = shape_factor.

    Computed as expm1(A u) / expm1(A); a = u when |A| < SHAPE_LINEAR (the A -> 0 limit).
    """
    if abs(shape_factor) < SHAPE_LINEAR:
        return u
    return math.expm1(shape_factor * u) / math.expm1(shape_factor)


@jit
def neural_run(e, u, a, state, alpha, beta1, beta2, shape_factor):
    """
    Run the recursion over e (samples, channels); write u and a (same shape), carry state.

    ``state`` (2, channels) holds u_{k-1} (row 0) and u_{k-2} (row 1) of each channel before
    the first row of e, and is updated to the values after its last row. Every array is
    float64 and C-contiguous.
    """
    n, m = e.shape
    for j in range(m):
        u1 = state[0, j]
        u2 = state[1, j]
        for i in range(n):
            uk = neural_step(e[i, j], u1, u2, alpha, beta1, beta2)
            u[i, j] = uk
            a[i, j] = shape(uk, shape_factor)
            u2 = u1
            u1 = uk
        state[0, j] = u1
        state[1, j] = u2


def shape_array(u, shape_factor: float) -> np.ndarray:
    """Return the shape of ``shape`` applied to an array u (numpy's expm1)."""
    u = np.asarray(u, dtype=float)
    if abs(shape_factor) < SHAPE_LINEAR:
        return u.copy()
    return np.expm1(shape_factor * u) / math.expm1(shape_factor)


def delay_samples(delay_s, rate_hz, name: str = 'delay_s') -> int:
    """
    Return the delay ``delay_s`` [s] at ``rate_hz`` [Hz] in whole samples.

    The nearest whole number to delay_s * rate_hz, a half rounded up; the product is first
    rounded to 9 decimals, so that 0.015 s at 500 Hz (7.5 samples) gives 8 whatever the
    binary representation of 0.015.
    """
    d = _real(name, delay_s, 's')
    if d < 0.0:
        raise ValueError(f'{name} = {d:g} s must be >= 0')
    return int(math.floor(round(d * float(rate_hz), 9) + 0.5))


class NeuralActivation:
    """
    Streaming neural activation u and activation a of several channels (module docstring).

    ``process(e)`` takes an excitation chunk (samples, channels) or (samples,) for one
    channel, of any length, and returns (u, a) of the same shape; the recursion's state and
    the delay line are carried between calls, so that the chunking does not change the
    result. The input is delayed by ``delay`` samples, plus ``LEAD_SAMPLES`` when
    ``compensate_lead`` (the default; False gives the recursion exactly as CEINMS indexes
    it). Before the first sample, e, u and a are 0 (rest).
    """

    def __init__(self, tau1_s, tau2_s, rate_hz, shape_factor=-1.0, delay: int = 0,
                 n_channels: int = 1, compensate_lead: bool = True):
        self.coefficients = coefficients(tau1_s, tau2_s, rate_hz)
        self.shape_factor = check_shape_factor(shape_factor)
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
            raise ValueError(f'delay = {delay!r} must be a whole number of samples >= 0')
        if (isinstance(n_channels, bool) or not isinstance(n_channels, (int, np.integer))
                or n_channels < 1):
            raise ValueError(f'n_channels = {n_channels!r} must be a whole number >= 1')
        self.n_channels = int(n_channels)
        self.line_length = int(delay) + (LEAD_SAMPLES if compensate_lead else 0)
        self.reset()

    def reset(self) -> None:
        """Return to rest: u, a and the delayed excitations are 0."""
        self.state = np.zeros((2, self.n_channels))
        self.line = np.zeros((self.line_length, self.n_channels))

    def step(self, e) -> tuple[np.ndarray, np.ndarray]:
        """Advance one sample with excitation e (one per channel); return (u, a) [-]."""
        e = np.asarray(e, dtype=float).reshape(1, self.n_channels)
        u, a = self.process(e)
        return u[0], a[0]

    def process(self, e) -> tuple[np.ndarray, np.ndarray]:
        """Return (u, a) for the excitation chunk e (samples, channels), or (samples,)."""
        x = np.asarray(e, dtype=float)
        one = x.ndim == 1 and self.n_channels == 1
        x = x.reshape(-1, 1) if one else x
        if x.ndim != 2 or x.shape[1] != self.n_channels:
            raise ValueError(f'e has shape {np.shape(e)}, expected (samples, '
                             f'{self.n_channels})')
        delayed = self.delay(x)
        u = np.empty_like(delayed)
        a = np.empty_like(delayed)
        c = self.coefficients
        neural_run(delayed, u, a, self.state, c.alpha, c.beta1, c.beta2, self.shape_factor)
        return (u[:, 0], a[:, 0]) if one else (u, a)

    def delay(self, x: np.ndarray) -> np.ndarray:
        """Return x delayed by the line length (C-contiguous), and keep its tail."""
        if self.line_length == 0:
            return np.ascontiguousarray(x, dtype=float)
        full = np.concatenate((self.line, x))
        self.line = full[len(x):].copy()
        return np.ascontiguousarray(full[:len(x)])

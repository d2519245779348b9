"""
The Lloyd & Besier (2003) activation recursion and its shape, against closed forms and scipy.

Needs numpy and scipy only; with numba the kernels run compiled, without it as plain Python.
"""

import math

import numpy as np
import pytest
from scipy import signal

from thickwrap_ros.solver import neural_activation as na

TAU1, TAU2 = 0.015, 0.060  # the defaults of emg.EMGSettings [s]


def plain(fn):
    """Return the plain Python function behind a compiled kernel (itself without numba)."""
    return getattr(fn, 'py_func', fn)


def continuous_step(t, tau1=TAU1, tau2=TAU2):
    """Step response of 1 / ((1 + s tau1)(1 + s tau2)), tau1 != tau2 (partial fractions)."""
    t = np.maximum(np.asarray(t, dtype=float), 0.0)
    return 1.0 - (tau1 * np.exp(-t / tau1) - tau2 * np.exp(-t / tau2)) / (tau1 - tau2)


# the recursion


def test_recursion_is_scipy_lfilter_with_alpha_over_the_two_poles():
    # u_k = alpha e_k - beta1 u_{k-1} - beta2 u_{k-2} is lfilter([alpha], [1, beta1, beta2])
    rng = np.random.default_rng(3)
    e = rng.uniform(0.0, 1.0, 5000)
    c = na.coefficients(TAU1, TAU2, 1000.0)
    act = na.NeuralActivation(TAU1, TAU2, 1000.0, shape_factor=0.0, compensate_lead=False)
    u, a = act.process(e)
    ref = signal.lfilter([c.alpha], [1.0, c.beta1, c.beta2], e)
    assert np.max(np.abs(u - ref)) < 1e-12
    assert np.array_equal(a, u)  # A = 0: the shape is the identity


def test_coefficients_follow_from_the_time_constants():
    rate = 2000.0
    c = na.coefficients(TAU1, TAU2, rate)
    assert c.c1 == pytest.approx(-math.exp(-1 / (rate * TAU1)), rel=1e-15)
    assert c.c2 == pytest.approx(-math.exp(-1 / (rate * TAU2)), rel=1e-15)
    assert c.beta1 == pytest.approx(c.c1 + c.c2, rel=1e-15)
    assert c.beta2 == pytest.approx(c.c1 * c.c2, rel=1e-15)
    # the poles of the recursion are exp(-T / tau), those of the continuous lag at z = exp(sT)
    poles = np.sort(np.roots([1.0, c.beta1, c.beta2]).real)
    expected = np.sort([math.exp(-1 / (rate * TAU1)), math.exp(-1 / (rate * TAU2))])
    assert np.allclose(poles, expected, rtol=1e-12, atol=0)


def test_uncompensated_step_response_is_the_closed_form_of_the_recursion():
    # s_k = 1 - [p1^(k+2) (1 - p2) - p2^(k+2) (1 - p1)] / (p1 - p2), from the partial
    # fractions of alpha / ((1 - p1 z^-1)(1 - p2 z^-1)), alpha = (1 - p1)(1 - p2)
    rate = 1000.0
    p1, p2 = math.exp(-1 / (rate * TAU1)), math.exp(-1 / (rate * TAU2))
    k = np.arange(400)
    closed = 1.0 - (p1 ** (k + 2) * (1 - p2) - p2 ** (k + 2) * (1 - p1)) / (p1 - p2)
    act = na.NeuralActivation(TAU1, TAU2, rate, shape_factor=0.0, compensate_lead=False)
    u, _ = act.process(np.ones(len(k)))
    assert np.max(np.abs(u - closed)) < 1e-12


def step_every_ms(rate, compensate_lead=True, t_end=0.4):
    """Return u at t = 0, 1, ..., t_end ms of a unit step at sample 0 (linear in between)."""
    n = int(round(t_end * rate)) + 2
    act = na.NeuralActivation(TAU1, TAU2, rate, shape_factor=0.0,
                              compensate_lead=compensate_lead)
    u, _ = act.process(np.ones(n))
    t_ms = np.arange(0, int(t_end * 1000) + 1) / 1000.0
    return np.interp(t_ms, np.arange(n) / rate, u)


def test_step_response_in_seconds_is_the_same_at_500_1000_and_2000_hz():
    responses = {rate: step_every_ms(rate) for rate in (500.0, 1000.0, 2000.0)}
    worst = 0.0
    for ra in responses:
        for rb in responses:
            worst = max(worst, np.max(np.abs(responses[ra] - responses[rb])))
    final = 1.0  # unit gain at rest
    print(f'largest difference between the rates at any millisecond: {worst:.4f} of the final')
    assert worst < 0.01 * final
    # and it rises: 0 at the step, above 0.9 of the final value by 250 ms (closed form 0.984)
    for u in responses.values():
        assert u[0] == 0.0 and u[250] > 0.9


def test_without_the_lead_compensation_the_response_would_depend_on_the_rate():
    # why NeuralActivation delays its input by LEAD_SAMPLES: fed e_k at step k the recursion
    # leads by about 1.5 samples on a step, 3 ms at 500 Hz against 0.75 ms at 2 kHz
    slow = step_every_ms(500.0, compensate_lead=False)
    fast = step_every_ms(2000.0, compensate_lead=False)
    # the steepest slope of the closed form is about 10.5 per second: 2.25 ms -> 2.4 %
    assert np.max(np.abs(slow - fast)) > 0.015


def test_compensated_recursion_follows_the_continuous_lag_to_second_order():
    # a raised-cosine rise over 50 ms through 1 / ((1 + s tau1)(1 + s tau2)) (scipy.signal.lsim
    # on a fine grid): fed one sample late, the recursion's error is second order in T (it
    # falls by 4 from 500 Hz to 1 kHz and from 1 to 2 kHz); fed on time it is first order
    def rise(t):
        return np.where(t <= 0, 0.0, np.where(t >= 0.05, 1.0,
                                              0.5 * (1 - np.cos(np.pi * t / 0.05))))
    fine = np.linspace(0.0, 0.4, 40001)
    lag = signal.lti([1.0], np.polymul([TAU1, 1.0], [TAU2, 1.0]))
    _, y_fine, _ = signal.lsim(lag, rise(fine), fine)
    errors = {}
    for rate in (500.0, 1000.0, 2000.0):
        t = np.arange(int(0.4 * rate)) / rate
        ref = np.interp(t, fine, y_fine)
        for compensate in (True, False):
            act = na.NeuralActivation(TAU1, TAU2, rate, 0.0, compensate_lead=compensate)
            errors[rate, compensate] = np.max(np.abs(act.process(rise(t))[0] - ref))
    print({k: f'{v:.2e}' for k, v in errors.items()})
    for rate in (500.0, 1000.0, 2000.0):
        assert errors[rate, True] < 0.1 * errors[rate, False]
    for coarse, fine_rate in ((500.0, 1000.0), (1000.0, 2000.0)):
        assert 3.0 < errors[coarse, True] / errors[fine_rate, True] < 5.0  # second order
        assert 1.5 < errors[coarse, False] / errors[fine_rate, False] < 2.5  # first order


@pytest.mark.parametrize('tau1, tau2', [(TAU1, TAU2), (0.03, 0.03), (0.004, 0.2)])
def test_unit_gain_at_rest(tau1, tau2):
    # alpha = 1 + beta1 + beta2: a constant e gives u -> e
    for e0 in (0.37, 1.0):
        act = na.NeuralActivation(tau1, tau2, 1000.0, shape_factor=0.0)
        u, _ = act.process(np.full(20000, e0))
        assert abs(u[-1] - e0) <= 1e-12
    # before the first sample (rest) and with e = 0 it stays 0
    act = na.NeuralActivation(tau1, tau2, 1000.0)
    u, a = act.process(np.zeros(100))
    assert not u.any() and not a.any()


def test_steady_state_of_the_coefficients_is_one():
    for rate in (100.0, 500.0, 2000.0, 10000.0):
        c = na.coefficients(TAU1, TAU2, rate)
        assert c.alpha / (1.0 + c.beta1 + c.beta2) == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize('c1, c2', [(0.2, -0.5), (-0.5, 0.0), (-1.0, -0.5), (-0.5, -1.3),
                                    (math.nan, -0.5), (-0.5, math.inf), (True, -0.5)])
def test_a_pole_outside_minus_one_to_zero_is_refused(c1, c2):
    with pytest.raises(ValueError) as err:
        na.from_poles(c1, c2)
    assert 'C1' in str(err.value) or 'C2' in str(err.value)


@pytest.mark.parametrize('tau1, rate, reason', [
    (0.0, 1000.0, 'must be > 0'), (-0.01, 1000.0, 'must be > 0'),
    (math.nan, 1000.0, 'not finite'), ('0.01', 1000.0, 'not a number'),
    (1e-9, 1000.0, 'too short or too long'),  # C = -exp(-1e6) rounds to 0
    (1e20, 1000.0, 'too short or too long'),  # C rounds to -1
    (0.01, 0.0, 'must be > 0'), (0.01, math.inf, 'not finite'),
])
def test_bad_time_constants_and_rates_are_refused_by_name(tau1, rate, reason):
    with pytest.raises(ValueError) as err:
        na.coefficients(tau1, TAU2, rate)
    text = str(err.value)
    assert reason in text
    assert ('tau1_s' in text) or ('rate_hz' in text)


def test_chunks_do_not_change_the_result():
    rng = np.random.default_rng(5)
    e = np.clip(np.cumsum(rng.normal(0, 0.02, 3000)), 0, 1)
    whole = na.NeuralActivation(TAU1, TAU2, 2000.0, delay=30).process(e)
    for chunk in (1, 7, 20, 1000):
        act = na.NeuralActivation(TAU1, TAU2, 2000.0, delay=30)
        parts = [act.process(e[i:i + chunk]) for i in range(0, len(e), chunk)]
        for k in range(2):
            assert np.array_equal(np.concatenate([p[k] for p in parts]), whole[k])


def test_the_delay_shifts_the_output_by_whole_samples():
    e = np.clip(np.sin(np.linspace(0, 6, 2000)), 0, 1)
    base, _ = na.NeuralActivation(TAU1, TAU2, 2000.0).process(e)
    late, _ = na.NeuralActivation(TAU1, TAU2, 2000.0, delay=30).process(e)
    assert not late[:30].any()
    assert np.array_equal(late[30:], base[:-30])


def test_the_scalar_step_and_the_array_loop_agree_and_run_as_plain_python():
    rng = np.random.default_rng(7)
    e = rng.uniform(0, 1, (300, 3))
    c = na.coefficients(TAU1, TAU2, 1000.0)
    shape_factor = -1.7
    for run, step, shape in ((na.neural_run, na.neural_step, na.shape),
                             (plain(na.neural_run), plain(na.neural_step), plain(na.shape))):
        u = np.empty_like(e)
        a = np.empty_like(e)
        state = np.zeros((2, 3))
        run(e, u, a, state, c.alpha, c.beta1, c.beta2, shape_factor)
        for j in range(3):
            u1 = u2 = 0.0
            for i in range(len(e)):
                uk = step(e[i, j], u1, u2, c.alpha, c.beta1, c.beta2)
                assert uk == u[i, j]
                assert shape(uk, shape_factor) == a[i, j]
                u2, u1 = u1, uk
        assert np.array_equal(state, np.vstack((u[-1], u[-2])))


def test_step_takes_one_sample_at_a_time():
    e = np.linspace(0, 1, 50)
    many = na.NeuralActivation(TAU1, TAU2, 1000.0, shape_factor=-2.0, n_channels=2)
    one = na.NeuralActivation(TAU1, TAU2, 1000.0, shape_factor=-2.0, n_channels=2)
    u, a = many.process(np.column_stack((e, e[::-1])))
    for k in range(len(e)):
        uk, ak = one.step([e[k], e[::-1][k]])
        assert np.array_equal(uk, u[k]) and np.array_equal(ak, a[k])


# the delay in samples


@pytest.mark.parametrize('delay, rate, samples', [
    (0.015, 500.0, 8),  # 7.5 samples: a half is rounded up
    (0.015, 1000.0, 15), (0.015, 2000.0, 30), (0.0155, 1000.0, 16), (0.0154, 1000.0, 15),
    (0.0, 1000.0, 0),
])
def test_delay_in_whole_samples(delay, rate, samples):
    assert na.delay_samples(delay, rate) == samples


def test_a_negative_delay_is_refused():
    with pytest.raises(ValueError, match='delay_s = -0.01 s must be >= 0'):
        na.delay_samples(-0.01, 1000.0)


# the shape


SHAPES = [-2.99, -2.0, -1.0, -0.5, -1e-3, -2e-6, -1e-6, -5e-7, 0.0]


@pytest.mark.parametrize('shape_factor', SHAPES)
def test_shape_ends_are_zero_and_one_and_it_is_monotone(shape_factor):
    assert na.shape(0.0, shape_factor) == 0.0
    assert na.shape(1.0, shape_factor) == pytest.approx(1.0, abs=1e-15)
    u = np.linspace(0, 1, 10001)
    a = np.array([na.shape(x, shape_factor) for x in u])
    assert np.all(np.diff(a) > 0)
    assert np.max(np.abs(na.shape_array(u, shape_factor) - a)) <= 1e-15
    if shape_factor < 0:
        assert np.all(a[1:-1] >= u[1:-1])  # A < 0: a >= u (concave)


@pytest.mark.parametrize('shape_factor', [-2.99, -2.0, -1.0, -0.3])
def test_shape_is_the_exponential_formula(shape_factor):
    # the expm1 form against (exp(A u) - 1) / (exp(A) - 1) written out with exp
    u = np.linspace(0, 1, 101)
    direct = (np.exp(shape_factor * u) - 1) / (np.exp(shape_factor) - 1)
    assert np.allclose(na.shape_array(u, shape_factor), direct, rtol=1e-13, atol=1e-15)


def test_linear_branch_is_continuous_with_the_expm1_branch():
    # expm1(A u) / expm1(A) = u (1 + A (u - 1) / 2 + O(A^2)): at most |A| / 8 from u
    u = np.linspace(0, 1, 1001)
    below = np.array([na.shape(x, -(1e-6 - 1e-12)) for x in u])  # the linear branch
    above = np.array([na.shape(x, -(1e-6 + 1e-12)) for x in u])  # the expm1 branch
    assert np.array_equal(below, u)
    assert np.max(np.abs(above - below)) <= (1e-6 + 1e-12) / 8 + 1e-15
    # and the expm1 branch at small A is the first-order expansion
    expansion = u * (1 + (-1e-6 - 1e-12) * (u - 1) / 2)
    assert np.max(np.abs(above - expansion)) < 1e-12


@pytest.mark.parametrize('bad', [-3.0, -3.5, 0.1, math.nan, math.inf, None, '-1'])
def test_a_shape_factor_outside_minus_three_to_zero_is_refused(bad):
    with pytest.raises(ValueError, match='shape_factor'):
        na.check_shape_factor(bad)


def test_bad_arguments_of_the_streaming_object_are_refused():
    with pytest.raises(ValueError, match='delay'):
        na.NeuralActivation(TAU1, TAU2, 1000.0, delay=-1)
    with pytest.raises(ValueError, match='delay'):
        na.NeuralActivation(TAU1, TAU2, 1000.0, delay=1.5)
    with pytest.raises(ValueError, match='n_channels'):
        na.NeuralActivation(TAU1, TAU2, 1000.0, n_channels=0)
    act = na.NeuralActivation(TAU1, TAU2, 1000.0, n_channels=2)
    with pytest.raises(ValueError, match=r'expected \(samples, 2\)'):
        act.process(np.zeros((5, 3)))

"""A given activation (the EMG chain's) drives the Hill model in place of the first-order one."""

import math

import numpy as np
import pytest

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver import jit
from thickwrap_ros.solver.fast_channel import FastChannel
from thickwrap_ros.solver.fields import NUMERIC_READING
from thickwrap_ros.solver.muscle import muscle_force


def samples(n=400):
    t = 1.0 + np.arange(n) * 1e-3
    th = np.radians(30.0 + 20.0 * np.sin(2.0 * t))
    vel = np.radians(40.0 * np.cos(2.0 * t))
    u = 0.5 + 0.4 * np.sin(5.0 * t)
    a = np.clip(0.3 + 0.6 * np.sin(3.0 * t) ** 2, 0.0, 1.0)
    a[50] = 1.5  # clamped to 1
    a[100:120] = math.nan  # not given: the first-order dynamics of u for these
    return t, th, vel, u, a


def test_the_given_activation_is_the_hill_models_and_nan_falls_back_to_the_dynamics():
    cfg = load_muscles(thesis_config_path())[0]
    ch, plain = cfg.channel(), cfg.channel()
    t, th, vel, u, a = samples()
    before = 0.0  # the activation after the previous sample
    for k in range(len(t)):
        given = None if math.isnan(a[k]) else a[k]
        r = ch.step(t[k], th[k], vel[k], u[k], given)
        assert r.ok, r.message
        assert r.excitation == u[k]
        if given is None:
            # the dynamics from where the given activation left it, as one step of them
            plain.activation.a = before
            expect = plain.activation.step(u[k], t[k] - t[k - 1])
        else:
            expect = min(1.0, a[k])
        assert r.activation == expect
        f = muscle_force(expect, r.length, r.length_rate, cfg.hill)
        assert r.force == pytest.approx(f.force, rel=1e-12, abs=1e-12)
        before = r.activation


@pytest.mark.skipif(not jit.JIT, reason='the compiled loop needs numba')
def test_compiled_step_and_run_answer_as_the_channel_with_a_given_activation():
    cfg = load_muscles(thesis_config_path())[0]
    t, th, vel, u, a = samples()
    ch = cfg.channel()
    ref = [ch.step(t[k], th[k], vel[k], u[k], None if math.isnan(a[k]) else a[k])
           for k in range(len(t))]
    fast = FastChannel(cfg.channel())
    steps = [fast.step(t[k], th[k], vel[k], u[k], a[k]) for k in range(len(t))]
    assert fast.compiled > len(t) - 10
    run = FastChannel(cfg.channel()).run(t, th, vel, u, activation=a)
    assert run.compiled.sum() > len(t) - 10
    for k, r in enumerate(ref):
        for j, name in enumerate(NUMERIC_READING):
            want = getattr(r, name)
            assert getattr(steps[k], name) == pytest.approx(want, rel=1e-9, abs=1e-12), name
            assert run.values[k, j] == pytest.approx(want, rel=1e-9, abs=1e-12), name

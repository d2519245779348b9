"""The node's compiled per-sample path answers a stream exactly as the pure channel does."""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from support import ROOT
from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver import jit
from thickwrap_ros.solver.fast_channel import FastChannel

RTOL, ATOL = 1e-12, 1e-15


def _stream():
    """Return (t, theta, theta_dot or None, u) samples that visit every channel rule."""
    rate = 1000.0
    k = np.arange(3000)
    w = 2 * math.pi * 0.5
    top = math.radians(80.0)
    th = top * (1 - np.cos(w * k / rate)) / 2
    vel = top * w * np.sin(w * k / rate) / 2
    u = 0.5 - 0.5 * np.cos(2 * math.pi * 0.7 * k / rate)
    out = [(1.0 + j / rate, float(th[j]), float(vel[j]), float(u[j])) for j in k]
    out[400] = (out[400][0], out[400][1], None, out[400][3])  # velocity estimated
    out[401] = (out[401][0], out[401][1], None, out[401][3])
    out.insert(700, out[699])  # a repeated stamp: BAD_INPUT
    out.insert(900, (out[899][0] + 5e-4, math.nan, 0.0, 0.2))  # NaN angle
    out.insert(1100, (out[1099][0] + 5e-4, 0.3, 1e3, 0.2))  # beyond max_joint_velocity
    out.insert(1300, (out[1299][0] + 5e-4, 2.5, 0.0, 0.2))  # out of range
    out.insert(1500, (0.5, 0.4, 0.0, 0.3))  # the stamp goes back: a restart
    return out


@pytest.mark.skipif(not jit.JIT, reason='numba disabled: no compiled path')
def test_fast_channel_agrees_with_the_pure_channel_sample_by_sample():
    cfg = load_muscles(thesis_config_path())[0]
    pure = cfg.channel('auto', 50.0)
    fast = FastChannel(cfg.channel('auto', 50.0))
    samples = _stream()
    for s in samples:
        a = pure.step(*s)
        b = fast.step(*s)
        assert b.status == a.status, s
        assert b.message == a.message
        assert (b.in_contact, b.restarted) == (a.in_contact, a.restarted)
        for f in dataclasses.fields(a):
            if f.name in ('sample', 'pose_of'):
                continue
            x, y = getattr(a, f.name), getattr(b, f.name)
            if isinstance(x, float):
                assert y == pytest.approx(x, rel=RTOL, abs=ATOL), (f.name, s)
        if a.ok:
            p = b.pose
            assert p.z == pytest.approx(a.pose.z, rel=RTOL, abs=ATOL)
            assert p.i == pytest.approx(a.pose.i, rel=RTOL, abs=ATOL)
        assert fast.channel.activation.a == pytest.approx(pure.activation.a, rel=RTOL, abs=ATOL)
    # the comparison is about the compiled path: most samples must have taken it
    assert fast.compiled > 0.9 * len(samples), (fast.compiled, fast.fallbacks)
    assert fast.fallbacks >= 6


@pytest.mark.skipif(not jit.JIT, reason='numba disabled: no compiled path')
def test_a_reset_made_elsewhere_starts_a_fresh_stream():
    cfg = load_muscles(thesis_config_path())[0]
    pure = cfg.channel('auto', 50.0)
    fast = FastChannel(cfg.channel('auto', 50.0))
    for k in range(20):
        s = (1.0 + k * 1e-3, 0.5 + k * 1e-4, 0.1, 0.5)
        pure.step(*s)
        fast.step(*s)
    pure.reset()
    fast.reset()  # e.g. a clock jump, on another thread
    for k in range(20, 40):
        s = (1.0 + k * 1e-3, 0.5 + k * 1e-4, 0.1, 0.5)
        a, b = pure.step(*s), fast.step(*s)
        assert b.status == a.status
        assert b.activation == pytest.approx(a.activation, rel=RTOL, abs=ATOL)
        assert b.force == pytest.approx(a.force, rel=RTOL, abs=ATOL)
        assert b.theta_dot == pytest.approx(a.theta_dot, rel=RTOL, abs=ATOL)


@pytest.mark.skipif(not jit.JIT, reason='numba disabled: no compiled path')
def test_a_compile_failure_turns_the_compiled_call_off_and_answers_through_the_channel(
    monkeypatch,
):
    from thickwrap_ros.solver import fast_channel

    def fails(*args):
        raise RuntimeError('no compiled object yet')

    monkeypatch.setattr(fast_channel, 'COMPILE_ERROR', None)
    monkeypatch.setattr(fast_channel, 'answer', fails)
    cfg = load_muscles(thesis_config_path())[0]
    fast = FastChannel(cfg.channel('auto', 50.0))
    assert fast.warm_up() == 'RuntimeError: no compiled object yet'
    later = FastChannel(cfg.channel('auto', 50.0))  # the process knows: no second try
    assert later.warm_up() == 'RuntimeError: no compiled object yet'
    pure = cfg.channel('auto', 50.0)
    for s in _stream()[:50]:
        a, b = pure.step(*s), fast.step(*s)
        assert (b.status, b.length, b.moment_arm) == (a.status, a.length, a.moment_arm)
    assert fast.compiled == 0


@pytest.mark.skipif(not jit.JIT, reason='numba disabled: no compiled path')
@pytest.mark.parametrize('config', ['thesis', 'config/shoulder.yaml'])
def test_after_the_warm_up_a_streams_first_sample_loads_no_compiled_code(config):
    # a fresh interpreter: what this one has loaded says nothing of what warm_up loads
    path = thesis_config_path() if config == 'thesis' else config
    code = (
        'import json\n'
        'from numba.core import dispatcher\n'
        'from thickwrap_ros.model.presets import load_muscles\n'
        'from thickwrap_ros.solver.fast_channel import FastChannel\n'
        f'channels = [FastChannel(m.channel("auto")) for m in load_muscles({path!r})]\n'
        'for ch in channels:\n'
        '    ch.channel.warm_up()\n'
        '    ch.warm_up()\n'
        'loads = []\n'
        'real = dispatcher.Dispatcher._compile_for_args\n'
        'def counted(self, *args, **kws):\n'
        '    loads.append(self.py_func.__qualname__)\n'
        '    return real(self, *args, **kws)\n'
        'dispatcher.Dispatcher._compile_for_args = counted\n'
        'status = [[int(ch.step(1.0 + 1e-3 * k, 0.5 + 1e-3 * k, None, 0.5).status)\n'
        '           for k in range(3)] for ch in channels]\n'
        'print(json.dumps([loads, status]))\n'
    )
    r = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    loads, status = json.loads(r.stdout.splitlines()[-1])
    assert status == [[0, 0, 0]] * len(status)  # answered, the first one by a cold solve
    assert loads == [], loads

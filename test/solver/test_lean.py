"""
The lean path (``integrator: lean``): straight-line DOP853 stages and the one-evaluation step.

Checked against the generic tableau loop of the fast path, the scipy reference path and the
pure channel, over sweeps of both presets across lift-off and touchdown.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from support import assert_same_reading, CONFIG, THESIS
from thickwrap_ros.model.presets import load_muscles
from thickwrap_ros.solver import contact, jit, kernel, lean, warm, wrap
from thickwrap_ros.solver.channel import Status
from thickwrap_ros.solver.fast_channel import FastChannel
from thickwrap_ros.solver.trajectory import PoseRow

SHOULDER = f'{CONFIG}/shoulder.yaml'
MUSCLES = [(THESIS, 'deltoid'), (SHOULDER, 'middle_deltoid'), (SHOULDER, 'supraspinatus')]


def spec(path, name):
    return next(m for m in load_muscles(path) if m.name == name)


@pytest.mark.parametrize('path,name', MUSCLES[:2])
def test_lean_stages_are_the_tableau_loop(path, name):
    # the same tableau at the same steps: the straight-line stages and the generic loop of
    # kernel.erk_wrap differ by rounding only
    prof = spec(path, name).model('fast').profile
    surf = spec(path, name).model('fast').surface
    rng = np.random.default_rng(5)
    for _ in range(20):
        sa = rng.uniform(-1.0, 2.0)
        sb = sa + rng.uniform(0.05, 2.5)
        s_oa, eps = rng.uniform(0.0, 0.3) * prof.l0, rng.uniform(-0.1, 0.3)
        n = wrap.fixed_step_count(sa, sb, wrap.LEAN)
        try:
            a = wrap.fixed_steps(surf, prof, sa, sb, s_oa, eps, n, wrap.FAST)
        except ArithmeticError as exc:  # the same refusal (the strand leaves the muscle)
            with pytest.raises(ArithmeticError, match=str(exc).split('=')[0]):
                wrap.fixed_steps(surf, prof, sa, sb, s_oa, eps, n, wrap.LEAN)
            continue
        b = wrap.fixed_steps(surf, prof, sa, sb, s_oa, eps, n, wrap.LEAN)
        assert abs(a[0] - b[0]) <= 1e-14 * prof.l0
        assert abs(a[1] - b[1]) <= 1e-13 * prof.l0
        assert abs(a[2] - b[2]) <= 1e-13


def test_lean_coefficients_are_scipys_nonzero_ones():
    from scipy.integrate._ivp import dop853_coefficients as d

    rows = [getattr(lean, f'_A{j}') for j in range(2, lean.STAGES + 1)]
    assert sum(len(r) for r in rows) == np.count_nonzero(d.A[:12, :12])
    assert sorted(sum(rows, ())) == sorted(d.A[:12, :12][d.A[:12, :12] != 0].tolist())
    assert lean._B == tuple(d.B[d.B != 0])


def test_the_hermite_predictor_is_exact_on_cubics_and_guarded():
    def cubic(x):
        return np.array([1 + x - 2 * x**3, 0.5 * x**2, x**3, -x])

    def d_cubic(x):
        return np.array([1 - 6 * x**2, x, 3 * x**2, -1.0])

    th0, th1, th = 0.3, 0.302, 0.3041
    z = warm.hermite(th, th1, cubic(th1), d_cubic(th1), th0, cubic(th0), d_cubic(th0))
    np.testing.assert_allclose(z, cubic(th), rtol=0, atol=1e-15)
    assert warm.regular(0.304, 0.302, 0.300)
    assert not warm.regular(0.300, 0.302, 0.300)  # a turning point
    assert not warm.regular(0.302, 0.302, 0.300)  # a repeated angle
    assert not warm.regular(0.3070, 0.302, 0.300)  # a step 2.5 times the last one
    assert not warm.regular(0.3024, 0.302, 0.300)  # a fifth of it


def sweep(cfg, seconds=1.2, rate=1000.0):
    """Up over the joint's whole range and partly back, sampled at rate: the contact changes."""
    t = np.arange(int(seconds * rate)) / rate
    lo, hi = cfg.min_angle, cfg.max_angle
    th = lo + (hi - lo) * np.sin(math.pi * t / seconds) ** 2 * 0.999
    th[th < lo] = lo
    return t, th, np.gradient(th, t), np.full(len(t), 0.6)


def scale(name, l0, vel):
    """Return the contract's scale s of a float field (1 for the others)."""
    return {'length': l0, 'length_rate': l0 * np.max(np.abs(vel)), 'moment_arm': 1e-3,
            'line_of_action_moment_arm': 1e-3}.get(name, 1.0)


CONTRACT = ('length', 'length_rate', 'moment_arm', 'line_of_action_moment_arm')


@pytest.mark.skipif(not jit.JIT, reason='the compiled paths need numba')
@pytest.mark.parametrize('path,name', MUSCLES)
def test_every_path_meets_the_reference_and_lean_meets_the_channel(path, name):
    cfg = spec(path, name)
    t, th, vel, u = sweep(cfg)
    l0 = cfg.model().profile.l0
    ref_ch = cfg.channel('reference')
    ref = [ref_ch.step(t[k], th[k], vel[k], u[k]) for k in range(len(t))]
    assert all(r.status == Status.OK for r in ref)
    runs = {i: FastChannel(cfg.channel(i)).run(t, th, vel, u) for i in ('lean', 'fast')}
    pure_ch = cfg.channel('lean')
    pure = [pure_ch.step(t[k], th[k], vel[k], u[k]) for k in range(len(t))]
    for integrator, res in runs.items():
        for f in CONTRACT:
            a = res.column(f)
            b = np.array([getattr(r, f) for r in ref])
            bound = 1e-10 * np.maximum(np.abs(b), scale(f, l0, vel))
            worst = int(np.argmax(np.abs(a - b) - bound))
            assert abs(a[worst] - b[worst]) <= bound[worst], (integrator, f, worst)
        assert np.array_equal(res.status, [int(r.status) for r in ref])
        assert np.array_equal(res.in_contact, [r.in_contact for r in ref])
    lean_run = runs['lean']
    for k, r in enumerate(pure):
        assert_same_reading(lean_run, k, r)
    # every sample but the first and the contact changes ran compiled, free ones included
    changes = np.count_nonzero(np.diff(lean_run.in_contact.astype(int)))
    assert np.count_nonzero(~lean_run.compiled) <= 1 + changes
    wrapped = lean_run.compiled & lean_run.in_contact
    if wrapped.any():  # the one-evaluation step answered most wrapped samples
        one_step = lean_run.poses[wrapped, PoseRow.ITERATIONS] == 1
        assert one_step.mean() > 0.9, one_step.mean()


@pytest.mark.skipif(not jit.JIT, reason='the compiled paths need numba')
def test_a_lean_sample_allocates_nothing():
    # numba's allocation counter, on in a process of its own: the lean samples of an
    # abduction allocate nothing (the loop copies its state once per call; a turning point
    # takes the full Newton), the fast ones do
    code = (
        'import json, math, numpy as np\n'
        'from numba.core.runtime import rtsys\n'
        'from thickwrap_ros.model.presets import load_muscles\n'
        'from thickwrap_ros.solver.fast_channel import FastChannel\n'
        f'cfg = next(m for m in load_muscles({THESIS!r}) if m.name == "deltoid")\n'
        't = np.arange(2000) / 1000.0\n'
        'th = 0.7 * np.sin(math.pi * t / 2.0) ** 2\n'
        'vel, u, out = np.gradient(th, t), np.full(len(t), 0.5), {}\n'
        'for i in ("lean", "fast"):\n'
        '    ch = FastChannel(cfg.channel(i))\n'
        '    ch.step(t[0], th[0], vel[0], u[0])\n'
        '    ch.run(t[1:3], th[1:3], vel[1:3], u[1:3])\n'
        '    before = rtsys.get_allocation_stats().alloc\n'
        '    ch.run(t[3:], th[3:], vel[3:], u[3:])\n'
        '    out[i] = [(rtsys.get_allocation_stats().alloc - before) / (len(t) - 3),\n'
        '              ch.compiled]\n'
        'print(json.dumps(out))\n'
    )
    env = dict(os.environ, NUMBA_NRT_STATS='1')
    r = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got['lean'][1] == got['fast'][1] == 1999  # every sample compiled
    assert got['lean'][0] <= 0.05, got
    assert got['fast'][0] >= 10.0, got


def test_lean_settings_name_the_lean_stages():
    st = kernel.FixedStep(*wrap.LEAN_SETTINGS)
    assert st.lean and st.max_step == wrap.LEAN_MAX_STEP
    assert not kernel.FixedStep(*wrap.FIXED_SETTINGS).lean


@pytest.mark.parametrize('path,name', MUSCLES[1:])
def test_the_clearance_bound_never_exceeds_the_gap(path, name):
    # the lean path skips the gap of a free strand while the gap of the last free pose,
    # less clearance_loss, stays >= 0: the loss must bound the true change of the gap
    model = spec(path, name).model('reference')
    surf, prof, drive = (model.surface.kernel_args, model.profile.kernel_args,
                         model.drive.kernel_args)
    rng = np.random.default_rng(11)
    o = model.drive.o
    for _ in range(400):
        a = rng.uniform(0.0, 2.2)
        b = a + rng.normal(scale=0.05)
        ra = contact.straight_of(surf, prof, drive, a, None)
        rb = contact.straight_of(surf, prof, drive, b, None)
        if not (ra[0] and rb[0] and ra[5] > 0.0):  # bounded from a clear strand only
            continue
        loss = contact.clearance_loss(prof, o, ra[8], ra[2], rb[8], rb[2])
        assert rb[5] >= ra[5] - loss - 1e-15, (a, b)
        moved = math.dist(ra[8], rb[8])
        assert moved <= loss <= 2.0 * moved  # and it is not vacuous

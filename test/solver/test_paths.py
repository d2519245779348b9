"""The compiled fast path against the scipy reference path, and the path without numba."""

import dataclasses
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver import constraints, fast, kernel, pose as pose_mod, wrap
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.pose import Model, SolveError
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.tracker import Tracker
from thickwrap_ros.tools import validate as v

THESIS = thesis_config_path()
CASES = [
    (load_muscles(thesis_config_path())[0].model(), 1.5866, 3.4277, 0.0119, 0.389),
    (v.scenario_5_5(), 1.7085, 3.2462, 5.19, 0.0),
    (v.scenario_6_5(), 1.66, 3.38, 6.2, 0.3),
]


@pytest.mark.parametrize('model,sa,sb,s_oa,eps', CASES)
def test_fast_inner_integration_matches_reference(model, sa, sb, s_oa, eps):
    ref = wrap.integrate(model.surface, model.profile, sa, sb, s_oa, eps, wrap.REFERENCE)
    fast = wrap.integrate(model.surface, model.profile, sa, sb, s_oa, eps, wrap.FAST)
    scale = model.profile.l0
    assert fast.s_ob == pytest.approx(ref.s_ob, abs=1e-10 * scale)
    assert fast.kappa_eps == pytest.approx(ref.kappa_eps, abs=1e-9 * scale)
    assert fast.kappa_v == pytest.approx(ref.kappa_v, abs=1e-9)
    assert fast.ds_ob_ds_oa == pytest.approx(ref.ds_ob_ds_oa, rel=1e-9)


def test_fast_and_reference_trackers_agree():
    m = load_muscles(thesis_config_path())[0]
    thetas = np.radians(np.linspace(0, 85, 18))
    a = [Tracker(m.model('fast')).update(t) for t in thetas]
    b = [Tracker(m.model('reference')).update(t) for t in thetas]
    for x, y in zip(a, b):
        assert x.pose.length == pytest.approx(y.pose.length, abs=1e-11)
        assert x.moment_arm == pytest.approx(y.moment_arm, abs=1e-10)
        assert x.pose.residual <= 1e-10 and y.pose.residual <= 1e-10


def test_integrator_choice():
    assert wrap.choose('auto', Ellipse(1, 1)) == ('lean' if kernel.JIT else 'reference')
    assert wrap.choose('lean', Ellipse(1, 1)) == 'lean'
    with pytest.raises(ValueError, match='integrator'):
        wrap.choose('rk45', Ellipse(1, 1))


def test_solve_small_matches_numpy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(4, 4))
        b = rng.normal(size=(4, 2))
        np.testing.assert_allclose(
            kernel.solve_small(A, b), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12
        )
    with pytest.raises(ZeroDivisionError):
        kernel.solve_small(np.zeros((4, 4)), np.ones((4, 1)))


def test_solve4_is_solve_small_on_tuples():
    # the same elimination in the same order: the same numbers, pivots in every position
    rng = np.random.default_rng(4)
    for k in range(40):
        A = rng.normal(size=(4, 4))
        A[:, k % 4] *= 1e-3 if k % 2 else 1e3
        A[k % 4, 2] = A[(k + 1) % 4, 2]  # equal pivot candidates: the first one wins
        b = rng.normal(size=(4, 2))
        x, y = kernel.solve4(tuple(map(tuple, A)), tuple(b[:, 0]), tuple(b[:, 1]))
        assert np.array_equal(np.array([x, y]).T, kernel.solve_small(A, b))
    singular = np.ones((4, 4))
    for A in (np.zeros((4, 4)), singular, np.diag([1.0, 1.0, 1.0, math.nan])):
        with pytest.raises(ZeroDivisionError):
            kernel.solve4(tuple(map(tuple, A)), (1.0,) * 4, (1.0,) * 4)


def test_path_without_numba_works():
    env = dict(os.environ, THICKWRAP_NO_JIT='1')
    code = (
        'import json; from thickwrap_ros.solver import kernel, wrap; '
        'from thickwrap_ros.solver.surface import Ellipse; '
        'print(json.dumps([kernel.JIT, wrap.choose("auto", Ellipse(1, 1))]))'
    )
    r = subprocess.run(
        [sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=120
    )
    assert json.loads(r.stdout) == [False, 'reference']
    r = subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'sweep', '--config', THESIS, '--steps', '4'],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    recs = json.loads(r.stdout)['records']
    ref = Tracker(load_muscles(thesis_config_path())[0].model('fast')).update(recs[2]['theta'])
    assert recs[2]['length'] == pytest.approx(ref.pose.length, abs=1e-11)
    assert all(math.isfinite(x['moment_arm']) for x in recs)


@pytest.mark.skipif(not kernel.JIT, reason='the compiled Newton needs numba')
@pytest.mark.parametrize('offset', [0.0, -0.01, 0.008])
@pytest.mark.parametrize('theta_deg', [-5.0, 10.0, 45.0, 80.0, 95.0])
def test_compiled_newton_matches_python_newton(theta_deg, offset):
    # the thesis deltoid, its insertion on the humeral axis and off it
    base = load_muscles(thesis_config_path())[0].model('fast')
    d = base.drive
    model = dataclasses.replace(base, drive=HumerusDrive(d.o, d.j, d.length_ji, offset))
    assert model.compiled_newton
    theta = math.radians(theta_deg)
    pose = model.solve(theta)
    rng = np.random.default_rng(int(theta_deg) + 10)
    for scale in (0.0, 1e-6, 1e-3, 3e-2):
        guess = pose.z * (1.0 + scale * rng.normal(size=4))
        za, eva, ita = model.newton_compiled(guess, theta)
        zb, evb, itb = model.newton_python(guess, theta)
        assert ita == itb
        np.testing.assert_array_equal(za, zb)
        np.testing.assert_array_equal(eva.G_z, evb.G_z)
        np.testing.assert_array_equal(eva.G_p, evb.G_p)
        assert eva.wrap == evb.wrap and eva.eps == evb.eps and eva.drive_state == evb.drive_state


@pytest.mark.skipif(not kernel.JIT, reason='the compiled Newton needs numba')
def test_compiled_newton_fails_like_python_newton():
    model = load_muscles(thesis_config_path())[0].model('fast')
    pose = model.solve(0.5)
    bad_arc = pose.z + np.array([0.0, 0.0, 7.0, 0.0])  # sigma_B - sigma_A > 2 pi
    far = pose.z + np.array([0.0, 2.0, -2.0, 0.0])  # a start Newton cannot recover from
    for guess, iters in ((bad_arc, None), (far, 3)):
        messages = []
        for newton in (model.newton_compiled, model.newton_python):
            with pytest.raises(SolveError) as err:
                newton(guess, 0.5, max_iter=iters)
            messages.append(str(err.value))
        assert messages[0] == messages[1]


def _status_and_messages(model, guess, theta, profile=None, max_iter=None):
    """Status of the compiled Newton, and what each iteration raises, from one start."""
    prof = profile or model.profile
    settings = (model.tol * prof.l0, max_iter or model.max_iter, wrap.MAX_WRAP_SIGMA,
                pose_mod.MIN_DAMPING)  # fmt: skip
    status = fast.newton(model.surface, prof, model.drive, theta, guess, settings).status
    messages = []
    for newton in (model.newton_compiled, model.newton_python):
        with pytest.raises(SolveError) as err:
            newton(guess, theta, profile, max_iter)
        messages.append(str(err.value))
    return status, messages


@pytest.mark.skipif(not kernel.JIT, reason='the compiled Newton needs numba')
def test_compiled_and_python_newton_both_find_a_singular_jacobian():
    # The thin string (profile scaled to b = 0) with O on the x axis, started at sigma_A = 0:
    # there x_Q = (a1, 0), e_t = (0, 1) and e_C = e_t, so d_c = (x_Q - O) . e_C = 0 exactly,
    # and the row dg2A/dz = (tan a - a_s d_c, -|x_Q'| sin a + phi' d_c, 0, b_eps - a_eps d_c)
    # of Eq. (6.34) is zero: G_z is singular at the start.
    base = load_muscles(thesis_config_path())[0].model('fast')
    a1 = base.surface.a1
    drive = dataclasses.replace(base.drive, o=(2.0 * a1, 0.0))
    model = Model(base.surface, base.profile, drive, integrator='fast')
    assert model.compiled_newton
    thin = base.profile.scaled(0.0)
    guess = np.array([a1, 0.0, 0.5, 0.0])  # s_OA = |x_Q(0) - O|
    ev = constraints.evaluate(model.surface, thin, drive, guess, 0.5, 'fast')
    assert np.all(ev.G_z[1] == 0.0) and max(abs(ev.g)) > model.tol * thin.l0
    status, messages = _status_and_messages(model, guess, 0.5, profile=thin)
    assert status == fast.NEWTON_SINGULAR
    assert messages == ['singular constraint Jacobian'] * 2


@pytest.mark.skipif(not kernel.JIT, reason='the compiled Newton needs numba')
@pytest.mark.parametrize('max_iter', [1, 2])
def test_compiled_and_python_newton_both_stop_at_the_iteration_cap(max_iter):
    # Newton converges quadratically: from 1e-3 off, max|g| ~ 1e-4 l0 falls to about 1e-8 l0
    # after one step and 1e-16 l0 after two, so a cap of 1 stops it short of NEWTON_TOL;
    # from 3e-2 off (three or four steps needed) a cap of 2 does too.
    model = load_muscles(thesis_config_path())[0].model('fast')
    theta = 0.5
    pose = model.solve(theta)
    rng = np.random.default_rng(7)
    guess = pose.z * (1.0 + (1e-3 if max_iter == 1 else 3e-2) * rng.normal(size=4))
    assert model.newton_python(guess, theta)[2] > max_iter  # converges without the cap
    status, messages = _status_and_messages(model, guess, theta, max_iter=max_iter)
    assert status == fast.NEWTON_NOT_CONVERGED
    assert messages[0] == messages[1]
    assert messages[0].startswith('Newton did not converge')
    assert messages[0].endswith(f'after {max_iter} iterations')

"""The compiled fast path against the scipy reference path, and the path without numba."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from thickwrap_ros import validation as v
from thickwrap_ros.config import load_muscles
from thickwrap_ros.solver import kernel, wrap
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.tracker import Tracker

CASES = [
    (load_muscles()[0].model(), 1.5866, 3.4277, 0.0119, 0.389),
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
    m = load_muscles()[0]
    thetas = np.radians(np.linspace(0, 85, 18))
    a = [Tracker(m.model('fast')).update(t) for t in thetas]
    b = [Tracker(m.model('reference')).update(t) for t in thetas]
    for x, y in zip(a, b):
        assert x.pose.length == pytest.approx(y.pose.length, abs=1e-11)
        assert x.moment_arm == pytest.approx(y.moment_arm, abs=1e-10)
        assert x.pose.residual <= 1e-10 and y.pose.residual <= 1e-10


def test_integrator_choice():
    assert wrap.choose('auto', Ellipse(1, 1)) == ('fast' if kernel.JIT else 'reference')
    with pytest.raises(ValueError, match='integrator'):
        wrap.choose('rk45', Ellipse(1, 1))


def test_solve_small_matches_numpy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(4, 4))
        b = rng.normal(size=(4, 2))
        np.testing.assert_allclose(kernel.solve_small(A, b), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
    with pytest.raises(ZeroDivisionError):
        kernel.solve_small(np.zeros((4, 4)), np.ones((4, 1)))


def test_path_without_numba_works():
    env = dict(os.environ, THICKWRAP_NO_JIT='1')
    code = ('import json; from thickwrap_ros.solver import kernel, wrap; '
            'from thickwrap_ros.solver.surface import Ellipse; '
            'print(json.dumps([kernel.JIT, wrap.choose("auto", Ellipse(1, 1))]))')
    r = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=120)
    assert json.loads(r.stdout) == [False, 'reference']
    r = subprocess.run([sys.executable, '-m', 'thickwrap_ros', 'sweep', '--steps', '4'], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    recs = json.loads(r.stdout)['records']
    ref = Tracker(load_muscles()[0].model('fast')).update(recs[2]['theta'])
    assert recs[2]['length'] == pytest.approx(ref.pose.length, abs=1e-11)
    assert all(math.isfinite(x['moment_arm']) for x in recs)

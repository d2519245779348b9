"""
The per-sample pipeline against its golden outputs (``test/data/golden``, see its README).

A sweep through the channel and a 60 s trajectory through ``process`` for both presets,
across lift-off and touchdown, with bad input, a repeated stamp and a stream restart:
every number within 1e-12 of the column's largest value, the status exact.
"""

import dataclasses
import math
import os

import numpy as np
import pytest

from thickwrap_ros import analysis, model_file
from thickwrap_ros.config import default_config_path, load_model, thesis_config_path
from thickwrap_ros.solver.channel import Reading

GOLDEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data', 'golden')
NUMERIC = [f.name for f in dataclasses.fields(Reading) if f.type in ('float', float)]
EXACT = ('status', 'in_contact', 'restarted')


def presets():
    wide = dict(model_file.flat(load_model(thesis_config_path())), **{'joint.max_angle': 3.1})
    return {
        'thesis': (thesis_config_path(), model_file.from_flat(wide)),
        'shoulder': (default_config_path(), load_model(default_config_path())),
    }


CASES = [(p, m.name) for p, (_, mf) in presets().items() for m in mf.muscles]


def assert_columns_match(got: dict, want, names):
    for name in names:
        a, b = np.asarray(got[name]), want[name]
        if name in EXACT or a.dtype == bool:
            assert np.array_equal(a.astype(float), b.astype(float)), name
            continue
        assert np.array_equal(np.isnan(a), np.isnan(b)), name  # the inputs hold NaN
        a, b = a[~np.isnan(b)], b[~np.isnan(b)]
        scale = max(float(np.max(np.abs(b))), 1e-300) if len(b) else 1.0
        err = float(np.max(np.abs(a - b))) if len(b) else 0.0
        assert err <= 1e-12 * scale, f'{name}: {err:.3g} against scale {scale:.3g}'


@pytest.mark.parametrize('preset, muscle', CASES)
def test_channel_sweep_matches_the_golden_outputs(preset, muscle):
    want = np.load(os.path.join(GOLDEN, f'sweep_{preset}_{muscle}.npz'))
    ch = presets()[preset][1].muscle(muscle).channel()
    n = len(want['input_t'])
    got = {k: np.zeros(n) for k in NUMERIC + list(EXACT) + ['s_oa', 'sigma_a', 'sigma_b', 's_ob']}
    for k in range(n):
        r = ch.step(want['input_t'][k], want['input_theta'][k], want['input_velocity'][k],
                    want['input_excitation'][k])
        for f in NUMERIC:
            got[f][k] = getattr(r, f)
        got['status'][k], got['in_contact'][k], got['restarted'][k] = (
            int(r.status), r.in_contact, r.restarted)
        if r.sample is not None:
            p = r.sample.pose
            got['s_oa'][k], got['sigma_a'][k] = p.s_oa, p.sigma_a
            got['sigma_b'][k], got['s_ob'][k] = p.sigma_b, p.s_ob
    assert set(np.unique(want['in_contact'])) == {0.0, 1.0} or muscle == 'supraspinatus'
    assert_columns_match(got, want, list(got))


@pytest.mark.parametrize('batch', [None, False], ids=['compiled', 'channel'])
@pytest.mark.parametrize('preset, muscle', CASES)
def test_process_matches_the_golden_outputs(preset, muscle, batch):
    want = np.load(os.path.join(GOLDEN, f'process_{preset}_{muscle}.npz'))
    path, mf = presets()[preset]
    st = dataclasses.replace(analysis.settings(path), muscles=mf.muscles)
    arrays = {k[len('given_'):]: want[k] for k in want.files if k.startswith('given_')}
    _, _, results = analysis.analyse(arrays, st, batch=batch)
    got = next(r for r in results if r.name == muscle).columns
    names = [k for k in want.files
             if not k.startswith('given_') and k not in ('compiled', 'status_message')]
    assert_columns_match(got, want, names)
    assert [str(x) for x in got['status_message']] == list(want['status_message'])
    assert math.isfinite(float(np.sum(got['length'])))

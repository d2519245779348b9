"""
``process`` on a bag with EMG: the EMG-driven muscles get the node's chain at their stamps.

The reference is the solver's causal chain over each whole channel (``emg.process_offline``),
read at the EMG sample of each JointState's stamp (JointState k at 1 ms is EMG sample 2 k),
and the Hill force of that activation.
"""

import math
import os

import numpy as np
import pytest
from support import BagWriter, CONFIG, JOINT, ROOT

from thickwrap_ros.model import motion
from thickwrap_ros.model.presets import load_model
from thickwrap_ros.offline import bag, process as analysis
from thickwrap_ros.solver import emg
from thickwrap_ros.solver.muscle import muscle_force

DATA = os.path.join(ROOT, 'test', 'data', 'emg', 'analogs_excerpt.csv')
T0 = 1_700_000_000 * 10**9
N = 4000  # EMG samples (2 s at 2 kHz)


def config(tmp_path, model='lloyd_besier'):
    """Write the shoulder preset with middle_deltoid driven by EMG1."""
    text = open(os.path.join(CONFIG, 'shoulder.yaml'), encoding='utf-8').read()
    text = text.replace('    middle_deltoid:\n', '    middle_deltoid:\n'
                        f'      activation_model: {model}\n      emg_channel: EMG1\n'
                        '      emg_calibration_s: 0.5\n', 1)
    path = tmp_path / 'emg.yaml'
    path.write_text(text)
    return str(path)


def record(tmp_path, x, names, with_emg=True):
    t = np.arange(N // 2) * 1e-3
    th, vel, _ = motion.abduction(t, 0.0, math.radians(80.0), 0.5)
    path = str(tmp_path / 'bag')
    with BagWriter(path) as bw:
        for k in range(N // 2):
            if with_emg and k % 10 == 0:
                b = k // 10
                bw.emg(T0 + k * 10**6, names, 2000.0, 20 * b, x[20 * b:20 * b + 20])
            bw.joint_state(T0 + k * 10**6, [JOINT], [th[k]], [vel[k]])
    return path


@pytest.mark.parametrize('model', ['lloyd_besier', 'first_order'])
def test_process_runs_the_emg_of_a_bag_through_the_chain(tmp_path, model):
    with open(DATA, encoding='utf-8') as fh:
        names = fh.read().splitlines()[3].split(',')
    x = np.loadtxt(DATA, delimiter=',', skiprows=5)[:N]
    cfg = config(tmp_path, model)
    tables = analysis.process(record(tmp_path, x, names), config=cfg)
    m = load_model(cfg).muscle('middle_deltoid')
    s = m.emg.settings(2000.0)
    ref = emg.process_offline(x[:, 0], s, zero_lag=False)
    delayed = np.concatenate((np.zeros(s.delay_samples), ref.excitation))[:N]
    col = {n: tables['middle_deltoid'].column(n).to_numpy(zero_copy_only=False)
           for n in tables['middle_deltoid'].column_names}
    k = (col['stamp_ns'] - T0) // 10**6
    assert np.all(col['status'] == 0) and len(k) == N // 2
    np.testing.assert_array_equal(col['excitation'], delayed[2 * k])
    assert np.all(np.isfinite(col['activation']))
    assert 0.0 <= col['activation'].min() and col['activation'].max() <= 1.0
    if model == 'lloyd_besier':
        np.testing.assert_array_equal(col['activation'], ref.activation[2 * k])
    else:  # the first-order dynamics of the delayed excitation
        assert np.max(np.abs(col['activation'] - ref.activation[2 * k])) > 1e-3
    for i in range(0, len(k), 97):
        f = muscle_force(col['activation'][i], col['length'][i], col['length_rate'][i], m.hill)
        assert col['force'][i] == pytest.approx(f.force, rel=1e-12, abs=1e-12)
    # the other muscle is driven by its excitation topic, absent here: zero
    assert np.all(tables['supraspinatus'].column('excitation').to_numpy() == 0.0)


def test_without_the_emg_topic_the_muscle_is_named_at_zero_excitation(tmp_path):
    with open(DATA, encoding='utf-8') as fh:
        names = fh.read().splitlines()[3].split(',')
    x = np.loadtxt(DATA, delimiter=',', skiprows=5)[:N]
    cfg = config(tmp_path)
    st = analysis.settings(cfg)
    rec = bag.read(record(tmp_path, x, names, with_emg=False), st.joint_name,
                   [m.name for m in st.muscles], emg_muscles=['middle_deltoid'],
                   emg_source=st.emg)
    assert rec.excitation_missing['middle_deltoid'] == (
        '/emg', 'no topic /emg in the recording (its EMG)')
    assert not rec.emg and np.all(rec.excitation['middle_deltoid'] == 0.0)


def test_the_emg_definition_is_the_interface_packages():
    path = os.path.join(ROOT, 'msg_defs', 'thickwrap_msgs', 'msg', 'EMG.msg')
    fields = []
    for line in open(path, encoding='utf-8'):
        line = line.split('#')[0].strip()
        if line:
            fields.append(' '.join(line.split()))
    assert '\n'.join(fields) + '\n' == bag.EMG_DEFINITION


def test_the_process_command_reviews_the_emg(tmp_path, cli):
    from thickwrap_ros.review.reader import read_rrd

    with open(DATA, encoding='utf-8') as fh:
        names = fh.read().splitlines()[3].split(',')
    x = np.loadtxt(DATA, delimiter=',', skiprows=5)[:N]
    out = tmp_path / 'out'
    r = cli('process', record(tmp_path, x, names), '--config', config(tmp_path), '--out', out,
            '--no-plots')
    assert r.returncode == 0, r.stderr
    assert 'EMG from /emg: 200 messages, causal chain (as live)' in r.stderr
    rec = read_rrd(out / 'review.rrd')
    stamps, raw = rec.series['emg/raw/middle_deltoid']
    np.testing.assert_array_equal(raw, x[:, 0])
    np.testing.assert_allclose(stamps, T0 * 1e-9 + np.arange(N) / 2000.0, rtol=0, atol=1e-6)
    _, act = rec.series['emg/activation/middle_deltoid']
    assert np.all(np.isfinite(act)) and 0.0 <= act.min() and act.max() <= 1.0
    assert 'EMG activation [0..1]' in rec.views

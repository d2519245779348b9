"""
``python -m thickwrap_ros emg``: a CSV of raw EMG in, excitation, activation and figures out.

The references are computed here: the live chain (``EMGChannels``) fed in chunks of 20 as
a subscriber feeds it, scipy's sosfiltfilt for the zero-lag envelope, and the recursion of
Lloyd & Besier written out in the test.
"""

import csv
import json
import math
import os

import numpy as np
import pytest
from scipy import signal

from support import ROOT
from thickwrap_ros.solver import emg

DATA = os.path.join(ROOT, 'test', 'data', 'emg', 'analogs_excerpt.csv')
RATE = 2000.0


def excerpt():
    """Return the channel names and samples of the vendored pyomeca recording, NOTICE beside it."""
    with open(DATA, encoding='utf-8') as fh:
        lines = fh.read().splitlines()
    assert lines[1] == '2000'
    names = lines[3].split(',')
    return names, np.loadtxt(DATA, delimiter=',', skiprows=5)


def write_input(path, names, x, t=None):
    with open(path, 'w', encoding='utf-8', newline='') as fh:
        fh.write('# raw EMG [V]\n')
        w = csv.writer(fh)
        w.writerow((['time'] if t is not None else []) + list(names))
        for k in range(len(x)):
            time = [repr(float(t[k]))] if t is not None else []
            w.writerow(time + [repr(float(v)) for v in x[k]])


def read_table(path):
    with open(path, encoding='utf-8') as fh:
        header = fh.readline().strip().split(',')
    return header, np.loadtxt(path, delimiter=',', skiprows=1)


def live(x, settings, mvc=None, chunk=20):
    chain = emg.EMGChannels(settings, x.shape[1], mvc=mvc)
    parts = [chain.process(x[i:i + chunk], first_index=i) for i in range(0, len(x), chunk)]
    return emg.EMGOutput(*(np.concatenate([p[k] for p in parts]) for k in range(4)), 0)


def test_the_real_recording_gives_the_live_chain_without_nan_in_zero_one(tmp_path, cli):
    names, x = excerpt()
    src = tmp_path / 'emg.csv'
    write_input(src, names, x)
    out = tmp_path / 'out'
    r = cli('emg', src, '--rate', RATE, '--calibration-s', 1.0, '--out', out)
    assert r.returncode == 0, r.stderr
    settings = emg.EMGSettings(rate_hz=RATE, calibration_s=1.0)
    ref = live(x, settings)
    scale = np.abs(x).max()
    for what, expected in (('excitation', ref.excitation), ('activation', ref.activation)):
        header, table = read_table(out / f'{what}.csv')
        assert header == ['time'] + names
        assert np.all(np.isfinite(table))
        np.testing.assert_allclose(table[:, 0], np.arange(len(x)) / RATE, rtol=0, atol=1e-12)
        values = table[:, 1:]
        assert values.min() >= 0.0 and values.max() <= 1.0
        # the causal running maximum, as live: equal to 1e-12 of the record's max |x|
        assert np.max(np.abs(values - expected)) <= 1e-12 * max(1.0, scale)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['filtering'] == 'causal'
    for n in names:
        c = summary['channels'][n]
        assert c['normalisation'] == 'running maximum' and c['dropped'] == 0
        assert c['excitation_max'] == 1.0  # the running maximum's own peak
        assert os.path.getsize(out / f'emg_{n}.png') > 1000
    print(r.stderr)


def test_mvc_file_and_zero_lag_against_scipy(tmp_path, cli):
    names, x = excerpt()
    x = x[:4000]
    t = np.arange(len(x)) / RATE
    src = tmp_path / 'emg.csv'
    write_input(src, names, x, t)  # the rate from the time column
    mvc = {names[0]: 2e-5, names[2]: 1e-5}
    (tmp_path / 'mvc.csv').write_text(
        'channel,mvc\n' + ''.join(f'{k},{v}\n' for k, v in mvc.items()))
    out = tmp_path / 'out'
    r = cli('emg', src, '--mvc', tmp_path / 'mvc.csv', '--zero-lag', '--no-plots',
            '--calibration-s', 0.5, '--delay', 0.0, '--out', out)
    assert r.returncode == 0, r.stderr
    _, exc = read_table(out / 'excitation.csv')
    _, act = read_table(out / 'activation.csv')
    pre = signal.butter(4, 30.0, 'highpass', fs=RATE, output='sos')
    post = signal.butter(4, 6.0, 'lowpass', fs=RATE, output='sos')
    c = [-math.exp(-1 / (RATE * tau)) for tau in (0.015, 0.060)]
    b1, b2 = c[0] + c[1], c[0] * c[1]
    for j, n in enumerate(names):
        env = signal.sosfiltfilt(post, np.abs(signal.sosfiltfilt(pre, x[:, j])))
        if n in mvc:
            e = np.clip(env / mvc[n], 0.0, 1.0)
            np.testing.assert_allclose(exc[:, j + 1], e, rtol=0, atol=1e-9)
        else:  # the running maximum after the calibration window, causal
            top = np.maximum.accumulate(env)
            e = np.where(np.arange(len(env)) >= 0.5 * RATE, env / top, 0.0)
            np.testing.assert_allclose(exc[:, j + 1], e, rtol=0, atol=1e-9)
        # u_k = alpha e_{k-1} - b1 u_{k-1} - b2 u_{k-2} (one sample of lead compensation)
        u = np.zeros(len(e))
        for k in range(len(e)):
            u[k] = ((1 + b1 + b2) * (e[k - 1] if k else 0.0)
                    - b1 * (u[k - 1] if k else 0.0) - b2 * (u[k - 2] if k > 1 else 0.0))
        a = np.expm1(-u) / math.expm1(-1.0)
        np.testing.assert_allclose(act[:, j + 1], a, rtol=0, atol=1e-9)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['filtering'] == 'zero-lag' and summary['rate_hz'] == pytest.approx(RATE)
    assert [summary['channels'][n]['normalisation'] for n in names] == [
        'mvc', 'running maximum', 'mvc']


def test_missing_samples_are_dropped_and_counted(tmp_path, cli):
    names, x = excerpt()
    x = x[:2000].copy()
    src = tmp_path / 'emg.csv'
    write_input(src, names, x)
    text = src.read_text().splitlines()
    cells = text[101].split(',')
    cells[1] = ''  # a sample the amplifier did not deliver
    text[101] = ','.join(cells)
    src.write_text('\n'.join(text) + '\n')
    r = cli('emg', src, '--rate', RATE, '--no-plots', '--out', tmp_path / 'out')
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert [summary['channels'][n]['dropped'] for n in names] == [0, 1, 0]
    _, exc = read_table(tmp_path / 'out' / 'excitation.csv')
    assert np.all(np.isfinite(exc))


@pytest.mark.parametrize('args, files, message', [
    ((), {}, 'give the sample rate with --rate'),
    (('--rate', 2000, '--mvc', 'mvc.csv'), {'mvc.csv': 'channel,mvc\nA,0\n'},
     "mvc of A = '0' must be a number > 0"),
    (('--rate', 2000, '--mvc', 'mvc.csv'), {'mvc.csv': 'channel,mvc\nZ,1\n'},
     "channel 'Z' is not a column of the input"),
    (('--rate', 2000, '--low-pass', 950), {}, 'emg_low_pass_hz = 950 Hz is at or above 0.45'),
    (('--rate', 2000, '--shape', 0.5), {}, 'emg_shape_factor = 0.5 is outside (-3, 0]'),
])
def test_bad_input_is_refused_naming_the_field(tmp_path, cli, args, files, message):
    x = np.random.default_rng(0).standard_normal((400, 2)) * 1e-5
    write_input(tmp_path / 'emg.csv', ['A', 'B'], x)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    args = [tmp_path / a if a in files else a for a in args]
    r = cli('emg', tmp_path / 'emg.csv', *args, '--out', tmp_path / 'out')
    assert r.returncode == 2, r.stderr
    assert message in r.stderr


def test_text_in_a_sample_cell_is_refused_naming_line_and_column(tmp_path, cli):
    (tmp_path / 'emg.csv').write_text('A,B\n1e-5,2e-5\nnan,\nnp.float64(3e-5),1e-5\n')
    r = cli('emg', tmp_path / 'emg.csv', '--rate', 2000, '--out', tmp_path / 'out')
    assert r.returncode == 2, r.stderr
    assert "line 4, column 'A': 'np.float64(3e-5)' is not a number" in r.stderr, r.stderr
    assert not (tmp_path / 'out').exists()


def test_uneven_times_are_refused(tmp_path, cli):
    t = np.arange(100) / 1000.0
    t[50:] += 0.005
    write_input(tmp_path / 'emg.csv', ['A'], np.zeros((100, 1)), t)
    r = cli('emg', tmp_path / 'emg.csv', '--out', tmp_path / 'out')
    assert r.returncode == 2 and 'time is not evenly spaced' in r.stderr, r.stderr

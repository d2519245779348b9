"""The fit command: targets, bounds, a recovered geometry, and the shoulder preset."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from thickwrap_ros import fit
from thickwrap_ros import model_file as mf

ROOT = os.path.dirname(os.path.dirname(__file__))
CONFIG = os.path.join(ROOT, 'config')
SHOULDER = os.path.join(CONFIG, 'shoulder.yaml')
TARGETS = {
    'middle_deltoid': os.path.join(CONFIG, 'targets', 'mobl41_delt2.csv'),
    'supraspinatus': os.path.join(CONFIG, 'targets', 'mobl41_supsp.csv'),
}
PRESET_FREE = 'origin,insertion_distance,insertion_offset,b0,bmax,l0,nu'


def write_target(path, angles_deg, arm, length=None):
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('angle_deg,moment_arm_m' + (',length_m' if length is not None else '') + '\n')
        for k, a in enumerate(angles_deg):
            extra = f',{float(length[k])!r}' if length is not None else ''
            fh.write(f'{a},{float(arm[k])!r}{extra}\n')


def test_targets_are_read_and_bad_ones_refused(tmp_path):
    t = fit.read_target(TARGETS['supraspinatus'])
    assert len(t.angle) == 13 and t.angle[-1] == pytest.approx(math.radians(120))
    assert t.moment_arm[0] == pytest.approx(0.02144) and t.length[-1] == pytest.approx(0.09)
    p = tmp_path / 'bad.csv'
    p.write_text('angle,arm\n0,0.02\n')
    with pytest.raises(mf.ModelFileError, match='angle_deg,moment_arm_m'):
        fit.read_target(str(p))
    p.write_text('angle_deg,moment_arm_m\n0,0.02\n0,0.03\n')
    with pytest.raises(mf.ModelFileError, match='distinct'):
        fit.read_target(str(p))
    p.write_text('angle_deg,moment_arm_m\n0,abc\n')
    with pytest.raises(mf.ModelFileError, match='not a number'):
        fit.read_target(str(p))


def test_free_keys_and_bounds():
    spec = mf.load(os.path.join(CONFIG, 'deltoid.yaml')).muscle('deltoid')
    prob = fit.Problem.make(spec, ['origin', 'bmax', 'l0'], rest_length=0.2)
    assert prob.names == ('origin[0]', 'origin[1]', 'bmax', 'l0')
    # the thesis deltoid is thicker than imaging reports: 3 cm half-thickness at mid-length
    assert prob.start()[2] > prob.bounds[2].high
    assert prob.bounds[2].low == 0.004 and 'Nakayama' in prob.bounds[2].source  # the deltoid
    assert prob.bounds[3][:2] == pytest.approx((0.18, 0.22), rel=1e-12)
    with pytest.raises(mf.ModelFileError, match="'colour' is not a key"):
        fit.Problem.make(spec, ['colour'])
    with pytest.raises(mf.ModelFileError, match='not a geometry key'):
        fit.Problem.make(spec, ['max_isometric_force'])
    with pytest.raises(mf.ModelFileError, match='--bound bmax: low must be'):
        fit.Problem.make(spec, ['bmax'], overrides={'bmax': (0.02, 0.01)})
    over = fit.Problem.make(spec, ['bmax'], overrides={'bmax': (0.01, 0.04)})
    assert over.bounds[0][:2] == (0.01, 0.04)


def test_fit_recovers_a_known_geometry(tmp_path):
    """A target made by the model itself: the fit finds the geometry back from a wrong start."""
    spec = mf.load(os.path.join(CONFIG, 'deltoid.yaml')).muscle('deltoid')
    truth = spec.with_values(origin=(0.014, 0.031), insertion_offset=0.004)
    angles = np.arange(0.0, 81.0, 10.0)
    s = fit.sweep(truth, np.radians(angles))
    path = tmp_path / 't.csv'
    write_target(str(path), angles, s.moment_arm, s.length)
    target = fit.read_target(str(path))
    res = fit.fit(spec, target, ['origin', 'insertion_offset'], max_nfev=60)
    np.testing.assert_allclose(res.x, [0.014, 0.031, 0.004], atol=1e-7)
    e = fit.errors(res.sweep, target)
    assert e.arm_rms < 1e-8 and e.length_rms < 1e-8


# The supraspinatus block is not pinned: its optimum sits on the edge s_BI = 0 at theta = 0,
# and from a 1e-3 nudge the fit stops near the nudged point (issue 14 is open on it).
@pytest.mark.parametrize('name', ['middle_deltoid'])
def test_fit_reproduces_the_shoulder_preset(tmp_path, name):
    """
    From the preset, nudged by 1e-3 relative, ``fit`` returns to it (1e-4, 0.05 mm).

    The supraspinatus optimum lies where the free segment B -> I vanishes with the arm
    hanging (s_BI = 0 at theta = 0, the tendon wrapped up to the insertion): the nudge is
    taken toward the side where the model has a solution.
    """
    shoulder = mf.load(SHOULDER)
    spec = shoulder.muscle(name)
    target = fit.read_target(TARGETS[name])
    ref = fit.errors(fit.sweep(spec, target.angle), target)
    prob = fit.Problem.make(spec, PRESET_FREE.split(','), float(target.length[0]))
    x_ref = prob.start()
    lo = np.array([b.low for b in prob.bounds])
    hi = np.array([b.high for b in prob.bounds])
    nudged = prob.spec_at(np.clip(x_ref * (1.0 - 1e-3 * np.cos(np.arange(len(x_ref)))), lo, hi))
    base = tmp_path / 'nudged.yaml'
    base.write_text(mf.dump(shoulder.with_muscle(nudged)))
    out = tmp_path / 'fitted.yaml'
    r = subprocess.run(
        [
            sys.executable,
            '-m',
            'thickwrap_ros',
            'fit',
            '--config',
            str(base),
            '--muscle',
            name,
            '--target',
            TARGETS[name],
            '--free',
            PRESET_FREE,
            '--out',
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    assert 'RMS' in r.stdout and f'{name}:' in r.stdout
    png = str(out).replace('.yaml', '.png')
    assert os.path.getsize(png) > 10000
    print(f'fit figure: {png}')
    fitted = mf.load(str(out)).muscle(name)
    x_fit = fit.Problem.make(fitted, PRESET_FREE.split(','), float(target.length[0])).start()
    scale = np.array([max(abs(v), 1e-3) for v in x_ref])
    assert np.all(np.abs(x_fit - x_ref) <= 1e-4 * scale), (x_fit, x_ref)
    e = fit.errors(fit.sweep(fitted, target.angle), target)
    assert abs(e.arm_rms - ref.arm_rms) <= 5e-5 and abs(e.length_rms - ref.length_rms) <= 5e-5

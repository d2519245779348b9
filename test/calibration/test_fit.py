"""The fit command: targets, bounds, a recovered geometry, and the shoulder preset."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from support import CONFIG, ROOT
from thickwrap_ros.calibration import fit, problem, report
from thickwrap_ros.calibration.targets import read_target
from thickwrap_ros.model import model_file as mf

SHOULDER = os.path.join(CONFIG, 'shoulder.yaml')
TARGETS = {
    'middle_deltoid': os.path.join(CONFIG, 'targets', 'mobl41_delt2.csv'),
    'supraspinatus': os.path.join(CONFIG, 'targets', 'mobl41_supsp.csv'),
}
PRESET_FREE = (
    'joint.centre,humeral_head.a1,humeral_head.a2,'
    'origin,insertion_distance,insertion_offset,b0,bmax,l0,nu'
)


def write_target(path, angles_deg, arm, length=None):
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('angle_deg,moment_arm_m' + (',length_m' if length is not None else '') + '\n')
        for k, a in enumerate(angles_deg):
            extra = f',{float(length[k])!r}' if length is not None else ''
            fh.write(f'{a},{float(arm[k])!r}{extra}\n')


def test_targets_are_read_and_bad_ones_refused(tmp_path):
    t = read_target(TARGETS['supraspinatus'])
    assert len(t.angle) == 13 and t.angle[-1] == pytest.approx(math.radians(120))
    assert t.moment_arm[0] == pytest.approx(0.02144) and t.length[-1] == pytest.approx(0.09)
    p = tmp_path / 'bad.csv'
    p.write_text('angle,arm\n0,0.02\n')
    with pytest.raises(mf.ModelFileError, match='angle_deg,moment_arm_m'):
        read_target(str(p))
    p.write_text('angle_deg,moment_arm_m\n0,0.02\n0,0.03\n')
    with pytest.raises(mf.ModelFileError, match='distinct'):
        read_target(str(p))
    p.write_text('angle_deg,moment_arm_m\n0,abc\n')
    with pytest.raises(mf.ModelFileError, match='not a number'):
        read_target(str(p))


def test_free_keys_and_bounds():
    spec = mf.load(os.path.join(CONFIG, 'deltoid.yaml')).muscle('deltoid')
    prob = problem.Problem.make(
        mf.ModelFile(spec.joint, (spec.surface,), (spec,)), ['deltoid'], ['origin', 'bmax', 'l0'],
        {'deltoid': 0.2},
    )
    assert prob.names == ('deltoid.origin[0]', 'deltoid.origin[1]', 'deltoid.bmax', 'deltoid.l0')
    # the thesis deltoid is thicker than imaging reports: 3 cm half-thickness at mid-length
    assert prob.start()[2] > prob.bounds[2].high
    assert prob.bounds[2].low == 0.004 and 'Nakayama' in prob.bounds[2].source  # the deltoid
    assert prob.bounds[3][:2] == pytest.approx((0.18, 0.22), rel=1e-12)
    one = mf.ModelFile(spec.joint, (spec.surface,), (spec,))
    with pytest.raises(mf.ModelFileError, match="'colour' is not a key"):
        problem.Problem.make(one, ['deltoid'], ['colour'])
    with pytest.raises(mf.ModelFileError, match='not a geometry key'):
        problem.Problem.make(one, ['deltoid'], ['max_isometric_force'])
    with pytest.raises(mf.ModelFileError, match='--bound bmax: low must be'):
        problem.Problem.make(one, ['deltoid'], ['bmax'], overrides={'bmax': (0.02, 0.01)})
    over = problem.Problem.make(one, ['deltoid'], ['bmax'], overrides={'bmax': (0.01, 0.04)})
    assert over.bounds[0][:2] == (0.01, 0.04)


def test_shared_keys_are_one_parameter_for_every_muscle():
    shoulder = mf.load(SHOULDER)
    names = ('middle_deltoid', 'supraspinatus')
    prob = problem.Problem.make(shoulder, names, PRESET_FREE.split(','))
    assert prob.names.count('humeral_head.a1') == 1 and prob.names.count('joint.centre[0]') == 1
    assert 'middle_deltoid.origin[1]' in prob.names and 'supraspinatus.nu' in prob.names
    x = prob.start()
    x[prob.names.index('humeral_head.a1')] += 1e-3
    x[prob.names.index('joint.centre[1]')] -= 2e-3
    x[prob.names.index('supraspinatus.bmax')] -= 1e-3
    moved = prob.model_at(x)
    for n in names:  # the shared head and J reach both muscles; bmax only its own
        m = moved.muscle(n)
        assert m.surface.a1 == pytest.approx(shoulder.surfaces[0].a1 + 1e-3, abs=1e-15)
        assert m.joint.centre[1] == pytest.approx(shoulder.joint.centre[1] - 2e-3, abs=1e-15)
    assert moved.muscle('middle_deltoid').block()['bmax'] == (
        shoulder.muscle('middle_deltoid').block()['bmax']
    )
    np.testing.assert_allclose(prob.values_of(moved), x, rtol=0, atol=1e-15)
    only = problem.Problem.make(shoulder, names, ['supraspinatus.origin'])
    assert only.names == ('supraspinatus.origin[0]', 'supraspinatus.origin[1]')
    with pytest.raises(mf.ModelFileError, match='not a fitted muscle'):
        problem.Problem.make(shoulder, ['supraspinatus'], ['middle_deltoid.origin'])
    with pytest.raises(mf.ModelFileError, match='joint.min_angle cannot be fitted'):
        problem.Problem.make(shoulder, names, ['joint.min_angle'])
    with pytest.raises(mf.ModelFileError, match='has the fields a1, a2'):
        problem.Problem.make(shoulder, names, ['humeral_head.radius'])


def test_muscles_and_targets_pair_up():
    shoulder = mf.load(SHOULDER)
    both = [TARGETS['middle_deltoid'], TARGETS['supraspinatus']]
    got = fit._targets(shoulder, ['all'], both)
    assert list(got) == ['middle_deltoid', 'supraspinatus']
    assert got['supraspinatus'].moment_arm[-1] == pytest.approx(-0.00329)
    with pytest.raises(mf.ModelFileError, match='1 given for 2 muscles'):
        fit._targets(shoulder, ['all'], both[:1])
    with pytest.raises(mf.ModelFileError, match='twice'):
        fit._targets(shoulder, ['supraspinatus', 'supraspinatus'], both)
    with pytest.raises(mf.ModelFileError, match='no muscle named'):
        fit._targets(shoulder, ['teres_minor'], both[:1])


def test_fit_recovers_a_known_geometry(tmp_path):
    """A target made by the model itself: the fit finds the geometry back from a wrong start."""
    spec = mf.load(os.path.join(CONFIG, 'deltoid.yaml')).muscle('deltoid')
    truth = spec.with_values(origin=(0.014, 0.031), insertion_offset=0.004)
    angles = np.arange(0.0, 81.0, 10.0)
    s = problem.sweep(truth, np.radians(angles))
    path = tmp_path / 't.csv'
    write_target(str(path), angles, s.moment_arm, s.length)
    target = read_target(str(path))
    res = problem.fit(spec, target, ['origin', 'insertion_offset'], max_nfev=60)
    np.testing.assert_allclose(res.x, [0.014, 0.031, 0.004], atol=1e-7)
    e = report.errors(res.sweep, target)
    assert e.arm_rms < 1e-8 and e.length_rms < 1e-8


def test_joint_fit_recovers_a_shared_head(tmp_path):
    """
    Targets made by the model for both muscles over one head: the joint fit finds it back.

    The head's a2 and J's height move both muscles, so neither target alone is needed to
    pin them, but each muscle's residuals pull on them; from a wrong start the stacked fit
    returns to the head and J that made the tables.
    """
    shoulder = mf.load(SHOULDER)
    names = ('middle_deltoid', 'supraspinatus')
    free = ['humeral_head.a2', 'joint.centre', 'supraspinatus.insertion_offset']
    prob = problem.Problem.make(shoulder, names, free)
    x_true = prob.start()
    angles = np.arange(0.0, 121.0, 10.0)
    targets = {}
    for n in names:
        s = problem.sweep(shoulder.muscle(n), np.radians(angles))
        write_target(str(tmp_path / f'{n}.csv'), angles, s.moment_arm, s.length)
        targets[n] = read_target(str(tmp_path / f'{n}.csv'))
    x0 = x_true + np.array([-4e-4, -5e-4, 5e-4, -5e-4])  # a wrong start
    res = problem.fit_model(shoulder, targets, free, x0=x0, max_nfev=80)
    np.testing.assert_allclose(res.x, x_true, rtol=0, atol=1e-7)
    for n, s in zip(res.muscles, res.sweeps):
        assert report.errors(s, targets[n]).arm_rms < 1e-7


#: The last step of the preset's fit: each muscle alone on the preset's head, J and rhythm,
#: with the keys the targets determine (config/shoulder.yaml, its header).
PRESET_MUSCLE_FREE = {
    'middle_deltoid': 'origin,insertion_distance,insertion_offset,bmax',
    'supraspinatus': 'insertion_distance,insertion_offset',
}


def run_fit(tmp_path, model: mf.ModelFile, n: str, free: str, tag: str) -> mf.ModelFile:
    base = tmp_path / f'{tag}.yaml'
    base.write_text(mf.dump(model))
    out = tmp_path / f'{tag}_fitted.yaml'
    cmd = [sys.executable, '-m', 'thickwrap_ros', 'fit', '--config', str(base), '--muscle', n,
           '--target', TARGETS[n], '--free', free, '--out', str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert 'RMS' in r.stdout and f'{n}:' in r.stdout
    png = str(out).replace('.yaml', '.png')
    assert os.path.getsize(png) > 10000
    print(f'fit figure: {png}')
    return mf.load(str(out))


def off_values(prob, model, x_ref) -> list:
    """Return the free values of ``model`` more than 1e-4 relative from x_ref."""
    x = np.array(prob.values_of(model))
    scale = np.maximum(np.abs(x_ref), 1e-3)
    return [(k, a, b) for k, a, b, c in zip(prob.names, x, x_ref, scale) if abs(a - b) > 1e-4 * c]


@pytest.mark.parametrize('n', sorted(PRESET_MUSCLE_FREE))
def test_fit_reproduces_the_shoulder_preset(tmp_path, n):
    """
    ``fit`` from a preset muscle nudged by 1e-3 relative comes back to its errors (0.05 mm).

    The supraspinatus also comes back to its values within 1e-4 relative. The deltoid's
    optimum lies on a kink of the cost: the fit puts its lift-off from the head exactly at
    120 deg, the last target angle, where the arm's slope jumps. Its values come back only
    to about 1e-3 from there, so for it the test checks that the preset is a fixed point of
    ``fit`` (values within 1e-4 when started from the preset itself) and that it lifts off
    at 120 deg.
    """
    shoulder = mf.load(SHOULDER)
    free = PRESET_MUSCLE_FREE[n]
    target = read_target(TARGETS[n])
    ref = report.errors(problem.sweep(shoulder.muscle(n), target.angle), target)
    prob = problem.Problem.make(shoulder, (n,), free.split(','), {n: float(target.length[0])})
    x_ref = prob.start()
    lo = np.array([b.low for b in prob.bounds])
    hi = np.array([b.high for b in prob.bounds])
    nudged = prob.model_at(np.clip(x_ref * (1.0 - 1e-3 * np.cos(np.arange(len(x_ref)))), lo, hi))
    assert off_values(prob, nudged, x_ref)  # the start is off
    fitted = run_fit(tmp_path, nudged, n, free, 'nudged')
    e = report.errors(problem.sweep(fitted.muscle(n), target.angle), target)
    assert abs(e.arm_rms - ref.arm_rms) <= 5e-5 and abs(e.length_rms - ref.length_rms) <= 5e-5
    if n == 'supraspinatus':
        assert not off_values(prob, fitted, x_ref)
    else:
        assert not off_values(prob, run_fit(tmp_path, shoulder, n, free, 'preset'), x_ref)
        pose = shoulder.muscle(n).tracker().update(math.radians(120.0)).pose
        assert pose.in_contact and abs(pose.sigma_b - pose.sigma_a) < 1e-3


def test_the_preset_supraspinatus_changes_sign_where_its_line_passes_through_j():
    """
    The supraspinatus' arm changes sign near 103 deg from the geometry, not from a clamp.

    In the preset its strand runs straight from O to I at every angle (free of the head),
    so -dl/dtheta is k times the signed distance from J to the line O -> I, and it changes
    sign where that line passes through J.
    """
    m = mf.load(SHOULDER).muscle('supraspinatus')
    tracker = m.tracker()
    grid = np.radians(np.arange(0.0, 121.0, 1.0))
    samples = [tracker.update(th) for th in grid]
    assert not any(s.pose.in_contact for s in samples)
    arm = np.array([s.moment_arm for s in samples])
    assert arm[0] > 0.015 and arm[-1] < 0.0
    k = int(np.flatnonzero(np.diff(np.sign(arm)))[0])
    assert np.all(np.sign(arm[: k + 1]) == 1) and np.all(np.sign(arm[k + 1:]) == -1)
    root = float(grid[k] - arm[k] * (grid[k + 1] - grid[k]) / (arm[k + 1] - arm[k]))
    assert 100.0 < math.degrees(root) < 106.0
    drive = m.drive()
    o, i, j = np.array(m.origin), np.array(drive.insertion(root)), np.array(m.joint.centre)
    u = (i - o) / np.linalg.norm(i - o)
    assert abs(u[0] * (j - o)[1] - u[1] * (j - o)[0]) < 1e-4  # J on the line, within 0.1 mm


def test_the_priors_are_keyed_by_the_schema():
    # a key fit may free is a key of the model-file schema, so adding a parameter to the
    # schema and a prior here is all it takes to fit it
    from thickwrap_ros.calibration import priors
    from thickwrap_ros.model import schema

    assert set(priors.MUSCLE_PRIORS) <= set(schema.KEYS['<muscle>'])
    for key in priors.SHARED_PRIORS:
        block, _, name = key.partition('.')
        assert block == 'joint' and name in schema.KEYS['joint'], key
    assert priors.GEOMETRY_KEYS == tuple(priors.MUSCLE_PRIORS)

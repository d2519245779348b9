"""``fit`` on a 3-D model file: free keys and priors, a recovered geometry, the written file."""

import argparse
import copy
import os

import numpy as np
import pytest

from support import CONFIG, one_line
from thickwrap_ros.calibration import fit, priors, problem, report
from thickwrap_ros.calibration.targets import read_target
from thickwrap_ros.model import model_file as mf
from thickwrap_ros.model.presets import load_model
from thickwrap_ros.solver import jit
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.tracker import Tracker

SHOULDER_3D = os.path.join(CONFIG, 'shoulder_3d.yaml')
MUSCLE = 'middle_deltoid'
#: The target angles [deg]: those of config/targets/mobl41_delt2.csv.
ANGLES = np.arange(0.0, 121.0, 10.0)
#: The keys changed to make the synthetic target, and the changes: origin z and
#: insertion_axial +2 mm, the sphere's radius -1 mm (30 -> 29 mm).
FREE = ['origin', 'insertion_axial', 'humeral_head.radius']
CHANGE = np.array([0.0, 0.0, 0.002, 0.002, -0.001])
#: Recovery tolerance [m]. The target is the model's own sweep, so the residuals vanish at
#: the changed values. Off them by delta, the residuals are at least sigma_min * delta, where
#: sigma_min, the smallest singular value of the residuals' Jacobian in these five
#: parameters, is about 49 per metre (a residual unit is 1 mm of arm or 2 mm of length): 0.1
#: um off leaves 5e-6 units (5 nm of arm), 500 times what the solves' own spread explains (the
#: compiled and reference warm steps agree to 1e-11 m in arm, 1e-8 units, i.e. 2e-10 m of
#: parameter), and 1e4 below the changes.
RECOVERY_ATOL = 1e-7


def write_target(path, angles_deg, arm, length):
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('angle_deg,moment_arm_m,length_m\n')
        for a, r, length_ in zip(angles_deg, arm, length):
            fh.write(f'{a},{float(r)!r},{float(length_)!r}\n')


def params(data):
    return data['/**']['ros__parameters']


@pytest.fixture(scope='module')
def model():
    return mf.load(SHOULDER_3D)


@pytest.fixture(scope='module')
def changed(model, tmp_path_factory):
    """Return (problem, changed values, target): the target swept from the changed file."""
    prob = problem.Problem.make(model, [MUSCLE], FREE)
    x_true = prob.start() + CHANGE
    s = problem.sweep(prob.model_at(x_true).muscle(MUSCLE), np.radians(ANGLES))
    path = str(tmp_path_factory.mktemp('target') / 'changed.csv')
    write_target(path, ANGLES, s.moment_arm, s.length)
    return prob, x_true, read_target(path)


def test_3d_free_keys_have_three_coordinates_and_priors(model):
    prob = problem.Problem.make(
        model, [MUSCLE], ['origin', 'insertion_axial', 'humeral_head.centre',
                          'humeral_head.radius', 'joint.centre'])
    assert prob.names == (
        'middle_deltoid.origin[0]', 'middle_deltoid.origin[1]', 'middle_deltoid.origin[2]',
        'middle_deltoid.insertion_axial', 'humeral_head.centre[0]', 'humeral_head.centre[1]',
        'humeral_head.centre[2]', 'humeral_head.radius', 'joint.centre[0]', 'joint.centre[1]',
        'joint.centre[2]')
    x = prob.start()
    m = model.muscle(MUSCLE)
    np.testing.assert_array_equal(x, [*m.origin, m.insertion_axial, *m.surface.centre,
                                      m.surface.a1, 0.0, 0.0, 0.0])
    lo = np.array([b.low for b in prob.bounds])
    hi = np.array([b.high for b in prob.bounds])
    assert np.all(lo <= x) and np.all(x <= hi) and all(b.source for b in prob.bounds)
    # the origin within 2 cm of the start, insertion_axial within 3 cm, the sphere's centre
    # within 1 cm of J and J within 1 cm of the sphere's centre, the radius the head's
    np.testing.assert_allclose(hi - lo, [0.04] * 3 + [0.06] + [0.02] * 3 + [0.012] + [0.02] * 3,
                               rtol=1e-12)
    np.testing.assert_allclose(0.5 * (lo + hi)[8:], m.surface.centre, atol=1e-15)
    np.testing.assert_allclose(0.5 * (lo + hi)[4:7], 0.0, atol=1e-15)
    assert prob.bounds[7][:2] == priors.SURFACE_PRIOR[:2]
    # every free value reaches the model, and reads back
    x[[2, 3, 6, 7, 10]] += [1e-3, 5e-4, -1e-3, -1e-3, 1e-3]
    moved = prob.model_at(x)
    mm = moved.muscle(MUSCLE)
    assert mm.origin[2] == x[2] and mm.insertion_axial == x[3]
    assert mm.surface.centre[2] == x[6] and mm.surface.a1 == mm.surface.a2 == x[7]
    assert moved.joint.centre == (0.0, 0.0, x[10]) and mm.joint == moved.joint
    np.testing.assert_array_equal(prob.values_of(moved), x)


def test_a_3d_insertion_axial_of_zero_and_a_planar_origin_are_freed_in_3d(model):
    """A 3-D muscle frees z and insertion_axial even where the file leaves them at 0."""
    flat = copy.deepcopy(mf.read_yaml(SHOULDER_3D))
    p = params(flat)
    p[MUSCLE] = {**p[MUSCLE], 'origin': p[MUSCLE]['origin'][:2], 'insertion_axial': 0.0}
    m3 = mf.parse(flat)
    assert len(m3.muscle(MUSCLE).origin) == 2 and m3.muscle(MUSCLE).spatial
    prob = problem.Problem.make(m3, [MUSCLE], ['origin', 'insertion_axial'])
    assert prob.names[2:] == ('middle_deltoid.origin[2]', 'middle_deltoid.insertion_axial')
    np.testing.assert_array_equal(prob.start()[2:], [0.0, 0.0])
    moved = prob.model_at(prob.start() + [0.0, 0.0, 1e-3, -1e-3]).muscle(MUSCLE)
    assert moved.origin[2] == 1e-3 and moved.insertion_axial == -1e-3


def test_the_sweep_of_a_3d_muscle_is_tracker3d_compiled_unless_reference(model):
    """The compiled warm step where numba is installed, as the node's tracker."""
    m = model.muscle(MUSCLE)
    fast, ref = problem.tracker(m), problem.tracker(m, integrator='reference')
    assert type(fast) is Tracker3D and fast.integrator == ('fast' if jit.JIT else 'reference')
    assert type(ref) is Tracker3D and ref.integrator == 'reference'
    assert fast.max_jump == problem.MAX_JUMP
    assert type(problem.tracker(mf.load(os.path.join(CONFIG, 'shoulder.yaml')).muscles[0])) \
        is Tracker
    th = np.radians(ANGLES)
    a, b = problem.sweep(m, th), problem.sweep(m, th, integrator='reference')
    assert np.all(a.in_contact) and np.all(a.moment_arm > 0.0)
    np.testing.assert_allclose(a.moment_arm, b.moment_arm, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.length, b.length, rtol=0, atol=1e-9)


def test_a_3d_fit_recovers_a_changed_geometry(model, changed):
    """
    The target swept from the file with origin z, insertion_axial and the radius changed.

    From the unchanged file, freeing those keys (origin frees x, y and z), the fit finds the
    changed values back within ``RECOVERY_ATOL`` and the unchanged x and y stay.
    """
    prob, x_true, target = changed
    assert np.min(np.abs(prob.start() - x_true)[2:]) >= 1e-3  # the start is off
    res = problem.fit_model(model, {MUSCLE: target}, FREE, max_nfev=100)
    assert res.converged and res.solvable, (res.message, res.unsolved)
    assert res.names == prob.names
    np.testing.assert_allclose(res.x, x_true, rtol=0, atol=RECOVERY_ATOL)
    e = report.errors(res.sweep, target)
    assert e.arm_rms < 1e-8 and e.length_rms < 1e-8
    print(f'3-D recovery: {res.evaluations} evaluations, |x - x_true| max '
          f'{np.max(np.abs(res.x - x_true)):.2e} m, {res.message}')


def test_the_written_3d_fit_reloads_as_3d_and_reproduces_its_residuals(model, changed,
                                                                       tmp_path):
    """
    A fit to a target the model cannot meet exactly, written out and read back.

    The target is the changed geometry's arm with 0.5 mm more at the middle angles, so the
    fitted residuals are not zero. The written file loads through the node's trial solve as
    3-D, keeps every 3-D key (joint axis and reference, the sphere and its centre, the
    origin's z, insertion_axial), holds the fitted values, and its sweep gives the fit's
    residuals again.
    """
    _, _, changed_target = changed
    bump = 5e-4 * np.sin(np.radians(ANGLES) * np.pi / np.radians(120.0))
    target = changed_target._replace(moment_arm=changed_target.moment_arm + bump)
    res = problem.fit_model(model, {MUSCLE: target}, FREE, max_nfev=100)
    assert res.converged and res.solvable, (res.message, res.unsolved)
    fitted_res = problem.residuals(res.spec, target)
    assert np.sqrt(np.mean(fitted_res ** 2)) > 0.01  # 10 um of arm: something to reproduce
    path = tmp_path / 'fitted.yaml'
    path.write_text(mf.dump(res.model, 'a 3-D fit'))
    back = load_model(str(path))  # with the trial solve of the node and sweep
    m, m0 = back.muscle(MUSCLE), model.muscle(MUSCLE)
    assert m.spatial
    assert back.joint == model.joint  # axis, reference, rhythm, centre
    assert m.surface.shape == 'sphere' and m.surface.centre == m0.surface.centre
    assert len(m.origin) == 3 and m.insertion_axial != 0.0
    np.testing.assert_array_equal(problem.Problem.make(back, [MUSCLE], FREE).start(), res.x)
    kept = {k: v for k, v in mf.flat(model).items()
            if k not in ('middle_deltoid.origin', 'middle_deltoid.insertion_axial',
                         'humeral_head.radius')}
    assert {k: mf.flat(back)[k] for k in kept} == kept
    np.testing.assert_array_equal(problem.residuals(m, target), fitted_res)
    np.testing.assert_array_equal(problem.sweep(m, target.angle).moment_arm,
                                  res.sweep.moment_arm)


def test_fit_command_on_a_3d_file(cli, changed, tmp_path):
    _, x_true, target = changed
    path = tmp_path / 'target.csv'
    write_target(str(path), ANGLES, target.moment_arm, target.length)
    out = tmp_path / 'fitted.yaml'
    r = cli('fit', '--config', SHOULDER_3D, '--muscle', MUSCLE, '--target', path,
            '--free', 'insertion_axial', '--out', out)
    assert r.returncode == 0, r.stderr
    assert 'middle_deltoid.insertion_axial' in r.stdout and 'RMS' in r.stdout
    assert 'nan' not in out.read_text().lower()
    back = mf.load(str(out)).muscle(MUSCLE)
    assert back.spatial and back.joint.axis == mf.load(SHOULDER_3D).joint.axis
    assert back.insertion_axial != mf.load(SHOULDER_3D).muscle(MUSCLE).insertion_axial
    if 'matplotlib not installed' not in r.stderr:
        assert os.path.getsize(str(out).replace('.yaml', '.png')) > 10000


@pytest.mark.parametrize('key, match', [
    ('joint.axis', r'--free: joint\.axis cannot be fitted: a direction'),
    ('joint.reference', r'--free: joint\.reference cannot be fitted: a direction'),
    ('origin_z', r"--free: 'origin_z' is not a key of middle_deltoid \(its keys: origin,"),
    ('humeral_head.a1', r'--free: humeral_head\.a1: humeral_head has the fields centre, '
     'radius'),
    ('scapula.radius', r"--free: scapula\.radius: 'scapula' is not a fitted muscle, the joint "
     'or a surface'),
    ('max_isometric_force', r'middle_deltoid\.max_isometric_force is not a geometry key'),
])
def test_3d_refusals_name_the_key(model, key, match):
    with pytest.raises(mf.ModelFileError, match=match):
        problem.Problem.make(model, [MUSCLE], [key])


def test_a_cylinder_frees_its_radius_only():
    data = copy.deepcopy(mf.read_yaml(SHOULDER_3D))
    params(data)['humeral_head'] = {'shape': 'cylinder', 'centre': [-0.006, 0.0, 0.0007],
                                    'axis': [0.0, 0.0, 1.0], 'radius': 0.03}
    cyl = mf.parse(data)
    prob = problem.Problem.make(cyl, [MUSCLE], ['humeral_head.radius'])
    assert prob.names == ('humeral_head.radius',)
    assert prob.model_at([0.028]).muscle(MUSCLE).surface.a1 == 0.028
    for key, why in (('axis', 'a direction is fixed by the file'),
                     ('centre', "a cylinder's centre is fixed by the file")):
        with pytest.raises(mf.ModelFileError, match=f'humeral_head.{key}: humeral_head has the '
                           f'fields radius \\({why}\\)'):
            problem.Problem.make(cyl, [MUSCLE], [f'humeral_head.{key}'])


def test_a_planar_muscle_refuses_insertion_axial():
    shoulder = mf.load(os.path.join(CONFIG, 'shoulder.yaml'))
    with pytest.raises(mf.ModelFileError, match='supraspinatus.insertion_axial: supraspinatus '
                       'is planar'):
        problem.Problem.make(shoulder, ['supraspinatus'], ['insertion_axial'])


def test_fit_command_refuses_joint_axis_in_one_line(cli, tmp_path):
    out = tmp_path / 'fitted.yaml'
    r = cli('fit', '--config', SHOULDER_3D, '--muscle', MUSCLE, '--target',
            os.path.join(CONFIG, 'targets', 'mobl41_delt2.csv'), '--free', 'bmax,joint.axis',
            '--out', out)
    assert r.returncode == 2, r.stderr
    assert 'joint.axis cannot be fitted: a direction' in one_line(r.stderr)
    assert not out.exists()


def test_a_fitted_muscle_that_fails_the_trial_solve_is_named(model):
    """``unsolvable``: a geometry the node and sweep refuse (b0 = 10 mm, O 8.7 mm clear)."""
    assert problem.unsolvable(model, [MUSCLE]) == ()
    thick = model.with_muscle(model.muscle(MUSCLE).with_values(b0=0.01))
    why = problem.unsolvable(thick, [MUSCLE])
    assert len(why) == 1 and 'middle_deltoid.b0' in why[0]


def test_fit_command_says_when_the_fitted_model_fails_the_trial_solve(
        monkeypatch, capsys, changed, tmp_path):
    """The file is written with DOES NOT SOLVE in its header, and the command exits 4."""
    _, _, target = changed
    path = tmp_path / 'target.csv'
    write_target(str(path), ANGLES, target.moment_arm, target.length)
    reason = 'middle_deltoid: the solver cannot pose the muscle at theta = 1.237 rad (...)'
    monkeypatch.setattr(problem, 'unsolvable', lambda model, names: (reason,))
    out = tmp_path / 'fitted.yaml'
    args = argparse.Namespace(config=SHOULDER_3D, muscle=[MUSCLE], target=[str(path)],
                              free='insertion_axial', out=str(out), plot=str(tmp_path / 'f.png'),
                              max_nfev=None, bound=None)
    assert fit.main(args) == fit.EXIT_NOT_SOLVABLE == 4
    err = capsys.readouterr().err
    assert f'fitted model not accepted: {reason}' in err and 'exit code 4' in err
    assert f'DOES NOT SOLVE: {reason}' in out.read_text()

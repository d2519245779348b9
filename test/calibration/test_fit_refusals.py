"""``fit`` says when it did not do its job: a table in millimetres, a fit stopped on its cap."""

import os

import numpy as np
import pytest

from support import CONFIG, one_line
from thickwrap_ros.calibration import fit, problem
from thickwrap_ros.calibration.targets import read_target
from thickwrap_ros.model import model_file as mf


def test_fit_refuses_a_target_in_millimetres(cli, tmp_path):
    mm = tmp_path / 'supraspinatus_mm.csv'
    mm.write_text('angle_deg,moment_arm_m\n0,0.0214\n10,18\n20,17.5\n')
    out = tmp_path / 'fitted.yaml'
    r = cli('fit', '--config', os.path.join(CONFIG, 'shoulder.yaml'), '--muscle',
            'supraspinatus', '--target', str(mm), '--free', 'insertion_offset', '--out', str(out))
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert 'looks like millimetres: the targets are in metres' in line
    assert str(mm) in line and 'row 2 (line 3)' in line and 'moment_arm_m = 18' in line
    assert not out.exists()
    # a length in millimetres, and a negative arm in millimetres, are refused as well
    mm.write_text('angle_deg,moment_arm_m,length_m\n0,0.0214,0.12\n10,0.0208,121.5\n')
    with pytest.raises(mf.ModelFileError, match=r'row 2 \(line 3\): length_m = 121\.5 .*'
                       'looks like millimetres'):
        read_target(str(mm))
    mm.write_text('angle_deg,moment_arm_m\n0,-21.4\n')
    with pytest.raises(mf.ModelFileError, match=r'row 1 \(line 2\): moment_arm_m = -21\.4'):
        read_target(str(mm))
    # the shipped tables, in metres, are read
    for name in ('mobl41_delt2.csv', 'mobl41_supsp_5deg.csv'):
        assert len(read_target(os.path.join(CONFIG, 'targets', name)).angle) >= 13


def test_fit_stopped_on_its_cap_says_so_and_exits_3(cli, tmp_path):
    """A fit cut off by --max-nfev says so, writes where it stopped, and can go on from it."""
    deltoid = os.path.join(CONFIG, 'deltoid.yaml')
    spec = mf.load(deltoid).muscle('deltoid')
    truth = spec.with_values(origin=(0.014, 0.031), insertion_offset=0.004)
    angles = np.arange(0.0, 81.0, 10.0)
    s = problem.sweep(truth, np.radians(angles))
    target = tmp_path / 'target.csv'
    target.write_text('angle_deg,moment_arm_m,length_m\n' + ''.join(
        f'{a},{float(r)!r},{float(ln)!r}\n' for a, r, ln in zip(angles, s.moment_arm, s.length)))
    out = tmp_path / 'stopped.yaml'
    args = ['--muscle', 'deltoid', '--target', str(target), '--free', 'origin,insertion_offset']
    r = cli('fit', '--config', deltoid, *args, '--out', str(out), '--max-nfev', '2')
    assert r.returncode == fit.EXIT_NOT_CONVERGED == 3, r.stderr
    assert 'fit did not converge' in r.stderr and '--max-nfev 2' in r.stderr
    assert f'--config {out}' in r.stderr and 'raise --max-nfev' in r.stderr
    assert 'Traceback' not in r.stderr
    # the model is written where it stopped, and its header says it did not converge
    assert 'NOT CONVERGED' in out.read_text()
    stopped = mf.load(str(out)).muscle('deltoid')
    assert stopped.origin != spec.origin and stopped.origin != truth.origin
    # going on from it, as the message says, converges
    done = tmp_path / 'done.yaml'
    r = cli('fit', '--config', str(out), *args, '--out', str(done))
    assert r.returncode == 0, r.stderr
    assert 'did not converge' not in r.stderr and 'NOT CONVERGED' not in done.read_text()
    np.testing.assert_allclose(mf.load(str(done)).muscle('deltoid').origin, truth.origin,
                               atol=1e-7)

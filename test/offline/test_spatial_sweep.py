"""``sweep`` on the 3-D preset, and its moment arm against MoBL-ARMS and the planar preset."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from thickwrap_ros.model.presets import default_config_path, load_model
from thickwrap_ros.offline.sweep import sum_records, sweep_records
from thickwrap_ros.solver.spatial import free3d

SHOULDER_3D = default_config_path('shoulder_3d.yaml')
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: Step of the central differences [rad], and their agreement with -dl/dtheta (relative).
FD_STEP = 1e-5
FD_RTOL = 1e-6


@pytest.fixture(scope='module')
def deltoid_3d():
    return load_model(SHOULDER_3D).muscles[0]  # with the node's trial solve


def test_the_3d_preset_sweeps_with_every_sample_ok(deltoid_3d):
    j = deltoid_3d.joint
    top = math.degrees(j.max_angle) * (1.0 - 1e-12)  # in range after the round trip
    recs = sweep_records(deltoid_3d, math.degrees(j.min_angle), top, 23, activation=0.5)
    assert [r['status'] for r in recs] == ['OK'] * len(recs), [r['message'] for r in recs]
    for r in recs:
        assert r['in_contact']
        for k, v in r.items():
            if isinstance(v, float):
                assert math.isfinite(v), (k, r)
    arms = np.array([r['moment_arm'] for r in recs])
    assert np.all(arms > 0.0)  # the middle deltoid abducts over the whole range
    assert np.all(np.diff([r['length'] for r in recs]) < 0.0)
    total = sum_records({deltoid_3d.name: recs})
    assert [t['torque'] for t in total] == [r['torque'] for r in recs]


def test_the_sweep_moment_arm_is_the_central_difference_of_its_lengths(deltoid_3d):
    for deg in (5.0, 40.0, 90.0, 120.0):
        h = math.degrees(FD_STEP)
        lo, mid, hi = sweep_records(deltoid_3d, deg - h, deg + h, 3)
        assert {lo['status'], mid['status'], hi['status']} == {'OK'}
        fd = -(hi['length'] - lo['length']) / (2.0 * FD_STEP)
        assert mid['moment_arm'] == pytest.approx(fd, rel=FD_RTOL), deg


def test_a_cold_solve_near_lift_off_equals_the_tracked_pose(deltoid_3d):
    """At 120 deg the thin string clears the head: the cold solve starts from the touch."""
    theta = math.radians(120.0)
    cold = free3d.solve(deltoid_3d.model(), theta)
    tracked = sweep_records(deltoid_3d, 0.0, 120.0, 25)[-1]
    assert cold.in_contact
    assert cold.length == pytest.approx(tracked['length'], rel=1e-10)
    assert cold.moment_arm == pytest.approx(tracked['moment_arm'], rel=1e-8)


def test_sweep_command_on_a_3d_file():
    env = {**os.environ, 'PYTHONPATH': ROOT + os.pathsep + os.environ.get('PYTHONPATH', '')}
    out = subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'sweep', '--config', SHOULDER_3D,
         '--start-deg', '0', '--stop-deg', '125', '--steps', '6', '--muscle', 'all',
         '--activation', '0.5'],
        capture_output=True, text=True, env=env, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    rows = doc['muscles']['middle_deltoid']
    assert [r['status'] for r in rows] == ['OK'] * 6
    assert all(r['torque'] > 0.0 for r in doc['sum'])


def test_moment_arms_3d_figure(save_figure):
    """Draw docs/moment_arms_3d.png: the 3-D preset against MoBL-ARMS 4.1 and the planar one."""
    matplotlib = pytest.importorskip('matplotlib', reason='the figure needs matplotlib')
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    spatial = load_model(SHOULDER_3D).muscles[0]
    planar = load_model(default_config_path()).muscle('middle_deltoid')
    degs = np.linspace(0.0, 120.0, 61)

    def curves(m):
        recs = sweep_records(m, degs[0], degs[-1], len(degs))
        assert all(r['status'] == 'OK' for r in recs)
        return {k: np.array([r[k] for r in recs])
                for k in ('moment_arm', 'line_of_action_moment_arm', 'length')}

    c3, c3_thin, c2 = curves(spatial), curves(spatial.thin()), curves(planar)
    mobl, mobl5 = (np.loadtxt(os.path.join(ROOT, 'config', 'targets', f'{name}.csv'),
                              delimiter=',', skiprows=1)
                   for name in ('mobl41_delt2', 'mobl41_delt2_5deg'))
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 8), sharex=True,
                                   gridspec_kw={'height_ratios': [3, 2]})
    ax0.plot(mobl5[:, 0], 1e3 * mobl5[:, 1], 'k-', lw=1, alpha=0.5)
    ax0.plot(mobl[:, 0], 1e3 * mobl[:, 1], 'ko', ms=5, label='MoBL-ARMS 4.1 DELT2 (-dl/dq)')
    ax0.plot(degs, 1e3 * c3['moment_arm'], 'C0-', lw=2,
             label='3-D preset (shoulder_3d.yaml), thick, -dl/dtheta')
    ax0.plot(degs, 1e3 * c3['line_of_action_moment_arm'], 'C0--', lw=1.2,
             label='3-D preset, thick, line of action')
    ax0.plot(degs, 1e3 * c3_thin['moment_arm'], 'C0:', lw=1.5,
             label='3-D preset, thin string (b = 0, nu = 0)')
    ax0.plot(degs, 1e3 * c2['moment_arm'], 'C3-', lw=2,
             label='planar preset (shoulder.yaml), thick, -dl/dtheta')
    ax0.set_ylabel('moment arm about shoulder_elv [mm]')
    ax0.set_title('middle deltoid: moment arm against humerothoracic elevation')
    ax0.grid(alpha=0.3)
    ax0.legend(fontsize=8, loc='lower center')
    ax1.plot(mobl5[:, 0], 1e3 * mobl5[:, 2], 'k-', lw=1, label='MoBL DELT2 path length')
    ax1.plot(degs, 1e3 * (c3['length'] + RIGID_SEGMENTS), 'C0-', lw=2,
             label="3-D preset + 98.4 mm of MoBL's rigid segments")
    ax1.plot(degs, 1e3 * c2['length'], 'C3-', lw=2, label='planar preset')
    ax1.set_xlabel('shoulder_elv theta [deg]')
    ax1.set_ylabel('length [mm]')
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    fig.tight_layout()
    path = save_figure(fig, 'moment_arms_3d.png', dpi=90)
    plt.close(fig)
    assert os.path.getsize(path) > 1000
    at = np.interp(mobl[:, 0], degs, c3['moment_arm'])
    at2 = np.interp(mobl[:, 0], degs, c2['moment_arm'])
    for deg, a3, a2, m in zip(mobl[:, 0], at, at2, mobl[:, 1]):
        print(f'{deg:5.0f} deg: 3-D {1e3 * a3:6.2f} mm, planar {1e3 * a2:6.2f} mm, MoBL '
              f'{1e3 * m:6.2f} mm')
    rms = math.sqrt(float(np.mean((at - mobl[:, 1]) ** 2)))
    print(f'3-D preset against MoBL: moment arm RMS {1e3 * rms:.2f} mm')
    # the signs agree (all abduct); at theta = 0, where the ends are MoBL's exactly, the arms
    # agree within 1 mm; above, the 3-D arm runs higher (by 11 mm at 120 deg), the strand
    # thickening as it shortens
    assert np.all(at > 0.0) and np.all(mobl[:, 1] > 0.0)
    assert abs(at[0] - mobl[0, 1]) < 0.001
    assert np.all(np.abs(at - mobl[:, 1]) < 0.012)


#: MoBL's DELT2 segments P1-default and P3-P4, rigid in their bodies (config/shoulder_3d.yaml).
RIGID_SEGMENTS = 0.098408


def test_fit_takes_a_3d_model_file():
    """``fit`` on the 3-D preset, to its own sweep: it stays where it starts (test_fit_3d.py)."""
    from thickwrap_ros.calibration.problem import fit_model, sweep
    from thickwrap_ros.calibration.targets import Target

    model = load_model(SHOULDER_3D)
    m = model.muscle('middle_deltoid')
    angles = np.radians(np.arange(0.0, 121.0, 10.0))
    s = sweep(m, angles)
    res = fit_model(model, {m.name: Target(angles, s.moment_arm, s.length)},
                    ['middle_deltoid.insertion_axial'])
    assert res.converged and res.solvable and res.spec.spatial
    assert res.x[0] == pytest.approx(m.insertion_axial, abs=1e-9)

"""
The demo script end to end: it waits for the node, records every sample, and says so.

The main job is the first thing a user runs: it must record every sample on a cold numba
cache while the machine is busy, and it must fail loudly, never silently.
"""

import os
import re
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from support import ROOT
from thickwrap_ros.review.logger import FIELDS
from thickwrap_ros.review.reader import read_rrd
from thickwrap_ros.tools.bench.lost import Hog

pytestmark = pytest.mark.dds  # every test here starts a ROS node

MUSCLES = ('middle_deltoid', 'supraspinatus')
#: Longest run of the demo here: set-up, a cold compile on a loaded machine, the motion.
DEMO_TIMEOUT_S = 1800


def run_demo(tmp_path, **env):
    full = dict(os.environ, CYCLES='1', ROS_LOG_DIR=str(tmp_path / 'log'), **env)
    return subprocess.run(
        ['bash', os.path.join(ROOT, 'scripts', 'demo.sh')],
        env=full,
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_S,
    )


def published(stdout_and_err: str) -> int:
    found = re.findall(r'published (\d+) JointState messages', stdout_and_err)
    assert found, stdout_and_err[-3000:]
    return int(found[-1])


def test_demo_recording_reads_back(tmp_path):
    out_dir = tmp_path / 'out'
    r = run_demo(tmp_path, OUT_DIR=str(out_dir))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    path = str(out_dir / 'shoulder_demo.rrd')
    m = published(r.stdout + r.stderr)
    assert f'recorded {m} of {m} samples' in r.stdout and path in r.stdout
    assert os.listdir(out_dir) == ['shoulder_demo.rrd']
    rec = read_rrd(path)
    for muscle in MUSCLES:
        status_t, status = rec.series[f'series/status/{muscle}']
        assert int(np.sum(status == 0)) == len(status) == m, muscle
        assert len(rec.series[f'series/in_contact/{muscle}'][0]) == len(status_t)
        for field in FIELDS:  # every numeric MuscleState field, the joint angle included
            t, values = rec.series[f'series/{field}/{muscle}']
            assert len(t) == m and np.all(np.isfinite(values)), (muscle, field)
        excitation = rec.series[f'series/excitation/{muscle}'][1]
        assert excitation.max() > 0.9, muscle  # every muscle is excited
        angle = rec.series[f'series/joint_position/{muscle}'][1]
        assert 0.0 <= angle.min() < 0.01 and 1.3 < angle.max() <= 1.4  # the 0 -> 80 deg cycle
        for curve in ('moment_arm', 'line_of_action', 'thin_string'):
            assert f'moment_arm_vs_angle/curves/{muscle}/{curve}' in rec.static
        assert f'shoulder/{muscle}/origin' in rec.static
        for e in ('outline', 'centerline', 'humerus', 'insertion'):
            assert f'shoulder/{muscle}/{e}' in rec.temporal
    for e in ('shoulder/bone', 'shoulder/joint'):
        assert e in rec.static
    kinds = {name: view[0] for name, view in rec.views.items()}
    for name in ('length [m]', 'moment arms [m]', 'force [N]', 'torque [N m]',
                 'excitation, activation [0..1]', 'joint angle [rad]'):
        assert kinds[name] == 'TimeSeries', name
    assert kinds['shoulder plane, y up [m]'] == kinds[
        'moment arm [m] (y) against joint angle [rad] (x)'] == '3D'


def test_demo_out_dir_relative_to_the_caller(tmp_path):
    # a relative OUT_DIR is taken from where the script is started, not the repository
    r = subprocess.run(
        ['bash', os.path.join(ROOT, 'scripts', 'demo.sh')],
        env=dict(os.environ, CYCLES='1', OUT_DIR='rel', ROS_LOG_DIR=str(tmp_path / 'log')),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_S,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert (tmp_path / 'rel' / 'shoulder_demo.rrd').stat().st_size > 0
    assert not os.path.exists(os.path.join(ROOT, 'rel'))


def test_demo_records_every_sample_on_a_cold_cache_while_the_cores_are_busy(tmp_path):
    # a user's laptop after set-up, at worst: numba's cache is empty (the node compiles
    # before it subscribes) and every core is taken by other work
    # (spawned busy processes, killed at the end: a forked child inherits the signal
    # handlers rclpy set in this process and would outlive a SIGTERM, and pytest's exit
    # would wait for it)
    with Hog(), tempfile.TemporaryDirectory(prefix='numba-cold-') as cache:
        r = run_demo(tmp_path, OUT_DIR=str(tmp_path / 'out'), NUMBA_CACHE_DIR=cache)
    text = r.stdout + r.stderr
    assert r.returncode == 0, text[-4000:]
    m = published(text)
    assert m > 150  # one cycle at 100 Hz: 2 s of motion
    assert f'recorded {m} of {m} samples' in r.stdout
    # the node's own counters say the same: every sample received and answered OK
    node = re.search(r'received (\d+) JointState messages: answered (\d+), .*lost (\d+) .*'
                     r'states published: (.*)', text)
    assert node, text[-3000:]
    assert int(node.group(1)) == int(node.group(2)) == m and node.group(3) == '0'
    for muscle in MUSCLES:
        assert f'{muscle} {m} ({m} OK)' in node.group(4), node.group(0)


def test_demo_with_a_node_that_cannot_start_fails_and_names_the_reason(tmp_path):
    r = run_demo(tmp_path, OUT_DIR=str(tmp_path / 'out'),
                 NODE_ARGS='-p middle_deltoid.l0:=-1.0')
    assert r.returncode == 1
    text = r.stdout + r.stderr
    assert 'middle_deltoid.l0' in text  # the node's own reason
    assert 'demo: thickwrap_node exited with code 2' in text
    assert 'recorded' not in r.stdout


@pytest.mark.parametrize('content', [b'', b'not a recording'])
def test_the_recording_check_fails_on_a_bad_file(tmp_path, content):
    path = tmp_path / 'x.rrd'
    path.write_bytes(content)
    r = subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'inspect', str(path), '--expect', '10'],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 1 and str(path) in r.stderr, r.stderr
    missing = subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'inspect', str(tmp_path / 'none.rrd')],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert missing.returncode == 1 and 'no recording at' in missing.stderr

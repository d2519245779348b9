"""
Review features over real DDS: CSV replay by time, the recording's file rules.

The recording's layout is read back in test_demo.py and test_rerun_log.py; here the node
and the source run as a user runs them.
"""

import os
import signal
import subprocess
import time

import pytest
import rclpy
from sensor_msgs.msg import JointState
from support import NODE, SOURCE, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.review.reader import read_rrd

pytestmark = pytest.mark.dds  # every test here starts a ROS node


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def collect(node_name, msg_type, topic, proc, until, timeout=60.0):
    rclpy.init()
    rx = rclpy.create_node(node_name)
    got = []
    rx.create_subscription(msg_type, topic, got.append, 1000)
    try:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not until(got) and proc.poll() is None:
            rclpy.spin_once(rx, timeout_sec=0.05)
        for _ in range(20):
            rclpy.spin_once(rx, timeout_sec=0.02)
    finally:
        rx.destroy_node()
        rclpy.try_shutdown()
    return got


def test_csv_replay_by_time_loops_forward(tmp_path):
    csv = tmp_path / 'motion.csv'
    times = [0.0, 0.02, 0.05, 0.09, 0.14]
    csv.write_text('# a short recording\ntime,position\n' + ''.join(
        f'{t},{0.2 + t}\n' for t in times))
    src = subprocess.Popen(
        [SOURCE, '--ros-args', '-p', f'csv_path:={csv}', '-p', 'cycles:=3',
         '-p', 'wait_for:=csv_rx', '-p', 'wait_for_subscriber_s:=30'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    got = collect('csv_rx', JointState, '/joint_states', src, lambda g: len(g) >= 15)
    out, _ = src.communicate(timeout=30)
    assert src.returncode == 0, out[-2000:]
    assert len(got) == 15
    t = [stamp_ns(m) for m in got]
    rel = [1e-9 * (x - t[0]) for x in t]
    period = times[-1] - times[0] + (times[1] - times[0])
    expect = [k * period + x for k in range(3) for x in times]
    assert rel == pytest.approx(expect, abs=1e-6)  # stamps spaced as in the file, forward
    assert [m.position[0] for m in got] == pytest.approx([0.2 + x for x in times] * 3)
    # the velocity agrees with the stamps: a backward difference of the positions
    for a, b in zip(got[1:5], got[:4]):
        v = (a.position[0] - b.position[0]) / (1e-9 * (stamp_ns(a) - stamp_ns(b)))
        assert a.velocity[0] == pytest.approx(v, rel=1e-6)


@pytest.mark.parametrize('text, reason', [
    ('position,time\n0.1,0.0\n0.2,0.0\n', 'bad.csv:3'),  # equal times
    ('time,position\n0.1,0.1\n0.0,0.2\n', 'bad.csv:3'),  # going back
    ('time,angle,velocity\n0.0,0.1,0\n0.1,0.2,1\n', 'angle'),  # would be misread
    ('0.0,0.1\n0.1,0.2\n', 'header'),  # no header
    ('time,position\n0.0,nan\n0.1,0.2\n', 'bad.csv:2'),
])
def test_source_refuses_a_csv_it_cannot_replay_exactly(tmp_path, text, reason):
    csv = tmp_path / 'bad.csv'
    csv.write_text(text)
    r = subprocess.run([SOURCE, '--ros-args', '-p', f'csv_path:={csv}'], capture_output=True,
                       text=True, timeout=60)
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 2 and 'csv_path' in last and reason in last, r.stderr[-1000:]


def run_node_with_source(args, cwd, name='rec_rx', samples=150, node_name='thickwrap_node'):
    node = subprocess.Popen([NODE, '--ros-args', *THESIS_ARGS, '-r', f'__node:={node_name}',
                             *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    src = subprocess.Popen([SOURCE, '--ros-args', '-p', 'rate_hz:=200.0', '-p', 'cycles:=0',
                            '-p', f'wait_for:={node_name}'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        got = collect(name, MuscleState, '/deltoid/state', node, lambda g: len(g) >= samples)
    finally:
        src.send_signal(signal.SIGINT)
        src.wait(timeout=30)
        node.send_signal(signal.SIGINT)
        out, _ = node.communicate(timeout=60)
    assert node.returncode == 0, out[-2000:]
    return got, out


def test_two_nodes_on_one_fixed_path_write_two_complete_files(tmp_path):
    procs = [subprocess.Popen([NODE, '--ros-args', *THESIS_ARGS, '-r', f'__node:=rec_{k}', '-p',
                               'rrd_path:=shared.rrd'], cwd=tmp_path, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True) for k in range(2)]
    src = subprocess.Popen([SOURCE, '--ros-args', '-p', 'rate_hz:=200.0', '-p', 'cycles:=0',
                            '-p', 'wait_for:=rec_1'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        collect('two_rx', MuscleState, '/deltoid/state', procs[0], lambda g: len(g) >= 400)
    finally:
        src.send_signal(signal.SIGINT)
        src.wait(timeout=30)
        for p in procs:
            p.send_signal(signal.SIGINT)
        logs = [p.communicate(timeout=60)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), logs
    assert sorted(os.listdir(tmp_path)) == ['shared.rrd', 'shared_1.rrd']
    for f in ('shared.rrd', 'shared_1.rrd'):
        rec = read_rrd(str(tmp_path / f))
        assert len(rec.series['series/length/deltoid'][0]) > 50, f
        assert 'shoulder/bone' in rec.static and rec.views


def test_roll_over_gives_readable_files(tmp_path):
    _, log = run_node_with_source(['-p', 'rrd_path:=run.rrd', '-p', 'rrd_max_mb:=0.2'],
                                  tmp_path, 'roll_rx', samples=4000)
    files = sorted(os.listdir(tmp_path))
    assert files[0] == 'run.rrd' and files[1] == 'run_001.rrd', (files, log[-2000:])
    total = 0
    for f in files:
        rec = read_rrd(str(tmp_path / f))
        assert 'shoulder/bone' in rec.static and 'length [m]' in rec.views, f
        total += len(rec.series['series/length/deltoid'][0])
    assert total >= 3000


def test_auto_path_lands_under_ros_home(tmp_path, monkeypatch):
    monkeypatch.setenv('ROS_HOME', str(tmp_path / 'ros_home'))
    run_node_with_source(['-p', 'rrd_path:=auto'], tmp_path, 'auto_rx', samples=50,
                         node_name='auto_node')
    made = os.listdir(tmp_path / 'ros_home' / 'thickwrap')
    assert len(made) == 1 and made[0].startswith('auto_node_') and made[0].endswith('.rrd')
    assert len(read_rrd(str(tmp_path / 'ros_home' / 'thickwrap' / made[0])).series[
        'series/length/deltoid'][0]) > 20
    assert os.listdir(tmp_path) == ['ros_home']  # nothing in the working directory

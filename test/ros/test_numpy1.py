"""
The node on numpy 1.x, with the Rerun writer in an interpreter of its own.

An apt ROS 2 Jazzy install has numpy 1.26, and rerun-sdk 0.41 needs numpy 2: the node runs
on numpy 1 and its writer on ``rerun_python``.

A second venv is built here with numpy 1.26.4, scipy and the ros-jazzy wheels (no rerun, no
numba). The node runs from it on the interface package built by scripts/setup.sh (against
numpy 2 headers), and the writer runs in the main venv.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from sensor_msgs.msg import JointState
from support import ROOT, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.review.reader import read_rrd

pytestmark = pytest.mark.dds  # every test here starts a ROS node

#: What the numpy-1 venv gets: numpy and scipy as on Ubuntu 24.04's era, and the ROS wheels.
NUMPY1 = ['numpy==1.26.4', 'scipy==1.16.3', 'pyyaml']
ROS = ['ros-jazzy-rclpy', 'ros-jazzy-rmw-fastrtps-cpp', 'ros-jazzy-std-msgs',
       'ros-jazzy-sensor-msgs', 'ros-jazzy-geometry-msgs', 'ros-jazzy-visualization-msgs',
       'ros-jazzy-diagnostic-msgs']


@pytest.fixture(scope='module')
def numpy1_python(tmp_path_factory):
    d = tmp_path_factory.mktemp('numpy1')
    pins = d / 'constraints.txt'
    with open(os.path.join(ROOT, 'constraints.txt'), encoding='utf-8') as fh:
        keep = [line for line in fh
                if not line.startswith(('numpy==', 'scipy==', 'numba==', 'llvmlite=='))]
    pins.write_text(''.join(keep))
    subprocess.run([sys.executable, '-m', 'venv', str(d / 'venv')], check=True, timeout=300)
    py = str(d / 'venv' / 'bin' / 'python')
    r = subprocess.run([py, '-m', 'pip', 'install', '-q', '-c', str(pins), *NUMPY1, *ROS],
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return py


def test_node_on_numpy_1_records_through_a_writer_on_numpy_2(numpy1_python, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [ROOT] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    probe = subprocess.run(
        [numpy1_python, '-c', 'import numpy, thickwrap_msgs.msg, importlib.util as u; '
         'print(numpy.__version__, u.find_spec("rerun") is None)'],
        env=env, capture_output=True, text=True, timeout=120,
    )
    assert probe.returncode == 0, probe.stderr[-2000:]
    # numpy 1.26 with the interface package built against numpy 2 headers, and no rerun
    assert probe.stdout.split()[-2:] == ['1.26.4', 'True']

    rrd = tmp_path / 'numpy1.rrd'
    node = subprocess.Popen(
        [numpy1_python, '-m', 'thickwrap_ros.ros.node', '--ros-args', *THESIS_ARGS,
         '-p', f'rrd_path:={rrd}',
         '-p', f'rerun_python:={sys.executable}', '-p', 'contour_rate_hz:=5.0'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    rclpy.init()
    peer = rclpy.create_node('numpy1_peer')
    states = []
    peer.create_subscription(MuscleState, '/deltoid/state', states.append, 100)
    pub = peer.create_publisher(JointState, '/joint_states', 100)
    try:
        end = time.monotonic() + 120.0
        k = 0
        while len(states) < 30 and time.monotonic() < end and node.poll() is None:
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = 100 + k // 10, (k % 10) * 100_000_000
            m.name = ['shoulder_abduction']
            # the angle advances with the answers, not with the messages sent: however slowly
            # the node starts, the ramp ends at 0.2 + 0.01 * 30 rad, well inside the range
            m.position = [0.2 + 0.01 * len(states)]
            pub.publish(m)
            k += 1
            rclpy.spin_once(peer, timeout_sec=0.1)
    finally:
        peer.destroy_node()
        rclpy.try_shutdown()
        node.send_signal(signal.SIGINT)
        out, _ = node.communicate(timeout=120)
    assert node.returncode == 0, out[-3000:]
    assert len(states) >= 30 and all(s.status == MuscleState.OK for s in states), out[-2000:]
    assert 'recording complete' in out
    rec = read_rrd(str(rrd))
    stamps, lengths = rec.series['series/length/deltoid']
    assert len(lengths) >= len(states)
    # every answer the peer received is in the recording, at its stamp, with its value (the
    # recording may hold a few more: answers sent before the peer's subscription matched)
    recorded = {round(t, 6): v for t, v in zip(stamps, lengths)}
    for s in states:
        t = round(s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec, 6)
        assert recorded.get(t) == pytest.approx(s.length, rel=1e-12), t

"""
Offline against live, over real DDS.

The node and ``process`` give the same answers, and ``abduction_source`` replays a bag
with stamps that go on forward when it loops.
"""

import math
import os
import subprocess
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support import BagWriter, JOINT, LIB, stop, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.model.presets import thesis_config_path
from thickwrap_ros.offline import process as analysis

pytestmark = pytest.mark.dds  # every test here starts a ROS node

THESIS = thesis_config_path()
U = 0.35  # the constant excitation
NUMERIC = (
    'joint_position', 'joint_velocity', 'length', 'length_rate', 'moment_arm',
    'line_of_action_moment_arm', 'strain', 'excitation', 'activation', 'force',
    'passive_force', 'torque', 'normalized_fiber_length', 'wrap_angle',
)  # fmt: skip


def stream(n=240, rate=250.0):
    """(stamp ns, names, position, velocity or None); a gripper message now and then."""
    out = []
    for k in range(n):
        ns = 2 * 10**9 + int(round(k * 1e9 / rate))
        th = 0.75 + 0.55 * math.sin(2 * math.pi * 0.8 * k / rate)
        v = 0.55 * 2 * math.pi * 0.8 * math.cos(2 * math.pi * 0.8 * k / rate)
        out.append((ns, [JOINT, 'elbow'], [th, 0.2], None if 80 <= k < 110 else [v, 0.0]))
        if k % 25 == 0:
            out.append((ns + 1000, ['finger'], [0.01], [0.0]))
    return out


def to_msg(ns, names, pos, vel):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 10**9)
    m.name, m.position = list(names), [float(p) for p in pos]
    m.velocity = [] if vel is None else [float(v) for v in vel]
    return m


def write_bag(path, items):
    with BagWriter(path) as bag:
        bag.float64('/deltoid/excitation', items[0][0] - 10**8, U)
        for ns, names, pos, vel in items:
            bag.joint_state(ns, names, pos, vel or [], frame_id='')


@pytest.fixture()
def ctx():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_node_and_process_agree(ctx, tmp_path):
    node = subprocess.Popen(
        [os.path.join(LIB, 'thickwrap_node'), '--ros-args', *THESIS_ARGS, '-p', "rrd_path:=''"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    peer = rclpy.create_node('offline_identity_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(peer)
    states = []
    peer.create_subscription(MuscleState, '/deltoid/state', states.append, 2000)
    js_pub = peer.create_publisher(JointState, '/joint_states', 1000)
    u_pub = peer.create_publisher(Float64, '/deltoid/excitation', 10)

    def spin(seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            ex.spin_once(timeout_sec=0.01)

    try:
        # probe at late stamps until an answer carries the excitation: the node has it
        k = 0
        while not any(abs(s.excitation - U) < 1e-15 for s in states) and k < 300:
            u_pub.publish(Float64(data=U))
            js_pub.publish(to_msg(1000 * 10**9 + k * 10**6, [JOINT], [0.5], [0.0]))
            spin(0.1, lambda: bool(states))
            k += 1
        assert states, 'the node never answered'
        spin(0.3)
        probes = len(states)
        # the stream: its stamps go back from the probes', so the node starts it afresh
        items = stream()
        arm = [it for it in items if JOINT in it[1]]
        # in step with the node's answers, so that a loaded machine cannot drop a state
        # between the node's publisher and this peer
        for it in items:
            expected = len(states) + (JOINT in it[1])
            js_pub.publish(to_msg(*it))
            spin(60.0 if JOINT in it[1] else 0.003, lambda: len(states) >= expected)
    finally:
        log = stop(node)
        ex.shutdown()
        peer.destroy_node()
    live = [s for s in states[probes:] if s.header.stamp.sec < 1000]
    assert len(live) == len(arm), log[-2000:]
    bag_dir = str(tmp_path / 'same_stream')
    write_bag(bag_dir, items)
    for batch in (None, False):
        table = analysis.process(bag_dir, batch=batch, config=THESIS)['deltoid']
        col = {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}
        assert len(col['stamp_ns']) == len(live)
        stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in live]
        assert list(col['stamp_ns']) == stamps
        assert list(col['status']) == [s.status for s in live]
        assert list(col['in_contact']) == [s.in_contact for s in live]
        assert list(col['status_message']) == [s.status_message for s in live]
        for f in NUMERIC:
            ref = np.array([getattr(s, f) for s in live])
            err = np.abs(col[f] - ref)
            assert np.all(err <= 1e-15 + 1e-12 * np.abs(ref)), (f, batch, err.max())
        assert np.all(col['excitation'] == U) and np.all(col['status'] == 0)


def test_source_replays_a_bag_with_stamps_going_forward(ctx, tmp_path):
    items = stream(n=50, rate=100.0)
    bag_dir = str(tmp_path / 'replay')
    write_bag(bag_dir, items)
    src = subprocess.Popen(
        [os.path.join(LIB, 'abduction_source'), '--ros-args', '-p', f'bag:={bag_dir}',
         '-p', 'loop:=true', '-p', 'cycles:=2.0', '-p', "excitation_topic:=''",
         '-p', 'wait_for:=replay_peer',
         '-r', 'joint_states:=/replay_test/joint_states'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    peer = rclpy.create_node('replay_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(peer)
    got = []
    peer.create_subscription(
        JointState, '/replay_test/joint_states', lambda m: got.append((time.monotonic(), m)), 1000
    )
    try:
        end = time.monotonic() + 30.0
        while time.monotonic() < end and src.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        log = stop(src)
        ex.shutdown()
        peer.destroy_node()
    assert src.returncode == 0, log[-2000:]
    assert len(got) == 2 * len(items), log[-2000:]
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in got])
    first = np.array([it[0] for it in items])
    span = first[-1] - first[0]
    step = span / (len(items) - 1)
    np.testing.assert_array_equal(stamps[: len(items)], first)
    np.testing.assert_array_equal(stamps[len(items):], first + int(span + step))
    assert [list(m.name) for _, m in got[: len(items)]] == [it[1] for it in items]
    # by the recorded timing: a pass takes the recording's length, not a burst
    arrival = np.array([a for a, _ in got])
    assert arrival[len(items) - 1] - arrival[0] == pytest.approx(span * 1e-9, abs=0.2)


def test_source_refuses_a_bag_it_cannot_read(tmp_path):
    r = subprocess.run(
        [os.path.join(LIB, 'abduction_source'), '--ros-args', '-p',
         f'bag:={tmp_path / "missing"}'],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2 and 'bag:' in r.stderr and 'no such file' in r.stderr

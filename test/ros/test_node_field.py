"""
The node on a robot's terms, over real rclpy and DDS.

Several drivers on one joint_states topic, streams that restart, zero stamps, namespaces,
remaps, renamed nodes, parameters changed while running, and values that must be refused.
"""

import dataclasses
import os
import re
import signal
import subprocess
import threading
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support import NODE, ROOT, SOURCE, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.model import model_file
from thickwrap_ros.model.presets import load_model, load_muscles, thesis_config_path
from thickwrap_ros.model.schema import NODE_PARAMS
from thickwrap_ros.ros.node import ThickWrapNode
from thickwrap_ros.solver.tracker import Tracker

pytestmark = pytest.mark.dds  # every test here starts a ROS node

NO_RRD = ['-p', "rrd_path:=''"]


def joint_state(sec, nanosec=0, names=('shoulder_abduction',), positions=(0.5,), velocity=None):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
    m.name = list(names)
    m.position = [float(p) for p in positions]
    if velocity is not None:
        m.velocity = [float(velocity)] * len(names)
    return m


def until_torque(peer, torques, sec, names=('shoulder_abduction',), theta=0.7):
    """
    Send samples at ``theta``, 0.05 s of stamp apart from ``sec``, until a joint torque comes.

    The node publishes ``joint_torque`` while the topic has a subscriber, so from when it has
    discovered the peer's; the torques of these samples are then cleared.
    """
    for k in range(100):
        peer.js.publish(joint_state(sec + k // 20, (k % 20) * 50_000_000, names=names,
                                    positions=(theta,)))
        if peer.spin_until(lambda: bool(torques), 0.2):
            peer.spin_until(lambda: False, 0.2)
            torques.clear()
            return
    raise AssertionError('no joint_torque after 100 samples in 20 s')


class Peer:
    """A test node: publishes JointState on a topic and collects MuscleState answers."""

    def __init__(self, name='field_test_peer', js_topic='/joint_states',
                 state_topic='/deltoid/state', nodes=()):
        self.node = rclpy.create_node(name)
        self.ex = SingleThreadedExecutor()
        for n in (self.node, *nodes):
            self.ex.add_node(n)
        self.states = []
        self.node.create_subscription(MuscleState, state_topic, self.states.append, 1000)
        self.js = self.node.create_publisher(JointState, js_topic, 100)

    def spin_until(self, pred, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            self.ex.spin_once(timeout_sec=0.02)
        return pred()

    def connect(self, timeout=20.0):
        """Wait until the node answers (discovery); return the number of answers so far."""
        k = 0
        while not self.states and k < timeout / 0.1:
            self.js.publish(joint_state(1, 1000 * k))
            self.spin_until(lambda: bool(self.states), 0.1)
            k += 1
        assert self.states, 'the node never answered'
        self.spin_until(lambda: False, 0.3)
        return len(self.states)

    def send(self, msg, expect_answer=True, timeout=5.0):
        n = len(self.states)
        self.js.publish(msg)
        if expect_answer:
            assert self.spin_until(lambda: len(self.states) > n, timeout), 'no answer'
            return self.states[n]
        self.spin_until(lambda: False, 0.3)
        return None

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.fixture()
def ctx():
    rclpy.init(args=['--ros-args', *THESIS_ARGS])  # the nodes made in it take the thesis preset
    yield
    rclpy.try_shutdown()


@pytest.fixture()
def live(ctx):
    node = ThickWrapNode(parameter_overrides=[Parameter('rrd_path', value='')])
    node.reader.start()
    peer = Peer(nodes=(node,))
    peer.connect()
    yield node, peer
    peer.close()
    node.reader.stop()
    node.close()
    node.destroy_node()


def run_to_exit(args, timeout=60):
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout)


def start(args):
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    return proc.returncode, out + err


# ---------------------------------------------------------------- refused at start


@pytest.mark.parametrize(
    'extra, name',
    [
        ([*THESIS_ARGS, '-p', 'deltoid.b0:=0.01'], 'deltoid.b0'),
        ([*THESIS_ARGS, '-p', 'contour_rate_hz:=0.0'], 'contour_rate_hz'),
        # (rcl keeps a params file's value over a -p of another type or an empty list, so
        # these two go to the default preset)
        (['-p', 'muscles:=[]'], 'muscles'),
        (['-p', 'middle_deltoid.nu:=abc'], 'middle_deltoid.nu'),
        ([*THESIS_ARGS, '-p', 'muscles:=[posterio]'], "no parameter block for 'posterio'"),
        ([*THESIS_ARGS, '-p', 'deltoid.poisson:=0.4'], 'deltoid.poisson'),
        ([*THESIS_ARGS, '-p', "joint.name:=''"], 'joint.name'),
        ([*THESIS_ARGS, '-p', 'joint_name:=elbow'], 'joint.name'),  # the old schema's name
        ([*THESIS_ARGS, '-p', 'deltoid.a1:=0.05'], 'deltoid.a1 is not a parameter'),
        ([*THESIS_ARGS, '-p', 'humeral_head.a1:=0.5'], "inside the surface 'humeral_head'"),
        ([*THESIS_ARGS, '-p', 'deltoid.profile:=wedge'], 'deltoid.profile'),
        ([*THESIS_ARGS, '-p', 'integrator:=bogus'], 'integrator'),
        ([*THESIS_ARGS, '-p', 'max_joint_velocity:=0'], 'max_joint_velocity'),
    ],
)
def test_bad_start_value_exits_2_naming_it(extra, name):
    r = run_to_exit([NODE, '--ros-args', *NO_RRD, *extra])
    assert r.returncode == 2, r.stderr[-2000:]
    assert 'Traceback' not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith('thickwrap_node: invalid parameter:') and name in last


def test_bad_value_in_a_params_file_exits_2(tmp_path):
    p = tmp_path / 'bad.yaml'
    p.write_text('/**:\n  ros__parameters:\n    contour_rate_hz: 0.0\n')
    r = run_to_exit([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '--params-file', str(p)])
    assert r.returncode == 2 and 'contour_rate_hz' in r.stderr.strip().splitlines()[-1]


@pytest.mark.parametrize('extra, name', [
    (['-p', 'rate_hz:=0'], 'rate_hz'),
    (['-p', 'min_angle:=2.0'], 'min_angle'),
    (['-p', "joint_name:=''"], 'joint_name'),
    (['-p', 'csv_path:=/nonexistent.csv'], 'csv_path'),
    (['-p', 'loop:=3'], 'loop'),
    (['-p', 'excitation_constant:=1.5'], 'excitation_constant'),
])
def test_source_bad_value_exits_2(extra, name):
    r = run_to_exit([SOURCE, '--ros-args', *extra])
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    assert name in r.stderr.strip().splitlines()[-1]


def test_source_takes_integer_literals_for_doubles(ctx):
    rx = rclpy.create_node('int_literal_rx')
    got = []
    rx.create_subscription(JointState, '/joint_states', got.append, 100)
    src = start([SOURCE, '--ros-args', '-p', 'rate_hz:=100', '-p', 'cycles:=1',
                 '-p', 'frequency_hz:=2', '-p', 'wait_for:=int_literal_rx',
                 '-p', 'wait_for_subscriber_s:=20'])
    end = time.monotonic() + 30
    while src.poll() is None and time.monotonic() < end:
        rclpy.spin_once(rx, timeout_sec=0.05)
    for _ in range(10):
        rclpy.spin_once(rx, timeout_sec=0.05)
    code, log = stop(src)
    rx.destroy_node()
    assert code == 0, log[-2000:]
    assert len(got) > 20  # a half-second cycle at 100 Hz


@pytest.mark.parametrize('b0', [0.0, 0.001, 0.005, 0.01, 0.03])
def test_b0_at_start_either_runs_or_exits_2_naming_b0(ctx, b0):
    proc = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '-p', f'deltoid.b0:={b0}'])
    peer = Peer(name=f'b0_peer_{int(b0 * 1e4)}')
    end = time.monotonic() + 20
    while proc.poll() is None and time.monotonic() < end and not peer.states:
        peer.js.publish(joint_state(1, int(1e6 * (end - time.monotonic()))))
        peer.spin_until(lambda: bool(peer.states), 0.1)
    if proc.poll() is not None:
        code, log = stop(proc)
        peer.close()
        assert b0 > 0.0, 'the thesis deltoid (b0 = 0) must run'
        assert code == 2 and 'deltoid.b0' in log and 'cut into the surface' in log
        return
    cfg = load_muscles(thesis_config_path())[0]
    for k, th in enumerate((cfg.min_angle, 0.0, 0.8, 1.5, cfg.max_angle)):
        out = peer.send(joint_state(100 + k, positions=(th,)))
        assert out.status == MuscleState.OK, out.status_message
    peer.close()
    code, log = stop(proc)
    assert code == 0, log[-2000:]


# ---------------------------------------------------------------- streams


def test_stamp_jump_back_is_a_restart_answered_at_once(live):
    node, peer = live
    for k in range(10):
        assert peer.send(joint_state(1000, k * 10_000_000, positions=(0.3 + 0.01 * k,))).status \
            == MuscleState.OK
    out = peer.send(joint_state(10, positions=(0.9,)))  # bag loop: 1000 s -> 10 s
    assert out.status == MuscleState.OK, out.status_message
    assert (out.header.stamp.sec, out.joint_velocity) == (10, 0.0)
    ref = Tracker(load_muscles(thesis_config_path())[0].model()).update(0.9)
    assert out.length == pytest.approx(ref.pose.length, rel=1e-12)
    assert node.muscles['deltoid'].channel.restarts == 1
    assert peer.send(joint_state(10, 10_000_000, positions=(0.91,))).status == MuscleState.OK
    out = peer.send(joint_state(10, 10_000_000, positions=(0.91,)))
    assert out.status == MuscleState.BAD_INPUT and 'repeats' in out.status_message


def test_zero_stamps_get_the_receive_time(live):
    _, peer = live
    before = time.time()
    outs = [peer.send(joint_state(0, positions=(0.4 + 0.01 * k,))) for k in range(3)]
    stamps = [o.header.stamp.sec + 1e-9 * o.header.stamp.nanosec for o in outs]
    assert all(o.status == MuscleState.OK for o in outs), [o.status_message for o in outs]
    assert stamps == sorted(stamps) and len(set(stamps)) == 3
    assert before - 1.0 < stamps[0] < time.time() + 1.0


def test_only_messages_naming_the_joint_are_answered(live):
    node, peer = live
    n0 = len(peer.states)
    arm = [joint_state(2000 + k, names=('shoulder_abduction', 'elbow'),
                       positions=(0.2 + 0.05 * k, 1.0)) for k in range(10)]
    gripper = [joint_state(2000 + k, 500, names=('finger_left', 'finger_right'),
                           positions=(0.01, 0.01)) for k in range(10)]
    head = joint_state(0, names=(), positions=())  # empty arrays: names no joint
    for a, g in zip(arm, gripper):
        peer.js.publish(a)
        peer.js.publish(g)
        peer.js.publish(head)
    assert peer.spin_until(lambda: len(peer.states) >= n0 + 10)
    peer.spin_until(lambda: False, 0.5)
    new = peer.states[n0:]
    assert [o.header.stamp.sec for o in new] == [2000 + k for k in range(10)]
    assert all(o.header.stamp.nanosec == 0 and o.status == MuscleState.OK for o in new)
    assert node.counts.skipped >= 20


# ---------------------------------------------------------------- naming


def test_namespace_moves_input_and_outputs(ctx):
    proc = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '-r', '__ns:=/left'])
    src = start([SOURCE, '--ros-args', '-r', '__ns:=/left', '-p', 'cycles:=0',
                 '-p', 'wait_for_subscriber_s:=30'])
    peer = Peer(name='ns_peer', js_topic='/unused', state_topic='/left/deltoid/state')
    try:
        assert peer.spin_until(lambda: len(peer.states) > 20, 30.0)
        topics = dict(peer.node.get_topic_names_and_types())
        assert '/left/joint_states' in topics and '/left/deltoid/excitation' in topics
        assert '/joint_states' not in topics and '/deltoid/state' not in topics
        assert all(o.status == MuscleState.OK for o in peer.states[5:])
    finally:
        peer.close()
        stop(src)
        code, _ = stop(proc)
    assert code == 0


def test_remapped_input(ctx):
    proc = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD,
                  '-r', 'joint_states:=/robot/joint_states'])
    peer = Peer(name='remap_peer', js_topic='/robot/joint_states')
    try:
        peer.connect()
        assert peer.send(joint_state(50, positions=(0.7,))).status == MuscleState.OK
    finally:
        peer.close()
        code, _ = stop(proc)
    assert code == 0


def test_two_renamed_nodes_report_distinct_diagnostics(ctx, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray

    old = tmp_path / 'old_key.yaml'
    old.write_text('thickwrap_node:\n  ros__parameters:\n    contour_rate_hz: 5.0\n')
    a = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '-r', '__node:=tw_a',
               '--params-file', str(old)])
    b = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '-r', '__node:=tw_b',
               '-r', '__ns:=/right'])
    rx = rclpy.create_node('diag_rx')
    seen = {}
    rx.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: seen.update({s.name: s.hardware_id for s in m.status}), 10,
    )
    end = time.monotonic() + 30
    while len(seen) < 6 and time.monotonic() < end:
        rclpy.spin_once(rx, timeout_sec=0.1)
    rx.destroy_node()
    _, log_a = stop(a)
    stop(b)
    assert seen == {  # a status per muscle and per input topic
        '/tw_a: deltoid': '/tw_a', '/tw_a: /joint_states': '/tw_a',
        '/tw_a: /deltoid/excitation': '/tw_a',
        '/right/tw_b: deltoid': '/right/tw_b',
        '/right/tw_b: /right/joint_states': '/right/tw_b',
        '/right/tw_b: /right/deltoid/excitation': '/right/tw_b',
    }
    # the file keyed by the old name does not apply to /tw_a: the node says so
    assert 'has no entry for /tw_a' in log_a


# ---------------------------------------------------------------- runtime parameters


def set_remote(peer, params):
    """Set parameters through the node's SetParameters service, over DDS."""
    client = AsyncParameterClient(peer.node, 'thickwrap_node')
    assert client.wait_for_services(10.0)
    fut = client.set_parameters(params)
    assert peer.spin_until(fut.done, 30.0)
    return fut.result().results


def test_every_runtime_parameter_is_applied_and_every_read_only_refused(live):
    node, peer = live
    runtime = {n for n, s in NODE_PARAMS.items() if s.runtime}
    assert runtime == {'frame_id', 'contour_rate_hz', 'stamp_source', 'max_joint_velocity',
                       'max_sample_age'}
    fixed = {'surfaces', 'muscles', 'humeral_head.shape', 'deltoid.surface', 'deltoid.profile'}
    for name, spec, _ in model_file.parameters(node.model):
        assert spec.runtime == (name not in fixed), name
    # read-only ones are refused, with a reason
    for name, value in (('rrd_path', '/tmp/x.rrd'), ('integrator', 'bogus'),
                        ('integrator', 'reference'), ('muscles', ['a', 'b']),
                        ('deltoid.profile', 'cone')):
        res = set_remote(peer, [Parameter(name, value=value)])[0]
        assert not res.successful and res.reason, name
    # invalid runtime values are refused, with the name in the reason
    for name, value in (('joint.name', ''), ('frame_id', ''), ('contour_rate_hz', 0.0),
                        ('stamp_source', 'gps'), ('max_joint_velocity', -1.0),
                        ('max_sample_age', -1.0), ('deltoid.nu', 0.7), ('deltoid.l0', 'long'),
                        ('joint.min_angle', 2.0), ('humeral_head.a2', 0.0)):
        res = set_remote(peer, [Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason, (name, res.reason)
    # the reported crash: bmax 0.05 is fine, then b0 0.04 cannot be posed
    assert set_remote(peer, [Parameter('deltoid.bmax', value=0.05)])[0].successful
    res = set_remote(peer, [Parameter('deltoid.b0', value=0.04)])[0]
    assert not res.successful and 'deltoid.b0' in res.reason and 'cut into' in res.reason
    out = peer.send(joint_state(3000, positions=(0.5,)))
    assert out.status == MuscleState.OK
    cfg = load_muscles(thesis_config_path())[0]
    ref = Tracker(cfg.with_values(bmax=0.05).model()).update(0.5)
    assert out.length == pytest.approx(ref.pose.length, rel=1e-12)
    # frame_id, then a Hill field (integer literal): both visible in the next message
    f_before = peer.send(joint_state(3001, positions=(0.5,))).force
    assert set_remote(peer, [Parameter('frame_id', value='torso')])[0].successful
    assert set_remote(peer, [Parameter('deltoid.max_isometric_force', value=2 * 1142)])[0] \
        .successful
    out = peer.send(joint_state(3002, positions=(0.5,)))
    assert out.header.frame_id == 'torso'
    assert out.force == pytest.approx(
        f_before * 2 * 1142 / cfg.hill.max_isometric_force, rel=1e-9
    )
    # the shared surface: a change reaches the muscle and is checked by a trial solve
    res = set_remote(peer, [Parameter('humeral_head.a1', value=0.5)])[0]
    assert not res.successful and 'humeral_head.a1' in res.reason
    assert set_remote(peer, [Parameter('humeral_head.a1', value=0.041)])[0].successful
    out = peer.send(joint_state(3002, 500_000_000, positions=(0.5,)))
    head = dataclasses.replace(cfg.surface, a1=0.041)
    want = Tracker(dataclasses.replace(cfg.with_values(bmax=0.05), surface=head).model())
    assert out.length == pytest.approx(want.update(0.5).pose.length, rel=1e-12)
    # contour rate: the timer is recreated at the new period
    assert set_remote(peer, [Parameter('contour_rate_hz', value=4)])[0].successful
    assert node._contour_timer.timer_period_ns == 250_000_000
    # max_sample_age: the reader drops what waited longer
    assert set_remote(peer, [Parameter('max_sample_age', value=0.25)])[0].successful
    assert node.reader.stale_after_s == node.max_sample_age == 0.25
    # max_joint_velocity: a faster sample becomes BAD_INPUT
    assert set_remote(peer, [Parameter('max_joint_velocity', value=1.0)])[0].successful
    out = peer.send(joint_state(3003, positions=(0.5,), velocity=2.0))
    assert out.status == MuscleState.BAD_INPUT and 'max_joint_velocity' in out.status_message
    # stamp_source: receive time instead of the header
    assert set_remote(peer, [Parameter('stamp_source', value='receive')])[0].successful
    out = peer.send(joint_state(3004, positions=(0.5,)))
    assert out.status == MuscleState.OK and abs(out.header.stamp.sec - time.time()) < 5
    # joint.name: the old joint is skipped, the new one answered
    assert set_remote(peer, [Parameter('joint.name', value='arm_abduction')])[0].successful
    assert peer.send(joint_state(3005, positions=(0.5,)), expect_answer=False) is None
    out = peer.send(joint_state(3006, names=('arm_abduction',), positions=(0.6,)))
    assert out.status == MuscleState.OK


def test_sim_clock_jumping_back_resets_the_streams(ctx):
    from rosgraph_msgs.msg import Clock

    node = ThickWrapNode(parameter_overrides=[Parameter('rrd_path', value=''),
                                              Parameter('use_sim_time', value=True)])
    node.reader.start()
    peer = Peer(name='clock_peer', nodes=(node,))
    clock = peer.node.create_publisher(Clock, '/clock', 10)

    def ch():  # replaced on reconfiguration
        return node.muscles['deltoid'].channel.channel

    def tick(sec):
        msg = Clock()
        msg.clock.sec = sec
        for _ in range(50):
            clock.publish(msg)
            peer.spin_until(lambda: False, 0.05)
            if node.get_clock().now().nanoseconds // 10**9 == sec:
                return
        raise AssertionError(f'/clock {sec} s never arrived')

    try:
        tick(1000)
        peer.connect()
        peer.send(joint_state(1000, 500, positions=(0.5,)))
        assert ch().last_t is not None
        tick(10)  # a simulator reset
        assert peer.spin_until(lambda: ch().last_t is None, 5.0)
        out = peer.send(joint_state(1001, positions=(0.6,)))
        assert out.status == MuscleState.OK and out.joint_velocity == 0.0  # a fresh stream
    finally:
        peer.close()
        node.reader.stop()
        node.destroy_node()


def test_markers_have_stable_ids_and_a_colour_per_muscle(ctx):
    from visualization_msgs.msg import Marker, MarkerArray

    base = load_muscles(thesis_config_path())[0].with_values(bmax=0.025).block()
    copy = [Parameter(f'copy.{k}', value=v) for k, v in base.items()]
    node = ThickWrapNode(parameter_overrides=[
        Parameter('rrd_path', value=''), Parameter('muscles', value=['deltoid', 'copy']), *copy,
    ])
    node.reader.start()
    peer = Peer(name='marker_peer', nodes=(node,))
    arrays = []
    peer.node.create_subscription(MarkerArray, '/markers', arrays.append, 10)
    try:
        peer.connect()
        keys = []
        for k, th in enumerate((0.3, 1.2)):
            n = len(arrays)
            peer.send(joint_state(4000 + k, positions=(th,)))
            assert peer.spin_until(lambda: len(arrays) > n, 5.0)
            arr = arrays[-1]
            keys.append(sorted((m.ns, m.id) for m in arr.markers))
        assert keys[0] == keys[1] == sorted([('bone', 0), ('humerus', 0), ('humerus', 1),
                                             ('deltoid', 0), ('deltoid', 1), ('copy', 0),
                                             ('copy', 1)])
        by = {(m.ns, m.id): m for m in arrays[-1].markers}
        assert by[('deltoid', 0)].color != by[('copy', 0)].color
        assert by[('deltoid', 0)].type == Marker.LINE_STRIP and len(by[('bone', 0)].points) > 50
        text = by[('deltoid', 1)]
        assert text.type == Marker.TEXT_VIEW_FACING and 'moment arm' in text.text
        ref = Tracker(load_muscles(thesis_config_path())[0].model()).update(1.2)
        assert f'{100 * ref.moment_arm:.2f} cm' in text.text
        assert (text.pose.position.x, text.pose.position.y) == pytest.approx(ref.pose.i)
        assert all(m.header.frame_id == 'shoulder' for m in arrays[-1].markers)
        # joint_torque: the joint's state with the sum of the muscles' torques as effort
        torques, states = [], {}
        peer.node.create_subscription(JointState, '/joint_torque', torques.append, 10)
        for topic in ('/deltoid/state', '/copy/state'):
            peer.node.create_subscription(
                MuscleState, topic, lambda m: states.setdefault(m.name, []).append(m), 10
            )
        until_torque(peer, torques, 4004)
        peer.js.publish(joint_state(4010, 250, positions=(0.7,), velocity=0.3))

        def stamped(msgs):
            return [m for m in msgs if (m.header.stamp.sec, m.header.stamp.nanosec) == (4010, 250)]

        assert peer.spin_until(lambda: stamped(torques) and all(
            stamped(states.get(m, [])) for m in ('deltoid', 'copy')), 5.0)
        tq = stamped(torques)[0]
        d, c = stamped(states['deltoid'])[0], stamped(states['copy'])[0]
        assert list(tq.name) == ['shoulder_abduction'] and list(tq.position) == [0.7]
        assert list(tq.velocity) == [0.3]
        assert d.torque != c.torque
        assert tq.effort[0] == pytest.approx(d.torque + c.torque, rel=1e-15)
    finally:
        peer.close()
        node.reader.stop()
        node.destroy_node()


def test_the_shoulder_preset_runs_in_the_node_with_the_net_torque(ctx):
    """config/shoulder.yaml: two muscles over one head, each published, and their sum."""
    path = os.path.join(ROOT, 'config', 'shoulder.yaml')
    mf = load_model(path)
    proc = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '--params-file', path])
    peer = Peer(name='shoulder_peer', state_topic='/unused/state')
    torques, states = [], {m: {} for m in mf.muscle_names}
    peer.node.create_subscription(JointState, '/joint_torque', torques.append, 10)
    for m in mf.muscle_names:
        peer.node.create_subscription(
            MuscleState, f'/{m}/state',
            lambda msg, m=m: states[m].setdefault(msg.header.stamp.sec, msg), 100,
        )
    drives = [peer.node.create_publisher(Float64, f'/{m}/excitation', 10)
              for m in mf.muscle_names]
    try:
        ready = peer.spin_until(lambda: peer.js.get_subscription_count() > 0, 20.0)
        assert ready, stop(proc)[1][-2000:]
        for pub in drives:
            peer.spin_until(lambda: pub.get_subscription_count() > 0, 10.0)
            pub.publish(Float64(data=1.0))
        until_torque(peer, torques, 4990, names=(mf.joint.name,), theta=0.1)
        for k, th in enumerate((0.1, 0.8, 1.6)):
            sec = 5000 + k
            peer.js.publish(joint_state(sec, names=(mf.joint.name,), positions=(th,)))
            assert peer.spin_until(
                lambda: all(sec in v for v in states.values())
                and any(t.header.stamp.sec == sec for t in torques), 5.0
            )
            outs = [states[m][sec] for m in mf.muscle_names]
            assert all(o.status == MuscleState.OK for o in outs), [o.status_message for o in outs]
            for m, o in zip(mf.muscles, outs):
                assert o.length == pytest.approx(m.tracker().update(th).pose.length, rel=1e-12)
            tq = next(t for t in torques if t.header.stamp.sec == sec)
            assert list(tq.name) == [mf.joint.name]
            assert tq.effort[0] == pytest.approx(sum(o.torque for o in outs), rel=1e-15)
            if k:  # activated after the first second
                assert outs[0].torque > 0.0 and outs[0].torque != outs[1].torque
    finally:
        peer.close()
        code, log = stop(proc)
    assert code == 0, log[-2000:]


# ---------------------------------------------------------------- stopped by a signal


def test_the_executables_leave_signals_to_python_not_to_rclpy():
    """The handler of rclpy would shut the context down under the node's threads (ros_init)."""
    code = (
        'import signal; from thickwrap_ros.ros import init as ros_init; ros_init.init(); '
        'from rclpy.signals import get_current_signal_handlers_options as g; '
        'print(g().name, signal.getsignal(signal.SIGINT) is ros_init._interrupt, '
        'signal.getsignal(signal.SIGTERM) is ros_init._interrupt)'
    )
    out = run_to_exit(['python3', '-c', code], timeout=30)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['NO', 'True', 'True']


SIGNAL_IN_EXECUTOR_INIT = """
import gc, os, signal, sys
import rclpy
from rclpy.executors import SingleThreadedExecutor
from thickwrap_ros.ros import init as ros_init


class Interrupted(SingleThreadedExecutor):
    def __init__(self):
        os.kill(os.getpid(), signal.SIGINT)  # raised at the next bytecode, inside __init__
        super().__init__()


ros_init.init()
node = rclpy.create_node('held')
if sys.argv[1] == 'held':
    ros_init.SingleThreadedExecutor = Interrupted
    build = ros_init.executor
else:
    build = lambda node: Interrupted().add_node(node)
try:
    build(node)
    print('no interrupt')
except KeyboardInterrupt:
    print('interrupted')
gc.collect()
node.destroy_node()
rclpy.try_shutdown()
"""


@pytest.mark.parametrize('mode', ['held', 'plain'])
def test_a_signal_while_the_executor_is_built_is_raised_once_it_is_whole(mode):
    """A signal inside Executor.__init__: held, it is raised after; plain, __del__ fails."""
    out = run_to_exit(['python3', '-c', SIGNAL_IN_EXECUTOR_INIT, mode], timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['interrupted'], out.stdout
    # the plain construction shows what the hold prevents, so this test can tell them apart
    assert ('Exception ignored' in out.stderr) == (mode == 'plain'), out.stderr


def test_a_signal_while_streaming_at_1_khz_always_ends_the_node_cleanly():
    """SIGINT or SIGTERM at any moment of a 1 kHz stream, two muscles: exit 0, no crash."""
    path = os.path.join(ROOT, 'config', 'shoulder.yaml')
    src = start([SOURCE, '--ros-args', '-p', 'rate_hz:=1000.0', '-p', 'cycles:=0.0'])
    results = []
    try:
        for k, delay in enumerate((0.0, 0.1, 0.25, 0.4, 0.7, 1.0, 1.3, 1.6)):
            proc = subprocess.Popen(
                [NODE, '--ros-args', *THESIS_ARGS, *NO_RRD, '--params-file', path],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            )
            line, end = '', time.monotonic() + 30.0
            while 'ready' not in line and time.monotonic() < end and proc.poll() is None:
                line = proc.stdout.readline()
            time.sleep(delay)
            proc.send_signal(signal.SIGTERM if k % 2 else signal.SIGINT)
            out, _ = proc.communicate(timeout=30)
            results.append((proc.returncode, out[-1500:]))
    finally:
        stop(src)
    assert [code for code, _ in results] == [0] * len(results), results
    assert not [log for _, log in results if 'Traceback' in log or 'terminate' in log], results


# ---------------------------------------------------------------- what a user is told


def test_an_undeclared_key_set_at_runtime_is_refused_by_its_name(live):
    node, peer = live
    res = set_remote(peer, [Parameter('deltoid.tan_alpha', value=0.1)])[0]
    assert not res.successful
    assert res.reason.startswith('deltoid.tan_alpha is not a parameter of thickwrap_node')
    assert 'deltoid.bmax' in res.reason  # the block's own keys, to choose from
    res = set_remote(peer, [Parameter('colour', value='red')])[0]
    assert not res.successful and 'colour is not a parameter' in res.reason


def test_a_joint_axis_that_makes_the_model_3d_is_refused_at_runtime(live):
    node, peer = live
    res = set_remote(peer, [Parameter('joint.axis', value=[0.0, 0.0, 1.0])])[0]
    assert not res.successful
    assert 'makes it a 3-D muscle' in res.reason and 'restart it' in res.reason
    assert tuple(node.model.joint.axis) == (0.0, 0.0, -1.0)  # the model as it was


def test_every_stream_restart_is_logged(ctx):
    proc = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD])
    peer = Peer(name='restart_peer')
    peer.connect()
    for k, sec in enumerate((500, 100, 50)):  # two stamps that go back: two restarts
        if k:
            peer.spin_until(lambda: False, 1.5)  # past the log's 1 s throttle
        peer.send(joint_state(sec, positions=(0.5,)))
    peer.close()
    code, log = stop(proc)
    assert code == 0, log[-2000:]
    restarts = [line for line in log.splitlines() if 'stream restarted' in line]
    assert len(restarts) == 2, log[-3000:]
    assert 'restart 1)' in restarts[0] and 'restart 2)' in restarts[1]


def test_the_node_says_what_it_received_and_answered_at_shutdown(ctx):
    proc = start([NODE, '--ros-args', *THESIS_ARGS, *NO_RRD])
    peer = Peer(name='summary_peer')
    sent = peer.connect()
    for k in range(5):
        peer.send(joint_state(100 + k, positions=(0.5,)))
    peer.send(joint_state(200, names=('elbow',)), expect_answer=False)
    peer.close()
    code, log = stop(proc)
    assert code == 0, log[-2000:]
    # (the node may have answered a connecting message before the peer's answers matched)
    said = re.search('/joint_states: received (\\d+) JointState messages: answered (\\d+), '
                     "skipped 1 \\(without 'shoulder_abduction'\\), refused 0 \\(bad input\\)",
                     log)
    assert said, log[-2000:]
    received, answered = int(said.group(1)), int(said.group(2))
    assert received == answered + 1 and answered >= sent + 5
    assert f'states published: deltoid {answered} ({answered} OK)' in log, log[-2000:]


def test_the_source_can_refuse_to_start_without_its_subscriber():
    r = run_to_exit([SOURCE, '--ros-args', '-p', 'wait_for:=nobody_here',
                     '-p', 'wait_for_subscriber_s:=1.0', '-p', 'require_subscriber:=true'],
                    timeout=120)
    assert r.returncode == 1, r.stderr[-2000:]
    assert "no node 'nobody_here' subscribed to /joint_states within" in r.stderr
    assert 'published 0 JointState messages' in r.stderr


def test_the_source_on_sim_time_warns_while_no_clock_comes():
    proc = subprocess.Popen(
        [SOURCE, '--ros-args', '-p', 'use_sim_time:=true', '-r', '__ns:=/no_clock'],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any('no /clock' in x for x in lines):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    reader.join(timeout=10)
    text = ''.join(lines)
    assert 'use_sim_time is true but no /clock has arrived' in text, text[-2000:]

"""The node over real rclpy and DDS, the interface build, and the demo's .rrd."""

import math
import os
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support import ROOT, THESIS_ARGS
from thickwrap_msgs.msg import MuscleContour, MuscleState

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.ros.node import ThickWrapNode
from thickwrap_ros.solver.tracker import Tracker

pytestmark = pytest.mark.dds  # every test here starts a ROS node


@pytest.fixture()
def ros():
    rclpy.init(args=['--ros-args', *THESIS_ARGS])
    node = ThickWrapNode(
        parameter_overrides=[
            Parameter('rrd_path', value=''),
            Parameter('contour_rate_hz', value=50.0),
        ]
    )
    node.reader.start()
    peer = rclpy.create_node('thickwrap_test_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(peer)
    got = {'state': [], 'contour': []}
    peer.create_subscription(MuscleState, '/deltoid/state', got['state'].append, 100)
    peer.create_subscription(MuscleContour, '/deltoid/contour', got['contour'].append, 10)
    js = peer.create_publisher(JointState, '/joint_states', 10)
    act = peer.create_publisher(Float64, '/deltoid/excitation', 10)

    def spin_until(pred, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            ex.spin_once(timeout_sec=0.02)
        return pred()

    def send(theta, name='shoulder_abduction', sec=1, nanosec=0, velocity=None):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        m.name = [name]
        m.position = [float(theta)]
        if velocity is not None:
            m.velocity = [float(velocity)]
        n = len(got['state'])

        def answers():
            return [s for s in got['state'][n:]
                    if (s.header.stamp.sec, s.header.stamp.nanosec) == (sec, nanosec)]

        # discovery: resend until the node answers this stamp (a late answer to an earlier
        # copy of the last message is not this one's); the answer to the first copy counts
        for _ in range(100):
            js.publish(m)
            if spin_until(lambda: bool(answers()), 0.1):
                break
        return answers()[0]

    yield {'node': node, 'peer': peer, 'send': send, 'act': act, 'got': got,
           'spin_until': spin_until}
    ex.shutdown()
    node.reader.stop()
    node.close()
    node.destroy_node()
    peer.destroy_node()
    rclpy.try_shutdown()


def test_state_matches_solver(ros):
    out = ros['send'](0.6, sec=12, nanosec=345, velocity=0.5)
    ref = Tracker(load_muscles(thesis_config_path())[0].model()).update(0.6, 0.5)
    assert out.status == MuscleState.OK, out.status_message
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (12, 345)
    assert (out.joint_position, out.joint_velocity) == (0.6, 0.5)  # the inputs it used
    assert out.length == pytest.approx(ref.pose.length, rel=1e-12)
    assert out.moment_arm == pytest.approx(ref.moment_arm, rel=1e-9)
    assert out.line_of_action_moment_arm == pytest.approx(ref.line_of_action_moment_arm, rel=1e-9)
    assert out.length_rate == pytest.approx(-ref.moment_arm * 0.5, rel=1e-9)
    assert out.in_contact and out.wrap_angle > 0


def test_contour_carries_latest_pose(ros):
    ros['send'](0.3, sec=2)
    ros['send'](0.9, sec=3)
    got = ros['got']
    assert ros['spin_until'](lambda: any(c.header.stamp.sec == 3 for c in got['contour']))
    c = [c for c in got['contour'] if c.header.stamp.sec == 3][-1]
    model = load_muscles(thesis_config_path())[0].model()
    ref = model.contour(model.solve(0.9))
    assert len(c.centerline) == ref.shape[1]
    for k, pts in enumerate((c.centerline, c.outer_boundary, c.inner_boundary)):
        assert [p.x for p in pts] == pytest.approx(list(ref[k, :, 0]), abs=1e-12)
        assert [p.y for p in pts] == pytest.approx(list(ref[k, :, 1]), abs=1e-12)


def test_excitation_is_carried(ros):
    ros['act'].publish(Float64(data=0.25))
    ros['spin_until'](lambda: ros['node'].muscles['deltoid'].excitation == 0.25, 5.0)
    out = ros['send'](0.4, sec=4)
    assert out.excitation == pytest.approx(0.25)
    ros['act'].publish(Float64(data=3.0))  # clamped
    ros['spin_until'](lambda: ros['node'].muscles['deltoid'].excitation == 1.0, 5.0)
    assert ros['send'](0.4, sec=5).excitation == 1.0


def test_force_and_torque_arrive(ros):
    ros['act'].publish(Float64(data=0.0))
    ros['spin_until'](lambda: ros['node'].muscles['deltoid'].excitation == 0.0, 5.0)
    out = ros['send'](0.0, sec=20)
    ros['send'](0.0, sec=21)
    out = ros['send'](0.0, sec=22)
    assert out.activation == 0.0
    assert out.force == out.passive_force > 0  # stretched past optimum: passive only
    ros['act'].publish(Float64(data=1.0))
    ros['spin_until'](lambda: ros['node'].muscles['deltoid'].excitation == 1.0, 5.0)
    ros['send'](0.8, sec=23)
    out = ros['send'](0.8, sec=24)  # 1 s later: activation has settled
    assert out.activation == pytest.approx(1.0, abs=1e-9)
    assert out.force > out.passive_force
    assert out.torque == pytest.approx(out.force * out.moment_arm, rel=1e-12) and out.torque > 0


def test_bad_input_gives_status_and_recovers(ros):
    out = ros['send'](math.nan, sec=7)
    assert out.status == MuscleState.BAD_INPUT
    out = ros['send'](3.0, sec=8)
    assert out.status == MuscleState.OUT_OF_RANGE
    for o in ros['got']['state']:
        assert all(
            math.isfinite(v)
            for v in (
                o.length,
                o.length_rate,
                o.moment_arm,
                o.line_of_action_moment_arm,
                o.strain,
                o.wrap_angle,
            )
        )
    out = ros['send'](0.5, sec=9)
    assert out.status == MuscleState.OK and out.length > 0.15


def test_runtime_parameter_changes_are_validated(ros):
    node = ros['node']
    res = node.set_parameters([Parameter('deltoid.nu', value=0.7)])[0]
    assert not res.successful and 'deltoid.nu' in res.reason
    res = node.set_parameters([Parameter('deltoid.origin', value=[0.0, 0.0])])[0]
    assert not res.successful and 'inside' in res.reason
    before = ros['send'](0.5, sec=400).length
    res = node.set_parameters([Parameter('deltoid.bmax', value=0.02)])[0]
    assert res.successful, res.reason
    after = ros['send'](0.5, sec=401)
    assert after.status == MuscleState.OK and after.length != pytest.approx(before, abs=1e-6)
    ref = Tracker(load_muscles(thesis_config_path())[0].with_values(bmax=0.02).model()).update(0.5)
    assert after.length == pytest.approx(ref.pose.length, rel=1e-12)


def test_invalid_parameter_refused_at_start():
    exe = os.path.join(ROOT, 'install', 'thickwrap_ros', 'lib', 'thickwrap_ros', 'thickwrap_node')
    r = subprocess.run(
        [exe, '--ros-args', *THESIS_ARGS, '-p', 'deltoid.nu:=0.7', '-p', "rrd_path:=''"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0
    assert 'deltoid.nu' in r.stderr
    r = subprocess.run(
        [exe, '--ros-args', *THESIS_ARGS, '-p', 'deltoid.origin:=[0.0, 0.0]',
         '-p', "rrd_path:=''"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and 'deltoid.origin' in r.stderr and 'inside' in r.stderr


def test_interface_package_builds_from_clean_tree(tmp_path):
    env = dict(os.environ)
    venv = os.path.join(ROOT, '.venv')
    env['CMAKE_PREFIX_PATH'] = venv
    env['AMENT_PREFIX_PATH'] = venv
    r = subprocess.run(
        [
            'colcon',
            'build',
            '--base-paths',
            os.path.join(ROOT, 'msg_defs'),
            '--build-base',
            str(tmp_path / 'build'),
            '--install-base',
            str(tmp_path / 'install'),
            '--cmake-args',
            f'-DPython3_EXECUTABLE={sys.executable}',
            '-DBUILD_TESTING=OFF',
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    gen = (
        tmp_path
        / 'install'
        / 'thickwrap_msgs'
        / 'lib'
        / 'python3.11'
        / 'site-packages'
        / 'thickwrap_msgs'
        / 'msg'
    )
    assert (gen / '_muscle_state.py').exists() and (gen / '_muscle_contour.py').exists()


def test_every_bad_input_gets_a_status_and_no_nan(ros):
    send, got = ros['send'], ros['got']
    peer = ros['peer']
    js = peer.create_publisher(JointState, '/joint_states', 10)

    def raw(msg):
        n = len(got['state'])
        for _ in range(100):
            js.publish(msg)
            if ros['spin_until'](lambda: len(got['state']) > n, 0.1):
                break
        return got['state'][n]

    assert send(0.5, sec=100).status == MuscleState.OK
    assert send(math.inf, sec=101).status == MuscleState.BAD_INPUT
    assert send(-math.inf, sec=102).status == MuscleState.BAD_INPUT
    m = JointState()
    m.header.stamp.sec = 104
    m.name = ['shoulder_abduction', 'elbow']
    m.position = [0.3]
    out = raw(m)
    assert out.status == MuscleState.BAD_INPUT and 'positions' in out.status_message
    assert send(50.0, sec=105).status == MuscleState.OUT_OF_RANGE
    assert send(0.5, sec=105).status == MuscleState.BAD_INPUT  # stamp repeated
    out = send(0.5, sec=99)  # stamp went back: a new stream, answered from its first sample
    assert out.status == MuscleState.OK and out.header.stamp.sec == 99
    for a in (math.nan, -0.5, 7.0):
        ros['act'].publish(Float64(data=a))
    ros['spin_until'](lambda: False, 0.5)
    act = ros['node'].muscles['deltoid'].excitation
    assert 0.0 <= act <= 1.0
    # a burst at 10 kHz: the node stays up and answers what it takes
    n = len(got['state'])
    for k in range(2000):
        m = JointState()
        m.header.stamp.sec = 200
        m.header.stamp.nanosec = k * 100_000
        m.name = ['shoulder_abduction']
        m.position = [0.2 + 1e-4 * k]
        js.publish(m)
    ros['spin_until'](lambda: len(got['state']) >= n + 2000, 10.0)
    assert len(got['state']) > n
    out = send(0.7, sec=300)
    assert out.status == MuscleState.OK and out.length > 0.15  # recovery
    ref = Tracker(load_muscles(thesis_config_path())[0].model()).update(0.7)
    assert out.length == pytest.approx(ref.pose.length, rel=1e-12)
    numeric = (
        'length',
        'length_rate',
        'moment_arm',
        'line_of_action_moment_arm',
        'strain',
        'excitation',
        'wrap_angle',
        'activation',
        'joint_position',
        'joint_velocity',
        'force',
        'passive_force',
        'torque',
        'normalized_fiber_length',
    )
    for o in got['state']:
        assert all(math.isfinite(getattr(o, f)) for f in numeric)
        assert (o.status == MuscleState.OK) == (o.status_message == '')


def test_sigterm_leaves_a_complete_recording(tmp_path):
    from rerun.chunk import RrdReader

    exe = os.path.join(ROOT, 'install', 'thickwrap_ros', 'lib', 'thickwrap_ros')
    rrd = tmp_path / 'run.rrd'
    node = subprocess.Popen(
        [os.path.join(exe, 'thickwrap_node'), '--ros-args', *THESIS_ARGS,
         '-p', f'rrd_path:={rrd}'],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    src = subprocess.Popen(
        [os.path.join(exe, 'abduction_source'), '--ros-args', '-p', 'cycles:=0.0'],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rclpy.init()
    rx = rclpy.create_node('sigterm_test_receiver')
    states = []
    rx.create_subscription(MuscleState, '/deltoid/state', states.append, 100)
    try:
        end = time.monotonic() + 60.0
        while len(states) < 100 and time.monotonic() < end:
            rclpy.spin_once(rx, timeout_sec=0.05)
        assert len(states) >= 100, 'no states from the node'
        node.send_signal(15)  # SIGTERM mid-run
        _, err = node.communicate(timeout=30)
    finally:
        rx.destroy_node()
        rclpy.try_shutdown()
        src.send_signal(2)
        src.wait(timeout=30)
    assert node.returncode == 0, err[-2000:]
    assert 'recording complete' in err
    n = sum(
        c.to_record_batch().num_rows
        for c in RrdReader(str(rrd)).stream()
        if c.entity_path.endswith('series/length/deltoid')
    )
    assert n > 50


def test_diagnostics_report_counts(ros):
    from diagnostic_msgs.msg import DiagnosticArray

    diags = []
    ros['peer'].create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    ros['send'](0.4, sec=500)
    ros['send'](math.nan, sec=501)
    assert ros['spin_until'](
        lambda: any(
            {kv.key: kv.value for kv in d.status[0].values}.get('failures') == '1'
            for d in diags
        ),
        5.0,
    )
    st = diags[-1].status[0]
    values = {kv.key: kv.value for kv in st.values}
    assert st.name == '/thickwrap_node: deltoid' and int(values['solves']) >= 1
    assert st.hardware_id == '/thickwrap_node'
    assert {'warm_solves', 'cold_solves', 'warm_failures'} <= set(values)

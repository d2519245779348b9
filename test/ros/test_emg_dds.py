"""
EMG-driven muscles over real DDS: raw EMG and a JointState stream in, MuscleState out.

The node runs the shoulder preset with both muscles mapped to channels of the vendored
Delsys Trigno recording (pyomeca, test/data/emg/NOTICE): 2 kHz EMG in messages of 20
samples beside a 1 kHz JointState stream for 20 s (the recording's 4.7 s played over and
over), paced at half real time (stamps 1 ms apart, published 2 ms apart: the node and this
process, which takes three messages a millisecond of stamp time, share the machine). A
probe at 1 kHz, until the node answers with an excitation, makes sure the EMG subscription
is matched; the 2 kHz stream then restarts the chain (a new rate) from its first message.
The reference is the solver's causal chain over each whole channel in one call
(``emg.process_offline``), read at the sample of each JointState's stamp (JointState k at
1 ms steps is EMG sample 2 k).
"""

from dataclasses import replace
import math
import os
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support import CONFIG, JOINT, LIB, ROOT, stop
from thickwrap_msgs.msg import EMG, MuscleState

from thickwrap_ros.model import motion
from thickwrap_ros.model.presets import load_model
from thickwrap_ros.solver import emg
from thickwrap_ros.solver.muscle import muscle_force

pytestmark = pytest.mark.dds  # every test here starts a ROS node

DATA = os.path.join(ROOT, 'test', 'data', 'emg', 'analogs_excerpt.csv')
RATE = 2000.0
BLOCK = 20  # samples per EMG message
LEAD = 10  # EMG messages published ahead of the JointStates they cover
T0 = 1_700_000_000 * 10**9  # stamps at the epoch's size [ns]
PROBE_T0 = T0 - 100 * 10**9  # the probe's stamps, before the stream's
PROBE_RATE = 1000.0
SECONDS = 20.0
PACE = 0.5  # of real time
MAPPING = {'middle_deltoid': 'EMG1', 'supraspinatus': 'EMG7'}


def params():
    out = []
    for m, ch in MAPPING.items():
        out += ['-p', f'{m}.activation_model:=lloyd_besier', '-p', f'{m}.emg_channel:={ch}',
                '-p', f'{m}.emg_calibration_s:=0.5']
    return out


def emg_message(names, x, b, t0=T0, rate=RATE):
    m = EMG()
    period_ns = round(1e9 / rate)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t0 + b * BLOCK * period_ns, 10**9)
    m.channel_names = list(names)
    m.sample_rate = rate
    m.first_sample = b * BLOCK
    m.samples = x[b * BLOCK:(b + 1) * BLOCK].ravel().tolist()
    return m


def joint_message(k, th, vel, t0=T0):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t0 + k * 10**6, 10**9)
    i = k % len(th)
    m.name, m.position, m.velocity = [JOINT], [float(th[i])], [float(vel[i])]
    return m


@pytest.fixture()
def ctx():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_emg_drives_both_shoulder_muscles_as_the_offline_chain(ctx):
    with open(DATA, encoding='utf-8') as fh:
        names = fh.read().splitlines()[3].split(',')
    x = np.tile(np.loadtxt(DATA, delimiter=',', skiprows=5), (5, 1))[:int(SECONDS * RATE)]
    n_js = len(x) // 2  # one JointState per ms
    t = np.arange(n_js) * 1e-3
    model = load_model(os.path.join(CONFIG, 'shoulder.yaml'))
    th, vel, _ = motion.abduction(t, model.joint.min_angle, math.radians(90.0), 0.5)
    node = subprocess.Popen(
        [os.path.join(LIB, 'thickwrap_node'), '--ros-args', '--params-file',
         os.path.join(CONFIG, 'shoulder.yaml'), '-p', "rrd_path:=''", *params()],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    peer = rclpy.create_node('emg_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(peer)
    states = {m: [] for m in MAPPING}
    torques, diagnostics = [], []
    peer.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    for m in MAPPING:
        peer.create_subscription(MuscleState, f'/{m}/state', states[m].append, 10000)
    peer.create_subscription(JointState, '/joint_torque', torques.append, 10000)
    js_pub = peer.create_publisher(JointState, '/joint_states', 1000)
    emg_pub = peer.create_publisher(EMG, '/emg', 1000)
    u_pub = peer.create_publisher(Float64, '/middle_deltoid/excitation', 10)

    def spin(seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            ex.spin_once(timeout_sec=0.002)

    n_blocks = len(x) // BLOCK
    try:
        spin(600.0, lambda: (js_pub.get_subscription_count() > 0
                             and emg_pub.get_subscription_count() > 0) or node.poll() is not None)
        assert node.poll() is None, stop(node)[-3000:]
        b = 0
        while not all(any(st.excitation > 0.0 for st in s) for s in states.values()):
            assert b < 3000 and node.poll() is None, stop(node)[-3000:]
            emg_pub.publish(emg_message(names, x, b, PROBE_T0, PROBE_RATE))
            js_pub.publish(joint_message(20 * b + 19, th, vel, PROBE_T0))
            spin(0.02)
            b += 1
        spin(0.5)
        for s in states.values():
            s.clear()
        torques.clear()
        for b in range(LEAD):
            emg_pub.publish(emg_message(names, x, b))
        for b in range(n_blocks):
            start = time.monotonic()
            if b + LEAD < n_blocks:
                emg_pub.publish(emg_message(names, x, b + LEAD))
            for k in range(b * BLOCK // 2, (b + 1) * BLOCK // 2):  # the 10 ms of block b
                js_pub.publish(joint_message(k, th, vel))
            if b % 50 == 10:
                u_pub.publish(Float64(data=1.0))  # ignored: the muscle is EMG-driven
            spin(max(0.0, 0.01 / PACE - (time.monotonic() - start)))
        spin(20.0, lambda: all(len(s) >= n_js for s in states.values()))
        diagnostics.clear()
        spin(5.0, lambda: bool(diagnostics))
    finally:
        log = stop(node)
        ex.shutdown()
        peer.destroy_node()
    for m, ch in MAPPING.items():
        assert f"{m}: driven by EMG channel '{ch}' on /emg (emg messages; activation " \
               f'lloyd_besier); {m}/excitation is ignored' in log
    assert log.count('middle_deltoid/excitation ignored: the muscle is driven by EMG') == 1
    assert 'EMG sample index jumped' not in log and 'EMG message refused' not in log, log[-3000:]
    assert diagnostics, 'no /diagnostics'
    # one status per muscle (beside it, the input topic's own)
    muscles = [st for st in diagnostics[-1].status if st.name.rsplit(': ', 1)[-1] in MAPPING]
    assert len(muscles) == len(MAPPING), [st.name for st in diagnostics[-1].status]
    for st in muscles:
        v = {kv.key: kv.value for kv in st.values}
        assert (v['emg_dropped'], v['emg_gaps'], v['emg_refused_messages']) == ('0', '0', '0')
        assert int(v['emg_samples']) >= len(x)
    for m in MAPPING:
        assert f'{m}: EMG sample rate changed from 1000 to 2000 Hz: chain restarted' in log
    by_stamp = {}
    for m, ch in MAPPING.items():
        got = [st for st in states[m] if st.header.stamp.sec * 10**9 >= T0]
        assert len(got) >= 0.5 * n_js, (m, len(got), log[-3000:])  # best effort, a busy machine
        cfg = model.muscle(m)
        j = names.index(ch)
        s = replace(cfg.emg, emg_calibration_s=0.5).settings(RATE)  # as the node builds it
        ref = emg.process_offline(x[:, j], s, zero_lag=False)
        d = s.delay_samples
        delayed = np.concatenate((np.zeros(d), ref.excitation))[:len(x)]
        active, worst = 0, 0.0
        for st in got:
            ns = st.header.stamp.sec * 10**9 + st.header.stamp.nanosec
            k, rest = divmod(ns - T0, 10**6)
            assert rest == 0 and st.status == 0, (st.status, st.status_message)
            assert abs(st.activation - ref.activation[2 * k]) <= 1e-9, (m, k)
            assert abs(st.excitation - delayed[2 * k]) <= 1e-9, (m, k)
            f = muscle_force(st.activation, st.length, st.length_rate, cfg.hill)
            assert st.force == pytest.approx(f.force, rel=1e-9, abs=1e-9)
            assert st.torque == pytest.approx(st.force * st.moment_arm, rel=1e-9, abs=1e-12)
            by_stamp.setdefault(ns, []).append(st.torque)
            active += st.activation > 0.05
            worst = max(worst, abs(st.activation - ref.activation[2 * k]))
        print(f'{m}: {len(got)} of {n_js} states, activation > 0.05 in {active}, largest '
              f'|activation - offline| {worst:.1e}')
        assert active > 0.2 * len(got)  # the recording's bursts drive the muscle
    summed = 0
    for msg in torques:
        ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        if len(by_stamp.get(ns, ())) == 2:
            assert msg.effort[0] == pytest.approx(sum(by_stamp[ns]), rel=1e-12, abs=1e-12)
            summed += 1
    assert summed >= 0.5 * n_js  # best effort, as the states above


def test_emg_envelope_publishes_each_muscles_delayed_excitation(ctx):
    with open(DATA, encoding='utf-8') as fh:
        names = fh.read().splitlines()[3].split(',')
    x = np.loadtxt(DATA, delimiter=',', skiprows=5)
    proc = subprocess.Popen(
        [os.path.join(LIB, 'emg_envelope'), '--ros-args', '--params-file',
         os.path.join(CONFIG, 'shoulder.yaml'), '-p', 'middle_deltoid.emg_channel:=EMG8',
         '-p', 'middle_deltoid.emg_calibration_s:=0.2', '-p', 'rate_hz:=200.0'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    peer = rclpy.create_node('emg_envelope_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(peer)
    got = []
    peer.create_subscription(Float64, '/middle_deltoid/excitation', got.append, 1000)
    emg_pub = peer.create_publisher(EMG, '/emg', 1000)

    def spin(seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            ex.spin_once(timeout_sec=0.002)

    n_blocks = 200  # 2 s
    try:
        spin(120.0, lambda: emg_pub.get_subscription_count() > 0 or proc.poll() is not None)
        b = 0
        while not any(m.data > 0.0 for m in got):  # the probe, at 1 kHz
            assert b < 3000 and proc.poll() is None, stop(proc)[-3000:]
            emg_pub.publish(emg_message(names, x, b, PROBE_T0, PROBE_RATE))
            spin(0.02)
            b += 1
        spin(0.2)
        got.clear()
        for b in range(n_blocks):
            emg_pub.publish(emg_message(names, x, b))
            spin(0.02)
        spin(0.5)
    finally:
        log = stop(proc)
        ex.shutdown()
        peer.destroy_node()
    assert "middle_deltoid: EMG channel 'EMG8' on /emg -> /middle_deltoid/excitation at 200 Hz" \
        in log
    assert 'supraspinatus' not in log  # it maps no channel: not published
    s = replace(load_model(os.path.join(CONFIG, 'shoulder.yaml')).muscle('middle_deltoid').emg,
                emg_channel='EMG8', emg_calibration_s=0.2).settings(RATE)
    ref = emg.process_offline(x[:n_blocks * BLOCK, 2], s, zero_lag=False)
    delayed = np.concatenate((np.zeros(s.delay_samples), ref.excitation))
    newest = {float(delayed[BLOCK * b + BLOCK - 1]) for b in range(n_blocks)}
    values = [m.data for m in got]
    assert len(values) > 100 and max(values) > 0.5
    # the probe's newest excitation may be published until the stream's first message is in
    first = next(k for k, v in enumerate(values) if v in newest)
    assert first < 20 and all(v in newest for v in values[first:])
    assert values[-1] == delayed[n_blocks * BLOCK - 1]


@pytest.mark.parametrize('args, message', [
    (['-p', 'middle_deltoid.emg_channel:=EMG1', '-p', 'middle_deltoid.emg_mvc:=0.0'],
     'middle_deltoid.emg_mvc must lie in (0, 1000] or NaN (off), got 0.0'),
    (['-p', 'middle_deltoid.emg_channel:=EMG1', '-p', 'emg_convention:=joint_state'],
     'emg_rate_hz must be set with emg_convention joint_state'),
    (['-p', 'supraspinatus.activation_model:=lloyd_besier'],
     'supraspinatus.activation_model = lloyd_besier needs supraspinatus.emg_channel'),
])
def test_the_node_refuses_bad_emg_settings_at_start(args, message):
    r = subprocess.run(
        [os.path.join(LIB, 'thickwrap_node'), '--ros-args', '--params-file',
         os.path.join(CONFIG, 'shoulder.yaml'), '-p', "rrd_path:=''", *args],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 2 and message in r.stderr, r.stderr[-2000:]

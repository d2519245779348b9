"""
A crash of the whole process group: what the recording keeps, over DDS at 1 kHz.

The node runs in a session of its own, its Rerun writer a child in the same process group,
and the whole group is killed with SIGKILL at several moments after the first answer.
Every state the node published (as a peer received it) more than 1 s before the kill must
be on disk, equal to the one published; the file is read as it is or, when the kill cut
a write in two, after ``recover``.
"""

import os
import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from support import NODE, SOURCE, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.review.reader import read_rrd, recover

pytestmark = pytest.mark.dds  # every test here starts a ROS node

#: The promise: no answer older than this before the kill is missing from the disk [s].
BOUND_S = 1.0


def _read(path, tmp_path):
    """Read the recording; when the kill cut a write in two, recover it first."""
    try:
        return read_rrd(str(path)), False
    except RuntimeError:
        out = tmp_path / 'recovered.rrd'
        recover(str(path), str(out))
        return read_rrd(str(out)), True


@pytest.mark.parametrize('moment', [0.5, 3.0, 12.0, 30.0, 60.0])
def test_a_sigkill_of_the_process_group_loses_at_most_the_last_second(tmp_path, moment):
    rrd = tmp_path / 'crash.rrd'
    node = subprocess.Popen([NODE, '--ros-args', *THESIS_ARGS, '-p', f'rrd_path:={rrd}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    source = subprocess.Popen([SOURCE, '--ros-args', '-p', 'rate_hz:=1000.0',
                               '-p', 'cycles:=0.0', '-p', 'frequency_hz:=0.2'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    peer = rclpy.create_node('crash_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(peer)
    got = []  # (receive time, state)
    peer.create_subscription(MuscleState, '/deltoid/state',
                             lambda m: got.append((time.time(), m)), 1000)
    try:
        end = time.monotonic() + 180.0
        while not got and time.monotonic() < end and node.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        assert got, 'the node never answered'
        t_kill = got[0][0] + moment
        while time.time() < t_kill:
            ex.spin_once(timeout_sec=0.01)
        t_kill = time.time()
        os.killpg(node.pid, signal.SIGKILL)
        node.wait(timeout=30)
        spin_end = time.monotonic() + 0.5  # the states already on their way
        while time.monotonic() < spin_end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        ex.shutdown()
        peer.destroy_node()
        rclpy.try_shutdown()
        source.send_signal(signal.SIGINT)
        source.wait(timeout=30)
        if node.poll() is None:
            os.killpg(node.pid, signal.SIGKILL)
    rec, recovered = _read(rrd, tmp_path)
    assert 'shoulder/bone' in rec.static and 'moment_arm_vs_angle/curves' in rec.static
    stamps, lengths = rec.series.get('series/length/deltoid', (np.zeros(0), np.zeros(0)))
    ok = [(t, m) for t, m in got if m.status == MuscleState.OK]
    assert ok, 'no OK state'
    # a stamp near 1.8e9 s holds about 0.2 us in a double: match to the nearest on disk
    want = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in ok])
    k = np.clip(np.searchsorted(stamps, want), 1, max(len(stamps) - 1, 1))
    if len(stamps):
        k = np.where(np.abs(stamps[k - 1] - want) < np.abs(stamps[k % len(stamps)] - want),
                     k - 1, k % len(stamps))
        found = np.abs(stamps[k] - want) < 1e-5
    else:
        found = np.zeros(len(want), dtype=bool)
    recv = np.array([t for t, _ in ok])
    due = recv < t_kill - BOUND_S
    missing = want[due & ~found]
    assert not len(missing), f'{len(missing)} of {due.sum()} states missing: {missing[:3]}'
    assert all(lengths[k[j]] == ok[j][1].length for j in np.flatnonzero(due))
    loss = t_kill - recv[found].max() if found.any() else t_kill - recv[0]
    newest = t_kill - stamps.max() if len(stamps) else float('nan')
    print(f'crash at {moment} s after the first answer: {len(stamps)} states on disk; the '
          f'newest received {loss:.3f} s before the kill, stamped {newest:.3f} s before it'
          + (' (recovered)' if recovered else ''))
    if moment >= 3.0:
        assert loss <= BOUND_S, loss

"""
Every input counted, over real DDS.

A burst past the node's queue, a gap in the stamps, and a node that drops the stale
samples it cannot answer in time: after a burst, and throttled by a CPU hog.

The node's subscription is best effort, keep-last 1000: a burst of 5,000 messages
overflows its history, which DDS does not call a loss. The node counts what is missing
from the gaps between the stamps that arrived, so received + lost is what was sent.
"""

import math
import os
import re
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support import NODE, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.review.reader import read_rrd
from thickwrap_ros.tools.bench.lost import Hog

pytestmark = pytest.mark.dds  # every test here starts a ROS node

BURST = 5000
LEAD_IN = 20
GAP = 200


class Feed:
    """A node in a process of its own, and a peer that streams to it and reads its counts."""

    def __init__(self, *params):
        self.proc = subprocess.Popen([NODE, '--ros-args', *THESIS_ARGS, *params],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
        rclpy.init()
        self.peer = rclpy.create_node('counting_peer')
        self.diags, self.states = [], []
        self.peer.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, 100)
        self.peer.create_subscription(MuscleState, '/deltoid/state', self.states.append, 1000)
        qos = QoSProfile(depth=BURST, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.pub = self.peer.create_publisher(JointState, '/joint_states', qos)
        self.k = 0  # the next sample's index: stamp 100 s + k ms
        self.sent = 0
        # both sides matched (the node says it sees this publisher), so no sample is lost
        # before the first
        assert self.spin_until(
            lambda: self.counts().get('joint_state_publishers', 0) >= 1
            and self.pub.get_subscription_count() >= 1, 180.0), 'no node'

    def counts(self, topic: str = '/joint_states') -> dict:
        for d in reversed(self.diags):
            for st in d.status:
                if st.name.endswith(f': {topic}'):
                    return {kv.key: int(kv.value) for kv in st.values}
        return {}

    def spin_until(self, pred, timeout):
        end = time.monotonic() + timeout
        while not pred() and time.monotonic() < end:
            rclpy.spin_once(self.peer, timeout_sec=0.05)
        return pred()

    def send(self, n, pause=0.0):
        for _ in range(n):
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(100_000 + self.k, 1000)
            m.header.stamp.nanosec *= 1_000_000
            m.name = ['shoulder_abduction']
            m.position = [0.6 + 0.3 * math.sin(1e-3 * self.k)]  # slow: never too fast a joint
            self.pub.publish(m)
            self.k += 1
            self.sent += 1
            if pause:
                time.sleep(pause)

    def behind(self) -> int:
        """Return how many samples were sent after the newest answered one."""
        if not self.states:
            return self.k
        st = self.states[-1].header.stamp
        return self.k - 1 - (st.sec * 1000 + st.nanosec // 1_000_000 - 100_000)

    def settle(self, expected):
        """
        Send trailers until received + lost reaches ``expected`` plus the trailers.

        A loss shows in the gap before the next sample that comes: a trailer comes later
        (another one if it is lost too: the gap before the next then counts it).
        """
        for _ in range(5):
            self.spin_until(lambda: False, 1.0)
            self.send(1)
            expected += 1
            if self.spin_until(lambda: self.counts().get('received', 0)
                               + self.counts().get('lost', 0) >= expected, 10.0):
                break
        self.later_report()  # nothing more came
        return self.counts()

    def later_report(self) -> None:
        """Wait for the second diagnostics report from now: one made wholly after this call."""
        n = len(self.diags)
        assert self.spin_until(lambda: len(self.diags) >= n + 2, 30.0), 'no diagnostics'

    def answers_the_newest(self) -> bool:
        """
        Wait until the node answers the last sample sent, then for a report with it.

        Once a backlog is gone a fresh sample is answered: one more is sent if the machine
        froze the node past ``max_sample_age`` just then (10 at the most).
        """
        def answered(k):
            return any(s.header.stamp.sec * 1000 + s.header.stamp.nanosec // 1_000_000
                       == 100_000 + k for s in self.states)

        newest = False
        for _ in range(10):
            if answered(self.k - 1) or self.spin_until(lambda: answered(self.k - 1), 2.0):
                newest = True
                break
            self.send(1)
        self.later_report()  # with the last sample
        return newest

    def close(self) -> str:
        self.peer.destroy_node()
        rclpy.try_shutdown()
        self.proc.send_signal(signal.SIGINT)
        out, _ = self.proc.communicate(timeout=120)
        assert self.proc.returncode == 0, out[-3000:]
        return out


def test_a_burst_and_a_gap_are_counted_exactly(tmp_path):
    rrd = tmp_path / 'counted.rrd'
    feed = Feed('-p', f'rrd_path:={rrd}')
    try:
        feed.send(LEAD_IN, pause=0.01)
        feed.k += GAP  # 200 samples never sent
        feed.send(LEAD_IN, pause=0.01)
        assert feed.spin_until(lambda: feed.counts().get('received') == 2 * LEAD_IN, 30.0), \
            feed.counts()
        c = feed.counts()
        assert c['lost'] == GAP and c['lost_gaps'] == 1 and c['answered'] == 2 * LEAD_IN
        feed.send(BURST)  # at once: past the subscription's history of 1000
        c = feed.settle(feed.sent + GAP)
    finally:
        out = feed.close()
    assert c['received'] + c['lost'] == feed.sent + GAP, c
    assert c['received'] < feed.sent, f'the burst did not overflow the queue: {c}'
    # a machine this busy may hold the node past the default age (1 s) behind the burst
    assert c['received'] == c['answered'] + c['dropped_stale'], out[-3000:]
    assert c['skipped'] == c['refused'] == 0
    # the first loss is a WARN with the counts; the summary and the recording say the same
    warn = next(line for line in out.splitlines() if 'samples lost before stamp' in line)
    assert 'WARN' in warn and f'{GAP} samples lost' in warn, warn
    summary = re.search(r'/joint_states: received (\d+) JointState messages: answered (\d+), '
                        r'skipped 0 .*refused 0 \(bad input\), dropped \d+ \(stale\); lost (\d+) '
                        r'\(in (\d+) stamp gaps', out)
    assert summary, out[-3000:]
    assert (int(summary.group(1)), int(summary.group(3))) == (c['received'], c['lost'])
    rec = read_rrd(str(rrd))
    for key in ('received', 'answered', 'lost', 'lost_gaps'):
        _, values = rec.series[f'inputs/joint_states/{key}']
        assert values[-1] == c[key], key


def test_excitation_messages_are_counted_applied_or_refused(tmp_path):
    rrd = tmp_path / 'excitation.rrd'
    feed = Feed('-p', f'rrd_path:={rrd}')
    pub = feed.peer.create_publisher(Float64, '/deltoid/excitation', 10)
    try:
        assert feed.spin_until(lambda: pub.get_subscription_count() >= 1, 60.0)
        values = [0.1, float('nan'), 0.5, float('inf'), 0.2, 1.5, float('-inf'), 0.0]
        for v in values:
            pub.publish(Float64(data=v))
            feed.spin_until(lambda: False, 0.05)
        feed.send(LEAD_IN, pause=0.01)  # a sample, so that the recording has a stamp
        want = {'received': 8, 'applied': 5, 'ignored': 0, 'refused': 3}
        assert feed.spin_until(lambda: feed.counts('/deltoid/excitation') == want, 30.0), \
            feed.counts('/deltoid/excitation')
    finally:
        out = feed.close()
    assert ('/deltoid/excitation: received 8 Float64 messages: applied 5, ignored 0 '
            '(EMG-driven muscle), refused 3 (not finite)') in out, out[-3000:]
    rec = read_rrd(str(rrd))
    for key, n in want.items():
        assert rec.series[f'inputs/deltoid/excitation/{key}'][1][-1] == n, key


def test_a_node_behind_drops_the_stale_samples_and_answers_the_newest():
    # 50 ms: far less than the node takes to answer a full queue of 1000
    feed = Feed('-p', "rrd_path:=''", '-p', 'max_sample_age:=0.05')
    try:
        feed.send(LEAD_IN, pause=0.01)
        feed.send(3 * 1000)  # at once: the node is behind by a full queue
        c = feed.settle(feed.sent)
        newest = feed.answers_the_newest()
        c = feed.counts()
    finally:
        out = feed.close()
    assert newest, f'the newest sample was not answered: {c}\n{out[-3000:]}'
    assert c['dropped_stale'] > 0, c
    assert c['received'] == c['answered'] + c['dropped_stale'], c
    assert c['received'] + c['lost'] == feed.sent, c
    assert 'stale samples dropped so far' in out


def reader_threads(pid: int) -> list[int]:
    """Return the ids of the threads of ``pid`` named ``reader`` (the node's sample thread)."""
    out = []
    for t in os.listdir(f'/proc/{pid}/task'):
        with open(f'/proc/{pid}/task/{t}/comm', encoding='ascii') as fh:
            if fh.read().strip() == 'reader':
                out.append(int(t))
    return out


def test_a_node_throttled_by_a_cpu_hog_answers_the_newest_and_counts_the_stale():
    feed = Feed('-p', "rrd_path:=''", '-p', 'max_sample_age:=0.2')
    try:
        feed.send(LEAD_IN, pause=0.01)
        assert feed.spin_until(lambda: feed.counts().get('answered') == LEAD_IN, 60.0), \
            feed.counts()
        # the node's sample thread on one core at a low priority (nice 15), beside a busy
        # process on that core: it gets a few per cent of the core, less than a 1 kHz stream
        # needs. The middleware's threads are left as they are, so that the samples are
        # received on time and wait in the reader's queue: with the whole node throttled,
        # its middleware received them as late as the reader took them, none stale (seen
        # once). The stream goes on until the node is more than twice max_sample_age
        # behind (however fast this process sends on a loaded machine), 30 s at the most.
        tasks = reader_threads(feed.proc.pid)
        assert tasks, 'the node has no thread named reader'
        with Hog(1, {0}):
            for tid in tasks:
                os.sched_setaffinity(tid, {0})
                os.setpriority(os.PRIO_PROCESS, tid, 15)
            for _ in range(60):
                feed.send(500, pause=0.001)
                feed.spin_until(lambda: False, 0.05)
                if feed.behind() > 400:  # samples of 1 ms
                    break
            feed.send(1000, pause=0.001)
        for tid in tasks:
            os.sched_setaffinity(tid, set(range(os.cpu_count())))
            try:
                os.setpriority(os.PRIO_PROCESS, tid, 0)
            except PermissionError:  # only a privileged user may raise a priority again
                pass
        behind = feed.settle(feed.sent)
        newest = feed.answers_the_newest()
        c = feed.counts()
    finally:
        out = feed.close()
    print(f'throttled: counts once settled {behind}; at the end {c}')
    assert newest, f'the newest sample was not answered: {c}\n{out[-3000:]}'
    assert behind['dropped_stale'] > 0, behind
    assert c['received'] == c['answered'] + c['dropped_stale'], c
    assert c['received'] + c['lost'] == feed.sent, c

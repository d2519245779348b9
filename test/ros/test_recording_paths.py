"""
A recording that cannot be written: the node refuses to start, or, mid-run, ends the file.

Recording is off only when asked for (``rrd_path: ''``). A file-size limit (RLIMIT_FSIZE,
set on the node's process and so on its writer) makes a real write fail part-way through
the run, as a disk that fills does.
"""

import os
import re
import resource
import signal
import subprocess
import time

import pytest
import rclpy
from sensor_msgs.msg import JointState
from support import NODE, THESIS_ARGS
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.review.reader import read_rrd

pytestmark = pytest.mark.dds  # every test here starts a ROS node


@pytest.fixture()
def read_only_folder(tmp_path):
    """Return a folder nothing can be created in (immutable for root, 0555 for others)."""
    path = tmp_path / 'read_only'
    path.mkdir()
    root = os.geteuid() == 0  # root writes through permission bits
    if root:
        subprocess.run(['chattr', '+i', str(path)], check=True)
    else:
        path.chmod(0o555)
    yield path
    if root:
        subprocess.run(['chattr', '-i', str(path)], check=True)
    else:
        path.chmod(0o755)


@pytest.mark.parametrize('case', ['read_only', 'missing_under_a_file', 'full_device'])
def test_a_recording_that_cannot_be_written_stops_the_node_at_start(tmp_path, read_only_folder,
                                                                    case):
    (tmp_path / 'a_file').write_text('')
    bad, reasons = {
        'read_only': (read_only_folder / 'x.rrd', ('Operation not permitted',
                                                   'Permission denied')),
        'missing_under_a_file': (tmp_path / 'a_file' / 'sub' / 'x.rrd', ('is not a folder',)),
        'full_device': ('/dev/full', ('No space left on device',)),
    }[case]
    r = subprocess.run([NODE, '--ros-args', *THESIS_ARGS, '-p', f'rrd_path:={bad}'],
                       capture_output=True, text=True, timeout=180)
    text = r.stdout + r.stderr
    assert r.returncode == 2, text[-2000:]
    line = next(x for x in text.splitlines() if 'rrd_path' in x and str(bad) in x)
    assert any(reason in line for reason in reasons), line
    assert 'ready:' not in text
    assert not list(read_only_folder.iterdir())


def _limit_file_size(limit: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    return apply


def test_a_write_that_fails_mid_run_ends_the_file_and_the_node_goes_on(tmp_path):
    rrd = tmp_path / 'limited.rrd'
    limit = 1_200_000  # the static entities (0.1 MB) and about 2 s of samples (0.5 MB a second)
    log_path = tmp_path / 'node.log'
    with open(log_path, 'w') as log_file:
        node = subprocess.Popen(
            [NODE, '--ros-args', *THESIS_ARGS, '-p', f'rrd_path:={rrd}'],
            stdout=log_file, stderr=subprocess.STDOUT, preexec_fn=_limit_file_size(limit),
        )
    rclpy.init()
    peer = rclpy.create_node('limited_peer')
    states = []
    peer.create_subscription(MuscleState, '/deltoid/state', states.append, 1000)
    pub = peer.create_publisher(JointState, '/joint_states', 1000)

    def failed():
        return 'Rerun recording stopped' in log_path.read_text()

    def take(timeout):
        """Take every state that has come (one a spin), waiting up to timeout for the first."""
        n = len(states)
        rclpy.spin_once(peer, timeout_sec=timeout)
        while len(states) != n:
            n = len(states)
            rclpy.spin_once(peer, timeout_sec=0.0)

    def send(k):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = 1000 + k // 1000, (k % 1000) * 1_000_000
        m.name = ['shoulder_abduction']
        m.position = [0.5 + 0.3 * ((k % 2000) / 2000.0)]
        pub.publish(m)

    try:
        k = 0
        end = time.monotonic() + 240.0
        while not failed() and time.monotonic() < end and node.poll() is None:
            for _ in range(20):
                send(k)
                k += 1
            take(0.02)
        assert failed(), log_path.read_text()[-3000:]
        answered_at_failure = len(states)
        end = time.monotonic() + 60.0
        while len(states) < answered_at_failure + 200 and time.monotonic() < end:
            send(k)
            k += 1
            rclpy.spin_once(peer, timeout_sec=0.005)
        assert len(states) >= answered_at_failure + 200, 'the node stopped answering'
    finally:
        peer.destroy_node()
        rclpy.try_shutdown()
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
        node.wait(timeout=120)
    text = log_path.read_text()
    assert node.returncode == 0, text[-3000:]
    line = next(x for x in text.splitlines() if 'Rerun recording stopped' in x)
    assert 'ERROR' in line and str(rrd) in line and 'File too large' in line, line
    kept = re.search(r'kept deltoid (\d+) samples up to stamp ([0-9.]+) s', line)
    assert kept, line
    assert os.path.getsize(rrd) <= limit
    rec = read_rrd(str(rrd))
    answered, _ = rec.series['series/status/deltoid']  # one row per answered sample
    assert len(answered) == int(kept.group(1)) > 0
    assert answered[-1] == pytest.approx(float(kept.group(2)), abs=1e-3)
    stamps, lengths = rec.series['series/length/deltoid']  # one per OK sample
    # what is on disk is what was published
    published = {round(s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec, 6): s.length
                 for s in states}
    both = [(published[round(t, 6)], v) for t, v in zip(stamps, lengths)
            if round(t, 6) in published]
    assert len(both) >= 100  # (the states the peer took while the file was written)
    assert all(a == b for a, b in both)

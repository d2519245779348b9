"""
What a run loses: a crash of the node's process group, and a node beside a CPU hog.

``crash_once`` runs the node (``config/deltoid.yaml``, Rerun on) beside a 1 kHz
``abduction_source``, kills its whole process group with SIGKILL ``moment`` seconds after
the first answer, and compares what is on disk with what a peer received. ``bench_crash``
does it at the five moments of the crash test; ``crash.max_loss_s`` is the largest span
before a kill (of 3 s and later) from which an answered state is missing on disk.

``bench_hog`` streams 1 kHz JointState to the node and to the relay, interleaved, while
one busy process per core runs beside them; the node's own counts (its shutdown summary)
give ``node.lost_fraction`` (stamp gaps) and ``node.dropped_stale_fraction``, over the
samples sent. The samples are stamped on their schedule (a sensor's clock), so the
latencies include the time the hog holds the publisher back.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import signal
import statistics
import subprocess
import tempfile
import time

import numpy as np

from .common import node_executable, THESIS
from .node import bench_node

#: The kill moments of the crash test [s after the first answer].
CRASH_MOMENTS = (0.5, 3.0, 12.0, 30.0, 60.0)

#: The node's shutdown summary of its JointState topic (``model.input_counts``).
SUMMARY = re.compile(
    r'received (\d+) JointState messages: answered (\d+), skipped (\d+) .*refused (\d+) '
    r'\(bad input\), dropped (\d+) \(stale\); lost (\d+)'
)


def _read(path: str, folder: str):
    """Read a recording; when the kill cut a write in two, recover it first."""
    from ...review.reader import read_rrd, recover

    try:
        return read_rrd(path), False
    except RuntimeError:
        out = os.path.join(folder, 'recovered.rrd')
        recover(path, out)
        return read_rrd(out), True


def crash_once(moment: float, folder: str, muscle: str = 'deltoid') -> dict:
    """
    Kill the node's process group ``moment`` s after its first answer; compare the disk.

    Returns ``ok`` (OK states received, the 0.5 s after the kill included), ``due`` (of
    those, received more than 1 s before the kill), ``missing`` (of those, not on disk,
    matched by stamp to 10 us), ``unequal`` (on disk with another length), ``loss_s`` (the
    kill less the stamp of the oldest OK state not on disk, 0 when none is missing: every
    state stamped earlier is on disk), ``on_disk``, ``static`` (the static entity
    paths) and ``recovered``.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from thickwrap_msgs.msg import MuscleState

    lib = os.path.dirname(node_executable())
    rrd = os.path.join(folder, 'crash.rrd')
    node = subprocess.Popen(
        [node_executable(), '--ros-args', '--params-file', THESIS, '-p', f'rrd_path:={rrd}'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    source = subprocess.Popen(
        [os.path.join(lib, 'abduction_source'), '--ros-args', '-p', 'rate_hz:=1000.0',
         '-p', 'cycles:=0.0', '-p', 'frequency_hz:=0.2'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    peer = rclpy.create_node('crash_peer')
    ex = SingleThreadedExecutor()
    ex.add_node(peer)
    got = []  # (receive time, state)
    peer.create_subscription(MuscleState, f'/{muscle}/state',
                             lambda m: got.append((time.time(), m)), 1000)
    try:
        end = time.monotonic() + 600.0  # a cold cache on a busy machine
        while not got and time.monotonic() < end and node.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        if not got:
            raise RuntimeError('the node never answered')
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
    rec, recovered = _read(rrd, folder)
    stamps, lengths = rec.series.get(f'series/length/{muscle}', (np.zeros(0), np.zeros(0)))
    ok = [(t, m) for t, m in got if m.status == MuscleState.OK]
    # a stamp near 1.8e9 s holds about 0.2 us in a double: match to the nearest on disk
    want = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in ok])
    recv = np.array([t for t, _ in ok])
    if len(stamps) and len(want):
        k = np.clip(np.searchsorted(stamps, want), 0, len(stamps) - 1)
        left = np.clip(k - 1, 0, len(stamps) - 1)
        k = np.where(np.abs(stamps[left] - want) < np.abs(stamps[k] - want), left, k)
        found = np.abs(stamps[k] - want) < 1e-5
        unequal = int(sum(lengths[k[j]] != ok[j][1].length for j in np.flatnonzero(found)))
    else:
        found, unequal = np.zeros(len(want), dtype=bool), 0
    due = recv < t_kill - 1.0
    # everything stamped more than loss_s before the kill is on disk (a state is answered
    # within milliseconds of its input's stamp, the source's wall time; the peer receives
    # it later, by its own latency)
    missing = ~found
    loss = max(0.0, float(t_kill - want[missing].min())) if missing.any() else 0.0
    return {
        'moment_s': moment,
        'ok': len(ok),
        'due': int(due.sum()),
        'missing': int((due & ~found).sum()),
        'unequal': unequal,
        'loss_s': loss,
        'on_disk': int(len(stamps)),
        'static': sorted(rec.static),
        'recovered': recovered,
    }


def bench_crash(moments=CRASH_MOMENTS) -> dict:
    """Crash at each moment; ``max_loss_s`` over those of 3 s and more (0.5 s: readable)."""
    runs = []
    for m in moments:
        with tempfile.TemporaryDirectory(prefix='thickwrap_crash_') as folder:
            runs.append(crash_once(m, folder))
    late = [r['loss_s'] for r in runs if r['moment_s'] >= 3.0] or [np.nan]
    return {'runs': runs, 'max_loss_s': float(max(late)),
            'missing': int(sum(r['missing'] for r in runs))}


def print_crash(c: dict) -> None:
    print('Crash: SIGKILL of the node process group, 1 kHz, the disk against what was received')
    for r in c['runs']:
        print(f'  at {r["moment_s"]:4.1f} s: {r["on_disk"]:6d} of {r["ok"]} states on disk, '
              f'the oldest missing stamped {r["loss_s"]:.3f} s before the kill, '
              f'{r["missing"]} of {r["due"]} older than 1 s missing'
              + (' (recovered)' if r['recovered'] else ''))
    print(f'  crash.max_loss_s {c["max_loss_s"]:.3f} (target <= 1)')


def _spin(cpus):
    if cpus:
        os.sched_setaffinity(0, cpus)
    while True:
        pass


class Hog:
    """
    Busy processes, one per core (or ``n``), for as long as the ``with`` block runs.

    ``cpus`` pins them to those cores.
    """

    def __init__(self, n: int | None = None, cpus: set | None = None):
        self.n = n or os.cpu_count() or 1
        self.cpus = cpus
        self.procs = []

    def __enter__(self):
        ctx = multiprocessing.get_context('spawn')
        self.procs = [ctx.Process(target=_spin, args=(self.cpus,), daemon=True)
                      for _ in range(self.n)]
        for p in self.procs:
            p.start()
        return self

    def __exit__(self, *exc):
        for p in self.procs:
            p.kill()
            p.join()


def node_counts(log: str) -> dict:
    """Read the node's counts of its JointState topic from its shutdown summary."""
    m = SUMMARY.search(log)
    if not m:
        return {}
    keys = ('received', 'answered', 'skipped', 'refused', 'dropped_stale', 'lost')
    return dict(zip(keys, map(int, m.groups())))


def bench_hog(seconds: float = 15.0, rounds: int = 2, rate: float = 1000.0) -> dict:
    """Relay and node, interleaved, each beside a hog of one busy process per core."""
    runs = {'relay': [], 'node': []}
    for _ in range(rounds):
        for name in ('relay', 'node'):
            with Hog():
                runs[name].append(bench_node(
                    seconds, rate, pipeline=name, keep_log=True, nominal_stamps=True))
    for r in runs['node']:
        c = node_counts(r.pop('log', ''))
        sent = max(r['sent'], 1)
        r['counts'] = c
        r['lost_fraction'] = c.get('lost', np.nan) / sent
        r['dropped_stale_fraction'] = c.get('dropped_stale', np.nan) / sent
    for r in runs['relay']:
        r.pop('log', None)

    def med(name, key):
        return float(statistics.median(r[key] for r in runs[name]))

    return {
        'seconds': seconds,
        'rounds': rounds,
        'runs': runs,
        'node': {'answered': med('node', 'answered_fraction'),
                 'lost_fraction': med('node', 'lost_fraction'),
                 'dropped_stale_fraction': med('node', 'dropped_stale_fraction'),
                 'p99_ms': med('node', 'latency_p99_ms')},
        'relay': {'answered': med('relay', 'answered_fraction'),
                  'p99_ms': med('relay', 'latency_p99_ms')},
    }


def print_hog(h: dict) -> None:
    print(f'Beside a CPU hog (one busy process per core), 1 kHz, relay and node interleaved, '
          f'{h["seconds"]:.0f} s each, {h["rounds"]} rounds; medians')
    nd, rl = h['node'], h['relay']
    print(f'  relay: answered {100 * rl["answered"]:.2f} %, p99 {rl["p99_ms"]:.1f} ms')
    print(f'  node:  answered {100 * nd["answered"]:.2f} %, p99 {nd["p99_ms"]:.1f} ms; '
          f'node.lost_fraction {nd["lost_fraction"]:.4f}, node.dropped_stale_fraction '
          f'{nd["dropped_stale_fraction"]:.4f} (its own counts)')
    for r in h['runs']['node']:
        print(f'  node run: sent {r["sent"]}, counts {r["counts"]}')

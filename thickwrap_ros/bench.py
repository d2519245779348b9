"""
Benchmarks: ``python -m thickwrap_ros bench [--json] [--smoke] [--node-seconds S]``.

Measured side by side in one run on this machine:

1. the tracker over a 1 kHz sampled abduction 0 -> 80 -> 0 deg at 0.5 Hz (per-update time,
   worst residual), on the fast path and on the reference path;
2. a cold position-level solve of the same poses (thin-string start, thickness continuation,
   scipy reference inner integration) at the same residual;
3. the bead chain against the continuous transmission in the Table 3.1 setting, at the
   finest chains that fit in the run;
4. the node end to end: a publisher process sends /joint_states at 1 kHz, this process
   receives /deltoid/state, with Rerun logging on and off, beside the same pipeline with
   a bare rclpy relay in place of the node and with no process in between;
5. how much a busy thread is frozen by the machine itself, which bounds every latency here;
6. ``process`` on a generated 1 kHz MCAP bag (10 minutes; 5 s with ``--smoke``), end to
   end (reading, tables, summary, review.rrd, figures), with the compiled trajectory path
   and with every sample fed one by one through the channel, side by side;
7. the node's start-up, launch to subscribed: on an empty numba cache, after ``compile``
   and warm (``--startup-only`` runs just this);
8. the Rerun writer process alone (``--writer-seconds``, default 600; ``--writer-only`` runs
   just this): this process feeds a ``RerunLogger`` the samples and contours of a solved
   1 kHz abduction (``review_demo``), paced in real time, and samples the writer's RSS every
   second; the figures are its growth over the second half of the run and the fitted slope.
"""

from __future__ import annotations

import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from .config import default_config_path, load_muscles, THESIS_CONFIG
from .sample_reader import SampleReader
from .solver import beads, wrap
from .solver.thickness import cone
from .solver.tracker import Tracker
from .validation import TABLE_3_1_ALPHA, TABLE_3_1_B0, TABLE_3_1_SURFACE


#: The preset the per-sample figures are measured on (one muscle, ``deltoid``), as before.
THESIS = default_config_path(THESIS_CONFIG)


def node_executable() -> str:
    """thickwrap_node of the colcon install space (where ``ros2 run`` looks)."""
    from ament_index_python.packages import get_package_prefix

    return os.path.join(
        get_package_prefix('thickwrap_ros'), 'lib', 'thickwrap_ros', 'thickwrap_node'
    )


def abduction(rate_hz: float, seconds: float, freq: float = 0.5, top_deg: float = 80.0):
    t = np.arange(int(rate_hz * seconds)) / rate_hz
    w = 2 * math.pi * freq
    amp = math.radians(top_deg)
    return amp * (1 - np.cos(w * t)) / 2, amp * w * np.sin(w * t) / 2


def bench_tracker(integrator: str, seconds: float) -> dict:
    model = load_muscles(THESIS)[0].model(integrator)
    th, vel = abduction(1000.0, seconds)
    tr = Tracker(model)
    tr.update(float(th[0]), float(vel[0]))  # first pose is a cold solve: not timed
    times = np.empty(len(th) - 1)
    worst = 0.0
    for k in range(1, len(th)):
        t0 = time.perf_counter()
        smp = tr.update(float(th[k]), float(vel[k]))
        times[k - 1] = time.perf_counter() - t0
        worst = max(worst, smp.pose.residual)
    return {
        'updates': len(times),
        'updates_per_s': 1.0 / times.mean(),
        'p50_us': 1e6 * np.median(times),
        'p99_us': 1e6 * np.percentile(times, 99),
        'max_residual': worst,
        'cold_solves': tr.cold_solves,
    }


def bench_cold(poses: int) -> dict:
    model = load_muscles(THESIS)[0].model('reference')
    times, worst = [], 0.0
    for th in np.radians(np.linspace(2, 78, poses)):
        t0 = time.perf_counter()
        pose = model.solve(float(th))
        times.append(time.perf_counter() - t0)
        worst = max(worst, pose.residual)
    return {'cold_ms': 1e3 * statistics.median(times), 'max_residual': worst}


#: Fixed steps of the converged answer in :func:`bench_beads`; a tenth of them gives the
#: same value to about 1e-15 (``converged_spread``), tighter than scipy's DOP853 at rtol 1e-12.
CONVERGED_STEPS = 20000


def bench_beads(sizes) -> dict:
    """
    Bead B chain against the continuous transmission u_B'/u_A' (Table 3.1 setting).

    Both are compared with the converged answer over the chain's own arc: the inner
    integration with CONVERGED_STEPS fixed eighth-order steps. ``matched_n`` is the first
    N whose bead error is at most the continuous (default fast path) error.
    """
    surf = TABLE_3_1_SURFACE
    prof = cone(TABLE_3_1_B0, math.tan(TABLE_3_1_ALPHA), 1.0e4)
    wrap.integrate(surf, prof, 1.0, 2.0, 0.0, 0.0)  # compile and warm up before timing
    warm = beads.cone_radii(TABLE_3_1_B0, TABLE_3_1_ALPHA, 8, 1.0)
    beads.transmission_pairwise(surf, warm, beads.chain(surf, warm, math.pi / 2, 1.0))
    out, spread, scipy_gap = [], 0.0, 0.0
    for n in sizes:
        spacing = 29.231 * 7 / (n - 1)  # the arc of Table 3.1
        radii = beads.cone_radii(TABLE_3_1_B0, TABLE_3_1_ALPHA, n, spacing)
        reps = max(1, 2000 // n)
        t0 = time.perf_counter()
        for _ in range(reps):
            sig = beads.chain(surf, radii, math.pi / 2, spacing)
            b = beads.transmission_pairwise(surf, radii, sig)
        t_bead = (time.perf_counter() - t0) / reps
        conv = math.exp(
            wrap.fixed_steps(surf, prof, sig[0], sig[-1], 0.0, 0.0, CONVERGED_STEPS)[2]
        )
        coarse = math.exp(
            wrap.fixed_steps(surf, prof, sig[0], sig[-1], 0.0, 0.0, CONVERGED_STEPS // 10)[2]
        )
        ref = math.exp(
            wrap.integrate(surf, prof, sig[0], sig[-1], 0.0, 0.0, wrap.REFERENCE).kappa_v
        )
        spread, scipy_gap = max(spread, abs(conv - coarse)), max(scipy_gap, abs(conv - ref))
        t0 = time.perf_counter()
        for _ in range(200):
            c = math.exp(wrap.integrate(surf, prof, sig[0], sig[-1], 0.0, 0.0).kappa_v)
        t_cont = (time.perf_counter() - t0) / 200
        out.append(
            {
                'n': n,
                'bead_error': abs(b - conv),
                'continuous_error': abs(c - conv),
                'bead_ms': 1e3 * t_bead,
                'continuous_ms': 1e3 * t_cont,
                'ratio': t_bead / t_cont,
            }
        )
    matched = next((r for r in out if r['bead_error'] <= r['continuous_error']), None)
    return {
        'rows': out,
        'converged_spread': spread,
        'scipy_reference_gap': scipy_gap,
        'matched_n': matched['n'] if matched else None,
        'ratio': (matched or out[-1])['ratio'],
    }


PUBLISHER = r"""
import sys, time, rclpy
from sensor_msgs.msg import JointState
from rclpy.qos import qos_profile_sensor_data
from thickwrap_ros.bench import abduction
rate, seconds = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node('bench_publisher')
pub = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
end = time.monotonic() + 20.0
while pub.get_subscription_count() < 1 and time.monotonic() < end:
    time.sleep(0.05)
time.sleep(1.0)
th, vel = abduction(rate, seconds)
t0 = time.perf_counter()
for k in range(len(th)):
    wait = t0 + k / rate - time.perf_counter()
    if wait > 0:
        # sleeping, not spinning: the machine has two cores for three processes
        time.sleep(wait)
    m = JointState()
    ns = time.time_ns()
    m.header.stamp.sec, m.header.stamp.nanosec = ns // 10**9, ns % 10**9
    m.name = ['shoulder_abduction']
    m.position = [float(th[k])]
    m.velocity = [float(vel[k])]
    pub.publish(m)
print(len(th), flush=True)
time.sleep(1.0)
node.destroy_node()
rclpy.try_shutdown()
"""


def _children(pid: int) -> list[int]:
    """Child process ids of pid, whichever of its threads started them (the Rerun writer)."""
    out = []
    try:
        tids = os.listdir(f'/proc/{pid}/task')
    except OSError:
        return out
    for tid in tids:
        try:
            with open(f'/proc/{pid}/task/{tid}/children', encoding='ascii') as fh:
                out += [int(c) for c in fh.read().split()]
        except OSError:
            pass
    return out


def _stat_cpu(path: str) -> tuple[str, float]:
    """(command name, user+system CPU seconds) from a /proc .../stat file."""
    with open(path, encoding='ascii', errors='replace') as fh:
        text = fh.read()
    head, tail = text.rsplit(')', 1)
    fields = tail.split()
    return head.split('(', 1)[1], (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _proc_stats(pid: int) -> tuple[float, float]:
    """(RSS in MiB, user+system CPU seconds) of a process."""
    with open(f'/proc/{pid}/status', encoding='ascii') as fh:
        rss = next(int(line.split()[1]) for line in fh if line.startswith('VmRSS')) / 1024.0
    return rss, _stat_cpu(f'/proc/{pid}/stat')[1]


def _threads(pid: int) -> dict:
    """Thread name -> CPU seconds of every thread of pid (threads of one name summed)."""
    out: dict = {}
    try:
        tids = os.listdir(f'/proc/{pid}/task')
    except OSError:
        return out
    for tid in tids:
        try:
            name, cpu = _stat_cpu(f'/proc/{pid}/task/{tid}/stat')
        except OSError:
            continue
        out[name] = out.get(name, 0.0) + cpu
    return out


def _snapshot(pid: int) -> dict:
    """CPU and RSS of pid, of its children (the Rerun writer) and of its threads."""
    rss, cpu = _proc_stats(pid)
    kids = [_proc_stats(c) for c in _children(pid)]
    return {
        'rss': rss,
        'cpu': cpu,
        'child_rss': sum(k[0] for k in kids),
        'child_cpu': sum(k[1] for k in kids),
        'threads': _threads(pid),
    }


#: The relay of the node benchmark: the floor of a Python process between two topics.
#: A one-entry wait set, a take loop, and the republish of one pre-built MuscleState with
#: the input's stamp copied; no executor, no solve, no second thread.
RELAY = r"""
import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from thickwrap_msgs.msg import MuscleState
from thickwrap_ros import ros_init
ros_init.init()
node = rclpy.create_node('bench_relay')
pub = node.create_publisher(MuscleState, '/deltoid/state', 100)
sub = node.create_subscription(
    JointState, '/joint_states', lambda msg: None,
    QoSProfile(depth=1000, reliability=qos_profile_sensor_data.reliability))
out = MuscleState()
out.header.frame_id, out.name, out.status = 'shoulder', 'deltoid', MuscleState.OK
for k, f in enumerate(('joint_position', 'joint_velocity', 'length', 'length_rate',
                       'moment_arm', 'line_of_action_moment_arm', 'strain', 'excitation',
                       'activation', 'force', 'passive_force', 'torque',
                       'normalized_fiber_length', 'wrap_angle')):
    setattr(out, f, 0.1 * (k + 1))
out.in_contact = True
handle, publish, context = sub.handle, pub.publish, node.context
wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)
print('relay ready', flush=True)
try:
    with handle:
        while context.ok():
            wait_set.clear_entities()
            wait_set.add_subscription(handle)
            wait_set.wait(50_000_000)
            while True:
                got = handle.take_message(JointState, False)
                if got is None:
                    break
                out.header.stamp = got[0].header.stamp
                publish(out)
except KeyboardInterrupt:
    pass
node.destroy_node()
rclpy.try_shutdown()
"""


def _rrd_samples(path: str, muscle: str = 'deltoid') -> int:
    """Count the answered samples (``series/status/<muscle>``) in a recording and its rolls."""
    from .rrd_read import read_rrd

    stem, ext = os.path.splitext(path)
    folder = os.path.dirname(path)
    files = [path] + sorted(
        os.path.join(folder, f) for f in os.listdir(folder)
        if f.startswith(os.path.basename(stem) + '_') and f.endswith(ext)
    )
    n = 0
    for f in files:
        if os.path.exists(f) and os.path.getsize(f) > 0:
            n += len(read_rrd(f).series.get(f'series/status/{muscle}', ((), ()))[0])
    return n


def _growth(t: list, rss: list, last_s: float) -> float:
    """RSS growth [MiB] between the reading ``last_s`` before the end and the last one."""
    if len(rss) < 2:
        return 0.0
    k = next((i for i, ti in enumerate(t) if ti >= t[-1] - last_s), 0)
    return float(rss[-1] - rss[k])


def _wait_rusage(proc: subprocess.Popen, timeout: float) -> float:
    """Wait for proc; return its CPU seconds with its waited-for children (os.wait4)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return ru.ru_utime + ru.ru_stime
        time.sleep(0.05)
    proc.kill()
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return math.nan


def bench_node(
    seconds: float,
    rate: float = 1000.0,
    pipeline: str = 'node',
    rerun: bool = True,
    growth_window_s: float | None = None,
    read_back: bool = False,
) -> dict:
    """
    Measure a publisher process -> ``pipeline`` -> receiver in this process.

    ``node`` is thickwrap_node (``config/deltoid.yaml``, one muscle) with Rerun on or off;
    ``relay`` is :data:`RELAY`, the floor of a Python hop on this machine; ``direct`` has
    the receiver listen to the publisher, which shows what DDS costs alone.

    CPU is read from /proc over the stream (from the first sample sent to the last), for
    the middle process and its children (the node's Rerun writer) and per thread;
    ``cpu_us_per_sample`` is that CPU over the samples sent. ``cpu_with_exit_us_per_sample``
    adds what the process and its writer spend until they exit (the writer writes its last
    file batch there), from ``os.wait4``. RSS is read every second; the growth figures are
    over the last ``growth_window_s`` seconds of the stream (None: from 1 s in to the end).
    ``read_back`` counts the samples of the ``.rrd``.
    """
    import rclpy
    from rclpy.qos import qos_profile_sensor_data, QoSProfile
    from sensor_msgs.msg import JointState
    from thickwrap_msgs.msg import MuscleState

    tmp = tempfile.mkdtemp(prefix='thickwrap_bench_')
    rrd = os.path.join(tmp, 'bench.rrd')
    if pipeline == 'node':
        cmd = [
            node_executable(),
            '--ros-args',
            '--params-file',
            THESIS,
            '-p',
            f'rrd_path:={rrd}' if rerun else "rrd_path:=''",
        ]
    elif pipeline == 'relay':
        cmd = [sys.executable, '-c', RELAY]
    else:  # a process that only sleeps, to keep the RSS and CPU code path
        cmd = [sys.executable, '-c', 'import time; time.sleep(3600)']
    log_path = os.path.join(tmp, 'middle.log')
    log = open(log_path, 'w', encoding='utf-8')  # noqa: SIM115 - closed after the run
    middle = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    rx = rclpy.create_node('bench_receiver')
    lat, stamps, ok = [], [], [0]

    def on_state(msg):
        now = time.time_ns()
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        lat.append((now - stamp) * 1e-9)
        stamps.append(stamp * 1e-9)
        ok[0] += pipeline == 'direct' or msg.status == MuscleState.OK

    # the receiver reads on its own thread like the node does, so that executor overhead
    # here does not compete with the pipeline for the two cores
    if pipeline == 'direct':
        qos = QoSProfile(depth=1000, reliability=qos_profile_sensor_data.reliability)
        reader = SampleReader(rx, JointState, '/joint_states', on_state, qos)
    else:
        reader = SampleReader(rx, MuscleState, '/deltoid/state', on_state, 1000)
    reader.start()
    cpu_exit = math.nan
    try:
        end = time.monotonic() + 60.0
        ready = {'node': 'thickwrap_node ready', 'relay': 'relay ready'}.get(pipeline)
        while (
            ready
            and middle.poll() is None
            and time.monotonic() < end
            and ready not in open(log_path, encoding='utf-8').read()
        ):
            time.sleep(0.05)
        while (
            pipeline != 'direct'
            and rx.count_publishers('/deltoid/state') < 1
            and time.monotonic() < end
        ):
            time.sleep(0.05)
        time.sleep(1.0)
        pub = subprocess.Popen(
            [sys.executable, '-c', PUBLISHER, str(rate), str(seconds)],
            stdout=subprocess.PIPE,
            text=True,
        )
        # the publisher waits for its subscriber and settles 1 s: the window opens with
        # its first sample
        end = time.monotonic() + 60.0
        while not lat and pub.poll() is None and time.monotonic() < end:
            time.sleep(0.001)
        snap0 = _snapshot(middle.pid)
        t_start = time.monotonic()
        rss_t, rss, writer_rss = [], [], []
        while pub.poll() is None:
            time.sleep(0.05)
            now = time.monotonic() - t_start
            if now > len(rss_t):
                s = _snapshot(middle.pid)
                rss_t.append(now)
                rss.append(s['rss'])
                writer_rss.append(s['child_rss'])
        snap1 = _snapshot(middle.pid)
        t_run = time.monotonic() - t_start
        time.sleep(2.0)
        sent = int(pub.stdout.read().strip() or 0)
    finally:
        reader.stop()
        middle.send_signal(2)
        cpu_exit = _wait_rusage(middle, 60.0)
        log.close()
        rx.destroy_node()
        rclpy.try_shutdown()
    lat_ms = 1e3 * np.array(lat) if lat else np.array([math.nan])
    worst = sorted(zip(lat_ms, np.array(stamps) - (stamps[0] if stamps else 0.0)), reverse=True)[
        :8
    ]
    window = t_run if growth_window_s is None else growth_window_s
    cpu = snap1['cpu'] - snap0['cpu']
    child = snap1['child_cpu'] - snap0['child_cpu']
    per = 1e6 / max(sent, 1)
    threads = {
        k: per * (v - snap0['threads'].get(k, 0.0)) for k, v in snap1['threads'].items()
    }
    out = {
        'seconds': t_run,
        'sent': sent,
        'answered': len(lat),
        'answered_fraction': len(lat) / max(sent, 1),
        'ok': ok[0],
        'latency_p50_ms': float(np.median(lat_ms)),
        'latency_p99_ms': float(np.percentile(lat_ms, 99)),
        'over_5ms_fraction': float(np.mean(lat_ms > 5.0)),
        'rss_start_mib': snap0['rss'],
        'rss_end_mib': snap1['rss'],
        'rss_growth_mib': _growth(rss_t, rss, window),
        'rss_growth_window_s': min(window, rss_t[-1] - rss_t[0]) if len(rss_t) > 1 else 0.0,
        'cpu_fraction': (cpu + child) / t_run,
        'cpu_us_per_sample': per * (cpu + child),
        'process_cpu_us_per_sample': per * cpu,
        'cpu_with_exit_us_per_sample': per * (cpu_exit - snap0['cpu'] - snap0['child_cpu']),
        'thread_cpu_us_per_sample': dict(sorted(threads.items(), key=lambda kv: -kv[1])),
        'writer_rss_start_mib': snap0['child_rss'],
        'writer_rss_end_mib': snap1['child_rss'],
        'writer_rss_growth_mib': _growth(rss_t, writer_rss, window),
        'writer_cpu_fraction': child / t_run,
        'writer_cpu_us_per_sample': per * child,
        'rrd_bytes': os.path.getsize(rrd) if os.path.exists(rrd) else 0,
        'exit_code': middle.returncode,
        'worst_latencies_ms_at_s': [(round(float(a), 2), round(float(t), 3)) for a, t in worst],
    }
    if read_back and pipeline == 'node' and rerun:
        out['rrd_samples'] = _rrd_samples(rrd)
    return out


def bench_pair(seconds: float = 15.0, rounds: int = 2, rate: float = 1000.0) -> dict:
    """
    Run the node against the relay, interleaved: relay, node, relay, node, ... ``seconds`` each.

    Both run on the same 1 kHz stream from a publisher process; the node runs with
    Rerun on and its shipped parameters (``config/deltoid.yaml``, contour at 30 Hz). The
    figures are the medians over the rounds, the ratios those of the medians; RSS growth
    is over each stream's own duration (``bench --memory-minutes`` for the long run).
    """
    runs = {'relay': [], 'node': []}
    for _ in range(rounds):
        runs['relay'].append(bench_node(seconds, rate, pipeline='relay'))
        runs['node'].append(bench_node(seconds, rate, read_back=True))

    def med(name, key):
        return float(statistics.median(r[key] for r in runs[name]))

    out = {'seconds': seconds, 'rounds': rounds, 'runs': runs}
    for name in ('relay', 'node'):
        out[name] = {
            'p50_ms': med(name, 'latency_p50_ms'),
            'p99_ms': med(name, 'latency_p99_ms'),
            'over_5ms': med(name, 'over_5ms_fraction'),
            'cpu_us_per_sample': med(name, 'cpu_us_per_sample'),
            'cpu_with_exit_us_per_sample': med(name, 'cpu_with_exit_us_per_sample'),
            'answered': med(name, 'answered_fraction'),
            'rss_growth_mib': med(name, 'rss_growth_mib'),
        }
    nd, rl = out['node'], out['relay']
    nd['rrd_fraction'] = float(
        statistics.median(r.get('rrd_samples', 0) / max(r['sent'], 1) for r in runs['node'])
    )
    nd['threads_us_per_sample'] = {
        k: float(statistics.median(r['thread_cpu_us_per_sample'].get(k, 0.0)
                                   for r in runs['node']))
        for k in runs['node'][-1]['thread_cpu_us_per_sample']
    }
    out['writer'] = {
        'rss_growth_mib': med('node', 'writer_rss_growth_mib'),
        'cpu_us_per_sample': med('node', 'writer_cpu_us_per_sample'),
        'growth_window': 'each node stream, about its whole duration',
    }
    out['node_vs_relay'] = {
        'p99_ratio': nd['p99_ms'] / rl['p99_ms'],
        'cpu_ratio': nd['cpu_us_per_sample'] / rl['cpu_us_per_sample'],
        'over_5ms_points_above_target': 100.0 * (nd['over_5ms'] - 2.0 * rl['over_5ms']) - 0.5,
    }
    return out


def bench_memory(minutes: float, rate: float = 1000.0, last_minutes: float = 5.0) -> dict:
    """
    One long node run (Rerun on): RSS growth of the node and of its writer at the end.

    The growth is over the last ``last_minutes`` of the stream (all of it if shorter).
    """
    r = bench_node(60.0 * minutes, rate, growth_window_s=60.0 * last_minutes)
    return {
        'minutes': minutes,
        'growth_window_s': r['rss_growth_window_s'],
        'node': {
            'rss_growth_mib': r['rss_growth_mib'],
            'rss_start_mib': r['rss_start_mib'],
            'rss_end_mib': r['rss_end_mib'],
            'answered': r['answered_fraction'],
            'p99_ms': r['latency_p99_ms'],
            'cpu_us_per_sample': r['cpu_us_per_sample'],
        },
        'writer': {
            'rss_growth_mib': r['writer_rss_growth_mib'],
            'rss_start_mib': r['writer_rss_start_mib'],
            'rss_end_mib': r['writer_rss_end_mib'],
        },
        'details': r,
    }


def print_pair(p: dict, stalls: dict | None = None) -> None:
    """Print the interleaved node/relay table (medians) and the per-thread CPU."""
    print(
        f'Node against relay, interleaved {"relay, node, " * p["rounds"]}'.rstrip(', ')
        + f', {p["seconds"]:.0f} s each at 1 kHz; medians'
    )
    print('  middle     answered    p50 ms    p99 ms   >5 ms   CPU us/sample (with exit)')
    for name in ('relay', 'node'):
        x = p[name]
        print(
            f'  {name:8s} {100 * x["answered"]:8.2f} %  {x["p50_ms"]:8.2f}  {x["p99_ms"]:8.2f}  '
            f'{100 * x["over_5ms"]:5.1f} %  {x["cpu_us_per_sample"]:8.0f} '
            f'({x["cpu_with_exit_us_per_sample"]:.0f})'
        )
    r = p['node_vs_relay']
    print(
        f'  node/relay: p99 {r["p99_ratio"]:.2f}x (target <= 2), CPU {r["cpu_ratio"]:.2f}x '
        f'(target <= 1.5), >5 ms {r["over_5ms_points_above_target"]:+.1f} points against '
        'the target (<= 0)'
    )
    nd = p['node']
    print(
        f'  node: .rrd holds {100 * nd["rrd_fraction"]:.2f} % of the samples sent; RSS growth '
        f'node {nd["rss_growth_mib"]:+.2f} MiB, writer {p["writer"]["rss_growth_mib"]:+.2f} '
        'MiB over each run'
    )
    print('  node CPU per sample by thread [us]: ' + ', '.join(
        f'{k} {v:.0f}' for k, v in nd['threads_us_per_sample'].items() if v >= 0.5
    ) + f'; writer process {p["writer"]["cpu_us_per_sample"]:.0f}')
    for name in ('relay', 'node'):
        for k, x in enumerate(p['runs'][name]):
            print(
                f'  run {name} {k + 1}: p99 {x["latency_p99_ms"]:.2f} ms, >5 ms '
                f'{100 * x["over_5ms_fraction"]:.1f} %, CPU {x["cpu_us_per_sample"]:.0f} us, '
                f'worst {x["worst_latencies_ms_at_s"][:3]}'
            )
    if stalls:
        print(
            f'  machine (freeze probe beside it): a busy loop lost '
            f'{100 * stalls["lost_fraction"]:.2f} % of {stalls["seconds"]:.0f} s to freezes over '
            f'1 ms; {stalls["gaps_over_5ms_per_min"]:.0f} per minute over 5 ms, longest '
            f'{stalls["longest_ms"]:.0f} ms'
        )


def bench_stalls(seconds: float, threshold: float = 1e-3) -> dict:
    """
    Measure how often this machine freezes a busy thread.

    A loop reads the clock as fast as it can and records every gap longer than
    ``threshold`` seconds. On a quiet dedicated core the gaps are microseconds; what it
    finds bounds any latency measured here.
    """
    gaps = []
    t0 = last = time.perf_counter()
    while last - t0 < seconds:
        now = time.perf_counter()
        if now - last > threshold:
            gaps.append(now - last)
        last = now
    g = np.array(gaps) if gaps else np.zeros(1)
    return {
        'seconds': seconds,
        'lost_fraction': float(g.sum() / seconds),
        'gaps_over_5ms_per_min': float((g > 5e-3).sum() * 60.0 / seconds),
        'longest_ms': float(1e3 * g.max()),
    }


def bench_writer(seconds: float, rate_hz: float = 1000.0, file_batch_s: float = 20.0) -> dict:
    """RSS of the Rerun writer process fed a solved abduction at 1 kHz in real time."""
    from .rerun_log import RerunLogger
    from .review_demo import abduction_samples

    cfg = load_muscles(THESIS)[0]
    mv = abduction_samples(cfg, rate_hz=rate_hz, cycles=1.0, top_deg=(80.0,))
    with tempfile.TemporaryDirectory() as tmp:
        log = RerunLogger(os.path.join(tmp, 'writer.rrd'), [cfg], file_batch_s=file_batch_s)
        pid = log._proc.pid
        rss0, cpu0 = _proc_stats(pid)
        samples, contours = mv.samples, mv.contours
        n = len(samples)
        rss_t, rss = [], []
        start = time.monotonic()
        j = ci = 0
        while True:
            now = time.monotonic() - start
            if now >= seconds:
                break
            if now >= len(rss):
                rss_t.append(now)
                rss.append(_proc_stats(pid)[0])
            due = j / rate_hz
            if due > now:
                time.sleep(due - now)
                continue
            loop, i = divmod(j, n)
            t, status, contact, message, values = samples[i]
            shift = loop * mv.duration
            log.sample(cfg.name, t + shift, status, contact, message, values)
            if i == 0:
                ci = 0
            while ci < len(contours) and contours[ci][0] <= t:
                c = contours[ci]
                log.contour(cfg.name, c[0] + shift, c[1], c[2], c[3])
                ci += 1
            j += 1
        rss1, cpu1 = _proc_stats(pid)
        t_run = time.monotonic() - start
        log.close()
        size = sum(os.path.getsize(p) for p in log.paths)
    half = len(rss) // 2
    # RSS moves by a few MiB either way as allocators take and return pages, so beside the
    # difference of two readings the figure is the least-squares slope over the second half
    slope = (
        float(np.polyfit(np.asarray(rss_t[half:]), np.asarray(rss[half:]), 1)[0])
        if len(rss) - half >= 3 else 0.0
    )
    return {
        'seconds': t_run,
        'file_batch_s': file_batch_s,
        'rss_slope_second_half_mib_per_5min': 300.0 * slope,
        'samples': j,
        'rss_start_mib': rss0,
        'rss_end_mib': rss1,
        'rss_growth_second_half_mib': (rss[-1] - rss[half]) if len(rss) > 1 else 0.0,
        'rss_growth_second_half_seconds': (rss_t[-1] - rss_t[half]) if len(rss) > 1 else 0.0,
        'rss_peak_mib': max(rss + [rss1]),
        'cpu_fraction': (cpu1 - cpu0) / t_run,
        'rrd_mb_per_min': size / 1e6 / (t_run / 60.0),
        'files': len(log.paths),
    }


def print_writer(w: dict) -> None:
    print(
        f'Rerun writer process alone, fed a solved 1 kHz abduction for {w["seconds"]:.0f} s '
        f'({w["samples"]} samples, contours at 30 Hz)'
    )
    print(
        f'  RSS {w["rss_start_mib"]:.1f} -> {w["rss_end_mib"]:.1f} MiB (peak '
        f'{w["rss_peak_mib"]:.1f}); growth over the last '
        f'{w["rss_growth_second_half_seconds"]:.0f} s: '
        f'{w["rss_growth_second_half_mib"]:+.2f} MiB (fitted slope '
        f'{w["rss_slope_second_half_mib_per_5min"]:+.2f} MiB per 5 min); '
        f'CPU {100 * w["cpu_fraction"]:.0f} %; .rrd {w["rrd_mb_per_min"]:.1f} MB/min'
    )


def write_abduction_bag(path: str, seconds: float, rate: float = 1000.0) -> int:
    """Write a rosbag2 MCAP bag of the bench's abduction (with an excitation at 100 Hz)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    F64 = ts.types['std_msgs/msg/Float64']
    th, vel = abduction(rate, seconds)
    empty = np.array([], dtype=float)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection('/joint_states', JS.__msgtype__, typestore=ts)
        ex = w.add_connection('/deltoid/excitation', F64.__msgtype__, typestore=ts)
        for k in range(len(th)):
            ns = 10**9 + int(round(k * 1e9 / rate))
            if k % int(rate / 100) == 0:
                u = 0.5 - 0.5 * math.cos(2 * math.pi * 0.05 * k / rate)
                w.write(ex, ns, ts.serialize_cdr(F64(u), F64.__msgtype__))
            msg = JS(Hdr(Time(ns // 10**9, ns % 10**9), ''), ['shoulder_abduction'],
                     np.array([th[k]]), np.array([vel[k]]), empty)
            w.write(js, ns, ts.serialize_cdr(msg, JS.__msgtype__))
    return len(th)


def bench_process(seconds: float) -> dict:
    """
    ``process`` end to end on the same generated bag: compiled path against the channel.

    Each run reads the bag, answers every sample, and writes the parquet table, the
    summary, review.rrd and the figures into a folder of its own, as the command does.
    """
    import shutil

    from . import analysis

    tmp = tempfile.mkdtemp(prefix='thickwrap_bench_process_')
    try:
        path = os.path.join(tmp, 'abduction')
        n = write_abduction_bag(path, seconds)
        st = analysis.settings(THESIS)
        analysis.analyse({'time': [0.0, 0.001], 'position': [0.1, 0.1]}, st)  # compile, warm
        out = {'seconds_of_recording': seconds, 'samples': n}
        for name, batch in (('channel', False), ('compiled', None)):
            t0 = time.perf_counter()
            _, rec, res = analysis.analyse(path, st, batch=batch)
            t1 = time.perf_counter()
            analysis.write(os.path.join(tmp, f'out_{name}'), st, rec, res)
            t2 = time.perf_counter()
            out[name] = {
                'total_s': t2 - t0,
                'read_s': rec.read_seconds,
                'answer_s': res[0].seconds,
                'write_s': t2 - t1,
                'compiled_samples': res[0].compiled,
                'samples_per_s': n / (t2 - t0),
            }
        sps, ch = out['compiled']['samples_per_s'], out['channel']['samples_per_s']
        out.update(
            samples_per_s=sps,
            channel_samples_per_s=ch,
            speedup=sps / ch,
            one_hour_1khz_s=3.6e6 / sps,
            channel_one_hour_1khz_s=3.6e6 / ch,
        )
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _ready_s(env: dict, peer, timeout: float = 900.0) -> float:
    """
    Start thickwrap_node (default preset, recording on) and time launch -> subscribed.

    The end is the node's ``joint_states`` subscription seen by ``peer`` through the ROS
    graph, which the node creates only after it has compiled and checked its muscles.
    """
    tmp = tempfile.mkdtemp(prefix='thickwrap_bench_start_')
    cmd = [node_executable(), '--ros-args', '-p', f'rrd_path:={os.path.join(tmp, "s.rrd")}']
    t0 = time.monotonic()
    node = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        while time.monotonic() - t0 < timeout:
            infos = peer.get_subscriptions_info_by_topic('/joint_states')
            if any(i.node_name == 'thickwrap_node' for i in infos):
                return time.monotonic() - t0
            if node.poll() is not None:
                raise RuntimeError(f'thickwrap_node exited with {node.returncode}: '
                                   f'{node.stderr.read()[-2000:]}')
            time.sleep(0.02)
        raise RuntimeError(f'thickwrap_node did not subscribe within {timeout} s')
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=60)
        except subprocess.TimeoutExpired:
            node.kill()


def bench_startup(smoke: bool = False, warm_runs: int = 3) -> dict:
    """
    Time thickwrap_node from launch to a subscription a peer sees, three ways.

    - ``cold_ready_s``: an empty numba cache (a fresh ``NUMBA_CACHE_DIR``): the node
      compiles its kernels first;
    - ``installed_ready_s``: the first start after ``python -m thickwrap_ros compile`` (what
      ``scripts/setup.sh`` runs) filled a fresh cache for the installed tree;
    - ``warm_ready_s``: the median of the next ``warm_runs`` starts on that cache.

    ``smoke`` measures the warm start only (on the cache of the installed tree as it is).
    """
    import rclpy

    from ament_index_python.packages import get_package_prefix

    out = {'cold_ready_s': math.nan, 'installed_ready_s': math.nan, 'compile_s': math.nan}
    caches = [tempfile.mkdtemp(prefix='thickwrap_bench_numba_') for _ in range(2)]
    rclpy.init()
    peer = rclpy.create_node('bench_startup_peer')
    try:
        env = dict(os.environ)
        if not smoke:
            out['cold_ready_s'] = _ready_s(dict(env, NUMBA_CACHE_DIR=caches[0]), peer)
            env['NUMBA_CACHE_DIR'] = caches[1]
            t0 = time.monotonic()
            # the installed tree, as setup.sh compiles it: a working directory without the
            # sources, so that Python imports the package from the install space
            subprocess.run([sys.executable, '-m', 'thickwrap_ros', 'compile'], env=env,
                           cwd=get_package_prefix('thickwrap_ros'), check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            out['compile_s'] = time.monotonic() - t0
            out['installed_ready_s'] = _ready_s(env, peer)
        warm = [_ready_s(env, peer) for _ in range(1 if smoke else warm_runs)]
        out['warm_ready_s'] = float(statistics.median(warm))
        out['warm_runs_s'] = warm
        out['installed_over_warm'] = out['installed_ready_s'] / out['warm_ready_s']
        return out
    finally:
        peer.destroy_node()
        rclpy.try_shutdown()
        import shutil

        for c in caches:
            shutil.rmtree(c, ignore_errors=True)


def bench_source_rate(seconds: float, rate: float = 1000.0) -> dict:
    """
    Measure the rate abduction_source keeps: its stamps and their arrival, against ``rate``.

    The source runs as a process of its own (its shipped params file, ``rate_hz`` set), this
    process receives ``joint_states`` for ``seconds``.
    """
    import rclpy
    from sensor_msgs.msg import JointState

    exe = os.path.join(os.path.dirname(node_executable()), 'abduction_source')
    name = 'bench_source_rx'
    src = subprocess.Popen(
        [exe, '--ros-args', '-p', f'rate_hz:={float(rate)}', '-p', 'cycles:=0',
         '-p', f'wait_for:={name}', '-p', 'wait_for_subscriber_s:=30.0'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    rclpy.init()
    rx = rclpy.create_node(name)
    stamps, arrivals = [], []

    def on_msg(m):
        stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
        arrivals.append(time.monotonic())

    rx.create_subscription(JointState, '/joint_states', on_msg, 1000)
    try:
        end = time.monotonic() + 30.0
        while not stamps and time.monotonic() < end:
            rclpy.spin_once(rx, timeout_sec=0.05)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(rx, timeout_sec=0.05)
    finally:
        rx.destroy_node()
        rclpy.try_shutdown()
        src.send_signal(signal.SIGINT)
        src.wait(timeout=30)
    n = len(stamps)
    if n < 2:
        return {'requested_hz': rate, 'samples': n, 'stamp_rate_hz': 0.0,
                'arrival_rate_hz': 0.0, 'rate_error': 1.0}
    stamp_rate = (n - 1) / (stamps[-1] - stamps[0])
    arrival_rate = (n - 1) / (arrivals[-1] - arrivals[0])
    return {
        'requested_hz': rate,
        'samples': n,
        'stamp_rate_hz': stamp_rate,
        'arrival_rate_hz': arrival_rate,
        'rate_error': stamp_rate / rate - 1.0,
    }


def run(smoke: bool, node_seconds: float, pair_seconds: float = 15.0,
        pair_rounds: int = 2) -> dict:
    seconds = 0.2 if smoke else 4.0
    fast = bench_tracker('auto', seconds)
    ref = bench_tracker('reference', 0.05 if smoke else 0.5)
    cold = bench_cold(2 if smoke else 8)
    per_update_ms = 1e3 / fast['updates_per_s']
    out = {
        'tracker': fast,
        'tracker_reference': ref,
        'cold': cold,
        'cold_over_update': cold['cold_ms'] / per_update_ms,
        'beads': bench_beads([8, 32] if smoke else [8, 32, 128, 1024, 16384, 131072, 262144]),
    }
    out.update(run_pair(smoke, pair_seconds, pair_rounds))
    if not smoke:
        out['node_rerun_off'] = bench_node(node_seconds, rerun=False)
        out['dds_baseline'] = bench_node(node_seconds, pipeline='direct')
    out['process'] = bench_process(5.0 if smoke else 600.0)
    out['source'] = bench_source_rate(2.0 if smoke else 30.0)
    out['startup'] = bench_startup(smoke)
    return out


def run_pair(smoke: bool, pair_seconds: float = 15.0, pair_rounds: int = 2) -> dict:
    """Run the freeze probe, the interleaved node/relay run, and the probe again."""
    probe = 1.0 if smoke else 10.0
    out = {'stalls': bench_stalls(probe)}
    out['pair'] = bench_pair(1.0 if smoke else pair_seconds, 1 if smoke else pair_rounds)
    out['stalls_after'] = bench_stalls(probe)
    out['node'] = out['pair']['runs']['node'][-1]
    out['relay'] = out['pair']['runs']['relay'][-1]
    return out


def print_stalls(st: dict, when: str = '') -> None:
    print(
        f'Machine{when}: a busy loop alone lost {100 * st["lost_fraction"]:.2f} % of '
        f'{st["seconds"]:.0f} s to freezes '
        f'over 1 ms; {st["gaps_over_5ms_per_min"]:.0f} per minute over 5 ms, longest '
        f'{st["longest_ms"]:.0f} ms'
    )


def print_table(r: dict) -> None:
    t, tr, c = r['tracker'], r['tracker_reference'], r['cold']
    print('Tracker, 1 kHz abduction 0-80-0 deg at 0.5 Hz (one core)')
    print(
        f'  fast path:      {t["updates_per_s"]:9.0f} updates/s   p50 {t["p50_us"]:7.1f} us   '
        f'p99 {t["p99_us"]:7.1f} us   max residual {t["max_residual"]:.1e}   '
        f'({t["updates"]} updates)'
    )
    print(
        f'  reference path: {tr["updates_per_s"]:9.0f} updates/s   p50 {tr["p50_us"]:7.1f} us   '
        f'p99 {tr["p99_us"]:7.1f} us   max residual {tr["max_residual"]:.1e}'
    )
    print(
        f'Cold position-level solve (reference path): {c["cold_ms"]:.1f} ms, residual '
        f'{c["max_residual"]:.1e}'
        f'  -> {r["cold_over_update"]:.0f}x a tracker update'
    )
    print('Bead chain (method B) vs continuous, Table 3.1 setting')
    print('       N   bead error   cont. error     bead ms   cont. ms      ratio')
    for b in r['beads']['rows']:
        print(
            f'  {b["n"]:6d}   {b["bead_error"]:10.2e}   {b["continuous_error"]:10.2e}   '
            f'{b["bead_ms"]:9.3f}'
            f'   {b["continuous_ms"]:8.3f}   {b["ratio"]:8.0f}'
        )
    bd = r['beads']
    print(
        f'  errors against the converged answer ({CONVERGED_STEPS} fixed steps; a tenth of '
        'them differs by '
        f'{bd["converged_spread"]:.1e}, scipy DOP853 at rtol 1e-12 by '
        f'{bd["scipy_reference_gap"]:.1e})'
    )
    print(
        '  '
        + (
            f'bead error first at or below the continuous one at N = {bd["matched_n"]}: '
            f'ratio {bd["ratio"]:.0f}'
            if bd['matched_n']
            else f'no N matched the continuous error; ratio at the largest N {bd["ratio"]:.0f}'
        )
    )
    print_stalls(r['stalls'], ' (before the node runs)')
    print_pair(r['pair'])
    print_stalls(r['stalls_after'], ' (after them)')
    rows = [
        (name, r[key]) for name, key in (
            ('thickwrap_node, Rerun off', 'node_rerun_off'),
            ('none (direct DDS)', 'dds_baseline'),
        ) if key in r
    ]
    if rows:
        print('Publisher process (1 kHz JointState) -> middle -> receiver, one run each')
        print('  middle                      answered     p50 ms    p99 ms   >5 ms   CPU')
    for name, x in rows:
        print(
            f'  {name:26s} {100 * x["answered_fraction"]:8.2f} %  {x["latency_p50_ms"]:8.2f}  '
            f'{x["latency_p99_ms"]:8.2f}  {100 * x["over_5ms_fraction"]:5.1f} %  '
            f'{100 * x["cpu_fraction"]:3.0f} %'
        )
    print_process(r['process'])
    print_startup(r['startup'])
    src = r['source']
    print(
        f'abduction_source at {src["requested_hz"]:.0f} Hz: stamps {src["stamp_rate_hz"]:.2f} Hz '
        f'({100 * src["rate_error"]:+.2f} %), arrivals {src["arrival_rate_hz"]:.2f} Hz, '
        f'{src["samples"]} samples'
    )


def print_startup(st: dict) -> None:
    print(
        'thickwrap_node, launch -> subscribed (config/shoulder.yaml, Rerun on): cold cache '
        f'{st["cold_ready_s"]:.1f} s; after compile ({st["compile_s"]:.1f} s) '
        f'{st["installed_ready_s"]:.1f} s; warm {st["warm_ready_s"]:.1f} s (median of '
        f'{len(st["warm_runs_s"])}); first start after compile / warm '
        f'{st["installed_over_warm"]:.2f}'
    )


def print_process(p: dict) -> None:
    print(
        f'process, generated {p["seconds_of_recording"] / 60:.1f}-minute 1 kHz MCAP bag '
        f'({p["samples"]} samples), end to end (read, answer, write parquet, summary, '
        'review.rrd, figures)'
    )
    print('  path                  total s   read s  answer s  write s    samples/s')
    for name in ('channel', 'compiled'):
        x = p[name]
        label = 'one by one (channel)' if name == 'channel' else 'compiled trajectory'
        print(
            f'  {label:20s} {x["total_s"]:8.1f} {x["read_s"]:8.1f} {x["answer_s"]:9.1f} '
            f'{x["write_s"]:8.1f} {x["samples_per_s"]:12.0f}'
        )
    print(
        f'  speedup {p["speedup"]:.2f}x; one hour at 1 kHz: {p["one_hour_1khz_s"] / 60:.1f} min '
        f'(one by one: {p["channel_one_hour_1khz_s"] / 60:.1f} min)'
    )


def summary(r: dict) -> dict:
    """Return the keys of ``bench --json`` for the node (the targets), from a run_pair result."""
    p = r['pair']
    keys = ('p99_ms', 'over_5ms', 'cpu_us_per_sample', 'answered', 'rss_growth_mib')
    out = {
        'node_vs_relay': dict(p['node_vs_relay']),
        'node': {k: p['node'][k] for k in keys + ('rrd_fraction', 'threads_us_per_sample')},
        'relay': {k: p['relay'][k] for k in keys},
        'writer': dict(p['writer']),
        'machine_lost_fraction': r['stalls']['lost_fraction'],
        'machine_lost_fraction_after': r['stalls_after']['lost_fraction'],
    }
    m = r.get('memory')
    if m:
        out['node']['rss_growth_mib'] = m['node']['rss_growth_mib']
        out['writer']['rss_growth_mib'] = m['writer']['rss_growth_mib']
        out['writer']['growth_window'] = (
            f'the last {m["growth_window_s"]:.0f} s of a {m["minutes"]:g}-minute node run'
        )
    return out


def print_memory(m: dict) -> None:
    print(
        f'Node with Rerun on, {m["minutes"]:g} minutes at 1 kHz: RSS growth over the last '
        f'{m["growth_window_s"]:.0f} s: node {m["node"]["rss_growth_mib"]:+.2f} MiB '
        f'({m["node"]["rss_start_mib"]:.1f} -> {m["node"]["rss_end_mib"]:.1f}), writer '
        f'{m["writer"]["rss_growth_mib"]:+.2f} MiB ({m["writer"]["rss_start_mib"]:.1f} -> '
        f'{m["writer"]["rss_end_mib"]:.1f}); answered {100 * m["node"]["answered"]:.2f} %, '
        f'p99 {m["node"]["p99_ms"]:.2f} ms'
    )


def main(args) -> int:
    writer_s = 3.0 if args.smoke else float(getattr(args, 'writer_seconds', 600.0))
    if getattr(args, 'startup_only', False):
        st = bench_startup(args.smoke)
        if args.json:
            json.dump({'startup': st}, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_startup(st)
        return 0
    if getattr(args, 'writer_only', False):
        w = bench_writer(writer_s)
        if args.json:
            json.dump(w, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_writer(w)
        return 0
    pair_s = float(getattr(args, 'pair_seconds', 15.0))
    rounds = int(getattr(args, 'pair_rounds', 2))
    memory = float(getattr(args, 'memory_minutes', 0.0) or 0.0)
    if getattr(args, 'pair_only', False):
        r = run_pair(args.smoke, pair_s, rounds)
        if memory > 0:
            r['memory'] = bench_memory(memory)
        if args.json:
            json.dump({**summary(r), 'details': r}, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_stalls(r['stalls'], ' (before the node runs)')
            print_pair(r['pair'])
            print_stalls(r['stalls_after'], ' (after them)')
            if memory > 0:
                print_memory(r['memory'])
        return 0
    r = run(args.smoke, args.node_seconds, pair_s, rounds)
    if memory > 0:
        r['memory'] = bench_memory(memory)
    if writer_s > 0:
        r['writer'] = bench_writer(writer_s)
    if args.json:
        nd = r['pair']['node']
        flat = {
            'updates_per_s': r['tracker']['updates_per_s'],
            'p50_us': r['tracker']['p50_us'],
            'p99_us': r['tracker']['p99_us'],
            'max_residual': r['tracker']['max_residual'],
            'cold_solve_ms': r['cold']['cold_ms'],
            'cold_over_update': r['cold_over_update'],
            'bead_ratio': r['beads']['ratio'],
            'bead_matched_n': r['beads']['matched_n'],
            'node_answered_fraction': nd['answered'],
            'latency_p50_ms': nd['p50_ms'],
            'latency_p99_ms': nd['p99_ms'],
            'rss_start_mib': r['node']['rss_start_mib'],
            'rss_end_mib': r['node']['rss_end_mib'],
            'cpu_fraction': float(statistics.median(
                x['cpu_fraction'] for x in r['pair']['runs']['node']
            )),
            'relay_latency_p99_ms': r['pair']['relay']['p99_ms'],
            'dds_latency_p99_ms': r.get('dds_baseline', {}).get('latency_p99_ms', math.nan),
            'machine_lost_fraction': r['stalls']['lost_fraction'],
            'writer_rss_slope_second_half_mib_per_5min': r.get('writer', {}).get(
                'rss_slope_second_half_mib_per_5min', float('nan')
            ),
            'source.rate_error': r['source']['rate_error'],
            'startup': {
                k: r['startup'][k]
                for k in ('cold_ready_s', 'installed_ready_s', 'warm_ready_s', 'compile_s')
            },
            'process': {
                k: r['process'][k]
                for k in ('samples_per_s', 'channel_samples_per_s', 'speedup', 'one_hour_1khz_s')
            },
            **summary(r),
            'details': r,
        }
        json.dump(flat, sys.stdout, indent=1, default=float)
        sys.stdout.write('\n')
    else:
        print_table(r)
        if 'memory' in r:
            print_memory(r['memory'])
        if 'writer' in r:
            print_writer(r['writer'])
    return 0

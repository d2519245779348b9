"""
The node end to end at 1 kHz: a publisher process -> the node (or a relay) -> this process.

``bench_pair`` runs the node against ``relay`` (the floor of a Python process between two
topics) interleaved, on the same stream from ``publisher``; ``bench_stalls`` measures how
often the machine itself freezes a busy thread, which bounds every latency here.
"""

from __future__ import annotations

import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from . import proc
from .common import node_executable, THESIS


def _rrd_samples(path: str, muscle: str = 'deltoid') -> int:
    """Count the answered samples (``series/status/<muscle>``) in a recording and its rolls."""
    from ...review.reader import read_rrd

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


def bench_node(
    seconds: float,
    rate: float = 1000.0,
    pipeline: str = 'node',
    rerun: bool = True,
    growth_window_s: float | None = None,
    read_back: bool = False,
    keep_log: bool = False,
    nominal_stamps: bool = False,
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
    ``read_back`` counts the samples of the ``.rrd``; ``keep_log`` returns the middle
    process' output (``log``: the node's shutdown summary holds its input counts);
    ``nominal_stamps`` stamps each sample at its time on the schedule (``publisher``).
    """
    import rclpy
    from rclpy.qos import qos_profile_sensor_data, QoSProfile
    from sensor_msgs.msg import JointState
    from thickwrap_msgs.msg import MuscleState

    from ...ros.sample_reader import SampleReader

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
        cmd = [sys.executable, '-m', 'thickwrap_ros.tools.bench.relay']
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
        ready = {'node': ']: ready: muscles', 'relay': 'relay ready'}.get(pipeline)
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
            [sys.executable, '-m', 'thickwrap_ros.tools.bench.publisher', str(rate), str(seconds)]
            + (['nominal'] if nominal_stamps else []),
            stdout=subprocess.PIPE,
            text=True,
        )
        # the publisher waits for its subscriber and settles 1 s: the window opens with
        # its first sample
        end = time.monotonic() + 60.0
        while not lat and pub.poll() is None and time.monotonic() < end:
            time.sleep(0.001)
        snap0 = proc.snapshot(middle.pid)
        t_start = time.monotonic()
        rss_t, rss, writer_rss = [], [], []
        while pub.poll() is None:
            time.sleep(0.05)
            now = time.monotonic() - t_start
            if now > len(rss_t):
                s = proc.snapshot(middle.pid)
                rss_t.append(now)
                rss.append(s['rss'])
                writer_rss.append(s['child_rss'])
        snap1 = proc.snapshot(middle.pid)
        t_run = time.monotonic() - t_start
        time.sleep(2.0)
        sent = int(pub.stdout.read().strip() or 0)
    finally:
        reader.stop()
        middle.send_signal(2)
        cpu_exit = proc.wait_rusage(middle, 60.0)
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
        'rss_growth_mib': proc.growth(rss_t, rss, window),
        'rss_growth_window_s': min(window, rss_t[-1] - rss_t[0]) if len(rss_t) > 1 else 0.0,
        'cpu_fraction': (cpu + child) / t_run,
        'cpu_us_per_sample': per * (cpu + child),
        'process_cpu_us_per_sample': per * cpu,
        'cpu_with_exit_us_per_sample': per * (cpu_exit - snap0['cpu'] - snap0['child_cpu']),
        'thread_cpu_us_per_sample': dict(sorted(threads.items(), key=lambda kv: -kv[1])),
        'writer_rss_start_mib': snap0['child_rss'],
        'writer_rss_end_mib': snap1['child_rss'],
        'writer_rss_growth_mib': proc.growth(rss_t, writer_rss, window),
        'writer_cpu_fraction': child / t_run,
        'writer_cpu_us_per_sample': per * child,
        'rrd_bytes': os.path.getsize(rrd) if os.path.exists(rrd) else 0,
        'exit_code': middle.returncode,
        'worst_latencies_ms_at_s': [(round(float(a), 2), round(float(t), 3)) for a, t in worst],
    }
    if read_back and pipeline == 'node' and rerun:
        out['rrd_samples'] = _rrd_samples(rrd)
    if keep_log:
        with open(log_path, encoding='utf-8') as f:
            out['log'] = f.read()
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


def print_stalls(st: dict, when: str = '') -> None:
    print(
        f'Machine{when}: a busy loop alone lost {100 * st["lost_fraction"]:.2f} % of '
        f'{st["seconds"]:.0f} s to freezes '
        f'over 1 ms; {st["gaps_over_5ms_per_min"]:.0f} per minute over 5 ms, longest '
        f'{st["longest_ms"]:.0f} ms'
    )


def print_memory(m: dict) -> None:
    print(
        f'Node with Rerun on, {m["minutes"]:g} minutes at 1 kHz: RSS growth over the last '
        f'{m["growth_window_s"]:.0f} s: node {m["node"]["rss_growth_mib"]:+.2f} MiB '
        f'({m["node"]["rss_start_mib"]:.1f} -> {m["node"]["rss_end_mib"]:.1f}), writer '
        f'{m["writer"]["rss_growth_mib"]:+.2f} MiB ({m["writer"]["rss_start_mib"]:.1f} -> '
        f'{m["writer"]["rss_end_mib"]:.1f}); answered {100 * m["node"]["answered"]:.2f} %, '
        f'p99 {m["node"]["p99_ms"]:.2f} ms'
    )

"""
The live EMG chain's figures: throughput (``emg.samples_per_s``) and latency (``emg.latency_ms``).

Feeds synthetic raw EMG (Gaussian noise of 10 uV with a DC offset) through ``EMGChannels``
in chunks, as a subscriber would, and reports the samples per second per channel and in
total, and the factor over real time. The first chunk, which compiles the kernels when
numba is there, is not timed. Nothing is asserted: the figure depends on the machine and
on what else runs on it.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...solver import emg, jit


def bench_emg(n_channels: int = 8, chunk: int = 20, rate_hz: float = 2000.0,
              seconds: float = 30.0, seed: int = 0) -> dict:
    """Run ``seconds`` of EMG through the live chain in chunks; return the throughput."""
    settings = emg.EMGSettings(rate_hz=rate_hz, calibration_s=1.0)
    n = int(seconds * rate_hz)
    rng = np.random.default_rng(seed)
    x = -2e-5 + 1e-5 * rng.standard_normal((n, n_channels))
    chain = emg.EMGChannels(settings, n_channels)
    chain.process(x[:chunk], first_index=0)  # compiles the kernels (numba), not timed
    chain.reset()
    start = time.perf_counter()
    for i in range(0, n, chunk):
        chain.process(x[i:i + chunk], first_index=i)
    elapsed = time.perf_counter() - start
    per_channel = n / elapsed
    return {
        'n_channels': n_channels, 'chunk': chunk, 'rate_hz': rate_hz, 'samples': n,
        'elapsed_s': elapsed, 'chunk_us': 1e6 * elapsed / -(-n // chunk),
        'samples_per_s_per_channel': per_channel,
        'samples_per_s_total': per_channel * n_channels,
        'real_time_factor': per_channel / rate_hz, 'compiled': jit.JIT,
    }


def print_emg(r: dict) -> None:
    """Print one line of ``bench_emg``'s figures."""
    channels = f'{r["n_channels"]} channel{"s" if r["n_channels"] != 1 else ""}'
    print(f'EMG chain, {channels} at {r["rate_hz"]:g} Hz in chunks of '
          f'{r["chunk"]} ({"compiled" if r["compiled"] else "plain Python"} kernels): '
          f'{r["samples_per_s_per_channel"]:,.0f} samples/s per channel, '
          f'{r["samples_per_s_total"]:,.0f} in total, {r["real_time_factor"]:.0f} x real '
          f'time ({r["chunk_us"]:.1f} us a chunk)')


def bench_latency(seconds: float = 20.0, rate_hz: float = 50.0) -> dict:
    """
    ``emg.latency_ms``: an EMG message's publish to its excitation's arrival, beside the node's.

    ``emg_envelope`` (publishing after every EMG message) and ``thickwrap_node`` run side by
    side; this process sends, ``rate_hz`` times a second and in turn, one EMG message of 20
    samples (2 kHz) and waits for ``middle_deltoid/excitation``, then one JointState and
    waits for ``middle_deltoid/state``. Both latencies include the way there and back over
    DDS; p50 and p99 of each, over the same run.
    """
    import os
    import subprocess

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    from thickwrap_msgs.msg import EMG, MuscleState

    from .common import node_executable
    from ...model.presets import default_config_path

    lib = os.path.dirname(node_executable())
    config = default_config_path()
    procs = [
        subprocess.Popen([os.path.join(lib, 'emg_envelope'), '--ros-args', '--params-file',
                          config, '-p', 'middle_deltoid.emg_channel:=EMG1', '-p',
                          'rate_hz:=0.0'], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE),
        subprocess.Popen([node_executable(), '--ros-args', '--params-file', config, '-p',
                          "rrd_path:=''"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE),
    ]
    rclpy.init()
    node = rclpy.create_node('bench_emg_latency')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    got = {'emg': [], 'joint': []}
    node.create_subscription(Float64, '/middle_deltoid/excitation',
                             lambda m: got['emg'].append(time.perf_counter()), 100)
    node.create_subscription(MuscleState, '/middle_deltoid/state',
                             lambda m: got['joint'].append(time.perf_counter()), 100)
    emg_pub = node.create_publisher(EMG, '/emg', 100)
    js_pub = node.create_publisher(JointState, '/joint_states', 100)
    rng = np.random.default_rng(0)
    lat = {'emg': [], 'joint': []}

    def wait(key, n, limit):
        end = time.perf_counter() + limit
        while len(got[key]) < n and time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.001)
        return len(got[key]) >= n

    try:
        end = time.perf_counter() + 300.0
        while time.perf_counter() < end and not (emg_pub.get_subscription_count()
                                                 and js_pub.get_subscription_count()):
            ex.spin_once(timeout_sec=0.05)
        k, start = 0, time.perf_counter()
        warm = 10  # messages not timed (discovery, first calls)
        while time.perf_counter() - start < seconds + warm / rate_hz:
            tick = time.perf_counter()
            m = EMG()
            m.header.stamp = node.get_clock().now().to_msg()
            m.channel_names, m.sample_rate, m.first_sample = ['EMG1'], 2000.0, 20 * k
            m.samples = (1e-5 * rng.standard_normal(20)).tolist()
            sent = time.perf_counter()
            emg_pub.publish(m)
            if wait('emg', len(got['emg']) + 1, 0.5) and k >= warm:
                lat['emg'].append(got['emg'][-1] - sent)
            js = JointState()
            js.header.stamp = node.get_clock().now().to_msg()
            js.name, js.position, js.velocity = ['shoulder_abduction'], [0.5], [0.0]
            sent = time.perf_counter()
            js_pub.publish(js)
            if wait('joint', len(got['joint']) + 1, 0.5) and k >= warm:
                lat['joint'].append(got['joint'][-1] - sent)
            k += 1
            while time.perf_counter() - tick < 1.0 / rate_hz:
                ex.spin_once(timeout_sec=0.001)
    finally:
        for p in procs:
            p.send_signal(2)
        for p in procs:
            try:
                p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    out = {'rounds': k - warm, 'rate_hz': rate_hz}
    for key, values in lat.items():
        ms = 1e3 * np.asarray(values) if values else np.array([math.nan])
        out[key] = {'answered': len(values), 'p50_ms': float(np.percentile(ms, 50)),
                    'p99_ms': float(np.percentile(ms, 99))}
    return out


def print_latency(r: dict) -> None:
    """Print ``bench_latency``'s figures, the two paths side by side."""
    print(f'Latency, publish -> answer over DDS, {r["rounds"]} rounds at {r["rate_hz"]:g} Hz, '
          'in turn:')
    for key, name in (('emg', 'EMG message -> emg_envelope excitation'),
                      ('joint', 'JointState -> thickwrap_node MuscleState')):
        x = r[key]
        print(f'  {name:42s} p50 {x["p50_ms"]:6.2f} ms   p99 {x["p99_ms"]:6.2f} ms   '
              f'({x["answered"]} answered)')

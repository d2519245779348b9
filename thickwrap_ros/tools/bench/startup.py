"""The node's start-up: launch to a subscription a peer sees, cold, after compile, warm."""

from __future__ import annotations

import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from .common import node_executable


def _ready_s(env: dict, peer, timeout: float = 900.0) -> float:
    """
    Start thickwrap_node (default preset, recording on) and time launch -> subscribed.

    The end is the node's ``joint_states`` subscription seen by ``peer`` through the ROS
    graph, which the node creates only after it has compiled and checked its muscles.
    """
    def seen():
        infos = peer.get_subscriptions_info_by_topic('/joint_states')
        return any(i.node_name == 'thickwrap_node' for i in infos)

    # the last run's node leaves the graph only once DDS has seen it go: wait for that, or
    # this run would end at once on the old subscription
    end = time.monotonic() + 60.0
    while seen() and time.monotonic() < end:
        time.sleep(0.05)
    if seen():
        raise RuntimeError('a thickwrap_node is still subscribed to /joint_states')
    tmp = tempfile.mkdtemp(prefix='thickwrap_bench_start_')
    cmd = [node_executable(), '--ros-args', '-p', f'rrd_path:={os.path.join(tmp, "s.rrd")}']
    t0 = time.monotonic()
    node = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        while time.monotonic() - t0 < timeout:
            if seen():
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


def print_startup(st: dict) -> None:
    print(
        'thickwrap_node, launch -> subscribed (config/shoulder.yaml, Rerun on): cold cache '
        f'{st["cold_ready_s"]:.1f} s; after compile ({st["compile_s"]:.1f} s) '
        f'{st["installed_ready_s"]:.1f} s; warm {st["warm_ready_s"]:.1f} s (median of '
        f'{len(st["warm_runs_s"])}); first start after compile / warm '
        f'{st["installed_over_warm"]:.2f}'
    )

"""Smoke run of the benchmark: it runs and its figures are finite (no speed assertions)."""

import json
import math
import subprocess
import sys

import pytest

pytestmark = pytest.mark.dds  # every test here starts a ROS node


def test_bench_smoke_runs_and_is_finite():
    r = subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'bench', '--smoke', '--json'],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    data = json.loads(r.stdout)
    for key in (
        'updates_per_s',
        'p50_us',
        'p99_us',
        'cold_solve_ms',
        'bead_ratio',
        'node_answered_fraction',
        'latency_p50_ms',
        'latency_p99_ms',
        'rss_start_mib',
        'rss_end_mib',
        'cpu_fraction',
        'emg.samples_per_s',
        'crash.max_loss_s',
        'node.lost_fraction',
        'node.dropped_stale_fraction',
        'writer.rss_growth_mib',
    ):
        assert math.isfinite(data[key]), key
    assert data['max_residual'] <= 1e-10
    assert data['node_answered_fraction'] > 0
    assert data['details']['crash']['runs'][0]['on_disk'] > 0
    assert data['details']['hog']['runs']['node'][0]['counts']['received'] > 0
    for key in ('samples_per_s', 'channel_samples_per_s', 'speedup', 'one_hour_1khz_s'):
        assert math.isfinite(data['process'][key]) and data['process'][key] > 0, key
    # the smoke run times the warm start only (the cold one compiles for a minute)
    assert data['startup']['warm_ready_s'] > 0
    check_geodesic(data)


def check_geodesic(data):
    """Check the 3-D solver's keys: finite and positive (no speed assertions)."""
    for key in ('sphere', 'cylinder'):
        for figure in ('us_per_sample', 'free_ratio', 'across_ratio'):
            assert math.isfinite(data[f'geodesic.{figure}'][key]), (figure, key)
            assert data[f'geodesic.{figure}'][key] > 0, (figure, key)
    assert math.isfinite(data['geodesic.plane_ratio']) and data['geodesic.plane_ratio'] > 0
    g = data['geodesic'] if 'geodesic' in data else data['details']['geodesic']
    # the free and the across streams too: every sample but the first compiled
    assert all(f > 0.9 for f in g['compiled_fraction'].values()), g['compiled_fraction']
    for tool in ('mujoco', 'opensim'):  # timed beside ours when installed: the same path
        for rel in g.get(f'{tool}_length_rel', {}).values():
            assert rel < 1e-6, (tool, rel)


def test_bench_geodesic_only_runs_and_emits_its_keys():
    r = subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', 'bench', '--geodesic-only', '--smoke', '--json'],
        capture_output=True, text=True, timeout=900,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    check_geodesic(json.loads(r.stdout))

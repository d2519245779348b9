"""
Benchmarks: ``python -m thickwrap_ros bench [--json] [--smoke] [--node-seconds S]``.

Measured side by side in one run on this machine:

0. the compiled kernel per sample, ``lean`` against ``fast`` interleaved, on both presets,
   and the free strand against the wrapped muscle (``kernel``; ``--kernel-only`` runs just
   this);
1. the tracker over a 1 kHz sampled abduction 0 -> 80 -> 0 deg at 0.5 Hz (per-update time,
   worst residual), on the lean (auto), the fast and the reference path;
2. a cold position-level solve of the same poses (thin-string start, thickness continuation,
   scipy reference inner integration) at the same residual;
3. the bead chain against the continuous transmission in the Table 3.1 setting, at the
   finest chains that fit in the run;
4. the node end to end: a publisher process sends /joint_states at 1 kHz, this process
   receives /deltoid/state, with Rerun logging on and off, beside the same pipeline with
   a bare rclpy relay in place of the node and with no process in between;
5. how much a busy thread is frozen by the machine itself, which bounds every latency here;
6. reading a generated 1 kHz MCAP bag of the shoulder's two muscles (10 minutes; 5 s with
   ``--smoke``), its records and its JointState decode each way side by side (``read``),
   and ``process`` on it end to end (reading, tables, summary, review.rrd, figures), with
   the compiled trajectory path and with every sample fed one by one through the channel
   (``process.speedup``; ``--offline-only`` runs just these);
7. the node's start-up, launch to subscribed: on an empty numba cache, after ``compile``
   and warm (``--startup-only`` runs just this);
8. the Rerun writer process alone (``--writer-seconds``, default 600; ``--writer-only`` runs
   just this): this process feeds a ``RerunLogger`` the samples and contours of a solved
   1 kHz abduction (``review_demo``), paced in real time, and samples the writer's RSS every
   second; the figures are its growth over the second half of the run and the fitted slope;
9. the live EMG chain (``emg.samples_per_s``, per channel): 8 channels of 2 kHz raw EMG in
   chunks of 20 samples (30 s of EMG; 1 s with ``--smoke``), and ``emg.latency_ms``: an EMG
   message to ``emg_envelope``'s excitation beside a JointState to ``thickwrap_node``'s
   state, in turn in one run (20 s; 2 s with ``--smoke``);
10. what a run loses (``--lost-only`` runs just this): ``crash.max_loss_s``, the node's
    process group killed with SIGKILL at 0.5, 3, 12, 30 and 60 s after its first answer
    (3 s with ``--smoke``), and ``node.lost_fraction`` and ``node.dropped_stale_fraction``
    at 1 kHz beside a CPU hog (one busy process per core), interleaved with the relay under
    the same hog. ``writer.rss_growth_mib`` is the writer's growth over the second half of
    item 8 (the last 5 minutes of 10 by default);
11. the 3-D solver's compiled path (``geodesic``; ``--geodesic-only`` runs just this):
    ``geodesic.us_per_sample`` on a sphere and a cylinder, ``geodesic.plane_ratio`` (the
    cross-section case over the planar solver), a free stream and one across lift-off and
    touchdown over the wrapped one (``geodesic.free_ratio``, ``geodesic.across_ratio``), and
    MuJoCo's tendon and OpenSim's ``Scholz2015GeometryPath`` on the same thin geometry when
    they are installed.
"""

from __future__ import annotations

import json
import math
import statistics
import sys

from .emg import bench_emg, bench_latency, print_emg, print_latency
from .geodesic import bench_geodesic, print_geodesic
from .kernel import bench_kernel, print_kernel
from .lost import bench_crash, bench_hog, print_crash, print_hog
from .node import (
    bench_memory,
    bench_node,
    bench_pair,
    bench_source_rate,
    bench_stalls,
    print_memory,
    print_pair,
    print_stalls,
)
from .offline import (bench_process, bench_read, bench_writer, print_process, print_read,
                      print_writer)
from .solver import bench_beads, bench_cold, bench_outline, bench_tracker, CONVERGED_STEPS
from .startup import bench_startup, print_startup


def run(smoke: bool, node_seconds: float, pair_seconds: float = 15.0,
        pair_rounds: int = 2) -> dict:
    seconds = 0.2 if smoke else 4.0
    fast = bench_tracker('auto', seconds)
    ref = bench_tracker('reference', 0.05 if smoke else 0.5)
    cold = bench_cold(2 if smoke else 8)
    per_update_ms = 1e3 / fast['updates_per_s']
    out = {
        'kernel': bench_kernel(0.3 if smoke else 4.0, 1 if smoke else 3),
        'geodesic': bench_geodesic(0.3 if smoke else 4.0, 1 if smoke else 3),
        'tracker': fast,
        'tracker_fast': bench_tracker('fast', seconds),
        'tracker_reference': ref,
        'cold': cold,
        'cold_over_update': cold['cold_ms'] / per_update_ms,
        'beads': bench_beads([8, 32] if smoke else [8, 32, 128, 1024, 16384, 131072, 262144]),
        'outline': bench_outline(0.1 if smoke else 0.5, 1 if smoke else 9),
    }
    out.update(run_pair(smoke, pair_seconds, pair_rounds))
    if not smoke:
        out['node_rerun_off'] = bench_node(node_seconds, rerun=False)
        out['dds_baseline'] = bench_node(node_seconds, pipeline='direct')
    out.update(run_offline(smoke))
    out['source'] = bench_source_rate(2.0 if smoke else 30.0)
    out['startup'] = bench_startup(smoke)
    out['emg'] = bench_emg(seconds=1.0 if smoke else 30.0)
    out['emg_latency'] = bench_latency(2.0 if smoke else 20.0)
    out.update(run_lost(smoke, pair_seconds, pair_rounds))
    return out


def run_offline(smoke: bool) -> dict:
    """Read a generated bag each way, and ``process`` it compiled and one by one."""
    seconds = 5.0 if smoke else 600.0
    return {'read': bench_read(seconds, 1 if smoke else 3), 'process': bench_process(seconds)}


def run_lost(smoke: bool, seconds: float = 15.0, rounds: int = 2) -> dict:
    """Run the crash at its moments and the node and relay beside a CPU hog."""
    return {
        'crash': bench_crash((3.0,) if smoke else (0.5, 3.0, 12.0, 30.0, 60.0)),
        'hog': bench_hog(2.0 if smoke else seconds, 1 if smoke else rounds),
    }


def lost_keys(r: dict) -> dict:
    """Return the ``bench --json`` keys of what a run loses."""
    out = {
        'crash.max_loss_s': r['crash']['max_loss_s'],
        'node.lost_fraction': r['hog']['node']['lost_fraction'],
        'node.dropped_stale_fraction': r['hog']['node']['dropped_stale_fraction'],
    }
    if 'writer' in r:
        out['writer.rss_growth_mib'] = r['writer']['rss_growth_second_half_mib']
    return out


def run_kernel(smoke: bool) -> dict:
    """Run the freeze probe, the kernel figures, the tracker on both integrations, the probe."""
    probe = 1.0 if smoke else 10.0
    out = {'stalls': bench_stalls(probe)}
    out['kernel'] = bench_kernel(0.3 if smoke else 4.0, 1 if smoke else 3)
    seconds = 0.2 if smoke else 4.0
    out['tracker_p50_us'] = {i: bench_tracker(i, seconds)['p50_us'] for i in ('lean', 'fast')}
    out['stalls_after'] = bench_stalls(probe)
    return out


def geodesic_keys(g: dict) -> dict:
    """Return the ``bench --json`` keys of the 3-D solver's figures."""
    return {'geodesic.us_per_sample': g['us_per_sample'],
            'geodesic.plane_ratio': g['plane_ratio'],
            'geodesic.free_ratio': g['free_ratio'],
            'geodesic.across_ratio': g['across_ratio']}


def run_pair(smoke: bool, pair_seconds: float = 15.0, pair_rounds: int = 2) -> dict:
    """Run the freeze probe, the interleaved node/relay run, and the probe again."""
    probe = 1.0 if smoke else 10.0
    out = {'stalls': bench_stalls(probe)}
    out['pair'] = bench_pair(1.0 if smoke else pair_seconds, 1 if smoke else pair_rounds)
    out['stalls_after'] = bench_stalls(probe)
    out['node'] = out['pair']['runs']['node'][-1]
    out['relay'] = out['pair']['runs']['relay'][-1]
    return out


def print_table(r: dict) -> None:
    t, tr, c = r['tracker'], r['tracker_reference'], r['cold']
    print_kernel(r['kernel'])
    print_geodesic(r['geodesic'])
    print('Tracker, 1 kHz abduction 0-80-0 deg at 0.5 Hz (one core)')
    for name, x in (('lean (auto):', t), ('fast:', r['tracker_fast'])):
        print(
            f'  {name:15s} {x["updates_per_s"]:9.0f} updates/s   p50 {x["p50_us"]:7.1f} us   '
            f'p99 {x["p99_us"]:7.1f} us   max residual {x["max_residual"]:.1e}   '
            f'({x["updates"]} updates)'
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
    o = r['outline']
    lo, hi = o['ratio_spread']['outline']
    lo_arc, hi_arc = o['ratio_spread']['outline_arc']
    print('Outline surface: tracker update on 256 points of the thesis ellipse / on the ellipse '
          '(interleaved rounds, median ratio, range)')
    print(f'  equal parameter steps ({o["harmonics"]["outline"]} harmonic): '
          f'outline.update_ratio {o["update_ratio"]:.2f} ({lo:.2f}-{hi:.2f})   '
          f'{o["update_us"]["outline"]:.1f} vs {o["update_us"]["ellipse"]:.1f} us')
    print(f'  equal arc lengths ({o["harmonics"]["outline_arc"]} harmonics): ratio '
          f'{o["update_ratio_arc"]:.2f} ({lo_arc:.2f}-{hi_arc:.2f})   '
          f'{o["update_us"]["outline_arc"]:.1f} us')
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
    print_read(r['read'])
    print_process(r['process'])
    print_startup(r['startup'])
    src = r['source']
    print(
        f'abduction_source at {src["requested_hz"]:.0f} Hz: stamps {src["stamp_rate_hz"]:.2f} Hz '
        f'({100 * src["rate_error"]:+.2f} %), arrivals {src["arrival_rate_hz"]:.2f} Hz, '
        f'{src["samples"]} samples'
    )
    print_emg(r['emg'])
    print_latency(r['emg_latency'])
    print_crash(r['crash'])
    print_hog(r['hog'])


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
    if getattr(args, 'kernel_only', False):
        r = run_kernel(args.smoke)
        if args.json:
            json.dump(r, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_stalls(r['stalls'], ' (before)')
            print_kernel(r['kernel'])
            for name in ('lean', 'fast'):
                print(f'  tracker ({name}) p50 {r["tracker_p50_us"][name]:.1f} us')
            print_stalls(r['stalls_after'], ' (after)')
        return 0
    if getattr(args, 'geodesic_only', False):
        g = bench_geodesic(0.3 if args.smoke else 4.0, 1 if args.smoke else 3)
        if args.json:
            json.dump({**geodesic_keys(g), 'geodesic': g}, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_geodesic(g)
        return 0
    if getattr(args, 'emg_only', False):
        e = bench_emg(seconds=1.0 if args.smoke else 30.0)
        lat = bench_latency(2.0 if args.smoke else 20.0)
        if args.json:
            json.dump({'emg.samples_per_s': e['samples_per_s_per_channel'], 'emg': e,
                       'emg_latency': lat}, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_emg(e)
            print_latency(lat)
        return 0
    if getattr(args, 'lost_only', False):
        r = run_lost(args.smoke, float(getattr(args, 'pair_seconds', 15.0)),
                     int(getattr(args, 'pair_rounds', 2)))
        if args.json:
            json.dump({**lost_keys(r), 'details': r}, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_crash(r['crash'])
            print_hog(r['hog'])
        return 0
    if getattr(args, 'offline_only', False):
        r = run_offline(args.smoke)
        if args.json:
            json.dump(r, sys.stdout, indent=1, default=float)
            sys.stdout.write('\n')
        else:
            print_read(r['read'])
            print_process(r['process'])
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
            'fast_p50_us': r['tracker_fast']['p50_us'],
            'kernel': r['kernel'],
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
            'emg.samples_per_s': r['emg']['samples_per_s_per_channel'],
            'emg.real_time_factor': r['emg']['real_time_factor'],
            'emg.latency_ms': {
                'emg_p50': r['emg_latency']['emg']['p50_ms'],
                'emg_p99': r['emg_latency']['emg']['p99_ms'],
                'joint_state_p50': r['emg_latency']['joint']['p50_ms'],
                'joint_state_p99': r['emg_latency']['joint']['p99_ms'],
            },
            'startup': {
                k: r['startup'][k]
                for k in ('cold_ready_s', 'installed_ready_s', 'warm_ready_s', 'compile_s')
            },
            'process': {
                k: r['process'][k]
                for k in ('samples_per_s', 'channel_samples_per_s', 'speedup', 'one_hour_1khz_s')
            },
            'read': {k: r['read'][k] for k in ('records_read_us', 'rosbags_read_us',
                                               'at_once_decode_us', 'rosbags_decode_us',
                                               'read_ratio', 'decode_ratio')},
            **geodesic_keys(r['geodesic']),
            **summary(r),
            **lost_keys(r),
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


def add_parser(sub) -> None:
    """Register ``bench`` on the command line's subparsers."""
    bp = sub.add_parser('bench', help='speed figures (prints a table; --json for machines)')
    bp.add_argument('--json', action='store_true')
    bp.add_argument(
        '--smoke', action='store_true', help='a short run that only checks the benchmark runs'
    )
    bp.add_argument(
        '--node-seconds', type=float, default=15.0,
        help='length of the single node runs (Rerun off, direct DDS) [s]',
    )
    bp.add_argument(
        '--pair-seconds', type=float, default=15.0,
        help='length of each run of the interleaved relay/node comparison [s]',
    )
    bp.add_argument(
        '--pair-rounds', type=int, default=2,
        help='rounds (relay, node) of the interleaved comparison',
    )
    bp.add_argument(
        '--pair-only', action='store_true',
        help='run only the freeze probe and the interleaved relay/node comparison',
    )
    bp.add_argument(
        '--memory-minutes', type=float, default=0.0,
        help="also run the node this long (Rerun on) for its and its writer's RSS growth "
        'over the last 5 minutes (0: off)',
    )
    bp.add_argument(
        '--writer-seconds', type=float, default=600.0,
        help='length of the 1 kHz Rerun writer run [s] (0 skips it)',
    )
    bp.add_argument(
        '--writer-only', action='store_true', help='run only the Rerun writer benchmark'
    )
    bp.add_argument(
        '--lost-only', action='store_true',
        help='run only the crash and the CPU-hog figures (what a run loses)',
    )
    bp.add_argument(
        '--kernel-only', action='store_true',
        help='run only the compiled kernel figures (lean against fast, interleaved)',
    )
    bp.add_argument(
        '--geodesic-only', action='store_true',
        help="run only the 3-D solver's figures (sphere, cylinder, plane ratio, MuJoCo, OpenSim)",
    )
    bp.add_argument(
        '--emg-only', action='store_true', help='run only the live EMG chain figure'
    )
    bp.add_argument(
        '--offline-only', action='store_true',
        help='run only the bag reading and the process figures (a 10-minute 1 kHz bag)',
    )
    bp.add_argument(
        '--startup-only', action='store_true',
        help="run only the node's start-up figures (cold cache, after compile, warm)",
    )
    bp.set_defaults(func=main)

"""
The compiled kernel per sample: ``lean`` against ``fast``, interleaved in one run.

Each preset's muscle (the thesis deltoid, the shoulder's middle deltoid) answers a 1 kHz
abduction 0 -> 80 -> 0 deg at 0.5 Hz through ``FastChannel.run`` on both integrations
side by side, after its first (cold) sample, which is not timed: the channels take turns
every ``CHUNK`` samples (``interleaved``), so that a machine that is loaded unevenly loads
both alike, and the ratio is the median of the pieces' ratios. The free strand (the
shoulder's supraspinatus, clear of the head at every angle) takes its turns beside the
middle deltoid, on the same integration.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from .common import abduction, THESIS
from ...model.presets import default_config_path, load_muscles
from ...solver.fast_channel import FastChannel

SHOULDER = default_config_path('shoulder.yaml')
#: (key, preset, muscle) of the per-sample figures.
PRESETS = (('deltoid', THESIS, 'deltoid'), ('shoulder', SHOULDER, 'middle_deltoid'))
#: The free strand and the muscle it is compared with (same preset, same integration).
FREE, FREE_AGAINST = (SHOULDER, 'supraspinatus'), 'shoulder'


def _muscle(path: str, name: str):
    return next(m for m in load_muscles(path) if m.name == name)


#: Samples per timed piece: the runs alternate every CHUNK samples.
CHUNK = 250


def interleaved(channels: dict, t, theta, theta_dot, u, chunk: int = CHUNK) -> dict:
    """
    Run the channels over the same samples, piece by piece in turn; return us per sample.

    Each channel answers the first sample untimed (its cold solve); then every ``chunk``
    samples the channels take turns, the order alternating, so that the machine's load
    falls on all alike. Returns {name: [us per sample of each piece]}.
    """
    for ch in channels.values():
        ch.step(t[0], theta[0], theta_dot[0], u[0])
    times = {name: [] for name in channels}
    names = list(channels)
    for n, lo in enumerate(range(1, len(t), chunk)):
        hi = min(len(t), lo + chunk)
        for name in (names if n % 2 == 0 else names[::-1]):
            t0 = time.perf_counter()
            channels[name].run(t[lo:hi], theta[lo:hi], theta_dot[lo:hi], u[lo:hi])
            times[name].append(1e6 * (time.perf_counter() - t0) / (hi - lo))
    return times


def bench_kernel(seconds: float = 4.0, rounds: int = 3) -> dict:
    """Interleave lean and fast on both presets (and the free strand); see the module."""
    theta, theta_dot = abduction(1000.0, seconds)
    t = np.arange(len(theta)) / 1000.0
    u = np.full(len(t), 0.5)
    muscles = {key: _muscle(path, name) for key, path, name in PRESETS}
    free = _muscle(*FREE)
    pieces = {key: {'lean': [], 'fast': []} for key in muscles}
    pieces['free_strand'] = {'lean': []}
    rounds_ratio = {key: [] for key in pieces}
    compiled = {}
    for _ in range(rounds):
        for key, cfg in muscles.items():
            chs = {i: FastChannel(cfg.channel(i)) for i in ('lean', 'fast')}
            if key == FREE_AGAINST:
                chs['free'] = FastChannel(free.channel('lean'))
            got = interleaved(chs, t, theta, theta_dot, u)
            for i in ('lean', 'fast'):
                pieces[key][i] += got[i]
            rounds_ratio[key].append(sum(got['lean']) / sum(got['fast']))
            compiled[key] = {i: chs[i].compiled / (len(t) - 1) for i in ('lean', 'fast')}
            if 'free' in got:
                pieces['free_strand']['lean'] += got['free']
                rounds_ratio['free_strand'].append(sum(got['free']) / sum(got['lean']))
                compiled['free_strand'] = chs['free'].compiled / (len(t) - 1)
    ratio = {
        key: statistics.median(a / b for a, b in zip(pieces[key]['lean'], pieces[key]['fast']))
        for key in muscles
    }
    free_ratio = statistics.median(
        a / b for a, b in zip(pieces['free_strand']['lean'], pieces[FREE_AGAINST]['lean']))
    return {
        'samples': len(t) - 1,
        'rounds': rounds,
        'chunk': CHUNK,
        'us_per_sample': {k: statistics.median(pieces[k]['lean']) for k in muscles},
        'baseline_us_per_sample': {k: statistics.median(pieces[k]['fast']) for k in muscles},
        'ratio': ratio,
        'ratio_rounds': {k: rounds_ratio[k] for k in muscles},
        'free_strand_us_per_sample': statistics.median(pieces['free_strand']['lean']),
        'free_strand_ratio': free_ratio,
        'free_strand_ratio_rounds': rounds_ratio['free_strand'],
        'compiled_fraction': compiled,
    }


def print_kernel(k: dict) -> None:
    """Print ``bench_kernel``'s figures."""
    print(f'Compiled kernel, {k["rounds"]} x {k["samples"]} samples of a 1 kHz abduction '
          f'0-80-0 deg, interleaved every {k["chunk"]} samples (medians over the pieces; '
          'the ratio of each round)')
    for key in k['ratio']:
        rr = ' '.join(f'{x:.3f}' for x in k['ratio_rounds'][key])
        print(f'  {key:9s} lean {k["us_per_sample"][key]:7.2f} us   fast '
              f'{k["baseline_us_per_sample"][key]:7.2f} us   ratio {k["ratio"][key]:.3f} '
              f'(rounds {rr})')
    rr = ' '.join(f'{x:.2f}' for x in k['free_strand_ratio_rounds'])
    print(f'  free strand (supraspinatus, lean) {k["free_strand_us_per_sample"]:.2f} us: '
          f'{k["free_strand_ratio"]:.2f} x the middle deltoid (rounds {rr}), '
          f'{100 * k["compiled_fraction"]["free_strand"]:.0f} % compiled')

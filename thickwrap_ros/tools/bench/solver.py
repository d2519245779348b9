"""The solver benchmarks: tracker updates, a cold solve, the bead chain against the method."""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from .common import abduction, THESIS
from ..validate import TABLE_3_1_ALPHA, TABLE_3_1_B0, TABLE_3_1_SURFACE
from ...model.presets import load_muscles
from ...solver import beads, wrap
from ...solver.thickness import cone
from ...solver.tracker import Tracker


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


def bench_outline(seconds: float, rounds: int = 9) -> dict:
    """
    Tracker updates on 256 points of the thesis ellipse against the ellipse, interleaved.

    Three surfaces of the same muscle run in turn, ``rounds`` times each over a 1 kHz
    abduction of ``seconds``: the analytic ellipse, its 256 points at equal steps of its
    parameter (one harmonic of the outline's series) and at equal arc lengths (as a traced
    outline; many harmonics). ``update_ratio``: the median over the rounds of the time per
    update on the first outline over that on the ellipse in the same round (a shared
    machine's load changes between rounds more than within one); ``update_ratio_arc``: the
    same for the second.
    """
    from dataclasses import replace

    from ..validate import ellipse_points, surface
    from ...solver.outline import Outline

    base = load_muscles(THESIS)[0].model('auto')
    a1, a2 = base.surface.a1, base.surface.a2
    cases = {
        'ellipse': base,
        'outline': replace(base, surface=surface(a1, a2, 256)),
        'outline_arc': replace(base, surface=Outline(ellipse_points(a1, a2, 256, 'arc'), 0.0)),
    }
    th, vel = abduction(1000.0, seconds)
    per = {k: [] for k in cases}
    for _ in range(rounds):
        for name, model in cases.items():
            tr = Tracker(model)
            tr.update(float(th[0]), float(vel[0]))  # the cold solve is not timed
            t0 = time.perf_counter()
            for k in range(1, len(th)):
                tr.update(float(th[k]), float(vel[k]))
            per[name].append((time.perf_counter() - t0) / (len(th) - 1))
    us = {k: 1e6 * statistics.median(v) for k, v in per.items()}
    ratios = {k: [a / b for a, b in zip(per[k], per['ellipse'])]
              for k in ('outline', 'outline_arc')}
    return {
        'update_us': us,
        'update_ratio': statistics.median(ratios['outline']),
        'update_ratio_arc': statistics.median(ratios['outline_arc']),
        'ratio_spread': {k: (min(v), max(v)) for k, v in ratios.items()},
        'harmonics': {k: cases[k].surface.fitted.harmonics for k in ('outline', 'outline_arc')},
        'spread': {k: (1e6 * min(v), 1e6 * max(v)) for k, v in per.items()},
    }

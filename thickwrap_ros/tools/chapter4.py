"""
Chapter 4 comparison: bead chain against the continuous method on a slider-crank.

The ellipse has a1 = 1, a2 = 0.5 (section 4.5). O moves on a circle of radius 0.4 (the
crank, 1 degree a step), I slides horizontally, the centerline length is constant. The
thesis does not print the crank centre, the slider line or the muscle sizes; the values
below are chosen so that the muscle wraps over the upper left of the ellipse throughout.

``python -m thickwrap_ros chapter4 --plot out/chapter4.png`` prints the convergence table
and draws the "pulsating" of a coarse chain (Fig. 4.7c): x_I, its velocity and its
acceleration for 9 beads against the continuous curves.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import newton

from ..solver.beads import FreeChain, inscribed
from ..solver.drives import CrankSliderDrive
from ..solver.pose import Model
from ..solver.surface import Ellipse
from ..solver.thickness import cone, curved_parabola

SURFACE = Ellipse(1.0, 0.5)
DRIVE = CrankSliderDrive(centre=(1.0, 0.9), radius=0.4, i0=(-1.2, -0.6), i_dir=(1.0, 0.0))
CRANK0 = math.radians(20.0)
STEPS = 60  # crank angles CRANK0 .. CRANK0 + 60 deg
LENGTH = 3.45  # centerline length (constant)
PROFILES = {
    'cone': cone(0.03, 0.04, LENGTH),  # constant conicity (Fig. 4.7)
    'parabolic': curved_parabola(0.08, 0.65, LENGTH, 0.0),  # curved muscle (Fig. 4.8)
}


def model(kind: str) -> Model:
    return Model(SURFACE, PROFILES[kind], DRIVE)


def crank_angles(steps: int = STEPS) -> np.ndarray:
    return CRANK0 + np.radians(np.arange(steps + 1))


def continuous(m: Model, angles) -> tuple[np.ndarray, np.ndarray, list]:
    """x_I and dx_I/dp along the crank motion, warm-started position-level solves."""
    xs, vs, poses = [], [], []
    pose = m.solve(float(angles[0]))
    for k, p in enumerate(angles):
        if k:
            pose = m.solve(float(p), guess=pose.z + (p - pose.p) * pose.z_dot_array())
        poses.append(pose)
        xs.append(DRIVE.i0[0] + pose.q)
        vs.append(pose.dz_dp[3])
    return np.array(xs), np.array(vs), poses


def _chain_for(m: Model, pose0, n: int, chain_length: float) -> FreeChain:
    prof = m.profile
    spacing = chain_length / (n - 1)
    s_bar = lambda s: s + prof.at(s, 0.0).b * prof.at(s, 0.0).tan_a  # noqa: E731
    s_bar0 = s_bar(0.0)
    radii = [inscribed(prof, s_bar0 + k * spacing) for k in range(n)]
    ch = FreeChain(SURFACE, radii, spacing, DRIVE.i0[1])
    ia = max(1, int(round((s_bar(pose0.s_oa) - s_bar0) / spacing)))
    ib = min(n - 2, int(round((s_bar(pose0.s_ob) - s_bar0) / spacing)))
    ch.place(pose0.o, ia, max(ia, ib), pose0.sigma_a, DRIVE.i0[0] + pose0.q)
    ch.move(pose0.o)  # settle the contact set at the start pose
    ch.events.clear()
    return ch


def bead_chain(m: Model, n: int, angles, pose0) -> tuple[np.ndarray, FreeChain]:
    """x_I of an n-bead chain whose length makes x_I match the continuous one at the start."""
    x0 = DRIVE.i0[0] + pose0.q

    def mismatch(length):
        return _chain_for(m, pose0, n, length).x_i - x0

    prof = m.profile
    end = prof.at(prof.l0, 0.0)
    start = prof.at(0.0, 0.0)
    nominal = prof.l0 + end.b * end.tan_a - start.b * start.tan_a  # s_bar(l) - s_bar(0)
    length = newton(mismatch, nominal, tol=1e-13, maxiter=50)
    ch = _chain_for(m, pose0, n, length)
    xs = [ch.x_i]
    for p in angles[1:]:
        xs.append(ch.move(DRIVE.evaluate(float(p), 0.0).o))
    return np.array(xs), ch


def convergence(kind: str, sizes=(9, 17, 33, 65, 129)) -> list[dict]:
    m = model(kind)
    ang = crank_angles()
    continuous(m, ang[:2])  # compile and warm up before timing
    t0 = time.perf_counter()
    xc, _, poses = continuous(m, ang)
    t_cont = time.perf_counter() - t0
    rows = []
    for n in sizes:
        t0 = time.perf_counter()
        xb, ch = bead_chain(m, n, ang, poses[0])
        t_bead = time.perf_counter() - t0
        rows.append(
            {
                'n': n,
                'spacing': ch.spacing,
                'max_dx': float(np.max(np.abs(xb - xc))),
                'events': len(ch.events),
                'bead_s': t_bead,
                'continuous_s': t_cont,
                'ratio': t_bead / t_cont,
            }
        )
    return rows


def observed_order(rows) -> float:
    h = np.log([r['spacing'] for r in rows])
    e = np.log([r['max_dx'] for r in rows])
    return float(np.polyfit(h, e, 1)[0])


def plot(path: str, kind: str = 'cone', n: int = 9) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    m = model(kind)
    ang = crank_angles()
    xc, vc, poses = continuous(m, ang)
    xb, _ = bead_chain(m, n, ang, poses[0])
    deg = np.degrees(ang)
    h = ang[1] - ang[0]
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(deg, xb, 'C1.-', label=f'bead chain, N = {n}')
    ax[0].plot(deg, xc, 'k--', lw=1, label='continuous')
    ax[0].set_ylabel('x_I')
    ax[1].plot(deg[1:-1], (xb[2:] - xb[:-2]) / (2 * h), 'C1.-')
    ax[1].plot(deg, vc, 'k--', lw=1)
    ax[1].set_ylabel('dx_I / d crank')
    ax[2].plot(deg[1:-1], (xb[2:] - 2 * xb[1:-1] + xb[:-2]) / h**2, 'C1.-')
    ax[2].plot(deg[1:-1], (xc[2:] - 2 * xc[1:-1] + xc[:-2]) / h**2, 'k--', lw=1)
    ax[2].set_ylabel('d2x_I / d crank2')
    ax[2].set_xlabel('crank angle [deg]')
    ax[0].legend()
    fig.suptitle(f'{kind} muscle on the a1 = 1, a2 = 0.5 ellipse: pulsating of a coarse chain')
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(args) -> int:
    for kind in PROFILES:
        rows = convergence(kind)
        print(f'{kind} muscle: max |x_I bead - x_I continuous| over {STEPS} crank steps of 1 deg')
        print('      N      spacing      max dx   events   bead s   cont. s   ratio')
        for r in rows:
            print(
                f'  {r["n"]:5d}   {r["spacing"]:10.5f}   {r["max_dx"]:9.2e}   {r["events"]:6d}'
                f'   {r["bead_s"]:6.3f}   {r["continuous_s"]:7.3f}   {r["ratio"]:5.1f}'
            )
        print(f'  observed order in spacing: {observed_order(rows):.2f}\n')
    if args.plot:
        plot(args.plot)
        print(f'figure: {args.plot}')
    return 0


def add_parser(sub) -> None:
    """Register ``chapter4`` on the command line's subparsers."""
    cp = sub.add_parser('chapter4', help='bead chain vs continuous, convergence and figure')
    cp.add_argument('--plot', default=None, help='write the pulsating figure (PNG) here')
    cp.set_defaults(func=main)

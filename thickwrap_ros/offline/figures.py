"""
The figures of ``process`` and ``sweep --plot``: time series, and moment arm against angle.

Each is drawn with matplotlib (Agg) and written as PNG; the thin string of the same
geometry (b = 0, nu = 0) stands beside the thick muscle. ``process``'s figures have fixed
margins and legend places: matplotlib's tight layout and "best" legend place draw and search
the 20,000 points of a line again, about half of the figures' time on a long recording.
"""

from __future__ import annotations

import math
import os
import tempfile

import numpy as np

from ..model.model_file import MuscleSpec
from ..solver.channel import Status

#: Most samples drawn per line of a figure (longer recordings are drawn every k-th sample).
FIGURE_POINTS = 20000


def angle_curves(cfg: MuscleSpec, angles) -> dict:
    """
    Length and moment arms over an angle grid, thick and thin, static (zero velocity).

    Keys: theta, length, moment_arm (-dl/dtheta), line_of_action_moment_arm, thin_length,
    thin_moment_arm; NaN where a pose has no solution.
    """
    keys = ('length', 'moment_arm', 'line_of_action_moment_arm', 'thin_length',
            'thin_moment_arm')
    out = {}
    for k in keys:  # an array of its own each
        out[k] = np.full(len(angles), math.nan)
    out['theta'] = np.asarray(angles, dtype=float)
    for which, c in (('', cfg), ('thin_', cfg.thin())):
        ch = c.channel()
        for k, th in enumerate(out['theta']):
            r = ch.step(float(k), float(th), 0.0, 0.0)
            if r.ok:
                out[f'{which}length'][k] = r.length
                out[f'{which}moment_arm'][k] = r.moment_arm
                if not which:
                    out['line_of_action_moment_arm'][k] = r.line_of_action_moment_arm
    return out


def figures(results, st, out_dir: str) -> list[str]:
    """Draw the time series and the moment arm against angle of every muscle (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = []
    for r, cfg in zip(results, st.muscles):
        n = len(r.columns['stamp'])
        every = max(1, math.ceil(n / FIGURE_POINTS))
        c = {k: v[::every] for k, v in r.columns.items()}
        ok = c['status'] == Status.OK
        t = c['stamp'] - (c['stamp'][0] if len(c['stamp']) else 0.0)
        fig, ax = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
        panels = (
            ('joint angle [deg]', [('joint_position', np.degrees, 'angle')]),
            ('length [m]', [('length', None, 'centerline length')]),
            ('moment arm [mm]', [
                ('moment_arm', lambda v: 1e3 * v, 'thick -dl/dtheta'),
                ('line_of_action_moment_arm', lambda v: 1e3 * v, 'line of action'),
            ]),
            ('force [N]', [('force', None, 'force'), ('passive_force', None, 'passive')]),
            ('torque [N m]', [('torque', None, 'torque')]),
        )  # fmt: skip
        for a, (label, series) in zip(ax, panels):
            for f, tf, name in series:
                v = np.where(ok, c[f], math.nan)
                a.plot(t, tf(v) if tf else v, lw=1.0, label=name)
            a.set_ylabel(label)
            a.grid(alpha=0.3)
            if len(series) > 1:
                a.legend(loc='upper right', fontsize=8)
        ax[-1].set_xlabel('time since the first sample [s]')
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.05, top=0.95, hspace=0.12)
        bad = int((r.columns['status'] != Status.OK).sum())
        fig.suptitle(
            f'{r.name}: {n} samples' + (f', {bad} not OK (gaps)' if bad else '')
            + (f'; every {every}th drawn' if every > 1 else '')
        )
        p = os.path.join(out_dir, f'{r.name}_time_series.png')
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

        fig, ax = plt.subplots(figsize=(8, 5))
        th = c['joint_position'][ok]
        if len(th):
            lo, hi = float(th.min()), float(th.max())
            grid = np.linspace(lo, hi, 60) if hi > lo else np.array([lo])
            thin = angle_curves(cfg, grid)
            ax.plot(np.degrees(th), 1e3 * c['moment_arm'][ok], '.', ms=2, alpha=0.4,
                    label='thick -dl/dtheta (samples)')
            ax.plot(np.degrees(th), 1e3 * c['line_of_action_moment_arm'][ok], '.', ms=2,
                    alpha=0.4, label='thick, line of action (samples)')
            ax.plot(np.degrees(grid), 1e3 * thin['thin_moment_arm'], 'k-', lw=1.5,
                    label='thin string, same geometry (b = 0, nu = 0)')
        ax.set_xlabel('joint angle [deg]')
        ax.set_ylabel('moment arm [mm]')
        ax.set_title(f'{r.name}: moment arm against angle')
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8, markerscale=4)
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.1, top=0.93)
        p = os.path.join(out_dir, f'{r.name}_moment_arm.png')
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def moment_arm_figure(muscles, start_deg: float, stop_deg: float, steps: int, path: str) -> str:
    """
    Draw moment arm and length against angle, thick against thin, for each muscle (PNG).

    Top: thick -dl/dtheta, the thick line-of-action arm and the thin string of the same
    geometry (b = 0, nu = 0); middle: the ratio thick -dl/dtheta over thin; bottom: the
    centerline length, thick and thin. Static poses (zero velocity).
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    grid = np.radians(np.linspace(start_deg, stop_deg, steps))
    fig, ax = plt.subplots(3, len(muscles), figsize=(7.5 * len(muscles), 10), squeeze=False,
                           sharex='col', gridspec_kw={'height_ratios': [3, 1.5, 2]})
    for j, cfg in enumerate(muscles):
        c = angle_curves(cfg, grid)
        deg = np.degrees(c['theta'])
        a = ax[0, j]
        a.plot(deg, 1e3 * c['moment_arm'], lw=2, label='thick, -dl/dtheta (power-consistent)')
        a.plot(deg, 1e3 * c['line_of_action_moment_arm'], '--', lw=1.5,
               label='thick, line of action of the free end')
        a.plot(deg, 1e3 * c['thin_moment_arm'], 'k-', lw=1.5,
               label='thin string, same geometry (b = 0, nu = 0)')
        a.set_ylabel('moment arm [mm]')
        a.set_title(f'{cfg.name}: thick against thin')
        a.legend(loc='best', fontsize=8)
        a = ax[1, j]
        a.plot(deg, c['moment_arm'] / c['thin_moment_arm'], 'C3', lw=1.5)
        a.set_ylabel('thick / thin')
        a = ax[2, j]
        a.plot(deg, 1e3 * c['length'], lw=2, label='thick (stretched centerline)')
        a.plot(deg, 1e3 * c['thin_length'], 'k-', lw=1.5, label='thin string')
        a.set_ylabel('length [mm]')
        a.set_xlabel('humerus angle theta [deg]')
        a.legend(loc='best', fontsize=8)
        for a in ax[:, j]:
            a.grid(alpha=0.3)
    fig.tight_layout()
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix='.moment_arms.', suffix='.png', dir=d)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    finally:
        plt.close(fig)
    return path

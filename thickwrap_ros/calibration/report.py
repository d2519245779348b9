"""What ``fit`` reports: the errors against the targets, the passive force at rest, a figure."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .problem import FitResult, Sweep, sweep, UNSOLVED
from .targets import Target
from ..model import model_file as mf
from ..solver.muscle import muscle_force


class Errors(NamedTuple):
    arm_rms: float
    arm_max: float
    length_rms: float
    length_max: float


def errors(s: Sweep, target: Target) -> Errors:
    """RMS and max of the moment-arm and length errors [m] (nan without a length target)."""
    dr = s.moment_arm - target.moment_arm
    if target.length is None:
        dl = np.array([math.nan])
    else:
        dl = s.length - target.length
    return Errors(
        float(np.sqrt(np.mean(dr**2))),
        float(np.max(np.abs(dr))),
        float(np.sqrt(np.mean(dl**2))),
        float(np.max(np.abs(dl))),
    )


def passive_at_rest(spec: mf.MuscleSpec, theta: float = 0.0) -> float:
    """Passive force [N] with the arm at theta (default hanging), zero excitation, at rest."""
    s = sweep(spec, [theta])
    return muscle_force(0.0, float(s.length[0]), 0.0, spec.hill).passive_force


def plot(path: str, spec: mf.MuscleSpec, target: Target, title: str = '') -> None:
    """PNG: moment arm and length against angle, target vs fit, and the thin-string arm."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    lo, hi = float(target.angle[0]), float(target.angle[-1])
    grid = np.linspace(lo, hi, 4 * (len(target.angle) - 1) + 1)
    fit_s = sweep(spec, grid)
    thin = sweep(spec, grid, thin=True)
    deg = np.degrees(grid)
    fig, axes = plt.subplots(1, 2 if target.length is not None else 1, figsize=(11, 4.2))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    ax.plot(np.degrees(target.angle), 1e3 * target.moment_arm, 'ko', label='target')
    ax.plot(deg, 1e3 * fit_s.moment_arm, 'C0-', label='thick fit, -dl/dtheta')
    ax.plot(deg, 1e3 * thin.moment_arm, 'C1--', label='thin string, same geometry')
    ax.plot(deg, 1e3 * fit_s.line_of_action, 'C2:', label='thick fit, line-of-action arm')
    ax.axhline(0.0, color='0.7', lw=0.8)
    ax.set_xlabel('joint angle [deg]')
    ax.set_ylabel('moment arm [mm]')
    ax.legend(fontsize=8)
    if target.length is not None:
        ax = axes[1]
        ax.plot(np.degrees(target.angle), 1e3 * target.length, 'ko', label='target')
        ax.plot(deg, 1e3 * fit_s.length, 'C0-', label='thick fit')
        ax.plot(deg, 1e3 * thin.length, 'C1--', label='thin string, same geometry')
        ax.set_xlabel('joint angle [deg]')
        ax.set_ylabel('musculotendon length [mm]')
        ax.legend(fontsize=8)
    fig.suptitle(title or spec.name)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def report(result: FitResult, targets: dict) -> str:
    """Text: the fitted values with their bounds, and the errors per muscle and quantity."""
    lines = [
        f'fit of {", ".join(result.muscles)}: {result.evaluations} sweeps, {result.message}'
    ]
    for name, v, b in zip(result.names, result.x, result.bounds):
        at = ' (at bound)' if min(v - b.low, b.high - v) <= 1e-9 * max(1.0, abs(v)) else ''
        lines.append(f'  {name:36s} {v:12.6g}  in [{b.low:.6g}, {b.high:.6g}]{at}: {b.source}')
    for name, s in zip(result.muscles, result.sweeps):
        target = targets[name]
        e = errors(s, target)
        spec = result.model.muscle(name)
        try:
            passive = passive_at_rest(spec)
        except UNSOLVED as exc:
            passive = f'not posed at theta = 0 ({exc})'
        lo, hi = (math.degrees(target.angle[k]) for k in (0, -1))
        lines.append(f'  {name}: over {len(target.angle)} angles, {lo:g} to {hi:g} deg')
        lines.append(
            f'    moment arm -dl/dtheta: RMS {1e3 * e.arm_rms:.3f} mm, '
            f'max {1e3 * e.arm_max:.3f} mm'
        )
        if target.length is not None:
            lines.append(
                f'    length:               RMS {1e3 * e.length_rms:.3f} mm, '
                f'max {1e3 * e.length_max:.3f} mm'
            )
        if isinstance(passive, str):
            lines.append(f'    passive force, arm hanging (theta = 0): {passive}')
        else:
            lines.append(
                f'    passive force, arm hanging (theta = 0), zero excitation: {passive:.3f} N '
                f'({100 * passive / spec.hill.max_isometric_force:.2f} % of F_max)'
            )
    return '\n'.join(lines)

"""
``python -m thickwrap_ros emg INPUT.csv --rate HZ [--mvc MVC.csv] [--zero-lag] --out DIR``.

Raw surface EMG in, excitation and activation out (``solver.emg``'s chain). ``INPUT.csv``
has a header line naming its columns: an optional ``time`` column [s] and one column per
channel, raw EMG in its units (V); lines starting with ``#`` are comments, and an empty
cell, ``nan`` or ``inf`` is a missing sample (dropped and counted, as live); any other text
is refused, naming its line and column. Without ``time`` the
sample rate is ``--rate``; with it the times must be evenly spaced (within 1 % of the
period) and ``--rate``, when given, must agree with them.

``MVC.csv`` has the columns ``channel,mvc``: each listed channel's envelope at maximum
voluntary contraction, in the input's units; every other channel is normalised by its
running maximum after ``--calibration-s``, the causal one of the live chain. The default is
the causal chain, the same as live; ``--zero-lag`` runs the filters forward and backward
(scipy.signal.sosfiltfilt), the delay and the activation staying causal.

``DIR`` receives ``excitation.csv`` and ``activation.csv`` (a ``time`` column, then one
column per channel named as in the input: the excitation e(t) before the delay, and the
activation a(t) after the delay, the neural activation of Lloyd & Besier and its shape),
``summary.json`` (the filtering, each channel's normalisation, peak, dropped samples) and
one figure per channel, ``emg_<channel>.png``: the raw EMG, the rectified EMG after the
high-pass, and the envelope with the excitation and the activation.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys

import numpy as np

from ..model.schema import KEYS
from ..model.spec import ConfigError
from ..solver import emg

#: Largest relative deviation of a time step from the mean period.
PERIOD_TOLERANCE = 0.01

#: The chain's command-line options: (option, schema key, EMGSettings field).
OPTIONS = (
    ('--high-pass', 'emg_high_pass_hz', 'high_pass_hz'),
    ('--low-pass', 'emg_low_pass_hz', 'low_pass_hz'),
    ('--band-upper', 'emg_band_upper_hz', 'band_upper_hz'),
    ('--notch', 'emg_notch_hz', 'notch_hz'),
    ('--calibration-s', 'emg_calibration_s', 'calibration_s'),
    ('--delay', 'emg_delay', 'delay_s'),
    ('--tau1', 'activation_tau1', 'tau1_s'),
    ('--tau2', 'activation_tau2', 'tau2_s'),
    ('--shape', 'activation_shape', 'shape_factor'),
)


def _cell(text: str, where) -> float:
    """Return a cell's number: NaN for an empty cell; ConfigError for text (``where()``)."""
    if not text.strip():
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f'{where()}: {text!r} is not a number') from None


def read_emg_csv(path: str):
    """Return (names, time or None, samples (n, channels)) of an EMG CSV (module docstring)."""
    header, rows = None, []
    with open(path, encoding='utf-8', newline='') as fh:
        for k, row in enumerate(csv.reader(fh), start=1):
            if not row or row[0].lstrip().startswith('#'):
                continue
            if header is None:
                header = [c.strip() for c in row]
                if not all(header) or len(set(header)) != len(header):
                    raise ConfigError(f'{path}: line {k}: the header must name every column '
                                      f'once, got {row!r}')
                continue
            if len(row) > len(header):
                raise ConfigError(f'{path}: line {k}: {len(row)} cells for {len(header)} '
                                  'columns')
            rows.append([_cell(c, lambda k=k, j=j: f'{path}: line {k}, column {header[j]!r}')
                         for j, c in enumerate(row)] + [math.nan] * (len(header) - len(row)))
    if header is None or not rows:
        raise ConfigError(f'{path}: no header line and samples')
    data = np.array(rows, dtype=float)
    names = [h for h in header if h != 'time']
    if not names:
        raise ConfigError(f'{path}: no EMG column beside time')
    t = None
    if 'time' in header:
        t = data[:, header.index('time')]
        if not np.all(np.isfinite(t)):
            bad = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ConfigError(f'{path}: sample {bad}: time is not a number')
    cols = [header.index(n) for n in names]
    return names, t, data[:, cols]


def sample_rate(path: str, t, rate) -> float:
    """Return the sample rate from ``--rate`` and the time column; ConfigError says why not."""
    if t is None:
        if rate is None:
            raise ConfigError(f'{path} has no time column: give the sample rate with --rate')
        return float(rate)
    if len(t) < 2:
        raise ConfigError(f'{path}: one sample gives no sample rate')
    dt = np.diff(t)
    period = (t[-1] - t[0]) / (len(t) - 1)
    if period <= 0.0 or np.max(np.abs(dt - period)) > PERIOD_TOLERANCE * period:
        k = int(np.argmax(np.abs(dt - period)))
        raise ConfigError(f'{path}: time is not evenly spaced (step {dt[k]:g} s after sample '
                          f'{k}, mean {period:g} s)')
    if rate is not None and abs(rate * period - 1.0) > PERIOD_TOLERANCE:
        raise ConfigError(f'--rate {rate:g} Hz disagrees with the time column of {path} '
                          f'({1.0 / period:g} Hz)')
    return float(rate) if rate is not None else 1.0 / period


def read_mvc_csv(path: str, names) -> list:
    """Return the MVC [input units] of each channel of ``names`` (None: running maximum)."""
    found = {}
    with open(path, encoding='utf-8', newline='') as fh:
        reader = csv.DictReader(row for row in fh if not row.lstrip().startswith('#'))
        if reader.fieldnames is None or {'channel', 'mvc'} - set(reader.fieldnames):
            raise ConfigError(f'{path}: expected the columns channel,mvc')
        for k, row in enumerate(reader, start=2):
            ch = (row['channel'] or '').strip()
            if ch not in names:
                raise ConfigError(f'{path}: line {k}: channel {ch!r} is not a column of the '
                                  f'input ({", ".join(names)})')
            try:
                v = float(row['mvc'] or 'nan')
            except ValueError:
                v = math.nan
            if not (math.isfinite(v) and v > 0.0):
                raise ConfigError(f'{path}: line {k}: mvc of {ch} = {row["mvc"]!r} must be a '
                                  'number > 0')
            found[ch] = v
    return [found.get(n) for n in names]


def rectified(x: np.ndarray, settings: emg.EMGSettings, zero_lag: bool) -> np.ndarray:
    """Return |x| after the pre-rectification filters (the figures' middle panel)."""
    pre = settings.design.pre
    good = np.isfinite(x)
    y = np.zeros_like(x)
    if good.any():
        xs = x[good]
        y[good] = np.abs(emg.zero_lag(xs, pre) if zero_lag
                         else emg.SOSStream(pre, 1, True).process(xs.reshape(-1, 1))[:, 0])
    return y


def _write_table(path: str, t, names, values) -> None:
    with open(path, 'w', encoding='utf-8', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(['time'] + list(names))
        for k in range(len(t)):
            w.writerow([repr(float(t[k]))] + [repr(float(v)) for v in values[k]])


def _figure(path: str, name: str, t, raw, rect, res, j) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(t, raw, color='0.4', lw=0.4)
    axes[0].set_ylabel(f'{name} raw')
    axes[1].plot(t, rect, color='C0', lw=0.4)
    axes[1].set_ylabel('rectified')
    axes[2].plot(t, res.envelope[:, j] / max(res.envelope[:, j].max(), 1e-300), 'C2',
                 label='envelope / its maximum')
    axes[2].plot(t, res.excitation[:, j], 'C0', label='excitation')
    axes[2].plot(t, res.activation[:, j], 'C1', label='activation')
    axes[2].set_ylim(-0.02, 1.05)
    axes[2].set_ylabel('[0, 1]')
    axes[2].legend(loc='upper right', fontsize=7)
    axes[2].set_xlabel('t [s]')
    axes[0].set_title(f'{name}: {res.filtering} filtering, {res.normalisation[j]}')
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run(input_path: str, out_dir: str, rate=None, mvc_path=None, zero_lag=False,
        plots=True, **chain) -> dict:
    """
    Run the chain over an EMG CSV and write the outputs into ``out_dir``; return the summary.

    ``chain``: EMGSettings fields (high_pass_hz, low_pass_hz, ...); the others are defaults.
    """
    names, t, x = read_emg_csv(input_path)
    fs = sample_rate(input_path, t, rate)
    try:
        settings = emg.EMGSettings(rate_hz=fs, **chain)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    mvc = read_mvc_csv(mvc_path, names) if mvc_path else None
    res = emg.process_offline(x, settings, zero_lag=zero_lag, mvc=mvc)
    if t is None:
        t = np.arange(len(x)) / fs
    os.makedirs(out_dir, exist_ok=True)
    files = []
    for what, values in (('excitation', res.excitation), ('activation', res.activation)):
        p = os.path.join(out_dir, f'{what}.csv')
        _write_table(p, t, names, values)
        files.append(p)
    out = {
        'input': os.path.abspath(input_path), 'samples': len(x), 'rate_hz': fs,
        'filtering': res.filtering,
        'settings': {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        'channels': {
            n: {'normalisation': res.normalisation[j], 'dropped': int(res.dropped[j]),
                'mvc': mvc[j] if mvc else None,
                'envelope_max': float(res.envelope[:, j].max()),
                'excitation_max': float(res.excitation[:, j].max()),
                'activation_max': float(res.activation[:, j].max())}
            for j, n in enumerate(names)
        },
    }
    if plots:
        for j, n in enumerate(names):
            p = os.path.join(out_dir, f'emg_{n}.png')
            _figure(p, n, t, x[:, j], rectified(x[:, j], settings, zero_lag), res, j)
            files.append(p)
    p = os.path.join(out_dir, 'summary.json')
    with open(p, 'w', encoding='utf-8') as fh:
        json.dump(out, fh, indent=1)
        fh.write('\n')
    out['files'] = files + [p]
    return out


def cmd_emg(args) -> int:
    """``python -m thickwrap_ros emg``: see the module docstring."""
    chain = {}
    for option, _, field in OPTIONS:
        v = getattr(args, option[2:].replace('-', '_'))
        if field in ('band_upper_hz', 'notch_hz') and math.isnan(v):
            v = None
        chain[field] = v
    r = run(args.input, args.out, args.rate, args.mvc, args.zero_lag, not args.no_plots,
            **chain)
    for n, c in r['channels'].items():
        print(f'{n}: {c["normalisation"]}, {c["dropped"]} samples dropped, excitation up to '
              f'{c["excitation_max"]:.3f}, activation up to {c["activation_max"]:.3f}',
              file=sys.stderr)
    for f in r['files']:
        print(f)
    return 0


def add_parser(sub) -> None:
    """Register ``emg`` on the command line's subparsers."""
    p = sub.add_parser('emg', help='raw EMG (CSV) to excitation and activation, with figures')
    p.add_argument('input', help='CSV: a header, an optional time column, one column per '
                   'channel')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--rate', type=float, default=None, help='sample rate [Hz] (without time)')
    p.add_argument('--mvc', default=None, help='CSV of channel,mvc (else the running maximum)')
    p.add_argument('--zero-lag', action='store_true',
                   help='filter forward and backward (default: causal, as live)')
    p.add_argument('--no-plots', action='store_true', help='do not draw the PNG figures')
    for option, key, _ in OPTIONS:
        spec = KEYS['<muscle>'][key]
        p.add_argument(option, type=float, default=spec.default,
                       help=f'{spec.description} (default {spec.default:g})')
    p.set_defaults(func=cmd_emg)

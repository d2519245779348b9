"""
Reading a review recording back (``rerun.chunk.RrdReader``): series, static entities, views.

For tests and checks of what :mod:`thickwrap_ros.review.logger` wrote::

    rec = read_rrd(path)
    rec.series['series/length/deltoid']      # (stamps [s], values), sorted by stamp
    rec.static                               # entity paths with static data
    rec.temporal                             # entity paths with data on the timeline
    rec.views['force [N]']                   # (class, origin, contents queries)
    rec.texts['events/deltoid']              # (stamps, texts) of the TextLog entries

    recover(path, out)                       # a file cut short by a crash, made whole

The node's files carry no footer (see :mod:`thickwrap_ros.review.writer`): they are read
as a stream, whole or cut short at a message boundary. A file cut inside a message (a
crash during a write) is read by :func:`recover`, which copies every whole message into
a new file with a footer (``rerun rrd optimize``, which also merges the small chunks).
"""

from __future__ import annotations

import os
from typing import NamedTuple
import warnings

import numpy as np

TIMELINE = 'stamp'


class Recording(NamedTuple):
    series: dict
    static: set
    temporal: set
    views: dict
    texts: dict
    components: dict  # entity path -> set of component column names


def _stamps(column) -> list:
    ns = column.to_numpy(zero_copy_only=False).astype('datetime64[ns]').astype(np.int64)
    return list(ns * 1e-9)


def read_rrd(path: str) -> Recording:
    """Read every chunk of the recording store and of the blueprint store of ``path``."""
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():  # the node's files carry no footer, on purpose
        warnings.filterwarnings('ignore', message='RRD file has no footer')
        reader = RrdReader(str(path))
    series: dict = {}
    texts: dict = {}
    static, temporal = set(), set()
    components: dict = {}
    for chunk in reader.stream():
        ent = chunk.entity_path.lstrip('/')
        batch = chunk.to_record_batch()
        names = batch.schema.names
        components.setdefault(ent, set()).update(names)
        if TIMELINE not in names:
            static.add(ent)
            continue
        temporal.add(ent)
        stamps = _stamps(batch.column(TIMELINE))
        scal = [n for n in names if n.endswith('Scalars:scalars')]
        if scal:
            vals = [v[0] if v else np.nan for v in batch.column(scal[0]).to_pylist()]
            s, v = series.setdefault(ent, ([], []))
            s += stamps
            v += vals
        text = [n for n in names if n.endswith('TextLog:text')]
        if text:
            s, v = texts.setdefault(ent, ([], []))
            s += stamps
            v += [x[0] if isinstance(x, list) else x for x in batch.column(text[0]).to_pylist()]
    for table in (series, texts):
        for ent, (s, v) in table.items():
            order = np.argsort(np.asarray(s), kind='stable')
            vals = np.asarray(v, dtype=object)[order]
            if table is series:
                vals = vals.astype(float)
            table[ent] = (np.asarray(s, dtype=float)[order], vals)
    return Recording(series, static, temporal, _views(reader), texts, components)


def _views(reader) -> dict:
    """Display name -> (class identifier, space origin, contents queries) of every view."""
    blueprints = reader.blueprints()
    if not blueprints:
        return {}
    props: dict = {}
    for chunk in reader.stream(store=blueprints[0]):
        ent = chunk.entity_path.lstrip('/')
        if not ent.startswith('view/'):
            continue
        batch = chunk.to_record_batch()
        view_id = ent.split('/')[1]
        d = props.setdefault(view_id, {})
        for name in batch.schema.names:
            if ':' in name:
                vals = batch.column(name).to_pylist()
                if vals and vals[-1] is not None:
                    d[name] = vals[-1]
    views = {}
    for d in props.values():
        name = d.get('ViewBlueprint:display_name')
        if not name:
            continue
        views[name[0]] = (
            d.get('ViewBlueprint:class_identifier', [''])[0],
            d.get('ViewBlueprint:space_origin', [''])[0],
            list(d.get('ViewContents:query', [])),
        )
    return views


class MuscleCount(NamedTuple):
    """What a recording holds of one muscle's answers."""

    answered: int  # samples with a status row
    ok: int  # of them OK
    first: float  # stamp of the first OK sample [s] (NaN: none)
    last: float  # stamp of the last OK sample [s] (NaN: none)


def count_samples(rec: Recording) -> dict:
    """Return {muscle: MuscleCount} from the ``series/status/<muscle>`` rows of a recording."""
    out = {}
    prefix = 'series/status/'
    for ent, (t, status) in rec.series.items():
        if not ent.startswith(prefix):
            continue
        ok = t[status == 0]
        first, last = (float(ok[0]), float(ok[-1])) if len(ok) else (np.nan, np.nan)
        out[ent[len(prefix):]] = MuscleCount(len(t), len(ok), first, last)
    return out


def check_recording(path: str, expected: int | None = None) -> tuple[bool, str]:
    """
    Say what ``path`` holds: ``recorded N of M samples (T s of motion): PATH``.

    N is the smallest number of OK samples over the muscles; with ``expected`` (M) the check
    fails when any muscle has fewer. Returns (ok, text); a missing, empty or unreadable file,
    or one without samples, fails with the reason.
    """
    if not os.path.exists(path):
        return False, f'no recording at {path}'
    if os.path.getsize(path) == 0:
        return False, f'{path} is empty'
    try:
        counts = count_samples(read_rrd(path))
    except Exception as exc:  # noqa: BLE001 - rerun's reader raises several types
        return False, (f'{path} cannot be read: {exc} (a file cut short by a crash: python -m '
                       'thickwrap_ros recover FILE)')
    if not counts:
        return False, f'{path} holds no samples'
    n = min(c.ok for c in counts.values())
    spans = [c.last - c.first for c in counts.values() if c.ok]
    span = max(spans) if spans else 0.0
    of = f' of {expected}' if expected is not None else ''
    text = f'recorded {n}{of} samples ({span:.2f} s of motion): {path}'
    if len(counts) > 1:
        text += ' [' + ', '.join(f'{m} {c.ok}' for m, c in counts.items()) + ']'
    if expected is not None and n < expected:
        short = [f'{m}: {expected - c.ok} missing' for m, c in counts.items() if c.ok < expected]
        return False, f'{text}; short of what was published ({", ".join(short)})'
    return True, text


def recover(path: str, out: str) -> None:
    """
    Write every whole message of ``path`` (a recording cut short) to ``out``, with a footer.

    Raises OSError when nothing can be read or ``out`` cannot be written.
    """
    import subprocess
    import sys

    if os.path.exists(out):
        raise FileExistsError(f'{out} exists already')
    r = subprocess.run([sys.executable, '-m', 'rerun', 'rrd', 'optimize', str(path), '-o',
                        str(out)], capture_output=True, text=True)
    if r.returncode != 0:
        lines = [x for x in r.stderr.strip().splitlines() if x.strip()]
        raise OSError(f'{path}: cannot recover: {lines[-1] if lines else r.returncode}')


def cmd_recover(args) -> int:
    """``python -m thickwrap_ros recover FILE.rrd [-o OUT.rrd]``: make a cut file whole."""
    out = args.output or f'{os.path.splitext(args.rrd)[0]}_recovered.rrd'
    recover(args.rrd, out)
    ok, text = check_recording(out)
    print(text if ok else f'error: {text}')
    return 0 if ok else 1


def cmd_inspect(args) -> int:
    """``python -m thickwrap_ros inspect FILE.rrd [--expect M]``: say what it holds."""
    import sys

    ok, text = check_recording(args.rrd, args.expect)
    print(text if ok else f'error: {text}', file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def add_parser(sub) -> None:
    """Register ``inspect`` and ``recover`` on the command line's subparsers."""
    ip = sub.add_parser('inspect', help='samples per muscle in a Rerun recording (.rrd)')
    ip.add_argument('rrd', help='the recording')
    ip.add_argument('--expect', type=int, default=None, metavar='M',
                    help='exit 1 unless every muscle has at least M OK samples')
    ip.set_defaults(func=cmd_inspect)
    rp = sub.add_parser('recover', help='copy what a recording cut short by a crash holds into a '
                        'whole file')
    rp.add_argument('rrd', help='the recording')
    rp.add_argument('-o', '--output', default=None,
                    help='the file to write (default: <stem>_recovered.rrd beside it)')
    rp.set_defaults(func=cmd_recover)

"""
Offline analysis: a recording in, one table per muscle out (and files for a report).

``process`` runs every sample of a recording (a rosbag2 bag, an MCAP file, a CSV, or
arrays) through the node's per-muscle pipeline: ``joint_input.joint_sample`` when the bag
is read (``bag.py``), then the muscle's ``FastChannel.run``, whose output fields
(``solver.fields``) become the table's columns. So a table row is what the node would have
published for that JointState; a test pins ``process`` to the node over DDS.

``write`` lays the results out in a folder: ``<muscle>.parquet`` (and ``.csv``),
``summary.json``, ``review.rrd`` and PNG figures; see ``python -m thickwrap_ros process``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
import time

import numpy as np

from . import bag
from .figures import figures
from .summary import summary
from ..model import emg_input
from ..model.model_file import MuscleSpec
from ..model.presets import default_config_path, load_model, load_parameters, node_setting
from ..model.spec import ConfigError
from ..solver import fast_channel
from ..solver.channel import Status
from ..solver.fast_channel import FastChannel
from ..solver.fields import FIELDS

#: Highest rate of the contours in ``review.rrd`` [Hz of stamp time].
REVIEW_CONTOUR_HZ = 10.0


# ---------------------------------------------------------------------------- settings
@dataclasses.dataclass(frozen=True)
class Settings:
    """The node parameters that a recording's answers depend on, from a params file."""

    muscles: tuple  # model_file.MuscleSpec, in order
    joint_name: str
    frame_id: str
    max_joint_velocity: float
    integrator: str
    config_path: str
    emg: bag.EMGSource = bag.EMGSource()


def settings(config: str | None = None) -> Settings:
    """Read the muscles and the node's parameters from a params file (default shoulder.yaml)."""
    path = config or default_config_path()
    params = load_parameters(path)
    vals = {n: node_setting(params, n) for n in ('frame_id', 'max_joint_velocity', 'integrator')}
    topic = node_setting(params, 'emg_topic')
    source = bag.EMGSource(topic if topic.startswith('/') else f'/{topic}',
                           node_setting(params, 'emg_convention'),
                           node_setting(params, 'emg_rate_hz'))
    mf = load_model(path)
    return Settings(mf.muscles, joint_name=mf.joint.name, config_path=path, emg=source, **vals)


# ------------------------------------------------------------------------------ running
@dataclasses.dataclass
class MuscleResult:
    """One muscle's answers: columns (one row per sample) and the review contours."""

    name: str
    columns: dict
    contours: list  # (stamp [s], contour (3, n, 2) or in 3-D (3, n, 3), joint centre, insertion)
    compiled: int = 0  # samples answered by the compiled kernel
    seconds: float = 0.0


def _contour_due(t: float, last: float | None, period: float) -> bool:
    return last is None or t < last or t - last >= period


def run_muscle(
    cfg: MuscleSpec,
    rec: bag.Recording,
    st: Settings,
    batch: bool | None = None,
    progress=None,
    contour_hz: float = REVIEW_CONTOUR_HZ,
) -> MuscleResult:
    """
    Answer every sample of ``rec`` for one muscle, as the node does.

    ``batch`` None answers the ordinary samples in the compiled loop where numba is
    available (``FastChannel.run``); False feeds every sample through the channel one by
    one; True requires the compiled loop.
    """
    t0 = time.perf_counter()
    ch = cfg.channel(st.integrator, st.max_joint_velocity)
    ch.warm_up()
    fast = FastChannel(ch, compiled=batch is not False)
    if batch and not fast.is_compiled:
        raise RuntimeError('the compiled loop needs numba')
    n = len(rec)
    chunk = fast_channel.CHUNK if fast.is_compiled else max(1, n // 200)
    traj = fast.run(rec.t, rec.position, rec.velocity, rec.excitation[cfg.name],
                    errors=rec.errors, progress=progress, chunk=chunk,
                    activation=rec.activation.get(cfg.name))
    # contours at most every period of stamp time, from the OK samples
    contours, last, period = [], None, 1.0 / contour_hz
    model = ch.model
    for k in np.flatnonzero(traj.status == Status.OK):
        tk = float(rec.t[k])
        if last is None or tk < last or tk - last >= period:
            pose = traj.pose(k)
            try:
                contours.append((tk, model.contour(pose), cfg.joint.centre, pose.i))
            except (ArithmeticError, ValueError, RuntimeError):
                continue
            last = tk
    columns = {
        'stamp': rec.t,
        'stamp_ns': rec.stamp_ns,
        'input_position': rec.position,
        'input_velocity': rec.velocity,
        **{f.name: traj.column(f.name) for f in FIELDS},
        'restarted': traj.restarted,
    }
    return MuscleResult(cfg.name, columns, contours, int(traj.compiled.sum()),
                        time.perf_counter() - t0)


# ------------------------------------------------------------------------------- tables
def to_table(res: MuscleResult, rec: bag.Recording, st: Settings):
    """Return the muscle's pyarrow Table, with its units and source in the schema metadata."""
    import pyarrow as pa

    cols = {}
    for k, v in res.columns.items():
        if v.dtype == object:
            cols[k] = pa.array(list(v), type=pa.string())
        else:
            cols[k] = pa.array(v)
    meta = {
        'muscle': res.name,
        'frame_id': st.frame_id,
        'joint_name': st.joint_name,
        'source': str(rec.source),
        'joint_topic': rec.joint_topic or '',
        'excitation_topic': rec.excitation_topics.get(res.name, ''),
        'excitation_missing': res.name in rec.excitation_missing,
        'units': 'SI: s, m, rad, N, N m; stamp_ns in ns; input_velocity NaN where not given',
    }
    return pa.table(cols).replace_schema_metadata({k: str(v) for k, v in meta.items()})


def _as_recording(source, st: Settings, joint_topic=None, excitation_topics=None):
    if isinstance(source, bag.Recording):
        return source
    if isinstance(source, (str, os.PathLike)):
        mapped = [m.name for m in st.muscles if m.emg.mapped]
        rec = bag.read(
            os.fspath(source), st.joint_name, [m.name for m in st.muscles], joint_topic,
            excitation_topics, mapped, st.emg,
        )  # fmt: skip
        if rec.emg:
            apply_emg(rec, st)
        return rec
    return from_arrays(source, [m.name for m in st.muscles])


def apply_emg(rec: bag.Recording, st: Settings) -> None:
    """
    Run the recording's EMG through the node's EMG input (``model.emg_input.replay``).

    Each EMG-driven muscle's excitation becomes e(t - d) at its samples; with
    ``activation_model`` lloyd_besier its activation is the chain's.
    """
    inp = emg_input.EMGInput(st.muscles)
    out, rec.emg_events, rec.emg_blocks = emg_input.replay(inp, rec.emg, rec.stamp_ns)
    for m in st.muscles:
        if m.name in out:
            rec.excitation[m.name], a = out[m.name]
            if m.emg.lloyd_besier:
                rec.activation[m.name] = a


def from_arrays(arrays, muscles) -> bag.Recording:
    """
    Build a Recording from a mapping of arrays.

    Keys: ``time`` [s] (strictly increasing), ``position`` [rad], optionally ``velocity``
    [rad/s] (NaN: not given) and ``excitation`` (0..1, one array for every muscle, or a
    mapping muscle -> array).
    """
    try:
        t = np.asarray(arrays['time'], dtype=float)
        pos = np.asarray(arrays['position'], dtype=float)
    except KeyError as exc:
        raise bag.InputError(f'arrays need a {exc.args[0]!r} entry') from None
    n = len(t)
    if t.ndim != 1 or pos.shape != (n,) or n == 0:
        raise bag.InputError('time and position must be non-empty 1-D arrays of one length')
    vel = np.asarray(arrays.get('velocity', np.full(n, math.nan)), dtype=float)
    if vel.shape != (n,):
        raise bag.InputError(f'velocity has shape {vel.shape}, expected ({n},)')
    vel = np.where(np.isfinite(vel), vel, math.nan)
    u = arrays.get('excitation', 0.0)
    exc = {}
    for m in muscles:
        um = u.get(m, 0.0) if isinstance(u, dict) else u
        arr = np.broadcast_to(np.asarray(um, dtype=float), (n,)).copy()
        exc[m] = arr
    return bag.Recording(
        source='arrays',
        kind='arrays',
        joint_topic=None,
        topics={},
        t=t.copy(),
        stamp_ns=np.round(t * 1e9).astype(np.int64),
        position=pos.copy(),
        velocity=vel,
        excitation=exc,
        excitation_topics=dict.fromkeys(muscles, 'arrays'),
        messages=n,
    )


def analyse(
    source, config=None, joint_topic=None, excitation_topics=None, batch=None, progress=None,
    contour_hz: float = REVIEW_CONTOUR_HZ,
):  # fmt: skip
    """Read ``source`` and answer it for every muscle: (Settings, Recording, [MuscleResult])."""
    st = config if isinstance(config, Settings) else settings(config)
    rec = _as_recording(source, st, joint_topic, excitation_topics)
    results = [run_muscle(m, rec, st, batch, progress, contour_hz) for m in st.muscles]
    return st, rec, results


def process(
    path_or_arrays, config=None, joint_topic=None, excitation_topics=None, batch=None
) -> dict:
    """
    Return one pyarrow Table per muscle for a recording (the node's answers, row by row).

    ``path_or_arrays``: a bag folder, an .mcap or .csv file, or a mapping of arrays (see
    :func:`from_arrays`). ``config``: a params file (default config/shoulder.yaml).
    """
    st, rec, results = analyse(path_or_arrays, config, joint_topic, excitation_topics, batch)
    return {r.name: to_table(r, rec, st) for r in results}


# ----------------------------------------------------------------------------- review
def write_review(path: str, st: Settings, results, rec: bag.Recording | None = None):
    """
    Start ``review.rrd`` with the node's recording layout (``rerun_log.RerunLogger``).

    Every answered sample (the series of the OK ones, status and contact of all), and the
    contours (at most REVIEW_CONTOUR_HZ of stamp time), and the raw EMG, envelope and
    activation of each EMG-driven muscle (``rec.emg_blocks``).
    The writer process works on while the caller goes on; the returned ``finish()``
    waits for the complete file (and raises OSError if the writer failed).
    """
    from ..review.logger import FIELDS, RerunLogger

    errors = []
    # batches by time alone: a write that fails fails ``process`` whatever the file kept, and
    # bigger chunks make a smaller file
    log = RerunLogger(path, list(st.muscles), on_error=errors.append, file_batch_bytes=0)

    def finish():
        log.close()
        if errors:
            raise OSError(errors[0])

    try:
        for r in results:
            c = r.columns
            log.samples(r.name, c['stamp'], c['status'], c['in_contact'], c['status_message'],
                        np.stack([c[f] for f in FIELDS], axis=1))
            for t, contour, joint, insertion in r.contours:
                log.contour(r.name, t, contour, joint, insertion)
        for m, blocks in (rec.emg_blocks if rec is not None else {}).items():
            for b in blocks:
                log.emg(m, emg_input.block_times(b), b.raw, b.envelope, b.activation)
    except BaseException:
        log.close()
        raise
    return finish


# ------------------------------------------------------------------------------ writing
def _write_all(tmp, st, rec, results, write_csv, review, plots) -> list[str]:
    files = []
    finish = None
    if review:
        p = os.path.join(tmp, 'review.rrd')
        finish = write_review(p, st, results, rec)
        files.append(p)
    try:
        files += _write_rest(tmp, st, rec, results, write_csv, plots)
    finally:
        if finish is not None:
            finish()
    return files


def _write_rest(tmp, st, rec, results, write_csv, plots) -> list[str]:
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    files = []
    for r in results:
        table = to_table(r, rec, st)
        p = os.path.join(tmp, f'{r.name}.parquet')
        pq.write_table(table, p)
        files.append(p)
        if write_csv:
            p = os.path.join(tmp, f'{r.name}.csv')
            pcsv.write_csv(table, p)
            files.append(p)
    p = os.path.join(tmp, 'summary.json')
    with open(p, 'w', encoding='utf-8') as fh:
        json.dump(summary(rec, results, st), fh, indent=1)
        fh.write('\n')
    files.append(p)
    if plots:
        files += figures(results, st, tmp)
    return files


def write(out_dir: str, st, rec, results, write_csv=False, review=True, plots=True) -> list:
    """
    Write the outputs into ``out_dir``; return their paths.

    Everything is written into a temporary folder beside ``out_dir`` first and moved in
    when complete, so a failure leaves nothing half-written. A new ``out_dir`` gets the
    mode ``mkdir`` would give it (0o777 less the umask), not mkdtemp's 0o700.
    """
    out_dir = os.path.abspath(out_dir)
    parent = os.path.dirname(out_dir)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=f'.{os.path.basename(out_dir)}.partial-', dir=parent)
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        files = _write_all(tmp, st, rec, results, write_csv, review, plots)
        if not os.path.exists(out_dir):
            os.rename(tmp, out_dir)
        else:
            for f in files:
                os.replace(f, os.path.join(out_dir, os.path.basename(f)))
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [os.path.join(out_dir, os.path.basename(f)) for f in files]


def _umask() -> int:
    """Return the process' umask (from /proc where it is there; else set and put back)."""
    try:
        with open('/proc/self/status', encoding='ascii') as fh:
            for line in fh:
                if line.startswith('Umask:'):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


# ----------------------------------------------------------------------------- command
def _excitation_topics(items) -> dict:
    out = {}
    for item in items or ():
        m, sep, t = item.partition(':')
        if not sep or not m or not t:
            raise ConfigError(f'--excitation-topic {item!r}: expected MUSCLE:TOPIC')
        out[m] = t
    return out


def cmd_process(args) -> int:
    """``python -m thickwrap_ros process``: see the module docstring."""
    from tqdm import tqdm

    st = settings(args.config)
    exc = _excitation_topics(args.excitation_topic)
    unknown = sorted(set(exc) - {m.name for m in st.muscles})
    if unknown:
        raise ConfigError(
            f'--excitation-topic names {unknown[0]!r}, not a configured muscle '
            f'({", ".join(m.name for m in st.muscles)})'
        )
    try:
        rec = _as_recording(args.input, st, args.joint_topic, exc)
    except bag.InputError as exc_:
        print(f'error: {exc_}', file=sys.stderr)
        return 2
    if rec.damage:
        print(f'warning: {rec.damage}; processing what was read', file=sys.stderr)
    for level, text in dict.fromkeys(rec.emg_events):
        print(f'{"error" if level == "error" else "warning"}: {text}', file=sys.stderr)
    if rec.emg:
        print(f'EMG from {rec.emg_topic}: {len(rec.emg)} messages, causal chain (as live)',
              file=sys.stderr)
    for m, (topic, why) in rec.excitation_missing.items():
        hint = '' if rec.kind == 'csv' else ' (--excitation-topic M:T names another topic)'
        print(f'warning: {m}: {why}; it runs at zero excitation, so at zero activation{hint}',
              file=sys.stderr)
    bar = tqdm(
        total=len(rec) * len(st.muscles), unit='sample', disable=not sys.stderr.isatty(),
        desc='process',
    )  # fmt: skip
    batch = False if args.no_batch else None
    try:
        results = [run_muscle(m, rec, st, batch, bar.update) for m in st.muscles]
    finally:
        bar.close()
    files = write(args.out, st, rec, results, args.csv, not args.no_review, not args.no_plots)
    for r, cfg in zip(results, st.muscles):
        bad = len(r.columns['status']) - int((r.columns['status'] == 0).sum())
        path = ('one by one through the 3-D channel (its warm step compiled)' if cfg.spatial
                else f'{r.compiled} by the compiled path')
        print(f'{r.name}: {len(r.columns["status"])} samples ({bad} not OK), {path}, '
              f'{r.seconds:.2f} s', file=sys.stderr)
    if rec.skipped:
        print(f'skipped {rec.skipped} JointState messages without {st.joint_name!r}',
              file=sys.stderr)
    for f in files:
        print(f)
    return 0


def add_parser(sub) -> None:
    """Register ``process`` on the command line's subparsers."""
    p = sub.add_parser('process', help='answer a recording (bag, MCAP or CSV) offline')
    p.add_argument('input', help='rosbag2 folder (MCAP or SQLite 3), .mcap file, or .csv')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--config', default=None, help='params file (default: config/shoulder.yaml)')
    p.add_argument('--joint-topic', default=None,
                   help='JointState topic (default: the only one in the bag)')
    p.add_argument('--excitation-topic', action='append', default=[], metavar='M:T',
                   help='excitation topic T of muscle M (default /<m>/excitation); repeatable')
    p.add_argument('--csv', action='store_true', help='also write <muscle>.csv')
    p.add_argument('--no-review', action='store_true', help='do not write review.rrd')
    p.add_argument('--no-plots', action='store_true', help='do not draw the PNG figures')
    p.add_argument('--no-batch', action='store_true',
                   help='feed every sample through the channel one by one')
    p.set_defaults(func=cmd_process)

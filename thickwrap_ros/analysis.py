"""
Offline analysis: a recording in, one table per muscle out (and files for a report).

``process`` runs every sample of a recording (a rosbag2 bag, an MCAP file, a CSV, or
arrays) through the node's per-muscle pipeline: ``conversion.joint_sample`` when the bag is
read (``bag.py``), then ``conversion.answer`` on the muscle's ``MuscleChannel`` and
``conversion.to_state``, whose MuscleState fields become the table's columns. So a table
row is what the node would have published for that JointState. Where numba is available
the ordinary samples go through the compiled trajectory kernel (``solver.batch``), which
a test pins to the channel; the others (the first of a stream, restarts, failures, free
poses and contact changes) go through the channel as above.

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
from .config import ConfigError, default_config_path, load_model, load_parameters, node_setting
from .model_file import MuscleSpec

#: Highest rate of the contours in ``review.rrd`` [Hz of stamp time].
REVIEW_CONTOUR_HZ = 10.0
#: Samples per compiled call (and per step of the progress bar).
CHUNK = 65536
#: Most samples drawn per line of a figure (longer recordings are drawn every k-th sample).
FIGURE_POINTS = 20000


# ------------------------------------------------------------------------- message fields
def _state_fields() -> list[str]:
    from thickwrap_msgs.msg import MuscleState

    return [f for f in MuscleState.get_fields_and_field_types() if f not in ('header', 'name')]


def _reading_fields(fields) -> dict:
    """
    Return MuscleState field -> Reading attribute, found by running ``to_state`` on a probe.

    Every numeric Reading field gets a distinct value; the field of the message that
    carries it names the attribute. So the mapping is ``conversion.to_state``'s own.
    """
    from thickwrap_msgs.msg import MuscleState

    from .conversion import to_state
    from .solver.channel import Reading, Status

    numeric = [
        f.name for f in dataclasses.fields(Reading) if f.type in ('float', float)
    ]
    probe = Reading(
        Status.SOLVER_FAILED, 'probe', **{n: 1.0 + k for k, n in enumerate(numeric)},
        in_contact=True,
    )  # fmt: skip
    msg = to_state(probe, MuscleState().header.stamp, 'f', 'n')
    out = {}
    for f in fields:
        v = getattr(msg, f)
        if f == 'status':
            out[f] = 'status'
        elif f == 'status_message':
            out[f] = 'message'
        elif f == 'in_contact':
            out[f] = 'in_contact'
        else:
            out[f] = numeric[int(round(v - 1.0))]
    return out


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


def settings(config: str | None = None) -> Settings:
    """Read the muscles and the node's parameters from a params file (default shoulder.yaml)."""
    path = config or default_config_path()
    params = load_parameters(path)
    vals = {n: node_setting(params, n) for n in ('frame_id', 'max_joint_velocity', 'integrator')}
    mf = load_model(path)
    return Settings(mf.muscles, joint_name=mf.joint.name, config_path=path, **vals)


# ------------------------------------------------------------------------------ running
@dataclasses.dataclass
class MuscleResult:
    """One muscle's answers: columns (one row per sample) and the review contours."""

    name: str
    columns: dict
    contours: list  # (stamp [s], contour (3, n, 2), joint centre, insertion)
    compiled: int = 0  # samples answered by the compiled kernel
    seconds: float = 0.0


def _contour_due(t: float, last: float | None, period: float) -> bool:
    return last is None or t < last or t - last >= period


class _Rows:
    """Column arrays of one muscle, filled row by row from MuscleState messages."""

    def __init__(self, n: int, fields):
        self.fields = fields
        self.cols = {}
        for f in fields:
            if f == 'status':
                self.cols[f] = np.zeros(n, dtype=np.uint8)
            elif f == 'in_contact':
                self.cols[f] = np.zeros(n, dtype=bool)
            elif f == 'status_message':
                self.cols[f] = np.full(n, '', dtype=object)
            else:
                self.cols[f] = np.zeros(n)
        self.restarted = np.zeros(n, dtype=bool)

    def put(self, k: int, msg, restarted: bool) -> None:
        for f in self.fields:
            self.cols[f][k] = getattr(msg, f)
        self.restarted[k] = restarted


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

    ``batch`` None uses the compiled trajectory kernel where numba is available; False
    feeds every sample through ``conversion.answer`` one by one.
    """
    from thickwrap_msgs.msg import MuscleState

    from .conversion import answer, JointSample, to_state

    t0 = time.perf_counter()
    fields = _state_fields()
    n = len(rec)
    rows = _Rows(n, fields)
    ch = cfg.channel(st.integrator, st.max_joint_velocity)
    ch.warm_up()
    u = rec.excitation[cfg.name]
    msg = MuscleState()
    stamp = MuscleState().header.stamp
    period = 1.0 / contour_hz
    contours = []
    last_contour = [None]
    model = ch.model

    def contour_of(t, pose):
        try:
            c = model.contour(pose)
        except (ArithmeticError, ValueError, RuntimeError):
            return
        contours.append((t, c, cfg.joint.centre, pose.i))
        last_contour[0] = t

    fallback_poses = {}

    def one(k: int, later: bool = False) -> None:
        v = rec.velocity[k]
        js = JointSample(
            float(rec.position[k]), None if math.isnan(v) else float(v), rec.errors.get(k, '')
        )
        r = answer(ch, js, float(rec.t[k]), float(u[k]))
        rows.put(k, to_state(r, stamp, st.frame_id, cfg.name, msg), r.restarted)
        if r.ok and later:
            fallback_poses[k] = r.sample.pose
        elif r.ok and _contour_due(r.t, last_contour[0], period):
            contour_of(r.t, r.sample.pose)

    batch_mod = _batch_module() if batch is not False else None
    if batch and batch_mod is None:
        raise RuntimeError('the compiled batch path needs numba')
    compiled = 0
    if batch_mod is not None:
        reading_of = _reading_fields(fields)
        for lo in range(0, n, CHUNK):
            hi = min(n, lo + CHUNK)
            res = batch_mod.run(
                ch,
                rec.t[lo:hi],
                rec.position[lo:hi],
                rec.velocity[lo:hi],
                u[lo:hi],
                fallback=lambda k, lo=lo: one(lo + k, later=True),
                usable=_usable(rec, lo, hi),
            )
            done = res.compiled
            compiled += int(done.sum())
            idx = np.flatnonzero(done) + lo
            for f in fields:
                src = reading_of[f]
                if src in res.values:
                    rows.cols[f][idx] = res.values[src][done]
            rows.cols['status'][idx] = 0
            rows.cols['status_message'][idx] = ''
            rows.restarted[idx] = False
            # contours at most every period of stamp time, from OK samples of either path
            ok = rows.cols['status'][lo:hi] == 0
            for j in np.flatnonzero(ok):
                tk = float(rec.t[lo + j])
                if _contour_due(tk, last_contour[0], period):
                    pose = res.pose(j) if done[j] else fallback_poses[lo + j]
                    contour_of(tk, pose)
            fallback_poses.clear()
            if progress is not None:
                progress(hi - lo)
    else:
        step = max(1, n // 200)
        for k in range(n):
            one(k)
            if progress is not None and (k + 1) % step == 0:
                progress(step)
        if progress is not None and n % step:
            progress(n % step)
    columns = {
        'stamp': rec.t,
        'stamp_ns': rec.stamp_ns,
        'input_position': rec.position,
        'input_velocity': rec.velocity,
        **rows.cols,
        'restarted': rows.restarted,
    }
    return MuscleResult(cfg.name, columns, contours, compiled, time.perf_counter() - t0)


def _batch_module():
    """Return the compiled trajectory module, or None where numba is missing."""
    try:
        from .solver import batch
    except ImportError:
        return None
    return batch if batch.available() else None


def _usable(rec: bag.Recording, lo: int, hi: int) -> np.ndarray:
    """Mark the samples the compiled kernel may take: those whose arrays matched."""
    ok = np.ones(hi - lo, dtype=bool)
    for k in rec.errors:
        if lo <= k < hi:
            ok[k - lo] = False
    return ok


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
        return bag.read(
            os.fspath(source), st.joint_name, [m.name for m in st.muscles], joint_topic,
            excitation_topics,
        )  # fmt: skip
    return from_arrays(source, [m.name for m in st.muscles])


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


# ------------------------------------------------------------------------------ summary
def summary(rec: bag.Recording, results, st: Settings) -> dict:
    """Count samples and statuses; give ranges, peaks and time in contact per muscle."""
    from .solver.channel import Status

    out = {
        'source': str(rec.source),
        'kind': rec.kind,
        'joint_topic': rec.joint_topic,
        'joint_name': st.joint_name,
        'config': st.config_path,
        'topics': rec.topics,
        'messages_read': rec.messages,
        'samples': len(rec),
        'skipped_without_joint': rec.skipped,
        'zero_stamps_replaced_by_log_time': rec.zero_stamps,
        'damage': rec.damage,
        'duration_s': float(rec.t[-1] - rec.t[0]) if len(rec) else 0.0,
        'units': 'SI: s, m, rad, N, N m',
        'muscles': {},
    }
    for r in results:
        c = r.columns
        ok = c['status'] == Status.OK
        counts = {s.name: int((c['status'] == s).sum()) for s in Status}
        m = {
            'samples': int(len(ok)),
            'status_counts': counts,
            'excitation_topic': rec.excitation_topics.get(r.name, ''),
            'excitation_missing': r.name in rec.excitation_missing,
            'stream_restarts': int(c['restarted'].sum()),
            'compiled_samples': r.compiled,
        }
        if r.name in rec.excitation_missing:
            topic, why = rec.excitation_missing[r.name]
            m['excitation_looked_for'] = topic
            m['excitation_missing_reason'] = f'{why}: zero excitation throughout'
        if ok.any():
            ranges = {}
            for f in (
                'joint_position', 'joint_velocity', 'length', 'length_rate', 'moment_arm',
                'line_of_action_moment_arm', 'strain', 'wrap_angle', 'activation', 'force',
                'passive_force', 'torque', 'normalized_fiber_length',
            ):  # fmt: skip
                v = c[f][ok]
                ranges[f] = [float(v.min()), float(v.max())]
            m['ranges'] = ranges
            t = c['stamp'][ok]
            kf = int(np.argmax(c['force'][ok]))
            kt = int(np.argmax(np.abs(c['torque'][ok])))
            m['peak_force'] = {'value': float(c['force'][ok][kf]), 'stamp': float(t[kf])}
            m['peak_torque'] = {'value': float(c['torque'][ok][kt]), 'stamp': float(t[kt])}
            # time in contact: the intervals that start at an OK sample in contact
            dt = np.diff(c['stamp'])
            start = (ok & c['in_contact'])[:-1] & (dt > 0)
            m['time_in_contact_s'] = float(dt[start].sum())
            m['contact_fraction_of_ok'] = float(c['in_contact'][ok].mean())
        out['muscles'][r.name] = m
    return out


# ------------------------------------------------------------------------------ figures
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


def figures(results, st: Settings, out_dir: str) -> list[str]:
    """Draw the time series and the moment arm against angle of every muscle (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .solver.channel import Status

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
                a.legend(loc='best', fontsize=8)
        ax[-1].set_xlabel('time since the first sample [s]')
        bad = int((r.columns['status'] != Status.OK).sum())
        fig.suptitle(
            f'{r.name}: {n} samples' + (f', {bad} not OK (gaps)' if bad else '')
            + (f'; every {every}th drawn' if every > 1 else '')
        )
        fig.tight_layout()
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
        ax.legend(loc='best', fontsize=8, markerscale=4)
        fig.tight_layout()
        p = os.path.join(out_dir, f'{r.name}_moment_arm.png')
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


# ----------------------------------------------------------------------------- review
def write_review(path: str, st: Settings, results):
    """
    Start ``review.rrd`` with the node's recording layout (``rerun_log.RerunLogger``).

    Every answered sample (the series of the OK ones, status and contact of all), and the
    contours (at most REVIEW_CONTOUR_HZ of stamp time).
    The writer process works on while the caller goes on; the returned ``finish()``
    waits for the complete file (and raises OSError if the writer failed).
    """
    from .rerun_log import FIELDS, RerunLogger

    errors = []
    log = RerunLogger(path, list(st.muscles), on_error=errors.append)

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
        finish = write_review(p, st, results)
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
    for r in results:
        bad = len(r.columns['status']) - int((r.columns['status'] == 0).sum())
        print(
            f'{r.name}: {len(r.columns["status"])} samples ({bad} not OK), '
            f'{r.compiled} by the compiled path, {r.seconds:.2f} s',
            file=sys.stderr,
        )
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

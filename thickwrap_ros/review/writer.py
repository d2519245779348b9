"""
The Rerun writer process: ``python -m thickwrap_ros.review.writer``.

Started by :class:`thickwrap_ros.review.logger.RerunLogger`, which sends it pickled records on
standard input. Building Rerun's arrow batches takes the interpreter lock for milliseconds
at a time; in a process of its own that work cannot delay the node's 1 kHz solves.

The records hold only Python built-ins (str, int, float, bool, bytes, list, tuple, dict);
arrays travel as raw little-endian float64 ``bytes``. The writer therefore needs neither
the node's numpy version nor the solver, only rerun-sdk and a numpy it accepts.

Protocol (one pickle after another on stdin):

- first the header ``dict`` (see :func:`thickwrap_ros.review.logger.header`): ``path``,
  ``connect``, ``max_bytes``, ``file_batch_s``, ``file_batch_bytes``, ``pace_s``, ``fields``,
  ``muscles`` (name, colour, origin, joint centre, surface semi-axes, characteristic
  curves); the writer reserves a fresh file (never overwriting one), writes the static
  entities to it and answers one line on stdout, ``ok <path>`` or ``error <reason>`` (the
  file cannot be written);
- then ``('s', muscle, answered, ok_rows, events)``: ``answered`` is float64 bytes of rows
  ``(stamp, status, in_contact)`` for every answered sample, ``ok_rows`` float64 bytes of
  rows ``(stamp, *fields)`` for the OK samples, ``events`` a list of ``(stamp, status,
  message)`` status changes;
- or ``('c', muscle, contours)``, ``contours`` a list of
  ``(stamp, n, float64 bytes of the (3, n, 2) contour, joint centre, insertion)``;
- or ``('e', muscle, rows)``, ``rows`` float64 bytes of rows ``(time, raw, envelope,
  activation)``, one per EMG sample of an EMG-driven muscle (header ``emg_channel``), logged
  as ``emg/raw/<muscle>`` [V], ``emg/envelope/<muscle>`` [V] and
  ``emg/activation/<muscle>``, each in a view of its own;
- or ``('n', topic, stamp, counts)``: an input topic's counters (name -> int), logged as
  scalars ``inputs/<topic>/<name>``;
- end of input (the node closed the pipe, or exited) flushes and closes the recording.

Past ``max_bytes`` the writer closes the file and goes on in ``<stem>_001.rrd``,
``<stem>_002.rrd``, ... (:mod:`thickwrap_ros.review.paths`), each with the static entities and
the blueprint, and announces every new file with a line ``file <path>`` on stdout.

The file stream writes a muscle's rows every ``FILE_BATCH_S`` (one chunk per entity and
batch), or sooner once ``FILE_BATCH_BYTES`` of input are pending (the header's
``file_batch_bytes``; 0: by time alone), so that a backlog reaching the writer at once (the
node or the machine stalled) is not one batch. It flushes each batch to the file at once;
the files carry no footer (the footer's chunk manifest would grow the writer's memory with
every batch). So a writer killed outright (SIGKILL, with the node's whole process group)
loses at most the last batch and what was still in the node's queue; the file it leaves
is readable up to its last whole message (``rerun rrd optimize`` copies that part into a
file with a footer). Why, with the measured figures, is in ``docs/performance.md``;
``python -m thickwrap_ros bench --writer-only`` prints the writer's RSS growth.

A write that fails (a full disk, a file-size limit) ends the file where its last whole
batch ended, and the writer says so in one line on stdout, ``failed <path>: <reason>;
kept <what>``; it reads and drops the rest of its input (the node goes on answering).

A paced writer (``pace_s`` > 0: the node's, ``logger.LIVE_PACE_S``; offline: none) pauses
``pace_s`` after each entity's chunk that ends ``PACE_WORK_S`` or more of work since its
last pause: a batch is some 8 ms of work for the writer's threads, which, in one piece
every 0.25 s, delayed a 1 kHz stream's samples at the node's input, at its output and at
the next process by milliseconds (``docs/performance.md``); in slices of about a
millisecond, the stream's wake-ups find a core between them. (A pause after every chunk
cost the writer half as much CPU again: each one starts cold.)

SIGINT and SIGTERM are ignored: the writer ends at end of input, after the node's last
record, so that a Ctrl-C delivered to the whole process group still leaves a complete file.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import threading
import time
import uuid

import numpy as np

from .paths import reserve, rollover_path

TIMELINE = 'stamp'
STATUS_NAMES = ('OK', 'OUT_OF_RANGE', 'SOLVER_FAILED', 'BAD_INPUT')
#: Rate [Hz] of the moving point in the moment-arm-against-angle view.
CURRENT_POINT_RATE_HZ = 30.0
#: The moment-arm axis of that view is drawn this many times longer than the angle axis
#: (a display transform; the logged values stay in metres and radians).
MOMENT_ARM_DISPLAY_SCALE = 25.0
#: Work [s] between two pauses of a paced writer (``pace_s``; module docstring).
PACE_WORK_S = 1e-3
#: Longest wait [s] for the sinks at the end of a file (a live viewer may be gone).
FLUSH_TIMEOUT_S = 10.0
#: Seconds of samples the file stream collects before it writes them (one chunk per entity).
FILE_BATCH_S = 0.25
#: Bytes of input (float64 rows and contours as they come) after which the file stream
#: writes them without waiting for ``FILE_BATCH_S``: about 0.5 s of one muscle at 1 kHz with
#: its contours at 30 Hz (65 kB of input, 120 kB of file, every 0.25 s).
FILE_BATCH_BYTES = 128 * 1024

# entity roots
SHOULDER = 'shoulder'
SERIES = 'series'
EMG = 'emg'
EVENTS = 'events'
INPUTS = 'inputs'
ANGLE_PLOT = 'moment_arm_vs_angle'
CURVES = f'{ANGLE_PLOT}/curves'

# (view title, series fields, y-axis range or None)
TIME_SERIES_VIEWS = (
    ('length [m]', ('length',), None),
    ('moment arms [m]', ('moment_arm', 'line_of_action_moment_arm'), None),
    ('force [N]', ('force', 'passive_force'), None),
    ('torque [N m]', ('torque',), None),
    ('excitation, activation [0..1]', ('excitation', 'activation'), (-0.02, 1.02)),
    ('joint angle [rad]', ('joint_position',), None),
    ('status (0 OK, 1 out of range, 2 failed, 3 bad input), in contact', ('status', 'in_contact'),
     (-0.2, 3.2)),
)
LABELS = {
    'length': 'length',
    'length_rate': 'length rate',
    'moment_arm': 'moment arm -dl/dtheta',
    'line_of_action_moment_arm': 'line-of-action arm',
    'strain': 'strain',
    'wrap_angle': 'wrap angle',
    'excitation': 'excitation',
    'activation': 'activation',
    'force': 'force',
    'passive_force': 'passive force',
    'torque': 'torque',
    'normalized_fiber_length': 'normalised fibre length',
    'joint_position': 'joint angle',
    'joint_velocity': 'joint velocity',
    'status': 'status',
    'in_contact': 'in contact',
}
# (view title, EMG series): the views of the EMG-driven muscles
EMG_VIEWS = (
    ('EMG raw [V]', 'raw'),
    ('EMG envelope [V]', 'envelope'),
    ('EMG activation [0..1]', 'activation'),
)
# the second field of a view is drawn lighter and thinner than the first
SECOND_FIELDS = {'line_of_action_moment_arm', 'passive_force', 'activation', 'in_contact'}


def _lighter(colour, k: float = 0.55):
    return [int(c + (255 - c) * k) for c in colour]


def _f64(data: bytes, cols: int) -> np.ndarray:
    return np.frombuffer(data, dtype='<f8').reshape(-1, cols)


#: How far the eye of a 3-D model's shoulder view is turned about y from +z [deg].
SPATIAL_EYE_TURN_DEG = 35.0


def plane_eye(xmin: float, xmax: float, ymin: float, ymax: float, aspect: float = 1.5,
              fov_deg: float = 55.0, turn_deg: float = 0.0):
    """
    Place an orbital eye on +z looking at the centre of a box in the plane z = 0, y up.

    ``aspect`` is the expected width / height of the view, ``fov_deg`` the viewer's
    vertical field of view: the box then just fits. ``turn_deg`` turns the eye about y
    toward +x (a 3-D model: its depth shows).
    """
    import rerun.blueprint as rrb

    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    half = 0.5 * max(ymax - ymin, (xmax - xmin) / aspect)
    dist = 1.3 * half / np.tan(np.radians(0.5 * fov_deg))
    turn = np.radians(turn_deg)
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=[cx + dist * np.sin(turn), cy, dist * np.cos(turn)],
        look_target=[cx, cy, 0.0],
        eye_up=[0.0, 1.0, 0.0],
    )


def shoulder_box(muscles) -> tuple[float, float, float, float]:
    """Bounds of the shoulder plane: surfaces, origins, joint centres and the humerus reach."""
    xs, ys = [], []
    for m in muscles:
        bone, b = np.asarray(m['bone']), m.get('bmax', 0.0)
        xs += [bone[:, 0].min(), bone[:, 0].max(), m['origin'][0] + b]
        ys += [bone[:, 1].min(), bone[:, 1].max(), m['origin'][1] + b]
        j, reach = m['joint_centre'], m['joint_to_insertion']
        xs += [j[0] - reach - b, j[0] + 0.3 * reach]
        ys += [j[1] - reach]
    return min(xs), max(xs), min(ys), max(ys)


def angle_box(muscles) -> tuple[float, float, float, float]:
    """Bounds of the moment-arm-against-angle view, in display units (y scaled)."""
    lo = min(m['min_angle'] for m in muscles)
    hi = max(m['max_angle'] for m in muscles)
    r_hi = 0.0
    for m in muscles:
        for key in ('moment_arm', 'line_of_action', 'thin_string'):
            data = (m.get('curves') or {}).get(key)
            if data:
                v = np.frombuffer(data, dtype='<f8')
                if np.isfinite(v).any():
                    r_hi = max(r_hi, float(np.nanmax(v)))
    r_hi = max(r_hi, 0.01) * 1.1
    k = MOMENT_ARM_DISPLAY_SCALE
    return lo - 0.35, hi + 0.1, -0.12 * r_hi * k, r_hi * k


def make_blueprint(muscles):
    """Build the review layout: shoulder plane and arm-against-angle (y up), time series."""
    import rerun as rr
    import rerun.blueprint as rrb

    def series_view(title, fields, y_range):
        contents = [f'+ /{SERIES}/{f}/**' for f in fields]
        kw = {}
        if y_range is not None:
            kw['axis_y'] = rrb.ScalarAxis(range=y_range, zoom_lock=False)
        return rrb.TimeSeriesView(
            origin='/', contents=contents, name=title,
            plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=True), **kw
        )

    grid = rr.components.Plane3D.XY
    spatial = any(m.get('spatial') for m in muscles)
    shoulder = rrb.Spatial3DView(
        origin=SHOULDER,
        name='shoulder in 3-D, y up [m]' if spatial else 'shoulder plane, y up [m]',
        eye_controls=plane_eye(*shoulder_box(muscles), aspect=1.6,
                               turn_deg=SPATIAL_EYE_TURN_DEG if spatial else 0.0),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.01, plane=grid),
    )
    angle = rrb.Spatial3DView(
        origin=ANGLE_PLOT,
        name='moment arm [m] (y) against joint angle [rad] (x)',
        eye_controls=plane_eye(*angle_box(muscles), aspect=1.9),
        line_grid=rrb.LineGrid3D(visible=False),
    )
    views = [series_view(*v) for v in TIME_SERIES_VIEWS]
    columns = [
        rrb.Vertical(
            shoulder, angle,
            rrb.TextLogView(origin=EVENTS, name='status changes'),
            row_shares=[5, 4, 1.5],
        ),
        rrb.Vertical(*views),
    ]
    if any(m.get('emg_channel') for m in muscles):
        columns.append(rrb.Vertical(*(
            rrb.TimeSeriesView(
                origin='/', contents=[f'+ /{EMG}/{series}/**'], name=title,
                plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=True),
            ) for title, series in EMG_VIEWS
        )))
    return rrb.Blueprint(
        rrb.Horizontal(*columns, column_shares=[4, 5, 4][:len(columns)]),
        rrb.TimePanel(state='collapsed'),
        rrb.SelectionPanel(state='collapsed'),
        rrb.BlueprintPanel(state='collapsed'),
    )


class Writer:
    """
    One review recording, rolled over past ``max_bytes``; optionally streamed live.

    Two recording streams with one recording id: ``rec`` writes the file, ``live`` (when
    ``connect`` is set) streams to a viewer. The live stream gets every record at once; the
    file stream gets a muscle's rows in batches of ``FILE_BATCH_S`` or ``FILE_BATCH_BYTES``
    (one chunk per entity and batch), each flushed to the file before the next.
    """

    def __init__(self, head: dict):
        import rerun as rr

        self._rr = rr
        self.fields = tuple(head['fields'])
        self.muscles = {m['name']: m for m in head['muscles']}
        self.connect = head.get('connect') or ''
        self.max_bytes = int(head.get('max_bytes') or 0)
        self.write_footer = bool(head.get('write_footer', False))
        self.batch_s = float(head.get('file_batch_s', FILE_BATCH_S))
        self.batch_bytes = int(head.get('file_batch_bytes', FILE_BATCH_BYTES))  # 0: none
        self.pace_s = float(head.get('pace_s', 0.0))
        self._worked_from = time.monotonic()  # since the last pause
        if self.connect:
            rr.GrpcSink(self.connect)  # raises on a malformed URL, before any file exists
        self.first = reserve(head['path'])  # raises OSError on an unwritable path
        self.path = self.first
        self.files = [self.first]
        self.recording_id = uuid.uuid4().hex
        self.blueprint = make_blueprint(head['muscles'])
        self._last_event = {}
        # answered, rows, contours, EMG rows
        self._pending = {m: ([], [], [], []) for m in self.muscles}
        self._last_batch = time.monotonic()
        self._pending_bytes = 0
        self.kept = {m: [0, None] for m in self.muscles}  # answered samples on disk, last stamp
        self._size = 0  # bytes of the current file up to its last whole batch
        self.failed = None  # the reason the file stopped, once a write failed
        self.abandoned = None  # the thread of a failed stream's disconnect that did not end
        self.started = False  # past start(): a failed write is announced on stdout
        self.rec = None
        self.live = None

    def start(self) -> None:
        """Open the first file; raise OSError when it cannot be written."""
        self._open(self.first)
        if self.failed:
            raise OSError(f'{self.first}: {self.failed}')
        self.started = True

    def start_live(self) -> None:
        """Open the live stream (up to 5 s when no viewer answers)."""
        rr = self._rr
        if self.connect:
            live = rr.RecordingStream('thickwrap', recording_id=self.recording_id)
            live.set_sinks(rr.GrpcSink(self.connect), default_blueprint=self.blueprint)
            self.live = live
            self._log_static(live)

    # -- files
    def _open(self, path: str) -> None:
        rr = self._rr
        rec = rr.RecordingStream('thickwrap', recording_id=self.recording_id)
        rec.set_sinks(rr.FileSink(path, write_footer=self.write_footer),
                      default_blueprint=self.blueprint)
        self.rec = rec
        self._size = 0
        self._log_static(rec)
        self._write()

    def _write(self) -> bool:
        """Flush the file stream to disk; on a failed write end the file (see the module)."""
        try:
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:  # Rerun's file thread stopped: the write failed
            self._fail(str(exc))
            return False
        try:
            self._size = os.path.getsize(self.path)
        except OSError:
            pass
        return True

    def _fail(self, rerun_reason: str) -> None:
        """Cut the file back to its last whole batch, say what it kept, stop writing it."""
        self.failed = write_error(self.path) or rerun_reason
        rec, self.rec = self.rec, None
        # the failed sink's disconnect may wait for ever on a write that cannot be done (seen
        # on a loaded machine past a file-size limit): it must not stop this process from
        # reading the node's pipe, or the node blocks on it
        t = threading.Thread(target=rec.disconnect, name='rerun-disconnect', daemon=True)
        t.start()
        t.join(timeout=FLUSH_TIMEOUT_S)
        if t.is_alive():
            self.abandoned = t
        if os.path.isfile(self.path):
            os.truncate(self.path, self._size)
        if self.started:
            kept = ', '.join(
                f'{m} {n} samples' + ('' if last is None else f' up to stamp {last:.3f} s')
                for m, (n, last) in self.kept.items()
            )
            print(f'failed {self.path}: {self.failed}; kept {kept}', flush=True)

    def _close_file(self) -> None:
        try:
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:  # a stuck disk; disconnect still writes what it can
            print(f'rerun_writer: {exc}', file=sys.stderr)
        self.rec.disconnect()  # finalises the file sink: footer written, file complete
        self.rec = None

    def _maybe_roll(self) -> None:
        if not self.max_bytes:
            return
        try:
            size = os.path.getsize(self.path)
        except OSError:
            return
        if size < self.max_bytes:
            return
        self._close_file()
        nxt = reserve(rollover_path(self.first, len(self.files)))
        self.files.append(nxt)
        self.path = nxt
        self._open(nxt)
        for muscle, event in self._last_event.items():  # the status the new file starts in
            self._log_event(self.rec, muscle, *event)
        print(f'file {nxt}', flush=True)

    # -- static entities
    def _log_static(self, rec) -> None:
        rr = self._rr
        rec.log(SHOULDER, rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
        rec.log(ANGLE_PLOT, rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
        thin = rr.components.Radius.ui_points(1.0)
        line = rr.components.Radius.ui_points(2.0)
        dot = rr.components.Radius.ui_points(5.0)
        joints = {}
        for m in self.muscles.values():
            joints[tuple(m['joint_centre'])] = m
        first = next(iter(self.muscles.values()))
        bone = np.asarray(first['bone'])
        if first.get('bone_triangles'):
            rec.log(f'{SHOULDER}/bone',
                    rr.Mesh3D(vertex_positions=bone, triangle_indices=first['bone_triangles'],
                              vertex_normals=first['bone_normals'],
                              albedo_factor=(200, 200, 190, 120)), static=True)
        else:
            outline = np.c_[bone, np.zeros(len(bone))]
            rec.log(f'{SHOULDER}/bone', rr.LineStrips3D([outline], colors=[(150, 150, 150)],
                                                        radii=line, labels=['humeral head']),
                    static=True)
        rec.log(
            f'{SHOULDER}/joint',
            rr.Points3D([list(j) for j in joints], radii=dot,
                        colors=[(40, 40, 40)], labels=['J'] * len(joints), show_labels=True),
            static=True,
        )
        for name, m in self.muscles.items():
            col = m['colour']
            rec.log(f'{SHOULDER}/{name}/origin',
                    rr.Points3D([m['origin']], radii=dot, colors=[col],
                                labels=[f'O {name}'], show_labels=True), static=True)
            if m.get('spatial'):
                rec.log(f'{SHOULDER}/{name}/band',
                        rr.Mesh3D.from_fields(albedo_factor=(*col[:3], 160)), static=True)
            rec.log(f'{SHOULDER}/{name}/outline',
                    rr.LineStrips3D.from_fields(colors=[col], radii=line), static=True)
            rec.log(f'{SHOULDER}/{name}/centerline',
                    rr.LineStrips3D.from_fields(colors=[_lighter(col)], radii=thin), static=True)
            rec.log(f'{SHOULDER}/{name}/humerus',
                    rr.LineStrips3D.from_fields(colors=[(90, 90, 200)], radii=line,
                                                labels=['humerus']), static=True)
            rec.log(f'{SHOULDER}/{name}/insertion',
                    rr.Points3D.from_fields(colors=[col], radii=dot, labels=[f'I {name}'],
                                            show_labels=True), static=True)
            for field in self.fields + ('status', 'in_contact'):
                second = field in SECOND_FIELDS
                rec.log(
                    f'{SERIES}/{field}/{name}',
                    rr.SeriesLines(
                        colors=[_lighter(col) if second else col],
                        widths=[1.5 if second else 2.0],
                        names=[f'{name} {LABELS.get(field, field)}'],
                    ),
                    static=True,
                )
            if m.get('emg_channel'):
                for title, series in EMG_VIEWS:
                    rec.log(f'{EMG}/{series}/{name}',
                            rr.SeriesLines(colors=[col], widths=[1.0],
                                           names=[f'{name} ({m["emg_channel"]}) {series}']),
                            static=True)
        self._log_angle_plot(rec, line, dot)

    def _log_angle_plot(self, rec, line, dot) -> None:
        rr = self._rr
        k = MOMENT_ARM_DISPLAY_SCALE
        rec.log(CURVES, rr.Transform3D(scale=[1.0, k, 1.0]), static=True)
        lo = min(m['min_angle'] for m in self.muscles.values())
        hi = max(m['max_angle'] for m in self.muscles.values())
        r_hi = 0.0
        for name, m in self.muscles.items():
            col = m['colour']
            curves = m.get('curves') or {}
            if 'theta' not in curves:
                continue
            theta = np.frombuffer(curves['theta'], dtype='<f8')
            styles = (
                ('moment_arm', col, line, f'{name} -dl/dtheta'),
                ('line_of_action', _lighter(col), line, f'{name} line of action'),
                ('thin_string', (120, 120, 120), line, f'{name} thin string'),
            )
            for key, colour, radius, label in styles:
                r = np.frombuffer(curves[key], dtype='<f8')
                if np.isfinite(r).any():
                    r_hi = max(r_hi, float(np.nanmax(r)))
                strips = _strips(theta, r)
                if strips:
                    rec.log(f'{CURVES}/{name}/{key}',
                            rr.LineStrips3D(strips, colors=[colour], radii=radius,
                                            labels=[label] + [''] * (len(strips) - 1),
                                            show_labels=True), static=True)
            rec.log(f'{CURVES}/{name}/current/moment_arm',
                    rr.Points3D.from_fields(colors=[col], radii=dot), static=True)
            rec.log(f'{CURVES}/{name}/current/line_of_action',
                    rr.Points3D.from_fields(colors=[_lighter(col)], radii=dot), static=True)
        # axes with ticks, in data units (the transform above scales y for display)
        r_top = max(0.01, r_hi * 1.05)
        step = _nice_step(r_top)
        axis = rr.LineStrips3D(
            [[[lo, 0.0, 0.0], [hi, 0.0, 0.0]], [[lo, 0.0, 0.0], [lo, r_top, 0.0]]],
            colors=[(110, 110, 110)], radii=rr.components.Radius.ui_points(1.0),
        )
        rec.log(f'{CURVES}/axes', axis, static=True)
        xt = np.arange(np.ceil(lo / 0.5) * 0.5, hi + 1e-9, 0.5)
        yt = np.arange(step, r_top + 1e-12, step)
        rec.log(
            f'{CURVES}/axes/ticks',
            rr.Points3D(
                [[x, 0.0, 0.0] for x in xt] + [[lo, y, 0.0] for y in yt],
                radii=rr.components.Radius.ui_points(2.0), colors=[(110, 110, 110)],
                labels=[f'{x + 0.0:g} rad' for x in xt] + [f'{y:g} m' for y in yt],
                show_labels=True,
            ),
            static=True,
        )

    # -- records
    def samples(self, muscle: str, answered: bytes, ok_rows: bytes, events) -> None:
        ans = _f64(answered, 3)
        rows = _f64(ok_rows, 1 + len(self.fields))
        if self.live is not None:
            self._send_samples(self.live, muscle, ans, rows)
        pend = self._pending.get(muscle)
        if pend is not None and self.rec is not None:
            pend[0].append(ans)
            pend[1].append(rows)
            self._pending_bytes += ans.nbytes + rows.nbytes
        for event in events:
            for rec in (self.rec, self.live):
                if rec is not None:
                    self._log_event(rec, muscle, *event)
            self._last_event[muscle] = tuple(event)
        self._maybe_flush()

    def contours(self, muscle: str, items) -> None:
        if not items:
            return
        if self.live is not None:
            self._send_contours(self.live, muscle, items)
        pend = self._pending.get(muscle)
        if pend is not None and self.rec is not None:
            pend[2].extend(items)
            self._pending_bytes += sum(len(item[2]) for item in items)
        self._maybe_flush()

    def emg(self, muscle: str, data: bytes) -> None:
        rows = _f64(data, 4)
        if not len(rows):
            return
        if self.live is not None:
            self._send_emg(self.live, muscle, rows)
        pend = self._pending.get(muscle)
        if pend is not None and self.rec is not None:
            pend[3].append(rows)
            self._pending_bytes += rows.nbytes
        self._maybe_flush()

    def _send_emg(self, rec, muscle: str, rows: np.ndarray) -> None:
        rr = self._rr
        times = [rr.TimeColumn(TIMELINE, timestamp=rows[:, 0])]
        for k, (_, series) in enumerate(EMG_VIEWS, start=1):
            self._columns(rec, f'{EMG}/{series}/{muscle}', indexes=times,
                          columns=rr.Scalars.columns(scalars=rows[:, k]))

    def counts(self, topic: str, stamp: float, counts: dict) -> None:
        rr = self._rr
        base = f'{INPUTS}/{topic.strip("/")}'
        for rec in (self.rec, self.live):
            if rec is not None:
                rec.set_time(TIMELINE, timestamp=stamp)
                for name, n in counts.items():
                    rec.log(f'{base}/{name}', rr.Scalars(float(n)))
        self._maybe_flush()

    def _maybe_flush(self) -> None:
        if (0 < self.batch_bytes <= self._pending_bytes
                or time.monotonic() - self._last_batch >= self.batch_s):
            self.flush_file()

    def flush_file(self, roll: bool = True) -> None:
        """Write the pending rows to the file, one chunk per entity; roll over when full."""
        self._last_batch = self._worked_from = time.monotonic()
        self._pending_bytes = 0
        if self.rec is None:
            return
        if roll and any(pend[0] for pend in self._pending.values()):
            self._maybe_roll()  # a new file only for samples to put in it
        batch = {}
        for muscle, (answered, rows, contours, emg) in self._pending.items():
            if answered:
                ans = np.concatenate(answered)
                self._send_samples(self.rec, muscle, ans, np.concatenate(rows))
                batch[muscle] = (len(ans), float(ans[-1, 0]))
            if contours:
                self._send_contours(self.rec, muscle, contours)
            if emg:
                self._send_emg(self.rec, muscle, np.concatenate(emg))
            answered.clear()
            rows.clear()
            contours.clear()
            emg.clear()
        if not self._write():
            return
        for muscle, (n, last) in batch.items():
            kept = self.kept[muscle]
            kept[0] += n
            kept[1] = last if kept[1] is None else max(kept[1], last)

    def _send_samples(self, rec, muscle: str, ans: np.ndarray, rows: np.ndarray) -> None:
        rr = self._rr
        if len(ans):
            times = [rr.TimeColumn(TIMELINE, timestamp=ans[:, 0])]
            self._columns(rec, f'{SERIES}/status/{muscle}', indexes=times,
                          columns=rr.Scalars.columns(scalars=ans[:, 1]))
            self._columns(rec, f'{SERIES}/in_contact/{muscle}', indexes=times,
                          columns=rr.Scalars.columns(scalars=ans[:, 2]))
        if len(rows):
            times = [rr.TimeColumn(TIMELINE, timestamp=rows[:, 0])]
            for k, name in enumerate(self.fields, start=1):
                self._columns(rec, f'{SERIES}/{name}/{muscle}', indexes=times,
                              columns=rr.Scalars.columns(scalars=rows[:, k]))
            self._current_point(rec, muscle, rows)

    def _columns(self, rec, path: str, indexes, columns) -> None:
        """Send one entity's chunk; pause ``pace_s`` once PACE_WORK_S passed (module docstring)."""
        rec.send_columns(path, indexes=indexes, columns=columns)
        if self.pace_s > 0.0 and time.monotonic() - self._worked_from >= PACE_WORK_S:
            time.sleep(self.pace_s)
            self._worked_from = time.monotonic()

    def _log_event(self, rec, muscle: str, stamp: float, status: int, message: str) -> None:
        rr = self._rr
        rec.set_time(TIMELINE, timestamp=stamp)
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        text = f'{muscle}: {name}' + (f': {message}' if message else '')
        level = rr.TextLogLevel.INFO if status == 0 else rr.TextLogLevel.WARN
        rec.log(f'{EVENTS}/{muscle}', rr.TextLog(text, level=level))

    def _current_point(self, rec, muscle: str, rows: np.ndarray) -> None:
        rr = self._rr
        try:
            k_theta = 1 + self.fields.index('joint_position')
            k_r = 1 + self.fields.index('moment_arm')
            k_loa = 1 + self.fields.index('line_of_action_moment_arm')
        except ValueError:
            return
        slot = np.floor(rows[:, 0] * CURRENT_POINT_RATE_HZ)
        keep = np.ones(len(rows), dtype=bool)
        keep[1:] = slot[1:] != slot[:-1]
        sel = rows[keep]
        times = [rr.TimeColumn(TIMELINE, timestamp=sel[:, 0])]
        zero = np.zeros(len(sel))
        for key, k in (('moment_arm', k_r), ('line_of_action', k_loa)):
            pts = np.stack([sel[:, k_theta], sel[:, k], zero], axis=1)
            self._columns(rec, f'{CURVES}/{muscle}/current/{key}', indexes=times,
                          columns=rr.Points3D.columns(positions=pts))

    def _send_contours(self, rec, muscle: str, items) -> None:
        rr = self._rr
        stamps = np.array([it[0] for it in items], dtype=float)
        outlines, centres, humeri, insertions = [], [], [], []
        for _, n, data, joint, ins in items:
            c = np.frombuffer(data, dtype='<f8').reshape(3, n, 3)
            outlines.append(np.vstack([c[1], c[2][::-1], c[1][:1]]))
            centres.append(c[0])
            humeri.append([joint, ins])
            insertions.append(ins)
        times = [rr.TimeColumn(TIMELINE, timestamp=stamps)]
        base = f'{SHOULDER}/{muscle}'
        if self.muscles[muscle].get('spatial'):
            self._send_band(rec, base, times, items)
        self._columns(rec, f'{base}/outline', indexes=times,
                      columns=rr.LineStrips3D.columns(strips=outlines))
        self._columns(rec, f'{base}/centerline', indexes=times,
                      columns=rr.LineStrips3D.columns(strips=centres))
        self._columns(rec, f'{base}/humerus', indexes=times,
                      columns=rr.LineStrips3D.columns(strips=humeri))
        self._columns(rec, f'{base}/insertion', indexes=times,
                      columns=rr.Points3D.columns(positions=np.array(insertions)))

    def _send_band(self, rec, base: str, times, items) -> None:
        """Log the strand as a band: two triangles per step between outer and inner boundary."""
        rr = self._rr
        verts, tris = [], []
        for _, n, data, _, _ in items:
            c = np.frombuffer(data, dtype='<f8').reshape(3, n, 3)
            verts.append(np.concatenate([c[1], c[2]]))  # outer 0..n-1, inner n..2n-1
            k = np.arange(n - 1, dtype=np.uint32)
            tris.append(np.concatenate([np.stack([k, k + 1, k + n], axis=1),
                                        np.stack([k + 1, k + 1 + n, k + n], axis=1)]))
        columns = [
            *rr.Mesh3D.columns(vertex_positions=np.concatenate(verts)).partition(
                [len(v) for v in verts]),
            *rr.Mesh3D.columns(triangle_indices=np.concatenate(tris)).partition(
                [len(t) for t in tris]),
        ]
        self._columns(rec, f'{base}/band', indexes=times, columns=columns)

    def close(self) -> None:
        if self.rec is not None:
            self.flush_file(roll=False)
        if self.rec is not None:
            self._close_file()
        if self.live is not None:
            try:
                self.live.flush(timeout_sec=FLUSH_TIMEOUT_S)
            except RuntimeError as exc:  # the viewer went away; the file is complete
                print(f'rerun_writer: {exc}', file=sys.stderr)
            self.live.disconnect()
            self.live = None


def write_error(path: str) -> str:
    """
    Return why ``path`` cannot take more bytes (e.g. 'No space left on device'), or ''.

    Rerun's file thread reports only that it stopped; one byte appended here gets the
    system's own reason (the caller cuts the file back afterwards).
    """
    try:
        with open(path, 'ab', buffering=0) as fh:
            fh.write(b'\0')
    except OSError as exc:
        return exc.strerror or str(exc)
    return ''


def _strips(x: np.ndarray, y: np.ndarray) -> list:
    """Line strips of the finite runs of y(x), at z = 0."""
    ok = np.isfinite(y)
    strips, start = [], None
    for k in range(len(x) + 1):
        if k < len(x) and ok[k]:
            start = k if start is None else start
            continue
        if start is not None and k - start >= 2:
            strips.append(np.stack([x[start:k], y[start:k], np.zeros(k - start)], axis=1))
        start = None
    return strips


def _nice_step(top: float) -> float:
    """Choose a 1-2-5 tick step giving 3 to 7 ticks below ``top``."""
    raw = top / 4.0
    mag = 10.0 ** np.floor(np.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if raw <= m * mag:
            return float(m * mag)
    return float(10.0 * mag)


#: Rerun's log filter for the writer unless RUST_LOG is set: its file sink warns of every
#: file written without a footer, which is how this writer bounds a crash's loss
#: (``docs/performance.md``; ``recover`` writes a copy with one).
RUST_LOG = 'warn,re_log_encoding::rrd::file_sink=error'


def main() -> int:
    os.environ.setdefault('RUST_LOG', RUST_LOG)  # read by rerun when it is first imported
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # past a file-size limit: a failed write
    src = sys.stdin.buffer
    try:
        head = pickle.load(src)
        writer = Writer(head)
        writer.start()
    except Exception as exc:  # noqa: BLE001 - reported to the node, which refuses to start
        print(f'error {exc}'.replace('\n', ' '), flush=True)
        return 1
    print(f'ok {writer.path}', flush=True)
    try:
        writer.start_live()
        while True:
            try:
                rec = pickle.load(src)
            except EOFError:
                break
            if rec[0] == 's':
                writer.samples(rec[1], rec[2], rec[3], rec[4])
            elif rec[0] == 'c':
                writer.contours(rec[1], rec[2])
            elif rec[0] == 'e':
                writer.emg(rec[1], rec[2])
            elif rec[0] == 'n':
                writer.counts(rec[1], rec[2], rec[3])
    finally:
        writer.close()
    if writer.abandoned is not None and writer.abandoned.is_alive():
        # Rerun's exit hooks would wait on that stream again: end without them
        sys.stdout.flush()
        os._exit(0)
    return 0


if __name__ == '__main__':
    sys.exit(main())

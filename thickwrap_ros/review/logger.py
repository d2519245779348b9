"""
Rerun review recording (.rrd), written by a separate process off the solve path.

API for the node::

    from thickwrap_ros.review.logger import FIELDS, RerunLogger

    log = RerunLogger(path, configs, curves=None, connect='', max_mb=1024.0,
                      flush_period=0.25, on_error=None, on_info=None, file_batch_s=0.25,
                      file_batch_bytes=131072, python='', pace_s=0.0)
    log.sample(muscle, t, status, in_contact, message, values)   # every answered sample
    log.samples(muscle, t, status, in_contact, messages, values) # many at once (offline)
    log.contour(muscle, t, contour, joint_centre, insertion)     # at the contour rate
    log.emg(muscle, t, raw, envelope, activation)                 # EMG samples (EMG-driven)
    log.counts(topic, t, {'received': n, ...})                    # an input's counters
    log.close()                                                   # the files are complete

- ``path``: the file to write (already resolved, see :mod:`thickwrap_ros.review.paths`); an
  existing file is never touched, the writer picks ``<stem>_1.rrd``, ... instead.
  ``log.path`` is the file actually written first, ``log.paths`` every file so far.
- ``configs``: the ``model_file.MuscleSpec`` of every muscle, in order;
  each gets its colour from ``colours.colour``.
- ``curves``: ``{muscle: characteristic.Curves}`` for the moment-arm-against-angle view;
  ``None`` computes them here (:func:`thickwrap_ros.model.characteristic.characteristic_curves`,
  a tracker sweep: about 30 ms per muscle once the solver is compiled); ``{}`` draws none.
- ``connect``: a gRPC URL of a running viewer, e.g. ``rerun+http://127.0.0.1:9876/proxy``,
  that receives the stream as well as the file; ``''`` is off.
- ``max_mb``: roll-over size [MB]; past it the recording goes on in ``<stem>_001.rrd``,
  ``<stem>_002.rrd``, ..., each complete with the static entities and the blueprint.
- ``flush_period`` [s]: how often this process hands the samples to the writer (and so
  the live viewer's delay); ``file_batch_s`` [s]: how often the writer writes them to the
  file (one chunk per entity), or sooner once ``file_batch_bytes`` of input are pending
  (0: by time alone, bigger chunks and a smaller file). They bound what a crash of the
  whole process group, or a write that fails, can lose (see
  :mod:`thickwrap_ros.review.writer`): this process sends its rows and contours in records
  of at most half ``file_batch_bytes``, so that a backlog (the flusher held up for
  seconds) still reaches the file in bounded batches.
- ``pace_s`` [s]: the writer's pause after about each millisecond of a batch's work, so
  that its work comes in slices between a live stream's samples (the node: ``LIVE_PACE_S``;
  0, the default, for an offline run, which waits for the writer at the end).
- ``python``: the interpreter that runs the writer ('' = this one), e.g. the venv of
  ``scripts/setup_rerun_venv.sh`` for a node whose numpy rerun-sdk does not accept; the
  writer needs only rerun-sdk, numpy and this package's ``recording`` module.
- ``on_error(text)``: called once if the writer dies (logging then stops quietly), and
  once if a write fails (a full disk: the file ends complete at its last whole batch, and
  the text says what it kept); ``on_info(text)``: called at each roll-over with the new
  file's name.
- ``sample``: ``t`` is the input JointState stamp [s]; ``status`` the ``MuscleState`` status
  code (0 OK, 1 OUT_OF_RANGE, 2 SOLVER_FAILED, 3 BAD_INPUT); ``in_contact`` a bool;
  ``message`` the status message ('' when OK); ``values`` a tuple of floats in the order of
  :data:`FIELDS` for an OK sample, ``None`` otherwise.
- ``contour``: the (3, n, 2) array of ``Model.contour`` (centerline, outer, inner boundary)
  [m], the joint centre J and the insertion I (x, y) [m]; for a 3-D muscle the (3, n, 3)
  array of ``Model3D.contour`` and J, I as (x, y, z).
- ``emg``: arrays of n EMG sample times [s] and the muscle's raw EMG [V], envelope [V]
  and activation there (``model.emg_input``), for a muscle that maps an EMG channel.
- ``counts``: the counters of an input topic (``model.input_counts``) at stamp ``t``.
- ``samples``: the same as n calls of ``sample``, given as columns: arrays of n stamps,
  status codes and contact flags, a sequence of n messages, and an (n, len(FIELDS)) array
  of values (the rows of samples that are not OK are not read). It saves an offline
  analysis the per-row Python.

``sample``, ``samples`` and ``contour`` only append one item to a deque (no array work on
the caller's thread). A flusher thread, every ``flush_period``, packs each muscle's rows
into float64 bytes and pipes them to :mod:`thickwrap_ros.review.writer`, a process of its
own (see there for the protocol and why).

Entities (timeline ``stamp``, the input stamps):

- ``series/<field>/<muscle>``: one scalar per OK sample for every name in :data:`FIELDS`;
  ``series/status/<muscle>`` and ``series/in_contact/<muscle>``: one per answered sample;
- ``events/<muscle>``: a ``TextLog`` at every status change, with the status message;
- ``inputs/<topic>/<counter>``: one scalar per ``counts`` call (the node: once a second
  and at shutdown), e.g. ``inputs/joint_states/lost``;
- ``shoulder/...`` (``LineStrips3D``, ``Points3D`` at z = 0, metres in the model frame, y up):
  ``bone``, ``joint`` (static), ``<muscle>/origin`` (static), ``<muscle>/outline``,
  ``centerline``, ``humerus`` (J -> I), ``insertion`` at the contour rate; in a 3-D model
  the points are where they are, ``bone`` is the surface's ``Mesh3D``
  (``solver.spatial.mesh``) and ``<muscle>/band`` the strand's ``Mesh3D`` between its outer
  and inner boundary, at the contour rate;
- ``emg/{raw, envelope, activation}/<muscle>``: one scalar per EMG sample of an
  EMG-driven muscle, at the sample's time, each in a view of its own;
- ``moment_arm_vs_angle/curves/<muscle>/{moment_arm, line_of_action, thin_string}``:
  static characteristic curves, x = angle [rad], y = moment arm [m], and
  ``.../current/{moment_arm, line_of_action}``, the current sample at 30 Hz.
"""

from __future__ import annotations

import collections
import math
import os
import pickle
import subprocess
import sys
import threading
from typing import NamedTuple, Sequence

import numpy as np

from .colours import colour
from .paths import DEFAULT_MAX_MB, max_bytes
from .threads import name_os_thread
from ..model import spatial_file
from ..solver.fields import NUMERIC_NAMES, numeric_values

#: Order of ``values`` in :meth:`RerunLogger.sample`: every float output field, in the order
#: of ``solver.fields`` (and of MuscleState.msg).
FIELDS = NUMERIC_NAMES
#: ``values_of(reading)``: the ``values`` tuple of a ``Reading``, in the order of ``FIELDS``.
values_of = numeric_values
OK = 0
#: Most bytes of rows (or contours) in one record to the writer without a byte bound.
BLOCK_BYTES = 1 << 24
#: How often [s] the samples go to the writer, and how often (or after how many bytes of
#: input) it writes them to the file.
FLUSH_PERIOD_S = 0.25
FILE_BATCH_S = 0.25
FILE_BATCH_BYTES = 128 * 1024
#: The node's ``pace_s``: a third of a 1 kHz sample period after each millisecond of the
#: writer's work (``writer.PACE_WORK_S``).
LIVE_PACE_S = 3e-4


class _Block(NamedTuple):
    """Columns of ``RerunLogger.samples``, queued in order with the single samples."""

    muscle: str
    t: np.ndarray
    status: np.ndarray
    in_contact: np.ndarray
    messages: Sequence[str]
    values: np.ndarray


def _xyz(p) -> tuple:
    """Return a point of two or three components as (x, y, z) floats (two mean z = 0)."""
    return tuple(float(v) for v in p) if len(p) == 3 else (float(p[0]), float(p[1]), 0.0)


def header(path: str, configs, curves: dict, connect: str, max_size: int,
           file_batch_s: float = FILE_BATCH_S,
           file_batch_bytes: int = FILE_BATCH_BYTES, pace_s: float = 0.0) -> dict:
    """Build the writer's first record: only Python built-ins, arrays as float64 bytes."""
    muscles = []
    for k, cfg in enumerate(configs):
        c = curves.get(cfg.name)
        if cfg.spatial:
            verts, tris, normals = spatial_file.bone_mesh(cfg)
            bone = {'bone': verts.tolist(), 'bone_triangles': tris.tolist(),
                    'bone_normals': normals.tolist()}
        else:
            bone = {'bone': [[float(x), float(y)] for x, y in cfg.surface.build().curve(181)]}
        muscles.append({
            'name': cfg.name,
            'colour': list(colour(k)),
            'origin': list(_xyz(cfg.origin)),
            'joint_centre': list(_xyz(cfg.joint.centre)),
            'joint_to_insertion': math.hypot(cfg.insertion_distance, cfg.insertion_offset),
            'spatial': bool(cfg.spatial),
            **bone,
            'bmax': float(cfg.profile.max_half_thickness()),
            'min_angle': float(cfg.joint.min_angle),
            'max_angle': float(cfg.joint.max_angle),
            'emg_channel': cfg.emg.emg_channel,
            'curves': None if c is None else {
                key: np.ascontiguousarray(getattr(c, key), dtype='<f8').tobytes()
                for key in ('theta', 'moment_arm', 'line_of_action', 'thin_string')
            },
        })
    return {
        'path': str(path),
        'connect': connect or '',
        'max_bytes': max_size,
        'file_batch_s': float(file_batch_s),
        'file_batch_bytes': int(file_batch_bytes),
        'pace_s': float(pace_s),
        'fields': list(FIELDS),
        'muscles': muscles,
    }


class RerunLogger:
    """
    Client of one writer process. ``close()`` flushes, and returns once the files are complete.

    Raises ``OSError`` when the writer cannot create the file, ``ValueError`` for a bad
    ``max_mb``.
    """

    def __init__(
        self,
        path: str,
        configs,
        curves: dict | None = None,
        connect: str = '',
        max_mb: float = DEFAULT_MAX_MB,
        flush_period: float = FLUSH_PERIOD_S,
        on_error=None,
        on_info=None,
        file_batch_s: float = FILE_BATCH_S,
        file_batch_bytes: int = FILE_BATCH_BYTES,
        python: str = '',
        pace_s: float = 0.0,
    ):
        configs = list(configs)
        if not configs:
            raise ValueError('RerunLogger needs at least one muscle config')
        size = max_bytes(max_mb)
        if curves is None:
            from ..model.characteristic import characteristic_curves

            curves = {cfg.name: characteristic_curves(cfg) for cfg in configs}
        self._on_error = on_error or (lambda text: print(text, file=sys.stderr))
        self._on_info = on_info or (lambda text: None)
        self._broken = False
        self._send_lock = threading.Lock()
        # the writer imports this very package, whichever sys.path entry it came from
        env = dict(os.environ)
        import thickwrap_ros

        root = os.path.dirname(os.path.dirname(os.path.abspath(thickwrap_ros.__file__)))
        env['PYTHONPATH'] = os.pathsep.join(
            p for p in (root, env.get('PYTHONPATH', '')) if p
        )
        self._proc = subprocess.Popen(
            [python or sys.executable, '-m', 'thickwrap_ros.review.writer'],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
        self.path = str(path)
        self._record_bytes = file_batch_bytes // 2 if file_batch_bytes > 0 else BLOCK_BYTES
        self._send(header(path, configs, curves, connect, size, file_batch_s, file_batch_bytes,
                          pace_s))
        answer = self._proc.stdout.readline().decode(errors='replace').strip()
        if not answer.startswith('ok '):
            self._proc.stdin.close()
            self._proc.wait(timeout=30)
            raise OSError(
                answer.removeprefix('error ')
                or f'Rerun writer exited with {self._proc.returncode}'
            )
        self.path = answer[3:]
        self.paths = [self.path]
        self._muscles = [cfg.name for cfg in configs]
        self._width = 1 + len(FIELDS)
        self._last_status = dict.fromkeys(self._muscles)
        self._samples: collections.deque = collections.deque()
        self._contours: collections.deque = collections.deque()
        self._emg: collections.deque = collections.deque()
        self._period = flush_period
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read, name='rerun-files', daemon=True)
        self._reader.start()
        self._thread = threading.Thread(target=self._run, name='rerun-flusher', daemon=True)
        self._thread.start()

    # -- called from the node's threads (one deque append each)
    def sample(self, muscle: str, t: float, status: int, in_contact: bool, message: str,
               values: tuple | None = None) -> None:
        """Record one answered sample; ``values`` in the order of ``FIELDS`` when OK."""
        self._samples.append((muscle, t, status, in_contact, message, values))

    def samples(self, muscle: str, t, status, in_contact, messages, values) -> None:
        """Record n answered samples at once, as columns (see the module docstring)."""
        t = np.asarray(t, dtype='<f8')
        n = len(t)
        if not (len(status) == len(in_contact) == len(messages) == len(values) == n):
            raise ValueError(f'samples: columns of different lengths for {muscle!r}')
        self._samples.append(_Block(
            muscle, t, np.asarray(status, dtype=np.int64),
            np.asarray(in_contact, dtype='<f8'), messages,
            np.asarray(values, dtype='<f8').reshape(n, len(FIELDS)),
        ))

    def contour(self, muscle: str, t: float, contour, joint_centre, insertion) -> None:
        """Record one contour, a (3, n, 2) array, with J and I, all in metres."""
        self._contours.append((muscle, t, contour, joint_centre, insertion))

    def emg(self, muscle: str, t, raw, envelope, activation) -> None:
        """Record n EMG samples of a muscle: times [s], raw [V], envelope [V], activation."""
        self._emg.append((muscle, np.column_stack([t, raw, envelope, activation])))

    def counts(self, topic: str, t: float, counts: dict) -> None:
        """Record an input topic's counters (name -> int) at stamp ``t`` [s]."""
        self._send(('n', topic, float(t), {str(k): int(v) for k, v in counts.items()}))

    @property
    def writer_pid(self) -> int:
        """Return the process id of the writer process."""
        return self._proc.pid

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10.0)
        self._flush()
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self._proc.kill()
        self._reader.join(timeout=5.0)

    # -- writer's announcements
    def _read(self) -> None:
        name_os_thread('rerun-files')
        for raw in self._proc.stdout:
            line = raw.decode(errors='replace').strip()
            if line.startswith('file '):
                self.paths.append(line[5:])
                self._on_info(f'Rerun recording continues in {line[5:]}')
            elif line.startswith('failed '):
                self._on_error(
                    f'Rerun recording stopped: writing {line[7:]}; the file is closed there '
                    'and samples are no longer recorded'
                )

    # -- flusher
    def _run(self) -> None:
        name_os_thread('rerun-flusher')
        while not self._stop.wait(self._period):
            self._flush()

    def _flush(self) -> None:
        n = len(self._samples)
        per = {m: ([], [], []) for m in self._muscles}
        nan_row = (float('nan'),) * len(FIELDS)
        for _ in range(n):
            item = self._samples.popleft()
            if type(item) is _Block:
                self._send_rows(per)  # the single samples before it, in order
                per = {m: ([], [], []) for m in self._muscles}
                self._send_block(item)
                continue
            muscle, t, status, contact, message, values = item
            lists = per.get(muscle)
            if lists is None:
                continue
            answered, ok_rows, events = lists
            answered.append((t, status, 1.0 if contact else 0.0))
            if status == OK:
                ok_rows.append((t, *(values if values is not None else nan_row)))
            if status != self._last_status[muscle]:
                self._last_status[muscle] = status
                events.append((float(t), int(status), str(message or '')))
        self._send_rows(per)
        self._flush_contours()
        self._flush_emg()

    def _flush_emg(self) -> None:
        per: dict = {}
        for _ in range(len(self._emg)):
            muscle, rows = self._emg.popleft()
            if muscle in self._last_status:
                per.setdefault(muscle, []).append(rows)
        for m, rows in per.items():
            data = np.concatenate(rows).astype('<f8')
            step = max(1, self._record_bytes // (8 * data.shape[1]))
            for lo in range(0, len(data), step):
                self._send(('e', m, data[lo:lo + step].tobytes()))

    def _send_rows(self, per: dict) -> None:
        for m, (answered, ok_rows, events) in per.items():
            if answered:
                self._send_samples(m, np.array(answered, dtype='<f8'),
                                   np.array(ok_rows, dtype='<f8').reshape(-1, self._width),
                                   events)

    def _send_samples(self, muscle: str, answered: np.ndarray, rows: np.ndarray,
                      events: list) -> None:
        """Send answered rows, their OK rows and events in records of ``_record_bytes``."""
        step = max(1, self._record_bytes // (8 * (3 + self._width)))
        ok_before = np.concatenate([[0], np.cumsum(answered[:, 1] == OK)])
        for lo in range(0, len(answered), step):
            hi = min(lo + step, len(answered))
            self._send(('s', muscle, answered[lo:hi].tobytes(),
                        rows[ok_before[lo]:ok_before[hi]].tobytes(), events if lo == 0 else []))

    def _send_block(self, b: _Block) -> None:
        """Send a ``samples`` block (its events found here) by ``_send_samples``."""
        if b.muscle not in self._last_status or not len(b.t):
            return
        ok = b.status == OK
        answered = np.column_stack([b.t, b.status, b.in_contact]).astype('<f8')
        rows = np.column_stack([b.t[ok], b.values[ok]]).astype('<f8')
        last = self._last_status[b.muscle]
        before = np.concatenate([[-1 if last is None else last], b.status[:-1]])
        events = [(float(b.t[k]), int(b.status[k]), str(b.messages[k] or ''))
                  for k in np.flatnonzero(b.status != before)]
        self._last_status[b.muscle] = int(b.status[-1])
        self._send_samples(b.muscle, answered, rows, events)

    def _flush_contours(self) -> None:
        n = len(self._contours)
        if not n:
            return
        cont = {m: [] for m in self._muscles}
        for _ in range(n):
            muscle, t, c, j, ins = self._contours.popleft()
            c = np.asarray(c, dtype='<f8')
            if muscle in cont and c.ndim == 3 and c.shape[0] == 3 and c.shape[2] in (2, 3):
                if c.shape[2] == 2:  # planar: z = 0
                    c = np.concatenate([c, np.zeros(c.shape[:2] + (1,))], axis=2)
                cont[muscle].append((float(t), int(c.shape[1]),
                                     np.ascontiguousarray(c, dtype='<f8').tobytes(),
                                     _xyz(j), _xyz(ins)))
        for m, items in cont.items():
            group, size = [], 0
            for item in items:
                group.append(item)
                size += len(item[2])
                if size >= self._record_bytes:
                    self._send(('c', m, group))
                    group, size = [], 0
            if group:
                self._send(('c', m, group))

    def _send(self, record) -> None:
        if self._broken:
            return
        with self._send_lock:
            try:
                pickle.dump(record, self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                self._proc.stdin.flush()
            except (BrokenPipeError, OSError, ValueError) as exc:
                self._broken = True
                self._on_error(
                    f'Rerun writer for {self.path!r} stopped ({exc}); logging disabled'
                )

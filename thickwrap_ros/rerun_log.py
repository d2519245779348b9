"""Rerun review recording (.rrd), written by a worker thread off the solve path.

Entities:
- ``shoulder/surface``, ``shoulder/origin``, ``shoulder/joint`` (static);
- ``shoulder/<muscle>/humerus``, ``.../centerline``, ``.../outer_boundary``,
  ``.../inner_boundary`` (the contour, at the contour rate);
- ``series/<muscle>/<quantity>`` for length, length_rate, moment_arm,
  line_of_action_moment_arm, strain, activation, activation_state, force, torque
  (every sample).

All series sit on the timeline ``stamp`` taken from the input JointState stamps.
Scalars are queued and sent in batches with ``send_columns``; one ``log`` per sample
would cost tens of microseconds on the caller's thread.
"""
from __future__ import annotations

import queue
import threading

import numpy as np

SERIES = ('length', 'length_rate', 'moment_arm', 'line_of_action_moment_arm', 'strain', 'activation',
          'activation_state', 'force', 'torque')
TIMELINE = 'stamp'
#: Scalars are sent when this many samples are queued, or at ``flush_period`` seconds.
BATCH = 200


class RerunLogger:
    """Queue-fed writer of one .rrd file. ``close()`` flushes and writes the footer."""

    def __init__(self, path: str, surface, origins: dict, joints: dict, flush_period: float = 0.2):
        import rerun as rr
        import rerun.blueprint as rrb

        self._rr = rr
        self.path = path
        self.rec = rr.RecordingStream('thickwrap')
        muscles = list(origins)
        blueprint = rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial2DView(origin='shoulder', name='shoulder plane'),
            rrb.Vertical(*[rrb.TimeSeriesView(origin=f'series/{m}', name=f'{m} series') for m in muscles]),
        ))
        self.rec.save(path, default_blueprint=blueprint)   # raises on an unwritable path
        t = np.linspace(0.0, 2.0 * np.pi, 181)
        outline = np.stack([surface.a1 * np.cos(t), surface.a2 * np.sin(t)], axis=1)
        self.rec.log('shoulder/surface', rr.LineStrips2D([outline], colors=[(200, 200, 200)]), static=True)
        self.rec.log('shoulder/origin', rr.Points2D(list(origins.values()), radii=0.002,
                                                    labels=[f'O {m}' for m in muscles]), static=True)
        self.rec.log('shoulder/joint', rr.Points2D(list(joints.values()), radii=0.002, labels=['J']),
                     static=True)
        self._q: queue.Queue = queue.Queue()
        self._flush_period = flush_period
        self._buf: dict[str, list] = {m: [] for m in muscles}
        self.rows_sent = 0
        self._thread = threading.Thread(target=self._run, name='rerun-writer', daemon=True)
        self._thread.start()

    # -- called from the node's callbacks (cheap: one queue put)
    def scalars(self, muscle: str, stamp: float, values: tuple) -> None:
        self._q.put(('s', muscle, stamp, values))

    def contour(self, muscle: str, stamp: float, contour: np.ndarray, joint, insertion) -> None:
        self._q.put(('c', muscle, stamp, (contour, joint, insertion)))

    def close(self) -> None:
        self._q.put(None)
        self._thread.join(timeout=10.0)
        self.rec.flush()
        self.rec.disconnect()

    # -- worker
    def _run(self) -> None:
        while True:
            try:
                item = self._q.get(timeout=self._flush_period)
            except queue.Empty:
                self._send_all()
                continue
            if item is None:
                self._send_all()
                return
            kind, muscle, stamp, data = item
            if kind == 's':
                buf = self._buf[muscle]
                buf.append((stamp,) + tuple(data))
                if len(buf) >= BATCH:
                    self._send(muscle)
            else:
                self._log_contour(muscle, stamp, *data)

    def _send_all(self) -> None:
        for m in self._buf:
            self._send(m)

    def _send(self, muscle: str) -> None:
        buf = self._buf[muscle]
        if not buf:
            return
        rr = self._rr
        arr = np.array(buf, dtype=float)
        self._buf[muscle] = []
        times = rr.TimeColumn(TIMELINE, timestamp=arr[:, 0])
        for k, name in enumerate(SERIES, start=1):
            self.rec.send_columns(f'series/{muscle}/{name}', indexes=[times],
                                  columns=rr.Scalars.columns(scalars=arr[:, k]))
        self.rows_sent += len(arr)

    def _log_contour(self, muscle, stamp, contour, joint, insertion) -> None:
        rr = self._rr
        self.rec.set_time(TIMELINE, timestamp=stamp)
        base = f'shoulder/{muscle}'
        self.rec.log(f'{base}/humerus', rr.LineStrips2D([[joint, insertion]], colors=[(120, 120, 255)]))
        self.rec.log(f'{base}/centerline', rr.LineStrips2D([contour[0]], colors=[(220, 60, 60)]))
        self.rec.log(f'{base}/outer_boundary', rr.LineStrips2D([contour[1]], colors=[(240, 150, 60)]))
        self.rec.log(f'{base}/inner_boundary', rr.LineStrips2D([contour[2]], colors=[(240, 150, 60)]))

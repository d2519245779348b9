"""
A synthetic abduction movement through the solver, in the form the review recording takes.

``abduction_samples`` runs the node's per-sample pipeline (``solver.channel.MuscleChannel``:
tracker, first-order activation, Hill force) over cosine abduction cycles and returns
what the node would hand to :class:`thickwrap_ros.review.logger.RerunLogger`: one ``sample``
tuple per input sample (values in the order of ``rerun_log.FIELDS``) and one contour per
contour period. ``feed`` plays them into a logger, optionally looped and in real time.

Used by the tests of the recording, the review screenshot (``scripts/screenshot_rrd.py``)
and the writer benchmark (``python -m thickwrap_ros bench --writer``). No ROS imports.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

from .logger import values_of


class Movement(NamedTuple):
    """A movement: ``samples`` for ``RerunLogger.sample``, ``contours`` for ``contour``."""

    samples: list  # (t, status, in_contact, message, values or None)
    contours: list  # (t, contour (3, n, 2), joint centre, insertion)
    duration: float  # [s], the time from the first sample to one period after the last


def abduction_samples(
    cfg,
    rate_hz: float = 1000.0,
    cycles: float = 2.0,
    frequency_hz: float = 0.5,
    top_deg: tuple = (80.0,),
    contour_rate_hz: float = 30.0,
    t0: float = 0.0,
) -> Movement:
    """
    Cosine abduction cycles 0 -> top -> 0 of one muscle; cycle k rises to ``top_deg[k % n]``.

    ``cycles`` may end mid-cycle (2.3 ends with the arm on its way up).

    The excitation is a smooth burst while the arm rises (0.05 at rest, up to 0.6). A top
    beyond ``cfg.max_angle`` gives OUT_OF_RANGE samples, as the node answers them.
    """
    channel = cfg.channel()
    period = 1.0 / frequency_hz
    n = int(round(cycles * period * rate_hz))
    dt = 1.0 / rate_hz
    w = 2.0 * math.pi * frequency_hz
    samples, contours = [], []
    next_contour = 0.0
    for k in range(n):
        tk = k * dt
        amp = math.radians(top_deg[int(tk // period) % len(top_deg)])
        theta = amp * (1.0 - math.cos(w * tk)) / 2.0
        theta_dot = amp * w * math.sin(w * tk) / 2.0
        phase = (tk % period) / period
        u = 0.05 + 0.55 * max(0.0, math.sin(2.0 * math.pi * phase)) ** 2
        r = channel.step(t0 + tk, theta, theta_dot, u)
        values = values_of(r) if r.ok else None
        samples.append((r.t, int(r.status), bool(r.in_contact), r.message, values))
        if r.ok and tk >= next_contour:
            next_contour += 1.0 / contour_rate_hz
            pose = r.sample.pose
            contours.append((r.t, channel.model.contour(pose), tuple(cfg.joint.centre),
                             tuple(pose.i)))
    return Movement(samples, contours, n * dt)


def feed(logger, muscle: str, movement: Movement, loops: int = 1, real_time: bool = False,
         rate_hz: float = 1000.0) -> int:
    """
    Play ``movement`` into ``logger`` ``loops`` times, stamps shifted on by its duration.

    In real time the samples are paced at their stamps (a sleep per millisecond batch).
    Returns the number of samples fed.
    """
    count = 0
    start = time.monotonic()
    t_first = movement.samples[0][0] if movement.samples else 0.0
    ci = 0
    for loop in range(loops):
        shift = loop * movement.duration
        ci = 0
        cont = movement.contours
        for t, status, contact, message, values in movement.samples:
            ts = t + shift
            if real_time:
                lag = (ts - t_first) - (time.monotonic() - start)
                if lag > 0.0:
                    time.sleep(lag)
            logger.sample(muscle, ts, status, contact, message, values)
            count += 1
            while ci < len(cont) and cont[ci][0] <= t:
                c = cont[ci]
                logger.contour(muscle, c[0] + shift, c[1], c[2], c[3])
                ci += 1
    return count

"""
sensor_msgs/JointState from little-endian CDR bytes, one message at a time or many at once.

The node reads its samples with a ``StreamDecoder`` (``ros.conversion.joint_state_of``: the
message's bytes as the middleware gives them, without building rclpy's message object),
and ``process`` reads a bag's with ``matching`` and ``columns`` (``offline.bag``).

A JointState's CDR layout is fixed while its names and array lengths repeat: every byte
but the stamp and the doubles is then the same from message to message. A bag's joint
topic is usually one driver's stream, so ``offline.bag.decode_joint_states`` takes each
run of messages of one length, finds the layout once (``layout``), checks the fixed bytes
of all of them against the first in one numpy comparison (``matching``), and reads the
stamps and the joint's position and velocity as columns of the bytes (``columns``).
Messages that differ from their group's first (other names, other lengths, another
encoding) are decoded one by one (``decode_one``), and what ``decode_one`` does not
take (big-endian CDR) is left to the caller.

Measured on a 600,000-message bag of one joint (``python -m thickwrap_ros bench
--read-only``): ``rosbags``' deserialiser, ``decode_one`` and the decode at once side by
side; ``docs/performance.md`` gives the figures.

CDR alignment offsets count from the end of the 4-byte encapsulation header; a sequence
of doubles is aligned to 8 only when it has an element (as ``rosbags`` writes and reads).
"""

from __future__ import annotations

from dataclasses import dataclass
import struct

import numpy as np

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
#: The stamp's bytes (sec int32, nanosec uint32) after the encapsulation header.
STAMP = slice(4, 12)


@dataclass(frozen=True)
class Layout:
    """Where a JointState's fields are in its bytes (offsets of the first double)."""

    names: tuple
    position: tuple  # (offset, count)
    velocity: tuple
    effort: tuple


def _u32(buf, p):
    if p + 4 > len(buf):
        raise ValueError('truncated JointState')
    return _U32.unpack_from(buf, p)[0]


def layout(buf: bytes) -> Layout | None:
    """
    Return the ``Layout`` of a little-endian CDR JointState, or None for another encoding.

    Raises ValueError when the bytes end inside the message.
    """
    if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
        return None
    p = 16 + _u32(buf, 12)  # frame_id: length (with its NUL), bytes
    p += -(p - 4) % 4
    count = _u32(buf, p)
    p += 4
    names = []
    for _ in range(count):
        p += -(p - 4) % 4
        n = _u32(buf, p)
        if p + 4 + n > len(buf):
            raise ValueError('truncated JointState')
        names.append(str(buf[p + 4:p + 3 + n], 'utf-8'))
        p += 4 + n
    arrays = []
    for _ in range(3):  # position, velocity, effort
        p += -(p - 4) % 4
        m = _u32(buf, p)
        p += 4
        if m:
            p += -(p - 4) % 8
        arrays.append((p, m))
        p += 8 * m
    if p > len(buf):
        raise ValueError('truncated JointState')
    return Layout(tuple(names), arrays[0], arrays[1], arrays[2])


def decode_one(buf: bytes):
    """
    Return (sec, nanosec, names, positions, velocities) of one little-endian CDR JointState.

    None for any other encoding (the caller then uses ``rosbags``).
    """
    lay = layout(buf)
    if lay is None:
        return None
    sec, nsec = _STAMP.unpack_from(buf, 4)
    arrays = [
        struct.unpack_from(f'<{m}d', buf, p) if m else () for p, m in (lay.position, lay.velocity)
    ]
    return sec, nsec, list(lay.names), arrays[0], arrays[1]


class StreamDecoder:
    """
    ``decode_one`` for a stream of messages: the layout of the last one is kept.

    A message of the same size whose fixed bytes (all but the stamp and the doubles, as in
    ``fixed_bytes``) equal the last one's has its layout: its stamp and arrays are read by one
    ``Struct`` at the same offsets, without walking the names again. Any other message is
    read by ``decode_one``, and its layout kept. The kept state is one tuple, replaced whole,
    so that threads may share a decoder.
    """

    def __init__(self):
        self._last = None  # (size, ((start, end, bytes), ...), Struct, names, counts)

    def __call__(self, buf: bytes):
        """Return what ``decode_one`` returns for ``buf``."""
        last = self._last
        if last is not None and len(buf) == last[0]:
            for a, b, ref in last[1]:
                if buf[a:b] != ref:
                    break
            else:
                values = last[2].unpack_from(buf)
                m = last[4]
                return (values[0], values[1], list(last[3]), values[2:2 + m],
                        values[2 + m:])
        lay = layout(buf)
        if lay is None:
            return None
        self._last = self._keep(buf, lay)
        return decode_one(buf)

    @staticmethod
    def _keep(buf: bytes, lay: Layout) -> tuple:
        """Return the fixed segments of ``buf`` and the Struct of its stamp and arrays."""
        (p0, m0), (p1, m1), (p2, m2) = lay.position, lay.velocity, lay.effort
        bounds = ((0, STAMP.start), (STAMP.stop, p0), (p0 + 8 * m0, p1), (p1 + 8 * m1, p2),
                  (p2 + 8 * m2, len(buf)))
        fixed = tuple((a, b, bytes(buf[a:b])) for a, b in bounds if b > a)
        fmt = (f'<{STAMP.start}xiI{p0 - STAMP.stop}x{m0}d{p1 - p0 - 8 * m0}x{m1}d')
        return len(buf), fixed, struct.Struct(fmt), lay.names, m0


def _column(rows: np.ndarray, start: int, dtype: str) -> np.ndarray:
    """One little-endian field of every row of a (n, size) byte array, as an (n,) array."""
    width = np.dtype(dtype).itemsize
    return np.ascontiguousarray(rows[:, start:start + width]).view(dtype)[:, 0]


def fixed_bytes(lay: Layout, size: int) -> np.ndarray:
    """Mask of the bytes that are the same in every message of this layout and size."""
    fixed = np.ones(size, dtype=bool)
    fixed[STAMP] = False
    for p, m in (lay.position, lay.velocity, lay.effort):
        fixed[p:p + 8 * m] = False
    return fixed


def matching(bufs: list, lay: Layout):
    """
    Return (rows, same) of messages of one size.

    ``rows``: their bytes as an (n, size) array; ``same``: which share the fixed bytes of
    the first, whose layout is ``lay``.
    """
    size = len(bufs[0])
    rows = np.frombuffer(b''.join(bufs), dtype=np.uint8).reshape(len(bufs), size)
    fixed = fixed_bytes(lay, size)
    return rows, (rows[:, fixed] == rows[0, fixed]).all(axis=1)


def columns(rows: np.ndarray, lay: Layout, k: int):
    """
    Return (sec, nanosec, position, velocity) of joint ``k`` in every row of ``matching``.

    Velocity is NaN where the message gives none or a non-finite one (as
    ``joint_input.joint_sample``).
    """
    sec = _column(rows, STAMP.start, '<i4').astype(np.int64)
    nsec = _column(rows, STAMP.start + 4, '<u4').astype(np.int64)
    position = _column(rows, lay.position[0] + 8 * k, '<f8').astype(float)
    if lay.velocity[1] == len(lay.names):
        velocity = _column(rows, lay.velocity[0] + 8 * k, '<f8').astype(float)
        velocity[~np.isfinite(velocity)] = np.nan
    else:
        velocity = np.full(len(rows), np.nan)
    return sec, nsec, position, velocity

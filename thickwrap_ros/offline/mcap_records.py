"""
The messages of a complete MCAP file, read record by record from its bytes.

The MCAP specification's record framing (opcode uint8, length uint64, then the content)
is walked over the summary section, whose Schema and Channel records name the topics,
then over the data section, whose Message
records (top level or inside Chunk records, which are decompressed with ``zstandard`` or
``lz4``, the ``mcap`` package's own dependencies) give (log time, data). Reading stops at
the Data End record. This is about twenty times faster than ``rosbags``' reader on a
recorder's file (``python -m thickwrap_ros bench --read-only``), which builds an object
per message.

Anything it does not expect (a file cut short, an unknown compression, a record that
runs past its end) raises ``Unreadable``: the caller then reads the file as before
(``bag.read_raw``: ``rosbags``, and the ``mcap`` stream reader for a damaged file), so a
damaged file is reported exactly as it was.
"""

from __future__ import annotations

import struct

import numpy as np

MAGIC = b'\x89MCAP0\r\n'
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 2, 3, 4, 5, 6, 15
_HEAD = struct.Struct('<BQ')  # opcode, content length
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_MESSAGE = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time
_CHUNK = struct.Struct('<QQQI')  # start, end, uncompressed size, uncompressed crc


class Unreadable(ValueError):
    """The file is not a complete MCAP file this reader takes (the caller reads it otherwise)."""


def _string(buf, p):
    n = _U32.unpack_from(buf, p)[0]
    return str(buf[p + 4:p + 4 + n], 'utf-8'), p + 4 + n


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame

        return lz4.frame.decompress(data)
    raise Unreadable(f'chunk compression {compression!r}')


class _Walk:
    """The walk over the records; ``topics`` and ``data`` fill as it goes."""

    def __init__(self):
        self.schemas: dict[int, str] = {}
        self.channels: dict[int, tuple[str, str]] = {}
        self.keep: dict[int, list] = {}  # channel id -> [(log_ns, data)] of wanted topics
        self.names = None

    def records(self, buf, p: int, end: int) -> bool:
        """Walk the records in buf[p:end]; True when a Data End record was met."""
        messages = self.keep
        head, message = _HEAD.unpack_from, _MESSAGE.unpack_from
        while p < end:
            if p + 9 > end:
                raise Unreadable('a record header runs past the end')
            op, n = head(buf, p)
            p += 9
            q = p + n
            if q > end:
                raise Unreadable('a record runs past the end')
            if op == OP_MESSAGE:
                cid, _, log, _ = message(buf, p)
                out = messages.get(cid)
                if out is not None:
                    out.append((log, buf[p + 22:q]))
            elif op == OP_CHUNK:
                self.chunk(buf, p, q)
            elif op == OP_CHANNEL:
                self.channel(buf, p)
            elif op == OP_SCHEMA:
                sid = _U16.unpack_from(buf, p)[0]
                self.schemas[sid] = _string(buf, p + 2)[0]
            elif op == OP_DATA_END:
                return True
            p = q
        return False

    def chunk(self, buf, p: int, q: int) -> None:
        _, _, size, _ = _CHUNK.unpack_from(buf, p)
        compression, p = _string(buf, p + 28)
        n = _U64.unpack_from(buf, p)[0]
        if p + 8 + n > q:
            raise Unreadable('a chunk runs past its record')
        inner = _decompress(compression, bytes(buf[p + 8:p + 8 + n]), size)
        if len(inner) != size:
            raise Unreadable('a chunk decompresses to another size than it says')
        if self.records(inner, 0, len(inner)):
            raise Unreadable('a Data End record inside a chunk')

    def channel(self, buf, p: int) -> None:
        cid, sid = struct.unpack_from('<HH', buf, p)
        topic, _ = _string(buf, p + 4)
        self.channels[cid] = (topic, self.schemas.get(sid, ''))
        if self.names is not None and topic in self.names:
            self.keep.setdefault(cid, [])


def read_messages(path: str, wanted):
    """
    Return (topics, data, messages) of a complete MCAP file.

    ``wanted(topics)`` is asked once, with the channels of the summary section, and names
    the topics to keep; ``data`` maps each of them to its [(log_ns, data)], in log-time
    order (ties in file order); ``messages``: how many were kept. Raises ``Unreadable``
    (module docstring).
    """
    with open(path, 'rb') as fh:
        buf = fh.read()
    footer = len(buf) - 8 - 29  # the Footer record: opcode, length 20, three fields
    if len(buf) < 8 + 29 + 8 or buf[:8] != MAGIC or buf[-8:] != MAGIC:
        raise Unreadable('no MCAP magic at both ends')
    op, n = _HEAD.unpack_from(buf, footer)
    if op != OP_FOOTER or n != 20:
        raise Unreadable('no Footer record')
    summary = _U64.unpack_from(buf, footer + 9)[0]
    if not 8 < summary <= footer:
        raise Unreadable('no summary section')
    walk = _Walk()
    walk.records(buf, summary, footer)
    topics = dict(walk.channels.values())
    walk.names = set(wanted(topics))
    walk.keep = {cid: [] for cid, (t, _) in walk.channels.items() if t in walk.names}
    if not walk.records(buf, 8, summary):
        raise Unreadable('no Data End record')
    data = {t: [] for t in walk.names}
    for cid, msgs in walk.keep.items():
        data[walk.channels[cid][0]].extend(msgs)
    for t, msgs in data.items():
        order = np.argsort(np.fromiter((m[0] for m in msgs), np.int64, len(msgs)), kind='stable')
        data[t] = [msgs[i] for i in order]
    return topics, data, sum(map(len, data.values()))

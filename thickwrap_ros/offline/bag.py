"""
Recordings in: rosbag2 bags (MCAP or SQLite 3), bare or damaged MCAP files, and CSV.

No ROS is needed to read: bags are read with ``rosbags`` (pure Python) and, where its
reader refuses a file, with the ``mcap`` package's stream reader, which needs no summary
section. The result is a :class:`Recording`: the driving joint's samples as arrays, the
excitation of every muscle at each sample, and what was found on the way.

Rules, the node's (``thickwrap_ros.ros.node``):

- a JointState is looked up with ``joint_input.joint_sample``; messages that do not name the
  joint are skipped (and counted), messages whose arrays do not match are kept with their
  error, which the channel answers as BAD_INPUT;
- the sample time is the header stamp; a zero stamp is replaced by the message's log time
  (the node uses the receive time);
- ``std_msgs/Float64`` has no header, so an excitation applies from its log time on: each
  sample takes the last excitation logged at or before its own log time (0 before any);
  non-finite values are ignored and the rest clamped to [0, 1], as the node does.

Damaged recordings:

- an MCAP file whose end is missing (a recorder that was killed): everything before the
  damage is read and ``Recording.damage`` tells where reading stopped;
- a bag folder without ``metadata.yaml``: its ``.mcap`` file is read the same way;
- a damaged SQLite 3 file: :class:`InputError` (the command exits 2);
- an empty ``.mcap`` file, or one that does not start with the MCAP magic bytes:
  :class:`InputError`.

A muscle whose excitation topic is missing, of another type or without a message runs
at zero excitation; ``Recording.excitation_missing`` names the topic and the reason (the
command warns, and ``summary.json`` says so).

EMG: when a muscle maps an EMG channel (``<m>.emg_channel``), the EMG topic (``emg_topic``,
``/emg`` by default: thickwrap_msgs/EMG, or with ``emg_convention`` joint_state CEINMS-RT's
sensor_msgs/JointState, at ``emg_rate_hz``) is read too, into ``Recording.emg``: the
messages as ``(stamp ns, rate, first index, channel names, samples)`` (a zero stamp
replaced by the log time). ``process`` runs them through the node's EMG input
(``model.emg_input.replay``); that muscle's excitation topic is then not used.

CSV (the format ``abduction_source`` replays): a header line naming the columns ``time``
[s], ``position`` [rad] and optionally ``velocity`` [rad/s] and ``excitation`` (0..1);
lines starting with ``#`` are comments; times strictly increase. An empty velocity cell
means "not given" (the channel estimates it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import os
import sqlite3
import time

import numpy as np

from . import mcap_records
from ..model import cdr

JOINT_STATE = 'sensor_msgs/msg/JointState'
FLOAT64 = 'std_msgs/msg/Float64'
EMG = 'thickwrap_msgs/msg/EMG'
#: thickwrap_msgs/EMG's fields (msg_defs/thickwrap_msgs/msg/EMG.msg; a test pins the two), so
#: that a bag's EMG is read without the interface package.
EMG_DEFINITION = """std_msgs/Header header
string[] channel_names
float64 sample_rate
uint64 first_sample
float64[] samples
"""
#: The first bytes of every MCAP file (the MCAP specification, "Magic"): 0x89, "MCAP", the
#: major version "0", CR, LF.
MCAP_MAGIC = mcap_records.MAGIC


class InputError(ValueError):
    """The input cannot be used as asked (the message says why; the command exits 2)."""


@dataclass
class Recording:
    """The driving joint's samples of one recording, as arrays (SI units)."""

    source: str  # path of what was read
    kind: str  # 'mcap', 'sqlite3', 'mcap-stream' (a damaged MCAP file) or 'csv'
    joint_topic: str | None
    topics: dict  # every topic found: name -> message type
    t: np.ndarray  # sample time the channel sees [s]
    stamp_ns: np.ndarray  # header stamp (log time where the stamp was zero) [ns]
    position: np.ndarray  # joint position [rad]
    velocity: np.ndarray  # joint velocity [rad/s]; NaN where not given
    excitation: dict  # muscle -> excitation at each sample (0..1)
    excitation_topics: dict  # muscle -> topic read ('' when none was found)
    # muscle -> (topic looked for, why none was read) for each muscle left at zero excitation
    excitation_missing: dict = field(default_factory=dict)
    # EMG messages (stamp ns, rate Hz, first index, channel names, samples), by stamp
    emg: list = field(default_factory=list)
    emg_topic: str = ''  # the topic they were read from ('' when none)
    # muscle -> the activation at each sample, for the muscles the EMG drives directly
    activation: dict = field(default_factory=dict)
    emg_events: list = field(default_factory=list)  # what the EMG input said (level, text)
    emg_blocks: dict = field(default_factory=dict)  # muscle -> emg_input.Block, for review
    errors: dict = field(default_factory=dict)  # sample index -> why its arrays mismatch
    skipped: int = 0  # JointState messages that do not name the joint
    zero_stamps: int = 0  # samples stamped with their log time
    damage: str = ''  # where reading stopped in a damaged file ('' when intact)
    messages: int = 0  # messages read
    read_seconds: float = 0.0

    def __len__(self) -> int:
        return len(self.t)


# ---------------------------------------------------------------------------- raw sources
@dataclass
class _Raw:
    kind: str
    topics: dict  # topic -> type
    data: dict  # topic -> list of (log_ns, raw CDR bytes), for the topics asked for
    damage: str = ''
    messages: int = 0


def typestore():
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg(EMG_DEFINITION, EMG))
    return ts


def _read_rosbags(path: str, wanted) -> _Raw:
    """Read a rosbag2 folder with ``rosbags`` (raises its ReaderError when it refuses it)."""
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        names = wanted(topics)
        conns = [c for c in reader.connections if c.topic in names]
        data = {t: [] for t in names}
        n = 0
        for conn, log_ns, raw in reader.messages(connections=conns):
            data[conn.topic].append((log_ns, raw))
            n += 1
    kind = 'mcap' if any(f.endswith('.mcap') for f in os.listdir(path)) else 'sqlite3'
    return _Raw(kind, topics, data, messages=n)


def _read_mcap_stream(path: str, wanted) -> _Raw:
    """
    Read an MCAP file record by record with the ``mcap`` stream reader.

    It needs no summary section, so a file cut off by a killed recorder is read up to the
    damage; ``damage`` then tells the byte offset, the messages read and the last log time.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Message, Schema
    from mcap.stream_reader import StreamReader

    check_mcap_magic(path)
    size = os.path.getsize(path)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    raw: dict[str, list] = {}
    n, last_log, damage, complete = 0, None, '', False
    with open(path, 'rb') as fh:
        where = 0
        try:
            for rec in StreamReader(fh).records:
                where = fh.tell()
                if isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is not None:
                        raw.setdefault(ch[0], []).append((rec.log_time, rec.data))
                    n += 1
                    last_log = rec.log_time
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ''))
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Footer):
                    complete = True
        except (McapError, EOFError, ValueError, OSError) as exc:
            where = max(where, 0)
            after = f', last log time {last_log * 1e-9:.9f} s' if last_log is not None else ''
            damage = (
                f'{os.path.basename(path)} is damaged near byte {where} of {size} '
                f'({type(exc).__name__}{": " if str(exc) else ""}{exc}); read {n} messages '
                f'before it{after}'
            )
    if not damage and not complete:
        damage = (
            f'{os.path.basename(path)} ends without a footer at byte {size}; read {n} messages'
        )
    topics = dict(channels.values())
    names = wanted(topics)
    data = {t: raw.get(t, []) for t in names}
    data_sorted = {t: sorted(v, key=lambda m: m[0]) for t, v in data.items()}
    return _Raw('mcap-stream', topics, data_sorted, damage, n)


def check_mcap_magic(path: str) -> None:
    """Raise InputError unless the file starts with the MCAP magic bytes (or is empty)."""
    size = os.path.getsize(path)
    if size == 0:
        raise InputError(f'{path}: the file is empty (0 bytes), not an MCAP recording')
    with open(path, 'rb') as fh:
        head = fh.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise InputError(
            f'{path}: not an MCAP file: its {size} bytes start with {head!r}, not with the '
            f'MCAP magic bytes {MCAP_MAGIC!r}'
        )


def _mcap_in(folder: str) -> str:
    files = sorted(f for f in os.listdir(folder) if f.endswith('.mcap'))
    if not files:
        found = ', '.join(sorted(os.listdir(folder))) or 'nothing'
        raise InputError(
            f'{folder}: a bag folder without metadata.yaml and without an .mcap file '
            f'(found: {found})'
        )
    if len(files) > 1:
        raise InputError(
            f'{folder}: no metadata.yaml and several .mcap files ({", ".join(files)}); '
            'pass one of them'
        )
    return os.path.join(folder, files[0])


def _read_mcap_records(path: str, wanted) -> _Raw | None:
    """Read a complete MCAP file with ``mcap_records``; None when it does not take the file."""
    try:
        topics, data, n = mcap_records.read_messages(path, wanted)
    except mcap_records.Unreadable:
        return None
    return _Raw('mcap', topics, data, messages=n)


def _one_mcap(folder: str) -> str | None:
    """Return the bag folder's .mcap file if it holds one and no SQLite 3 file, else None."""
    names = os.listdir(folder)
    mcaps = [f for f in names if f.endswith('.mcap')]
    if len(mcaps) != 1 or any(f.endswith('.db3') for f in names):
        return None
    return os.path.join(folder, mcaps[0])


def read_raw(path: str, wanted) -> _Raw:
    """
    Read the topics ``wanted(topics)`` asks for from a bag folder or an .mcap file.

    A complete MCAP file (alone, or the one file of a bag folder) is read with
    ``mcap_records``; the rest with ``rosbags`` (bag folders) and the ``mcap`` stream reader
    (bare or damaged MCAP files).
    """
    from rosbags.rosbag2 import ReaderError

    if not os.path.exists(path):
        raise InputError(f'{path}: no such file or folder')
    if os.path.isfile(path):
        if path.endswith('.mcap'):
            check_mcap_magic(path)
            return _read_mcap_records(path, wanted) or _read_mcap_stream(path, wanted)
        raise InputError(f'{path}: not a bag folder, an .mcap file or a .csv file')
    one = _one_mcap(path)
    if one is not None:
        check_mcap_magic(one)
        raw = _read_mcap_records(one, wanted)
        if raw is not None:
            return raw
    if not os.path.exists(os.path.join(path, 'metadata.yaml')):
        return _read_mcap_stream(_mcap_in(path), wanted)
    try:
        return _read_rosbags(path, wanted)
    except sqlite3.DatabaseError as exc:
        raise InputError(f'{path}: damaged SQLite 3 bag ({exc}); refused') from None
    except ReaderError as exc:
        mcaps = [f for f in os.listdir(path) if f.endswith('.mcap')]
        dbs = [f for f in os.listdir(path) if f.endswith('.db3')]
        if dbs and not mcaps:
            raise InputError(f'{path}: damaged SQLite 3 bag ({exc}); refused') from None
        if not mcaps:
            raise InputError(f'{path}: cannot read the bag ({exc})') from None
        return _read_mcap_stream(_mcap_in(path), wanted)


# ------------------------------------------------------------------------------- decoding
def _topics_text(topics: dict) -> str:
    return ', '.join(f'{t} ({ty})' for t, ty in sorted(topics.items())) or 'none'


def choose_joint_topic(topics: dict, joint_topic: str | None) -> str:
    """Return the JointState topic to read: the one asked for, or the only one."""
    if joint_topic:
        if joint_topic not in topics:
            raise InputError(
                f'no topic {joint_topic!r} in the recording; topics found: {_topics_text(topics)}'
            )
        if topics[joint_topic] != JOINT_STATE:
            raise InputError(f'{joint_topic} is a {topics[joint_topic]}, not a {JOINT_STATE}')
        return joint_topic
    js = sorted(t for t, ty in topics.items() if ty == JOINT_STATE)
    if not js:
        raise InputError(
            f'no {JOINT_STATE} topic in the recording; topics found: {_topics_text(topics)}'
        )
    if len(js) > 1:
        raise InputError(
            f'several {JOINT_STATE} topics: {", ".join(js)}; choose one with --joint-topic'
        )
    return js[0]


def excitation_at(log_ns: np.ndarray, samples: list, default: float = 0.0) -> np.ndarray:
    """
    Excitation at each log time: the last sample (log_ns, value) at or before it.

    Non-finite values are ignored and the others clamped to [0, 1] (the node's rule).
    """
    kept = [(t, min(1.0, max(0.0, float(u)))) for t, u in samples if math.isfinite(u)]
    if not kept:
        return np.full(len(log_ns), float(default))
    times = np.array([t for t, _ in kept], dtype=np.int64)
    vals = np.array([u for _, u in kept])
    k = np.searchsorted(times, log_ns, side='right') - 1
    return np.where(k >= 0, vals[np.maximum(k, 0)], float(default))


def _groups(sizes: np.ndarray):
    """Return the indices of the messages of each size, in their order."""
    order = np.argsort(sizes, kind='stable')
    cuts = np.flatnonzero(np.diff(sizes[order])) + 1
    return np.split(order, cuts)


def decode_joint_states(raw: list, joint_name: str, ts=None) -> dict:
    """
    Decode (log_ns, CDR bytes) JointState messages into the joint's sample arrays.

    Each message is read as ``joint_input.joint_sample`` reads it in the node. The messages
    of one layout are decoded at once (``cdr.matching``, ``cdr.columns``); the rest one
    by one (``cdr.decode_one``, and ``rosbags`` for what that does not read).
    """
    from ..model.joint_input import joint_sample

    n = len(raw)
    log = np.fromiter((m[0] for m in raw), np.int64, n)
    bufs = [m[1] for m in raw]
    keep = np.zeros(n, dtype=bool)
    stamp = np.full(n, -1, dtype=np.int64)
    pos = np.zeros(n)
    vel = np.full(n, math.nan)
    errors, names_seen, one = {}, set(), []

    def take(idx, sec, nsec, position, velocity):
        keep[idx] = True
        stamp[idx] = np.where((sec != 0) | (nsec != 0), sec * 1_000_000_000 + nsec, -1)
        pos[idx], vel[idx] = position, velocity

    for idx in _groups(np.fromiter(map(len, bufs), np.int64, n)) if n else ():
        try:
            lay = cdr.layout(bufs[idx[0]])
        except ValueError:
            lay = None
        if lay is None:
            one.extend(idx.tolist())
            continue
        rows, same = cdr.matching([bufs[i] for i in idx], lay)
        one.extend(idx[~same].tolist())
        idx, rows = idx[same], rows[same]
        js = joint_sample(lay.names, lay.position[1] * (0.0,), lay.velocity[1] * (0.0,),
                          joint_name)
        if js is None:
            names_seen.update(lay.names)
        elif js.error:
            sec, nsec, _, _ = cdr.columns(rows, lay, 0)
            take(idx, sec, nsec, 0.0, math.nan)
            errors.update(dict.fromkeys(idx.tolist(), js.error))
        else:
            take(idx, *cdr.columns(rows, lay, lay.names.index(joint_name)))
    deser = None
    for i in sorted(one):
        try:
            dec = cdr.decode_one(bufs[i])
        except ValueError:
            dec = None
        if dec is None:
            deser = deser or (ts or typestore()).deserialize_cdr
            msg = deser(bufs[i], JOINT_STATE)
            st = msg.header.stamp
            dec = (st.sec, st.nanosec, msg.name, msg.position, msg.velocity)
        sec, nsec, names, positions, velocities = dec
        js = joint_sample(names, positions, velocities, joint_name)
        if js is None:
            names_seen.update(names)
            continue
        if js.error:
            errors[i] = js.error
        take(i, np.int64(sec), np.int64(nsec), js.position,
             math.nan if js.velocity is None else js.velocity)
    kept = np.flatnonzero(keep)
    return {
        'stamp_ns': stamp[kept],
        'log_ns': log[kept],
        'position': pos[kept],
        'velocity': vel[kept],
        'errors': {int(np.searchsorted(kept, i)): e for i, e in sorted(errors.items())},
        'skipped': int(n - len(kept)),
        'names_seen': names_seen,
    }


@dataclass(frozen=True)
class EMGSource:
    """Where a bag's EMG is and how it reads (the node's emg_* settings)."""

    topic: str = '/emg'
    convention: str = 'emg'  # 'emg' (thickwrap_msgs/EMG) or 'joint_state'
    rate_hz: float = math.nan  # the joint_state convention's sample rate [Hz]

    @property
    def msgtype(self) -> str:
        return EMG if self.convention == 'emg' else JOINT_STATE


def decode_emg(raw: list, source: EMGSource, ts) -> list:
    """Decode (log_ns, CDR bytes) EMG messages into (stamp ns, rate, index, names, samples)."""
    out = []
    for log_ns, data in raw:
        msg = ts.deserialize_cdr(data, source.msgtype)
        st = msg.header.stamp
        ns = st.sec * 1_000_000_000 + st.nanosec if (st.sec or st.nanosec) else log_ns
        if source.convention == 'emg':
            out.append((ns, float(msg.sample_rate), int(msg.first_sample),
                        list(msg.channel_names), np.asarray(msg.samples, dtype=float)))
        else:
            out.append((ns, source.rate_hz, None, list(msg.name),
                        np.asarray(msg.position, dtype=float)))
    return out


def read_bag(
    path: str,
    joint_name: str,
    muscles,
    joint_topic: str | None = None,
    excitation_topics: dict | None = None,
    emg_muscles=(),
    emg_source: EMGSource = EMGSource(),
) -> Recording:
    """
    Read a bag folder or an .mcap file into a :class:`Recording`; InputError when unusable.

    ``emg_muscles``: the muscles that map an EMG channel; the EMG topic is read for them.
    """
    t0 = time.perf_counter()
    asked = dict(excitation_topics or {})
    exc_topics = {m: asked.get(m, f'/{m}/excitation') for m in muscles}
    emg_muscles = [m for m in muscles if m in set(emg_muscles)]
    chosen = {}

    def wanted(topics):
        joints = topics
        if emg_muscles and emg_source.convention == 'joint_state' and not joint_topic:
            joints = {k: v for k, v in topics.items() if k != emg_source.topic}
        chosen['joint'] = choose_joint_topic(joints, joint_topic)
        for m, t in asked.items():
            if t not in topics:
                raise InputError(
                    f'--excitation-topic {m}:{t}: no such topic; topics found: '
                    f'{_topics_text(topics)}'
                )
            if topics[t] != FLOAT64:
                raise InputError(f'--excitation-topic {m}:{t} is a {topics[t]}, not a {FLOAT64}')
        exc = {t for t in exc_topics.values() if topics.get(t) == FLOAT64}
        if emg_muscles and topics.get(emg_source.topic) == emg_source.msgtype:
            exc.add(emg_source.topic)
        return {chosen['joint'], *exc}

    raw = read_raw(path, wanted)
    joint = chosen['joint']
    ts = typestore()
    dec = decode_joint_states(raw.data[joint], joint_name, ts)
    if len(dec['position']) == 0:
        seen = ', '.join(sorted(dec['names_seen'])) or 'none'
        raise InputError(
            f'no JointState on {joint} names the joint {joint_name!r} (joints found: {seen}; '
            f'{dec["skipped"]} messages); topics found: {_topics_text(raw.topics)}'
        )
    zero = dec['stamp_ns'] < 0
    stamp_ns = np.where(zero, dec['log_ns'], dec['stamp_ns'])
    sec, nsec = stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
    # the node's time of a stamp: sec + 1e-9 nanosec (the same float operations)
    t = sec.astype(float) + 1e-9 * nsec.astype(float)
    excitation, used, missing = {}, {}, {}
    emg = []
    if emg_muscles:
        topic = emg_source.topic
        if topic in raw.data:
            emg = sorted(decode_emg(raw.data[topic], emg_source, ts), key=lambda m: m[0])
        why = (f'no topic {topic} in the recording' if topic not in raw.topics
               else f'{topic} is a {raw.topics[topic]}, not a {emg_source.msgtype}'
               if raw.topics[topic] != emg_source.msgtype
               else f'no message on {topic}' if not emg else '')
        for m in emg_muscles:
            exc_topics.pop(m)
            used[m] = topic if emg else ''
            excitation[m] = np.zeros(len(t))
            if why:
                missing[m] = (topic, f'{why} (its EMG)')
    for m, topic in exc_topics.items():
        samples = [
            (log_ns, float(ts.deserialize_cdr(data, FLOAT64).data))
            for log_ns, data in raw.data.get(topic, [])
        ]
        used[m] = topic if topic in raw.data else ''
        excitation[m] = excitation_at(dec['log_ns'], samples)
        if topic not in raw.topics:
            missing[m] = (topic, f'no topic {topic} in the recording')
        elif raw.topics[topic] != FLOAT64:
            missing[m] = (topic, f'{topic} is a {raw.topics[topic]}, not a {FLOAT64}')
        elif not samples:
            missing[m] = (topic, f'no message on {topic}')
    return Recording(
        source=path,
        kind=raw.kind,
        joint_topic=joint,
        topics=raw.topics,
        t=t,
        stamp_ns=stamp_ns,
        position=dec['position'],
        velocity=dec['velocity'],
        excitation=excitation,
        excitation_topics=used,
        excitation_missing=missing,
        emg=emg,
        emg_topic=emg_source.topic if emg else '',
        errors=dec['errors'],
        skipped=dec['skipped'],
        zero_stamps=int(zero.sum()),
        damage=raw.damage,
        messages=raw.messages,
        read_seconds=time.perf_counter() - t0,
    )


# ------------------------------------------------------------------------------------ CSV


def read_csv(path: str, muscles) -> Recording:
    """
    Read a CSV in the replay format (``thickwrap_ros.model.replay``) into a :class:`Recording`.

    Its excitation column drives every muscle (0 without one); without a velocity column
    the node's velocity estimate is used (the stamps are the file's times).
    """
    from ..model.replay import CsvError, load_csv

    t0 = time.perf_counter()
    try:
        track = load_csv(path)
    except CsvError as exc:
        raise InputError(str(exc)) from None
    t = np.asarray(track.time, dtype=float)
    vel = track.velocity if track.velocity is not None else np.full(len(t), math.nan)
    u = track.excitation
    exc = np.zeros(len(t)) if u is None else np.asarray(u, dtype=float)
    return Recording(
        source=path,
        kind='csv',
        joint_topic=None,
        topics={},
        t=t.copy(),
        stamp_ns=np.round(t * 1e9).astype(np.int64),
        position=np.asarray(track.position, dtype=float),
        velocity=np.asarray(vel, dtype=float),
        excitation={m: exc.copy() for m in muscles},
        excitation_topics={m: 'excitation column' if u is not None else '' for m in muscles},
        excitation_missing={} if u is not None else {
            m: ('excitation column', f'no excitation column in {os.path.basename(path)}')
            for m in muscles
        },
        messages=len(t),
        read_seconds=time.perf_counter() - t0,
    )


def read(
    path: str,
    joint_name: str,
    muscles,
    joint_topic: str | None = None,
    excitation_topics: dict | None = None,
    emg_muscles=(),
    emg_source: EMGSource = EMGSource(),
) -> Recording:
    """Read a bag folder, an .mcap file or a .csv file."""
    path = os.fspath(path)
    if os.path.isfile(path) and path.lower().endswith('.csv'):
        if joint_topic or excitation_topics:
            raise InputError('--joint-topic and --excitation-topic apply to bags, not to CSV')
        return read_csv(path, muscles)
    return read_bag(path, joint_name, muscles, joint_topic, excitation_topics, emg_muscles,
                    emg_source)


def replay_messages(path: str, topic: str = '') -> list:
    """
    Return the JointState messages of a bag's topic as (log offset [ns], stamp [ns], msg).

    ``msg`` is the ``rosbags`` message (fields name, position, velocity, effort); a zero
    stamp stays zero (``abduction_source`` replays them). Raises ``InputError`` when the
    topic cannot be read.
    """
    chosen = {}

    def wanted(topics):
        chosen['t'] = choose_joint_topic(topics, topic or None)
        return {chosen['t']}

    raw = read_raw(path, wanted)
    msgs = raw.data[chosen['t']]
    if not msgs:
        raise InputError(f'{path}: no messages on {chosen["t"]}')
    deser = typestore().deserialize_cdr
    first = msgs[0][0]
    out = []
    for log_ns, data in msgs:
        m = deser(data, JOINT_STATE)
        st = m.header.stamp
        out.append((log_ns - first, st.sec * 1_000_000_000 + st.nanosec, m))
    return out

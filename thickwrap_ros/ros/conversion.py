"""
Message conversion for the node: pure functions between ROS messages and the channel.

Nothing here touches DDS: ``to_state`` fills a ``thickwrap_msgs/MuscleState`` from a channel
``Reading``, field by field from ``solver.fields``, and ``to_contour`` and ``to_markers``
build the contour and the RViz scene. Every float written to a message is a finite
Python float (rclpy aborts the process on an int in a float64 field).

The two messages of every sample (a muscle's state, the joint torque) are published as
their serialized bytes (``StateBytes``, ``TorqueBytes``; rclpy's ``Publisher.publish``
takes bytes): filling a MuscleState field by field through rclpy's checked setters and
converting it for the middleware cost about 65 us a sample, packing its CDR bytes with one
``struct`` call a few (``python -m thickwrap_ros bench --pair-only``). Tests pin the bytes
to ``rclpy.serialization.serialize_message`` of the same message, in every alignment.
"""

from __future__ import annotations

import functools
import math
import operator
import struct
from typing import NamedTuple

from geometry_msgs.msg import Point
import numpy as np
from sensor_msgs.msg import JointState
from thickwrap_msgs.msg import MuscleContour, MuscleState
from visualization_msgs.msg import Marker, MarkerArray

from ..model import cdr
from ..review.colours import colour as rgb255
from ..solver.channel import Reading
from ..solver.fields import FIELDS


class Stamp(NamedTuple):
    """A header stamp as read from a message's bytes (builtin_interfaces/Time's fields)."""

    sec: int
    nanosec: int


class Header(NamedTuple):
    stamp: Stamp


class TakenJointState(NamedTuple):
    """The fields of a sensor_msgs/JointState the node reads, from its CDR bytes."""

    header: Header
    name: list
    position: tuple
    velocity: tuple


_DECODE = cdr.StreamDecoder()


def joint_state_of(data: bytes):
    """
    Return the JointState in ``data`` (serialized, as the middleware gives it).

    Little-endian CDR (what every rmw of Jazzy writes) is read by a ``model.cdr.StreamDecoder``
    (a driver's stream repeats its layout), a few microseconds where rclpy's message object
    costs tens; anything else by rclpy.
    """
    try:
        dec = _DECODE(data)
    except ValueError:
        dec = None
    if dec is None:
        from rclpy.serialization import deserialize_message

        return deserialize_message(data, JointState)
    sec, nanosec, names, position, velocity = dec
    return TakenJointState(Header(Stamp(sec, nanosec)), names, position, velocity)


#: The output fields (``solver.fields``) and the Reading attributes behind them.
STATE_FIELDS = tuple(f.name for f in FIELDS)
STATE_READING = tuple(f.reading for f in FIELDS)


def to_state(reading: Reading, stamp, frame_id: str, name: str, out: MuscleState = None):
    """Fill ``out`` (or a new MuscleState) from a reading, field by field; return it."""
    out = MuscleState() if out is None else out
    out.header.stamp = stamp
    out.header.frame_id = frame_id
    out.name = name
    for f, value in zip(STATE_FIELDS, (getattr(reading, a) for a in STATE_READING)):
        setattr(out, f, value)
    return out


def to_joint_torque(readings, stamp, frame_id: str, joint_name: str,
                    out: JointState = None) -> JointState:
    """Fill ``out`` (or a new JointState) with the joint, effort = sum of the torques [N m]."""
    msg = JointState() if out is None else out
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    effort = math.fsum(r.torque for r in readings)
    if len(msg.name) == 1 and msg.name[0] == joint_name and len(msg.effort) == 1:
        # a reused message: its one-entry arrays are written in place
        msg.position[0], msg.velocity[0], msg.effort[0] = (
            readings[0].theta, readings[0].theta_dot, effort
        )
        return msg
    msg.name = [joint_name]
    msg.position = [readings[0].theta]
    msg.velocity = [readings[0].theta_dot]
    msg.effort = [effort]
    return msg


#: The 4-byte encapsulation header of little-endian CDR (what rmw serializes to).
CDR_LE = b'\x00\x01\x00\x00'
_STAMP = struct.Struct('<iI')
_U32 = struct.Struct('<I')
_CODES = {'float64': (8, 'd'), 'bool': (1, '?'), 'uint8': (1, 'B')}


def cdr_string(text: str, offset: int) -> bytes:
    """Return the CDR bytes of a string at ``offset``: padding, length, bytes, NUL."""
    data = text.encode('utf-8') + b'\0'
    return b'\0' * (-offset % 4) + _U32.pack(len(data)) + data


def _fields_struct(kinds, offset: int) -> tuple[struct.Struct, int]:
    """Return a Struct of primitive fields from ``offset`` (CDR padding), and its end."""
    fmt = '<'
    for kind in kinds:
        size, code = _CODES[kind]
        pad = -offset % size
        fmt += 'x' * pad + code
        offset += pad + size
    return struct.Struct(fmt), offset


class StateBytes:
    """
    Serialize one muscle's MuscleState from a Reading (the fields of ``solver.fields``).

    The header's frame_id and the name are fixed per instance: they and their padding are
    packed once; per sample one Struct packs the stamp's neighbours, the primitive fields,
    and the status message follows (the message's last field).
    """

    def __init__(self, frame_id: str, name: str):
        frame = cdr_string(frame_id, 8)  # after the stamp
        self._strings = frame + cdr_string(name, 8 + len(frame))
        self._body, self._message_at = _fields_struct(
            (f.kind for f in FIELDS[:-1]), 8 + len(self._strings)
        )
        self._values = operator.attrgetter(*(f.reading for f in FIELDS[:-1]))
        self._no_message = cdr_string('', self._message_at)  # an OK sample's

    def pack(self, reading: Reading, stamp) -> bytes:
        """Return the serialized MuscleState of ``reading`` at ``stamp`` (sec, nanosec)."""
        message = reading.message
        return b''.join((
            CDR_LE, _STAMP.pack(stamp.sec, stamp.nanosec), self._strings,
            self._body.pack(*self._values(reading)),
            cdr_string(message, self._message_at) if message else self._no_message,
        ))


class TorqueBytes:
    """
    Serialize the joint-torque JointState of ``to_joint_torque``.

    The one joint, its position, velocity and effort = the sum of the muscles' torques [N m].
    """

    def __init__(self, frame_id: str, joint_name: str):
        frame = cdr_string(frame_id, 8)
        off = 8 + len(frame)
        count = b'\0' * (-off % 4) + _U32.pack(1)  # the names: one
        head = frame + count + cdr_string(joint_name, off + len(count))
        off = 8 + len(head)
        pad = -off % 4
        # position, velocity, effort: a length of 1 each (aligned to 4), then the double (to 8)
        fmt, off = '<' + 'x' * pad, off + pad
        for _ in range(3):
            fmt += 'I'
            off += 4
            fmt += 'x' * (-off % 8) + 'd'
            off += -off % 8 + 8
        self._head, self._arrays = head, struct.Struct(fmt)

    def pack(self, readings, stamp) -> bytes:
        """Return the serialized JointState of the readings (the first gives the joint's state)."""
        effort = math.fsum(r.torque for r in readings)
        r = readings[0]
        return b''.join((
            CDR_LE, _STAMP.pack(stamp.sec, stamp.nanosec), self._head,
            self._arrays.pack(1, r.theta, 1, r.theta_dot, 1, effort),
        ))


@functools.lru_cache(maxsize=256)
def state_bytes(frame_id: str, name: str) -> StateBytes:
    """Return the ``StateBytes`` of a frame and a muscle (made once; both may change)."""
    return StateBytes(frame_id, name)


@functools.lru_cache(maxsize=64)
def torque_bytes(frame_id: str, joint_name: str) -> TorqueBytes:
    """Return the ``TorqueBytes`` of a frame and a joint (made once)."""
    return TorqueBytes(frame_id, joint_name)


def points(xy) -> list:
    """Return geometry_msgs/Point for points of two (z = 0) or three components [m]."""
    xy = xy.tolist() if hasattr(xy, 'tolist') else [tuple(map(float, p)) for p in xy]
    return [Point(x=p[0], y=p[1], z=p[2]) if len(p) == 3 else Point(x=p[0], y=p[1])
            for p in xy]


def to_contour(stamp, frame_id: str, name: str, contour) -> MuscleContour:
    """Build a MuscleContour from a (3, n, 2) or (3, n, 3) contour (centerline, outer, inner)."""
    msg = MuscleContour()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp.sec, stamp.nanosec
    msg.header.frame_id = frame_id
    msg.name = name
    msg.centerline, msg.outer_boundary, msg.inner_boundary = (points(c) for c in contour)
    return msg


def bone_triangles(vertices, triangles) -> list:
    """Return a mesh's triangles as the Points of a TRIANGLE_LIST marker (three per face)."""
    return points(np.asarray(vertices)[np.asarray(triangles)].reshape(-1, 3))


#: Line width of the outlines and the humerus, and the text height [m].
LINE_WIDTH = 0.002
TEXT_HEIGHT = 0.01


def colour(index: int) -> tuple:
    """Return the RGB colour, 0..1, of the muscle at position ``index``, as in Rerun."""
    return tuple(c / 255.0 for c in rgb255(index))


def _marker(header, ns: str, marker_id: int, kind: int, rgb, points=()) -> Marker:
    mk = Marker()
    mk.header = header
    mk.ns = ns
    mk.id = marker_id
    mk.type = kind
    mk.action = Marker.ADD
    mk.pose.orientation.w = 1.0
    mk.scale.x = LINE_WIDTH
    mk.color.r, mk.color.g, mk.color.b = (float(c) for c in rgb)
    mk.color.a = 1.0
    mk.points = list(points)
    return mk


def to_markers(header, bone_outline, muscles, bone_kind: int = Marker.LINE_STRIP) -> MarkerArray:
    """
    Build the node's RViz scene: the bone, and per muscle its outline, humerus and lever.

    ``bone_outline`` is an (n, 2) closed curve [m] (or its ``points``, built once by the
    caller), or with ``bone_kind`` TRIANGLE_LIST a 3-D surface's triangles, three points
    each (``bone_triangles``); ``muscles`` is a sequence of
    ``(index, contour_msg, joint_centre, insertion, moment_arm)``. Every marker has a stable
    ``ns`` and ``id``: ``bone``/0; ``humerus``/index (J -> I); ``<muscle>``/0 the closed
    outline in the muscle's colour and ``<muscle>``/1 a text with its moment arm at I.
    """
    arr = MarkerArray()
    bone = bone_outline if isinstance(bone_outline, list) else points(bone_outline)
    mk = _marker(header, 'bone', 0, bone_kind, (0.85, 0.82, 0.75), bone)
    if bone_kind == Marker.TRIANGLE_LIST:
        mk.scale.x = mk.scale.y = mk.scale.z = 1.0  # the points are the triangles' corners
    arr.markers.append(mk)
    for index, contour, j, i, moment_arm in muscles:
        rgb = colour(index)
        arr.markers.append(
            _marker(header, 'humerus', index, Marker.LINE_STRIP, (0.6, 0.6, 0.6),
                    points((j, i)))
        )
        outer, inner = list(contour.outer_boundary), list(contour.inner_boundary)
        arr.markers.append(
            _marker(header, contour.name, 0, Marker.LINE_STRIP, rgb,
                    outer + inner[::-1] + outer[:1])
        )
        text = _marker(header, contour.name, 1, Marker.TEXT_VIEW_FACING, rgb)
        text.scale.z = TEXT_HEIGHT
        text.pose.position.x, text.pose.position.y = float(i[0]), float(i[1])
        text.pose.position.z = float(i[2]) if len(i) == 3 else 0.0
        text.text = f'{contour.name}: moment arm {100.0 * moment_arm:.2f} cm'
        arr.markers.append(text)
    return arr

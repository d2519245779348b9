"""
Message conversion for the node: pure functions between ROS messages and the channel.

Nothing here touches DDS: ``to_state`` fills a ``thickwrap_msgs/MuscleState`` from a channel
``Reading``, field by field from ``solver.fields``, and ``to_contour`` and ``to_markers``
build the contour and the RViz scene. Every float written to a message is a finite
Python float (rclpy aborts the process on an int in a float64 field).
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from thickwrap_msgs.msg import MuscleContour, MuscleState
from visualization_msgs.msg import Marker, MarkerArray

from ..review.colours import colour as rgb255
from ..solver.channel import Reading
from ..solver.fields import FIELDS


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


def points(xy) -> list:
    """Return geometry_msgs/Point (z = 0) for an (n, 2) array of x, y [m]."""
    xy = xy.tolist() if hasattr(xy, 'tolist') else [(float(x), float(y)) for x, y in xy]
    return [Point(x=x, y=y) for x, y in xy]


def to_contour(stamp, frame_id: str, name: str, contour) -> MuscleContour:
    """Build a MuscleContour from a (3, n, 2) contour (centerline, outer, inner) [m]."""
    msg = MuscleContour()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = name
    msg.centerline, msg.outer_boundary, msg.inner_boundary = (points(c) for c in contour)
    return msg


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


def to_markers(header, bone_outline, muscles) -> MarkerArray:
    """
    Build the node's RViz scene: the bone, and per muscle its outline, humerus and lever.

    ``bone_outline`` is an (n, 2) closed curve [m] (or its ``points``, built once by the
    caller); ``muscles`` is a sequence of
    ``(index, contour_msg, joint_centre, insertion, moment_arm)``. Every marker has a stable
    ``ns`` and ``id``: ``bone``/0; ``humerus``/index (J -> I); ``<muscle>``/0 the closed
    outline in the muscle's colour and ``<muscle>``/1 a text with its moment arm at I.
    """
    arr = MarkerArray()
    bone = bone_outline if isinstance(bone_outline, list) else points(bone_outline)
    arr.markers.append(_marker(header, 'bone', 0, Marker.LINE_STRIP, (0.85, 0.82, 0.75), bone))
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
        text.text = f'{contour.name}: moment arm {100.0 * moment_arm:.2f} cm'
        arr.markers.append(text)
    return arr

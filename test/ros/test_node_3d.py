"""
The node with a 3-D model (config/shoulder_3d.yaml): the humeral head as a sphere.

Its states are the 3-D solver's (reference path), its contour is the strand in 3-D and lies
on the sphere where it wraps, the RViz bone is the sphere's mesh, joint_torque is the
muscle's torque, and the recording holds the bone and the strand as 3-D meshes.
"""

import os
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support import CONFIG
from thickwrap_msgs.msg import MuscleContour, MuscleState
from thickwrap_ros.model import spatial_file
from thickwrap_ros.model.presets import load_model
from thickwrap_ros.review.reader import read_rrd
from thickwrap_ros.ros.node import ThickWrapNode
from visualization_msgs.msg import Marker, MarkerArray

pytestmark = pytest.mark.dds  # starts a ROS node

SHOULDER_3D = os.path.join(CONFIG, 'shoulder_3d.yaml')
MUSCLE = 'middle_deltoid'
#: Samples: 0.1 s of stamp apart, across the joint's range, with the joint speed.
ANGLES = np.linspace(0.05, 2.0, 14)
SPEED = 0.6
#: Half a unit in the last place of a float32, relative.
F32 = 2.0 ** -24


def _rows(path: str, entity: str, column: str) -> list:
    """Every row of one component of an entity in a recording, in file order."""
    from rerun.chunk import RrdReader

    out = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path.lstrip('/') == entity:
            batch = chunk.to_record_batch()
            if column in batch.schema.names:
                out += batch.column(column).to_pylist()
    return out


def test_the_node_answers_draws_and_records_a_3d_model(tmp_path):
    spec = load_model(SHOULDER_3D).muscle(MUSCLE)
    assert spec.spatial
    rrd = str(tmp_path / 'three_d.rrd')
    rclpy.init(args=['--ros-args', '--params-file', SHOULDER_3D])
    node = ThickWrapNode(parameter_overrides=[Parameter('rrd_path', value=rrd)])
    peer = rclpy.create_node('thickwrap_3d_peer')
    ex = SingleThreadedExecutor()
    try:
        node.reader.start()
        ex.add_node(node)
        ex.add_node(peer)
        states, contours, markers, torques = [], [], [], []
        peer.create_subscription(MuscleState, f'/{MUSCLE}/state', states.append, 100)
        peer.create_subscription(MuscleContour, f'/{MUSCLE}/contour', contours.append, 100)
        peer.create_subscription(MarkerArray, '/markers', markers.append, 100)
        peer.create_subscription(JointState, '/joint_torque', torques.append, 100)
        js = peer.create_publisher(JointState, '/joint_states', 10)
        drive = peer.create_publisher(Float64, f'/{MUSCLE}/excitation', 10)

        def spin(pred, timeout):
            end = time.monotonic() + timeout
            while not pred() and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.02)
            return pred()

        assert spin(lambda: js.get_subscription_count() and drive.get_subscription_count()
                    and node.torque_pub.get_subscription_count()
                    and node.markers_pub.get_subscription_count(), 60.0)
        drive.publish(Float64(data=1.0))
        assert spin(lambda: node.muscles[MUSCLE].excitation == 1.0, 10.0)

        def sample(k):
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = 10 + k // 10, (k % 10) * 100_000_000
            m.name, m.position, m.velocity = ['shoulder_abduction'], [float(ANGLES[k])], [SPEED]
            return m

        for k in range(len(ANGLES)):
            n = len(states)
            js.publish(sample(k))
            assert spin(lambda: len(states) > n and len(torques) > n, 10.0), k
            # a contour of this sample before the next one
            assert spin(lambda: contours and contours[-1].header.stamp == states[-1].header.stamp,
                        10.0), k
        assert spin(lambda: len(markers) >= len(ANGLES), 10.0)
    finally:
        ex.shutdown()
        peer.destroy_node()
        node.reader.stop()
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()

    # the states: the 3-D solver's over the same samples, its compiled warm step as the
    # node's (integrator auto), and its reference path (scipy's DOP853 within 1e-9: the two
    # differ by up to 5e-11 in length and 2e-9 in moment arm at 115 degrees, the longest arc)
    fast, ref = spec.tracker('auto'), spec.tracker('reference')
    poses = []
    for k, out in enumerate(states):
        want, slow = fast.update(float(ANGLES[k]), SPEED), ref.update(float(ANGLES[k]), SPEED)
        poses.append(want.pose)
        assert out.status == MuscleState.OK, out.status_message
        for got, value in ((out.length, want.pose.length), (out.moment_arm, want.moment_arm),
                           (out.length_rate, want.length_rate)):
            assert got == pytest.approx(value, rel=1e-12)
        assert out.length == pytest.approx(slow.pose.length, rel=1e-9)
        assert out.moment_arm == pytest.approx(slow.moment_arm, rel=1e-8)
        assert out.in_contact == want.pose.in_contact
        assert torques[k].effort[0] == pytest.approx(out.torque, rel=1e-15)
    assert states[-1].torque > 0.0  # activated: the deltoid abducts
    assert all(s.in_contact for s in states)  # the strand wraps the head over this range

    # the contour: the strand in 3-D, on the sphere where it wraps and never inside it
    sphere = spatial_file.surface(spec.surface)
    model = spec.model()
    for k in (2, len(ANGLES) - 1):
        msg = next(c for c in contours if c.header.stamp == states[k].header.stamp)
        drawn = np.array([[[p.x, p.y, p.z] for p in getattr(msg, f)]
                          for f in ('centerline', 'outer_boundary', 'inner_boundary')])
        np.testing.assert_allclose(drawn, model.contour(poses[k]), rtol=0, atol=1e-9)
        assert np.ptp(drawn[0][:, 2]) > 1e-3  # out of the plane z = 0
        dist = np.array([sphere.closest(x)[0] for x in drawn[2]])
        assert dist.min() > -1e-9
        if states[k].in_contact:
            assert np.sum(np.abs(dist) < 1e-9) >= 10, np.sort(dist)[:12]

    # RViz: the bone is the sphere's mesh; the humerus and the text are in 3-D
    verts, tris, normals = spatial_file.bone_mesh(spec)
    scene = markers[-1].markers
    bone = next(mk for mk in scene if mk.ns == 'bone')
    assert bone.type == Marker.TRIANGLE_LIST and len(bone.points) == 3 * len(tris)
    corners = np.array([[p.x, p.y, p.z] for p in bone.points])
    np.testing.assert_allclose(corners, verts[tris].reshape(-1, 3), rtol=0, atol=1e-15)
    np.testing.assert_allclose([sphere.closest(x)[0] for x in corners], 0.0, atol=1e-15)
    humerus = next(mk for mk in scene if mk.ns == 'humerus')
    i_last = poses[-1].i
    assert [humerus.points[1].x, humerus.points[1].y, humerus.points[1].z] == pytest.approx(
        list(i_last), abs=1e-12)

    # the recording: a 3-D view, the bone as its mesh, the strand as a band of outer and
    # inner boundary
    assert read_rrd(rrd).views['shoulder in 3-D, y up [m]'][:2] == ('3D', 'shoulder')
    # (Rerun keeps positions as float32: equal to half a unit in the last place, F32)
    bone_rows = _rows(rrd, 'shoulder/bone', 'Mesh3D:vertex_positions')
    assert len(bone_rows) == 1
    np.testing.assert_allclose(np.array(bone_rows[0]), verts, rtol=F32, atol=1e-12)
    np.testing.assert_allclose(np.array(_rows(rrd, 'shoulder/bone', 'Mesh3D:vertex_normals')[0]),
                               normals, rtol=F32, atol=1e-12)
    bands = _rows(rrd, f'shoulder/{MUSCLE}/band', 'Mesh3D:vertex_positions')
    last = np.array(bands[-1])
    c = model.contour(poses[-1])
    np.testing.assert_allclose(last, np.concatenate([c[1], c[2]]), rtol=F32, atol=1e-12)
    tri = np.array(_rows(rrd, f'shoulder/{MUSCLE}/band', 'Mesh3D:triangle_indices')[-1])
    assert tri.shape == (2 * (c.shape[1] - 1), 3) and tri.max() == 2 * c.shape[1] - 1

"""
The node with its head as a measured outline.

The file it read, states as the solver's, the RViz bone as the fitted outline, and a
contour that lies on it where it wraps.
"""

import os
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from support import CONFIG
from thickwrap_msgs.msg import MuscleContour, MuscleState
from thickwrap_ros.model.presets import load_model
from thickwrap_ros.ros.node import bone_outline, ThickWrapNode
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.dds  # starts a ROS node

OUTLINE = os.path.join(CONFIG, 'shoulder_outline.yaml')


def test_node_reads_the_outline_file_and_answers_as_the_solver(capfd):
    rclpy.init(args=['--ros-args', '--params-file', OUTLINE])
    node = ThickWrapNode(parameter_overrides=[Parameter('rrd_path', value='')])
    try:
        log = capfd.readouterr().err
        csv = os.path.join(CONFIG, 'humeral_head_outline.csv')
        assert f'humeral_head: outline of 90 points from {csv}' in log, log
        node.reader.start()
        peer = rclpy.create_node('thickwrap_outline_peer')
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        ex.add_node(peer)
        got, contours, markers = [], [], []
        peer.create_subscription(MuscleState, '/middle_deltoid/state', got.append, 100)
        peer.create_subscription(MuscleContour, '/middle_deltoid/contour', contours.append, 10)
        peer.create_subscription(MarkerArray, '/markers', markers.append, 10)
        js = peer.create_publisher(JointState, '/joint_states', 10)
        m = JointState()
        m.header.stamp.sec = 3
        m.name, m.position, m.velocity = ['shoulder_abduction'], [0.7], [0.4]
        end = time.monotonic() + 60.0
        while not (got and contours and markers) and time.monotonic() < end:
            if not got:  # discovery: resend until answered
                js.publish(m)
            for _ in range(5):
                ex.spin_once(timeout_sec=0.02)
        assert got and contours and markers, (len(got), len(contours), len(markers))
        out = got[0]
        ref = load_model(OUTLINE).muscle('middle_deltoid').tracker().update(0.7, 0.4)
        assert out.status == MuscleState.OK, out.status_message
        assert out.length == pytest.approx(ref.pose.length, rel=1e-12)
        assert out.moment_arm == pytest.approx(ref.moment_arm, rel=1e-9)
        assert out.in_contact
        surface = load_model(OUTLINE).muscle('middle_deltoid').model().surface
        bone = next(mk for mk in markers[-1].markers if mk.ns == 'bone')
        drawn = np.array([(p.x, p.y) for p in bone.points])
        np.testing.assert_allclose(drawn, bone_outline(surface), rtol=0, atol=1e-12)
        # the inner boundary touches the outline where it wraps, and never enters it
        inner = [(p.x, p.y) for p in contours[-1].inner_boundary]
        dist = np.array([surface.closest(x, y)[0] for x, y in inner])
        assert dist.min() > -1e-9 and np.sum(np.abs(dist) < 1e-9) >= 3, np.sort(dist)[:5]
        ex.shutdown()
        peer.destroy_node()
    finally:
        node.reader.stop()
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()

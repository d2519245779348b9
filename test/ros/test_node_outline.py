"""The node with its head as a measured outline: the file it read, and states as the solver's."""

import os
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from support import CONFIG
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.model.presets import load_model
from thickwrap_ros.ros.node import ThickWrapNode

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
        got = []
        peer.create_subscription(MuscleState, '/middle_deltoid/state', got.append, 100)
        js = peer.create_publisher(JointState, '/joint_states', 10)
        m = JointState()
        m.header.stamp.sec = 3
        m.name, m.position, m.velocity = ['shoulder_abduction'], [0.7], [0.4]
        end = time.monotonic() + 30.0
        while not got and time.monotonic() < end:  # discovery: resend until answered
            js.publish(m)
            for _ in range(5):
                ex.spin_once(timeout_sec=0.02)
        assert got, 'no state from the node'
        out = got[0]
        ref = load_model(OUTLINE).muscle('middle_deltoid').tracker().update(0.7, 0.4)
        assert out.status == MuscleState.OK, out.status_message
        assert out.length == pytest.approx(ref.pose.length, rel=1e-12)
        assert out.moment_arm == pytest.approx(ref.moment_arm, rel=1e-9)
        assert out.in_contact
        ex.shutdown()
        peer.destroy_node()
    finally:
        node.reader.stop()
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()

"""
The relay of the node benchmark: the floor of a Python process between two topics.

``python -m thickwrap_ros.tools.bench.relay``: a one-entry wait set, a take loop, and the
republish of one pre-built MuscleState with the input's stamp copied; no executor, no
solve, no second thread. It prints ``relay ready`` once it subscribes.
"""

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import qos_profile_sensor_data, QoSProfile
from sensor_msgs.msg import JointState
from thickwrap_msgs.msg import MuscleState

from ...ros import init as ros_init
from ...solver.fields import NUMERIC_NAMES


def main() -> int:
    ros_init.init()
    node = rclpy.create_node('bench_relay')
    pub = node.create_publisher(MuscleState, '/deltoid/state', 100)
    sub = node.create_subscription(
        JointState, '/joint_states', lambda msg: None,
        QoSProfile(depth=1000, reliability=qos_profile_sensor_data.reliability))
    out = MuscleState()
    out.header.frame_id, out.name, out.status = 'shoulder', 'deltoid', MuscleState.OK
    for k, f in enumerate(NUMERIC_NAMES):  # every field filled, as the node fills them
        setattr(out, f, 0.1 * (k + 1))
    out.in_contact = True
    handle, publish, context = sub.handle, pub.publish, node.context
    wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)
    print('relay ready', flush=True)
    try:
        with handle:
            while context.ok():
                wait_set.clear_entities()
                wait_set.add_subscription(handle)
                wait_set.wait(50_000_000)
                while True:
                    got = handle.take_message(JointState, False)
                    if got is None:
                        break
                    out.header.stamp = got[0].header.stamp
                    publish(out)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

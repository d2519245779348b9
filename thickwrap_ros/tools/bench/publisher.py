"""
The publisher of the node benchmark.

``python -m thickwrap_ros.tools.bench.publisher RATE S [nominal]``

It waits for a subscriber, settles 1 s, then publishes the abduction cycle as JointState at
RATE Hz for S seconds, stamped at the wall time of each publish, paced by sleeping (the
machine has two cores for three processes), and prints how many it sent. With ``nominal``
each sample is stamped at its own time on the schedule, as a sensor's driver stamps it:
a publisher that a busy machine holds back then sends late samples with their true
stamps, not a burst of stamps a few microseconds apart (the node counts losses from the
stamps).
"""

import sys
import time

import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from .common import abduction


def main(argv=None) -> int:
    argv = argv or sys.argv[1:]
    rate, seconds = float(argv[0]), float(argv[1])
    nominal = argv[2:3] == ['nominal']
    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    pub = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    end = time.monotonic() + 20.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(1.0)
    th, vel = abduction(rate, seconds)
    t0, wall0 = time.perf_counter(), time.time_ns()
    for k in range(len(th)):
        wait = t0 + k / rate - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        m = JointState()
        ns = wall0 + round(1e9 * k / rate) if nominal else time.time_ns()
        m.header.stamp.sec, m.header.stamp.nanosec = ns // 10**9, ns % 10**9
        m.name = ['shoulder_abduction']
        m.position = [float(th[k])]
        m.velocity = [float(vel[k])]
        pub.publish(m)
    print(len(th), flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""
ROS 2 node ``abduction_source``: a JointState motion source for the shoulder.

Publishes ``joint_states`` (joint ``joint_name``) for a smooth abduction cycle

    theta(t) = min_angle + (max_angle - min_angle) (1 - cos(2 pi f t)) / 2

with its analytic velocity, at ``rate_hz``, and an excitation that follows the same cycle
on each of ``excitation_topics`` (default: the muscles of ``config/shoulder.yaml``). With
``csv_path`` set it replays a CSV by its time column instead (format:
``thickwrap_ros.model.replay``; rows stamped at their scheduled times, ``cycles`` loops, going on
forward in time). With ``bag`` set it replays the JointState topic ``topic`` (default: the
only one) of a rosbag2 recording (MCAP or SQLite 3, read with ``rosbags``; no ``ros2 bag``
needed) by its recorded timing:
each message is published when its log time, counted from the first, has passed, with its
recorded header stamp; with ``loop`` the recording starts again and its stamps go on
forward by one recording length (plus one sample interval) per pass, so a subscriber never
sees time go back. It stops after ``cycles`` cycles (0 runs until interrupted; for a bag, a
cycle is one pass). The cycle starts when ``joint_states`` has a subscriber, or after
``wait_for_subscriber_s`` (with ``require_subscriber``, it exits 1 instead). At its end, with
``require_subscriber``, it waits up to ``DRAIN_S`` for the awaited node to say in /diagnostics
that it received every sample, then logs how many JointState messages it published. With
``use_sim_time`` it warns while no ``/clock`` has arrived: its timer does not run until one
does. Topic names are relative, so the source follows its namespace.
Parameters: ``config.SOURCE_PARAMS``, defaults in
``config/abduction_source.yaml``.
"""

from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from . import init as ros_init, parameters
from ..model.presets import default_config_path, load_parameters
from ..model.replay import load_csv, Schedule
from ..model.schema import SOURCE_NAME, SOURCE_PARAMS
from ..model.spec import ConfigError

#: Wait after the awaited subscriber is matched before the first sample [s].
MATCH_SETTLE_S = 0.3
#: Longest wait at the end for the awaited node to report that it took the last sample [s]
#: (with require_subscriber; it reports in /diagnostics once a second). A best-effort
#: sample still in flight when the publisher goes can be lost (seen on a loaded machine).
DRAIN_S = 5.0
#: Period of the replay timer [s]: a message is published at the first tick after it is due.
BAG_TICK = 0.001
#: With use_sim_time, warn every this many seconds of wall time while no /clock has come [s].
NO_CLOCK_WARN_S = 5.0


class NoSubscriber(RuntimeError):
    """The awaited subscriber did not come within wait_for_subscriber_s (require_subscriber)."""


class AbductionSource(parameters.NamesUnknownParameters, Node):
    """JointState motion source: an abduction cycle, a CSV replay or a bag replay."""

    def __init__(self, **kwargs):
        super().__init__(SOURCE_NAME, **kwargs)
        defaults = load_parameters(default_config_path('abduction_source.yaml'), SOURCE_NAME)
        p = {n: parameters.declare(self, n, s, defaults.get(n)) for n, s in SOURCE_PARAMS.items()}
        for k in parameters.unknown_overrides(self):
            self.get_logger().warn(f'parameter {k} is not a parameter of {SOURCE_NAME}; ignored')
        for text in parameters.unmatched_params_files(sys.argv, self.get_fully_qualified_name()):
            self.get_logger().warn(text)
        if p['min_angle'] >= p['max_angle']:
            raise ConfigError(
                f'min_angle must be < max_angle ({p["min_angle"]} >= {p["max_angle"]})'
            )
        self.joint_name = p['joint_name']
        self.min_angle, self.max_angle = p['min_angle'], p['max_angle']
        self.frequency, self.rate, self.cycles = p['frequency_hz'], p['rate_hz'], p['cycles']
        self.csv_path = p['csv_path']
        self.wait_s = p['wait_for_subscriber_s']
        self.wait_for = p['wait_for']
        self.require_subscriber = p['require_subscriber']
        self.excitation_constant = p['excitation_constant']
        self.schedule = None
        if self.csv_path:
            try:
                self.schedule = Schedule(load_csv(self.csv_path), self.cycles)
            except (OSError, ValueError) as exc:  # CsvError is a ValueError
                raise ConfigError(f'csv_path: {exc}') from None
        self.replay, self.loop, self.passes, self.next = None, p['loop'], 0, 0
        if p['bag']:
            from ..offline.bag import InputError, replay_messages

            try:
                self.replay = replay_messages(p['bag'], p['topic'])
            except InputError as exc:
                raise ConfigError(f'bag: {exc}') from None
            span = self.replay[-1][0]
            step = span / (len(self.replay) - 1) if len(self.replay) > 1 else 1e7
            self.loop_ns = int(span + step)  # one recording plus one sample interval
        self.js_pub = self.create_publisher(JointState, 'joint_states', 100)
        self.confirmed = False  # the awaited node has said that it sees this publisher
        self.taken = -1  # JointState messages the awaited node has said it received
        if self.require_subscriber:
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.excitation_pubs = [
            self.create_publisher(Float64, topic, 10) for topic in p['excitation_topics'] if topic
        ]
        self.k = 0
        self.first_stamp = self.last_stamp = None
        self.t0 = None
        self.t_wait = None
        self.done = False
        timed = self.replay is not None or self.schedule is not None
        period = BAG_TICK if timed else 1.0 / self.rate
        self.timer = self.create_timer(period, self._tick)
        if self.get_parameter('use_sim_time').value:
            self._clock_watch = self.create_timer(
                NO_CLOCK_WARN_S, self._check_clock, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )

    def _check_clock(self) -> None:
        """Warn while use_sim_time is on and no /clock has come (nothing is published)."""
        if self.get_clock().now().nanoseconds == 0:
            self.get_logger().warn(
                'use_sim_time is true but no /clock has arrived: nothing is published until '
                'a clock runs (a simulator, or a bag played with its clock)'
            )
        else:
            self.destroy_timer(self._clock_watch)

    def summary(self) -> str:
        """Say how many JointState messages were published, over how much stamp time."""
        span = 0.0
        if self.first_stamp is not None:
            span = (self.last_stamp - self.first_stamp) * 1e-9
        return f'published {self.k} JointState messages ({span:.2f} s of motion)'

    def sample(self, t: float) -> tuple[float, float, float] | None:
        """Return (angle, velocity, excitation) of the cycle at t [s], or None past its end."""
        if self.cycles > 0 and t * self.frequency > self.cycles:
            return None
        w = 2.0 * math.pi * self.frequency
        amp = self.max_angle - self.min_angle
        th = self.min_angle + amp * (1.0 - math.cos(w * t)) / 2.0
        vel = amp * w * math.sin(w * t) / 2.0
        return th, vel, (1.0 - math.cos(w * t)) / 2.0

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """Note when the awaited node reports every publisher of the topic matched."""
        for st in msg.status:
            if st.hardware_id.rsplit('/', 1)[-1] != self.wait_for:
                continue
            values = {kv.key: kv.value for kv in st.values}
            if 'joint_state_publishers' not in values:
                continue  # a muscle's or an excitation topic's status
            seen = int(values['joint_state_publishers'])
            if seen >= self.count_publishers(self.js_pub.topic_name):
                self.confirmed = True
            self.taken = int(values.get('received', '-1'))

    def drained(self) -> bool:
        """Tell whether the awaited node has said it received every sample published."""
        return self.taken >= self.k

    def _awaited_subscriber(self) -> bool:
        """
        Tell whether a node named ``wait_for`` subscribes to the JointState topic.

        Matching is two-sided. With ``require_subscriber`` the awaited node must also have
        matched this publisher on its side (thickwrap_node says so in /diagnostics), so that
        not even the first sample is lost; otherwise a short settle time stands in for it.
        """
        if self.js_pub.get_subscription_count() == 0:  # not matched on the data path yet
            return False
        infos = self.get_subscriptions_info_by_topic(self.js_pub.topic_name)
        if not any(i.node_name == self.wait_for for i in infos):
            return False
        return self.confirmed or not self.require_subscriber

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self.t0 is None:
            # start the cycle once someone listens (or after wait_for_subscriber_s)
            if not self._awaited_subscriber():
                if self.t_wait is None:
                    self.t_wait = now
                if (now - self.t_wait).nanoseconds * 1e-9 < self.wait_s:
                    return
                if self.require_subscriber:
                    raise NoSubscriber(
                        f'no node {self.wait_for!r} subscribed to {self.js_pub.topic_name} '
                        f'within wait_for_subscriber_s = {self.wait_s} s'
                    )
                self.get_logger().warn(
                    f'no node {self.wait_for!r} subscribed to {self.js_pub.topic_name} after '
                    f'{self.wait_s} s: starting anyway'
                )
                self.t0 = now
            else:
                # matching is two-sided: give the subscriber's side time to match too, so
                # that the first sample is not lost
                self.t0 = now + Duration(nanoseconds=int(MATCH_SETTLE_S * 1e9))
        if now < self.t0:
            return
        if self.replay is not None:
            self._replay((now - self.t0).nanoseconds)
            return
        if self.schedule is not None:
            self._replay_csv((now - self.t0).nanoseconds)
            return
        # sample k is due at k / rate_hz after the start: a late tick publishes every sample
        # it owes, so the rate holds however the timer jitters
        elapsed = (now - self.t0).nanoseconds
        while True:
            due = round(self.k * 1e9 / self.rate)
            if due > elapsed:
                return
            s = self.sample(due * 1e-9)
            if s is None:
                self.done = True
                return
            self._publish((self.t0 + Duration(nanoseconds=due)).to_msg(), *s)

    def _publish(self, stamp, angle: float, velocity: float, excitation) -> None:
        if not math.isnan(self.excitation_constant):
            excitation = self.excitation_constant
        if excitation is not None:
            for pub in self.excitation_pubs:
                pub.publish(Float64(data=float(excitation)))
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = [self.joint_name]
        msg.position = [float(angle)]
        msg.velocity = [float(velocity)]
        self._send(msg)

    def _send(self, msg: JointState) -> None:
        self.js_pub.publish(msg)
        self.k += 1
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self.first_stamp is None:
            self.first_stamp = ns
        self.last_stamp = ns

    def _replay_csv(self, elapsed_ns: int) -> None:
        """Publish every CSV row due by ``elapsed_ns``, stamped at its scheduled time."""
        while True:
            row = self.schedule.row(self.next)
            if row is None:
                self.done = True
                return
            due = round(row.offset * 1e9)
            if due > elapsed_ns:
                return
            stamp = (self.t0 + Duration(nanoseconds=due)).to_msg()
            self._publish(stamp, row.position, row.velocity, row.excitation)
            self.next += 1

    def _replay(self, elapsed_ns: int) -> None:
        """Publish every bag message that is due by ``elapsed_ns`` since the start."""
        while True:
            if self.next >= len(self.replay):
                self.passes += 1
                if not self.loop or (self.cycles > 0 and self.passes >= self.cycles):
                    self.done = True
                    return
                self.next = 0
            offset, stamp, m = self.replay[self.next]
            shift = self.passes * self.loop_ns
            if offset + shift > elapsed_ns:
                return
            msg = JointState()
            if stamp:
                stamp += shift
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            msg.header.frame_id = m.header.frame_id
            msg.name = list(m.name)
            msg.position = [float(v) for v in m.position]
            msg.velocity = [float(v) for v in m.velocity]
            msg.effort = [float(v) for v in m.effort]
            self._send(msg)
            self.next += 1


def main(args=None) -> int:
    ros_init.init(args)
    node = None
    code = 0
    try:
        node = AbductionSource()
        executor = ros_init.executor(node)
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=0.1)
        if node.done:  # let the subscribers take the last samples before leaving
            node.js_pub.wait_for_all_acked(Duration(seconds=2.0))  # the reliable ones
            if node.require_subscriber:  # and the awaited node, whatever its QoS
                end = time.monotonic() + DRAIN_S
                while rclpy.ok() and not node.drained() and time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f'abduction_source: invalid parameter: {exc}', file=sys.stderr)
        code = 2
    except NoSubscriber as exc:
        print(f'abduction_source: {exc}', file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            print(f'abduction_source: {node.summary()}', file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())

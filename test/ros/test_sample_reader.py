"""SampleReader over real rclpy: every message once, on its own thread, beside an executor."""

import threading
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64

from thickwrap_ros.ros.sample_reader import SampleReader

pytestmark = pytest.mark.dds  # every test here starts a ROS node


def test_reader_takes_every_message_once_and_survives_a_failing_callback():
    rclpy.init()
    try:
        node = rclpy.create_node('sample_reader_test')
        peer = rclpy.create_node('sample_reader_peer')
        got, threads = [], set()

        def callback(msg):
            threads.add(threading.current_thread().name)
            got.append(msg.data)
            if msg.data == 3.0:
                raise RuntimeError('a bad message')  # logged; the reader goes on

        reader = SampleReader(node, Float64, '/sample_reader_test', callback, 100)
        pub = peer.create_publisher(Float64, '/sample_reader_test', 100)
        ex = (
            SingleThreadedExecutor()
        )  # also spins the node: it must not serve the reader's subscription
        ex.add_node(node)
        ex.add_node(peer)
        reader.start()
        end = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(0.5)
        for k in range(1, 51):
            pub.publish(Float64(data=float(k)))
        end = time.monotonic() + 10.0
        while len(got) < 50 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        for _ in range(10):
            ex.spin_once(timeout_sec=0.02)
        reader.stop()
        assert got == [float(k) for k in range(1, 51)]
        assert threads == {'reader /sample_reader_test'}
        assert not reader._thread.is_alive()
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_a_callback_failing_at_shutdown_is_not_reported():
    rclpy.init()
    try:
        node = rclpy.create_node('sample_reader_shutdown_test')
        errors = []

        class Logger:

            def error(self, text, **kwargs):
                errors.append(text)

        node.get_logger = Logger
        reader = SampleReader(node, Float64, '/sample_reader_shutdown', lambda m: None, 10)

        def fails():
            raise RuntimeError('publisher context is invalid')

        reader._call(fails)  # running: a failing callback is an error worth a log line
        assert len(errors) == 1 and 'publisher context is invalid' in errors[0]
        reader.stop()
        reader._call(fails)  # stopping: publishers fail, as expected
        assert len(errors) == 1
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_serialized_samples_are_decoded_and_an_unreadable_one_is_counted():
    # with ``decode`` the reader takes the bytes; a message decode refuses is counted and
    # skipped, and the stream goes on; a timer on the reader fires beside the samples
    from rclpy.serialization import deserialize_message

    rclpy.init()
    try:
        node = rclpy.create_node('sample_reader_decode_test')
        peer = rclpy.create_node('sample_reader_decode_peer')
        got, ticks = [], []

        def decode(data):
            msg = deserialize_message(data, Float64)
            if msg.data == 7.0:
                raise ValueError('seven')
            return msg

        reader = SampleReader(node, Float64, '/sample_reader_decode', lambda m: got.append(m.data),
                              100, decode=decode)
        reader.add_timer(0.05, lambda: ticks.append(time.monotonic()))
        pub = peer.create_publisher(Float64, '/sample_reader_decode', 100)
        reader.start()
        end = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        for k in range(1, 21):
            pub.publish(Float64(data=float(k)))
            time.sleep(0.01)
        end = time.monotonic() + 10.0
        while (len(got) < 19 or len(ticks) < 5) and time.monotonic() < end:
            time.sleep(0.05)
        reader.stop()
        assert got == [float(k) for k in range(1, 21) if k != 7]
        assert reader.unreadable == 1
        assert len(ticks) >= 5  # the timer ran beside the samples (waited for, not timed)
        node.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_a_subscription_added_while_the_reader_waits_is_served_and_released_at_stop():
    """
    The reader keeps its subscriptions in use between wake-ups; one added later joins them.

    A subscription added after ``start`` is served on the reader's thread, one drained
    ``before_samples`` too; after ``stop`` the node's subscriptions are destroyed at once
    (none is left in use: the publishers see them go).
    """
    rclpy.init()
    try:
        node = rclpy.create_node('sample_reader_late')
        peer = rclpy.create_node('sample_reader_late_peer')
        samples, late, first = [], [], []
        reader = SampleReader(node, Float64, '/reader_late_samples', samples.append, 100)
        reader.start()
        time.sleep(0.2)  # the thread waits on the sample subscription alone
        reader.add_subscription(Float64, '/reader_late_other', late.append, 100)
        reader.add_subscription(Float64, '/reader_late_first', first.append, 100,
                                before_samples=True)
        pubs = [peer.create_publisher(Float64, t, 100) for t in
                ('/reader_late_samples', '/reader_late_other', '/reader_late_first')]
        end = time.monotonic() + 20.0
        while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        for k in range(1, 11):
            for p in pubs:
                p.publish(Float64(data=float(k)))
        end = time.monotonic() + 20.0
        while min(len(samples), len(late), len(first)) < 10 and time.monotonic() < end:
            time.sleep(0.05)
        reader.stop()
        want = [float(k) for k in range(1, 11)]
        assert [m.data for m in samples] == want
        assert [m.data for m in late] == [m.data for m in first] == want
        assert not reader._thread.is_alive()
        for sub in list(node.subscriptions):
            node.destroy_subscription(sub)
        end = time.monotonic() + 20.0  # destroyed, not deferred: the publishers lose them
        while max(p.get_subscription_count() for p in pubs) > 0 and time.monotonic() < end:
            time.sleep(0.05)
        assert [p.get_subscription_count() for p in pubs] == [0, 0, 0]
        node.destroy_node()
        peer.destroy_node()
    finally:
        rclpy.try_shutdown()

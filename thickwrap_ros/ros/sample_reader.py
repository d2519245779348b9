"""
A subscription served on its own thread, for high-rate input such as a 1 kHz JointState.

rclpy's executors rebuild their wait set in Python and wrap every callback in a task: on a
small machine that costs about 300 us of CPU per message, four times a thick-wrap solve.
:class:`SampleReader` serves one subscription with a one-entry wait set, the pattern of
``rclpy.wait_for_message``, and takes every queued message after each wake-up, so a backlog
drains at the cost of the callback alone (about 50 us per message on the same machine).

The same thread can also serve a few low-rate entities of the node (``add_subscription``,
``add_timer``): a timer or a subscription left to the executor wakes the executor's
thread, whose wait-set rebuild costs milliseconds of interpreter time on such a machine and
holds the interpreter lock while the samples wait. Served here, they run between samples,
after every queued sample has been answered, and the node's hot path is one thread. A
subscription the samples depend on (``before_samples``, the EMG of EMG-driven muscles) is
instead drained before each sample, so that a sample finds every message of it that came
before the sample did, however long a backlog of samples takes to drain.

The wait set holds the subscriptions alone, since each entity in it costs every wake-up:
the timers are checked when the next of them is due (at least every POLL_PERIOD), which
ends the wait, and the sample subscription's QoS events are polled then too.

The entities belong to the node (``ros2 node info`` lists them) but sit in a callback
group that executors do not serve; the node's other entities (services, parameter events,
clock jumps) stay with the executor.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
import traceback

from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from ..review.threads import name_os_thread

#: Longest wait between checks of the stop flag, and between polls of the events [s].
POLL_PERIOD = 0.05


#: Shortest time until the next check of the timers [s] (a timer that stays due, e.g.
#: with a clock that jumped, must not make the thread spin).
MIN_CHECK = 0.0005


def _timeout_ns(timers) -> int:
    """Until the next timer is due, within [MIN_CHECK, POLL_PERIOD] [ns]."""
    timeout = int(POLL_PERIOD * 1e9)
    for tmr in timers:
        due = tmr.time_until_next_call()
        if due is not None:
            timeout = min(timeout, max(int(MIN_CHECK * 1e9), due))
    return timeout


class _ServedElsewhere(CallbackGroup):
    """
    Callback group whose entities a SampleReader serves, its subscriptions' events included.

    An executor must not wait on a subscription's events either: an executor whose wait set
    held the sample subscription's QoS events returned from its wait again and again while
    samples came, with no event ready (seen with the rmw here): a core spinning at 1 kHz.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class SampleReader:
    """
    Calls ``callback(msg)`` on a dedicated thread for every message on ``topic``.

    ``start()`` after the node is fully built; ``stop()`` before ``destroy_node()``.
    An exception in a callback is logged and the reader goes on with the next message.
    ``add_subscription`` and ``add_timer`` put more entities on the same thread; they may
    be called before or after ``start()`` (the next wake-up waits on them).

    With ``decode``, the samples are taken as their serialized bytes and ``decode(bytes)``
    gives the message the callback receives (``conversion.joint_state_of``).

    With ``stale_after_s`` > 0, a message that waited in the queue longer than that (from
    its DDS receive time to the take) goes to ``on_stale(msg)`` instead of the callback.
    ``received_ns`` is that receive time of the sample being answered (or dropped).
    """

    def __init__(self, node, msg_type, topic: str, callback, qos, event_callbacks=None,
                 decode=None):
        self._node = node
        self._msg_type = msg_type
        self._decode = decode
        self.unreadable = 0  # messages ``decode`` could not read
        self._unreadable_logged = -math.inf
        self._callback = callback
        self.stale_after_s = 0.0
        self.on_stale = None
        self.received_ns = 0  # the DDS receive time of the sample being answered [ns]
        self._group = _ServedElsewhere()
        self.subscription = node.create_subscription(
            msg_type, topic, callback, qos, callback_group=self._group,
            event_callbacks=event_callbacks,
        )
        # (extra subscriptions, timers), replaced as a whole: the thread reads one snapshot
        self._entities: tuple = ((), ())
        self._first: frozenset = frozenset()  # subscriptions drained before the samples
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f'reader {topic}', daemon=True)

    def add_subscription(self, msg_type, topic: str, callback, qos,
                         before_samples: bool = False):
        """
        Serve another (low-rate) subscription of the node on this thread; return it.

        ``before_samples``: take every queued message of it before the queued samples.
        """
        sub = self._node.create_subscription(
            msg_type, topic, callback, qos, callback_group=self._group
        )
        if before_samples:
            self._first = self._first | {sub}
        subs, timers = self._entities
        self._entities = (subs + (sub,), timers)
        return sub

    def add_timer(self, period_s: float, callback):
        """Serve a timer of the node (its clock, so sim time too) on this thread; return it."""
        tmr = self._node.create_timer(period_s, callback, callback_group=self._group)
        subs, timers = self._entities
        self._entities = (subs, timers + (tmr,))
        return tmr

    def remove_timer(self, tmr) -> None:
        """Stop serving ``tmr`` and destroy it (once the thread no longer waits on it)."""
        subs, timers = self._entities
        self._entities = (subs, tuple(t for t in timers if t is not tmr))
        self._node.destroy_timer(tmr)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        if self._thread.is_alive():
            self._node.get_logger().error(
                f'reader of {self.subscription.topic_name} did not stop within 5 s'
            )

    def _run(self) -> None:
        name_os_thread('reader')
        with contextlib.ExitStack() as held:
            self._serve(held)

    def _serve(self, held: contextlib.ExitStack) -> None:
        """
        Wait and answer until stopped; ``held`` keeps the waited-on subscriptions in use.

        They are entered once for each set of entities, not at every wake-up: rclpy defers
        the destruction of a subscription in use until it is released, here on return.
        """
        context = self._node.context
        handle = self.subscription.handle
        events = tuple(self.subscription.event_handlers)
        shape, wait_set, handles, first, rest, next_check = None, None, (), [], (), 0.0
        while not self._stop.is_set() and context.ok():
            entities = self._entities
            subs, timers = entities
            try:
                if entities is not shape:
                    held.close()
                    handles = (handle,) + tuple(sub.handle for sub in subs)
                    for h in handles:
                        held.enter_context(h)
                    first = [sub for sub in subs if sub in self._first]
                    rest = tuple((k, sub) for k, sub in enumerate(subs, start=1)
                                 if sub not in self._first)
                    shape, next_check = entities, 0.0
                    wait_set = _rclpy.WaitSet(len(handles), 0, 0, 0, 0, 0, context.handle)
                now = time.monotonic()
                if now >= next_check:  # the timers that are due, and the events
                    self._serve_timers(timers)
                    self._poll_events(events)
                    next_check = now + 1e-9 * _timeout_ns(timers)
                timeout_ns = int(1e9 * (next_check - time.monotonic()))
                self._wake(wait_set, handles, first, rest, max(0, timeout_ns))
            except InvalidHandle:
                if entities is not self._entities:
                    continue  # a timer was removed while the thread waited on it
                return  # the subscription or the node was destroyed
            except Exception:  # noqa: BLE001 - rcl errors, expected at shutdown only
                if not (self._stop.is_set() or not context.ok()):
                    self._node.get_logger().fatal(
                        f'reader of {self.subscription.topic_name} stopped:\n'
                        f'{traceback.format_exc()}'
                    )
                return

    def _wake(self, wait_set, handles, first, rest, timeout_ns: int) -> None:
        """
        One wait on the subscriptions; then the samples (after ``first``), then the rest.

        ``handles``: the sample subscription's then the others', in the wait set's order;
        ``rest``: (index in it, subscription) of those not in ``first``.
        """
        wait_set.clear_entities()
        for h in handles:
            wait_set.add_subscription(h)
        wait_set.wait(timeout_ns)
        self._drain(handles[0], first)
        for k, sub in rest:
            if wait_set.is_ready('subscription', k):
                got = sub.handle.take_message(sub.msg_type, False)
                if got is not None:
                    self._call(sub.callback, got[0])

    def _serve_timers(self, timers) -> None:
        """Call the timers that are ready (on their own clocks: sim time too)."""
        for tmr in timers:
            with tmr.handle:
                ready = tmr.handle.is_timer_ready()
                if ready:
                    tmr.handle.call_timer()
            if ready:
                self._call(tmr.callback)

    def _poll_events(self, events) -> None:
        """
        Take the sample subscription's QoS events (a lost message, an incompatible QoS).

        They are polled, not waited on (module docstring); a status whose count did not
        change calls nothing.
        """
        for ev in events:
            with ev:
                data = ev.take_data()
            if data is not None and getattr(data, 'total_count_change', 1):
                self._call(ev.callback, data)

    def _drain(self, handle, first=()) -> None:
        """Take and answer every queued sample, each after the queued messages of ``first``."""
        take, msg_type, decode = handle.take_message, self._msg_type, self._decode
        while not self._stop.is_set():
            for sub in first:
                self._drain_other(sub)
            got = take(msg_type, decode is not None)
            if got is None:
                return
            limit = self.stale_after_s
            self.received_ns = got[1]['received_timestamp']
            msg = got[0] if decode is None else self._decoded(got[0])
            if msg is None:
                continue
            if limit and time.time_ns() - self.received_ns > limit * 1e9:
                self._call(self.on_stale, msg)
                continue
            self._call(self._callback, msg)

    def _decoded(self, data: bytes):
        """Return the message in ``data`` (``decode``), or None (logged) if unreadable."""
        try:
            return self._decode(data)
        except Exception as exc:  # noqa: BLE001 - one bad message must not stop the stream
            self.unreadable += 1
            now = time.monotonic()
            if now >= self._unreadable_logged + 5.0:  # throttled here: rclpy's costs ~1 ms
                self._unreadable_logged = now
                self._node.get_logger().error(
                    f'{self.subscription.topic_name}: unreadable message ({exc}); '
                    f'{self.unreadable} so far'
                )
            return None

    def _drain_other(self, sub) -> None:
        """Take and answer every queued message of another subscription."""
        while not self._stop.is_set():
            got = sub.handle.take_message(sub.msg_type, False)
            if got is None:
                return
            self._call(sub.callback, got[0])

    def _call(self, callback, *args) -> None:
        try:
            callback(*args)
        except Exception:  # noqa: BLE001 - one bad message must not stop the stream
            if self._stop.is_set() or not self._node.context.ok():
                return  # shutting down: publishers and rcl calls fail, and that is expected
            self._node.get_logger().error(
                f'callback failed:\n{traceback.format_exc()}', throttle_duration_sec=5.0
            )

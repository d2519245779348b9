"""
ROS 2 node ``thickwrap_node``: JointState in, thick-wrap muscle state out.

The node converts messages; the physics of a sample (stamp order, velocity estimate,
activation dynamics, the solve, the Hill force) is the pure ``MuscleChannel``
(``thickwrap_ros.solver.channel``). All topic names are relative, so namespaces and remaps
work as in any ROS package. Per muscle ``<m>`` of the ``muscles`` parameter:

- subscribes ``joint_states`` (sensor_msgs/JointState, sensor-data QoS), served on its own
  thread by a :class:`SampleReader`, and ``<m>/excitation`` (std_msgs/Float64, 0..1);
- when a muscle maps an EMG channel (``<m>.emg_channel``), subscribes ``emg_topic``
  (thickwrap_msgs/EMG, or CEINMS-RT's sensor_msgs/JointState with ``emg_convention``
  joint_state; sensor-data QoS) on the same thread: the muscle's EMG chain
  (``model.emg_input``) gives its excitation and, with ``activation_model`` lloyd_besier,
  the activation that drives its Hill model, at each JointState's stamp; its
  ``<m>/excitation`` topic is then ignored (said at start, warned once);
- publishes ``<m>/state`` (thickwrap_msgs/MuscleState) for every JointState that names
  the joint (messages of other drivers are skipped and counted), ``<m>/contour``
  (thickwrap_msgs/MuscleContour) at ``contour_rate_hz``;
- publishes ``joint_torque`` (sensor_msgs/JointState: the joint's name, position, velocity
  and ``effort`` = the sum of the muscles' torques [N m]) for every sample that all
  muscles answer OK, stamped as the input;
- publishes ``markers`` (visualization_msgs/MarkerArray: bone, humeri, muscle outlines in
  their colours, moment-arm texts) at ``contour_rate_hz``, and ``/diagnostics`` once a
  second: a status per muscle, one for the JointState topic, whose counters
  (:mod:`thickwrap_ros.model.input_counts`: received, answered, skipped, refused, lost) are
  also in the shutdown summary and the recording, and one per excitation topic (received,
  applied, ignored, refused: ``ExcitationCounts``).
"""

from __future__ import annotations

from dataclasses import replace
import datetime
import gc
import math
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from thickwrap_msgs.msg import EMG, MuscleContour, MuscleState
from visualization_msgs.msg import Marker, MarkerArray

from . import conversion, init as ros_init, parameters
from .sample_reader import SampleReader
from ..model import emg_input, joint_input, model_file, schema, spatial_file
from ..model.input_counts import ExcitationCounts, InputCounts
from ..model.model_file import check_solvable, ModelFile, MuscleSpec
from ..model.presets import config_directory, default_config_path, load_parameters
from ..model.schema import KEYS, NODE_NAME, NODE_PARAMS
from ..model.spec import coerce, ConfigError
from ..review.logger import LIVE_PACE_S, RerunLogger, values_of
from ..review.paths import resolve_rrd_path
from ..review.threads import name_os_thread
from ..solver import jit, kernels
from ..solver.channel import Reading, Status
from ..solver.fast_channel import FastChannel
from ..solver.pose import SolveError
from ..solver.spatial import tracker3d

#: JointState queue: one second at 1 kHz, so that a stream survives a machine's freezes.
JOINT_STATE_DEPTH = 1000
#: EMG queue: one second of 2 kHz EMG in blocks of 20 (or of JointState samples at 1 kHz).
EMG_DEPTH = 1000


def _geometry(m: MuscleSpec) -> MuscleSpec:
    """Return the muscle without the joint's name: what a trial solve depends on."""
    return replace(m, joint=replace(m.joint, name=''))


def bone_outline(surface, n: int = 121):
    """Return the closed outline of a surface (ellipse, circle or outline), (n, 2) [m]."""
    return surface.curve(n)


class MuscleIO:
    """One muscle's channel, publishers and counters."""

    def __init__(self, node: Node, cfg: MuscleSpec, channel: FastChannel):
        self.cfg = cfg
        self.channel = channel
        name = cfg.name
        self.state_pub = node.create_publisher(MuscleState, f'{name}/state', 100)
        self.contour_pub = node.create_publisher(MuscleContour, f'{name}/contour', 10)
        self.excitation = 0.0
        self.excitation_warned = False
        self.excitation_counts = ExcitationCounts(f'{name}/excitation')  # named once subscribed
        self.latest = None  # (stamp msg, Reading, Model) of the last OK reading
        self.latest_published = None
        self.solves = 0
        self.failures = 0
        self.last_status = 'none yet'


class ThickWrapNode(parameters.NamesUnknownParameters, Node):
    """JointState in, thick-wrap muscle state out (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.fqn = self.get_fully_qualified_name()
        defaults = load_parameters(default_config_path())
        p = {n: parameters.declare(self, n, s, s.default) for n, s in NODE_PARAMS.items()}
        self.frame_id = p['frame_id']
        self.stamp_source = p['stamp_source']
        self.emg_settings = {k: p[k] for k in ('emg_topic', 'emg_convention', 'emg_rate_hz')}
        self.max_joint_velocity = p['max_joint_velocity']
        self.integrator = p['integrator']
        self.max_sample_age = p['max_sample_age']
        self.model = self._declare_model(defaults)
        self._compile(any(not m.spatial for m in self.model.muscles),
                      any(m.spatial for m in self.model.muscles))
        self.muscles: dict[str, MuscleIO] = {
            m.name: MuscleIO(self, m, self._channel(m)) for m in self.model.muscles
        }
        self.emg = emg_input.EMGInput(self.model.muscles)
        if (self.emg.muscles and p['emg_convention'] == 'joint_state'
                and math.isnan(p['emg_rate_hz'])):
            raise ConfigError('emg_rate_hz must be set with emg_convention joint_state (its '
                              'messages carry no sample rate)')
        for k in parameters.unknown_overrides(self):
            self.get_logger().warn(f'parameter {k} is not a parameter of {NODE_NAME}; ignored')
        for text in parameters.unmatched_params_files(sys.argv, self.fqn):
            self.get_logger().warn(text)

        # the reader thread (samples) and the executor thread (parameters, clock jumps,
        # timers) both touch the channels
        self._lock = threading.Lock()
        self._pending: dict = {}
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.counts = InputCounts('joint_states')  # topic name set once subscribed
        self._last_stamp = None  # of the last sample answered [s]: the counters' time
        self.skip_warned = False
        self.zero_stamp_warned = False
        self._warn_next: dict = {}  # key -> monotonic time of the next throttled WARN
        self.emg_zero_stamp_warned = False
        self._jump_handle = None
        if self.get_parameter('use_sim_time').value:
            self._watch_clock()

        self.rerun = None
        self._open_recording(p)

        qos = QoSProfile(
            depth=JOINT_STATE_DEPTH,
            reliability=qos_profile_sensor_data.reliability,
            durability=qos_profile_sensor_data.durability,
            history=qos_profile_sensor_data.history,
        )
        self.markers_pub = self.create_publisher(MarkerArray, 'markers', 10)
        self._torque_wanted = False  # something subscribes to joint_torque
        self.torque_pub = self.create_publisher(
            JointState, 'joint_torque', 100,
            event_callbacks=PublisherEventCallbacks(matched=self._on_torque_matched),
        )
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._serve_hot_path(qos, p['contour_rate_hz'])
        self.get_logger().info(
            f'ready: muscles {list(self.muscles)}, joint {self.model.joint.name!r} on '
            f'{self.reader.subscription.topic_name}'
        )

    def _compile(self, planar: bool, spatial: bool) -> None:
        """
        Say when the kernels of the model's solvers must be compiled first; compile the 3-D ones.

        The planar kernels compile in the channels' warm-up (``_channel``); the 3-D solver's
        in ``tracker3d.warm_up``, which reaches all of them.
        """
        if not kernels.pending(planar, spatial):
            return
        self.get_logger().info(
            'compiling solver kernels (first start after an install; about '
            f'{kernels.estimate_s(planar, spatial):.0f} s; python -m thickwrap_ros compile '
            'does it ahead)'
        )
        if kernels.pending(planar=False, spatial=spatial):
            tracker3d.warm_up()

    def _declare_model(self, defaults: dict) -> ModelFile:
        """
        Declare the model's parameters (joint, surfaces, muscles) and return the checked model.

        A surface's shape and a muscle's profile choose which further parameters exist, so
        they are declared first. Defaults come from ``config/shoulder.yaml``; a name listed
        in ``surfaces`` or ``muscles`` needs a block there or in the overrides.
        """
        given = parameters.overrides(self)
        values = {}

        def declare(name: str, spec, block: str, key: str):
            b = defaults.get(block)
            default = b.get(key) if isinstance(b, dict) else None
            values[name] = parameters.declare_raw(self, name, spec, default)
            return values[name]

        for key, spec in KEYS['joint'].items():
            declare(f'joint.{key}', spec, 'joint', key)
        blocks = (
            ('surfaces', '<surface>', 'shape', lambda kind: schema.SHAPE_FIELDS[kind]),
            ('muscles', '<muscle>', 'profile', schema.muscle_fields),
        )
        for listed, table, chooser, fields in blocks:
            names = parameters.declare(self, listed, KEYS['file'][listed], defaults.get(listed))
            values[listed] = names
            for n in names:
                if not isinstance(defaults.get(n), dict) and not any(
                    k.startswith(f'{n}.') for k in given
                ):
                    raise ConfigError(f'no parameter block for {n!r} (listed in {listed})')
                spec = KEYS[table][chooser]
                kind = coerce(f'{n}.{chooser}', spec, declare(f'{n}.{chooser}', spec, n, chooser))
                for key in fields(kind):
                    if key != chooser:
                        declare(f'{n}.{key}', KEYS[table][key], n, key)
        self._refuse_misplaced()
        mf = model_file.from_flat(values, config_directory())
        for s in mf.surfaces:
            if s.shape == 'outline':
                fit = s.build().fitted
                self.get_logger().info(
                    f'{s.name}: outline of {len(s.points) // 2} points'
                    + (f' from {s.points_path}' if s.points_path else ' (inline)')
                    + f', fitted with {fit.harmonics} harmonics, RMS {fit.rms * 1e3:.3f} mm'
                )
        for m in mf.muscles:
            check_solvable(m, self.integrator)
        return mf

    def _refuse_misplaced(self) -> None:
        """Refuse a given parameter that is not declared but belongs to a model block."""
        listed = ('surfaces', 'muscles')
        blocks = {'joint'}.union(*(self.get_parameter(k).value for k in listed))
        for k in parameters.unknown_overrides(self):
            head = k.partition('.')[0]
            if k == 'joint_name':
                raise ConfigError(
                    'joint_name is not a parameter: the joint is named by joint.name (the '
                    'model-file schema, see config/deltoid.yaml)'
                )
            if head in blocks:
                known = sorted(n for n in self._parameters if n.startswith(f'{head}.'))
                raise ConfigError(
                    f'{k} is not a parameter (the block {head} has: {", ".join(known)})'
                )

    # ------------------------------------------------------------ the hot path
    def _serve_hot_path(self, qos: QoSProfile, contour_rate_hz: float) -> None:
        """
        Serve the samples, the excitations and the timers on the reader's one thread.

        Nothing of the per-sample work is left to the executor, whose wait-set rebuild at
        every timer tick costs milliseconds of interpreter time on a small machine; it
        serves the parameter services and clock jumps only.
        """
        reason = None  # the compiled step is compiled here, not on the first sample
        for mu in self.muscles.values():
            reason = mu.channel.warm_up()
        if jit.JIT or self.emg.muscles:  # the EMG chain's kernels, for a complete cache
            from ..solver import emg

            emg.warm_up()
        if reason is not None:
            self.get_logger().warning(
                f'the compiled per-sample call is off ({reason}); every sample goes through '
                'the Python channel (the same answers, at more CPU per sample)'
            )
        self._bone_cache = None
        self.reader = SampleReader(
            self, JointState, 'joint_states', self._on_joint_state, qos,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_message_lost),
            decode=conversion.joint_state_of,
        )
        self.counts.topic = self.reader.subscription.topic_name
        self.reader.stale_after_s = self.max_sample_age
        self.reader.on_stale = self._on_stale_joint_state
        for m, mu in self.muscles.items():
            sub = self.reader.add_subscription(
                Float64, f'{m}/excitation', lambda msg, mu=mu: self._on_excitation(mu, msg), 10
            )
            mu.excitation_counts.topic = sub.topic_name
        if self.emg.muscles:
            self._subscribe_emg()
        self._contour_timer = self.reader.add_timer(1.0 / contour_rate_hz, self._on_contour)
        self.reader.add_timer(1.0, self._on_diagnostics)

    def _subscribe_emg(self) -> None:
        """Subscribe the EMG topic; say which muscles it drives (their excitation is ignored)."""
        topic, convention = self.emg_settings['emg_topic'], self.emg_settings['emg_convention']
        qos = QoSProfile(
            depth=EMG_DEPTH,
            reliability=qos_profile_sensor_data.reliability,
            durability=qos_profile_sensor_data.durability,
            history=qos_profile_sensor_data.history,
        )
        if convention == 'joint_state':
            sub = self.reader.add_subscription(JointState, topic, self._on_emg_joint_state, qos,
                                               before_samples=True)
        else:
            sub = self.reader.add_subscription(EMG, topic, self._on_emg, qos,
                                               before_samples=True)
        for m in self.emg.muscles.values():
            model = m.map.activation_model
            self.get_logger().info(
                f'{m.name}: driven by EMG channel {m.channel!r} on {sub.topic_name} '
                f'({convention} messages; activation {model}); {m.name}/excitation is ignored'
            )

    def _emg_stamp(self, stamp) -> int:
        """Return an EMG message's stamp [ns]; a zero stamp is replaced by the receive time."""
        if stamp.sec or stamp.nanosec:
            return stamp.sec * 1_000_000_000 + stamp.nanosec
        if not self.emg_zero_stamp_warned:
            self.get_logger().warn('EMG message with a zero stamp: using the receive time')
            self.emg_zero_stamp_warned = True
        return self.get_clock().now().nanoseconds

    def _on_emg(self, msg) -> None:
        self._take_emg(self._emg_stamp(msg.header.stamp), msg.sample_rate, msg.first_sample,
                       msg.channel_names, msg.samples)

    def _on_emg_joint_state(self, msg: JointState) -> None:
        self._take_emg(self._emg_stamp(msg.header.stamp), self.emg_settings['emg_rate_hz'],
                       None, msg.name, msg.position)

    def _take_emg(self, t0, rate, first, names, samples) -> None:
        """Run an EMG message; log what the EMG input said and the new samples to Rerun."""
        seen = self.emg.counts()
        log = self.get_logger()
        for ev in self.emg.take(t0, rate, first, names, samples):  # repeats: 1, 10, 100, ...
            (log.error if ev.level == 'error' else log.warn)(ev.text)
        if self.rerun is not None:
            for m, b in self.emg.new_blocks(seen):
                self.rerun.emg(m, emg_input.block_times(b), b.raw, b.envelope, b.activation)

    def _set_contour_rate(self, rate_hz: float) -> None:
        self.reader.remove_timer(self._contour_timer)
        self._contour_timer = self.reader.add_timer(1.0 / rate_hz, self._on_contour)

    def _channel(self, cfg: MuscleSpec, speed: float | None = None) -> FastChannel:
        """Return a muscle's per-sample pipeline (warm: the first sample is not a compile)."""
        ch = cfg.channel(self.integrator, self.max_joint_velocity if speed is None else speed)
        ch.warm_up()
        return FastChannel(ch)

    def _open_recording(self, p: dict) -> None:
        """
        Start the Rerun writer for ``rrd_path``; raise ConfigError when it cannot write there.

        Recording is off only when asked for (``rrd_path: ''``), never by accident; a write
        that fails later (a full disk) ends the file complete and the node goes on.
        """
        log = self.get_logger()
        path = resolve_rrd_path(p['rrd_path'], self.fqn, datetime.datetime.now())
        if path is None:
            log.info("rrd_path is '': no Rerun recording")
            return
        try:
            self.rerun = RerunLogger(
                path,
                [mu.cfg for mu in self.muscles.values()],
                connect=p['rerun_connect'],
                max_mb=p['rrd_max_mb'],
                python=p['rerun_python'],
                pace_s=LIVE_PACE_S,
                on_error=log.error,
                on_info=log.info,
            )
            log.info(f'recording Rerun to {self.rerun.path}')
        except Exception as exc:  # noqa: BLE001 - disk, permissions, rerun errors
            raise ConfigError(
                f"rrd_path: cannot write the Rerun recording {path!r}: {exc} (rrd_path:='' "
                'runs without one)'
            ) from None

    # ------------------------------------------------------------ parameters
    def _check_parameters(self, params) -> SetParametersResult:
        """Refuse any value that does not work; keep the checked result for applying."""
        try:
            self._pending = self._checked(params)
        except ConfigError as exc:
            self._pending = {}
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _checked(self, params) -> dict:
        node, upd = {}, {}
        current = model_file.flat(self.model)
        # a model key may be missing from ``current``: an optional one at its default
        # (joint.axis of a planar model)
        blocks = {'joint', *(s.name for s in self.model.surfaces), *self.model.muscle_names}
        for prm in params:
            if prm.name in NODE_PARAMS:
                node[prm.name] = coerce(prm.name, NODE_PARAMS[prm.name], prm.value)
            elif prm.name in current or prm.name.partition('.')[0] in blocks:
                upd[prm.name] = prm.value
        mf = self.model
        if upd:
            try:
                mf = model_file.from_flat({**current, **upd}, config_directory())
                spatial_file.require_same_kind(self.model.muscles, mf.muscles, NODE_NAME)
                for m in mf.muscles:
                    if _geometry(m) != _geometry(self.model.muscle(m.name)):
                        check_solvable(m, self.integrator)
            except ConfigError as exc:
                if any(k in str(exc) for k in upd):
                    raise
                changed = ', '.join(f'{k} = {v!r}' for k, v in upd.items())
                raise ConfigError(f'{changed} refused: {exc}') from None
        speed = node.get('max_joint_velocity', self.max_joint_velocity)
        channels = {}
        for m in mf.muscles:
            if m != self.muscles[m.name].cfg or speed != self.max_joint_velocity:
                channels[m.name] = (m, self._channel(m, speed))
        return {'node': node, 'model': mf, 'channels': channels}

    def _apply_parameters(self, params) -> None:
        pending, self._pending = self._pending, {}
        node = pending.get('node', {})
        with self._lock:
            for m, (cfg, ch) in pending.get('channels', {}).items():
                mu = self.muscles[m]
                ch.continue_from(mu.channel)  # a fresh pose; the stream and activation go on
                mu.cfg, mu.channel, mu.latest = cfg, ch, None
            self.model = pending.get('model', self.model)
            self.frame_id = node.get('frame_id', self.frame_id)
            self.stamp_source = node.get('stamp_source', self.stamp_source)
            self.max_joint_velocity = node.get('max_joint_velocity', self.max_joint_velocity)
        if 'max_sample_age' in node:
            self.max_sample_age = self.reader.stale_after_s = node['max_sample_age']
        if 'contour_rate_hz' in node:
            self._set_contour_rate(node['contour_rate_hz'])
        for prm in params:
            self.get_logger().info(f'parameter {prm.name} set to {prm.value!r}')

    # ------------------------------------------------------------ time
    def _watch_clock(self) -> None:
        """With use_sim_time, a /clock that jumps back resets the streams (as tf2 does)."""
        threshold = JumpThreshold(
            min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=True
        )
        self._jump_handle = self.get_clock().create_jump_callback(
            threshold, post_callback=self._on_clock_jump
        )

    def _on_clock_jump(self, jump) -> None:
        with self._lock:
            for mu in self.muscles.values():
                mu.channel.reset()
        self.get_logger().warn(
            f'clock jumped back by {-jump.delta.nanoseconds * 1e-9:.3f} s: streams reset'
        )

    # ------------------------------------------------------------ callbacks
    def _on_excitation(self, mu: MuscleIO, msg: Float64) -> None:
        counts = mu.excitation_counts
        counts.received += 1
        if mu.cfg.name in self.emg.muscles:
            counts.ignored += 1
            if not mu.excitation_warned:
                self.get_logger().warn(
                    f'{mu.cfg.name}/excitation ignored: the muscle is driven by EMG channel '
                    f'{mu.cfg.emg.emg_channel!r}'
                )
                mu.excitation_warned = True
            return
        u = msg.data
        if not math.isfinite(u):
            counts.refused += 1
            self._warn_throttled(f'excitation {mu.cfg.name}', 5.0,
                                 lambda: f'{mu.cfg.name}: excitation {u} ignored')
            return
        if not 0.0 <= u <= 1.0 and not mu.excitation_warned:
            self.get_logger().warn(f'{mu.cfg.name}: excitation {u} clamped to [0, 1]')
            mu.excitation_warned = True
        mu.excitation = min(1.0, max(0.0, float(u)))
        counts.applied += 1

    def _warn_throttled(self, key: str, period_s: float, text) -> None:
        """
        Log ``text()`` at WARN, then at most once per ``period_s`` for the same ``key``.

        rclpy's own throttle looks up its caller's file (``os.path.realpath``) on every call,
        about a millisecond: on a per-sample path that alone sinks a 1 kHz stream once the
        node warns. ``text`` is called only when the line is logged.
        """
        now = time.monotonic()
        if now < self._warn_next.get(key, -math.inf):
            return
        self._warn_next[key] = now + period_s
        self.get_logger().warn(text())

    def _sample_time(self, msg: JointState):
        stamp = msg.header.stamp
        if self.stamp_source == 'header' and (stamp.sec or stamp.nanosec):
            return stamp, stamp.sec + 1e-9 * stamp.nanosec
        if self.stamp_source == 'header' and not self.zero_stamp_warned:
            self.get_logger().warn('JointState with a zero stamp: using the receive time')
            self.zero_stamp_warned = True
        now = self.get_clock().now()
        return now.to_msg(), now.nanoseconds * 1e-9

    def _on_message_lost(self, info) -> None:
        """Count and log the middleware's message-lost event (a history overflow is none)."""
        self.counts.middleware_lost = info.total_count
        self._warn_throttled('middleware lost', 5.0, lambda: (
            f'{self.counts.topic}: the middleware lost {info.total_count_change} messages '
            f'({info.total_count} so far)'))

    def _count_gap(self, msg: JointState) -> None:
        """Count the samples missing before this one from its stamp; warn (throttled)."""
        stamp = msg.header.stamp
        if not (stamp.sec or stamp.nanosec):
            return
        gaps = self.counts.gaps
        received = self.reader.received_ns  # when DDS received it (0: not known)
        missing = gaps.add(stamp.sec + 1e-9 * stamp.nanosec, received * 1e-9 if received else None)
        if missing:
            self._warn_throttled('lost', 5.0, lambda: (
                f'{self.counts.topic}: {missing} samples lost before stamp '
                f'{stamp.sec}.{stamp.nanosec:09d} (median interval {gaps.median * 1e3:.3g} ms); '
                f'{gaps.lost} lost so far in {gaps.gaps} gaps, of {self.counts.received} '
                'received'))

    def _on_stale_joint_state(self, msg: JointState) -> None:
        """Drop a sample that waited past max_sample_age: the node answers newer ones."""
        counts = self.counts
        counts.received += 1
        if self.model.joint.name not in msg.name:
            counts.skipped += 1
            return
        counts.dropped_stale += 1
        self._count_gap(msg)
        self._warn_throttled('stale', 5.0, lambda: (
            f'{counts.topic}: behind by more than max_sample_age = {self.max_sample_age} s: '
            f'{counts.dropped_stale} stale samples dropped so far, of {counts.received} '
            'received'))

    def _on_torque_matched(self, info) -> None:
        """
        Note whether joint_torque has subscribers, from the middleware's matched event.

        The sample path reads the flag: asking rcl for the count costs every sample.
        """
        self._torque_wanted = info.current_count > 0

    def _on_joint_state(self, msg: JointState) -> None:
        counts = self.counts
        counts.received += 1
        js = joint_input.joint_sample(msg.name, msg.position, msg.velocity, self.model.joint.name)
        if js is None:
            counts.skipped += 1
            if not self.skip_warned:
                self.get_logger().warn(
                    f'skipping JointState messages without {self.model.joint.name!r} (first seen: '
                    f'{list(msg.name)}); they are counted in /diagnostics'
                )
                self.skip_warned = True
            return
        self._count_gap(msg)
        stamp, t = self._sample_time(msg)
        self._last_stamp = t
        with self._lock:
            readings = []
            t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            for name, mu in self.muscles.items():
                u, a = mu.excitation, None
                if name in self.emg.muscles:
                    u, a = self.emg.at(name, t_ns)
                    a = a if mu.cfg.emg.lloyd_besier else None
                if js.error:
                    r = mu.channel.refuse(t, js.error, u)
                else:
                    r = mu.channel.step(t, js.position, js.velocity, u, a)
                readings.append(r)
                self._publish(mu, r, stamp)
        if all(r.status == Status.BAD_INPUT for r in readings):
            counts.refused += 1
        else:
            counts.answered += 1
        # built and published only while something subscribes (as the contour): a DDS
        # write costs the sample path as much as the solve's Python around it
        if self._torque_wanted and all(r.ok for r in readings):
            torque = conversion.torque_bytes(self.frame_id, self.model.joint.name)
            self.torque_pub.publish(torque.pack(readings, stamp))

    def _publish(self, mu: MuscleIO, r: Reading, stamp) -> None:
        name = mu.cfg.name
        if r.restarted:
            self._warn_throttled(f'restart {name}', 1.0, lambda: (
                f'{name}: stamp went back to {r.t:.3f} s: stream restarted (bag loop, '
                f'simulator or driver reset; restart {mu.channel.restarts}); state reset'))
        if r.ok:
            mu.solves += 1
            mu.last_status = 'OK'
            mu.latest = (stamp, r, mu.channel.model)
        else:
            mu.failures += 1
            mu.last_status = r.message
            self._warn_throttled(f'failed {name}', 2.0, lambda: f'{name}: {r.message}')
        mu.state_pub.publish(conversion.state_bytes(self.frame_id, name).pack(r, stamp))
        if self.rerun is not None:
            values = values_of(r) if r.ok else None
            self.rerun.sample(name, r.t, int(r.status), r.in_contact, r.message, values)

    def _on_contour(self) -> None:
        """
        Publish each muscle's contour and the RViz scene, and log the contour to Rerun.

        The ROS messages are built only while something subscribes to them (a Point object
        per contour point is most of their cost); the Rerun contour is logged always.
        """
        scene, header = [], None
        markers_wanted = self.markers_pub.get_subscription_count() > 0
        for k, mu in enumerate(self.muscles.values()):
            latest = mu.latest
            if latest is None or latest is mu.latest_published:
                continue
            mu.latest_published = latest
            stamp, reading, model = latest
            try:
                pose = reading.pose
                c = model.contour(pose)
            except (SolveError, ArithmeticError, ValueError) as exc:
                self._warn_throttled(f'contour {mu.cfg.name}', 5.0,
                                     lambda exc=exc: f'{mu.cfg.name}: contour failed: {exc}')
                continue
            contour_wanted = mu.contour_pub.get_subscription_count() > 0
            if contour_wanted or markers_wanted:
                msg = conversion.to_contour(stamp, self.frame_id, mu.cfg.name, c)
                if contour_wanted:
                    mu.contour_pub.publish(msg)
                header = msg.header
                scene.append((k, msg, mu.cfg.joint.centre, pose.i, reading.moment_arm))
            if self.rerun is not None:
                t = stamp.sec + 1e-9 * stamp.nanosec
                self.rerun.contour(mu.cfg.name, t, c, mu.cfg.joint.centre, pose.i)
        if scene and markers_wanted:
            first = next(iter(self.muscles.values()))
            points, kind = self._bone_points(first.cfg, first.channel.model.surface)
            self.markers_pub.publish(conversion.to_markers(header, points, scene, kind))

    def _bone_points(self, cfg: MuscleSpec, surface) -> tuple[list, int]:
        """
        Return the bone's marker Points and type, built once per surface (parameters change it).

        A planar bone is its outline (LINE_STRIP), a 3-D one its mesh (TRIANGLE_LIST).
        """
        cached = self._bone_cache
        if cached is None or cached[0] is not surface:
            if cfg.spatial:
                verts, tris, _ = spatial_file.bone_mesh(cfg)
                drawn = (conversion.bone_triangles(verts, tris), Marker.TRIANGLE_LIST)
            else:
                drawn = (conversion.points(bone_outline(surface)), Marker.LINE_STRIP)
            cached = self._bone_cache = (surface, drawn)
        return cached[1]

    def _on_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        publishers = self.reader.subscription.get_publisher_count()  # matched, as DDS sees it
        for mu in self.muscles.values():
            st = DiagnosticStatus()
            st.name = f'{self.fqn}: {mu.cfg.name}'
            st.hardware_id = self.fqn
            ok = mu.last_status in ('OK', 'none yet')
            st.level = DiagnosticStatus.OK if ok else DiagnosticStatus.WARN
            st.message = mu.last_status
            tr = mu.channel.tracker
            st.values = [
                KeyValue(key=k, value=str(v))
                for k, v in (
                    ('solves', mu.solves),
                    ('failures', mu.failures),
                    ('skipped_without_joint', self.counts.skipped),
                    ('stream_restarts', mu.channel.restarts),
                    ('warm_solves', tr.warm_solves),
                    ('cold_solves', tr.cold_solves),
                    ('warm_failures', tr.warm_failures),
                    ('joint_state_publishers', publishers),
                )
            ]
            m_emg = self.emg.muscles.get(mu.cfg.name)
            if m_emg is not None:
                st.values += [KeyValue(key=k, value=str(v)) for k, v in (
                    ('emg_samples', m_emg.samples), ('emg_dropped', m_emg.dropped),
                    ('emg_gaps', m_emg.gaps), ('emg_refused_messages', self.emg.refused),
                )]
            arr.status.append(st)
        arr.status.append(self._input_status(publishers))
        for mu in self.muscles.values():
            c = mu.excitation_counts
            st = DiagnosticStatus(name=f'{self.fqn}: {c.topic}', hardware_id=self.fqn)
            st.level = DiagnosticStatus.WARN if c.refused else DiagnosticStatus.OK
            st.message = f'{c.refused} refused (not finite)' if c.refused else 'ok'
            st.values = [KeyValue(key=k, value=str(v)) for k, v in c.items()]
            arr.status.append(st)
        self.diag_pub.publish(arr)
        self._record_counts()

    def _record_counts(self) -> None:
        """Log every input topic's counters to the recording, at the last sample's stamp."""
        if self.rerun is None or self._last_stamp is None:
            return
        self.rerun.counts(self.counts.topic, self._last_stamp, dict(self.counts.items()))
        for mu in self.muscles.values():
            c = mu.excitation_counts
            self.rerun.counts(c.topic, self._last_stamp, dict(c.items()))

    def _input_status(self, publishers: int) -> DiagnosticStatus:
        """Return the JointState topic's status: its counters, WARN once samples were lost."""
        c = self.counts
        st = DiagnosticStatus()
        st.name = f'{self.fqn}: {c.topic}'
        st.hardware_id = self.fqn
        lost = c.lost + c.middleware_lost
        st.level = DiagnosticStatus.WARN if lost else DiagnosticStatus.OK
        st.message = f'{lost} samples lost' if lost else 'no samples lost'
        st.values = [KeyValue(key=k, value=str(v)) for k, v in c.items()]
        st.values.append(KeyValue(key='joint_state_publishers', value=str(publishers)))
        return st

    def summary(self) -> str:
        """Say what came in, what became of it, and the states per muscle (at shutdown)."""
        states = ', '.join(
            f'{m} {mu.solves + mu.failures} ({mu.solves} OK)' for m, mu in self.muscles.items()
        )
        return f'{self.counts.summary(self.model.joint.name)}; states published: {states}'

    def close(self) -> None:
        print(f'thickwrap_node: {self.summary()}', file=sys.stderr)
        for mu in self.muscles.values():
            print(f'thickwrap_node: {mu.excitation_counts.summary()}', file=sys.stderr)
        if self.rerun is not None:
            self._record_counts()
            self.rerun.close()
            print(f'thickwrap_node: Rerun recording complete: {self.rerun.path}', file=sys.stderr)
            self.rerun = None


def spin_until_signal(node: Node) -> None:
    """
    Spin the node's executor on a thread of its own until a signal or a shutdown.

    The executor only serves services and clock jumps (the reader serves the rest), so it
    may sleep for minutes in its wait set; the main thread waits on an event, where a
    signal's KeyboardInterrupt (``ros_init``) is raised at once. It does not wait in
    ``Thread.join``: on Python 3.11 an interrupted join can mark a running thread stopped,
    and the thread would then still be inside rclpy when the interpreter exits.

    On the way out the executor thread is woken by a guard condition of the node and joined
    before the executor shuts down, so no thread is left in an rcl call.
    """
    executor = ros_init.executor(node)
    stop, done = threading.Event(), threading.Event()
    wake = node.create_guard_condition(lambda: None)

    def spin():
        name_os_thread('executor')
        try:
            while not stop.is_set() and node.context.ok():
                executor.spin_once()
        except ExternalShutdownException:
            pass
        finally:
            done.set()

    thread = threading.Thread(target=spin, name='executor', daemon=True)
    thread.start()
    try:
        done.wait()
    finally:
        stop.set()
        wake.trigger()
        thread.join(timeout=5.0)
        executor.shutdown()
        node.destroy_guard_condition(wake)


#: Longest hold of the interpreter lock by one thread while another waits for it [s].
GIL_SWITCH_S = 0.0005


def main(args=None) -> int:
    ros_init.init(args)
    node = None
    code = 0
    try:
        node = ThickWrapNode()
        # Everything allocated at start-up (numba, rclpy, rerun) is long-lived: keep it out of
        # the collector's full passes, which otherwise stall a 1 kHz stream for tens of ms.
        gc.freeze()
        # The reader thread waits for the interpreter lock while another thread holds it
        # (the Rerun flusher packs a quarter second of rows at a time): hand it over after
        # GIL_SWITCH_S instead of Python's default 5 ms, a sample period at 200 Hz.
        sys.setswitchinterval(GIL_SWITCH_S)
        node.reader.start()
        spin_until_signal(node)
    except ConfigError as exc:
        print(f'thickwrap_node: invalid parameter: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.reader.stop()
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())

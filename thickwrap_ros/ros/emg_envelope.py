"""
ROS 2 node ``emg_envelope``: raw EMG in, ``<muscle>/excitation`` (std_msgs/Float64) out.

It runs each muscle's EMG chain (``model.emg_input``, ``solver.emg``) in front of any
consumer of an excitation in [0, 1]: ``thickwrap_node`` with a muscle that maps no EMG
channel, or another muscle model. Parameters: ``muscles`` and, per muscle, the EMG keys of
the model file (``<m>.emg_channel``, ``<m>.emg_mvc``, ...; ``schema.EMG_FIELDS``), so the
node's params file serves it as it is; ``emg_topic``, ``emg_convention`` and
``emg_rate_hz`` as the node's; ``rate_hz``, the rate of the excitations it publishes (0:
after every EMG message).

At each tick (or EMG message) every muscle that maps a channel gets the excitation
e(t - d) of the newest EMG sample received, delayed by its ``emg_delay``, as the node would
use it at that
sample's time; a muscle with no EMG yet is not published. Bad EMG is reported as the node
reports it (``emg_input``): gaps restart the filters, a rate change restarts the chain,
non-finite samples are dropped and counted, a missing channel is named once.
"""

from __future__ import annotations

import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from thickwrap_msgs.msg import EMG

from . import init as ros_init, parameters
from ..model import emg_input
from ..model.model_file import emg_map
from ..model.schema import EMG_FIELDS, KEYS, NODE_PARAMS
from ..model.spec import ConfigError, Spec

NODE = 'emg_envelope'
PARAMS = {
    'muscles': KEYS['file']['muscles'],
    **{k: NODE_PARAMS[k] for k in ('emg_topic', 'emg_convention', 'emg_rate_hz')},
    'rate_hz': Spec('double', 'rate of the published excitations [Hz]; 0: after every EMG '
                    'message', False, 0.0, 1e4, default=100.0),
}


class _Muscle:

    def __init__(self, name: str, emg):
        self.name = name
        self.emg = emg


class EMGEnvelope(Node):
    """Raw EMG in, each mapped muscle's excitation out (see the module docstring)."""

    def __init__(self):
        super().__init__(NODE)
        p = {n: parameters.declare(self, n, s, s.default) for n, s in PARAMS.items()}
        if not p['muscles']:
            raise ConfigError('muscles must list at least one muscle')
        muscles = []
        for m in p['muscles']:
            block = {k: parameters.declare_raw(self, f'{m}.{k}', KEYS['<muscle>'][k], None)
                     for k in EMG_FIELDS}
            muscles.append(_Muscle(m, emg_map(m, block)))
        self.emg = emg_input.EMGInput(muscles)
        if not self.emg.muscles:
            raise ConfigError(f'no muscle of {list(p["muscles"])} maps an EMG channel '
                              '(<muscle>.emg_channel)')
        if p['emg_convention'] == 'joint_state' and math.isnan(p['emg_rate_hz']):
            raise ConfigError('emg_rate_hz must be set with emg_convention joint_state (its '
                              'messages carry no sample rate)')
        self.rate = p['emg_rate_hz']
        self.pubs = {m: self.create_publisher(Float64, f'{m}/excitation', 10)
                     for m in self.emg.muscles}
        qos = QoSProfile(depth=1000, reliability=qos_profile_sensor_data.reliability,
                         durability=qos_profile_sensor_data.durability,
                         history=qos_profile_sensor_data.history)
        if p['emg_convention'] == 'joint_state':
            sub = self.create_subscription(JointState, p['emg_topic'], self._on_joint_state, qos)
        else:
            sub = self.create_subscription(EMG, p['emg_topic'], self._on_emg, qos)
        self.on_message = p['rate_hz'] == 0.0
        if not self.on_message:
            self.create_timer(1.0 / p['rate_hz'], self._publish)
        self.messages = 0
        when = 'after every EMG message' if self.on_message else f'at {p["rate_hz"]:g} Hz'
        for mu in self.emg.muscles.values():
            self.get_logger().info(f'{mu.name}: EMG channel {mu.channel!r} on {sub.topic_name} '
                                   f'-> {self.pubs[mu.name].topic_name} {when}')

    def _stamp(self, stamp) -> int:
        if stamp.sec or stamp.nanosec:
            return stamp.sec * 1_000_000_000 + stamp.nanosec
        return self.get_clock().now().nanoseconds

    def _on_emg(self, msg) -> None:
        self.messages += 1
        self._report(self.emg.add(self._stamp(msg.header.stamp), msg.sample_rate,
                                  msg.first_sample, msg.channel_names, msg.samples))

    def _on_joint_state(self, msg) -> None:
        self.messages += 1
        self._report(self.emg.add_joint_state(self._stamp(msg.header.stamp), self.rate,
                                              msg.name, msg.position))

    def _report(self, events) -> None:
        log = self.get_logger()
        for ev in events:
            (log.error if ev.level == 'error' else log.warn)(ev.text)
        if self.on_message:
            self._publish()

    def _publish(self) -> None:
        for name, mu in self.emg.muscles.items():
            if mu.blocks:
                e, _ = mu.newest()
                self.pubs[name].publish(Float64(data=e))


def main(args=None) -> int:
    ros_init.init(args)
    node = None
    code = 0
    try:
        node = EMGEnvelope()
        ros_init.executor(node).spin()
    except ConfigError as exc:
        print(f'{NODE}: invalid parameter: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            print(f'{NODE}: {node.messages} EMG messages', file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())

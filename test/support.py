"""
What the tests share beside the fixtures of ``conftest.py``: paths, and a bag writer.

Importable from every test folder (``conftest.py``'s folder is on ``sys.path``). It imports
nothing beyond the standard library at import time, so the pure tier can collect it.
"""

import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Where colcon installs the executables (where ``ros2 run thickwrap_ros`` looks).
LIB = os.path.join(ROOT, 'install', 'thickwrap_ros', 'lib', 'thickwrap_ros')
NODE = os.path.join(LIB, 'thickwrap_node')
SOURCE = os.path.join(LIB, 'abduction_source')
CONFIG = os.path.join(ROOT, 'config')
#: The thesis preset (the default of the node and the commands is config/shoulder.yaml).
THESIS = os.path.join(CONFIG, 'deltoid.yaml')
THESIS_ARGS = ['--params-file', THESIS]
JOINT = 'shoulder_abduction'


def one_line(text: str) -> str:
    """Return the only line of ``text``; fail when there are more (a traceback)."""
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


def stop(proc) -> str:
    """Stop a started executable with SIGINT (killed after 30 s); return its stdout + stderr."""
    import signal
    import subprocess

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return out + err


class BagWriter:
    """
    A rosbag2 recording written with ``rosbags``, as a recorder would write it.

    ``with BagWriter(path) as bag: bag.joint_state(ns, names, positions)``; topics are
    added on first use. ``storage`` is 'mcap' or 'sqlite3'.
    """

    def __init__(self, path: str, storage: str = 'mcap'):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import get_typestore, Stores

        self.ts = get_typestore(Stores.ROS2_JAZZY)
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = Writer(path, version=9, storage_plugin=plugin)
        self._connections = {}

    def __enter__(self):
        self._writer.open()
        return self

    def __exit__(self, *exc):
        self._writer.close()

    def topic(self, topic: str, msgtype: str):
        """Return the connection of ``topic`` (added, with ``msgtype``, on first use)."""
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(topic, msgtype,
                                                                   typestore=self.ts)
        return self._connections[topic]

    def write(self, topic: str, msgtype: str, log_ns: int, msg) -> None:
        self._writer.write(self.topic(topic, msgtype), log_ns,
                           self.ts.serialize_cdr(msg, msgtype))

    def joint_state(self, log_ns: int, names, positions, velocities=(), stamp_ns=None,
                    topic: str = '/joint_states', frame_id: str = 'base') -> None:
        """Write a JointState logged at ``log_ns``, stamped ``stamp_ns`` (default the same)."""
        import numpy as np

        t = self.ts.types
        stamp = log_ns if stamp_ns is None else stamp_ns
        msg = t['sensor_msgs/msg/JointState'](
            t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](*divmod(stamp, 10**9)),
                                     frame_id),
            list(names), np.array(positions, dtype=float), np.array(velocities, dtype=float),
            np.array([], dtype=float),
        )
        self.write(topic, 'sensor_msgs/msg/JointState', log_ns, msg)

    def emg(self, log_ns: int, names, rate: float, first: int, samples,
            topic: str = '/emg') -> None:
        """Write a thickwrap_msgs/EMG (samples rows x channels) logged and stamped at log_ns."""
        import numpy as np

        t = self.ts.types
        if 'thickwrap_msgs/msg/EMG' not in t:
            from thickwrap_ros.offline.bag import EMG, EMG_DEFINITION
            from rosbags.typesys import get_types_from_msg

            self.ts.register(get_types_from_msg(EMG_DEFINITION, EMG))
        msg = t['thickwrap_msgs/msg/EMG'](
            t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](*divmod(log_ns, 10**9)),
                                     ''),
            list(names), float(rate), int(first), np.asarray(samples, dtype=float).ravel(),
        )
        self.write(topic, 'thickwrap_msgs/msg/EMG', log_ns, msg)

    def float64(self, topic: str, log_ns: int, value: float) -> None:
        """Write a std_msgs/Float64 (an excitation) logged at ``log_ns``."""
        self.write(topic, 'std_msgs/msg/Float64', log_ns,
                   self.ts.types['std_msgs/msg/Float64'](float(value)))


class Golden:
    """The golden outputs of ``test/data/golden`` (its README says how they were made)."""

    FOLDER = os.path.join(ROOT, 'test', 'data', 'golden')
    #: Columns compared exactly; every other one to 1e-12 of its largest value.
    EXACT = ('status', 'in_contact', 'restarted')

    @staticmethod
    def presets() -> dict:
        """
        Return preset name -> (params file, model) of the recorded presets.

        The thesis' deltoid has its range widened past lift-off (joint.max_angle 3.1 rad);
        the shoulder is as shipped.
        """
        from thickwrap_ros.model import model_file
        from thickwrap_ros.model.presets import (
            default_config_path, load_model, thesis_config_path,
        )

        flat = model_file.flat(load_model(thesis_config_path()))
        wide = model_file.from_flat(dict(flat, **{'joint.max_angle': 3.1}))
        return {
            'thesis': (thesis_config_path(), wide),
            'shoulder': (default_config_path(), load_model(default_config_path())),
        }

    @classmethod
    def cases(cls) -> list:
        """Return every (preset, muscle) recorded."""
        return [(p, m.name) for p, (_, mf) in cls.presets().items() for m in mf.muscles]

    @classmethod
    def load(cls, kind: str, preset: str, muscle: str):
        """Return the recorded columns of ``<kind>_<preset>_<muscle>.npz``."""
        import numpy as np

        return np.load(os.path.join(cls.FOLDER, f'{kind}_{preset}_{muscle}.npz'))

    @classmethod
    def assert_matches(cls, got: dict, want, names) -> None:
        """Assert each column of ``got`` against the recording (NaN where it has NaN)."""
        import numpy as np

        for name in names:
            a, b = np.asarray(got[name]), want[name]
            if name in cls.EXACT or a.dtype == bool:
                assert np.array_equal(a.astype(float), b.astype(float)), name
                continue
            assert np.array_equal(np.isnan(a), np.isnan(b)), name  # the inputs hold NaN
            a, b = a[~np.isnan(b)], b[~np.isnan(b)]
            scale = max(float(np.max(np.abs(b))), 1e-300) if len(b) else 1.0
            err = float(np.max(np.abs(a - b))) if len(b) else 0.0
            assert err <= 1e-12 * scale, f'{name}: {err:.3g} against scale {scale:.3g}'


def assert_same_reading(run, k: int, reading) -> None:
    """Assert that sample k of a ``FastChannel.run`` is the channel's ``reading`` (1e-12)."""
    from thickwrap_ros.solver.fields import FIELDS

    for f in FIELDS:
        a, b = run.column(f.name)[k], getattr(reading, f.reading)
        if f.kind == 'float64':
            assert abs(a - b) <= 1e-15 + 1e-12 * abs(b), (k, f.name, a, b)
        else:
            assert a == b, (k, f.name, a, b)

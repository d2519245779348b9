"""
The parameter table of ``thickwrap_node`` and ``abduction_source``, and its checks, without ROS.

Every parameter is declared from one table of ``spec.Spec``: ``NODE_PARAMS`` (the node's
own settings, with their defaults), ``model_file.KEYS`` (the model: joint, surfaces,
muscles) and ``SOURCE_PARAMS``. Each gives the type, the description with its unit, the
range or the choices, and whether the parameter may change at runtime. The model's default
values come from the default preset, ``config/shoulder.yaml``; the source's from
``config/abduction_source.yaml``.

Every value is checked by ``spec.coerce``, which accepts an integer literal for a double
(``rate_hz:=100``) and raises ``ConfigError`` with the parameter's name and the reason. A
muscle is accepted only when the solver can pose it over its whole angle range
(``model_file.check_solvable``).
"""

from __future__ import annotations

import math
import os

from .model_file import check_solvable, from_parameters, KEYS, ModelFile, MuscleSpec, read_yaml
from .spec import coerce, ConfigError, Spec  # noqa: F401 - the table's users import them here

NODE_NAME = 'thickwrap_node'
SOURCE_NAME = 'abduction_source'


NODE_PARAMS: dict[str, Spec] = {
    'frame_id': Spec(
        'string', 'frame of the states, contours and markers', True, nonempty=True,
        default='shoulder',
    ),
    'contour_rate_hz': Spec(
        'double', 'rate of the contour, the marker and the Rerun contour [Hz]', True, 0.1,
        1000.0, default=30.0,
    ),
    'stamp_source': Spec(
        'string',
        'time of a sample: header (the JointState stamp; a zero stamp is replaced by the '
        'receive time, with a warning) or receive (the receive time)',
        True,
        choices=('header', 'receive'),
        default='header',
    ),
    'max_joint_velocity': Spec(
        'double',
        'largest joint speed accepted; faster samples are BAD_INPUT [rad/s]',
        True,
        0.0,
        1e4,
        low_open=True,
        default=50.0,
    ),
    'rrd_path': Spec(
        'string',
        'Rerun recording: auto ($ROS_HOME/thickwrap/<node>_<start time>.rrd, ROS_HOME '
        'defaulting to ~/.ros), a path, or empty for none; an existing file is never '
        'overwritten (_1, _2, ... is appended)',
        False,
        default='auto',
    ),
    'rrd_max_mb': Spec(
        'double', 'size past which the recording rolls over to <stem>_001.rrd, ... [MB]',
        False, 0.0, 1e6, low_open=True, default=1024.0,
    ),
    'rerun_connect': Spec(
        'string', 'gRPC URL of a running Rerun viewer to stream to as well as the file, e.g. '
        'rerun+http://127.0.0.1:9876/proxy; empty for none', False, default='',
    ),
    'rerun_python': Spec(
        'string', 'interpreter that runs the Rerun writer (with rerun-sdk and numpy 2); empty: '
        'this one', False, default='',
    ),
    'integrator': Spec(
        'string',
        'inner integration: auto (compiled fixed-step kernel when numba is installed), fast '
        'or reference (scipy DOP853)',
        False,
        choices=('auto', 'fast', 'reference'),
        default='auto',
    ),
}

SOURCE_PARAMS: dict[str, Spec] = {
    'joint_name': Spec('string', 'name of the published joint', False, nonempty=True),
    'min_angle': Spec('double', 'lowest angle of the cycle [rad]', False, -math.pi, math.pi),
    'max_angle': Spec('double', 'highest angle of the cycle [rad]', False, -math.pi, math.pi),
    'frequency_hz': Spec(
        'double', 'frequency of the abduction cycle [Hz]', False, 0.0, 100.0, low_open=True
    ),
    'rate_hz': Spec(
        'double', 'JointState publishing rate [Hz]', False, 0.0, 10000.0, low_open=True
    ),
    'cycles': Spec('double', 'cycles to play; 0 runs until interrupted', False, 0.0, 1e9),
    'excitation_topics': Spec(
        'string_array',
        'topics of the excitation that follows the cycle (std_msgs/Float64, 0..1), one per '
        'muscle; [] publishes none',
        False,
    ),
    'csv_path': Spec(
        'string', 'CSV to replay by its time column instead of the cycle (columns time, '
        'position[, velocity][, excitation]; see Replaying a CSV)', False
    ),
    'excitation_constant': Spec(
        'double', 'publish this constant excitation instead of the cycle or CSV one', False,
        0.0, 1.0, nan_off=True,
    ),
    'wait_for': Spec(
        'string', 'start once a node of this name subscribes to joint_states', False,
        nonempty=True,
    ),
    'bag': Spec('string', 'rosbag2 folder or .mcap file to replay instead of the cycle', False),
    'topic': Spec('string', 'JointState topic of the bag to replay; empty: the only one', False),
    'loop': Spec('bool', 'replay the bag again and again, stamps going on forward', False),
    'wait_for_subscriber_s': Spec(
        'double', 'longest wait for that subscriber; then it starts anyway, with a warning, '
        'or exits 1 with require_subscriber [s]',
        False, 0.0, 3600.0,
    ),
    'require_subscriber': Spec(
        'bool', 'exit 1 instead of starting when that subscriber has not come within '
        'wait_for_subscriber_s; the start then also waits until that node reports in '
        '/diagnostics that it sees this publisher, so that no sample is lost', False,
    ),
}


#: The default model of the node, the launch file and the commands: the anatomical preset.
DEFAULT_CONFIG = 'shoulder.yaml'
#: The thesis' deltoid (section 6.6), for ``validate`` and the thesis figures.
THESIS_CONFIG = 'deltoid.yaml'


def node_setting(params: dict, name: str):
    """Return the checked value of node setting ``name`` from ``params``, or its default."""
    spec = NODE_PARAMS[name]
    value = params.get(name)
    return coerce(name, spec, spec.default if value is None else value)


def default_config_path(name: str = DEFAULT_CONFIG) -> str:
    """Return config/<name> of the source tree, or of the installed share directory."""
    here = os.path.dirname(os.path.abspath(__file__))
    src = os.path.join(os.path.dirname(here), 'config', name)
    if os.path.exists(src):
        return src
    try:
        from ament_index_python.packages import get_package_share_directory

        return os.path.join(get_package_share_directory('thickwrap_ros'), 'config', name)
    except Exception:  # noqa: BLE001 - no ROS index: fall back to the source path
        return src


def thesis_config_path() -> str:
    """Return the thesis preset, ``config/deltoid.yaml`` (``validate``, the thesis figures)."""
    return default_config_path(THESIS_CONFIG)


def load_parameters(path: str | None = None, node_name: str = NODE_NAME) -> dict:
    """
    Return the ``ros__parameters`` of a params file for a node, as a nested mapping.

    Entries under ``/**`` apply to any node; entries under the node's own name (with or
    without a leading slash) are laid over them.
    """
    path = path or default_config_path()
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: expected a mapping of node names to ros__parameters')
    out: dict = {}
    found = False
    for key in ('/**', node_name, '/' + node_name):
        block = data.get(key)
        if isinstance(block, dict) and isinstance(block.get('ros__parameters'), dict):
            out.update(block['ros__parameters'])
            found = True
    if not found:
        raise ConfigError(
            f'{path}: no "/**:" or "{node_name}:" entry with ros__parameters '
            f'(keys: {", ".join(map(str, data))})'
        )
    return out


def excitation_topics(path: str) -> list[str]:
    """Return ``<muscle>/excitation`` for every muscle a params file lists, in its order."""
    names = load_parameters(path).get('muscles') or []
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ConfigError(f'{path}: muscles must be a list of names, got {names!r}')
    return [f'{n}/excitation' for n in names]


def load_model(path: str | None = None, solve: bool = True) -> ModelFile:
    """
    Return the checked model of a params file (default: config/shoulder.yaml).

    The node's own settings (``NODE_PARAMS``) may stand beside the model. With ``solve``,
    every muscle must also pass the trial solve over the joint's range
    (``model_file.check_solvable``), as the node requires.
    """
    path = path or default_config_path()
    try:
        mf = from_parameters(load_parameters(path), node_keys=NODE_PARAMS)
        if solve:
            for m in mf.muscles:
                check_solvable(m)
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(path) else f'{path}: {msg}') from None
    return mf


def load_muscles(path: str | None = None) -> list[MuscleSpec]:
    """Return the checked muscles of a params file (default: config/shoulder.yaml)."""
    return list(load_model(path).muscles)


def parameter_table_markdown() -> str:
    """Return the README's parameter tables, generated from the specs above."""
    defaults = load_parameters(default_config_path())
    source = load_parameters(default_config_path('abduction_source.yaml'), SOURCE_NAME)
    surface, muscle = defaults['surfaces'][0], defaults['muscles'][0]

    def rows(specs: dict, values: dict, prefix: str = '') -> list[str]:
        out = []
        for key, s in specs.items():
            v = values.get(key)
            shown = ', '.join(map(str, v)) if isinstance(v, (list, tuple)) else v
            shown = '–' if shown is None else f'`{shown}`'
            when = 'yes' if s.runtime else 'no (read-only)'
            out.append(
                f'| `{prefix}{key}` | {s.kind} | {shown} | {s.allowed()} | {when} | '
                f'{s.description} |'
            )
        return out

    head = [
        '| parameter | type | default | allowed | runtime | description |',
        '| --- | --- | --- | --- | --- | --- |',
    ]
    return '\n'.join(
        [
            '### thickwrap_node',
            '',
            *head,
            *rows(NODE_PARAMS, {k: s.default for k, s in NODE_PARAMS.items()}),
            '',
            f'The model (`thickwrap_ros/model_file.py`; defaults from `config/{DEFAULT_CONFIG}`; '
            'a muscle has the fields of its profile only, a surface those of its shape):',
            '',
            *head,
            *rows(KEYS['joint'], defaults['joint'], 'joint.'),
            *rows({'surfaces': KEYS['file']['surfaces']}, defaults),
            *rows(KEYS['<surface>'], defaults[surface], '<surface>.'),
            *rows({'muscles': KEYS['file']['muscles']}, defaults),
            *rows(KEYS['<muscle>'], defaults[muscle], '<muscle>.'),
            '',
            '### abduction_source (`config/abduction_source.yaml`)',
            '',
            *head,
            *rows(SOURCE_PARAMS, source),
        ]
    )

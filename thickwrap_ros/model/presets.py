"""
The shipped params files and how a params file is read, without ROS.

- ``default_config_path``: ``config/<name>`` of the source tree or of the installed share
  directory; the default preset is ``config/shoulder.yaml`` (``DEFAULT_CONFIG``), the
  thesis' deltoid ``config/deltoid.yaml`` (``THESIS_CONFIG``);
- ``load_parameters``: the ``ros__parameters`` a params file gives a node (``/**`` and the
  node's own name);
- ``load_model``, ``load_muscles``: the checked model of a params file, with the trial
  solve the node requires (``model_file.check_solvable``);
- ``node_setting``: one of the node's own settings from a params file, or its default.

Every value is checked against its ``schema`` Spec by ``spec.coerce``, which raises
``ConfigError`` with the parameter's name and the reason.
"""

from __future__ import annotations

import os

from .model_file import check_solvable, from_parameters, ModelFile, MuscleSpec, read_yaml
from .schema import NODE_NAME, NODE_PARAMS
from .spec import coerce, ConfigError

#: The default model of the node, the launch file and the commands: the anatomical preset.
DEFAULT_CONFIG = 'shoulder.yaml'
#: The thesis' deltoid (section 6.6), for ``validate`` and the thesis figures.
THESIS_CONFIG = 'deltoid.yaml'


def node_setting(params: dict, name: str):
    """Return the checked value of node setting ``name`` from ``params``, or its default."""
    spec = NODE_PARAMS[name]
    value = params.get(name)
    return coerce(name, spec, spec.default if value is None else value)


def share_directory() -> str:
    """
    Return the folder that holds ``config/``: the source tree, or the installed share folder.

    An install (colcon's or pip's) puts the package at ``<prefix>/lib/pythonX.Y/site-packages``
    and its data at ``<prefix>/share/thickwrap_ros``, which is where ``ros2 pkg prefix`` and
    ament's index find it too.
    """
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    source = os.path.dirname(package)
    if os.path.isdir(os.path.join(source, 'config')):
        return source
    parts = package.split(os.sep)
    if 'lib' in parts:
        prefix = os.sep.join(parts[: len(parts) - 1 - parts[::-1].index('lib')])
        installed = os.path.join(prefix, 'share', 'thickwrap_ros')
        if os.path.isdir(os.path.join(installed, 'config')):
            return installed
    return source


def config_directory() -> str:
    """
    Return ``config/`` of the source tree or of the installed share folder.

    The node takes a relative ``points_file`` from it: it receives parameters, not a file.
    """
    return os.path.join(share_directory(), 'config')


def default_config_path(name: str = DEFAULT_CONFIG) -> str:
    """Return ``config/<name>`` of the source tree, or of the installed share folder."""
    return os.path.join(share_directory(), 'config', name)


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
        mf = from_parameters(load_parameters(path), node_keys=NODE_PARAMS,
                             base_dir=os.path.dirname(os.path.abspath(path)))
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

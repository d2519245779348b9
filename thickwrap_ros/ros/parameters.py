"""
Declaring the parameter table (``config.Spec``) on an rclpy node.

Every parameter is declared with ``dynamic_typing=True``, so that rclpy accepts an integer
literal for a double (``rate_hz:=100``); :func:`config.coerce` then converts and
range-checks every value, at start and at runtime, with one message per failure. Parameters
that may not change at runtime are ``read_only`` in their descriptor, and rclpy refuses
them.
"""

from __future__ import annotations

import re

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import yaml

from ..model.spec import coerce, ConfigError, Spec

#: Parameters that rclpy or rcl declare by themselves.
BUILT_IN = ('use_sim_time', 'start_type_description_service')


def descriptor(spec: Spec) -> ParameterDescriptor:
    """Return the descriptor of a spec: description with allowed values, read-only flag."""
    return ParameterDescriptor(
        description=f'{spec.description}; {spec.kind}, allowed {spec.allowed()}',
        read_only=not spec.runtime,
        dynamic_typing=True,
    )


def declare(node, name: str, spec: Spec, default):
    """Declare one parameter; return its checked value or raise ConfigError naming it."""
    return coerce(name, spec, declare_raw(node, name, spec, default))


def declare_raw(node, name: str, spec: Spec, default):
    """Declare one parameter; return its value unchecked (None when it has none)."""
    try:
        return node.declare_parameter(name, default, descriptor(spec)).value
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types here
        raise ConfigError(f'{name}: {exc}') from None


def overrides(node) -> dict:
    """Return the parameter values given to the node (params files and -p), by name."""
    return {k: p.value for k, p in getattr(node, '_parameter_overrides', {}).items()}


def unknown_overrides(node) -> list[str]:
    """Return the names given to the node (params files, -p) that it has not declared."""
    declared = set(node._parameters)
    return sorted(
        k
        for k in overrides(node)
        if k not in declared and k not in BUILT_IN and not k.startswith('qos_overrides.')
    )


class NamesUnknownParameters:
    """
    Node mix-in: setting an undeclared parameter is refused with a reason that names it.

    rclpy's own refusal reads ``Invalid access to undeclared parameter(s): []`` (the list it
    prints is an exhausted generator), which names nothing.
    """

    def set_parameters_atomically(self, parameter_list):
        for prm in parameter_list:
            if not self.has_parameter(prm.name):
                return SetParametersResult(successful=False, reason=self._unknown(prm.name))
        return super().set_parameters_atomically(parameter_list)

    def _unknown(self, name: str) -> str:
        head = name.partition('.')[0]
        known = sorted(n for n in self._parameters if n.startswith(f'{head}.'))
        where = f' (the block {head} has: {", ".join(known)})' if known else ''
        return f'{name} is not a parameter of {self.get_name()}{where}'


def _params_files(args) -> list[str]:
    files = []
    for k, a in enumerate(args[:-1]):
        if a == '--params-file':
            files.append(args[k + 1])
    return files


def unmatched_params_files(args, fully_qualified_name: str) -> list[str]:
    """
    Return a warning for each ``--params-file`` with no entry that applies to this node.

    rcl silently ignores such a file; the usual cause is a file keyed by the old node name
    after a rename (``-r __node:=...``). An entry applies when its key, with ``*`` for one
    name token and ``**`` for any number, matches the node's fully qualified name.
    """
    out = []
    for path in _params_files(list(args or [])):
        try:
            with open(path, encoding='utf-8') as fh:
                keys = [str(k) for k in (yaml.safe_load(fh) or {})]
        except (OSError, yaml.YAMLError, AttributeError, TypeError):
            continue  # rcl reports unreadable files itself
        if not any(_key_matches(k, fully_qualified_name) for k in keys):
            out.append(
                f'params file {path} has no entry for {fully_qualified_name} (its keys: '
                f'{", ".join(keys)}); key it "/**:" to apply under any node name'
            )
    return out


def _key_matches(key: str, fqn: str) -> bool:
    key = key if key.startswith('/') else '/' + key
    if key in ('/**', fqn):
        return True
    parts = [re.escape(p).replace(r'\*', '[^/]*') for p in key.split('**')]
    return re.fullmatch('.*'.join(parts), fqn) is not None

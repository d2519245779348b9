"""
One parameter's declaration (``Spec``) and the check of its value (``coerce``), without ROS.

Every parameter of ``thickwrap_node``, of ``abduction_source`` and of the model file is
declared with a ``Spec``, in the spirit of generate_parameter_library: its type, the
description with its unit, the range or the choices, and whether it may change at runtime.
:func:`coerce` accepts an integer literal for a double (``rate_hz:=100``, or ``a1: 0`` in a
YAML file) and raises :class:`ConfigError` with the parameter's name and the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
import math


class ConfigError(ValueError):
    """A parameter value is missing, of the wrong type, or outside its allowed range."""


@dataclass(frozen=True)
class Spec:
    """One parameter: its type, meaning, allowed values and whether it may change at runtime."""

    #: 'double', 'bool', 'string', 'string_array', 'point' ([x, y] or [x, y, z]), 'vector'
    #: ([x, y, z]) or 'double_array'
    kind: str
    description: str
    runtime: bool
    low: float = -math.inf
    high: float = math.inf
    choices: tuple = ()
    nonempty: bool = False
    low_open: bool = False  # the lower bound itself is excluded
    nan_off: bool = False  # NaN is allowed and means "off"
    default: object = None  # the value when none is given (None: required, or from a file)

    def allowed(self) -> str:
        """Describe the allowed values in words."""
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.kind in ('double', 'point', 'vector', 'double_array'):
            lo = '(' if self.low_open else '['
            return f'{lo}{self.low:g}, {self.high:g}]' + (' or NaN (off)' if self.nan_off else '')
        if self.kind == 'bool':
            return 'true or false'
        return 'non-empty' if self.nonempty else 'any'


def _check_number(where: str, spec: Spec, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{where} must be a number, got {value!r}')
    v = float(value)
    if spec.nan_off and math.isnan(v):
        return v
    below = v <= spec.low if spec.low_open else v < spec.low
    if not math.isfinite(v) or below or v > spec.high:
        raise ConfigError(f'{where} must lie in {spec.allowed()}, got {value!r}')
    return v


def coerce(where: str, spec: Spec, value):
    """Return ``value`` converted to the spec's type, or raise ConfigError naming ``where``."""
    if value is None and spec.kind == 'string_array':  # ROS gives an empty list as no value
        if spec.nonempty:
            raise ConfigError(f'{where} must list at least one name')
        return []
    if value is None:
        raise ConfigError(f'{where} has no value (it is required: {spec.description})')
    if spec.kind == 'double':
        return _check_number(where, spec, value)
    if spec.kind in ('point', 'vector'):
        sizes = (2, 3) if spec.kind == 'point' else (3,)
        if (isinstance(value, (str, bytes)) or not hasattr(value, '__len__')
                or len(value) not in sizes):
            form = '[x, y] or [x, y, z]' if spec.kind == 'point' else '[x, y, z]'
            raise ConfigError(f'{where} must be a list {form} of numbers, got {value!r}')
        return tuple(_check_number(f'{where}[{k}]', spec, v) for k, v in enumerate(value))
    if spec.kind == 'double_array':
        if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
            raise ConfigError(f'{where} must be a list of numbers, got {value!r}')
        return tuple(_check_number(f'{where}[{k}]', spec, v) for k, v in enumerate(value))
    if spec.kind == 'string':
        if not isinstance(value, str):
            raise ConfigError(f'{where} must be a string, got {value!r}')
        if spec.nonempty and not value.strip():
            raise ConfigError(f'{where} must not be empty')
        if spec.choices and value not in spec.choices:
            raise ConfigError(f'{where} must be {spec.allowed()}, got {value!r}')
        return value
    if spec.kind == 'bool':
        if not isinstance(value, bool):
            raise ConfigError(f'{where} must be true or false, got {value!r}')
        return value
    if spec.kind == 'string_array':
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f'{where} must be a list of strings, got {value!r}')
        value = [str(v) for v in value]
        if spec.nonempty and not value:
            raise ConfigError(f'{where} must list at least one name')
        return value
    raise AssertionError(spec.kind)

"""
The one table of a muscle's per-sample outputs: name, type, unit, meaning, source.

Every list of output fields derives from ``FIELDS``, in its order, which is the order of
``thickwrap_msgs/MuscleState`` (a test pins the message to it):

- ``channel.Reading`` holds each field under ``Field.reading``;
- the node's ``MuscleState`` and ``process``' table columns are the fields by ``name``;
- the Rerun series (``series/<name>/<muscle>``) are the ``NUMERIC`` fields;
- the compiled per-sample loop writes the ``NUMERIC`` fields into a row of floats, column
  ``Out.<NAME>`` (``Out.LENGTH``, ...), so that no place counts columns by hand.
"""

from __future__ import annotations

import enum
from typing import NamedTuple


class Field(NamedTuple):
    """One output field of a sample."""

    name: str  # the MuscleState field, table column and Rerun series
    kind: str  # 'float64', 'bool', 'uint8' or 'string' (the message's type)
    unit: str  # SI unit, '-' for none
    description: str
    reading: str  # the attribute of ``channel.Reading`` that holds it


FIELDS = (
    Field('joint_position', 'float64', 'rad', 'joint angle the state was computed from',
          'theta'),
    Field('joint_velocity', 'float64', 'rad/s',
          'joint velocity used: from the JointState, else estimated', 'theta_dot'),
    Field('length', 'float64', 'm', 'centerline (musculotendon) length l = l0 (1 + strain)',
          'length'),
    Field('length_rate', 'float64', 'm/s', 'dl/dt = -moment_arm * joint_velocity',
          'length_rate'),
    Field('moment_arm', 'float64', 'm',
          '-dl/dtheta, the lever of the force: torque = force * moment_arm', 'moment_arm'),
    Field('line_of_action_moment_arm', 'float64', 'm',
          'signed distance from the joint centre to the free line B->I',
          'line_of_action_moment_arm'),
    Field('strain', 'float64', '-', 'longitudinal strain epsilon', 'strain'),
    Field('excitation', 'float64', '-', 'neural excitation u, the input, 0..1', 'excitation'),
    Field('activation', 'float64', '-', 'activation a after first-order dynamics, 0..1',
          'activation'),
    Field('force', 'float64', 'N', 'Hill muscle force along the tendon', 'force'),
    Field('passive_force', 'float64', 'N', 'passive part of force', 'passive_force'),
    Field('torque', 'float64', 'N m', 'joint torque = force * moment_arm, positive abducts',
          'torque'),
    Field('normalized_fiber_length', 'float64', '-', 'fibre length / optimal fibre length',
          'normalized_fiber_length'),
    Field('in_contact', 'bool', '-', 'true when the muscle wraps the surface', 'in_contact'),
    Field('wrap_angle', 'float64', 'rad', 'rotation of the surface normal from A to B',
          'wrap_angle'),
    Field('status', 'uint8', '-', 'OK, OUT_OF_RANGE, SOLVER_FAILED or BAD_INPUT', 'status'),
    Field('status_message', 'string', '-', 'empty when OK; the reason otherwise', 'message'),
)

#: The float fields, in table order: the Rerun series and the compiled loop's output row.
NUMERIC = tuple(f for f in FIELDS if f.kind == 'float64')
#: Names of the float fields.
NUMERIC_NAMES = tuple(f.name for f in NUMERIC)
#: The ``channel.Reading`` attributes of the float fields, in table order.
NUMERIC_READING = tuple(f.reading for f in NUMERIC)

#: Column of each float field in the compiled loop's output row (``Out.LENGTH``, ...).
Out = enum.IntEnum('Out', [f.name.upper() for f in NUMERIC], start=0)


def by_name(name: str) -> Field:
    """Return the field named ``name`` (KeyError names the known ones)."""
    for f in FIELDS:
        if f.name == name:
            return f
    raise KeyError(f'{name!r} is not an output field ({", ".join(f.name for f in FIELDS)})')


def numeric_values(reading) -> tuple:
    """Return a reading's float fields in table order (a Rerun sample's ``values``)."""
    return tuple(getattr(reading, a) for a in NUMERIC_READING)

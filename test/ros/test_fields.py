"""The output-field table (``solver.fields``) against the message, the reading and the row."""

import dataclasses

from thickwrap_msgs.msg import MuscleState
from thickwrap_ros.ros import conversion
from thickwrap_ros.solver.channel import Reading, Status
from thickwrap_ros.solver.fields import FIELDS, NUMERIC, numeric_values, Out

#: The message's type of each kind of the table.
ROS_TYPES = {'float64': 'double', 'bool': 'boolean', 'uint8': 'uint8', 'string': 'string'}


def test_the_message_has_the_fields_of_the_table_in_its_order():
    fields = MuscleState.get_fields_and_field_types()
    assert list(fields)[:2] == ['header', 'name']
    assert [(n, t) for n, t in fields.items()][2:] == [
        (f.name, ROS_TYPES[f.kind]) for f in FIELDS]


def test_every_field_has_a_reading_attribute_a_unit_and_a_description():
    attributes = [f.name for f in dataclasses.fields(Reading)]
    for f in FIELDS:
        assert f.reading in attributes, f.name
        assert f.unit and f.description, f.name
    # the float fields follow the stamp in table order: the compiled row fills them by position
    assert attributes[3:3 + len(NUMERIC)] == [f.reading for f in NUMERIC]
    # the compiled loop's row: one column per float field, in table order
    assert [c.name for c in Out] == [f.name.upper() for f in NUMERIC]
    assert [int(c) for c in Out] == list(range(len(NUMERIC)))


def test_the_conversion_writes_every_field_from_its_reading_attribute():
    numeric = list(NUMERIC)
    probe = Reading(Status.SOLVER_FAILED, 'probe', 0.0, in_contact=True, **{
        f.reading: 1.0 + k for k, f in enumerate(numeric)})
    msg = conversion.to_state(probe, MuscleState().header.stamp, 'frame', 'm')
    for k, f in enumerate(numeric):
        assert getattr(msg, f.name) == 1.0 + k, f.name
    assert msg.status == Status.SOLVER_FAILED and msg.status_message == 'probe'
    assert msg.in_contact is True
    assert numeric_values(probe) == tuple(1.0 + k for k in range(len(numeric)))


def test_the_serialized_state_and_torque_are_rclpys_bytes_in_every_alignment():
    # the node publishes StateBytes / TorqueBytes; rclpy's serializer of the same messages is
    # the reference, for names, frames and status messages of every length modulo 8 (the
    # bytes have its length, and read back as the message; rclpy leaves padding unset)
    import random

    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    rng = random.Random(5)
    numeric = list(NUMERIC)
    for k in range(200):
        frame, name, joint = ('x' * rng.randrange(0, 12) for _ in range(3))
        text = rng.choice(['', 'probe', 'ü' * rng.randrange(0, 5), 'f' * rng.randrange(0, 9)])
        reading = Reading(
            rng.choice(list(Status)), text, 0.0, in_contact=rng.random() < 0.5,
            **{f.reading: rng.uniform(-1e3, 1e3) for f in numeric})
        stamp = MuscleState().header.stamp
        stamp.sec, stamp.nanosec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        msg = conversion.to_state(reading, stamp, frame, name)
        got = conversion.StateBytes(frame, name).pack(reading, stamp)
        assert len(got) == len(serialize_message(msg)), (frame, name, text)
        assert deserialize_message(got, MuscleState) == msg, (frame, name, text)
        readings = [reading, dataclasses.replace(reading, torque=rng.uniform(-5, 5))]
        msg = conversion.to_joint_torque(readings, stamp, frame, joint or 'j')
        got = conversion.TorqueBytes(frame, joint or 'j').pack(readings, stamp)
        assert len(got) == len(serialize_message(msg)), (frame, joint)
        back = deserialize_message(got, JointState)
        assert back == msg, (frame, joint)

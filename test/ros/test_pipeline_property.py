"""
Property test of the node's pipeline without DDS: it never raises and never publishes NaN.

Random parameter sets (inside and outside their ranges, wrong types) go through the node's
checks; the accepted ones get random JointState streams (stamps going back, repeated and
zero, missing joints, mismatched arrays, NaN and huge values) through the same functions
the node calls: ``joint_input.joint_sample``, ``joint_input.answer`` and ``conversion.to_state``.
``THICKWRAP_PROPERTY_EXAMPLES`` sets the example count (default 2000; the long profile is
20000).
"""

import math
import os

from hypothesis import event, given, HealthCheck, settings, strategies as st
from support import JOINT
from thickwrap_msgs.msg import MuscleState

from thickwrap_ros.model import joint_input, model_file, schema
from thickwrap_ros.model.presets import load_model, thesis_config_path
from thickwrap_ros.model.schema import NODE_PARAMS
from thickwrap_ros.model.spec import coerce, ConfigError
from thickwrap_ros.ros import conversion

EXAMPLES = int(os.environ.get('THICKWRAP_PROPERTY_EXAMPLES', '2000'))
BASE = model_file.flat(load_model(thesis_config_path()))  # every model parameter, by its full name
WILD = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e9, -1e9, 'x', True, None])
FLOAT_FIELDS = [n for n, t in MuscleState.get_fields_and_field_types().items() if t == 'double']


def near(key):
    """Draw values around the default: mostly accepted, sometimes not posable."""
    base, kind = BASE[key], schema.key_for(key).kind
    if kind in ('string', 'string_array'):
        return st.just(base)
    if kind == 'point':
        return st.tuples(*(st.floats(v - 0.002, v + 0.002) for v in base)).map(list)
    if not base:
        return st.floats(0.0, 0.002)
    return st.floats(*sorted((0.9 * base, 1.1 * base)))


def wrong(key):
    """Draw a value outside the range, of the wrong type, or missing."""
    spec = schema.key_for(key)
    if spec.kind in ('string', 'string_array'):
        return st.one_of(WILD, st.just(''), st.just('wedge'), st.just([]))
    if spec.kind == 'point':
        return st.one_of(st.lists(WILD, max_size=3), WILD)
    return st.one_of(WILD, st.floats(spec.low - 1.0, spec.low, exclude_max=True),
                     st.floats(spec.high, spec.high + 1.0, exclude_min=True), st.integers(-3, 3))


def params():
    around = st.fixed_dictionaries(
        {k: st.one_of(st.just(v), st.just(v), near(k)) for k, v in BASE.items()}
    )
    key = st.sampled_from(list(BASE))
    broken = st.tuples(around, key.flatmap(lambda k: st.tuples(st.just(k), wrong(k))))
    return st.one_of(around, around, broken.map(lambda t: {**t[0], t[1][0]: t[1][1]}))


sample = st.tuples(
    st.sampled_from(['next', 'next', 'next', 'same', 'back', 'zero']),  # stamp
    st.one_of(st.floats(-0.3, 1.8), st.floats(allow_nan=True, allow_infinity=True)),  # angle
    st.one_of(st.none(), st.floats(-60, 60), st.just(math.nan)),  # velocity
    st.sampled_from(['joint', 'joint', 'joint', 'other', 'empty', 'mismatch']),  # names
    st.one_of(st.floats(0, 1), st.floats(allow_nan=True, allow_infinity=True)),  # excitation
)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(values=params(), speed=st.one_of(st.floats(0.5, 200), st.floats(0.5, 200), WILD),
       stream=st.lists(sample, min_size=1, max_size=25))
def test_pipeline_never_raises_and_never_publishes_non_finite(values, speed, stream):
    try:
        speed = coerce('max_joint_velocity', NODE_PARAMS['max_joint_velocity'], speed)
        cfg = model_file.from_flat(values).muscles[0]
        model_file.check_solvable(cfg)  # as the node checks a muscle before it runs
    except ConfigError as exc:
        assert str(exc)  # refused, with a reason
        event('parameters refused: ' + str(exc).split(' ')[0])
        return
    event('parameters accepted')
    ch = cfg.channel(max_joint_velocity=speed)
    t = 100.0
    out = MuscleState()
    for stamp, angle, velocity, names, excitation in stream:
        t = {'next': t + 0.01, 'same': t, 'back': t - 5.0, 'zero': 0.0}[stamp]
        js_names, positions = {
            'joint': ([JOINT, 'elbow'], [angle, 0.1]),
            'other': (['finger'], [0.01]),
            'empty': ([], []),
            'mismatch': ([JOINT, 'elbow'], [angle]),
        }[names]
        velocities = [] if velocity is None else [velocity] * len(js_names)
        js = joint_input.joint_sample(js_names, positions, velocities, JOINT)
        if js is None:
            assert names in ('other', 'empty')
            continue
        reading = joint_input.answer(ch, js, t, excitation)
        msg = conversion.to_state(reading, out.header.stamp, 'shoulder', 'm', out)
        for f in FLOAT_FIELDS:
            assert math.isfinite(getattr(msg, f)), (f, reading)
        assert (msg.status == MuscleState.OK) == (msg.status_message == '')
        event(f'status {msg.status}' + (' after a restart' if reading.restarted else ''))
        assert 0.0 <= msg.excitation <= 1.0 and 0.0 <= msg.activation <= 1.0

"""
The parameter schema: every parameter of the node, of the source and of the model file.

Each is a ``spec.Spec``, in the spirit of generate_parameter_library: its type, the
description with its unit, the range or the choices, whether it may change at runtime, and,
for the node's and the source's own settings, its default (the model's defaults are the
values of the default preset, ``config/shoulder.yaml``).

- ``NODE_PARAMS``: the node's own settings; ``SOURCE_PARAMS``: ``abduction_source``'s;
- ``KEYS``: the model file, block -> key -> Spec, with ``SHAPE_FIELDS`` (a surface has
  the fields of its shape), ``PROFILE_FIELDS`` (a muscle those of its profile) and
  ``HILL_FIELDS`` (the Hill model's, those of ``solver.muscle.HillParameters``).

Adding a muscle parameter: its Spec here, its place in the formula that uses it, the
presets in ``config/``, and its prior in ``calibration.priors`` when ``fit`` may free it.
"""

from __future__ import annotations

import dataclasses
import math

from .spec import Spec
from ..solver.muscle import HillParameters

NODE_NAME = 'thickwrap_node'
#: The messages the node takes EMG from (``emg_convention``).
EMG_CONVENTIONS = ('emg', 'joint_state')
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
    'max_sample_age': Spec(
        'double',
        'a JointState that waited longer than this in the queue is dropped unanswered '
        '(dropped_stale), so that a node that cannot keep up answers the newest samples; 0 '
        'answers every sample however late [s]',
        True,
        0.0,
        3600.0,
        default=1.0,
    ),
    'rrd_path': Spec(
        'string',
        'Rerun recording: auto ($ROS_HOME/thickwrap/<node>_<start time>.rrd, ROS_HOME '
        'defaulting to ~/.ros), a path, or empty for none; an existing file is never '
        'overwritten (_1, _2, ... is appended); a path that cannot be written stops the node '
        'at start (exit 2)',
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
        'inner integration: auto (lean when numba is installed, else reference), lean '
        '(compiled straight-line DOP853 stages with the one-evaluation warm step), fast (the '
        'compiled tableau loop with full Newton) or reference (scipy DOP853)',
        False,
        choices=('auto', 'lean', 'fast', 'reference'),
        default='auto',
    ),
    'emg_topic': Spec(
        'string', 'raw EMG of the muscles that map an emg_channel (subscribed only then)',
        False, nonempty=True, default='emg',
    ),
    'emg_convention': Spec(
        'string', 'message on emg_topic: emg (thickwrap_msgs/EMG, blocks of samples) or '
        "joint_state (CEINMS-RT's sensor_msgs/JointState: channel names in name, one sample "
        'each in position)', False, choices=EMG_CONVENTIONS, default='emg',
    ),
    'emg_rate_hz': Spec(
        'double', 'sample rate of the joint_state convention, whose messages carry none '
        '[Hz]; NaN: not set (required for that convention)', False, 0.0, 1e6,
        low_open=True, nan_off=True, default=math.nan,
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


PROFILES = ('deltoid_parabola', 'cone', 'curved_parabola', 'constant')
ACTIVATION_MODELS = ('first_order', 'lloyd_besier')
SHAPES = ('ellipse', 'circle', 'outline', 'sphere', 'cylinder', 'elliptic_cylinder')
#: The shapes of the 3-D surfaces (``solver.spatial.surfaces``): a model with one is 3-D.
SPATIAL_SHAPES = ('sphere', 'cylinder', 'elliptic_cylinder')
#: The joint of a planar model (issue 26): theta turns the humerus toward -x about -z, and
#: hangs it along -y at theta = 0.
PLANAR_AXIS = (0.0, 0.0, -1.0)
PLANAR_REFERENCE = (0.0, -1.0, 0.0)
#: Range of each component of a direction (normalised when it is not of unit length).
DIRECTION_RANGE = (-100.0, 100.0)


def _d(low: float, high: float, description: str, runtime: bool = True, **kw) -> Spec:
    return Spec('double', description, runtime, low, high, **kw)


def _direction(description: str, **kw) -> Spec:
    return Spec('vector', description + '; a non-unit vector is normalised with a warning, a '
                'zero one refused [-]', True, *DIRECTION_RANGE, **kw)


#: The one table: block -> key -> Spec. 'file' holds the top-level lists; 'joint' the joint
#: block; '<surface>' and '<muscle>' stand for every name listed in ``surfaces`` and
#: ``muscles``. The names, the shape, the profile and a muscle's surface choose which
#: parameters exist, so they are read-only in the node; every value may change at runtime.
KEYS: dict[str, dict[str, Spec]] = {
    'file': {
        'surfaces': Spec(
            'string_array', 'names of the wrapping surfaces, one block each', False,
            nonempty=True,
        ),
        'muscles': Spec(
            'string_array', 'names of the muscles, one block each', False, nonempty=True
        ),
    },
    'joint': {
        'name': Spec(
            'string', 'JointState entry that drives the humerus angle theta', True,
            nonempty=True,
        ),
        'centre': Spec(
            'point', 'joint centre J [x, y] or [x, y, z] in the surface frame (two '
            'components: z = 0) [m]', True, -2.0, 2.0
        ),
        'axis': _direction(
            'joint axis [x, y, z]: theta turns the humerus about it by the right-hand rule; '
            'optional, default [0, 0, -1] (the planar model: toward -x)',
            default=PLANAR_AXIS,
        ),
        'reference': _direction(
            "joint reference [x, y, z], perpendicular to axis: the humerus' direction from J "
            'at theta = 0; optional, default [0, -1, 0]', default=PLANAR_REFERENCE,
        ),
        'min_angle': _d(-math.pi, math.pi, 'smallest valid angle theta [rad]'),
        'max_angle': _d(-math.pi, math.pi, 'largest valid angle theta [rad]'),
        'rhythm': _d(
            0.1, 1.0,
            'share of theta by which the humerus turns against O, J and the surfaces '
            '(1: theta is the angle against that bone; about 2/3 for humerothoracic '
            'elevation over a scapula that turns by the rest) [-]; optional, default 1',
        ),
    },
    '<surface>': {
        'shape': Spec(
            'string', 'planar: ellipse (a1, a2), circle (radius) or outline (points_file or '
            'points); 3-D: sphere (centre, radius), cylinder (centre, axis, radius) or '
            'elliptic_cylinder (centre, axis, major_axis, a1, a2)',
            False, choices=SHAPES,
        ),
        'a1': _d(1e-4, 1.0, 'ellipse: semi-axis along x [m], Eq. (3.10); elliptic_cylinder: '
                 'semi-axis along major_axis [m]'),
        'a2': _d(1e-4, 1.0, 'ellipse: semi-axis along y [m], Eq. (3.10); elliptic_cylinder: '
                 'semi-axis along axis x major_axis [m]'),
        'radius': _d(1e-4, 1.0, 'circle, sphere, cylinder: radius [m]'),
        'axis': _direction('cylinder, elliptic_cylinder: direction of the axis [x, y, z]'),
        'major_axis': _direction(
            'elliptic_cylinder: direction of the semi-axis a1 [x, y, z], perpendicular to axis'
        ),
        'points_file': Spec(
            'string',
            'outline: CSV of the outline points (header x,y) [m], counter-clockwise; a '
            'relative path is taken from the folder of the params file (commands) or the '
            "package's config folder in its share directory (the node)",
            False,
        ),
        'points': Spec(
            'double_array',
            'outline: the points inline, a flat list [x0, y0, x1, y1, ...] [m], '
            'counter-clockwise (instead of points_file)',
            False, -2.0, 2.0,
        ),
        'centre': Spec(
            'point', 'outline: shift of the points [x, y] [m]; sphere, cylinder, '
            'elliptic_cylinder: centre [x, y, z] (two components: z = 0) [m]; optional, '
            'default the origin', True, -2.0, 2.0,
        ),
        'scale': _d(0.1, 10.0, 'outline: scale of the points about the origin [-]; optional, '
                    'default 1'),
        'smoothing': _d(0.0, 0.01, 'outline: noise RMS of the points the fit smooths [m] (0 '
                        'interpolates); optional, default 0.001'),
    },
    '<muscle>': {
        'surface': Spec(
            'string', 'name of the surface it wraps over (one of surfaces)', False,
            nonempty=True,
        ),
        'origin': Spec(
            'point', 'origin O [x, y] or [x, y, z] (two components: z = 0), fixed [m]', True,
            -2.0, 2.0,
        ),
        'insertion_distance': _d(
            -0.5,
            2.0,
            'insertion I: distance from J along the humeral axis, positive toward the elbow '
            '(negative: above J, as the greater tubercle) [m]',
        ),
        'insertion_offset': _d(
            -0.5,
            0.5,
            'insertion I: offset across the humeral axis, along joint.reference x joint.axis '
            '(+x at theta = 0 in a planar model) [m]',
        ),
        'insertion_axial': _d(
            -0.5, 0.5, 'insertion I: offset along joint.axis [m]; optional, default 0',
            default=0.0,
        ),
        'profile': Spec(
            'string', 'thickness profile; each has its own fields (README, Parameters)', False,
            choices=PROFILES,
        ),
        'l0': _d(1e-3, 2.0, 'unstretched centerline length [m]'),
        'b0': _d(
            0.0,
            0.5,
            'deltoid_parabola: half-thickness at both ends [m], Eq. (6.52); '
            'cone: half-thickness at O [m], Eq. (3.2)',
        ),
        'bmax': _d(0.0, 0.5, 'deltoid_parabola: half-thickness at mid-length [m], Eq. (6.52)'),
        'tan_alpha': _d(-1.0, 1.0, 'cone: tan of the half-angle, Eq. (3.2), (5.1)'),
        'b_e': _d(0.0, 0.5, 'curved_parabola: half-thickness at I [m], Eq. (5.84)'),
        'lambda': _d(
            0.5, 100.0, 'curved_parabola: vertex position lambda, Eq. (5.84)', low_open=True
        ),
        'b': _d(0.0, 0.5, 'constant: half-thickness [m], Eq. (3.61)'),
        'nu': _d(
            0.0,
            0.5,
            'Poisson ratio of the lateral contraction: Eq. (6.54) for deltoid_parabola and '
            'constant, Eq. (5.88) for curved_parabola',
        ),
        'max_isometric_force': _d(1e-3, 1e5, 'Hill model: maximum isometric force [N]'),
        'optimal_fiber_length': _d(1e-3, 1.0, 'Hill model: optimal fibre length [m]'),
        'tendon_slack_length': _d(0.0, 1.0, 'Hill model: tendon slack length [m]'),
        'pennation_angle': _d(0.0, 1.2, 'Hill model: pennation at optimal fibre length [rad]'),
        'max_contraction_velocity': _d(
            0.1, 50.0, 'Hill model: maximum contraction velocity [l_opt/s]'
        ),
        'activation_time_constant': _d(1e-4, 1.0, 'activation time constant [s]'),
        'deactivation_time_constant': _d(1e-4, 1.0, 'deactivation time constant [s]'),
        'activation_model': Spec(
            'string', 'activation dynamics: first_order (the excitation through the '
            'activation and deactivation time constants) or lloyd_besier (the neural '
            'activation of Lloyd & Besier 2003 and its shape, from the EMG of '
            'emg_channel; needs one); optional', False, choices=ACTIVATION_MODELS,
            default='first_order',
        ),
        'emg_channel': Spec(
            'string', 'EMG channel that drives the muscle (a channel name of the EMG '
            'topic); empty: none, the excitation topic drives it; optional', False,
            default='',
        ),
        'emg_mvc': _d(
            0.0, 1e3, 'EMG envelope at maximum voluntary contraction, in the units of '
            'the EMG [V]; NaN: normalised by the running maximum after '
            'emg_calibration_s; optional',
            low_open=True, nan_off=True, runtime=False, default=math.nan,
        ),
        'emg_high_pass_hz': _d(
            0.0, 1e5, 'EMG: 4th-order Butterworth high-pass (DC offset, artefacts) '
            '[Hz]; below 0.45 x the sample rate; optional',
            low_open=True, runtime=False, default=30.0,
        ),
        'emg_band_upper_hz': _d(
            0.0, 1e5, 'EMG: 4th-order Butterworth low-pass after the high-pass (a '
            'band-pass, e.g. 450 Hz) [Hz]; NaN: none; optional', low_open=True,
            nan_off=True, runtime=False, default=math.nan,
        ),
        'emg_notch_hz': _d(
            0.0, 1e5, 'EMG: mains notch (50 or 60 Hz) [Hz]; NaN: none; optional',
            low_open=True, nan_off=True, runtime=False, default=math.nan,
        ),
        'emg_low_pass_hz': _d(
            0.0, 1e5, 'EMG: 4th-order Butterworth low-pass of the rectified EMG (the '
            'envelope) [Hz]; optional', low_open=True, runtime=False, default=6.0,
        ),
        'emg_calibration_s': _d(
            0.0, 3600.0, 'EMG without emg_mvc: excitation 0 for this long, then the '
            'envelope over its running maximum [s]; optional', runtime=False, default=10.0,
        ),
        'emg_delay': _d(
            0.0, 1.0, 'electromechanical delay d, applied to the excitation [s]; '
            'optional', runtime=False, default=0.015,
        ),
        'activation_tau1': _d(
            0.0, 10.0, 'lloyd_besier: first time constant, C1 = -exp(-T / tau1) at the '
            'sample period T [s]; optional', low_open=True, runtime=False, default=0.015,
        ),
        'activation_tau2': _d(
            0.0, 10.0, 'lloyd_besier: second time constant, C2 = -exp(-T / tau2) [s]; '
            'optional', low_open=True, runtime=False, default=0.060,
        ),
        'activation_shape': _d(
            -3.0, 0.0, 'lloyd_besier: shape factor A of a = (exp(A u) - 1) / (exp(A) - '
            '1) (0: linear) [-]; optional', low_open=True, runtime=False, default=-1.0,
        ),
    },
}

SHAPE_FIELDS = {
    'ellipse': ('a1', 'a2'),
    'circle': ('radius',),
    'outline': ('points_file', 'points', 'centre', 'scale', 'smoothing'),
    'sphere': ('centre', 'radius'),
    'cylinder': ('centre', 'axis', 'radius'),
    'elliptic_cylinder': ('centre', 'axis', 'major_axis', 'a1', 'a2'),
}
#: The fields of a shape that may be left out (then the surface sits at the origin).
OPTIONAL_SHAPE_FIELDS = ('centre',)
PROFILE_FIELDS = {
    'deltoid_parabola': ('b0', 'bmax', 'nu'),
    'cone': ('b0', 'tan_alpha'),
    'curved_parabola': ('b_e', 'lambda', 'nu'),
    'constant': ('b', 'nu'),
}
HILL_FIELDS = tuple(f.name for f in dataclasses.fields(HillParameters))
#: The optional keys of a muscle's EMG chain and activation model (each has its default).
EMG_FIELDS = (
    'activation_model', 'emg_channel', 'emg_mvc', 'emg_high_pass_hz', 'emg_band_upper_hz',
    'emg_notch_hz', 'emg_low_pass_hz', 'emg_calibration_s', 'emg_delay', 'activation_tau1',
    'activation_tau2', 'activation_shape',
)
#: Keys every muscle has, whatever its profile; the profile adds PROFILE_FIELDS[profile].
MUSCLE_COMMON = (
    'surface',
    'origin',
    'insertion_distance',
    'insertion_offset',
    'insertion_axial',
    'profile',
    'l0',
) + HILL_FIELDS + EMG_FIELDS


def muscle_fields(profile: str) -> tuple:
    """Return the keys of a muscle block with this profile, in the order of the schema."""
    return MUSCLE_COMMON + PROFILE_FIELDS[profile]


def key_for(name: str) -> Spec:
    """Spec of a parameter by its full ROS name: 'joint.centre', 'deltoid.l0', 'muscles'."""
    head, _, tail = name.partition('.')
    if not tail:
        return KEYS['file'][head]
    if head == 'joint':
        return KEYS['joint'][tail]
    block = KEYS['<surface>'] if tail in KEYS['<surface>'] else KEYS['<muscle>']
    return block[tail]


#: The profile field that sets the thickness at O (u = 0) and at I (u = l0).
END_FIELDS = {
    'deltoid_parabola': ('b0', 'b0'),
    'cone': ('b0', 'tan_alpha'),
    'curved_parabola': ('b_e', 'b_e'),
    'constant': ('b', 'b'),
}

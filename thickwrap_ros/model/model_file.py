"""
The model file: one joint, shared surfaces and several muscles, as a ROS params file.

A ROS params file has no lists of mappings, so the schema is names plus one block per name
(``config/deltoid.yaml``, ``config/shoulder.yaml``)::

    /**:
      ros__parameters:
        joint: {name: shoulder_abduction, centre: [x, y], min_angle: .., max_angle: ..}
        surfaces: [humeral_head]
        humeral_head: {shape: ellipse, a1: .., a2: ..}      # or shape: circle, radius: ..
                                                            # or shape: outline (below)
        muscles: [middle_deltoid, supraspinatus]
        middle_deltoid:
          surface: humeral_head
          origin: [x, y]
          insertion_distance: ..     # along the humeral axis from J [m]
          insertion_offset: ..       # across it, positive toward +x at theta = 0 [m]
          profile: deltoid_parabola  # and that profile's own fields (PROFILE_FIELDS)
          l0: ..
          max_isometric_force: ..    # and the other Hill fields (HILL_FIELDS)

The ROS nesting gives the parameter names (``joint.name``, ``middle_deltoid.l0``). Every key
has a type, a range, a description and a runtime flag in ``schema.KEYS`` (``spec.Spec``,
the type of the node's own parameters too); a value of the wrong type or outside its range, an
unknown key, a missing key, and a listed name without a block are refused with a
``ConfigError`` naming the parameter. An integer literal is taken for a double, as the
node takes ``-p a1:=0``.

A surface of shape ``outline`` is a measured outline (``solver.outline``): its points (x, y)
[m], counter-clockwise, in a CSV file with the header ``x,y`` (``points_file``) or inline as
a flat list (``points: [x0, y0, x1, y1, ...]``, a params file has no lists of pairs), with
an optional ``centre`` (shift, default [0, 0]), ``scale`` (default 1) and ``smoothing``
(the noise RMS [m] the fit smooths, default 0.001; 0 interpolates). A relative
``points_file`` is taken from ``base_dir``: the folder of the params file for the commands
that read one (``load``), the package's share directory for the node.

The frame is the thesis' (section 6.6): the ellipse and the circle are centred at the
origin, theta is the angle of the humeral axis from the downward vertical, positive toward
-x, and the insertion is I = J + d (-sin theta, -cos theta) + o (cos theta, -sin theta)
(``solver.drives.HumerusDrive``).

A 3-D model (issue 26) adds ``joint.axis`` and ``joint.reference``, the shapes ``sphere``,
``cylinder`` and ``elliptic_cylinder``, three-component points and a muscle's
``insertion_axial``; a planar file is the special case axis [0, 0, -1], reference
[0, -1, 0], z = 0, and loads as before. ``spatial_file`` says which muscle is 3-D and
builds its ``solver.spatial`` model; ``MuscleSpec.model``, ``tracker`` and ``channel`` give
the 3-D solver's for a 3-D muscle.

``load`` returns a frozen ``ModelFile``; ``ModelFile.model(name)`` builds the solver's
``Model`` and ``ModelFile.hill(name)`` the ``HillParameters`` of a muscle. ``dump`` writes
a ``ModelFile`` back in the same schema. No ROS import: the node, ``sweep`` and ``fit``
all read the file through this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
import math
import os

import yaml

from . import spatial_file
from .schema import (
    EMG_FIELDS,
    END_FIELDS,
    HILL_FIELDS,
    KEYS,
    muscle_fields,
    NODE_PARAMS,
    OPTIONAL_SHAPE_FIELDS,
    PLANAR_AXIS,
    PLANAR_REFERENCE,
    PROFILE_FIELDS,
    SHAPE_FIELDS,
    SPATIAL_SHAPES,
)
from .spec import coerce, ConfigError, Spec
from ..solver.channel import MAX_JOINT_VELOCITY, MuscleChannel
from ..solver.drives import HumerusDrive
from ..solver.muscle import HillParameters
from ..solver.outline import DEFAULT_SMOOTHING, Outline, OutlineError
from ..solver.pose import Model
from ..solver.spatial.tracker3d import integrator_of, Tracker3D
from ..solver.surface import Ellipse, Surface
from ..solver.thickness import cone, constant, curved_parabola, deltoid_parabola, Profile
from ..solver.tracker import Tracker

WILDCARD = '/**'
PARAMS = 'ros__parameters'
#: Samples of the angle range at which the insertion must lie outside the surface.
INSERTION_CHECKS = 65
#: Angles of the trial solve that a muscle must pass before the node accepts it.
TRIAL_ANGLES = 33


#: A model-file error is a parameter error: it names the parameter.
ModelFileError = ConfigError


def _check(name: str, key: Spec, value):
    """Convert and check one value; ConfigError names the parameter."""
    out = coerce(name, key, value)
    if key.kind == 'string_array':
        for v in out:
            if not v or '.' in v or '/' in v:
                raise ModelFileError(f'{name}: {v!r} is not a valid name')
        if len(set(out)) != len(out):
            raise ModelFileError(f'{name} lists a name twice: {out!r}')
        out = tuple(out)
    return out


@dataclass(frozen=True)
class Joint:
    name: str
    centre: tuple  # (x, y), or (x, y, z) with z != 0 [m]
    min_angle: float  # [rad]
    max_angle: float  # [rad]
    rhythm: float = 1.0  # humerus turn per unit theta [-]
    axis: tuple = PLANAR_AXIS  # unit; theta turns the humerus about it (right-hand rule)
    reference: tuple = PLANAR_REFERENCE  # unit, perpendicular to axis: the humerus at theta = 0

    def spatial_keys(self) -> dict:
        """Return axis and reference when they are not the planar model's (else nothing)."""
        return {k: list(getattr(self, k)) for k, v in
                (('axis', PLANAR_AXIS), ('reference', PLANAR_REFERENCE))
                if tuple(getattr(self, k)) != v}


@dataclass(frozen=True)
class SurfaceSpec:
    name: str
    shape: str  # one of schema.SHAPES
    a1: float = 0.0  # semi-axes [m]; a circle, sphere, cylinder has a1 = a2 = radius
    a2: float = 0.0  # (0 for an outline)
    points: tuple = ()  # outline: the points as read, flat (x0, y0, x1, y1, ...) [m]
    points_file: str = ''  # outline: the file as written in the params file ('' inline)
    points_path: str = ''  # outline: the file read, resolved
    centre: tuple = (0.0, 0.0)  # outline: shift; a 3-D shape: its centre [m]
    scale: float = 1.0  # outline: scale [-]
    smoothing: float = DEFAULT_SMOOTHING  # outline: noise RMS the fit smooths [m]
    axis: tuple = spatial_file.EXTRUSION_AXIS  # cylinder, elliptic_cylinder: unit axis
    major_axis: tuple = spatial_file.PLANAR_MAJOR_AXIS  # elliptic_cylinder: unit, along a1

    @property
    def spatial(self) -> bool:
        """Tell whether the shape is a 3-D one (sphere, cylinder, elliptic_cylinder)."""
        return self.shape in SPATIAL_SHAPES

    def build(self) -> Surface:
        """Return the planar surface (a 3-D shape has none: ``build3d``)."""
        if self.spatial:
            raise ModelFileError(f'{self.name}: a {self.shape} is a 3-D surface; it has no '
                                 'planar form')
        if self.shape == 'outline':
            return _outline(self.points, self.smoothing, self.centre, self.scale)
        return Ellipse(self.a1, self.a2)

    def build3d(self):
        """Return the 3-D surface (``spatial_file.surface``)."""
        return spatial_file.surface(self)

    def block(self) -> dict:
        if self.shape in ('sphere', 'cylinder'):
            out = {'shape': self.shape, 'centre': list(self.centre)}
            if self.shape == 'cylinder':
                out['axis'] = list(self.axis)
            return {**out, 'radius': self.a1}
        if self.shape == 'elliptic_cylinder':
            return {'shape': self.shape, 'centre': list(self.centre), 'axis': list(self.axis),
                    'major_axis': list(self.major_axis), 'a1': self.a1, 'a2': self.a2}
        if self.shape == 'circle':
            return {'shape': 'circle', 'radius': self.a1}
        if self.shape == 'outline':
            where = ({'points_file': self.points_file} if self.points_file
                     else {'points': list(self.points)})
            return {'shape': 'outline', **where, 'centre': list(self.centre),
                    'scale': self.scale, 'smoothing': self.smoothing}
        return {'shape': 'ellipse', 'a1': self.a1, 'a2': self.a2}


@lru_cache(maxsize=32)
def _outline(points: tuple, smoothing: float, centre: tuple, scale: float) -> Outline:
    """Fit an outline once per set of values (a fit, a sweep and a node build it often)."""
    pairs = [points[k:k + 2] for k in range(0, len(points), 2)]
    return Outline(pairs, smoothing, centre, scale)


def read_points(path: str, where: str) -> tuple:
    """
    Return the points of an outline CSV file, flat (x0, y0, x1, y1, ...) [m].

    The file has the header ``x,y`` and one point a line; blank lines and lines starting
    with # are skipped. ModelFileError names ``where``, the file, the line and the reason.
    """
    try:
        with open(path, encoding='utf-8') as fh:
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f'{where}: cannot read {path}: {exc}') from None
    out, header = [], False
    for k, line in enumerate(lines, 1):
        text = line.strip()
        if not text or text.startswith('#'):
            continue
        cells = [c.strip() for c in text.split(',')]
        if not header:
            if cells != ['x', 'y']:
                raise ModelFileError(f'{where}: {path}: line {k}: expected the header x,y, '
                                     f'got {text!r}')
            header = True
            continue
        try:
            x, y = (float(c) for c in cells)
        except ValueError:
            raise ModelFileError(f'{where}: {path}: line {k}: expected two numbers x,y [m], '
                                 f'got {text!r}') from None
        out += [x, y]
    if not header:
        raise ModelFileError(f'{where}: {path}: no header x,y')
    return tuple(out)


@dataclass(frozen=True)
class ProfileSpec:
    kind: str  # one of PROFILES
    l0: float
    fields: tuple  # ((name, value), ...) in the order of PROFILE_FIELDS[kind]

    def value(self, name: str) -> float:
        return dict(self.fields)[name]

    def build(self) -> Profile:
        f = dict(self.fields)
        if self.kind == 'deltoid_parabola':
            return deltoid_parabola(f['b0'], f['bmax'], self.l0, f['nu'])
        if self.kind == 'cone':
            return cone(f['b0'], f['tan_alpha'], self.l0)
        if self.kind == 'curved_parabola':
            return curved_parabola(f['b_e'], f['lambda'], self.l0, f['nu'])
        return constant(f['b'], self.l0, f['nu'])

    def max_half_thickness(self, points: int = 41) -> float:
        """Return the largest unstretched half-thickness along [0, l0] [m] (sampled)."""
        prof = self.build()
        return max(prof.unstretched(self.l0 * k / (points - 1)) for k in range(points))


def _off(v: float):
    """Return None for NaN (a key that is off), else the value."""
    return None if math.isnan(v) else v


@dataclass(frozen=True)
class EMGMap:
    """
    A muscle's activation model and EMG chain: the optional keys ``schema.EMG_FIELDS``.

    ``emg_channel`` empty: the muscle is driven by its excitation topic. NaN in ``emg_mvc``,
    ``emg_band_upper_hz`` and ``emg_notch_hz`` means off (the running maximum, no band
    edge, no notch). The defaults are the schema's. The chain itself is ``solver.emg``'s,
    at the stream's sample rate.
    """

    activation_model: str = KEYS['<muscle>']['activation_model'].default
    emg_channel: str = KEYS['<muscle>']['emg_channel'].default
    emg_mvc: float = KEYS['<muscle>']['emg_mvc'].default  # [V]
    emg_high_pass_hz: float = KEYS['<muscle>']['emg_high_pass_hz'].default
    emg_band_upper_hz: float = KEYS['<muscle>']['emg_band_upper_hz'].default
    emg_notch_hz: float = KEYS['<muscle>']['emg_notch_hz'].default
    emg_low_pass_hz: float = KEYS['<muscle>']['emg_low_pass_hz'].default
    emg_calibration_s: float = KEYS['<muscle>']['emg_calibration_s'].default
    emg_delay: float = KEYS['<muscle>']['emg_delay'].default  # [s]
    activation_tau1: float = KEYS['<muscle>']['activation_tau1'].default  # [s]
    activation_tau2: float = KEYS['<muscle>']['activation_tau2'].default  # [s]
    activation_shape: float = KEYS['<muscle>']['activation_shape'].default

    @property
    def mapped(self) -> bool:
        """Tell whether an EMG channel drives the muscle."""
        return bool(self.emg_channel)

    @property
    def lloyd_besier(self) -> bool:
        """Tell whether the EMG chain's activation drives the Hill model directly."""
        return self.activation_model == 'lloyd_besier'

    def settings(self, rate_hz: float):
        """Return the chain's ``solver.emg.EMGSettings`` at ``rate_hz`` (ValueError: why not)."""
        from ..solver.emg import EMGSettings  # scipy.signal: seconds to import on a small machine

        return EMGSettings(
            rate_hz=rate_hz, high_pass_hz=self.emg_high_pass_hz,
            low_pass_hz=self.emg_low_pass_hz, band_upper_hz=_off(self.emg_band_upper_hz),
            notch_hz=_off(self.emg_notch_hz), mvc=_off(self.emg_mvc),
            calibration_s=self.emg_calibration_s, delay_s=self.emg_delay,
            tau1_s=self.activation_tau1, tau2_s=self.activation_tau2,
            shape_factor=self.activation_shape,
        )

    def block(self) -> dict:
        """Return the keys that differ from their defaults (NaN equals NaN here)."""
        out = {}
        for k in EMG_FIELDS:
            v, d = getattr(self, k), KEYS['<muscle>'][k].default
            same = v == d or (isinstance(v, float) and math.isnan(v) and math.isnan(d))
            if not same:
                out[k] = v
        return out


def emg_map(name: str, block: dict) -> EMGMap:
    """
    Return muscle ``name``'s EMGMap from its block (only the EMG keys are read).

    An absent key (or one without a value) takes its default; each value is checked as
    the loader checks it, and the keys against each other.
    """
    table = KEYS['<muscle>']
    v = {k: table[k].default if block.get(k) is None else _check(f'{name}.{k}', table[k], block[k])
         for k in EMG_FIELDS}
    m = EMGMap(**v)
    if m.lloyd_besier and not m.mapped:
        raise ModelFileError(
            f'{name}.activation_model = lloyd_besier needs {name}.emg_channel (the EMG '
            'channel whose envelope it filters); without EMG use first_order'
        )
    upper = m.emg_band_upper_hz
    if not math.isnan(upper) and upper <= m.emg_high_pass_hz:
        raise ModelFileError(
            f'{name}.emg_band_upper_hz = {upper:g} Hz is not above {name}.emg_high_pass_hz '
            f'= {m.emg_high_pass_hz:g} Hz'
        )
    if m.emg_channel != m.emg_channel.strip():
        raise ModelFileError(f'{name}.emg_channel = {m.emg_channel!r} has leading or '
                             'trailing spaces')
    return m


@dataclass(frozen=True)
class MuscleSpec:
    name: str
    surface: SurfaceSpec
    joint: Joint
    origin: tuple
    insertion_distance: float
    insertion_offset: float
    profile: ProfileSpec
    hill: HillParameters
    emg: EMGMap = field(default_factory=EMGMap)
    insertion_axial: float = 0.0  # insertion I: along joint.axis [m]

    @property
    def spatial(self) -> bool:
        """Tell whether the muscle is 3-D and goes to the 3-D solver (``spatial_file``)."""
        return spatial_file.is_spatial(self)

    def drive(self):
        """Return the planar ``HumerusDrive``, or for a 3-D muscle the ``JointDrive``."""
        if self.spatial:
            return spatial_file.drive(self)
        return HumerusDrive(
            self.origin,
            self.joint.centre,
            self.insertion_distance,
            self.insertion_offset,
            self.joint.rhythm,
        )

    def model(self, integrator: str = 'auto'):
        """
        Return the solver's description of this muscle: surface, profile and drive.

        A planar muscle: the planar ``Model``; a 3-D one: ``solver.spatial``'s ``Model3D``
        (its reference path; ``integrator`` is the planar solver's choice).
        """
        if self.spatial:
            return self.model3d()
        return Model(
            self.surface.build(), self.profile.build(), self.drive(), integrator=integrator
        )

    def model3d(self):
        """Build the 3-D solver's ``Model3D`` of this muscle, planar or not."""
        return spatial_file.model(self, self.profile.build())

    def thin_model(self, integrator: str = 'auto') -> Model:
        """Build the thin string over the same geometry (b = 0, nu = 0)."""
        return self.thin().model(integrator)

    def thin(self) -> 'MuscleSpec':
        """Return the thin string of the same geometry, named ``<name>_thin``."""
        prof = ProfileSpec('constant', self.profile.l0, (('b', 0.0), ('nu', 0.0)))
        return replace(self, name=f'{self.name}_thin', profile=prof)

    @property
    def min_angle(self) -> float:
        return self.joint.min_angle

    @property
    def max_angle(self) -> float:
        return self.joint.max_angle

    def tracker(self, integrator: str = 'auto') -> Tracker:
        """
        Return a tracker that answers OUT_OF_RANGE outside the joint's angle range.

        A 3-D muscle's is the ``Tracker3D``.
        """
        j = self.joint
        if self.spatial:
            return Tracker3D(self.model(integrator), min_angle=j.min_angle, max_angle=j.max_angle,
                             integrator=integrator_of(integrator))
        return Tracker(self.model(integrator), min_angle=j.min_angle, max_angle=j.max_angle)

    def channel(
        self, integrator: str = 'auto', max_joint_velocity: float = MAX_JOINT_VELOCITY
    ) -> MuscleChannel:
        """Return the per-sample pipeline of this muscle (``solver.channel``)."""
        return MuscleChannel(
            self.model(integrator),
            self.hill,
            self.joint.min_angle,
            self.joint.max_angle,
            max_joint_velocity,
            integrator,
        )

    def block(self) -> dict:
        """Return the muscle's parameter block, as written in the model file."""
        out = {
            'surface': self.surface.name,
            'origin': list(self.origin),
            'insertion_distance': self.insertion_distance,
            'insertion_offset': self.insertion_offset,
            **({'insertion_axial': self.insertion_axial} if self.insertion_axial else {}),
            'profile': self.profile.kind,
            'l0': self.profile.l0,
        }
        out.update(self.profile.fields)
        out.update({k: getattr(self.hill, k) for k in HILL_FIELDS})
        out.update(self.emg.block())
        return out

    def with_values(self, **values) -> 'MuscleSpec':
        """Return a copy with some of the block's keys changed, checked as the loader does."""
        block = self.block()
        for k, v in values.items():
            if k not in block and k not in EMG_FIELDS and k != 'insertion_axial':
                raise ModelFileError(f'{self.name}.{k} is not a key of this muscle')
            block[k] = list(v) if isinstance(v, tuple) else v
        return _muscle(self.name, block, {self.surface.name: self.surface}, self.joint)


@dataclass(frozen=True)
class ModelFile:
    joint: Joint
    surfaces: tuple  # SurfaceSpec, in the order of ``surfaces``
    muscles: tuple  # MuscleSpec, in the order of ``muscles``

    @property
    def muscle_names(self) -> tuple:
        return tuple(m.name for m in self.muscles)

    def muscle(self, name: str) -> MuscleSpec:
        for m in self.muscles:
            if m.name == name:
                return m
        raise ModelFileError(
            f'no muscle named {name!r} in the model file (muscles: {", ".join(self.muscle_names)})'
        )

    def model(self, name: str, integrator: str = 'auto') -> Model:
        return self.muscle(name).model(integrator)

    def hill(self, name: str) -> HillParameters:
        return self.muscle(name).hill

    def with_muscle(self, spec: MuscleSpec) -> 'ModelFile':
        """
        Return a copy with the muscle of the same name replaced by ``spec``.

        When ``spec`` carries a changed joint or surface (they are shared), every muscle
        takes them and is checked again.
        """
        self.muscle(spec.name)
        joint = spec.joint
        surfaces = tuple(spec.surface if s.name == spec.surface.name else s for s in self.surfaces)
        by_name = {s.name: s for s in surfaces}
        muscles = []
        for m in self.muscles:
            if m.name == spec.name:
                muscles.append(spec)
            elif m.joint == joint and m.surface == by_name[m.surface.name]:
                muscles.append(m)
            else:
                muscles.append(_muscle(m.name, m.block(), by_name, joint))
        return ModelFile(joint, surfaces, tuple(muscles))


def _block(name: str, value) -> dict:
    if not isinstance(value, dict):
        raise ModelFileError(f'{name} must be a block of parameters, got {value!r}')
    return value


def _refuse_unknown(where: str, block: dict, allowed, hint: str = '') -> None:
    unknown = [k for k in block if k not in allowed]
    if unknown:
        names = [f'{where}.{k}' if where else str(k) for k in unknown]
        raise ModelFileError(
            f'unknown parameter {names[0]}{hint}'
            + (f' (and {", ".join(names[1:])})' if names[1:] else '')
        )


def _require(where: str, block: dict, names, table: dict) -> dict:
    out = {}
    for k in names:
        if block.get(k) is None:
            raise ModelFileError(f'missing parameter {where}.{k} ({table[k].description})')
        out[k] = _check(f'{where}.{k}', table[k], block[k])
    return out


def _joint(block) -> Joint:
    block = _block('joint', block)
    table = KEYS['joint']
    _refuse_unknown('joint', block, table)
    # optional: absent, or declared without a value
    optional = {k: table[k].default for k in ('axis', 'reference') if block.get(k) is None}
    if block.get('rhythm') is None:
        optional['rhythm'] = 1.0
    v = _require('joint', {**block, **optional}, table, table)
    if v['min_angle'] >= v['max_angle']:
        raise ModelFileError(
            f'joint.min_angle must be < joint.max_angle ({v["min_angle"]} >= {v["max_angle"]})'
        )
    axis = spatial_file.direction('joint.axis', v['axis'])
    reference = spatial_file.direction('joint.reference', v['reference'])
    spatial_file.check_joint(axis, reference)
    return Joint(v['name'], spatial_file.stored_point(v['centre']), v['min_angle'],
                 v['max_angle'], v['rhythm'], axis, reference)


def _surface(name: str, block, base_dir: str | None = None) -> SurfaceSpec:
    block = _block(name, block)
    table = KEYS['<surface>']
    shape = _require(name, block, ('shape',), table)['shape']
    fields = ('shape',) + SHAPE_FIELDS[shape]
    _refuse_unknown(name, block, fields, f' for shape {shape} (its fields: {", ".join(fields)})')
    if shape == 'outline':
        return _outline_surface(name, block, base_dir)
    if shape in SPATIAL_SHAPES:
        return _spatial_surface(name, shape, block)
    v = _require(name, block, fields, table)
    if shape == 'circle':
        return SurfaceSpec(name, shape, v['radius'], v['radius'])
    return SurfaceSpec(name, shape, v['a1'], v['a2'])


def _spatial_surface(name: str, shape: str, block: dict) -> SurfaceSpec:
    """Check a sphere, cylinder or elliptic_cylinder block (``spatial_file``)."""
    table = KEYS['<surface>']
    optional = {k: (0.0, 0.0) for k in OPTIONAL_SHAPE_FIELDS if block.get(k) is None}
    v = _require(name, {**block, **optional}, SHAPE_FIELDS[shape], table)
    dirs = {k: spatial_file.direction(f'{name}.{k}', v[k])
            for k in ('axis', 'major_axis') if k in v}
    a1 = v.get('a1', v.get('radius'))
    spec = SurfaceSpec(name, shape, a1, v.get('a2', a1),
                       centre=spatial_file.stored_point(v['centre']), **dirs)
    spatial_file.check_surface(spec)
    return spec


def _outline_surface(name: str, block: dict, base_dir: str | None) -> SurfaceSpec:
    """Check an outline block; read its points_file from ``base_dir`` when relative."""
    table = KEYS['<surface>']
    v = {k: _check(f'{name}.{k}', table[k], block[k])
         for k in SHAPE_FIELDS['outline'] if block.get(k) is not None}
    if ('points' in v) == ('points_file' in v):
        raise ModelFileError(
            f'{name}: an outline needs exactly one of {name}.points_file (a CSV x,y) and '
            f'{name}.points (a flat list [x0, y0, x1, y1, ...])'
        )
    key = 'points_file' if 'points_file' in v else 'points'
    if 'centre' in v:
        v['centre'] = spatial_file.stored_point(v['centre'])
        if len(v['centre']) != 2:
            raise ModelFileError(f'{name}.centre {list(v["centre"])}: an outline is planar, '
                                 'its shift has no z')
    path = ''
    if key == 'points_file':
        path = v['points_file']
        if not os.path.isabs(path):
            if base_dir is None:
                raise ModelFileError(f'{name}.points_file {path!r} is relative and there is no '
                                     'folder to take it from; give an absolute path')
            path = os.path.join(base_dir, path)
        points = read_points(os.path.abspath(path), f'{name}.points_file')
    else:
        points = v['points']
        if len(points) % 2:
            raise ModelFileError(f'{name}.points must hold pairs x, y: it has {len(points)} '
                                 'numbers')
    spec = SurfaceSpec(
        name, 'outline', points=points, points_file=v.get('points_file', ''),
        points_path=os.path.abspath(path) if path else '',
        centre=v.get('centre', (0.0, 0.0)), scale=v.get('scale', 1.0),
        smoothing=v.get('smoothing', DEFAULT_SMOOTHING),
    )
    try:
        spec.build()
    except OutlineError as exc:
        raise ModelFileError(f'{name}.{key}: {exc}') from None
    return spec


def _muscle(name: str, block, surfaces: dict, joint: Joint) -> MuscleSpec:
    block = _block(name, block)
    table = KEYS['<muscle>']
    kind = _require(name, block, ('profile',), table)['profile']
    fields = muscle_fields(kind)
    _refuse_unknown(
        name,
        block,
        fields,
        f' for profile {kind} (its own fields: {", ".join(PROFILE_FIELDS[kind])})',
    )
    optional = {k: table[k].default for k in EMG_FIELDS + ('insertion_axial',)
                if block.get(k) is None}
    v = _require(name, {**block, **optional}, fields, table)
    emg = emg_map(name, v)
    if v['surface'] not in surfaces:
        raise ModelFileError(
            f'{name}.surface = {v["surface"]!r} is not listed in surfaces '
            f'({", ".join(surfaces)})'
        )
    surface = surfaces[v['surface']]
    pf = tuple((k, v[k]) for k in PROFILE_FIELDS[kind])
    prof = ProfileSpec(kind, v['l0'], pf)
    if kind == 'deltoid_parabola' and v['b0'] > v['bmax']:
        raise ModelFileError(f'{name}.b0 must be <= {name}.bmax ({v["b0"]} > {v["bmax"]})')
    try:
        prof.build()
    except ValueError as exc:
        raise ModelFileError(f'{name}: profile {kind}: {exc}') from None
    try:
        hill = HillParameters(*(v[k] for k in HILL_FIELDS))
    except ValueError as exc:
        raise ModelFileError(f'{name}: {exc}') from None
    spec = MuscleSpec(
        name,
        surface,
        joint,
        spatial_file.stored_point(v['origin']),
        v['insertion_distance'],
        v['insertion_offset'],
        prof,
        hill,
        emg,
        v['insertion_axial'],
    )
    _check_geometry(spec)
    return spec


def _check_angles(joint: Joint) -> list[float]:
    n = INSERTION_CHECKS - 1
    return [joint.min_angle + (joint.max_angle - joint.min_angle) * k / n for k in range(n + 1)]


def _check_geometry(m: MuscleSpec) -> None:
    """Check that the ends lie outside the surface over the whole angle range."""
    if m.spatial:
        spatial_file.check_geometry(m, _check_angles(m.joint))
        return
    surf = m.surface.build()
    if surf.contains(*m.origin):
        raise ModelFileError(
            f'{m.name}.origin {m.origin} lies inside the surface {m.surface.name!r}; '
            'it must lie outside'
        )
    drive = m.drive()
    j = m.joint
    for k in range(INSERTION_CHECKS):
        th = j.min_angle + (j.max_angle - j.min_angle) * k / (INSERTION_CHECKS - 1)
        if surf.contains(*drive.insertion(th)):
            raise ModelFileError(
                f'{m.name}.insertion_distance = {m.insertion_distance} with '
                f'{m.name}.insertion_offset = {m.insertion_offset} puts the insertion inside '
                f'the surface {m.surface.name!r} at theta = {th:.3f} rad'
            )


def _trial_angles(joint: Joint) -> list[float]:
    n = TRIAL_ANGLES - 1
    lo, hi = joint.min_angle, joint.max_angle
    return [lo + (hi - lo) * k / n for k in range(n + 1)]


def check_solvable(m: MuscleSpec, integrator: str = 'auto') -> None:
    """
    Raise ModelFileError unless the solver poses the muscle at every trial angle of its range.

    The message names the parameter that is most likely wrong: an end thicker than its
    clearance from the surface names the profile's end thickness; otherwise it gives the
    angle and the reason.
    """
    tracker = m.tracker(integrator)
    for th in _trial_angles(m.joint):
        res = tracker.try_update(th)
        if res.sample is None:
            raise ModelFileError(_diagnose(m, th, res.message))


def _diagnose(m: MuscleSpec, theta: float, reason: str) -> str:
    n = m.name
    prof = m.profile.build()
    if m.spatial:
        c_o, c_i = spatial_file.clearance(m, theta)
    else:
        surf = m.surface.build()
        c_o = surf.closest(*m.origin)[0]
        c_i = surf.closest(*m.drive().insertion(theta))[0]
    ends = (
        ('O', c_o, prof.unstretched(0.0)),
        ('I', c_i, prof.unstretched(m.profile.l0)),
    )
    for k, (end, clearance, b) in enumerate(ends):
        if b >= clearance:
            field = END_FIELDS[m.profile.kind][k]
            return (
                f'{n}.{field} = {m.profile.value(field):g}: the muscle end at {end} would cut '
                f'into the surface (half-thickness {b:.4f} m, clearance {clearance:.4f} m)'
            )
    return f'{n}: the solver cannot pose the muscle at theta = {theta:.3f} rad ({reason})'


def parse(data, node_keys=(), source: str = 'model file',
          base_dir: str | None = None) -> ModelFile:
    """
    Check a params-file mapping (``/**: ros__parameters: ...``) and return the ModelFile.

    ``node_keys``: further top-level parameters the caller accepts beside the model (the
    node's own settings); they are passed over here, everything else unknown is refused.
    ``base_dir``: the folder a relative ``points_file`` is taken from.
    """
    if not isinstance(data, dict):
        raise ModelFileError(f'{source}: expected a mapping with "{WILDCARD}: {PARAMS}: ..."')
    top = data.get(WILDCARD)
    if top is None and len(data) == 1:
        top = next(iter(data.values()))  # a file keyed by the node's name
    if not isinstance(top, dict) or not isinstance(top.get(PARAMS), dict):
        raise ModelFileError(f'{source}: expected "{WILDCARD}:" then "{PARAMS}:" and the model')
    try:
        return from_parameters(top[PARAMS], node_keys, base_dir)
    except ModelFileError as exc:
        raise ModelFileError(f'{source}: {exc}') from None


def from_parameters(params: dict, node_keys=(), base_dir: str | None = None) -> ModelFile:
    """
    Check the nested ``ros__parameters`` mapping of a model and return the ModelFile.

    ``base_dir``: the folder a relative ``points_file`` is taken from.
    """
    if 'joint_name' in params:
        raise ModelFileError(
            'joint_name is a parameter of the per-muscle schema; the joint is now the block '
            'joint: {name, centre, min_angle, max_angle} (see config/deltoid.yaml)'
        )
    for k, what in (('joint', 'the one joint the muscles span'),
                    ('surfaces', KEYS['file']['surfaces'].description),
                    ('muscles', KEYS['file']['muscles'].description)):
        if params.get(k) is None:
            raise ModelFileError(f'missing parameter {k} ({what})')
    joint = _joint(params['joint'])
    s_names = _check('surfaces', KEYS['file']['surfaces'], params['surfaces'])
    m_names = _check('muscles', KEYS['file']['muscles'], params['muscles'])
    reserved = {'joint'} | set(KEYS['file']) | set(node_keys)
    for n in s_names + m_names:
        if n in reserved:
            raise ModelFileError(f'{n!r} cannot name a surface or muscle: it is a parameter')
    clash = set(s_names) & set(m_names)
    if clash:
        raise ModelFileError(f'{sorted(clash)[0]!r} names both a surface and a muscle')
    known = reserved | set(s_names) | set(m_names)
    _refuse_unknown('', params, known)
    for n in s_names + m_names:
        if n not in params:
            raise ModelFileError(f'no parameter block for {n!r}')
    surfaces = {n: _surface(n, params[n], base_dir) for n in s_names}
    muscles = tuple(_muscle(n, params[n], surfaces, joint) for n in m_names)
    return ModelFile(joint, tuple(surfaces.values()), muscles)


def flat(mf: ModelFile) -> dict:
    """Return every parameter of a model as {full ROS name: value} (see ``parameters``)."""
    return {name: value for name, _, value in parameters(mf)}


def nest(values: dict) -> dict:
    """Turn {'joint.centre': v, 'muscles': [..], ...} into the nested params mapping."""
    out: dict = {}
    for name, v in values.items():
        head, _, tail = name.partition('.')
        if tail:
            out.setdefault(head, {})[tail] = v
        else:
            out[head] = v
    return out


def from_flat(values: dict, base_dir: str | None = None) -> ModelFile:
    """Check a {full ROS name: value} mapping of a model (the node's parameters)."""
    return from_parameters(nest(values), base_dir=base_dir)


def yaml_error(path: str, exc: Exception) -> str:
    """
    Say in one line why a file is not YAML: the file, the line and column, the reason.

    ``exc`` is PyYAML's error (its marks count from 0; the message counts from 1) or the
    UnicodeDecodeError of a file that is not UTF-8 text.
    """
    if isinstance(exc, UnicodeDecodeError):
        return f'{path}: not UTF-8 text (byte {exc.start}: {exc.reason})'
    mark = getattr(exc, 'problem_mark', None)
    where = f'{path}: line {mark.line + 1}, column {mark.column + 1}' if mark else path
    reason = getattr(exc, 'problem', None) or str(exc)
    context, at = getattr(exc, 'context', None), getattr(exc, 'context_mark', None)
    if context:
        reason += f' ({context}' + (
            f' at line {at.line + 1}, column {at.column + 1})' if at else ')'
        )
    return ' '.join(f'{where}: not valid YAML: {reason}'.split())


def read_yaml(path: str):
    """Return the YAML document of a file; ModelFileError (one line) when it is not YAML."""
    try:
        with open(path, encoding='utf-8') as fh:
            return yaml.safe_load(fh)
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ModelFileError(yaml_error(path, exc)) from None


def yaml_syntax_error(path: str) -> str | None:
    """
    Return ``yaml_error`` for a file whose YAML does not parse, or None.

    Only the syntax is checked (PyYAML's parser events, no construction), as a params
    file's reader would; a file that cannot be opened gives None too (its reader reports
    that).
    """
    try:
        with open(path, encoding='utf-8') as fh:
            for _ in yaml.parse(fh, Loader=yaml.SafeLoader):
                pass
    except OSError:
        return None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        return yaml_error(path, exc)
    return None


def load(path: str, node_keys=None) -> ModelFile:
    """
    Read and check a model file (ROS params YAML).

    The node's own settings may stand beside the model (``node_keys``; None: the keys of
    ``config.NODE_PARAMS``), as in ``config/deltoid.yaml``.
    """
    if node_keys is None:
        node_keys = NODE_PARAMS
    data = read_yaml(path)
    try:
        return parse(data, node_keys, path, os.path.dirname(os.path.abspath(path)))
    except ModelFileError as exc:
        msg = str(exc)
        raise ModelFileError(msg if msg.startswith(path) else f'{path}: {msg}') from None


def parameters(mf: ModelFile) -> list[tuple[str, Spec, object]]:
    """Every parameter of a model file as (full ROS name, Spec, value), for declaring them."""
    out = [
        ('surfaces', KEYS['file']['surfaces'], [s.name for s in mf.surfaces]),
        ('muscles', KEYS['file']['muscles'], list(mf.muscle_names)),
    ]
    j = mf.joint
    spatial = j.spatial_keys()
    for k in KEYS['joint']:
        if k in ('axis', 'reference') and k not in spatial:
            continue  # the planar model's: as a planar file declares them, not at all
        v = getattr(j, k)
        out.append((f'joint.{k}', KEYS['joint'][k], list(v) if isinstance(v, tuple) else v))
    for s in mf.surfaces:
        out += [(f'{s.name}.{k}', KEYS['<surface>'][k], v) for k, v in s.block().items()]
    for m in mf.muscles:
        out += [(f'{m.name}.{k}', KEYS['<muscle>'][k], v) for k, v in m.block().items()]
    return out


def _yaml_value(v) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_yaml_value(x) for x in v) + ']'
    text = repr(float(v))
    mantissa, e, exp = text.partition('e')
    if e and '.' not in mantissa:  # YAML 1.1 (PyYAML) reads 1e-05 as a string
        text = f'{mantissa}.0e{exp}'
    return text


def dump(mf: ModelFile, header: str = '') -> str:
    """Write the model file as params YAML (floats read back bit for bit)."""
    lines = [f'# {h}' if h else '#' for h in header.splitlines()]
    lines += [f'{WILDCARD}:', f'  {PARAMS}:']
    j = mf.joint
    lines.append(
        f'    joint: {{name: {j.name}, centre: {_yaml_value(j.centre)}, '
        f'min_angle: {_yaml_value(j.min_angle)}, max_angle: {_yaml_value(j.max_angle)}'
        + (f', rhythm: {_yaml_value(j.rhythm)}' if j.rhythm != 1.0 else '')
        + ''.join(f', {k}: {_yaml_value(v)}' for k, v in j.spatial_keys().items()) + '}'
    )
    lines.append(f'    surfaces: {_yaml_value([s.name for s in mf.surfaces])}')
    for s in mf.surfaces:
        inner = ', '.join(f'{k}: {_yaml_value(v)}' for k, v in s.block().items())
        lines.append(f'    {s.name}: {{{inner}}}')
    lines.append(f'    muscles: {_yaml_value(list(mf.muscle_names))}')
    for m in mf.muscles:
        lines.append(f'    {m.name}:')
        lines += [f'      {k}: {_yaml_value(v)}' for k, v in m.block().items()]
    return '\n'.join(lines) + '\n'

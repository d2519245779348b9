"""
Calibration: fit muscle geometry, and the joint and surface they share, to target tables.

``python -m thickwrap_ros fit --config base.yaml --muscle A --target a.csv --muscle B
--target b.csv --free joint.centre,humeral_head.a1,humeral_head.a2,origin,l0,bmax --out
fitted.yaml`` (``--muscle all`` takes every muscle of the file, one ``--target`` each, in
the file's order).

- The target is a CSV with columns ``angle_deg,moment_arm_m`` and optionally ``length_m``
  (``config/targets/``). The moment arm fitted is r = -dl/dtheta, the velocity-level arm of
  the node (``Pose.dlength_dp``): that is what OpenSim's ``computeMomentArm`` and cadaver
  tendon-excursion studies report. Both are in metres: a row with a moment arm over
  0.2 m or a length over 2 m in magnitude is refused (a table in millimetres).
- ``--free`` takes keys of the model-file schema (``model_file.KEYS``); a point key
  (``origin``, ``joint.centre``) frees both coordinates. A bare muscle key is freed for
  every fitted muscle, ``NAME.key`` for that one. ``joint.centre``, ``joint.rhythm``
  and the surface's fields (``humeral_head.a1``) are shared: one parameter, pulled by
  every fitted muscle, taken by every muscle of the file (``Problem``).
- The solver is ``scipy.optimize.least_squares`` (trust-region reflective) with bounds.
  Each muscle's residuals are (r - r_target)/1 mm and (l - l_target)/2 mm, the goals of
  the shoulder preset, stacked over the muscles, so 1 mm of arm and 2 mm of length weigh
  the same in every muscle. The Jacobian is one-sided differences taken toward the side
  where the model solves. When it stops on its cap of evaluations (``--max-nfev``,
  least_squares' status 0) rather than on a tolerance, the command still writes the model
  where it stopped, says that the fit did not converge and exits 3 (``EXIT_NOT_CONVERGED``).
- One residual evaluation is one sweep per muscle: a ``Tracker`` warm-started from angle
  to angle over the sorted grid, as the node runs. A geometry the model cannot represent
  (an end inside the surface, a failed solve) gives a large constant residual, which the
  trust region rejects.

The bounds keep the geometry anatomical (``bounds_for`` documents each and its source):
attachment boxes by muscle (``ATTACHMENTS``), the origin outside the surface (the loader),
thickness within the range imaging reports (``IMAGING``), the head's radius and J.

What the shoulder preset (``config/shoulder.yaml``) shows about the planar model:

- MoBL-ARMS' shoulder_elv also turns the scapula, which carries O, J and the head, so the
  humerus turns against them by only about 2/3 of the elevation. With O, J and the head
  fixed and the humerus turning by all of it (``joint.rhythm`` = 1) the supraspinatus'
  table cannot be followed: a free strand from an insertion at |JI| from J to an origin
  at D has an arm of at most about |JI| and a slope of about |JI| D / (D - |JI|) per
  radian where it crosses J; the table has 21.4 mm at 0 deg and about 15 mm/rad at its
  sign change (103 deg), a ratio of 0.7 /rad against the at least 1 /rad of a rigid
  rotation. The best fit with the rhythm at 1 had 4.8 mm arm RMS and 9.5 mm length RMS,
  and lay on the edge where the free segment B -> I vanishes with the arm hanging, which
  the model (wrapped arc A -> B, then a free segment to I) has no pose past, so the trust
  region's steps along it failed and the fit stopped where it was.
- ``joint.rhythm`` (shared by both muscles) fits to 0.669; the supraspinatus then runs
  clear of the head at every angle, and the deltoid wraps up to lift-off at 120 deg.
- A wrapped supraspinatus cannot reach the table's 21 mm at 0 deg with the rhythm at 2/3:
  its arm is about 2/3 of the head's radius plus b, some 19 mm.
- The two muscles pull the shared head apart: alone, the deltoid reaches 0.66 mm arm RMS
  with the rhythm at 1 (on a head at the 30 x 18 mm corner of its bounds), while the
  supraspinatus needs a rhythm near 2/3.
- Where the targets leave keys undetermined, ``fit`` leaves them where it started: a
  free strand's lengths do not change when O and I turn together about J, and the
  deltoid's l0, nu and thickness trade against each other (the Jacobian scaled by the
  bounds has singular values from 198 down to 5e-8 there). The preset's last step frees
  only the keys the targets determine (config/shoulder.yaml, its header).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
import math
import os
import sys
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from . import model_file as mf
from .solver.muscle import muscle_force
from .solver.pose import SolveError
from .solver.tracker import Tracker

#: Residual scales: the goals of the shoulder preset (moment-arm RMS 1 mm, length RMS 2 mm).
ARM_SCALE = 1e-3
LENGTH_SCALE = 2e-3
#: Residual of a geometry the model cannot represent, per entry.
PENALTY = 1e3
#: Largest moment arm and length of a target row, in magnitude [m]; larger ones are refused.
MAX_TARGET_ARM = 0.2
MAX_TARGET_LENGTH = 2.0
#: Exit code of ``fit`` when least_squares stopped on its evaluation cap (status 0): the
#: model is written where it stopped, and the fit has not converged.
EXIT_NOT_CONVERGED = 3
#: Finite-difference step of the Jacobian, as a fraction of each parameter's bound range.
DIFF_STEP = 1e-6
#: The tracker warm-starts over steps up to this size (the tables are 10 degrees apart).
MAX_JUMP = math.radians(15.0)
GEOMETRY_KEYS = (
    'origin',
    'insertion_distance',
    'insertion_offset',
    'l0',
    'b0',
    'bmax',
    'tan_alpha',
    'b_e',
    'lambda',
    'b',
    'nu',
)


class Bound(NamedTuple):
    low: float
    high: float
    source: str


#: Half-thickness ranges that imaging reports, by muscle (matched in the muscle's name).
#: Half-thickness b is half the full thickness that ultrasound measures.
IMAGING = {
    'deltoid': {
        'bmax': Bound(
            0.004,
            0.0125,
            'middle deltoid over the humeral head, full thickness 8-25 mm: ultrasound skin-to-'
            'bone 25.4 +- 4.2 mm less skin-to-fascia 9.2 +- 3.0 mm, i.e. about 16 mm (Nakayama '
            'et al. 2022, Healthcare 10(5):800), taken +-50 %',
        ),
        'b0': Bound(
            0.0,
            0.004,
            'deltoid ends (clavicular origin, tendinous insertion on the deltoid tuberosity): '
            'at most 8 mm full thickness, below the belly range',
        ),
    },
    'supraspinatus': {
        'bmax': Bound(
            0.006,
            0.011,
            'supraspinatus belly, full thickness 12-22 mm: ultrasound at the scapular notch '
            '17.2 +- 2.1 mm (Yi et al. 2012, Ann Rehabil Med 36(4):488-495), +-2.5 SD',
        ),
        'b0': Bound(
            0.002,
            0.0035,
            'supraspinatus tendon over the head, full thickness 4-7 mm: ultrasound 4.9 mm '
            '(women) to 5.6 mm (men) (Karthikeyan et al. 2014, J Shoulder Elbow Surg '
            '23(8):1107-1112)',
        ),
    },
}


#: Where the attachments lie, by muscle (matched in the muscle's name), in the frame of the
#: model file: the humeral head centred at the origin, +y cranial, -x lateral with the arm
#: hanging. A point key has one Bound per coordinate.
ATTACHMENTS = {
    'middle_deltoid': {
        'origin': (
            Bound(
                -0.035,
                0.0,
                'lateral border of the acromion: lateral of the head centre, up to the '
                "acromion's overhang past the head (head radius 19-28 mm, Iannotti et al. 1992)",
            ),
            Bound(
                0.015,
                0.045,
                'the acromion lies cranial of the head by the acromiohumeral interval, 7-14 mm '
                '(Petersson and Redlund-Johnell 1984, Acta Orthop Scand 55(1):57-58), over a '
                'head of 19-28 mm radius; the box takes in the planar projection of an origin '
                'about 3 cm long',
            ),
        ),
        'insertion_distance': Bound(
            0.09,
            0.20,
            'deltoid tuberosity: on the lateral shaft, a third to a half of the way down a '
            'humerus of 30-33 cm from the head centre',
        ),
        'insertion_offset': Bound(
            -0.02,
            0.005,
            'deltoid tuberosity on the lateral surface of the shaft (shaft radius about '
            '1-1.5 cm), i.e. lateral of the humeral axis (o < 0)',
        ),
    },
    'supraspinatus': {
        'origin': (
            Bound(
                0.05,
                0.12,
                'supraspinous fossa: medial of the glenoid, from the scapular notch (3-4 cm '
                'medial of the glenoid rim) to the medial border (about 10 cm), the rim about '
                '2.5 cm medial of the head centre',
            ),
            Bound(
                0.02,
                0.07,
                'supraspinous fossa: cranial of the head centre, the muscle passing under the '
                'acromion (acromiohumeral interval 7-14 mm, Petersson and Redlund-Johnell 1984)',
            ),
        ),
        'insertion_distance': Bound(
            -0.03,
            0.0,
            'superior facet of the greater tubercle: cranial of the head centre along the '
            'humeral axis, within the head radius and the tubercle (about 3 cm)',
        ),
        'insertion_offset': Bound(
            -0.03,
            0.0,
            'superior facet of the greater tubercle: lateral of the humeral axis (o < 0), '
            'within the head radius and the tubercle (about 3 cm)',
        ),
    },
}


def bounds_for(spec: mf.MuscleSpec, key: str, rest_length: float | None = None) -> list[Bound]:
    """
    Bounds of one free key (two for a point), each with its reason.

    - origin, insertion_distance, insertion_offset: the anatomical box of ``ATTACHMENTS``
      when the muscle's name contains one of its keys; else the origin within 2 cm of the
      start value, the insertion within 3 cm of it (distance) and of the humeral axis
      (offset). The loader refuses an end inside the surface, so such a trial point is
      rejected whatever the box.
    - thickness (b0, bmax, b, b_e): the imaging range of ``IMAGING`` when the muscle's name
      contains one of its keys, else 0 to twice the start value.
    - joint.centre (shared by every muscle): within 1 cm of the head's centre (the frame's
      origin); the glenohumeral centre of rotation stays within a few mm of the head's
      geometric centre (Poppen and Walker 1976, J Bone Joint Surg Am 58(2):195-200).
    - the surface's radius, a1, a2 (shared): 18 to 30 mm, the humeral head's radius of
      curvature with the rotator cuff over it.
    - nu: 0 to 0.5, the model's range (0.5: incompressible, Eq. 6.54).
    - l0: 0.9 to 1.1 times the target length with the arm hanging (``rest_length``), where
      imaging measures the thickness: the strain at rest stays within +-10 %, so the
      stretched thickness there stays within about 5 % of b; without a target length, 0.5
      to 1.5 times the start value.
    - tan_alpha: +-0.2; lambda: 0.55 to 2 (Eq. 5.84 needs > 0.5).

    ``fit --bound key=low:high`` replaces any of these.
    """
    if key == 'joint.centre':
        why = ('within 1 cm of the head centre: the centre of rotation stays within a few mm '
               'of it (Poppen and Walker 1976)')
        return [Bound(-0.01, 0.01, why), Bound(-0.01, 0.01, why)]
    if key == 'joint.rhythm':
        return [
            Bound(
                0.55,
                1.0,
                'glenohumeral share of humerothoracic elevation: 2/3 (2:1 rhythm, Inman et '
                'al. 1944, J Bone Joint Surg 26(1):1-30); 0.55-0.75 over 0-120 deg in '
                'subjects (McClure et al. 2001, J Shoulder Elbow Surg 10(3):269-277); '
                '1: no scapular rotation',
            )
        ]
    if key.startswith(spec.surface.name + '.'):
        field = key.split('.', 1)[1]
        return [
            Bound(
                0.018,
                0.030,
                f'{field}: humeral head radius of curvature about 22-25 mm (Iannotti et al. '
                '1992, J Bone Joint Surg Am 74(4):491-500), with the cuff over it 18-30 mm',
            )
        ]
    block = spec.block()
    v = block[key]
    for pattern, table in ATTACHMENTS.items():
        if pattern in spec.name and key in table:
            b = table[key]
            return list(b) if key == 'origin' else [b]
    if key == 'origin':
        why = 'within 2 cm of the start; outside the surface'
        return [Bound(c - 0.02, c + 0.02, why) for c in v]
    if key == 'insertion_distance':
        return [Bound(v - 0.03, v + 0.03, 'within 3 cm of the start along the humerus')]
    if key == 'insertion_offset':
        return [Bound(-0.03, 0.03, 'within 3 cm of the humeral axis')]
    for pattern, table in IMAGING.items():
        if pattern in spec.name and key in table:
            return [table[key]]
    if key in ('b0', 'bmax', 'b', 'b_e'):
        return [Bound(0.0, max(2.0 * v, 1e-3), 'no imaging range known: 0 to twice the start')]
    if key == 'nu':
        return [Bound(0.0, 0.5, 'the model range, Eq. (6.54)')]
    if key == 'l0' and rest_length is not None:
        return [
            Bound(
                0.9 * rest_length,
                1.1 * rest_length,
                'strain at rest within +-10 %, where imaging measures the thickness',
            )
        ]
    if key == 'l0':
        return [Bound(0.5 * v, 1.5 * v, '0.5 to 1.5 times the start')]
    if key == 'tan_alpha':
        return [Bound(-0.2, 0.2, 'a slender cone')]
    if key == 'lambda':
        return [Bound(0.55, 2.0, 'Eq. (5.84) needs lambda > 0.5')]
    raise mf.ModelFileError(f'{spec.name}.{key} cannot be fitted')


class Target(NamedTuple):
    angle: np.ndarray  # [rad], ascending
    moment_arm: np.ndarray  # [m]
    length: np.ndarray | None  # [m]


def read_target(path: str) -> Target:
    """
    Read a target CSV: angle_deg, moment_arm_m and optionally length_m.

    The arm and the length are in metres: a row with a moment arm over ``MAX_TARGET_ARM``
    or a length over ``MAX_TARGET_LENGTH`` in magnitude is refused, naming the row (a
    table in millimetres would otherwise be fitted, to every bound).
    """
    with open(path, encoding='utf-8', newline='') as fh:
        reader = csv.DictReader(fh)
        rows = [(reader.line_num, r) for r in reader]
    if not rows or 'angle_deg' not in rows[0][1] or 'moment_arm_m' not in rows[0][1]:
        raise mf.ModelFileError(f'{path}: needs the columns angle_deg,moment_arm_m[,length_m]')
    has_length = 'length_m' in rows[0][1]
    try:
        data = np.array(
            [
                [float(r['angle_deg']), float(r['moment_arm_m'])]
                + ([float(r['length_m'])] if has_length else [])
                for _, r in rows
            ]
        )
    except (TypeError, ValueError) as exc:
        raise mf.ModelFileError(f'{path}: not a number: {exc}') from None
    if not np.all(np.isfinite(data)):
        raise mf.ModelFileError(f'{path}: values must be finite')
    for k, (line, _) in enumerate(rows):
        for col, limit, what in ((1, MAX_TARGET_ARM, 'moment_arm_m'),
                                 (2, MAX_TARGET_LENGTH, 'length_m')):
            if col < data.shape[1] and abs(data[k, col]) > limit:
                raise mf.ModelFileError(
                    f'{path}: row {k + 1} (line {line}): {what} = {data[k, col]:g} is over '
                    f'{limit:g} m and looks like millimetres: the targets are in metres'
                )
    order = np.argsort(data[:, 0])
    data = data[order]
    if np.any(np.diff(data[:, 0]) <= 0):
        raise mf.ModelFileError(f'{path}: angles must be distinct')
    return Target(
        np.radians(data[:, 0]), data[:, 1], data[:, 2] if has_length else None
    )


class Sweep(NamedTuple):
    angle: np.ndarray
    moment_arm: np.ndarray  # -dl/dtheta [m]
    length: np.ndarray  # [m]
    line_of_action: np.ndarray  # [m]
    in_contact: np.ndarray


def sweep(spec: mf.MuscleSpec, angles, thin: bool = False, integrator: str = 'auto') -> Sweep:
    """
    Warm-started sweep over ascending angles; raise SolveError where it cannot solve.

    An angle whose cold solve fails (the thin-string start with its thickness continuation
    does not always reach a pose that a warm start does) is solved again by a second
    tracker coming down from the angles above it.
    """
    model = spec.thin_model(integrator) if thin else spec.model(integrator)
    out = [None] * len(angles)
    tr = Tracker(model, max_jump=MAX_JUMP)
    for k, th in enumerate(angles):
        try:
            out[k] = _row(tr.update(float(th)))
        except SolveError:
            tr.reset()
    if any(r is None for r in out):
        tr = Tracker(model, max_jump=MAX_JUMP)
        for k in range(len(angles) - 1, -1, -1):
            try:
                smp = tr.update(float(angles[k]))
            except SolveError:
                if out[k] is None:
                    raise
                tr.reset()
                continue
            if out[k] is None:
                out[k] = _row(smp)
    a = np.array(out, dtype=float).reshape(-1, 4)
    return Sweep(np.asarray(angles, float), a[:, 0], a[:, 1], a[:, 2], a[:, 3] > 0.5)


def _row(smp) -> tuple:
    p = smp.pose
    return (smp.moment_arm, p.length, smp.line_of_action_moment_arm, p.in_contact)


class Param(NamedTuple):
    """One free scalar: a key of a muscle, of the joint or of a surface (a point's coordinate)."""

    owner: str  # muscle name, 'joint' or a surface name
    key: str
    index: int | None  # coordinate of a point key, else None
    bound: Bound

    @property
    def name(self) -> str:
        """Full ROS parameter name, with [k] for a coordinate: 'middle_deltoid.origin[1]'."""
        base = f'{self.owner}.{self.key}'
        return base if self.index is None else f'{base}[{self.index}]'


def _muscle_params(spec: mf.MuscleSpec, key: str, rest_length: float | None) -> list[Param]:
    block = spec.block()
    if key not in block:
        raise mf.ModelFileError(
            f'--free: {key!r} is not a key of {spec.name} '
            f'(its keys: {", ".join(k for k in block if k in GEOMETRY_KEYS)})'
        )
    if key not in GEOMETRY_KEYS:
        raise mf.ModelFileError(f'--free: {spec.name}.{key} is not a geometry key')
    bs = bounds_for(spec, key, rest_length)
    if key == 'origin':
        return [Param(spec.name, key, k, b) for k, b in enumerate(bs)]
    return [Param(spec.name, key, None, bs[0])]


@dataclass(frozen=True)
class Problem:
    """
    The free parameters of a fit of one or several muscles of a model file.

    Keys of the joint (``joint.centre``) and of a surface (``humeral_head.a1``) are shared:
    they are one parameter however many fitted muscles use them, and every muscle of the
    file takes the new value (it is checked again, so an origin left inside a grown surface
    is refused). A muscle key given bare (``origin``) is freed for every fitted muscle, a
    qualified one (``supraspinatus.origin``) for that muscle alone.
    """

    model: mf.ModelFile
    muscles: tuple  # names of the fitted muscles, in the order given
    params: tuple  # Param, one per free scalar

    @property
    def names(self) -> tuple:
        return tuple(p.name for p in self.params)

    @property
    def bounds(self) -> tuple:
        return tuple(p.bound for p in self.params)

    @classmethod
    def make(
        cls, model: mf.ModelFile, muscles, free, rest_lengths=None, overrides=None
    ) -> 'Problem':
        """
        Resolve the free keys and their bounds.

        ``rest_lengths``: muscle name -> target length with the arm hanging (for l0);
        ``overrides``: parameter name -> (low, high). With one fitted muscle a bare name
        (``origin[1]``) is taken as that muscle's.
        """
        muscles = tuple(muscles)
        if not muscles:
            raise mf.ModelFileError('--muscle: no muscle to fit')
        if len(set(muscles)) != len(muscles):
            raise mf.ModelFileError(f'--muscle lists a muscle twice: {", ".join(muscles)}')
        specs = {n: model.muscle(n) for n in muscles}
        rest_lengths = dict(rest_lengths or {})
        surfaces = {s.name: s for s in model.surfaces}
        params = []
        for item in free:
            owner, _, key = item.rpartition('.')
            if owner == 'joint':
                if key not in ('centre', 'rhythm'):
                    raise mf.ModelFileError(
                        f'--free: {item} cannot be fitted (joint.centre and joint.rhythm can)'
                    )
                bs = bounds_for(specs[muscles[0]], item)
                if key == 'centre':
                    params += [Param('joint', 'centre', k, b) for k, b in enumerate(bs)]
                else:
                    params.append(Param('joint', 'rhythm', None, bs[0]))
            elif owner in surfaces:
                fields = [k for k in surfaces[owner].block() if k != 'shape']
                if key not in fields:
                    raise mf.ModelFileError(
                        f'--free: {item}: {owner} has the fields {", ".join(fields)}'
                    )
                users = [s for s in specs.values() if s.surface.name == owner]
                if not users:
                    raise mf.ModelFileError(f'--free: {item}: no fitted muscle wraps over {owner}')
                params.append(Param(owner, key, None, bounds_for(users[0], item)[0]))
            elif owner:
                if owner not in specs:
                    raise mf.ModelFileError(
                        f'--free: {item}: {owner!r} is not a fitted muscle, the joint or a '
                        f'surface (fitted: {", ".join(muscles)})'
                    )
                params += _muscle_params(specs[owner], key, rest_lengths.get(owner))
            else:
                for n in muscles:
                    params += _muscle_params(specs[n], key, rest_lengths.get(n))
        names = [p.name for p in params]
        if len(set(names)) != len(names):
            raise mf.ModelFileError('--free lists a key twice')
        for name, (lo, hi) in dict(overrides or {}).items():
            full = name if name in names or len(muscles) > 1 else f'{muscles[0]}.{name}'
            if full not in names:
                raise mf.ModelFileError(
                    f'--bound {name}: not a free parameter ({", ".join(names)})'
                )
            if not lo < hi:
                raise mf.ModelFileError(f'--bound {name}: low must be < high')
            k = names.index(full)
            params[k] = params[k]._replace(bound=Bound(lo, hi, 'set with --bound'))
        return cls(model, muscles, tuple(params))

    def _value(self, model: mf.ModelFile, p: Param) -> float:
        if p.owner == 'joint':
            v = getattr(model.joint, p.key)
            return float(v[p.index] if p.index is not None else v)
        for s in model.surfaces:
            if s.name == p.owner:
                return float(s.block()[p.key])
        v = model.muscle(p.owner).block()[p.key]
        return float(v[p.index] if p.index is not None else v)

    def start(self) -> np.ndarray:
        """Return the free values of the model file the problem was made from."""
        return np.array([self._value(self.model, p) for p in self.params], dtype=float)

    def values_of(self, model: mf.ModelFile) -> np.ndarray:
        """Return the free values as they are in another model file (e.g. a fitted one)."""
        return np.array([self._value(model, p) for p in self.params], dtype=float)

    def model_at(self, x) -> mf.ModelFile:
        """Return the model file with the free values x; every muscle is checked again."""
        joint = self.model.joint
        centre = list(joint.centre)
        rhythm = joint.rhythm
        surf = {s.name: s.block() for s in self.model.surfaces}
        own = {n: {} for n in self.muscles}
        for p, v in zip(self.params, x):
            v = float(v)
            if p.owner == 'joint' and p.key == 'rhythm':
                rhythm = v
            elif p.owner == 'joint':
                centre[p.index] = v
            elif p.owner in surf:
                surf[p.owner][p.key] = v
            elif p.index is not None:
                pt = list(own[p.owner].get(p.key, self.model.muscle(p.owner).block()[p.key]))
                pt[p.index] = v
                own[p.owner][p.key] = tuple(pt)
            else:
                own[p.owner][p.key] = v
        joint = replace(joint, centre=tuple(centre), rhythm=rhythm)
        surfaces = {}
        for s in self.model.surfaces:
            b = surf[s.name]
            a1, a2 = (b['radius'], b['radius']) if s.shape == 'circle' else (b['a1'], b['a2'])
            surfaces[s.name] = replace(s, a1=a1, a2=a2)
        muscles = tuple(
            replace(m, joint=joint, surface=surfaces[m.surface.name]).with_values(
                **own.get(m.name, {})
            )
            for m in self.model.muscles
        )
        return mf.ModelFile(joint, tuple(surfaces.values()), muscles)

    def spec_at(self, x, name: str | None = None) -> mf.MuscleSpec:
        """Return one fitted muscle (default: the first) with the free values x."""
        return self.model_at(x).muscle(name or self.muscles[0])


def residuals(spec: mf.MuscleSpec, target: Target, integrator: str = 'auto') -> np.ndarray:
    """Return the errors of one sweep, r - r_t over ARM_SCALE and l - l_t over LENGTH_SCALE."""
    s = sweep(spec, target.angle, integrator=integrator)
    res = [(s.moment_arm - target.moment_arm) / ARM_SCALE]
    if target.length is not None:
        res.append((s.length - target.length) / LENGTH_SCALE)
    return np.concatenate(res)


class FitResult(NamedTuple):
    model: mf.ModelFile  # the whole file with the fitted values
    muscles: tuple  # fitted muscle names, in the order of the targets
    x: np.ndarray
    names: tuple
    bounds: tuple
    sweeps: tuple  # Sweep per fitted muscle at its target angles
    evaluations: int
    message: str
    status: int = 1  # least_squares' status: 0 stopped on the evaluation cap, > 0 converged

    @property
    def converged(self) -> bool:
        """Return whether least_squares met a tolerance (not stopped on its cap)."""
        return self.status > 0

    @property
    def spec(self) -> mf.MuscleSpec:
        """Return the first fitted muscle (the only one of a single-muscle fit)."""
        return self.model.muscle(self.muscles[0])

    @property
    def sweep(self) -> Sweep:
        return self.sweeps[0]


def _n_residuals(target: Target) -> int:
    return len(target.angle) * (1 if target.length is None else 2)


def fit_model(
    model: mf.ModelFile,
    targets: dict,
    free,
    integrator: str = 'auto',
    max_nfev: int | None = None,
    x0=None,
    overrides=None,
) -> FitResult:
    """
    Fit the free keys of several muscles at once, their residuals stacked.

    ``targets``: muscle name -> Target. Each muscle contributes its arm and length errors
    over ARM_SCALE and LENGTH_SCALE (``residuals``), so a shared key (the head, J) is
    pulled by every muscle that uses it, with 1 mm of arm and 2 mm of length weighing
    the same whichever muscle they belong to.
    """
    names = tuple(targets)
    rest = {n: None if t.length is None else float(t.length[0]) for n, t in targets.items()}
    prob = Problem.make(model, names, free, rest, overrides)
    n_res = sum(_n_residuals(t) for t in targets.values())
    lo = np.array([b.low for b in prob.bounds])
    hi = np.array([b.high for b in prob.bounds])
    start = prob.start() if x0 is None else np.asarray(x0, float)
    start = np.clip(start, lo, hi)

    last = {}

    def fun(x):
        key = x.tobytes()
        if key in last:
            return last[key]
        try:
            m = prob.model_at(x)
            out = np.concatenate(
                [residuals(m.muscle(n), targets[n], integrator) for n in names]
            )
        except (mf.ModelFileError, SolveError, ArithmeticError, ValueError):
            out = np.full(n_res, PENALTY)
        if not np.all(np.isfinite(out)):
            out = np.full(n_res, PENALTY)
        last.clear()
        last[key] = out
        return out

    if not np.all(fun(start) < PENALTY):
        raise mf.ModelFileError(
            f'{", ".join(names)}: the start geometry does not solve over the target'
        )
    steps = DIFF_STEP * (hi - lo)

    def jac(x):
        # One-sided differences, each taken toward the side where the model solves and
        # the bounds allow: an optimum often lies against the edge of what the model can
        # represent (the free segment B -> I vanishing), where a step across fails.
        f0 = fun(x)
        out = np.empty((len(f0), len(x)))
        for k in range(len(x)):
            for h in (steps[k], -steps[k]) if x[k] + steps[k] <= hi[k] else (-steps[k],):
                xk = x.copy()
                xk[k] += h
                fk = fun(xk)
                if np.all(fk < PENALTY):
                    break
            out[:, k] = (fk - f0) / h
        return out

    res = least_squares(
        fun,
        start,
        jac=jac,
        bounds=(lo, hi),
        x_scale=np.maximum(hi - lo, 1e-6) * 0.1,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=max_nfev,
    )
    fitted = prob.model_at(res.x)
    return FitResult(
        fitted,
        names,
        res.x,
        prob.names,
        prob.bounds,
        tuple(sweep(fitted.muscle(n), targets[n].angle, integrator=integrator) for n in names),
        int(res.nfev),
        str(res.message),
        int(res.status),
    )


def fit(
    spec: mf.MuscleSpec,
    target: Target,
    free,
    integrator: str = 'auto',
    max_nfev: int | None = None,
    x0=None,
    overrides=None,
) -> FitResult:
    """Least-squares fit of the free keys of one muscle to the target (``fit_model``)."""
    model = mf.ModelFile(spec.joint, (spec.surface,), (spec,))
    return fit_model(model, {spec.name: target}, free, integrator, max_nfev, x0, overrides)


class Errors(NamedTuple):
    arm_rms: float
    arm_max: float
    length_rms: float
    length_max: float


def errors(s: Sweep, target: Target) -> Errors:
    """RMS and max of the moment-arm and length errors [m] (nan without a length target)."""
    dr = s.moment_arm - target.moment_arm
    if target.length is None:
        dl = np.array([math.nan])
    else:
        dl = s.length - target.length
    return Errors(
        float(np.sqrt(np.mean(dr**2))),
        float(np.max(np.abs(dr))),
        float(np.sqrt(np.mean(dl**2))),
        float(np.max(np.abs(dl))),
    )


def passive_at_rest(spec: mf.MuscleSpec, theta: float = 0.0) -> float:
    """Passive force [N] with the arm at theta (default hanging), zero excitation, at rest."""
    s = sweep(spec, [theta])
    return muscle_force(0.0, float(s.length[0]), 0.0, spec.hill).passive_force


def plot(path: str, spec: mf.MuscleSpec, target: Target, title: str = '') -> None:
    """PNG: moment arm and length against angle, target vs fit, and the thin-string arm."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    lo, hi = float(target.angle[0]), float(target.angle[-1])
    grid = np.linspace(lo, hi, 4 * (len(target.angle) - 1) + 1)
    fit_s = sweep(spec, grid)
    thin = sweep(spec, grid, thin=True)
    deg = np.degrees(grid)
    fig, axes = plt.subplots(1, 2 if target.length is not None else 1, figsize=(11, 4.2))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    ax.plot(np.degrees(target.angle), 1e3 * target.moment_arm, 'ko', label='target')
    ax.plot(deg, 1e3 * fit_s.moment_arm, 'C0-', label='thick fit, -dl/dtheta')
    ax.plot(deg, 1e3 * thin.moment_arm, 'C1--', label='thin string, same geometry')
    ax.plot(deg, 1e3 * fit_s.line_of_action, 'C2:', label='thick fit, line-of-action arm')
    ax.axhline(0.0, color='0.7', lw=0.8)
    ax.set_xlabel('joint angle [deg]')
    ax.set_ylabel('moment arm [mm]')
    ax.legend(fontsize=8)
    if target.length is not None:
        ax = axes[1]
        ax.plot(np.degrees(target.angle), 1e3 * target.length, 'ko', label='target')
        ax.plot(deg, 1e3 * fit_s.length, 'C0-', label='thick fit')
        ax.plot(deg, 1e3 * thin.length, 'C1--', label='thin string, same geometry')
        ax.set_xlabel('joint angle [deg]')
        ax.set_ylabel('musculotendon length [mm]')
        ax.legend(fontsize=8)
    fig.suptitle(title or spec.name)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def report(result: FitResult, targets: dict) -> str:
    """Text: the fitted values with their bounds, and the errors per muscle and quantity."""
    lines = [
        f'fit of {", ".join(result.muscles)}: {result.evaluations} sweeps, {result.message}'
    ]
    for name, v, b in zip(result.names, result.x, result.bounds):
        at = ' (at bound)' if min(v - b.low, b.high - v) <= 1e-9 * max(1.0, abs(v)) else ''
        lines.append(f'  {name:36s} {v:12.6g}  in [{b.low:.6g}, {b.high:.6g}]{at}: {b.source}')
    for name, s in zip(result.muscles, result.sweeps):
        target = targets[name]
        e = errors(s, target)
        spec = result.model.muscle(name)
        passive = passive_at_rest(spec)
        lo, hi = (math.degrees(target.angle[k]) for k in (0, -1))
        lines.append(f'  {name}: over {len(target.angle)} angles, {lo:g} to {hi:g} deg')
        lines.append(
            f'    moment arm -dl/dtheta: RMS {1e3 * e.arm_rms:.3f} mm, '
            f'max {1e3 * e.arm_max:.3f} mm'
        )
        if target.length is not None:
            lines.append(
                f'    length:               RMS {1e3 * e.length_rms:.3f} mm, '
                f'max {1e3 * e.length_max:.3f} mm'
            )
        lines.append(
            f'    passive force, arm hanging (theta = 0), zero excitation: {passive:.3f} N '
            f'({100 * passive / spec.hill.max_isometric_force:.2f} % of F_max)'
        )
    return '\n'.join(lines)


def _targets(model: mf.ModelFile, muscles, paths) -> dict:
    """Pair --muscle with --target: one each, or 'all' with one target per muscle of the file."""
    muscles = list(muscles)
    if muscles == ['all']:
        muscles = list(model.muscle_names)
    if 'all' in muscles:
        raise mf.ModelFileError('--muscle all cannot be combined with muscle names')
    if len(paths) != len(muscles):
        raise mf.ModelFileError(
            f'--target: {len(paths)} given for {len(muscles)} muscles '
            f'({", ".join(muscles)}); give one target per muscle, in the same order'
        )
    for n in muscles:
        model.muscle(n)
    if len(set(muscles)) != len(muscles):
        raise mf.ModelFileError(f'--muscle lists a muscle twice: {", ".join(muscles)}')
    return {n: read_target(p) for n, p in zip(muscles, paths)}


def _plot_path(pattern: str | None, out: str, name: str, several: bool) -> str:
    if pattern is None:
        stem = os.path.splitext(out)[0]
        return f'{stem}_{name}.png' if several else f'{stem}.png'
    if several and '{muscle}' not in pattern:
        raise mf.ModelFileError('--plot: with several muscles the path needs {muscle}')
    return pattern.replace('{muscle}', name)


def main(args) -> int:
    base = mf.load(args.config)
    targets = _targets(base, args.muscle, args.target)
    paths = dict(zip(targets, args.target))
    free = [k.strip() for k in args.free.split(',') if k.strip()]
    if not free:
        raise mf.ModelFileError('--free needs at least one key')
    overrides = {}
    for item in args.bound or []:
        name, _, rng = item.partition('=')
        try:
            lo, hi = (float(v) for v in rng.split(':'))
        except ValueError:
            raise mf.ModelFileError(f'--bound {item!r}: expected name=low:high') from None
        overrides[name.strip()] = (lo, hi)
    several = len(targets) > 1
    pngs = {n: _plot_path(args.plot, args.out, n, several) for n in targets}
    result = fit_model(base, targets, free, max_nfev=args.max_nfev, overrides=overrides)
    text = report(result, targets)
    stopped = '' if result.converged else (
        f'NOT CONVERGED: stopped on the cap of {result.evaluations} residual evaluations\n'
    )
    header = (
        f'{os.path.basename(args.config)} with {", ".join(targets)} fitted to '
        f'{", ".join(os.path.basename(paths[n]) for n in targets)} by python -m thickwrap_ros '
        'fit\n' + stopped + '\n'.join(text.splitlines()[1:])
    )
    with open(args.out, 'w', encoding='utf-8') as fh:
        fh.write(mf.dump(result.model, header))
    made = []
    try:
        for n, png in pngs.items():
            plot(png, result.model.muscle(n), targets[n],
                 f'{n}: target {os.path.basename(paths[n])}')
            made.append(png)
    except ImportError:
        made = []
    print(text)
    print(f'\nfitted model file ({args.out}):')
    print(mf.dump(result.model), end='')
    for png in made:
        print(f'figure: {png}', file=sys.stderr)
    if not made:
        print('figure: matplotlib not installed, no PNG', file=sys.stderr)
    if not result.converged:
        cap = (f'--max-nfev {args.max_nfev}' if args.max_nfev is not None
               else f'the default cap, 100 per free parameter ({100 * len(result.x)})')
        print(
            f'fit did not converge: least_squares stopped after {result.evaluations} residual '
            f'evaluations, on {cap}. {args.out} holds the values where it stopped; go on '
            f'from them with --config {args.out} (the same --muscle, --target and --free), '
            f'or raise --max-nfev (exit code {EXIT_NOT_CONVERGED})',
            file=sys.stderr,
        )
        return EXIT_NOT_CONVERGED
    return 0


def add_parser(sub) -> None:
    """Register ``fit`` on the subcommand parsers of ``__main__``."""
    p = sub.add_parser(
        'fit', help='fit muscle geometry (and the shared joint and head) to moment-arm tables'
    )
    p.add_argument('--config', required=True, help='model file (model_file schema)')
    p.add_argument(
        '--muscle',
        required=True,
        action='append',
        help='muscle to fit; repeat for a joint fit, or "all" for every muscle of the file',
    )
    p.add_argument(
        '--target',
        required=True,
        action='append',
        help='CSV angle_deg,moment_arm_m[,length_m]; one per muscle, in the order of --muscle',
    )
    p.add_argument(
        '--free',
        required=True,
        help='comma-separated keys to fit: muscle keys (origin frees x and y; bare: every '
        'fitted muscle, NAME.key: that one), joint.centre, joint.rhythm, '
        'SURFACE.a1 / .a2 / .radius',
    )
    p.add_argument('--out', required=True, help='fitted model file (YAML)')
    p.add_argument(
        '--plot',
        default=None,
        help='PNG path (default: --out with .png, or _MUSCLE.png per muscle); '
        '{muscle} is replaced by the muscle name',
    )
    p.add_argument(
        '--max-nfev', type=int, default=None,
        help='cap on residual evaluations (default: 100 per free parameter); a fit that '
        f'stops on it writes the model where it stopped and exits {EXIT_NOT_CONVERGED}',
    )
    p.add_argument(
        '--bound',
        action='append',
        help='replace a bound: name=low:high (name as in the report, e.g. '
        'supraspinatus.origin[1]; with one muscle, origin[1])',
    )
    p.set_defaults(func=main)

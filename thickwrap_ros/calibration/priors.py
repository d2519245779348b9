"""
The priors of ``fit``: the range each free key may take, with the source of each range.

The ranges keep the geometry anatomical: attachment boxes by muscle (``ATTACHMENTS``),
thickness within the range imaging reports (``IMAGING``), the head's radius of curvature
and the joint centre near the head's centre. ``MUSCLE_PRIORS`` and ``SHARED_PRIORS`` are
keyed by the model-file schema's keys (``model.schema.KEYS``); a test keeps them so. A
muscle key without a prior cannot be freed, nor a surface field outside
``SURFACE_FIELDS``. ``fit --bound key=low:high`` replaces any range.

A 3-D muscle (``model.spatial_file.is_spatial``) frees a point's three coordinates (x, y,
z) and its ``insertion_axial``; its ends take ranges about the start, not the planar boxes
of ``ATTACHMENTS`` (``bounds_for``).
"""

from __future__ import annotations

from typing import NamedTuple

from ..model import model_file as mf, spatial_file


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


#: Why a 3-D muscle's ends take ranges about the start rather than ``ATTACHMENTS``.
SPATIAL_ENDS = ("a 3-D muscle's ends may be via points of a path (config/shoulder_3d.yaml: "
                "MoBL-ARMS' DELT2-P3 and its humeral point) and the boxes are planar")


def _attachment(spec, key):
    """Return the anatomical box of ``ATTACHMENTS`` for the muscle's name, or None (3-D)."""
    if spec.spatial:
        return None
    for pattern, table in ATTACHMENTS.items():
        if pattern in spec.name and key in table:
            b = table[key]
            return list(b) if key == 'origin' else [b]
    return None


def _origin(spec, v, rest_length):
    box = _attachment(spec, 'origin')
    if box:
        return box
    why = 'within 2 cm of the start; outside the surface'
    if spec.spatial:
        return [Bound(float(c) - 0.02, float(c) + 0.02, f'{why} ({SPATIAL_ENDS})')
                for c in spatial_file.point3(v)]
    return [Bound(c - 0.02, c + 0.02, why) for c in v]


def _insertion_distance(spec, v, rest_length):
    return _attachment(spec, 'insertion_distance') or [
        Bound(v - 0.03, v + 0.03, 'within 3 cm of the start along the humerus')]


def _insertion_offset(spec, v, rest_length):
    if spec.spatial:
        return [Bound(v - 0.03, v + 0.03,
                      f'within 3 cm of the start along reference x axis ({SPATIAL_ENDS})')]
    return _attachment(spec, 'insertion_offset') or [
        Bound(-0.03, 0.03, 'within 3 cm of the humeral axis')]


def _insertion_axial(spec, v, rest_length):
    return [Bound(v - 0.03, v + 0.03, f'within 3 cm of the start along joint.axis '
                  f'({SPATIAL_ENDS})')]


def _thickness(key):
    def prior(spec, v, rest_length):
        for pattern, table in IMAGING.items():
            if pattern in spec.name and key in table:
                return [table[key]]
        return [Bound(0.0, max(2.0 * v, 1e-3), 'no imaging range known: 0 to twice the start')]
    return prior


def _l0(spec, v, rest_length):
    if rest_length is not None:
        return [Bound(0.9 * rest_length, 1.1 * rest_length,
                      'strain at rest within +-10 %, where imaging measures the thickness')]
    return [Bound(0.5 * v, 1.5 * v, '0.5 to 1.5 times the start')]


#: The prior of each muscle key ``fit`` may free: (spec, start value, rest length) -> Bounds
#: (two for a point, three for a 3-D muscle's). The keys are the model-file schema's
#: ``<muscle>`` keys.
MUSCLE_PRIORS = {
    'origin': _origin,
    'insertion_distance': _insertion_distance,
    'insertion_offset': _insertion_offset,
    'insertion_axial': _insertion_axial,
    'l0': _l0,
    'b0': _thickness('b0'),
    'bmax': _thickness('bmax'),
    'tan_alpha': lambda spec, v, rest: [Bound(-0.2, 0.2, 'a slender cone')],
    'b_e': _thickness('b_e'),
    'lambda': lambda spec, v, rest: [Bound(0.55, 2.0, 'Eq. (5.84) needs lambda > 0.5')],
    'b': _thickness('b'),
    'nu': lambda spec, v, rest: [Bound(0.0, 0.5, 'the model range, Eq. (6.54)')],
}
#: The muscle keys ``fit`` may free (its geometry).
GEOMETRY_KEYS = tuple(MUSCLE_PRIORS)

_CENTRE = ('within 1 cm of the head centre: the centre of rotation stays within a few mm '
           'of it (Poppen and Walker 1976)')
#: The priors of the shared keys: the joint's (``joint.<key>``) and any surface's field.
SHARED_PRIORS = {
    'joint.centre': [Bound(-0.01, 0.01, _CENTRE), Bound(-0.01, 0.01, _CENTRE)],
    'joint.rhythm': [
        Bound(
            0.55,
            1.0,
            'glenohumeral share of humerothoracic elevation: 2/3 (2:1 rhythm, Inman et '
            'al. 1944, J Bone Joint Surg 26(1):1-30); 0.55-0.75 over 0-120 deg in '
            'subjects (McClure et al. 2001, J Shoulder Elbow Surg 10(3):269-277); '
            '1: no scapular rotation',
        )
    ],
}
#: An outline's shift (``centre``) [m] and size (``scale``) against the measured points.
OUTLINE_CENTRE = (-0.005, 0.005, 'within 5 mm of where the outline was measured: a '
                  'segmentation places the head to a few mm')
OUTLINE_SCALE = (0.85, 1.15, 'within 15 % of the measured size: the cuff over the head and '
                 'the segmentation threshold change it by that much')
#: A surface's radius of curvature (``radius``, ``a1``, ``a2``) [m].
SURFACE_PRIOR = (0.018, 0.030, 'humeral head radius of curvature about 22-25 mm (Iannotti et '
                 'al. 1992, J Bone Joint Surg Am 74(4):491-500), with the cuff over it 18-30 mm')
#: A 3-D model's joint centre and a sphere's centre: each coordinate within this of the
#: other's start [m].
CENTRE_SPAN = 0.01
#: The fields of each surface shape that ``fit`` may free. A direction (a cylinder's
#: ``axis``, ``major_axis``) is not; nor is a cylinder's ``centre``, which along the axis
#: changes nothing.
SURFACE_FIELDS = {
    'ellipse': ('a1', 'a2'),
    'circle': ('radius',),
    'outline': ('centre', 'scale'),
    'sphere': ('centre', 'radius'),
    'cylinder': ('radius',),
    'elliptic_cylinder': ('a1', 'a2'),
}


def _head_centre(spec) -> tuple:
    """Return the centre of the muscle's surface in 3-D (the origin for a planar shape)."""
    s = spec.surface
    return tuple(float(c) for c in spatial_file.point3(s.centre)) if s.spatial else (0.0,) * 3


def bounds_for(spec: mf.MuscleSpec, key: str, rest_length: float | None = None) -> list[Bound]:
    """
    Return the bounds of one free key (two or three for a point), each with its reason.

    - origin, insertion_distance, insertion_offset: the anatomical box of ``ATTACHMENTS``
      when the muscle's name contains one of its keys; else the origin within 2 cm of the
      start value, the insertion within 3 cm of it (distance) and of the humeral axis
      (offset). The loader refuses an end inside the surface, so such a trial point is
      rejected whatever the box.
    - a 3-D muscle: each of the origin's x, y, z within 2 cm of the start, and
      insertion_distance, insertion_offset and insertion_axial (the insertion's components
      along reference, reference x axis and axis, ``solver.spatial.drive``) each within
      3 cm of the start. The boxes of ``ATTACHMENTS`` are planar (the head at the origin)
      and its ends may be a path's via points, as in ``config/shoulder_3d.yaml``.
    - thickness (b0, bmax, b, b_e): the imaging range of ``IMAGING`` when the muscle's name
      contains one of its keys, else 0 to twice the start value.
    - joint.centre (shared by every muscle): within 1 cm of the head's centre (the frame's
      origin); the glenohumeral centre of rotation stays within a few mm of the head's
      geometric centre (Poppen and Walker 1976, J Bone Joint Surg Am 58(2):195-200). With
      a 3-D muscle: x, y and z, each within 1 cm (``CENTRE_SPAN``) of the centre of its
      surface (a sphere's, a cylinder's; the origin for a planar shape).
    - a sphere's centre (shared): x, y and z, each within 1 cm of the joint centre, for the
      same reason.
    - the surface's radius, a1, a2 (shared): 18 to 30 mm, the humeral head's radius of
      curvature with the rotator cuff over it; an outline's centre within 5 mm of each
      start coordinate and its scale within 15 % of the start (``OUTLINE_CENTRE``,
      ``OUTLINE_SCALE``).
    - nu: 0 to 0.5, the model's range (0.5: incompressible, Eq. 6.54).
    - l0: 0.9 to 1.1 times the target length with the arm hanging (``rest_length``), where
      imaging measures the thickness: the strain at rest stays within +-10 %, so the
      stretched thickness there stays within about 5 % of b; without a target length, 0.5
      to 1.5 times the start value.
    - tan_alpha: +-0.2; lambda: 0.55 to 2 (Eq. 5.84 needs > 0.5).

    ``fit --bound key=low:high`` replaces any of these.
    """
    if key == 'joint.centre' and spec.spatial:
        return [Bound(c - CENTRE_SPAN, c + CENTRE_SPAN, f'{axis}: {_CENTRE}')
                for axis, c in zip('xyz', _head_centre(spec))]
    if key in SHARED_PRIORS:
        return list(SHARED_PRIORS[key])
    if key == spec.surface.name + '.centre' and spec.surface.shape == 'sphere':
        j = [float(c) for c in spatial_file.point3(spec.joint.centre)]
        why = ('within 1 cm of the joint centre: the centre of rotation stays within a few mm '
               "of the head's centre (Poppen and Walker 1976)")
        return [Bound(c - CENTRE_SPAN, c + CENTRE_SPAN, f'{axis}: {why}')
                for axis, c in zip('xyz', j)]
    if key == spec.surface.name + '.centre' and spec.surface.shape == 'outline':
        low, high, why = OUTLINE_CENTRE
        return [Bound(c + low, c + high, f'centre: {why}') for c in spec.surface.centre]
    if key == spec.surface.name + '.scale' and spec.surface.shape == 'outline':
        low, high, why = OUTLINE_SCALE
        s = spec.surface.scale
        return [Bound(low * s, high * s, f'scale: {why}')]
    if key.startswith(spec.surface.name + '.'):
        field = key.split('.', 1)[1]
        if field not in SURFACE_FIELDS[spec.surface.shape] or field == 'centre':
            raise mf.ModelFileError(f'{key} cannot be fitted (a {spec.surface.shape} frees '
                                    f'{", ".join(SURFACE_FIELDS[spec.surface.shape])})')
        low, high, why = SURFACE_PRIOR
        return [Bound(low, high, f'{field}: {why}')]
    prior = MUSCLE_PRIORS.get(key)
    if prior is None:
        raise mf.ModelFileError(f'{spec.name}.{key} cannot be fitted')
    value = spec.insertion_axial if key == 'insertion_axial' else spec.block()[key]
    return prior(spec, value, rest_length)

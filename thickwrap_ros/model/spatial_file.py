"""
The 3-D model file: which muscles are 3-D, and their surfaces and joints.

The keys (``schema.KEYS``): ``joint.axis`` (theta turns the humerus about it by the
right-hand rule) and ``joint.reference`` (perpendicular to the axis: the humerus' direction
at theta = 0); the shapes ``sphere`` {centre, radius}, ``cylinder`` {centre, axis, radius}
and ``elliptic_cylinder`` {centre, axis, major_axis, a1, a2}; a muscle's
``insertion_axial`` (along the axis). A point takes two or three components (two mean
z = 0), and a 3-D surface without ``centre`` sits at the origin.

A planar model is the special case axis = [0, 0, -1], reference = [0, -1, 0] and
everything at z = 0: then reference x axis = +x, the planar ``insertion_offset`` direction,
and the insertion of ``solver.spatial.drive.JointDrive`` is ``solver.drives.HumerusDrive``'s.
A muscle is 3-D (``is_spatial``) when its surface has a 3-D shape, the joint another axis
or reference, or the joint centre or its origin a z != 0, or its insertion_axial is not 0.
A 3-D muscle is solved by ``solver.spatial`` (``Model3D``, ``Tracker3D``); a planar one by
the planar solver, exactly as before. In a 3-D muscle an ellipse or a circle is the
elliptic or circular cylinder of that cross-section along +z (sigma counter-clockwise about
+z, as in the plane), an outline is refused (it has no 3-D form), and the strand wraps
counter-clockwise about -axis (+z for the planar axis: the planar solver's sense) on a
cylinder, and the shorter way round, in the plane of O, I and the centre, on a sphere
(``solver.spatial.geometry.chart_for``).

``sweep``, the node, ``process`` and ``fit`` solve 3-D muscles; a running node keeps each
muscle planar or 3-D as it started (``require_same_kind``).

Every bad value is a ``ConfigError`` naming the parameter: a zero direction, a reference
or major axis not perpendicular to the axis, an end inside the surface. A direction whose
length is not 1 is normalised with a warning naming it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .schema import PLANAR_AXIS, PLANAR_REFERENCE, SPATIAL_SHAPES
from .spec import ConfigError
from ..solver.spatial.drive import JointDrive, REFERENCE_TOL
from ..solver.spatial.mesh import surface_mesh
from ..solver.spatial.solve3d import Model3D
from ..solver.spatial.surfaces import (
    Cylinder, EllipticCylinder, PERPENDICULAR_TOL, Sphere, SurfaceError, UNIT_TOL,
)

#: The axis along which a planar ellipse or circle is extruded in a 3-D muscle (the
#: planar sigma runs counter-clockwise about it) and the planar major axis.
EXTRUSION_AXIS = (0.0, 0.0, 1.0)
PLANAR_MAJOR_AXIS = (1.0, 0.0, 0.0)


def point3(p) -> np.ndarray:
    """Return a point of two or three components as three (two mean z = 0)."""
    return np.array([*p, 0.0][:3] if len(p) == 2 else p, dtype=float)


def stored_point(p: tuple) -> tuple:
    """Return [x, y, 0] as (x, y): a point in the plane is stored as a planar one."""
    return tuple(p[:2]) if len(p) == 3 and p[2] == 0.0 else tuple(p)


def direction(where: str, v: tuple) -> tuple:
    """Return the unit vector of ``v``; ConfigError when it is zero, a warning when not unit."""
    n = math.sqrt(math.fsum(x * x for x in v))
    if not n > 0.0:
        raise ConfigError(f'{where} must be a non-zero vector, got {list(v)!r}')
    if abs(n - 1.0) > UNIT_TOL:
        warnings.warn(f'{where} {list(v)!r} has length {n:.6g}, not 1: normalised',
                      stacklevel=2)
    return tuple(float(x) / n for x in v)


def perpendicular(where: str, v: tuple, other: str, axis: tuple, tol: float) -> None:
    """Refuse (ConfigError) unless the unit vectors ``v`` and ``axis`` are perpendicular."""
    c = math.fsum(a * b for a, b in zip(v, axis))
    if abs(c) > tol:
        raise ConfigError(f'{where} {list(v)!r} must be perpendicular to {other} '
                          f'{list(axis)!r} (cosine {c:.3g})')


def joint_is_planar(joint) -> bool:
    """Tell whether the joint is the planar one: axis -z, reference -y, centre at z = 0."""
    return (tuple(joint.axis) == PLANAR_AXIS and tuple(joint.reference) == PLANAR_REFERENCE
            and len(joint.centre) == 2)


def is_spatial(m) -> bool:
    """Tell whether a ``MuscleSpec`` is 3-D (module docstring) and goes to the 3-D solver."""
    return (m.surface.shape in SPATIAL_SHAPES or not joint_is_planar(m.joint)
            or len(m.origin) == 3 or m.insertion_axial != 0.0)


def surface(spec):
    """
    Return the 3-D surface of a ``SurfaceSpec`` (``solver.spatial.surfaces``).

    An ellipse or a circle is the cylinder of that cross-section along +z; an outline is
    refused. ConfigError names the surface's field.
    """
    name, shape = spec.name, spec.shape
    try:
        if shape == 'sphere':
            return Sphere(point3(spec.centre), spec.a1)
        if shape == 'cylinder':
            return Cylinder(point3(spec.centre), spec.axis, spec.a1)
        if shape == 'elliptic_cylinder':
            return EllipticCylinder(point3(spec.centre), spec.axis, spec.major_axis, spec.a1,
                                    spec.a2)
        if shape == 'circle':
            return Cylinder((0.0, 0.0, 0.0), EXTRUSION_AXIS, spec.a1)
        if shape == 'ellipse':
            return EllipticCylinder((0.0, 0.0, 0.0), EXTRUSION_AXIS, PLANAR_MAJOR_AXIS,
                                    spec.a1, spec.a2)
    except SurfaceError as exc:
        raise ConfigError(f'{name}: {exc}') from None
    raise ConfigError(f'{name}.shape = {shape}: an outline is planar only; a 3-D model (a '
                      'joint axis, a point with z or a 3-D surface) needs a sphere, cylinder, '
                      'elliptic_cylinder, ellipse or circle')


def check_surface(spec) -> None:
    """Check a 3-D surface block: its directions (perpendicular major axis), then build it."""
    if spec.shape == 'elliptic_cylinder':
        perpendicular(f'{spec.name}.major_axis', spec.major_axis, f'{spec.name}.axis',
                      spec.axis, PERPENDICULAR_TOL)
    surface(spec)


def check_joint(axis: tuple, reference: tuple) -> None:
    """Refuse (ConfigError naming joint.reference) a reference not perpendicular to the axis."""
    perpendicular('joint.reference', reference, 'joint.axis', axis, REFERENCE_TOL)


def drive(m) -> JointDrive:
    """Return the 3-D joint of a ``MuscleSpec``: O, J, axis, reference and the insertion."""
    j = m.joint
    return JointDrive(point3(m.origin), point3(j.centre), j.axis, m.insertion_distance,
                      m.insertion_offset, m.insertion_axial, j.reference, j.rhythm)


def model(m, profile) -> Model3D:
    """Return the 3-D solver's model of a ``MuscleSpec`` with the given ``Profile``."""
    surf = surface(m.surface)
    wrap = None if isinstance(surf, Sphere) else -np.asarray(m.joint.axis, float)
    try:
        return Model3D(surf, profile, drive(m), wrap_axis=wrap)
    except SurfaceError as exc:
        raise ConfigError(f'{m.name}: {exc}') from None


def bone_mesh(m, n: int = 9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the mesh (vertices [m], triangles, normals) of a 3-D muscle's surface, to draw.

    A cylinder covers the origin and the insertion at n angles over the joint's range.
    """
    d, j = drive(m), m.joint
    points = [d.origin, *(d.insertion(th) for th in np.linspace(j.min_angle, j.max_angle, n))]
    return surface_mesh(surface(m.surface), points)


def clearance(m, theta: float) -> tuple[float, float]:
    """Return the signed distances of O and of I(theta) from the surface [m]."""
    surf, d = surface(m.surface), drive(m)
    return surf.closest(d.origin)[0], surf.closest(d.insertion(theta))[0]


def check_geometry(m, angles) -> None:
    """Refuse (ConfigError) an O, or an I(theta) at an angle of ``angles``, inside the surface."""
    surf, d = surface(m.surface), drive(m)
    n, s = m.name, m.surface.name
    if surf.contains(d.origin):
        raise ConfigError(f'{n}.origin {list(m.origin)} lies inside the surface {s!r}; it must '
                          'lie outside')
    for th in angles:
        if surf.contains(d.insertion(th)):
            raise ConfigError(
                f'{n}.insertion_distance = {m.insertion_distance} with {n}.insertion_offset = '
                f'{m.insertion_offset} and {n}.insertion_axial = {m.insertion_axial} puts the '
                f'insertion inside the surface {s!r} at theta = {th:.3f} rad'
            )


def require_same_kind(old, new, tool: str) -> None:
    """
    Refuse (ConfigError naming them) muscles of ``new`` that are 3-D where ``old``'s are planar.

    Or the reverse: a running ``tool`` keeps each muscle planar or 3-D as it started (its
    recording's bone and views are drawn at start).
    """
    was = {m.name: m.spatial for m in old}
    changed = [m for m in new if m.name in was and m.spatial != was[m.name]]
    if changed:
        m = changed[0]
        kind = 'a 3-D muscle (a 3-D surface, joint axis or point)' if m.spatial else 'planar'
        raise ConfigError(
            f'{", ".join(c.name for c in changed)}: the change makes it {kind}; {tool} keeps '
            'a model planar or 3-D as it started: restart it with the new model file')

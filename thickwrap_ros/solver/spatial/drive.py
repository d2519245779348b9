"""
The 3-D joint: the insertion I turns with the humerus about the joint axis.

A joint has a centre J, a unit ``axis`` (theta turns the humerus by the right-hand rule about
it) and a unit ``reference`` perpendicular to the axis, the humerus' direction at theta = 0.
The insertion sits at d = ``insertion_distance`` along the humerus, o = ``insertion_offset``
across it along reference x axis, and z_ax = ``insertion_axial`` along the axis:

    I(theta)    = J + R(k theta) (d reference + o (reference x axis) + z_ax axis)
    dI/dtheta   = k axis x (I - J)
    d2I/dtheta2 = k^2 axis x (axis x (I - J))

R(phi) the rotation by phi about the axis (Rodrigues), k = ``rhythm`` (the share of theta by
which the humerus turns, as ``solver.drives.HumerusDrive``). The origin O is fixed.

The planar model is the case axis = (0, 0, -1), reference = (0, -1, 0), everything at
z = 0: then reference x axis = (1, 0, 0) (the planar offset direction, +x),
R(theta) turns clockwise in the xy-plane and I = J + d (-sin theta, -cos theta) +
o (cos theta, -sin theta), HumerusDrive's insertion.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from .surfaces import cross, SurfaceError, unit, vector

#: The reference may lean off the plane normal to the axis by this much (|cosine|).
REFERENCE_TOL = 1e-9


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotate v by ``angle`` about the unit ``axis`` (right-hand rule, Rodrigues' formula)."""
    c, s = math.cos(angle), math.sin(angle)
    return c * v + s * cross(axis, v) + (1.0 - c) * (axis @ v) * axis


@dataclass(frozen=True, eq=False)
class JointDrive:
    """A fixed origin O and an insertion on the humerus turning about the joint axis."""

    origin: object
    centre: object
    axis: object
    insertion_distance: float
    insertion_offset: float = 0.0
    insertion_axial: float = 0.0
    reference: object = (0.0, -1.0, 0.0)
    rhythm: float = 1.0

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, 'origin', vector(self.origin, 'muscle.origin'))
        set_(self, 'centre', vector(self.centre, 'joint.centre'))
        a = unit(self.axis, 'joint.axis')
        set_(self, 'axis', a)
        ref = unit(self.reference, 'joint.reference')
        if abs(float(ref @ a)) > REFERENCE_TOL:
            raise SurfaceError(
                f'joint.reference {[float(x) for x in ref]} must be perpendicular to joint.axis '
                f'{[float(x) for x in a]} '
                f'(cosine {float(ref @ a):.3g})'
            )
        ref = ref - (ref @ a) * a
        set_(self, 'reference', ref / np.linalg.norm(ref))
        for name in ('insertion_distance', 'insertion_offset', 'insertion_axial', 'rhythm'):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise SurfaceError(f'muscle.{name} must be a finite number, got {v!r}')
            set_(self, name, v)
        if not self.rhythm > 0.0:
            raise SurfaceError(f'joint.rhythm must be > 0, got {self.rhythm!r}')
        local = (self.insertion_distance * self.reference
                 + self.insertion_offset * cross(self.reference, a)
                 + self.insertion_axial * a)
        set_(self, 'local', local)

    def insertion(self, theta: float) -> np.ndarray:
        """I(theta)."""
        return self.centre + rotate(self.local, self.axis, self.rhythm * float(theta))

    def insertion_rate(self, theta: float) -> np.ndarray:
        """dI/dtheta = k axis x (I - J)."""
        return self.rhythm * cross(self.axis, self.insertion(theta) - self.centre)

    def ends(self, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(O, I, dI/dtheta) at theta."""
        i = self.insertion(theta)
        return self.origin, i, self.rhythm * cross(self.axis, i - self.centre)

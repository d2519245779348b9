"""
Check 6: bad input is refused, with the field and the reason.

At construction a malformed surface, joint or model raises ``SurfaceError`` (a zero axis, a
degenerate cylinder, a radius <= 0, an origin inside the surface), and a non-unit axis is
normalised with a warning. In the per-angle call (``Tracker3D.try_update``) an insertion
inside the surface, an angle that is not a number or lies outside the range, and a sphere's
undefined plane come back as a status with the reason, never as an exception.
"""

import math

import numpy as np
import pytest
from spatial_cases import oblique_joint

from thickwrap_ros.solver.spatial.drive import JointDrive
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, EllipticCylinder, Sphere, SurfaceError
from thickwrap_ros.solver.spatial.tracker3d import (
    BAD_INPUT, OK, OUT_OF_RANGE, Tracker3D,
)
from thickwrap_ros.solver.thickness import deltoid_parabola

PROFILE = deltoid_parabola(0.002, 0.012, 0.16, 0.5)


def test_construction_errors_name_the_field():
    drive = oblique_joint()
    with pytest.raises(SurfaceError, match='muscle.origin .* lies inside the cylinder'):
        Model3D(Cylinder([0.02, 0.045, 0.0], [0, 0, 1], 0.03), PROFILE, drive)
    with pytest.raises(SurfaceError, match='cylinder.axis must be a non-zero vector'):
        Model3D(Cylinder([0, 0, 0], [0.0, 0.0, 0.0], 0.03), PROFILE, drive)
    with pytest.raises(SurfaceError, match='cylinder.radius must be a finite number > 0'):
        Cylinder([0, 0, 0], [0, 0, 1], -0.01)
    with pytest.raises(SurfaceError, match='perpendicular'):
        EllipticCylinder([0, 0, 0], [0, 0, 1], [0, 0, 1], 0.04, 0.03)
    with pytest.raises(SurfaceError, match='joint.reference .* perpendicular to joint.axis'):
        JointDrive([0, 0, 0], [0, 0, 0], [0, 1, 0], 0.1)
    with pytest.raises(SurfaceError, match='muscle.insertion_distance must be a finite'):
        JointDrive([0, 0, 0], [0, 0, 0], [0, 0, 1], math.inf)
    with pytest.raises(SurfaceError, match='muscle.wrap_axis must be a non-zero vector'):
        Model3D(Sphere([0, 0, 0], 0.03), PROFILE, drive, wrap_axis=[0, 0, 0])
    with pytest.warns(UserWarning, match='joint.axis .* not 1: normalised'):
        d = JointDrive([0, 0, 0], [0, 0, 0], [0, 0, -3.0], 0.1)
    assert np.allclose(d.axis, [0, 0, -1])


def test_the_per_angle_call_refuses_with_a_status():
    # the humerus swings its insertion into the cylinder around theta = pi
    drive = JointDrive([0.05, 0.04, 0.0], [0.0, -0.04, 0.0], [0, 0, 1], 0.03,
                       reference=[0.0, -1.0, 0.0])
    tr = Tracker3D(Model3D(Cylinder([0.0, 0.0, 0.0], [0, 0, 1], 0.03), PROFILE, drive),
                   min_angle=-1.0, max_angle=4.0)
    out = tr.try_update(math.pi)
    assert out.status == OUT_OF_RANGE and 'insertion I' in out.message
    assert 'inside the cylinder' in out.message and out.sample is None
    for bad in (math.nan, 'abc', None):
        out = tr.try_update(bad)
        assert out.status == BAD_INPUT and out.sample is None
    out = tr.try_update(5.0)
    assert out.status == OUT_OF_RANGE and 'outside' in out.message
    out = tr.try_update(0.3)
    assert out.status == OK and math.isfinite(out.sample.pose.length)

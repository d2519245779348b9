"""
Check 4 (OpenSim): the thin limit against OpenSim 4.6's ``Scholz2015GeometryPath``.

OpenSim's path (Scholz et al. 2015, experimental in 4.6) wraps over ``ContactSphere`` and
``ContactCylinder`` obstacles. Both conventions give the moment arm as -dl/dq
(``computeMomentArm``), ours r = -dl/dtheta. Compared: the same thin strand (b = 0) on the
same geometry, length and arm to 1e-6 relative, on an oblique cylinder and a sphere; OpenSim's
own moment-arm case (a cylinder on the pin axis: r = R at 0 and sqrt(offset^2 - L^2/4) at
90 degrees, the 180-degree pose of zero length left out); and a touchdown/lift-off sweep of
that case over 4 pi in 0.02 rad steps, in which the behaviour of both is recorded.
"""

import math

import numpy as np
import pytest
from spatial_cases import unit

from thickwrap_ros.calibration.osim_target import import_opensim
from thickwrap_ros.solver.spatial.drive import JointDrive
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, Sphere
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.thickness import constant

# scripts/test.sh installs it; the pure tier runs without
pytest.importorskip('opensim', reason='opensim: pip install -r requirements-opensim.txt')
osim = import_opensim()

REL = 1e-6


def opensim_path(surface, drive, hint, q0=0.0):
    """Return a pin joint about +z at J carrying I, O on the ground, one obstacle, a hint."""
    model = osim.Model()
    body = osim.Body('humerus', 1.0, osim.Vec3(0), osim.Inertia(1))
    model.addBody(body)
    j = osim.Vec3(*drive.centre)
    pin = osim.PinJoint('pin', model.getGround(), j, osim.Vec3(0), body, osim.Vec3(0),
                        osim.Vec3(0))
    model.addJoint(pin)
    path = osim.Scholz2015GeometryPath()
    path.setName('path')
    path.appendPathPoint(model.getGround(), osim.Vec3(*drive.origin))
    if isinstance(surface, Sphere):
        geo = osim.ContactSphere(surface.radius, osim.Vec3(*surface.centre), model.getGround())
    else:  # the cylinder's axis is its frame's z, turned about x by phi
        phi = math.atan2(-surface.axis[1], surface.axis[2])
        geo = osim.ContactCylinder(surface.radius, osim.Vec3(*surface.centre),
                                   osim.Vec3(phi, 0.0, 0.0), model.getGround())
    model.addComponent(geo)
    path.appendObstacle(geo, osim.Vec3(*hint))
    path.appendPathPoint(body, osim.Vec3(*(drive.insertion(0.0) - drive.centre)))
    model.addComponent(path)
    pin.upd_coordinates(0).setDefaultValue(q0)  # the path's first solve starts at q0
    state = model.initSystem()
    coord = model.getCoordinateSet().get(0)

    def at(q):
        coord.setValue(state, q)
        model.realizePosition(state)
        return path.getLength(state), path.computeMomentArm(state, coord)

    return at


def pin_case(q0=0.0):
    """Return OpenSim's case: a cylinder of radius 0.2 on the pin axis, O and I 0.5 off it."""
    drive = JointDrive([-0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0, 0, 1], 0.5,
                       reference=[1.0, 0.0, 0.0])
    surface = Cylinder([0.0, 0.0, 0.0], [0, 0, 1], 0.2)
    # over the top (+y) from O to I: clockwise about +z
    model = Model3D(surface, constant(0.0, 1.0), drive, wrap_axis=[0.0, 0.0, -1.0])
    return model, opensim_path(surface, drive, (0.0, 0.2, 0.0), q0)


def test_opensims_moment_arm_case_a_cylinder_on_the_pin_axis():
    model, osim_at = pin_case()
    tr = Tracker3D(model)
    for q in (0.0, math.pi / 2):  # each pose solved fresh, as OpenSim's own test does
        tr.reset()
        p = tr.try_update(q).sample.pose
        _, osim_fresh = pin_case(q)
        length, arm = osim_fresh(q)
        if q == 0.0:
            assert p.moment_arm == pytest.approx(0.2, rel=REL)
        else:
            assert not p.in_contact
            assert p.length == pytest.approx(math.sqrt(2.0) * 0.5, rel=REL)
            assert p.moment_arm == pytest.approx(math.sqrt(0.25 - p.length ** 2 / 4), rel=REL)
        assert p.length == pytest.approx(length, rel=REL)
        assert p.moment_arm == pytest.approx(arm, rel=REL)


CASES = {
    'cylinder_oblique': (Cylinder([0.0, 0.0, 0.0], unit([0.0, -0.3, 1.0]), 0.03),
                         (0.0, 0.03, 0.0)),
    'sphere': (Sphere([0.0, 0.0, 0.004], 0.03), (0.0, 0.03, 0.0)),
}


@pytest.mark.parametrize('name', sorted(CASES))
def test_thin_strand_against_scholz_path(name):
    surface, hint = CASES[name]
    # the joint turns about +z, as OpenSim's pin joint
    drive = JointDrive([0.035, 0.04, 0.012], [-0.015, 0.0, -0.01], [0, 0, 1], 0.11,
                       0.004, 0.02)
    wrap = None if isinstance(surface, Sphere) else [0.0, 0.0, 1.0]
    tr = Tracker3D(Model3D(surface, constant(0.0, 0.16), drive, wrap_axis=wrap))
    first = tr.try_update(0.0).sample.pose
    if isinstance(surface, Sphere):  # OpenSim's contact hint: the middle of our first wrap
        mid = 0.5 * (first.z[1] + first.z[2])
        hint = surface.radius * (math.cos(mid) * first.chart.e1 + math.sin(mid) * first.chart.e2)
    at = opensim_path(surface, drive, hint)
    worst = 0.0
    contacts = set()
    for q in np.arange(0.0, -2.0, -0.02):
        p = tr.try_update(q).sample.pose
        length, arm = at(q)
        contacts.add(p.in_contact)
        worst = max(worst, abs(p.length / length - 1), abs(p.moment_arm - arm) / abs(arm))
        assert p.length == pytest.approx(length, rel=REL)
        assert p.moment_arm == pytest.approx(arm, rel=REL)
    print(f'{name}: worst relative difference to OpenSim {worst:.2e}')
    assert contacts == {True, False}


def test_touchdown_and_lift_off_sweep_over_four_pi():
    model, osim_at = pin_case()
    tr = Tracker3D(model)
    qs = np.arange(0.0, 4.0 * math.pi, 0.02)
    rows = []
    for q in qs:
        out = tr.try_update(q)
        length, arm = osim_at(q)
        ours = (out.sample.pose.length, out.sample.moment_arm, out.sample.pose.in_contact) \
            if out.status == 'OK' else (math.nan, math.nan, None)
        rows.append((q, *ours, length, arm))
    rows = np.array(rows, dtype=float)
    near_zero = np.minimum(np.abs(qs - math.pi), np.abs(qs - 3 * math.pi)) < 0.05
    same = (np.abs(rows[:, 1] - rows[:, 4]) <= REL * np.abs(rows[:, 4])) & ~near_zero
    # the wrap over the top until lift-off, and the free strand after it, agree
    first = qs < 0.9 * math.pi
    assert np.all(same[first])
    dl_ours = np.nanmax(np.abs(np.diff(rows[:, 1])))
    dl_osim = np.nanmax(np.abs(np.diff(rows[:, 4])))
    print(f'sweep: {int(same.sum())} of {len(qs)} samples agree to {REL:g}; largest step '
          f'of the length: ours {dl_ours:.4f}, OpenSim {dl_osim:.4f}; our contact changes at '
          f'{[round(t, 4) for t in tr.transitions]}')
    for k in np.flatnonzero(~same & ~near_zero)[:12]:
        print(f'  q {rows[k, 0]:.2f}: ours l {rows[k, 1]:.6f} r {rows[k, 2]:.6f} contact '
              f'{rows[k, 3]:.0f}; OpenSim l {rows[k, 4]:.6f} r {rows[k, 5]:.6f}')
    assert np.all(np.isfinite(rows[~near_zero, 1]))

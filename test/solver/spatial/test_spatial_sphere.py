"""
Check 2: the sphere.

By mirror symmetry the strand over a sphere stays in the plane through O, I and the centre,
whatever b(s), nu and the joint: its length equals the planar solver's circle case in that
plane (``solver.pose.Model`` on a circle of the same radius) to 1e-10 at every angle, and its
arm -dl/dtheta equals central differences of those planar lengths. O, I and the centre
collinear leave the plane undefined: the per-angle call refuses it with a status.
"""

import numpy as np
import pytest
from spatial_cases import oblique_joint

from thickwrap_ros.solver import contact
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.spatial.drive import JointDrive
from thickwrap_ros.solver.spatial.geometry import sphere_chart
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Sphere
from thickwrap_ros.solver.spatial.tracker3d import OUT_OF_RANGE, Tracker3D
from thickwrap_ros.solver.surface import circle
from thickwrap_ros.solver.thickness import cone, deltoid_parabola

SPHERE = Sphere([0.0, 0.0, 0.003], 0.03)
PROFILES = {
    'deltoid': deltoid_parabola(0.002, 0.012, 0.16, 0.5),
    'cone': cone(0.001, 0.04, 0.16),
}


def planar_length(model: Model3D, theta: float) -> tuple[float, bool]:
    """Return the planar circle case in the plane of O, I(theta) and the centre."""
    o, i, _ = model.drive.ends(theta)
    ch = sphere_chart(SPHERE, o, i)
    o2, i2 = ch.planar(o)[:2], ch.planar(i)[:2]
    planar = Model(circle(SPHERE.radius), model.profile, HumerusDrive(o2, i2, 0.0),
                   integrator='reference')
    pose = contact.solve(planar, 0.0)
    return pose.length, pose.in_contact


def richardson(f, x, h=2e-3):
    d1 = (f(x + h) - f(x - h)) / (2 * h)
    d2 = (f(x + h / 2) - f(x - h / 2)) / h
    return (4 * d2 - d1) / 3


@pytest.mark.parametrize('name', sorted(PROFILES))
def test_sphere_strand_is_the_planar_circle_case_in_the_plane_of_o_i_and_the_centre(name):
    model = Model3D(SPHERE, PROFILES[name], oblique_joint())  # the shorter way round
    tr = Tracker3D(model)
    worst_l = worst_r = 0.0
    contacts = set()
    for th in np.arange(-0.2, 2.4, 0.1):
        out = tr.try_update(th)
        assert out.status == 'OK', out.message
        p = out.sample.pose
        ref, in_contact = planar_length(model, th)
        assert in_contact == p.in_contact
        contacts.add(in_contact)
        worst_l = max(worst_l, abs(p.length / ref - 1.0))
        assert p.length == pytest.approx(ref, rel=1e-10)
        if p.in_contact:
            # the plane of the wrap is the plane of O, I and the centre
            m = np.cross(np.array(p.o) - SPHERE.centre, np.array(p.i) - SPHERE.centre)
            assert abs(p.chart.a @ m) / np.linalg.norm(m) == pytest.approx(1.0, abs=1e-12)
            for pt in (p.r_a, p.r_b):
                assert abs((np.array(pt) - SPHERE.centre) @ p.chart.a) < 1e-13
        if min(abs(th - t) for t in tr.transitions + [99.0]) > 0.02:
            arm = -richardson(lambda t: planar_length(model, t)[0], th)
            worst_r = max(worst_r, abs(p.moment_arm - arm))
            assert p.moment_arm == pytest.approx(arm, rel=1e-7, abs=1e-10)
    print(f'{name}: length {worst_l:.2e} relative, arm {worst_r:.2e} m')
    assert contacts == {True, False}


def test_collinear_origin_insertion_and_centre_are_refused_with_a_status():
    # I(0) = (-0.1, 0, 0.003): O, the centre and I on one line
    drive = JointDrive([0.05, 0.0, 0.003], [-0.2, 0.0, 0.003], [0.0, 0.0, 1.0], 0.1,
                       reference=[1.0, 0.0, 0.0])
    tr = Tracker3D(Model3D(SPHERE, PROFILES['deltoid'], drive))
    out = tr.try_update(0.0)
    assert out.status == OUT_OF_RANGE and 'collinear' in out.message and out.sample is None
    assert tr.try_update(0.3).status == 'OK'

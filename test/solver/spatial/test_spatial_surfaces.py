"""
The surfaces: geodesics, Darboux frames, Jacobi fields, closest points, checked inputs.

References are independent of the closed forms: central differences of shot geodesics
(the Darboux equations, the geodesic property, the Jacobi fields of a varied start), a
dense sampling of the ellipse for the closest point, and the planar ``HumerusDrive``.
"""

import math
import warnings

import numpy as np
import pytest
from spatial_cases import oblique_joint, unit

from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.spatial.drive import JointDrive
from thickwrap_ros.solver.spatial.surfaces import (
    build, Cylinder, EllipticCylinder, Sphere, SurfaceError,
)

SURFACES = {
    'sphere': Sphere([0.01, -0.02, 0.003], 0.03),
    'cylinder': Cylinder([0.0, 0.01, 0.0], unit([0.2, 0.1, 1.0]), 0.025),
    'elliptic_cylinder': EllipticCylinder([0.0, 0.0, 0.01], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0],
                                          0.042, 0.03),
}


def start(surf):
    """Return a surface point and an oblique tangent there."""
    _, x0, N = surf.closest(surf.centre + np.array([0.05, 0.03, 0.02]))
    t = np.cross(N, [0.3, 0.2, 1.0])
    return x0, t / np.linalg.norm(t)


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_shot_geodesics_obey_the_darboux_equations(name):
    surf = SURFACES[name]
    x0, t0 = start(surf)
    h = 1e-5
    for u in (0.0, 0.013, 0.04):
        g, gp, gm = surf.shoot(x0, t0, u), surf.shoot(x0, t0, u + h), surf.shoot(x0, t0, u - h)
        assert abs(surf.closest(g.x)[0]) < 1e-13  # on the surface
        assert np.allclose((gp.x - gm.x) / (2 * h), g.t, atol=1e-8)
        dt, dn, db = ((gp.t - gm.t) / (2 * h), (gp.n - gm.n) / (2 * h),
                      (gp.b - gm.b) / (2 * h))
        # t' = kappa_n n (no geodesic curvature), n' = -kappa_n t + tau_g b, b' = -tau_g n
        assert np.allclose(dt, g.kappa_n * g.n, atol=1e-4)
        assert np.allclose(dn, -g.kappa_n * g.t + g.tau_g * g.b, atol=1e-4)
        assert np.allclose(db, -g.tau_g * g.n, atol=1e-4)
        assert g.kappa_n > 0.0
        assert np.allclose(np.cross(g.t, g.n), g.b, atol=1e-14)


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_jacobi_fields_are_the_variations_of_the_shot_geodesic(name):
    surf = SURFACES[name]
    x0, t0 = start(surf)
    g0 = surf.shoot(x0, t0, 0.0)
    h = 1e-5
    for u in (0.01, 0.03, 0.05):
        g = surf.shoot(x0, t0, u)
        j = surf.jacobi(x0, t0, u)
        # translational: start moved along b with the direction transported (K: j'' + K j = 0)
        xp, xm = x0 + h * g0.b, x0 - h * g0.b
        tp, tm = surf.frame(xp, t0).t, surf.frame(xm, t0).t
        jr = (surf.shoot(xp, tp, u).x - surf.shoot(xm, tm, u).x) / (2 * h) @ g.b
        assert jr == pytest.approx(j.j_r, abs=1e-6)
        # rotational: the direction turned about the normal at the same start
        c, s = math.cos(h), math.sin(h)
        up = surf.shoot(x0, c * t0 + s * g0.b, u).x
        um = surf.shoot(x0, c * t0 - s * g0.b, u).x
        assert (up - um) / (2 * h) @ g.b == pytest.approx(j.j_t, rel=1e-6)
        # the fields solve j'' + K j = 0
        K = surf.gaussian_curvature(g.x)
        jp, jm = surf.jacobi(x0, t0, u + 1e-4), surf.jacobi(x0, t0, u - 1e-4)
        for a, b, c0 in ((jp.j_r, jm.j_r, j.j_r), (jp.j_t, jm.j_t, j.j_t)):
            assert (a - 2 * c0 + b) / 1e-8 == pytest.approx(-K * c0, rel=1e-5, abs=1e-5)
    if name == 'sphere':
        assert surf.jacobi(x0, t0, 0.0) == (1.0, 0.0, 0.0, 1.0)


def test_normal_curvature_and_torsion_of_helices_in_closed_form():
    cyl = SURFACES['cylinder']
    x0, _ = start(cyl)
    N = -cyl.frame(x0, cyl.axis).n
    e_phi = np.cross(cyl.axis, N)
    for beta in (0.0, 0.4, -1.1):
        g = cyl.frame(x0, math.cos(beta) * e_phi + math.sin(beta) * cyl.axis)
        assert g.kappa_n == pytest.approx(math.cos(beta) ** 2 / cyl.radius, rel=1e-14)
        assert g.tau_g == pytest.approx(math.cos(beta) * math.sin(beta) / cyl.radius,
                                        abs=1e-13)


def test_closest_point_and_containment_against_a_dense_sampling():
    ell = SURFACES['elliptic_cylinder']
    sig = np.linspace(0.0, 2 * math.pi, 200001)
    pts = (ell.centre[:, None] + ell.a1 * np.cos(sig) * ell.major_axis[:, None]
           + ell.a2 * np.sin(sig) * ell.minor_axis[:, None])
    for x in ([0.06, 0.01, 0.3], [0.035, 0.01, -0.1], [-0.03, -0.05, 0.0]):
        x = np.array(x)
        d, q, N = ell.closest(x)
        flat = x - (x - ell.centre) @ ell.axis * ell.axis
        brute = np.min(np.linalg.norm(pts - flat[:, None], axis=0))
        assert abs(d) == pytest.approx(brute, abs=1e-8)
        assert (d < 0) == ell.contains(x)
        assert np.allclose(q + d * N, x, atol=1e-12)
    sph = SURFACES['sphere']
    assert sph.contains(sph.centre) and not sph.contains(sph.centre + [0.031, 0, 0])


def test_bad_surfaces_are_refused_at_construction_with_the_field_named():
    with pytest.raises(SurfaceError, match='cylinder.axis must be a non-zero vector'):
        Cylinder([0, 0, 0], [0, 0, 0], 0.02)
    with pytest.raises(SurfaceError, match='cylinder.radius must be a finite number > 0'):
        Cylinder([0, 0, 0], [0, 0, 1], 0.0)
    with pytest.raises(SurfaceError, match='sphere.radius must be a finite number > 0'):
        Sphere([0, 0, 0], -1.0)
    with pytest.raises(SurfaceError, match='sphere.centre must be three finite numbers'):
        Sphere([0, math.nan, 0], 1.0)
    with pytest.raises(SurfaceError, match='elliptic_cylinder.major_axis .* perpendicular'):
        EllipticCylinder([0, 0, 0], [0, 0, 1], [0, 0.2, 1], 0.04, 0.03)  # degenerate
    with pytest.raises(SurfaceError, match='elliptic_cylinder.a2 must be a finite number > 0'):
        EllipticCylinder([0, 0, 0], [0, 0, 1], [1, 0, 0], 0.04, 0.0)
    with pytest.raises(SurfaceError, match='missing field'):
        build({'shape': 'cylinder', 'centre': [0, 0, 0], 'radius': 0.02})
    with pytest.warns(UserWarning, match='cylinder.axis .* has length 2, not 1: normalised'):
        c = Cylinder([0, 0, 0], [0, 0, 2.0], 0.02)
    assert np.allclose(c.axis, [0, 0, 1])
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        Cylinder([0, 0, 0], [0, 0, 1.0], 0.02)  # a unit axis: no warning
    with pytest.raises(SurfaceError, match='joint.axis must be a non-zero vector'):
        JointDrive([0, 0, 0], [0, 0, 0], [0, 0, 0], 0.1)


def test_the_planar_drive_is_the_special_case_of_the_joint():
    planar = HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125, -0.004)
    joint = JointDrive([0.0122, 0.0304, 0.0], [-0.02, 0.0, 0.0], [0, 0, -1], 0.1125, -0.004)
    for th in (-0.2, 0.0, 0.7, 2.9):
        i2 = planar.insertion(th)
        assert np.allclose(joint.insertion(th), [*i2, 0.0], atol=1e-16)
        di2 = planar.evaluate(th, 0.0).di_dp
        assert np.allclose(joint.insertion_rate(th), [*di2, 0.0], atol=1e-16)


def test_insertion_rate_is_the_derivative_of_the_insertion():
    drive = oblique_joint()
    h = 1e-6
    for th in (-0.3, 0.5, 2.0):
        cd = (drive.insertion(th + h) - drive.insertion(th - h)) / (2 * h)
        assert np.allclose(drive.insertion_rate(th), cd, atol=1e-11)
        # the right-hand rule: a small positive turn moves I along axis x (I - J)
        assert drive.insertion_rate(th) @ np.cross(drive.axis, drive.insertion(th)
                                                   - drive.centre) > 0.0

"""
Check 5: every analytic derivative against central differences, on every surface.

- the constraint Jacobian G_z and the driver derivative G_p of ``constraints3d`` against
  central differences of the residual g (the sphere's (q1, q2) by turning the chart);
- the moment arm -dl/dtheta of the velocity level against central differences of the
  lengths of position solves; the length rate against a central difference in time along a
  moving joint; the line-of-action arm -e_CB . dI/dtheta against central differences of
  the insertion, and against -dl/dtheta where the two must agree (constant b, nu = 0).
"""

import math

import numpy as np
import pytest
from spatial_cases import oblique_joint, unit

from thickwrap_ros.solver.spatial import constraints3d, free3d
from thickwrap_ros.solver.spatial.geometry import chart_for
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, EllipticCylinder, Sphere
from thickwrap_ros.solver.thickness import constant, deltoid_parabola

PROFILE = deltoid_parabola(0.002, 0.012, 0.16, 0.5)
SURFACES = {
    'sphere': Sphere([0.0, 0.0, 0.003], 0.03),
    'cylinder': Cylinder([0.0, 0.0, 0.0], unit([0.2, 0.0, 1.0]), 0.03),
    'elliptic_cylinder': EllipticCylinder([0.0, 0.0, 0.0], unit([0.0, 0.1, 1.0]),
                                          [1.0, 0.0, 0.0], 0.042, 0.03),
}


def hint(surface):
    return None if isinstance(surface, Sphere) else [0.0, 0.0, 1.0]


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_constraint_jacobian_against_central_differences(name):
    surface, drive = SURFACES[name], oblique_joint()
    theta = 0.7
    o, i, _ = drive.ends(theta)
    chart = chart_for(surface, o, i, hint(surface))
    z = np.array([0.03, 0.6, 2.2, 0.1, 0.004, 0.3])
    if isinstance(surface, Sphere):
        z[4:] = 0.0
    ev = constraints3d.evaluate(chart, PROFILE, drive, z, theta)
    h = 1e-6
    num = np.empty((6, 6))
    for k in range(6):
        zp, zm = z.copy(), z.copy()
        zp[k] += h
        zm[k] -= h
        num[:, k] = (constraints3d.evaluate(chart, PROFILE, drive, zp, theta).g
                     - constraints3d.evaluate(chart, PROFILE, drive, zm, theta).g) / (2 * h)
    assert np.abs(num - ev.G_z).max() <= 1e-8 * max(1.0, np.abs(ev.G_z).max())
    gp = (constraints3d.evaluate(chart, PROFILE, drive, z, theta + h).g
          - constraints3d.evaluate(chart, PROFILE, drive, z, theta - h).g) / (2 * h)
    assert np.abs(gp - ev.G_p).max() <= 1e-8


def lengths(model, thetas):
    return np.array([free3d.solve(model, t).length for t in thetas])


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_arms_and_length_rate_against_central_differences_of_position_solves(name):
    surface, drive = SURFACES[name], oblique_joint()
    model = Model3D(surface, PROFILE, drive, wrap_axis=hint(surface))
    h = 1e-3
    for theta in (0.0, 0.6, 1.1):
        p = free3d.solve(model, theta)
        assert p.in_contact
        lp, lm, lp2, lm2 = lengths(model, [theta + h, theta - h, theta + h / 2,
                                           theta - h / 2])
        cd = (4 * (lp2 - lm2) / h - (lp - lm) / (2 * h)) / 3  # Richardson, O(h^4)
        assert p.moment_arm == pytest.approx(-cd, rel=1e-7, abs=1e-11)
        # a joint moving as theta(t) = theta + 0.4 sin(3 t): dl/dt at t = 0
        w, amp, dt = 3.0, 0.4, 1e-4
        lt = lengths(model, [theta + amp * math.sin(w * dt), theta - amp * math.sin(w * dt)])
        assert p.length_rate(amp * w) == pytest.approx((lt[0] - lt[1]) / (2 * dt),
                                                       rel=1e-6, abs=1e-11)
        # line of action: -e_CB . dI/dtheta with dI/dtheta from insertion positions
        di = (drive.insertion(theta + 1e-6) - drive.insertion(theta - 1e-6)) / 2e-6
        assert p.line_of_action_moment_arm == pytest.approx(-np.dot(p.e_cb, di), rel=1e-8)


@pytest.mark.parametrize('name', ['sphere', 'cylinder'])
def test_line_of_action_arm_is_minus_dl_dtheta_for_constant_thickness(name):
    surface = SURFACES[name]
    model = Model3D(surface, constant(0.004, 0.16), oblique_joint(), wrap_axis=hint(surface))
    for theta in (0.0, 0.8):
        p = free3d.solve(model, theta)
        assert p.in_contact
        assert p.line_of_action_moment_arm == pytest.approx(p.moment_arm, rel=1e-10)

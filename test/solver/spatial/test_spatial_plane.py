"""
Check 1: the plane comes back.

An elliptic cylinder along the hinge axis with the muscle in a cross-section is the planar
problem of the thesis: the spatial solver must reproduce the planar solver
(``solver.pose.Model``, ``solver.tracker.Tracker``) at every angle of a sweep across lift-off,
to 1e-10 relative, for the thesis' deltoid (section 6.6) and a Table-6.1-like case.
"""

import dataclasses
import math

import numpy as np
import pytest
from spatial_cases import cross_section_model, DELTOID_MAX_ANGLE, deltoid_spec

from thickwrap_ros.solver import wrap
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.spatial import wrap3d
from thickwrap_ros.solver.spatial.geometry import extruded_chart
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import curved_parabola
from thickwrap_ros.solver.tracker import Tracker

REL = 1e-10


def deltoid_pair():
    spec = deltoid_spec()
    spec = dataclasses.replace(spec, joint=dataclasses.replace(spec.joint,
                                                               max_angle=DELTOID_MAX_ANGLE))
    planar = spec.model('reference')
    model = cross_section_model((spec.surface.a1, spec.surface.a2), planar.profile,
                                spec.origin, spec.joint.centre, spec.insertion_distance,
                                spec.insertion_offset)
    return spec, planar, model


def table_6_1_pair():
    # the section 6.5 strand (Eq. 5.84, 5.88: l0 = 20, b_E = 3.5265, lambda = 0.65, nu = 0.5)
    # on the 4.2 x 3.0 ellipse, O at the printed (4.66, 3.91), driven by a humerus at J
    prof = curved_parabola(3.5265, 0.65, 20.0, 0.5)
    o, j, d = (4.66, 3.91), (-2.0, 0.0), 14.0
    planar = Model(Ellipse(4.2, 3.0), prof, HumerusDrive(o, j, d), integrator='reference')
    return planar, cross_section_model((4.2, 3.0), prof, o, j, d)


def compare(planar, model, angles):
    tp, t3 = Tracker(planar), Tracker3D(model)
    worst, contacts = 0.0, set()
    for th in angles:
        a, b = tp.try_update(th), t3.try_update(th)
        assert a.status == b.status == 'OK', (th, a.message, b.message)
        pa, pb = a.sample.pose, b.sample.pose
        assert pa.in_contact == pb.in_contact, th
        contacts.add(pb.in_contact)
        for x, y in ((pa.length, pb.length), (a.sample.moment_arm, b.sample.moment_arm),
                     (a.sample.line_of_action_moment_arm, b.sample.line_of_action_moment_arm),
                     (pa.strain + 1.0, pb.strain + 1.0)):
            err = abs(y - x) / abs(x)
            worst = max(worst, err)
            assert err <= REL, (th, x, y)
        if pb.in_contact:  # the strand stays in the cross-section
            assert abs(pb.z[4]) < 1e-14 and abs(pb.z[5]) < 1e-14
            assert pb.z[1] == pytest.approx(pa.sigma_a, abs=1e-10)
            assert pb.z[2] == pytest.approx(pa.sigma_b, abs=1e-10)
    return worst, contacts, tp.transitions, t3.transitions


def test_deltoid_sweep_across_lift_off_matches_the_planar_solver():
    spec, planar, model = deltoid_pair()
    angles = np.arange(spec.joint.min_angle, DELTOID_MAX_ANGLE + 1e-9, 0.025)
    worst, contacts, lift_p, lift_3 = compare(planar, model, angles)
    print(f'deltoid: worst relative difference {worst:.2e} over {len(angles)} angles')
    assert contacts == {True, False}
    assert len(lift_p) == len(lift_3) == 1
    assert lift_3[0] == pytest.approx(2.86, abs=0.01)
    assert lift_3[0] == pytest.approx(lift_p[0], abs=1e-9)


def test_table_6_1_like_case_matches_the_planar_solver():
    planar, model = table_6_1_pair()
    angles = np.arange(0.0, 1.6, 0.05)
    worst, contacts, _, _ = compare(planar, model, angles)
    print(f'table 6.1 case: worst relative difference {worst:.2e}')
    assert True in contacts


def test_inner_integration_is_the_planar_one_with_its_pull_transmission():
    # the pull ds_OB/ds_OA is integrated here (dy/dsigma = f_s y); in the plane it must equal
    # Eq. (6.44) exp(kappa_v) rho_A/rho_B (ds/dphi)_B/(ds/dphi)_A of the planar solver
    spec, planar, model = deltoid_pair()
    chart = extruded_chart(model.surface, -1)
    prof = planar.profile
    for sa, sb, s_oa, eps in ((0.9, 2.6, 0.03, 0.1), (0.3, 2.9, 0.01, 0.05)):
        ours = wrap3d.integrate(chart, prof, sa, sb, s_oa, eps, 0.0)
        ref = wrap.integrate(planar.surface, prof, sa, sb, s_oa, eps, wrap.REFERENCE)
        assert ours.s_ob == pytest.approx(ref.s_ob, rel=1e-12)
        assert ours.kappa_eps == pytest.approx(ref.kappa_eps, rel=1e-9)
        assert ours.pull == pytest.approx(ref.ds_ob_ds_oa, rel=1e-9)
        assert ours.f_a == pytest.approx(ref.f_a, rel=1e-13)
        assert ours.kappa_T == 0.0
        assert math.isfinite(ours.arc) and ours.arc > 0.0

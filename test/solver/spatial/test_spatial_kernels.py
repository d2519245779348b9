"""
The compiled path of the 3-D solver (``kernels``, ``fast3d``) against the reference path.

The accuracy contract of the spatial solver: |a - b| <= 1e-10 max(|b|, s), s = l0 for lengths
and 1 mm for moment arms, over sweeps on the sphere, the circular cylinder (oblique wraps
included), the elliptic cylinder and the cross-section (plane) case across lift-off, through
the per-sample warm step (``Tracker3D(model, integrator='fast')``) and the compiled loop
(``Tracker3D.run``). With numba disabled the same functions run as plain Python and give the
same numbers.
"""

import math

import numpy as np
import pytest
from spatial_cases import cross_section_model, DELTOID_MAX_ANGLE, deltoid_spec, in_plain_python
from spatial_cases import oblique_joint, unit

from thickwrap_ros.solver import jit
from thickwrap_ros.solver.spatial import kernels
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, EllipticCylinder, Sphere
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.thickness import constant, curved_parabola, deltoid_parabola

REL = 1e-10
ARM_SCALE = 1e-3  # 1 mm

SURFACES = {
    'sphere': Sphere([0.0, 0.0, 0.003], 0.03),
    'cylinder_oblique': Cylinder([0.0, 0.0, 0.0], unit([0.2, 0.0, 1.0]), 0.03),
    'cylinder_steep': Cylinder([0.0, 0.004, 0.0], unit([0.0, 0.45, 1.0]), 0.03),
    'elliptic_cylinder': EllipticCylinder([0.0, 0.0, 0.0], unit([0.0, 0.1, 1.0]),
                                          [1.0, 0.0, 0.0], 0.042, 0.03),
}
PROFILES = {
    'curved_parabola': curved_parabola(0.006, 0.65, 0.16, 0.3),
    'deltoid_parabola': deltoid_parabola(0.002, 0.012, 0.16, 0.5),
    'constant': constant(0.004, 0.16),
}


def model_of(name, profile):
    surface = SURFACES[name]
    hint = None if isinstance(surface, Sphere) else [0.0, 0.0, 1.0]
    return Model3D(surface, PROFILES[profile], oblique_joint(), wrap_axis=hint)


def plane_model():
    spec = deltoid_spec()
    planar = spec.model('reference')
    return cross_section_model((spec.surface.a1, spec.surface.a2), planar.profile, spec.origin,
                               spec.joint.centre, spec.insertion_distance, spec.insertion_offset)


def within(a, b, scale):
    return abs(a - b) <= REL * max(abs(b), scale)


def check_sweep(model, angles):
    """Run both trackers over the angles; return the worst differences (length, arm, line)."""
    ref, fast = Tracker3D(model), Tracker3D(model, integrator='fast')
    l0 = model.profile.l0
    worst = [0.0, 0.0, 0.0]
    contacts = set()
    for th in angles:
        a, b = ref.try_update(th), fast.try_update(th)
        assert a.status == b.status, (th, a.message, b.message)
        if a.status != 'OK':
            continue
        pa, pb = a.sample.pose, b.sample.pose
        assert pa.in_contact == pb.in_contact, th
        contacts.add(pb.in_contact)
        for k, (x, y, s) in enumerate((
                (pb.length, pa.length, l0),
                (b.sample.moment_arm, a.sample.moment_arm, ARM_SCALE),
                (b.sample.line_of_action_moment_arm, a.sample.line_of_action_moment_arm,
                 ARM_SCALE))):
            assert within(x, y, s), (th, k, x, y)
            worst[k] = max(worst[k], abs(x - y) / max(abs(y), s))
    assert fast.warm_failures == 0
    return worst, contacts, ref.transitions, fast.transitions


@pytest.mark.parametrize('profile', sorted(PROFILES))
@pytest.mark.parametrize('name', sorted(SURFACES))
def test_warm_step_agrees_with_the_reference_path(name, profile):
    worst, contacts, lift_ref, lift_fast = check_sweep(model_of(name, profile),
                                                       np.arange(-0.2, 2.6, 0.1))
    print(f'{name} {profile}: worst relative differences length {worst[0]:.1e}, arm '
          f'{worst[1]:.1e}, line of action {worst[2]:.1e}')
    assert contacts == {True, False}
    assert lift_fast == pytest.approx(lift_ref, abs=1e-9)


def test_plane_case_across_lift_off_agrees_with_the_reference_path():
    model = plane_model()
    worst, contacts, lift_ref, lift_fast = check_sweep(
        model, np.arange(1.6, DELTOID_MAX_ANGLE + 1e-9, 0.05))
    print(f'plane (deltoid cross-section): worst {worst}')
    assert contacts == {True, False}
    assert len(lift_fast) == 1 and lift_fast == pytest.approx(lift_ref, abs=1e-9)


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_compiled_loop_agrees_with_the_reference_path(name):
    # a 1 kHz-like stream across lift-off: the loop answers the wrapped samples, the
    # reference tracker the first one and those at and after the lift-off
    model = model_of(name, 'curved_parabola')
    theta = np.concatenate([np.arange(1.0, 1.6, 0.002), np.arange(1.6, 1.7, 0.02)])
    ref = Tracker3D(model).run(theta)
    fast = Tracker3D(model, integrator='fast').run(theta)
    assert fast.status == ref.status
    assert fast.compiled > 0.8 * len(theta) and ref.compiled == 0
    l0 = model.profile.l0
    worst = [0.0, 0.0, 0.0]
    for k in range(len(theta)):
        if ref.status[k] != 'OK':
            continue
        for q, (x, y, s) in enumerate(((fast.length[k], ref.length[k], l0),
                                       (fast.dlength_dtheta[k], ref.dlength_dtheta[k], ARM_SCALE),
                                       (fast.line_of_action_moment_arm[k],
                                        ref.line_of_action_moment_arm[k], ARM_SCALE))):
            assert within(x, y, s), (k, q, x, y)
            worst[q] = max(worst[q], abs(x - y) / max(abs(y), s))
    print(f'{name}: loop over {len(theta)} samples ({fast.compiled} compiled), worst {worst}')


def test_the_loop_stops_where_the_reference_path_must_answer():
    model = model_of('cylinder_oblique', 'curved_parabola')
    tr = Tracker3D(model, integrator='fast')
    first = tr.try_update(1.0).sample.pose
    assert first.in_contact
    theta = np.array([1.001, 1.002, math.nan, 1.003, 1.3])
    out = tr.run(theta)
    assert out.status == ['OK', 'OK', 'BAD_INPUT', 'OK', 'OK']
    # the NaN stops the loop (refused, the last pose kept), 1.003 is compiled again, and the
    # jump to 1.3 beyond max_jump is solved cold
    assert out.compiled == 3 and tr.cold_solves == 2
    assert math.isnan(out.length[2])


def _stream(name):
    """(theta, length, dl/dtheta, line arm) of a short compiled run, for the no-JIT check."""
    model = model_of(name, 'deltoid_parabola') if name != 'plane' else plane_model()
    start = 1.0 if name != 'plane' else 2.0
    theta = start + 0.003 * np.arange(6)
    tr = Tracker3D(model, integrator='fast')
    tr.try_update(theta[0])
    out = tr.run(theta[1:])
    steps = [tr.try_update(th).sample for th in theta[1:3] + 0.001]
    return {'length': list(out.length), 'dl': list(out.dlength_dtheta),
            'line': list(out.line_of_action_moment_arm), 'compiled': out.compiled,
            'steps': [(s.pose.length, s.moment_arm) for s in steps]}


NO_JIT_CASES = ('sphere', 'cylinder_oblique', 'elliptic_cylinder', 'plane')


@pytest.mark.skipif(not jit.JIT, reason='numba is not installed: the plain path is the only one')
def test_plain_python_gives_the_same_numbers():
    plain = in_plain_python('test_spatial_kernels', '{n: m._stream(n) for n in m.NO_JIT_CASES}')
    worst = 0.0
    for name in NO_JIT_CASES:
        got, want = _stream(name), plain[name]
        assert got['compiled'] == want['compiled'] == 5
        for key in ('length', 'dl', 'line'):
            for x, y in zip(got[key], want[key]):
                worst = max(worst, abs(x - y) / abs(y))
                assert x == pytest.approx(y, rel=1e-13, abs=0.0), (name, key)
        for x, y in zip(got['steps'], want['steps']):
            assert x == pytest.approx(y, rel=1e-13, abs=0.0), name
    print(f'compiled against plain Python: worst relative difference {worst:.1e}')


def test_the_warm_step_reports_a_failure_by_its_status():
    model = model_of('sphere', 'constant')
    tr = Tracker3D(model, integrator='fast')
    pose = tr.try_update(1.0).sample.pose
    row = np.empty(kernels.Row.SIZE)
    status, _ = kernels.warm(pose.chart.kernel_args, tr.bundles.prof, tr.bundles.fixed,
                             tr.bundles.drive, tr.bundles.settings, math.nan, pose.theta,
                             np.array(pose.z), np.array(pose.dz_dtheta), False, 0.0,
                             np.zeros(6), np.zeros(6), np.empty((2, 4, 5, 3)), row)
    assert status != kernels.OK and row[kernels.Row.STATUS] == status

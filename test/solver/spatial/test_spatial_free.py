"""
The compiled path over the free strand, lift-off and touchdown against the reference path.

``Tracker3D(model, integrator='fast')`` answers free samples and both transitions compiled
(``loop3d.step``, ``loop3d.track``; the free strand ``straight3d``); the reference tracker
(scipy's DOP853, ``free3d``) is the cross-check: over sweeps up across lift-off and back down
across touchdown, lengths agree to 1e-12 relative, moment arms to 1e-10 relative, statuses
and contact flags are the same, and the transitions' angles agree to 1e-10 rad.
"""

import math

import numpy as np
import pytest
from spatial_cases import in_plain_python, oblique_joint, unit

from thickwrap_ros.solver import jit
from thickwrap_ros.solver.spatial import fast3d, free3d, loop3d, straight3d
from thickwrap_ros.solver.spatial.kernels import Row
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import Cylinder, EllipticCylinder, Sphere
from thickwrap_ros.solver.spatial.tracker3d import Tracker3D
from thickwrap_ros.solver.thickness import curved_parabola

LENGTH_REL, ARM_REL, TRANSITION_ABS = 1e-12, 1e-10, 1e-10
#: On the elliptic cylinder the wrapped lengths near lift-off differ by up to 1e-12 relative
#: already (the fixed-step integration against DOP853 at rtol 1e-12, test_spatial_kernels).
LENGTH_REL_OF = {'elliptic_cylinder': 1e-11}

SURFACES = {
    'sphere': (Sphere([0.0, 0.0, 0.003], 0.03), None),
    'cylinder_oblique': (Cylinder([0.0, 0.0, 0.0], unit([0.2, 0.0, 1.0]), 0.03),
                         [0.0, 0.0, 1.0]),
    'elliptic_cylinder': (EllipticCylinder([0.0, 0.0, 0.0], unit([0.0, 0.1, 1.0]),
                                           [1.0, 0.0, 0.0], 0.042, 0.03), [0.0, 0.0, 1.0]),
}
#: The thick strand lifts off near 1.53 rad (sphere, cylinder) and 1.62 rad (ellipse).
UP = np.arange(1.3, 1.85, 0.004)
SWEEP = np.concatenate([UP, UP[::-1][1:]])  # up across lift-off, down across touchdown
FREE = np.arange(1.9, 2.1, 0.001)  # clear of every surface by 5 mm or more


def model_of(name):
    surface, hint = SURFACES[name]
    return Model3D(surface, curved_parabola(0.006, 0.65, 0.16, 0.3), oblique_joint(),
                   wrap_axis=hint)


def relative(a, b):
    return float(np.max(np.abs(a - b) / np.abs(b)))


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_a_run_across_lift_off_and_touchdown_is_compiled_and_agrees(name):
    model = model_of(name)
    ref_tracker, fast_tracker = Tracker3D(model), Tracker3D(model, integrator='fast')
    ref, fast = ref_tracker.run(SWEEP), fast_tracker.run(SWEEP)
    assert fast.status == ref.status == ['OK'] * len(SWEEP)
    assert list(fast.in_contact) == list(ref.in_contact)
    assert fast.in_contact[0] and not fast.in_contact[len(UP) - 1] and fast.in_contact[-1]
    # every sample but the first (cold) one compiled, the transitions too
    assert fast.compiled == len(SWEEP) - 1 and ref.compiled == 0
    assert fast_tracker.cold_solves == 1 and fast_tracker.warm_failures == 0
    worst = (relative(fast.length, ref.length), relative(fast.dlength_dtheta, ref.dlength_dtheta),
             relative(fast.line_of_action_moment_arm, ref.line_of_action_moment_arm))
    assert worst[0] <= LENGTH_REL_OF.get(name, LENGTH_REL), worst
    assert worst[1] <= ARM_REL and worst[2] <= ARM_REL, worst
    moved = np.isfinite(fast.transition)
    assert list(moved) == list(np.isfinite(ref.transition)) and moved.sum() == 2
    lift, touch = fast.transition[moved]
    assert UP[0] < lift < UP[-1] and abs(lift - touch) < 1e-10  # the gap's one root
    assert np.max(np.abs(fast.transition[moved] - ref.transition[moved])) <= TRANSITION_ABS
    assert fast_tracker.transitions == pytest.approx(ref_tracker.transitions, abs=TRANSITION_ABS)
    print(f'{name}: {len(SWEEP)} samples, {fast.compiled} compiled, worst length {worst[0]:.1e},'
          f' arm {worst[1]:.1e}, line {worst[2]:.1e}, lift-off {lift:.12f} rad, transitions '
          f'within {np.max(np.abs(fast.transition[moved] - ref.transition[moved])):.1e} rad')


@pytest.mark.parametrize('name', ('sphere', 'cylinder_oblique'))
def test_the_per_sample_step_crosses_lift_off_and_touchdown_as_the_reference(name):
    model = model_of(name)
    ref, fast = Tracker3D(model), Tracker3D(model, integrator='fast')
    theta = SWEEP[::3]
    for th in theta:
        a, b = ref.try_update(th), fast.try_update(th)
        assert a.status == b.status == 'OK', (th, a.message, b.message)
        pa, pb = a.sample.pose, b.sample.pose
        assert pa.in_contact == pb.in_contact, th
        assert abs(pb.length - pa.length) <= LENGTH_REL * pa.length
        assert abs(b.sample.moment_arm - a.sample.moment_arm) <= ARM_REL * abs(a.sample.moment_arm)
        assert (a.sample.transition is None) == (b.sample.transition is None), th
        if a.sample.transition is not None:
            assert abs(b.sample.transition - a.sample.transition) <= TRANSITION_ABS
    assert len(fast.transitions) == 2 and fast.cold_solves == 1 and fast.warm_failures == 0
    assert fast.warm_solves == len(theta) - 1


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_the_free_strand_rate_is_the_derivative_of_its_length(name):
    tracker = Tracker3D(model_of(name), integrator='fast')
    h = 1e-5
    theta = np.concatenate([[FREE[0] - 0.01], np.repeat(FREE[::20], 3) + np.tile([-h, 0, h],
                                                                                 len(FREE[::20]))])
    out = tracker.run(theta)
    assert not out.in_contact.any() and out.compiled == len(theta) - 1
    l, dl = out.length[1:].reshape(-1, 3), out.dlength_dtheta[1:].reshape(-1, 3)
    central = (l[:, 2] - l[:, 0]) / (2.0 * h)
    assert np.max(np.abs(central - dl[:, 1]) / np.abs(dl[:, 1])) < 1e-8
    # straight: the moment arm is the line-of-action arm
    assert np.array_equal(out.line_of_action_moment_arm, -out.dlength_dtheta, equal_nan=True)


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_the_compiled_gap_is_free3ds_and_its_tube_bounds_it(name):
    model = model_of(name)
    b = fast3d.args(model, 8)
    for th in np.linspace(1.4, 2.4, 11):
        pose, g_ref = free3d.straight(model, th)
        status, chart, o, i, _, length, eps, e = straight3d.strand(b.base, b.hint, b.prof,
                                                                   b.drive, th)
        assert status == 0 and length == pytest.approx(pose.length, rel=1e-15)
        g, s, tube = straight3d.gap(chart, b.prof, o, e, length, eps)
        assert g == pytest.approx(g_ref, abs=1e-15) and s == pytest.approx(pose.s_ob, abs=1e-9)
        # the tube clearance is below the gap and below d(r) - b everywhere along the strand,
        # and close to the gap (so the bound spares gaps)
        ss = np.linspace(0.0, length, 4001)
        dense = min(model.surface.closest(o + s_ * np.asarray(e))[0]
                    - model.profile.at(s_, eps).b for s_ in ss)
        assert tube <= min(g, dense) and tube > g - 1e-4, (th, tube, g, dense)


@pytest.mark.parametrize('name', ('sphere', 'elliptic_cylinder'))
def test_a_free_stream_is_bounded_from_the_last_pose_and_never_above_the_gap(name):
    model = model_of(name)
    tracker = Tracker3D(model, integrator='fast')
    skipped = 0
    last = None
    for th in FREE[::-4]:  # toward the surface: the gap shrinks, the bound must keep below it
        pose = tracker.try_update(th).sample.pose
        assert not pose.in_contact
        gap = free3d.straight(model, th)[1]
        assert pose.clearance <= gap, th
        if last is not None and pose.s_ob == last.s_ob:  # the gap was not evaluated
            skipped += 1
        last = pose
    assert skipped > 0.8 * len(FREE[::-4])
    # the free pose's cross-section direction is perpendicular to its strand
    assert abs(np.dot(pose.e_pb, pose.e_cb)) < 1e-12


@pytest.mark.parametrize('name', ('sphere', 'cylinder_oblique'))
def test_the_step_solves_a_touchdown_from_the_touching_point(name):
    model = model_of(name)
    tracker = Tracker3D(model, integrator='fast')
    free = tracker.try_update(1.6).sample.pose
    assert not free.in_contact
    row = np.empty(Row.SIZE)
    b = tracker.bundles
    status = loop3d.step(b.base, b.hint, b.prof, b.fixed, b.drive, b.settings, 1.45,
                         fast3d.state_of(free), np.empty((2, 4, 5, 3)), row)
    # the gap at 1.45 rad is below zero: the wrapped solve from the strand's touching point
    assert status == 0 and row[Row.IN_CONTACT] == 1.0 and row[Row.Z + 2] > row[Row.Z + 1]
    wrapped = Tracker3D(model).try_update(1.45).sample
    assert row[Row.LENGTH] == pytest.approx(wrapped.pose.length, rel=LENGTH_REL)
    assert -row[Row.DLENGTH] == pytest.approx(wrapped.moment_arm, rel=ARM_REL)
    assert math.isnan(row[Row.TRANSITION])


def test_the_loop_keeps_to_the_trackers_angle_range():
    model = model_of('cylinder_oblique')
    theta = np.arange(1.0, 1.4, 0.01)
    ref = Tracker3D(model, max_angle=1.2).run(theta)
    fast = Tracker3D(model, integrator='fast', max_angle=1.2).run(theta)
    assert fast.status == ref.status
    assert fast.status.count('OUT_OF_RANGE') == int(np.sum(theta > 1.2)) > 0


def _sweep(name):
    """(lengths, arms, transitions, compiled) of a short compiled run across both transitions."""
    theta = np.concatenate([np.arange(1.45, 1.62, 0.01), np.arange(1.62, 1.44, -0.01)])
    out = Tracker3D(model_of(name), integrator='fast').run(theta)
    return {'length': list(out.length), 'dl': list(out.dlength_dtheta),
            'transition': [float(t) for t in out.transition[np.isfinite(out.transition)]],
            'compiled': out.compiled}


@pytest.mark.skipif(not jit.JIT, reason='numba is not installed: the plain path is the only one')
def test_plain_python_crosses_the_transitions_with_the_same_numbers():
    plain = in_plain_python('test_spatial_free',
                            "{n: m._sweep(n) for n in ('sphere', 'cylinder_oblique')}")
    for name, want in plain.items():
        got = _sweep(name)
        assert got['compiled'] == want['compiled'] == len(got['length']) - 1
        assert len(got['transition']) == len(want['transition']) == 2
        assert got['transition'] == pytest.approx(want['transition'], abs=1e-13)
        for key in ('length', 'dl'):
            assert got[key] == pytest.approx(want[key], rel=1e-13, abs=0.0), (name, key)

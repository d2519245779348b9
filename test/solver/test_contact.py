"""Contact transitions, and the poses the model cannot represent."""

import math

import numpy as np
import pytest

from thickwrap_ros.solver import contact
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import deltoid_parabola
from thickwrap_ros.solver.tracker import OK, OUT_OF_RANGE, Tracker


def lifting_model(integrator='auto'):
    """O raised and a thinner muscle: it lifts off the humeral head near 87 deg."""
    return Model(
        Ellipse(0.042, 0.030),
        deltoid_parabola(0.0, 0.01, 0.16, 0.5),
        HumerusDrive((0.01, 0.045), (-0.02, 0.0), 0.1125),
        integrator=integrator,
    )


@pytest.mark.parametrize('integrator', ['fast', 'reference'])
def test_liftoff_and_touchdown_are_located_and_continuous(integrator):
    m = lifting_model(integrator)
    tr = Tracker(m)
    up = np.radians(np.arange(70.0, 100.0, 0.25))
    samples = [tr.update(t, 1.0) for t in np.concatenate([up, up[::-1]])]
    contact_flags = [s.pose.in_contact for s in samples]
    assert contact_flags[0] and not contact_flags[len(up) - 1] and contact_flags[-1]
    assert len(tr.transitions) == 2
    lift, touch = tr.transitions
    assert lift == pytest.approx(touch, abs=1e-9)  # same event both ways
    # at the event the straight muscle just touches and the wrapped arc shrinks to zero
    free, g = contact.straight(m, lift)
    assert abs(g) < 1e-12
    before = [s.pose for s in samples[: len(up)] if s.pose.in_contact][-1]
    wrapped = m.solve(lift - 1e-7, guess=before.z)
    assert 0 <= wrapped.sigma_b - wrapped.sigma_a < 1e-4
    # lengths meet at the event: compare with the straight length carried back by its slope
    assert wrapped.length == pytest.approx(free.length - 1e-7 * free.dlength_dp, abs=1e-11)
    assert -wrapped.dlength_dp == pytest.approx(-free.dlength_dp, rel=1e-4)
    # continuity: the step across the event is no larger than the steps on either side of it
    k = next(j for j in range(len(up)) if not contact_flags[j]) - 1
    for key in ('length', 'moment_arm', 'length_rate'):
        vals = np.array(
            [
                getattr(s.pose, key) if key == 'length' else getattr(s, key)
                for s in samples[: len(up)]
            ]
        )
        d = np.abs(np.diff(vals))
        assert d[k] <= 1.5 * max(d[k - 1], d[k + 1]), key
    # free poses: positive gap; wrapped poses: non-negative arc
    for s in samples:
        if s.pose.in_contact:
            assert s.pose.sigma_b >= s.pose.sigma_a
        else:
            assert contact.straight(m, s.theta)[1] >= -1e-12


def test_default_deltoid_stays_wrapped_over_its_range():
    tr = Tracker(
        Model(
            Ellipse(0.042, 0.030),
            deltoid_parabola(0.0, 0.03, 0.16, 0.5),
            HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125),
        )
    )
    assert all(tr.update(t).pose.in_contact for t in np.radians(np.linspace(-10, 100, 23)))


def test_out_of_range_poses_are_explicit():
    m = Model(
        Ellipse(0.042, 0.030),
        deltoid_parabola(0.0, 0.03, 0.16, 0.5),
        HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.02),
    )  # |JI| too short
    res = Tracker(m).try_update(0.0)
    assert res.status == OUT_OF_RANGE and 'insertion' in res.message
    far = Model(
        Ellipse(0.042, 0.030),
        deltoid_parabola(0.0, 0.003, 0.02, 0.5),
        HumerusDrive((0.0122, 0.0304), (-0.02, 0.0), 0.1125),
    )  # strain > 1/nu = 2
    res = Tracker(far).try_update(1.5)
    assert res.status == OUT_OF_RANGE and 'strain' in res.message
    inside = Model(
        Ellipse(0.042, 0.030),
        deltoid_parabola(0.0, 0.03, 0.16, 0.5),
        HumerusDrive((0.0, 0.01), (-0.02, 0.0), 0.1125),
    )
    assert Tracker(inside).try_update(0.3).status == OUT_OF_RANGE


def test_bad_angles_are_explicit():
    tr = Tracker(lifting_model())
    for bad in (math.nan, math.inf, -math.inf, 'x', None):
        res = tr.try_update(bad)
        assert res.status == 'BAD_INPUT' and res.sample is None
    assert tr.try_update(0.5).status == OK


def test_contour_of_a_free_muscle_is_straight_and_clears_the_bone():
    m = lifting_model()
    pose = contact.solve(m, math.radians(95))
    assert not pose.in_contact
    c = m.contour(pose)
    centre = c[0]
    assert np.allclose(centre[0], pose.o) and np.allclose(centre[-1], pose.i, atol=1e-12)
    e = (centre[-1] - centre[0]) / np.linalg.norm(centre[-1] - centre[0])
    rel = centre - centre[0]
    d = rel[:, 0] * e[1] - rel[:, 1] * e[0]
    assert np.max(np.abs(d)) < 1e-12
    gaps = [m.surface.closest(*p)[0] for p in c[2]]
    assert min(gaps) >= -1e-12
    assert c.shape[1] == m.contour(m.solve(0.5)).shape[1]

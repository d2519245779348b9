"""
Property tests (hypothesis): the public API on random geometry, and the strand gap.

- ``Tracker.try_update`` never raises and meets its residual on random geometry, thickness
  and angles (``THICKWRAP_PROPERTY_EXAMPLES`` examples, default 150);
- the compiled gap of a free strand equals scipy's bounded search in plain Python on random
  strands, clear of the surface and cutting into it. ``strand_gap`` transcribes
  ``scipy.optimize.minimize_scalar(method='bounded')``; here the gap is computed the way
  ``contact.gap`` did before: a Python closest-point Newton on the ellipse (Eq. 3.10), the
  profile's b(s) and scipy itself. Run without numba (THICKWRAP_NO_JIT=1) the transcription
  returns scipy's minimiser bit for bit; compiled, the minimiser may move within the flat
  bottom of the gap.
"""

import math
import os

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from test_strand_gap import python_closest  # the plain-Python closest point (test/solver)
from thickwrap_ros.solver import contact
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.surface import Ellipse
from thickwrap_ros.solver.thickness import deltoid_parabola
from thickwrap_ros.solver.tracker import OK, Tracker

hypothesis = pytest.importorskip('hypothesis', reason='the property tests need hypothesis')
given, settings, st, HealthCheck = (hypothesis.given, hypothesis.settings,
                                    hypothesis.strategies, hypothesis.HealthCheck)


PROFILE_EXAMPLES = int(os.environ.get('THICKWRAP_PROPERTY_EXAMPLES', '150'))


@settings(
    max_examples=PROFILE_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    a1=st.floats(0.02, 0.06),
    ratio=st.floats(0.4, 1.0),
    bmax=st.floats(0.0, 0.03),
    b0=st.floats(0.0, 1.0),
    l0=st.floats(0.08, 0.3),
    nu=st.floats(0.0, 0.5),
    ox=st.floats(-0.06, 0.08),
    oy=st.floats(0.0, 0.08),
    jx=st.floats(-0.04, 0.0),
    length_ji=st.floats(0.02, 0.2),
    thetas=st.lists(st.floats(-3.5, 3.5), min_size=1, max_size=4),
)
def test_public_api_never_raises_and_meets_its_residual(
    a1, ratio, bmax, b0, l0, nu, ox, oy, jx, length_ji, thetas
):
    model = Model(
        Ellipse(a1, a1 * ratio),
        deltoid_parabola(b0 * bmax, bmax, l0, nu),
        HumerusDrive((ox, oy), (jx, 0.0), length_ji),
    )
    tr = Tracker(model)
    for th in thetas:
        res = tr.try_update(th, 0.3)
        assert res.status in ('OK', 'OUT_OF_RANGE', 'SOLVER_FAILED', 'BAD_INPUT')
        if res.status == OK:
            p = res.sample.pose
            assert p.residual <= 1e-9 * l0
            assert all(
                math.isfinite(v)
                for v in (
                    p.length,
                    res.sample.moment_arm,
                    res.sample.length_rate,
                    res.sample.line_of_action_moment_arm,
                    p.strain,
                )
            )
        else:
            assert res.message and res.sample is None


#: A strand cutting in deeper than this [m] is compared by the sign of its gap only.
DEEP = 1e-3


def scipy_gap(model, o, i, eps):
    length = math.dist(o, i)
    ex, ey = (i[0] - o[0]) / length, (i[1] - o[1]) / length
    a1, a2 = model.surface.a1, model.surface.a2

    def dist(s):
        b = model.profile.at(s, eps).b
        return python_closest(a1, a2, o[0] + s * ex - b * ey, o[1] + s * ey + b * ex)

    grid = np.linspace(0.0, length, contact.GAP_SAMPLES)
    d_grid = [dist(s)[0] for s in grid]
    k = int(np.argmin(d_grid))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(lambda s: dist(s)[0], bounds=(lo, hi), method='bounded',
                          options={'xatol': 1e-12 * length})
    s_min = float(res.x) if res.fun < d_grid[k] else float(grid[k])
    return (*dist(s_min)[:1], s_min, dist(s_min)[1])


@settings(max_examples=300, deadline=None)
@given(a1=st.floats(0.01, 0.05), ratio=st.floats(0.5, 1.5), bmax=st.floats(0.0, 0.02),
       ox=st.floats(-0.08, 0.08), oy=st.floats(0.02, 0.08), theta=st.floats(-0.3, 2.2),
       eps=st.floats(-0.3, 0.4))
def test_compiled_gap_equals_scipy_bounded_search(a1, ratio, bmax, ox, oy, theta, eps):
    surf = Ellipse(a1, a1 * ratio)
    drive = HumerusDrive((ox, oy), (-0.005, 0.0), 0.12)
    i = drive.insertion(theta)
    if surf.contains(ox, oy) or surf.contains(*i) or math.dist((ox, oy), i) < 1e-3:
        return
    model = Model(surf, deltoid_parabola(0.3 * bmax, bmax, 0.15, 0.4), drive)
    got = contact.gap(model, (ox, oy), i, eps)
    want = scipy_gap(model, (ox, oy), i, eps)
    length = math.dist((ox, oy), i)
    if min(got[0], want[0]) < -DEEP:
        # cutting deep in: from a point inside the ellipse the closest boundary point is not
        # unique near the medial axis, and a last-bit difference may pick another local
        # one; the solver uses only the sign of such a gap (the muscle cuts in)
        assert got[0] < 0.0 and want[0] < 0.0
        return
    assert got[0] == pytest.approx(want[0], rel=1e-12, abs=1e-15)  # gap [m]
    # where the gap has its minimum, it is flat: rounding in the last bit of d(s) moves the
    # minimiser by up to sqrt(machine epsilon) of the length, and the surface angle with it
    assert got[1] == pytest.approx(want[1], abs=2e-8 * length)
    assert math.remainder(got[2] - want[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-6)

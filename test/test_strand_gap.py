"""
The compiled gap of a free strand against scipy's bounded search in plain Python.

Run without numba (THICKWRAP_NO_JIT=1) the transcription returns scipy's minimiser bit for
bit; compiled, the minimiser may move within the flat bottom of the gap (see below).

``strand_gap`` transcribes ``scipy.optimize.minimize_scalar(method='bounded')``; here the
gap is computed the way ``contact.gap`` did before: a Python closest-point Newton on the
ellipse (Eq. 3.10), the profile's b(s) and scipy itself. Gap, closest approach and surface
angle must agree on random strands, clear of the surface and cutting into it.
"""

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from thickwrap_ros.solver import contact
from thickwrap_ros.solver.drives import HumerusDrive
from thickwrap_ros.solver.pose import Model
from thickwrap_ros.solver.surface import Ellipse, ellipse_closest
from thickwrap_ros.solver.thickness import deltoid_parabola


#: A strand cutting in deeper than this [m] is compared by the sign of its gap only.
DEEP = 1e-3


def python_closest(a1, a2, x, y):
    s = math.atan2(y / a2, x / a1)
    for _ in range(50):
        c, n = math.cos(s), math.sin(s)
        dx, dy = x - a1 * c, y - a2 * n
        f1 = dx * a1 * n - dy * a2 * c
        speed2 = (a1 * n) ** 2 + (a2 * c) ** 2
        f2 = speed2 + dx * a1 * c + dy * a2 * n
        step = f1 / (f2 if f2 > 0.0 else speed2)
        s -= step
        if abs(step) < 1e-14:
            break
    d = math.hypot(x - a1 * math.cos(s), y - a2 * math.sin(s))
    return (-d if (x / a1) ** 2 + (y / a2) ** 2 <= 1.0 else d), s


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


@pytest.mark.parametrize('x, y', [(0.05, 0.01), (0.0, 0.0301), (-0.01, 0.005), (0.03, -0.04)])
def test_closest_point_is_a_foot_of_the_normal(x, y):
    """The closest point lies on the ellipse and p - x_Q is normal to it (Eq. 3.10)."""
    a1, a2 = 0.042, 0.03
    d, s = ellipse_closest((a1, a2), x, y)
    qx, qy = a1 * math.cos(s), a2 * math.sin(s)
    tx, ty = -a1 * math.sin(s), a2 * math.cos(s)
    assert abs((x - qx) * tx + (y - qy) * ty) < 1e-15
    assert abs(d) == pytest.approx(math.hypot(x - qx, y - qy), rel=1e-14)
    assert (d < 0) == ((x / a1) ** 2 + (y / a2) ** 2 <= 1.0)
    assert python_closest(a1, a2, x, y) == pytest.approx((d, s), rel=1e-14, abs=1e-16)

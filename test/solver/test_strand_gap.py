"""The closest point of the ellipse, which the free strand's compiled gap is built on."""

import math

import pytest

from thickwrap_ros.solver.surface import ellipse_closest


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

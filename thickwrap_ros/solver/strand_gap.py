"""
The gap of a free straight strand over the surface, in one compiled call.

``contact.gap`` asks, for a muscle that clears the surface, how close its inner boundary
r(s) - b(s) e_perp comes to the surface: the smallest signed distance over s in [0, l],
where it is reached, and the surface point there. It samples ``samples`` points along the
strand and refines the smallest with a bounded Brent search. Each distance is a Newton
solve for the closest surface point (``shapes.closest``), and b(s) is the
stretched profile (``thickness.profile_point``), so one gap takes about 90 closest-point
solves.

In Python that costs 0.5-0.7 ms per sample: a muscle off the bone (the supraspinatus and
the middle deltoid of ``config/shoulder.yaml`` over most of their range) then took ten
times as long as a wrapped one, more than a 1 kHz stream allows. Compiled, the same
solves take a few microseconds. The refinement is scipy's bounded Brent method
(``scipy.optimize.minimize_scalar(method='bounded')``, i.e. ``fminbound``), transcribed
step for step in ``brent`` so that it visits the same points and returns the same
minimiser; numba cannot call scipy's Python implementation.
"""

from __future__ import annotations

import math

import numpy as np

from . import shapes
from .brent import minimum_start, minimum_step
from .jit import jit
from .thickness import profile_point


@jit
def _boundary_distance(surf, prof, o, e, p, eps, s):
    b = profile_point(prof, s, eps)[0]
    return shapes.closest(surf, o[0] + s * e[0] - b * p[0], o[1] + s * e[1] - b * p[1])


@jit
def strand_gap(surf, prof, o, i, eps, samples, xatol_rel):
    """
    Return (gap, s at closest approach, sigma there) of the straight strand O -> I.

    ``surf`` and ``prof`` are the surface's and the profile's ``kernel_args``; the
    closest approach is refined to ``xatol_rel`` times the strand length.
    """
    length = math.hypot(i[0] - o[0], i[1] - o[1])
    e = ((i[0] - o[0]) / length, (i[1] - o[1]) / length)
    p = (e[1], -e[0])
    args = (surf, prof, o, e, p, eps)
    grid = np.linspace(0.0, length, samples)
    k, best = 0, math.inf
    for j in range(samples):
        d = _boundary_distance(*args, grid[j])[0]
        if d < best:  # the first of equal minima, as numpy's argmin
            k, best = j, d
    done, x, st = minimum_start(grid[max(k - 1, 0)], grid[min(k + 1, samples - 1)],
                                xatol_rel * length)
    while not done:
        done, x, st = minimum_step(st, _boundary_distance(*args, x)[0])
    s_min = x if st.fx < best else grid[k]
    d, sigma = _boundary_distance(*args, s_min)
    return d, s_min, sigma

"""
How the muscle ends and the strain depend on the driver p and the fourth unknown q.

The constraints of Eq. (6.33)-(6.36) have four equations. Three unknowns are always
(s_OA, sigma_A, sigma_B); the fourth, q, and the driver p depend on the scenario
(end of section 6.4: the inputs can be exchanged):

- ``HumerusDrive``: p = humerus angle theta, q = strain eps. O is fixed, I is fixed on
  the humerus (distance along its axis and offset across it) and turns about the joint
  centre J. This is how the node runs.
- ``StrainDrive``: p = strain eps, q = slider coordinate of I on a prismatic joint.
  O is fixed (section 5.5) or moves on a line at ds_O/deps (section 6.5, Eq. 6.51).
- ``CrankSliderDrive``: p = crank angle, q = slider coordinate of I, eps fixed.
  O moves on a circle, I slides on a line (section 4.5, constant length).

``evaluate`` returns positions and their derivatives with respect to p and q.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import math
from typing import NamedTuple

from .jit import jit

Vec = tuple[float, float]


class DriveState(NamedTuple):
    o: Vec
    do_dp: Vec
    do_dq: Vec
    i: Vec
    di_dp: Vec
    di_dq: Vec
    eps: float
    deps_dp: float
    deps_dq: float

    @property
    def kernel_args(self) -> tuple:
        """Return the state as a plain tuple of floats, as the compiled functions take it."""
        return (
            _floats(self.o), _floats(self.do_dp), _floats(self.do_dq),
            _floats(self.i), _floats(self.di_dp), _floats(self.di_dq),
            float(self.eps), float(self.deps_dp), float(self.deps_dq),
        )  # fmt: skip


def _floats(v) -> Vec:
    return (float(v[0]), float(v[1]))


ZERO: Vec = (0.0, 0.0)


class HumerusArgs(NamedTuple):
    """``HumerusDrive.kernel_args``: the drive as the compiled functions take it."""

    o: Vec  # origin O [m]
    j: Vec  # joint centre J [m]
    length_ji: float  # |JI| along the humeral axis [m]
    offset: float  # insertion offset across the axis [m]
    rhythm: float  # humerus turn per unit theta [-]


@jit
def humerus_ends(drive, theta):
    """
    I and dI/dtheta of the humerus drive ``drive`` = ``HumerusDrive.kernel_args`` at theta.

    The humerus turns by phi = k theta, k = ``rhythm``, and
    I = J + d (-sin phi, -cos phi) + o (cos phi, -sin phi), d = |JI| along the humeral
    axis, o = ``offset`` perpendicular to it, so
    dI/dtheta = k [d (-cos phi, sin phi) + o (-sin phi, -cos phi)]. The offset terms are
    added last and k = 1 multiplies exactly, so o = 0, k = 1 gives the same floating-point
    numbers as I = J + d (-sin theta, -cos theta). Compiled, so that the fast path calls it
    at no cost.
    """
    _, j, length_ji, offset, rhythm = drive  # HumerusArgs
    phi = rhythm * theta
    c = math.cos(phi)
    s = math.sin(phi)
    return (
        (j[0] - length_ji * s + offset * c, j[1] - length_ji * c - offset * s),
        (rhythm * (-length_ji * c - offset * s), rhythm * (length_ji * s - offset * c)),
    )


def _unit(v: Vec, name: str) -> Vec:
    n = math.hypot(*v)
    if not (math.isfinite(n) and n > 0.0):
        raise ValueError(f'{name} must be a finite non-zero vector, got {v!r}')
    return (v[0] / n, v[1] / n)


@dataclass(frozen=True)
class HumerusDrive:
    """
    Drive the insertion I, fixed on the humerus, by the joint angle theta.

    phi = k theta is the angle of the humeral axis J->(axis point) from the downward
    vertical of the plane that carries O, J and the surface, positive toward -x (abduction
    in the thesis frame). k = ``rhythm`` is the share of theta by which the humerus turns in
    that plane: 1 when theta is the angle of the humerus against the bone that carries O
    (the thesis, section 6.6); about 2/3 when theta is the humerothoracic elevation and the
    plane is the scapula's, which turns upward by the remaining third (the scapulohumeral
    rhythm, Inman et al. 1944). The humerus turns rigidly about J by -phi, so the
    insertion, at distance d = ``length_ji`` along the axis and o = ``offset``
    perpendicular to it, is

        I(theta)     = J + d (-sin phi, -cos phi) + o (cos phi, -sin phi)
        dI/dtheta    = k [d (-cos phi, sin phi) + o (-sin phi, -cos phi)]
        d2I/dtheta2  = -k^2 (I - J)

    o is positive toward +x at theta = 0, the side of the origin O in the thesis frame;
    abduction (theta > 0) swings the arm toward -x, so with the arm hanging -x is lateral
    and an insertion lateral of the humeral axis has o < 0. o = 0 is the thesis'
    I = J + |JI| (-sin theta, -cos theta) of section 6.6, bit for bit. dI/dtheta is
    k (I - J) turned by -90 degrees, so |dI/dtheta| = k |JI|, |JI| = sqrt(d^2 + o^2). Only I and
    dI/dtheta enter the constraints (dg_B/dr_I = (e_C, e_C_perp) in Eq. 6.35-6.36 give
    G_p); O is fixed and the strain is the fourth unknown q, so every other drive term
    of ``DriveState`` is 0 or 1.
    """

    o: Vec
    j: Vec
    length_ji: float
    offset: float = 0.0
    rhythm: float = 1.0
    unknown_name = 'strain'

    @cached_property
    def kernel_args(self) -> tuple:
        """Return the drive as ``humerus_ends`` takes it: a plain tuple, ``HumerusArgs``' order."""
        return tuple(HumerusArgs(
            (float(self.o[0]), float(self.o[1])), (float(self.j[0]), float(self.j[1])),
            float(self.length_ji), float(self.offset), float(self.rhythm),
        ))

    def insertion(self, theta: float) -> Vec:
        return humerus_ends(self.kernel_args, theta)[0]

    def evaluate(self, p: float, q: float) -> DriveState:
        i, di = humerus_ends(self.kernel_args, p)
        return DriveState(self.o, ZERO, ZERO, i, di, ZERO, q, 0.0, 1.0)


@dataclass(frozen=True)
class StrainDrive:
    """Strain as driver; I on a prismatic joint I = i0 + q i_dir; O = o0 + eps rate_o o_dir."""

    o0: Vec
    i0: Vec
    i_dir: Vec = (0.0, 1.0)
    o_dir: Vec = (1.0, 0.0)
    rate_o: float = 0.0
    unknown_name = 'slider'

    def __post_init__(self):
        object.__setattr__(self, 'i_dir', _unit(self.i_dir, 'StrainDrive.i_dir'))
        object.__setattr__(self, 'o_dir', _unit(self.o_dir, 'StrainDrive.o_dir'))

    def evaluate(self, p: float, q: float) -> DriveState:
        ox, oy = self.o_dir
        ix, iy = self.i_dir
        r = self.rate_o
        return DriveState(
            (self.o0[0] + p * r * ox, self.o0[1] + p * r * oy),
            (r * ox, r * oy),
            ZERO,
            (self.i0[0] + q * ix, self.i0[1] + q * iy),
            ZERO,
            (ix, iy),
            p,
            1.0,
            0.0,
        )


@dataclass(frozen=True)
class CrankSliderDrive:
    """O = centre + radius (cos p, sin p); I = i0 + q i_dir; constant strain."""

    centre: Vec
    radius: float
    i0: Vec
    i_dir: Vec = (1.0, 0.0)
    strain: float = 0.0
    unknown_name = 'slider'

    def __post_init__(self):
        object.__setattr__(self, 'i_dir', _unit(self.i_dir, 'CrankSliderDrive.i_dir'))

    def evaluate(self, p: float, q: float) -> DriveState:
        c, s = math.cos(p), math.sin(p)
        R = self.radius
        ix, iy = self.i_dir
        return DriveState(
            (self.centre[0] + R * c, self.centre[1] + R * s),
            (-R * s, R * c),
            ZERO,
            (self.i0[0] + q * ix, self.i0[1] + q * iy),
            ZERO,
            (ix, iy),
            self.strain,
            0.0,
            0.0,
        )

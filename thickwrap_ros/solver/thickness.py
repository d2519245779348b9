"""
Thickness profiles b(s, eps) of a stretching muscle and their derivatives.

All profiles share one form. An unstretched shape B(u) is
given along the unstretched centerline u in [0, l0]. Stretching by eps maps
u to the stretched coordinate s = (1 + eps) u (Eq. 6.53), and a lateral
contraction factor g(eps) scales the thickness:

    b(s, eps) = g(eps) * B(s / (1 + eps))

- cone, Eq. (3.2) with (5.1)-(5.2): B = b_start + u tan(alpha0), g = 1;
- curved parabolic muscle, Eq. (5.84) with the area-based contraction (5.88):
  g = 1 - 2 nu eps / (1 + eps);
- deltoid parabola, Eq. (6.52) with the Poisson contraction (6.54)-(6.55):
  g = 1 - nu eps;
- constant thickness, b = const (case example 2 of section 3.3.3, Eq. 3.61-3.66), with the
  Poisson contraction of Eq. (6.54)-(6.55): g = 1 - nu eps (nu = 0: no contraction).

The half-angle follows from tan(alpha) = db/ds (Eq. 3.4) and
d alpha/ds = b_ss / (1 + b_s^2) (Eq. 4.11). With k = 1 + eps, u = s/k and
du/deps = -u/k, the chain rule gives (primes on B are d/du)

    b_s   = g B'/k                 b_eps   = g' B - g u B'/k
    b_ss  = g B''/k^2              b_s,eps = g' B'/k - g (u B'' + B')/k^2
    b_sss = g B'''/k^3             b_ss,eps = g' B''/k^2 - g (u B''' + 2 B'')/k^3

All of these are checked against central finite differences in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
import math
from typing import NamedTuple

from .jit import jit

#: A profile whose unstretched thickness dips below -THICKNESS_ROUNDING * l0 is refused;
#: above it, a negative value is rounding of a thickness that reaches 0.
THICKNESS_ROUNDING = 1e-12

#: Codes of the contraction models in the compiled functions (``Profile.kernel_args``).
STRETCH_NONE, STRETCH_AREA, STRETCH_POISSON = 0, 1, 2
NO_CONTRACTION = 'none'
AREA = 'area'
POISSON = 'poisson'
STRETCH_MODELS = (NO_CONTRACTION, AREA, POISSON)
STRETCH_CODES = {NO_CONTRACTION: STRETCH_NONE, AREA: STRETCH_AREA, POISSON: STRETCH_POISSON}


class ProfilePoint(NamedTuple):
    """b and alpha with their derivatives at (s, eps), stretched coordinates."""

    b: float
    tan_a: float  # tan(alpha) = db/ds (Eq. 3.4)
    cos_a: float
    sin_a: float
    a_s: float  # d alpha / ds (Eq. 4.11)
    a_ss: float  # d^2 alpha / ds^2
    b_e: float  # d b / d eps at fixed s
    a_e: float  # d alpha / d eps at fixed s
    a_se: float  # d^2 alpha / ds d eps


class ProfileArgs(NamedTuple):
    """``Profile.kernel_args``: the profile as the compiled functions take it."""

    c0: float
    c1: float
    c2: float
    l0: float  # unstretched centerline length
    stretch: int  # STRETCH_* code of the stretch model
    nu: float
    scale: float  # thickness scale (1; less in a cold solve's continuation)


@jit
def profile_point(prof, s, eps):
    """
    Return the fields of ``ProfilePoint`` (a plain tuple, same order) at (s, eps).

    ``prof`` is ``Profile.kernel_args``; b = scale g(eps) B(s/(1+eps)) with the derivatives of
    the module docstring. Compiled, so that the fast path calls it at no cost; a compiled
    caller names the fields with ``ProfilePoint(*p)``.
    """
    c0, c1, c2, l0, stretch, nu, scale = prof  # ProfileArgs
    k = 1.0 + eps
    u = s / k
    if stretch == STRETCH_POISSON:
        g, dg = 1.0 - nu * eps, -nu
    elif stretch == STRETCH_AREA:
        g, dg = 1.0 - 2.0 * nu * eps / k, -2.0 * nu / (k * k)
    else:
        g, dg = 1.0, 0.0
    g *= scale
    dg *= scale
    B = c0 + u * (c1 + u * c2)
    B1 = c1 + 2.0 * c2 * u
    B2 = 2.0 * c2
    b = g * B
    bs = g * B1 / k
    bss = g * B2 / (k * k)
    be = dg * B - g * u * B1 / k
    bse = dg * B1 / k - g * (u * B2 + B1) / (k * k)
    bsse = dg * B2 / (k * k) - g * 2.0 * B2 / (k * k * k)
    w = 1.0 + bs * bs
    a_s = bss / w
    a_ss = -2.0 * bs * bss * bss / (w * w)  # B''' = 0 for quadratic shapes
    a_e = bse / w
    a_se = bsse / w - 2.0 * bs * bse * bss / (w * w)
    ca = 1.0 / math.sqrt(w)
    return (b, bs, ca, bs * ca, a_s, a_ss, be, a_e, a_se)


@jit
def strain_range_of(prof):
    """
    Return the open interval of strains where the profile ``prof`` is defined (g > 0, l > 0).

    The area model's g = (1 + (1 - 2 nu) eps)/(1 + eps) stays > 0 for eps > -1.
    """
    stretch, nu = ProfileArgs(*prof).stretch, ProfileArgs(*prof).nu
    if stretch == STRETCH_POISSON and nu > 0.0:
        return -1.0, 1.0 / nu
    return -1.0, math.inf


@jit
def largest_b(prof):
    """Return max |B(u)| over the unstretched centerline u in [0, l0] (its ends or vertex)."""
    c0, c1, c2, l0 = prof[0], prof[1], prof[2], prof[3]  # ProfileArgs
    b_max = max(abs(c0), abs(c0 + l0 * (c1 + l0 * c2)))
    if c2 != 0.0:
        u = min(max(-c1 / (2.0 * c2), 0.0), l0)
        b_max = max(b_max, abs(c0 + u * (c1 + u * c2)))
    return b_max


@jit
def strain_constants(prof, eps):
    """
    Return what ``profile_point`` takes from the strain alone, for ``point_at_strain``.

    (c0, c1, c2, g, g', 1/k, 1/k^2, b_ss, b_ss,eps) with k = 1 + eps; b_ss and b_ss,eps do not
    depend on s for quadratic shapes (module docstring).
    """
    c0, c1, c2, l0, stretch, nu, scale = prof  # ProfileArgs
    k = 1.0 + eps
    ik = 1.0 / k
    if stretch == STRETCH_POISSON:
        g, dg = 1.0 - nu * eps, -nu
    elif stretch == STRETCH_AREA:
        g, dg = 1.0 - 2.0 * nu * eps * ik, -2.0 * nu * ik * ik
    else:
        g, dg = 1.0, 0.0
    g *= scale
    dg *= scale
    ik2 = ik * ik
    B2 = 2.0 * c2
    return (c0, c1, c2, g, dg, ik, ik2, g * B2 * ik2, dg * B2 * ik2 - g * 2.0 * B2 * ik2 * ik)


@jit
def point_at_strain(pc, s):
    """``profile_point`` at s from the ``strain_constants`` pc of its strain (same fields)."""
    c0, c1, c2, g, dg, ik, ik2, bss, bsse = pc
    u = s * ik
    B = c0 + u * (c1 + u * c2)
    B1 = c1 + 2.0 * c2 * u
    bs = g * B1 * ik
    be = dg * B - g * u * B1 * ik
    bse = dg * B1 * ik - g * (2.0 * c2 * u + B1) * ik2
    iw = 1.0 / (1.0 + bs * bs)
    ca = math.sqrt(iw)
    return (
        g * B, bs, ca, bs * ca, bss * iw, -2.0 * bs * bss * bss * iw * iw, be, bse * iw,
        bsse * iw - 2.0 * bs * bse * bss * iw * iw,
    )  # fmt: skip


@dataclass(frozen=True)
class Profile:
    """
    b(s, eps) = scale * g(eps) * (c0 + c1 u + c2 u^2), u = s/(1+eps).

    ``l0`` is the unstretched centerline length; ``nu`` the Poisson ratio used by
    the ``stretch`` model ('none', 'area' or 'poisson'). ``scale`` multiplies the
    whole thickness; the cold solver uses it for a continuation from the thin string.
    """

    c0: float
    c1: float
    c2: float
    l0: float
    stretch: str = NO_CONTRACTION
    nu: float = 0.0
    scale: float = 1.0

    def __post_init__(self):
        for name in ('c0', 'c1', 'c2', 'l0', 'nu', 'scale'):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f'Profile.{name} must be finite, got {v!r}')
        if self.l0 <= 0.0:
            raise ValueError(f'Profile.l0 must be > 0, got {self.l0!r}')
        if self.stretch not in STRETCH_MODELS:
            raise ValueError(
                f'Profile.stretch must be one of {STRETCH_MODELS}, got {self.stretch!r}'
            )
        if not 0.0 <= self.nu <= 0.5:
            raise ValueError(f'Profile.nu must lie in [0, 0.5], got {self.nu!r}')
        if (
            min(self.unstretched(0.0), self.unstretched(self.l0), self.unstretched(self._vertex()))
            < -THICKNESS_ROUNDING * self.l0
        ):
            raise ValueError('Profile thickness must be >= 0 along the whole muscle')

    def _vertex(self) -> float:
        if self.c2 == 0.0:
            return 0.0
        return min(max(-self.c1 / (2.0 * self.c2), 0.0), self.l0)

    def unstretched(self, u: float) -> float:
        """B(u), the unstretched half-thickness."""
        return self.c0 + u * (self.c1 + u * self.c2)

    def scaled(self, scale: float) -> 'Profile':
        return replace(self, scale=scale)

    def strain_range(self) -> tuple[float, float]:
        """Open interval of strains for which the model is defined (g > 0, l > 0)."""
        return strain_range_of(self.kernel_args)

    @cached_property
    def kernel_args(self) -> tuple:
        """Return the profile as ``profile_point`` takes it (``ProfileArgs``' order)."""
        return tuple(ProfileArgs(
            self.c0, self.c1, self.c2, self.l0, STRETCH_CODES[self.stretch], self.nu, self.scale,
        ))

    def at(self, s: float, eps: float) -> ProfilePoint:
        """b, alpha and their derivatives at centerline coordinate s, strain eps."""
        return ProfilePoint(*profile_point(self.kernel_args, float(s), float(eps)))


def cone(b_start: float, tan_alpha0: float, l0: float) -> Profile:
    """Cone b = b_start + s tan(alpha), Eq. (3.2); stretch by Eq. (5.1)-(5.2)."""
    return Profile(b_start, tan_alpha0, 0.0, l0, NO_CONTRACTION, 0.0)


def curved_parabola(b_end0: float, lam: float, l0: float, nu: float) -> Profile:
    """
    Curved parabolic muscle of Eq. (5.84), area-based contraction of Eq. (5.88).

    b(s) = b_E/(l (2 lam - 1)) (2 lam s - s^2/l), b_E(eps) = b_E0 (1 - 2 nu eps/(1 + eps)).
    In unstretched coordinates this is B(u) = b_E0/(2 lam - 1) (2 lam u/l0 - u^2/l0^2)
    with g = b_E(eps)/b_E0.
    """
    if not lam > 0.5:
        raise ValueError(f'curved_parabola: lam must be > 0.5, got {lam!r}')
    k = b_end0 / (2.0 * lam - 1.0)
    return Profile(0.0, k * 2.0 * lam / l0, -k / (l0 * l0), l0, AREA, nu)


def deltoid_parabola(b0: float, bmax: float, l0: float, nu: float) -> Profile:
    """
    Deltoid parabola of Eq. (6.52), Poisson contraction of Eq. (6.53)-(6.55).

    b(u) = 4/l0^2 (u - l0/2)^2 (b0 - bmax) + bmax, stretched b^(s^) = (1 - nu eps) b(s^/(1+eps)).
    """
    c = 4.0 * (b0 - bmax) / (l0 * l0)
    return Profile(c * l0 * l0 / 4.0 + bmax, -c * l0, c, l0, POISSON, nu)


def constant(b: float, l0: float, nu: float = 0.0) -> Profile:
    """
    Constant half-thickness b, the strand of case example 2 in section 3.3.3 (Eq. 3.61-3.66).

    alpha = 0 along the whole strand. Stretching contracts it by the Poisson model of
    Eq. (6.54)-(6.55), b^(eps) = (1 - nu eps) b; nu = 0 keeps b at every strain, and its
    centerline is then a thin string wrapped over the parallel curve at distance b.
    """
    return Profile(b, 0.0, 0.0, l0, POISSON, nu)

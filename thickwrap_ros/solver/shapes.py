"""
The one dispatch of the compiled path on the kind of surface.

A compiled kernel takes a surface as its bundle ``kernel_args`` = (kind, ellipse axes,
outline series) (``surface.ELLIPSE``, ``surface.OUTLINE``) and asks this module for the
frame (Eq. 3.10, 3.21, 3.24-3.25), the inside test and the closest point; nothing else
looks at the kind. Both kinds share one bundle type, so every kernel compiles once.
"""

from __future__ import annotations

from .jit import jit, jit_inline
from .outline import Outline, outline_closest, outline_contains, outline_frame
from .surface import (Ellipse, ellipse_closest, ellipse_contains, ellipse_curvature,
                      ellipse_frame, ellipse_frame_cs, Frame, OUTLINE)

#: The surfaces the compiled path takes.
COMPILED = (Ellipse, Outline)


def compiled(surface) -> bool:
    """Tell whether the compiled kernels take this surface."""
    return isinstance(surface, COMPILED)


@jit
def frame(surf, sigma):
    """Return the fields of ``surface.Frame`` at sigma on the surface bundle surf."""
    if surf[0] == OUTLINE:
        return outline_frame(surf[2], sigma)
    return ellipse_frame(surf[1], sigma)


@jit
def frame_cs(surf, sigma, c, s):
    """``frame`` given also c = cos(sigma) and s = sin(sigma), which the ellipse's uses."""
    if surf[0] == OUTLINE:
        return outline_frame(surf[2], sigma)
    return ellipse_frame_cs(surf[1], c, s)


@jit_inline
def curvature_cs(surf, sigma, c, s):
    """
    Return (rho, drho/dsigma, dphi/dsigma) of ``frame_cs``, the fields the wrap's rates use.

    Eq. (3.24), (3.25), (3.59); on the ellipse without the rest of the frame
    (``surface.ellipse_curvature``).
    """
    if surf[0] == OUTLINE:
        fr = Frame(*outline_frame(surf[2], sigma))
        return fr.rho, fr.drho, fr.dphi
    _, rho, drho, dphi = ellipse_curvature(surf[1], c, s)
    return rho, drho, dphi


@jit
def contains(surf, x, y):
    """Tell whether (x, y) lies inside the surface bundle surf (or on it)."""
    if surf[0] == OUTLINE:
        return outline_contains(surf[2], x, y)
    return ellipse_contains(surf[1], x, y)


@jit
def closest(surf, x, y):
    """Return (signed distance, sigma) of the closest point of the surface bundle surf."""
    if surf[0] == OUTLINE:
        return outline_closest(surf[2], x, y)
    return ellipse_closest(surf[1], x, y)

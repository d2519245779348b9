"""
Triangle meshes of the 3-D surfaces, for drawing the bone (Rerun, RViz).

A sphere is a latitude-longitude mesh; a cylinder (circular or elliptic) is open and
infinite, so it is drawn over the axial span of the points it must show (the muscle's
ends over the joint's range) with a margin of its larger semi-axis at each end. The
triangles turn counter-clockwise seen from outside (outward normals, right-hand rule).
"""

from __future__ import annotations

import math

import numpy as np

from .surfaces import EllipticCylinder, Sphere

#: Divisions of a circle of the mesh (around a sphere's equator or a cylinder's section).
SEGMENTS = 48


def _grid_triangles(rows: int, cols: int) -> np.ndarray:
    """Two triangles per cell of a rows x cols vertex grid, columns closed around."""
    tri = []
    for r in range(rows - 1):
        for c in range(cols):
            a, b = r * cols + c, r * cols + (c + 1) % cols
            tri += [(a, b, b + cols), (a, b + cols, a + cols)]
    return np.array(tri, dtype=np.uint32)


def sphere_mesh(surface: Sphere, segments: int = SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Return (vertices (n, 3) [m], triangles (m, 3)) of the sphere; poles as thin rings."""
    rows = segments // 2 + 1
    lat = np.linspace(-0.5 * math.pi, 0.5 * math.pi, rows)
    lon = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    unit = np.stack([cl * np.cos(lon), cl * np.sin(lon), np.broadcast_to(sl, (rows, segments))],
                    axis=-1).reshape(-1, 3)
    return surface.centre + surface.radius * unit, _grid_triangles(rows, segments)


def cylinder_mesh(surface: EllipticCylinder, points, segments: int = SEGMENTS
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Return (vertices, triangles) of the cylinder over the axial span of ``points``."""
    w = [surface.coordinates(p)[2] for p in points] or [0.0]
    margin = max(surface.a1, surface.a2)
    ends = (min(w) - margin, max(w) + margin)
    sig = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.array([surface.point(s, 0.0) for s in sig]) - surface.centre
    verts = np.concatenate([surface.centre + ring + wk * surface.axis for wk in ends])
    return verts, _grid_triangles(2, segments)


def surface_mesh(surface, points=(), segments: int = SEGMENTS):
    """
    Return (vertices, triangles, normals) of a 3-D surface; normals: outward, unit.

    ``points``: what a cylinder's span must cover.
    """
    if isinstance(surface, Sphere):
        verts, tris = sphere_mesh(surface, segments)
    else:
        verts, tris = cylinder_mesh(surface, points, segments)
    return verts, tris, np.array([surface.closest(v)[2] for v in verts])

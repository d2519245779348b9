"""Shared cases of the spatial solver's tests: the thesis' deltoid in 3-D and an oblique joint."""

import json
import os
import subprocess
import sys

import numpy as np

from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.solver.spatial.drive import JointDrive
from thickwrap_ros.solver.spatial.solve3d import Model3D
from thickwrap_ros.solver.spatial.surfaces import EllipticCylinder

#: The lift-off of the thesis' deltoid lies near 2.86 rad: the sweeps go past it.
DELTOID_MAX_ANGLE = 3.1


def deltoid_spec():
    """Return the thesis' section 6.6 deltoid (config/deltoid.yaml)."""
    return load_muscles(thesis_config_path())[0]


def planar_drive_3d(origin, centre, distance, offset=0.0):
    """Return the planar humerus drive as a 3-D joint: axis (0, 0, -1), z = 0."""
    return JointDrive([*origin, 0.0], [*centre, 0.0], [0.0, 0.0, -1.0], distance, offset)


def cross_section_model(surface_a, profile, origin, centre, distance, offset=0.0):
    """Return the planar case as a 3-D model: an elliptic cylinder along the hinge axis."""
    a1, a2 = surface_a
    surf = EllipticCylinder([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], a1, a2)
    # the planar strand passes counter-clockwise about +z, the planar sigma's sense
    return Model3D(surf, profile, planar_drive_3d(origin, centre, distance, offset),
                   wrap_axis=[0.0, 0.0, 1.0])


def oblique_joint(axis=(0.15, 0.1, -1.0), origin=(0.02, 0.045, 0.012),
                  centre=(-0.015, 0.0, -0.004), distance=0.11, offset=0.005, axial=0.01):
    """Return a joint whose axis leans off z, so that the insertion leaves the plane z = 0."""
    ax = np.array(axis, float)
    ax /= np.linalg.norm(ax)
    ref = np.array([0.0, -1.0, 0.0])
    ref -= (ref @ ax) * ax
    ref /= np.linalg.norm(ref)
    return JointDrive(origin, centre, ax, distance, offset, axial, ref)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def in_plain_python(module: str, call: str):
    """
    Return what the expression ``call`` gives with numba disabled (THICKWRAP_NO_JIT), as JSON.

    ``call`` names the test module ``module`` (of this folder) as ``m``.
    """
    code = (
        'import json, sys\n'
        f'sys.path.insert(0, {os.path.dirname(__file__)!r})\n'
        'from thickwrap_ros.solver import jit\n'
        'assert not jit.JIT\n'
        f'import {module} as m\n'
        f'print(json.dumps({call}))\n'
    )
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       env=dict(os.environ, THICKWRAP_NO_JIT='1'), timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])

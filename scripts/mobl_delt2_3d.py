"""
The 3-D geometry of ``config/shoulder_3d.yaml`` from MoBL-ARMS 4.1's DELT2, in the joint frame.

Usage: ``python scripts/mobl_delt2_3d.py MOBL_ARMS_41.osim`` (needs ``opensim``,
``requirements-opensim.txt``). The model file is ``MOBL_ARMS_41.osim`` of the repository
``CEINMS-RT/UpperLimbModel`` at commit 459e2ebbf47acb72b0ecbc59950a2d0a983d28db (sha256
58bacbc1c61d1d42cff9a48b0a9dced9c648893f44adc7d9817cca56441a9fcf), as for
``config/targets/mobl41_delt2.csv``.

At each shoulder_elv = theta of 0, 5, ..., 120 deg (elv_angle = 0, shoulder_rot = 0, the
model assembled with its constraints) it takes the transforms of the scapula and the
humerus in ground. In the model file O, J and the head are fixed and the humerus turns about
a fixed axis by rhythm * theta; MoBL turns the scapula too, so the humerus' motion against
the scapula is fitted by one rotation about the glenohumeral centre J (constant in the
scapula): the axis a and the rhythm k minimise the squared misfit of R(a, k theta) against
the humerus' measured rotation against the scapula over the grid (its three axes, each at a
lever of LEVER from J); the insertion's RMS distance from its MoBL path is printed.

The model frame: origin at J; axes those of the thorax at theta = 0, relabelled to the
planar presets' frame (x = -Z_thorax medial, y = Y_thorax cranial, z = X_thorax anterior),
carried with the scapula. It prints the points in that frame and the rotation that maps a
scapula-frame vector into it.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from scipy.optimize import least_squares

#: DELT2's path points, in the order of the file: (name, body). The path runs from the
#: insertion on the humerus (P1, then the point 'default', which moves with shoulder_rot
#: only) to the origin on the acromion (P3, then P4).
PATH_POINTS = (('DELT2-P1', 'humerus'), ('default', 'humerus'), ('DELT2-P3', 'scapula'),
               ('DELT2-P4', 'scapula'))
#: The ends of the part of the path whose length changes with the joint: the last point on
#: the humerus and the first on the scapula (P1-default and P3-P4 are rigid segments).
INSERTION_POINT, ORIGIN_POINT = 'default', 'DELT2-P3'
#: The humeral head: WrapSphere DELT_TMAJ_LAT_PEC_CORBhh of the humerus [m].
HEAD_HUMERUS = (0.0007, 0.0, 0.006)
HEAD_RADIUS = 0.03
#: Thorax axes -> model axes: x = -Z, y = Y, z = X.
THORAX_TO_MODEL = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
ANGLES_DEG = tuple(range(0, 121, 5))
#: Lever [m] that turns the misfit of the humerus' axes into a distance (a point this far
#: from J), so that the fit weighs the rotation alone, whatever the insertion.
LEVER = 0.1


def rotate(v, axis, angle):
    """Rodrigues' rotation of v about the unit axis by angle."""
    c, s = math.cos(angle), math.sin(angle)
    return c * v + s * np.cross(axis, v) + (1.0 - c) * (axis @ v) * axis


def transforms(path: str) -> tuple[dict, dict]:
    """
    Return ({deg: (R, p) of thorax, scapula, humerus in ground}, {path point: location}).

    The locations are in the point's body frame, at shoulder_rot = 0.
    """
    import opensim as osim

    osim.Logger.setLevelString('error')
    model = osim.Model(path)
    model.set_assembly_accuracy(1e-14)
    state = model.initSystem()
    coords = model.getCoordinateSet()
    out = {}
    for deg in ANGLES_DEG:
        for name, v in (('elv_angle', 0.0), ('shoulder_rot', 0.0),
                        ('shoulder_elv', math.radians(deg))):
            c = coords.get(name)
            c.setLocked(state, False)
            c.setValue(state, v, False)
        model.assemble(state)
        model.realizePosition(state)
        frames = []
        for body in ('thorax', 'scapula', 'humerus'):
            t = model.getBodySet().get(body).getTransformInGround(state)
            R = np.array([[t.R().get(i, j) for j in range(3)] for i in range(3)])
            frames.append((R, np.array([t.p().get(i) for i in range(3)])))
        out[deg] = frames
    pps = model.getMuscles().get('DELT2').getGeometryPath().getPathPointSet()
    points = {}
    for k in range(pps.getSize()):
        loc = pps.get(k).getLocation(state)
        points[pps.get(k).getName()] = np.array([loc.get(i) for i in range(3)])
    return out, points


def main(path: str) -> None:
    tf, points = transforms(path)
    (Rt, _), (Rs0, ps0), (Rh0, ph0) = tf[0]
    j_s = Rs0.T @ (ph0 - ps0)  # J in the scapula frame (constant: checked below)
    to_model = THORAX_TO_MODEL @ Rt.T @ Rs0  # scapula-frame vector -> model frame

    def in_scapula(deg, v_h):
        _, (Rs, ps), (Rh, ph) = tf[deg]
        return Rs.T @ (Rh @ np.asarray(v_h) + ph - ps)

    drift = max(float(np.linalg.norm(in_scapula(d, (0, 0, 0)) - j_s)) for d in ANGLES_DEG)
    ins = {d: in_scapula(d, points[INSERTION_POINT]) - j_s for d in ANGLES_DEG}

    def turn(deg):  # the humerus' rotation against the scapula from 0 to deg, in the scapula
        _, (Rs, _), (Rh, _) = tf[deg]
        return (Rs.T @ Rh) @ (Rs0.T @ Rh0).T

    def residual(x):
        axis = np.array([math.cos(x[1]) * math.cos(x[0]), math.cos(x[1]) * math.sin(x[0]),
                         math.sin(x[1])])
        return np.concatenate([
            LEVER * (rotate(e, axis, x[2] * math.radians(d)) - turn(d) @ e)
            for d in ANGLES_DEG for e in np.eye(3)])

    # start: the finite rotation of the humerus against the scapula from 0 to 120 deg
    Rrel = (Rs0.T @ Rh0).T
    _, (Rs, _), (Rh, _) = tf[ANGLES_DEG[-1]]
    Q = (Rs.T @ Rh) @ Rrel
    ang = math.acos((np.trace(Q) - 1.0) / 2.0)
    a0 = np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])
    a0 /= np.linalg.norm(a0)
    x0 = [math.atan2(a0[1], a0[0]), math.asin(a0[2]), ang / math.radians(ANGLES_DEG[-1])]
    fit = least_squares(residual, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    lon, lat, k = fit.x
    axis_s = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon),
                       math.sin(lat)])
    axis_fit = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon),
                         math.sin(lat)])
    rms = math.sqrt(float(np.mean([
        np.sum((rotate(ins[0], axis_fit, k * math.radians(d)) - ins[d]) ** 2)
        for d in ANGLES_DEG])))

    axis = to_model @ axis_s
    humerus_down = to_model @ (Rs0.T @ Rh0 @ np.array([0.0, -1.0, 0.0]))
    ref = humerus_down - (humerus_down @ axis) * axis
    ref /= np.linalg.norm(ref)
    origin = to_model @ (points[ORIGIN_POINT] - j_s)
    i0 = to_model @ ins[0]
    head = to_model @ (in_scapula(0, HEAD_HUMERUS) - j_s)

    def show(name, v):
        print(f'{name}: [{", ".join(repr(float(x)) for x in v)}]')

    for name, body in PATH_POINTS:
        print(f'{name} ({body} frame): {points[name].tolist()}')
    for a, b in (('DELT2-P1', 'default'), ('DELT2-P3', 'DELT2-P4')):
        print(f'rigid segment {a} - {b}: {np.linalg.norm(points[a] - points[b]):.6f} m')
    print(f'J in the scapula frame {np.round(j_s, 6).tolist()} m; its drift over the grid '
          f'{drift:.2e} m')
    print('scapula frame -> model frame (rows):')
    for row in to_model:
        print('  [' + ', '.join(f'{x:.6f}' for x in row) + ']')
    print(f'fit over {len(ANGLES_DEG)} angles: rhythm {k:.6f}, insertion RMS '
          f'{rms * 1e3:.3f} mm')
    show('joint.axis', axis)
    show('joint.reference', ref)
    show('origin', origin)
    show('head centre', head)
    print(f'insertion_distance: {float(i0 @ ref)!r}')
    print(f'insertion_offset: {float(i0 @ np.cross(ref, axis))!r}')
    print(f'insertion_axial: {float(i0 @ axis)!r}')


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python scripts/mobl_delt2_3d.py MOBL_ARMS_41.osim')
    main(sys.argv[1])

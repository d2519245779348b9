"""
The 3-D solver's compiled path per sample, beside the planar solver, MuJoCo and OpenSim.

Measured side by side in one run, in pieces of ``CHUNK`` samples taken in turn (the order
alternating), each the median over the pieces:

- ``us_per_sample``: the compiled loop (``Tracker3D(model, integrator='fast').run``) on a
  thick strand (curved parabola, Eq. 5.84 and 5.88) over a sphere and an oblique circular
  cylinder, a 1 kHz abduction 0 -> 70 -> 0 deg at 0.5 Hz of an oblique joint (``TOP_DEG``:
  the thin strand lifts off at 76 deg), wrapped at every sample, after the first (cold)
  sample, which is not timed; ``thin_us_per_sample`` the same with b = 0, the geometry the
  baselines get;
- ``free_us_per_sample``, ``free_ratio``: the thick strand's compiled loop on a stream that
  stays free (``FREE_DEG``: the abduction 100 -> 120 -> 100 deg, clear of the surface by
  2-10 mm), and its median piece over the wrapped stream's piece taken beside it;
  ``across_us_per_sample``, ``across_ratio``: on a stream across lift-off and touchdown
  (``ACROSS_DEG``: 70 -> 100 -> 70 deg, the thick strand lifts off near 88 deg; each
  transition located to 1e-12 rad, ``across_transitions`` of them in a round), the mean
  over its pieces (the transitions fall in a few of them) over the wrapped stream's mean
  over the same pieces;
- ``plane_ratio``: the compiled loop on the cross-section case (the thesis deltoid as an
  elliptic cylinder along the hinge axis) over the planar solver's compiled loop
  (``FastChannel.run``, lean; it also runs the stream rules, the activation and the Hill
  force) on the same angles, the median of the pieces' ratios; ``plane_ratio_fast`` the same
  against the planar fast integration;
- ``mujoco_us_per_sample`` (mujoco installed): MuJoCo's spatial tendon on the same thin
  geometry, per sample from Python as its API is used (qpos and the side site set,
  ``mj_kinematics``, ``mj_comPos``, ``mj_tendon``: its length and dL/dq; the side site, which
  picks MuJoCo's side of the sphere, over the middle of our wrap at that sample, computed
  before), and ``opensim_us_per_sample``
  (opensim 4.6 installed): ``Scholz2015GeometryPath`` over ``ContactSphere`` /
  ``ContactCylinder`` (coordinate set, ``realizePosition``, ``getLength``,
  ``computeMomentArm``); each with its largest relative difference of length to ours over
  the run (``*_length_rel``) as a check that the same path is timed.
"""

from __future__ import annotations

import importlib.util
import math
import statistics
import time

import numpy as np

from .common import abduction
from ..mujoco_tendon import tendon_xml
from ...solver.spatial.drive import JointDrive
from ...solver.spatial.solve3d import Model3D
from ...solver.spatial.surfaces import Cylinder, EllipticCylinder, Sphere
from ...solver.spatial.tracker3d import Tracker3D
from ...solver.thickness import constant, curved_parabola

#: Samples per timed piece.
CHUNK = 250
#: The strand's unstretched length [m] and the surfaces' radius [m].
L0, RADIUS = 0.16, 0.03
#: The top of the abduction [deg]: the strand stays wrapped on both surfaces.
TOP_DEG = 70.0
#: (bottom, top) [deg] of the stream that stays free, and of the one across lift-off and
#: touchdown.
FREE_DEG, ACROSS_DEG = (100.0, 120.0), (70.0, 100.0)


def oblique_drive() -> JointDrive:
    """Return a joint whose axis leans off z, the insertion out of the plane z = 0."""
    axis = np.array([0.15, 0.1, -1.0])
    axis /= np.linalg.norm(axis)
    ref = np.array([0.0, -1.0, 0.0])
    ref -= (ref @ axis) * axis
    return JointDrive([0.02, 0.045, 0.012], [-0.015, 0.0, -0.004], axis, 0.11, 0.005, 0.01,
                      ref / np.linalg.norm(ref))


def surfaces() -> dict:
    """Return {name: (surface, wrap axis)} of the timed cases."""
    axis = np.array([0.2, 0.0, 1.0])
    return {
        'sphere': (Sphere([0.0, 0.0, 0.003], RADIUS), None),
        'cylinder': (Cylinder([0.0, 0.0, 0.0], axis / np.linalg.norm(axis), RADIUS),
                     [0.0, 0.0, 1.0]),
    }


def plane_models():
    """Return (the 3-D cross-section model, the planar muscle) of the thesis deltoid."""
    from ...model.presets import load_muscles, thesis_config_path

    spec = load_muscles(thesis_config_path())[0]
    a1, a2 = spec.surface.a1, spec.surface.a2
    surf = EllipticCylinder([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], a1, a2)
    o, j = spec.origin, spec.joint.centre
    drive = JointDrive([*o, 0.0], [*j, 0.0], [0.0, 0.0, -1.0], spec.insertion_distance,
                       spec.insertion_offset)
    model = Model3D(surf, spec.model('reference').profile, drive, wrap_axis=[0.0, 0.0, 1.0])
    return model, spec


class Ours:
    """The compiled 3-D loop over pieces of a stream (``Tracker3D.run``), its own or theirs."""

    def __init__(self, model, theta, own=None):
        self.theta = own
        theta = theta if own is None else own
        self.tracker = Tracker3D(model, integrator='fast')
        self.tracker.try_update(theta[0])
        self.length = np.full(len(theta), math.nan)
        self.compiled = 0

    def run(self, theta, lo, hi):
        theta = theta if self.theta is None else self.theta
        out = self.tracker.run(theta[lo:hi])
        self.length[lo:hi] = out.length
        self.compiled += out.compiled


class Planar:
    """The planar solver's compiled loop (``FastChannel.run``) over pieces of a stream."""

    def __init__(self, spec, integrator, theta):
        from ...solver.fast_channel import FastChannel

        self.t = np.arange(len(theta)) / 1000.0
        self.theta_dot = np.gradient(theta, self.t)
        self.u = np.full(len(theta), 0.5)
        self.channel = FastChannel(spec.channel(integrator))
        self.channel.step(self.t[0], theta[0], self.theta_dot[0], self.u[0])

    def run(self, theta, lo, hi):
        self.channel.run(self.t[lo:hi], theta[lo:hi], self.theta_dot[lo:hi], self.u[lo:hi])


class MuJoCo:
    """MuJoCo's spatial tendon O -> wrap geom (with a side site) -> I on a hinge."""

    def __init__(self, surface, drive, sides, theta):
        import mujoco

        self.mj = mujoco
        self.m = mujoco.MjModel.from_xml_string(
            tendon_xml(surface, surface.radius, drive, sides[0]))
        self.d = mujoco.MjData(self.m)
        self.length = np.full(len(theta), math.nan)
        self.sides = sides
        self.site = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, 'side')

    def run(self, theta, lo, hi):
        mj, m, d = self.mj, self.m, self.d
        qpos, ten_length, ten_J, out = d.qpos, d.ten_length, d.ten_J, self.length
        site_pos, site, sides = m.site_pos, self.site, self.sides
        for k in range(lo, hi):
            site_pos[site] = sides[k]
            qpos[0] = theta[k]
            mj.mj_kinematics(m, d)
            mj.mj_comPos(m, d)
            mj.mj_tendon(m, d)
            out[k] = ten_length[0]
            _ = ten_J[0]


class OpenSim:
    """OpenSim 4.6's ``Scholz2015GeometryPath`` on a pin joint about the joint axis."""

    def __init__(self, osim, surface, drive, hint, theta):
        model = osim.Model()
        body = osim.Body('humerus', 1.0, osim.Vec3(0), osim.Inertia(1))
        model.addBody(body)
        # the pin turns about its frame's z: the frame's z is put on the joint axis
        rot = _euler_to(drive.axis)
        pin = osim.PinJoint('pin', model.getGround(), osim.Vec3(*drive.centre), osim.Vec3(*rot),
                            body, osim.Vec3(0), osim.Vec3(*rot))
        model.addJoint(pin)
        path = osim.Scholz2015GeometryPath()
        path.setName('path')
        path.appendPathPoint(model.getGround(), osim.Vec3(*drive.origin))
        if isinstance(surface, Sphere):
            geo = osim.ContactSphere(surface.radius, osim.Vec3(*surface.centre),
                                     model.getGround())
        else:
            geo = osim.ContactCylinder(surface.radius, osim.Vec3(*surface.centre),
                                       osim.Vec3(*_euler_to(surface.axis)), model.getGround())
        model.addComponent(geo)
        if not isinstance(surface, Sphere):  # the hint in the obstacle's frame
            hint = _rotation(_euler_to(surface.axis)).T @ np.asarray(hint)
        path.appendObstacle(geo, osim.Vec3(*hint))
        # at q = 0 the body's frame is the ground's, moved to J
        path.appendPathPoint(body, osim.Vec3(*(drive.insertion(0.0) - drive.centre)))
        model.addComponent(path)
        pin.upd_coordinates(0).setDefaultValue(float(theta[0]))
        self.state = model.initSystem()
        self.model, self.path = model, path
        self.coord = model.getCoordinateSet().get(0)
        self.length = np.full(len(theta), math.nan)

    def run(self, theta, lo, hi):
        state, coord, model, path = self.state, self.coord, self.model, self.path
        for k in range(lo, hi):
            coord.setValue(state, float(theta[k]))
            model.realizePosition(state)
            self.length[k] = path.getLength(state)
            path.computeMomentArm(state, coord)


def _euler_to(axis) -> tuple:
    """Return body-fixed X-Y rotations (OpenSim's X-Y-Z order, Z = 0) taking z onto ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    # R = Rx(p) Ry(q): R z = (sin q, -sin p cos q, cos p cos q)
    q = math.asin(max(-1.0, min(1.0, a[0])))
    p = math.atan2(-a[1], a[2])
    return (p, q, 0.0)


def _rotation(angles) -> np.ndarray:
    """Return Rx(p) Ry(q) of ``_euler_to``'s angles."""
    p, q, _ = angles
    rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    ry = np.array([[math.cos(q), 0, math.sin(q)], [0, 1, 0], [-math.sin(q), 0, math.cos(q)]])
    return rx @ ry


def _opensim():
    try:
        from ...calibration.osim_target import import_opensim

        return import_opensim()
    except (ImportError, ValueError):
        return None


def _sides(model, theta) -> np.ndarray:
    """Return MuJoCo's side site at every angle: over the middle of our wrap, 3 R out."""
    tracker = Tracker3D(model, integrator='fast')
    out = np.empty((len(theta), 3))
    for k, th in enumerate(theta):
        p = tracker.try_update(th).sample.pose
        mid = 0.5 * (p.z[1] + p.z[2])
        out[k] = p.chart.origin + 3.0 * RADIUS * (math.cos(mid) * p.chart.e1
                                                  + math.sin(mid) * p.chart.e2)
    return out


def interleaved(runners: dict, theta, chunk: int = CHUNK) -> dict:
    """Run every runner over the samples 1, 2, ... piece by piece in turn; us per sample."""
    times = {name: [] for name in runners}
    names = list(runners)
    for n, lo in enumerate(range(1, len(theta), chunk)):
        hi = min(len(theta), lo + chunk)
        for name in (names if n % 2 == 0 else names[::-1]):
            t0 = time.perf_counter()
            runners[name].run(theta, lo, hi)
            times[name].append(1e6 * (time.perf_counter() - t0) / (hi - lo))
    return times


def streams(seconds: float) -> dict:
    """Return the wrapped (0 -> TOP_DEG -> 0), the free and the across streams' angles."""
    return {'': abduction(1000.0, seconds, top_deg=TOP_DEG)[0],
            '_free': abduction(1000.0, seconds, top_deg=FREE_DEG[1],
                               bottom_deg=FREE_DEG[0])[0],
            '_across': abduction(1000.0, seconds, top_deg=ACROSS_DEG[1],
                                 bottom_deg=ACROSS_DEG[0])[0]}


def _runners(angles, drive, thick, thin, osim, plane3d, spec) -> dict:
    """Return the runners of one round, each after its first (cold) sample."""
    runners = {}
    theta = angles['']
    for name, (surface, hint) in surfaces().items():
        model = Model3D(surface, thick, drive, wrap_axis=hint)
        for stream, own in angles.items():
            runners[f'{name}{stream}'] = Ours(model, theta, own)
        runners[f'{name}_thin'] = Ours(Model3D(surface, thin, drive, wrap_axis=hint), theta)
        if importlib.util.find_spec('mujoco') is not None:
            sides = _sides(runners[f'{name}_thin'].tracker.model, theta)
            runners[f'{name}_mujoco'] = MuJoCo(surface, drive, sides, theta)
        if osim is not None:
            p = runners[f'{name}_thin'].tracker.last
            mid = 0.5 * (p.z[1] + p.z[2])
            hint_point = RADIUS * (math.cos(mid) * p.chart.e1 + math.sin(mid) * p.chart.e2)
            runners[f'{name}_opensim'] = OpenSim(osim, surface, drive, hint_point, theta)
    runners['plane3d'] = Ours(plane3d, theta)
    runners['planar_lean'] = Planar(spec, 'lean', theta)
    runners['planar_fast'] = Planar(spec, 'fast', theta)
    return runners


def bench_geodesic(seconds: float = 4.0, rounds: int = 3) -> dict:
    """Time the cases of the module docstring side by side; return the figures."""
    angles = streams(seconds)
    theta = angles['']
    drive = oblique_drive()
    thick, thin = curved_parabola(0.006, 0.65, L0, 0.3), constant(0.0, L0)
    osim = _opensim()
    plane3d, spec = plane_models()
    pieces: dict = {}
    lengths: dict = {}
    compiled: dict = {}
    transitions: dict = {}
    first = {k: v[:CHUNK // 5] for k, v in angles.items()}  # untimed: numba loads its cache
    interleaved(_runners(first, drive, thick, thin, osim, plane3d, spec), first[''])
    for _ in range(rounds):
        runners = _runners(angles, drive, thick, thin, osim, plane3d, spec)
        got = interleaved(runners, theta)
        for key, v in got.items():
            pieces.setdefault(key, []).extend(v)
        for key, r in runners.items():
            if hasattr(r, 'length'):
                lengths[key] = r.length
            if isinstance(r, Ours):
                compiled[key] = r.compiled / (len(theta) - 1)
                transitions[key] = len(r.tracker.transitions)
    med = {k: statistics.median(v) for k, v in pieces.items()}
    out = {
        'samples': len(theta) - 1, 'rounds': rounds, 'chunk': CHUNK,
        'us_per_sample': {k: med[k] for k in surfaces()},
        'thin_us_per_sample': {k: med[f'{k}_thin'] for k in surfaces()},
        'plane_us_per_sample': med['plane3d'],
        'planar_us_per_sample': {'lean': med['planar_lean'], 'fast': med['planar_fast']},
        'plane_ratio': statistics.median(
            a / b for a, b in zip(pieces['plane3d'], pieces['planar_lean'])),
        'plane_ratio_fast': statistics.median(
            a / b for a, b in zip(pieces['plane3d'], pieces['planar_fast'])),
        'compiled_fraction': compiled,
        'free_us_per_sample': {k: med[f'{k}_free'] for k in surfaces()},
        'free_ratio': {k: statistics.median(
            a / b for a, b in zip(pieces[f'{k}_free'], pieces[k])) for k in surfaces()},
        'across_us_per_sample': {k: statistics.mean(pieces[f'{k}_across']) for k in surfaces()},
        'across_ratio': {k: sum(pieces[f'{k}_across']) / sum(pieces[k]) for k in surfaces()},
        'across_transitions': {k: transitions[f'{k}_across'] for k in surfaces()},
    }
    for tool in ('mujoco', 'opensim'):
        keys = [k for k in surfaces() if f'{k}_{tool}' in med]
        if not keys:
            continue
        out[f'{tool}_us_per_sample'] = {k: med[f'{k}_{tool}'] for k in keys}
        out[f'{tool}_ratio'] = {k: statistics.median(
            a / b for a, b in zip(pieces[f'{k}_thin'], pieces[f'{k}_{tool}'])) for k in keys}
        out[f'{tool}_length_rel'] = {k: float(np.nanmax(np.abs(
            lengths[f'{k}_{tool}'][1:] / lengths[f'{k}_thin'][1:] - 1.0))) for k in keys}
    return out


def print_geodesic(g: dict) -> None:
    """Print ``bench_geodesic``'s figures."""
    print(f'3-D solver, compiled, {g["rounds"]} x {g["samples"]} samples of a 1 kHz abduction '
          f'0-{TOP_DEG:g}-0 deg, interleaved every {g["chunk"]} samples (medians over the pieces)')
    for k, v in g['us_per_sample'].items():
        line = (f'  {k:9s} thick {v:6.2f} us   thin {g["thin_us_per_sample"][k]:6.2f} us')
        for tool in ('mujoco', 'opensim'):
            if k in g.get(f'{tool}_us_per_sample', {}):
                line += (f'   {tool} {g[f"{tool}_us_per_sample"][k]:7.2f} us (ours thin / '
                         f'{tool} {g[f"{tool}_ratio"][k]:.2f}, lengths within '
                         f'{g[f"{tool}_length_rel"][k]:.1e})')
        print(line)
    for k in g['us_per_sample']:
        print(f'  {k:9s} free stream {g["free_us_per_sample"][k]:6.2f} us (over wrapped '
              f'{g["free_ratio"][k]:.2f}), across lift-off and touchdown '
              f'{g["across_us_per_sample"][k]:6.2f} us (over wrapped {g["across_ratio"][k]:.2f}; '
              f'{g["across_transitions"][k]} transitions a round)')
    print(f'  plane case {g["plane_us_per_sample"]:.2f} us against the planar solver '
          f'{g["planar_us_per_sample"]["lean"]:.2f} us (lean): plane_ratio '
          f'{g["plane_ratio"]:.2f}; against fast {g["planar_us_per_sample"]["fast"]:.2f} us: '
          f'{g["plane_ratio_fast"]:.2f}')

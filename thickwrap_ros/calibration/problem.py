"""
The least-squares problem of ``fit``: free keys, residuals, and the solve.

- ``Problem`` resolves the free keys of one or several muscles of a model file and their
  priors (``priors.bounds_for``). Keys of the joint (``joint.centre``, ``joint.rhythm``)
  and of a surface (``humeral_head.a1``) are shared: one parameter, pulled by every fitted
  muscle, taken by every muscle of the file.
- Each muscle's residuals are (r - r_target)/1 mm and (l - l_target)/2 mm (``ARM_SCALE``,
  ``LENGTH_SCALE``, the goals of the shoulder preset), stacked over the muscles, so 1 mm of
  arm and 2 mm of length weigh the same in every muscle. One residual evaluation is one
  sweep per muscle: a ``Tracker`` warm-started from angle to angle over the sorted grid, as
  the node runs. A geometry the model cannot represent (an end inside the surface, a
  failed solve) gives a large constant residual (``PENALTY``), which the trust region
  rejects.
- A 3-D muscle (``model.spatial_file``) is swept the same way by ``solver.spatial``'s
  ``Tracker3D``: l = l0 (1 + eps), the strain eps the fourth unknown of the pose (thesis
  section 6.6), and r = -dl/dtheta = -l0 deps/dtheta from the velocity level
  dz/dtheta = -G_z^-1 G_p (Eq. 6.45, 6.51; ``solver.spatial.solve3d``). Its points
  have three coordinates to free, and its ``insertion_axial`` and a sphere's centre can be
  freed besides (``priors``).
- The solver is ``scipy.optimize.least_squares`` (trust-region reflective) with bounds;
  the Jacobian is one-sided differences taken toward the side where the model solves.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from .priors import Bound, bounds_for, GEOMETRY_KEYS, SURFACE_FIELDS
from .targets import Target
from ..model import model_file as mf, spatial_file
from ..solver.pose import SolveError
from ..solver.spatial import tracker3d
from ..solver.spatial.surfaces import SurfaceError
from ..solver.tracker import Tracker

#: Residual scales: the goals of the shoulder preset (moment-arm RMS 1 mm, length RMS 2 mm).
ARM_SCALE = 1e-3
LENGTH_SCALE = 2e-3
#: Residual of a geometry the model cannot represent, per entry.
PENALTY = 1e3
#: Finite-difference step of the Jacobian, as a fraction of each parameter's bound range.
DIFF_STEP = 1e-6
#: The tracker warm-starts over steps up to this size (the tables are 10 degrees apart).
MAX_JUMP = math.radians(15.0)
#: What a tracker raises at an angle it cannot solve: a failed solve or a pose outside the
#: model (``OutOfRange``, ``OutOfRange3``), or a 3-D geometry the surface cannot take.
UNSOLVED = (SolveError, SurfaceError)


class Sweep(NamedTuple):
    angle: np.ndarray
    moment_arm: np.ndarray  # -dl/dtheta [m]
    length: np.ndarray  # [m]
    line_of_action: np.ndarray  # [m]
    in_contact: np.ndarray


def tracker(spec: mf.MuscleSpec, thin: bool = False, integrator: str = 'auto') -> Tracker:
    """
    Return the tracker of a sweep: warm-started over steps up to ``MAX_JUMP``.

    A planar muscle's is the planar ``Tracker`` over ``spec.model(integrator)``; a 3-D
    muscle's (``spatial_file.is_spatial``) the ``Tracker3D`` over its ``Model3D``, with the
    compiled warm step (``integrator='fast'``, ``solver.spatial.kernels.warm``) unless
    ``integrator`` is 'reference' (scipy's DOP853 along the geodesic, ``wrap3d``) or numba
    is not installed (``tracker3d.integrator_of``, as the node's tracker).
    """
    m = spec.thin() if thin else spec
    if not m.spatial:
        return Tracker(m.model(integrator), max_jump=MAX_JUMP)
    return tracker3d.Tracker3D(m.model3d(), max_jump=MAX_JUMP,
                               integrator=tracker3d.integrator_of(integrator))


def sweep(spec: mf.MuscleSpec, angles, thin: bool = False, integrator: str = 'auto') -> Sweep:
    """
    Warm-started sweep over ascending angles; raise SolveError where it cannot solve.

    An angle whose cold solve fails (the thin-string start with its thickness continuation
    does not always reach a pose that a warm start does) is solved again by a second
    tracker coming down from the angles above it. A 3-D muscle is swept the same way by
    ``Tracker3D`` (``tracker``); its poses outside the model (``OutOfRange3``, a
    ``SolveError``) and its degenerate geometries (``SurfaceError``: O, I and the sphere's
    centre collinear) count as angles it cannot solve.
    """
    out = [None] * len(angles)
    tr = tracker(spec, thin, integrator)
    for k, th in enumerate(angles):
        try:
            out[k] = _row(tr.update(float(th)))
        except UNSOLVED:
            tr.reset()
    if any(r is None for r in out):
        tr = tracker(spec, thin, integrator)
        for k in range(len(angles) - 1, -1, -1):
            try:
                smp = tr.update(float(angles[k]))
            except UNSOLVED:
                if out[k] is None:
                    raise
                tr.reset()
                continue
            if out[k] is None:
                out[k] = _row(smp)
    a = np.array(out, dtype=float).reshape(-1, 4)
    return Sweep(np.asarray(angles, float), a[:, 0], a[:, 1], a[:, 2], a[:, 3] > 0.5)


def _row(smp) -> tuple:
    p = smp.pose
    return (smp.moment_arm, p.length, smp.line_of_action_moment_arm, p.in_contact)


class Param(NamedTuple):
    """One free scalar: a key of a muscle, of the joint or of a surface (a point's coordinate)."""

    owner: str  # muscle name, 'joint' or a surface name
    key: str
    index: int | None  # coordinate of a point key, else None
    bound: Bound

    @property
    def name(self) -> str:
        """Full ROS parameter name, with [k] for a coordinate: 'middle_deltoid.origin[1]'."""
        base = f'{self.owner}.{self.key}'
        return base if self.index is None else f'{base}[{self.index}]'


def _muscle_block(spec: mf.MuscleSpec) -> dict:
    """
    Return a muscle's block as ``fit`` sees it.

    For a 3-D muscle the origin has three components and ``insertion_axial`` is a key even
    where it is 0 (the file leaves both out then).
    """
    block = spec.block()
    if spec.spatial:
        block['origin'] = [float(c) for c in spatial_file.point3(spec.origin)]
        block['insertion_axial'] = spec.insertion_axial
    return block


def _surface_block(surface: mf.SurfaceSpec) -> dict:
    """Return a surface's block as ``fit`` sees it: a 3-D shape's centre with three components."""
    block = surface.block()
    if surface.spatial:
        block['centre'] = [float(c) for c in spatial_file.point3(surface.centre)]
    return block


def _muscle_params(spec: mf.MuscleSpec, key: str, rest_length: float | None) -> list[Param]:
    block = _muscle_block(spec)
    if key == 'insertion_axial' and not spec.spatial:
        raise mf.ModelFileError(
            f'--free: {spec.name}.insertion_axial: {spec.name} is planar (its insertion lies in '
            'the plane); a 3-D model file (joint.axis, a 3-D surface or point) can free it'
        )
    if key not in block:
        raise mf.ModelFileError(
            f'--free: {key!r} is not a key of {spec.name} '
            f'(its keys: {", ".join(k for k in block if k in GEOMETRY_KEYS)})'
        )
    if key not in GEOMETRY_KEYS:
        raise mf.ModelFileError(f'--free: {spec.name}.{key} is not a geometry key')
    bs = bounds_for(spec, key, rest_length)
    if key == 'origin':
        return [Param(spec.name, key, k, b) for k, b in enumerate(bs)]
    return [Param(spec.name, key, None, bs[0])]


def _surface_params(item: str, surface: mf.SurfaceSpec, users) -> list[Param]:
    """Return the parameters of a surface's field (one per coordinate of its centre)."""
    owner, _, key = item.rpartition('.')
    fields = SURFACE_FIELDS[surface.shape]
    if key not in fields:
        why = ''
        if key in ('axis', 'major_axis'):
            why = ' (a direction is fixed by the file)'
        elif key == 'centre' and key in surface.block():
            why = f" (a {surface.shape}'s centre is fixed by the file)"
        raise mf.ModelFileError(f'--free: {item}: {owner} has the fields {", ".join(fields)}{why}')
    if not users:
        raise mf.ModelFileError(f'--free: {item}: no fitted muscle wraps over {owner}')
    bs = bounds_for(users[0], item)
    if key == 'centre':  # a point: one parameter per coordinate
        return [Param(owner, key, k, b) for k, b in enumerate(bs)]
    return [Param(owner, key, None, bs[0])]


@dataclass(frozen=True)
class Problem:
    """
    The free parameters of a fit of one or several muscles of a model file.

    Keys of the joint (``joint.centre``) and of a surface (``humeral_head.a1``) are shared:
    they are one parameter however many fitted muscles use them, and every muscle of the
    file takes the new value (it is checked again, so an origin left inside a grown surface
    is refused). A muscle key given bare (``origin``) is freed for every fitted muscle, a
    qualified one (``supraspinatus.origin``) for that muscle alone.
    """

    model: mf.ModelFile
    muscles: tuple  # names of the fitted muscles, in the order given
    params: tuple  # Param, one per free scalar

    @property
    def names(self) -> tuple:
        return tuple(p.name for p in self.params)

    @property
    def bounds(self) -> tuple:
        return tuple(p.bound for p in self.params)

    @classmethod
    def make(
        cls, model: mf.ModelFile, muscles, free, rest_lengths=None, overrides=None
    ) -> 'Problem':
        """
        Resolve the free keys and their bounds.

        ``rest_lengths``: muscle name -> target length with the arm hanging (for l0);
        ``overrides``: parameter name -> (low, high). With one fitted muscle a bare name
        (``origin[1]``) is taken as that muscle's.
        """
        muscles = tuple(muscles)
        if not muscles:
            raise mf.ModelFileError('--muscle: no muscle to fit')
        if len(set(muscles)) != len(muscles):
            raise mf.ModelFileError(f'--muscle lists a muscle twice: {", ".join(muscles)}')
        specs = {n: model.muscle(n) for n in muscles}
        rest_lengths = dict(rest_lengths or {})
        surfaces = {s.name: s for s in model.surfaces}
        params = []
        # the joint's centre has z when a fitted muscle is 3-D; its bounds are that muscle's
        lead = next((s for s in specs.values() if s.spatial), specs[muscles[0]])
        for item in free:
            owner, _, key = item.rpartition('.')
            if owner == 'joint':
                if key not in ('centre', 'rhythm'):
                    direction = key in ('axis', 'reference')
                    why = ': a direction, fixed by the file' if direction else ''
                    raise mf.ModelFileError(
                        f'--free: {item} cannot be fitted{why} (joint.centre and joint.rhythm '
                        'can)'
                    )
                bs = bounds_for(lead, item)
                if key == 'centre':
                    params += [Param('joint', 'centre', k, b) for k, b in enumerate(bs)]
                else:
                    params.append(Param('joint', 'rhythm', None, bs[0]))
            elif owner in surfaces:
                users = [s for s in specs.values() if s.surface.name == owner]
                params += _surface_params(item, surfaces[owner], users)
            elif owner:
                if owner not in specs:
                    raise mf.ModelFileError(
                        f'--free: {item}: {owner!r} is not a fitted muscle, the joint or a '
                        f'surface (fitted: {", ".join(muscles)})'
                    )
                params += _muscle_params(specs[owner], key, rest_lengths.get(owner))
            else:
                for n in muscles:
                    params += _muscle_params(specs[n], key, rest_lengths.get(n))
        names = [p.name for p in params]
        if len(set(names)) != len(names):
            raise mf.ModelFileError('--free lists a key twice')
        for name, (lo, hi) in dict(overrides or {}).items():
            full = name if name in names or len(muscles) > 1 else f'{muscles[0]}.{name}'
            if full not in names:
                raise mf.ModelFileError(
                    f'--bound {name}: not a free parameter ({", ".join(names)})'
                )
            if not lo < hi:
                raise mf.ModelFileError(f'--bound {name}: low must be < high')
            k = names.index(full)
            params[k] = params[k]._replace(bound=Bound(lo, hi, 'set with --bound'))
        return cls(model, muscles, tuple(params))

    def _value(self, model: mf.ModelFile, p: Param) -> float:
        if p.owner == 'joint':
            v = getattr(model.joint, p.key)
            if p.key == 'centre':
                v = spatial_file.point3(v)
            return float(v[p.index] if p.index is not None else v)
        for s in model.surfaces:
            if s.name == p.owner:
                v = _surface_block(s)[p.key]
                return float(v[p.index] if p.index is not None else v)
        v = _muscle_block(model.muscle(p.owner))[p.key]
        return float(v[p.index] if p.index is not None else v)

    def start(self) -> np.ndarray:
        """Return the free values of the model file the problem was made from."""
        return np.array([self._value(self.model, p) for p in self.params], dtype=float)

    def values_of(self, model: mf.ModelFile) -> np.ndarray:
        """Return the free values as they are in another model file (e.g. a fitted one)."""
        return np.array([self._value(model, p) for p in self.params], dtype=float)

    def model_at(self, x) -> mf.ModelFile:
        """Return the model file with the free values x; every muscle is checked again."""
        joint = self.model.joint
        centre = [float(c) for c in spatial_file.point3(joint.centre)]
        rhythm = joint.rhythm
        surf = {s.name: _surface_block(s) for s in self.model.surfaces}
        own = {n: {} for n in self.muscles}
        for p, v in zip(self.params, x):
            v = float(v)
            if p.owner == 'joint' and p.key == 'rhythm':
                rhythm = v
            elif p.owner == 'joint':
                centre[p.index] = v
            elif p.owner in surf and p.index is not None:
                pt = list(surf[p.owner][p.key])
                pt[p.index] = v
                surf[p.owner][p.key] = pt
            elif p.owner in surf:
                surf[p.owner][p.key] = v
            elif p.index is not None:
                block = _muscle_block(self.model.muscle(p.owner))
                pt = list(own[p.owner].get(p.key, block[p.key]))
                pt[p.index] = v
                own[p.owner][p.key] = tuple(pt)
            else:
                own[p.owner][p.key] = v
        joint = replace(joint, centre=spatial_file.stored_point(tuple(centre)), rhythm=rhythm)
        surfaces = {}
        for s in self.model.surfaces:
            b = surf[s.name]
            if s.shape == 'outline':
                surfaces[s.name] = replace(s, centre=tuple(b['centre']), scale=b['scale'])
                continue
            a1, a2 = (b['radius'], b['radius']) if 'radius' in b else (b['a1'], b['a2'])
            if s.spatial:
                moved = replace(s, a1=a1, a2=a2,
                                centre=spatial_file.stored_point(tuple(b['centre'])))
                spatial_file.check_surface(moved)
                surfaces[s.name] = moved
            else:
                surfaces[s.name] = replace(s, a1=a1, a2=a2)
        muscles = tuple(
            replace(m, joint=joint, surface=surfaces[m.surface.name]).with_values(
                **own.get(m.name, {})
            )
            for m in self.model.muscles
        )
        return mf.ModelFile(joint, tuple(surfaces.values()), muscles)

    def spec_at(self, x, name: str | None = None) -> mf.MuscleSpec:
        """Return one fitted muscle (default: the first) with the free values x."""
        return self.model_at(x).muscle(name or self.muscles[0])


def residuals(spec: mf.MuscleSpec, target: Target, integrator: str = 'auto') -> np.ndarray:
    """Return the errors of one sweep, r - r_t over ARM_SCALE and l - l_t over LENGTH_SCALE."""
    s = sweep(spec, target.angle, integrator=integrator)
    res = [(s.moment_arm - target.moment_arm) / ARM_SCALE]
    if target.length is not None:
        res.append((s.length - target.length) / LENGTH_SCALE)
    return np.concatenate(res)


class FitResult(NamedTuple):
    model: mf.ModelFile  # the whole file with the fitted values
    muscles: tuple  # fitted muscle names, in the order of the targets
    x: np.ndarray
    names: tuple
    bounds: tuple
    sweeps: tuple  # Sweep per fitted muscle at its target angles
    evaluations: int
    message: str
    status: int = 1  # least_squares' status: 0 stopped on the evaluation cap, > 0 converged
    unsolved: tuple = ()  # why a fitted muscle fails the trial solve (``unsolvable``)

    @property
    def converged(self) -> bool:
        """Return whether least_squares met a tolerance (not stopped on its cap)."""
        return self.status > 0

    @property
    def solvable(self) -> bool:
        """Return whether every fitted muscle passes the trial solve of the node and ``sweep``."""
        return not self.unsolved

    @property
    def spec(self) -> mf.MuscleSpec:
        """Return the first fitted muscle (the only one of a single-muscle fit)."""
        return self.model.muscle(self.muscles[0])

    @property
    def sweep(self) -> Sweep:
        return self.sweeps[0]


def unsolvable(model: mf.ModelFile, names) -> tuple:
    """
    Return why each named muscle fails the trial solve over its joint's range, if it does.

    The residuals see the target angles only; the node, ``sweep`` and ``load_model`` accept
    a muscle only when it is posed at ``model_file.TRIAL_ANGLES`` angles over the joint's
    range (``model_file.check_solvable``), so a fitted geometry that cannot be posed between
    the target angles is named here (each item: the loader's message).
    """
    out = []
    for n in names:
        try:
            mf.check_solvable(model.muscle(n))
        except mf.ModelFileError as exc:
            out.append(str(exc))
    return tuple(out)


def _n_residuals(target: Target) -> int:
    return len(target.angle) * (1 if target.length is None else 2)


def fit_model(
    model: mf.ModelFile,
    targets: dict,
    free,
    integrator: str = 'auto',
    max_nfev: int | None = None,
    x0=None,
    overrides=None,
) -> FitResult:
    """
    Fit the free keys of several muscles at once, their residuals stacked.

    ``targets``: muscle name -> Target. Each muscle contributes its arm and length errors
    over ARM_SCALE and LENGTH_SCALE (``residuals``), so a shared key (the head, J) is
    pulled by every muscle that uses it, with 1 mm of arm and 2 mm of length weighing
    the same whichever muscle they belong to.

    Planar and 3-D muscles alike (a model file of either kind, or both): a 3-D muscle is
    swept by ``Tracker3D`` (``tracker``; ``integrator`` 'reference' for its reference warm
    step, anything else for the compiled one where numba is installed), and a geometry it
    cannot pose at a target angle takes ``PENALTY`` as a planar one does. The fitted muscles
    are then put through the trial solve (``unsolvable``): ``FitResult.unsolved`` says why
    one fails it.
    """
    names = tuple(targets)
    rest = {n: None if t.length is None else float(t.length[0]) for n, t in targets.items()}
    prob = Problem.make(model, names, free, rest, overrides)
    n_res = sum(_n_residuals(t) for t in targets.values())
    lo = np.array([b.low for b in prob.bounds])
    hi = np.array([b.high for b in prob.bounds])
    start = prob.start() if x0 is None else np.asarray(x0, float)
    start = np.clip(start, lo, hi)

    last = {}

    def fun(x):
        key = x.tobytes()
        if key in last:
            return last[key]
        try:
            m = prob.model_at(x)
            out = np.concatenate(
                [residuals(m.muscle(n), targets[n], integrator) for n in names]
            )
        except (mf.ModelFileError, SolveError, ArithmeticError, ValueError):
            out = np.full(n_res, PENALTY)
        if not np.all(np.isfinite(out)):
            out = np.full(n_res, PENALTY)
        last.clear()
        last[key] = out
        return out

    if not np.all(fun(start) < PENALTY):
        raise mf.ModelFileError(
            f'{", ".join(names)}: the start geometry does not solve over the target'
        )
    steps = DIFF_STEP * (hi - lo)

    def jac(x):
        # One-sided differences, each taken toward the side where the model solves and
        # the bounds allow: an optimum often lies against the edge of what the model can
        # represent (the free segment B -> I vanishing), where a step across fails.
        f0 = fun(x)
        out = np.empty((len(f0), len(x)))
        for k in range(len(x)):
            for h in (steps[k], -steps[k]) if x[k] + steps[k] <= hi[k] else (-steps[k],):
                xk = x.copy()
                xk[k] += h
                fk = fun(xk)
                if np.all(fk < PENALTY):
                    break
            out[:, k] = (fk - f0) / h
        return out

    res = least_squares(
        fun,
        start,
        jac=jac,
        bounds=(lo, hi),
        x_scale=np.maximum(hi - lo, 1e-6) * 0.1,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=max_nfev,
    )
    fitted = prob.model_at(res.x)
    return FitResult(
        fitted,
        names,
        res.x,
        prob.names,
        prob.bounds,
        tuple(sweep(fitted.muscle(n), targets[n].angle, integrator=integrator) for n in names),
        int(res.nfev),
        str(res.message),
        int(res.status),
        unsolvable(fitted, names),
    )


def fit(spec: mf.MuscleSpec, target: Target, free, **options) -> FitResult:
    """Fit the free keys of one muscle to its target (``fit_model``, with its options)."""
    model = mf.ModelFile(spec.joint, (spec.surface,), (spec,))
    return fit_model(model, {spec.name: target}, free, **options)

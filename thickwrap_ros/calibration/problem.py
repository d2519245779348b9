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
- The solver is ``scipy.optimize.least_squares`` (trust-region reflective) with bounds;
  the Jacobian is one-sided differences taken toward the side where the model solves.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from .priors import Bound, bounds_for, GEOMETRY_KEYS
from .targets import Target
from ..model import model_file as mf, spatial_file
from ..solver.pose import SolveError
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


class Sweep(NamedTuple):
    angle: np.ndarray
    moment_arm: np.ndarray  # -dl/dtheta [m]
    length: np.ndarray  # [m]
    line_of_action: np.ndarray  # [m]
    in_contact: np.ndarray


def sweep(spec: mf.MuscleSpec, angles, thin: bool = False, integrator: str = 'auto') -> Sweep:
    """
    Warm-started sweep over ascending angles; raise SolveError where it cannot solve.

    An angle whose cold solve fails (the thin-string start with its thickness continuation
    does not always reach a pose that a warm start does) is solved again by a second
    tracker coming down from the angles above it.
    """
    model = spec.thin_model(integrator) if thin else spec.model(integrator)
    out = [None] * len(angles)
    tr = Tracker(model, max_jump=MAX_JUMP)
    for k, th in enumerate(angles):
        try:
            out[k] = _row(tr.update(float(th)))
        except SolveError:
            tr.reset()
    if any(r is None for r in out):
        tr = Tracker(model, max_jump=MAX_JUMP)
        for k in range(len(angles) - 1, -1, -1):
            try:
                smp = tr.update(float(angles[k]))
            except SolveError:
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


def _muscle_params(spec: mf.MuscleSpec, key: str, rest_length: float | None) -> list[Param]:
    block = spec.block()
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
        for item in free:
            owner, _, key = item.rpartition('.')
            if owner == 'joint':
                if key not in ('centre', 'rhythm'):
                    raise mf.ModelFileError(
                        f'--free: {item} cannot be fitted (joint.centre and joint.rhythm can)'
                    )
                bs = bounds_for(specs[muscles[0]], item)
                if key == 'centre':
                    params += [Param('joint', 'centre', k, b) for k, b in enumerate(bs)]
                else:
                    params.append(Param('joint', 'rhythm', None, bs[0]))
            elif owner in surfaces:
                fields = [k for k in surfaces[owner].block() if k != 'shape']
                if surfaces[owner].shape == 'outline':  # its points are measured: place, size
                    fields = ['centre', 'scale']
                if key not in fields:
                    raise mf.ModelFileError(
                        f'--free: {item}: {owner} has the fields {", ".join(fields)}'
                    )
                users = [s for s in specs.values() if s.surface.name == owner]
                if not users:
                    raise mf.ModelFileError(f'--free: {item}: no fitted muscle wraps over {owner}')
                bs = bounds_for(users[0], item)
                if len(bs) == 2:  # a point: one parameter per coordinate
                    params += [Param(owner, key, k, b) for k, b in enumerate(bs)]
                else:
                    params.append(Param(owner, key, None, bs[0]))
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
            return float(v[p.index] if p.index is not None else v)
        for s in model.surfaces:
            if s.name == p.owner:
                v = s.block()[p.key]
                return float(v[p.index] if p.index is not None else v)
        v = model.muscle(p.owner).block()[p.key]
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
        centre = list(joint.centre)
        rhythm = joint.rhythm
        surf = {s.name: s.block() for s in self.model.surfaces}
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
                pt = list(own[p.owner].get(p.key, self.model.muscle(p.owner).block()[p.key]))
                pt[p.index] = v
                own[p.owner][p.key] = tuple(pt)
            else:
                own[p.owner][p.key] = v
        joint = replace(joint, centre=tuple(centre), rhythm=rhythm)
        surfaces = {}
        for s in self.model.surfaces:
            b = surf[s.name]
            if s.shape == 'outline':
                surfaces[s.name] = replace(s, centre=tuple(b['centre']), scale=b['scale'])
                continue
            a1, a2 = (b['radius'], b['radius']) if s.shape == 'circle' else (b['a1'], b['a2'])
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

    @property
    def converged(self) -> bool:
        """Return whether least_squares met a tolerance (not stopped on its cap)."""
        return self.status > 0

    @property
    def spec(self) -> mf.MuscleSpec:
        """Return the first fitted muscle (the only one of a single-muscle fit)."""
        return self.model.muscle(self.muscles[0])

    @property
    def sweep(self) -> Sweep:
        return self.sweeps[0]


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
    """
    spatial_file.require_planar(model.muscles, 'fit')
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
    )


def fit(spec: mf.MuscleSpec, target: Target, free, **options) -> FitResult:
    """Fit the free keys of one muscle to its target (``fit_model``, with its options)."""
    model = mf.ModelFile(spec.joint, (spec.surface,), (spec,))
    return fit_model(model, {spec.name: target}, free, **options)

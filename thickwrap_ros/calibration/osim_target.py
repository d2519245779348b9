"""
Target tables from an OpenSim model: ``python -m thickwrap_ros target``.

``python -m thickwrap_ros target --osim MODEL.osim --muscle DELT2 --coordinate shoulder_elv
--set elv_angle=0 --range 0 120 --step 5 [--out target.csv]``

- Writes the table that ``fit`` reads (``fit.read_target``): ``angle_deg,moment_arm_m,
  length_m``, one row per angle of the grid, to ``--out`` or to stdout.
- ``moment_arm_m`` is OpenSim's ``computeMomentArm``, r = -dl/dq, the velocity-level arm
  that ``fit`` fits (the moment arm of the node, conjugate to the centreline length).
  ``length_m`` is the path length ``getLength`` (the musculotendon length). Both in metres.
- The swept coordinate is rotational; its grid is in degrees. ``--set name=value`` holds
  another coordinate at a value: degrees for a rotational coordinate, metres for a
  translational one. Every other coordinate keeps the model's default value.
- At each angle the model is assembled (its kinematic constraints solved, e.g. the
  scapulohumeral rhythm of MoBL-ARMS, where shoulder_elv moves the clavicle and the
  scapula) with the swept and the set coordinates held, then the moment arm is taken with
  the coupled coordinates moving with the swept one, as OpenSim's own analyses do.

The ``opensim`` package (``requirements-opensim.txt``) is imported only when the command
runs, so the rest of the package works without it. Bad input (a missing model file, an
unknown muscle or coordinate, a range outside the coordinate's, no opensim) is refused in
one line naming the field, with exit code 2.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from typing import NamedTuple

#: Accuracy of the assembly (OpenSim's ``assembly_accuracy``, a bound on the weighted
#: squared error of the held coordinates). The models' default, 1e-9, leaves a held angle
#: up to ~1e-5 rad off (MoBL-ARMS' shoulder_elv at 0 deg); 1e-14 holds it to ~1e-8 rad.
ASSEMBLY_ACCURACY = 1e-14
#: A held coordinate further than this from its requested value [rad or m] is reported on
#: stderr; further than REFUSE_HELD it is refused (the constraints do not allow the pose).
WARN_HELD = 1e-6
REFUSE_HELD = 1e-3
#: Slack on the coordinate's range [deg or m]: models store 180 deg as 179.9999998 deg.
RANGE_SLACK = 1e-6
#: Table columns, as ``fit.read_target`` reads them.
COLUMNS = ('angle_deg', 'moment_arm_m', 'length_m')


class OsimTargetError(ValueError):
    """Bad input to ``target``: the message names the field."""


class TargetRow(NamedTuple):
    angle_deg: float  # the swept coordinate [deg]
    moment_arm_m: float  # -dl/dq [m]
    length_m: float  # path length [m]


def angle_grid(start: float, stop: float, step: float) -> list[float]:
    """Return start, start + step, ... up to stop (included when on the grid) [deg]."""
    for name, v in (('--range start', start), ('--range stop', stop), ('--step', step)):
        if not math.isfinite(v):
            raise OsimTargetError(f'{name} must be finite, got {v}')
    if step <= 0.0:
        raise OsimTargetError(f'--step must be > 0, got {step:g}')
    if stop < start:
        raise OsimTargetError(f'--range: stop ({stop:g}) is below start ({start:g})')
    n = int(math.floor((stop - start) / step + 1e-9))
    if n > 100000:
        raise OsimTargetError(f'--range/--step give {n + 1} angles; at most 100001')
    # start + k*step, each rounded to 12 significant digits so 0.1-steps print cleanly
    return [float(f'{start + k * step:.12g}') for k in range(n + 1)]


def parse_sets(items) -> dict[str, float]:
    """Parse ``--set name=value`` items into {name: value} (value in the user's units)."""
    out: dict[str, float] = {}
    for item in items or []:
        name, eq, value = item.partition('=')
        name = name.strip()
        if not eq or not name:
            raise OsimTargetError(f'--set {item!r}: expected name=value')
        try:
            v = float(value)
        except ValueError:
            raise OsimTargetError(f'--set {item!r}: {value.strip()!r} is not a number') from None
        if not math.isfinite(v):
            raise OsimTargetError(f'--set {item!r}: the value must be finite')
        if name in out:
            raise OsimTargetError(f'--set {name} is given twice')
        out[name] = v
    return out


def import_opensim():
    """
    Import and return the ``opensim`` module, or refuse in one line.

    On Linux the package's ``__init__`` (4.6) sets PATH and SIMBODY_HOME and overwrites
    LD_LIBRARY_PATH with PATH. Every process started afterwards would lose the library path
    of the ROS install space (its nodes then fail to import their messages), so the
    environment is put back as it was; opensim's libraries are loaded by then.
    """
    saved = dict(os.environ)
    try:
        import opensim
    except ImportError as exc:
        raise OsimTargetError(
            'the opensim package is not installed (pip install -r requirements-opensim.txt)'
            f': {exc}'
        ) from None
    finally:
        for key in set(os.environ) - set(saved):
            del os.environ[key]
        for key, value in saved.items():
            if os.environ.get(key) != value:
                os.environ[key] = value
    return opensim


def _opensim_message(exc: Exception) -> str:
    """Return the informative line of an exception raised inside OpenSim."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    first = lines[0]
    # "std::exception in 'OpenSim::Model::Model(std::string const &)': Object: Cannot ..."
    if first.startswith('std::exception in') and "': " in first:
        first = first.split("': ", 1)[1]
    return first


def _names(items) -> str:
    return ', '.join(sorted(items, key=str.lower)) or '(none)'


def _path_actuators(osim, model) -> dict:
    """Return {name: PathActuator} for the model's forces that have a path (muscles too)."""
    out = {}
    forces = model.getForceSet()
    for i in range(forces.getSize()):
        pa = osim.PathActuator.safeDownCast(forces.get(i))
        if pa is not None:
            out[pa.getName()] = pa
    return out


def _to_internal(osim, coord, value: float, field: str) -> float:
    """Convert a user value (deg for rotational, m for translational) to OpenSim's units."""
    kind = coord.getMotionType()
    if kind == osim.Coordinate.Rotational:
        internal, unit, scale = math.radians(value), 'deg', 180.0 / math.pi
    elif kind == osim.Coordinate.Translational:
        internal, unit, scale = value, 'm', 1.0
    else:
        raise OsimTargetError(
            f'{field}: coordinate {coord.getName()} is coupled (neither rotational nor '
            'translational); its unit is not defined'
        )
    lo, hi = coord.getRangeMin(), coord.getRangeMax()
    if not lo * scale - RANGE_SLACK <= value <= hi * scale + RANGE_SLACK:
        raise OsimTargetError(
            f'{field}: {value:g} {unit} is outside the range of {coord.getName()}, '
            f'[{lo * scale:.6g}, {hi * scale:.6g}] {unit}'
        )
    return min(max(internal, lo), hi)


def compute_target(
    path: str, muscle: str, coordinate: str, sets: dict[str, float], angles_deg, span_deg=None
) -> list[TargetRow]:
    """
    Return the target rows of ``muscle`` over ``coordinate`` at ``angles_deg``.

    ``sets`` holds other coordinates ({name: value}, degrees or metres); ``span_deg``, the
    (start, stop) the user gave, is checked against the coordinate's range. The model is
    assembled at each angle with the swept and set coordinates held, and the moment arm is
    OpenSim's ``computeMomentArm`` (r = -dl/dq, coupled coordinates following), the
    length ``getLength``.
    """
    if not os.path.isfile(path):
        raise OsimTargetError(f'--osim: no such file: {path}')
    osim = import_opensim()
    osim.Logger.setLevelString('error')
    try:
        model = osim.Model(path)
    except RuntimeError as exc:
        raise OsimTargetError(f'--osim {path}: {_opensim_message(exc)}') from None
    model.set_assembly_accuracy(ASSEMBLY_ACCURACY)
    try:
        state = model.initSystem()
    except RuntimeError as exc:
        raise OsimTargetError(f'--osim {path}: initSystem: {_opensim_message(exc)}') from None
    actuators = _path_actuators(osim, model)
    if muscle not in actuators:
        raise OsimTargetError(
            f'--muscle: no muscle or path actuator {muscle!r} in {os.path.basename(path)}; '
            f'known: {_names(actuators)}'
        )
    act = actuators[muscle]
    coords = model.getCoordinateSet()
    known = [coords.get(i).getName() for i in range(coords.getSize())]
    free = [n for n in known if not coords.get(n).isDependent(state)]
    for field, name in [('--coordinate', coordinate)] + [('--set', n) for n in sets]:
        if name not in known:
            raise OsimTargetError(
                f'{field}: no coordinate {name!r} in {os.path.basename(path)}; '
                f'known: {_names(known)}'
            )
        if coords.get(name).isDependent(state):
            raise OsimTargetError(
                f'{field}: {name} is set by a constraint from other coordinates; '
                f'independent ones: {_names(free)}'
            )
    if coordinate in sets:
        raise OsimTargetError(f'--set {coordinate}: that is the swept --coordinate')
    swept = coords.get(coordinate)
    if swept.getMotionType() != osim.Coordinate.Rotational:
        raise OsimTargetError(
            f'--coordinate: {coordinate} is not rotational; a target table is over an angle'
        )
    held = {name: _to_internal(osim, coords.get(name), v, f'--set {name}')
            for name, v in sets.items()}
    if span_deg is not None:
        for a in span_deg:
            _to_internal(osim, swept, a, f'--range {span_deg[0]:g} {span_deg[1]:g}')
    grid = [(a, _to_internal(osim, swept, a, '--range')) for a in angles_deg]
    rows = []
    for angle, q in grid:
        held[coordinate] = q
        for name, v in held.items():
            c = coords.get(name)
            c.setLocked(state, False)
            c.setValue(state, v, False)
        try:
            model.assemble(state)
        except RuntimeError as exc:
            raise OsimTargetError(
                f'--range: the model does not assemble at {coordinate} = {angle:g} deg: '
                f'{_opensim_message(exc)}'
            ) from None
        model.realizePosition(state)
        for name, v in held.items():
            err = abs(coords.get(name).getValue(state) - v)
            if err > REFUSE_HELD:
                raise OsimTargetError(
                    f'--set/--range: the constraints do not allow {name} = {v:.6g} at '
                    f'{coordinate} = {angle:g} deg (assembled {err:.3g} away)'
                )
            if err > WARN_HELD:
                print(
                    f'warning: {name} assembled {err:.3g} from {v:.6g} at {coordinate} = '
                    f'{angle:g} deg', file=sys.stderr,
                )
        rows.append(TargetRow(angle, act.computeMomentArm(state, swept), act.getLength(state)))
    return rows


def write_table(rows, fh) -> None:
    """Write rows as the CSV that ``fit.read_target`` reads."""
    fh.write(','.join(COLUMNS) + '\n')
    for r in rows:
        fh.write(f'{r.angle_deg:.12g},{r.moment_arm_m:.12g},{r.length_m:.12g}\n')


@contextlib.contextmanager
def _stdout_to_stderr():
    """Send what C++ code prints on fd 1 (OpenSim's log) to stderr, so stdout stays CSV."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def main(args) -> int:
    """Run ``target``: 0 on success, 2 (and one line on stderr) on bad input."""
    try:
        angles = angle_grid(args.range[0], args.range[1], args.step)
        sets = parse_sets(args.set)
        with _stdout_to_stderr():
            rows = compute_target(
                args.osim, args.muscle, args.coordinate, sets, angles, tuple(args.range)
            )
        if args.out:
            with open(args.out, 'w', encoding='utf-8', newline='') as fh:
                write_table(rows, fh)
            print(f'{len(rows)} rows: {args.out}', file=sys.stderr)
        else:
            write_table(rows, sys.stdout)
    except (OsimTargetError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


def add_parser(sub) -> None:
    """Register ``target`` on the subcommand parsers of ``__main__``."""
    p = sub.add_parser(
        'target',
        help='write a target table (angle_deg,moment_arm_m,length_m) from an OpenSim model',
        description=(
            'Sweep one rotational coordinate of an OpenSim model and write the table that '
            '"fit" reads: angle_deg, moment_arm_m (computeMomentArm, -dl/dq) and length_m '
            '(the path length). Needs the opensim package (requirements-opensim.txt).'
        ),
    )
    p.add_argument('--osim', required=True, metavar='MODEL.osim', help='OpenSim model file')
    p.add_argument('--muscle', required=True, help='muscle (or path actuator) name')
    p.add_argument('--coordinate', required=True, help='rotational coordinate to sweep')
    p.add_argument(
        '--set', action='append', metavar='NAME=VALUE',
        help='hold another coordinate at VALUE: degrees for a rotational coordinate, metres '
             'for a translational one (repeatable; the others keep the model defaults)',
    )
    p.add_argument(
        '--range', nargs=2, type=float, required=True, metavar=('START', 'STOP'),
        help='angles of the swept coordinate [deg], STOP included when on the grid',
    )
    p.add_argument('--step', type=float, required=True, help='angle step [deg]')
    p.add_argument('--out', default=None, help='CSV path (default: stdout)')
    p.set_defaults(func=main)

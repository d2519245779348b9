"""
``python -m thickwrap_ros fit``: fit muscle geometry, and the joint and head, to targets.

The joint and the surface are shared by the muscles that use them.

``python -m thickwrap_ros fit --config base.yaml --muscle A --target a.csv --muscle B
--target b.csv --free joint.centre,humeral_head.a1,humeral_head.a2,origin,l0,bmax --out
fitted.yaml`` (``--muscle all`` takes every muscle of the file, one ``--target`` each, in
the file's order).

- The targets are ``targets.read_target``'s tables, in metres: a row with a moment arm
  over 0.2 m or a length over 2 m in magnitude is refused (a table in millimetres).
- ``--free`` takes keys of the model-file schema (``model.schema.KEYS``); a point key
  (``origin``, ``joint.centre``) frees both coordinates, or all three (x, y, z) in a 3-D
  muscle. A bare muscle key is freed for every fitted muscle, ``NAME.key`` for that one.
  The priors are ``priors``'; ``--bound NAME=low:high`` replaces one.
- A 3-D model file (``model.spatial_file``: README, "A 3-D model") is fitted as a planar
  one, its muscles swept by ``Tracker3D``; it frees ``insertion_axial`` and a sphere's
  ``centre`` besides, and the written file keeps its 3-D keys (``joint.axis``,
  ``joint.reference``, the shapes, z). A direction (``joint.axis``, ``joint.reference``, a
  cylinder's ``axis``) is fixed by the file and refused by name.
- The problem and its solve are ``problem``'s. When least_squares stops on its cap of
  evaluations (``--max-nfev``, status 0) rather than on a tolerance, the command still
  writes the model where it stopped, says that the fit did not converge and exits 3
  (``EXIT_NOT_CONVERGED``).
- The residuals see the target angles only. When a fitted muscle cannot be posed somewhere
  in its joint's range (the trial solve of the node and ``sweep``, ``problem.unsolvable``),
  the command writes the model with ``DOES NOT SOLVE`` in its header, names the muscle and
  the angle and exits 4 (``EXIT_NOT_SOLVABLE``); a figure whose sweep fails is not drawn.

What the shoulder preset's fit showed about the planar model is in ``docs/calibration.md``.
"""

from __future__ import annotations

import os
import sys

from .problem import fit_model, UNSOLVED
from .report import plot, report
from .targets import read_target
from ..model import model_file as mf

#: Exit code of ``fit`` when least_squares stopped on its evaluation cap (status 0): the
#: model is written where it stopped, and the fit has not converged.
EXIT_NOT_CONVERGED = 3
#: Exit code of ``fit`` when a fitted muscle fails the trial solve over its joint's range
#: (``problem.unsolvable``): the model is written, and the node and ``sweep`` refuse it.
EXIT_NOT_SOLVABLE = 4


def _targets(model: mf.ModelFile, muscles, paths) -> dict:
    """Pair --muscle with --target: one each, or 'all' with one target per muscle of the file."""
    muscles = list(muscles)
    if muscles == ['all']:
        muscles = list(model.muscle_names)
    if 'all' in muscles:
        raise mf.ModelFileError('--muscle all cannot be combined with muscle names')
    if len(paths) != len(muscles):
        raise mf.ModelFileError(
            f'--target: {len(paths)} given for {len(muscles)} muscles '
            f'({", ".join(muscles)}); give one target per muscle, in the same order'
        )
    for n in muscles:
        model.muscle(n)
    if len(set(muscles)) != len(muscles):
        raise mf.ModelFileError(f'--muscle lists a muscle twice: {", ".join(muscles)}')
    return {n: read_target(p) for n, p in zip(muscles, paths)}


def _plot_path(pattern: str | None, out: str, name: str, several: bool) -> str:
    if pattern is None:
        stem = os.path.splitext(out)[0]
        return f'{stem}_{name}.png' if several else f'{stem}.png'
    if several and '{muscle}' not in pattern:
        raise mf.ModelFileError('--plot: with several muscles the path needs {muscle}')
    return pattern.replace('{muscle}', name)


def main(args) -> int:
    base = mf.load(args.config)
    targets = _targets(base, args.muscle, args.target)
    paths = dict(zip(targets, args.target))
    free = [k.strip() for k in args.free.split(',') if k.strip()]
    if not free:
        raise mf.ModelFileError('--free needs at least one key')
    overrides = {}
    for item in args.bound or []:
        name, _, rng = item.partition('=')
        try:
            lo, hi = (float(v) for v in rng.split(':'))
        except ValueError:
            raise mf.ModelFileError(f'--bound {item!r}: expected name=low:high') from None
        overrides[name.strip()] = (lo, hi)
    several = len(targets) > 1
    pngs = {n: _plot_path(args.plot, args.out, n, several) for n in targets}
    result = fit_model(base, targets, free, max_nfev=args.max_nfev, overrides=overrides)
    text = report(result, targets)
    stopped = '' if result.converged else (
        f'NOT CONVERGED: stopped on the cap of {result.evaluations} residual evaluations\n'
    )
    stopped += ''.join(f'DOES NOT SOLVE: {why}\n' for why in result.unsolved)
    header = (
        f'{os.path.basename(args.config)} with {", ".join(targets)} fitted to '
        f'{", ".join(os.path.basename(paths[n]) for n in targets)} by python -m thickwrap_ros '
        'fit\n' + stopped + '\n'.join(text.splitlines()[1:])
    )
    with open(args.out, 'w', encoding='utf-8') as fh:
        fh.write(mf.dump(result.model, header))
    made, unmade = [], []
    try:
        for n, png in pngs.items():
            try:
                plot(png, result.model.muscle(n), targets[n],
                     f'{n}: target {os.path.basename(paths[n])}')
                made.append(png)
            except UNSOLVED as exc:
                unmade.append(f'figure: {png} not drawn: {n} cannot be posed at every '
                              f'angle of the figure ({exc})')
    except ImportError:
        made, unmade = [], ['figure: matplotlib not installed, no PNG']
    print(text)
    print(f'\nfitted model file ({args.out}):')
    print(mf.dump(result.model), end='')
    for png in made:
        print(f'figure: {png}', file=sys.stderr)
    for line in unmade:
        print(line, file=sys.stderr)
    if not result.solvable:
        for why in result.unsolved:
            print(f'fitted model not accepted: {why}', file=sys.stderr)
        print(
            f'the fit sees the target angles only, and {args.out} cannot be posed at every '
            "angle of the joint's range: the node and sweep refuse it. Keep the geometry from "
            f'that edge with --bound or free fewer keys, and fit again (exit code '
            f'{EXIT_NOT_SOLVABLE})',
            file=sys.stderr,
        )
    if not result.converged:
        cap = (f'--max-nfev {args.max_nfev}' if args.max_nfev is not None
               else f'the default cap, 100 per free parameter ({100 * len(result.x)})')
        print(
            f'fit did not converge: least_squares stopped after {result.evaluations} residual '
            f'evaluations, on {cap}. {args.out} holds the values where it stopped; go on '
            f'from them with --config {args.out} (the same --muscle, --target and --free), '
            f'or raise --max-nfev (exit code {EXIT_NOT_CONVERGED})',
            file=sys.stderr,
        )
    if not result.solvable:
        return EXIT_NOT_SOLVABLE
    return 0 if result.converged else EXIT_NOT_CONVERGED


def add_parser(sub) -> None:
    """Register ``fit`` on the subcommand parsers of ``__main__``."""
    p = sub.add_parser(
        'fit', help='fit muscle geometry (and the shared joint and head) to moment-arm tables'
    )
    p.add_argument('--config', required=True,
                   help='model file (model_file schema), planar or 3-D')
    p.add_argument(
        '--muscle',
        required=True,
        action='append',
        help='muscle to fit; repeat for a joint fit, or "all" for every muscle of the file',
    )
    p.add_argument(
        '--target',
        required=True,
        action='append',
        help='CSV angle_deg,moment_arm_m[,length_m]; one per muscle, in the order of --muscle',
    )
    p.add_argument(
        '--free',
        required=True,
        help='comma-separated keys to fit: muscle keys (origin frees x and y, and z in a 3-D '
        'muscle; insertion_axial in a 3-D muscle; bare: every fitted muscle, NAME.key: that '
        'one), joint.centre, joint.rhythm, SURFACE.a1 / .a2 / .radius, a sphere or an '
        'outline SURFACE.centre, an outline SURFACE.scale',
    )
    p.add_argument('--out', required=True, help='fitted model file (YAML)')
    p.add_argument(
        '--plot',
        default=None,
        help='PNG path (default: --out with .png, or _MUSCLE.png per muscle); '
        '{muscle} is replaced by the muscle name',
    )
    p.add_argument(
        '--max-nfev', type=int, default=None,
        help='cap on residual evaluations (default: 100 per free parameter); a fit that '
        f'stops on it writes the model where it stopped and exits {EXIT_NOT_CONVERGED}',
    )
    p.add_argument(
        '--bound',
        action='append',
        help='replace a bound: name=low:high (name as in the report, e.g. '
        'supraspinatus.origin[1]; with one muscle, origin[1])',
    )
    p.set_defaults(func=main)

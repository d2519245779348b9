"""
Command line: ``python -m thickwrap_ros sweep|validate``.

sweep     solve the configured muscle over a range of humerus angles (JSON or CSV)
validate  the thesis' published numbers and closed forms next to ours
bench     speed figures: tracker, cold solve, bead chain, node end to end at 1 kHz
chapter4  bead chain vs continuous on the slider-crank of Chapter 4 (--plot PNG)
params    the parameter tables of thickwrap_node and abduction_source (Markdown)
fit       fit a muscle's geometry to a moment-arm (and length) table (fit.py)
target    write such a table from an OpenSim model (osim_target.py; needs opensim)
process   answer a recording (rosbag2 bag, MCAP or CSV) offline: tables, figures, review
compile   compile the solver kernels into numba's cache (after an install; setup.sh runs it)
inspect   say what a Rerun recording (.rrd) holds: samples per muscle and their time span
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys

from . import fit as fit_cmd
from . import osim_target
from .config import ConfigError, load_muscles
from .model_file import ModelFileError

SWEEP_FIELDS = [
    'theta',
    'length',
    'moment_arm',
    'line_of_action_moment_arm',
    'strain',
    'sigma_a',
    'sigma_b',
    's_oa',
    's_ob',
    's_ab',
    's_bi',
    'wrap_angle',
    'in_contact',
    'residual',
    'activation',
    'force',
    'passive_force',
    'torque',
    'status',
    'message',
]


def sweep_records(
    muscle, start_deg: float, stop_deg: float, steps: int, activation: float = 0.0
) -> list[dict]:
    """
    Solve static poses through the muscle's channel (the node's per-sample pipeline).

    Force and torque are at a steady activation (the excitation held at ``activation``
    from the start) and zero joint velocity; samples are one second apart.
    """
    ch = muscle.channel()
    ch.activation.a = activation
    out = []
    for k in range(steps):
        th = math.radians(start_deg + (stop_deg - start_deg) * k / max(steps - 1, 1))
        r = ch.step(float(k), th, 0.0, activation)
        rec = {'theta': th, 'status': r.status.name, 'message': r.message}
        if r.ok:
            p = r.sample.pose
            rec.update(
                activation=r.activation,
                force=r.force,
                passive_force=r.passive_force,
                torque=r.torque,
                length=r.length,
                moment_arm=r.moment_arm,
                line_of_action_moment_arm=r.line_of_action_moment_arm,
                strain=r.strain,
                sigma_a=p.sigma_a,
                sigma_b=p.sigma_b,
                s_oa=p.s_oa,
                s_ob=p.s_ob,
                s_ab=p.s_ab,
                s_bi=p.s_bi,
                wrap_angle=r.wrap_angle,
                in_contact=r.in_contact,
                residual=p.residual,
            )
        out.append(rec)
    return out


def sum_records(per_muscle: dict) -> list[dict]:
    """
    Return the net joint torque at each angle: the sum of the muscles' torques [N m].

    A row is OK only where every muscle is; otherwise its torque is empty and its message
    names the muscles that failed.
    """
    out = []
    for rows in zip(*per_muscle.values()):
        bad = [m for m, r in zip(per_muscle, rows) if r['status'] != 'OK']
        rec = {'muscle': 'sum', 'theta': rows[0]['theta'], 'status': 'OK', 'message': ''}
        if bad:
            rec.update(status='FAILED', message='not answered by ' + ', '.join(bad))
        else:
            rec.update(
                torque=math.fsum(r['torque'] for r in rows),
                force=math.fsum(r['force'] for r in rows),
                passive_force=math.fsum(r['passive_force'] for r in rows),
            )
        out.append(rec)
    return out


def cmd_sweep(args) -> int:
    muscles = load_muscles(args.config)
    if args.muscle in (None, 'all'):
        chosen = muscles if args.muscle == 'all' or args.plot else muscles[:1]
    else:
        chosen = [m for m in muscles if m.name == args.muscle]
        if not chosen:
            names = ', '.join(m.name for m in muscles)
            raise ConfigError(f'no muscle named {args.muscle!r} in the configuration ({names})')
    if args.steps < 1:
        raise ConfigError('--steps must be >= 1')
    if not 0.0 <= args.activation <= 1.0:
        raise ConfigError('--activation must lie in [0, 1]')
    if args.plot:
        from .analysis import moment_arm_figure

        steps = max(args.steps, 91)
        print(moment_arm_figure(chosen, args.start_deg, args.stop_deg, steps, args.plot))
        return 0
    recs = {
        m.name: sweep_records(m, args.start_deg, args.stop_deg, args.steps, args.activation)
        for m in chosen
    }
    total = sum_records(recs) if args.muscle == 'all' else []
    ok = all(r['status'] == 'OK' for rows in recs.values() for r in rows)
    if args.format == 'json':
        if args.muscle == 'all':
            doc = {'muscles': recs, 'sum': total}
        else:
            doc = {'muscle': chosen[0].name, 'records': recs[chosen[0].name]}
        json.dump({**doc, 'units': 'SI (m, rad, N, N m)'}, sys.stdout, indent=1)
        sys.stdout.write('\n')
        return 0 if ok else 3
    fields = SWEEP_FIELDS if args.muscle != 'all' else ['muscle'] + SWEEP_FIELDS
    w = csv.DictWriter(sys.stdout, fieldnames=fields, restval='')
    w.writeheader()
    for name, rows in recs.items():
        w.writerows([{'muscle': name, **r} for r in rows] if args.muscle == 'all' else rows)
    w.writerows(total)
    return 0 if ok else 3


def cmd_validate(args) -> int:
    from .validation import DEPARTURES, rows

    table = rows()
    if args.json:
        json.dump(
            {
                'rows': [
                    {
                        'item': r.item,
                        'reference': float(r.reference),
                        'source': r.source,
                        'ours': float(r.ours),
                        'difference': r.difference,
                        'tolerance': r.tolerance,
                        'ok': r.ok,
                    }
                    for r in table
                ],
                'departures': DEPARTURES,
            },
            sys.stdout,
            indent=1,
        )
        sys.stdout.write('\n')
    else:
        print(
            f'{"item":72s} {"reference":>14s} {"source":>8s} {"ours":>14s} {"difference":>11s}  ok'
        )
        for r in table:
            print(
                f'{r.item:72s} {r.reference:14.8g} {r.source:>8s} {r.ours:14.8g} '
                f'{r.difference:11.2e}  {"yes" if r.ok else "NO"}'
            )
        print(
            '\nreference: thesis = printed in the thesis or its closed form; target = our own '
            'bound (self-consistency); identity = exact by construction.'
        )
        print('\nDepartures from the printed text:')
        for d in DEPARTURES:
            print(f'  - {d}')
    return 0 if all(r.ok for r in table) else 1


def cmd_inspect(args) -> int:
    from .rrd_read import check_recording

    ok, text = check_recording(args.rrd, args.expect)
    print(text if ok else f'error: {text}', file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def cmd_params(args) -> int:
    from .config import parameter_table_markdown

    print(parameter_table_markdown())
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m thickwrap_ros',
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = ap.add_subparsers(dest='command', required=True)
    sp = sub.add_parser('sweep', help='solve over a range of humerus angles')
    sp.add_argument('--config', default=None, help='params file (default: config/shoulder.yaml)')
    sp.add_argument(
        '--muscle', default=None,
        help='muscle name (default: the first); all: every muscle and the net torque (sum)',
    )
    sp.add_argument('--start-deg', type=float, default=0.0)
    sp.add_argument('--stop-deg', type=float, default=90.0)
    sp.add_argument('--steps', type=int, default=19)
    sp.add_argument('--format', choices=['json', 'csv'], default='json')
    sp.add_argument(
        '--activation', type=float, default=0.0, help='steady activation for force and torque'
    )
    sp.add_argument(
        '--plot', default=None, metavar='PNG',
        help='draw moment arm and length against angle, thick against thin, instead',
    )
    sp.set_defaults(func=cmd_sweep)
    vp = sub.add_parser('validate', help='thesis numbers next to ours')
    vp.add_argument('--json', action='store_true')
    vp.set_defaults(func=cmd_validate)
    bp = sub.add_parser('bench', help='speed figures (prints a table; --json for machines)')
    bp.add_argument('--json', action='store_true')
    bp.add_argument(
        '--smoke', action='store_true', help='a short run that only checks the benchmark runs'
    )
    bp.add_argument(
        '--node-seconds', type=float, default=15.0,
        help='length of the single node runs (Rerun off, direct DDS) [s]',
    )
    bp.add_argument(
        '--pair-seconds', type=float, default=15.0,
        help='length of each run of the interleaved relay/node comparison [s]',
    )
    bp.add_argument(
        '--pair-rounds', type=int, default=2,
        help='rounds (relay, node) of the interleaved comparison',
    )
    bp.add_argument(
        '--pair-only', action='store_true',
        help='run only the freeze probe and the interleaved relay/node comparison',
    )
    bp.add_argument(
        '--memory-minutes', type=float, default=0.0,
        help="also run the node this long (Rerun on) for its and its writer's RSS growth "
        'over the last 5 minutes (0: off)',
    )
    bp.add_argument(
        '--writer-seconds', type=float, default=600.0,
        help='length of the 1 kHz Rerun writer run [s] (0 skips it)',
    )
    bp.add_argument(
        '--writer-only', action='store_true', help='run only the Rerun writer benchmark'
    )
    bp.add_argument(
        '--startup-only', action='store_true',
        help="run only the node's start-up figures (cold cache, after compile, warm)",
    )
    bp.set_defaults(func=lambda a: __import__('thickwrap_ros.bench', fromlist=['main']).main(a))
    pp = sub.add_parser('params', help='the parameter tables of the node and the source')
    pp.set_defaults(func=cmd_params)
    cp = sub.add_parser('chapter4', help='bead chain vs continuous, convergence and figure')
    cp.add_argument('--plot', default=None, help='write the pulsating figure (PNG) here')
    cp.set_defaults(func=lambda a: __import__('thickwrap_ros.chapter4', fromlist=['main']).main(a))
    kp = sub.add_parser('compile', help="compile the solver kernels into numba's cache")
    kp.set_defaults(
        func=lambda a: __import__('thickwrap_ros.compile_kernels', fromlist=['x']).compile_all()
    )
    ip = sub.add_parser('inspect', help='samples per muscle in a Rerun recording (.rrd)')
    ip.add_argument('rrd', help='the recording')
    ip.add_argument('--expect', type=int, default=None, metavar='M',
                    help='exit 1 unless every muscle has at least M OK samples')
    ip.set_defaults(func=cmd_inspect)
    fit_cmd.add_parser(sub)
    osim_target.add_parser(sub)
    from .analysis import add_parser

    add_parser(sub)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, ModelFileError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())

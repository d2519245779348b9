"""
``python -m thickwrap_ros sweep``: a muscle's static poses over a range of humerus angles.

Every angle goes through the muscle's channel (the node's per-sample pipeline), one second
apart at zero joint velocity, with the excitation held at ``--activation`` from the start:
so force and torque are at that steady activation. The columns are the input angle, the
output fields (``solver.fields``), and the pose's arc coordinates; ``--muscle all`` adds
the net joint torque over the muscles (rows ``muscle = sum``). ``--plot`` draws moment arm
and length against angle, thick against thin, instead.
"""

from __future__ import annotations

import csv
import json
import math
import sys

from ..model.presets import load_muscles
from ..model.spec import ConfigError
from ..solver.fields import NUMERIC

#: The pose's own columns (arc coordinates along the strand, the constraint residual).
POSE_FIELDS = ('sigma_a', 'sigma_b', 's_oa', 's_ob', 's_ab', 's_bi', 'residual')
#: The columns of a sweep, in order.
SWEEP_FIELDS = (
    ('theta',) + tuple(f.name for f in NUMERIC if f.name != 'joint_position')
    + ('in_contact',) + POSE_FIELDS + ('status', 'message')
)


def sweep_records(
    muscle, start_deg: float, stop_deg: float, steps: int, activation: float = 0.0
) -> list[dict]:
    """Solve static poses through the muscle's channel; one dict of SWEEP_FIELDS per angle."""
    ch = muscle.channel()
    ch.activation.a = activation
    out = []
    for k in range(steps):
        th = math.radians(start_deg + (stop_deg - start_deg) * k / max(steps - 1, 1))
        r = ch.step(float(k), th, 0.0, activation)
        rec = {'theta': th, 'status': r.status.name, 'message': r.message}
        if r.ok:
            p = r.pose
            rec.update({f.name: getattr(r, f.reading) for f in NUMERIC
                        if f.name != 'joint_position'})
            rec['in_contact'] = r.in_contact
            rec.update({name: getattr(p, name) for name in POSE_FIELDS})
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
            rec.update({k: math.fsum(r[k] for r in rows)
                        for k in ('torque', 'force', 'passive_force')})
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
        from .figures import moment_arm_figure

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
    fields = list(SWEEP_FIELDS) if args.muscle != 'all' else ['muscle', *SWEEP_FIELDS]
    w = csv.DictWriter(sys.stdout, fieldnames=fields, restval='')
    w.writeheader()
    for name, rows in recs.items():
        w.writerows([{'muscle': name, **r} for r in rows] if args.muscle == 'all' else rows)
    w.writerows(total)
    return 0 if ok else 3


def add_parser(sub) -> None:
    """Register ``sweep`` on the command line's subparsers."""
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

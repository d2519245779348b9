"""``summary.json`` of ``process``: samples, statuses, ranges and peaks per muscle."""

from __future__ import annotations

import numpy as np

from ..solver.channel import Status


def summary(rec, results, st) -> dict:
    """Count samples and statuses; give ranges, peaks and time in contact per muscle."""
    out = {
        'source': str(rec.source),
        'kind': rec.kind,
        'joint_topic': rec.joint_topic,
        'joint_name': st.joint_name,
        'config': st.config_path,
        'topics': rec.topics,
        'messages_read': rec.messages,
        'samples': len(rec),
        'skipped_without_joint': rec.skipped,
        'zero_stamps_replaced_by_log_time': rec.zero_stamps,
        'damage': rec.damage,
        'duration_s': float(rec.t[-1] - rec.t[0]) if len(rec) else 0.0,
        'units': 'SI: s, m, rad, N, N m',
        'muscles': {},
    }
    for r in results:
        c = r.columns
        ok = c['status'] == Status.OK
        counts = {s.name: int((c['status'] == s).sum()) for s in Status}
        m = {
            'samples': int(len(ok)),
            'status_counts': counts,
            'excitation_topic': rec.excitation_topics.get(r.name, ''),
            'excitation_missing': r.name in rec.excitation_missing,
            'stream_restarts': int(c['restarted'].sum()),
            'compiled_samples': r.compiled,
        }
        if r.name in rec.excitation_missing:
            topic, why = rec.excitation_missing[r.name]
            m['excitation_looked_for'] = topic
            m['excitation_missing_reason'] = f'{why}: zero excitation throughout'
        if ok.any():
            ranges = {}
            for f in (
                'joint_position', 'joint_velocity', 'length', 'length_rate', 'moment_arm',
                'line_of_action_moment_arm', 'strain', 'wrap_angle', 'activation', 'force',
                'passive_force', 'torque', 'normalized_fiber_length',
            ):  # fmt: skip
                v = c[f][ok]
                ranges[f] = [float(v.min()), float(v.max())]
            m['ranges'] = ranges
            t = c['stamp'][ok]
            kf = int(np.argmax(c['force'][ok]))
            kt = int(np.argmax(np.abs(c['torque'][ok])))
            m['peak_force'] = {'value': float(c['force'][ok][kf]), 'stamp': float(t[kf])}
            m['peak_torque'] = {'value': float(c['torque'][ok][kt]), 'stamp': float(t[kt])}
            # time in contact: the intervals that start at an OK sample in contact
            dt = np.diff(c['stamp'])
            start = (ok & c['in_contact'])[:-1] & (dt > 0)
            m['time_in_contact_s'] = float(dt[start].sum())
            m['contact_fraction_of_ok'] = float(c['in_contact'][ok].mean())
        out['muscles'][r.name] = m
    return out

"""
The channel against its golden outputs (``test/data/golden``, see its README).

A sweep through the channel for both presets, up the joint's range across lift-off and
back across touchdown: every number within 1e-12 of the column's largest value, the status
exact.
"""

import dataclasses

import numpy as np
import pytest

from support import Golden
from thickwrap_ros.solver import jit
from thickwrap_ros.solver.channel import Reading

NUMERIC = [f.name for f in dataclasses.fields(Reading) if f.type in ('float', float)]

pytestmark = pytest.mark.skipif(
    not jit.JIT, reason='recorded on the compiled fast integration (numba); the scipy '
    'reference path and the lean one differ from it by up to 1e-11 of a moment arm')


@pytest.mark.parametrize('preset, muscle', Golden.cases())
def test_channel_sweep_matches_the_golden_outputs(preset, muscle):
    want = Golden.load('sweep', preset, muscle)
    ch = Golden.presets()[preset][1].muscle(muscle).channel('fast')
    n = len(want['input_t'])
    names = NUMERIC + list(Golden.EXACT) + ['s_oa', 'sigma_a', 'sigma_b', 's_ob']
    got = {k: np.zeros(n) for k in names}
    for k in range(n):
        r = ch.step(want['input_t'][k], want['input_theta'][k], want['input_velocity'][k],
                    want['input_excitation'][k])
        for f in NUMERIC:
            got[f][k] = getattr(r, f)
        got['status'][k], got['in_contact'][k], got['restarted'][k] = (
            int(r.status), r.in_contact, r.restarted)
        if r.sample is not None:
            p = r.sample.pose
            got['s_oa'][k], got['sigma_a'][k] = p.s_oa, p.sigma_a
            got['sigma_b'][k], got['s_ob'][k] = p.sigma_b, p.s_ob
    assert set(np.unique(want['in_contact'])) == {0.0, 1.0} or muscle == 'supraspinatus'
    Golden.assert_matches(got, want, list(got))

"""
``process`` against its golden outputs (``test/data/golden``, see its README).

A 60 s trajectory of both presets, across lift-off and touchdown, with bad input, a
repeated stamp and a stream restart, through the compiled loop and through the channel
alone: every number within 1e-12 of the column's largest value, the status exact.
"""

import dataclasses
import math

import numpy as np
import pytest

from support import Golden
from thickwrap_ros.offline import process as analysis


@pytest.mark.parametrize('batch', [None, False], ids=['compiled', 'channel'])
@pytest.mark.parametrize('preset, muscle', Golden.cases())
def test_process_matches_the_golden_outputs(preset, muscle, batch):
    want = Golden.load('process', preset, muscle)
    path, mf = Golden.presets()[preset]
    # recorded on the fast integration; the lean one meets the reference in test_lean
    st = dataclasses.replace(analysis.settings(path), muscles=mf.muscles, integrator='fast')
    arrays = {k[len('given_'):]: want[k] for k in want.files if k.startswith('given_')}
    _, _, results = analysis.analyse(arrays, st, batch=batch)
    got = next(r for r in results if r.name == muscle).columns
    names = [k for k in want.files
             if not k.startswith('given_') and k not in ('compiled', 'status_message')]
    Golden.assert_matches(got, want, names)
    assert [str(x) for x in got['status_message']] == list(want['status_message'])
    assert math.isfinite(float(np.sum(got['length'])))

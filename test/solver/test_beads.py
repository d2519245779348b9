"""The bead chain with free ends (Chapter 4 slider-crank) against the continuous method."""

import numpy as np
import pytest

from thickwrap_ros.tools import chapter4 as c4


@pytest.fixture(scope='module', params=list(c4.PROFILES))
def case(request):
    m = c4.model(request.param)
    ang = c4.crank_angles(40)
    xc, _, poses = c4.continuous(m, ang)
    return m, ang, xc, poses


def test_convergence_is_monotone(case):
    m, ang, xc, poses = case
    errs = []
    for n in (9, 17, 33, 65):
        xb, _ = c4.bead_chain(m, n, ang, poses[0])
        assert xb[0] == pytest.approx(xc[0], abs=1e-10)  # same start by construction
        errs.append(np.max(np.abs(xb - xc)))
    assert all(e1 < e0 for e0, e1 in zip(errs, errs[1:]))
    assert errs[-1] < 1e-3


def test_contact_changes_happen_where_the_indicators_cross_zero(case):
    m, ang, xc, poses = case
    xb, ch = c4.bead_chain(m, 33, ang[:1], poses[0])
    seen = 0
    for p in ang[1:]:
        before = list(ch.events)
        ch.move(c4.DRIVE.evaluate(float(p), 0.0).o)
        seen += len(ch.events) - len(before)
        # after bookkeeping: every free bead clears the surface, the end contact beads are pressed
        for k in list(range(0, ch.ia)) + list(range(ch.ib + 1, ch.n)):
            assert ch.free_gap(k) >= -1e-12
        if ch.ib > ch.ia:
            assert ch.contact_press(ch.ia) >= 0 and ch.contact_press(ch.ib) >= 0
    assert seen > 0  # the run does change contacts
    kinds = {e[0] for e in ch.events}
    assert 'liftoff' in kinds


def test_figure_command(tmp_path):
    pytest.importorskip('matplotlib', reason='the figure needs matplotlib')
    path = tmp_path / 'chapter4.png'
    c4.plot(str(path))
    assert path.stat().st_size > 10_000

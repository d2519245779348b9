"""The input ledger: samples lost from the gaps between stamps, against counts made here."""

import random

from thickwrap_ros.model.input_counts import GAP_FACTOR, InputCounts, StampGaps


def _feed(stamps):
    g = StampGaps()
    return g, [g.add(t) for t in stamps]


def test_a_regular_stream_loses_nothing():
    g, missing = _feed([100.0 + 1e-3 * k for k in range(5000)])
    assert sum(missing) == g.lost == g.gaps == 0


def test_a_gap_of_200_samples_counts_200():
    kept = [k for k in range(1000) if not 400 <= k < 600]
    g, missing = _feed([100.0 + 1e-3 * k for k in kept])
    assert g.lost == 200 and g.gaps == 1 and g.longest == 200
    assert missing[kept.index(600)] == 200


def test_random_losses_are_counted_exactly_despite_jitter():
    rng = random.Random(3)
    sent = range(20_000)
    kept = [k for k in sent if k < 20 or k == sent[-1] or rng.random() > 0.15]
    # stamps jittered by up to 10 % of the interval: no gap is seen where there is none
    stamps = [1.0 + 1e-3 * k + rng.uniform(-1e-4, 1e-4) for k in kept]
    g, _ = _feed(stamps)
    assert len(kept) + g.lost == len(sent)


def test_an_interval_just_under_the_factor_is_no_gap():
    base = [1e-3 * k for k in range(50)]
    g, _ = _feed(base + [base[-1] + 0.99 * GAP_FACTOR * 1e-3])
    assert g.lost == 0


def test_a_restart_starts_a_fresh_median():
    fast = [10.0 + 1e-4 * k for k in range(100)]  # 10 kHz, then back in time at 100 Hz
    slow = [1.0 + 1e-2 * k for k in range(100)]
    g, _ = _feed(fast + slow)
    assert g.lost == 0


def test_the_ledger_names_every_counter():
    c = InputCounts('/joint_states', received=7, answered=4, skipped=2, refused=1)
    assert dict(c.items())['received'] == c.answered + c.skipped + c.refused
    assert '/joint_states: received 7 JointState messages: answered 4' in c.summary('j')

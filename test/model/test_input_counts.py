"""The input ledger: samples lost from the gaps between stamps, against counts made here."""

import random

from thickwrap_ros.model.input_counts import GAP_FACTOR, InputCounts, RATE_CHANGE_RUN, StampGaps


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


def test_dense_losses_do_not_hide_in_the_median():
    # more than half of the samples lost, in a stream that keeps every third for a while:
    # the intervals that arrive are mostly gaps, which must not become the median
    rng = random.Random(5)
    sent = range(30_000)
    kept = [k for k in sent if k < 200 or k == sent[-1]
            or (k % 3 == 0 if 5000 <= k < 6000 else rng.random() > 0.6)]
    g, _ = _feed([1.0 + 1e-3 * k for k in kept])
    assert len(kept) + g.lost == len(sent)


def test_a_new_rate_is_learned_and_its_first_intervals_are_not_losses():
    fast = [1.0 + 1e-3 * k for k in range(500)]  # 1 kHz, then 250 Hz on
    slow = [fast[-1] + 4e-3 * (k + 1) for k in range(500)]
    late = [slow[-1] + 4e-3 * k for k in (2, 3, 4, 10)]  # then one lost, and five
    g, missing = _feed(fast + slow + late)
    assert g.lost == 1 + 5 and g.gaps == 2, (g.lost, g.gaps)
    timed = StampGaps()  # arriving as stamped: the same
    for t in fast + slow + late:
        timed.add(t, arrival=t - 0.5)
    assert (timed.lost, timed.gaps) == (g.lost, g.gaps)
    assert sum(missing[:500 + RATE_CHANGE_RUN - 1]) > 0  # counted until the run was seen


def test_a_regular_loss_read_from_a_backlog_is_no_rate_change():
    # a queue that overflows while its reader keeps a steady pace keeps every third sample:
    # gaps of one size, but taken within microseconds of each other, not at 3 ms apart
    kept = list(range(300)) + list(range(300, 3000, 3)) + list(range(3000, 3300))
    g = StampGaps()
    for j, k in enumerate(kept):
        g.add(1.0 + 1e-3 * k, arrival=(1e-3 * k if k < 300 else 0.3 + 1e-5 * j))
    assert len(kept) + g.lost == 3300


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

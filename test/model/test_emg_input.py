"""
EMG messages to each muscle's excitation and activation (``model.emg_input``), no ROS.

The reference is the solver's chain over the whole record in one call
(``emg.process_offline``, causal), looked up at sample indices computed here in integers.
"""

import math

import numpy as np
import pytest

from thickwrap_ros.model.emg_input import EMGInput
from thickwrap_ros.model.model_file import EMGMap
from thickwrap_ros.solver import emg

RATE = 2000.0
PERIOD_NS = 500_000  # one sample at RATE
EPOCH_NS = 1_700_000_000_250_000_000  # times are whole nanoseconds, at the epoch's size


class Muscle:

    def __init__(self, name, **keys):
        self.name = name
        self.emg = EMGMap(**keys)


def record(n=6000, channels=2, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    env = 0.5 + 0.5 * np.sin(2 * np.pi * 0.7 * t)[:, None] * np.array([1.0, -1.0])[:channels]
    return 2e-5 + 1e-4 * env * rng.standard_normal((n, channels))


def muscles():
    return [Muscle('a', activation_model='lloyd_besier', emg_channel='EMG1',
                   emg_calibration_s=0.5),
            Muscle('b', emg_channel='EMG2', emg_mvc=5e-5, emg_delay=0.02),
            Muscle('c')]  # driven by its excitation topic: no chain


def feed(inp, x, t0, sizes, names=('EMG1', 'EMG2')):
    events, i, k = [], 0, 0
    while i < len(x):
        n = sizes[k % len(sizes)]
        events += inp.add(t0 + i * PERIOD_NS, RATE, i, names, x[i:i + n].ravel())
        i += n
        k += 1
    return events


@pytest.mark.parametrize('sizes', [[1], [7], [20], [1000], [3, 20, 1, 64]])
def test_message_boundaries_are_invisible_and_the_lookup_is_the_chains_at_its_stamp(sizes):
    x = record()
    t0 = EPOCH_NS
    inp = EMGInput(muscles())
    assert set(inp.muscles) == {'a', 'b'}
    assert feed(inp, x, t0, sizes) == []
    ms = {m.name: m for m in muscles()}
    for name, j in (('a', 0), ('b', 1)):
        s = ms[name].emg.settings(RATE)
        ref = emg.process_offline(x[:, j], s, zero_lag=False)
        d = s.delay_samples
        delayed = np.concatenate((np.zeros(d), ref.excitation))[:len(x)]
        # a JointState every 1 ms, stamped on every second EMG sample, and 0.3 sample
        # periods later (still the same sample), within the last KEEP_NS of the record
        for k in range(1000, len(x) // 2):
            for late in (0, 150_000):
                e, a = inp.at(name, t0 + 2 * k * PERIOD_NS + late)
                assert a == ref.activation[2 * k] and e == delayed[2 * k], (name, k)


def test_before_the_first_sample_and_beyond_the_last():
    x = record(400)
    inp = EMGInput(muscles())
    assert inp.at('a', EPOCH_NS) == (0.0, 0.0)
    feed(inp, x, EPOCH_NS, [20])
    assert inp.at('a', EPOCH_NS - 1) == (0.0, 0.0)
    last = inp.muscles['a'].blocks[-1]
    late = EPOCH_NS + 10**9
    assert inp.at('a', late) == (last.excitation[-1], last.activation[-1])  # late EMG: held


def test_a_gap_restarts_the_filters_with_a_warning():
    x = record(2000)
    inp = EMGInput(muscles())
    feed(inp, x[:1000], 0, [20])
    events = inp.add(1200 * PERIOD_NS, RATE, 1200, ['EMG1', 'EMG2'], x[1000:1020].ravel())
    assert [e.level for e in events] == ['warn', 'warn']
    assert 'EMG sample index jumped by 200 (expected 1000, got 1200): filters restarted' \
        in events[0].text
    chain = inp.muscles['a'].chain
    assert chain.gaps == 1 and inp.muscles['b'].gaps == 1
    # restarted from rest: the block is the chain of a fresh start (normaliser kept)
    fresh = emg.EMGChannels(muscles()[1].emg.settings(RATE), 1)
    out = fresh.process(x[1000:1020, 1:2])
    np.testing.assert_array_equal(inp.muscles['b'].blocks[-1].activation, out.activation[:, 0])


def test_a_rate_change_restarts_and_a_rate_the_settings_cannot_take_is_an_error():
    x = record(400)
    inp = EMGInput(muscles())
    feed(inp, x, 0, [20])
    events = inp.add(10**9, 1000.0, 400, ['EMG1', 'EMG2'], x[:20].ravel())
    assert any('sample rate changed from 2000 to 1000 Hz: chain restarted' in e.text
               for e in events)
    assert inp.muscles['a'].chain.settings.rate_hz == 1000.0
    events = inp.add(2 * 10**9, 50.0, 420, ['EMG1', 'EMG2'], x[:20].ravel())
    assert [e.level for e in events] == ['error', 'error']
    assert 'EMG at 50 Hz cannot be filtered: emg_high_pass_hz = 30 Hz is at or above' \
        in events[0].text
    before = inp.at('a', 15 * 10**8)
    assert inp.add(201 * 10**7, 50.0, 421, ['EMG1', 'EMG2'], x[:20].ravel()) == []  # once
    assert inp.at('a', 3 * 10**9) == before  # nothing reached the muscle


def test_non_finite_samples_are_dropped_counted_and_never_reach_a_muscle():
    x = record(1000)
    x[500, 0] = math.nan
    x[501, 0] = math.inf
    inp = EMGInput(muscles())
    events = feed(inp, x, 0, [20])
    assert [e.text for e in events] == ['a: 2 non-finite EMG samples dropped (2 so far)']
    for b in inp.muscles['a'].blocks:
        assert np.all(np.isfinite(b.activation)) and np.all(np.isfinite(b.excitation))
    assert inp.muscles['a'].dropped == 2 and inp.muscles['b'].dropped == 0


def test_a_missing_channel_is_named_once_and_bad_messages_are_refused():
    inp = EMGInput(muscles())
    x = record(40, channels=1)
    events = inp.add(0, RATE, 0, ['EMG1'], x[:20].ravel())
    assert [e.text for e in events] == [
        "b: EMG channel 'EMG2' is not in the EMG messages (channels: EMG1); its activation "
        'stays where it is']
    assert inp.add(20 * PERIOD_NS, RATE, 20, ['EMG1'], x[20:].ravel()) == []
    bad = [(0, math.nan, 0, ['EMG1'], [0.0]), (0, -RATE, 0, ['EMG1'], [0.0]),
           (0, RATE, 0, ['EMG1', 'EMG2'], [0.0] * 3)]
    said = [inp.add(*args) for args in bad]
    assert [[(e.level, e.text) for e in s] for s in said] == [
        [('error', 'EMG message refused: sample_rate = nan Hz (1 refused so far)')], [], []]
    for _ in range(6):
        assert inp.add(*bad[1]) == []
    (ev,) = inp.add(*bad[2])  # repeats are said the 1st, 10th, 100th, ... time
    assert ev.text == ('EMG message refused: 3 samples do not fill rows of 2 channels (10 '
                       'refused so far)')
    assert inp.refused == 10


def test_the_joint_state_convention_indexes_samples_by_their_stamp():
    x = record(600)
    inp, ref = EMGInput(muscles()), EMGInput(muscles())
    t0 = EPOCH_NS
    for i in range(len(x)):
        if i == 300:
            continue  # a lost message: a jump of one sample
        events = inp.add_joint_state(t0 + i * PERIOD_NS, RATE, ['EMG2', 'EMG1'],
                                     [x[i, 1], x[i, 0]])
        assert len(events) == (2 if i == 301 else 0)
    feed(ref, x[:300], t0, [300])
    assert ref.add(t0 + 301 * PERIOD_NS, RATE, 301, ['EMG1', 'EMG2'], x[301:].ravel())
    for k in range(0, 600, 7):
        if k != 300:
            for m in ('a', 'b'):
                assert inp.at(m, t0 + k * PERIOD_NS) == ref.at(m, t0 + k * PERIOD_NS)
    assert inp.muscles['a'].gaps == 1
    (ev,) = inp.add_joint_state(t0, RATE, ['EMG1'], [])
    assert ev.level == 'error' and '1 names but 0 positions' in ev.text

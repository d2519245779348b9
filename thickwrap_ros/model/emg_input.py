"""
EMG messages in, each EMG-driven muscle's excitation and activation at a sample time out.

The node, ``emg_envelope`` and ``process`` read EMG through this module (no ROS import): a
message is a block of samples of several channels, stamped at its first sample, with the
sample rate and the index of its first sample (``thickwrap_msgs/EMG``), or one sample of
CEINMS-RT's ``sensor_msgs/JointState`` convention (channel names in ``name``, values in
``position``), whose rate is a setting and whose index follows from its stamp.

Each muscle that maps a channel (``emg_channel``) runs its own chain (``solver.emg``, at
the stream's rate, with its muscle's settings). The chain's output at sample i is taken to
hold from that sample's time t0 + i / rate to the next one's: ``at(muscle, t)`` returns the
excitation e(t - d) (delayed by the muscle's electromechanical delay d, in whole samples)
and the activation a(t) of the latest sample at or before t (within ``TIME_TOLERANCE``
samples), or of the newest sample when t lies beyond it (the EMG is late); before the first
sample both are 0 (rest).

Bad input is said in ``Event``s, and nothing reaches a muscle that should not (what may
repeat with every message, dropped samples and refused messages, is said the 1st, 10th,
100th, ... time, ``said``):

- a jump in the first-sample index restarts that muscle's filters (a warning);
- a changed sample rate restarts the chain; a rate the muscle's settings cannot work at
  (a cut-off at or above 0.45 x the rate) is an error, and the muscle gets no EMG until
  the rate changes;
- NaN or infinite samples are dropped by the chain, counted, and never reach a muscle;
- a channel missing from the messages is named once;
- a message whose samples do not fill its rows, or with a bad rate, is refused.

Times are whole nanoseconds (the stamps'), so that a lookup is exact at any epoch.
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np

#: A sample time counts as at or before t when it is within this many samples after it.
TIME_TOLERANCE = 1e-3
#: Nanoseconds of outputs each muscle keeps at least for lookups by time (at most twice that).
KEEP_NS = 2_000_000_000


def said(count: int) -> bool:
    """Tell whether the count-th repeat of an event is said: 1, 10, 100, ..."""
    return count >= 1 and 10 ** round(math.log10(count)) == count


class Event(NamedTuple):
    """Something to tell the user: level 'info', 'warn' or 'error', and the text."""

    level: str
    text: str


class Block(NamedTuple):
    """A message's outputs for one muscle (rows: the message's samples)."""

    t0: int  # time of row 0 [ns]
    rate: float  # [Hz]
    excitation: np.ndarray  # e(t - d) per row
    activation: np.ndarray  # a per row
    raw: np.ndarray  # the raw samples of the muscle's channel
    envelope: np.ndarray


def block_times(b: Block) -> np.ndarray:
    """Return the times [s] of a block's rows (the review's timeline)."""
    return b.t0 * 1e-9 + np.arange(len(b.activation)) / b.rate


class MuscleEMG:
    """One muscle's chain and its recent outputs (``EMGInput``)."""

    def __init__(self, name: str, emg_map):
        self.name = name
        self.map = emg_map
        self.channel = emg_map.emg_channel
        self.chain = None  # solver.emg.EMGChannels, at the stream's rate
        self.rate: float | None = None
        self.bad_rate: float | None = None  # a rate the settings cannot work at
        self.blocks: list = []  # _Block, by time
        self._t0s: list = []  # their t0
        self._line = np.zeros(0)  # the excitations not yet delayed out
        self.missing_said = False
        self.dropped = 0
        self.drop_events = 0  # chunks with dropped samples
        self.gaps = 0
        self.samples = 0

    def _start(self, rate: float) -> list:
        """(Re)build the chain at ``rate``; return the events."""
        from ..solver import emg  # scipy.signal: imported only for an EMG-driven muscle

        if self.bad_rate == rate:
            return []
        try:
            settings = self.map.settings(rate)
        except ValueError as exc:
            self.chain, self.rate, self.bad_rate = None, None, rate
            return [Event('error', f'{self.name}: EMG at {rate:g} Hz cannot be filtered: '
                                   f'{exc}; the muscle gets no EMG')]
        events = []
        if self.rate is not None:
            events.append(Event('warn', f'{self.name}: EMG sample rate changed from '
                                        f'{self.rate:g} to {rate:g} Hz: chain restarted'))
        self.chain = emg.EMGChannels(settings, 1)
        self.rate, self.bad_rate = rate, None
        self._line = np.zeros(settings.delay_samples)
        return events

    def add(self, t0: int, rate: float, first_index: int, x: np.ndarray) -> list:
        """Run a block (rows,) of the muscle's channel, row 0 at t0 [ns]; return events."""
        events = []
        if rate != self.rate:
            events += self._start(rate)
        if self.chain is None:
            return events
        jump = self.chain.at_index(first_index)
        if jump:
            self.gaps += 1
            self._line[:] = 0.0
            events.append(Event('warn', f'{self.name}: EMG sample index jumped by {jump} '
                                        f'(expected {first_index - jump}, got {first_index}): '
                                        'filters restarted'))
        out = self.chain.process(x.reshape(-1, 1))
        d = int(out.dropped[0])
        if d:
            self.dropped += d
            self.drop_events += 1
            if said(self.drop_events):
                events.append(Event('warn', f'{self.name}: {d} non-finite EMG samples dropped '
                                            f'({self.dropped} so far)'))
        e = out.excitation[:, 0]
        full = np.concatenate((self._line, e))
        self._line = full[len(e):]
        self.samples += len(e)
        if self._t0s and t0 < self._t0s[-1]:  # time went back: forget the old blocks
            self.blocks, self._t0s = [], []
        self.blocks.append(Block(t0, rate, full[:len(e)], out.activation[:, 0], x.copy(),
                                 out.envelope[:, 0]))
        self._t0s.append(t0)
        if self._t0s[0] < t0 - 2 * KEEP_NS:
            cut = bisect.bisect_left(self._t0s, t0 - KEEP_NS)
            del self.blocks[:cut], self._t0s[:cut]
        return events

    def newest(self) -> tuple[float, float]:
        """Return (e(t - d), a(t)) of the newest sample; (0, 0) before the first one."""
        if not self.blocks:
            return 0.0, 0.0
        b = self.blocks[-1]
        return float(b.excitation[-1]), float(b.activation[-1])

    def at(self, t: int) -> tuple[float, float]:
        """Return (e(t - d), a(t)) of the latest sample at or before t [ns] (module docstring)."""
        k = bisect.bisect_right(self._t0s, t) - 1
        if k < 0:
            return 0.0, 0.0
        b = self.blocks[k]
        i = math.floor((t - b.t0) * 1e-9 * b.rate + TIME_TOLERANCE)
        i = min(i, len(b.activation) - 1)
        return float(b.excitation[i]), float(b.activation[i])


class EMGInput:
    """The EMG of every muscle that maps a channel (see the module docstring)."""

    def __init__(self, muscles):
        self.muscles = {m.name: MuscleEMG(m.name, m.emg) for m in muscles if m.emg.mapped}
        self._first = None  # JointState convention: the stream's first stamp [ns] and rate
        self.refused = 0

    def add(self, t0: int, rate: float, first_index: int, names, samples) -> list:
        """
        Take one block of samples; return the events.

        Row 0 is at ``t0`` [ns]; ``rate`` [Hz], ``first_index``, the channel names and the
        samples row-major (rows x channels), as in thickwrap_msgs/EMG.
        """
        names = list(names)
        x = np.asarray(samples, dtype=float)
        if not (math.isfinite(rate) and rate > 0.0):
            return self._refuse(f'sample_rate = {rate} Hz')
        if not names or x.size % len(names):
            return self._refuse(f'{x.size} samples do not fill rows of {len(names)} channels')
        x = x.reshape(-1, len(names))
        events = []
        for mu in self.muscles.values():
            try:
                j = names.index(mu.channel)
            except ValueError:
                if not mu.missing_said:
                    mu.missing_said = True
                    events.append(Event('warn', f'{mu.name}: EMG channel {mu.channel!r} is not '
                                                f'in the EMG messages (channels: '
                                                f'{", ".join(names)}); its activation stays '
                                                'where it is'))
                continue
            events += mu.add(t0, rate, first_index, np.ascontiguousarray(x[:, j]))
        return events

    def add_joint_state(self, t: int, rate: float, names, positions) -> list:
        """
        Take one sample of CEINMS-RT's JointState convention at ``t`` [ns], ``rate`` [Hz].

        The sample's index is its time since the stream's first sample, in samples (rounded),
        so that a lost message shows as a jump; a stamp that goes back starts the count anew.
        """
        if len(positions) != len(names):
            return self._refuse(f'{len(names)} names but {len(positions)} positions')
        if self._first is None or t < self._first[0] or rate != self._first[1]:
            self._first = (t, rate)
        index = round((t - self._first[0]) * 1e-9 * rate)
        return self.add(t, rate, index, names, positions)

    def take(self, t0: int, rate: float, first_index, names, samples) -> list:
        """Take a message as ``add`` does, or as ``add_joint_state`` when first_index is None."""
        if first_index is None:
            return self.add_joint_state(t0, rate, names, samples)
        return self.add(t0, rate, first_index, names, samples)

    def new_blocks(self, since: dict) -> list:
        """Return (muscle, block) of every muscle whose sample count grew past ``since``."""
        return [(m, mu.blocks[-1]) for m, mu in self.muscles.items()
                if mu.samples > since.get(m, 0)]

    def counts(self) -> dict:
        """Return each muscle's samples so far (for ``new_blocks``)."""
        return {m: mu.samples for m, mu in self.muscles.items()}

    def _refuse(self, why: str) -> list:
        self.refused += 1
        if not said(self.refused):
            return []
        return [Event('error', f'EMG message refused: {why} ({self.refused} refused so far)')]

    def at(self, muscle: str, t: int) -> tuple[float, float]:
        """Return the muscle's (e(t - d), a(t)) at t [ns]; (0, 0) before its EMG."""
        return self.muscles[muscle].at(t)


def replay(inp: EMGInput, messages, stamps_ns) -> tuple[dict, list, dict]:
    """
    Run a recording's EMG messages against its stamps [ns], as the node takes them.

    Return each EMG-driven muscle's (e, a) arrays at the stamps, the events, and each
    muscle's blocks of chain outputs (``Block``, in order, for the review).

    ``messages``: (stamp ns, rate, first index, names, samples) in stamp order, a first
    index None for the JointState convention (one sample each). A message is taken once the
    samples reach its stamp, as the node takes it before the samples it covers, so each
    stamp sees the chain's output at its own time (``EMGInput.at``).
    """
    n = len(stamps_ns)
    out = {m: (np.zeros(n), np.zeros(n)) for m in inp.muscles}
    blocks = {m: [] for m in inp.muscles}
    events, k = [], 0
    for i, t in enumerate(np.asarray(stamps_ns, dtype=np.int64).tolist()):
        while k < len(messages) and messages[k][0] <= t:
            seen = inp.counts()
            events += inp.take(*messages[k])
            k += 1
            for m, b in inp.new_blocks(seen):
                blocks[m].append(b)
        for m, (e, a) in out.items():
            e[i], a[i] = inp.at(m, t)
    return out, events, blocks

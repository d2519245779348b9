"""
What became of every message of an input stream: received, answered, skipped, refused, lost.

``InputCounts`` is the node's ledger of one JointState topic. Of the messages taken from
the subscription (``received``), each is exactly one of

- ``answered``: it names the joint and was solved (a MuscleState per muscle, whatever its
  status but BAD_INPUT);
- ``skipped``: it does not name the joint (another driver's message on the topic);
- ``refused``: it names the joint but its input is unusable (BAD_INPUT: arrays that do not
  match, a position that is not finite, a speed past ``max_joint_velocity``);
- ``dropped_stale``: it names the joint but waited in the queue longer than
  ``max_sample_age`` (the node was behind), and was dropped unanswered;

so ``received == answered + skipped + refused + dropped_stale``. Messages that never
arrived are counted by :class:`StampGaps` from the stamps of those that did (``lost``,
``gaps``, ``longest``):
an interval longer than ``GAP_FACTOR`` times the stream's running median interval is a gap
of ``round(interval / median) - 1`` samples. The median is taken over the intervals that
are not gaps, so that dense losses (every other sample, say) do not raise it to their own
interval and hide themselves. A stream that changes its rate shows as a run of gaps of one
size: ``RATE_CHANGE_RUN`` of them in a row that agree within 10 %, and that also arrived
over at least half their stamps' span (a sensor at a new rate, not a backlog read at once
or a queue that overflowed in a regular pattern), are taken as the new interval, and their
counts are taken back. A stream that goes back in time (a restart)
starts a fresh median. Pure Python, no ROS.
"""

from __future__ import annotations

import collections
import dataclasses
import statistics

#: An interval past this many running-median intervals is a gap.
GAP_FACTOR = 1.5
#: The running median is over this many of the latest intervals ...
MEDIAN_WINDOW = 101
#: ... and counts gaps once it has this many.
MEDIAN_MIN_INTERVALS = 10
#: The median is recomputed every this many samples (a rate that changes moves it soon).
MEDIAN_EVERY = 50
#: This many gaps in a row, all within 10 % of each other, that arrived over at least
#: RATE_CHANGE_ARRIVAL of their stamps' span, are a stream at a new rate.
RATE_CHANGE_RUN = 100
RATE_CHANGE_ARRIVAL = 0.5


class StampGaps:
    """Samples missing from a stream, from the gaps between the stamps that came."""

    def __init__(self):
        self._last = None
        self._intervals: collections.deque = collections.deque(maxlen=MEDIAN_WINDOW)
        self._since = 0
        self._run: list = []  # the latest gaps in a row: (interval, missing, arrival)
        self.median = None  # the running median interval [s], once there are enough
        self.lost = 0
        self.gaps = 0
        self.longest = 0  # samples in the longest gap

    def add(self, t: float, arrival: float | None = None) -> int:
        """
        Take the next stamp ``t`` [s]; return the number of samples missing before it.

        ``arrival``: when it arrived [s, any clock]; None where unknown (a rate change is
        then told by the stamps alone).
        """
        last, self._last = self._last, t
        if last is None:
            return 0
        dt = t - last
        if dt < 0.0:  # a restart: the old intervals say nothing of the new stream
            self._restart([])
            return 0
        if dt == 0.0:
            return 0
        med = self.median
        if med is not None and dt > GAP_FACTOR * med:
            missing = max(1, round(dt / med) - 1)
            self.lost += missing
            self.gaps += 1
            self.longest = max(self.longest, missing)
            self._run.append((dt, missing, arrival))
            run = [d for d, _, _ in self._run]
            if (len(run) >= RATE_CHANGE_RUN and max(run) <= 1.1 * min(run)
                    and self._arrived_as_stamped(sum(run))):
                # a new rate, not losses: take the run's counts back, learn its interval
                self.lost -= sum(m for _, m, _ in self._run)
                self.gaps -= len(self._run)
                self._restart(run)
                return 0
            return missing
        self._run.clear()
        self._intervals.append(dt)
        self._since += 1
        due = med is None or self._since >= MEDIAN_EVERY
        if due and len(self._intervals) >= MEDIAN_MIN_INTERVALS:
            self.median = statistics.median(self._intervals)
            self._since = 0
        return 0

    def _arrived_as_stamped(self, span: float) -> bool:
        """Tell whether the run arrived over at least RATE_CHANGE_ARRIVAL of its stamps' span."""
        first, last = self._run[0][2], self._run[-1][2]
        if first is None or last is None:
            return True
        # the run's first interval ended at its first arrival: its span is one interval less
        return last - first >= RATE_CHANGE_ARRIVAL * (span - self._run[0][0])

    def _restart(self, intervals: list) -> None:
        """Forget the median; start again from ``intervals``."""
        self._intervals.clear()
        self._intervals.extend(intervals)
        self._run.clear()
        self._since = 0
        self.median = statistics.median(intervals) if intervals else None


@dataclasses.dataclass
class InputCounts:
    """The ledger of one input topic (see the module docstring)."""

    topic: str
    received: int = 0
    answered: int = 0
    skipped: int = 0
    refused: int = 0
    dropped_stale: int = 0
    middleware_lost: int = 0  # the subscription's message-lost event's count
    gaps: StampGaps = dataclasses.field(default_factory=StampGaps)

    @property
    def lost(self) -> int:
        return self.gaps.lost

    def items(self) -> list[tuple[str, int]]:
        """Return (key, count) of every counter, in a fixed order (diagnostics, recording)."""
        return [
            ('received', self.received),
            ('answered', self.answered),
            ('skipped', self.skipped),
            ('refused', self.refused),
            ('dropped_stale', self.dropped_stale),
            ('lost', self.gaps.lost),
            ('lost_gaps', self.gaps.gaps),
            ('longest_gap', self.gaps.longest),
            ('middleware_lost', self.middleware_lost),
        ]

    def summary(self, joint: str) -> str:
        """Say it in one line: what came, what was answered, skipped, refused and lost."""
        g = self.gaps
        return (
            f'{self.topic}: received {self.received} JointState messages: answered '
            f'{self.answered}, skipped {self.skipped} (without {joint!r}), refused '
            f'{self.refused} (bad input), dropped {self.dropped_stale} (stale); lost {g.lost} '
            f'(in {g.gaps} stamp gaps, the longest '
            f'{g.longest}; the middleware reported {self.middleware_lost})'
        )


@dataclasses.dataclass
class ExcitationCounts:
    """
    The ledger of one muscle's excitation topic (``std_msgs/Float64``).

    Of the messages received, each is ``applied`` (the muscle's excitation from then on),
    ``ignored`` (the muscle is driven by EMG) or ``refused`` (not finite). A Float64
    carries no stamp, so messages lost on the way cannot be counted.
    """

    topic: str
    received: int = 0
    applied: int = 0
    ignored: int = 0
    refused: int = 0

    def items(self) -> list[tuple[str, int]]:
        """Return (key, count) of every counter, in a fixed order (diagnostics, recording)."""
        return [('received', self.received), ('applied', self.applied),
                ('ignored', self.ignored), ('refused', self.refused)]

    def summary(self) -> str:
        """Say it in one line."""
        return (
            f'{self.topic}: received {self.received} Float64 messages: applied {self.applied}, '
            f'ignored {self.ignored} (EMG-driven muscle), refused {self.refused} (not finite); '
            'losses not counted (a Float64 has no stamp)'
        )

"""
Replaying a joint-angle CSV by its time column (no ROS): the parser and the scheduler.

Format:

- ``#`` comment lines and blank lines are allowed anywhere;
- the first other line is the header (required), columns matched by name, in any order:
  ``time`` [s] and ``position`` [rad] required, ``velocity`` [rad/s] and ``excitation``
  [0..1] optional;
- every row has one number per column; times strictly increase.

A file that cannot be replayed exactly is refused with :class:`CsvError`, naming the line and
the reason: no header (the first line is numbers), an unknown or repeated column (for example
``angle``: it would otherwise be misread), a missing ``time`` or ``position``, a row with too
many or too few fields, a value that is not a number, NaN or infinity, an excitation outside
[0, 1], equal or decreasing times, fewer than two rows.

:class:`Schedule` places the rows in time. Row i of loop k (k = 0, 1, ...) is due at
``offset = (t_i - t_0) + k * period`` after the start, with ``period = t_last - t_0 +
(t_1 - t_0)``: loop k starts one first-interval after the previous loop's last row, so the
stamps never go back or repeat. ``cycles`` is the number of loops (0 = forever; 2.5 plays
two and a half). The velocity is the file's column when there is one, otherwise the
difference quotient of the positions over the scheduled times (backward, forward for the
very first row), so that it agrees with the stamps the rows are published with.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterator, NamedTuple

import numpy as np

REQUIRED = ('time', 'position')
OPTIONAL = ('velocity', 'excitation')
COLUMNS = REQUIRED + OPTIONAL
#: Names seen in older files, with the column they probably mean.
HINTS = {'angle': 'position', 'theta': 'position', 'activation': 'excitation', 't': 'time'}


class CsvError(ValueError):
    """A CSV that cannot be replayed exactly; the message names the line and the reason."""

    def __init__(self, source: str, line: int | None, reason: str):
        where = f'{source}:{line}' if line is not None else source
        super().__init__(f'{where}: {reason}')
        self.source, self.line, self.reason = source, line, reason


@dataclass(frozen=True)
class Track:
    """The columns of a replay file; ``velocity`` and ``excitation`` are None when absent."""

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray | None
    excitation: np.ndarray | None
    source: str = '<csv>'

    def __len__(self) -> int:
        return len(self.time)


def parse_csv(text: str, source: str = '<csv>') -> Track:
    """Parse and check the text of a replay file; raise :class:`CsvError` on any doubt."""
    header = None
    cols: dict[str, list] = {}
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith('#'):
            continue
        fields = [f.strip() for f in line.split(',')]
        if header is None:
            header = _header(fields, source, number)
            cols = {name: [] for name in header}
            continue
        if len(fields) != len(header):
            raise CsvError(source, number,
                           f'{len(fields)} fields, the header has {len(header)} '
                           f'({", ".join(header)})')
        for name, field in zip(header, fields):
            cols[name].append(_number(field, name, source, number))
        lines.append(number)
    if header is None:
        raise CsvError(source, None, 'no header line (expected e.g. "time,position")')
    if len(lines) < 2:
        raise CsvError(source, None, f'{len(lines)} data row(s); replay needs at least 2')
    t = np.array(cols['time'])
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if len(bad):
        k = int(bad[0]) + 1
        word = 'equals' if steps[k - 1] == 0.0 else 'is before'
        raise CsvError(source, lines[k],
                       f"time {float(t[k])!r} {word} the previous row's {float(t[k - 1])!r}: "
                       'times must strictly increase')
    if 'excitation' in cols:
        e = np.array(cols['excitation'])
        out = np.flatnonzero((e < 0.0) | (e > 1.0))
        if len(out):
            k = int(out[0])
            raise CsvError(source, lines[k], f'excitation {float(e[k])!r} outside [0, 1]')
    return Track(
        t,
        np.array(cols['position']),
        np.array(cols['velocity']) if 'velocity' in cols else None,
        np.array(cols['excitation']) if 'excitation' in cols else None,
        source,
    )


def load_csv(path: str) -> Track:
    """Read and parse a replay file."""
    with open(path, encoding='utf-8') as fh:
        return parse_csv(fh.read(), str(path))


def _header(fields: list, source: str, number: int) -> tuple:
    if all(_is_number(f) for f in fields):
        raise CsvError(source, number,
                       'no header line: the first row is numbers; add one such as '
                       f'"{",".join(COLUMNS[:len(fields)])}"')
    names = [f.lower() for f in fields]
    for k, name in enumerate(names):
        if name not in COLUMNS:
            hint = f' (did you mean {HINTS[name]!r}?)' if name in HINTS else ''
            raise CsvError(source, number,
                           f'unknown column {fields[k]!r}{hint}; the columns are time, '
                           'position (required), velocity, excitation (optional)')
        if name in names[:k]:
            raise CsvError(source, number, f'column {fields[k]!r} appears twice')
    for name in REQUIRED:
        if name not in names:
            raise CsvError(source, number, f'no {name!r} column')
    return tuple(names)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _number(text: str, column: str, source: str, number: int) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CsvError(source, number, f'{column} {text!r} is not a number') from None
    if not math.isfinite(v):
        raise CsvError(source, number, f'{column} is {text!r}; values must be finite')
    return v


class Row(NamedTuple):
    index: int  # running row number over all loops
    loop: int
    offset: float  # [s] after the start of the replay
    position: float  # [rad]
    velocity: float  # [rad/s]
    excitation: float | None  # None when the file has no excitation column


class Schedule:
    """When each row of a :class:`Track` is due, over ``cycles`` loops (0 = forever)."""

    def __init__(self, track: Track, cycles: float = 1.0):
        if isinstance(cycles, bool) or not isinstance(cycles, (int, float)):
            raise ValueError(f'cycles must be a number, got {cycles!r}')
        if not (math.isfinite(cycles) and cycles >= 0.0):
            raise ValueError(f'cycles must be >= 0 (0 = forever), got {cycles!r}')
        if len(track) < 2:
            raise ValueError('a schedule needs at least 2 rows')
        self.track = track
        self.cycles = float(cycles)
        t = track.time
        self.rel = t - t[0]
        self.first_step = float(t[1] - t[0])
        self.period = float(self.rel[-1] + self.first_step)
        n = len(track)
        self.total = None if cycles == 0 else int(round(cycles * n))

    def __len__(self) -> int:
        if self.total is None:
            raise TypeError('an endless schedule (cycles = 0) has no length')
        return self.total

    def offset(self, j: int) -> float:
        """Time [s] after the start at which running row j is due."""
        n = len(self.track)
        loop, i = divmod(j, n)
        return float(self.rel[i] + loop * self.period)

    def row(self, j: int) -> Row | None:
        """Return running row j (over all loops), or None past the end."""
        if j < 0 or (self.total is not None and j >= self.total):
            return None
        tr = self.track
        n = len(tr)
        loop, i = divmod(j, n)
        if tr.velocity is not None:
            v = float(tr.velocity[i])
        elif j == 0:
            v = float((tr.position[1] - tr.position[0]) / self.first_step)
        else:
            ip = (j - 1) % n
            v = float((tr.position[i] - tr.position[ip]) / (self.offset(j) - self.offset(j - 1)))
        e = None if tr.excitation is None else float(tr.excitation[i])
        return Row(j, loop, self.offset(j), float(tr.position[i]), v, e)

    def __iter__(self) -> Iterator[Row]:
        j = 0
        while True:
            r = self.row(j)
            if r is None:
                return
            yield r
            j += 1

"""CSV replay: the format's refusals (line and reason) and the schedule's stamps and velocities."""

import math

import numpy as np
import pytest

from thickwrap_ros.model.replay import CsvError, load_csv, parse_csv, Schedule

GOOD = """# abduction, 4 samples
time,position,velocity,excitation
0.00,0.00,0.0,0.1
0.01,0.02,2.0,0.2
# a comment between rows
0.02,0.05,3.0,0.3

0.04,0.07,1.0,0.4
"""


def test_good_file_reads_every_column_by_name_in_any_order():
    tr = parse_csv(GOOD)
    np.testing.assert_array_equal(tr.time, [0.0, 0.01, 0.02, 0.04])
    np.testing.assert_array_equal(tr.position, [0.0, 0.02, 0.05, 0.07])
    np.testing.assert_array_equal(tr.velocity, [0.0, 2.0, 3.0, 1.0])
    np.testing.assert_array_equal(tr.excitation, [0.1, 0.2, 0.3, 0.4])
    swapped = parse_csv('position,time\n1.0,5.0\n2.0,6.0\n')
    np.testing.assert_array_equal(swapped.time, [5.0, 6.0])
    np.testing.assert_array_equal(swapped.position, [1.0, 2.0])
    assert swapped.velocity is None and swapped.excitation is None


def test_load_csv_names_the_file(tmp_path):
    p = tmp_path / 'bad.csv'
    p.write_text('time,position\n0,0\n0,1\n')
    with pytest.raises(CsvError) as err:
        load_csv(str(p))
    assert str(err.value).startswith(f'{p}:3: ')


@pytest.mark.parametrize(
    'text, line, words',
    [
        ('0.0,0.1\n0.1,0.2\n', 1, 'no header'),
        ('# only comments\n\n', None, 'no header'),
        ('time,angle,velocity\n0,0,0\n0.1,0.1,1\n', 1, "unknown column 'angle'"),
        ('time,position,activation\n0,0,0\n1,1,1\n', 1, "did you mean 'excitation'"),
        ('time,position,time\n0,0,0\n', 1, 'appears twice'),
        ('time,velocity\n0,0\n1,1\n', 1, "no 'position' column"),
        ('position,velocity\n0,0\n1,1\n', 1, "no 'time' column"),
        ('time,position\n0,0\n0.1,0.1,5\n', 3, '3 fields, the header has 2'),
        ('time,position\n0,0\n0.1\n', 3, '1 fields'),
        ('time,position\n0,0\n0.1,abc\n', 3, "position 'abc' is not a number"),
        ('time,position\n0,0\n0.1,nan\n', 3, 'must be finite'),
        ('time,position\n0,0\n0.1,inf\n', 3, 'must be finite'),
        ('time,position\n0,0\n#\n0.1,0.1\n0.1,0.2\n', 5, 'equals the previous'),
        ('time,position\n0,0\n0.2,0.1\n0.1,0.2\n', 4, 'is before the previous'),
        ('time,position,excitation\n0,0,0\n1,0,1.5\n', 3, 'excitation 1.5 outside'),
        ('time,position\n0,0\n', None, 'at least 2'),
    ],
)
def test_each_refused_case_names_its_line_and_reason(text, line, words):
    with pytest.raises(CsvError) as err:
        parse_csv(text, 'f.csv')
    assert err.value.line == line
    assert words in str(err.value)
    assert str(err.value).startswith('f.csv:' + (f'{line}:' if line is not None else ''))


def test_loops_continue_forward_one_first_interval_after_the_last_row():
    tr = parse_csv('time,position\n10.0,0.0\n10.5,1.0\n11.0,3.0\n')
    s = Schedule(tr, cycles=3)
    rows = list(s)
    assert len(rows) == len(s) == 9
    offsets = np.array([r.offset for r in rows])
    # the file's spacing within a loop; loop k starts 0.5 s (t1 - t0) after loop k-1 ended
    np.testing.assert_allclose(offsets, [0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0])
    assert np.all(np.diff(offsets) > 0)
    assert [r.loop for r in rows] == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert [r.position for r in rows] == [0.0, 1.0, 3.0] * 3
    assert all(r.excitation is None for r in rows)


def test_uneven_times_are_kept_and_loops_never_repeat_a_stamp():
    tr = parse_csv('time,position\n0.0,0\n0.001,0\n0.003,0\n0.0035,0\n')
    s = Schedule(tr, cycles=4)
    off = np.array([r.offset for r in s])
    np.testing.assert_allclose(off[:4], tr.time - tr.time[0])
    np.testing.assert_allclose(np.diff(off[3:5]), 0.001)  # loop gap = t1 - t0
    np.testing.assert_allclose(off[4:8] - off[:4], 0.0035 + 0.001)
    assert np.all(np.diff(off) > 0)


def test_velocity_without_a_column_agrees_with_the_scheduled_stamps():
    tr = parse_csv('time,position\n0.0,0.0\n0.1,0.2\n0.3,0.3\n')
    rows = list(Schedule(tr, cycles=2))
    # forward difference for the first row, then backward differences over the schedule
    assert rows[0].velocity == pytest.approx(0.2 / 0.1)
    for a, b in zip(rows, rows[1:]):
        assert b.velocity == pytest.approx((b.position - a.position) / (b.offset - a.offset))
    # across the loop boundary: back from 0.3 rad to 0.0 rad over t1 - t0 = 0.1 s
    assert rows[3].velocity == pytest.approx(-3.0)


def test_velocity_and_excitation_columns_are_published_as_given():
    rows = list(Schedule(parse_csv(GOOD), cycles=1))
    assert [r.velocity for r in rows] == [0.0, 2.0, 3.0, 1.0]
    assert [r.excitation for r in rows] == [0.1, 0.2, 0.3, 0.4]


def test_endless_and_fractional_cycles():
    tr = parse_csv('time,position\n0,0\n1,1\n2,2\n3,3\n')
    endless = Schedule(tr, cycles=0)
    assert endless.row(10**6) is not None
    assert endless.row(10**6).offset == pytest.approx(10**6)  # 1 s per row throughout
    with pytest.raises(TypeError):
        len(endless)
    assert len(Schedule(tr, cycles=2.5)) == 10
    assert Schedule(tr, cycles=1).row(4) is None
    for bad in (-1.0, math.nan, 'two', True):
        with pytest.raises(ValueError, match='cycles'):
            Schedule(tr, cycles=bad)

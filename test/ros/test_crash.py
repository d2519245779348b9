"""
A crash of the whole process group: what the recording keeps, over DDS at 1 kHz.

The node runs in a session of its own, its Rerun writer a child in the same process group,
and the whole group is killed with SIGKILL at several moments after the first answer.
Every state the node published (as a peer received it) more than 1 s before the kill must
be on disk, equal to the one published; the file is read as it is or, when the kill cut
a write in two, after ``recover`` (``tools.bench.lost.crash_once``, also ``bench``'s
``crash.max_loss_s``).
"""

import pytest

from thickwrap_ros.tools.bench.lost import crash_once

pytestmark = pytest.mark.dds  # every test here starts a ROS node

#: The promise: no answer older than this before the kill is missing from the disk [s].
BOUND_S = 1.0


@pytest.mark.parametrize('moment', [0.5, 3.0, 12.0, 30.0, 60.0])
def test_a_sigkill_of_the_process_group_loses_at_most_the_last_second(tmp_path, moment):
    r = crash_once(moment, str(tmp_path))
    assert 'shoulder/bone' in r['static'] and 'moment_arm_vs_angle/curves' in r['static']
    assert r['ok'], 'no OK state'
    assert r['due'] or moment < 3.0, 'no OK state older than 1 s before the kill'
    assert not r['missing'], f'{r["missing"]} of {r["due"]} states missing'
    assert not r['unequal'], f'{r["unequal"]} states on disk differ from those published'
    print(f'crash at {moment} s after the first answer: {r["on_disk"]} of {r["ok"]} states on '
          f'disk; the oldest missing stamped {r["loss_s"]:.3f} s before the kill'
          + (' (recovered)' if r['recovered'] else ''))
    if moment >= 3.0:
        assert r['loss_s'] <= BOUND_S, r['loss_s']

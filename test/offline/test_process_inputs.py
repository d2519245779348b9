"""``process`` on inputs it cannot use as asked: it says so, and nothing is made up."""

import json
import math
import os

import numpy as np
import pytest

from support import BagWriter, JOINT, one_line, THESIS
from thickwrap_ros.offline import bag, process as analysis


def write_bag(path, n=40, rate=100.0, excitation_type=None, excitation_messages=False):
    """
    Write a small MCAP bag: /joint_states (the shoulder joint) and /deltoid/excitation.

    The excitation topic has the type ``excitation_type`` (None: there is no such topic),
    and a message of 0.5 before every JointState with ``excitation_messages``.
    """
    with BagWriter(path) as bag:
        if excitation_type is not None:
            bag.topic('/deltoid/excitation', excitation_type)
        for k in range(n):
            ns = 10**9 + int(round(k * 1e9 / rate))
            if excitation_messages:
                bag.float64('/deltoid/excitation', ns - 1000, 0.5)
            bag.joint_state(ns, [JOINT], [0.3 + 0.5 * math.sin(k / 10.0)])


@pytest.mark.parametrize('content, says', [
    (b'', 'the file is empty (0 bytes), not an MCAP recording'),
    (np.random.default_rng(7).bytes(100_000), 'not an MCAP file: its 100000 bytes start with'),
])
def test_process_refuses_a_file_that_is_not_mcap(cli, tmp_path, content, says):
    bad = tmp_path / 'session.mcap'
    bad.write_bytes(content)
    out = tmp_path / 'out'
    r = cli('process', str(bad), '--out', str(out))
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert says in line and str(bad) in line and 'JointState' not in line
    assert not out.exists()
    # the same file in a bag folder without metadata.yaml
    folder = tmp_path / 'bag'
    folder.mkdir()
    (folder / 'bag_0.mcap').write_bytes(content)
    with pytest.raises(bag.InputError, match='empty' if not content else 'not an MCAP'):
        analysis.process(str(folder))


@pytest.mark.parametrize('excitation_type, why', [
    (None, 'no topic /deltoid/excitation in the recording'),
    ('std_msgs/msg/Float64', 'no message on /deltoid/excitation'),
    ('std_msgs/msg/Float32', '/deltoid/excitation is a std_msgs/msg/Float32, not a '
     'std_msgs/msg/Float64'),
])
def test_process_warns_about_a_muscle_without_excitation(cli, tmp_path, excitation_type, why):
    session = tmp_path / 'session'
    write_bag(str(session), excitation_type=excitation_type)
    out = tmp_path / 'out'
    r = cli('process', '--config', THESIS, str(session), '--out', str(out), '--no-review',
            '--no-plots')
    assert r.returncode == 0, r.stderr
    warnings = [ln for ln in r.stderr.splitlines() if ln.startswith('warning:')]
    assert len(warnings) == 1, r.stderr
    assert warnings[0].startswith(f'warning: deltoid: {why}; it runs at zero excitation')
    m = json.loads((out / 'summary.json').read_text())['muscles']['deltoid']
    assert m['excitation_missing'] is True
    assert m['excitation_looked_for'] == '/deltoid/excitation'
    assert m['excitation_missing_reason'].startswith(why)


def test_process_with_its_excitation_does_not_warn(cli, tmp_path):
    """The other side of the warning: the excitation topic with its messages."""
    session = tmp_path / 'session'
    write_bag(str(session), excitation_type='std_msgs/msg/Float64', excitation_messages=True)
    out = tmp_path / 'out'
    r = cli('process', '--config', THESIS, str(session), '--out', str(out), '--no-review',
            '--no-plots')
    assert r.returncode == 0, r.stderr
    assert 'warning' not in r.stderr
    m = json.loads((out / 'summary.json').read_text())['muscles']['deltoid']
    assert m['excitation_missing'] is False and m['excitation_topic'] == '/deltoid/excitation'
    assert 'excitation_looked_for' not in m and m['ranges']['activation'][1] > 0.0


@pytest.mark.parametrize('umask', [0o022, 0o077])
def test_process_output_folder_honours_the_umask(cli, tmp_path, umask):
    csv = tmp_path / 'motion.csv'
    csv.write_text('time,position,excitation\n0.0,0.1,0.2\n0.01,0.11,0.2\n0.02,0.12,0.2\n')
    out = tmp_path / 'results' / 'run1'

    def set_umask():
        os.umask(umask)

    r = cli('process', str(csv), '--out', str(out), '--no-review', '--no-plots',
            preexec_fn=set_umask)
    assert r.returncode == 0, r.stderr
    assert oct(os.stat(out).st_mode & 0o777) == oct(0o777 & ~umask)
    for name in os.listdir(out):
        assert oct(os.stat(out / name).st_mode & 0o777) == oct(0o666 & ~umask), name

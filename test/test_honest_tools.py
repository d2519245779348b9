"""
The commands say when they did not do their job, instead of saying they did.

- ``fit`` refuses a target table in millimetres, and a fit that stops on its evaluation cap
  says so, writes the model where it stopped and exits 3;
- a params or model file that is not YAML is refused in one line naming the file, the
  line and the column (exit 2) by ``sweep``, ``fit``, ``process``, ``thickwrap_node`` and
  ``abduction_source``;
- ``process`` refuses an empty file and a file that is not MCAP by name, warns about a
  muscle left without its excitation topic and says so in ``summary.json``, and creates
  its output folder with the mode ``mkdir`` gives.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from thickwrap_ros import analysis, bag, fit
from thickwrap_ros import model_file as mf
from thickwrap_ros.config import thesis_config_path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
THESIS = thesis_config_path()
CONFIG = os.path.join(ROOT, 'config')
LIB = os.path.join(ROOT, 'install', 'thickwrap_ros', 'lib', 'thickwrap_ros')
JOINT = 'shoulder_abduction'


def run(*args, timeout=600, **kwargs):
    return subprocess.run(
        [sys.executable, '-m', 'thickwrap_ros', *args], capture_output=True, text=True,
        timeout=timeout, cwd=ROOT, **kwargs,
    )  # fmt: skip


def one_line(text: str) -> str:
    """Return the only line of ``text``; fail when there are more (a traceback)."""
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    return lines[0]


def write_bag(path, n=40, rate=100.0, excitation_type=None, excitation_messages=False):
    """
    Write a small MCAP bag: /joint_states (the shoulder joint) and /deltoid/excitation.

    The excitation topic has the type ``excitation_type`` (None: there is no such topic),
    and a message of 0.5 before every JointState with ``excitation_messages``.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection('/joint_states', JS.__msgtype__, typestore=ts)
        if excitation_type is not None:
            ex = w.add_connection('/deltoid/excitation', excitation_type, typestore=ts)
        F64 = ts.types['std_msgs/msg/Float64']
        for k in range(n):
            ns = 10**9 + int(round(k * 1e9 / rate))
            if excitation_messages:
                w.write(ex, ns - 1000, ts.serialize_cdr(F64(0.5), F64.__msgtype__))
            msg = JS(
                Hdr(Time(ns // 10**9, ns % 10**9), 'base'), [JOINT],
                np.array([0.3 + 0.5 * math.sin(k / 10.0)]), np.array([], dtype=float),
                np.array([], dtype=float),
            )  # fmt: skip
            w.write(js, ns, ts.serialize_cdr(msg, JS.__msgtype__))


# ------------------------------------------------------------------------------------ fit
def test_fit_refuses_a_target_in_millimetres(tmp_path):
    mm = tmp_path / 'supraspinatus_mm.csv'
    mm.write_text('angle_deg,moment_arm_m\n0,0.0214\n10,18\n20,17.5\n')
    out = tmp_path / 'fitted.yaml'
    r = run('fit', '--config', os.path.join(CONFIG, 'shoulder.yaml'), '--muscle',
            'supraspinatus', '--target', str(mm), '--free', 'insertion_offset', '--out', str(out))
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert 'looks like millimetres: the targets are in metres' in line
    assert str(mm) in line and 'row 2 (line 3)' in line and 'moment_arm_m = 18' in line
    assert not out.exists()
    # a length in millimetres, and a negative arm in millimetres, are refused as well
    mm.write_text('angle_deg,moment_arm_m,length_m\n0,0.0214,0.12\n10,0.0208,121.5\n')
    with pytest.raises(mf.ModelFileError, match=r'row 2 \(line 3\): length_m = 121\.5 .*'
                       'looks like millimetres'):
        fit.read_target(str(mm))
    mm.write_text('angle_deg,moment_arm_m\n0,-21.4\n')
    with pytest.raises(mf.ModelFileError, match=r'row 1 \(line 2\): moment_arm_m = -21\.4'):
        fit.read_target(str(mm))
    # the shipped tables, in metres, are read
    for name in ('mobl41_delt2.csv', 'mobl41_supsp_5deg.csv'):
        assert len(fit.read_target(os.path.join(CONFIG, 'targets', name)).angle) >= 13


def test_fit_stopped_on_its_cap_says_so_and_exits_3(tmp_path):
    """A fit cut off by --max-nfev says so, writes where it stopped, and can go on from it."""
    deltoid = os.path.join(CONFIG, 'deltoid.yaml')
    spec = mf.load(deltoid).muscle('deltoid')
    truth = spec.with_values(origin=(0.014, 0.031), insertion_offset=0.004)
    angles = np.arange(0.0, 81.0, 10.0)
    s = fit.sweep(truth, np.radians(angles))
    target = tmp_path / 'target.csv'
    target.write_text('angle_deg,moment_arm_m,length_m\n' + ''.join(
        f'{a},{float(r)!r},{float(ln)!r}\n' for a, r, ln in zip(angles, s.moment_arm, s.length)))
    out = tmp_path / 'stopped.yaml'
    args = ['--muscle', 'deltoid', '--target', str(target), '--free', 'origin,insertion_offset']
    r = run('fit', '--config', deltoid, *args, '--out', str(out), '--max-nfev', '2')
    assert r.returncode == fit.EXIT_NOT_CONVERGED == 3, r.stderr
    assert 'fit did not converge' in r.stderr and '--max-nfev 2' in r.stderr
    assert f'--config {out}' in r.stderr and 'raise --max-nfev' in r.stderr
    assert 'Traceback' not in r.stderr
    # the model is written where it stopped, and its header says it did not converge
    assert 'NOT CONVERGED' in out.read_text()
    stopped = mf.load(str(out)).muscle('deltoid')
    assert stopped.origin != spec.origin and stopped.origin != truth.origin
    # going on from it, as the message says, converges
    done = tmp_path / 'done.yaml'
    r = run('fit', '--config', str(out), *args, '--out', str(done))
    assert r.returncode == 0, r.stderr
    assert 'did not converge' not in r.stderr and 'NOT CONVERGED' not in done.read_text()
    np.testing.assert_allclose(mf.load(str(done)).muscle('deltoid').origin, truth.origin,
                               atol=1e-7)


# --------------------------------------------------------------------------------- YAML
#: A params file whose line 4 starts with a tab, which YAML does not allow: PyYAML stops
#: there, at line 4, column 1.
BAD_YAML = '/**:\n  ros__parameters:\n    frame_id: shoulder\n\tjoint: {name: a}\n'


def assert_names_the_place(text: str, path) -> None:
    line = one_line(text)
    assert f'{path}: line 4, column 1: not valid YAML' in line, line
    assert 'Traceback' not in text


@pytest.mark.parametrize('command', ['sweep', 'fit', 'process'])
def test_yaml_syntax_error_is_one_line_for_the_commands(tmp_path, command):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(BAD_YAML)
    assert mf.yaml_syntax_error(str(bad)) is not None
    if command == 'sweep':
        r = run('sweep', '--config', str(bad))
    elif command == 'fit':
        r = run('fit', '--config', str(bad), '--muscle', 'deltoid', '--target',
                os.path.join(CONFIG, 'targets', 'mobl41_delt2.csv'), '--free', 'l0',
                '--out', str(tmp_path / 'o.yaml'))
    else:
        csv = tmp_path / 'motion.csv'
        csv.write_text('time,position\n0.0,0.1\n0.01,0.11\n0.02,0.12\n')
        r = run('process', str(csv), '--config', str(bad), '--out', str(tmp_path / 'out'))
    assert r.returncode == 2, r.stderr
    assert_names_the_place(r.stderr, bad)


def test_yaml_that_is_not_utf8_is_one_line(tmp_path):
    bad = tmp_path / 'latin1.yaml'
    bad.write_bytes('/**:\n  ros__parameters:\n    frame_id: \xe9paule\n'.encode('latin-1'))
    r = run('sweep', '--config', str(bad))
    assert r.returncode == 2
    assert f'{bad}: not UTF-8 text' in one_line(r.stderr)


@pytest.mark.parametrize('exe', ['thickwrap_node', 'abduction_source'])
def test_yaml_syntax_error_is_one_line_for_the_executables(tmp_path, exe):
    """Without the check rcl refuses the file inside rclpy.init: a traceback, the line only."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text(BAD_YAML)
    r = subprocess.run([os.path.join(LIB, exe), '--ros-args', '--params-file', str(bad)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert_names_the_place(r.stderr, bad)
    assert one_line(r.stderr).startswith(f'{exe}: ')


# ------------------------------------------------------------------------------ process
@pytest.mark.parametrize('content, says', [
    (b'', 'the file is empty (0 bytes), not an MCAP recording'),
    (np.random.default_rng(7).bytes(100_000), 'not an MCAP file: its 100000 bytes start with'),
])
def test_process_refuses_a_file_that_is_not_mcap(tmp_path, content, says):
    bad = tmp_path / 'session.mcap'
    bad.write_bytes(content)
    out = tmp_path / 'out'
    r = run('process', str(bad), '--out', str(out))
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
def test_process_warns_about_a_muscle_without_excitation(tmp_path, excitation_type, why):
    session = tmp_path / 'session'
    write_bag(str(session), excitation_type=excitation_type)
    out = tmp_path / 'out'
    r = run('process', '--config', THESIS, str(session), '--out', str(out), '--no-review',
            '--no-plots')
    assert r.returncode == 0, r.stderr
    warnings = [ln for ln in r.stderr.splitlines() if ln.startswith('warning:')]
    assert len(warnings) == 1, r.stderr
    assert warnings[0].startswith(f'warning: deltoid: {why}; it runs at zero excitation')
    m = json.loads((out / 'summary.json').read_text())['muscles']['deltoid']
    assert m['excitation_missing'] is True
    assert m['excitation_looked_for'] == '/deltoid/excitation'
    assert m['excitation_missing_reason'].startswith(why)


def test_process_with_its_excitation_does_not_warn(tmp_path):
    """The other side of the warning: the excitation topic with its messages."""
    session = tmp_path / 'session'
    write_bag(str(session), excitation_type='std_msgs/msg/Float64', excitation_messages=True)
    out = tmp_path / 'out'
    r = run('process', '--config', THESIS, str(session), '--out', str(out), '--no-review',
            '--no-plots')
    assert r.returncode == 0, r.stderr
    assert 'warning' not in r.stderr
    m = json.loads((out / 'summary.json').read_text())['muscles']['deltoid']
    assert m['excitation_missing'] is False and m['excitation_topic'] == '/deltoid/excitation'
    assert 'excitation_looked_for' not in m and m['ranges']['activation'][1] > 0.0


@pytest.mark.parametrize('umask', [0o022, 0o077])
def test_process_output_folder_honours_the_umask(tmp_path, umask):
    csv = tmp_path / 'motion.csv'
    csv.write_text('time,position,excitation\n0.0,0.1,0.2\n0.01,0.11,0.2\n0.02,0.12,0.2\n')
    out = tmp_path / 'results' / 'run1'

    def set_umask():
        os.umask(umask)

    r = run('process', str(csv), '--out', str(out), '--no-review', '--no-plots',
            preexec_fn=set_umask)
    assert r.returncode == 0, r.stderr
    assert oct(os.stat(out).st_mode & 0o777) == oct(0o777 & ~umask)
    for name in os.listdir(out):
        assert oct(os.stat(out / name).st_mode & 0o777) == oct(0o666 & ~umask), name

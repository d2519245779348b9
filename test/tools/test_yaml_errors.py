"""A params or model file that is not YAML is refused in one line: the file, line and column."""

import os
import subprocess

import pytest

from support import CONFIG, LIB, one_line
from thickwrap_ros.model import model_file as mf


#: A params file whose line 4 starts with a tab, which YAML does not allow: PyYAML stops
#: there, at line 4, column 1.
BAD_YAML = '/**:\n  ros__parameters:\n    frame_id: shoulder\n\tjoint: {name: a}\n'


def assert_names_the_place(text: str, path) -> None:
    line = one_line(text)
    assert f'{path}: line 4, column 1: not valid YAML' in line, line
    assert 'Traceback' not in text


@pytest.mark.dds
@pytest.mark.parametrize('command', ['sweep', 'fit', 'process'])
def test_yaml_syntax_error_is_one_line_for_the_commands(cli, tmp_path, command):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(BAD_YAML)
    assert mf.yaml_syntax_error(str(bad)) is not None
    if command == 'sweep':
        r = cli('sweep', '--config', str(bad))
    elif command == 'fit':
        r = cli('fit', '--config', str(bad), '--muscle', 'deltoid', '--target',
                os.path.join(CONFIG, 'targets', 'mobl41_delt2.csv'), '--free', 'l0',
                '--out', str(tmp_path / 'o.yaml'))
    else:
        csv = tmp_path / 'motion.csv'
        csv.write_text('time,position\n0.0,0.1\n0.01,0.11\n0.02,0.12\n')
        r = cli('process', str(csv), '--config', str(bad), '--out', str(tmp_path / 'out'))
    assert r.returncode == 2, r.stderr
    assert_names_the_place(r.stderr, bad)


def test_yaml_that_is_not_utf8_is_one_line(cli, tmp_path):
    bad = tmp_path / 'latin1.yaml'
    bad.write_bytes('/**:\n  ros__parameters:\n    frame_id: \xe9paule\n'.encode('latin-1'))
    r = cli('sweep', '--config', str(bad))
    assert r.returncode == 2
    assert f'{bad}: not UTF-8 text' in one_line(r.stderr)


@pytest.mark.dds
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

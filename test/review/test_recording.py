"""Recording file policy: rrd_path auto / '' / path, fresh names, roll-over names."""

import datetime as dt
import os

import pytest

from thickwrap_ros.review.paths import (
    max_bytes,
    node_file_stem,
    reserve,
    resolve_rrd_path,
    rollover_path,
)

NOW = dt.datetime(2026, 3, 4, 5, 6, 7)


def test_auto_goes_under_ros_home_with_the_node_name_and_start_time():
    env = {'ROS_HOME': '/data/ros', 'HOME': '/home/u'}
    assert resolve_rrd_path('auto', '/arm/left/thickwrap_node', NOW, env) == (
        '/data/ros/thickwrap/arm_left_thickwrap_node_20260304-050607.rrd'
    )


def test_auto_without_ros_home_uses_dot_ros_in_home():
    assert resolve_rrd_path('auto', '/thickwrap_node', NOW, {'HOME': '/home/u'}) == (
        '/home/u/.ros/thickwrap/thickwrap_node_20260304-050607.rrd'
    )
    assert resolve_rrd_path('auto', '/n', NOW, {'HOME': '/h', 'ROS_HOME': '~/r'}) == (
        '/h/r/thickwrap/n_20260304-050607.rrd'
    )


def test_empty_disables_and_anything_else_is_a_path():
    assert resolve_rrd_path('', '/n', NOW, {}) is None
    assert resolve_rrd_path('  ', '/n', NOW, {}) is None
    assert resolve_rrd_path('out/demo.rrd', '/n', NOW, {}) == 'out/demo.rrd'
    assert resolve_rrd_path('~/x.rrd', '/n', NOW, {'HOME': '/h'}) == '/h/x.rrd'
    with pytest.raises(ValueError, match='rrd_path'):
        resolve_rrd_path(None, '/n', NOW, {})
    with pytest.raises(ValueError, match='empty file name'):
        node_file_stem('/')


def test_reserve_never_touches_an_existing_file(tmp_path):
    p = tmp_path / 'sub' / 'r.rrd'
    first = reserve(str(p))
    assert first == str(p) and p.exists()
    p.write_bytes(b'data')
    second = reserve(str(p))
    third = reserve(str(p))
    assert second == str(tmp_path / 'sub' / 'r_1.rrd')
    assert third == str(tmp_path / 'sub' / 'r_2.rrd')
    assert p.read_bytes() == b'data'
    assert reserve(str(tmp_path / 'noext')) == str(tmp_path / 'noext')
    assert reserve(str(tmp_path / 'noext')) == str(tmp_path / 'noext_1.rrd')


def test_reserve_fails_where_no_file_can_be_made(tmp_path):
    blocker = tmp_path / 'f'
    blocker.write_text('')
    with pytest.raises(OSError):
        reserve(str(blocker / 'x.rrd'))


def test_rollover_names_and_size():
    assert rollover_path('/a/b_1.rrd', 1) == '/a/b_1_001.rrd'
    assert rollover_path('/a/b.rrd', 12) == '/a/b_012.rrd'
    with pytest.raises(ValueError):
        rollover_path('/a/b.rrd', 0)
    assert max_bytes(1024) == 1024 * 10**6
    assert max_bytes(0.5) == 500000
    for bad in (0, -1, float('nan'), float('inf'), 'x', True):
        with pytest.raises(ValueError, match='rrd_max_mb'):
            max_bytes(bad)
    assert os.sep in rollover_path(os.path.join('d', 'x.rrd'), 3)

"""The review .rrd: every field, status rows, events, static curves, blueprint, roll-over."""

import os
import re
import resource
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from thickwrap_ros.model.characteristic import Curves
from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.review.demo import abduction_samples, feed
from thickwrap_ros.review.logger import FIELDS, LIVE_PACE_S, RerunLogger, values_of
from thickwrap_ros.review.reader import read_rrd

T0 = 1.7e9


@pytest.fixture(scope='module')
def cfg():
    return load_muscles(thesis_config_path())[0]


@pytest.fixture(scope='module')
def movement(cfg):
    # one cycle past the valid range (OUT_OF_RANGE near the top), then one inside it
    return abduction_samples(cfg, rate_hz=1000.0, cycles=2.0, top_deg=(103.0, 80.0), t0=T0)


def _curves(cfg):
    theta = np.linspace(cfg.min_angle, cfg.max_angle, 11)
    r = 0.03 + 0.01 * theta
    thin = np.where(theta > 1.5, np.nan, 0.02 + 0 * theta)  # a gap: drawn as two strips
    return {cfg.name: Curves(theta, r, r + 0.01, thin)}


def test_every_field_per_ok_sample_and_status_per_answered_sample(tmp_path, cfg, movement):
    log = RerunLogger(str(tmp_path / 'a.rrd'), [cfg], curves=_curves(cfg), flush_period=0.05)
    feed(log, cfg.name, movement)
    log.close()
    assert log.paths == [str(tmp_path / 'a.rrd')]
    rec = read_rrd(log.path)
    ok = [s for s in movement.samples if s[1] == 0]
    bad = [s for s in movement.samples if s[1] != 0]
    assert ok and bad, 'the movement must hold OK and failed samples'
    ok_t = np.array([s[0] for s in ok])
    for k, name in enumerate(FIELDS):
        stamps, values = rec.series[f'series/{name}/{cfg.name}']
        assert len(stamps) == len(ok), name
        np.testing.assert_allclose(stamps, ok_t, rtol=0, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(values, [s[4][k] for s in ok], rtol=1e-12, err_msg=name)
    all_t = np.array([s[0] for s in movement.samples])
    for name, expected in (
        ('status', [s[1] for s in movement.samples]),
        ('in_contact', [float(s[2]) for s in movement.samples]),
    ):
        stamps, values = rec.series[f'series/{name}/{cfg.name}']
        np.testing.assert_allclose(stamps, all_t, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(values, expected)
    # the joint angle is there and is the angle that was fed
    _, theta = rec.series[f'series/joint_position/{cfg.name}']
    assert theta.max() > 1.3 and theta.min() < 0.01


def test_values_of_reads_a_channel_reading_in_field_order(cfg):
    ch = cfg.channel()
    r = ch.step(T0, 0.5, 0.1, 0.3)
    assert r.ok
    v = values_of(r)
    assert len(v) == len(FIELDS)
    named = dict(zip(FIELDS, v))
    assert named['joint_position'] == 0.5 and named['joint_velocity'] == 0.1
    assert named['excitation'] == 0.3 and named['torque'] == r.torque
    assert named['length'] == r.length and named['wrap_angle'] == r.wrap_angle


def test_a_text_entry_at_every_status_change(tmp_path, cfg, movement):
    log = RerunLogger(str(tmp_path / 'e.rrd'), [cfg], curves={}, flush_period=0.05)
    feed(log, cfg.name, movement)
    log.close()
    stamps, texts = read_rrd(log.path).texts[f'events/{cfg.name}']
    status = [s[1] for s in movement.samples]
    changes = [0] + [k for k in range(1, len(status)) if status[k] != status[k - 1]]
    assert len(changes) >= 3
    np.testing.assert_allclose(stamps, [movement.samples[k][0] for k in changes], atol=1e-6)
    for k, text in zip(changes, texts):
        if status[k] == 0:
            assert text == f'{cfg.name}: OK'
        else:
            assert text.startswith(f'{cfg.name}: OUT_OF_RANGE: ')
            assert movement.samples[k][3] in text


def test_a_block_of_samples_writes_what_the_same_samples_one_by_one_write(tmp_path, cfg, movement):
    """RerunLogger.samples (offline) against RerunLogger.sample: the same series and events."""
    one = RerunLogger(str(tmp_path / 'one.rrd'), [cfg], curves={}, flush_period=0.05)
    feed(one, cfg.name, movement)
    one.close()
    rows = movement.samples
    nan = (float('nan'),) * len(FIELDS)
    cut = 2 * len(rows) // 5
    block = RerunLogger(str(tmp_path / 'block.rrd'), [cfg], curves={}, flush_period=0.05)
    for part in (rows[:cut], rows[cut:cut + 1], rows[cut + 1:]):  # a block, one, a block
        if len(part) == 1:
            block.sample(cfg.name, *part[0])
            continue
        t, status, contact, message, values = zip(*part)
        block.samples(cfg.name, t, status, contact, message,
                      [v if v is not None else nan for v in values])
    block.close()
    a, b = read_rrd(one.path), read_rrd(block.path)
    assert a.series.keys() == b.series.keys() and len(a.series) == len(FIELDS) + 2
    for ent in a.series:
        for x, y in zip(a.series[ent], b.series[ent]):
            np.testing.assert_array_equal(x, y, err_msg=ent)
    (ta, ea), (tb, eb) = a.texts[f'events/{cfg.name}'], b.texts[f'events/{cfg.name}']
    assert len(ea) >= 3
    np.testing.assert_array_equal(ta, tb)
    assert list(ea) == list(eb)
    with pytest.raises(ValueError, match='different lengths'):
        block.samples(cfg.name, [0.0, 1.0], [0], [True], [''], [nan])


def test_static_scene_curves_and_blueprint(tmp_path, cfg, movement):
    log = RerunLogger(str(tmp_path / 'b.rrd'), [cfg], curves=_curves(cfg), flush_period=0.05)
    feed(log, cfg.name, movement)
    log.close()
    rec = read_rrd(log.path)
    m = cfg.name
    for ent in ('shoulder/bone', 'shoulder/joint', f'shoulder/{m}/origin',
                f'moment_arm_vs_angle/curves/{m}/moment_arm',
                f'moment_arm_vs_angle/curves/{m}/line_of_action',
                f'moment_arm_vs_angle/curves/{m}/thin_string'):
        assert ent in rec.static, ent
        assert ent not in rec.temporal, ent
    for ent in (f'shoulder/{m}/outline', f'shoulder/{m}/humerus', f'shoulder/{m}/insertion',
                f'moment_arm_vs_angle/curves/{m}/current/moment_arm'):
        assert ent in rec.temporal, ent
    assert 'LineStrips3D:strips' in rec.components['shoulder/bone']
    assert 'Points3D:positions' in rec.components[f'shoulder/{m}/insertion']
    views = rec.views
    assert views['shoulder plane, y up [m]'][:2] == ('3D', 'shoulder')
    assert views['moment arm [m] (y) against joint angle [rad] (x)'][0] == '3D'
    wanted = {
        'length [m]': {'length'},
        'moment arms [m]': {'moment_arm', 'line_of_action_moment_arm'},
        'force [N]': {'force', 'passive_force'},
        'torque [N m]': {'torque'},
        'excitation, activation [0..1]': {'excitation', 'activation'},
        'joint angle [rad]': {'joint_position'},
    }
    for title, fields in wanted.items():
        kind, _, contents = views[title]
        assert kind == 'TimeSeries'
        assert {q.split('/')[2] for q in contents} == fields, title


def test_every_sample_reaches_the_file_despite_sigint(tmp_path, cfg):
    log = RerunLogger(str(tmp_path / 's.rrd'), [cfg], curves={}, flush_period=0.02)
    n = 3000
    at = FIELDS.index('length')
    for k in range(n):
        values = tuple(float(k) if i == at else 0.0 for i in range(len(FIELDS)))
        log.sample(cfg.name, T0 + 1e-3 * k, 0, True, '', values)
        if k == n // 2:
            os.kill(log.writer_pid, signal.SIGINT)  # as from Ctrl-C to the process group
        if k % 100 == 0:
            log.contour(cfg.name, T0 + 1e-3 * k, np.zeros((3, 5, 2)), (0.0, 0.0), (0.1, 0.1))
    log.close()
    assert log._proc.returncode == 0
    stamps, lengths = read_rrd(log.path).series[f'series/length/{cfg.name}']
    np.testing.assert_array_equal(lengths, np.arange(n, dtype=float))
    np.testing.assert_allclose(stamps, T0 + 1e-3 * np.arange(n), atol=1e-6)


def test_a_paced_writer_writes_what_an_unpaced_one_writes(tmp_path, cfg, movement):
    recs = []
    for pace in (0.0, LIVE_PACE_S):
        log = RerunLogger(str(tmp_path / f'p{pace}.rrd'), [cfg], curves={}, flush_period=0.02,
                          pace_s=pace)
        feed(log, cfg.name, movement)
        log.close()
        recs.append(read_rrd(log.path))
    plain, paced = recs
    assert f'shoulder/{cfg.name}/outline' in paced.temporal
    assert paced.temporal == plain.temporal
    assert paced.series.keys() == plain.series.keys()
    for key, (t, v) in plain.series.items():
        np.testing.assert_array_equal(paced.series[key][0], t)
        np.testing.assert_array_equal(paced.series[key][1], v)


def test_dead_writer_is_reported_once_and_logging_goes_quiet(tmp_path, cfg):
    errors = []
    log = RerunLogger(str(tmp_path / 'd.rrd'), [cfg], curves={}, flush_period=0.02,
                      on_error=errors.append)
    log._proc.kill()
    log._proc.wait()
    for k in range(500):
        log.sample(cfg.name, float(k), 0, False, '', (0.0,) * len(FIELDS))
    log.close()
    assert len(errors) == 1 and 'logging disabled' in errors[0]


def test_two_loggers_on_one_path_write_two_complete_files(tmp_path, cfg):
    path = str(tmp_path / 'same.rrd')
    logs = [None, None]

    def start(k):
        logs[k] = RerunLogger(path, [cfg], curves={}, flush_period=0.02)

    threads = [threading.Thread(target=start, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert sorted(lg.path for lg in logs) == [path, str(tmp_path / 'same_1.rrd')]
    for k, lg in enumerate(logs):
        for i in range(200):
            lg.sample(cfg.name, T0 + 1e-3 * i, 0, False, '', (float(k),) * len(FIELDS))
    for lg in logs:
        lg.close()
    for k, lg in enumerate(logs):
        rec = read_rrd(lg.path)
        stamps, lengths = rec.series[f'series/length/{cfg.name}']
        assert len(stamps) == 200
        np.testing.assert_array_equal(lengths, float(k))
        assert 'shoulder/bone' in rec.static and rec.views


def test_existing_file_is_never_touched(tmp_path, cfg):
    path = tmp_path / 'old.rrd'
    path.write_bytes(b'precious')
    log = RerunLogger(str(path), [cfg], curves={})
    log.close()
    assert path.read_bytes() == b'precious'
    assert log.path == str(tmp_path / 'old_1.rrd')


def test_roll_over_gives_complete_readable_files_and_loses_nothing(tmp_path, cfg, movement):
    info = []
    log = RerunLogger(str(tmp_path / 'r.rrd'), [cfg], curves=_curves(cfg), max_mb=0.25,
                      flush_period=0.05, on_info=info.append, file_batch_s=0.2)
    short = movement._replace(samples=movement.samples[:2500],
                              contours=[c for c in movement.contours if c[0] < T0 + 2.5])
    feed(log, cfg.name, short, real_time=True)
    log.close()
    assert len(log.paths) >= 2, log.paths
    assert log.paths[1] == str(tmp_path / 'r_001.rrd')
    assert len(info) == len(log.paths) - 1
    stamps = []
    first_views = None
    for p in log.paths:
        rec = read_rrd(p)
        assert 'shoulder/bone' in rec.static, p
        assert f'moment_arm_vs_angle/curves/{cfg.name}/moment_arm' in rec.static, p
        assert f'events/{cfg.name}' in rec.texts, p  # each file says the status it starts in
        first_views = first_views or rec.views
        assert rec.views == first_views and 'force [N]' in rec.views, p
        stamps += list(rec.series[f'series/status/{cfg.name}'][0])
    np.testing.assert_allclose(sorted(stamps), [s[0] for s in short.samples], atol=1e-6)


def test_unreachable_live_viewer_still_leaves_a_complete_file(tmp_path, cfg):
    log = RerunLogger(str(tmp_path / 'c.rrd'), [cfg], curves={},
                      connect='rerun+http://127.0.0.1:9/proxy', flush_period=0.02)
    for i in range(100):
        log.sample(cfg.name, T0 + 1e-3 * i, 0, False, '', (1.0,) * len(FIELDS))
    log.close()
    stamps, _ = read_rrd(log.path).series[f'series/length/{cfg.name}']
    assert len(stamps) == 100


def test_bad_arguments_are_refused_with_the_field_named(tmp_path, cfg):
    with pytest.raises(ValueError, match='rrd_max_mb'):
        RerunLogger(str(tmp_path / 'x.rrd'), [cfg], curves={}, max_mb=0.0)
    blocker = tmp_path / 'file'
    blocker.write_text('')  # a file where the directory would have to be
    with pytest.raises(OSError):
        RerunLogger(str(blocker / 'x.rrd'), [cfg], curves={})
    with pytest.raises(OSError, match='scheme'):
        RerunLogger(str(tmp_path / 'y.rrd'), [cfg], curves={}, connect='http://127.0.0.1:1')
    assert not (tmp_path / 'y.rrd').exists()  # refused before any file was made


def test_writer_needs_only_rerun_and_numpy():
    # the writer may run in a venv of its own (scripts/setup_rerun_venv.sh): no solver, no ROS
    code = (
        'import sys\n'
        'for m in ("numba", "scipy", "rclpy", "yaml", "thickwrap_ros.solver"):\n'
        '    sys.modules[m] = None\n'
        'import thickwrap_ros.review.writer\n'
    )
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    r = subprocess.run([sys.executable, '-c', code], cwd=root, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]


def test_a_missing_writer_interpreter_is_an_oserror(tmp_path, cfg):
    with pytest.raises(OSError):
        RerunLogger(str(tmp_path / 'p.rrd'), [cfg], curves={}, python=str(tmp_path / 'nope'))


def test_a_missing_folder_is_created(tmp_path, cfg):
    log = RerunLogger(str(tmp_path / 'new' / 'sub' / 'm.rrd'), [cfg], curves={})
    log.close()
    assert log.path == str(tmp_path / 'new' / 'sub' / 'm.rrd')
    assert 'shoulder/bone' in read_rrd(log.path).static


@pytest.mark.parametrize('path, reason', [
    ('/dev/full', 'No space left on device'),
    ('{tmp}/a_file/x.rrd', 'is not a folder'),
])
def test_a_path_that_cannot_be_written_is_refused_with_the_reason(tmp_path, cfg, path, reason):
    (tmp_path / 'a_file').write_text('')
    with pytest.raises(OSError, match=reason):
        RerunLogger(path.format(tmp=tmp_path), [cfg], curves={})


def test_a_write_that_fails_mid_run_ends_the_file_at_its_last_whole_batch(tmp_path, cfg):
    errors = []
    limit = 400_000
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))  # the writer inherits it
    try:
        log = RerunLogger(str(tmp_path / 'f.rrd'), [cfg], curves={}, flush_period=0.02,
                          file_batch_s=0.05, on_error=errors.append)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    k = 0
    while not errors and k < 200_000:
        for _ in range(50):
            log.sample(cfg.name, T0 + 1e-3 * k, 0, False, '', (float(k),) * len(FIELDS))
            k += 1
        time.sleep(0.01)
    for j in range(k, k + 500):  # taken and dropped: nothing breaks
        log.sample(cfg.name, T0 + 1e-3 * j, 0, False, '', (float(j),) * len(FIELDS))
    log.close()
    assert log._proc.returncode == 0
    assert len(errors) == 1 and 'File too large' in errors[0], errors
    kept = re.search(r'kept deltoid (\d+) samples up to stamp ([0-9.]+) s', errors[0])
    assert kept, errors[0]
    assert os.path.getsize(log.path) <= limit
    stamps, lengths = read_rrd(log.path).series[f'series/length/{cfg.name}']
    n = int(kept.group(1))
    assert 0 < n < k
    np.testing.assert_array_equal(lengths, np.arange(n, dtype=float))
    assert stamps[-1] == pytest.approx(float(kept.group(2)), abs=1e-3)


def test_a_backlog_that_reaches_the_writer_at_once_is_written_in_bounded_batches(
        tmp_path, cfg, movement):
    # the node's queue holds seconds of samples and contours (the node or the machine
    # stalled) and hands them over at once: a failed write still keeps the batches before it
    errors = []
    probe = RerunLogger(str(tmp_path / 'static.rrd'), [cfg], curves={})
    probe.close()
    static = os.path.getsize(probe.path)
    limit = static + 600_000  # about 1.5 s of the 4 s fed, paced or not
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))  # the writer inherits it
    try:
        log = RerunLogger(str(tmp_path / 'b.rrd'), [cfg], curves={}, flush_period=600.0,
                          on_error=errors.append)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    feed(log, cfg.name, movement)  # 4 s at 1 kHz with its contours, into the queue
    log.close()  # and all of it to the writer in one go
    assert len(errors) == 1 and 'File too large' in errors[0], errors
    kept = re.search(r'kept deltoid (\d+) samples up to stamp ([0-9.]+) s', errors[0])
    assert kept, errors[0]
    stamps, _ = read_rrd(log.path).series[f'series/status/{cfg.name}']
    assert len(stamps) == int(kept.group(1)) > 500
    np.testing.assert_allclose(stamps, [s[0] for s in movement.samples[:len(stamps)]],
                               atol=1e-6)


def test_a_file_cut_inside_a_write_is_recovered_up_to_its_last_whole_message(tmp_path, cfg):
    from thickwrap_ros.review.reader import recover

    log = RerunLogger(str(tmp_path / 'c.rrd'), [cfg], curves=_curves(cfg), flush_period=0.02,
                      file_batch_s=0.02)
    for k in range(3000):
        log.sample(cfg.name, T0 + 1e-3 * k, 0, False, '', (float(k),) * len(FIELDS))
        if k % 100 == 99:
            time.sleep(0.03)  # many batches, many messages
    log.close()
    whole = open(log.path, 'rb').read()
    cut = tmp_path / 'cut.rrd'
    cut.write_bytes(whole[:len(whole) * 2 // 3 + 7])  # inside a message, most likely
    out = tmp_path / 'cut_recovered.rrd'
    recover(str(cut), str(out))
    rec = read_rrd(str(out))
    assert 'shoulder/bone' in rec.static and rec.views
    _, lengths = rec.series[f'series/length/{cfg.name}']
    # a prefix of what was written, in order, and most of the first two thirds of it
    np.testing.assert_array_equal(np.sort(lengths), np.arange(len(lengths), dtype=float))
    assert 1000 < len(lengths) < 3000
    with pytest.raises(FileExistsError):
        recover(str(cut), str(out))

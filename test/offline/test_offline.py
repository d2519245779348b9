"""
Offline analysis: bags, CSV and arrays through ``process``.

Also damaged recordings, missing joints and topics, and the thick against thin figure.

The bags are written here with ``rosbags``, in both storage formats, with two JointState
publishers on ``/joint_states`` (the arm, which carries the shoulder joint, and a gripper)
and an excitation topic. Expected rows come from a ``MuscleChannel`` fed in this test.
"""

import json
import math
import os
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from support import JOINT, ROOT
from thickwrap_ros.model import cdr
from thickwrap_ros.model.presets import load_muscles, thesis_config_path
from thickwrap_ros.offline import bag, figures, process as analysis

THESIS = thesis_config_path()
ARM_JOINTS = [JOINT] + [f'arm_joint_{k}' for k in range(40)]  # a 41-joint arm
NUMERIC = (
    'joint_position', 'joint_velocity', 'length', 'length_rate', 'moment_arm',
    'line_of_action_moment_arm', 'strain', 'excitation', 'activation', 'force',
    'passive_force', 'torque', 'normalized_fiber_length', 'wrap_angle',
)  # fmt: skip


def close(a, b, rtol=1e-12, floor=1e-15):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(np.abs(a - b) <= floor + rtol * np.abs(b)))


def trajectory(n, rate=200.0, t0=1.0):
    """Abduction with a velocity on most samples, and none on a stretch (estimated)."""
    t = t0 + np.arange(n) / rate
    th = 0.7 + 0.6 * np.sin(2 * math.pi * 0.4 * (t - t0))
    vel = 0.6 * 2 * math.pi * 0.4 * np.cos(2 * math.pi * 0.4 * (t - t0))
    vel[n // 3: n // 3 + 20] = math.nan
    return t, th, vel


def write_bag(path, storage, n=300, rate=200.0, joint_topic='/joint_states', arm=ARM_JOINTS,
              excitation=True, extra_topics=()):  # fmt: skip
    """
    Write a bag; return what a subscriber would have seen (arm samples and excitation).

    Arm messages carry ``arm`` (the shoulder first), gripper messages one finger joint, at
    the same rate, half a period apart; the excitation is logged every 7th arm sample.
    One arm message has a zero stamp (the log time stands in for it).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    F64 = ts.types['std_msgs/msg/Float64']
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    t, th, vel = trajectory(n, rate)
    expected = {'t': [], 'position': [], 'velocity': [], 'excitation': []}
    u_now = 0.0
    zero_at = n // 2
    with Writer(path, version=9, storage_plugin=plugin) as w:
        js = w.add_connection(joint_topic, JS.__msgtype__, typestore=ts)
        ex = w.add_connection('/deltoid/excitation', F64.__msgtype__, typestore=ts)
        for topic in extra_topics:
            w.add_connection(topic, JS.__msgtype__, typestore=ts)
        for k in range(n):
            ns = int(round(t[k] * 1e9))
            if excitation and k % 7 == 3:
                u_now = 0.5 + 0.45 * math.sin(k / 15.0)
                w.write(ex, ns - 1000, ts.serialize_cdr(F64(u_now), F64.__msgtype__))
            stamp = 0 if k == zero_at else ns
            v = [] if math.isnan(vel[k]) else [vel[k]] + [0.0] * (len(arm) - 1)
            msg = JS(
                Hdr(Time(stamp // 10**9, stamp % 10**9), 'base'), list(arm),
                np.array([th[k]] + [0.1] * (len(arm) - 1)), np.array(v, dtype=float),
                np.array([], dtype=float),
            )  # fmt: skip
            w.write(js, ns, ts.serialize_cdr(msg, JS.__msgtype__))
            g = ns + int(0.5e9 / rate)
            grip = JS(Hdr(Time(g // 10**9, g % 10**9), 'hand'), ['finger'], np.array([0.01]),
                      np.array([0.0]), np.array([], dtype=float))
            w.write(js, g, ts.serialize_cdr(grip, JS.__msgtype__))
            if JOINT in arm:
                expected['t'].append(ns * 1e-9 if k != zero_at else t[k])
                expected['position'].append(th[k])
                expected['velocity'].append(vel[k])
                expected['excitation'].append(u_now)
    exp = {k: np.array(v) for k, v in expected.items()}
    # the node's time of a stamp: sec + 1e-9 nanosec
    ns = np.round(exp['t'] * 1e9).astype(np.int64) if len(exp['t']) else np.zeros(0, int)
    exp['t'] = (ns // 10**9).astype(float) + 1e-9 * (ns % 10**9).astype(float)
    return exp


def channel_rows(exp, cfg=None):
    """Feed the expected samples one by one through a fresh channel."""
    cfg = cfg or load_muscles(thesis_config_path())[0]
    ch = cfg.channel()
    out = []
    for t, q, v, u in zip(exp['t'], exp['position'], exp['velocity'], exp['excitation']):
        out.append(ch.step(float(t), float(q), None if math.isnan(v) else float(v), float(u)))
    return out


def assert_table_matches(table, readings):
    assert table.num_rows == len(readings)
    col = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    assert list(col['status']) == [int(r.status) for r in readings]
    assert list(col['in_contact']) == [r.in_contact for r in readings]
    attr = {'joint_position': 'theta', 'joint_velocity': 'theta_dot'}
    for f in NUMERIC:
        ref = [getattr(r, attr.get(f, f)) for r in readings]
        assert close(col[f], ref), f


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_through_process_matches_the_channel(cli, tmp_path, storage):
    bag_dir = str(tmp_path / f'session_{storage}')
    exp = write_bag(bag_dir, storage)
    out = tmp_path / 'out'
    r = cli('process', '--config', THESIS, bag_dir, '--out', str(out), '--csv')
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ('deltoid.parquet', 'deltoid.csv', 'summary.json', 'review.rrd',
                 'deltoid_time_series.png', 'deltoid_moment_arm.png'):
        assert (out / name).stat().st_size > 0, name
    table = pq.read_table(out / 'deltoid.parquet')
    assert_table_matches(table, channel_rows(exp))
    # the excitation applied is the last one logged before each sample
    assert close(table.column('excitation').to_numpy(), exp['excitation'])
    assert close(table.column('stamp').to_numpy(), exp['t'])
    s = json.loads((out / 'summary.json').read_text())
    assert s['kind'] == storage and s['joint_topic'] == '/joint_states'
    assert s['samples'] == len(exp['t']) and s['skipped_without_joint'] == len(exp['t'])
    assert s['zero_stamps_replaced_by_log_time'] == 1
    m = s['muscles']['deltoid']
    assert m['status_counts']['OK'] == len(exp['t'])
    force = table.column('force').to_numpy()
    assert m['peak_force']['value'] == pytest.approx(force.max())
    stamps = table.column('stamp').to_numpy()
    assert m['time_in_contact_s'] == pytest.approx(stamps[-1] - stamps[0])
    # the CSV carries the same rows
    import pyarrow.csv as pcsv

    csv_table = pcsv.read_csv(out / 'deltoid.csv')
    assert close(csv_table.column('moment_arm').to_numpy(), table.column('moment_arm').to_numpy())
    # review.rrd holds every OK sample's series and the contours (at most 10 Hz)
    from thickwrap_ros.review.reader import read_rrd

    review = read_rrd(str(out / 'review.rrd'))
    ok_stamps, _ = review.series['series/moment_arm/deltoid']
    assert len(ok_stamps) == len(exp['t'])
    contours = []
    from rerun.chunk import RrdReader

    for chunk in RrdReader(str(out / 'review.rrd')).stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path.lstrip('/') == 'shoulder/deltoid/centerline' and (
            'stamp' in batch.schema.names
        ):
            contours += list(batch.column('stamp').cast('int64').to_numpy() * 1e-9)
    assert len(contours) >= 10 and np.all(np.diff(sorted(contours)) >= 0.1 - 1e-6)
    assert not [p for p in os.listdir(tmp_path) if '.partial-' in p]


def test_contours_are_decimated_to_ten_hertz():
    t, th, vel = trajectory(400, rate=200.0)
    st, rec, res = analysis.analyse({'time': t, 'position': th, 'velocity': vel}, THESIS)
    times = np.array([c[0] for c in res[0].contours])
    assert len(times) >= 19  # 2 s of stamps
    assert np.all(np.diff(times) >= 0.1 - 1e-9)


def test_csv_input(tmp_path):
    t, th, vel = trajectory(120)
    u = 0.3 + 0.2 * np.cos(t)
    p = tmp_path / 'motion.csv'
    vel = np.full(len(t), math.nan)  # no velocity column: the channel estimates it
    with open(p, 'w', encoding='utf-8') as fh:
        fh.write('# exported from the motion-capture session\n')
        fh.write('time,position,excitation\n')
        for k in range(len(t)):
            fh.write(f'{float(t[k])!r},{float(th[k])!r},{float(u[k])!r}\n')
    tables = analysis.process(str(p), config=THESIS)
    exp = {'t': t, 'position': th, 'velocity': vel, 'excitation': u}
    assert_table_matches(tables['deltoid'], channel_rows(exp))
    # the same through arrays, and with the per-sample path
    arrays = analysis.process({'time': t, 'position': th, 'velocity': vel, 'excitation': u},
                              batch=False, config=THESIS)
    assert_table_matches(arrays['deltoid'], channel_rows(exp))


@pytest.mark.parametrize('text,where', [
    ('position,time\n0.0,0.1\n0.1,0.2\n', None),
    ('time,angle\n0.0,0.1\n0.1,0.2\n', "bad.csv:1: unknown column 'angle'"),
    ('time,position\n0.0,0.1\n0.0,0.2\n', 'bad.csv:3: .* strictly increase'),
    ('time,position\n0.0,x\n0.1,0.2\n', 'bad.csv:2: .*not a number'),
    ('# only a comment\n', 'no header'),
    ('time,position\n0.0,0.1\n', 'at least 2'),
])  # fmt: skip
def test_csv_errors_name_the_line(tmp_path, text, where):
    p = tmp_path / 'bad.csv'
    p.write_text(text)
    if where is None:  # columns by name, in any order
        assert analysis.process(str(p), config=THESIS)['deltoid'].num_rows == 2
        return
    with pytest.raises(bag.InputError, match=where):
        analysis.process(str(p), config=THESIS)


def _truncate(path, fraction):
    size = os.path.getsize(path)
    os.truncate(path, int(size * fraction))


def test_truncated_mcap_is_read_up_to_the_damage(cli, tmp_path):
    bag_dir = str(tmp_path / 'killed')
    exp = write_bag(bag_dir, 'mcap', n=2000)  # about 800 arm messages per 1 MiB chunk
    full = analysis.process(bag_dir, config=THESIS)['deltoid']
    mcap = next(f for f in os.listdir(bag_dir) if f.endswith('.mcap'))
    _truncate(os.path.join(bag_dir, mcap), 0.7)
    out = tmp_path / 'out'
    r = cli('process', '--config', THESIS, bag_dir, '--out', str(out), '--no-review', '--no-plots')
    assert r.returncode == 0, r.stderr[-3000:]
    assert 'damaged near byte' in r.stderr and 'messages before it' in r.stderr
    part = pq.read_table(out / 'deltoid.parquet')
    assert 0 < part.num_rows < full.num_rows
    head = full.slice(0, part.num_rows)
    for name in part.column_names:
        a = part.column(name).to_numpy(zero_copy_only=False)
        b = head.column(name).to_numpy(zero_copy_only=False)
        if a.dtype.kind == 'f':
            np.testing.assert_array_equal(a, b)  # NaN where both are NaN
        else:
            assert list(a) == list(b), name
    s = json.loads((out / 'summary.json').read_text())
    assert 'damaged near byte' in s['damage'] and s['kind'] == 'mcap-stream'
    assert len(exp['t']) == full.num_rows
    # a bag folder without metadata.yaml: its .mcap is read the same way
    os.remove(os.path.join(bag_dir, 'metadata.yaml'))
    again = analysis.process(bag_dir, config=THESIS)['deltoid']
    assert again.num_rows == part.num_rows


def test_bag_folder_without_metadata_reads_its_mcap(tmp_path):
    bag_dir = str(tmp_path / 'no_meta')
    exp = write_bag(bag_dir, 'mcap', n=80)
    os.remove(os.path.join(bag_dir, 'metadata.yaml'))
    rec = bag.read(bag_dir, JOINT, ['deltoid'])
    assert rec.kind == 'mcap' and rec.damage == '' and len(rec) == 80
    assert_table_matches(analysis.process(bag_dir, config=THESIS)['deltoid'], channel_rows(exp))


def test_damaged_sqlite_is_refused(cli, tmp_path):
    bag_dir = str(tmp_path / 'broken_db')
    write_bag(bag_dir, 'sqlite3', n=200)
    db = next(os.path.join(bag_dir, f) for f in os.listdir(bag_dir) if f.endswith('.db3'))
    with open(db, 'r+b') as fh:
        fh.write(b'this is not a database header!!')
        fh.seek(4096)
        fh.write(b'\xff' * 4096)
    out = tmp_path / 'out'
    r = cli('process', '--config', THESIS, bag_dir, '--out', str(out))
    assert r.returncode == 2, r.stderr[-2000:]
    assert 'damaged SQLite 3 bag' in r.stderr and 'refused' in r.stderr
    assert not out.exists() and not [p for p in os.listdir(tmp_path) if 'partial' in p]


def test_bag_without_the_joint_names_what_it_found(cli, tmp_path):
    bag_dir = str(tmp_path / 'other_robot')
    write_bag(bag_dir, 'mcap', n=20, arm=['elbow', 'wrist'])
    r = cli('process', '--config', THESIS, bag_dir, '--out', str(tmp_path / 'out'))
    assert r.returncode == 2
    assert "names the joint 'shoulder_abduction'" in r.stderr
    assert 'elbow' in r.stderr and 'finger' in r.stderr and '/deltoid/excitation' in r.stderr
    assert not (tmp_path / 'out').exists()


def test_bag_without_joint_states_and_with_several(cli, tmp_path):
    none = str(tmp_path / 'no_js')
    write_bag(none, 'mcap', n=5, joint_topic='/imu_like')
    # a JointState topic of another name still counts; make one with none at all
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    bare = str(tmp_path / 'bare')
    with Writer(bare, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/deltoid/excitation', 'std_msgs/msg/Float64', typestore=ts)
        F64 = ts.types['std_msgs/msg/Float64']
        w.write(c, 10**9, ts.serialize_cdr(F64(0.5), 'std_msgs/msg/Float64'))
    r = cli('process', '--config', THESIS, bare, '--out', str(tmp_path / 'o1'))
    assert r.returncode == 2 and 'no sensor_msgs/msg/JointState topic' in r.stderr
    assert '/deltoid/excitation (std_msgs/msg/Float64)' in r.stderr
    several = str(tmp_path / 'several')
    write_bag(several, 'mcap', n=5, extra_topics=('/gripper/joint_states',))
    r = cli('process', '--config', THESIS, several, '--out', str(tmp_path / 'o2'))
    assert r.returncode == 2 and 'several' in r.stderr
    assert '/gripper/joint_states' in r.stderr and '/joint_states' in r.stderr
    r = cli('process', '--config', THESIS, several, '--out', str(tmp_path / 'o3'),
            '--joint-topic', '/joint_states',
            '--no-review', '--no-plots')
    assert r.returncode == 0, r.stderr[-2000:]
    r = cli('process', '--config', THESIS, several, '--out', str(tmp_path / 'o4'),
            '--joint-topic', '/nope')
    assert r.returncode == 2 and "no topic '/nope'" in r.stderr


def test_excitation_topic_option(cli, tmp_path):
    bag_dir = str(tmp_path / 'emg')
    exp = write_bag(bag_dir, 'mcap', n=60)
    # no excitation on the topic named: zero throughout
    tables = analysis.process(bag_dir, THESIS,
                              excitation_topics={'deltoid': '/deltoid/excitation'})
    assert close(tables['deltoid'].column('excitation').to_numpy(), exp['excitation'])
    with pytest.raises(bag.InputError, match='no such topic'):
        analysis.process(bag_dir, THESIS, excitation_topics={'deltoid': '/emg'})
    r = cli('process', '--config', THESIS, bag_dir, '--out', str(tmp_path / 'o'),
            '--excitation-topic', 'biceps:/x')
    assert r.returncode == 2 and 'not a configured muscle' in r.stderr


def test_nothing_is_half_written_on_failure(tmp_path, monkeypatch):
    t, th, vel = trajectory(30)
    st, rec, results = analysis.analyse({'time': t, 'position': th}, THESIS)
    out = tmp_path / 'out'

    def broken(*args, **kwargs):
        raise RuntimeError('disk full while drawing')

    monkeypatch.setattr(analysis, 'figures', broken)
    with pytest.raises(RuntimeError):
        analysis.write(str(out), st, rec, results, review=False)
    assert os.listdir(tmp_path) == []
    # an existing folder keeps what it had
    out.mkdir()
    (out / 'notes.txt').write_text('mine')
    with pytest.raises(RuntimeError):
        analysis.write(str(out), st, rec, results, review=False)
    assert sorted(os.listdir(tmp_path)) == ['out'] and os.listdir(out) == ['notes.txt']


def test_sweep_plot_draws_thick_against_thin(cli, tmp_path, figure_dir):
    png = os.path.join(figure_dir, 'moment_arms.png')
    r = cli('sweep', '--config', THESIS, '--plot', png, '--start-deg', '-10', '--stop-deg', '100')
    assert r.returncode == 0, r.stderr[-2000:]
    assert os.path.getsize(png) > 10000
    print(f'figure: {png}')
    # what the figure shows: the thick deltoid's arm exceeds the thin string's everywhere
    cfg = load_muscles(thesis_config_path())[0]
    c = figures.angle_curves(cfg, np.radians(np.linspace(-10, 100, 23)))
    assert np.all(np.isfinite(c['thin_moment_arm']))
    assert np.all(c['moment_arm'] > 1.3 * c['thin_moment_arm'])
    # the thin string: -dl/dtheta is the line-of-action arm (a thin inextensible string)
    thin = cfg.thin()
    ch = thin.channel()
    for k, th in enumerate(np.radians([0.0, 40.0, 80.0])):
        rd = ch.step(float(k), float(th), 0.0, 0.0)
        assert rd.moment_arm == pytest.approx(rd.line_of_action_moment_arm, rel=1e-6)
        # and its length against a finite difference of the thin lengths
        h = 1e-6
        lp = thin.channel().step(0.0, float(th) + h, 0.0, 0.0).length
        lm = thin.channel().step(0.0, float(th) - h, 0.0, 0.0).length
        assert rd.moment_arm == pytest.approx(-(lp - lm) / (2 * h), rel=1e-6)


def test_readme_shows_the_figure():
    text = open(os.path.join(ROOT, 'README.md'), encoding='utf-8').read()
    assert '## Offline analysis' in text and '(docs/moment_arms.png)' in text
    assert os.path.getsize(os.path.join(ROOT, 'docs', 'moment_arms.png')) > 10000


def test_mcap_file_given_directly(tmp_path):
    bag_dir = str(tmp_path / 'direct')
    exp = write_bag(bag_dir, 'mcap', n=40)
    mcap = next(os.path.join(bag_dir, f) for f in os.listdir(bag_dir) if f.endswith('.mcap'))
    moved = str(tmp_path / 'session.mcap')
    shutil.move(mcap, moved)
    assert_table_matches(analysis.process(moved, config=THESIS)['deltoid'], channel_rows(exp))


def test_joint_state_decoder_agrees_with_rosbags():
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    rng = np.random.default_rng(7)
    for _ in range(500):  # every alignment of the strings and arrays
        names = ['j' * int(rng.integers(0, 7)) + str(i) for i in range(int(rng.integers(0, 5)))]
        arrays = [rng.normal(size=int(rng.integers(0, 5))) for _ in range(3)]
        msg = JS(Hdr(Time(int(rng.integers(-5, 10**9)), int(rng.integers(0, 10**9))),
                     'f' * int(rng.integers(0, 9))), names, *arrays)
        raw = ts.serialize_cdr(msg, JS.__msgtype__)
        back = ts.deserialize_cdr(raw, JS.__msgtype__)
        sec, nsec, got_names, pos, vel = cdr.decode_one(raw)
        assert (sec, nsec) == (back.header.stamp.sec, back.header.stamp.nanosec)
        assert got_names == back.name
        assert list(pos) == list(back.position) and list(vel) == list(back.velocity)
    big_endian = bytes([0, 0, 0, 0]) + bytes(raw[4:])
    assert cdr.decode_one(big_endian) is None  # left to rosbags


def test_stream_decoder_is_decode_one_on_a_stream_whose_layout_changes():
    # runs of one layout, then another: other names of the same byte length (same size,
    # other fixed bytes), other array lengths, another frame, and back
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    rng = np.random.default_rng(11)
    shapes = [(['ab'], 1, 1, 0, 'f'), (['cd'], 1, 1, 0, 'f'), (['ab'], 1, 0, 0, 'f'),
              (['ab', 'cd'], 2, 2, 2, 'f'), (['ab'], 1, 1, 0, 'frame'), (['ab'], 1, 1, 0, 'f')]
    decoder = cdr.StreamDecoder()
    seen = 0
    for names, n_pos, n_vel, n_eff, frame in shapes * 3:
        for _ in range(int(rng.integers(1, 6))):
            msg = JS(Hdr(Time(int(rng.integers(0, 10**9)), int(rng.integers(0, 10**9))), frame),
                     names, rng.normal(size=n_pos), rng.normal(size=n_vel),
                     rng.normal(size=n_eff))
            raw = ts.serialize_cdr(msg, JS.__msgtype__)
            got = decoder(raw)
            assert got == cdr.decode_one(raw)
            assert got[2] == names and list(got[3]) == list(msg.position)
            seen += 1
    assert seen > len(shapes) * 3
    assert decoder(bytes([0, 0, 0, 0]) + bytes(raw[4:])) is None  # big-endian: not read


def _reference_decode(raw, joint, ts):
    """decode_joint_states' answer, message by message with rosbags and joint_sample."""
    from thickwrap_ros.model.joint_input import joint_sample

    rows, errors, skipped = [], {}, 0
    for log_ns, data in raw:
        msg = ts.deserialize_cdr(data, bag.JOINT_STATE)
        js = joint_sample(msg.name, msg.position, msg.velocity, joint)
        if js is None:
            skipped += 1
            continue
        if js.error:
            errors[len(rows)] = js.error
        st = msg.header.stamp
        stamp = st.sec * 10**9 + st.nanosec if (st.sec or st.nanosec) else -1
        rows.append((stamp, log_ns, js.position, math.nan if js.velocity is None else js.velocity))
    return rows, errors, skipped


def test_joint_state_decoding_at_once_agrees_with_one_by_one():
    # runs of one layout (decoded at once) broken by every case a bag may hold: other names
    # and orders, several joints, empty velocity, non-finite velocity, arrays that do not
    # match, zero stamps, another driver's joint, a message of the same size but other names,
    # and big-endian CDR
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    rng = np.random.default_rng(11)
    kinds = [
        (['shoulder_abduction'], 1, 1),
        (['elbow', 'shoulder_abduction'], 2, 2),
        (['shoulder_abduction', 'elbow'], 2, 0),  # no velocities
        (['shoulder_abduction', 'wrist'], 1, 2),  # positions do not match the names
        (['wrist'], 1, 1),  # another joint: skipped
        (['wrisT'], 1, 1),  # same size as 'wrist', other bytes
        (['shoulder_abduction'], 1, 1),
    ]
    raw = []
    for k in range(3000):
        names, n_pos, n_vel = kinds[(k // 37) % len(kinds)] if k % 11 else kinds[k % 7]
        vel = rng.normal(size=n_vel)
        if k % 13 == 0 and n_vel:
            vel[-1] = [math.nan, math.inf, -math.inf][k % 3]
        sec, nsec = int(rng.integers(0, 10**6)), int(rng.integers(0, 10**9))
        if k % 97 == 0:
            sec = nsec = 0
        msg = JS(Hdr(Time(sec, nsec), 'base' if k % 200 else ''), names, rng.normal(size=n_pos),
                 vel, rng.normal(size=int(rng.integers(0, 3))))
        data = ts.serialize_cdr(msg, JS.__msgtype__, little_endian=k % 501 != 0)
        raw.append((10**9 + k * 10**6, data))
    got = bag.decode_joint_states(raw, 'shoulder_abduction', ts)
    rows, errors, skipped = _reference_decode(raw, 'shoulder_abduction', ts)
    want = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    assert got['skipped'] == skipped > 0 and got['errors'] == errors and errors
    np.testing.assert_array_equal(got['stamp_ns'], want[0])
    np.testing.assert_array_equal(got['log_ns'], want[1])
    np.testing.assert_array_equal(got['position'], [r[2] for r in rows])
    np.testing.assert_array_equal(got['velocity'], [r[3] for r in rows])  # NaN == NaN here
    assert (got['stamp_ns'] == -1).any() and np.isnan(got['velocity']).any()
    assert got['names_seen'] >= {'wrist', 'wrisT'}


@pytest.mark.parametrize('compression', ['NONE', 'LZ4', 'ZSTD'])
@pytest.mark.parametrize('chunked', [True, False])
def test_mcap_record_reader_agrees_with_the_mcap_package(tmp_path, compression, chunked):
    # small chunks (many of them), two channels of one schema and one of another, log times
    # out of order across and within channels, an unwanted topic
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer
    from thickwrap_ros.offline import mcap_records

    path = str(tmp_path / 'file.mcap')
    rng = np.random.default_rng(3)
    with open(path, 'wb') as fh:
        w = Writer(fh, chunk_size=700, compression=getattr(CompressionType, compression),
                   use_chunking=chunked)
        w.start('ros2', 'test')
        js = w.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        f64 = w.register_schema('std_msgs/msg/Float64', 'ros2msg', b'')
        chans = [w.register_channel(t, 'cdr', s) for t, s in
                 (('/joint_states', js), ('/other', js), ('/deltoid/excitation', f64))]
        for k in range(2000):
            c = chans[k % 3]
            log = 10**9 + int(rng.integers(0, 10**9))
            w.add_message(c, log_time=log, data=rng.bytes(int(rng.integers(0, 90))),
                          publish_time=log, sequence=k)
        w.finish()
    wanted = lambda topics: {'/joint_states', '/deltoid/excitation'}  # noqa: E731
    topics, data, n = mcap_records.read_messages(path, wanted)
    want = {t: [] for t in wanted(None)}
    with open(path, 'rb') as fh:
        for sch, ch, msg in make_reader(fh).iter_messages(log_time_order=False):
            if ch.topic in want:
                want[ch.topic].append((msg.log_time, bytes(msg.data)))
    for t in want:
        want[t].sort(key=lambda m: m[0])  # stable: ties in file order
    assert topics == {'/joint_states': 'sensor_msgs/msg/JointState',
                      '/other': 'sensor_msgs/msg/JointState',
                      '/deltoid/excitation': 'std_msgs/msg/Float64'}
    assert data == want and n == sum(map(len, want.values())) > 1000


def test_mcap_record_reader_leaves_damaged_files_to_the_stream_reader(tmp_path):
    from thickwrap_ros.offline import mcap_records

    bag_dir = str(tmp_path / 'cut')
    write_bag(bag_dir, 'mcap', n=200)
    mcap = next(os.path.join(bag_dir, f) for f in os.listdir(bag_dir) if f.endswith('.mcap'))
    whole = open(mcap, 'rb').read()
    topics, data, _ = mcap_records.read_messages(mcap, lambda t: set(t))
    raw = bag._read_rosbags(bag_dir, lambda t: set(t))
    assert topics == raw.topics and data == raw.data  # rosbags reads the same
    for cut in (len(whole) - 1, len(whole) - 40, len(whole) // 2, 9):
        with open(mcap, 'wb') as fh:
            fh.write(whole[:cut])
        with pytest.raises(mcap_records.Unreadable):
            mcap_records.read_messages(mcap, lambda t: set(t))

"""The offline benchmarks: ``process`` on a generated bag, and the Rerun writer alone."""

from __future__ import annotations

import math
import os
import statistics
import tempfile
import time

import numpy as np

from . import proc
from .common import abduction, SHOULDER, THESIS
from ...model.presets import load_muscles


def bench_writer(seconds: float, rate_hz: float = 1000.0,
                 file_batch_s: float | None = None) -> dict:
    """RSS of the Rerun writer process fed a solved abduction at 1 kHz in real time."""
    from ...review.logger import FILE_BATCH_S, RerunLogger

    file_batch_s = FILE_BATCH_S if file_batch_s is None else file_batch_s
    from ...review.demo import abduction_samples

    cfg = load_muscles(THESIS)[0]
    mv = abduction_samples(cfg, rate_hz=rate_hz, cycles=1.0, top_deg=(80.0,))
    with tempfile.TemporaryDirectory() as tmp:
        log = RerunLogger(os.path.join(tmp, 'writer.rrd'), [cfg], file_batch_s=file_batch_s)
        pid = log.writer_pid
        rss0, cpu0 = proc.proc_stats(pid)
        samples, contours = mv.samples, mv.contours
        n = len(samples)
        rss_t, rss = [], []
        start = time.monotonic()
        j = ci = 0
        while True:
            now = time.monotonic() - start
            if now >= seconds:
                break
            if now >= len(rss):
                rss_t.append(now)
                rss.append(proc.proc_stats(pid)[0])
            due = j / rate_hz
            if due > now:
                time.sleep(due - now)
                continue
            loop, i = divmod(j, n)
            t, status, contact, message, values = samples[i]
            shift = loop * mv.duration
            log.sample(cfg.name, t + shift, status, contact, message, values)
            if i == 0:
                ci = 0
            while ci < len(contours) and contours[ci][0] <= t:
                c = contours[ci]
                log.contour(cfg.name, c[0] + shift, c[1], c[2], c[3])
                ci += 1
            j += 1
        rss1, cpu1 = proc.proc_stats(pid)
        t_run = time.monotonic() - start
        log.close()
        size = sum(os.path.getsize(p) for p in log.paths)
    half = len(rss) // 2
    # RSS moves by a few MiB either way as allocators take and return pages, so beside the
    # difference of two readings the figure is the least-squares slope over the second half
    slope = (
        float(np.polyfit(np.asarray(rss_t[half:]), np.asarray(rss[half:]), 1)[0])
        if len(rss) - half >= 3 else 0.0
    )
    return {
        'seconds': t_run,
        'file_batch_s': file_batch_s,
        'rss_slope_second_half_mib_per_5min': 300.0 * slope,
        'samples': j,
        'rss_start_mib': rss0,
        'rss_end_mib': rss1,
        'rss_growth_second_half_mib': (rss[-1] - rss[half]) if len(rss) > 1 else 0.0,
        'rss_growth_second_half_seconds': (rss_t[-1] - rss_t[half]) if len(rss) > 1 else 0.0,
        'rss_peak_mib': max(rss + [rss1]),
        'cpu_fraction': (cpu1 - cpu0) / t_run,
        'rrd_mb_per_min': size / 1e6 / (t_run / 60.0),
        'files': len(log.paths),
    }


def print_writer(w: dict) -> None:
    print(
        f'Rerun writer process alone, fed a solved 1 kHz abduction for {w["seconds"]:.0f} s '
        f'({w["samples"]} samples, contours at 30 Hz)'
    )
    print(
        f'  RSS {w["rss_start_mib"]:.1f} -> {w["rss_end_mib"]:.1f} MiB (peak '
        f'{w["rss_peak_mib"]:.1f}); growth over the last '
        f'{w["rss_growth_second_half_seconds"]:.0f} s: '
        f'{w["rss_growth_second_half_mib"]:+.2f} MiB (fitted slope '
        f'{w["rss_slope_second_half_mib_per_5min"]:+.2f} MiB per 5 min); '
        f'CPU {100 * w["cpu_fraction"]:.0f} %; .rrd {w["rrd_mb_per_min"]:.1f} MB/min'
    )


def write_abduction_bag(path: str, seconds: float, rate: float = 1000.0,
                        muscles=('deltoid',)) -> int:
    """Write a rosbag2 MCAP bag of the bench's abduction, each muscle's excitation at 100 Hz."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    JS = ts.types['sensor_msgs/msg/JointState']
    Hdr = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    F64 = ts.types['std_msgs/msg/Float64']
    th, vel = abduction(rate, seconds)
    empty = np.array([], dtype=float)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection('/joint_states', JS.__msgtype__, typestore=ts)
        ex = [w.add_connection(f'/{m}/excitation', F64.__msgtype__, typestore=ts)
              for m in muscles]
        for k in range(len(th)):
            ns = 10**9 + int(round(k * 1e9 / rate))
            if k % int(rate / 100) == 0:
                u = 0.5 - 0.5 * math.cos(2 * math.pi * 0.05 * k / rate)
                for c in ex:
                    w.write(c, ns, ts.serialize_cdr(F64(u), F64.__msgtype__))
            msg = JS(Hdr(Time(ns // 10**9, ns % 10**9), ''), ['shoulder_abduction'],
                     np.array([th[k]]), np.array([vel[k]]), empty)
            w.write(js, ns, ts.serialize_cdr(msg, JS.__msgtype__))
    return len(th)


def bench_read(seconds: float, rounds: int = 3) -> dict:
    """
    Measure reading a generated 1 kHz bag: records and JointState decode, side by side.

    Per round, in turn: the MCAP file through ``rosbags``' reader and through
    ``mcap_records``; then the joint topic's messages decoded by ``rosbags``' deserialiser,
    by ``cdr.decode_one`` one by one, and by ``bag.decode_joint_states`` (at once). Medians
    of ``rounds`` rounds, in microseconds a message.
    """
    import shutil

    from ...model.joint_input import joint_sample
    from ...offline import bag, mcap_records
    from ...model.cdr import decode_one

    tmp = tempfile.mkdtemp(prefix='thickwrap_bench_read_')
    try:
        path = os.path.join(tmp, 'abduction')
        write_abduction_bag(path, seconds, muscles=[m.name for m in load_muscles(SHOULDER)])
        mcap = next(os.path.join(path, f) for f in os.listdir(path) if f.endswith('.mcap'))
        everything = set  # wanted(topics): every topic
        ts = bag.typestore()
        times: dict = {k: [] for k in ('rosbags_read', 'records_read', 'rosbags_decode',
                                       'one_by_one_decode', 'at_once_decode')}
        joint = 'shoulder_abduction'

        def deser(raw):
            for _, data in raw:
                m = ts.deserialize_cdr(data, bag.JOINT_STATE)
                joint_sample(m.name, m.position, m.velocity, joint)

        def one(raw):
            for _, data in raw:
                _, _, names, pos, vel = decode_one(data)
                joint_sample(names, pos, vel, joint)

        for _ in range(rounds):
            t0 = time.perf_counter()
            n_all = bag._read_rosbags(path, everything).messages
            t1 = time.perf_counter()
            _, data, _ = mcap_records.read_messages(mcap, everything)
            t2 = time.perf_counter()
            times['rosbags_read'].append((t1 - t0) / n_all)
            times['records_read'].append((t2 - t1) / n_all)
            raw = data['/joint_states']
            for key, fn in (('rosbags_decode', deser), ('one_by_one_decode', one),
                            ('at_once_decode', lambda r: bag.decode_joint_states(r, joint, ts))):
                t0 = time.perf_counter()
                fn(raw)
                times[key].append((time.perf_counter() - t0) / len(raw))
        med = {k: 1e6 * statistics.median(v) for k, v in times.items()}
        return {
            'seconds_of_recording': seconds,
            'messages': n_all,
            'joint_states': len(raw),
            **{f'{k}_us': v for k, v in med.items()},
            'spread_us': {k: [1e6 * min(v), 1e6 * max(v)] for k, v in times.items()},
            'read_ratio': med['records_read'] / med['rosbags_read'],
            'decode_ratio': med['at_once_decode'] / med['rosbags_decode'],
        }
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def print_read(r: dict) -> None:
    print(
        f'reading a generated {r["seconds_of_recording"] / 60:.1f}-minute 1 kHz MCAP bag '
        f'({r["messages"]} messages, {r["joint_states"]} JointStates), us a message, '
        'medians (min-max)'
    )
    for key, label in (('rosbags_read', 'records: rosbags Reader'),
                       ('records_read', 'records: mcap_records'),
                       ('rosbags_decode', 'JointState: rosbags deserialiser'),
                       ('one_by_one_decode', 'JointState: cdr.decode_one'),
                       ('at_once_decode', 'JointState: decode_joint_states')):
        lo, hi = r['spread_us'][key]
        print(f'  {label:34s} {r[key + "_us"]:7.3f}  ({lo:.3f}-{hi:.3f})')
    print(f'  read ratio {r["read_ratio"]:.3f}, decode ratio {r["decode_ratio"]:.3f} '
          '(ours / rosbags)')


def bench_process(seconds: float, config: str = SHOULDER) -> dict:
    """
    ``process`` end to end on the same generated bag: compiled path against the channel.

    The bag drives every muscle of ``config`` (the shoulder preset's two muscles: the middle
    deltoid wraps the head, the supraspinatus runs clear of it).

    Each run reads the bag, answers every sample, and writes the parquet table, the
    summary, review.rrd and the figures into a folder of its own, as the command does.
    """
    import shutil

    from ...offline import process as analysis

    tmp = tempfile.mkdtemp(prefix='thickwrap_bench_process_')
    try:
        path = os.path.join(tmp, 'abduction')
        st = analysis.settings(config)
        n = write_abduction_bag(path, seconds, muscles=[m.name for m in st.muscles])
        analysis.analyse({'time': [0.0, 0.001], 'position': [0.1, 0.1]}, st)  # compile, warm
        out = {'seconds_of_recording': seconds, 'samples': n}
        for name, batch in (('channel', False), ('compiled', None)):
            t0 = time.perf_counter()
            _, rec, res = analysis.analyse(path, st, batch=batch)
            t1 = time.perf_counter()
            analysis.write(os.path.join(tmp, f'out_{name}'), st, rec, res)
            t2 = time.perf_counter()
            out[name] = {
                'total_s': t2 - t0,
                'read_s': rec.read_seconds,
                'answer_s': sum(r.seconds for r in res),
                'write_s': t2 - t1,
                'compiled_samples': {r.name: r.compiled for r in res},
                'samples_per_s': n / (t2 - t0),
            }
        sps, ch = out['compiled']['samples_per_s'], out['channel']['samples_per_s']
        out.update(
            samples_per_s=sps,
            channel_samples_per_s=ch,
            speedup=sps / ch,
            one_hour_1khz_s=3.6e6 / sps,
            channel_one_hour_1khz_s=3.6e6 / ch,
        )
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def print_process(p: dict) -> None:
    print(
        f'process, generated {p["seconds_of_recording"] / 60:.1f}-minute 1 kHz MCAP bag '
        f'({p["samples"]} samples), end to end (read, answer, write parquet, summary, '
        'review.rrd, figures)'
    )
    print('  path                  total s   read s  answer s  write s    samples/s')
    for name in ('channel', 'compiled'):
        x = p[name]
        label = 'one by one (channel)' if name == 'channel' else 'compiled trajectory'
        print(
            f'  {label:20s} {x["total_s"]:8.1f} {x["read_s"]:8.1f} {x["answer_s"]:9.1f} '
            f'{x["write_s"]:8.1f} {x["samples_per_s"]:12.0f}'
        )
    print(
        f'  speedup {p["speedup"]:.2f}x; one hour at 1 kHz: {p["one_hour_1khz_s"] / 60:.1f} min '
        f'(one by one: {p["channel_one_hour_1khz_s"] / 60:.1f} min)'
    )

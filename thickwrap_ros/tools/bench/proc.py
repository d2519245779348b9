"""
What a benchmarked process costs, read from /proc: CPU per thread and per child, and RSS.

``snapshot(pid)`` is read before and after a run; the differences are the figures. The
Rerun writer is a child of the node, started from one of its threads, so children are
found through every thread's ``children`` list.
"""

from __future__ import annotations

import math
import os
import subprocess
import time


def _tasks(pid: int) -> list[str]:
    """Return the thread ids of pid (none once it has gone)."""
    try:
        return os.listdir(f'/proc/{pid}/task')
    except OSError:
        return []


def children(pid: int) -> list[int]:
    """Child process ids of pid, whichever of its threads started them (the Rerun writer)."""
    out = []
    for tid in _tasks(pid):
        try:
            with open(f'/proc/{pid}/task/{tid}/children', encoding='ascii') as fh:
                out += [int(c) for c in fh.read().split()]
        except OSError:
            pass
    return out


def stat_cpu(path: str) -> tuple[str, float]:
    """(command name, user+system CPU seconds) from a /proc .../stat file."""
    with open(path, encoding='ascii', errors='replace') as fh:
        text = fh.read()
    head, tail = text.rsplit(')', 1)
    fields = tail.split()
    return head.split('(', 1)[1], (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def proc_stats(pid: int) -> tuple[float, float]:
    """(RSS in MiB, user+system CPU seconds) of a process."""
    with open(f'/proc/{pid}/status', encoding='ascii') as fh:
        rss = next(int(line.split()[1]) for line in fh if line.startswith('VmRSS')) / 1024.0
    return rss, stat_cpu(f'/proc/{pid}/stat')[1]


def threads(pid: int) -> dict:
    """Thread name -> CPU seconds of every thread of pid (threads of one name summed)."""
    out: dict = {}
    for tid in _tasks(pid):
        try:
            name, cpu = stat_cpu(f'/proc/{pid}/task/{tid}/stat')
        except OSError:
            continue
        out[name] = out.get(name, 0.0) + cpu
    return out


def snapshot(pid: int) -> dict:
    """CPU and RSS of pid, of its children (the Rerun writer) and of its threads."""
    rss, cpu = proc_stats(pid)
    kids = [proc_stats(c) for c in children(pid)]
    return {
        'rss': rss,
        'cpu': cpu,
        'child_rss': sum(k[0] for k in kids),
        'child_cpu': sum(k[1] for k in kids),
        'threads': threads(pid),
    }


def growth(t: list, rss: list, last_s: float) -> float:
    """RSS growth [MiB] between the reading ``last_s`` before the end and the last one."""
    if len(rss) < 2:
        return 0.0
    k = next((i for i, ti in enumerate(t) if ti >= t[-1] - last_s), 0)
    return float(rss[-1] - rss[k])


def wait_rusage(proc: subprocess.Popen, timeout: float) -> float:
    """Wait for proc; return its CPU seconds with its waited-for children (os.wait4)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return ru.ru_utime + ru.ru_stime
        time.sleep(0.05)
    proc.kill()
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return math.nan

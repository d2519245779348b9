"""
Where a Rerun recording goes: the ``rrd_path`` policy, fresh names and roll-over names.

- ``rrd_path: auto`` (the YAML default) means
  ``$ROS_HOME/thickwrap/<fully qualified node name, / as _>_<YYYYmmdd-HHMMSS>.rrd``, beside
  ROS's own logs; ``ROS_HOME`` defaults to ``~/.ros``.
- ``rrd_path: ''`` disables recording.
- Any other value is a path.

An existing file is never touched: :func:`reserve` creates the file exclusively
(``O_CREAT | O_EXCL``), trying ``<stem>.rrd``, ``<stem>_1.rrd``, ``<stem>_2.rrd``, ... so that
two nodes started at once in one folder get two files. Past ``rrd_max_mb`` a recording rolls
over to ``<stem>_001.rrd``, ``<stem>_002.rrd``, ... (:func:`rollover_path`), each reserved the
same way.

:func:`resolve_rrd_path` and :func:`rollover_path` are pure; only :func:`reserve` touches
the file system.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import stat

AUTO = 'auto'
#: Default roll-over size [MB, 10^6 bytes].
DEFAULT_MAX_MB = 1024.0
#: Tries of ``_1``, ``_2``, ... before :func:`reserve` gives up.
MAX_SUFFIX = 10000


def node_file_stem(fully_qualified_name: str) -> str:
    """``/arm/thickwrap_node`` -> ``arm_thickwrap_node`` (the / become _, no leading _)."""
    stem = fully_qualified_name.strip().strip('/').replace('/', '_')
    if not stem:
        raise ValueError(f'node name {fully_qualified_name!r} gives an empty file name')
    return stem


def resolve_rrd_path(
    value: str,
    fully_qualified_name: str,
    now: _dt.datetime,
    environ: dict | None = None,
) -> str | None:
    """
    Return the recording path for the parameter value ``rrd_path``; ``None`` when recording is off.

    ``environ`` stands for ``os.environ`` (``ROS_HOME``, and ``HOME`` for ``~``); ``now`` is
    the local start time that names an ``auto`` file.
    """
    if not isinstance(value, str):
        raise ValueError(f'rrd_path must be a string, got {value!r}')
    value = value.strip()
    if value == '':
        return None
    env = os.environ if environ is None else environ
    if value != AUTO:
        return _expand_user(value, env)
    ros_home = env.get('ROS_HOME') or os.path.join(_home(env), '.ros')
    name = f'{node_file_stem(fully_qualified_name)}_{now.strftime("%Y%m%d-%H%M%S")}.rrd'
    return os.path.join(_expand_user(ros_home, env), 'thickwrap', name)


def max_bytes(rrd_max_mb: float) -> int:
    """Roll-over size in bytes for ``rrd_max_mb`` [MB]; raise ValueError naming the field."""
    if isinstance(rrd_max_mb, bool):
        raise ValueError(f'rrd_max_mb must be a number, got {rrd_max_mb!r}')
    try:
        mb = float(rrd_max_mb)
    except (TypeError, ValueError):
        raise ValueError(f'rrd_max_mb must be a number, got {rrd_max_mb!r}') from None
    if not (math.isfinite(mb) and mb > 0.0):
        raise ValueError(f'rrd_max_mb must be a positive number of megabytes, got {rrd_max_mb!r}')
    return max(1, int(mb * 1e6))


def split_rrd(path: str) -> tuple[str, str]:
    """``/a/b.rrd`` -> (``/a/b``, ``.rrd``); a path without extension gets ``.rrd``."""
    stem, ext = os.path.splitext(path)
    return (stem, ext) if ext else (path, '.rrd')


def suffixed(path: str, k: int) -> str:
    """Return the k-th fresh name of ``path``: k = 0 is the path itself, then ``<stem>_k<ext>``."""
    if k == 0:
        return path
    stem, ext = split_rrd(path)
    return f'{stem}_{k}{ext}'


def rollover_path(first: str, k: int) -> str:
    """Return the k-th roll-over file (k >= 1) of a recording that began at ``first``."""
    if k < 1:
        raise ValueError(f'roll-over index must be >= 1, got {k}')
    stem, ext = split_rrd(first)
    return f'{stem}_{k:03d}{ext}'


def reserve(path: str) -> str:
    """
    Create a new empty file at ``path`` or at the first free ``<stem>_k``; return its path.

    Creates the parent directory. A character device (``/dev/null``, ``/dev/full``) is a
    sink, not a file to keep: it is returned as it is, and writing it tells what it takes.
    Any other path that exists but is not a regular file (a folder, a FIFO) is refused.
    Exclusive creation makes the choice safe against another process choosing at the same
    moment. Raises ``OSError`` when nothing can be created.
    """
    if os.path.exists(path) and not os.path.isfile(path):
        if stat.S_ISCHR(os.stat(path).st_mode):
            return path
        raise IsADirectoryError(f'{path} exists and is not a regular file')
    parent = os.path.dirname(os.path.abspath(path))
    above = parent
    while not os.path.exists(above):
        above = os.path.dirname(above)
    if not os.path.isdir(above):
        raise NotADirectoryError(f'{above} is not a folder')
    os.makedirs(parent, exist_ok=True)
    for k in range(MAX_SUFFIX):
        candidate = suffixed(path, k)
        try:
            fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        os.close(fd)
        return candidate
    raise FileExistsError(f'{path}: {MAX_SUFFIX} numbered files exist already')


def _home(env) -> str:
    return env.get('HOME') or os.path.expanduser('~')


def _expand_user(path: str, env) -> str:
    if path == '~' or path.startswith('~/'):
        return _home(env) + path[1:]
    return path

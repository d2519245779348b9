"""
numba's ``njit`` where numba is installed, the identity where it is not.

``JIT`` tells which: with numba installed (and THICKWRAP_NO_JIT unset) the functions marked
``@jit`` are compiled on first call and cached on disk; without it the same functions run as
plain Python, and the solver takes the reference path (scipy's ``solve_ivp`` for the inner
integration, ``wrap.integrate``).

Every compiled function but those numba writes into their callers (``jit_inline``) is
listed in ``KERNELS``, so that :func:`uncached` can tell, before any of them runs, which
ones numba would have to compile (no cache file, or one written for other sources, another
numba or another machine).

numba checks a cached function against its own source file only, while a compiled function
also bakes in the compiled functions and the constants it takes from other modules. Every
kernel's cache entry is therefore stamped with the contents of all the modules of this
package (``SOURCES_STAMP``): a change to any of them recompiles every kernel.
"""

from __future__ import annotations

import glob
import hashlib
import os


def sources_stamp(folder: str = os.path.dirname(__file__)) -> str:
    """Return a digest of the contents of every module below ``folder`` (the solver package)."""
    digest = hashlib.sha256()
    for path in sorted(glob.glob(os.path.join(folder, '**', '*.py'), recursive=True)):
        with open(path, 'rb') as fh:
            name = os.path.relpath(path, folder).encode()
            digest.update(name + b'\0' + fh.read() + b'\0')
    return digest.hexdigest()


#: Digest of the solver package's sources, part of every kernel's cache stamp.
SOURCES_STAMP = sources_stamp()

#: Every function compiled with ``@jit`` in this process (numba dispatchers), in import order.
KERNELS: list = []

try:  # numba is optional: the reference path needs only numpy and scipy
    if os.environ.get('THICKWRAP_NO_JIT'):
        raise ImportError('disabled by THICKWRAP_NO_JIT')
    import numba

    JIT = True

    def _stamped(dispatcher):
        """Stamp the dispatcher's cache entries with SOURCES_STAMP; return it."""
        try:  # numba's private cache API: the stamp its index is checked against
            entry = dispatcher._cache._cache_file
            entry._source_stamp = (entry._source_stamp, SOURCES_STAMP)
        except AttributeError:  # another numba: only its own file's stamp is checked
            pass
        return dispatcher

    def jit(fn):
        """Compile fn in nopython mode, cached on disk, without fast-math."""
        dispatcher = _stamped(numba.njit(cache=True, fastmath=False)(fn))
        KERNELS.append(dispatcher)
        return dispatcher

    def jit_inline(fn):
        """
        ``jit``, and written into every compiled caller by numba itself (inline='always').

        For the small functions of an inner loop that LLVM leaves as calls (it inlines by
        size, and numba's error paths make a function look large), where the call costs
        as much as the arithmetic (``lean._stage``, ``docs/performance.md``). Not in
        ``KERNELS``: it is compiled into its callers, whose cache entries cover its source,
        and on its own only when Python calls it.
        """
        return _stamped(numba.njit(cache=True, fastmath=False, inline='always')(fn))

except ImportError:
    JIT = False

    def jit(fn):
        """Return fn unchanged (numba is not there)."""
        return fn

    jit_inline = jit


def name(kernel) -> str:
    """Return ``module.function`` of a compiled function."""
    return f'{kernel.py_func.__module__}.{kernel.py_func.__qualname__}'


def is_cached(kernel) -> bool:
    """Tell whether numba's disk cache holds a compiled version of ``kernel``'s current source."""
    try:
        return bool(kernel._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba's private cache API; unknown means not cached
        return False


def uncached() -> list[str]:
    """Return the names of the loaded kernels that numba would compile on their first call."""
    return [name(k) for k in KERNELS if not is_cached(k)]

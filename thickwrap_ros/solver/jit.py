"""
numba's ``njit`` where numba is installed, the identity where it is not.

``JIT`` tells which: with numba installed (and THICKWRAP_NO_JIT unset) the functions marked
``@jit`` are compiled on first call and cached on disk; without it the same functions run as
plain Python, and the solver takes the reference path (scipy's ``solve_ivp`` for the inner
integration, ``wrap.integrate``).
"""

from __future__ import annotations

import os

try:  # numba is optional: the reference path needs only numpy and scipy
    if os.environ.get('THICKWRAP_NO_JIT'):
        raise ImportError('disabled by THICKWRAP_NO_JIT')
    import numba

    JIT = True

    def jit(fn):
        """Compile fn in nopython mode, cached on disk, without fast-math."""
        return numba.njit(cache=True, fastmath=False)(fn)

except ImportError:
    JIT = False

    def jit(fn):
        """Return fn unchanged (numba is not there)."""
        return fn

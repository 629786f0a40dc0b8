"""The one place numba options are set (stumpy/config.py style).

fastmath leaves out nnan and ninf: the kernel detects non-finite states and reports
them as the outcome "error", which those flags would let LLVM optimise away.
error_model="numpy" makes x/0 give inf/nan instead of raising inside the loop.
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn"}
JIT = dict(cache=True, fastmath=FASTMATH, error_model="numpy", nogil=True)



def njit(fn=None, **kw):
    """`numba.njit` with the project's options (overridable per function)."""
    opts = dict(JIT, **kw)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)

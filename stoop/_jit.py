"""The one place numba options are set (stumpy/config.py style).

fastmath leaves out nnan and ninf: the kernel detects non-finite states and reports
them as the outcome "error", which those flags would let LLVM optimise away.
error_model="numpy" makes x/0 give inf/nan instead of raising inside the loop.
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn"}
JIT = dict(cache=True, fastmath=FASTMATH, error_model="numpy", nogil=True)


#: For the few helpers that only group other calls, inlined at numba IR level:
#: the kernel then compiles to the same expression sequence as the
#: hand-written code it replaced, so fastmath `contract` fuses the same multiply-adds and
#: the results stay bit-identical to the kernels recorded in stoop.compat. Compiled as
#: separate functions they changed last bits (measured: ~1e-15 relative, tests/test_compat.py).
INLINE = dict(inline="always")


#: What the physics functions are inlined into: every function of a module named here, or
#: one function named "module.qualname" (a probe adds its lane loops).
LANE_CALLERS = {"stoop.kernels.lanes"}


def _into_lanes(expr, caller, callee) -> bool:
    """numba's inline cost model: inline a physics function at IR level only into a
    function of LANE_CALLERS (the lanes kernel's loops over lanes must be call-free to
    vectorise); everywhere else it stays a separately compiled call, as before."""
    fid = caller.func_id
    return fid.modname in LANE_CALLERS or f"{fid.modname}.{fid.func_qualname}" in LANE_CALLERS


#: For the physics functions (stoop/physics/): one source, two drivers. The scalar kernel
#: calls them as before (same bits); the lanes kernel inlines them into its lane loops.
PHYS = dict(inline=_into_lanes)


def njit(fn=None, **kw):
    """`numba.njit` with the project's options (overridable per function)."""
    opts = dict(JIT, **kw)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)

"""An atomic counter for njit code: the lanes kernel's shared queue of engagements.

numba has atomics for CUDA only; on the CPU an LLVM ``atomicrmw add`` does the job. The
threads of one prange loop take engagements from one counter, so a thread that the
machine slows down takes fewer of them instead of holding up the batch.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload


def fetch_add(counter, value):
    """counter[0] += value, atomically when compiled; returns the value before (C11
    atomic_fetch_add). Interpreted (NUMBA_DISABLE_JIT), prange runs serially."""
    old = counter[0]
    counter[0] += value
    return old


@intrinsic
def _atomic_fetch_add(typingctx, counter, value):
    """LLVM atomicrmw add on counter[0], relaxed order: the counter guards no other memory."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64
            and counter.ndim == 1 and isinstance(value, types.Integer)):
        return None
    sig = types.int64(counter, value)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary,
                                       [context.get_constant(types.intp, 0)])
        add = context.cast(builder, args[1], signature.args[1], types.int64)
        return builder.atomic_rmw("add", ptr, add, "monotonic")

    return sig, codegen


@overload(fetch_add, inline="always")
def _fetch_add_jit(counter, value):
    return lambda counter, value: _atomic_fetch_add(counter, value)


__all__ = ["fetch_add"]

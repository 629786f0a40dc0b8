"""libm's atan2, cube root and sincos, the default transcendentals of the physics functions.

The few physics functions that need a transcendental take it as an argument (default:
these): the scalar kernel runs them with libm, the lanes kernel (stoop.kernels.lanes)
with stoop.kernels.lanemath's branch-free versions, which LLVM can vectorise. numba
specialises a function on the dispatcher it is handed, so the call is static either way.
Inlined at numba IR level: the callers compile to the libm call they made before.
"""

from __future__ import annotations

import math

from stoop._jit import INLINE, njit


@njit(**INLINE)
def atan2(y, x):
    """libm atan2(y, x)."""
    return math.atan2(y, x)


@njit(**INLINE)
def cbrt(x):
    """x^(1/3) by libm pow (x ≥ 0)."""
    return x ** (1.0 / 3.0)


@njit(**INLINE)
def sincos(x):
    """(sin x, cos x) by libm."""
    return math.sin(x), math.cos(x)

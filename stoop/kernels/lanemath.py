"""Vectorisable atan2, cube root and sincos for a lanes kernel (issue #13, route b).

The llvmlite wheels have no vector math library (SVML not operational, numba#10404;
``-vector-library=LIBMVEC-X86`` did not map atan2/sin), so a loop over lanes that calls
libm stays scalar. These are written in plain arithmetic and selects, inlined at numba
IR level, so that LLVM can vectorise a branch-free lane loop that uses them (zmm on
AVX-512; benchmarks/lane_simd_probe.py, tests/test_lanemath.py).

Accuracy against libm, checked by tests/test_lanemath.py: atan2 ≤ 2 ulp over |y|, |x| in
[1e-9, 1e9], every quadrant, signed zeros as libm; cbrt ≤ 1 ulp over [1e-300, 1e300];
sincos ≤ 1 ulp for |x| ≤ 0.2 (a step's roll increment ω dt), ≤ 2 ulp for |x| ≤ 1e3.
Not used by the scalar kernel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import intrinsic, overload

from stoop._jit import JIT, njit

#: numba IR-level inlining: a call left in a lane loop stops LLVM's vectoriser.
LANE = dict(JIT, inline="always")


def _reinterpret(src: str, dst: str, doc: str):
    """The function giving the `dst` value with the bits of a `src` value (numpy dtype
    names). Compiled, a bitcast (an intrinsic: one register move, which vectorises); as
    plain Python (NUMBA_DISABLE_JIT, the coverage run of stoop.fingerprint), a numpy view."""
    src_np, dst_np = getattr(np, src), getattr(np, dst)
    src_nb, dst_nb = getattr(types, src), getattr(types, dst)

    def reinterpret(x):
        return src_np(x).view(dst_np)

    reinterpret.__doc__ = doc

    @intrinsic
    def bitcast(typingctx, x):
        if x != src_nb:
            return None

        def codegen(context, builder, sig, args):
            return builder.bitcast(args[0], context.get_value_type(dst_nb))

        return dst_nb(x), codegen

    @overload(reinterpret, inline="always")
    def _compiled(x):
        return lambda x: bitcast(x)

    return reinterpret


f64_bits = _reinterpret("float64", "int64", "The IEEE-754 bits of a float64 as int64.")
bits_f64 = _reinterpret("int64", "float64",
                        "The float64 with IEEE-754 bits `i` (inverse of `f64_bits`).")
#: a lane's random stream (uint64) kept in a row of float64 state, and read back
u64_f64 = _reinterpret("uint64", "float64", "The float64 with the bits of a uint64.")
f64_u64 = _reinterpret("float64", "uint64", "The uint64 with the bits of a float64.")


@njit(**LANE)
def cbrt(x):
    """x^(1/3) for finite x > 0: a bit-level guess of x^(-1/3), 5 Newton steps, x r², and
    one correction of that by its residual (x - c³)/(3 c²) with 1/c² ≈ r²."""
    r = bits_f64(np.int64(0x553EF0FF289DD796 - f64_bits(x) / 3.0))  # within a few %
    for _ in range(5):  # r <- r (4 - x r³)/3: division-free, quadratic convergence
        r = r * (4.0 - x * r * r * r) * (1.0 / 3.0)
    c = x * r * r
    return c + (x - c * c * c) * (r * r * (1.0 / 3.0))


@njit(**LANE)
def atan2(y, x):
    """atan2(y, x): Cephes atan on |y|/|x| with one division, quadrant by select."""
    ay = abs(y)
    ax = abs(x)
    big = ay > 2.41421356237309504880 * ax  # |y/x| > tan(3π/8): atan = π/2 - atan(|x/y|)
    mid = ay > 0.66 * ax  # otherwise π/4 + atan((t - 1)/(t + 1))
    num = -ax if big else (ay - ax if mid else ay)
    den = ay if big else (ay + ax if mid else ax)
    den = 1.0 if den == 0.0 else den  # atan2(±0, ±0): |angle| 0 or π as libm
    t = num / den
    z = t * t
    pz = (((-8.750608600031904122785e-01 * z - 1.615753718733365076637e01) * z
           - 7.500855792314704667340e01) * z - 1.228866684490136173410e02) * z \
        - 6.485021904942025371773e01
    qz = ((((z + 2.485846490142306297962e01) * z + 1.650270098316988542046e02) * z
           + 4.328810604912902668951e02) * z + 4.853903996359136964868e02) * z \
        + 1.945506571482613964425e02
    a = t * z * pz / qz + t
    base = 1.5707963267948966 if big else (0.7853981633974483 if mid else 0.0)
    more = 6.123233995736765886130e-17 if big else (3.061616997868383e-17 if mid else 0.0)
    a = base + (a + more)
    a = math.pi - a if math.copysign(1.0, x) < 0.0 else a  # x < 0 or x = -0
    return -a if math.copysign(1.0, y) < 0.0 else a


@njit(**LANE)
def sincos(x):
    """(sin x, cos x): x - k π/2 in three parts (|x| ≤ 1e5), Taylor series on [-π/4, π/4]."""
    k = math.floor(x * 0.6366197723675814 + 0.5)
    # π/2 as fdlibm's pio2_1 + pio2_2 + pio2_3 (33 + 33 + 53 bits): k pio2_1, k pio2_2 exact
    r = (x - k * 1.57079632673412561417e00) - k * 6.07710050630396597660e-11
    r = r - k * 2.02226624871116645580e-21
    z = r * r
    s = r + r * z * (-1.0 / 6 + z * (1.0 / 120 + z * (-1.0 / 5040 + z * (1.0 / 362880 + z * (
        -1.0 / 39916800 + z * (1.0 / 6227020800 + z * (-1.0 / 1307674368000
        + z * (1.0 / 355687428096000))))))))
    c = 1.0 - 0.5 * z + z * z * (1.0 / 24 + z * (-1.0 / 720 + z * (1.0 / 40320 + z * (
        -1.0 / 3628800 + z * (1.0 / 479001600 + z * (-1.0 / 87178291200
        + z * (1.0 / 20922789888000)))))))
    q = k - 4.0 * math.floor(k * 0.25)  # quadrant 0..3
    sn = c if q == 1.0 else (-s if q == 2.0 else (-c if q == 3.0 else s))
    cs = -s if q == 1.0 else (-c if q == 2.0 else (s if q == 3.0 else c))
    return sn, cs

"""stoop.kernels.lanemath against libm, and that a lane loop using it is vectorised."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from stoop._jit import JIT, njit
from stoop.kernels import lanemath

RNG = np.random.default_rng(2018)
#: not cached: inspect_asm needs this process's compilation
NOCACHE = dict(JIT, cache=False)


@njit(**NOCACHE)
def _atan2_all(y, x, out):
    for i in range(y.shape[0]):
        out[i] = lanemath.atan2(y[i], x[i])


@njit(**NOCACHE)
def _cbrt_all(x, out):
    for i in range(x.shape[0]):
        out[i] = lanemath.cbrt(x[i])


@njit(**NOCACHE)
def _sincos_all(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = lanemath.sincos(x[i])


def _ulp_error(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.abs(got - want) / np.spacing(np.abs(want))


def test_atan2_within_2_ulp_of_libm_in_every_quadrant() -> None:
    n = 200_000
    y = RNG.choice([-1.0, 1.0], n) * np.exp(RNG.uniform(math.log(1e-9), math.log(1e9), n))
    x = RNG.choice([-1.0, 1.0], n) * np.exp(RNG.uniform(math.log(1e-9), math.log(1e9), n))
    # and the branch points of the reduction: |y/x| near 0.66 and tan(3π/8)
    t = np.concatenate([0.66 * (1 + RNG.uniform(-1e-6, 1e-6, 1000)),
                        2.41421356237309504880 * (1 + RNG.uniform(-1e-6, 1e-6, 1000))])
    y, x = np.concatenate([y, t, -t]), np.concatenate([x, np.ones(2000), -np.ones(2000)])
    got = np.empty_like(y)
    _atan2_all(y, x, got)
    assert _ulp_error(got, np.arctan2(y, x)).max() <= 2.0


def test_atan2_special_cases_as_libm() -> None:
    y = np.array([0.0, -0.0, 0.0, -0.0, 1.0, -1.0, 0.0, 0.0, 3.0, -3.0])
    x = np.array([0.0, 0.0, -0.0, -0.0, 0.0, 0.0, 2.0, -2.0, -0.0, -0.0])
    got = np.empty_like(y)
    _atan2_all(y, x, got)
    want = np.arctan2(y, x)
    assert got.tobytes() == want.tobytes()  # signs of zero and ±π included


def _true_cbrt(x: np.ndarray) -> np.ndarray:
    """x^(1/3) to better than 0.01 ulp of a double: the reference is not np.cbrt, which is
    glibc's cbrt (up to 3.3 ulp off, measured on an AMD EPYC) where numpy has no SVML
    (AVX-512) kernel. Long double cbrt where it has more bits, else Decimal (slow, so few)."""
    if np.finfo(np.longdouble).nmant >= 63:
        return np.cbrt(x.astype(np.longdouble))
    import decimal

    ctx = decimal.Context(prec=40)
    third = ctx.divide(decimal.Decimal(1), decimal.Decimal(3))
    return np.array([float(ctx.power(decimal.Decimal(float(v)), third)) for v in x])


def test_cbrt_within_1_ulp_over_the_double_range() -> None:
    n = 200_000 if np.finfo(np.longdouble).nmant >= 63 else 5000
    x = np.exp(RNG.uniform(math.log(1e-300), math.log(1e300), n))
    got = np.empty_like(x)
    _cbrt_all(x, got)
    want = _true_cbrt(x)
    err = np.abs(got - want) / np.spacing(np.abs(want.astype(np.float64)))
    assert float(err.max()) <= 1.0
    k = np.arange(1.0, 2000.0)  # exact cubes
    got = np.empty_like(k)
    _cbrt_all(k**3, got)
    assert _ulp_error(got, k).max() <= 1.0


@pytest.mark.parametrize(("scale", "ulps"), [(0.2, 1.0), (4.0, 2.0), (1e3, 2.0)])
def test_sincos_within_ulps_of_libm(scale: float, ulps: float) -> None:
    # |x| <= 0.2: the e_z' rotation of one step, by ω dt; the wider ranges for the rest
    x = RNG.uniform(-scale, scale, 100_000)
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos_all(x, s, c)
    assert _ulp_error(s, np.sin(x)).max() <= ulps
    assert _ulp_error(c, np.cos(x)).max() <= ulps


def test_a_lane_loop_using_them_is_vectorised() -> None:
    # no call left in the loop and packed double arithmetic: the point of the module
    y, x = RNG.normal(size=(2, 64))
    out = np.empty(64)
    _atan2_all(y, x, out)
    _cbrt_all(np.abs(x) + 1.0, out)
    for f in (_atan2_all, _cbrt_all):
        asm = f.inspect_asm(f.signatures[0])
        assert re.search(r"v(div|mul|fmadd\d+)pd\s+[^\n]*%[yz]mm", asm), f.__name__


@njit(**JIT)
def _through_a_float_row(u):
    """Each uint64 stored as float64 bits in an array and read back (the lanes kernel's
    control-error stream in its state array S)."""
    row = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        row[i] = lanemath.u64_f64(u[i])
    out = np.empty_like(u)
    for i in range(u.shape[0]):
        out[i] = lanemath.f64_u64(row[i])
    return out


def test_a_random_stream_survives_a_float64_row_bit_for_bit() -> None:
    # NaN and infinity patterns (quiet and signalling), ±0, and random states
    special = [0x7FF8000000000001, 0x7FF0000000000001, 0xFFF0000000000001, 0x7FF0000000000000,
               0x8000000000000000, 0, 1, 2**64 - 1]
    rng = np.random.default_rng(1)
    u = np.concatenate([np.array(special, np.uint64),
                        rng.integers(0, 2**64 - 1, 1000, dtype=np.uint64, endpoint=True)])
    assert np.array_equal(_through_a_float_row(u), u)  # compiled
    assert all(lanemath.f64_u64(lanemath.u64_f64(x)) == x for x in u[:20])  # plain numpy

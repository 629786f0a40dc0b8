"""3-vectors as tuples of float64: no allocation, kept in registers by LLVM."""

from __future__ import annotations

import math

from stoop._jit import PHYS, njit


@njit(**PHYS)
def add(a, b):
    """a + b."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**PHYS)
def sub(a, b):
    """a - b."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**PHYS)
def scale(a, s):
    """s a."""
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(**PHYS)
def axpy(s, a, b):
    """s a + b."""
    return (s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2])


@njit(**PHYS)
def dot(a, b):
    """a · b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**PHYS)
def cross(a, b):
    """a × b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**PHYS)
def norm(a):
    """|a|."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(**PHYS)
def unit(a):
    """a / |a| (a must be non-zero)."""
    return scale(a, 1.0 / norm(a))


@njit(**PHYS)
def reject(a, n):
    """Component of a normal to the unit vector n."""
    return axpy(-dot(a, n), n, a)


@njit(**PHYS)
def any_perpendicular(n):
    """A unit vector normal to the unit vector n."""
    if abs(n[0]) < 0.9:
        return unit(cross(n, (1.0, 0.0, 0.0)))
    return unit(cross(n, (0.0, 1.0, 0.0)))


@njit(**PHYS)
def rotate(v, axis, angle, sincos):
    """Rotate v about the unit vector `axis` by `angle` (Rodrigues)."""
    s, c = sincos(angle)
    k = dot(axis, v) * (1.0 - c)
    w = cross(axis, v)
    return (
        v[0] * c + w[0] * s + axis[0] * k,
        v[1] * c + w[1] * s + axis[1] * k,
        v[2] * c + w[2] * s + axis[2] * k,
    )

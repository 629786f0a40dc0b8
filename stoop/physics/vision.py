"""Falcon vision: noisy line of sight and its rate (Eq 9-11, MODEL §6)."""

from __future__ import annotations

import math

from stoop.physics._jit import njit
from stoop.physics.vec import any_perpendicular, axpy, cross, dot, norm, scale
from stoop.rng import next_uniform


@njit
def noisy_line_of_sight(r_d, xi, state):
    """r̃_d = r_d + ε |r_d|, ε ⊥ r_d, |ε| ~ U(0, ξ), direction uniform (Eq 10).

    Returns (r̃_d, new rng state). Always consumes two draws, so the stream
    stays aligned whatever ξ is.
    """
    state, u1 = next_uniform(state)
    state, u2 = next_uniform(state)
    r = norm(r_d)
    if xi == 0.0 or r == 0.0:
        return r_d, state
    n = scale(r_d, 1.0 / r)
    e1 = any_perpendicular(n)
    e2 = cross(n, e1)
    mag = xi * u1 * r
    ang = 2.0 * math.pi * u2
    eps = axpy(mag * math.cos(ang), e1, scale(e2, mag * math.sin(ang)))
    return (r_d[0] + eps[0], r_d[1] + eps[1], r_d[2] + eps[2]), state


@njit
def line_of_sight_rate(r_d, v_d):
    """λ = r_d × v_d / |r_d|² (Eq 9)."""
    r2 = dot(r_d, r_d)
    if r2 == 0.0:
        return (0.0, 0.0, 0.0)
    return scale(cross(r_d, v_d), 1.0 / r2)

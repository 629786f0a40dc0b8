"""Falcon vision: noisy line of sight and its rate (Eq 9-11, MODEL §6)."""

from __future__ import annotations

import math

from stoop._jit import njit
from stoop.codes import NOISE_DIRECTION_ONLY, NOISE_OWN_VELOCITY, NOISE_RATE_BOUNDED
from stoop.physics.vec import any_perpendicular, axpy, cross, dot, norm, scale, sub
from stoop.rng import next_uniform


@njit
def error_bound(xi, tau, tau0, noise):
    """Bound on |ε|: ξ τ/τ₀ for "rate_bounded" (MODEL §6), ξ for every other reading."""
    if noise == NOISE_RATE_BOUNDED:
        return xi * (tau / tau0)
    return xi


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
        return (0.0, 0.0, 0.0)  # guard: the falcon on the prey is a catch before this
    return scale(cross(r_d, v_d), 1.0 / r2)


@njit
def sampled_relative_velocity(noise, rt, rt_prev, r_d, r_prev, x_f, x_prev, interval):
    """v_d over one sample interval (Eq 11, MODEL §6 readings).

    From the two noisy sightings (rate_bounded, per_sample), from the true relative
    positions (direction_only), or from the falcon's own displacement (own_velocity:
    the line-of-sight rate of a stationary target).
    """
    if noise == NOISE_OWN_VELOCITY:
        d = sub(x_f, x_prev)
    elif noise == NOISE_DIRECTION_ONLY:
        d = sub(r_d, r_prev)
    else:
        d = sub(rt, rt_prev)
    return scale(d, 1.0 / interval)

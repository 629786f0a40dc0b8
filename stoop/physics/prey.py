"""Prey forcing functions: straight, smooth, jinking (Eq 13-16, Table 3, MODEL §7)."""

from __future__ import annotations

import math

from stoop.physics._jit import njit
from stoop.physics.aero import max_lift
from stoop.physics.vec import axpy, cross, dot, norm, scale, unit
from stoop.rng import next_uniform
from stoop.species import S_G, S_M


@njit
def max_normal_acceleration(p, v, rule):
    """a_max = sqrt(max(0, (L_max/m)² - g²)), L_max of the mode rule (MODEL §7)."""
    a = max_lift(p, v, rule) / p[S_M]
    g = p[S_G]
    return math.sqrt(max(0.0, a * a - g * g))


@njit
def random_direction(state, elev_max_deg):
    """Unit vector, azimuth U(0, 2π), elevation U(-e, e) degrees. Returns (vec, state)."""
    state, u1 = next_uniform(state)
    state, u2 = next_uniform(state)
    az = 2.0 * math.pi * u1
    el = math.radians(elev_max_deg) * (2.0 * u2 - 1.0)
    ce = math.cos(el)
    return (ce * math.cos(az), ce * math.sin(az), math.sin(el)), state


@njit
def straight_command(heading, ex, a_max):
    """Straight flight: steer towards a fixed heading d (Sec C.1, MODEL §7)."""
    w = axpy(-dot(heading, ex), ex, heading)
    if dot(heading, ex) < 0.0:
        nw = norm(w)
        if nw > 1e-12:
            w = scale(w, 1.0 / nw)
    return scale(w, a_max)


@njit
def horizontal_normal(ex, ey):
    """h = normalise(e_x' × e_z) (Eq 14); e_y' when flying vertically."""
    h = cross(ex, (0.0, 0.0, 1.0))
    nh = norm(h)
    if nh < 1e-12:
        return ey
    return scale(h, 1.0 / nh)


@njit
def smooth_command(side, t, kappa, ex, ey, a_max, c1, c2, c3, c4):
    """Smooth turning a* = s h (c1 sin(c2 t) + c1)^c3 a_max - c4 κ e_z (Eq 13)."""
    h = horizontal_normal(ex, ey)
    mag = side * (c1 * math.sin(c2 * t) + c1) ** c3 * a_max
    a = scale(h, mag)
    return (a[0], a[1], a[2] - c4 * kappa)


@njit
def first_switch_time(state, rate):
    """Time of the first direction switch of a Poisson process of `rate` (1/s)."""
    state, u = next_uniform(state)
    return -math.log(1.0 - u) / rate, state


@njit
def jink_update(q, state, t, t_switch, rate, c8, c9):
    """Eq 16: q <- normalise(c8 q + (1 - c8) Q) when a switch falls in the step ending at t.

    Switches are the events of a Poisson process with rate -ln(1 - c5)/1e-4 s, so a
    step of length dt holds at least one with probability 1 - (1 - c5)^(dt/1e-4),
    as MODEL §7 prescribes, and the switch times do not depend on dt: trajectories
    converge as dt shrinks (paper Table 5). Several events in one step give one
    update with the last Q; each event consumes its draws so streams stay aligned.
    Returns (q, state, next switch time).
    """
    if t_switch > t:
        return q, state, t_switch
    big_q = q
    while t_switch <= t:
        big_q, state = random_direction(state, c9)
        state, u = next_uniform(state)
        t_switch += -math.log(1.0 - u) / rate
    m = axpy(c8, q, scale(big_q, 1.0 - c8))
    if norm(m) > 1e-12:
        q = unit(m)
    return q, state, t_switch


@njit
def jinking_command(q, kappa, a_max, c6, c7):
    """Non-smooth turning a* = c6 a_max q - c7 κ e_z (Eq 15)."""
    a = scale(q, c6 * a_max)
    return (a[0], a[1], a[2] - c7 * kappa)

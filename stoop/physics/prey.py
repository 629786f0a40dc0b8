"""Prey forcing functions: straight, smooth, jinking (Eq 13-16, Table 3, MODEL §7).

`coef` is the packed c1..c9 of Table 3 (a view of the kernel's model array), read
through the indices K_C1..K_C9. The forcing state of one engagement is the heading d
(straight), the side s (smooth), the jinking direction q and the next switch time.
"""

from __future__ import annotations

import math

from stoop._jit import INLINE, PHYS, njit
from stoop.codes import MOTION_SMOOTH, MOTION_STRAIGHT
from stoop.physics.aero import max_lift
from stoop.physics.vec import axpy, cross, dot, norm, scale, unit
from stoop.rng import next_uniform
from stoop.species import S_G, S_M


@njit(**PHYS)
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


@njit(**PHYS)
def straight_command(heading, ex, a_max):
    """Straight flight: steer towards a fixed heading d (Sec C.1, MODEL §7)."""
    w = axpy(-dot(heading, ex), ex, heading)
    if dot(heading, ex) < 0.0:
        nw = norm(w)
        if nw > 1e-12:  # guard: else the heading is exactly behind (w = 0)
            w = scale(w, 1.0 / nw)
    return scale(w, a_max)


@njit(**PHYS)
def horizontal_normal(ex, ey):
    """h = normalise(e_x' × e_z) (Eq 14); e_y' when flying vertically."""
    h = cross(ex, (0.0, 0.0, 1.0))
    nh = norm(h)
    if nh < 1e-12:
        return ey  # guard: the prey flying exactly vertically
    return scale(h, 1.0 / nh)


@njit(**INLINE)
def smooth_turn(t, c1, c2, c3):
    """The smooth turn's time factor (c1 sin(c2 t) + c1)^c3 (Eq 13), by libm."""
    return (c1 * math.sin(c2 * t) + c1) ** c3


@njit(**INLINE)
def given_turn(f, c1, c2, c3):
    """`smooth_turn`'s stand-in for a caller that computed the factor f itself (stoop.kernels.lanes:
    per lane, by `smooth_turn`, out of its vector loop) and passes it in place of t."""
    return f


@njit(**PHYS)
def smooth_command(side, t, kappa, ex, ey, a_max, c1, c2, c3, c4, turn):
    """Smooth turning a* = s h (c1 sin(c2 t) + c1)^c3 a_max - c4 κ e_z (Eq 13); the time
    factor is turn(t, c1, c2, c3): `smooth_turn`, or `given_turn` with t the factor."""
    h = horizontal_normal(ex, ey)
    mag = side * turn(t, c1, c2, c3) * a_max
    a = scale(h, mag)
    return (a[0], a[1], a[2] - c4 * kappa)


@njit
def first_switch_time(state, rate):
    """Time of the first direction switch of a Poisson process of `rate` (1/s)."""
    state, u = next_uniform(state)
    return -math.log(1.0 - u) / rate, state


@njit
def switch_start(state, rate):
    """(first switch time, state): drawn for a finite rate; 0 for c5 = 1; never for c5 = 0."""
    if rate > 0.0 and math.isfinite(rate):
        return first_switch_time(state, rate)
    return (0.0 if rate > 0.0 else math.inf), state


@njit
def forcing_start(state, c9):
    """Heading d (Sec C.1), side s = ±1 (Eq 13) and jinking q (Eq 16) at t = 0 (MODEL §8).

    Returns (d, s, q, state); the draws follow the prey's start velocity on its stream.
    """
    heading, state = random_direction(state, 2.5)
    state, u_side = next_uniform(state)
    side = 1.0 if u_side < 0.5 else -1.0
    q, state = random_direction(state, c9)
    return heading, side, q, state


@njit(**INLINE)
def mix_direction(q, big_q, c8):
    """normalise(c8 q + (1 - c8) Q) (Eq 16); q unchanged when the mix has no direction."""
    m = axpy(c8, q, scale(big_q, 1.0 - c8))
    if norm(m) > 1e-12:
        return unit(m)
    return q  # guard: c8 q and (1 - c8) Q exactly opposite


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
    return mix_direction(q, big_q, c8), state, t_switch


@njit(**INLINE)
def jink_step(q, state, t, t_switch, rate, c8, c9):
    """Eq 16 in the step ending at t: Poisson switches (`jink_update`), or every step if c5 = 1.

    Returns (q, state, next switch time).
    """
    if math.isfinite(rate):
        return jink_update(q, state, t, t_switch, rate, c8, c9)
    big_q, state = random_direction(state, c9)  # c5 = 1: a switch every step
    return mix_direction(q, big_q, c8), state, t_switch


@njit(**PHYS)
def jinking_command(q, kappa, a_max, c6, c7):
    """Non-smooth turning a* = c6 a_max q - c7 κ e_z (Eq 15)."""
    a = scale(q, c6 * a_max)
    return (a[0], a[1], a[2] - c7 * kappa)


K_C1, K_C2, K_C3, K_C4, K_C5, K_C6, K_C7, K_C8, K_C9 = range(9)


@njit(**PHYS)
def prey_command(pp, coef, motion, mode_rule, t, z, ex, ey, speed, heading, side, q, turn):
    """The prey's commanded acceleration a* of its motion (Eq 13-16, MODEL §7); `turn`
    gives smooth motion's time factor (`smooth_command`)."""
    a_max = max_normal_acceleration(pp, speed, mode_rule)
    return motion_command(a_max, coef, motion, t, z, ex, ey, heading, side, q, turn)


@njit(**PHYS)
def motion_command(a_max, coef, motion, t, z, ex, ey, heading, side, q, turn):
    """a* of the prey's motion at its a_max (`max_normal_acceleration`; Eq 13-16)."""
    if motion == MOTION_STRAIGHT:
        return straight_command(heading, ex, a_max)
    if motion == MOTION_SMOOTH:
        return smooth_command(
            side, t, z, ex, ey, a_max, coef[K_C1], coef[K_C2], coef[K_C3], coef[K_C4], turn
        )
    return jinking_command(q, z, a_max, coef[K_C6], coef[K_C7])

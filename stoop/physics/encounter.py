"""The encounter: start states, closest approach within a step, near miss (MODEL §8)."""

from __future__ import annotations

import math

from stoop._jit import PHYS, njit
from stoop.codes import NEAR_MISS_CONE
from stoop.physics import vec
from stoop.physics.flight import carry_frame
from stoop.physics.vec import axpy, cross, dot, norm, scale, unit
from stoop.rng import next_uniform


@njit(**PHYS)
def closest_approach(r0, r1):
    """Minimum of |r0 + s (r1 - r0)| over s in [0, 1], and s (MODEL §8)."""
    d = (r1[0] - r0[0], r1[1] - r0[1], r1[2] - r0[2])
    dd = dot(d, d)
    s = 0.0
    if dd > 0.0:
        s = min(1.0, max(0.0, -dot(r0, d) / dd))
    return norm(axpy(s, d, r0)), s


@njit(**PHYS)
def near_miss(rule, r_d, ex, radius, cos_cone, exit_radius):
    """The armed falcon has missed: MODEL §8 cone rule, or the original code's rule.

    r_d = r_falcon - r_prey. Cone: farther than `radius` with the prey within the blind
    cone about -e_x'. Original: farther than `exit_radius`, or the prey behind the
    falcon's frontal plane.
    """
    d = norm(r_d)
    behind = dot(r_d, ex)  # = -(r_prey - r_falcon)·e_x'
    if rule == NEAR_MISS_CONE:
        return d > radius and behind >= cos_cone * d
    return d > exit_radius or behind > 0.0


@njit
def falcon_start(h, dist, psi, speed, heading_error):
    """Falcon position, velocity and e_z': pointing at the prey, zero bank (MODEL §8)."""
    x = (dist * math.cos(psi), dist * math.sin(psi), h)
    r = norm(x)
    ex = scale(x, -1.0 / r) if r > 0.0 else (-math.cos(psi), -math.sin(psi), 0.0)
    ey = cross((0.0, 0.0, 1.0), ex)
    if norm(ey) < 1e-12:  # straight above or below: e_y' normal to the azimuth
        ey = (-math.sin(psi), math.cos(psi), 0.0)
    ey = unit(ey)
    ez = cross(ex, ey)
    d = axpy(math.cos(heading_error), ex, scale(ey, math.sin(heading_error)))
    ex = unit(d)
    ez = carry_frame(ez, ex)
    return x, scale(ex, speed), ez


@njit
def prey_start(state, speed):
    """Prey velocity and e_z': forward uniform on the sphere, bank uniform (MODEL §8)."""
    state, u1 = next_uniform(state)
    state, u2 = next_uniform(state)
    state, u3 = next_uniform(state)
    cz = 2.0 * u1 - 1.0
    sz = math.sqrt(max(0.0, 1.0 - cz * cz))
    az = 2.0 * math.pi * u2
    ex = (sz * math.cos(az), sz * math.sin(az), cz)
    n1 = vec.any_perpendicular(ex)
    n2 = cross(ex, n1)
    b = 2.0 * math.pi * u3
    ez = axpy(math.cos(b), n1, scale(n2, math.sin(b)))
    return scale(ex, speed), ez, state

"""One bird's flight step: lift demand, forces, roll and the kick (Eq 4-8, 17-18, 30-36).

Both birds fly the same sequence (MODEL §2): the lift demand L* and its direction u
(Eq 17-18), the lift controller (Eq 19-29, stoop.physics.aero), for the falcon the
control error (MODEL §4.5), the bang-bang roll of e_z' towards u (Eq 30-36), the force
with the rotated e_z' (Eq 4-5) and the second half kick. `bird_step` is that sequence,
written once; `start_acceleration` is its force part at t = 0 (no roll yet).
"""

from __future__ import annotations

from stoop._jit import INLINE, PHYS, njit
from stoop.physics import aero, roll, vec
from stoop.physics.vec import axpy, norm, reject, scale
from stoop.rng import next_uniform
from stoop.species import S_G, S_M


@njit(**PHYS)
def lift_demand(p, a_cmd, ex, ez):
    """Weight support: L* = m |a_p|, direction u, a_p ⊥ e_x' of a* + g e_z (Eq 17-18)."""
    a_s = (a_cmd[0], a_cmd[1], a_cmd[2] + p[S_G])
    a_p = reject(a_s, ex)
    n = norm(a_p)
    if n <= 1e-9:
        return 0.0, ez
    return p[S_M] * n, scale(a_p, 1.0 / n)


@njit(**PHYS)
def roll_step(p, speed, ex, ez, u, omega, dt, atan2, sincos):
    """Bang-bang roll towards u, ω += ω̇ dt, e_z' turned by ω dt (Eq 6-7, 30-36)."""
    gamma = roll.roll_error(ez, u, ex, atan2)
    acc = roll.bang_bang(gamma, omega, roll.max_roll_acceleration(p, speed))
    omega = omega + acc * dt
    return vec.rotate(ez, ex, omega * dt, sincos), omega, acc


@njit(**PHYS)
def carry_frame(ez, ex):
    """Carry e_z' onto the new e_x' by minimal rotation (MODEL §1)."""
    w = reject(ez, ex)
    n = norm(w)
    if n < 1e-12:
        return vec.any_perpendicular(ex)  # guard: e_z' along e_x' (a 90° turn in a step)
    return scale(w, 1.0 / n)


@njit(**PHYS)
def control_error(lift, lift_max, cl, cl_prev, chi, u, dt):
    """L (1 + χ u |Δc_l|/dt · 1 s), within [0, mode limit] (MODEL §4.5, reconstruction)."""
    lift = lift * (1.0 + chi * u * abs(cl - cl_prev) / dt)
    return min(max(lift, 0.0), lift_max)


@njit(**PHYS)
def flight_acceleration(p, lift, forward, ex, ez):
    """a = (D e_x' + L e_z')/m - g e_z (Eq 4-5)."""
    m = p[S_M]
    a = axpy(forward / m, ex, scale(ez, lift / m))
    return (a[0], a[1], a[2] - p[S_G])


@njit(**INLINE)
def start_acceleration(p, a_cmd, speed, ex, ez, mode_rule, fwd_on, cbrt):
    """a_0 = F(x_0, v_0)/m, no roll yet (Eq 4-5, 17-29). Returns (a, L, mode, c_l).

    c_l of this lift starts the control error's Δc_l of step 1 (MODEL §4.5).
    """
    ls, u = lift_demand(p, a_cmd, ex, ez)
    lift, fwd, mode, lmax, span = aero.lift_controller(p, speed, ls, mode_rule, cbrt)
    cl = aero.lift_coefficient(p, speed, lift, span)
    return flight_acceleration(p, lift, fwd_on * fwd, ex, ez), lift, mode, cl


@njit(**INLINE)
def bird_step(
    p, a_cmd, vh, speed, ex, ez, omega, mode_rule, fwd_on, dt, chi, cl_prev, st_ctl,
    atan2, cbrt, sincos,
):
    """Lift demand, controller, control error, roll, force, kick (Eq 4-8, 17-36, MODEL §2).

    `vh`, `speed`, `ex` are the half-step velocity, its norm and direction; `ez`, `omega`
    the frame carried onto `ex` and the roll rate. χ = 0 (the prey, or a falcon without
    control error) draws nothing from `st_ctl` and leaves `cl_prev` alone. `atan2`, `cbrt`,
    `sincos`: libm (stoop.physics.libm) or, in the lanes kernel, stoop.kernels.lanemath's.
    Returns (v, a, e_z', ω, ω̇, L, mode, cl_prev, st_ctl).
    """
    ls, u = lift_demand(p, a_cmd, ex, ez)
    lift, fwd, mode, lmax, span = aero.lift_controller(p, speed, ls, mode_rule, cbrt)
    if chi > 0.0:
        cl = aero.lift_coefficient(p, speed, lift, span)
        st_ctl, uc = next_uniform(st_ctl)
        lift = control_error(lift, lmax, cl, cl_prev, chi, 2.0 * uc - 1.0, dt)
        cl_prev = cl
    ez, omega, acc = roll_step(p, speed, ex, ez, u, omega, dt, atan2, sincos)
    a = flight_acceleration(p, lift, fwd_on * fwd, ex, ez)
    return axpy(0.5 * dt, a, vh), a, ez, omega, acc, lift, mode, cl_prev, st_ctl

"""The stages of one engagement step, written once for both batch kernels (MODEL §2, §8).

The scalar kernel (stoop.kernels.scalar) calls all of them once per step. The lanes
kernel (stoop.kernels.lanes) calls start_state, first_sample_time, sample_due,
held_command, prey_reacts, state_finite, near_miss_test, at_time_limit and goes_fine once
per lane; its vector drift stage writes
out half_kick, drift, step_time and closest_so_far itself (in another shape the compiler
fused other multiply-adds; tests/test_lanes.py checks it against these). All are inlined
at numba IR level (`INLINE`), so each kernel compiles to the expression sequence it had
when it wrote these stages out in its own loop: the same arithmetic, the same bits.
"""

from __future__ import annotations

import math

from stoop._jit import INLINE, njit
from stoop.codes import MOTION_JINKING, NOISE_OWN_VELOCITY, TARGET_PREY
from stoop.physics import guidance, libm, prey, vision
from stoop.physics.encounter import falcon_start, near_miss, prey_start
from stoop.physics.flight import bird_step, carry_frame, start_acceleration
from stoop.physics.vec import axpy, cross, norm, reject, scale, sub, unit
from stoop.rng import (
    STREAM_PREY_FORCING,
    STREAM_PREY_INIT,
    STREAM_SAMPLE_PHASE,
    STREAM_VISION,
    next_uniform,
    stream_key,
)

_ZERO = (0.0, 0.0, 0.0)


@njit(**INLINE)
def start_state(fp, pp, s, xi, h, dist, psi, seed, index):
    """The state at t = 0 (MODEL §8): both birds, the prey's forcing, the first sample.

    Returns (falcon, prey, forcing, sample): falcon = (x, v, e_z', a, L, mode, c_l),
    prey = (x, v, e_z', a, L, mode, a*), forcing = (heading, side, q, next switch,
    forcing stream), sample = ((r̃, r, x_f, t, φ), vision stream). The sampling clock
    ticks at φ + k τ: φ = 0 ("aligned", the t = 0 sample is its first tick, the first
    command comes at τ) or φ ~ U(0, τ) from the engagement's own stream ("random": t = -1
    marks that no tick has come yet; the first command comes at φ + τ). a_0 = F(x_0, v_0)/m
    with no roll yet, and c_l starts the control error's Δc_l.
    """
    st_vis = stream_key(seed, index, STREAM_VISION)
    st_prey = stream_key(seed, index, STREAM_PREY_FORCING)
    st_init = stream_key(seed, index, STREAM_PREY_INIT)
    xf, vf, ezf = falcon_start(h, dist, psi, s.v_f0, s.heading_error)
    vp, ezp, st_init = prey_start(st_init, s.v_p0)
    heading, side, q_jink, st_init = prey.forcing_start(st_init, s.coef[8])
    t_switch, st_prey = prey.switch_start(st_prey, s.switch_rate)
    xp = _ZERO
    if s.target != TARGET_PREY:
        vp = s.target_v
    r_prev = sub(xf, xp)
    rt_prev, st_vis = vision.noisy_line_of_sight(r_prev, xi, st_vis)
    phase, t_sample = 0.0, 0.0
    if s.phase_random:
        _, u_phase = next_uniform(stream_key(seed, index, STREAM_SAMPLE_PHASE))
        phase, t_sample = s.tau * u_phase, -1.0
    exf = unit(vf)
    exp_ = unit(vp) if norm(vp) > 0.0 else (1.0, 0.0, 0.0)
    if s.ideal:
        af, lf, mf, cl_prev = _ZERO, 0.0, 0, 0.0
    else:
        af, lf, mf, cl_prev = start_acceleration(
            fp, _ZERO, s.v_f0, exf, ezf, s.mode_rule, s.fwd, libm.cbrt
        )
    acmd_p = _ZERO
    if s.target == TARGET_PREY:
        acmd_p = prey.prey_command(
            pp, s.coef, s.motion, s.mode_rule, 0.0, 0.0, exp_, cross(ezp, exp_), norm(vp),
            heading, side, q_jink, prey.smooth_turn,
        )
        ap, lp, mp, _ = start_acceleration(
            pp, acmd_p, norm(vp), exp_, ezp, s.mode_rule, s.fwd, libm.cbrt
        )
    else:
        ap, lp, mp = _ZERO, 0.0, 0
    return (
        (xf, vf, ezf, af, lf, mf, cl_prev),
        (xp, vp, ezp, ap, lp, mp, acmd_p),
        (heading, side, q_jink, t_switch, st_prey),
        ((rt_prev, r_prev, xf, t_sample, phase), st_vis),
    )


@njit(**INLINE)
def first_sample_time(s, sample):
    """When the first sample after t = 0 is due: τ ("aligned"), φ ("random", MODEL §6)."""
    return sample[4] if s.phase_random else s.tau


@njit(**INLINE)
def half_kick(v, a, h):
    """v½ = v + ½ a h (Eq 2)."""
    return axpy(0.5 * h, a, v)


@njit(**INLINE)
def drift(x, vh, h):
    """x + v½ h (Eq 3)."""
    return axpy(h, vh, x)


@njit(**INLINE)
def step_time(t_base, n, n_base, h, s):
    """Time at fraction s of step n: t_base + (n - n_base + s) h (MODEL §2: no drift of
    n additions; with no switch, t_base = 0 and n_base = 0 give exactly (n + s) dt)."""
    return t_base + (n - n_base + s) * h


@njit(**INLINE)
def closest_so_far(best, d_step, t_at, speed_f, speed_p):
    """(distance, time, falcon speed, prey speed) of the closest approach so far (MODEL §8);
    the speeds |v½| are the ones the frames are carried on, computed once a step."""
    if d_step < best[0]:
        return (d_step, t_at, speed_f, speed_p)
    return best


@njit(**INLINE)
def sample_due(t, next_sample, h):
    """Whether a vision sample falls in the step ending at t (every τ, MODEL §6)."""
    return t >= next_sample - 1e-9 * h


@njit(**INLINE)
def held_command(s, xi, n_gain, r1, xf, vfh, sample, t, st_vis):
    """Sample-and-hold guidance (Eq 9-12, MODEL §6): a sample at t, the command held to
    the next. `sample` is the last one (r̃, r, x_f, t, φ); samples fall due at φ + k τ.

    Returns (a*, this sample, the next sample's time, vision stream).
    """
    rt_prev, r_prev, xf_prev, t_prev, phase = sample
    rt, st_vis = vision.noisy_line_of_sight(r1, xi, st_vis)
    # φ = 0 (aligned): (floor(t/τ + 1e-9) + 1) τ exactly, as before the phase existed
    next_sample = phase + (math.floor((t - phase) / s.tau + 1e-9) + 1.0) * s.tau
    if t_prev < 0.0:  # the random clock's first tick: a first sample, nothing to difference
        return _ZERO, (rt, r1, xf, t, phase), next_sample, st_vis
    vd = vision.sampled_relative_velocity(
        s.noise, rt, rt_prev, r1, r_prev, xf, xf_prev, t - t_prev
    )
    lam = vision.line_of_sight_rate(rt, vd)
    acmd = guidance.guidance_command(s.law, n_gain, s.pursuit, lam, rt, vd, vfh)
    return acmd, (rt, r1, xf, t, phase), next_sample, st_vis


@njit(**INLINE)
def state_finite(xf, vf, ezf, xp, vp, ezp, wf, wp):
    """Whether both birds' x, v, e_z' and roll rates are finite: one test for all."""
    total = xf[0] + xf[1] + xf[2] + vf[0] + vf[1] + vf[2] + ezf[0] + ezf[1] + ezf[2]
    total += xp[0] + xp[1] + xp[2] + vp[0] + vp[1] + vp[2] + ezp[0] + ezp[1] + ezp[2]
    return math.isfinite(total + wf + wp)


@njit(**INLINE)
def near_miss_test(s, armed, d_step, r1, exf):
    """(armed, missed): armed once the distance has been below the near-miss radius, then
    missed by the rule of `termination.rule` (MODEL §8)."""
    armed = armed or d_step < s.nm_r
    return armed, armed and near_miss(s.nm_rule, r1, exf, s.nm_r, s.nm_cos, s.orig_r)


@njit(**INLINE)
def at_time_limit(t, t_max, h):
    """The variable step ends at t_max by time (the fixed step by its step count)."""
    return t >= t_max - 1e-9 * h


@njit(**INLINE)
def goes_fine(far, r1, switch_d):
    """The range-adaptive step switches to dt from the next step on (MODEL §2)."""
    return far and norm(r1) < switch_d


@njit(**INLINE)
def delayed_command(s, xi, n_gain, t, r1, vfh, vph, acmd, buf, line, st_vis):
    """Continuous vision through a delay line (MODEL §6): a sample every step, and the
    command from the newest sample taken at least τ ago: exactly τ ago at a fixed step; at
    the range-adaptive step the last coarse sample at or before t - τ, until the fine ones
    reach back τ. With no sample that old yet, a* is held (0 before the first); with
    n_delay = 0, no delay.

    `buf` rows are (t, λ, r̃, v_d), a ring; `line` is (samples written, index of the one
    read). Returns (a*, line, vision stream).
    """
    rt, st_vis = vision.noisy_line_of_sight(r1, xi, st_vis)
    vd = vfh if s.noise == NOISE_OWN_VELOCITY else sub(vfh, vph)
    lam = vision.line_of_sight_rate(rt, vd)
    if s.n_delay == 0:
        return guidance.guidance_command(s.law, n_gain, s.pursuit, lam, rt, vd, vfh), line, st_vis
    written, read = line
    size = buf.shape[0]
    slot = written % size
    buf[slot, 0] = t
    for k in range(3):
        buf[slot, 1 + k] = lam[k]
        buf[slot, 4 + k] = rt[k]
        buf[slot, 7 + k] = vd[k]
    written += 1
    due = t - s.tau + 1e-6 * s.dt  # sample times are step ends: exact to rounding
    while read + 1 < written and buf[(read + 1) % size, 0] <= due:
        read += 1
    old = read % size
    if buf[old, 0] <= due:
        lam_d = (buf[old, 1], buf[old, 2], buf[old, 3])
        rt_d = (buf[old, 4], buf[old, 5], buf[old, 6])
        vd_d = (buf[old, 7], buf[old, 8], buf[old, 9])
        acmd = guidance.guidance_command(s.law, n_gain, s.pursuit, lam_d, rt_d, vd_d, vfh)
    return acmd, (written, read), st_vis


@njit(**INLINE)
def falcon_step(fp, s, acmd, vfh, speed, exf, ezf, wf, accf, lf, mf, cl_prev, h, st_ctl):
    """The falcon's forces, roll and second half kick (Eq 4-8, 17-36) from v½, its norm
    and direction; a point mass at constant speed under `dynamics = "ideal"`. Returns
    bird_step's tuple (v, a, e_z', ω, ω̇, L, mode, c_l, control stream)."""
    ezf = carry_frame(ezf, exf)
    if s.ideal:
        af = reject(acmd, exf)
        vf = axpy(0.5 * h, af, vfh)
        vf = scale(vf, s.v_f0 / norm(vf))
        return vf, af, ezf, wf, accf, lf, mf, cl_prev, st_ctl
    return bird_step(
        fp, acmd, vfh, speed, exf, ezf, wf, s.mode_rule, s.fwd, h, s.chi, cl_prev, st_ctl,
        libm.atan2, libm.cbrt, libm.sincos,
    )


@njit(**INLINE)
def prey_reacts(t, next_react, h, react):
    """Whether the prey reacts in the step ending at t, and its next reaction time: every
    step (react = 0, the baseline) or at k Δ, Δ = `prey.reaction_interval` (MODEL §7)."""
    if react <= 0.0:
        return True, next_react
    if t >= next_react - 1e-9 * h:
        return True, (math.floor(t / react + 1e-9) + 1.0) * react
    return False, next_react


@njit(**INLINE)
def prey_step(pp, s, t, xp, vph, speed, ezp, wp, forcing, h, st_ctl):
    """The prey's forcing at t, its forces, roll and second half kick (MODEL §7, Eq 4-8),
    reacting every step (the baseline: no `prey.reaction_interval`).

    `forcing` is (heading, side, q, next switch, forcing stream); returns (v, a, e_z', ω,
    ω̇, L, mode, a*, forcing)."""
    heading, side, q_jink, t_switch, st_prey = forcing
    exp_ = scale(vph, 1.0 / speed)
    ezp = carry_frame(ezp, exp_)
    if s.motion == MOTION_JINKING:
        q_jink, st_prey, t_switch = prey.jink_step(
            q_jink, st_prey, t, t_switch, s.switch_rate, s.coef[7], s.coef[8]
        )
    acmd = prey.prey_command(
        pp, s.coef, s.motion, s.mode_rule, t, xp[2], exp_, cross(ezp, exp_), speed, heading,
        side, q_jink, prey.smooth_turn,
    )
    vp, ap, ezp, wp, accp, lp, mp, _, _ = bird_step(
        pp, acmd, vph, speed, exp_, ezp, wp, s.mode_rule, s.fwd, h, 0.0, 0.0, st_ctl,
        libm.atan2, libm.cbrt, libm.sincos,
    )
    return vp, ap, ezp, wp, accp, lp, mp, acmd, (heading, side, q_jink, t_switch, st_prey)


@njit(**INLINE)
def prey_step_reacting(pp, s, t, xp, vph, speed, ezp, wp, forcing, h, st_ctl, acmd, reacts):
    """`prey_step` with a reaction interval (MODEL §7): the forcing (its jinking switches
    and a*) is evaluated only when the prey `reacts`, else `acmd` is held.

    A copy of `prey_step`, not a branch in it: the scalar kernel compiles this one only for
    a scenario with the key (stoop.kernels.scalar), so that the baseline's code, and with it
    the last bits of its traces, stays what it was before the key existed."""
    heading, side, q_jink, t_switch, st_prey = forcing
    exp_ = scale(vph, 1.0 / speed)
    ezp = carry_frame(ezp, exp_)
    if reacts:
        if s.motion == MOTION_JINKING:
            q_jink, st_prey, t_switch = prey.jink_step(
                q_jink, st_prey, t, t_switch, s.switch_rate, s.coef[7], s.coef[8]
            )
        acmd = prey.prey_command(
            pp, s.coef, s.motion, s.mode_rule, t, xp[2], exp_, cross(ezp, exp_), speed,
            heading, side, q_jink, prey.smooth_turn,
        )
    vp, ap, ezp, wp, accp, lp, mp, _, _ = bird_step(
        pp, acmd, vph, speed, exp_, ezp, wp, s.mode_rule, s.fwd, h, 0.0, 0.0, st_ctl,
        libm.atan2, libm.cbrt, libm.sincos,
    )
    return vp, ap, ezp, wp, accp, lp, mp, acmd, (heading, side, q_jink, t_switch, st_prey)

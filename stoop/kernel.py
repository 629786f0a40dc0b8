"""One engagement (MODEL §2, §8) as one @njit loop, and the prange batch driver.

Three layers, as in stumpy/stump.py: `_engage` runs one engagement serially;
`_batch_parallel` (prange) and its `_batch_serial` twin write row i of
preallocated outputs; `run_batch` / `trace` validate, pack and unpack.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from stoop import _cache
from stoop.model import Model
from stoop.physics import aero, guidance, prey, roll, vec, vision
from stoop.physics._jit import JIT, njit
from stoop.physics.vec import axpy, cross, dot, norm, reject, scale, unit
from stoop.rng import (
    STREAM_CONTROL,
    STREAM_PREY_FORCING,
    STREAM_PREY_INIT,
    STREAM_VISION,
    next_uniform,
    stream_key,
)  # fmt: skip
from stoop.sampling import STRATEGY_DTYPE
from stoop.species import S_G, S_M, pack_species

OUTCOMES = ("catch", "near_miss", "timeout", "error")
CATCH, NEAR_MISS, TIMEOUT, ERROR = 0, 1, 2, 3

MOTION_CODES = {"straight": 0, "smooth": 1, "jinking": 2}
DELAY_CODES = {"sample_hold": 0, "continuous": 1}
RULE_CODES = {"cone": 0, "original": 1}
DYNAMICS_CODES = {"full": 0, "ideal": 1}
TARGET_CODES = {"prey": 0, "stationary": 1, "constant_velocity": 2}

# Named indices into the packed model array `cfg`.
(
    C_DT, C_NSTEPS, C_TAU, C_XI, C_CHI, C_LAW, C_DELAY, C_PURSUIT, C_MOTION,
    C_C1, C_C2, C_C3, C_C4, C_C5, C_C6, C_C7, C_C8, C_C9,
    C_CATCH_R, C_NM_R, C_NM_COS, C_RULE, C_ORIG_R, C_VF0, C_VP0, C_HE,
    C_DYN, C_TARGET, C_TVX, C_TVY, C_TVZ, C_SWITCH_RATE, C_DELAY_STEPS, C_FORWARD,
    C_MODE_RULE, C_NOISE, C_XI_TIME,
) = range(37)  # fmt: skip
N_CFG = 37

# Per-engagement float outputs.
O_T_END, O_MIN_D, O_T_MIN, O_VF_MIN, O_VP_MIN, O_VF_MAX = range(6)
N_OUT = 6

RESULT_DTYPE = np.dtype(
    [
        ("index", np.int64),
        ("N", np.float64),
        ("altitude", np.float64),
        ("distance", np.float64),
        ("azimuth", np.float64),
        ("outcome", np.int8),
        ("t_end", np.float64),
        ("min_distance", np.float64),
        ("t_min_distance", np.float64),
        ("falcon_speed_at_min", np.float64),
        ("prey_speed_at_min", np.float64),
        ("falcon_max_speed", np.float64),
        ("n_steps", np.int64),
    ]
)
UNITS = {
    "index": "", "N": "1", "altitude": "m", "distance": "m", "azimuth": "rad", "outcome": "",
    "catch": "", "t_end": "s", "min_distance": "m", "t_min_distance": "s",
    "falcon_speed_at_min": "m/s", "prey_speed_at_min": "m/s", "falcon_max_speed": "m/s",
    "n_steps": "1",
}  # fmt: skip

# Trajectory record columns (`trace`): time, then the same 16 columns per bird.
BIRD_COLUMNS = (
    "x", "y", "z", "vx", "vy", "vz", "ez_x", "ez_y", "ez_z", "roll_rate", "lift", "mode",
    "acmd_x", "acmd_y", "acmd_z", "roll_acc", "ax", "ay", "az",
)  # fmt: skip
REC_COLUMNS = ("t",) + tuple(f"falcon_{c}" for c in BIRD_COLUMNS) + tuple(
    f"prey_{c}" for c in BIRD_COLUMNS
)
N_REC = len(REC_COLUMNS)
NB = len(BIRD_COLUMNS)


def pack_model(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(falcon array, prey array, cfg array) for the kernel."""
    g, it, tm = model.guidance, model.integration, model.termination
    pm = model.prey_motion
    cfg = np.zeros(N_CFG)
    cfg[C_DT] = it.dt
    cfg[C_NSTEPS] = math.ceil(it.t_max / it.dt - 1e-9)
    cfg[C_TAU] = g.tau
    cfg[C_XI] = g.xi
    cfg[C_CHI] = g.chi
    cfg[C_LAW] = guidance.LAW_CODES[g.law]
    cfg[C_DELAY] = DELAY_CODES[g.delay]
    cfg[C_PURSUIT] = g.pursuit_gain
    cfg[C_MOTION] = MOTION_CODES[pm.motion]
    for k, c in enumerate((pm.c1, pm.c2, pm.c3, pm.c4, pm.c5, pm.c6, pm.c7, pm.c8, pm.c9)):
        cfg[C_C1 + k] = c
    cfg[C_CATCH_R] = tm.catch_radius
    cfg[C_NM_R] = tm.near_miss_radius
    cfg[C_NM_COS] = math.cos(math.radians(tm.near_miss_angle))
    cfg[C_RULE] = RULE_CODES[tm.rule]
    cfg[C_ORIG_R] = tm.original_exit_radius
    cfg[C_VF0] = model.start.falcon_speed
    cfg[C_VP0] = model.start.prey_speed
    cfg[C_HE] = model.start.heading_error
    cfg[C_DYN] = DYNAMICS_CODES[model.dynamics]
    cfg[C_TARGET] = TARGET_CODES[model.target]
    cfg[C_TVX], cfg[C_TVY], cfg[C_TVZ] = model.target_velocity
    # c5 is a probability per 1e-4 s step: a Poisson rate keeps it when dt changes (MODEL §7)
    cfg[C_SWITCH_RATE] = -math.log1p(-pm.c5) / 1e-4 if pm.c5 < 1.0 else math.inf
    cfg[C_DELAY_STEPS] = round(g.tau / it.dt) if g.delay == "continuous" else 0
    cfg[C_FORWARD] = 1.0 if model.thrust_drag else 0.0
    cfg[C_MODE_RULE] = aero.MODE_RULE_CODES[model.flight.mode_rule]
    cfg[C_NOISE] = vision.NOISE_CODES[g.vision_noise]
    cfg[C_XI_TIME] = g.xi_time
    falcon, prey_ = model.flown_species()
    fp = pack_species(falcon, model.atmosphere)
    pp = pack_species(prey_, model.atmosphere)
    return fp, pp, cfg


@njit
def lift_demand(p, a_cmd, ex, ez):
    """Weight support: L* = m |a_p|, direction u, a_p ⊥ e_x' of a* + g e_z (Eq 17-18)."""
    a_s = (a_cmd[0], a_cmd[1], a_cmd[2] + p[S_G])
    a_p = reject(a_s, ex)
    n = norm(a_p)
    if n <= 1e-9:
        return 0.0, ez
    return p[S_M] * n, scale(a_p, 1.0 / n)


@njit
def roll_step(p, speed, ex, ez, u, omega, dt):
    """Bang-bang roll towards u, ω += ω̇ dt, e_z' turned by ω dt (Eq 6-7, 30-36)."""
    gamma = roll.roll_error(ez, u, ex)
    acc = roll.bang_bang(gamma, omega, roll.max_roll_acceleration(p, speed))
    omega = omega + acc * dt
    return vec.rotate(ez, ex, omega * dt), omega, acc


@njit
def carry_frame(ez, ex):
    """Carry e_z' onto the new e_x' by minimal rotation (MODEL §1)."""
    w = reject(ez, ex)
    n = norm(w)
    if n < 1e-12:
        return vec.any_perpendicular(ex)
    return scale(w, 1.0 / n)


@njit
def control_error(lift, lift_max, cl, cl_prev, chi, u, dt):
    """L (1 + χ u |Δc_l|/dt · 1 s), within [0, mode limit] (MODEL §4.5, reconstruction)."""
    lift = lift * (1.0 + chi * u * abs(cl - cl_prev) / dt)
    return min(max(lift, 0.0), lift_max)


@njit
def flight_acceleration(p, lift, forward, ex, ez):
    """a = (D e_x' + L e_z')/m - g e_z (Eq 4-5)."""
    m = p[S_M]
    a = axpy(forward / m, ex, scale(ez, lift / m))
    return (a[0], a[1], a[2] - p[S_G])


@njit
def prey_forcing(pp, cfg, motion, mode_rule, t, z, ex, ey, speed, heading, side, q):
    """The prey's commanded acceleration (MODEL §7)."""
    a_max = prey.max_normal_acceleration(pp, speed, mode_rule)
    if motion == 0:
        return prey.straight_command(heading, ex, a_max)
    if motion == 1:
        return prey.smooth_command(
            side, t, z, ex, ey, a_max, cfg[C_C1], cfg[C_C2], cfg[C_C3], cfg[C_C4]
        )
    return prey.jinking_command(q, z, a_max, cfg[C_C6], cfg[C_C7])


@njit
def closest_approach(r0, r1):
    """Minimum of |r0 + s (r1 - r0)| over s in [0, 1], and s (MODEL §8)."""
    d = (r1[0] - r0[0], r1[1] - r0[1], r1[2] - r0[2])
    dd = dot(d, d)
    s = 0.0
    if dd > 0.0:
        s = min(1.0, max(0.0, -dot(r0, d) / dd))
    return norm(axpy(s, d, r0)), s


@njit
def near_miss(rule, r_d, ex, radius, cos_cone, exit_radius):
    """The armed falcon has missed: MODEL §8 cone rule, or the original code's rule.

    r_d = r_falcon - r_prey. Cone: farther than `radius` with the prey within the blind
    cone about -e_x'. Original: farther than `exit_radius`, or the prey behind the
    falcon's frontal plane.
    """
    d = norm(r_d)
    behind = dot(r_d, ex)  # = -(r_prey - r_falcon)·e_x'
    if rule == 0:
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


@njit
def _record(rec, row, t, falcon, prey_):
    if row >= rec.shape[0]:
        return
    rec[row, 0] = t
    for b in range(2):
        o = 1 + b * NB
        x, v, ez, w, lift, mode, a, acc, aa = falcon if b == 0 else prey_
        for k in range(3):
            rec[row, o + k] = x[k]
            rec[row, o + 3 + k] = v[k]
            rec[row, o + 6 + k] = ez[k]
            rec[row, o + 12 + k] = a[k]
            rec[row, o + 16 + k] = aa[k]
        rec[row, o + 9] = w
        rec[row, o + 10] = lift
        rec[row, o + 11] = mode
        rec[row, o + 15] = acc


@njit(**JIT)
def _engage(fp, pp, cfg, n_gain, h, dist, psi, seed, index, out, rec, rec_every, delay_buf):
    """Simulate one engagement; fill `out` (N_OUT floats); return (outcome, steps, rows).

    Notes
    -----
    Kick-drift-kick with one force evaluation per step (MODEL §2): v½ = v + ½ a dt,
    x += v½ dt, a = F(x, v½)/m, v = v½ + ½ a dt. Guidance senses at the end of the
    drift and uses v½ as the falcon's velocity. The catch test uses the closest
    approach of the linear relative motion within the step.
    """
    dt = cfg[C_DT]
    n_steps = int(cfg[C_NSTEPS])
    tau = cfg[C_TAU]
    noise = int(cfg[C_NOISE])
    xi = vision.error_bound(cfg[C_XI], tau, cfg[C_XI_TIME], noise)
    mode_rule = int(cfg[C_MODE_RULE])
    chi = cfg[C_CHI]
    law = int(cfg[C_LAW])
    continuous = cfg[C_DELAY] == 1.0
    pursuit = cfg[C_PURSUIT]
    motion = int(cfg[C_MOTION])
    catch_r = cfg[C_CATCH_R]
    nm_r = cfg[C_NM_R]
    nm_cos = cfg[C_NM_COS]
    nm_rule = int(cfg[C_RULE])
    orig_r = cfg[C_ORIG_R]
    ideal = cfg[C_DYN] == 1.0
    target = int(cfg[C_TARGET])
    tv = (cfg[C_TVX], cfg[C_TVY], cfg[C_TVZ])
    switch_rate = cfg[C_SWITCH_RATE]
    n_delay = int(cfg[C_DELAY_STEPS])
    fwd = cfg[C_FORWARD]
    c8 = cfg[C_C8]
    c9 = cfg[C_C9]

    st_vis = stream_key(seed, index, STREAM_VISION)
    st_prey = stream_key(seed, index, STREAM_PREY_FORCING)
    st_ctl = stream_key(seed, index, STREAM_CONTROL)
    st_init = stream_key(seed, index, STREAM_PREY_INIT)

    # --- initial state (MODEL §8) ---
    v_f0 = cfg[C_VF0]
    xf, vf, ezf = falcon_start(h, dist, psi, v_f0, cfg[C_HE])
    vp, ezp, st_init = prey_start(st_init, cfg[C_VP0])
    heading, st_init = prey.random_direction(st_init, 2.5)
    st_init, u_side = next_uniform(st_init)
    side = 1.0 if u_side < 0.5 else -1.0
    q_jink, st_init = prey.random_direction(st_init, c9)
    if switch_rate > 0.0 and math.isfinite(switch_rate):
        t_switch, st_prey = prey.first_switch_time(st_prey, switch_rate)
    else:
        t_switch = 0.0 if switch_rate > 0.0 else math.inf
    xp = (0.0, 0.0, 0.0)
    if target != 0:
        vp = tv
    wf = 0.0
    wp = 0.0
    accf = 0.0
    accp = 0.0

    # guidance memory: the first sample at t = 0, the first command at t = tau
    acmd_f = (0.0, 0.0, 0.0)
    r_prev = vec.sub(xf, xp)
    rt_prev, st_vis = vision.noisy_line_of_sight(r_prev, xi, st_vis)
    xf_prev = xf
    t_prev = 0.0
    next_sample = tau
    head = 0

    # initial accelerations a_0 = F(x_0, v_0)/m, no roll yet
    exf = unit(vf)
    exp_ = unit(vp) if norm(vp) > 0.0 else (1.0, 0.0, 0.0)
    if ideal:
        af = (0.0, 0.0, 0.0)
        lf, mf = 0.0, 0
        cl_prev = 0.0
    else:
        ls, u = lift_demand(fp, acmd_f, exf, ezf)
        lf, df, mf, lmax, span = aero.lift_controller(fp, v_f0, ls, mode_rule)
        af = flight_acceleration(fp, lf, fwd * df, exf, ezf)
        cl_prev = aero.lift_coefficient(fp, v_f0, lf, span)  # Δc_l of step 1 starts here
    acmd_p = (0.0, 0.0, 0.0)
    if target == 0:
        acmd_p = prey_forcing(
            pp, cfg, motion, mode_rule, 0.0, 0.0, exp_, cross(ezp, exp_), norm(vp), heading,
            side, q_jink,
        )  # fmt: skip
        ls, u = lift_demand(pp, acmd_p, exp_, ezp)
        lp, dp, mp, lmax, span = aero.lift_controller(pp, norm(vp), ls, mode_rule)
        ap = flight_acceleration(pp, lp, fwd * dp, exp_, ezp)
    else:
        lp, mp = 0.0, 0
        ap = (0.0, 0.0, 0.0)

    min_d = math.inf
    armed = False
    vmax2 = dot(vf, vf)
    outcome = TIMEOUT
    t_end = n_steps * dt
    rows = 0
    rec_count = 0
    steps = n_steps
    for n in range(n_steps):
        if rec_every > 0:
            if rec_count == 0:
                _record(rec, rows, n * dt, (xf, vf, ezf, wf, lf, mf, acmd_f, accf, af),
                        (xp, vp, ezp, wp, lp, mp, acmd_p, accp, ap))  # fmt: skip
                rows += 1
                rec_count = rec_every
            rec_count -= 1
        t = (n + 1) * dt
        r0 = vec.sub(xf, xp)

        # kick and drift (Eq 2-3)
        vfh = axpy(0.5 * dt, af, vf)
        if ideal:
            vfh = scale(vfh, v_f0 / norm(vfh))
        xf = axpy(dt, vfh, xf)
        if target == 0:
            vph = axpy(0.5 * dt, ap, vp)
            xp = axpy(dt, vph, xp)
        else:
            vph = tv
            xp = scale(tv, t)
        r1 = vec.sub(xf, xp)

        d_step, s = closest_approach(r0, r1)
        if d_step < min_d:
            min_d = d_step
            out[O_MIN_D] = d_step
            out[O_T_MIN] = (n + s) * dt
            out[O_VF_MIN] = norm(vfh)
            out[O_VP_MIN] = norm(vph)
        if d_step <= catch_r:
            outcome = CATCH
            t_end = (n + s) * dt
            vf, vp = vfh, vph  # the end row shows the velocities of the drift
            steps = n + 1
            break

        speed_f = norm(vfh)
        exf = scale(vfh, 1.0 / speed_f)
        ezf = carry_frame(ezf, exf)

        # vision and guidance (Eq 9-12, MODEL §6)
        if continuous:
            rt, st_vis = vision.noisy_line_of_sight(r1, xi, st_vis)
            vd = vfh if noise == vision.NOISE_OWN_VELOCITY else vec.sub(vfh, vph)
            lam = vision.line_of_sight_rate(rt, vd)
            if n_delay == 0:
                acmd_f = guidance.guidance_command(law, n_gain, pursuit, lam, rt, vd, vfh)
            else:
                slot = head % n_delay
                if n + 1 > n_delay:
                    lam_d = (delay_buf[slot, 0], delay_buf[slot, 1], delay_buf[slot, 2])
                    rt_d = (delay_buf[slot, 3], delay_buf[slot, 4], delay_buf[slot, 5])
                    vd_d = (delay_buf[slot, 6], delay_buf[slot, 7], delay_buf[slot, 8])
                    acmd_f = guidance.guidance_command(law, n_gain, pursuit, lam_d, rt_d, vd_d, vfh)
                for k in range(3):
                    delay_buf[slot, k] = lam[k]
                    delay_buf[slot, 3 + k] = rt[k]
                    delay_buf[slot, 6 + k] = vd[k]
                head += 1
        elif t >= next_sample - 1e-9 * dt:
            rt, st_vis = vision.noisy_line_of_sight(r1, xi, st_vis)
            vd = vision.sampled_relative_velocity(
                noise, rt, rt_prev, r1, r_prev, xf, xf_prev, t - t_prev
            )
            lam = vision.line_of_sight_rate(rt, vd)
            acmd_f = guidance.guidance_command(law, n_gain, pursuit, lam, rt, vd, vfh)
            rt_prev = rt
            r_prev = r1
            xf_prev = xf
            t_prev = t
            next_sample = (math.floor(t / tau + 1e-9) + 1.0) * tau

        # falcon forces, roll, kick (Eq 4-8, 17-36)
        if ideal:
            af = reject(acmd_f, exf)
            vf = axpy(0.5 * dt, af, vfh)
            vf = scale(vf, v_f0 / norm(vf))
        else:
            ls, u = lift_demand(fp, acmd_f, exf, ezf)
            lf, df, mf, lmax, span = aero.lift_controller(fp, speed_f, ls, mode_rule)
            if chi > 0.0:
                cl = aero.lift_coefficient(fp, speed_f, lf, span)
                st_ctl, uc = next_uniform(st_ctl)
                lf = control_error(lf, lmax, cl, cl_prev, chi, 2.0 * uc - 1.0, dt)
                cl_prev = cl
            ezf, wf, accf = roll_step(fp, speed_f, exf, ezf, u, wf, dt)
            af = flight_acceleration(fp, lf, fwd * df, exf, ezf)
            vf = axpy(0.5 * dt, af, vfh)

        # prey forcing, forces, roll, kick (MODEL §7)
        if target == 0:
            speed_p = norm(vph)
            exp_ = scale(vph, 1.0 / speed_p)
            ezp = carry_frame(ezp, exp_)
            if motion == 2:
                if math.isfinite(switch_rate):
                    q_jink, st_prey, t_switch = prey.jink_update(
                        q_jink, st_prey, t, t_switch, switch_rate, c8, c9
                    )
                else:  # c5 = 1: a switch every step
                    big_q, st_prey = prey.random_direction(st_prey, c9)
                    q_jink = unit(axpy(c8, q_jink, scale(big_q, 1.0 - c8)))
            acmd_p = prey_forcing(
                pp, cfg, motion, mode_rule, t, xp[2], exp_, cross(ezp, exp_), speed_p, heading,
                side, q_jink,
            )  # fmt: skip
            ls, u = lift_demand(pp, acmd_p, exp_, ezp)
            lp, dp, mp, lmax, span = aero.lift_controller(pp, speed_p, ls, mode_rule)
            ezp, wp, accp = roll_step(pp, speed_p, exp_, ezp, u, wp, dt)
            ap = flight_acceleration(pp, lp, fwd * dp, exp_, ezp)
            vp = axpy(0.5 * dt, ap, vph)
        else:
            vp = tv

        total = xf[0] + xf[1] + xf[2] + vf[0] + vf[1] + vf[2] + ezf[0] + ezf[1] + ezf[2]
        total += xp[0] + xp[1] + xp[2] + vp[0] + vp[1] + vp[2] + ezp[0] + ezp[1] + ezp[2]
        if not math.isfinite(total + wf + wp):
            outcome = ERROR
            t_end = t
            steps = n + 1
            break
        v2 = dot(vf, vf)
        if v2 > vmax2:
            vmax2 = v2

        # near miss (MODEL §8): armed once the distance has been below the radius
        if d_step < nm_r:
            armed = True
        if armed and near_miss(nm_rule, r1, exf, nm_r, nm_cos, orig_r):
            outcome = NEAR_MISS
            t_end = t
            steps = n + 1
            break

    if not math.isfinite(min_d):
        outcome = ERROR
    if rec_every > 0:
        _record(rec, rows, t_end, (xf, vf, ezf, wf, lf, mf, acmd_f, accf, af),
                (xp, vp, ezp, wp, lp, mp, acmd_p, accp, ap))  # fmt: skip
        rows += 1
    out[O_T_END] = t_end
    out[O_VF_MAX] = math.sqrt(vmax2)
    return outcome, steps, rows


@njit(**JIT)
def _engage_row(fp, pp, cfg, strat, seed, i, out_f, out_o, out_n, delay_rows):
    rec = np.empty((0, N_REC))
    buf = np.empty((delay_rows, 9))
    oc, steps, rows = _engage(
        fp, pp, cfg, strat[i, 0], strat[i, 1], strat[i, 2], strat[i, 3], seed,
        np.int64(strat[i, 4]), out_f[i], rec, 0, buf,
    )  # fmt: skip
    out_o[i] = oc
    out_n[i] = steps


@njit(**dict(JIT, parallel=True))
def _batch_parallel(fp, pp, cfg, strat, seed, out_f, out_o, out_n, delay_rows):
    for i in prange(strat.shape[0]):
        _engage_row(fp, pp, cfg, strat, seed, i, out_f, out_o, out_n, delay_rows)


@njit(**JIT)
def _batch_serial(fp, pp, cfg, strat, seed, out_f, out_o, out_n, delay_rows):
    for i in range(strat.shape[0]):
        _engage_row(fp, pp, cfg, strat, seed, i, out_f, out_o, out_n, delay_rows)


def _strategy_matrix(strategies: np.ndarray) -> np.ndarray:
    if strategies.dtype != STRATEGY_DTYPE:
        raise TypeError(f"strategies must have dtype STRATEGY_DTYPE, got {strategies.dtype}")
    m = np.empty((strategies.shape[0], 5))
    m[:, 0] = strategies["N"]
    m[:, 1] = strategies["altitude"]
    m[:, 2] = strategies["distance"]
    m[:, 3] = strategies["azimuth"]
    m[:, 4] = strategies["index"]  # exact for indices < 2**53
    return m


def run_batch(
    model: Model,
    strategies: np.ndarray,
    seed: int,
    threads: int | None = None,
    parallel: bool = True,
) -> np.ndarray:
    """Run a batch of engagements; one RESULT_DTYPE row per strategy.

    Parameters
    ----------
    model : Model
        The scenario's physics and guidance.
    strategies : ndarray of STRATEGY_DTYPE
        Index, N, altitude, distance, azimuth of each engagement (stoop.sampling).
    seed : int
        Scenario seed; engagement i draws from streams keyed (seed, index_i, stream).
    threads : int, optional
        Numba threads for this call (restored afterwards); default all.
    parallel : bool
        False runs the serial twin (tests, profiling).

    Notes
    -----
    Row i depends only on (model, strategy i, seed): bit-identical for any thread
    count and any split of the batch (MODEL §9).
    """
    if not (0 <= int(seed) < 2**63):
        raise ValueError(f"seed = {seed}: must be in [0, 2**63)")
    fp, pp, cfg = pack_model(model)
    strat = _strategy_matrix(strategies)
    n = strat.shape[0]
    out_f = np.full((n, N_OUT), np.nan)
    out_o = np.empty(n, np.int8)
    out_n = np.empty(n, np.int64)
    delay_rows = max(1, int(cfg[C_DELAY_STEPS]))
    if parallel and n > 1:
        old = numba.get_num_threads()
        old_chunk = numba.get_parallel_chunksize()
        if threads is not None:
            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        # engagements last from one step to 4e5: hand them out one at a time, not in
        # equal static blocks, or one thread ends up with all the timeouts
        numba.set_parallel_chunksize(1)
        try:
            _batch_parallel(fp, pp, cfg, strat, seed, out_f, out_o, out_n, delay_rows)
        finally:
            numba.set_parallel_chunksize(old_chunk)
            numba.set_num_threads(old)
    else:
        _batch_serial(fp, pp, cfg, strat, seed, out_f, out_o, out_n, delay_rows)
    res = np.empty(n, RESULT_DTYPE)
    for name in ("index", "N", "altitude", "distance", "azimuth"):
        res[name] = strategies[name]
    res["outcome"] = out_o
    res["t_end"] = out_f[:, O_T_END]
    res["min_distance"] = out_f[:, O_MIN_D]
    res["t_min_distance"] = out_f[:, O_T_MIN]
    res["falcon_speed_at_min"] = out_f[:, O_VF_MIN]
    res["prey_speed_at_min"] = out_f[:, O_VP_MIN]
    res["falcon_max_speed"] = out_f[:, O_VF_MAX]
    res["n_steps"] = out_n
    return res


def trace(
    model: Model,
    N: float,
    altitude: float,
    distance: float,
    azimuth: float = 0.0,
    seed: int = 0,
    index: int = 0,
    every: int = 100,
) -> tuple[np.ndarray, np.ndarray]:
    """One engagement with its trajectory recorded every `every` steps.

    Returns
    -------
    result : ndarray of RESULT_DTYPE, shape (1,)
    rows : ndarray, shape (n_rows, N_REC); columns REC_COLUMNS
    """
    if every < 1:
        raise ValueError(f"every = {every}: must be >= 1")
    fp, pp, cfg = pack_model(model)
    n_rows = int(cfg[C_NSTEPS]) // every + 3
    rec = np.full((n_rows, N_REC), np.nan)
    out = np.full(N_OUT, np.nan)
    buf = np.empty((max(1, int(cfg[C_DELAY_STEPS])), 9))
    oc, steps, rows = _engage(
        fp, pp, cfg, float(N), float(altitude), float(distance), float(azimuth), int(seed),
        np.int64(index), out, rec, int(every), buf,
    )  # fmt: skip
    res = np.empty(1, RESULT_DTYPE)
    res["index"], res["N"], res["altitude"] = index, N, altitude
    res["distance"], res["azimuth"], res["outcome"] = distance, azimuth, oc
    res["t_end"], res["min_distance"], res["t_min_distance"] = out[0], out[1], out[2]
    res["falcon_speed_at_min"], res["prey_speed_at_min"] = out[3], out[4]
    res["falcon_max_speed"], res["n_steps"] = out[5], steps
    return res, rec[:rows]


def kernel_hash() -> str:
    """SHA-256 (16 hex) of the physics sources; keys the numba cache and provenance."""
    return _cache.kernel_hash()

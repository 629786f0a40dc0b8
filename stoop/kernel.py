"""One engagement (MODEL §2, §8) as one @njit loop, and the prange batch driver.

The physics it strings together lives in stoop/physics/ (flight: one bird's step;
encounter: start states, closest approach, near miss; prey: the forcing; vision and
guidance: the falcon's command); the variant and outcome codes in stoop.codes, the
result format in stoop.schema.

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
from stoop._jit import JIT, njit
from stoop.codes import (
    CATCH,
    DELAY_CODES,
    DELAY_CONTINUOUS,
    DYNAMICS_CODES,
    DYNAMICS_IDEAL,
    ERROR,
    LAW_CODES,
    MODE_RULE_CODES,
    MOTION_CODES,
    MOTION_JINKING,
    NEAR_MISS,
    NEAR_MISS_CODES,
    NOISE_CODES,
    NOISE_OWN_VELOCITY,
    OUTCOME_CODES,
    TARGET_CODES,
    TARGET_PREY,
    TIMEOUT,
)  # fmt: skip
from stoop.model import Model
from stoop.physics import guidance, libm, prey, vec, vision
from stoop.physics.encounter import closest_approach, falcon_start, near_miss, prey_start
from stoop.physics.flight import bird_step, carry_frame, start_acceleration
from stoop.physics.vec import axpy, cross, dot, norm, reject, scale, unit
from stoop.rng import (
    STREAM_CONTROL,
    STREAM_PREY_FORCING,
    STREAM_PREY_INIT,
    STREAM_VISION,
    stream_key,
)  # fmt: skip
from stoop.sampling import STRATEGY_DTYPE
from stoop.schema import OUTCOMES, RESULT_DTYPE
from stoop.species import pack_species

# Named indices into the packed model array `cfg`.
(
    C_DT, C_NSTEPS, C_TAU, C_XI, C_CHI, C_LAW, C_DELAY, C_PURSUIT, C_MOTION,
    C_C1, C_C2, C_C3, C_C4, C_C5, C_C6, C_C7, C_C8, C_C9,
    C_CATCH_R, C_NM_R, C_NM_COS, C_RULE, C_ORIG_R, C_VF0, C_VP0, C_HE,
    C_DYN, C_TARGET, C_TVX, C_TVY, C_TVZ, C_SWITCH_RATE, C_DELAY_STEPS, C_FORWARD,
    C_MODE_RULE, C_NOISE, C_XI_TIME, C_DT_FAR, C_SWITCH_D, C_T_MAX,
) = range(40)  # fmt: skip
N_CFG = 40

# Per-engagement float outputs (O_T_SWITCH: when the adaptive step went fine; NaN: never).
O_T_END, O_MIN_D, O_T_MIN, O_VF_MIN, O_VP_MIN, O_VF_MAX, O_T_SWITCH = range(7)
N_OUT = 7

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
    cfg[C_LAW] = LAW_CODES[g.law]
    cfg[C_DELAY] = DELAY_CODES[g.delay]
    cfg[C_PURSUIT] = g.pursuit_gain
    cfg[C_MOTION] = MOTION_CODES[pm.motion]
    for k, c in enumerate((pm.c1, pm.c2, pm.c3, pm.c4, pm.c5, pm.c6, pm.c7, pm.c8, pm.c9)):
        cfg[C_C1 + k] = c
    cfg[C_CATCH_R] = tm.catch_radius
    cfg[C_NM_R] = tm.near_miss_radius
    cfg[C_NM_COS] = math.cos(math.radians(tm.near_miss_angle))
    cfg[C_RULE] = NEAR_MISS_CODES[tm.rule]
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
    cfg[C_MODE_RULE] = MODE_RULE_CODES[model.flight.mode_rule]
    cfg[C_NOISE] = NOISE_CODES[g.vision_noise]
    cfg[C_XI_TIME] = g.xi_time
    # range-adaptive step (MODEL §2): off means dt_far = dt and no switch to make
    cfg[C_DT_FAR] = it.dt_far if it.adaptive else it.dt
    cfg[C_SWITCH_D] = it.switch_distance if it.adaptive else 0.0
    cfg[C_T_MAX] = it.t_max
    falcon, prey_ = model.flown_species()
    fp = pack_species(falcon, model.atmosphere)
    pp = pack_species(prey_, model.atmosphere)
    return fp, pp, cfg


def species_tuple(p: np.ndarray) -> tuple[float, ...]:
    """A packed species array as the tuple the kernel is called with (the same values).

    The physics functions read either. An array handed down the non-inlined physics calls
    of the step loop costs an atomic NRT incref/decref pair per call (~17 per jinking
    step, benchmarks/lane_simd_probe.py); a tuple is passed in registers.
    """
    return tuple(float(x) for x in p)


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

    `fp`, `pp` are the packed species as tuples (`species_tuple`), so that the physics
    calls of the step loop carry no reference counting; arrays give the same bits.
    """
    dt = cfg[C_DT]
    n_steps = int(cfg[C_NSTEPS])
    tau = cfg[C_TAU]
    noise = int(cfg[C_NOISE])
    xi = vision.error_bound(cfg[C_XI], tau, cfg[C_XI_TIME], noise)
    mode_rule = int(cfg[C_MODE_RULE])
    chi = cfg[C_CHI]
    law = int(cfg[C_LAW])
    continuous = cfg[C_DELAY] == DELAY_CONTINUOUS
    pursuit = cfg[C_PURSUIT]
    motion = int(cfg[C_MOTION])
    catch_r = cfg[C_CATCH_R]
    nm_r = cfg[C_NM_R]
    nm_cos = cfg[C_NM_COS]
    nm_rule = int(cfg[C_RULE])
    orig_r = cfg[C_ORIG_R]
    ideal = cfg[C_DYN] == DYNAMICS_IDEAL
    target = int(cfg[C_TARGET])
    tv = (cfg[C_TVX], cfg[C_TVY], cfg[C_TVZ])
    switch_rate = cfg[C_SWITCH_RATE]
    n_delay = int(cfg[C_DELAY_STEPS])
    fwd = cfg[C_FORWARD]
    # Table 3 c1..c9, read by stoop.physics.prey. It stays an array view (one NRT pair per
    # step): as a tuple too, LLVM inlines prey_command, fastmath contracts multiply-adds
    # across the old call boundary, and the last bits change (~1e-15, measured)
    coef = cfg[C_C1 : C_C9 + 1]
    c8 = cfg[C_C8]
    c9 = cfg[C_C9]
    # the step: hs = dt_far until the birds first come closer than switch_d, then dt; time is
    # t_base + (steps since the switch) hs, so with no switch it is exactly n dt
    adaptive = cfg[C_DT_FAR] != dt
    far = adaptive
    hs = cfg[C_DT_FAR]
    switch_d = cfg[C_SWITCH_D]
    t_max = cfg[C_T_MAX]
    t_base = 0.0
    n_base = 0
    out[O_T_SWITCH] = math.nan

    st_vis = stream_key(seed, index, STREAM_VISION)
    st_prey = stream_key(seed, index, STREAM_PREY_FORCING)
    st_ctl = stream_key(seed, index, STREAM_CONTROL)
    st_init = stream_key(seed, index, STREAM_PREY_INIT)

    # --- initial state (MODEL §8) ---
    v_f0 = cfg[C_VF0]
    xf, vf, ezf = falcon_start(h, dist, psi, v_f0, cfg[C_HE])
    vp, ezp, st_init = prey_start(st_init, cfg[C_VP0])
    heading, side, q_jink, st_init = prey.forcing_start(st_init, c9)
    t_switch, st_prey = prey.switch_start(st_prey, switch_rate)
    xp = (0.0, 0.0, 0.0)
    if target != TARGET_PREY:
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
        # Δc_l of step 1 starts from the c_l of this force
        af, lf, mf, cl_prev = start_acceleration(
            fp, acmd_f, v_f0, exf, ezf, mode_rule, fwd, libm.cbrt
        )
    acmd_p = (0.0, 0.0, 0.0)
    if target == TARGET_PREY:
        acmd_p = prey.prey_command(
            pp, coef, motion, mode_rule, 0.0, 0.0, exp_, cross(ezp, exp_), norm(vp), heading,
            side, q_jink, prey.smooth_turn,
        )  # fmt: skip
        ap, lp, mp, _ = start_acceleration(
            pp, acmd_p, norm(vp), exp_, ezp, mode_rule, fwd, libm.cbrt
        )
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
                _record(rec, rows, t_base + (n - n_base) * hs,
                        (xf, vf, ezf, wf, lf, mf, acmd_f, accf, af),
                        (xp, vp, ezp, wp, lp, mp, acmd_p, accp, ap))  # fmt: skip
                rows += 1
                rec_count = rec_every
            rec_count -= 1
        t = t_base + (n + 1 - n_base) * hs
        r0 = vec.sub(xf, xp)

        # kick and drift (Eq 2-3)
        vfh = axpy(0.5 * hs, af, vf)
        if ideal:
            vfh = scale(vfh, v_f0 / norm(vfh))
        xf = axpy(hs, vfh, xf)
        if target == TARGET_PREY:
            vph = axpy(0.5 * hs, ap, vp)
            xp = axpy(hs, vph, xp)
        else:
            vph = tv
            xp = scale(tv, t)
        r1 = vec.sub(xf, xp)

        d_step, s = closest_approach(r0, r1)
        if d_step < min_d:
            min_d = d_step
            out[O_MIN_D] = d_step
            out[O_T_MIN] = t_base + (n - n_base + s) * hs
            out[O_VF_MIN] = norm(vfh)
            out[O_VP_MIN] = norm(vph)
        if d_step <= catch_r:
            outcome = CATCH
            t_end = t_base + (n - n_base + s) * hs
            vf, vp = vfh, vph  # the end row shows the velocities of the drift
            steps = n + 1
            break

        speed_f = norm(vfh)
        exf = scale(vfh, 1.0 / speed_f)
        ezf = carry_frame(ezf, exf)

        # vision and guidance (Eq 9-12, MODEL §6)
        if continuous:
            rt, st_vis = vision.noisy_line_of_sight(r1, xi, st_vis)
            vd = vfh if noise == NOISE_OWN_VELOCITY else vec.sub(vfh, vph)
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
        elif t >= next_sample - 1e-9 * hs:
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
            vf = axpy(0.5 * hs, af, vfh)
            vf = scale(vf, v_f0 / norm(vf))
        else:
            vf, af, ezf, wf, accf, lf, mf, cl_prev, st_ctl = bird_step(
                fp, acmd_f, vfh, speed_f, exf, ezf, wf, mode_rule, fwd, hs, chi, cl_prev, st_ctl,
                libm.atan2, libm.cbrt, libm.sincos,
            )  # fmt: skip

        # prey forcing, forces, roll, kick (MODEL §7)
        if target == TARGET_PREY:
            speed_p = norm(vph)
            exp_ = scale(vph, 1.0 / speed_p)
            ezp = carry_frame(ezp, exp_)
            if motion == MOTION_JINKING:
                q_jink, st_prey, t_switch = prey.jink_step(
                    q_jink, st_prey, t, t_switch, switch_rate, c8, c9
                )
            acmd_p = prey.prey_command(
                pp, coef, motion, mode_rule, t, xp[2], exp_, cross(ezp, exp_), speed_p, heading,
                side, q_jink, prey.smooth_turn,
            )  # fmt: skip
            vp, ap, ezp, wp, accp, lp, mp, _, _ = bird_step(
                pp, acmd_p, vph, speed_p, exp_, ezp, wp, mode_rule, fwd, hs, 0.0, 0.0, st_ctl,
                libm.atan2, libm.cbrt, libm.sincos,
            )  # fmt: skip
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
        if adaptive:
            if t >= t_max - 1e-9 * hs:  # the fixed step ends by the loop count instead
                t_end = t
                steps = n + 1
                break
            if far and norm(r1) < switch_d:  # from the next step on, the baseline dt
                far = False
                t_base = t
                n_base = n + 1
                hs = dt
                out[O_T_SWITCH] = t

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


def prepare_batch(model: Model, strategies: np.ndarray, seed: int):
    """The batch kernels' inputs and outputs (stoop.kernel, stoop.lanes): species tuples,
    configuration and strategy matrix; float outputs (NaN), outcomes, step counts."""
    if not (0 <= int(seed) < 2**63):
        raise ValueError(f"seed = {seed}: must be in [0, 2**63)")
    fp, pp, cfg = pack_model(model)
    fp, pp = species_tuple(fp), species_tuple(pp)
    strat = _strategy_matrix(strategies)
    n = strat.shape[0]
    out = (np.full((n, N_OUT), np.nan), np.empty(n, np.int8), np.empty(n, np.int64))
    return fp, pp, cfg, strat, out


def result_rows(strategies: np.ndarray, out_f, out_o, out_n) -> np.ndarray:
    """One RESULT_DTYPE row per strategy from a batch kernel's outputs."""
    res = np.empty(len(strategies), RESULT_DTYPE)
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
    fp, pp, cfg, strat, (out_f, out_o, out_n) = prepare_batch(model, strategies, seed)
    n = strat.shape[0]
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
    res = result_rows(strategies, out_f, out_o, out_n)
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
        species_tuple(fp), species_tuple(pp), cfg, float(N), float(altitude), float(distance),
        float(azimuth), int(seed), np.int64(index), out, rec, int(every), buf,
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


__all__ = [
    "CATCH", "DELAY_CODES", "DYNAMICS_CODES", "ERROR", "MOTION_CODES", "NEAR_MISS", "OUTCOMES",
    "OUTCOME_CODES", "REC_COLUMNS", "RESULT_DTYPE", "TARGET_CODES", "TIMEOUT", "kernel_hash",
    "pack_model", "run_batch", "trace",
]  # fmt: skip

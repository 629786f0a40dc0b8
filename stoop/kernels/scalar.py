"""The scalar kernel: one engagement as one @njit loop (MODEL §2, §8), and its batch drivers.

The engagement's stages live in stoop.physics.engagement (shared with the lanes kernel),
the physics they string together in stoop/physics/, the packing in
stoop.kernels.contract. Three layers, as in stumpy/stump.py: `_engage` runs one
engagement serially; `_batch_parallel` (prange) and its `_batch_serial` twin write row
i of preallocated outputs; `run_batch` / `trace` pack and unpack. This is the reference
kernel: every reading and variant of stoop.model runs here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from stoop._jit import JIT, njit
from stoop.codes import CATCH, ERROR, EVASION_NONE, NEAR_MISS, TARGET_PREY, TIMEOUT
from stoop.kernels.contract import (
    C_NSTEPS,
    C_REACT,
    DELAY_COLUMNS,
    N_OUT,
    N_REC,
    NB,
    O_T_DETECT,
    O_T_EVADE,
    batch_threads,
    delay_rows,
    pack_model,
    prepare_batch,
    result_rows,
    settings,
    species_tuple,
    write_outputs,
)
from stoop.model import Model
from stoop.physics import engagement as stage
from stoop.physics import evasion, vision
from stoop.physics.encounter import closest_approach
from stoop.physics.vec import dot, norm, scale, sub
from stoop.rng import STREAM_CONTROL, stream_key
from stoop.sampling import STRATEGY_DTYPE


@njit
def _record(rec, row, t, falcon, prey_):
    """Row `row` of a trajectory: t, then each bird's (x, v, e_z', ω, L, mode, a*, ω̇, a)."""
    if row >= rec.shape[0]:
        return  # guard: `trace` sizes rec for every row (n_steps // every + 3)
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
def _engage(fp, pp, cfg, strategy, seed, out, rec, rec_every, delay_buf, react):
    """Simulate one engagement; fill `out` (N_OUT floats); return (outcome, steps, rows).

    Kick-drift-kick with one force evaluation per step (MODEL §2): v½ = v + ½ a h,
    x += v½ h, a = F(x, v½)/m, v = v½ + ½ a h. Guidance senses at the end of the drift
    and uses v½ as the falcon's velocity; the catch test uses the closest approach of the
    linear relative motion within the step. `strategy` is (N, altitude, distance, azimuth,
    index); `fp`, `pp` the packed species as tuples (contract.species_tuple).

    `react` is the prey's reaction interval (`prey.reaction_interval`, s) or None, the
    baseline, where the prey reacts every step. None is a type of its own to numba: the
    branch on it is pruned when `_engage` is compiled, and the baseline's specialization is
    the code of before the key existed. (A branch on a value in its place, one select or
    `if` around the prey's command, made LLVM fuse other multiply-adds in the `trace`
    build: its rows moved by an ulp, tests/test_compat.py.)
    """
    s = settings(cfg)
    n_gain, index = strategy[0], np.int64(strategy[4])
    xi = vision.error_bound(s.xi, s.tau, s.xi_time, s.noise)
    falcon, prey_, forcing, sample = stage.start_state(
        fp, pp, s, xi, strategy[1], strategy[2], strategy[3], seed, index
    )
    xf, vf, ezf, af, lf, mf, cl_prev = falcon
    xp, vp, ezp, ap, lp, mp, acmd_p = prey_
    sample, st_vis = sample
    st_ctl = stream_key(seed, index, STREAM_CONTROL)
    wf = wp = accf = accp = 0.0
    acmd_f = (0.0, 0.0, 0.0)
    next_sample = stage.first_sample_time(s, sample)
    line = (0, 0)  # the delay line's (samples written, index of the one read)
    next_react = react  # the prey reacted at t = 0 (its start command)
    # the step h: dt_far until the birds first come closer than switch_d, then dt
    far, h, t_base, n_base = s.adaptive, s.dt_far, 0.0, 0
    best = (math.inf, math.nan, math.nan, math.nan)
    t_fine = math.nan  # when the step went fine (NaN: never)
    armed = False
    evade, evading = evasion.start(), False  # the prey's evasion (t_detect, t_evade, side)
    vmax2 = dot(vf, vf)
    outcome, t_end, steps, rows, rec_count = TIMEOUT, s.n_steps * s.dt, s.n_steps, 0, 0
    for n in range(s.n_steps):
        if rec_every > 0:
            if rec_count == 0:
                _record(rec, rows, stage.step_time(t_base, n, n_base, h, 0.0),
                        (xf, vf, ezf, wf, lf, mf, acmd_f, accf, af),
                        (xp, vp, ezp, wp, lp, mp, acmd_p, accp, ap))
                rows += 1
                rec_count = rec_every
            rec_count -= 1
        t = stage.step_time(t_base, n, n_base, h, 1.0)
        r0 = sub(xf, xp)
        vfh = stage.half_kick(vf, af, h)
        if s.ideal:
            vfh = scale(vfh, s.v_f0 / norm(vfh))
        xf = stage.drift(xf, vfh, h)
        if s.target == TARGET_PREY:
            vph = stage.half_kick(vp, ap, h)
            xp = stage.drift(xp, vph, h)
        else:
            vph = s.target_v
            xp = scale(s.target_v, t)
        r1 = sub(xf, xp)
        d_step, frac = closest_approach(r0, r1)
        t_at = stage.step_time(t_base, n, n_base, h, frac)
        speed_f, speed_p = norm(vfh), norm(vph)
        best = stage.closest_so_far(best, d_step, t_at, speed_f, speed_p)
        if d_step <= s.catch_r:
            outcome, t_end, steps = CATCH, t_at, n + 1
            vf, vp = vfh, vph  # the end row shows the velocities of the drift
            break
        exf = scale(vfh, 1.0 / speed_f)
        if s.continuous:
            acmd_f, line, st_vis = stage.delayed_command(
                s, xi, n_gain, t, r1, vfh, vph, acmd_f, delay_buf, line, st_vis
            )
        elif stage.sample_due(t, next_sample, h):
            acmd_f, sample, next_sample, st_vis = stage.held_command(
                s, xi, n_gain, r1, xf, vfh, sample, t, st_vis
            )
        vf, af, ezf, wf, accf, lf, mf, cl_prev, st_ctl = stage.falcon_step(
            fp, s, acmd_f, vfh, speed_f, exf, ezf, wf, accf, lf, mf, cl_prev, h, st_ctl
        )
        if s.target == TARGET_PREY and s.evasion != EVASION_NONE:
            evade, evading = evasion.track(s, evade, t, h, r1, vfh, vph)
        if evading:  # stoop's own: the evasive command instead of the forcing, from onset on
            # formed every step: the forcing's reaction clock does not hold it (MODEL §7.1)
            vp, ap, ezp, wp, accp, lp, mp, acmd_p = evasion.evasive_step(
                pp, s, evade[2], r1, vfh, vph, ezp, wp, h, st_ctl
            )
        elif s.target == TARGET_PREY:
            if react is None:  # the baseline: numba prunes the other branch at compile time
                vp, ap, ezp, wp, accp, lp, mp, acmd_p, forcing = stage.prey_step(
                    pp, s, t, xp, vph, speed_p, ezp, wp, forcing, h, st_ctl
                )
            else:
                reacts, next_react = stage.prey_reacts(t, next_react, h, react)
                vp, ap, ezp, wp, accp, lp, mp, acmd_p, forcing = stage.prey_step_reacting(
                    pp, s, t, xp, vph, speed_p, ezp, wp, forcing, h, st_ctl, acmd_p, reacts
                )
        else:
            vp = s.target_v
        if not stage.state_finite(xf, vf, ezf, xp, vp, ezp, wf, wp):
            outcome, t_end, steps = ERROR, t, n + 1
            break
        vmax2 = max(vmax2, dot(vf, vf))
        armed, missed = stage.near_miss_test(s, armed, d_step, r1, exf)
        if missed:
            outcome, t_end, steps = NEAR_MISS, t, n + 1
            break
        if s.adaptive and stage.at_time_limit(t, s.t_max, h):
            t_end, steps = t, n + 1
            break
        if stage.goes_fine(far, r1, s.switch_d):  # from the next step on, the baseline dt
            far, t_base, n_base, h = False, t, n + 1, s.dt
            t_fine = t
    outcome = write_outputs(out, outcome, best, t_end, vmax2, t_fine)
    out[O_T_DETECT], out[O_T_EVADE] = evade[0], evade[1]
    if rec_every > 0:
        _record(rec, rows, t_end, (xf, vf, ezf, wf, lf, mf, acmd_f, accf, af),
                (xp, vp, ezp, wp, lp, mp, acmd_p, accp, ap))
        rows += 1
    return outcome, steps, rows


@njit(**JIT)
def _engage_row(fp, pp, cfg, strat, seed, i, out_f, out_o, out_n, delay_rows, react):
    rec = np.empty((0, N_REC))
    buf = np.empty((delay_rows, DELAY_COLUMNS))
    strategy = (strat[i, 0], strat[i, 1], strat[i, 2], strat[i, 3], strat[i, 4])
    oc, steps, _ = _engage(fp, pp, cfg, strategy, seed, out_f[i], rec, 0, buf, react)
    out_o[i] = oc
    out_n[i] = steps


@njit(**dict(JIT, parallel=True))
def _batch_parallel(fp, pp, cfg, strat, seed, out_f, out_o, out_n, delay_rows, react):
    for i in prange(strat.shape[0]):
        _engage_row(fp, pp, cfg, strat, seed, i, out_f, out_o, out_n, delay_rows, react)


@njit(**JIT)
def _batch_serial(fp, pp, cfg, strat, seed, out_f, out_o, out_n, delay_rows, react):
    for i in range(strat.shape[0]):
        _engage_row(fp, pp, cfg, strat, seed, i, out_f, out_o, out_n, delay_rows, react)


def _reaction(cfg: np.ndarray) -> float | None:
    """`_engage`'s `react`: the reaction interval, or None (every step, the baseline)."""
    return float(cfg[C_REACT]) if cfg[C_REACT] > 0.0 else None


def run_batch(
    model: Model,
    strategies: np.ndarray,
    seed: int,
    threads: int | None = None,
    parallel: bool = True,
) -> np.ndarray:
    """stoop.kernel.run_batch through the scalar kernel (`parallel=False`: the serial twin)."""
    fp, pp, cfg, strat, (out_f, out_o, out_n) = prepare_batch(model, strategies, seed)
    rows, react = delay_rows(cfg), _reaction(cfg)
    if parallel and strat.shape[0] > 1:
        with batch_threads(threads):
            _batch_parallel(fp, pp, cfg, strat, seed, out_f, out_o, out_n, rows, react)
    else:
        _batch_serial(fp, pp, cfg, strat, seed, out_f, out_o, out_n, rows, react)
    return result_rows(strategies, out_f, out_o, out_n)


def trace(
    model: Model,
    N: float,
    altitude: float,
    distance: float,
    azimuth: float = 0.0,
    seed: int = 0,
    index: int = 0,
    every: int = 100,
    events: bool = False,
):
    """One engagement with its trajectory recorded every `every` steps.

    Returns
    -------
    result : ndarray of RESULT_DTYPE, shape (1,)
    rows : ndarray, shape (n_rows, N_REC); columns REC_COLUMNS
    events : dict, only with `events=True`
        "t_detect", "t_evade": when the prey detected the falcon and began to evade
        (`prey.evasion`, docs/model.md §7); inf: never.
    """
    if every < 1:
        raise ValueError(f"every = {every}: must be >= 1")
    fp, pp, cfg = pack_model(model)
    rec = np.full((int(cfg[C_NSTEPS]) // every + 3, N_REC), np.nan)
    out = np.full((1, N_OUT), np.nan)
    strategy = (float(N), float(altitude), float(distance), float(azimuth), float(index))
    oc, steps, rows = _engage(
        species_tuple(fp), species_tuple(pp), cfg, strategy, int(seed), out[0], rec,
        int(every), np.empty((delay_rows(cfg), DELAY_COLUMNS)), _reaction(cfg),
    )
    one = np.zeros(1, STRATEGY_DTYPE)
    one["index"], one["N"], one["altitude"] = index, N, altitude
    one["distance"], one["azimuth"] = distance, azimuth
    res = result_rows(one, out, np.array([oc], np.int8), np.array([steps], np.int64))
    if events:
        times = {"t_detect": float(out[0, O_T_DETECT]), "t_evade": float(out[0, O_T_EVADE])}
        return res, rec[:rows], times
    return res, rec[:rows]


__all__ = ["run_batch", "trace"]

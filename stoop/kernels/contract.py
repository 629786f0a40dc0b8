"""What both batch kernels are handed and hand back: the packing contract.

A `Model` becomes three flat inputs (`pack_model`): the falcon's and the prey's packed
species (stoop.species, as tuples) and `cfg`, one float64 array of the scalar settings.
Only this module knows cfg's slots: a kernel reads them through `settings(cfg)`, a
named tuple with typed fields. `prepare_batch` adds the strategy matrix and the output
arrays; `result_rows` turns the outputs into RESULT_DTYPE rows. The outputs per
engagement are N_OUT floats (O_*), an outcome code and a step count.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Iterator
from contextlib import contextmanager

import numba
import numpy as np

from stoop._jit import INLINE, njit
from stoop.codes import (
    DELAY_CODES,
    DELAY_CONTINUOUS,
    DYNAMICS_CODES,
    DYNAMICS_IDEAL,
    ERROR,
    EVASION_CODES,
    EVASION_NONE,
    LAW_CODES,
    MODE_RULE_CODES,
    MOTION_CODES,
    NEAR_MISS_CODES,
    NOISE_CODES,
    PHASE_RANDOM,
    SAMPLE_PHASE_CODES,
    TARGET_CODES,
)
from stoop.model import Model
from stoop.sampling import STRATEGY_DTYPE
from stoop.schema import RESULT_DTYPE
from stoop.species import pack_species

(
    C_DT, C_NSTEPS, C_TAU, C_XI, C_CHI, C_LAW, C_DELAY, C_PURSUIT, C_MOTION,
    C_C1, C_C2, C_C3, C_C4, C_C5, C_C6, C_C7, C_C8, C_C9,
    C_CATCH_R, C_NM_R, C_NM_COS, C_RULE, C_ORIG_R, C_VF0, C_VP0, C_HE,
    C_DYN, C_TARGET, C_TVX, C_TVY, C_TVZ, C_SWITCH_RATE, C_DELAY_STEPS, C_FORWARD,
    C_MODE_RULE, C_NOISE, C_XI_TIME, C_DT_FAR, C_SWITCH_D, C_T_MAX,
    C_REACT, C_PHASE,
    C_EVASION, C_DETECT_D, C_EVADE_DELAY, C_GAMBIT_D,
) = range(46)
N_CFG = 46

#: m/s, more than falcon and prey ever close at (their terminal dives, 123 + 52 m/s):
#: the range-adaptive step's margin ahead of the prey's detection distance (pack_model).
CLOSING_SPEED_BOUND = 200.0

#: Per-engagement float outputs (O_T_SWITCH: when the adaptive step went fine; NaN: never;
#: O_T_DETECT, O_T_EVADE: when the prey detected the falcon and began to evade, inf: never,
#: written by the scalar kernel for `trace`).
O_T_END, O_MIN_D, O_T_MIN, O_VF_MIN, O_VP_MIN, O_VF_MAX, O_T_SWITCH, O_T_DETECT, O_T_EVADE = (
    range(9))
N_OUT = 9

#: Trajectory record columns (`stoop.kernel.trace`): time, then the same columns per bird.
BIRD_COLUMNS = (
    "x", "y", "z", "vx", "vy", "vz", "ez_x", "ez_y", "ez_z", "roll_rate", "lift", "mode",
    "acmd_x", "acmd_y", "acmd_z", "roll_acc", "ax", "ay", "az",
)
REC_COLUMNS = ("t",) + tuple(f"falcon_{c}" for c in BIRD_COLUMNS) + tuple(
    f"prey_{c}" for c in BIRD_COLUMNS
)
N_REC = len(REC_COLUMNS)
NB = len(BIRD_COLUMNS)

#: The settings of one scenario as the kernels read them (field: meaning, MODEL section).
Settings = namedtuple(
    "Settings",
    [
        "dt",  # baseline step, s (§2)
        "n_steps",  # steps of the fixed step to t_max (int)
        "tau", "xi", "xi_time", "noise", "chi",  # vision and control error (§4.5, §6)
        "law", "continuous", "pursuit", "n_delay",  # guidance law and delay form (§6)
        "motion", "coef", "switch_rate",  # prey forcing: motion code, c1..c9 (array) (§7)
        "catch_r", "nm_r", "nm_cos", "nm_rule", "orig_r",  # termination (§8)
        "v_f0", "v_p0", "heading_error",  # start (§8)
        "ideal", "target", "target_v",  # closed-form checks: point mass, fixed targets
        "fwd", "mode_rule",  # forward force on (1.0) or off; the mode rule (§4.4)
        "adaptive", "dt_far", "switch_d", "t_max",  # the range-adaptive step (§2)
        "react",  # the prey's reaction interval, s; 0: it reacts every step (§7)
        "phase_random",  # the sampling clock's phase drawn per engagement (§6)
        # the prey's evasion (stoop's own, §7): tactic code, detection distance, delay,
        # gambit distance
        "evasion", "detect_d", "evade_delay", "gambit_d",
    ],
)


@njit(**INLINE)
def settings(cfg):
    """The named settings of a packed cfg array (read once per engagement)."""
    return Settings(
        cfg[C_DT], int(cfg[C_NSTEPS]),
        cfg[C_TAU], cfg[C_XI], cfg[C_XI_TIME], int(cfg[C_NOISE]), cfg[C_CHI],
        int(cfg[C_LAW]), cfg[C_DELAY] == DELAY_CONTINUOUS, cfg[C_PURSUIT],
        int(cfg[C_DELAY_STEPS]),
        int(cfg[C_MOTION]), cfg[C_C1 : C_C9 + 1], cfg[C_SWITCH_RATE],
        cfg[C_CATCH_R], cfg[C_NM_R], cfg[C_NM_COS], int(cfg[C_RULE]), cfg[C_ORIG_R],
        cfg[C_VF0], cfg[C_VP0], cfg[C_HE],
        cfg[C_DYN] == DYNAMICS_IDEAL, int(cfg[C_TARGET]), (cfg[C_TVX], cfg[C_TVY], cfg[C_TVZ]),
        cfg[C_FORWARD], int(cfg[C_MODE_RULE]),
        cfg[C_DT_FAR] != cfg[C_DT], cfg[C_DT_FAR], cfg[C_SWITCH_D], cfg[C_T_MAX],
        cfg[C_REACT], cfg[C_PHASE] == PHASE_RANDOM,
        int(cfg[C_EVASION]), cfg[C_DETECT_D], cfg[C_EVADE_DELAY], cfg[C_GAMBIT_D],
    )


def pack_model(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(falcon array, prey array, cfg array) for the kernels."""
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
    cfg[C_REACT] = pm.reaction_interval or 0.0
    cfg[C_PHASE] = SAMPLE_PHASE_CODES[g.sample_phase]
    cfg[C_EVASION] = EVASION_CODES[pm.evasion]
    cfg[C_DETECT_D] = pm.detection_distance
    cfg[C_EVADE_DELAY] = pm.evasion_delay
    cfg[C_GAMBIT_D] = pm.gambit_distance
    if it.adaptive and cfg[C_EVASION] != EVASION_NONE:
        # the prey's detection falls in a fine step: the step goes fine before the birds
        # are within detection_distance, by more than they close in one far step
        # (docs/model.md §2)
        early = pm.detection_distance + CLOSING_SPEED_BOUND * it.dt_far
        cfg[C_SWITCH_D] = max(cfg[C_SWITCH_D], early)
    falcon, prey_ = model.flown_species()
    fp = pack_species(falcon, model.atmosphere, model.flight.roll_moment)
    pp = pack_species(prey_, model.atmosphere, model.flight.roll_moment)
    return fp, pp, cfg


def delay_rows(cfg: np.ndarray) -> int:
    """Rows of the continuous delay line's ring (engagement.delayed_command), at least one
    so that the buffer always exists. The samples from the one read (taken at most one
    step before t - τ) to the newest span less than τ + dt_far at spacing ≥ dt."""
    if cfg[C_DELAY_STEPS] == 0:
        return 1
    return int(cfg[C_DELAY_STEPS]) + math.ceil(cfg[C_DT_FAR] / cfg[C_DT] - 1e-9) + 1


#: Columns of a delay-line row: the sample's time, λ, r̃, v_d.
DELAY_COLUMNS = 10


def species_tuple(p: np.ndarray) -> tuple[float, ...]:
    """A packed species array as the tuple the kernels are called with (the same values).

    An array handed down the non-inlined physics calls of the step loop costs an atomic
    NRT incref/decref pair per call (~17 per jinking step); a tuple is passed in registers.
    """
    return tuple(float(x) for x in p)


def strategy_matrix(strategies: np.ndarray) -> np.ndarray:
    """Columns N, altitude, distance, azimuth, index (float64) of STRATEGY_DTYPE rows."""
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
    """The batch kernels' inputs and outputs: species tuples, cfg and strategy matrix;
    float outputs (NaN), outcomes, step counts."""
    if not (0 <= int(seed) < 2**63):
        raise ValueError(f"seed = {seed}: must be in [0, 2**63)")
    fp, pp, cfg = pack_model(model)
    fp, pp = species_tuple(fp), species_tuple(pp)
    strat = strategy_matrix(strategies)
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


@njit(**INLINE)
def write_outputs(out, outcome, best, t_end, vmax2, t_switch):
    """out[:] of a finished engagement: best = the closest approach (distance, time, both
    speeds, MODEL §8); an engagement never closer than inf is an error. Returns the outcome."""
    if math.isfinite(best[0]):
        out[O_MIN_D], out[O_T_MIN], out[O_VF_MIN], out[O_VP_MIN] = best
    else:
        outcome = ERROR
    out[O_T_END] = t_end
    out[O_VF_MAX] = math.sqrt(vmax2)
    out[O_T_SWITCH] = t_switch
    return outcome


@contextmanager
def batch_threads(threads: int | None) -> Iterator[int]:
    """numba's threads for one batch call (all, or `threads`), handing out loop iterations
    one at a time: engagements last from one step to 4e5, and equal static blocks would give
    one thread all the timeouts. Restores both settings afterwards; yields the count."""
    old, old_chunk = numba.get_num_threads(), numba.get_parallel_chunksize()
    if threads is not None:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    numba.set_parallel_chunksize(1)
    try:
        yield numba.get_num_threads()
    finally:
        numba.set_parallel_chunksize(old_chunk)
        numba.set_num_threads(old)

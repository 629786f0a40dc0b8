"""The lanes kernel (issue #13): W engagements per thread advanced together, step by step.

The state of W engagements lives in one per-thread array `S[row, lane]` of constant shape
(structure of arrays), allocated in the function that runs the step loop: LLVM then sees
constant strides, proves the rows disjoint and vectorises the lane loops (zmm, W = 8;
benchmarks/lane_simd_probe.py). Each step is

1. `_drift_stage` (vector): kick, drift, closest approach so far, catch, both frames,
   the prey's a_max;
2. per lane, scalar and rare: a vision sample and guidance command every τ
   (`_sample`, the scalar physics functions), a jinking switch (`prey.jink_step`); a
   step where no lane has one due skips this pass (`_any_due`, one vector test);
3. `_force_stage` (vector): the prey's command and both birds' flight step, branch-free
   with stoop.kernels.lanemath's atan2 / cbrt / sincos;
4. `_end_stage` (vector): finiteness, near miss, timeout as selects;
5. per lane, scalar: a finished lane writes its row and takes its share's next engagement.

Every stage reads and writes one lane's column only, with the same instructions for every
lane, so a row does not depend on its lane, its neighbours, the refill order, threads or
splits (tests/test_lanes.py). Against the scalar kernel (stoop.kernel) rows agree to
rounding (lanemath's ≤ 2 ulp, fused multiply-adds in other places), not bit for bit.

Scope (`check_model`): the code mode rule, full dynamics, prey target, constant friction
coefficients; straight, smooth or jinking prey (the smooth turn's sin and pow by libm, per
lane in a scalar pass); sample-and-hold or continuous vision (its delay line per lane, in
the scalar pass), any χ (the falcon's step with the control error a lane loop of its own),
fixed or range-adaptive step; both roll moments, either sampling phase and the prey's
reaction interval (a per-lane test in the scalar pass, a select in the vector stage).
Anything else raises ConfigError; `trace` stays scalar.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings

import numba
import numpy as np
from numba import prange
from numba.cpython.unsafe.tuple import tuple_setitem
from numba.extending import overload

from stoop._jit import JIT, njit
from stoop.codes import (
    CATCH,
    ERROR,
    EVASION_NONE,
    FRICTION_CONSTANT,
    MODE_RULE_CODE,
    MOTION_JINKING,
    MOTION_SMOOTH,
    MOTION_STRAIGHT,
    NEAR_MISS,
    TIMEOUT,
)
from stoop.kernels import lanemath
from stoop.kernels.atomic import fetch_add
from stoop.kernels.contract import (
    DELAY_COLUMNS,
    Settings,
    batch_threads,
    delay_rows,
    prepare_batch,
    result_rows,
    settings,
    write_outputs,
)
from stoop.kernels.scope import check_lanes_model as check_model
from stoop.model import Model
from stoop.physics import engagement as stage
from stoop.physics import evasion, prey, vision
from stoop.physics.flight import bird_step, carry_frame
from stoop.physics.prey import K_C1, K_C2, K_C3, K_C8, K_C9
from stoop.physics.vec import cross, dot, norm, scale
from stoop.rng import STREAM_CONTROL, stream_key
from stoop.species import S_FRICTION

#: Lanes per thread, a compile-time constant: one zmm register of float64.
W = 8
#: The lanes kernel runs only as loaded from numba's on-disk cache: a fresh build, a
#: build compiled with cache=True and the cached build each gave other last bits (~1e-14,
#: the same outcomes and step counts; measured, issues #19-#20), while cached builds agree
#: from process to process. So a process that finds no cached build has a subprocess
#: compile and store it (`_ensure_cached`), then loads it: every process runs the same
#: bits, and compilation is paid once per checkout and machine, not once per process.
LANE_JIT = dict(JIT)
#: numba IR-level inlining: a call left in a lane loop stops LLVM's vectoriser.
LANE = dict(LANE_JIT, inline="always")
#: bird_step's control-error stream: unused at χ = 0
_NO_STREAM = np.uint64(0)

# Rows of a bird's block of S: the flight step's inputs, its outputs, then x, v, a.
R_ACMD, R_VH, R_SPEED, R_EX, R_EZ, R_OMEGA = 0, 3, 6, 7, 10, 13
R_OUT = 14  # v (3), a (3), e_z' (3), ω
B_X, B_V, B_A = 24, 27, 30
NB_ROWS = 33
F0, P0 = 0, NB_ROWS  # falcon, prey
_g = 2 * NB_ROWS
# per engagement: jinking q, heading d, relative position r1, closest approach so far
# (distance, time, both speeds), max speed², steps, this step's distance and fraction,
# caught, armed, outcome (-1 running), t_end, N; the step (range-adaptive, MODEL §2):
# its length h, t_base and n_base (time is t_base + (n - n_base) h), far, when it went
# fine, and the time t at the end of this step; smooth prey: its side s and this step's
# turn factor (prey.smooth_turn, by libm in a scalar pass); the falcon's last c_l (the
# control error's Δc_l, χ > 0); whether the prey holds its command this step
# (prey.reaction_interval: it did not react); the prey's a_max at this step's speed;
# the falcon's control-error stream (χ > 0), its uint64 state as the bits of a float64
# (lanemath.u64_f64): a second array written in `_falcon_step_chi`'s lane loop would
# keep LLVM from vectorising it (it cannot prove the two arrays apart)
G_Q, G_HEAD, G_R1 = _g, _g + 3, _g + 6
(
    G_MIND, G_TMIN, G_VFMIN, G_VPMIN, G_VMAX2, G_N, G_DSTEP, G_S, G_CAUGHT, G_ARMED,
    G_OUTCOME, G_TEND, G_NGAIN, G_HS, G_TBASE, G_NBASE, G_FAR, G_TSWITCH, G_T, G_SIDE,
    G_TURN, G_CL, G_HOLD, G_AMAX, G_CTL,
) = range(_g + 9, _g + 34)
NS = _g + 34
# Per-lane state of the scalar stages: the last sample (r̃, r, x_f, t), next sample time,
# next jinking switch, the continuous delay line's (written, read), the sampling clock's
# phase φ, the prey's next reaction; the prey's evasion (evasion.track's t_detect, t_evade,
# side; whether it evades this step, and its evasive a*); uint64 rows: vision and
# prey-forcing streams.
L_RT, L_R, L_XF, L_TPREV, L_NEXT, L_TSW, L_WRITTEN, L_READ = 0, 3, 6, 9, 10, 11, 12, 13
L_PHASE, L_REACT = 14, 15
L_TDET, L_TEVADE, L_ESIDE, L_EVADE, L_EACMD = 16, 17, 18, 19, 20
NL = 23
U_VIS, U_PREY = 0, 1
NU = 2


# --- vector stages: one lane per iteration, selects instead of branches ----------------


@njit(**LANE)
def _get3(S, r, i):
    """Rows r, r + 1, r + 2 of lane i as a vector (tuple)."""
    return (S[r, i], S[r + 1, i], S[r + 2, i])


@njit(**LANE)
def _put3(S, r, i, a):
    """Store the vector a in rows r, r + 1, r + 2 of lane i."""
    S[r, i], S[r + 1, i], S[r + 2, i] = a[0], a[1], a[2]


@njit(**LANE)
def _copy_row(S, src, dst):
    """Row src of S into row dst, all W lanes."""
    for i in range(W):
        S[dst, i] = S[src, i]


@njit(**LANE)
def _carry_frame(S, b, i):
    """Speed, e_x' and e_z' carried onto it (flight.carry_frame, MODEL §1) of bird b."""
    vh = _get3(S, b + R_VH, i)
    speed = norm(vh)
    ex = scale(vh, 1.0 / speed)
    S[b + R_SPEED, i] = speed
    _put3(S, b + R_EX, i, ex)
    _put3(S, b + R_EZ, i, carry_frame(_get3(S, b + R_EZ, i), ex))


@njit(**LANE)
def _kick_drift(S, b, i):
    """v½ = v + ½ a h, x += v½ h (Eq 2-3, engagement.half_kick and drift), h the lane's step.

    Written out here, component by component, as is `_drift_stage`: the shape of this
    vector loop decides which multiply-adds the compiler fuses, and every rewrite through
    the shared stages tried (6 variants, docs/kernels.md) moved last bits (~1e-14) of the
    rows; tests/test_lanes.py checks both against the shared stages."""
    hs = S[G_HS, i]
    for k in range(3):
        vh = 0.5 * hs * S[b + B_A + k, i] + S[b + B_V + k, i]
        S[b + R_VH + k, i] = vh
        S[b + B_X + k, i] = hs * vh + S[b + B_X + k, i]


@njit(**LANE)
def _drift_stage(S, catch_r, pp):
    """Kick, drift, closest approach within the step (encounter.closest_approach), the
    closest approach so far and its outputs (engagement.closest_so_far, step_time), catch,
    both birds' frames: the stages, written out for the vectoriser (see `_kick_drift`);
    the prey's a_max at its new speed, for `_prey_command` (whose loop is left scalar)."""
    for i in range(W):
        r0x = S[F0 + B_X, i] - S[P0 + B_X, i]
        r0y = S[F0 + B_X + 1, i] - S[P0 + B_X + 1, i]
        r0z = S[F0 + B_X + 2, i] - S[P0 + B_X + 2, i]
        _kick_drift(S, F0, i)
        _kick_drift(S, P0, i)
        r1x = S[F0 + B_X, i] - S[P0 + B_X, i]
        r1y = S[F0 + B_X + 1, i] - S[P0 + B_X + 1, i]
        r1z = S[F0 + B_X + 2, i] - S[P0 + B_X + 2, i]
        S[G_R1, i], S[G_R1 + 1, i], S[G_R1 + 2, i] = r1x, r1y, r1z
        dx, dy, dz = r1x - r0x, r1y - r0y, r1z - r0z
        dd = dx * dx + dy * dy + dz * dz
        sc = min(1.0, max(0.0, -(r0x * dx + r0y * dy + r0z * dz) / (1.0 if dd <= 0.0 else dd)))
        sc = sc if dd > 0.0 else 0.0
        cx, cy, cz = sc * dx + r0x, sc * dy + r0y, sc * dz + r0z
        d_step = math.sqrt(cx * cx + cy * cy + cz * cz)
        hs, t_base, k_n = S[G_HS, i], S[G_TBASE, i], S[G_N, i] - S[G_NBASE, i]
        S[G_T, i] = t_base + (k_n + 1.0) * hs
        t_at = t_base + (k_n + sc) * hs
        closer = d_step < S[G_MIND, i]
        fx, fy, fz = S[F0 + R_VH, i], S[F0 + R_VH + 1, i], S[F0 + R_VH + 2, i]
        px, py, pz = S[P0 + R_VH, i], S[P0 + R_VH + 1, i], S[P0 + R_VH + 2, i]
        vfn = math.sqrt(fx * fx + fy * fy + fz * fz)
        vpn = math.sqrt(px * px + py * py + pz * pz)
        S[G_MIND, i] = d_step if closer else S[G_MIND, i]
        S[G_TMIN, i] = t_at if closer else S[G_TMIN, i]
        S[G_VFMIN, i] = vfn if closer else S[G_VFMIN, i]
        S[G_VPMIN, i] = vpn if closer else S[G_VPMIN, i]
        caught = d_step <= catch_r
        S[G_CAUGHT, i] = 1.0 if caught else 0.0
        S[G_TEND, i] = t_at if caught else S[G_TEND, i]
        S[G_DSTEP, i] = d_step
        _carry_frame(S, F0, i)
        _carry_frame(S, P0, i)
        S[G_AMAX, i] = prey.max_normal_acceleration(pp, S[P0 + R_SPEED, i], MODE_RULE_CODE)


@njit(**LANE)
def _prey_command(S, i, coef, motion):
    """The prey's command a* (prey.prey_command, Eq 13-16, MODEL §7): its motion's at the
    a_max `_drift_stage` computed."""
    ex, ez = _get3(S, P0 + R_EX, i), _get3(S, P0 + R_EZ, i)
    # smooth: the turn factor computed before, in place of t (prey.given_turn)
    a = prey.motion_command(
        S[G_AMAX, i], coef, motion, S[G_TURN, i], S[P0 + B_X + 2, i], ex, cross(ez, ex),
        _get3(S, G_HEAD, i), S[G_SIDE, i], _get3(S, G_Q, i), prey.given_turn,
    )
    held = _get3(S, P0 + R_ACMD, i)  # a select: between reactions the command is held
    hold = S[G_HOLD, i] != 0.0
    _put3(S, P0 + R_ACMD, i, (held[0] if hold else a[0], held[1] if hold else a[1],
                              held[2] if hold else a[2]))


@njit(**LANE)
def _bird_step(p, S, b, fwd_on):
    """flight.bird_step (χ = 0, code mode rule) for the W lanes of bird block b, with
    stoop.kernels.lanemath's transcendentals: inlined, the lane loop is call-free and vectorises."""
    o = b + R_OUT
    for i in range(W):
        v, a, ez, omega, _, _, _, _, _ = bird_step(
            p, _get3(S, b + R_ACMD, i), _get3(S, b + R_VH, i), S[b + R_SPEED, i],
            _get3(S, b + R_EX, i), _get3(S, b + R_EZ, i), S[b + R_OMEGA, i], MODE_RULE_CODE,
            fwd_on, S[G_HS, i], 0.0, 0.0, _NO_STREAM, lanemath.atan2, lanemath.cbrt,
            lanemath.sincos,
        )
        _put3(S, o, i, v)
        _put3(S, o + 3, i, a)
        _put3(S, o + 6, i, ez)
        S[o + 9, i] = omega


@njit(**LANE)
def _falcon_step_chi(p, S, fwd_on, chi):
    """`_bird_step` of the falcon with the control error (χ > 0, MODEL §4.5): its c_l
    and the control stream carried per lane, both in S. A loop of its own, so that at
    χ = 0 the falcon's step is the same code as before (its lane loop, its bits)."""
    o = F0 + R_OUT
    for i in range(W):
        v, a, ez, omega, _, _, _, cl, st = bird_step(
            p, _get3(S, F0 + R_ACMD, i), _get3(S, F0 + R_VH, i), S[F0 + R_SPEED, i],
            _get3(S, F0 + R_EX, i), _get3(S, F0 + R_EZ, i), S[F0 + R_OMEGA, i], MODE_RULE_CODE,
            fwd_on, S[G_HS, i], chi, S[G_CL, i], lanemath.f64_u64(S[G_CTL, i]),
            lanemath.atan2, lanemath.cbrt, lanemath.sincos,
        )
        _put3(S, o, i, v)
        _put3(S, o + 3, i, a)
        _put3(S, o + 6, i, ez)
        S[o + 9, i] = omega
        S[G_CL, i] = cl
        S[G_CTL, i] = lanemath.u64_f64(st)


@njit(**LANE)
def _force_stage(fp, pp, S, fwd_on, coef, motion, chi, L, evading):
    """The prey's command, both birds' flight step, and the step's new v, a, e_z', ω.
    `evading`: some lane evades this step (`_evade`), and flies its evasive a* instead."""
    # the motion a constant in each loop: its other commands fold away
    if motion == MOTION_JINKING:
        for i in range(W):
            _prey_command(S, i, coef, MOTION_JINKING)
    elif motion == MOTION_SMOOTH:
        for i in range(W):
            _prey_command(S, i, coef, MOTION_SMOOTH)
    else:
        for i in range(W):
            _prey_command(S, i, coef, MOTION_STRAIGHT)
    if evading:  # a loop of its own: without evasion, the steps' loops are as before
        for i in range(W):
            if L[L_EVADE, i] != 0.0:
                _put3(S, P0 + R_ACMD, i, _get3(L, L_EACMD, i))
    if chi > 0.0:
        _falcon_step_chi(fp, S, fwd_on, chi)
    else:
        _bird_step(fp, S, F0, fwd_on)
    _bird_step(pp, S, P0, fwd_on)
    for b in (F0, P0):  # lanes innermost: a row of S is one register of W lanes
        for k in range(3):
            _copy_row(S, b + R_OUT + k, b + B_V + k)
            _copy_row(S, b + R_OUT + 3 + k, b + B_A + k)
            _copy_row(S, b + R_OUT + 6 + k, b + R_EZ + k)
        _copy_row(S, b + R_OUT + 9, b + R_OMEGA)


@njit(**LANE)
def _end_stage(S, s):
    """Finiteness, max speed, near miss, timeout, the switch to the fine step (the
    engagement stages, in the scalar kernel's order); the outcome as selects."""
    for i in range(W):
        vf = _get3(S, F0 + B_V, i)
        finite = stage.state_finite(
            _get3(S, F0 + B_X, i), vf, _get3(S, F0 + R_EZ, i), _get3(S, P0 + B_X, i),
            _get3(S, P0 + B_V, i), _get3(S, P0 + R_EZ, i), S[F0 + R_OMEGA, i],
            S[P0 + R_OMEGA, i],
        )
        err = not finite
        caught = S[G_CAUGHT, i] != 0.0
        v2 = dot(vf, vf)
        S[G_VMAX2, i] = v2 if (v2 > S[G_VMAX2, i] and not caught and not err) else S[G_VMAX2, i]
        r1 = _get3(S, G_R1, i)
        armed, miss = stage.near_miss_test(
            s, S[G_ARMED, i] != 0.0, S[G_DSTEP, i], r1, _get3(S, F0 + R_EX, i)
        )
        S[G_ARMED, i] = 1.0 if armed else 0.0
        n1 = S[G_N, i] + 1.0
        t = S[G_T, i]
        hs = S[G_HS, i]
        at_t_max = s.adaptive and stage.at_time_limit(t, s.t_max, hs)
        exhausted = n1 >= s.n_steps  # the fixed step ends by the count
        out_ = float(TIMEOUT) if (at_t_max or exhausted) else -1.0
        out_ = float(NEAR_MISS) if miss else out_
        out_ = float(ERROR) if err else out_
        out_ = float(CATCH) if caught else out_
        S[G_OUTCOME, i] = out_
        # t_end: n_steps dt when the step count ends a (fixed-step) run, as the scalar kernel
        t_end = s.n_steps * s.dt if (exhausted and not at_t_max and not miss and not err) else t
        S[G_TEND, i] = S[G_TEND, i] if caught else t_end
        go_fine = stage.goes_fine(S[G_FAR, i] != 0.0, r1, s.switch_d) and out_ < 0.0
        S[G_FAR, i] = 0.0 if go_fine else S[G_FAR, i]
        S[G_TBASE, i] = t if go_fine else S[G_TBASE, i]
        S[G_NBASE, i] = n1 if go_fine else S[G_NBASE, i]
        S[G_HS, i] = s.dt if go_fine else hs
        S[G_TSWITCH, i] = t if go_fine else S[G_TSWITCH, i]
        S[G_N, i] = n1


def _constant_friction(p):
    """Species parameters p with the friction rule a compile-time constant: check_model
    allows constant friction only, and so the Blasius branch of aero.friction_coefficient
    folds away instead of being computed in every lane of every step. (This is the plain
    Python form, for NUMBA_DISABLE_JIT; compiled, `_constant_friction_jit`.)"""
    return p[:S_FRICTION] + (float(FRICTION_CONSTANT),) + p[S_FRICTION + 1 :]


@overload(_constant_friction, inline="always")
def _constant_friction_jit(p):
    return lambda p: tuple_setitem(p, S_FRICTION, FRICTION_CONSTANT)


@njit(**LANE)
def _coefficients(c):
    """The prey's c1..c9 as a tuple: constants in the lane loops, where loads from an
    array that might alias S stopped the vectoriser."""
    return (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8])


def _array_free(s):
    """Settings s with c1..c9 a tuple instead of a slice of cfg: a Settings that holds no
    array is passed into a lane loop without NRT_incref / NRT_decref (atomic calls, which
    also kept `_end_stage`'s loop from vectorising). (Plain Python form, for
    NUMBA_DISABLE_JIT; compiled, `_array_free_jit`.)"""
    return s._replace(coef=_coefficients(s.coef))


@overload(_array_free, inline="always")
def _array_free_jit(s):
    fields = ", ".join("_coefficients(s.coef)" if f == "coef" else f"s.{f}"
                       for f in Settings._fields)
    scope = {"Settings": Settings, "_coefficients": _coefficients}
    exec(f"def impl(s):\n    return Settings({fields})", scope)
    return scope["impl"]


@njit(**LANE)
def _any_due(S, L, jinking):
    """Whether some lane has a vision sample (sample-and-hold) or, jinking, a switch due
    in this step: without them, and with the prey reacting every step, the scalar stages
    have nothing to do. One vector test instead of W branches."""
    due = False
    for i in range(W):
        t = S[G_T, i]
        due |= stage.sample_due(t, L[L_NEXT, i], S[G_HS, i]) | (jinking & (L[L_TSW, i] <= t))
    return due


# --- scalar stages: per lane, rare -----------------------------------------------------


@njit(**LANE_JIT)
def _sample(S, L, U, i, t, s, xi):
    """A vision sample and the guidance command held until the next (stage.held_command)."""
    sample = (_get3(L, L_RT, i), _get3(L, L_R, i), _get3(L, L_XF, i), L[L_TPREV, i],
              L[L_PHASE, i])
    acmd, sample, L[L_NEXT, i], U[U_VIS, i] = stage.held_command(
        s, xi, S[G_NGAIN, i], _get3(S, G_R1, i), _get3(S, F0 + B_X, i),
        _get3(S, F0 + R_VH, i), sample, t, U[U_VIS, i],
    )
    _put3(S, F0 + R_ACMD, i, acmd)
    _put3(L, L_RT, i, sample[0])
    _put3(L, L_R, i, sample[1])
    _put3(L, L_XF, i, sample[2])
    L[L_TPREV, i] = sample[3]


@njit(**LANE_JIT)
def _delayed(S, L, U, D, i, t, s, xi):
    """Continuous vision (stage.delayed_command): this step's sample into lane i's delay
    line `D[i]`, the command from the one taken τ ago."""
    acmd, line, U[U_VIS, i] = stage.delayed_command(
        s, xi, S[G_NGAIN, i], t, _get3(S, G_R1, i), _get3(S, F0 + R_VH, i),
        _get3(S, P0 + R_VH, i), _get3(S, F0 + R_ACMD, i), D[i],
        (np.int64(L[L_WRITTEN, i]), np.int64(L[L_READ, i])), U[U_VIS, i],
    )
    _put3(S, F0 + R_ACMD, i, acmd)
    L[L_WRITTEN, i], L[L_READ, i] = line


@njit(**LANE_JIT)
def _jink(S, L, U, i, t, rate, c8, c9):
    """prey.jink_step: the jinking direction q after the switches due by t (Eq 16)."""
    q = (S[G_Q, i], S[G_Q + 1, i], S[G_Q + 2, i])
    q, U[U_PREY, i], L[L_TSW, i] = prey.jink_step(q, U[U_PREY, i], t, L[L_TSW, i], rate, c8, c9)
    S[G_Q, i], S[G_Q + 1, i], S[G_Q + 2, i] = q


@njit(**LANE_JIT)
def _evade(pp, S, L, i, t, s):
    """The prey's detection and onset (evasion.track) and, once it evades, its evasive
    command (evasion.evasive_command) for `_force_stage`. Returns whether it evades."""
    r1, vfh, vph = _get3(S, G_R1, i), _get3(S, F0 + R_VH, i), _get3(S, P0 + R_VH, i)
    state = (L[L_TDET, i], L[L_TEVADE, i], L[L_ESIDE, i])
    state, evading = evasion.track(s, state, t, S[G_HS, i], r1, vfh, vph)
    L[L_TDET, i], L[L_TEVADE, i], L[L_ESIDE, i] = state
    L[L_EVADE, i] = 1.0 if evading else 0.0
    if evading:
        _put3(L, L_EACMD, i, evasion.evasive_command(
            pp, MODE_RULE_CODE, s.evasion, state[2], r1, vfh, vph))
    return evading


@njit(**LANE_JIT)
def _put_bird(S, b, i, x, v, a, ez):
    for k in range(3):
        S[b + B_X + k, i], S[b + B_V + k, i], S[b + B_A + k, i] = x[k], v[k], a[k]
        S[b + R_EZ + k, i] = ez[k]
        S[b + R_ACMD + k, i] = 0.0
    S[b + R_OMEGA, i] = 0.0


@njit(**LANE_JIT)
def _start(fp, pp, s, xi, S, L, U, i, strat, k, seed):
    """Lane i starts engagement k of `strat`: the engagement's start state (MODEL §8)."""
    falcon, prey_, forcing, (sample, st_vis) = stage.start_state(
        fp, pp, s, xi, strat[k, 1], strat[k, 2], strat[k, 3], seed, np.int64(strat[k, 4])
    )
    xf, vf, ezf, af, _, _, cl_prev = falcon
    xp, vp, ezp, ap, _, _, _ = prey_
    heading, side, q_jink, t_switch, st_prey = forcing
    _put_bird(S, F0, i, xf, vf, af, ezf)
    _put_bird(S, P0, i, xp, vp, ap, ezp)
    _put3(S, P0 + R_ACMD, i, prey_[6])  # the start command, held until a first reaction
    _put3(S, G_Q, i, q_jink)
    _put3(S, G_HEAD, i, heading)
    _put3(L, L_RT, i, sample[0])
    _put3(L, L_R, i, sample[1])
    _put3(L, L_XF, i, sample[2])
    S[G_MIND, i] = math.inf
    S[G_TMIN, i] = math.nan
    S[G_VFMIN, i] = math.nan
    S[G_VPMIN, i] = math.nan
    S[G_VMAX2, i] = dot(vf, vf)
    S[G_N, i] = 0.0
    S[G_CAUGHT, i] = 0.0
    S[G_ARMED, i] = 0.0
    S[G_OUTCOME, i] = -1.0
    S[G_TEND, i] = math.nan
    S[G_NGAIN, i] = strat[k, 0]
    S[G_HS, i] = s.dt_far
    S[G_TBASE, i] = 0.0
    S[G_NBASE, i] = 0.0
    S[G_FAR, i] = 1.0 if s.adaptive else 0.0
    S[G_TSWITCH, i] = math.nan
    S[G_SIDE, i] = side
    S[G_TURN, i] = 0.0
    S[G_CL, i] = cl_prev
    L[L_TPREV, i] = sample[3]
    L[L_NEXT, i] = stage.first_sample_time(s, sample)
    L[L_PHASE, i] = sample[4]
    L[L_REACT, i] = s.react
    S[G_HOLD, i] = 0.0
    L[L_TSW, i] = t_switch
    L[L_WRITTEN, i] = 0.0
    L[L_READ, i] = 0.0
    L[L_TDET, i], L[L_TEVADE, i], L[L_ESIDE, i] = evasion.start()
    L[L_EVADE, i] = 0.0
    U[U_VIS, i] = st_vis
    U[U_PREY, i] = st_prey
    S[G_CTL, i] = lanemath.u64_f64(stream_key(seed, np.int64(strat[k, 4]), STREAM_CONTROL))


@njit(**LANE_JIT)
def _finish(S, i, row, out_f, out_o, out_n):
    """Write lane i's engagement to its row (contract.write_outputs, as the scalar kernel)."""
    best = (S[G_MIND, i], S[G_TMIN, i], S[G_VFMIN, i], S[G_VPMIN, i])
    out_o[row] = write_outputs(
        out_f[row], int(S[G_OUTCOME, i]), best, S[G_TEND, i], S[G_VMAX2, i], S[G_TSWITCH, i]
    )
    out_n[row] = int(S[G_N, i])


@njit(**LANE_JIT)
def _share(fp, pp, cfg, strat, seed, out_f, out_o, out_n, queue, rows):
    """Engagements taken one at a time from the batch's shared `queue` (a counter) into
    the W lanes, each finished lane refilled at once with the next one not yet taken."""
    fp, pp = _constant_friction(fp), _constant_friction(pp)
    S = np.zeros((NS, W))  # allocated here: constant shape and strides for the vectoriser
    L = np.zeros((NL, W))
    U = np.zeros((NU, W), np.uint64)
    D = np.zeros((W, rows, DELAY_COLUMNS))  # continuous delay lines, per lane
    row = np.full(W, -1, np.int64)
    s = _array_free(settings(cfg))  # no array: no reference counting in the lane loops
    xi = vision.error_bound(s.xi, s.tau, s.xi_time, s.noise)
    jinking, smooth = s.motion == MOTION_JINKING, s.motion == MOTION_SMOOTH
    evasive = s.evasion != EVASION_NONE
    # a scalar stage due in every step; else only at a lane's sample or jinking switch
    every_step = s.continuous or evasive or smooth or s.react > 0.0
    coef = s.coef
    n = strat.shape[0]
    live = 0
    for i in range(W):
        nxt = fetch_add(queue, 1)
        if nxt < n:
            _start(fp, pp, s, xi, S, L, U, i, strat, nxt, seed)
            row[i] = nxt
            live += 1
        else:  # an idle lane flies a copy of engagement 0 (n > 0, run_batch), unrecorded
            _start(fp, pp, s, xi, S, L, U, i, strat, 0, seed)
    while live > 0:
        _drift_stage(S, s.catch_r, pp)
        evading = False
        for i in range(W if every_step or _any_due(S, L, jinking) else 0):
            # the rare, scalar parts of a step, lane by lane
            if row[i] < 0 or S[G_CAUGHT, i] != 0.0:
                continue
            t = S[G_T, i]
            if s.continuous:
                _delayed(S, L, U, D, i, t, s, xi)
            elif stage.sample_due(t, L[L_NEXT, i], S[G_HS, i]):
                _sample(S, L, U, i, t, s, xi)
            if evasive:  # stoop's own (physics/evasion.py): off for the paper's prey
                evading = _evade(pp, S, L, i, t, s) or evading
            reacts, L[L_REACT, i] = stage.prey_reacts(t, L[L_REACT, i], S[G_HS, i], s.react)
            S[G_HOLD, i] = 0.0 if reacts else 1.0
            if jinking and reacts and L[L_TSW, i] <= t:
                _jink(S, L, U, i, t, s.switch_rate, coef[K_C8], coef[K_C9])
            if smooth:  # sin and pow by libm: scalar, once per lane and step
                S[G_TURN, i] = prey.smooth_turn(t, coef[K_C1], coef[K_C2], coef[K_C3])
        _force_stage(fp, pp, S, s.fwd, coef, s.motion, s.chi, L, evading)
        _end_stage(S, s)
        for i in range(W):  # finished lanes: write the row, refill at once
            if row[i] < 0 or S[G_OUTCOME, i] < 0.0:
                continue
            _finish(S, i, row[i], out_f, out_o, out_n)
            nxt = fetch_add(queue, 1)
            if nxt < n:
                _start(fp, pp, s, xi, S, L, U, i, strat, nxt, seed)
                row[i] = nxt
            else:
                row[i] = -1
                live -= 1


@njit(**dict(LANE_JIT, parallel=True))
def _lanes_parallel(fp, pp, cfg, strat, seed, out_f, out_o, out_n, shares, rows):
    """Every call goes through here, serial runs as one share: `_share` has this one
    caller, so one compiled copy of the step (a second caller could be optimised into
    other last bits, with fastmath's arcp, as measured with a serial twin). The shares
    take engagements from one queue, so none waits at the end on another's leftovers."""
    queue = np.zeros(1, np.int64)
    for _ in prange(shares):
        _share(fp, pp, cfg, strat, seed, out_f, out_o, out_n, queue, rows)


def _ensure_cached() -> None:
    """Make sure this process loads the lanes kernel from numba's cache (see LANE_JIT):
    without a cached build, a subprocess compiles and stores one first."""
    global _CACHED
    if _CACHED or os.environ.get(_WARMING) or numba.config.DISABLE_JIT:
        return
    index = _lanes_parallel._cache._cache_file._index_path
    if not os.path.exists(index):
        # the child imports this very package, wherever it was imported from: run in its
        # root, since `python -c` puts the working directory first on sys.path, and a
        # stoop checkout there would be compiled instead (measured: this one then
        # compiled in-process, with other last bits)
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
        env = dict(os.environ, **{_WARMING: "1", "PYTHONPATH": path})
        code = "from stoop.kernels.lanes import warm; warm()"
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, cwd=root)
        if done.returncode != 0 or not os.path.exists(index):
            # compiled here instead: the identity tells the bits apart
            warnings.warn(f"the lanes kernel could not be compiled into the cache in a "
                          f"subprocess ({done.stderr.strip()[-300:]}); compiling it here",
                          stacklevel=3)
    _CACHED = True


_CACHED = False
_WARMING = "STOOP_LANES_WARMING"


def warm() -> None:
    """Compile the lanes kernel for its one signature, storing it in numba's cache."""
    from stoop.sampling import Ranges, draw_strategies

    run_batch(Model(), draw_strategies(Ranges(), 0, 0, 1), 0)


def run_batch(
    model: Model,
    strategies: np.ndarray,
    seed: int,
    threads: int | None = None,
    parallel: bool = True,
    shares: int | None = None,
) -> np.ndarray:
    """stoop.kernel.run_batch through the lanes kernel: one RESULT_DTYPE row per strategy.

    `shares` sets of W lanes (default one per thread, and no more than there are W
    engagements) take the engagements from one queue; `parallel=False` is one share. A
    row does not depend on the number of shares, nor on which lane or thread ran it.
    """
    check_model(model)
    fp, pp, cfg, strat, (out_f, out_o, out_n) = prepare_batch(model, strategies, seed)
    n = strat.shape[0]
    if n == 0:  # no share to run: an idle lane flies a copy of engagement 0
        return result_rows(strategies, out_f, out_o, out_n)
    _ensure_cached()
    with batch_threads(threads) as n_threads:
        # a share more than the threads would only idle lanes at the end of the batch
        k = max(1, min(shares or n_threads, -(-n // W))) if parallel else 1
        _lanes_parallel(fp, pp, cfg, strat, seed, out_f, out_o, out_n, k, delay_rows(cfg))
    return result_rows(strategies, out_f, out_o, out_n)


__all__ = ["W", "check_model", "run_batch"]

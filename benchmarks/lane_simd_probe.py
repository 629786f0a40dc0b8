"""Issue #13 probe: what vectorising the step across lanes would buy (route b), and what
keeping reference counting out of the scalar step buys (route a).

Four measurements, each against its baseline in the same process, alternating, median
of the repeats:

1. ``chunk``: the part of one bird's step with most of its divisions, square roots and
   both of its transcendental calls (glide span pow(x, 1/3), roll error atan2): the lift
   controller (Eq 19-29), the maximum roll acceleration (Sec I), the roll error (Eq 30),
   over n independent inputs. ``scalar`` is the project's physics functions one input
   after the other; ``lanes_libm`` the same arithmetic branch-free over SoA arrays with the
   libm calls kept; ``lanes_poly`` with stoop.lanemath's atan2 and cbrt, which leaves
   nothing in the loop that LLVM cannot vectorise. Throughput: no input depends on an
   output.
2. ``bird``: one bird's whole flight step (stoop.physics.flight.bird_step: lift demand,
   controller, roll, e_z' rotation, force, kick), chained step after step as in the
   kernel (e_z' and ω carried on), for W = 8 lanes: ``bird_step`` one lane after the other
   versus the lanes written over a (rows, W) state array of constant shape with
   stoop.lanemath. Latency and throughput as in a lanes kernel.
3. ``engagement_step``: the part of an engagement step that runs every step, both birds,
   chained for W = 8 jinking engagements: kick, drift, closest approach, frames, the
   prey's command and both bird steps (the falcon's command held, as between samples; no
   jinking switch, no termination test), through the physics functions one lane after
   the other versus as vectorised lane loops; and how far the states drift apart in
   10 000 steps (1 s).
4. ``kernel``: the scalar kernel (stoop.kernel._batch_serial), per prey motion, with the
   species parameters as arrays (as run_batch passed them before issue #13) versus as
   tuples (as it passes them now: no NRT reference counting at the physics calls of the
   step loop), and whether the rows are bit-identical.

Also: packed (ymm/zmm) divide, square-root and FMA instructions in each lane loop, and the
lane versions' largest relative difference from the scalar physics.

Usage: python benchmarks/lane_simd_probe.py [--n 4096] [--repeat 7] [--engagements 12]
Writes benchmarks/results/lane_simd_probe.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import time
from pathlib import Path

import numpy as np

from stoop import lanemath
from stoop._jit import JIT, njit
from stoop.codes import MOTION_JINKING
from stoop.physics import aero, flight, prey, roll, vec
from stoop.physics.encounter import closest_approach
from stoop.species import (
    FALCON,
    S_AR,
    S_BMAX,
    S_BMIN,
    S_CBODY,
    S_CFRIC,
    S_CLMAX,
    S_DB,
    S_G,
    S_IB,
    S_ICONST,
    S_IJ,
    S_IWING,
    S_L0,
    S_LCAP,
    S_M,
    S_RCAP,
    S_RHO,
    S_SB,
    S_SW,
    S_THRUST,
    S_VTHRESH,
    pack_species,
)  # fmt: skip

RESULTS = Path(__file__).resolve().parent / "results"
W = 8  # lanes: one zmm register of float64
#: the lane loops are compiled in-process: inspect_asm cannot read cached code
NOCACHE = dict(JIT, cache=False)


# --- 1. the lift controller, maximum roll acceleration and roll error ---------------


@njit(**JIT)
def chunk_scalar(p, v, ls, ez, u, ex, out):
    for i in range(v.shape[0]):
        lift, fwd, mode, lmax, span = aero.lift_controller_code(p, v[i], ls[i])
        out[0, i] = lift
        out[1, i] = fwd
        out[2, i] = mode
        out[3, i] = span
        out[4, i] = roll.max_roll_acceleration(p, v[i])
        out[5, i] = roll.roll_error(
            (ez[i, 0], ez[i, 1], ez[i, 2]), (u[i, 0], u[i, 1], u[i, 2]),
            (ex[i, 0], ex[i, 1], ex[i, 2]),
        )  # fmt: skip


@njit(**dict(JIT, inline="always"))
def _libm_cbrt(x):
    return x ** (1.0 / 3.0)


@njit(**dict(JIT, inline="always"))
def _libm_atan2(y, x):
    return math.atan2(y, x)


def _make_chunk_lanes(poly: bool):
    cbrt = lanemath.cbrt if poly else _libm_cbrt
    atan2 = lanemath.atan2 if poly else _libm_atan2

    @njit(**NOCACHE)
    def chunk_lanes(p, v, ls, ez, u, ex, out):
        rho, sw, clmax, l0, lcap = p[S_RHO], p[S_SW], p[S_CLMAX], p[S_L0], p[S_LCAP]
        bmin, bmax, db = p[S_BMIN], p[S_BMAX], p[S_DB]
        cfric, cbody, sb = p[S_CFRIC], p[S_CBODY], p[S_SB]
        induced_k = 1.0 / (math.pi * p[S_AR])
        for i in range(v.shape[0]):  # one lane per i, selects instead of branches
            vi = v[i]
            q = 0.5 * rho * vi * vi
            qs = q * sw
            phi = min(1.0, math.sqrt(l0 / (qs * clmax)))  # = 1 exactly when qsc <= L0
            lg = q * sw * phi * clmax
            lift = min(ls[i], min(lg, lcap))
            cl = lift / qs
            thrust = (1.0 - cl * cl / (clmax * clmax)) * p[S_THRUST] * min(1.0, p[S_VTHRESH] / vi)
            df = thrust - q * (cbody * sb + cfric * sw) - qs * cl * cl * induced_k
            rv2 = rho * vi * vi
            lpos = max(lift, 1e-300)
            b = cbrt(8.0 * db * lpos * lpos / (math.pi * cfric * sw * rv2 * rv2))
            b = min(max(b, bmin), bmax, bmin + db * l0 / lpos)
            area = sw * (b - bmin) / db
            b2 = min(max(bmin + db * lift / (q * sw * clmax), bmin), bmax)
            b = b2 if (area <= 0.0 or lift > q * area * clmax) else b
            b = bmin if lift <= 0.0 else b
            area = sw * (b - bmin) / db
            ind = lpos * lpos / (math.pi * q * b * b)
            dg = -q * cbody * sb - q * cfric * area - (ind if lift > 0.0 else 0.0)
            glide = dg > df
            out[0, i] = lift
            out[1, i] = dg if glide else df
            out[2, i] = 1.0 if glide else 0.0
            out[3, i] = b if glide else bmax
            inertia = p[S_IB] + 2.0 * (p[S_IWING] * phi * phi + p[S_ICONST] + p[S_IJ] * phi)
            out[4, i] = min(lg * (bmin + db * phi) / (4.0 * inertia), p[S_RCAP])
            ezx, ezy, ezz = ez[0, i], ez[1, i], ez[2, i]
            ux, uy, uz = u[0, i], u[1, i], u[2, i]
            cx, cy, cz = ezy * uz - ezz * uy, ezz * ux - ezx * uz, ezx * uy - ezy * ux
            out[5, i] = atan2(cx * ex[0, i] + cy * ex[1, i] + cz * ex[2, i],
                              ezx * ux + ezy * uy + ezz * uz)  # fmt: skip

    return chunk_lanes


chunk_lanes_libm = _make_chunk_lanes(False)
chunk_lanes_poly = _make_chunk_lanes(True)


# --- 2. one bird's whole flight step, chained ------------------------------------------

# rows of the lane state S[row, lane]: inputs, then the outputs of the step
R_ACMD, R_VH, R_SPEED, R_EX, R_EZ, R_OMEGA = 0, 3, 6, 7, 10, 13
R_OUT = 14  # v (3), a (3), e_z' (3), ω, ω̇, L, glide
NR = R_OUT + 13


@njit(**dict(JIT, inline="always"))
def _bird_lanes_step(p, S, dt):
    """flight.bird_step (χ = 0) for W lanes: branch-free, stoop.lanemath transcendentals."""
    _bird_lanes_rows(p, S, dt, 0, R_OUT)


@njit(**dict(JIT, inline="always"))
def _bird_lanes_rows(p, S, dt, b0, o):
    """flight.bird_step for W lanes, inputs at rows b0 + R_*, outputs at rows o + 0..12."""
    rho, sw, clmax, l0, lcap = p[S_RHO], p[S_SW], p[S_CLMAX], p[S_L0], p[S_LCAP]
    bmin, bmax, db = p[S_BMIN], p[S_BMAX], p[S_DB]
    cfric, cbody, sb, m, g = p[S_CFRIC], p[S_CBODY], p[S_SB], p[S_M], p[S_G]
    induced_k = 1.0 / (math.pi * p[S_AR])
    for i in range(W):
        exx, exy, exz = S[b0 + R_EX, i], S[b0 + R_EX + 1, i], S[b0 + R_EX + 2, i]
        ezx, ezy, ezz = S[b0 + R_EZ, i], S[b0 + R_EZ + 1, i], S[b0 + R_EZ + 2, i]
        # lift demand (Eq 17-18)
        asx, asy, asz = S[b0 + R_ACMD, i], S[b0 + R_ACMD + 1, i], S[b0 + R_ACMD + 2, i] + g
        d = asx * exx + asy * exy + asz * exz
        apx, apy, apz = asx - d * exx, asy - d * exy, asz - d * exz
        n = math.sqrt(apx * apx + apy * apy + apz * apz)
        small = n <= 1e-9
        ninv = 1.0 / (1.0 if small else n)
        ls = 0.0 if small else m * n
        ux = ezx if small else apx * ninv
        uy = ezy if small else apy * ninv
        uz = ezz if small else apz * ninv
        # lift controller (Eq 19-29)
        vi = S[b0 + R_SPEED, i]
        q = 0.5 * rho * vi * vi
        qs = q * sw
        phi = min(1.0, math.sqrt(l0 / (qs * clmax)))
        lg = q * sw * phi * clmax
        lift = min(ls, min(lg, lcap))
        cl = lift / qs
        thrust = (1.0 - cl * cl / (clmax * clmax)) * p[S_THRUST] * min(1.0, p[S_VTHRESH] / vi)
        df = thrust - q * (cbody * sb + cfric * sw) - qs * cl * cl * induced_k
        rv2 = rho * vi * vi
        lpos = max(lift, 1e-300)
        b = lanemath.cbrt(8.0 * db * lpos * lpos / (math.pi * cfric * sw * rv2 * rv2))
        b = min(max(b, bmin), bmax, bmin + db * l0 / lpos)
        area = sw * (b - bmin) / db
        b2 = min(max(bmin + db * lift / (q * sw * clmax), bmin), bmax)
        b = b2 if (area <= 0.0 or lift > q * area * clmax) else b
        b = bmin if lift <= 0.0 else b
        area = sw * (b - bmin) / db
        ind = lpos * lpos / (math.pi * q * b * b)
        dg = -q * cbody * sb - q * cfric * area - (ind if lift > 0.0 else 0.0)
        glide = dg > df
        fwd = dg if glide else df
        # roll (Eq 30-36)
        inertia = p[S_IB] + 2.0 * (p[S_IWING] * phi * phi + p[S_ICONST] + p[S_IJ] * phi)
        acc_max = min(lg * (bmin + db * phi) / (4.0 * inertia), p[S_RCAP])
        cx, cy, cz = ezy * uz - ezz * uy, ezz * ux - ezx * uz, ezx * uy - ezy * ux
        gamma = lanemath.atan2(cx * exx + cy * exy + cz * exz, ezx * ux + ezy * uy + ezz * uz)
        w0 = S[b0 + R_OMEGA, i]
        sgn = 1.0 if gamma > 0.0 else (-1.0 if gamma < 0.0 else 0.0)
        brake = w0 * gamma > 0.0 and w0 * w0 > 2.0 * acc_max * abs(gamma)
        acc = (-sgn if brake else sgn) * acc_max
        w1 = w0 + acc * dt
        sn, cs = lanemath.sincos(w1 * dt)
        k = (exx * ezx + exy * ezy + exz * ezz) * (1.0 - cs)
        wx, wy, wz = exy * ezz - exz * ezy, exz * ezx - exx * ezz, exx * ezy - exy * ezx
        ezx, ezy, ezz = (ezx * cs + wx * sn + exx * k, ezy * cs + wy * sn + exy * k,
                         ezz * cs + wz * sn + exz * k)  # fmt: skip
        # force and kick (Eq 4-8)
        fm, lm = fwd / m, lift / m
        ax, ay, az = fm * exx + ezx * lm, fm * exy + ezy * lm, fm * exz + ezz * lm - g
        S[o, i] = 0.5 * dt * ax + S[b0 + R_VH, i]
        S[o + 1, i] = 0.5 * dt * ay + S[b0 + R_VH + 1, i]
        S[o + 2, i] = 0.5 * dt * az + S[b0 + R_VH + 2, i]
        S[o + 3, i], S[o + 4, i], S[o + 5, i] = ax, ay, az
        S[o + 6, i], S[o + 7, i], S[o + 8, i] = ezx, ezy, ezz
        S[o + 9, i] = w1
        S[o + 10, i] = acc
        S[o + 11, i] = lift
        S[o + 12, i] = 1.0 if glide else 0.0


@njit(**NOCACHE)
def bird_lanes(p, S0, dt, steps):
    """`steps` chained steps of W lanes; the state array has constant shape, so LLVM
    sees constant strides, proves its rows disjoint and vectorises the lane loop."""
    S = np.empty((NR, W))
    for r in range(NR):
        for j in range(W):
            S[r, j] = S0[r, j]
    for _ in range(steps):
        _bird_lanes_step(p, S, dt)
        for j in range(W):  # the next step starts from this one's e_z' and ω
            for k in range(3):
                S[R_EZ + k, j] = S[R_OUT + 6 + k, j]
            S[R_OMEGA, j] = S[R_OUT + 9, j]
    out = np.empty((13, W))
    for r in range(13):
        for j in range(W):
            out[r, j] = S[R_OUT + r, j]
    return out


@njit(**JIT)
def bird_scalar(p, S0, dt, steps):
    """The same chained steps through flight.bird_step, one lane after the other."""
    out = np.empty((13, W))
    for j in range(W):
        acmd = (S0[R_ACMD, j], S0[R_ACMD + 1, j], S0[R_ACMD + 2, j])
        vh = (S0[R_VH, j], S0[R_VH + 1, j], S0[R_VH + 2, j])
        ex = (S0[R_EX, j], S0[R_EX + 1, j], S0[R_EX + 2, j])
        ez = (S0[R_EZ, j], S0[R_EZ + 1, j], S0[R_EZ + 2, j])
        w = S0[R_OMEGA, j]
        for _ in range(steps):
            v, a, ez, w, acc, lift, mode, _, _ = flight.bird_step(
                p, acmd, vh, S0[R_SPEED, j], ex, ez, w, 0, 1.0, dt, 0.0, 0.0, np.uint64(0)
            )
        for k in range(3):
            out[k, j], out[3 + k, j], out[6 + k, j] = v[k], a[k], ez[k]
        out[9, j], out[10, j], out[11, j], out[12, j] = w, acc, lift, mode
    return out


# --- 4. the engagement step without its rare parts, both birds, chained ---------------

# per bird: bird_step's input and output rows (NR), then x, v, a
B_X, B_V, B_A = NR, NR + 3, NR + 6
NB_ROWS = NR + 9
F0, P0 = 0, NB_ROWS  # falcon, prey
G_Q, G_MIND = 2 * NB_ROWS, 2 * NB_ROWS + 3  # jinking direction q, closest approach so far
NS = 2 * NB_ROWS + 4


@njit(**dict(JIT, inline="always"))
def _frame_lanes(S, b, i):
    """Speed, e_x' and e_z' carried onto it (MODEL §1) of bird block b, lane i; selects."""
    vx, vy, vz = S[b + R_VH, i], S[b + R_VH + 1, i], S[b + R_VH + 2, i]
    sp = math.sqrt(vx * vx + vy * vy + vz * vz)
    inv = 1.0 / sp
    ex, ey, ez_ = vx * inv, vy * inv, vz * inv
    zx, zy, zz = S[b + R_EZ, i], S[b + R_EZ + 1, i], S[b + R_EZ + 2, i]
    d = zx * ex + zy * ey + zz * ez_
    wx, wy, wz = zx - d * ex, zy - d * ey, zz - d * ez_
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    # any_perpendicular(e_x'): e_x' × (1, 0, 0) or × (0, 1, 0), normalised
    px = abs(ex) < 0.9
    ax_, ay_, az_ = (0.0, ez_, -ey) if px else (-ez_, 0.0, ex)
    na = 1.0 / math.sqrt(ax_ * ax_ + ay_ * ay_ + az_ * az_)
    small = n < 1e-12
    ninv = 1.0 / (1.0 if small else n)
    S[b + R_SPEED, i] = sp
    S[b + R_EX, i], S[b + R_EX + 1, i], S[b + R_EX + 2, i] = ex, ey, ez_
    S[b + R_EZ, i] = ax_ * na if small else wx * ninv
    S[b + R_EZ + 1, i] = ay_ * na if small else wy * ninv
    S[b + R_EZ + 2, i] = az_ * na if small else wz * ninv


@njit(**NOCACHE)
def step_lanes(fp, pp, c6, c7, S0, hs, steps):
    """`steps` engagement steps of W lanes: kick, drift, closest approach, frames, the
    jinking prey's command, both birds' bird_step; falcon command held (sample and hold),
    no jinking switch, no termination: the parts of a step that run every step."""
    S = np.empty((NS, W))
    for r in range(NS):
        for j in range(W):
            S[r, j] = S0[r, j]
    rho, sw, clmax, l0, lcap = pp[S_RHO], pp[S_SW], pp[S_CLMAX], pp[S_L0], pp[S_LCAP]
    m, g = pp[S_M], pp[S_G]
    for _ in range(steps):
        for i in range(W):
            r0x = S[F0 + B_X, i] - S[P0 + B_X, i]
            r0y = S[F0 + B_X + 1, i] - S[P0 + B_X + 1, i]
            r0z = S[F0 + B_X + 2, i] - S[P0 + B_X + 2, i]
            for b in (F0, P0):  # kick and drift (Eq 2-3)
                for k in range(3):
                    vh = 0.5 * hs * S[b + B_A + k, i] + S[b + B_V + k, i]
                    S[b + R_VH + k, i] = vh
                    S[b + B_X + k, i] = hs * vh + S[b + B_X + k, i]
            dx = S[F0 + B_X, i] - S[P0 + B_X, i] - r0x
            dy = S[F0 + B_X + 1, i] - S[P0 + B_X + 1, i] - r0y
            dz = S[F0 + B_X + 2, i] - S[P0 + B_X + 2, i] - r0z
            dd = dx * dx + dy * dy + dz * dz
            sc = min(1.0, max(0.0, -(r0x * dx + r0y * dy + r0z * dz) / (1.0 if dd <= 0.0 else dd)))
            sc = sc if dd > 0.0 else 0.0
            cx, cy, cz = sc * dx + r0x, sc * dy + r0y, sc * dz + r0z
            S[G_MIND, i] = min(S[G_MIND, i], math.sqrt(cx * cx + cy * cy + cz * cz))
            _frame_lanes(S, F0, i)
            _frame_lanes(S, P0, i)
            # the jinking prey's command (Eq 15, MODEL §7): c6 a_max q - c7 z e_z
            v = S[P0 + R_SPEED, i]
            q = 0.5 * rho * v * v
            phi = min(1.0, math.sqrt(l0 / (q * sw * clmax)))
            a = min(q * sw * phi * clmax, lcap) / m
            a_max = math.sqrt(max(0.0, a * a - g * g))
            f = c6 * a_max
            S[P0 + R_ACMD, i] = S[G_Q, i] * f
            S[P0 + R_ACMD + 1, i] = S[G_Q + 1, i] * f
            S[P0 + R_ACMD + 2, i] = S[G_Q + 2, i] * f - c7 * S[P0 + B_X + 2, i]
        _bird_lanes_rows(fp, S, hs, F0, F0 + R_OUT)
        _bird_lanes_rows(pp, S, hs, P0, P0 + R_OUT)
        for i in range(W):
            for b in (F0, P0):
                for k in range(3):
                    S[b + B_V + k, i] = S[b + R_OUT + k, i]
                    S[b + B_A + k, i] = S[b + R_OUT + 3 + k, i]
                    S[b + R_EZ + k, i] = S[b + R_OUT + 6 + k, i]
                S[b + R_OMEGA, i] = S[b + R_OUT + 9, i]
    return S


@njit(**JIT)
def step_scalar(fp, pp, coef, S0, hs, steps):
    """The same steps through the physics functions, one lane after the other."""
    S = S0.copy()
    for j in range(W):
        xf = (S0[F0 + B_X, j], S0[F0 + B_X + 1, j], S0[F0 + B_X + 2, j])
        vf = (S0[F0 + B_V, j], S0[F0 + B_V + 1, j], S0[F0 + B_V + 2, j])
        af = (S0[F0 + B_A, j], S0[F0 + B_A + 1, j], S0[F0 + B_A + 2, j])
        ezf = (S0[F0 + R_EZ, j], S0[F0 + R_EZ + 1, j], S0[F0 + R_EZ + 2, j])
        xp = (S0[P0 + B_X, j], S0[P0 + B_X + 1, j], S0[P0 + B_X + 2, j])
        vp = (S0[P0 + B_V, j], S0[P0 + B_V + 1, j], S0[P0 + B_V + 2, j])
        ap = (S0[P0 + B_A, j], S0[P0 + B_A + 1, j], S0[P0 + B_A + 2, j])
        ezp = (S0[P0 + R_EZ, j], S0[P0 + R_EZ + 1, j], S0[P0 + R_EZ + 2, j])
        acmd_f = (S0[F0 + R_ACMD, j], S0[F0 + R_ACMD + 1, j], S0[F0 + R_ACMD + 2, j])
        qj = (S0[G_Q, j], S0[G_Q + 1, j], S0[G_Q + 2, j])
        wf, wp, min_d = S0[F0 + R_OMEGA, j], S0[P0 + R_OMEGA, j], S0[G_MIND, j]
        st = np.uint64(0)
        for _ in range(steps):
            r0 = vec.sub(xf, xp)
            vfh = vec.axpy(0.5 * hs, af, vf)
            xf = vec.axpy(hs, vfh, xf)
            vph = vec.axpy(0.5 * hs, ap, vp)
            xp = vec.axpy(hs, vph, xp)
            d_step, _s = closest_approach(r0, vec.sub(xf, xp))
            min_d = min(min_d, d_step)
            speed_f = vec.norm(vfh)
            exf = vec.scale(vfh, 1.0 / speed_f)
            ezf = flight.carry_frame(ezf, exf)
            vf, af, ezf, wf, _a, _l, _m, _c, st = flight.bird_step(
                fp, acmd_f, vfh, speed_f, exf, ezf, wf, 0, 1.0, hs, 0.0, 0.0, st
            )
            speed_p = vec.norm(vph)
            exp_ = vec.scale(vph, 1.0 / speed_p)
            ezp = flight.carry_frame(ezp, exp_)
            acmd_p = prey.prey_command(
                pp, coef, MOTION_JINKING, 0, 0.0, xp[2], exp_, vec.cross(ezp, exp_), speed_p,
                qj, 1.0, qj,
            )  # fmt: skip
            vp, ap, ezp, wp, _a, _l, _m, _c, st = flight.bird_step(
                pp, acmd_p, vph, speed_p, exp_, ezp, wp, 0, 1.0, hs, 0.0, 0.0, st
            )
        for k in range(3):
            S[F0 + B_X + k, j], S[F0 + B_V + k, j], S[F0 + R_EZ + k, j] = xf[k], vf[k], ezf[k]
            S[P0 + B_X + k, j], S[P0 + B_V + k, j], S[P0 + R_EZ + k, j] = xp[k], vp[k], ezp[k]
        S[F0 + R_OMEGA, j], S[P0 + R_OMEGA, j], S[G_MIND, j] = wf, wp, min_d
    return S


def engagement_step(repeat: int, rng: np.random.Generator, steps: int = 20_000) -> dict:
    from stoop.kernel import C_C1, C_C9, pack_model, species_tuple
    from stoop.model import Model, PreyMotion

    fpa, ppa, cfg = pack_model(Model(prey_motion=PreyMotion(motion="jinking")))
    fp, pp = species_tuple(fpa), species_tuple(ppa)
    coef = cfg[C_C1 : C_C9 + 1].copy()  # Table 3 c1..c9, as the kernel passes them
    S0 = np.zeros((NS, W))
    for b, speed in ((F0, 20.0), (P0, 10.0)):
        ex = _units(rng, W)
        S0[b + B_X : b + B_X + 3] = rng.normal(size=(3, W)) * 10.0 if b == F0 else 0.0
        S0[b + B_V : b + B_V + 3] = (ex * speed).T
        ez = _units(rng, W)
        ez -= (ez * ex).sum(axis=1)[:, None] * ex
        S0[b + R_EZ : b + R_EZ + 3] = (ez / np.linalg.norm(ez, axis=1)[:, None]).T
    S0[F0 + R_ACMD : F0 + R_ACMD + 3] = rng.normal(size=(3, W)) * 60.0
    S0[G_Q : G_Q + 3] = _units(rng, W).T
    S0[G_MIND] = np.inf
    hs = 1e-4
    c6, c7 = float(coef[5]), float(coef[6])
    a = step_lanes(fp, pp, c6, c7, S0, hs, 10_000)  # 1 s, compared below
    b = step_scalar(fp, pp, coef, S0, hs, 10_000)
    rows = [F0 + B_X, F0 + B_X + 1, F0 + B_X + 2, P0 + B_X, P0 + B_X + 1, P0 + B_X + 2,
            F0 + B_V, F0 + B_V + 1, F0 + B_V + 2, P0 + B_V, P0 + B_V + 1, P0 + B_V + 2]  # fmt: skip
    rel = float((np.abs(a[rows] - b[rows]) / np.maximum(np.abs(b[rows]), 1.0)).max())
    calls = {
        "scalar": lambda: step_scalar(fp, pp, coef, S0, hs, steps),
        "lanes": lambda: step_lanes(fp, pp, c6, c7, S0, hs, steps),
    }
    ns = _timed(calls, repeat, steps * W)
    return {
        "ns_per_engagement_step": ns, "speedup": ns["scalar"] / ns["lanes"],
        "max_rel_diff_x_v_after_1_s": rel,
        "asm_lanes": _packed(step_lanes.inspect_asm(step_lanes.signatures[0])),
    }  # fmt: skip


# --- measurement ------------------------------------------------------------------------


def _packed(asm: str) -> dict[str, int]:
    pat = {
        "packed vdivpd": r"vdivpd\s+[^\n]*%[yz]mm", "packed vsqrtpd": r"vsqrtpd\s+[^\n]*%[yz]mm",
        "packed fma": r"vf[n]?m(add|sub)\d+pd\s+[^\n]*%[yz]mm", "zmm instructions": r"%zmm",
        "scalar vdivsd": r"vdivsd", "scalar vsqrtsd": r"vsqrtsd",
    }  # fmt: skip
    return {k: len(re.findall(v, asm)) for k, v in pat.items()}


def _timed(calls: dict, repeat: int, per: int) -> dict[str, float]:
    """ns per unit of each call: alternating, median of `repeat`."""
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(repeat):
        for k, f in calls.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    return {k: 1e9 * float(np.median(t)) / per for k, t in times.items()}


def _rel(a: np.ndarray, b: np.ndarray, floor: float) -> list[float]:
    return [float(x) for x in (np.abs(a - b) / np.maximum(np.abs(b), floor)).max(axis=1)]


def _units(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, 3))
    return a / np.linalg.norm(a, axis=1)[:, None]


def chunk(p: tuple, n: int, repeat: int, rng: np.random.Generator) -> dict:
    v = rng.uniform(5.0, 60.0, n)
    ls = rng.uniform(0.0, 40.0, n) * (rng.random(n) > 0.05)  # some zero lift demands
    ez, u, ex = _units(rng, n), _units(rng, n), _units(rng, n)
    soa = [np.ascontiguousarray(a.T) for a in (ez, u, ex)]
    outs = {k: np.empty((6, n)) for k in ("scalar", "lanes_libm", "lanes_poly")}
    inner = max(1, 1_000_000 // n)

    def loop(f, *a):
        def run():
            for _ in range(inner):
                f(*a)
        return run

    calls = {
        "scalar": loop(chunk_scalar, p, v, ls, ez, u, ex, outs["scalar"]),
        "lanes_libm": loop(chunk_lanes_libm, p, v, ls, *soa, outs["lanes_libm"]),
        "lanes_poly": loop(chunk_lanes_poly, p, v, ls, *soa, outs["lanes_poly"]),
    }
    for f in calls.values():
        f()
    ns = _timed(calls, repeat, inner * n)
    return {
        "ns_per_lane": ns,
        "speedup_vs_scalar": {k: ns["scalar"] / x for k, x in ns.items()},
        "max_rel_diff_vs_scalar": {
            k: _rel(outs[k], outs["scalar"], 1e-300) for k in ("lanes_libm", "lanes_poly")
        },
        "asm": {
            "lanes_libm": _packed(chunk_lanes_libm.inspect_asm(chunk_lanes_libm.signatures[0])),
            "lanes_poly": _packed(chunk_lanes_poly.inspect_asm(chunk_lanes_poly.signatures[0])),
        },
    }


def bird(p: tuple, repeat: int, rng: np.random.Generator, steps: int = 100_000) -> dict:
    S0 = np.zeros((NR, W))
    S0[R_SPEED] = rng.uniform(5.0, 60.0, W)
    S0[R_EX : R_EX + 3] = _units(rng, W).T
    S0[R_EZ : R_EZ + 3] = _units(rng, W).T
    S0[R_ACMD : R_ACMD + 3] = rng.normal(size=(3, W)) * 80.0
    S0[R_VH : R_VH + 3] = S0[R_EX : R_EX + 3] * S0[R_SPEED]
    S0[R_OMEGA] = rng.normal(size=W) * 20.0
    dt = 1e-4
    one_a, one_b = bird_lanes(p, S0, dt, 1), bird_scalar(p, S0, dt, 1)
    calls = {
        "bird_step": lambda: bird_scalar(p, S0, dt, steps),
        "lanes": lambda: bird_lanes(p, S0, dt, steps),
    }
    ns = _timed(calls, repeat, steps * W)
    return {
        "ns_per_lane_step": ns,
        "speedup": ns["bird_step"] / ns["lanes"],
        "one_step_max_rel_diff": _rel(one_a, one_b, 1e-12),
        "asm_lanes": _packed(bird_lanes.inspect_asm(bird_lanes.signatures[0])),
    }


def kernel(n_eng: int, repeat: int, motion: str) -> dict:
    from stoop.kernel import N_OUT, _batch_serial, _strategy_matrix, pack_model, species_tuple
    from stoop.model import Model, PreyMotion
    from stoop.sampling import Ranges, draw_strategies

    model = Model(prey_motion=PreyMotion(motion=motion))
    strat = _strategy_matrix(draw_strategies(Ranges(), 2018, 0, n_eng))
    fp, pp, cfg = pack_model(model)
    res = {}

    def run(f, s, key):
        def go():
            out = (np.full((n_eng, N_OUT), np.nan), np.empty(n_eng, np.int8),
                   np.empty(n_eng, np.int64))  # fmt: skip
            _batch_serial(f, s, cfg, strat, 2018, *out, 1)
            res[key] = out
        return go

    calls = {"arrays": run(fp, pp, "arrays"),
             "tuples": run(species_tuple(fp), species_tuple(pp), "tuples")}  # fmt: skip
    for f in calls.values():
        f()
    steps = int(res["arrays"][2].sum())
    ns = _timed(calls, repeat, steps)
    a, b = res["arrays"], res["tuples"]
    same = all(x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True))
    return {"engagements": n_eng, "steps": steps, "ns_per_step": ns,
            "speedup_tuples": ns["arrays"] / ns["tuples"], "bit_identical": same}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096, help="inputs of the chunk measurement")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--engagements", type=int, default=24, help="engagements per prey, kernel")
    args = ap.parse_args()
    p = tuple(float(x) for x in pack_species(FALCON))
    rng = np.random.default_rng(13)
    doc = {
        "benchmark": "lane_simd_probe", "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "load_average_start": os.getloadavg(),
        "affinity": sorted(os.sched_getaffinity(0)),
        "chunk": chunk(p, args.n, args.repeat, rng),
        "bird": bird(p, args.repeat, rng),
        "engagement_step": engagement_step(args.repeat, rng),
        "kernel": {m: kernel(args.engagements, max(3, args.repeat // 2), m)
                   for m in ("straight", "smooth", "jinking")},
        "load_average_end": os.getloadavg(),
    }  # fmt: skip
    try:
        from benchmarks.bench_kernel import machine
    except ImportError:  # run as a script from benchmarks/
        from bench_kernel import machine  # type: ignore[no-redef]
    doc["machine"] = machine()
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "lane_simd_probe.json").write_text(json.dumps(doc, indent=2) + "\n")
    c, b, k = doc["chunk"], doc["bird"], doc["kernel"]
    print(f"load {doc['load_average_start']}, cpus {doc['affinity']}")
    for name, x in c["ns_per_lane"].items():
        print(f"chunk {name:11s} {x:7.2f} ns/lane   x{c['speedup_vs_scalar'][name]:.2f}")
    print("chunk asm", c["asm"])
    for name, x in b["ns_per_lane_step"].items():
        print(f"bird  {name:11s} {x:7.2f} ns/lane-step")
    print(f"bird  lanes / bird_step speed-up x{b['speedup']:.2f}; asm {b['asm_lanes']}")
    print(f"bird  one step max rel diff {max(b['one_step_max_rel_diff']):.1e}")
    e = doc["engagement_step"]
    for name, x in e["ns_per_engagement_step"].items():
        print(f"step  {name:11s} {x:7.2f} ns/engagement-step")
    print(f"step  lanes speed-up x{e['speedup']:.2f}; x, v after 1 s max rel diff "
          f"{e['max_rel_diff_x_v_after_1_s']:.1e}; asm {e['asm_lanes']}")
    for m, r in k.items():
        print(f"kernel {m:8s} species as arrays {r['ns_per_step']['arrays']:.1f} ns/step, "
              f"as tuples "
              f"{r['ns_per_step']['tuples']:.1f}: x{r['speedup_tuples']:.3f}, bit-identical "
              f"{r['bit_identical']} ({r['engagements']} engagements, {r['steps']} steps)")
    print(f"wrote {RESULTS / 'lane_simd_probe.json'}")


if __name__ == "__main__":
    main()

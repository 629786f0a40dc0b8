"""Issue #13 probe: what vectorising the step across lanes would buy (route b), and what
keeping reference counting out of the scalar step buys (route a).

Four measurements, each against its baseline in the same process, alternating, median
of the repeats:

1. ``chunk``: the part of one bird's step with most of its divisions, square roots and
   both of its transcendental calls (glide span pow(x, 1/3), roll error atan2): the lift
   controller (Eq 19-29), the maximum roll acceleration (Sec I), the roll error (Eq 30),
   over n independent inputs. ``scalar`` is the project's physics functions one input
   after the other; ``lanes_libm`` the same functions over SoA arrays, inlined into the
   loop (stoop._jit.LANE_CALLERS), with the libm calls kept;
   ``lanes_poly`` with stoop.kernels.lanemath's atan2 and cbrt, which leaves nothing in the loop
   that LLVM cannot vectorise. Throughput: no input depends on an
   output.
2. ``bird``: one bird's whole flight step (stoop.physics.flight.bird_step: lift demand,
   controller, roll, e_z' rotation, force, kick), chained step after step as in the
   kernel (e_z' and ω carried on), for W = 8 lanes: ``bird_step`` one lane after the other
   versus stoop.kernels.lanes._bird_step (the same function per lane, with lanemath) over the
   lanes kernel's (rows, W) state array of constant shape. Latency and throughput as in
   a lanes kernel.
3. ``engagement_step``: the part of an engagement step that runs every step, both birds,
   chained for W = 8 jinking engagements: kick, drift, closest approach, frames, the
   prey's command and both bird steps (the falcon's command held, as between samples; no
   jinking switch, no termination test), through the physics functions one lane after
   the other versus stoop.kernels.lanes' vector stages; and how far the states drift apart in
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
import os
import re
import time
from pathlib import Path

import numpy as np

from stoop import _jit
from stoop._jit import JIT, njit
from stoop.kernels import lanemath

# the physics functions inline into this module's lane loops as into stoop.kernels.lanes' (before
# they are compiled); its scalar baselines call them, as stoop.kernel does
_jit.LANE_CALLERS.update(
    f"{__name__}.{f}"
    for f in ("_make_chunk_lanes.<locals>.chunk_lanes", "bird_lanes", "step_lanes")
)

from stoop import lanes  # noqa: E402
from stoop.codes import MOTION_JINKING  # noqa: E402
from stoop.kernels.lanes import (  # noqa: E402
    B_A,
    B_V,
    B_X,
    F0,
    G_HS,
    G_MIND,
    G_Q,
    NS,
    P0,
    R_ACMD,
    R_EX,
    R_EZ,
    R_OMEGA,
    R_OUT,
    R_SPEED,
    R_VH,
    _constant_friction,
)
from stoop.physics import aero, flight, libm, prey, roll, vec  # noqa: E402
from stoop.physics.encounter import closest_approach  # noqa: E402
from stoop.species import FALCON, pack_species  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
W = 8  # lanes: one zmm register of float64
#: the lane loops are compiled in-process: inspect_asm cannot read cached code
NOCACHE = dict(JIT, cache=False)


# --- 1. the lift controller, maximum roll acceleration and roll error ---------------


@njit(**JIT)
def chunk_scalar(p, v, ls, ez, u, ex, out):
    for i in range(v.shape[0]):
        lift, fwd, mode, lmax, span = aero.lift_controller_code(p, v[i], ls[i], libm.cbrt)
        out[0, i] = lift
        out[1, i] = fwd
        out[2, i] = mode
        out[3, i] = span
        out[4, i] = roll.max_roll_acceleration(p, v[i])
        out[5, i] = roll.roll_error(
            (ez[i, 0], ez[i, 1], ez[i, 2]), (u[i, 0], u[i, 1], u[i, 2]),
            (ex[i, 0], ex[i, 1], ex[i, 2]), libm.atan2,
        )


def _make_chunk_lanes(poly: bool):
    cbrt = lanemath.cbrt if poly else libm.cbrt
    atan2 = lanemath.atan2 if poly else libm.atan2

    @njit(**NOCACHE)
    def chunk_lanes(p, v, ls, ez, u, ex, out):
        """The same physics functions over SoA arrays, inlined (stoop._jit.LANE_CALLERS),
        with libm's or stoop.kernels.lanemath's cbrt and atan2."""
        p = _constant_friction(p)
        for i in range(v.shape[0]):
            lift, fwd, mode, lmax, span = aero.lift_controller_code(p, v[i], ls[i], cbrt)
            out[0, i] = lift
            out[1, i] = fwd
            out[2, i] = mode
            out[3, i] = span
            out[4, i] = roll.max_roll_acceleration(p, v[i])
            out[5, i] = roll.roll_error(
                (ez[0, i], ez[1, i], ez[2, i]), (u[0, i], u[1, i], u[2, i]),
                (ex[0, i], ex[1, i], ex[2, i]), atan2,
            )

    return chunk_lanes


chunk_lanes_libm = _make_chunk_lanes(False)
chunk_lanes_poly = _make_chunk_lanes(True)


# --- 2. one bird's whole flight step, chained ------------------------------------------

N_BIRD_OUT = 10  # v (3), a (3), e_z' (3), ω: rows R_OUT.. of stoop.kernels.lanes' state


@njit(**NOCACHE)
def bird_lanes(p, S0, dt, steps):
    """`steps` chained steps of W lanes through stoop.kernels.lanes._bird_step (flight.bird_step
    per lane) on the lanes kernel's state array (rows of stoop.kernels.lanes, step in G_HS)."""
    p = _constant_friction(p)
    S = np.empty((NS, W))
    for r in range(NS):
        for j in range(W):
            S[r, j] = S0[r, j]
    for _ in range(steps):
        lanes._bird_step(p, S, F0, 1.0)
        for j in range(W):  # the next step starts from this one's e_z' and ω
            for k in range(3):
                S[R_EZ + k, j] = S[R_OUT + 6 + k, j]
            S[R_OMEGA, j] = S[R_OUT + 9, j]
    out = np.empty((N_BIRD_OUT, W))
    for r in range(N_BIRD_OUT):
        for j in range(W):
            out[r, j] = S[R_OUT + r, j]
    return out


@njit(**JIT)
def bird_scalar(p, S0, dt, steps):
    """The same chained steps through flight.bird_step with libm, one lane after the other."""
    out = np.empty((N_BIRD_OUT, W))
    for j in range(W):
        acmd = (S0[R_ACMD, j], S0[R_ACMD + 1, j], S0[R_ACMD + 2, j])
        vh = (S0[R_VH, j], S0[R_VH + 1, j], S0[R_VH + 2, j])
        ex = (S0[R_EX, j], S0[R_EX + 1, j], S0[R_EX + 2, j])
        ez = (S0[R_EZ, j], S0[R_EZ + 1, j], S0[R_EZ + 2, j])
        w = S0[R_OMEGA, j]
        for _ in range(steps):
            v, a, ez, w, acc, lift, mode, _, _ = flight.bird_step(
                p, acmd, vh, S0[R_SPEED, j], ex, ez, w, 0, 1.0, dt, 0.0, 0.0, np.uint64(0),
                libm.atan2, libm.cbrt, libm.sincos,
            )
        for k in range(3):
            out[k, j], out[3 + k, j], out[6 + k, j] = v[k], a[k], ez[k]
        out[9, j] = w
    return out


# --- 4. the engagement step without its rare parts, both birds, chained ---------------

@njit(**NOCACHE)
def step_lanes(fp, pp, coef, S0, steps):
    """`steps` engagement steps of W lanes through stoop.kernels.lanes' vector stages: kick,
    drift, closest approach, frames (`_drift_stage`), the jinking prey's command and both
    birds' bird_step (`_force_stage`); falcon command held (sample and hold), no jinking
    switch, no termination: the parts of a step that run every step."""
    fp, pp = _constant_friction(fp), _constant_friction(pp)
    S = np.empty((NS, W))
    for r in range(NS):
        for j in range(W):
            S[r, j] = S0[r, j]
    U = np.zeros((lanes.NU, W), np.uint64)  # unused at χ = 0
    L = np.zeros((lanes.NL, W))  # no evasion
    for _ in range(steps):
        lanes._drift_stage(S, -1.0)  # no catch
        lanes._force_stage(fp, pp, S, U, 1.0, coef, MOTION_JINKING, 0.0, L, False)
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
                fp, acmd_f, vfh, speed_f, exf, ezf, wf, 0, 1.0, hs, 0.0, 0.0, st,
                libm.atan2, libm.cbrt, libm.sincos,
            )
            speed_p = vec.norm(vph)
            exp_ = vec.scale(vph, 1.0 / speed_p)
            ezp = flight.carry_frame(ezp, exp_)
            acmd_p = prey.prey_command(
                pp, coef, MOTION_JINKING, 0, 0.0, xp[2], exp_, vec.cross(ezp, exp_), speed_p,
                qj, 1.0, qj, prey.smooth_turn,
            )
            vp, ap, ezp, wp, _a, _l, _m, _c, st = flight.bird_step(
                pp, acmd_p, vph, speed_p, exp_, ezp, wp, 0, 1.0, hs, 0.0, 0.0, st,
                libm.atan2, libm.cbrt, libm.sincos,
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
    S0[G_HS] = hs
    coef_t = tuple(float(c) for c in coef)  # as stoop.kernels.lanes passes them
    a = step_lanes(fp, pp, coef_t, S0, 10_000)  # 1 s, compared below
    b = step_scalar(fp, pp, coef, S0, hs, 10_000)
    rows = [F0 + B_X, F0 + B_X + 1, F0 + B_X + 2, P0 + B_X, P0 + B_X + 1, P0 + B_X + 2,
            F0 + B_V, F0 + B_V + 1, F0 + B_V + 2, P0 + B_V, P0 + B_V + 1, P0 + B_V + 2]
    rel = float((np.abs(a[rows] - b[rows]) / np.maximum(np.abs(b[rows]), 1.0)).max())
    calls = {
        "scalar": lambda: step_scalar(fp, pp, coef, S0, hs, steps),
        "lanes": lambda: step_lanes(fp, pp, coef_t, S0, steps),
    }
    ns = _timed(calls, repeat, steps * W)
    return {
        "ns_per_engagement_step": ns, "speedup": ns["scalar"] / ns["lanes"],
        "max_rel_diff_x_v_after_1_s": rel,
        "asm_lanes": _packed(step_lanes.inspect_asm(step_lanes.signatures[0])),
    }


# --- measurement ------------------------------------------------------------------------


def _packed(asm: str) -> dict[str, int]:
    pat = {
        "packed vdivpd": r"vdivpd\s+[^\n]*%[yz]mm", "packed vsqrtpd": r"vsqrtpd\s+[^\n]*%[yz]mm",
        "packed fma": r"vf[n]?m(add|sub)\d+pd\s+[^\n]*%[yz]mm", "zmm instructions": r"%zmm",
        "scalar vdivsd": r"vdivsd", "scalar vsqrtsd": r"vsqrtsd",
    }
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
    S0 = np.zeros((NS, W))
    S0[R_SPEED] = rng.uniform(5.0, 60.0, W)
    S0[R_EX : R_EX + 3] = _units(rng, W).T
    S0[R_EZ : R_EZ + 3] = _units(rng, W).T
    S0[R_ACMD : R_ACMD + 3] = rng.normal(size=(3, W)) * 80.0
    S0[R_VH : R_VH + 3] = S0[R_EX : R_EX + 3] * S0[R_SPEED]
    S0[R_OMEGA] = rng.normal(size=W) * 20.0
    dt = 1e-4
    S0[G_HS] = dt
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
                   np.empty(n_eng, np.int64))
            _batch_serial(f, s, cfg, strat, 2018, *out, 1)
            res[key] = out
        return go

    calls = {"arrays": run(fp, pp, "arrays"),
             "tuples": run(species_tuple(fp), species_tuple(pp), "tuples")}
    for f in calls.values():
        f()
    steps = int(res["arrays"][2].sum())
    ns = _timed(calls, repeat, steps)
    a, b = res["arrays"], res["tuples"]
    same = all(x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True))
    return {"engagements": n_eng, "steps": steps, "ns_per_step": ns,
            "speedup_tuples": ns["arrays"] / ns["tuples"], "bit_identical": same}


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
    }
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

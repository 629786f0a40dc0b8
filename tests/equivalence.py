"""The legacy engagement sets behind stoop.compat.LEGACY (source hashes -> identities).

Before identities by behaviour (stoop.fingerprint), a kernel was named by the hash of its
sources, and each refactor that kept the bits was proven so on this set:
`compute()` (16 cases, 640 engagements, three traces), stored per old hash as
tests/data/equivalence-<hash>.npz. `extended()` adds 12 cases (adaptive step, laws,
targets, Blasius, geometries) and both kernels, run by the last source-hash checkout
(e637f559 scalar, 736f915d lanes) before the kernels package: the before/after check of
issue #19.

Run with any checkout's `stoop` on PYTHONPATH to write that kernel's results:

    PYTHONPATH=/path/to/old/checkout python tests/equivalence.py tests/data/equivalence-HASH.npz

It uses only the public API that every kernel since the readings has (Model, Ranges,
draw_strategies, run_batch, trace), so the file an old checkout writes is the
"before" and tests/test_compat.py checks the current kernel reproduces it bit for bit.
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np

from stoop.model import Flight, Guidance, Integration, Model, PreyMotion, Start, Termination
from stoop.sampling import STRATEGY_DTYPE, Ranges, draw_strategies
from stoop.species import FALCON, STARLING

SEED = 20180401
PER_CASE = 40  # engagements per case; 16 cases -> 640 engagements
# short engagements, several geometries: close enough for catches and near misses in 1.5 s
RANGES = Ranges(N=(1.0, 20.0), altitude=(-30.0, 60.0), distance=(0.0, 45.0))
SHORT = Integration(dt=1e-4, t_max=1.5)


def _m(motion: str = "jinking", **parts) -> Model:
    return replace(Model(prey_motion=PreyMotion(motion=motion), integration=SHORT), **parts)


def cases() -> dict[str, Model]:
    """Name -> model: the three prey motions, every reading and a few variants."""
    return {
        "straight": _m("straight"),
        "smooth": _m("smooth"),
        "jinking": _m("jinking"),
        "jinking_c5_1": _m(prey_motion=PreyMotion(motion="jinking", c5=1.0)),
        "mode_rule_paper_text": _m(flight=Flight(mode_rule="paper_text")),
        "mode_rule_paper_text_smooth": _m("smooth", flight=Flight(mode_rule="paper_text")),
        "noise_per_sample": _m(guidance=Guidance(vision_noise="per_sample")),
        "noise_direction_only": _m(guidance=Guidance(vision_noise="direction_only")),
        "noise_own_velocity": _m(guidance=Guidance(vision_noise="own_velocity")),
        "delay_continuous": _m(guidance=Guidance(delay="continuous")),
        "termination_original": _m("straight", termination=Termination(rule="original")),
        "wing_area_effective": _m(flight=Flight(wing_area="effective")),
        "chi_0.01": _m(guidance=Guidance(chi=0.01)),
        "tpn": _m("smooth", guidance=Guidance(law="tpn")),
        "ppn_pursuit": _m(guidance=Guidance(law="ppn_pursuit", pursuit_gain=2.0)),
        "ideal_constant_velocity": _m(
            dynamics="ideal", target="constant_velocity", target_velocity=(3.0, -2.0, 1.0),
            guidance=Guidance(tau=0.0, xi=0.0, delay="continuous"),
        ),
    }


def strategies(k: int) -> np.ndarray:
    """The strategies of case number k (disjoint index ranges, so different geometries)."""
    return draw_strategies(RANGES, SEED, k * PER_CASE, (k + 1) * PER_CASE)


ADAPT = Integration(dt=1e-4, t_max=1.5, dt_far=1e-3, switch_distance=20.0)


def extra_cases() -> dict[str, Model]:
    """The 12 cases `extended()` adds to `cases()`."""
    return {
        "pursuit": _m(guidance=Guidance(law="pursuit", pursuit_gain=2.0)),
        "stationary_full": _m(target="stationary"),
        "ideal_sample_hold": _m(dynamics="ideal", target="stationary"),
        "blasius": _m(falcon=replace(FALCON, friction="blasius"),
                      prey=replace(STARLING, friction="blasius")),
        "adaptive_jinking": _m(integration=ADAPT),
        "adaptive_smooth": _m("smooth", integration=ADAPT),
        "adaptive_straight_original": _m("straight", integration=ADAPT,
                                         termination=Termination(rule="original")),
        "adaptive_chi": _m(integration=ADAPT, guidance=Guidance(chi=0.01)),
        "no_thrust": _m(thrust_drag=False),
        "heading_error": _m(start=Start(heading_error=0.3)),
        "tau_25ms": _m(guidance=Guidance(tau=0.025)),
        "geometry": _m(),
    }


def _geometry() -> np.ndarray:
    s = np.zeros(5, STRATEGY_DTYPE)
    rows = [(3.0, 50.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0), (3.0, -30.0, 0.0, 1.0),
            (3.0, 0.0, 40.0, 2.0), (1.0, 1e-3, 0.0, 0.5)]
    for i, (n, h, d, a) in enumerate(rows):
        s[i] = (10_000 + i, n, h, d, a)
    return s


def extended(kernel: str, parallel: bool = False) -> dict[str, np.ndarray]:
    """`kernel`'s rows on every case of cases() and extra_cases() in its scope
    (keys '<kernel>/<case>'), as the last source-hash checkout computed them."""
    from stoop.kernel import run_batch
    from stoop.kernels.scope import in_lanes_scope

    out = {}
    for k, (name, model) in enumerate({**cases(), **extra_cases()}.items()):
        if kernel == "lanes" and not in_lanes_scope(model):
            continue
        s = _geometry() if name == "geometry" else strategies(k)
        out[f"{kernel}/{name}"] = run_batch(model, s, seed=SEED, parallel=parallel,
                                            kernel=kernel, threads=2 if parallel else None)
    return out


def extended_traces(kernel: str) -> dict[str, np.ndarray]:
    """The extended set's trace (scalar only: `trace` runs the scalar kernel)."""
    if kernel != "scalar":
        return {}
    from stoop.kernel import trace

    _, rows = trace(_m(integration=ADAPT), N=3.0, altitude=20.0, distance=45.0, azimuth=0.4,
                    seed=SEED, index=7, every=50)
    return {"trace/adaptive_jinking": rows}


def compute() -> dict[str, np.ndarray]:
    """Results of every case (serial driver) and one trace per prey motion."""
    from stoop.kernel import run_batch, trace  # noqa: F401

    out: dict[str, np.ndarray] = {}
    for k, (name, model) in enumerate(cases().items()):
        out[f"batch/{name}"] = run_batch(model, strategies(k), seed=SEED, parallel=False)
    for motion in ("straight", "smooth", "jinking"):
        _, rows = trace(_m(motion), N=3.0, altitude=20.0, distance=15.0, azimuth=0.4,
                        seed=SEED, index=7, every=150)
        out[f"trace/{motion}"] = rows
    return out


if __name__ == "__main__":
    from stoop.kernel import kernel_hash  # an old checkout's: a set is written by its own

    res = compute()
    np.savez_compressed(sys.argv[1], kernel_hash=np.array(kernel_hash()), **res)
    print(kernel_hash(), sum(len(v) for k, v in res.items() if k.startswith("batch/")))

"""A kernel's identity by behaviour: the digest of its results on a fixed engagement set.

A results directory records the identity of the kernel that wrote it, and a sweep
resumes it only under the same identity (or one proven equivalent, stoop.compat). The
identity is what the kernel computes, not how its source reads: `fingerprint(kernel)` runs
`engagement_set()` through the kernel and hashes every field of every row. An edit that
changes no bit of the set (a comment, a moved function, dead code removed) keeps the
identity; an edit that changes arithmetic changes it.

The set reaches every code path of both kernels: every prey motion, reading, variant,
guidance law and step mode, and the start geometries and outcomes that take their own
branches. tests/test_fingerprint.py runs it under coverage with NUMBA_DISABLE_JIT=1 and
fails if a line or branch of the jitted code is left unreached. It is small (about
120 000 steps through the scalar kernel, 85 000 through the lanes kernel) so that it is
computed in about a second after compilation and cached per compiled kernel
(`kernel_id`).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from stoop.model import Flight, Guidance, Integration, Model, PreyMotion, Start, Termination
from stoop.sampling import STRATEGY_DTYPE, Ranges, draw_strategies
from stoop.species import FALCON, STARLING

SEED = 20261221
#: Close starts and short flights: cheap enough to run as plain Python under coverage.
RANGES = Ranges(N=(1.0, 20.0), altitude=(-3.0, 4.0), distance=(0.0, 4.0))
SHORT = Integration(dt=1e-4, t_max=0.12)
ADAPTIVE = Integration(dt=1e-4, t_max=0.12, dt_far=1e-3, switch_distance=3.0)


@dataclass(frozen=True)
class Case:
    """One model of the set with its strategies (`n` draws from RANGES, or given rows)."""

    name: str
    model: Model
    n: int = 3
    rows: tuple[tuple[float, float, float, float], ...] = ()


def _m(motion: str = "jinking", **parts) -> Model:
    return replace(Model(prey_motion=PreyMotion(motion=motion), integration=SHORT), **parts)


def _cases() -> list[Case]:
    """The set's models, each reaching a variant's own code (docs/model.md names them)."""
    blasius = {"falcon": replace(FALCON, friction="blasius"),
               "prey": replace(STARLING, friction="blasius")}
    ideal = {"dynamics": "ideal", "guidance": Guidance(tau=0.0, xi=0.0, delay="continuous")}
    return [
        Case("straight", _m("straight")),
        Case("smooth", _m("smooth")),
        # > W engagements in one share: the lanes kernel refills finished lanes
        Case("jinking", _m("jinking"), n=10),
        Case("jinking_c5_1", _m(prey_motion=PreyMotion(motion="jinking", c5=1.0))),
        Case("jinking_c5_0.3", _m(prey_motion=PreyMotion(motion="jinking", c5=0.3))),
        Case("mode_rule_paper_text", _m(flight=Flight(mode_rule="paper_text"))),
        Case("mode_rule_paper_text_smooth", _m("smooth", flight=Flight(mode_rule="paper_text"))),
        Case("noise_per_sample", _m(guidance=Guidance(vision_noise="per_sample"))),
        Case("noise_direction_only", _m(guidance=Guidance(vision_noise="direction_only"))),
        Case("noise_own_velocity", _m(guidance=Guidance(vision_noise="own_velocity"))),
        Case("delay_continuous", _m(guidance=Guidance(delay="continuous", tau=0.01))),
        Case("delay_continuous_own_velocity",
             _m(guidance=Guidance(delay="continuous", tau=0.01, vision_noise="own_velocity"))),
        Case("termination_original", _m("straight", termination=Termination(rule="original"))),
        Case("wing_area_effective", _m(flight=Flight(wing_area="effective"))),
        Case("chi_0.01", _m(guidance=Guidance(chi=0.01))),
        Case("tpn", _m("smooth", guidance=Guidance(law="tpn"))),
        Case("pursuit", _m(guidance=Guidance(law="pursuit", pursuit_gain=2.0))),
        Case("ppn_pursuit", _m(guidance=Guidance(law="ppn_pursuit", pursuit_gain=2.0))),
        Case("blasius", _m(**blasius)),
        Case("no_thrust", _m(thrust_drag=False)),
        Case("heading_error", _m(start=Start(heading_error=0.3))),
        Case("tau_25ms_xi_time", _m(guidance=Guidance(tau=0.025, xi_time=0.1))),
        # a stoop: gliding beats flapping; diving straight down with no command, no lift
        # (a swept wing, no wing area: Blasius and c_l at zero area)
        Case("fast", _m(start=Start(falcon_speed=60.0))),
        Case("vertical_dive", _m(start=Start(falcon_speed=60.0), guidance=Guidance(chi=0.01),
                                 **blasius), rows=((3.0, 5.0, 0.0, 0.0),)),
        Case("adaptive_jinking", _m(integration=ADAPTIVE), n=10),
        Case("adaptive_smooth", _m("smooth", integration=ADAPTIVE)),
        Case("adaptive_straight_original",
             _m("straight", integration=ADAPTIVE, termination=Termination(rule="original"))),
        Case("adaptive_chi", _m(integration=ADAPTIVE, guidance=Guidance(chi=0.01))),
        # the fixed step's own end: the step count runs out
        Case("timeout", _m(integration=Integration(dt=1e-4, t_max=0.02)), n=2),
        Case("stationary_full", _m(target="stationary")),
        Case("ideal_stationary_sample_hold", _m(dynamics="ideal", target="stationary")),
        Case("ideal_constant_velocity",
             _m(target="constant_velocity", target_velocity=(3.0, -2.0, 1.0), **ideal)),
        # falcon and target moving as one (exact binary steps): no relative motion at all
        Case("co_moving", _m(target="constant_velocity", target_velocity=(0.0, 0.0, -16.0),
                             integration=Integration(dt=0.0625, t_max=0.25), **ideal),
             rows=((3.0, 5.0, 0.0, 0.0),)),
        # a target at infinity after one step: non-finite distances, the outcome "error"
        Case("error_non_finite",
             _m(target="constant_velocity", target_velocity=(1.7e308, 0.0, 0.0),
                integration=Integration(dt=2.0, t_max=2.0), **ideal), n=1),
        # starts that take their own branches: straight above and below the prey (no
        # azimuth in the line of sight), on the prey (caught at once), level
        Case("geometry", _m(), rows=((3.0, 5.0, 0.0, 0.0), (3.0, 0.0, 0.0, 0.0),
                                      (3.0, -4.0, 0.0, 1.0), (3.0, 0.0, 6.0, 2.0))),
        # appended (issue #20), so that the engagements above keep their indices: the
        # continuous delay line at the range-adaptive step (coarse samples held, MODEL §6)
        Case("adaptive_continuous",
             _m(integration=ADAPTIVE, guidance=Guidance(delay="continuous", tau=0.01)), n=10),
        # issue #22's readings, appended: the cases above keep their indices and rows
        Case("roll_moment_eq89", _m(flight=Flight(roll_moment="eq89"))),
        Case("roll_moment_eq89_fast", _m("smooth", flight=Flight(roll_moment="eq89"),
                                         start=Start(falcon_speed=60.0))),
        Case("sample_phase_random", _m(guidance=Guidance(sample_phase="random")), n=4),
        Case("sample_phase_random_adaptive",
             _m("straight", integration=ADAPTIVE, guidance=Guidance(sample_phase="random"))),
        Case("reaction_interval", _m(prey_motion=PreyMotion(motion="jinking",
                                                            reaction_interval=0.0137))),
        Case("reaction_interval_smooth_adaptive",
             _m(prey_motion=PreyMotion(motion="smooth", reaction_interval=0.013),
                integration=ADAPTIVE)),
        # issue #24, appended: the prey's evasion (stoop's own), each tactic; starts inside
        # and outside the detection (and gambit) distance, onsets by delay and by distance
        Case("evasion_break", _m(prey_motion=_evasive("jinking", "break")), n=4),
        Case("evasion_dive", _m(prey_motion=_evasive("smooth", "dive")), n=4),
        Case("evasion_gambit", _m(prey_motion=_evasive("jinking", "gambit")), n=6),
        # the adaptive step goes fine ahead of the detection distance (5 m > 3 m)
        Case("evasion_adaptive", _m(prey_motion=_evasive("straight", "break", delay=0.0),
                                    integration=ADAPTIVE), n=4),
        Case("evasion_paper_text", _m(prey_motion=_evasive("jinking", "dive"),
                                      flight=Flight(mode_rule="paper_text"))),
    ]


def _evasive(motion: str, tactic: str, delay: float = 0.01) -> PreyMotion:
    """A prey of the set that detects the falcon within 5 m (the set's starts are within
    6.4 m) and, for the gambit, turns within 2 m."""
    return PreyMotion(motion=motion, evasion=tactic, detection_distance=5.0,
                      evasion_delay=delay, gambit_distance=2.0)


def engagement_set() -> list[tuple[str, Model, np.ndarray]]:
    """(name, model, strategies) of every case; indices disjoint between cases."""
    out = []
    start = 0
    for case in _cases():
        if case.rows:
            s = np.zeros(len(case.rows), STRATEGY_DTYPE)
            for k, (n_gain, h, d, psi) in enumerate(case.rows):
                s[k] = (start + k, n_gain, h, d, psi)
            n = len(case.rows)
        else:
            s = draw_strategies(RANGES, SEED, start, start + case.n)
            n = case.n
        out.append((case.name, case.model, s))
        start += n
    return out


def cases_for(kernel: str) -> list[tuple[str, Model, np.ndarray]]:
    """The part of the set a kernel computes (the lanes kernel: its scope)."""
    from stoop.kernels.scope import in_lanes_scope

    if kernel == "scalar":
        return engagement_set()
    return [c for c in engagement_set() if in_lanes_scope(c[1])]


def results(kernel: str, parallel: bool = True) -> dict[str, np.ndarray]:
    """Name -> RESULT_DTYPE rows of the set through `kernel`."""
    from stoop.kernel import run_batch

    return {name: run_batch(model, s, seed=SEED, parallel=parallel, kernel=kernel)
            for name, model, s in cases_for(kernel)}


def digest(kernel: str, rows: dict[str, np.ndarray]) -> str:
    """The identity of a kernel whose set results are `rows`: '<kernel>-<16 hex>'."""
    h = hashlib.sha256(f"stoop-fingerprint-1/{kernel}".encode())
    for name in sorted(rows):
        h.update(name.encode())
        h.update(np.ascontiguousarray(rows[name]).tobytes())
    return f"{kernel}-{h.hexdigest()[:16]}"


def fingerprint(kernel: str) -> str:
    """Run the set through `kernel` and return its identity (about a second, compiled)."""
    return digest(kernel, results(kernel))


def _cache_file(kernel: str) -> Path:
    """Where the identity of this compiled kernel is kept: the numba cache directory
    (keyed by the jitted sources) and the CPU numba compiles for (its bits may differ)."""
    import numba

    from stoop._cache import source_hash

    magic = repr(numba.core.registry.cpu_target.target_context.codegen().magic_tuple())
    key = f"{source_hash()}/{magic}/{numba.__version__}/{sys.version}"
    key = hashlib.sha256(key.encode()).hexdigest()
    base = Path(numba.config.CACHE_DIR or Path.home() / ".cache" / "stoop")
    return base / f"identity-{kernel}-{key[:16]}.json"


_MEMO: dict[str, str] = {}


def kernel_id(kernel: str = "scalar", compute: bool = True) -> str | None:
    """This checkout's identity of `kernel`, computed once per compiled kernel and CPU.

    With compute=False, only a cached identity is returned (None if there is none):
    reading results never compiles a kernel.
    """
    from stoop.kernels.scope import check_kernel

    check_kernel(kernel)
    if kernel in _MEMO:
        return _MEMO[kernel]
    path = _cache_file(kernel)
    try:
        ident = json.loads(path.read_text())["identity"]
    except (OSError, ValueError, KeyError, TypeError):
        if not compute:
            return None
        ident = fingerprint(kernel)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"identity": ident, "kernel": kernel}))
        os.replace(tmp, path)  # atomic: a concurrent process reads all or nothing
    _MEMO[kernel] = ident
    return ident

"""The readings study: each reading of the paper against the paper's own claims.

Where the paper can be read several ways, each reading is a config key (docs/model.md,
"Readings"). This study runs every row of `ROWS` (mode rule × vision noise, plus the
continuous delay, the original near-miss rule and the original code's wing area) through
the same measurements, and writes ``docs/reproduction/readings.md``: one table, readings as
rows, and as columns the paper's claims scored yes / no / cannot tell. No reading is
chosen by it and no constant is tuned: it is the evidence a baseline choice rests on.

Per reading:

* prey statistics (`stoop.preystats`, 8 × 40 s flights per motion);
* a uniform jinking sweep through `Sweep` (resumable), fitted as `stoop analyze` fits it:
  the Table 1 row, the raw catch rate in the cell around the optimum, and the best fitted
  P above 1000 m against below 400 m (the Fig 6 altitude curve); the rows marked `fast` run
  it on the fast path (the lanes kernel, range-adaptive step: `FAST_CONFIG`) with
  `FAST_SWEEP_N` engagements, beside a baseline row on the same path;
* direct-run profiles of catch rate against N (`PROFILE_N`) over A azimuths (engagement
  index = azimuth number, so every N meets the same prey): at the paper's jinking optimum
  (1500 m / 641 m) and from a low stoop (150 m / 100 m), at the baseline τ, ξ and at
  τ = 0.1 ms, τ = 0.15 s and 3 ξ.

Everything is resumable: sweeps by chunk, profiles by block (one JSON file each).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stoop.compat import equivalent, identity_of
from stoop.config import Scenario, load_scenario
from stoop.fingerprint import kernel_id
from stoop.kernel import run_batch
from stoop.paper import PREY_TARGETS, READINGS_CLAIMS, TABLE1
from stoop.preystats import prey_statistics
from stoop.reproduce.plan import configs_dir
from stoop.sampling import strategies_from_arrays
from stoop.stats import wilson
from stoop.store import write_json_atomic


@dataclass(frozen=True)
class Row:
    """One reading: a name, its config overrides (dotted keys) and a label."""

    name: str
    overrides: Mapping[str, Any]
    label: str
    baseline: bool = False
    fast: bool = False  # its sweep on the fast path (FAST_CONFIG, lanes kernel)


ROWS: tuple[Row, ...] = (
    Row("code/rate_bounded", {}, "mode code, noise rate_bounded (the baseline)", True),
    Row("code/per_sample", {"guidance.vision_noise": "per_sample"}, "mode code, noise per_sample"),
    Row("code/direction_only", {"guidance.vision_noise": "direction_only"},
        "mode code, noise direction_only"),
    Row("code/own_velocity", {"guidance.vision_noise": "own_velocity"},
        "mode code, noise own_velocity"),
    Row("paper_text/rate_bounded", {"flight.mode_rule": "paper_text"},
        "mode paper_text, noise rate_bounded"),
    Row("paper_text/per_sample",
        {"flight.mode_rule": "paper_text", "guidance.vision_noise": "per_sample"},
        "mode paper_text, noise per_sample (the baseline until Dec 2026)"),
    Row("paper_text/direction_only",
        {"flight.mode_rule": "paper_text", "guidance.vision_noise": "direction_only"},
        "mode paper_text, noise direction_only"),
    Row("paper_text/own_velocity",
        {"flight.mode_rule": "paper_text", "guidance.vision_noise": "own_velocity"},
        "mode paper_text, noise own_velocity"),
    Row("baseline+continuous", {"guidance.delay": "continuous"},
        "the baseline with the continuous delay form"),
    Row("baseline+original_near_miss", {"termination.rule": "original"},
        "the baseline with the original code's near-miss rule"),
    Row("baseline+effective_area", {"flight.wing_area": "effective"},
        "the baseline with the original code's wing area (S_w · 2 l_w / b_max)"),
    # issue #22: three more readings, their sweeps on the fast path beside the baseline's
    Row("baseline+fast_path", {}, "the baseline, its sweep on the fast path (the reference "
        "of the rows below)", fast=True),
    Row("baseline+roll_eq89", {"flight.roll_moment": "eq89"},
        "the baseline with the roll moment of the paper's Eq 89 (b_min = 0, M ≤ L0 b_max/4)",
        fast=True),
    Row("baseline+prey_reaction_70ms", {"prey.reaction_interval": 0.07},
        "the baseline with the prey's forcing evaluated every 70 ms and held between (the "
        "original code's reaction interval)", fast=True),
    Row("baseline+sample_phase_random", {"guidance.sample_phase": "random"},
        "the baseline with the sampling clock's phase drawn U(0, τ) per engagement",
        fast=True),
)

#: Quick probes of other differences of the original code (original-code notes §2.2, §7.1):
#: the paper's-optimum profile only, at PROBE_AZIMUTHS; rows of their own if they move it.
PROBES: tuple[Row, ...] = (
    Row("probe: stroke angle π/2", {"species.falcon.theta": math.pi / 2,
                                     "species.prey.theta": math.pi / 2},
        "both birds' stroke amplitude θ = π/2, the original code's value (paper 0.4π, 0.47π)"),
    Row("probe: prey start 8.7 m/s", {"start.prey_speed": 8.7},
        "prey start speed 8.7 m/s, the mean of the original code's 11.62·|h| (paper 11 m/s)"),
    Row("probe: falcon start 15.33 m/s", {"start.falcon_speed": 15.33},
        "falcon start speed 15.33 m/s, the original code's cruise speed (paper 16 m/s)"),
)
PROBE_AZIMUTHS = 100

PROFILE_N = (1.0, 1.2, 1.5, 2.0, 2.8, 4.0, 5.6, 8.0)
#: The paper's jinking optimum (Table 1) and a low stoop.
GEOMETRIES = {"high": (float(TABLE1["jinking"]["altitude"]), float(TABLE1["jinking"]["distance"])),
              "low": (150.0, 100.0)}
CONDITIONS: dict[str, dict[str, Any]] = {
    "base": {},
    "tau_0.1ms": {"guidance.tau": 1e-4},
    "tau_0.15s": {"guidance.tau": 0.15},
    "xi_x3": {"guidance.xi": 0.021},
}
#: Engagements per reading at scale 1 (the issue's minimum: 2e4 baseline, 5e3 the others).
SWEEP_N = {True: 20000, False: 5000}
#: Engagements of a `fast` row's sweep at scale 1, and the config it runs (with the lanes
#: kernel): the range-adaptive step of the shipped fast baseline.
FAST_SWEEP_N = 50000
FAST_CONFIG = "baseline-jinking-fast"
#: The altitude claim's bands (m): the best fitted P above the first against below the second.
ALT_HIGH, ALT_LOW = 1000.0, 400.0
#: Azimuths per profile block at scale 1: (baseline row, other rows). The paper's-optimum
#: profile gets 200 for every reading; the τ/ξ perturbation blocks of the other readings 30
#: (enough to place a peak to within a step of the N grid where it is sharp; the scores
#: say "cannot tell" where it is not).
AZIMUTHS = {"base-high": (200, 200), "other": (200, 30)}
SEED = 20180401
BASE_CONFIG = "baseline-jinking"

# The paper's claims the table scores (their numbers: stoop.paper.READINGS_CLAIMS).
CLAIMS = (
    ("N* in [2.3, 3.3]", "n_star"),
    ("max P within ±10 pt of 64 %", "max_p"),
    ("altitude* ≥ 1000 m", "altitude"),
    ("intercept > 105 m/s", "speed"),
    ("τ = 0.1 ms: ≥ 90 % from a low stoop", "tau_small"),
    ("larger τ lowers N*", "tau_large"),
    ("larger ξ lowers N*", "xi_large"),
    ("prey load factor 3.4 ± 1", "prey_lf"),
    ("prey within ±20 m", "prey_20m"),
    ("sample-hold vs continuous N* within 1", "delay_forms"),
    ("P greatly reduced below the optimal altitude", "altitude_drop"),
)


def slug(name: str) -> str:
    """A scenario/file name for a row name (letters, digits, '.', '_', '-')."""
    out = name.replace("/", "--").replace("+", "-").replace(": ", "-").replace(" ", "_")
    return out.replace("π", "pi")


def scenario_for(row: Row, out: Path, scale: float, configs: Path) -> Scenario:
    """The jinking sweep of a reading (the shipped baseline config plus the row's keys)."""
    n = max(10, int(round(SWEEP_N[row.baseline] * scale)))
    ov: dict[str, Any] = {"name": f"readings-{slug(row.name)}", "n": n,
                          "chunk": max(1, min(1000, -(-n // 10))), "out": str(out / "sweeps")}
    ov.update(row.overrides)
    return load_scenario(configs / f"{BASE_CONFIG}.toml", ov)


def sweep_scenario_for(row: Row, out: Path, scale: float, configs: Path) -> Scenario:
    """The jinking sweep of a reading: `scenario_for`, or for a `fast` row FAST_SWEEP_N
    engagements of FAST_CONFIG through the lanes kernel (its own scenario name)."""
    if not row.fast:
        return scenario_for(row, out, scale, configs)
    n = max(10, int(round(FAST_SWEEP_N * scale)))
    ov: dict[str, Any] = {"name": f"readings-{slug(row.name)}-fast", "n": n,
                          "chunk": max(1, min(2500, -(-n // 10))), "out": str(out / "sweeps"),
                          "kernel": "lanes"}
    ov.update(row.overrides)
    return load_scenario(configs / f"{FAST_CONFIG}.toml", ov)


def azimuths_for(row: Row, block: str, scale: float) -> int:
    """Azimuths of a profile block (`condition-geometry`) of a row."""
    a = AZIMUTHS["base-high" if block == "base-high" else "other"][0 if row.baseline else 1]
    return max(4, int(round(a * scale)))


def blocks() -> list[str]:
    """Profile blocks, in run order: the paper's optimum at baseline τ, ξ first."""
    names = ["base-high", "base-low"]
    names += [f"{c}-{g}" for c in CONDITIONS if c != "base" for g in GEOMETRIES]
    return names


@dataclass
class Profile:
    """Catch rate against N at one geometry and condition (direct runs)."""

    block: str
    N: list[float]
    n: list[int]
    catches: list[int]
    intercept_speed: list[float]
    wall_s: float
    kernel_hash: str
    config_hash: str

    @property
    def rate(self) -> np.ndarray:
        return np.asarray(self.catches) / np.maximum(np.asarray(self.n), 1)


def run_profile(sc: Scenario, block: str, azimuths: int, threads: int | None) -> Profile:
    """Direct runs of one block: every N of PROFILE_N from `azimuths` evenly spaced azimuths."""
    cond, geom = block.rsplit("-", 1)
    sc = scenario_with(sc, CONDITIONS[cond])
    h, d = GEOMETRIES[geom]
    psi = 2.0 * np.pi * np.arange(azimuths) / azimuths
    t0 = time.perf_counter()
    n, k, v = [], [], []
    for N in PROFILE_N:
        s = strategies_from_arrays(np.full(azimuths, N), h, d, psi, np.arange(azimuths))
        r = run_batch(sc.model, s, sc.seed, threads=threads)
        caught = r["outcome"] == 0
        n.append(int(azimuths))
        k.append(int(caught.sum()))
        v.append(float(r["falcon_speed_at_min"][caught].mean()) if caught.any() else math.nan)
    return Profile(block, list(PROFILE_N), n, k, v, time.perf_counter() - t0, kernel_id(),
                   sc.config_hash())


def scenario_with(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """`sc` with dotted-key overrides of its model (via the resolved config, so checked),
    on the kernel it already has."""
    if not overrides:
        return sc
    from stoop.config import with_overrides

    return with_overrides(sc, overrides, rechoose_kernel=False)


@dataclass
class Progress:
    """One finished unit of the study (for the CLI's progress lines)."""

    what: str
    wall_s: float


@dataclass
class StudyPlan:
    """Where the study writes and at what scale."""

    out: Path
    scale: float = 1.0
    configs: Path = field(default_factory=configs_dir)
    rows: tuple[Row, ...] = ROWS
    probes: tuple[Row, ...] = PROBES
    threads: int | None = None
    t_max: float | None = None  # tests: shorter engagements

    def scenario(self, row: Row) -> Scenario:
        """The row's model at the baseline's fixed step (prey statistics, profiles)."""
        sc = scenario_for(row, self.out, self.scale, self.configs)
        if self.t_max is not None:
            sc = scenario_with(sc, {"integration.t_max": self.t_max})
        return sc

    def sweep_scenario(self, row: Row) -> Scenario:
        """The row's jinking sweep (the fast path for a `fast` row)."""
        if not row.fast:
            return self.scenario(row)
        sc = sweep_scenario_for(row, self.out, self.scale, self.configs)
        if self.t_max is not None:
            sc = scenario_with(sc, {"integration.t_max": self.t_max})
        return sc

    def probe_scenario(self, probe: Row) -> Scenario:
        base = scenario_for(ROWS[0], self.out, self.scale, self.configs)
        ov = dict(probe.overrides)
        if self.t_max is not None:
            ov["integration.t_max"] = self.t_max
        return scenario_with(base, ov)

    def profile_path(self, row: Row, block: str) -> Path:
        return self.out / "profiles" / slug(row.name) / f"{block}.json"

    def prey_path(self, row: Row) -> Path:
        return self.out / "prey" / f"{slug(row.name)}.json"


def _write(path: Path, doc: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, doc)


def _load_json(path: Path) -> Any | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def load_profile(plan: StudyPlan, row: Row, block: str) -> Profile | None:
    """A finished block of the current (or a proven-equivalent) kernel and config, else None."""
    cond = block.rsplit("-", 1)[0]
    return _load_checked(plan.profile_path(row, block),
                         scenario_with(plan.scenario(row), CONDITIONS[cond]))


def _load_checked(path: Path, sc: Scenario) -> Profile | None:
    doc = _load_json(path)
    if doc is None:
        return None
    p = Profile(**doc)
    if not equivalent(identity_of(p.kernel_hash), kernel_id()) or p.config_hash != sc.config_hash():
        return None
    return p


def run_study(plan: StudyPlan, should_stop: Callable[[], bool] | None = None
              ) -> Iterable[Progress]:
    """Run what is missing, cheapest evidence first; yields after each unit."""
    from stoop.reproduce import run_round_robin

    stop = should_stop or (lambda: False)
    for row in plan.rows:  # prey statistics: seconds
        if _load_json(plan.prey_path(row)) is None:
            t0 = time.perf_counter()
            model = plan.scenario(row).model
            doc = {m: prey_statistics(model, m, 8, 0).as_dict() for m in ("smooth", "jinking")}
            _write(plan.prey_path(row), doc)
            yield Progress(f"prey statistics {row.name}", time.perf_counter() - t0)
        if stop():
            return
    for block in blocks()[:1]:  # the paper's optimum, every reading
        yield from _profiles(plan, block, stop)
        if stop():
            return
    scen = {row.name: plan.sweep_scenario(row) for row in plan.rows}
    for p in run_round_robin(scen, threads=plan.threads, should_stop=stop):
        yield Progress(f"sweep {p.scenario} chunk {p.chunk + 1}/{p.n_chunks} "
                       f"({p.catches}/{p.engagements} caught)", p.wall_s)
        if stop():
            return
    for block in blocks()[1:]:
        yield from _profiles(plan, block, stop)
        if stop():
            return
    for probe in plan.probes:
        if stop():
            return
        if load_probe(plan, probe) is not None:
            continue
        az = max(4, int(round(PROBE_AZIMUTHS * plan.scale)))
        p = run_profile(plan.probe_scenario(probe), "base-high", az, plan.threads)
        _write(plan.profile_path(probe, "base-high"), p.__dict__)
        yield Progress(f"{probe.name}", p.wall_s)


def load_probe(plan: StudyPlan, probe: Row) -> Profile | None:
    """A finished probe profile of the current (or an equivalent) kernel and config, else None."""
    return _load_checked(plan.profile_path(probe, "base-high"), plan.probe_scenario(probe))


def _profiles(plan: StudyPlan, block: str, stop: Callable[[], bool]) -> Iterable[Progress]:
    for row in plan.rows:
        if stop():
            return
        if load_profile(plan, row, block) is not None:
            continue
        p = run_profile(plan.scenario(row), block, azimuths_for(row, block, plan.scale),
                        plan.threads)
        _write(plan.profile_path(row, block), p.__dict__)
        yield Progress(f"profile {row.name} {block}", p.wall_s)


# ------------------------------------------------------------------------------ scoring

YES, NO, UNSURE = "yes", "no", "cannot tell"


def peak_set(p: Profile) -> list[float]:
    """The N of a profile whose rate is within 1.96 s.e. (of a difference) of the best."""
    r = p.rate
    n = np.maximum(np.asarray(p.n), 1)
    best = int(np.argmax(r))
    out = []
    for i, x in enumerate(p.N):
        se = math.sqrt(r[best] * (1 - r[best]) / n[best] + r[i] * (1 - r[i]) / n[i])
        if r[best] - r[i] <= 1.96 * se:
            out.append(x)
    return out


def lowers(base: Profile | None, other: Profile | None) -> str:
    """Does `other` peak at a lower N than `base`? yes / no / cannot tell (overlapping)."""
    if base is None or other is None:
        return UNSURE
    a, b = peak_set(base), peak_set(other)
    if max(b) < min(a):
        return YES
    if min(b) >= max(a):
        return NO
    return UNSURE


def combine(*scores: str) -> str:
    """Both geometries: yes if all yes, no if all no, else cannot tell."""
    if all(s == YES for s in scores):
        return YES
    if all(s == NO for s in scores):
        return NO
    return UNSURE


@dataclass
class RowResult:
    """What the study measured for one reading."""

    row: Row
    prey: dict[str, dict[str, float]] | None
    fit: Any | None
    fit_error: str | None
    raw_near: tuple[int, int] | None
    profiles: dict[str, Profile]
    sweep_rows: int = 0
    sweep_wall_s: float = 0.0

    def scores(self, baseline: RowResult | None, continuous: RowResult | None) -> dict[str, str]:
        s: dict[str, str] = {}
        c = READINGS_CLAIMS
        o = self.fit.optimum if self.fit is not None else None
        n_lo, n_hi = c.n_star
        s["n_star"] = UNSURE if o is None else (YES if n_lo <= o.N <= n_hi else NO)
        s["max_p"] = UNSURE if o is None else (YES if abs(o.p - c.max_p) <= 0.10 else NO)
        s["altitude"] = UNSURE if o is None else (YES if o.altitude >= c.altitude_min else NO)
        if o is None or o.intercept_speed is None:
            s["speed"] = UNSURE
        elif o.intercept_speed_lo > c.speed_min:
            s["speed"] = YES
        elif o.intercept_speed_hi < c.speed_min:
            s["speed"] = NO
        else:
            s["speed"] = UNSURE
        low = self.profiles.get("tau_0.1ms-low")
        if low is None:
            s["tau_small"] = UNSURE
        else:
            i = int(np.argmax(low.rate))
            _, lo, hi = wilson(low.catches[i], low.n[i])
            want = c.tau_small_p
            s["tau_small"] = YES if low.rate[i] >= want else (NO if hi < want else UNSURE)
        for key, cond in (("tau_large", "tau_0.15s"), ("xi_large", "xi_x3")):
            s[key] = combine(*(lowers(self.profiles.get(f"base-{g}"),
                                      self.profiles.get(f"{cond}-{g}"))
                               for g in GEOMETRIES))
        if self.prey is None:
            s["prey_lf"] = s["prey_20m"] = UNSURE
        else:
            lf = [self.prey[m]["load_factor"] for m in ("smooth", "jinking")]
            lf_lo, lf_hi = c.prey_load_factor
            s["prey_lf"] = YES if all(lf_lo <= x <= lf_hi for x in lf) else NO
            w = [self.prey[m]["within_20m"] for m in ("smooth", "jinking")]
            s["prey_20m"] = YES if all(x >= c.prey_within_20m for x in w) else NO
        s["altitude_drop"] = altitude_drop(self.fit)[0]
        s["delay_forms"] = "—"
        if self.row.name in ("code/rate_bounded", "baseline+continuous"):
            a, b = baseline, continuous
            if a is None or b is None or a.fit is None or b.fit is None:
                s["delay_forms"] = UNSURE
            else:
                s["delay_forms"] = YES if abs(a.fit.optimum.N - b.fit.optimum.N) <= 1 else NO
        return s


def altitude_bands(fit: Any | None) -> tuple[tuple[float, float, float, float] | None, ...]:
    """(best P, its interval, its altitude) of the fitted Fig 6 altitude curve (max over N
    and distance) above ALT_HIGH and below ALT_LOW; None for a band the rows do not reach."""
    if fit is None or "altitude" not in fit.fig6:
        return None, None
    c = fit.fig6["altitude"]
    x, p = np.asarray(c["x"]), np.asarray(c["p"])
    out = []
    for band in (x > ALT_HIGH, x < ALT_LOW):
        if not band.any():
            out.append(None)
            continue
        i = int(np.flatnonzero(band)[np.argmax(p[band])])
        out.append((float(p[i]), float(c["p_lo"][i]), float(c["p_hi"][i]), float(x[i])))
    return tuple(out)


def altitude_drop(fit: Any | None) -> tuple[str, str]:
    """The altitude claim, "catch success greatly reduced if the falcon attacked from a lower
    starting position": yes when the interval of the best P above ALT_HIGH lies wholly above
    that of the best P below ALT_LOW, no when the low band's best is at least the high
    band's, else cannot tell. Returns (score, the numbers as text)."""
    high, low = altitude_bands(fit)
    if high is None or low is None:
        return UNSURE, "—"
    text = (f"{_pct(high[0])} [{_pct(high[1])}, {_pct(high[2])}] at {high[3]:.0f} m vs "
            f"{_pct(low[0])} [{_pct(low[1])}, {_pct(low[2])}] at {low[3]:.0f} m")
    if high[1] > low[2]:
        return YES, text
    if low[0] >= high[0]:
        return NO, text
    return UNSURE, text


def fit_first(sc: Scenario, n: int) -> Any | None:
    """The analysis fit of a scenario's engagements 0..n-1 only (None if they are not all
    there), so a larger sweep can be compared with the others at the same n."""
    from stoop.analysis.dataset import data_from_results
    from stoop.analysis.gam import single_threaded_blas
    from stoop.analysis.optima import Settings, analyze_scenario
    from stoop.errors import DataError
    from stoop.store import prefix_rows

    try:
        rows, _, _ = prefix_rows(sc.out / sc.partition, n)
    except DataError:
        return None
    ranges = [tuple(sc.ranges.N), tuple(sc.ranges.altitude), tuple(sc.ranges.distance)]
    with single_threaded_blas():
        return analyze_scenario(data_from_results(rows, ranges, {"scenario": sc.name}),
                                Settings())


def collect(plan: StudyPlan) -> list[RowResult]:
    """Read what the study has finished (fits the sweeps; nothing is run)."""
    from stoop.reproduce import analyze_one, raw_near, scenario_status

    out = []
    for row in plan.rows:
        sc = plan.sweep_scenario(row)
        fit, err = analyze_one(sc)
        near = raw_near(sc, fit) if fit is not None else None
        profiles = {b: p for b in blocks() if (p := load_profile(plan, row, b)) is not None}
        out.append(RowResult(row, _load_json(plan.prey_path(row)), fit, err, near, profiles,
                             fit.n_rows if fit is not None else 0,
                             scenario_status(sc, row.name).wall_s))
    return out


# ------------------------------------------------------------------------------- report


def _pct(x: float | None) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{100 * x:.0f} %"


def _fit_cells(r: RowResult) -> list[str]:
    if r.fit is None:
        return [f"not fitted: {r.fit_error}", "", "", "", "", ""]
    o = r.fit.optimum
    speed = ("—" if o.intercept_speed is None else
             f"{o.intercept_speed:.1f} [{o.intercept_speed_lo:.1f}, {o.intercept_speed_hi:.1f}]")
    raw = "—"
    if r.raw_near and r.raw_near[0]:
        n, k = r.raw_near
        p, lo, hi = wilson(k, n)
        raw = f"{k}/{n} = {_pct(p)} [{_pct(lo)}, {_pct(hi)}]"
    return [f"{r.fit.n_rows:,}", f"{o.N:.2f}", f"{o.altitude:.0f}", f"{o.distance:.0f}",
            f"{_pct(o.p)} [{_pct(o.p_lo)}, {_pct(o.p_hi)}]", f"{raw}; {speed}"]


def _profile_cells(p: Profile | None) -> str:
    if p is None:
        return "not run"
    rates = " ".join(f"{100 * x:.0f}" for x in p.rate)
    return f"{rates} (n = {p.n[0]}, peak {', '.join(f'{x:g}' for x in peak_set(p))})"


def write_markdown(plan: StudyPlan, results: list[RowResult], path: Path, command: str,
                   wall_s: float, machine: str) -> Path:
    """Write readings.md: the scored table first, then the measurements behind it."""
    lines = _head_lines(plan, results, command, wall_s, machine)
    lines += _score_lines(results)
    lines += _fit_lines(plan, results)
    lines += _profile_lines(plan, results)
    lines += _prey_lines(results)
    lines += ["## Readings", ""] + [f"- `{r.row.name}`: {r.row.label}; keys "
                                    f"{dict(r.row.overrides) or '(none)'}" for r in results]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def _head_lines(plan: StudyPlan, results: list[RowResult], command: str, wall_s: float,
                machine: str) -> list[str]:
    """The title, what ran where, and how to read the table."""
    return [
        "# The readings study: each reading of the paper against its claims",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine}; wall time of this invocation {wall_s / 60:.1f} min; compute "
        f"recorded in the chunk footers and profile files: {_compute_min(results):.0f} min.  ",
        f"Kernel of the data {', '.join(_kernels(results)) or '—'} (read by {kernel_id()}, "
        f"stoop.compat); seed {SEED}; scale {plan.scale:g} (sweeps: "
        f"{SWEEP_N[True] * plan.scale:,.0f} jinking engagements for the baseline, "
        f"{SWEEP_N[False] * plan.scale:,.0f} for every other reading).",
        "",
        "Each row is one reading (docs/model.md, \"Readings\"); every other key is the "
        "baseline. Scores: **yes** / **no** / **cannot tell** (the data do not separate "
        "the two answers). No reading is chosen by this table and no constant is tuned.",
        "",
    ]


def _score_lines(results: list[RowResult]) -> list[str]:
    """The scored table: a row per reading, a column per claim, and how each is scored."""
    by = {r.row.name: r for r in results}
    base, cont = by.get("code/rate_bounded"), by.get("baseline+continuous")
    lines = ["| reading | " + " | ".join(c for c, _ in CLAIMS) + " |",
             "|---|" + "---|" * len(CLAIMS)]
    for r in results:
        s = r.scores(base, cont)
        lines.append(f"| {r.row.name} | " + " | ".join(s[k] for _, k in CLAIMS) + " |")
    return lines + [
        "",
        "How each column is scored: N*, max P, altitude* are the GAM optimum of the "
        "reading's uniform jinking sweep (as `stoop analyze`); intercept speed: yes when the "
        "95 % interval lies above 105 m/s, no when below. τ = 0.1 ms: the best N of the low "
        "stoop profile (150 m / 100 m) catches ≥ 90 % (no: its Wilson interval lies below). "
        "Larger τ (0.15 s) / ξ (× 3) lowers N*: the profile's peak set (the N within 1.96 "
        "s.e. of the best rate) lies wholly below the baseline τ/ξ peak set, at both "
        "geometries (no: wholly at or above at both; otherwise cannot tell). Prey: mean load "
        "factor of smooth and jinking prey in [2.4, 4.4]; ≥ 99 % of the time within ±20 m. "
        "Delay forms: |N*(sample-and-hold) − N*(continuous)| ≤ 1, baseline rows only. "
        f"Altitude: the best fitted P above {ALT_HIGH:.0f} m against below {ALT_LOW:.0f} m "
        "(the Fig 6 altitude curve, max over N and distance, pointwise 95 % intervals): yes "
        "when the intervals separate with the high band above, no when the low band's best "
        "is at least the high band's. Rows marked fast: their sweep ran on the fast path "
        f"(lanes kernel, {FAST_CONFIG}), {FAST_SWEEP_N:,} engagements at scale 1; compare "
        "them with `baseline+fast_path`.",
        "",
    ]


def _fit_lines(plan: StudyPlan, results: list[RowResult]) -> list[str]:
    """Table 1 row of each reading; the baseline also on the other readings' n."""
    lines = [
        "## Table 1 row of each reading (jinking, GAM fit)",
        "",
        "| reading | rows | N* | altitude* (m) | distance* (m) | max P [95 %] | "
        "raw catch rate near the optimum; intercept speed (m/s) | best P above "
        f"{ALT_HIGH:.0f} m vs below {ALT_LOW:.0f} m |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append(f"| {r.row.name} | " + " | ".join(_fit_cells(r)) + " | "
                     + altitude_drop(r.fit)[1] + " |")
        if r.row.baseline and r.fit is not None and r.fit.n_rows > SWEEP_N[False] * plan.scale:
            n_other = int(round(SWEEP_N[False] * plan.scale))
            first = fit_first(plan.scenario(r.row), n_other)
            if first is not None:
                sub = RowResult(r.row, None, first, None, None, {}, first.n_rows)
                lines.append(f"| {r.row.name}, engagements 0..{n_other - 1} only | "
                             + " | ".join(_fit_cells(sub)[:5]) + " | (as the other rows) | "
                             + altitude_drop(first)[1] + " |")
    t1 = TABLE1["jinking"]
    lines += [
        "", f"Paper (Table 1, jinking): N* {t1['N']}, altitude {t1['altitude']} m, distance "
        f"{t1['distance']} m, P ≈ {100 * READINGS_CLAIMS.max_p:.0f} %, intercept speed "
        f"{t1['speed'].replace('>', '> ')} m/s.", "",
        "At the baseline τ = τ₀ = 0.05 s `rate_bounded` and `per_sample` are one rule, bit for "
        "bit (tests/test_readings.py): the `per_sample` sweeps hold the same engagements as "
        "the `rate_bounded` ones (for `code`, the first 5 000 of the baseline's 20 000). Where "
        "their fits differ, the difference is the sample size alone: a measure of how stable "
        "the GAM optimum is at that n. The two noise rules part only at other τ (the profiles "
        "below).", "",
    ]
    warn = [f"- {r.row.name}: {w}" for r in results if r.fit is not None for w in r.fit.warnings]
    if warn:
        lines += ["Fit warnings:", "", *warn, ""]
    return lines


def _profile_lines(plan: StudyPlan, results: list[RowResult]) -> list[str]:
    """Catch rate against N per profile block, then the probes of the original code."""
    lines = [
        "## Catch rate (%) against N, direct runs",
        "",
        "N = " + ", ".join(f"{x:g}" for x in PROFILE_N) + "; one engagement per azimuth "
        "(evenly spaced; engagement index = azimuth number, so each N meets the same prey).",
        "",
    ]
    for block in blocks():
        cond, geom = block.rsplit("-", 1)
        h, d = GEOMETRIES[geom]
        lines += [f"### {cond} from {h:g} m / {d:g} m", "", "| reading | catch % by N |",
                  "|---|---|"]
        lines += [f"| {r.row.name} | {_profile_cells(r.profiles.get(block))} |" for r in results]
        lines.append("")
    probes = [(pr, load_probe(plan, pr)) for pr in plan.probes]
    if any(p is not None for _, p in probes):
        lines += [
            "### Probes: other differences of the original code (baseline otherwise)",
            "",
            f"Catch rate (%) against N from 1500 m / 641 m, {PROBE_AZIMUTHS} azimuths at scale 1, "
            "beside the baseline row above.",
            "",
            "| probe | catch % by N | what |",
            "|---|---|---|",
        ]
        lines += [f"| {pr.name} | {_profile_cells(p)} | {pr.label} |" for pr, p in probes]
        lines.append("")
    return lines


def _prey_lines(results: list[RowResult]) -> list[str]:
    """The prey statistics of each reading beside the paper's targets."""
    lines = [
        "## Prey statistics (8 × 40 s flights, `stoop prey`)",
        "",
        "| reading | smooth: load factor, within ±20 m, speed, below stall | "
        "jinking: load factor, within ±20 m, speed, below stall, roll acc. (25 ms) |",
        "|---|---|---|",
    ]
    for r in results:
        if r.prey is None:
            lines.append(f"| {r.row.name} | not run | not run |")
            continue
        sm, jk = r.prey["smooth"], r.prey["jinking"]
        lines.append(
            f"| {r.row.name} | {sm['load_factor']:.2f}, {_pct(sm['within_20m'])}, "
            f"{sm['mean_speed']:.1f} m/s, {_pct(sm['below_stall'])} | "
            f"{jk['load_factor']:.2f}, {_pct(jk['within_20m'])}, {jk['mean_speed']:.1f} m/s, "
            f"{_pct(jk['below_stall'])}, {jk['roll_acc_window']:.0f} rad/s² |"
        )
    lf, roll = PREY_TARGETS["load_factor"], PREY_TARGETS["roll_acc_window"]
    return lines + ["", f"Paper (Sec C.2-C.3): load factor {lf['jinking']:g}, roll acceleration "
                    f"{roll['smooth']:g} (smooth) and {roll['jinking']:g} rad/s² (jinking), "
                    "always within ±20 m.", ""]


def _kernels(results: list[RowResult]) -> list[str]:
    return sorted({p.kernel_hash for r in results for p in r.profiles.values()})


def _compute_min(results: list[RowResult]) -> float:
    """Compute minutes behind the results: profile blocks plus sweep chunks (their footers)."""
    total = sum(p.wall_s for r in results for p in r.profiles.values())
    return (total + sum(r.sweep_wall_s for r in results)) / 60.0

"""Reproduce the paper's studies (issue #5): run them through `Sweep`, write REPORT.md.

The studies and what each compares (Mills et al. 2018):

* ``envelope``: flight performance (Fig 3, Section K) from `stoop.envelope.summary`.
* ``convergence``: Table 5 (Section L, Eq 100) from `stoop.converge.convergence_table`.
* ``table1``: the three baseline optimisations (Table 1, Figs 4 and 5).
* ``fig6``: robustness to the response delay τ, visual error ξ and control error χ.
* ``mechanisms``: horizontal 112 m/s attack, capped roll acceleration / load factor.

Each sweep study is a list of the shipped scenario files (``configs/*.toml``), run at
``n = scale`` (baselines) or ``n = scale * SECONDARY_FRACTION`` (the others) with
``chunk = min(1000, ceil(n / 10))``, so the same ``--scale`` always resolves the same
configs and a rerun resumes. Scenarios are run chunk by chunk, round robin within a
phase (baselines first, then the rest), so that an interrupted run leaves every scenario
of a phase with about the same n, each an index prefix, i.e. a uniform sample of its
strategy box. The report is written from whatever chunks exist.
"""

from __future__ import annotations

import json
import math
import os
import platform
import re
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stoop.config import Scenario
from stoop.config import load_scenario as load_config
from stoop.errors import ConfigError, DataError
from stoop.plan import Shard

#: Study names, in the order the report lists them.
STUDIES = ("envelope", "convergence", "table1", "fig6", "mechanisms")
#: Scenario files (stems under configs/) of each sweep study.
BASELINES = ("baseline-jinking", "baseline-smooth", "baseline-straight")
FIG6 = (
    "robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1", "robust-tau-0.15",
    "robust-xi-0.014", "robust-xi-0.021", "robust-chi-0.001", "robust-chi-0.01",
)  # fmt: skip
MECHANISMS = (
    "mech-horizontal-112", "mech-cap-roll", "mech-cap-load", "mech-cap-both",
    "mech-horizontal-112-cap-both",
)  # fmt: skip
#: Scenarios each study needs; fig6 and mechanisms compare against baseline-jinking.
STUDY_SCENARIOS: dict[str, tuple[str, ...]] = {
    "envelope": (),
    "convergence": (),
    "table1": BASELINES,
    "fig6": ("baseline-jinking", *FIG6),
    "mechanisms": ("baseline-jinking", *MECHANISMS),
}
#: n of the robustness and mechanism scenarios as a fraction of --scale.
SECONDARY_FRACTION = 0.25
#: Largest chunk (engagements per file); smaller when n is small, see `chunk_for`.
MAX_CHUNK = 1000
#: The paper's mechanism numbers (Results, "What mechanisms underlie ...").
PAPER_MECH = {
    "horizontal": 0.61,
    "steep_same_speed": 0.64,
    "cap_roll": 0.51,
    "cap_load": 0.42,
    "cap_both_fast": 0.31,
    "level_flight": 0.26,
}
#: The Fig 6 τ, ξ, χ of each robustness scenario (baseline: τ 0.05, ξ 0.007, χ 0).
FIG6_PARAM = {
    "robust-tau-0.0001": ("tau", 0.0001), "robust-tau-0.025": ("tau", 0.025),
    "robust-tau-0.1": ("tau", 0.1), "robust-tau-0.15": ("tau", 0.15),
    "robust-xi-0.014": ("xi", 0.014), "robust-xi-0.021": ("xi", 0.021),
    "robust-chi-0.001": ("chi", 0.001), "robust-chi-0.01": ("chi", 0.01),
}  # fmt: skip
BASE_PARAM = {"tau": 0.05, "xi": 0.007, "chi": 0.0}


def configs_dir() -> Path:
    """The shipped ``configs/`` folder of this checkout."""
    return Path(__file__).resolve().parent.parent / "configs"


def parse_only(only: Iterable[str] | None) -> tuple[str, ...]:
    """Validate ``--only`` values (comma lists allowed); all studies when empty.

    Raises
    ------
    ConfigError
        For an unknown study name.
    """
    names: list[str] = []
    for item in only or ():
        names += [s.strip() for s in str(item).split(",") if s.strip()]
    for s in names:
        if s not in STUDIES:
            raise ConfigError("--only", s, " | ".join(STUDIES))
    return tuple(s for s in STUDIES if s in names) if names else STUDIES


def n_for(stem: str, scale: int) -> int:
    """Engagements of scenario `stem` at `scale` (baselines get the full scale)."""
    if stem in BASELINES:
        return scale
    return max(1, int(round(scale * SECONDARY_FRACTION)))


def chunk_for(n: int) -> int:
    """Chunk size used for n engagements: at most MAX_CHUNK, at least 10 chunks if n allows."""
    return max(1, min(MAX_CHUNK, -(-n // 10)))


def resolve(
    stem: str, scale: int, out: Path, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """The scenario of ``configs/<stem>.toml`` at `scale` into `out` (plus test overrides)."""
    n = n_for(stem, scale)
    ov: dict[str, Any] = {"n": n, "chunk": chunk_for(n), "out": str(out)}
    ov.update(overrides or {})
    return load_config(configs_dir() / f"{stem}.toml", ov)


def check_scale(scale: int) -> None:
    """Raise ConfigError unless `scale` is a positive integer."""
    if isinstance(scale, bool) or not isinstance(scale, int) or scale < 1:
        raise ConfigError("--scale", scale, "an integer >= 1 (engagements per baseline scenario)")


@dataclass
class RunProgress:
    """One finished chunk, as `run_studies` yields it."""

    scenario: str
    chunk: int
    n_chunks: int
    engagements: int
    catches: int
    wall_s: float
    interrupted: bool = False


def _phases(studies: Sequence[str], interleave: bool = False) -> list[list[str]]:
    need = [s for st in studies for s in STUDY_SCENARIOS[st]]
    first = [s for s in BASELINES if s in need]
    rest = [s for s in (*MECHANISMS, *FIG6) if s in need]
    if interleave:
        return [first + rest] if first or rest else []
    return [p for p in (first, rest) if p]


def run_studies(
    studies: Sequence[str],
    scale: int,
    out: Path,
    *,
    threads: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    should_stop: Callable[[], bool] | None = None,
    interleave: bool = False,
) -> Iterable[RunProgress]:
    """Run the sweeps of `studies` through `Sweep`, chunk by chunk, round robin per phase.

    Each step builds a one-chunk `Sweep` (shard c of n_chunks selects chunk c), so the
    work, files, provenance and resume checks are exactly `stoop sweep`'s. Finished chunks
    are skipped. Stops early (after the current kernel call) when `should_stop` is true.
    Phases: the baselines, then the rest; with `interleave`, one phase of all of them, so
    that every scenario advances by the same fraction of its n (round c runs chunk c of
    each), the lagging ones first.

    Yields
    ------
    RunProgress
        After every chunk written.
    """
    check_scale(scale)
    for phase in _phases(studies, interleave):
        scen = {s: resolve(s, scale, out, overrides) for s in phase}
        for p in run_round_robin(scen, threads=threads, should_stop=should_stop):
            yield p
            if p.interrupted:
                return


def run_round_robin(
    scenarios: Mapping[str, Scenario],
    *,
    threads: int | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> Iterable[RunProgress]:
    """Run scenarios chunk by chunk, round c running chunk c of each, through `Sweep`.

    Each step builds a one-chunk `Sweep` (shard c of n_chunks), so files, provenance and
    resume checks are exactly `stoop sweep`'s; finished chunks are skipped, and a stopped
    run leaves each scenario an index prefix of about the same fraction of its n. The last
    progress has `interrupted` set when `should_stop` ended it early.
    """
    from stoop.sweep import Sweep

    for sc in scenarios.values():  # refuse a mismatched directory before running anything
        Sweep(sc, threads=threads, dry_run=True)
    rounds = max(sc.n_chunks for sc in scenarios.values())
    for c in range(rounds):
        for s, sc in scenarios.items():
            if c >= sc.n_chunks:
                continue
            sw = Sweep(sc, threads=threads, shard=Shard(c, sc.n_chunks))
            if not sw.todo:
                continue
            t0 = time.perf_counter()
            catches = 0
            for rep in sw.run(should_stop):
                catches += rep.outcomes[0]
            if sw.interrupted:
                yield RunProgress(s, c, sc.n_chunks, 0, 0, time.perf_counter() - t0, True)
                return
            yield RunProgress(s, c, sc.n_chunks, sw.chunks[0].size, catches,
                              time.perf_counter() - t0)  # fmt: skip
    for sc in scenarios.values():  # every chunk exists now: record the manifests
        Sweep(sc, threads=threads).store.finalize()


# ----------------------------------------------------------------------------- analysis


@dataclass
class ScenarioStatus:
    """What a scenario's directory holds (rows, chunks, compute time, provenance)."""

    stem: str
    n_target: int
    rows: int = 0
    chunks: int = 0
    n_chunks: int = 0
    wall_s: float = 0.0
    hosts: set[str] = field(default_factory=set)
    threads: set[int] = field(default_factory=set)
    first: str | None = None
    last: str | None = None
    commits: set[str] = field(default_factory=set)
    kernels: set[str] = field(default_factory=set)


def scenario_status(sc: Scenario, stem: str) -> ScenarioStatus:
    """Read the chunk footers of `sc`'s directory (no row data)."""
    import pyarrow.parquet as pq

    st = ScenarioStatus(stem, sc.n, n_chunks=sc.n_chunks)
    d = sc.out / sc.partition
    if not d.is_dir():
        return st
    for f in sorted(d.glob("chunk-*.parquet")):
        try:
            meta = pq.read_schema(f).metadata or {}
            prov = json.loads(meta[b"stoop.provenance"])
        except Exception:  # a damaged file is the analysis' business (it raises DataError)
            continue
        st.chunks += 1
        st.rows += int(prov["index_stop"]) - int(prov["index_start"])
        st.wall_s += float(prov.get("wall_s", 0.0))
        st.hosts.add(str(prov.get("host")))
        st.threads.add(int(prov.get("threads") or 0))
        if prov.get("kernel_hash"):
            st.kernels.add(str(prov["kernel_hash"]))
        if prov.get("git_commit"):
            st.commits.add(str(prov["git_commit"]))
        a, b = prov.get("started"), prov.get("finished")
        st.first = a if st.first is None or (a and a < st.first) else st.first
        st.last = b if st.last is None or (b and b > st.last) else st.last
    return st


def analyze_one(sc: Scenario, settings: Any = None) -> tuple[Any | None, str | None]:
    """Fit the analysis GAMs of one scenario's finished chunks.

    Scenarios whose altitude is fixed (the horizontal attacks) get a dummy altitude
    axis, uniform on [-1, 1] and independent of the outcome, so that the package's
    three-way te fit applies; its penalty then makes the surface flat along it.

    Returns
    -------
    (ScenarioResult or None, str or None)
        The result, or None and the reason it could not be fitted.
    """
    from stoop.analysis import Settings
    from stoop.analysis.dataset import group_files, scan_dataset
    from stoop.analysis.dataset import load_scenario as load_rows
    from stoop.analysis.gam import single_threaded_blas
    from stoop.analysis.optima import analyze_scenario

    settings = Settings() if settings is None else settings
    root = sc.out / sc.partition
    try:
        ds = scan_dataset(root)
        files = [f for fs in group_files(ds, []).values() for f in fs]
        fixed_alt = sc.ranges.altitude[0] == sc.ranges.altitude[1]
        if fixed_alt:
            data = _rows_with_dummy_altitude(files, sc)
        else:
            data = load_rows({"scenario": sc.name}, files)
        with single_threaded_blas():
            res = analyze_scenario(data, settings)
        if fixed_alt:
            res.warnings.append(
                f"altitude fixed at {sc.ranges.altitude[0]} m: fitted with a dummy altitude "
                "axis (independent uniform on [-1, 1]); altitude curves are meaningless"
            )
        return res, None
    except DataError as exc:
        return None, str(exc)


def _rows_with_dummy_altitude(files: Sequence[Any], sc: Scenario) -> Any:
    """ScenarioData of a fixed-altitude scenario with a dummy altitude axis."""
    import pyarrow.parquet as pq

    from stoop.analysis.dataset import ScenarioData

    cols = {"N": [], "distance": [], "catch": [], "falcon_speed_at_min": [], "index": []}
    for f in files:
        t = pq.read_table(f.path, columns=list(cols))
        for k in cols:
            cols[k].append(t[k].to_numpy(zero_copy_only=False))
    a = {k: np.concatenate(v) for k, v in cols.items()}
    if not len(a["N"]):
        raise DataError(f"scenario {sc.name}: no rows")
    # deterministic in the engagement index, so a rerun gives the same fit
    rng = np.random.default_rng(12345)
    order = np.argsort(a["index"])
    dummy = np.empty(len(order))
    dummy[order] = rng.uniform(-1.0, 1.0, len(order))
    X = np.column_stack([a["N"], dummy, a["distance"]]).astype(float)
    ranges = [tuple(map(float, sc.ranges.N)), (-1.0, 1.0), tuple(map(float, sc.ranges.distance))]
    return ScenarioData(
        {"scenario": sc.name}, X, a["catch"].astype(bool), a["falcon_speed_at_min"].astype(float),
        ranges, "config (altitude: dummy axis)",
    )  # fmt: skip


# ----------------------------------------------------------------------------- report


def _f(x: float | None, fmt: str = ".3f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:{fmt}}"


def _pct(x: float | None, lo: float | None = None, hi: float | None = None) -> str:
    if x is None or not math.isfinite(x):
        return "—"
    s = f"{100 * x:.1f} %"
    if lo is not None and hi is not None:
        s += f" [{100 * lo:.1f}, {100 * hi:.1f}]"
    return s


def paper_range(text: str) -> tuple[float, float] | None:
    """``"1–6"`` -> (1, 6); ``"5.6"`` -> (5.6, 5.6); ``">105"`` -> (105, inf)."""
    t = text.replace("−", "-").strip()
    m = re.fullmatch(r">\s*([\d.]+)", t)
    if m:
        return float(m.group(1)), math.inf
    m = re.fullmatch(r"([\d.]+)\s*[–-]\s*([\d.]+)", t)
    if m:
        return float(m.group(1)), float(m.group(2))
    try:
        v = float(t)
    except ValueError:
        return None
    return v, v


def range_difference(value: float | None, text: str) -> str:
    """Ours minus the nearest end of the paper's range ("inside" when within it)."""
    r = paper_range(text)
    if r is None or value is None or not math.isfinite(value):
        return "—"
    lo, hi = r
    if lo <= value <= hi:
        return "inside"
    d = value - (lo if value < lo else hi)
    return f"{d:+.3g}"


def machine() -> str:
    """CPU model, core count and platform of this machine."""
    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.platform()}"


@dataclass
class Context:
    """Inputs of the report writer."""

    studies: tuple[str, ...]
    scale: int
    out: Path
    report_dir: Path
    command: str
    started: float
    overrides: Mapping[str, Any] = field(default_factory=dict)
    settings: Any = None
    convergence_dts: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
    convergence_catch_n: int = 0


def _envelope_section(ctx: Context, lines: list[str], pngs: list[Path]) -> None:
    from stoop.envelope import PAPER, UNITS, plot_envelope, summary
    from stoop.species import BUILTIN

    lines += ["## Flight envelope (Fig 3, Section K)", ""]
    lines += [
        "`stoop.envelope.summary` of the MODEL.md birds against the paper's numbers "
        "(`stoop.envelope.PAPER`); difference = ours minus the nearest end of the paper's "
        "range, relative.", "",
        "| bird | quantity | unit | paper | ours | difference |",
        "|---|---|---|---|---|---|",
    ]  # fmt: skip
    for bird in ("falcon", "starling"):
        s = summary(BUILTIN[bird])
        for k, v in s.items():
            p = PAPER[bird].get(k)
            if p is None:
                continue
            lo, hi = p
            ptxt = f"{lo:g}" if lo == hi else f"{lo:g}–{hi:g}"
            d = 0.0 if lo <= v <= hi else (v - (lo if v < lo else hi)) / (lo if v < lo else hi)
            dtxt = "inside" if d == 0 else f"{100 * d:+.1f} %"
            lines.append(f"| {bird} | {k} | {UNITS[k]} | {ptxt} | {v:.3g} | {dtxt} |")
    png = ctx.report_dir / "fig3-envelope.png"
    plot_envelope([BUILTIN["falcon"], BUILTIN["starling"]], png)
    pngs.append(png)
    lines += [
        "", f"![Fig 3]({png.name})", "",
        "Known causes (README, Validation): the spec's drag and power constants give a "
        "level top speed 8 % under the paper's and a dive terminal speed 2 % under it; the "
        "paper's minimum level speeds lie below the stall speeds that c_l,max = 1.6 "
        "implies, so they cannot be met. The load factor 2.5 'excluding gravity' is read as "
        "L/W = 3.5. The paper's roll acceleration (~400 and ~1200 rad/s²) is one value for "
        "'3–6 m/s'; ours grows as v² over that band (compare the 3 and 6 m/s rows). "
        "Nothing was tuned.", "",
    ]  # fmt: skip


def _convergence_section(ctx: Context, lines: list[str]) -> None:
    from stoop.converge import PAPER_TABLE5, convergence_table
    from stoop.model import Model, PreyMotion

    dts = ctx.convergence_dts
    lines += ["## Convergence of the integration (Table 5, Section L, Eq 100)", ""]
    lines += [
        "`stoop.converge.convergence_table`: stoop from 800 m altitude and 600 m distance, "
        "N = 2.8, seed 1, jinking prey; e_dt of dt against dt/10. 'whole' compares up to the "
        "earliest end of the runs, '1 s' only the first second (`horizon=1`).", "",
    ]  # fmt: skip
    model = Model(prey_motion=PreyMotion(motion="jinking"))
    t0 = time.perf_counter()
    whole = convergence_table(model, dts, catch_n=ctx.convergence_catch_n)
    first = convergence_table(model, dts, horizon=1.0)
    cost = time.perf_counter() - t0
    head = " | ".join(f"e({d:g})" for d in dts)
    lines += [f"| measure | source | {head} |", "|---|---|" + "---|" * len(dts)]
    for m, paper in PAPER_TABLE5.items():
        pv = dict(zip((1e-1, 1e-2, 1e-3, 1e-4, 1e-5), paper, strict=True))
        lines.append(f"| {m} | paper | " + " | ".join(_f(pv.get(d), ".3g") for d in dts) + " |")
        for name, tab in (("ours, whole stoop", whole), ("ours, first 1 s", first)):
            if m in tab:
                lines.append(
                    f"| | {name} | " + " | ".join(_f(tab[m].get(d), ".3g") for d in dts) + " |"
                )
        if m not in whole:
            lines.append("| | ours | not run (a batch statistic: `stoop converge --catch-n`; "
                         "too costly at dt = 1e-6 here) |" + " |" * (len(dts) - 1))
    lines += [
        "", f"(Computed in {cost:.0f} s.) The paper's column falls about tenfold per decade "
        "to dt = 1e-4. Ours does so over the first second; over the whole stoop a jinking "
        "path does not converge, because a jink that asks for a roll of nearly ±π is resolved "
        "by the sign of the roll error, which an O(dt) difference flips, after which the two "
        "paths separate (README, Validation).", "",
    ]  # fmt: skip
    d = whole["distance predator to prey (m)"]
    if 1e-4 in d and 1e-5 in d:
        rise = d[1e-5] > d[1e-4]
        lines += [
            f"The paper's rise from e(1e-4) to e(1e-5) (it blames floating-point error) is "
            f"{'also' if rise else 'not'} seen in our whole-stoop distance row "
            f"({d[1e-4]:.3g} -> {d[1e-5]:.3g} m).", "",
        ]  # fmt: skip


def _status_table(statuses: Sequence[ScenarioStatus], lines: list[str]) -> None:
    lines += [
        "| scenario | n reached / planned | chunks | compute wall (s) | first chunk started "
        "| last chunk finished |", "|---|---|---|---|---|---|",
    ]  # fmt: skip
    for st in statuses:
        lines.append(
            f"| {st.stem} | {st.rows:,} / {st.n_target:,} | {st.chunks}/{st.n_chunks} | "
            f"{st.wall_s:,.0f} | {st.first or '—'} | {st.last or '—'} |"
        )


def _opt_row(stem: str, r: Any, sc: Scenario) -> str:
    o = r.optimum
    v = (
        f"{o.intercept_speed:.1f} [{o.intercept_speed_lo:.1f}, {o.intercept_speed_hi:.1f}]"
        if o.intercept_speed is not None
        else "—"
    )
    a_lo, a_hi = sc.ranges.altitude
    alt = f"{o.altitude:.0f}" if a_hi > a_lo else f"{a_lo:g} (fixed)"
    return (
        f"| {stem} | {r.n_rows:,} | {r.n_catch / r.n_rows:.1%} | {o.N:.2f} | "
        f"{alt} | {o.distance:.0f} | {_pct(o.p, o.p_lo, o.p_hi)} | "
        f"{_raw_text(sc, r)} | {v} |"
    )


def _warning_lines(res: Mapping[str, Any], stems: Iterable[str]) -> list[str]:
    out = [f"- {s}: {w}" for s in stems if s in res for w in res[s].warnings]
    return ["", *out] if out else []


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float, float]:
    """Fraction k/n with its Wilson 95 % score interval."""
    if n == 0:
        return math.nan, math.nan, math.nan
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, max(0.0, c - h), min(1.0, c + h)


def raw_near(sc: Scenario, r: Any, frac: float = 0.1) -> tuple[int, int]:
    """Rows and catches within ±frac of each sampled axis range of r's optimum.

    A model-free check of the GAM's maximum (axes with a fixed value are not cut).
    """
    import pyarrow.dataset as pads

    root = sc.out / sc.partition
    t = pads.dataset(root, format="parquet").to_table(
        columns=["N", "altitude", "distance", "catch"]
    )
    keep = np.ones(t.num_rows, dtype=bool)
    o = r.optimum
    for axis, x in (("N", o.N), ("altitude", o.altitude), ("distance", o.distance)):
        lo, hi = getattr(sc.ranges, axis)
        if hi > lo:
            v = t[axis].to_numpy()
            keep &= np.abs(v - x) <= frac * (hi - lo)
    c = t["catch"].to_numpy(zero_copy_only=False)
    return int(keep.sum()), int(c[keep].sum())


def _raw_text(sc: Scenario, r: Any) -> str:
    n, k = raw_near(sc, r)
    p, lo, hi = wilson(k, n)
    return f"{k}/{n} = {_pct(p, lo, hi)}" if n else "no rows"


def _missing_row(stem: str, why: Mapping[str, str]) -> str:
    return f"| {stem} | not analysed: {why.get(stem, 'not run')} | | | | | | | |"


def _on_edge(r: Any, axis: int, frac: float = 0.03) -> bool:
    from stoop.analysis.optima import edge_side

    x = (r.optimum.N, r.optimum.altitude, r.optimum.distance)[axis]
    return edge_side(x, *r.fit["ranges"][axis], frac=frac) is not None


def _table1_section(res: Mapping[str, Any], why: Mapping[str, str], ctx: Context,
                    lines: list[str], pngs: list[Path],
                    scen: Mapping[str, Scenario]) -> None:  # fmt: skip
    from stoop.analysis import plots
    from stoop.analysis.optima import PAPER_TABLE1

    lines += ["## Table 1: attack strategies with maximum catch success (Figs 4, 5)", ""]
    lines += [
        "Global optimum of the binomial te(N, altitude, distance) GAM "
        "(`stoop.analysis.optima.analyze_scenario`), 95 % intervals from the Bayesian "
        "posterior; intercept speed from the Gaussian te-GAM of the catches' speed at "
        "closest approach. 'difference' is ours minus the nearest end of the paper's range.",
        "",
        "| prey | n | quantity | paper | ours [95 %] | difference |",
        "|---|---|---|---|---|---|",
    ]  # fmt: skip
    notes = []
    for stem in BASELINES:
        prey = stem.split("-", 1)[1]
        paper = PAPER_TABLE1[prey]
        r = res.get(stem)
        if r is None:
            lines.append(f"| {prey} | — | not analysed: {why.get(stem, 'not run')} | | | |")
            continue
        o = r.optimum
        sp = (
            f"{o.intercept_speed:.1f} [{o.intercept_speed_lo:.1f}, {o.intercept_speed_hi:.1f}]"
            if o.intercept_speed is not None
            else "—"
        )
        rows = [
            ("N*", paper["N"], f"{o.N:.2f}", range_difference(o.N, paper["N"])),
            ("altitude* (m)", paper["altitude"], f"{o.altitude:.0f}",
             range_difference(o.altitude, paper["altitude"])),
            ("distance* (m)", paper["distance"], f"{o.distance:.0f}",
             range_difference(o.distance, paper["distance"])),
            ("intercept speed (m/s)", paper["speed"], sp,
             range_difference(o.intercept_speed, paper["speed"])),
            ("max P(catch)", "—", _pct(o.p, o.p_lo, o.p_hi), ""),
            ("raw catch rate ±10 % around the optimum", "—", _raw_text(scen[stem], r), ""),
        ]  # fmt: skip
        for i, (q, p, ours, d) in enumerate(rows):
            lead = f"| {prey} | {r.n_rows:,} " if i == 0 else "| | "
            lines.append(f"{lead}| {q} | {p} | {ours} | {d} |")
        if _on_edge(r, 1):
            notes.append(
                f"{prey}: the optimum altitude {o.altitude:.0f} m sits on the edge of the "
                f"sampled range {r.fit['ranges'][1]}: the true optimum may lie outside it"
                + (" (the paper's jinking optimum, 1500 m, is also the top of its range)."
                   if prey == "jinking" else ".")
            )
        if _on_edge(r, 2):
            notes.append(f"{prey}: the optimum distance {o.distance:.0f} m is on the edge of "
                         f"the sampled range {r.fit['ranges'][2]}.")  # fmt: skip
        for w in r.warnings:
            notes.append(f"{prey}: {w}")
        for name, fn in (("fig4", plots.fig4), ("fig5", plots.fig5)):
            if name == "fig5" and r.fig5 is None:
                continue
            png = ctx.report_dir / f"{name}-{prey}.png"
            fn(r, png)
            pngs.append(png)
    lines += [""] + [f"- {n}" for n in notes] + [""]
    for prey in ("straight", "smooth", "jinking"):
        for name in ("fig4", "fig5"):
            if (ctx.report_dir / f"{name}-{prey}.png") in pngs:
                lines.append(f"![{name} {prey}]({name}-{prey}.png)")
    lines.append("")


def _curve_at(r: Any, axis: str, x: float) -> tuple[float, float, float]:
    c = r.fig6[axis]
    i = int(np.argmin(np.abs(np.asarray(c["x"]) - x)))
    return float(c["p"][i]), float(c["p_lo"][i]), float(c["p_hi"][i])


def _fig6_section(res: Mapping[str, Any], why: Mapping[str, str], ctx: Context,
                  lines: list[str], pngs: list[Path],
                  scen: Mapping[str, Scenario]) -> None:  # fmt: skip
    lines += ["## Fig 6: robustness to response delay τ, visual error ξ, control error χ", ""]
    lines += [
        "Jinking prey. Each scenario is the baseline with one parameter changed "
        "(docs/sweep.md; the paper prints neither its ξ and χ values nor the formula for "
        "χ, so those are MODEL §4.5 reconstructions). Global optimum per scenario:", "",
        "| scenario | n | catch rate | N* | altitude* (m) | distance* (m) | max P [95 %] "
        "| raw ±10 % box | intercept speed (m/s) |", "|---|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    base = res.get("baseline-jinking")
    for stem in ("baseline-jinking", *FIG6):
        r = res.get(stem)
        lines.append(_opt_row(stem, r, scen[stem]) if r is not None else _missing_row(stem, why))
    lines += _warning_lines(res, ("baseline-jinking", *FIG6))
    lines += ["", "The paper's claims (Results and Fig 6 caption) and what our fits say:", "",
              "| paper | ours | agrees? |", "|---|---|---|"]  # fmt: skip

    def get(stem: str) -> Any:
        return res.get(stem) if stem != "base" else base

    def trend(param: str, quantity: str, want: str) -> tuple[str, str]:
        stems = ["base"] + [s for s, (p, _) in FIG6_PARAM.items() if p == param]
        pts = sorted(
            (FIG6_PARAM[s][1] if s != "base" else BASE_PARAM[param], get(s))
            for s in stems
            if get(s) is not None
        )
        if len(pts) < 2:
            return "too few scenarios analysed", "—"
        vals = [getattr(r.optimum, quantity) for _, r in pts]
        txt = ", ".join(f"{param}={v:g}: {x:.3g}" for (v, _), x in zip(pts, vals, strict=True))
        axis = {"N": 0, "altitude": 1, "distance": 2}.get(quantity)
        if axis is not None and all(_on_edge(r, axis) for _, r in pts):
            return txt + " (all on the edge of the sampled range)", "cannot tell"
        d = np.diff(vals)
        if want == "down":
            ok = bool(np.all(d <= 1e-9))
        elif want == "flat":
            spread = max(vals) - min(vals)
            ok = spread <= 0.15 * max(abs(v) for v in vals)
            txt += f" (spread {spread:.2g})"
        else:
            ok = bool(np.all(d >= -1e-9))
        return txt, "yes" if ok else "no"

    claims = [
        ("catch success declines as τ increases", "tau", "p", "down"),
        ("optimal N is lower for larger τ", "tau", "N", "down"),
        ("optimal N is lower for larger visual error ξ", "xi", "N", "down"),
        ("optimal N is robust to the control error χ", "chi", "N", "flat"),
        ("catch success declines as ξ increases", "xi", "p", "down"),
        ("catch success declines as χ increases", "chi", "p", "down"),
        ("optimal altitude is lower for larger ξ", "xi", "altitude", "down"),
        ("optimal altitude is lower for larger χ", "chi", "altitude", "down"),
        ("a high-altitude stoop is best for every τ tested", "tau", "altitude", "high"),
    ]
    for text, param, q, want in claims:
        if want == "high":
            stems = [s for s, (p, _) in FIG6_PARAM.items() if p == param]
            rs = [(s, res[s]) for s in stems if s in res]
            if not rs:
                lines.append(f"| {text} | not analysed | — |")
                continue
            alts = ", ".join(f"{s}: {r.optimum.altitude:.0f} m" for s, r in rs)
            ok = all(r.optimum.altitude >= 0.5 * r.fit["ranges"][1][1] for _, r in rs)
            lines.append(f"| {text} | {alts} | {'yes' if ok else 'no'} |")
            continue
        t, ok = trend(param, q, want)
        lines.append(f"| {text} | {q}*: {t} | {ok} |")
    r0 = res.get("robust-tau-0.0001")
    if r0 is not None:
        c = r0.fig6["altitude"]
        low = np.asarray(c["x"]) < 200
        p = float(np.max(np.asarray(c["p"])[low])) if low.any() else math.nan
        lines.append(
            f"| τ = 0.1 ms: 100 % catch success even from < 200 m | max P below 200 m: "
            f"{_pct(p)} | {'yes' if p >= 0.95 else 'no'} |"
        )
    lines += ["", "A trend is 'yes' when the fitted optimum moves monotonically the way "
              "the paper says over the values run (the intervals of the maximum P are in "
              "the table above; N* and altitude* have no interval, and at small n they are "
              "noisy)."]  # fmt: skip
    png = _fig6_plot(res, ctx.report_dir / "fig6-robustness.png")
    if png is not None:
        pngs.append(png)
        lines += ["", f"![Fig 6]({png.name})"]
    lines.append("")


def _fig6_plot(res: Mapping[str, Any], path: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("a", "N", ("robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1",
                    "robust-tau-0.15")),
        ("b", "N", ("robust-xi-0.014", "robust-xi-0.021", "robust-chi-0.001",
                    "robust-chi-0.01")),
        ("c", "altitude", ("robust-xi-0.014", "robust-xi-0.021")),
        ("d", "altitude", ("robust-chi-0.001", "robust-chi-0.01")),
        ("e", "altitude", ("robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1",
                           "robust-tau-0.15")),
    ]  # fmt: skip
    if not any(s in res for s in ("baseline-jinking", *FIG6)):
        return None
    fig, axs = plt.subplots(1, 5, figsize=(17, 3.4), constrained_layout=True)
    for ax, (tag, axis, stems) in zip(axs, panels, strict=True):
        for stem in ("baseline-jinking", *stems):
            r = res.get(stem)
            if r is None:
                continue
            c = r.fig6[axis]
            lab = "baseline" if stem == "baseline-jinking" else stem.replace("robust-", "")
            (ln,) = ax.plot(c["x"], c["p"], lw=1.5, label=f"{lab} (n={r.n_rows})")
            ax.fill_between(c["x"], c["p_lo"], c["p_hi"], color=ln.get_color(), alpha=0.15)
        ax.set_xlabel("N" if axis == "N" else "initial altitude (m)")
        ax.set_title(f"({tag})", fontsize=9)
        ax.set_ylim(0, 1)
        ax.legend(fontsize=6)
    axs[0].set_ylabel("max P(catch)")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _mechanisms_section(res: Mapping[str, Any], why: Mapping[str, str],
                        lines: list[str], scen: Mapping[str, Scenario]) -> None:  # fmt: skip
    lines += ["## Mechanisms (Results, 'What mechanisms underlie the increased catch success')",
              ""]  # fmt: skip
    base = res.get("baseline-jinking")
    hor = res.get("mech-horizontal-112")
    rows: list[tuple[str, str, str, str, str]] = []

    def p_of(r: Any) -> tuple[float, float, float] | None:
        return None if r is None else (r.optimum.p, r.optimum.p_lo, r.optimum.p_hi)

    def add(what: str, paper: float, ours: tuple[float, float, float] | None, note: str,
            ) -> None:  # fmt: skip
        if ours is None:
            rows.append((what, _pct(paper), "—", "—", note))
            return
        p, lo, hi = ours
        inside = "" if lo is None or not (lo <= paper <= hi) else " (paper inside our interval)"
        d = f"{100 * (p - paper):+.1f} pts{inside}"
        rows.append((what, _pct(paper), _pct(p, lo, hi), d, note))

    add("horizontal attack from 112 m/s: max P", PAPER_MECH["horizontal"], p_of(hor),
        "mech-horizontal-112 global optimum over (N, distance)" if hor is not None
        else why.get("mech-horizontal-112", "not run"))  # fmt: skip
    same = None
    note = "needs mech-horizontal-112 and baseline-jinking with a speed model"
    if hor is not None and base is not None and base.fig5 is not None:
        v = hor.optimum.intercept_speed
        f5 = base.fig5
        if v is not None:
            band = float(f5["speed"][1] - f5["speed"][0]) if len(f5["speed"]) > 1 else 5.0
            j = int(np.argmin(np.abs(np.asarray(f5["speed"]) - v)))
            col = np.asarray(f5["p_max"])[:, j]
            if np.isfinite(col).any():
                same = (float(np.nanmax(col)), None, None)
                note = (
                    f"baseline-jinking: best fitted P over attacks (N, altitude, distance) whose "
                    f"fitted intercept speed lies in the {band:g} m/s band at "
                    f"{f5['speed'][j]:.1f} m/s, the band of the horizontal optimum's fitted "
                    f"intercept speed {v:.1f} m/s (Fig 5 map; no interval)"
                )
    add("steep dive intercepting at the same speed: max P", PAPER_MECH["steep_same_speed"],
        same, note)  # fmt: skip
    add("roll acceleration capped (30 m/s value): max P", PAPER_MECH["cap_roll"],
        p_of(res.get("mech-cap-roll")), "mech-cap-roll global optimum"
        if "mech-cap-roll" in res else why.get("mech-cap-roll", "not run"))  # fmt: skip
    add("load factor capped (30 m/s value): max P", PAPER_MECH["cap_load"],
        p_of(res.get("mech-cap-load")), "mech-cap-load global optimum"
        if "mech-cap-load" in res else why.get("mech-cap-load", "not run"))  # fmt: skip
    add("both capped, high speed (stoop): max P", PAPER_MECH["cap_both_fast"],
        p_of(res.get("mech-cap-both")), "mech-cap-both global optimum"
        if "mech-cap-both" in res else why.get("mech-cap-both", "not run"))  # fmt: skip
    add("both capped, high speed, levelled off (112 m/s horizontal): max P",
        PAPER_MECH["cap_both_fast"], p_of(res.get("mech-horizontal-112-cap-both")),
        "mech-horizontal-112-cap-both global optimum over (N, distance)"
        if "mech-horizontal-112-cap-both" in res
        else why.get("mech-horizontal-112-cap-both", "not run"))  # fmt: skip
    level = None
    if base is not None:
        level = _curve_at(base, "altitude", 0.0)
    add("sustained level flight: max P", PAPER_MECH["level_flight"], level,
        "baseline-jinking (uncapped), max over N and distance of the fitted P at altitude "
        "0 (starting level with the prey at 16 m/s; Fig 6 altitude curve)")  # fmt: skip
    if base is not None:
        rows.append(("reference: baseline-jinking global max P", "—",
                     _pct(base.optimum.p, base.optimum.p_lo, base.optimum.p_hi), "—",
                     f"N* {base.optimum.N:.2f}, altitude* {base.optimum.altitude:.0f} m"))
    lines += ["| comparison | paper | ours [95 %] | ours − paper | our definition |",
              "|---|---|---|---|---|"]  # fmt: skip
    lines += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows]
    lines += ["", "n and catch rate of each mechanism scenario:", "",
              "| scenario | n | catch rate | N* | altitude* (m) | distance* (m) | max P [95 %] "
              "| raw ±10 % box | intercept speed (m/s) |",
              "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for stem in MECHANISMS:
        r = res.get(stem)
        lines.append(_opt_row(stem, r, scen[stem]) if r is not None else _missing_row(stem, why))
    lines += _warning_lines(res, MECHANISMS)
    lines += [
        "", "The paper's comparisons read: (1) the horizontal 112 m/s attack loses ~3 points "
        "against a steep dive at the same intercept speed, so the steep angle is not what "
        "matters; (2) capping the falcon's roll acceleration or load factor at its 30 m/s "
        "level-flight value costs catch success; (3) a fast falcon with both capped still "
        "beats sustained level flight. Directions in our data: " + _mech_directions(res, same),
        "",
    ]  # fmt: skip


def _mech_directions(res: Mapping[str, Any], same: tuple[float, float, float] | None) -> str:
    out = []
    base, hor = res.get("baseline-jinking"), res.get("mech-horizontal-112")
    if hor is not None and same is not None:
        d = hor.optimum.p - same[0]
        out.append(f"horizontal − steep at the same speed = {100 * d:+.1f} points "
                   f"(paper −3)")  # fmt: skip
    if base is not None:
        for stem, lab in (("mech-cap-roll", "roll cap"), ("mech-cap-load", "load cap"),
                          ("mech-cap-both", "both caps")):  # fmt: skip
            r = res.get(stem)
            if r is not None:
                lower = r.optimum.p_hi < base.optimum.p_lo
                out.append(
                    f"{lab} − baseline = {100 * (r.optimum.p - base.optimum.p):+.1f} points"
                    + (" (intervals disjoint)" if lower else " (intervals overlap)")
                )
        r = res.get("mech-cap-both")
        if r is not None:
            lv = _curve_at(base, "altitude", 0.0)
            out.append(f"both caps (stoop) − level flight = {100 * (r.optimum.p - lv[0]):+.1f} "
                       "points (paper +5)")  # fmt: skip
    return "; ".join(out) + "." if out else "not available (scenarios missing)."


def write_report(ctx: Context) -> tuple[Path, list[Path]]:
    """Analyse whatever the results directory holds and write REPORT.md plus PNGs.

    Returns
    -------
    (Path, list of Path)
        REPORT.md and the PNGs written.
    """
    ctx.report_dir.mkdir(parents=True, exist_ok=True)
    lines: list[str] = ["# Reproduction of Mills et al. 2018 (`stoop reproduce`)", ""]
    pngs: list[Path] = []
    stems = [s for st in ctx.studies for s in STUDY_SCENARIOS[st]]
    stems = list(dict.fromkeys(stems))
    scen = {s: resolve(s, ctx.scale, ctx.out, ctx.overrides) for s in stems}
    statuses = [scenario_status(scen[s], s) for s in stems]
    import stoop
    from stoop.kernel import kernel_hash

    hosts = sorted({h for st in statuses for h in st.hosts})
    commits = sorted({c for st in statuses for c in st.commits})
    kernels = sorted({k for st in statuses for k in st.kernels})
    total_wall = sum(st.wall_s for st in statuses)
    lines += [
        f"- command: `{ctx.command}`",
        f"- studies: {', '.join(ctx.studies)}; scale {ctx.scale:,} engagements per baseline "
        f"scenario, {n_for('robust-tau-0.1', ctx.scale):,} per robustness / mechanism "
        f"scenario (x{SECONDARY_FRACTION}); chunks of `chunk_for(n)` engagements",
        f"- results directory: `{ctx.out}` (not committed)",
        f"- machine: {machine()}; hosts in the chunk provenance: {', '.join(hosts) or '—'}",
        f"- stoop {stoop.__version__}; kernel hash of the chunks {', '.join(kernels) or '—'} "
        f"(of this checkout: {kernel_hash()}); git commits of the chunks "
        f"{', '.join(commits) or '—'}",
        f"- compute wall time summed over all chunks: {total_wall:,.0f} s "
        f"({total_wall / 3600:.2f} h); this invocation: @SESSION_WALL@ s "
        "(including the analysis and this report)",
    ]  # fmt: skip
    if ctx.overrides:
        lines.append(f"- config overrides (test hook): `{dict(ctx.overrides)}`")
    lines.append("")
    if statuses:
        lines += ["### Engagements per scenario", ""]
        _status_table(statuses, lines)
        lines += ["", "Where a scenario has fewer rows than planned the run was stopped; its "
                  "finished chunks are an index prefix, i.e. a uniform sample of its strategy "
                  "box, and the fits below use them as they are.", ""]  # fmt: skip
    res: dict[str, Any] = {}
    why: dict[str, str] = {}
    for s, st in zip(stems, statuses, strict=True):
        if st.chunks == 0:
            why[s] = "no finished chunk"
            continue
        r, err = analyze_one(scen[s], ctx.settings)
        if r is None:
            why[s] = err or "?"
        else:
            res[s] = r
    for st in ctx.studies:
        if st == "envelope":
            _envelope_section(ctx, lines, pngs)
        elif st == "convergence":
            _convergence_section(ctx, lines)
        elif st == "table1":
            _table1_section(res, why, ctx, lines, pngs, scen)
        elif st == "fig6":
            _fig6_section(res, why, ctx, lines, pngs, scen)
        elif st == "mechanisms":
            _mechanisms_section(res, why, lines, scen)
    path = ctx.report_dir / "REPORT.md"
    wall = time.perf_counter() - ctx.started
    text = "\n".join(lines).replace("@SESSION_WALL@", f"{wall:,.0f}", 1)
    path.write_text(text + "\n", encoding="utf-8")
    return path, pngs


__all__ = [
    "STUDIES",
    "Context",
    "chunk_for",
    "n_for",
    "parse_only",
    "resolve",
    "run_studies",
    "write_report",
]

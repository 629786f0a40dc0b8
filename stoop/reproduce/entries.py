"""One scenario's entry of report.json: what ran (rows, kernel, step, compute, command) and
what its fit says (optimum, near-optimal region, raw support, resolution, warnings).

Everything REPORT.md prints about a scenario is read back from this entry, never from the
fit objects (`stoop.reproduce.report`).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from stoop.config import Scenario
from stoop.fingerprint import kernel_id
from stoop.reproduce.data import ScenarioStatus, raw_near
from stoop.reproduce.plan import config_stem, fast_or_fixed, is_reference, sweep_command
from stoop.stats import wilson


def json_safe(x: Any) -> Any:
    """JSON-safe: numpy to Python, tuples to lists, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple | set):
        return [json_safe(v) for v in (sorted(x, key=str) if isinstance(x, set) else x)]
    if isinstance(x, np.ndarray):
        return json_safe(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def step_entry(sc: Scenario, st: ScenarioStatus, fast: bool) -> dict:
    """The step the rows were run with (the directory's record; the plan's when empty)."""
    it = dict(st.integration) if st.integration else None
    source = "directory"
    if it is None:
        source = "plan"
        m = sc.model.integration
        it = {"dt": m.dt, "dt_far": m.dt_far, "switch_distance": m.switch_distance}
    dt, dt_far = float(it["dt"]), it.get("dt_far")
    adaptive = dt_far is not None and float(dt_far) != dt
    out: dict = {"kind": "range-adaptive" if adaptive else "fixed", "dt": dt,
                 "dt_far": float(dt_far) if adaptive else None,
                 "switch_distance": float(it["switch_distance"]) if adaptive else None,
                 "source": source, "why_fixed": None}
    if fast and not adaptive:
        out["why_fixed"] = ("the reference path (paired check): fixed step by design"
                            if is_reference(sc.name) else fast_or_fixed(sc)[1])
    return out


def compute_entry(st: ScenarioStatus) -> dict:
    """Wall, kernel and core time of the chunks (core-hours: Σ wall × threads)."""
    cores = os.cpu_count() or 1
    core_s = st.core_s + st.wall_s_threads_unrecorded * cores
    return {
        "wall_s": st.wall_s, "kernel_s": st.kernel_s, "core_hours": core_s / 3600.0,
        "core_hours_rule": (
            "sum over chunks of the chunk's wall_s x its recorded threads; a chunk that "
            f"records none (numba's default: every core) counts as {cores} threads, this "
            "machine's core count"),
        "wall_s_threads_unrecorded": st.wall_s_threads_unrecorded,
        "threads": sorted(st.threads), "hosts": sorted(st.hosts),
        "first_chunk_started": st.first, "last_chunk_finished": st.last,
        "git_commits": sorted(st.commits),
    }


def _region_speed(r: Any) -> dict | None:
    """The fitted intercept speeds of the near-optimal strategies, from the Fig 5 map.

    A speed band is near-optimal when its best fitted P (over N, altitude, distance)
    reaches the region's threshold; the extent runs from the lowest such band's lower
    edge to the highest one's upper edge, its span a fraction of the observed catch speeds.
    """
    f5, reg = r.fig5, r.optimum.region
    if f5 is None or reg is None or len(f5["speed"]) < 2:
        return None
    best = np.nanmax(np.where(np.isnan(f5["p_max"]), -np.inf, f5["p_max"]), axis=0)
    on = np.flatnonzero(best >= reg.threshold)
    if not len(on):
        return None
    band = float(f5["speed"][1] - f5["speed"][0])
    vmin, vmax = f5["observed_speed"]
    # the bands only hold grid points whose fitted speed is within the observed ones
    lo = max(float(f5["speed"][on[0]] - band / 2), vmin)
    hi = min(float(f5["speed"][on[-1]] + band / 2), vmax)
    return {"lo": lo, "hi": hi, "span": (hi - lo) / max(vmax - vmin, 1e-12), "band": band,
            "observed": [vmin, vmax]}


def fit_entry(sc: Scenario, r: Any) -> dict:
    """The optimum, its region and support, and the resolution of a fitted scenario."""
    o = r.optimum
    a_lo, a_hi = sc.ranges.altitude
    fixed_alt = not a_hi > a_lo
    n_near, k_near = raw_near(sc, r)
    region = None
    if o.region is not None:
        region = o.region.as_dict()
        region["spans"] = dict(zip(o.region.names, o.region.spans, strict=True))
        region["intercept_speed"] = _region_speed(r)
        if fixed_alt:
            region["altitude"] = [a_lo, a_lo]
            region["spans"]["altitude"] = 0.0
            region["ridge_axes"] = [a for a in region["ridge_axes"] if a != "altitude"]
    return {
        "catch_rate": list(wilson(r.n_catch, r.n_rows)),
        "n_catch": r.n_catch,
        "optimum": {
            "N": o.N, "altitude": a_lo if fixed_alt else o.altitude, "altitude_fixed": fixed_alt,
            "distance": o.distance, "p": o.p, "p_lo": o.p_lo, "p_hi": o.p_hi,
            "intercept_speed": o.intercept_speed, "intercept_speed_lo": o.intercept_speed_lo,
            "intercept_speed_hi": o.intercept_speed_hi,
        },
        "region": region,
        "support": None if o.support is None else o.support.as_dict(),
        "raw_near": {"rule": "rows within ±10 % of each sampled axis range of the optimum",
                     "rows": n_near, "catches": k_near,
                     "rate": list(wilson(k_near, n_near))},
        "resolution": r.resolution,
        "paper_table1": r.table1,
        "edges": {ax: _edge(v, lim) for ax, v, lim in (
            ("N", o.N, r.fit["ranges"][0]), ("altitude", o.altitude, r.fit["ranges"][1]),
            ("distance", o.distance, r.fit["ranges"][2]))},
        "fit": {k: r.fit[k] for k in ("bins", "n_splines", "edf", "ranges", "N_scale")},
        "warnings": list(r.warnings),
    }


def _edge(x: float, lim: Any) -> str | None:
    from stoop.analysis.optima import edge_side

    return edge_side(x, float(lim[0]), float(lim[1]))


def scenario_entry(stem: str, sc: Scenario, st: ScenarioStatus, fast: bool,
                   studies: list[str], r: Any | None, why: str | None) -> dict:
    """The report.json entry of scenario `stem` (`r`: its fit, or None and `why` not)."""
    kernels = sorted(st.kernel_names) or [sc.kernel]
    entry: dict = {
        "name": stem,
        "config": f"configs/{config_stem(stem)}.toml",
        "studies": studies,
        "role": "reference" if is_reference(stem) else "sweep",
        "planned_rows": sc.n,
        "rows": st.rows,
        "chunks": st.chunks,
        "n_chunks": st.n_chunks,
        "seed": sc.seed,
        "config_hash": sc.config_hash(),
        "kernel": {"name": kernels[0] if len(kernels) == 1 else kernels,
                   "identity": sorted(st.kernels),
                   "checkout": kernel_id(kernels[0] if len(kernels) == 1 else sc.kernel)},
        "step": step_entry(sc, st, fast),
        "command": sweep_command(stem, sc),
        "compute": compute_entry(st),
        "status": "analysed" if r is not None else "not analysed",
        "why": why,
        "directory_error": st.error,
    }
    if r is not None:
        entry["rows_analysed"] = r.n_rows
        entry.update(fit_entry(sc, r))
    return json_safe(entry)

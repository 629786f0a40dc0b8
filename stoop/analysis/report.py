"""Render an analysis: rich tables for people, a JSON document for scripts."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from stoop.analysis import AnalysisRun
from stoop.analysis.optima import ScenarioResult

JSON_VERSION = 1


def _clean(x: Any) -> Any:
    """JSON-safe: numpy to Python, NaN/inf to None."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def label_text(labels: dict[str, str]) -> str:
    """``k=v, k=v`` or ``(all rows)``."""
    return ", ".join(f"{k}={v}" for k, v in labels.items()) or "(all rows)"


def scenario_document(r: ScenarioResult) -> dict:
    """The JSON record of one scenario (keys documented in docs/analysis.md)."""
    o = r.optimum
    doc = {
        "labels": r.labels,
        "n_rows": r.n_rows,
        "n_catch": r.n_catch,
        "optimum": {
            "N": o.N,
            "altitude": o.altitude,
            "distance": o.distance,
            "p": o.p,
            "p_lo": o.p_lo,
            "p_hi": o.p_hi,
            "intercept_speed": o.intercept_speed,
            "intercept_speed_lo": o.intercept_speed_lo,
            "intercept_speed_hi": o.intercept_speed_hi,
            "near_intercept_speed": {"mean": o.near_speed_mean, "n": o.near_speed_n},
            "support": None if o.support is None else o.support.as_dict(),
            "region": None if o.region is None else o.region.as_dict(),
        },
        "paper_table1": r.table1,
        "fit": r.fit,
        "speed_fit": r.speed_fit,
        "fig4_local_optima": [
            {
                "N": f["N"],
                "altitude": f["local_optimum"][0],
                "distance": f["local_optimum"][1],
                "p": f["local_optimum"][2],
                "support": f["support"].as_dict(),
                "region": f["region"].as_dict(),
            }
            for f in r.fig4
        ],
        "curves": {
            axis: [
                {axis: x, "p": p, "p_lo": lo, "p_hi": hi, "supported": ok,
                 "checkable": chk}
                for x, p, lo, hi, ok, chk in zip(
                    c["x"], c["p"], c["p_lo"], c["p_hi"], c["supported"], c["checkable"],
                    strict=True,
                )
            ]
            for axis, c in r.fig6.items()
        },
        "conditional_optima": None,
        "completeness": r.completeness,
        "resolution": r.resolution,
        "warnings": r.warnings,
    }
    if r.fig5 is not None:
        f5 = r.fig5
        doc["conditional_optima"] = {
            "speed_band_width": float(f5["speed"][1] - f5["speed"][0])
            if len(f5["speed"]) > 1
            else None,
            "observed_speed": list(f5["observed_speed"]),
            "best_N_by_speed": [
                {"speed": s, "N": n, "at": list(at), "N_region": reg,
                 "support": None if sup is None else sup.as_dict()}
                for s, n, at, sup, reg in zip(f5["speed"], f5["best_N_by_speed"], f5["best_at"],
                                              f5["support"], f5["N_region"], strict=True)
            ],
            "best_speed_by_N": [
                {"N": n, "speed": s} for n, s in zip(f5["N"], f5["best_speed_by_N"], strict=True)
            ],
            "optimum": {"N": f5["optimum"][0], "speed": f5["optimum"][1]},
        }
    return _clean(doc)


def run_document(run: AnalysisRun) -> dict:
    """The whole ``--json`` document."""
    return _clean(
        {
            "format": "stoop.analysis",
            "version": JSON_VERSION,
            "root": str(run.root),
            "by": run.by,
            "settings": asdict(run.settings),
            "warnings": run.warnings,
            "notes": run.notes,
            "scenarios": [scenario_document(r) for r in run.scenarios],
        }
    )


def _ci(v: float | None, lo: float | None, hi: float | None, fmt: str) -> str:
    if v is None:
        return "—"
    return f"{v:{fmt}}  [{lo:{fmt}}, {hi:{fmt}}]" if lo is not None else f"{v:{fmt}}"


def _every(n: int, want: int) -> range:
    return range(0, n, max(1, n // want))


REGION_FMT = (".2f", ".0f", ".0f")


def _status(r: ScenarioResult) -> str:
    """The title's notes: an unfinished sweep, an optimum the fit did not resolve."""
    comp, status = r.completeness, ""
    if comp is not None and not comp["complete"]:
        status = (f"  ·  [bold yellow]INCOMPLETE[/]: {comp['rows_finished']:,} of "
                  f"{comp['rows_planned']:,} planned, {comp['chunks_missing']} chunks "
                  "missing")
    res = r.resolution
    if res and not res.get("resolved", True):
        why = "; ".join(res.get("reasons", []))
        status += f"  ·  [bold yellow]NOT RESOLVED[/] ({why}): read max P, not the location"
    return status


def _paper_cell(t1: dict, key: str) -> str:
    return str(t1.get(key, ""))


def _in_region_text(t1: dict) -> str:
    if t1.get("in_region") is None:
        return ""
    where = "inside" if t1["in_region"] else "outside"
    note = f", {t1['note']}" if t1.get("note") else ""
    best = "" if t1.get("p_fit_max") is None else f" (fitted P there ≤ {t1['p_fit_max']:.3f})"
    return f"{where} the region{note}{best}"


def _global_table(run: AnalysisRun, r: ScenarioResult) -> Table:
    o, t1 = r.optimum, r.table1 or {}
    paper = "paper Table 1" + (f" ({t1['prey']})" if t1 else "")
    t = Table(
        title=f"[bold]{label_text(r.labels)}[/]  ·  {r.n_rows:,} rows, "
        f"{r.n_catch:,} catches ({r.n_catch / r.n_rows:.1%}){_status(r)}",
        title_justify="left",
    )
    t.add_column("global optimum")
    t.add_column("fitted  [95 % interval]", justify="right")
    t.add_column("near-optimal region", justify="right")
    t.add_column(paper, justify="right")
    reg = o.region
    bounds = {} if reg is None else dict(zip(reg.names, reg.bounds, strict=True))

    def span(axis: str, fmt: str) -> str:
        if axis not in bounds:
            return ""
        lo, hi = bounds[axis]
        ridge = "  (ridge)" if reg is not None and axis in reg.ridge_axes else ""
        return f"[{lo:{fmt}}, {hi:{fmt}}]{ridge}"

    t.add_row("N*", f"{o.N:.2f}", span("N", ".2f"), _paper_cell(t1, "N"))
    t.add_row("altitude* (m)", f"{o.altitude:.0f}", span("altitude", ".0f"),
              _paper_cell(t1, "altitude"))
    t.add_row("distance* (m)", f"{o.distance:.0f}", span("distance", ".0f"),
              _paper_cell(t1, "distance"))
    region_p = "" if reg is None else (
        f"P ≥ {reg.threshold:.3f}, " + ("connected" if reg.connected
                                        else f"{reg.components} separate pieces"))
    t.add_row("P(catch)", _ci(o.p, o.p_lo, o.p_hi, ".3f"), region_p, _in_region_text(t1))
    t.add_row(
        "intercept speed (m/s), GAM",
        _ci(o.intercept_speed, o.intercept_speed_lo, o.intercept_speed_hi, ".1f"), "",
        _paper_cell(t1, "speed"),
    )
    near = "—" if o.near_speed_mean is None else f"{o.near_speed_mean:.1f} (n={o.near_speed_n})"
    t.add_row(f"  mean of catches ±{run.settings.near:.0%} of range", near, "", "")
    if o.support is not None:
        sup = o.support
        if sup.rows == 0:
            cell = "no rows  [yellow]CANNOT CHECK[/]"
        else:
            cell = f"{sup.rate:.3f}  [{sup.lo:.3f}, {sup.hi:.3f}]  ({sup.catches}/{sup.rows})"
            if not sup.supported:
                cell += "  [red]NOT SUPPORTED[/]"
            elif not sup.checkable:
                cell += "  [yellow]TOO FEW ROWS TO CHECK[/]"
        t.add_row(f"raw P(catch) near optimum (±{sup.radius} cells)", cell, "", "")
    return t


def fit_footer(r: ScenarioResult) -> str:
    """The λ / criterion / edf line (`--verbose`; the same numbers are in --json `fit`)."""
    f = r.fit
    lam = ", ".join(f"{v:.3g}" for v in f["lam"])
    return (f"  binomial logit te(N, altitude, distance), {f['n_splines']}³ B-splines "
            f"on {f['bins']}³ cells ({f['n_cells']:,} non-empty); λ = ({lam}) by "
            f"{f['criterion']} = {f['score']:.5g}; edf {f['edf']:.1f}; axis ranges "
            f"from {f['ranges_source']}")


#: Fig 5a needs at least this many speed bands with a best N to say anything.
MIN_FIG5_BANDS = 2


def _fig5_tables(f5: dict, console: Console) -> None:
    # two tables, each under a heading line: the two conditional optima run over
    # different axes (speed bands, N) and lengths, so side by side they read as one
    # table; a heading, not a title, since rich wraps a title to the table's width
    finite = [(s, n, reg) for s, n, reg in zip(f5["speed"], f5["best_N_by_speed"],
                                               f5["N_region"], strict=True) if np.isfinite(n)]
    distinct = len({round(float(n), 6) for _, n, _ in finite})
    console.print("conditional optima (Fig 5a): best N in each intercept-speed band",
                  highlight=False)
    if len(finite) < MIN_FIG5_BANDS or distinct < 2:
        # one N for every band: the speed model has too few catches to separate the bands
        same = f" (N = {finite[0][1]:.2f})" if finite else ""
        console.print(f"  too few rows to tell the speed bands apart: the fit gives the same "
                      f"best N{same} in all {len(finite)} band(s) with catches; sample more "
                      "to read Fig 5", highlight=False)
        return
    a = Table()
    for col in ("speed band (m/s)", "best N", "near-optimal N"):
        a.add_column(col, justify="right")
    for s, n, reg in finite:
        a.add_row(f"{s:.1f}", f"{n:.2f}", "" if reg is None else f"[{reg[0]:.2f}, {reg[1]:.2f}]")
    console.print(a)
    console.print("conditional optima (Fig 5b): best intercept speed for each N",
                  highlight=False)
    b = Table()
    for col in ("N", "best speed (m/s)"):
        b.add_column(col, justify="right")
    for i in _every(len(f5["N"]), 12):
        b.add_row(f"{f5['N'][i]:.2f}", f"{f5['best_speed_by_N'][i]:.1f}")
    console.print(b)


def _curve_table(c: dict, axis: str, fmt: str, console: Console) -> None:
    # a heading line, not a title: rich wraps a title to the (narrow) table's width
    console.print(f"Fig 6: maximum P(catch) over the other axes, against {axis}",
                  highlight=False)
    t = Table()
    t.add_column(axis, justify="right")
    t.add_column("max P  [95 %]", justify="right")
    for j in _every(len(c["x"]), 12):
        t.add_row(f"{c['x'][j]:{fmt}}", _ci(c["p"][j], c["p_lo"][j], c["p_hi"][j], ".3f"))
    console.print(t)


def render(run: AnalysisRun, console: Console, verbose: bool = False) -> None:
    """Print the per-scenario optimum and its region, Fig 5 conditional optima, Fig 6.

    ``verbose`` adds the fit's λ / criterion / edf line under each Table 1.
    """
    for r in run.scenarios:
        console.print(_global_table(run, r))
        if verbose:
            console.print(fit_footer(r), highlight=False)
        if r.fig5 is not None:
            _fig5_tables(r.fig5, console)
        _curve_table(r.fig6["N"], "N", ".2f", console)
        _curve_table(r.fig6["altitude"], "altitude (m)", ".0f", console)

"""Markdown helpers of REPORT.md: numbers, intervals, table rows, the report's inputs."""

from __future__ import annotations

import math
import os
import platform
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stoop.analysis.optima import edge_side
from stoop.config import Scenario
from stoop.machine import cpu_model, describe, vector_width
from stoop.paper import difference_text, paper_range
from stoop.reproduce.data import raw_near
from stoop.stats import wilson


def num(x: float | None, spec: str = ".3f") -> str:
    """`x` formatted by `spec`, or "—" when missing or not finite."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:{spec}}"


def pct(x: float | None, lo: float | None = None, hi: float | None = None) -> str:
    """A fraction as "12.3 %", with its interval "[10.1, 14.6]" when given."""
    if x is None or not math.isfinite(x):
        return "—"
    s = f"{100 * x:.1f} %"
    if lo is not None and hi is not None:
        s += f" [{100 * lo:.1f}, {100 * hi:.1f}]"
    return s


def range_difference(value: float | None, text: str) -> str:
    """Ours minus the nearest end of the paper's range ("inside" when within it)."""
    r = paper_range(text)
    if r is None:
        return "—"
    return difference_text(value, *r)


def machine() -> str:
    """CPU model, vector width, core count and platform of this machine."""
    return describe()


def machine_info() -> dict:
    """`machine` as report.json records it."""
    return {"cpu": cpu_model(), "vector_bits": vector_width(), "cores": os.cpu_count(),
            "platform": platform.platform(), "text": machine()}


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
    fast: bool = False


def verdict_cell(v: str | None) -> str:
    """A verdict as a table cell: "misses" in bold, none as "—"."""
    if v is None:
        return "—"
    return f"**{v}**" if v == "misses" else v


def status_table(entries: Sequence[dict], lines: list[str]) -> None:
    """What each scenario's directory holds, how it was run and what it cost."""
    lines += [
        "| scenario | n reached / planned | chunks | kernel | step | compute wall (s) "
        "| core-hours | first chunk started | last chunk finished |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        c, st, k = e["compute"], e["step"], e["kernel"]
        step = st["kind"] if st["kind"] == "fixed" else f"adaptive (dt_far {st['dt_far']:g} s)"
        if st.get("why_fixed"):
            step += " (--fast not valid)"
        ident = ", ".join(k["identity"]) or "—"
        lines.append(
            f"| {e['name']} | {e['rows']:,} / {e['planned_rows']:,} | {e['chunks']}/"
            f"{e['n_chunks']} | {ident} | {step} | {c['wall_s']:,.0f} | "
            f"{c['core_hours']:.2f} | {c['first_chunk_started'] or '—'} | "
            f"{c['last_chunk_finished'] or '—'} |"
        )


def status_head() -> list[str]:
    return ["| scenario | n | catch rate | N* | altitude* (m) | distance* (m) | max P [95 %] "
            "| raw ±10 % box | intercept speed (m/s) | near-optimal region |",
            "|---|---|---|---|---|---|---|---|---|---|"]


def region_text(e: dict) -> str:
    """The near-optimal region's extent, e.g. "N 1.4–1.8, altitude −200–1500 (ridge)"."""
    reg = e.get("region")
    if not reg:
        return "—"
    parts = []
    for ax, spec in (("N", ".2f"), ("altitude", ".0f"), ("distance", ".0f")):
        if ax == "altitude" and e["optimum"].get("altitude_fixed"):
            continue
        lo, hi = reg[ax]
        ridge = " (ridge)" if ax in reg.get("ridge_axes", []) else ""
        parts.append(f"{ax} {lo:{spec}}–{hi:{spec}}{ridge}")
    shape = "" if reg.get("connected") else f"; {reg.get('components')} pieces"
    return ", ".join(parts) + shape


def opt_row(e: dict) -> str:
    """A scenario's optimum as a row under `status_head`."""
    o = e["optimum"]
    v = (f"{o['intercept_speed']:.1f} [{o['intercept_speed_lo']:.1f}, "
         f"{o['intercept_speed_hi']:.1f}]" if o.get("intercept_speed") is not None else "—")
    alt = f"{o['altitude']:g} (fixed)" if o["altitude_fixed"] else f"{o['altitude']:.0f}"
    raw = e["raw_near"]
    rtxt = (f"{raw['catches']}/{raw['rows']} = {pct(*raw['rate'])}" if raw["rows"]
            else "no rows")
    return (f"| {e['name']} | {e['rows_analysed']:,} | {e['catch_rate'][0]:.1%} | "
            f"{o['N']:.2f} | {alt} | {o['distance']:.0f} | {pct(o['p'], o['p_lo'], o['p_hi'])} "
            f"| {rtxt} | {v} | {region_text(e)} |")


def warning_lines(entries: Iterable[dict]) -> list[str]:
    out = [f"- {e['name']}: {w}" for e in entries for w in e.get("warnings", [])]
    return ["", *out] if out else []


def raw_text(sc: Scenario, r: Any) -> str:
    n, k = raw_near(sc, r)
    p, lo, hi = wilson(k, n)
    return f"{k}/{n} = {pct(p, lo, hi)}" if n else "no rows"


def missing_row(e: dict) -> str:
    why = e.get("why") or "not run"
    return f"| {e['name']} | not analysed: {why} | | | | | | | | |"


def on_edge(r: Any, axis: int) -> bool:
    """Whether r's optimum sits on the edge of its sampled range along `axis`.

    The analysis' rule (`stoop.analysis.optima.edge_side`, within EDGE of an end), so the
    report flags the same optima that `stoop analyze` warns about.
    """
    x = (r.optimum.N, r.optimum.altitude, r.optimum.distance)[axis]
    return edge_side(x, *r.fit["ranges"][axis]) is not None


def _nearest(r: Any, axis: str, x: float) -> tuple[dict, int]:
    c = r.fig6[axis]
    return c, int(np.argmin(np.abs(np.asarray(c["x"]) - x)))


def curve_at(r: Any, axis: str, x: float) -> tuple[float, float, float]:
    """The Fig 6 curve over `axis` at its point nearest x: (P, lo, hi)."""
    c, i = _nearest(r, axis, x)
    return float(c["p"][i]), float(c["p_lo"][i]), float(c["p_hi"][i])


def curve_checks(r: Any, axis: str, x: float) -> tuple[bool, bool]:
    """The raw-rate check of that point: (supported, checkable)."""
    c, i = _nearest(r, axis, x)
    return bool(c["supported"][i]), bool(c["checkable"][i])


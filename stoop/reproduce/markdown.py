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
from stoop.paper import difference_text, paper_range
from stoop.reproduce.data import ScenarioStatus, raw_near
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


def status_table(statuses: Sequence[ScenarioStatus], lines: list[str]) -> None:
    lines += [
        "| scenario | n reached / planned | chunks | compute wall (s) | first chunk started "
        "| last chunk finished |", "|---|---|---|---|---|---|",
    ]
    for st in statuses:
        lines.append(
            f"| {st.stem} | {st.rows:,} / {st.n_target:,} | {st.chunks}/{st.n_chunks} | "
            f"{st.wall_s:,.0f} | {st.first or '—'} | {st.last or '—'} |"
        )


def opt_row(stem: str, r: Any, sc: Scenario) -> str:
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
        f"{alt} | {o.distance:.0f} | {pct(o.p, o.p_lo, o.p_hi)} | "
        f"{raw_text(sc, r)} | {v} |"
    )


def warning_lines(res: Mapping[str, Any], stems: Iterable[str]) -> list[str]:
    out = [f"- {s}: {w}" for s in stems if s in res for w in res[s].warnings]
    return ["", *out] if out else []


def raw_text(sc: Scenario, r: Any) -> str:
    n, k = raw_near(sc, r)
    p, lo, hi = wilson(k, n)
    return f"{k}/{n} = {pct(p, lo, hi)}" if n else "no rows"


def missing_row(stem: str, why: Mapping[str, str]) -> str:
    return f"| {stem} | not analysed: {why.get(stem, 'not run')} | | | | | | | |"


def on_edge(r: Any, axis: int) -> bool:
    """Whether r's optimum sits on the edge of its sampled range along `axis`.

    The analysis' rule (`stoop.analysis.optima.edge_side`, within EDGE of an end), so the
    report flags the same optima that `stoop analyze` warns about.
    """
    x = (r.optimum.N, r.optimum.altitude, r.optimum.distance)[axis]
    return edge_side(x, *r.fit["ranges"][axis]) is not None


def curve_at(r: Any, axis: str, x: float) -> tuple[float, float, float]:
    c = r.fig6[axis]
    i = int(np.argmin(np.abs(np.asarray(c["x"]) - x)))
    return float(c["p"][i]), float(c["p_lo"][i]), float(c["p_hi"][i])


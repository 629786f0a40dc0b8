"""Study `mechanisms`: horizontal 112 m/s attack, capped roll acceleration / load factor.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from stoop.config import Scenario
from stoop.paper import MECHANISM_P
from stoop.reproduce.markdown import curve_at, missing_row, opt_row, pct, warning_lines
from stoop.reproduce.plan import MECHANISMS


def section(res: Mapping[str, Any], why: Mapping[str, str],
                        lines: list[str], scen: Mapping[str, Scenario]) -> None:
    lines += ["## Mechanisms (Results, 'What mechanisms underlie the increased catch success')",
              ""]
    base = res.get("baseline-jinking")
    hor = res.get("mech-horizontal-112")
    rows: list[tuple[str, str, str, str, str]] = []

    def p_of(r: Any) -> tuple[float, float, float] | None:
        return None if r is None else (r.optimum.p, r.optimum.p_lo, r.optimum.p_hi)

    def add(what: str, paper: float, ours: tuple[float, float, float] | None, note: str,
            ) -> None:
        if ours is None:
            rows.append((what, pct(paper), "—", "—", note))
            return
        p, lo, hi = ours
        inside = "" if lo is None or not (lo <= paper <= hi) else " (paper inside our interval)"
        d = f"{100 * (p - paper):+.1f} pts{inside}"
        rows.append((what, pct(paper), pct(p, lo, hi), d, note))

    add("horizontal attack from 112 m/s: max P", MECHANISM_P["horizontal"], p_of(hor),
        "mech-horizontal-112 global optimum over (N, distance)" if hor is not None
        else why.get("mech-horizontal-112", "not run"))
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
    add("steep dive intercepting at the same speed: max P", MECHANISM_P["steep_same_speed"],
        same, note)
    add("roll acceleration capped (30 m/s value): max P", MECHANISM_P["cap_roll"],
        p_of(res.get("mech-cap-roll")), "mech-cap-roll global optimum"
        if "mech-cap-roll" in res else why.get("mech-cap-roll", "not run"))
    add("load factor capped (30 m/s value): max P", MECHANISM_P["cap_load"],
        p_of(res.get("mech-cap-load")), "mech-cap-load global optimum"
        if "mech-cap-load" in res else why.get("mech-cap-load", "not run"))
    add("both capped, high speed (stoop): max P", MECHANISM_P["cap_both_fast"],
        p_of(res.get("mech-cap-both")), "mech-cap-both global optimum"
        if "mech-cap-both" in res else why.get("mech-cap-both", "not run"))
    add("both capped, high speed, levelled off (112 m/s horizontal): max P",
        MECHANISM_P["cap_both_fast"], p_of(res.get("mech-horizontal-112-cap-both")),
        "mech-horizontal-112-cap-both global optimum over (N, distance)"
        if "mech-horizontal-112-cap-both" in res
        else why.get("mech-horizontal-112-cap-both", "not run"))
    level = None
    if base is not None:
        level = curve_at(base, "altitude", 0.0)
    add("sustained level flight: max P", MECHANISM_P["level_flight"], level,
        "baseline-jinking (uncapped), max over N and distance of the fitted P at altitude "
        "0 (starting level with the prey at 16 m/s; Fig 6 altitude curve)")
    if base is not None:
        rows.append(("reference: baseline-jinking global max P", "—",
                     pct(base.optimum.p, base.optimum.p_lo, base.optimum.p_hi), "—",
                     f"N* {base.optimum.N:.2f}, altitude* {base.optimum.altitude:.0f} m"))
    lines += ["| comparison | paper | ours [95 %] | ours − paper | our definition |",
              "|---|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows]
    lines += ["", "n and catch rate of each mechanism scenario:", "",
              "| scenario | n | catch rate | N* | altitude* (m) | distance* (m) | max P [95 %] "
              "| raw ±10 % box | intercept speed (m/s) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for stem in MECHANISMS:
        r = res.get(stem)
        lines.append(opt_row(stem, r, scen[stem]) if r is not None else missing_row(stem, why))
    lines += warning_lines(res, MECHANISMS)
    lines += [
        "", "The paper's comparisons read: (1) the horizontal 112 m/s attack loses ~3 points "
        "against a steep dive at the same intercept speed, so the steep angle is not what "
        "matters; (2) capping the falcon's roll acceleration or load factor at its 30 m/s "
        "level-flight value costs catch success; (3) a fast falcon with both capped still "
        "beats sustained level flight. Directions in our data: " + directions(res, same),
        "",
    ]


def directions(res: Mapping[str, Any], same: tuple[float, float, float] | None) -> str:
    out = []
    base, hor = res.get("baseline-jinking"), res.get("mech-horizontal-112")
    if hor is not None and same is not None:
        d = hor.optimum.p - same[0]
        out.append(f"horizontal − steep at the same speed = {100 * d:+.1f} points "
                   f"(paper −3)")
    if base is not None:
        for stem, lab in (("mech-cap-roll", "roll cap"), ("mech-cap-load", "load cap"),
                          ("mech-cap-both", "both caps")):
            r = res.get(stem)
            if r is not None:
                lower = r.optimum.p_hi < base.optimum.p_lo
                out.append(
                    f"{lab} − baseline = {100 * (r.optimum.p - base.optimum.p):+.1f} points"
                    + (" (intervals disjoint)" if lower else " (intervals overlap)")
                )
        r = res.get("mech-cap-both")
        if r is not None:
            lv = curve_at(base, "altitude", 0.0)
            out.append(f"both caps (stoop) − level flight = {100 * (r.optimum.p - lv[0]):+.1f} "
                       "points (paper +5)")
    return "; ".join(out) + "." if out else "not available (scenarios missing)."


"""Study `mechanisms`: horizontal 112 m/s attack, capped roll acceleration / load factor.

`collect` builds the study's section of report.json (each of the paper's numbers beside
ours, with a verdict, and the directions of the paper's comparisons); `render` writes
the markdown from that section alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from stoop.paper import MECHANISM_P, READINGS_CLAIMS
from stoop.reproduce import verdict as vd
from stoop.reproduce.markdown import (
    curve_at,
    curve_checks,
    missing_row,
    opt_row,
    pct,
    status_head,
    verdict_cell,
    warning_lines,
)
from stoop.reproduce.plan import MECHANISMS


def _p(e: dict | None) -> tuple[float, float, float] | None:
    if e is None or e.get("status") != "analysed":
        return None
    o = e["optimum"]
    return o["p"], o["p_lo"], o["p_hi"]


def _same_speed(base: Any, hor: Any) -> tuple[tuple[float, None, None] | None, str]:
    """Baseline's best fitted P in the Fig 5 band of the horizontal optimum's speed."""
    note = "needs mech-horizontal-112 and baseline-jinking with a speed model"
    if hor is None or base is None or base.fig5 is None:
        return None, note
    v = hor.optimum.intercept_speed
    if v is None:
        return None, note
    f5 = base.fig5
    band = float(f5["speed"][1] - f5["speed"][0]) if len(f5["speed"]) > 1 else 5.0
    j = int(np.argmin(np.abs(np.asarray(f5["speed"]) - v)))
    col = np.asarray(f5["p_max"])[:, j]
    if not np.isfinite(col).any():
        return None, note
    return (float(np.nanmax(col)), None, None), (
        f"baseline-jinking: best fitted P over attacks (N, altitude, distance) whose fitted "
        f"intercept speed lies in the {band:g} m/s band at {f5['speed'][j]:.1f} m/s, the "
        f"band of the horizontal optimum's fitted intercept speed {v:.1f} m/s (Fig 5 map; "
        "no interval)")


def collect(res: Mapping[str, Any], entries: Mapping[str, dict]) -> dict:
    """The study's section of report.json."""
    base_e = entries.get("baseline-jinking")
    rows: list[dict] = []

    def add(what: str, key: str, ours: tuple | None, note: str,
            checks: tuple[bool, bool] = (True, True)) -> None:
        paper = MECHANISM_P[key]
        iv = None if ours is None or ours[1] is None else (ours[1], ours[2])
        rows.append({
            "comparison": what, "paper": paper, "ours": None if ours is None else ours[0],
            "ours_interval": None if iv is None else list(iv),
            "difference": None if ours is None else ours[0] - paper,
            "verdict": vd.probability((paper, paper), iv, *checks), "rule": "p",
            "definition": note,
        })

    def why(stem: str, text: str) -> str:
        e = entries.get(stem)
        return text if e is not None and e["status"] == "analysed" else (
            (e or {}).get("why") or "not run")

    add("horizontal attack from 112 m/s: max P", "horizontal",
        _p(entries.get("mech-horizontal-112")),
        why("mech-horizontal-112", "mech-horizontal-112 global optimum over (N, distance)"),
        vd.raw_checks((entries.get("mech-horizontal-112") or {}).get("support")))
    same, note = _same_speed(res.get("baseline-jinking"), res.get("mech-horizontal-112"))
    add("steep dive intercepting at the same speed: max P", "steep_same_speed", same, note)
    for stem, key, text in (
        ("mech-cap-roll", "cap_roll", "roll acceleration capped (30 m/s value): max P"),
        ("mech-cap-load", "cap_load", "load factor capped (30 m/s value): max P"),
        ("mech-cap-both", "cap_both_fast", "both capped, high speed (stoop): max P"),
        ("mech-horizontal-112-cap-both", "cap_both_fast",
         "both capped, high speed, levelled off (112 m/s horizontal): max P"),
    ):
        add(text, key, _p(entries.get(stem)), why(stem, f"{stem} global optimum"),
            vd.raw_checks((entries.get(stem) or {}).get("support")))
    base = res.get("baseline-jinking")
    level = None if base is None else curve_at(base, "altitude", 0.0)
    add("sustained level flight: max P", "level_flight", level,
        "baseline-jinking (uncapped), max over N and distance of the fitted P at altitude 0 "
        "(starting level with the prey at 16 m/s; Fig 6 altitude curve)",
        (True, True) if base is None else curve_checks(base, "altitude", 0.0))
    directions = []
    hor = _p(entries.get("mech-horizontal-112"))
    if hor is not None and same is not None:
        directions.append({"comparison": "horizontal − steep at the same speed",
                           "paper": MECHANISM_P["horizontal"] - MECHANISM_P["steep_same_speed"],
                           "ours": hor[0] - same[0], "want": "lower",
                           "verdict": vd.CANNOT_TELL, "rule": "direction",
                           "why": "the steep dive's P has no interval"})
    b = _p(base_e)
    for stem, lab in (("mech-cap-roll", "roll cap − baseline"),
                      ("mech-cap-load", "load cap − baseline"),
                      ("mech-cap-both", "both caps − baseline")):
        c = _p(entries.get(stem))
        if c is not None and b is not None:
            directions.append({"comparison": lab, "paper": MECHANISM_P[
                {"mech-cap-roll": "cap_roll", "mech-cap-load": "cap_load",
                 "mech-cap-both": "cap_both_fast"}[stem]] - READINGS_CLAIMS.max_p,
                "ours": c[0] - b[0], "want": "lower",
                "verdict": vd.direction(c[1:], b[1:], "lower"), "rule": "direction"})
    c = _p(entries.get("mech-cap-both"))
    if c is not None and level is not None:
        directions.append({"comparison": "both caps (stoop) − level flight",
                           "paper": MECHANISM_P["cap_both_fast"] - MECHANISM_P["level_flight"],
                           "ours": c[0] - level[0], "want": "higher",
                           "verdict": vd.direction(c[1:], level[1:], "higher"),
                           "rule": "direction"})
    ref = None
    if b is not None:
        o = base_e["optimum"]
        ref = {"p": b[0], "p_lo": b[1], "p_hi": b[2], "N": o["N"], "altitude": o["altitude"]}
    return {"rows": rows, "directions": directions, "baseline": ref,
            "scenarios": list(MECHANISMS), "paper_reading": PAPER_READING,
            "rules": {k: vd.RULES[k] for k in ("p", "direction")}}


#: What the paper's comparisons say (written into report.json).
PAPER_READING = (
    "The paper's comparisons read: (1) the horizontal 112 m/s attack loses ~3 points "
    "against a steep dive at the same intercept speed, so the steep angle is not what "
    "matters; (2) capping the falcon's roll acceleration or load factor at its 30 m/s "
    "level-flight value costs catch success; (3) a fast falcon with both capped still "
    "beats sustained level flight."
)


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    by = {e["name"]: e for e in doc["scenarios"]}
    lines += ["## Mechanisms (Results, 'What mechanisms underlie the increased catch success')",
              "", "| comparison | paper | ours [95 %] | ours − paper | verdict | our definition |",
              "|---|---|---|---|---|---|"]
    for r in sec["rows"]:
        iv = r["ours_interval"] or (None, None)
        ours = "—" if r["ours"] is None else pct(r["ours"], *iv)
        d = "—" if r["difference"] is None else f"{100 * r['difference']:+.1f} pts"
        lines.append(f"| {r['comparison']} | {pct(r['paper'])} | {ours} | {d} | "
                     f"{verdict_cell(r['verdict'])} | {r['definition']} |")
    if sec["baseline"] is not None:
        b = sec["baseline"]
        lines.append(f"| reference: baseline-jinking global max P | — | "
                     f"{pct(b['p'], b['p_lo'], b['p_hi'])} | — | — | N* {b['N']:.2f}, "
                     f"altitude* {b['altitude']:.0f} m |")
    lines += ["", "Directions of the paper's comparisons (differences of max P):", "",
              "| comparison | paper | ours | verdict |", "|---|---|---|---|"]
    for d in sec["directions"]:
        lines.append(f"| {d['comparison']} | {100 * d['paper']:+.0f} pts | "
                      f"{100 * d['ours']:+.1f} pts | {verdict_cell(d['verdict'])} |")
    if not sec["directions"]:
        lines.append("| not available (scenarios missing) | | | |")
    lines += ["", "n and catch rate of each mechanism scenario:", "", *status_head()]
    for stem in sec["scenarios"]:
        e = by[stem]
        lines.append(opt_row(e) if e["status"] == "analysed" else missing_row(e))
    lines += warning_lines([by[s] for s in sec["scenarios"]])
    lines += ["", "Verdict rules:", ""] + [f"- {k}: {v}" for k, v in sec["rules"].items()]
    lines += ["", sec["paper_reading"], ""]

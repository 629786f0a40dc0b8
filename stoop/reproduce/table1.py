"""Study `table1`: the three baseline optimisations (Table 1, Figs 4 and 5), each number
set beside the paper's with a verdict (`stoop.reproduce.verdict`), and whether the
jinking and smooth optima are points or ridges (`stoop.reproduce.ridge`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from stoop.analysis import plots
from stoop.config import Scenario
from stoop.paper import READINGS_CLAIMS, TABLE1, paper_difference, paper_range
from stoop.reproduce import verdict as vd
from stoop.reproduce.markdown import Context, num, pct, verdict_cell
from stoop.reproduce.plan import BASELINES
from stoop.reproduce.ridge import split_halves


def support_verdict(sup: dict) -> str:
    """The verdict of a support check (`Support.as_dict()`) in words."""
    if not sup.get("checkable"):
        return "too few rows to check the fit"
    return "carries the fit" if sup["supported"] else "excludes the fit"


def support_text(sup: dict | None) -> str:
    """The support check of the optimum (stoop.analysis.support: the raw catch rate in the
    cube of cells around it against the fitted P) in words."""
    if not sup or not sup.get("rows"):
        return "no rows in the cells around the optimum to check the fit against"
    verdict = support_verdict(sup)
    r = sup["radius_cells"]
    return (f"raw catch rate in the cells around the optimum (±{r} cell{'' if r == 1 else 's'}, "
            f"the check against the fit) {sup['catches']}/{sup['rows']} = "
            f"{pct(sup['rate'], sup['rate_lo'], sup['rate_hi'])}: {verdict}")


def paper_claims(prey: str) -> dict[str, str]:
    """The paper's point claims of a prey's Table 1 row, by ridge.determined's keys."""
    t = TABLE1[prey]
    out = {"N": t["N"], "altitude": t["altitude"], "distance": t["distance"],
           "intercept_speed": t["speed"]}
    if prey in PAPER_P:
        out["p"] = f"≈ {PAPER_P[prey]:.0%}"
    return out

#: Scenarios whose optimum gets the split-halves check (issue 23: jinking and smooth).
RIDGE_STEMS = ("baseline-jinking", "baseline-smooth", "baseline-jinking-continuous")

#: The paper's max P of the jinking optimum (Results: P ≈ 64 %); the others print none.
PAPER_P = {"jinking": READINGS_CLAIMS.max_p}

QUANTITIES = (("N", "N*", "location"), ("altitude", "altitude* (m)", "location"),
              ("distance", "distance* (m)", "location"))


def searched_extent(extent: Sequence[float] | None, reaches: Sequence[bool] | None,
                    box: Sequence[float] | None) -> tuple[float, float] | None:
    """A region's extent along an axis, carried out to the sampled range's end where the
    region reaches the end of the prediction grid. The grid ends at the outermost row (a
    uniform sample never lands on the range's edge itself: 1499.9996 m for 1500 m at 10⁶),
    and with no row between the two, nothing there can be excluded."""
    if extent is None:
        return None
    lo, hi = float(extent[0]), float(extent[1])
    if reaches and box is not None:
        lo = min(lo, float(box[0])) if reaches[0] else lo
        hi = max(hi, float(box[1])) if reaches[1] else hi
    return lo, hi


def comparisons(entry: dict, prey: str) -> list[dict]:
    """Each Table 1 number of `prey` beside ours, with its verdict and the rule's name."""
    paper = TABLE1[prey]
    o, reg = entry["optimum"], entry.get("region") or {}
    res = entry.get("resolution") or {}
    resolved = bool(res.get("resolved"))
    supported, checkable = vd.raw_checks(entry.get("support"))
    spans = reg.get("spans") or {}
    reaches = reg.get("reaches") or {}
    boxes = dict(zip((key for key, _, _ in QUANTITIES),
                     (entry.get("fit") or {}).get("ranges") or (), strict=False))
    out = []
    for key, label, rule in QUANTITIES:
        pr = paper_range(paper[key])
        ext = searched_extent(reg.get(key), reaches.get(key), boxes.get(key))
        out.append({
            "quantity": label, "key": key, "paper": paper[key], "paper_range": pr,
            "ours": o[key], "extent": ext, "span": spans.get(key),
            "difference": None if pr is None else paper_difference(o[key], *pr),
            "verdict": vd.location(pr, ext, spans.get(key), resolved),
            "rule": rule,
        })
    pr = paper_range(paper["speed"])
    v = o.get("intercept_speed")
    rs = reg.get("intercept_speed")
    if rs is not None:
        ext, span = (rs["lo"], rs["hi"]), rs["span"]
    elif v is not None:  # no speed map: the interval at the optimum, a ridge if any axis is
        ext = (o["intercept_speed_lo"], o["intercept_speed_hi"])
        span = 1.0 if reg.get("ridge_axes") else 0.0
    else:
        ext, span = None, None
    out.append({
        "quantity": "intercept speed (m/s)", "key": "intercept_speed", "paper": paper["speed"],
        "paper_range": pr, "ours": v,
        "ours_interval": [o.get("intercept_speed_lo"), o.get("intercept_speed_hi")],
        "extent": None if ext is None else list(ext), "span": span,
        "difference": None if (pr is None or v is None) else paper_difference(v, *pr),
        "verdict": vd.speed(pr, ext, span, resolved), "rule": "speed",
    })
    pp = PAPER_P.get(prey)
    out.append({
        "quantity": "max P(catch)", "key": "p", "paper": None if pp is None else f"≈ {pp:.0%}",
        "paper_range": None if pp is None else [pp, pp], "ours": o["p"],
        "ours_interval": [o["p_lo"], o["p_hi"]],
        "difference": None if pp is None else o["p"] - pp,
        "verdict": None if pp is None else vd.probability((pp, pp), (o["p_lo"], o["p_hi"]),
                                                          supported, checkable),
        "rule": "p",
    })
    t1 = entry.get("paper_table1") or {}
    out.append({
        "quantity": "the strategy (N, altitude, distance together)", "key": "point",
        "paper": " / ".join(paper[k] for k in ("N", "altitude", "distance")),
        "ours": t1.get("p_fit_max"), "in_region": t1.get("in_region"),
        "verdict": vd.point(t1.get("in_region"), reg.get("ridge_axes") or [], resolved),
        "rule": "point",
    })
    return out


def collect(res: Mapping[str, Any], entries: Mapping[str, dict], ctx: Context,
            scen: Mapping[str, Scenario], pngs: list[Path]) -> dict:
    """The study's section of report.json (and its Fig 4 / Fig 5 PNGs)."""
    rows, ridge, figures = [], {}, []
    for stem in BASELINES:
        prey = stem.split("-", 1)[1]
        e = entries[stem]
        row: dict = {"prey": prey, "scenario": stem}
        if e["status"] == "analysed":
            row["comparisons"] = comparisons(e, prey)
            if stem in RIDGE_STEMS:
                ridge[stem] = split_halves(scen[stem], ctx.settings, e, paper_claims(prey))
            r = res[stem]
            for name, fn in (("fig4", plots.fig4), ("fig5", plots.fig5)):
                if name == "fig5" and r.fig5 is None:
                    continue
                png = ctx.report_dir / f"{name}-{prey}.png"
                fn(r, png)
                pngs.append(png)
                figures.append(png.name)
        rows.append(row)
    return {"rows": rows, "point_or_ridge": ridge, "figures": figures,
            "rules": {k: vd.RULES[k] for k in ("location", "speed", "p", "point")}}


# --------------------------------------------------------------------------- markdown


def comparison_lines(label: str, entry: dict, comps: list[dict]) -> list[str]:
    """Table rows "| prey | n | quantity | paper | ours | near-optimal | diff | verdict |"."""
    out = []
    for i, c in enumerate(comps):
        lead = f"| {label} | {entry['rows_analysed']:,} " if i == 0 else "| | "
        key = c["key"]
        if key == "p":
            ours = pct(c["ours"], *c["ours_interval"])
            ext, diff = "—", ("—" if c["difference"] is None
                              else f"{100 * c['difference']:+.1f} pts")
        elif key == "point":
            ours = ("—" if c["ours"] is None else f"best fitted P in the paper's box "
                    f"{pct(c['ours'])}")
            ext = {True: "inside", False: "outside", None: "—"}[c["in_region"]]
            diff = ""
        else:
            spec = ".2f" if key == "N" else ".0f" if key != "intercept_speed" else ".1f"
            ours = num(c["ours"], spec)
            if key == "intercept_speed" and c.get("ours_interval") and c["ours"] is not None:
                lo, hi = c["ours_interval"]
                ours += f" [{num(lo, '.1f')}, {num(hi, '.1f')}]"
            ext = "—" if not c.get("extent") else (
                f"{num(c['extent'][0], spec)}–{num(c['extent'][1], spec)}"
                + ("" if c.get("span") is None else f" ({c['span']:.0%} of range)"))
            d = c.get("difference")
            diff = "—" if d is None else "inside" if d == 0 else f"{d:+.3g}"
        lines = (f"{lead}| {c['quantity']} | {c['paper'] or '—'} | {ours} | {ext} | {diff} "
                 f"| {verdict_cell(c['verdict'])} |")
        out.append(lines)
    return out


TABLE_HEAD = ["| prey | n | quantity | paper | ours [95 %] | near-optimal region | ours − paper "
              "(nearest end) | verdict |", "|---|---|---|---|---|---|---|---|"]


def ridge_lines(stem: str, rr: dict) -> list[str]:
    """The split-halves paragraph of one scenario."""
    if rr.get("error"):
        return [f"- {stem}: split-halves not fitted: {rr['error']}"]
    out = [f"- **{stem}** ({rr['rows']:,} rows, {len(rr['splits'])} random splits into "
           f"halves, seed {rr['seed']}):"]
    for i, s in enumerate(rr["splits"]):
        a, b = s["halves"]
        mv = s["moves"]
        out.append(
            f"  split {i + 1}: N* {a['N']:.2f} / {b['N']:.2f}, altitude* {a['altitude']:.0f} / "
            f"{b['altitude']:.0f} m, distance* {a['distance']:.0f} / {b['distance']:.0f} m, "
            f"max P {pct(a['p'], a['p_lo'], a['p_hi'])} / {pct(b['p'], b['p_lo'], b['p_hi'])};"
            f" moves N {mv['N']['fraction']:.0%}, altitude {mv['altitude']['fraction']:.0%}, "
            f"distance {mv['distance']['fraction']:.0%} of the range"
            + ("" if "intercept_speed" not in mv
               else f", intercept speed {mv['intercept_speed']['abs']:.1f} m/s"))
    det = rr.get("determined", {})

    def claim(k: str, v: dict) -> str:
        paper = v.get("paper")
        if not paper:
            return NAMES.get(k, k)
        return f"{NAMES.get(k, k)} {'' if paper[0] in '≈>' else '= '}{paper}"

    yes = [claim(k, v) for k, v in det.items() if v["determined"]]
    no = [claim(k, v) for k, v in det.items() if not v["determined"]]
    out.append(f"  determined at this n ({rr['rows']:,} rows): {', '.join(yes) or 'none'}; "
               f"not determined: {', '.join(no) or 'none'} (with the paper's point claim "
               "where it makes one).")
    return out


NAMES = {"N": "N*", "altitude": "altitude*", "distance": "distance*",
         "intercept_speed": "intercept speed", "p": "max P"}


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    by = {e["name"]: e for e in doc["scenarios"]}
    lines += ["## Table 1: attack strategies with maximum catch success (Figs 4, 5)", ""]
    lines += [
        "Global optimum of the binomial te(N, altitude, distance) GAM "
        "(`stoop.analysis.optima.analyze_scenario`), 95 % intervals from the Bayesian "
        "posterior; intercept speed from the Gaussian te-GAM of the catches' speed at "
        "closest approach. The near-optimal region is every strategy whose fitted P reaches "
        "the lower end of the interval of max P (docs/analysis.md); its extent per axis is "
        "given with the share of the sampled range it spans.", "", *TABLE_HEAD,
    ]
    notes = []
    for row in sec["rows"]:
        e = by[row["scenario"]]
        if "comparisons" not in row:
            lines.append(f"| {row['prey']} | — | not analysed: {e['why'] or 'not run'} "
                         "| | | | | |")
            continue
        lines += comparison_lines(row["prey"], e, row["comparisons"])
        o = e["optimum"]
        raw = e["raw_near"]
        notes.append(
            f"{row['prey']}: max P {pct(o['p'], o['p_lo'], o['p_hi'])}; "
            f"{support_text(e.get('support'))}; raw catch rate in the wider box ±10 % of each "
            f"axis around the optimum {raw['catches']}/{raw['rows']} = {pct(*raw['rate'])} "
            "(an average over a box across which P falls from its maximum: not a check of "
            "the fit); resolved: "
            f"{'yes' if e['resolution'].get('resolved') else 'no'}"
            + ("" if e['resolution'].get('resolved')
               else f" ({'; '.join(e['resolution'].get('reasons', []))})"))
        for w in e["warnings"]:
            notes.append(f"{row['prey']}: {w}")
    lines += ["", *[f"- {n}" for n in notes], ""]
    lines += ["Verdict rules (report.json `verdict_rules`):", ""]
    lines += [f"- {k}: {v}" for k, v in sec["rules"].items()]
    lines.append("")
    if sec["point_or_ridge"]:
        lines += ["### Point or ridge? Split-halves of the optimum", ""]
        for stem, rr in sec["point_or_ridge"].items():
            lines += ridge_lines(stem, rr)
        rule = next(iter(sec["point_or_ridge"].values())).get("rule")
        if rule:
            lines += ["", f"Rule: {rule}"]
        lines.append("")
    for name in sec["figures"]:
        lines.append(f"![{name[:-4]}]({name})")
    lines.append("")

"""The summary of report.json: Table 1 claim by claim, and the gaps paragraph.

Built from the studies' sections (never from the fits), so REPORT.md's summary and the
README's (scripts/readme_reproduction.py) are the same text from the same numbers.
"""

from __future__ import annotations

from collections import Counter

from stoop.reproduce.markdown import pct
from stoop.reproduce.verdict import CANNOT_TELL, MISSES

SPEC = {"N": ".2f", "altitude": ".0f", "distance": ".0f", "intercept_speed": ".1f"}


def _ours(c: dict) -> str:
    k = c["key"]
    if c["ours"] is None:
        return "—"
    if k == "p":
        return pct(c["ours"], *c["ours_interval"])
    if k == "point":
        return {True: "inside the near-optimal region", False: "outside it",
                None: "—"}[c.get("in_region")]
    s = f"{c['ours']:{SPEC[k]}}"
    if c.get("extent"):
        s += f" (region {c['extent'][0]:{SPEC[k]}}–{c['extent'][1]:{SPEC[k]}})"
    return s


def _table1_rows(doc: dict) -> list[dict]:
    rows: list[dict] = []
    by = {e["name"]: e for e in doc["scenarios"]}
    sec = doc["sections"].get("table1")
    for r in (sec or {}).get("rows", []):
        e = by[r["scenario"]]
        if "comparisons" not in r:
            rows.append({"prey": r["prey"], "scenario": r["scenario"], "n": e["rows"],
                         "quantity": "—", "paper": None,
                         "ours": f"not analysed: {e['why'] or 'not run'}", "verdict": None})
        for c in r.get("comparisons", []):
            rows.append({"prey": r["prey"], "scenario": r["scenario"], "n": e.get("rows_analysed"),
                         "quantity": c["quantity"], "paper": c["paper"], "ours": _ours(c),
                         "verdict": c["verdict"]})
    cont = doc["sections"].get("continuous")
    if cont and cont.get("table1_jinking"):
        e = by[cont["scenarios"][0]]
        for c in cont["table1_jinking"]:
            rows.append({"prey": "jinking, continuous delay", "scenario": e["name"],
                         "n": e.get("rows_analysed"), "quantity": c["quantity"],
                         "paper": c["paper"], "ours": _ours(c), "verdict": c["verdict"]})
    return rows


def _claims(doc: dict) -> list[tuple[str, dict]]:
    out = []
    for study in ("fig6", "continuous"):
        for c in (doc["sections"].get(study) or {}).get("claims", []):
            out.append((study, c))
    cont = doc["sections"].get("continuous")
    if cont:
        out.append(("continuous", cont["delay_forms"]))
    for d in (doc["sections"].get("mechanisms") or {}).get("directions", []):
        out.append(("mechanisms", {"claim": d["comparison"], "verdict": d["verdict"]}))
    for r in (doc["sections"].get("mechanisms") or {}).get("rows", []):
        out.append(("mechanisms", {"claim": r["comparison"], "verdict": r["verdict"]}))
    return out


def build(doc: dict) -> dict:
    """The summary section of report.json."""
    rows = _table1_rows(doc)
    claims = _claims(doc)
    gaps: list[str] = []
    for r in rows:
        if r["verdict"] == MISSES:
            gaps.append(f"{r['prey']} {r['quantity']}: ours {r['ours']} against the paper's "
                        f"{r['paper']} at n = {r['n']:,} (misses).")
    undecided: dict[tuple[str, int], list[str]] = {}
    for r in rows:
        if r["verdict"] == CANNOT_TELL:
            undecided.setdefault((r["prey"], r["n"]), []).append(r["quantity"])
    for (prey, n), qs in undecided.items():
        gaps.append(f"{prey}: {', '.join(qs)} cannot be told from the paper's at n = {n:,}.")
    for study, c in claims:
        if c.get("verdict") == MISSES:
            gaps.append(f"{study}: \"{c.get('claim')}\" is not what our fits show (misses).")
    for r in (doc["sections"].get("paired") or {}).get("rows", []):
        if r.get("verdict") == "differs":
            d, lo, hi = r["catch_difference"]
            gaps.append(f"paired check: {r['baseline']} on the default path differs from the "
                        f"reference path by {100 * d:+.2f} [{100 * lo:+.2f}, {100 * hi:+.2f}] "
                        "points of catch rate.")
    counts = Counter(r["verdict"] for r in rows if r["verdict"] is not None)
    ccounts = Counter(c.get("verdict") for _, c in claims if c.get("verdict"))
    text = " ".join(gaps) if gaps else "No Table 1 number or claim misses the paper's."
    return {"table1": rows, "table1_verdicts": dict(counts), "claim_verdicts": dict(ccounts),
            "gaps": gaps, "gaps_text": text}


def render(summary: dict) -> list[str]:
    """The summary as markdown lines (REPORT.md and README alike)."""
    lines = ["| prey | n | quantity | paper | ours | verdict |", "|---|---|---|---|---|---|"]
    last = None
    for r in summary["table1"]:
        lead = (f"| {r['prey']} | {r['n']:,} " if r["prey"] != last else "| | ")
        last = r["prey"]
        v = r["verdict"] or "—"
        lines.append(f"{lead}| {r['quantity']} | {r['paper'] or '—'} | {r['ours']} | "
                     f"{'**' + v + '**' if v == MISSES else v} |")
    if not summary["table1"]:
        lines.append("| (no Table 1 scenario analysed) | | | | | |")
    counts = ", ".join(f"{k} {v}" for k, v in sorted(summary["table1_verdicts"].items()))
    claims = ", ".join(f"{k} {v}" for k, v in sorted(summary["claim_verdicts"].items()))
    lines += ["", f"Table 1 verdicts: {counts or 'none'}; Fig 6, continuous-delay and "
              f"mechanism claims: {claims or 'none'}.", "",
              f"**Gaps.** {summary['gaps_text']}"]
    return lines

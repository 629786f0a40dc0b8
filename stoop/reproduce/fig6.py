"""Study `fig6`: robustness to the response delay τ, visual error ξ and control error χ.

`collect` turns the fits into the study's section of report.json (each claim of the
paper with the numbers behind it and its verdict); `render` writes the markdown from that
section alone. `tau_claims` is shared with the continuous-delay study.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

from stoop.reproduce import verdict as vd
from stoop.reproduce.markdown import (
    Context,
    missing_row,
    opt_row,
    pct,
    status_head,
    verdict_cell,
    warning_lines,
)
from stoop.reproduce.plan import FIG6, base_params, fig6_params

matplotlib.use("Agg")  # before pyplot: the report draws without a display
import matplotlib.pyplot as plt  # noqa: E402

#: (the paper's claim, parameter, quantity, direction); Results and the Fig 6 caption.
CLAIMS = (
    ("catch success declines as τ increases", "tau", "p", "down"),
    ("optimal N is lower for larger τ", "tau", "N", "down"),
    ("optimal N is lower for larger visual error ξ", "xi", "N", "down"),
    ("optimal N is robust to the control error χ", "chi", "N", "flat"),
    ("catch success declines as ξ increases", "xi", "p", "down"),
    ("catch success declines as χ increases", "chi", "p", "down"),
    ("optimal altitude is lower for larger ξ", "xi", "altitude", "down"),
    ("optimal altitude is lower for larger χ", "chi", "altitude", "down"),
    ("a high-altitude stoop is best for every τ tested", "tau", "altitude", "high"),
)

#: Fig 6a/e: "100 % catch success even from < 200 m" at τ = 0.1 ms, read as P ≥ 0.95.
LOW_ALTITUDE = 200.0
NEAR_CERTAIN = (0.95, 1.0)


def _value(e: dict, q: str) -> tuple[float, tuple[float, float], float | None]:
    """(point, interval, span) of quantity q: max P and its interval, or a location and
    its near-optimal extent."""
    o = e["optimum"]
    if q == "p":
        return o["p"], (o["p_lo"], o["p_hi"]), None
    reg = e.get("region") or {}
    ext = reg.get(q) or [o[q], o[q]]
    return o[q], (ext[0], ext[1]), (reg.get("spans") or {}).get(q)


def claim(entries: Mapping[str, dict], params: Mapping[str, tuple[str, float]], base: str,
          base_param: Mapping[str, float], text: str, param: str, q: str, want: str) -> dict:
    """One claim: the scenarios behind it, their numbers and the verdict."""
    ok = {s: e for s, e in entries.items() if e.get("status") == "analysed"}
    out: dict = {"claim": text, "parameter": param, "quantity": q, "want": want,
                 "rule": {"down": "trend", "up": "trend"}.get(want, want), "points": []}
    if want == "high":
        stems = [s for s, (p, _) in params.items() if p == param and s in ok]
        ext = []
        for s in stems:
            x, iv, _ = _value(ok[s], q)
            ext.append(iv)
            out["points"].append({"scenario": s, "value": params[s][1], "ours": x,
                                  "interval": list(iv)})
        rng = ok[stems[0]]["fit"]["ranges"][1] if stems else None
        out["middle"] = None if rng is None else (rng[0] + rng[1]) / 2
        out["verdict"] = vd.CANNOT_TELL if rng is None else vd.high(ext, out["middle"])
        return out
    stems = [base] + [s for s, (p, _) in params.items() if p == param]
    pts = sorted(((params[s][1] if s != base else base_param[param]), s)
                 for s in stems if s in ok)
    vals, ivs, spans = [], [], []
    for v, s in pts:
        x, iv, span = _value(ok[s], q)
        vals.append(x)
        ivs.append(iv)
        spans.append(span if span is not None else 0.0)
        out["points"].append({"scenario": s, "value": v, "ours": x, "interval": list(iv),
                              "span": span})
    if want == "flat":
        out["verdict"] = vd.flat(ivs, spans if q != "p" else None)
    else:
        out["verdict"] = vd.trend(vals, ivs, want)
    return out


def tiny_tau(res: Mapping[str, Any], stem: str) -> dict | None:
    """Fig 6a/e's τ = 0.1 ms claim: the best fitted P below LOW_ALTITUDE (Fig 6 curve)."""
    r = res.get(stem)
    if r is None:
        return None
    c = r.fig6["altitude"]
    x = np.asarray(c["x"])
    low = np.flatnonzero(x < LOW_ALTITUDE)
    if not len(low):
        return {"scenario": stem, "verdict": vd.CANNOT_TELL, "why": "no altitude below 200 m"}
    i = int(low[np.argmax(np.asarray(c["p"])[low])])
    p, lo, hi = float(c["p"][i]), float(c["p_lo"][i]), float(c["p_hi"][i])
    sup, chk = bool(c["supported"][i]), bool(c["checkable"][i])
    return {"claim": "τ = 0.1 ms: 100 % catch success even from < 200 m", "scenario": stem,
            "altitude": float(x[i]), "p": p, "p_lo": lo, "p_hi": hi, "supported": sup,
            "checkable": chk, "paper_range": list(NEAR_CERTAIN),
            "verdict": vd.probability(NEAR_CERTAIN, (lo, hi), sup, chk), "rule": "p"}


def tau_claims(res: Mapping[str, Any], entries: Mapping[str, dict],
               params: Mapping[str, tuple[str, float]], base: str,
               base_param: Mapping[str, float], tiny: str) -> list[dict]:
    """Every claim of `CLAIMS` about τ, plus the τ = 0.1 ms one (`tiny`: that scenario)."""
    out = [claim(entries, params, base, base_param, *c) for c in CLAIMS if c[1] == "tau"]
    t = tiny_tau(res, tiny)
    if t is not None:
        out.append(t)
    return out


def collect(res: Mapping[str, Any], entries: Mapping[str, dict], ctx: Context,
            pngs: list[Path]) -> dict:
    """The study's section of report.json (and the Fig 6 PNG)."""
    params, base_param = fig6_params(), base_params()
    es = {s: entries[s] for s in ("baseline-jinking", *FIG6)}
    claims = [claim(es, params, "baseline-jinking", base_param, *c) for c in CLAIMS]
    t = tiny_tau(res, "robust-tau-0.0001")
    if t is not None:
        claims.append(t)
    png = plot(res, ctx.report_dir / "fig6-robustness.png", PANELS, "baseline-jinking")
    if png is not None:
        pngs.append(png)
    return {"scenarios": ["baseline-jinking", *FIG6], "parameters": {
        s: {"parameter": p, "value": v} for s, (p, v) in params.items()},
        "baseline_parameters": base_param, "claims": claims,
        "figure": None if png is None else png.name,
        "rules": {k: vd.RULES[k] for k in ("trend", "flat", "high", "p")}}


def claim_lines(claims: Sequence[dict]) -> list[str]:
    """The claims table: "| paper | ours | verdict |"."""
    out = ["| paper | ours | verdict |", "|---|---|---|"]
    for c in claims:
        if "points" not in c:  # the τ = 0.1 ms claim
            if "p" not in c:
                out.append(f"| {c.get('claim', c['scenario'])} | {c.get('why', '—')} "
                           f"| {verdict_cell(c['verdict'])} |")
                continue
            out.append(f"| {c['claim']} | best fitted P below 200 m ({c['altitude']:.0f} m): "
                       f"{pct(c['p'], c['p_lo'], c['p_hi'])} "
                       f"| {verdict_cell(c['verdict'])} |")
            continue
        if not c["points"]:
            out.append(f"| {c['claim']} | not analysed | {verdict_cell(c['verdict'])} |")
            continue
        q = c["quantity"]
        spec = ".3f" if q == "p" else ".2f" if q == "N" else ".0f"
        pts = ", ".join(
            f"{c['parameter']}={p['value']:g}: {p['ours']:{spec}} "
            f"[{p['interval'][0]:{spec}}, {p['interval'][1]:{spec}}]" for p in c["points"])
        what = "max P [95 %]" if q == "p" else f"{q}* [near-optimal extent]"
        out.append(f"| {c['claim']} | {what}: {pts} | {verdict_cell(c['verdict'])} |")
    return out


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    by = {e["name"]: e for e in doc["scenarios"]}
    lines += ["## Fig 6: robustness to response delay τ, visual error ξ, control error χ", ""]
    lines += [
        "Jinking prey. Each scenario is the baseline with one parameter changed "
        "(docs/sweep.md; the paper prints neither its ξ and χ values nor the formula for "
        "χ, so those are docs/model.md §4.5 reconstructions). Global optimum per scenario:",
        "",
    ]
    lines += optima_and_claims(
        by, sec, "The paper's claims (Results and Fig 6 caption) and what our fits say:",
        "Fig 6")


def optima_and_claims(by: Mapping[str, dict], sec: dict, claims_head: str,
                      figure_alt: str) -> list[str]:
    """A section's table of optima (one row per scenario), its warnings, its claims with
    their verdicts, the verdict rules and its figure: Fig 6's and its continuous twin's."""
    lines = [*status_head()]
    for stem in sec["scenarios"]:
        e = by[stem]
        lines.append(opt_row(e) if e["status"] == "analysed" else missing_row(e))
    lines += warning_lines([by[s] for s in sec["scenarios"]])
    lines += ["", claims_head, "", *claim_lines(sec["claims"])]
    lines += ["", "Verdict rules:", ""] + [f"- {k}: {v}" for k, v in sec["rules"].items()]
    if sec.get("figure"):
        lines += ["", f"![{figure_alt}]({sec['figure']})"]
    lines.append("")
    return lines


PANELS = (
    ("a", "N", ("robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1", "robust-tau-0.15")),
    ("b", "N", ("robust-xi-0.014", "robust-xi-0.021", "robust-chi-0.001", "robust-chi-0.01")),
    ("c", "altitude", ("robust-xi-0.014", "robust-xi-0.021")),
    ("d", "altitude", ("robust-chi-0.001", "robust-chi-0.01")),
    ("e", "altitude", ("robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1",
                       "robust-tau-0.15")),
)


def plot(res: Mapping[str, Any], path: Path, panels: Sequence[tuple[str, str, Sequence[str]]],
         base: str) -> Path | None:
    """The Fig 6 panels (max P over N or altitude, with 95 % bands) of whatever is fitted."""
    if not any(s in res for _, _, stems in panels for s in (base, *stems)):
        return None
    fig, axs = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.4),
                            constrained_layout=True, squeeze=False)
    for ax, (tag, axis, stems) in zip(axs[0], panels, strict=True):
        for stem in (base, *stems):
            r = res.get(stem)
            if r is None:
                continue
            c = r.fig6[axis]
            lab = "baseline" if stem == base else stem.replace("robust-", "")
            (ln,) = ax.plot(c["x"], c["p"], lw=1.5, label=f"{lab} (n={r.n_rows})")
            ax.fill_between(c["x"], c["p_lo"], c["p_hi"], color=ln.get_color(), alpha=0.15)
        ax.set_xlabel("N" if axis == "N" else "initial altitude (m)")
        ax.set_title(f"({tag})", fontsize=9)
        ax.set_ylim(0, 1)
        ax.legend(fontsize=6)
    axs[0][0].set_ylabel("max P(catch)")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path

"""Study `envelope`: flight performance (Fig 3, Section K) against the paper's numbers.
"""

from __future__ import annotations

from pathlib import Path

from stoop.envelope import UNITS, plot_envelope, summary
from stoop.paper import ENVELOPE, difference_text
from stoop.reproduce.markdown import Context
from stoop.species import BUILTIN

#: Why the numbers differ (written into report.json with the rows).
NOTES = (
    "Known causes (README, Validation): the spec's drag and power constants give a "
    "level top speed below the paper's and a dive terminal speed just under it; the "
    "paper's minimum level speeds lie below the stall speeds that c_l,max = 1.6 "
    "implies, so they cannot be met. The load factor 2.5 'excluding gravity' is read as "
    "L/W = 3.5. The paper's roll acceleration (~400 and ~1200 rad/s²) is one value for "
    "'3–6 m/s'; ours grows as v² over that band (compare the 3 and 6 m/s rows). "
    "Nothing was tuned."
)


def collect(ctx: Context, pngs: list[Path]) -> dict:
    """The study's section of report.json (and the Fig 3 PNG)."""
    rows = []
    for bird in ("falcon", "starling"):
        for k, v in summary(BUILTIN[bird]).items():
            p = ENVELOPE[bird].get(k)
            if p is None:
                continue
            lo, hi = p
            rows.append({"bird": bird, "quantity": k, "unit": UNITS[k], "paper": [lo, hi],
                         "ours": float(v),
                         "difference": difference_text(v, lo, hi, relative=True)})
    png = ctx.report_dir / "fig3-envelope.png"
    plot_envelope([BUILTIN["falcon"], BUILTIN["starling"]], png)
    pngs.append(png)
    return {"rows": rows, "figure": png.name, "notes": NOTES}


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    lines += ["## Flight envelope (Fig 3, Section K)", ""]
    lines += [
        "`stoop.envelope.summary` of the docs/model.md birds against the paper's numbers "
        "(`stoop.paper.ENVELOPE`); difference = ours minus the nearest end of the paper's "
        "range, relative.", "",
        "| bird | quantity | unit | paper | ours | difference |",
        "|---|---|---|---|---|---|",
    ]
    for r in sec["rows"]:
        lo, hi = r["paper"]
        ptxt = f"{lo:g}" if lo == hi else f"{lo:g}–{hi:g}"
        lines.append(f"| {r['bird']} | {r['quantity']} | {r['unit']} | {ptxt} | "
                     f"{r['ours']:.3g} | {r['difference']} |")
    lines += [
        "", f"![Fig 3]({sec['figure']})", "",
        sec["notes"], "",
    ]

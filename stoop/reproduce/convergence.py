"""Study `convergence`: Table 5 (Section L, Eq 100), dt against dt/10.
"""

from __future__ import annotations

import time

from stoop.converge import convergence_table
from stoop.model import Model, PreyMotion
from stoop.paper import TABLE5, TABLE5_DTS
from stoop.reproduce.markdown import Context, num


def collect(ctx: Context) -> dict:
    """The study's section of report.json: the paper's Table 5 and ours, per measure."""
    dts = ctx.convergence_dts
    model = Model(prey_motion=PreyMotion(motion="jinking"))
    t0 = time.perf_counter()
    whole = convergence_table(model, dts, catch_n=ctx.convergence_catch_n)
    first = convergence_table(model, dts, horizon=1.0)
    cost = time.perf_counter() - t0
    measures = []
    for m, paper in TABLE5.items():
        pv = dict(zip(TABLE5_DTS, paper, strict=True))
        measures.append({
            "measure": m, "paper": [pv.get(d) for d in dts],
            "whole": None if m not in whole else [whole[m].get(d) for d in dts],
            "first_1s": None if m not in first else [first[m].get(d) for d in dts],
        })
    return {"dts": list(dts), "measures": measures, "compute_s": cost, "setup": SETUP,
            "notes": NOTES}


#: What the table shows (written into report.json).
NOTES = ("The paper's column falls about tenfold per decade to dt = 1e-4. Ours does so over "
         "the first second; over the whole stoop a jinking path does not converge, because a "
         "jink that asks for a roll of nearly ±π is resolved by the sign of the roll error, "
         "which an O(dt) difference flips, after which the two paths separate (README, "
         "Validation).")
#: The engagement the table is computed for (written into report.json).
SETUP = ("`stoop.converge.convergence_table`: stoop from 800 m altitude and 600 m distance, "
         "N = 2.8, seed 1, jinking prey; e_dt of dt against dt/10. 'whole' compares up to "
         "the earliest end of the runs, '1 s' only the first second (`horizon=1`).")


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    dts = sec["dts"]
    lines += ["## Convergence of the integration (Table 5, Section L, Eq 100)", ""]
    lines += [sec["setup"], ""]
    head = " | ".join(f"e({d:g})" for d in dts)
    lines += [f"| measure | source | {head} |", "|---|---|" + "---|" * len(dts)]
    by = {}
    for m in sec["measures"]:
        by[m["measure"]] = m
        lines.append(f"| {m['measure']} | paper | "
                     + " | ".join(num(v, ".3g") for v in m["paper"]) + " |")
        for name, key in (("ours, whole stoop", "whole"), ("ours, first 1 s", "first_1s")):
            if m[key] is not None:
                lines.append(f"| | {name} | " + " | ".join(num(v, ".3g") for v in m[key])
                             + " |")
        if m["whole"] is None:
            lines.append("| | ours | not run (a batch statistic: `stoop converge --catch-n`; "
                         "too costly at dt = 1e-6 here) |" + " |" * (len(dts) - 1))
    lines += [
        "", f"(Computed in {sec['compute_s']:.0f} s.) {sec['notes']}", "",
    ]
    d = by.get("distance predator to prey (m)", {}).get("whole")
    if d is not None and 1e-4 in dts and 1e-5 in dts:
        a, b = d[dts.index(1e-4)], d[dts.index(1e-5)]
        if a is not None and b is not None:
            lines += [
                f"The paper's rise from e(1e-4) to e(1e-5) (it blames floating-point error) is "
                f"{'also' if b > a else 'not'} seen in our whole-stoop distance row "
                f"({a:.3g} -> {b:.3g} m).", "",
            ]

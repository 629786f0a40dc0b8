"""Study `convergence`: Table 5 (Section L, Eq 100), dt against dt/10.
"""

from __future__ import annotations

import time

from stoop.converge import convergence_table
from stoop.model import Model, PreyMotion
from stoop.paper import TABLE5, TABLE5_DTS
from stoop.reproduce.markdown import Context, num


def section(ctx: Context, lines: list[str]) -> None:
    dts = ctx.convergence_dts
    lines += ["## Convergence of the integration (Table 5, Section L, Eq 100)", ""]
    lines += [
        "`stoop.converge.convergence_table`: stoop from 800 m altitude and 600 m distance, "
        "N = 2.8, seed 1, jinking prey; e_dt of dt against dt/10. 'whole' compares up to the "
        "earliest end of the runs, '1 s' only the first second (`horizon=1`).", "",
    ]
    model = Model(prey_motion=PreyMotion(motion="jinking"))
    t0 = time.perf_counter()
    whole = convergence_table(model, dts, catch_n=ctx.convergence_catch_n)
    first = convergence_table(model, dts, horizon=1.0)
    cost = time.perf_counter() - t0
    head = " | ".join(f"e({d:g})" for d in dts)
    lines += [f"| measure | source | {head} |", "|---|---|" + "---|" * len(dts)]
    for m, paper in TABLE5.items():
        pv = dict(zip(TABLE5_DTS, paper, strict=True))
        lines.append(f"| {m} | paper | " + " | ".join(num(pv.get(d), ".3g") for d in dts) + " |")
        for name, tab in (("ours, whole stoop", whole), ("ours, first 1 s", first)):
            if m in tab:
                lines.append(
                    f"| | {name} | " + " | ".join(num(tab[m].get(d), ".3g") for d in dts) + " |"
                )
        if m not in whole:
            lines.append("| | ours | not run (a batch statistic: `stoop converge --catch-n`; "
                         "too costly at dt = 1e-6 here) |" + " |" * (len(dts) - 1))
    lines += [
        "", f"(Computed in {cost:.0f} s.) The paper's column falls about tenfold per decade "
        "to dt = 1e-4. Ours does so over the first second; over the whole stoop a jinking "
        "path does not converge, because a jink that asks for a roll of nearly ±π is resolved "
        "by the sign of the roll error, which an O(dt) difference flips, after which the two "
        "paths separate (README, Validation).", "",
    ]
    d = whole["distance predator to prey (m)"]
    if 1e-4 in d and 1e-5 in d:
        rise = d[1e-5] > d[1e-4]
        lines += [
            f"The paper's rise from e(1e-4) to e(1e-5) (it blames floating-point error) is "
            f"{'also' if rise else 'not'} seen in our whole-stoop distance row "
            f"({d[1e-4]:.3g} -> {d[1e-5]:.3g} m).", "",
        ]


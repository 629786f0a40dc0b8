"""Study `paired`: each Table 1 baseline against the reference path, engagement by
engagement.

The default side is the first n rows of the baseline's own directory (the run the report
analyses: the default kernel, on `--fast` where it was run so); the reference side is
``<baseline>-reference``, the same config, seed and strategies on the scalar kernel at
the fixed step (`stoop.reproduce.plan.resolve`). Both are read with
`stoop.store.prefix_rows`; the strategies are checked to be the same row by row. Reported:
both catch rates (Wilson), their paired difference with its McNemar interval
(`stoop.stats.paired_difference`), the share of identical outcomes, each side's outcome
counts and mean intercept speed, and the verdict by `RULE` (docs/validation.md's test
of the range-adaptive step).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from stoop.codes import CATCH
from stoop.config import Scenario
from stoop.errors import DataError
from stoop.reproduce.markdown import pct
from stoop.reproduce.plan import BASELINES, REFERENCE_SUFFIX, paired_n
from stoop.schema import OUTCOMES
from stoop.stats import paired_difference, wilson
from stoop.store import prefix_rows

#: Largest |difference of catch rates| that still agrees.
TOLERANCE = 0.01
AGREES, DIFFERS, CANNOT_TELL = "agrees", "differs", "cannot tell"
RULE = (
    "'agrees' when the 95 % McNemar interval of the paired difference of catch rates "
    f"(default − reference) contains 0 and |difference| < {TOLERANCE:g}; 'differs' when "
    "the interval excludes 0; 'cannot tell' otherwise (contains 0 but the difference is "
    f"{TOLERANCE:g} or more: too few engagements to tell)."
)


def agreement(d: float, lo: float, hi: float) -> str:
    """`RULE` applied to a paired difference and its interval."""
    if not lo <= 0.0 <= hi:
        return DIFFERS
    return AGREES if abs(d) < TOLERANCE else CANNOT_TELL


def _side(rows: np.ndarray, entry: dict) -> dict:
    catch = rows["outcome"] == CATCH
    v = rows["falcon_speed_at_min"][catch]
    return {"scenario": entry["name"], "kernel": entry["kernel"], "step": entry["step"],
            "catch_rate": list(wilson(int(catch.sum()), len(rows))),
            "outcomes": {o: int(np.sum(rows["outcome"] == k)) for k, o in enumerate(OUTCOMES)},
            "mean_intercept_speed": float(v.mean()) if len(v) else None,
            "steps_per_engagement": float(rows["n_steps"].mean())}


def pair(default: Scenario, reference: Scenario, n: int, entries: Mapping[str, dict],
         ) -> dict:
    """One baseline's paired check (status "not run" and why, when a side lacks rows)."""
    name = default.name
    row: dict = {"baseline": name, "reference": reference.name, "n": n}
    try:
        a, _, wall_a = prefix_rows(default.out / f"scenario={default.name}", n)
        b, _, wall_b = prefix_rows(reference.out / f"scenario={reference.name}", n)
    except DataError as exc:
        row.update(status="not run", why=str(exc))
        return row
    same = all(np.array_equal(a[k], b[k]) for k in ("index", "N", "altitude", "distance"))
    if not same:
        row.update(status="not comparable", why="the two sides' strategies differ")
        return row
    ca, cb = a["outcome"] == CATCH, b["outcome"] == CATCH
    d, lo, hi = paired_difference(ca, cb)
    row.update(
        status="compared", same_strategies=True,
        default=_side(a, entries[name]) | {"compute_s": wall_a},
        reference_path=_side(b, entries[reference.name]) | {"compute_s": wall_b},
        catch_difference=[d, lo, hi],
        same_outcome=float(np.mean(a["outcome"] == b["outcome"])),
        verdict=agreement(d, lo, hi),
    )
    return row


def collect(entries: Mapping[str, dict], scen: Mapping[str, Scenario], scale: int) -> dict:
    """The study's section of report.json."""
    n = paired_n(scale)
    rows = [pair(scen[b], scen[f"{b}{REFERENCE_SUFFIX}"], n, entries) for b in BASELINES]
    return {"n": n, "rows": rows, "rule": RULE, "tolerance": TOLERANCE}


def _kernel_step(side: dict) -> str:
    k, st = side["kernel"], side["step"]
    ident = ", ".join(k["identity"]) or str(k["name"])
    step = "fixed" if st["kind"] == "fixed" else f"adaptive (dt_far {st['dt_far']:g} s)"
    return f"{ident}, {step}"


def render(doc: dict, sec: dict, lines: list[str]) -> None:
    lines += ["## Paired check: the default path against the reference path", "",
              f"The first {sec['n']:,} engagements of each Table 1 baseline (the rows the report "
              "analyses) against the same strategies and seeds on the reference path (scalar "
              "kernel, fixed step), engagement by engagement.", "",
              "| baseline | n | default (kernel, step) | reference (kernel, step) | catch rate "
              "default | catch rate reference | difference [95 %, McNemar] | same outcome "
              "| verdict |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sec["rows"]:
        if r.get("status") != "compared":
            lines.append(f"| {r['baseline']} | — | {r['status']}: {r['why']} | | | | | | |")
            continue
        a, b = r["default"], r["reference_path"]
        d, lo, hi = r["catch_difference"]
        lines.append(
            f"| {r['baseline']} | {r['n']:,} | {_kernel_step(a)} | {_kernel_step(b)} | "
            f"{pct(*a['catch_rate'])} | {pct(*b['catch_rate'])} | {100 * d:+.2f} "
            f"[{100 * lo:+.2f}, {100 * hi:+.2f}] pts | {r['same_outcome']:.1%} | "
            f"{r['verdict']} |")
    lines += ["", f"Rule: {sec['rule']}", ""]

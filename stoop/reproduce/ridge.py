"""Is the optimum a point or a ridge? Split-halves of a scenario's GAM optimum.

The rows are split at random (fixed seed `SPLIT_SEED`, so a rerun on the same rows gives
the same halves) into two halves, `SPLITS` times; each half is fitted as the whole is
(`stoop.analysis.optima.analyze_scenario`). Reported: each half's optimum and region, how
far the argmax moves between the halves along each axis (in the units of the axis and as
a fraction of the sampled range in the fit's coordinates: log N on the default axis), and
which of the paper's point claims the rows determine (`RULE`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from stoop.analysis.axes import AxisScales
from stoop.analysis.dataset import load_scenario as load_rows
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import MAX_P_WIDTH, Settings, analyze_scenario
from stoop.analysis.region import RIDGE_FRACTION
from stoop.config import Scenario
from stoop.errors import DataError
from stoop.reproduce.verdict import overlaps
from stoop.store import open_results

#: Seed of the random halves (any fixed value: the halves are a function of the rows).
SPLIT_SEED = 20180423
#: Random splits into two halves.
SPLITS = 2
#: The argmax moves "little" when the halves differ by at most this fraction of the range.
MOVE_FRACTION = 0.1
AXES = ("N", "altitude", "distance")

RULE = (
    "a location (N*, altitude*, distance*) is determined at this n when the near-optimal "
    f"region of all rows spans less than {RIDGE_FRACTION:g} of the sampled range along it "
    f"and, in every split, the two halves' argmax differ by at most {MOVE_FRACTION:g} of "
    "that range (log N on the log-N axis); the intercept speed when the region's fitted "
    f"intercept speeds span less than {RIDGE_FRACTION:g} of the observed catch speeds, the "
    f"halves' speeds differ by at most {MOVE_FRACTION:g} of them, and every location is "
    f"determined; max P when its 95 % interval is at most {MAX_P_WIDTH:g} wide and the "
    "halves' intervals overlap. A point claim of the paper about an undetermined quantity "
    "can be neither confirmed nor refuted by these rows: only its region can."
)


def _half_summary(r: Any) -> dict:
    o = r.optimum
    reg = o.region
    return {
        "rows": r.n_rows, "N": o.N, "altitude": o.altitude, "distance": o.distance,
        "p": o.p, "p_lo": o.p_lo, "p_hi": o.p_hi, "intercept_speed": o.intercept_speed,
        "region": None if reg is None else {
            n: list(b) for n, b in zip(reg.names, reg.bounds, strict=True)},
    }


def split_halves(sc: Scenario, settings: Settings | None, entry: dict,
                 paper: dict[str, str] | None = None, splits: int = SPLITS) -> dict:
    """Fit `splits` random half-splits of `sc`'s rows; how far the optimum moves.

    `entry` is the scenario's report.json entry (its full-data region and interval);
    `paper` the paper's point claims it is set against (quantity -> the printed value).
    """
    settings = Settings() if settings is None else settings
    data = load_rows({"scenario": sc.name}, open_results(sc.out / sc.partition).files)
    n = data.n_rows
    scales = AxisScales(settings.N_scale)
    lo = scales.forward(np.array([[r[0] for r in data.ranges]]))[0]
    hi = scales.forward(np.array([[r[1] for r in data.ranges]]))[0]
    rng = np.random.default_rng(SPLIT_SEED)
    out: dict = {"seed": SPLIT_SEED, "splits": [], "rows": n, "rule": RULE,
                 "move_fraction": MOVE_FRACTION}
    for _ in range(splits):
        perm = rng.permutation(n)
        halves = []
        for idx in (np.sort(perm[: n // 2]), np.sort(perm[n // 2:])):
            sub = dataclasses.replace(
                data, X=data.X[idx], catch=data.catch[idx],
                speed=None if data.speed is None else data.speed[idx], warnings=[])
            try:
                with single_threaded_blas():
                    halves.append(analyze_scenario(sub, settings))
            except DataError as exc:
                out["error"] = str(exc)
                return out
        a, b = (_half_summary(h) for h in halves)
        ua = scales.forward(np.array([[a[k] for k in AXES]]))[0]
        ub = scales.forward(np.array([[b[k] for k in AXES]]))[0]
        moves = {k: {"abs": abs(a[k] - b[k]),
                     "fraction": float(abs(ua[i] - ub[i]) / (hi[i] - lo[i]))}
                 for i, k in enumerate(AXES)}
        if a["intercept_speed"] is not None and b["intercept_speed"] is not None:
            moves["intercept_speed"] = {"abs": abs(a["intercept_speed"] - b["intercept_speed"])}
        out["splits"].append({"halves": [a, b], "moves": moves,
                              "p_overlap": overlaps((a["p_lo"], a["p_hi"]),
                                                    (b["p_lo"], b["p_hi"]))})
    out["determined"] = determined(out, entry)
    for k, v in out["determined"].items():
        v["paper"] = (paper or {}).get(k)
    return out


def determined(res: dict, entry: dict) -> dict:
    """`RULE` applied: quantity -> {"determined": bool, "why": text}."""
    reg = entry.get("region") or {}
    spans = reg.get("spans") or {}
    o = entry["optimum"]
    out: dict = {}
    for k in AXES:
        if k == "altitude" and o.get("altitude_fixed"):
            continue
        span = spans.get(k)
        move = max(s["moves"][k]["fraction"] for s in res["splits"])
        ok = span is not None and span < RIDGE_FRACTION and move <= MOVE_FRACTION
        out[k] = {"determined": bool(ok), "region_span": span, "max_move_fraction": move}
    rs = reg.get("intercept_speed")
    sp = [s["moves"].get("intercept_speed", {}).get("abs") for s in res["splits"]]
    if rs is not None and all(v is not None for v in sp):
        width = rs["observed"][1] - rs["observed"][0]
        move = max(sp) / max(width, 1e-12)
        ok = (rs["span"] < RIDGE_FRACTION and move <= MOVE_FRACTION
              and all(v["determined"] for v in out.values()))
        out["intercept_speed"] = {"determined": bool(ok), "region_span": rs["span"],
                                  "max_move_fraction": move}
    width = o["p_hi"] - o["p_lo"]
    ok = width <= MAX_P_WIDTH and all(s["p_overlap"] for s in res["splits"])
    out["p"] = {"determined": bool(ok), "interval_width": width}
    return out

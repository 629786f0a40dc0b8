"""Sensitivity indices from a finished study (SALib), as a document, a table and a plot.

Morris (SALib ``analyze.morris``): per factor μ* (mean |elementary effect|), its 95 %
bootstrap interval, μ and σ. An elementary effect is the change of the output over one
grid step divided by the step as a fraction of the range, so μ* reads as the output's
change across the factor's whole range (linearised); for a reading (a categorical
factor) SALib's value is multiplied back by the step, so that μ* is the change from one
value to another. Sobol (SALib ``analyze.sobol``, no second order): S1 and ST with 95 %
bootstrap intervals.

An output that is undefined at some point (a flat profile has no peak N) drops the
trajectories (Morris) or base samples (Sobol) holding such a point; the count is
reported with the indices.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from stoop.sensitivity.study import Study

CONF_LEVEL = 0.95
#: The outputs the table and the plot show by default (the JSON has every output).
MAIN_OUTPUTS = ("peak_N", "centroid_N", "contrast", "catch_rate")


def _floats(a: Any) -> list[float | None]:
    arr = np.ma.filled(np.ma.asarray(a, dtype=float), np.nan)
    return [None if not math.isfinite(x) else float(x) for x in np.asarray(arr).ravel()]


def _clean(d: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if v is None or not math.isfinite(v) else v) for k, v in d.items()}


def indices(study: Study, X: np.ndarray, y: np.ndarray) -> tuple[list[dict[str, Any]], int]:
    """The indices of one output, strongest first, and the groups dropped for NaN."""
    spec = study.spec
    g = spec.group
    ok = np.isfinite(y).reshape(-1, g).all(axis=1)
    rows = np.repeat(ok, g)
    if not ok.any():
        return [], int(ok.size)
    problem = spec.problem()
    if spec.method == "morris":
        from SALib.analyze import morris

        r = morris.analyze(problem, X[rows], y[rows], num_resamples=spec.resamples,
                           conf_level=CONF_LEVEL, num_levels=spec.levels, seed=spec.seed)
        step = spec.levels / (2.0 * (spec.levels - 1))
        scale = np.array([step if f.categorical else 1.0 for f in spec.factors])
        cols = {k: np.ma.filled(np.ma.asarray(r[k], dtype=float), np.nan) * scale
                for k in ("mu_star", "mu_star_conf", "mu", "sigma")}
        rank = "mu_star"
    else:
        from SALib.analyze import sobol

        r = sobol.analyze(problem, y[rows], calc_second_order=False,
                          num_resamples=spec.resamples, conf_level=CONF_LEVEL, seed=spec.seed)
        cols = {k: np.asarray(r[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}
        rank = "ST"
    out = []
    for j, f in enumerate(spec.factors):
        row: dict[str, Any] = {"factor": f.key, "kind": "reading" if f.categorical else "number"}
        row.update({k: _floats(v[j])[0] for k, v in cols.items()})
        out.append(row)
    out.sort(key=lambda d: -(d[rank] if d[rank] is not None else -math.inf))
    return out, int((~ok).sum())


def document(study: Study, descriptions: dict[str, str] | None = None) -> dict[str, Any]:
    """Everything a report needs: the plan, the base point, and the indices per output
    once every point is done (`complete`)."""
    X, Y, done = study.collect()
    base = study.load(None)
    walls = [r["wall_s"] for r in study.records() if r is not None and "wall_s" in r]
    doc: dict[str, Any] = {
        "method": study.spec.method, "study": study.hash, "out": str(study.out),
        "n_points": study.n_points, "done": int(done.sum()),
        "complete": bool(done.all()),
        "factors": [f.resolved() for f in study.spec.factors],
        "strategy_set": study.spec.strategies.resolved(),
        "base": None if base is None else _clean(study.evaluator.outputs_of(base)),
        "point_wall_s": {"total": float(sum(walls)),
                         "median": float(np.median(walls)) if walls else None,
                         "max": float(max(walls)) if walls else None},
        "outputs": {},
    }
    if not doc["complete"]:
        return doc
    for name in study.evaluator.outputs:
        rows, dropped = indices(study, X, Y[name])
        doc["outputs"][name] = {
            "description": (descriptions or {}).get(name, name),
            "dropped_groups": dropped, "indices": rows,
            "range": _floats([np.nanmin(Y[name]), np.nanmax(Y[name])])
            if np.isfinite(Y[name]).any() else [None, None],
        }
    return doc


def plot_tornado(doc: dict[str, Any], path: Path, outputs: tuple[str, ...] = MAIN_OUTPUTS,
                 top: int = 15) -> Path:
    """One horizontal bar panel per output: the `top` factors by μ* (Morris, with its
    interval, σ as a dot) or by ST (Sobol, S1 inside it, both with intervals)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [o for o in outputs if o in doc["outputs"]]
    cols = min(2, len(shown))
    rows_ = -(-len(shown) // cols)
    fig, axes = plt.subplots(rows_, cols, figsize=(6.4 * cols, (0.3 * top + 1.5) * rows_),
                             squeeze=False)
    for ax in axes.flat[len(shown):]:
        ax.set_visible(False)
    morris = doc["method"] == "morris"
    for ax, name in zip(axes.flat, shown, strict=False):
        rows = doc["outputs"][name]["indices"][:top][::-1]
        y = np.arange(len(rows))
        labels = [r["factor"] for r in rows]

        def col(k: str, rows: list[dict[str, Any]] = rows) -> np.ndarray:
            return np.array([np.nan if r[k] is None else r[k] for r in rows])

        if morris:
            ax.barh(y, col("mu_star"), xerr=col("mu_star_conf"), color="#1f3b73",
                    ecolor="0.4", label="μ* (95 % CI)")
            ax.plot(col("sigma"), y, "o", color="#e07a1f", ms=4, label="σ")
            ax.set_xlabel(f"{name}: μ* over the factor's range")
        else:
            ax.barh(y, col("ST"), xerr=col("ST_conf"), color="#5aa9e6", ecolor="0.4",
                    label="ST")
            ax.barh(y, col("S1"), height=0.45, xerr=col("S1_conf"), color="#1f3b73",
                    ecolor="0.2", label="S1")
            ax.set_xlabel(f"{name}: Sobol index")
        ax.set_yticks(y, labels, fontsize=8)
        ax.axvline(0, color="0.6", lw=0.8)
        ax.set_title(f"{name}: {doc['outputs'][name]['description']}", fontsize=9)
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

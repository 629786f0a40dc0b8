"""PNG figures after the paper's Figs 4-6 (matplotlib, Agg backend, viridis)."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402

from stoop.analysis import AnalysisRun  # noqa: E402
from stoop.analysis.dataset import scenario_name  # noqa: E402
from stoop.analysis.optima import ScenarioResult  # noqa: E402
from stoop.errors import DataError  # noqa: E402

CMAP = "viridis"  # perceptually uniform and colour-blind safe


def _slug(labels: dict[str, str]) -> str:
    s = "_".join(f"{k}-{v}" for k, v in labels.items()) or "all"
    return re.sub(r"[^A-Za-z0-9._-]+", "_", s)


def _title(fig_name: str, r: ScenarioResult, width_in: float) -> str:
    """The figure's title, wrapped to the figure's width (a long scenario name was cut
    at both ends: "ig 5 · scenario=…")."""
    chars = max(int(width_in * 11), 30)  # ~11 characters of 10-pt text per inch
    return "\n".join(textwrap.wrap(f"{fig_name} · {scenario_name(r.labels)}", chars))


def _N_axis(r: ScenarioResult, set_scale) -> None:
    """Draw N on the scale it was fitted on (values stay N itself)."""
    if r.fit.get("N_scale") == "log":
        set_scale("log")


def fig4(r: ScenarioResult, path: Path) -> None:
    """Catch probability over distance × altitude at each Fig 4 N, optima marked."""
    n = max(len(r.fig4), 1)
    fig, axs = plt.subplots(
        1, n, figsize=(3.6 * n + 1, 3.8), squeeze=False, constrained_layout=True
    )
    alt, dist = r.grid["altitude"], r.grid["distance"]
    vmax = max(float(f["p"].max()) for f in r.fig4) if r.fig4 else 1.0
    mesh = None
    for ax, f in zip(axs[0], r.fig4, strict=False):
        mesh = ax.pcolormesh(dist, alt, f["p"], cmap=CMAP, vmin=0, vmax=vmax, shading="auto")
        a, d, _ = f["local_optimum"]
        # near-optimal regions (stoop.analysis.region): at this N (its local optimum's
        # interval), and the global region's slice through this N
        if f["p"].max() > f["region"].threshold > f["p"].min():
            ax.contour(dist, alt, f["p"], levels=[f["region"].threshold], colors="w",
                       linewidths=1.2)
        if f["p"].max() >= f["global_threshold"] > f["p"].min():
            ax.contour(dist, alt, f["p"], levels=[f["global_threshold"]], colors="gold",
                       linewidths=1.5, linestyles="--")
        ax.plot(d, a, "x", color="gold", ms=9, mew=2, label="optimum at this N")
        o = r.optimum
        ax.plot(
            o.distance,
            o.altitude,
            "*",
            color="gold",
            mec="k",
            ms=14,
            label=f"global optimum (N={o.N:.1f})",
        )
        ax.set_title(f"N = {f['N']:g}")
        ax.set_xlabel("horizontal distance (m)")
    axs[0][0].set_ylabel("initial altitude above prey (m)")
    from matplotlib.lines import Line2D

    handles, _ = axs[0][0].get_legend_handles_labels()
    handles += [Line2D([], [], color="w", lw=1.2, label="near-optimal at this N"),
                Line2D([], [], color="gold", lw=1.5, ls="--", label="global near-optimal region")]
    axs[0][0].legend(handles=handles, loc="lower right", fontsize=6, facecolor="0.6")
    if mesh is not None:
        fig.colorbar(mesh, ax=axs[0].tolist(), label="P(catch)")
    fig.suptitle(_title("Fig 4", r, 3.6 * n + 1), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig5(r: ScenarioResult, path: Path) -> None:
    """Max catch probability over intercept speed × N, with both optimum lines."""
    f = r.fig5
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    mesh = ax.pcolormesh(f["speed"], f["N"], f["p_max"], cmap=CMAP, shading="auto")
    fig.colorbar(mesh, ax=ax, label="max P(catch) over attack positions")
    ax.plot(f["best_speed_by_N"], f["N"], "-", color="w", lw=2, label="optimal speed for a given N")
    ax.plot(
        f["speed"],
        f["best_N_by_speed"],
        "--",
        color="orange",
        lw=2,
        label="optimal N for a given speed",
    )
    ax.plot(*f["optimum"][::-1], "*", color="gold", mec="k", ms=15, label="global optimum")
    ax.set_xlabel("falcon speed at intercept (m/s)")
    ax.set_ylabel("navigation constant N")
    _N_axis(r, ax.set_yscale)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(_title("Fig 5", r, 5.0), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig6(r: ScenarioResult, path: Path) -> None:
    """Maximum catch probability vs N and vs altitude, with 95 % intervals."""
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.8), constrained_layout=True)
    for ax, (key, xlabel) in zip(
        axs,
        [("N", "navigation constant N"), ("altitude", "initial altitude above prey (m)")],
        strict=True,
    ):
        c = r.fig6[key]
        ax.fill_between(
            c["x"], c["p_lo"], c["p_hi"], color="tab:blue", alpha=0.25, label="95 % interval"
        )
        ax.plot(c["x"], c["p"], color="tab:blue", label="max P(catch)")
        reg = r.optimum.region
        if reg is not None:  # where along this axis strategies cannot be told from the best
            lo, hi = dict(zip(reg.names, reg.bounds, strict=True))[key]
            ax.axvspan(lo, hi, color="gold", alpha=0.25, lw=0, label="near-optimal region")
            ax.axhline(reg.threshold, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("max P(catch) over the other axes")
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7)
        if key == "N":
            _N_axis(r, ax.set_xscale)
    fig.suptitle(_title("Fig 6", r, 9.0), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_plots(run: AnalysisRun, out: str | Path) -> list[Path]:
    """Write fig4/fig5/fig6 PNGs per scenario into ``out``; return the paths written.

    Raises
    ------
    DataError
        If ``out`` exists and is not a directory, or cannot be created.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError, PermissionError) as exc:
        raise DataError(f"--plot {str(out)!r}: cannot create the directory ({exc})") from None
    paths = []
    for r in run.scenarios:
        stem = _slug(r.labels)
        for name, fn in (("fig4", fig4), ("fig5", fig5), ("fig6", fig6)):
            if name == "fig5" and r.fig5 is None:
                continue
            p = out / f"{stem}-{name}.png"
            fn(r, p)
            paths.append(p)
    return paths


__all__ = ["fig4", "fig5", "fig6", "write_plots"]

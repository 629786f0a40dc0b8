"""`stoop analyze`: fit the catch GAMs of a results directory and report the optima."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from stoop.cli._app import app, console, console_err

ByOpt = Annotated[
    str | None,
    typer.Option(
        "--by",
        help="Comma-separated partition keys that define a scenario "
        "(default: all keys), e.g. prey,tau.",
        show_default=False,
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print a JSON document instead of tables.")]
PlotOpt = Annotated[
    Path | None,
    typer.Option(
        "--plot", help="Write Fig 4/5/6 PNGs per scenario into this directory.", show_default=False
    ),
]
BinsOpt = Annotated[int, typer.Option("--bins", min=4, max=60, help="Pooling cells per axis.")]
NScaleOpt = Annotated[
    str,
    typer.Option(
        "--N-scale",
        help="axes.N.scale: bin and smooth N on a log scale (default) or linear (the paper's).",
    ),
]
VerboseOpt = Annotated[
    bool, typer.Option("--verbose", "-v", help="Also print each fit's λ, criterion and edf.")
]
SplinesOpt = Annotated[
    int, typer.Option("--splines", min=4, max=12, help="B-splines per axis of the te smooth.")
]


@app.command()
def analyze(
    results: Annotated[
        Path, typer.Argument(help="Results directory written by `stoop sweep`.", show_default=False)
    ],
    by: ByOpt = None,
    as_json: JsonOpt = False,
    plot: PlotOpt = None,
    bins: BinsOpt = 40,
    splines: SplinesOpt = 8,
    n_scale: NScaleOpt = "log",
    verbose: VerboseOpt = False,
) -> None:
    """Fit binned logit te-GAMs per scenario; print optima, Fig 5 conditional optima, Fig 6."""
    from stoop.analysis import Settings, analyze_path  # heavy imports only when used
    from stoop.analysis.report import render, run_document

    keys = [k.strip() for k in by.split(",") if k.strip()] if by else None
    run = analyze_path(results, keys, Settings(bins=bins, n_splines=splines, N_scale=n_scale))
    for n in run.notes:
        console_err.print(f"note: {n}", highlight=False)
    for w in run.warnings + [w for r in run.scenarios for w in r.warnings]:
        console_err.print(f"[yellow]warning:[/] {w}", highlight=False)
    if plot is not None:
        from stoop.analysis.plots import write_plots

        for p in write_plots(run, plot):
            console_err.print(f"wrote {p}", highlight=False)
    if as_json:
        typer.echo(json.dumps(run_document(run), indent=2))
    else:
        render(run, console, verbose=verbose)

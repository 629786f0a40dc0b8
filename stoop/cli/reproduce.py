"""`stoop reproduce`: run the paper's studies at a chosen scale; write report.json and
REPORT.md (rendered from it).

Only parsing, progress lines and signal handling; the work is `stoop.reproduce`.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import tomllib
import typer

from stoop.cli._app import app, console, console_err
from stoop.cli._options import OutOpt, StopSignal, ThreadsOpt
from stoop.errors import ConfigError

ScaleOpt = Annotated[
    int,
    typer.Option(help="Engagements per baseline scenario (the Table 1 baselines and the "
                 "continuous-delay jinking baseline); robustness and mechanism scenarios get "
                 "a quarter of it, the paired check min(20000, scale)."),
]
ReportOpt = Annotated[
    Path | None,
    typer.Option(help="Where report.json, REPORT.md and the PNGs go (default: OUT/report)."),
]
OnlyOpt = Annotated[
    list[str] | None,
    typer.Option(help="Run only these studies: envelope, convergence, table1, continuous, "
                 "fig6, mechanisms, paired (repeat or comma-separate)."),
]
ReportOnlyOpt = Annotated[
    bool, typer.Option("--report-only", help="Run no sweep; report what the directory holds.")
]
InterleaveOpt = Annotated[
    bool,
    typer.Option("--interleave", help="One round robin over all scenarios (each advances by "
                 "the same fraction of its n) instead of the baselines first."),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", hidden=True, help="KEY=VALUE config override for every scenario "
                 "(tests: e.g. integration.t_max=2.0)."),
]
BinsOpt = Annotated[int | None, typer.Option(hidden=True, help="Analysis bins per axis.")]
SplinesOpt = Annotated[int | None, typer.Option(hidden=True, help="B-splines per axis.")]
NScaleOpt = Annotated[
    str, typer.Option("--N-scale", help="Analysis axes.N.scale: log (default) or linear.")
]
DtsOpt = Annotated[
    str | None, typer.Option(hidden=True, help="Convergence dts, comma-separated.")
]
FastOpt = Annotated[
    bool,
    typer.Option("--fast", help="Every scenario on the validated range-adaptive step "
                 "(stoop sweep --fast) where it is valid; the others on the fixed step, "
                 "named."),
]
DryRunOpt = Annotated[
    bool,
    typer.Option("--dry-run", help="Print each scenario's kernel, step, rows to do and "
                 "estimated wall time (timed on engagements of its own plan); run nothing."),
]
ReadingsOpt = Annotated[
    bool,
    typer.Option("--readings", help="Run the readings study instead (every reading of the "
                 "paper scored against its claims; writes readings.md)."),
]
ReadingsScaleOpt = Annotated[
    float,
    typer.Option(help="Readings study scale: 1 = 20 000 baseline and 5 000 other jinking "
                 "engagements, 200 (60) azimuths per N profile."),
]


def _overrides(items: list[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError("--set", item, "KEY=VALUE")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value
    return out


@app.command()
def reproduce(
    scale: ScaleOpt = 20000,
    out: OutOpt = Path("results-repro"),
    report: ReportOpt = None,
    only: OnlyOpt = None,
    threads: ThreadsOpt = None,
    report_only: ReportOnlyOpt = False,
    interleave: InterleaveOpt = False,
    set_: SetOpt = None,
    bins: BinsOpt = None,
    splines: SplinesOpt = None,
    dts: DtsOpt = None,
    n_scale: NScaleOpt = "log",
    readings: ReadingsOpt = False,
    readings_scale: ReadingsScaleOpt = 1.0,
    fast: FastOpt = False,
    dry_run: DryRunOpt = False,
) -> None:
    """Run the paper's studies through the sweep machinery and write a side-by-side report."""
    from stoop import reproduce as rp
    from stoop.analysis import Settings

    t0 = time.perf_counter()
    if readings:
        _readings(out, report, readings_scale, threads, report_only, _overrides(set_), t0)
        return
    studies = rp.parse_only(only)
    rp.check_scale(scale)
    ov = _overrides(set_)
    default = Settings()
    settings = Settings(bins=bins or default.bins, n_splines=splines or default.n_splines,
                        N_scale=n_scale)
    conv_dts = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
    if dts:
        try:
            conv_dts = tuple(float(x) for x in dts.split(","))
        except ValueError:
            raise ConfigError("--dts", dts, "comma-separated floats") from None
    stems = rp.needed(studies)
    for s in stems:  # every config error before anything is written
        sc = rp.resolve(s, scale, out, ov)
        why = rp.fast_or_fixed(sc)[1] if fast else None
        if why:
            console_err.print(f"note: {why}", highlight=False)
    if dry_run:
        _estimate([rp.resolve(s, scale, out, ov, fast) for s in stems], threads,
                  rp.chunk_limits(studies, scale))
        return
    with StopSignal() as stop:
        if not report_only:
            for p in rp.run_studies(
                studies, scale, out, threads=threads, overrides=ov, should_stop=stop,
                interleave=interleave, fast=fast,
            ):
                if p.interrupted:
                    break
                console.print(
                    f"{time.strftime('%H:%M:%S')} {p.scenario}: chunk {p.chunk + 1}/"
                    f"{p.n_chunks}, {p.engagements} engagements, {p.catches} catches, "
                    f"{p.wall_s:.0f} s",
                    highlight=False,
                )
    if stop():
        console_err.print("stopped; rerun the same command to resume. Writing the report of "
                          "what has finished.")
    command = "stoop " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    ctx = rp.Context(studies, scale, out, report or out / "report", command,
                     t0, ov, settings, conv_dts, fast=fast)
    path, pngs = rp.write_report(ctx)
    console.print(f"wrote {path.parent / 'report.json'}, {path} and {len(pngs)} PNG(s)")
    if stop():
        raise typer.Exit(stop.exit_code)


def _estimate(scenarios: list, threads: int | None, limits: dict[str, int]) -> None:
    """The plan of every scenario and its wall time, timed on its own engagements (a
    scenario in `limits` only its first chunks)."""
    from rich.table import Table

    from stoop.cli.sweep import _compiling_note, _fmt_time, _step_text
    from stoop.sweep import Sweep, calibrate

    t = Table(title="stoop reproduce: plan")
    for col in ("scenario", "kernel", "step", "to do", "estimate"):
        t.add_column(col, justify="right" if col in ("to do", "estimate") else "left")
    total = 0.0
    for kernel in sorted({sc.kernel for sc in scenarios}):
        _compiling_note(kernel)
    for sc in scenarios:
        sw = Sweep(sc, threads=threads, dry_run=True)
        limit = limits.get(sc.name)
        todo = (sw.todo_engagements if limit is None
                else sum(ch.size for ch in sw.todo if ch.id < limit))
        secs = todo / calibrate(sw.scenario, threads=threads, budget_s=2.0)[
            "engagements_per_s"] if todo else 0.0
        total += secs
        t.add_row(sc.name, sw.scenario.kernel, _step_text(sw.scenario), f"{todo:,}",
                  _fmt_time(secs))
    console.print(t)
    console.print(f"total: {_fmt_time(total)} of sweeps on this machine (each scenario timed "
                  "for ~2 s, so roughly +-30 %; the analysis and report come on top)",
                  highlight=False)


def _readings(out: Path, report: Path | None, scale: float, threads: int | None,
              report_only: bool, ov: dict[str, Any], t0: float) -> None:
    from stoop.reproduce import machine
    from stoop.reproduce import readings as rd

    if not (scale > 0 and scale == scale):
        raise ConfigError("--readings-scale", scale, "a number > 0")
    unknown = set(ov) - {"integration.t_max"}
    if unknown:
        raise ConfigError("--set", sorted(unknown), "only integration.t_max with --readings")
    plan = rd.StudyPlan(out=out, scale=scale, threads=threads,
                        t_max=ov.get("integration.t_max"))
    for row in plan.rows:
        plan.scenario(row)  # every config error before anything is written
    with StopSignal() as stop:
        if not report_only:
            for p in rd.run_study(plan, should_stop=stop):
                console.print(f"{time.strftime('%H:%M:%S')} {p.what}, {p.wall_s:.0f} s",
                              highlight=False)
    command = "stoop " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    path = (report or out / "report") / "readings.md"
    rd.write_markdown(plan, rd.collect(plan), path, command, time.perf_counter() - t0, machine())
    console.print(f"wrote {path}")
    if stop():
        console_err.print("stopped; rerun the same command to resume.")
        raise typer.Exit(stop.exit_code)

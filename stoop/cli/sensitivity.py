"""`stoop sensitivity`: Morris screening or Sobol indices of a config's assumptions.

Only parsing, progress lines, rendering and signals; the work is `stoop.sensitivity`.
"""

from __future__ import annotations

import json
import time
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from stoop.cli._app import app, console, console_err
from stoop.cli._options import JsonOpt, OutOpt, StopSignal, ThreadsOpt
from stoop.errors import ConfigError


class Method(str, Enum):
    morris = "morris"
    sobol = "sobol"


ConfigArg = Annotated[
    Path, typer.Argument(help="Config TOML: the base scenario plus an optional \\[sensitivity] "
                         "table (without it: the default factors, ±50 %).", show_default=False)
]
MethodOpt = Annotated[
    Method | None, typer.Option(help="Morris screening (default) or Sobol indices "
                                "(overrides sensitivity.method).")
]
ShardOpt = Annotated[
    str | None,
    typer.Option(metavar="I/M", help="Evaluate only the points p with p mod M = I (machine I "
                 "of M, e.g. a SLURM array on a shared --out); a run without it finishes "
                 "and analyses the study."),
]
TrajOpt = Annotated[int | None, typer.Option(help="Morris trajectories r (overrides the file).")]
SamplesOpt = Annotated[
    int | None, typer.Option(help="Sobol base samples, a power of 2 (overrides the file).")
]
AzimuthsOpt = Annotated[
    int | None, typer.Option(help="Azimuths per N and geometry of the strategy set.")
]
PlotOpt = Annotated[
    Path | None, typer.Option(help="Tornado plot PNG (default OUT/tornado.png).")
]
DryOpt = Annotated[
    bool, typer.Option("--dry-run", help="Check, print the plan and an estimate timed on the "
                       "base point; write nothing.")
]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress lines.")]
TopOpt = Annotated[int, typer.Option(help="Factors per output in the table and the plot.")]


def _fmt(x: Any, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _fmt_time(s: float) -> str:
    m, s = divmod(int(round(s)), 60)
    h, m = divmod(m, 60)
    return (f"{h}h " if h else "") + f"{m}m {s:02d}s"


def _plan_text(study: Any) -> str:
    sp = study.spec
    ev = study.evaluator
    it = ev.base.model.integration
    step = (f"fast step (dt_far {it.dt_far} s beyond {it.switch_distance} m, dt {it.dt} s)"
            if it.adaptive else f"fixed step dt {it.dt} s")
    size = (f"{sp.trajectories} trajectories × {sp.group} points" if sp.method == "morris"
            else f"{sp.samples} base samples × {sp.group} points")
    cats = sum(f.categorical for f in sp.factors)
    return (f"{sp.method}: {len(sp.factors)} factors ({cats} readings), {size} = "
            f"{study.n_points} points × {sp.strategies.size} engagements "
            f"({len(sp.strategies.N)} N × 2 stoops × {sp.strategies.azimuths} azimuths), "
            f"{ev.base.kernel} kernel, {step}; out {study.out}")


def _table(doc: dict[str, Any], name: str, top: int) -> tuple[str, Table | None, str]:
    """(heading, table or None when no index is defined, note) of one output."""
    o = doc["outputs"][name]
    lo, hi = o["range"]
    base = (doc["base"] or {}).get(name)
    heading = (f"[bold]{name}[/]: {o['description']} (base {_fmt(base)}; over the points "
               f"{_fmt(lo)} to {_fmt(hi)})")
    morris = doc["method"] == "morris"
    notes = []
    if o["dropped_groups"]:
        unit = "trajectories" if morris else "base samples"
        notes.append(f"{o['dropped_groups']} {unit} left out: the output is undefined at one "
                     "of their points (a flat profile has no peak)")
    if not o["indices"]:
        return heading, None, "; ".join(notes) or "no index"
    t = Table()
    heads = ("μ*", "±95 %", "μ", "σ") if morris else ("S1", "±95 %", "ST", "±95 %")
    keys = ("mu_star", "mu_star_conf", "mu", "sigma") if morris else (
        "S1", "S1_conf", "ST", "ST_conf")
    t.add_column("factor")
    for h in heads:
        t.add_column(h, justify="right")
    for r in o["indices"][:top]:
        t.add_row(r["factor"] + (" (reading)" if r["kind"] == "reading" else ""),
                  *(_fmt(r[k]) for k in keys))
    if len(o["indices"]) > top:
        notes.append(f"{len(o['indices']) - top} more factors in indices.json")
    return heading, t, "; ".join(notes)


@app.command()
def sensitivity(
    config: ConfigArg,
    method: MethodOpt = None,
    out: OutOpt = None,
    shard: ShardOpt = None,
    trajectories: TrajOpt = None,
    samples: SamplesOpt = None,
    azimuths: AzimuthsOpt = None,
    threads: ThreadsOpt = None,
    as_json: JsonOpt = False,
    plot: PlotOpt = None,
    top: TopOpt = 15,
    dry_run: DryOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Which assumptions drive the answer: global sensitivity of the N profile's peak, the
    high-minus-low stoop contrast and the catch rate, on the fast path with common random
    numbers. Resumable: rerun the same command (docs/sensitivity.md).

    Examples: `stoop sensitivity configs/sensitivity-jinking.toml`,
    `stoop sensitivity cfg.toml --method sobol --samples 64`,
    `stoop sensitivity cfg.toml --shard 3/8` (one of 8 machines on a shared --out).
    """
    from stoop.plan import Shard
    from stoop.sensitivity import load_study
    from stoop.sensitivity.evaluate import DESCRIPTIONS
    from stoop.sensitivity.results import document, plot_tornado

    if threads is not None and threads < 1:
        raise ConfigError("--threads", threads, "an integer >= 1")
    if out is not None and out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out), "a directory (this is a file)")
    sh = Shard.parse(shard) if shard is not None else None
    overrides = {"method": None if method is None else method.value,
                 "trajectories": trajectories, "samples": samples,
                 "strategies.azimuths": azimuths}
    study = load_study(config, overrides, out=out, threads=threads)
    study.check()
    say = (lambda *a: None) if quiet or as_json else (
        lambda text: console_err.print(text, highlight=False))
    say(_plan_text(study))
    _compiling_note(study, say)
    if dry_run:
        study.evaluator({})  # the first call loads the kernel: not a point's cost
        t0 = time.perf_counter()
        rec = study.evaluator({})
        wall = time.perf_counter() - t0
        todo = len(study.todo(sh))
        text = (f"base point {wall:.1f} s ({rec['outputs']['peak_N']:.3g} peak N); "
                f"{todo} points to do: about {_fmt_time(wall * todo)} on this machine "
                "(points differ in cost: with the continuous delay a point takes about 2.5 "
                "times as long)")
        if as_json:
            console.print_json(json.dumps({"plan": _plan_text(study), "todo": todo,
                                           "base_point_s": wall, "estimate_s": wall * todo}))
        else:
            console.print(text, highlight=False)
        return
    code = _run(study, sh, say)
    doc = document(study, DESCRIPTIONS)
    if doc["complete"]:
        from stoop.store import write_json_atomic

        write_json_atomic(study.out / "indices.json", doc)
        png = plot_tornado(doc, plot or study.out / "tornado.png", top=top)
        doc["plot"] = str(png)
    if as_json:
        console.print_json(json.dumps(doc))
    elif doc["complete"]:
        from stoop.sensitivity.results import MAIN_OUTPUTS

        for name in MAIN_OUTPUTS:
            if name in doc["outputs"]:
                heading, table, note = _table(doc, name, top)
                console.print(heading)
                if table is not None:
                    console.print(table)
                if note:
                    console.print(note, highlight=False)
        console.print(f"indices: {study.out / 'indices.json'}; tornado plot: {doc['plot']}",
                      highlight=False)
    else:
        console.print(f"{doc['done']} of {doc['n_points']} points done in {study.out}; the "
                      "other shards (or the same command without --shard) finish the study "
                      "and print the indices", highlight=False)
    if code:
        raise typer.Exit(code)


def _compiling_note(study: Any, say: Any) -> None:
    from stoop.fingerprint import kernel_id

    kernel = study.evaluator.base.kernel
    if kernel_id(kernel, compute=False) is None:
        say(f"compiling the {kernel} kernel (first run only: it is cached) ...")


def _run(study: Any, shard: Any, say: Any, log_every: float = 20.0) -> int:
    """Evaluate what is missing, with a progress line at most every `log_every` s."""
    todo = len(study.todo(shard))
    t0 = last = time.perf_counter()
    n = 0
    with StopSignal() as stop:
        for done in study.run(shard, should_stop=stop):
            now = time.perf_counter()
            if done.index is None:
                o = done.record["outputs"]
                say(f"base: peak N {_fmt(o['peak_N'])}, contrast {_fmt(o['contrast'])}, "
                    f"catch rate {_fmt(o['catch_rate'])} ({done.wall_s:.1f} s)")
                continue
            n += 1
            if now - last >= log_every or n == todo:
                eta = (now - t0) / n * (todo - n)
                say(f"point {n}/{todo}: {(now - t0) / n:.1f} s per point, "
                    f"{_fmt_time(now - t0)} so far, about {_fmt_time(eta)} to go")
                last = now
        if stop():
            say(f"{stop.name}: stopped after {n} of {todo} points; rerun the same command "
                "to resume")
            return stop.exit_code
    return 0

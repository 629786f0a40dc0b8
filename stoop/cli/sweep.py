"""`stoop sweep` and `stoop info`: run a scenario into a results directory, show one.

The commands only parse, render and handle signals; the work is `stoop.sweep.Sweep`.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import CancelledError
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn
from rich.table import Table

from stoop.cli._app import app, console, console_err
from stoop.cli._options import Kernel, OutOpt, Prey, StopSignal, ThreadsOpt
from stoop.config import Scenario, baseline_scenario, fast_scenario, load_scenario
from stoop.errors import ConfigError, DataError, RunError, StoopError
from stoop.kernel import OUTCOMES
from stoop.model import evasion_of, readings_of
from stoop.plan import Shard, ranges_text
from stoop.store import open_results
from stoop.sweep import Sweep, calibrate

ConfigArg = Annotated[
    Path | None,
    typer.Argument(
        help="Scenario TOML file; omit it to run configs/baseline-<prey>.toml.",
        show_default=False,
    ),
]
NOpt = Annotated[int | None, typer.Option("--n", help="Engagements (overrides the file).")]
PreyOverrideOpt = Annotated[
    Prey | None, typer.Option("--prey", help="Prey motion (overrides prey.motion).")
]
SeedOpt = Annotated[int | None, typer.Option(help="Scenario seed (overrides the file).")]
ChunkOpt = Annotated[int | None, typer.Option(help="Engagements per output file.")]
ShardOpt = Annotated[
    str | None,
    typer.Option(metavar="I/M", help="Run only this machine's share of the chunks: I/M runs "
                 "chunk c when c mod M = I, for machine I (0 <= I < M) of M machines."),
]
DryOpt = Annotated[
    bool, typer.Option("--dry-run", help="Print the plan and a timing estimate; write nothing.")
]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress, only the summary.")]
FreshOpt = Annotated[
    bool,
    typer.Option("--fresh", help="Discard results of a different config in the directory."),
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option(help="Run the chunks on this running Dask scheduler, tls://HOST:PORT or "
                 "tcp://HOST:PORT (output directory on a file system the workers share)."),
]
TlsCaOpt = Annotated[
    str | None, typer.Option("--tls-ca-file", help="With --scheduler tls://: the CA (PEM).")
]
TlsCertOpt = Annotated[
    str | None, typer.Option("--tls-cert", help="With --scheduler tls://: this client's "
                             "certificate (PEM; default from the Dask config).")
]
TlsKeyOpt = Annotated[
    str | None, typer.Option("--tls-key", help="With --scheduler tls://: the certificate's "
                             "key, unless it is in the --tls-cert file.")
]
LocalClusterOpt = Annotated[
    int | None,
    typer.Option("--local-cluster", metavar="WORKERS",
                 help="Run the chunks on a Dask LocalCluster of WORKERS worker processes."),
]
ReturnTablesOpt = Annotated[
    bool,
    typer.Option("--return-tables",
                 help="Dask workers send chunks back and this process writes them (no "
                      "shared file system needed)."),
]
AdaptiveOpt = Annotated[
    bool,
    typer.Option("--adaptive", help="Rounds of --n engagements each: the first over the box, "
                 "then half where the GAM's posterior puts the optimum, half over the box "
                 "(stoop.adaptive)."),
]
RoundsOpt = Annotated[
    int, typer.Option("--rounds", metavar="ROUNDS", help="With --adaptive: at most ROUNDS rounds.")
]
TargetCiOpt = Annotated[
    float,
    typer.Option("--target-ci", metavar="WIDTH",
                 help="With --adaptive: stop once the 95 % interval of max P is "
                 "narrower than WIDTH (and the argmax draws agree on the optimum)."),
]
RegretOpt = Annotated[
    float,
    typer.Option("--regret", help="With --adaptive: the draws also agree when the posterior "
                 "median regret of the fitted optimum over the supported region is at most "
                 "this (docs/analysis.md)."),
]
KernelOpt = Annotated[
    Kernel | None,
    typer.Option("--kernel", help="Batch kernel (overrides run.kernel): scalar, or lanes, "
                 "W engagements per thread at once, ~4x faster, same statistics, other last "
                 "bits (README, 'Kernels')."),
]
FastOpt = Annotated[
    bool,
    typer.Option("--fast", help="The validated range-adaptive step: dt_far = 1e-3 s while "
                 "the birds are at least 50 m apart, then the config's dt (enters the config "
                 "hash; refused, with the reason, where it is not valid). README, 'Run times'."),
]
LogEveryOpt = Annotated[
    float, typer.Option(hidden=True, help="Seconds between plain log lines (no TTY).")
]


def resolve_scenario(
    config: Path | None,
    n: int | None = None,
    prey: Prey | str | None = None,
    seed: int | None = None,
    out: Path | None = None,
    chunk: int | None = None,
    kernel: Kernel | str | None = None,
    fast: bool = False,
) -> Scenario:
    """The scenario of a config file (or the prey's baseline) with the CLI overrides."""
    if out is not None and out.exists() and not out.is_dir():  # else an inner path is named
        raise ConfigError("--out", str(out), "a results directory (this is a file)")
    prey_value = prey.value if isinstance(prey, Prey) else prey
    overrides = {"n": n, "seed": seed, "chunk": chunk, "out": None if out is None else str(out)}
    overrides["kernel"] = kernel.value if isinstance(kernel, Kernel) else kernel
    overrides["prey.motion"] = prey_value
    if config is None:
        if prey_value is None:
            raise ConfigError("CONFIG", None, "give a scenario TOML file or --prey")
        scenario = baseline_scenario(prey_value, overrides)
    else:
        scenario = load_scenario(config, overrides)
    return fast_scenario(scenario) if fast else scenario


def _fmt_time(s: float) -> str:
    if s != s or s == float("inf"):
        return "?"
    s = int(round(s))
    d, s = divmod(s, 86400)
    h, s = divmod(s, 3600)
    m, s = divmod(s, 60)
    return (f"{d}d " if d else "") + (f"{h}h " if d or h else "") + f"{m}m {s:02d}s"


def _resume_command() -> str:
    args = [a for a in sys.argv[1:] if a != "--fresh"]
    return "stoop " + " ".join(shlex.quote(a) for a in args)


class _Tally:
    """Session counters for progress and the summary."""

    def __init__(self, total: int, already: int) -> None:
        self.total, self.already = total, already
        self.done = 0  # computed this session (rates, progress)
        self.steps = 0
        self.outcomes = [0] * len(OUTCOMES)  # of computed rows (the live catch rate)
        self.saved = [0] * len(OUTCOMES)  # of rows in chunk files written this session
        self._pending: dict[int, list[int]] = {}  # per chunk, until its file is written
        self.t0 = time.perf_counter()
        # the ETA's clock starts after the first kernel call, which may load (or compile)
        # the kernel and runs a small batch: (time it ended, its engagements, its steps)
        self.first_call: tuple[float, int, int] | None = None

    def add(self, rep: Any) -> None:
        if self.first_call is None:
            self.first_call = (time.perf_counter(), rep.engagements, rep.steps)
        self.done += rep.engagements
        self.steps += rep.steps
        self.outcomes = [a + b for a, b in zip(self.outcomes, rep.outcomes, strict=True)]
        pend = self._pending.setdefault(rep.chunk, [0] * len(OUTCOMES))
        pend[:] = [a + b for a, b in zip(pend, rep.outcomes, strict=True)]
        if rep.path:  # the chunk is committed: its rows are saved
            done = self._pending.pop(rep.chunk)
            self.saved = [a + b for a, b in zip(self.saved, done, strict=True)]

    @property
    def saved_n(self) -> int:
        return sum(self.saved)

    @property
    def unsaved_n(self) -> int:
        """Rows computed but dropped with their unfinished chunk (a stop)."""
        return sum(sum(v) for v in self._pending.values())

    @property
    def wall(self) -> float:
        return time.perf_counter() - self.t0

    def fields(self) -> dict[str, str]:
        wall = max(self.wall, 1e-9)
        rate = self.done / wall
        left = self.total - self.already - self.done
        catch = self.outcomes[0] / self.done if self.done else float("nan")
        eta = "ETA: timing the first batch"
        if self.first_call is not None and self.done > self.first_call[1]:
            t1, n1, _ = self.first_call
            eta_rate = (self.done - n1) / max(time.perf_counter() - t1, 1e-9)
            eta = f"ETA {_fmt_time(left / eta_rate)}"
        return {
            "rate": f"{rate:,.1f} eng/s",
            "steps": f"{self.steps / wall:.3g} steps/s",
            "eta": eta,
            "catch": f"catch {catch:.1%}" if self.done else "catch -",
        }


def _step_text(sc: Scenario) -> str:
    it = sc.model.integration
    if it.adaptive:
        return (f"range-adaptive: dt_far {it.dt_far:g} s while the birds are at least "
                f"{it.switch_distance:g} m apart, then dt {it.dt:g} s")
    return f"fixed, dt {it.dt:g} s"


def _threads_text(threads: int | None) -> str:
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        return f"{most} (all this machine offers; --threads to change)"
    if threads > most:
        return f"{most} (--threads {threads}, but this machine offers {most})"
    return f"{threads}"


def _estimate_text(calib: dict[str, float], todo: int) -> str:
    rate = calib["engagements_per_s"]
    return (f"{_fmt_time(todo / rate)} wall for {todo:,} engagements "
            f"({calib['engagements']:,} timed: {rate:,.1f} eng/s, {calib['ns_per_step']:.0f} "
            f"ns/step, +-{calib['rel_error']:.0%} at 95 %; compilation not included)")


def _print_plan(sw: Sweep, calib: dict[str, float] | None,
                fast: dict[str, Any] | None = None) -> None:
    sc = sw.scenario
    t = Table(title=f"sweep plan: {sc.name}", show_header=False, box=None)
    todo = sw.todo_engagements
    rows = [
        ("output", str(sc.out / sc.partition)),
        ("config hash", sw.identity["config_hash"][:16]),
        ("kernel", f"{sc.kernel}, {sw.identity['kernel_id']} (identity by behaviour)"),
        ("step", _step_text(sc)),
        ("threads", _threads_text(sw.threads)),
        ("engagements", f"{sc.n:,} (seed {sc.seed})"),
        ("chunks", f"{sc.n_chunks} of {sc.chunk:,}; shard {sw.shard}: {len(sw.chunks)}"),
        ("finished", f"{len(sw.done)} chunks ({ranges_text([c.id for c in sw.done])})"),
        ("to do", f"{len(sw.todo)} chunks, {todo:,} engagements"),
    ]
    if calib:
        rows.append(("estimate", _estimate_text(calib, todo)))
    if fast is not None:
        rows.append(("with --fast", fast["text"]))
    for k, v in rows:
        t.add_row(f"[bold]{k}[/]", v)
    console.print(t)


def _print_summary(sw: Sweep, tally: _Tally, stop: StopSignal) -> None:
    saved = tally.saved_n
    t = Table(title="outcomes saved this session")
    t.add_column("outcome")
    t.add_column("count", justify="right")
    t.add_column("fraction", justify="right")
    for name, cnt in zip(OUTCOMES, tally.saved, strict=True):
        t.add_row(name, f"{cnt:,}", f"{cnt / saved:.2%}" if saved else "-")
    console.print(t)
    wall = max(tally.wall, 1e-9)
    kfrac = sw.kernel_s / wall
    console.print(
        f"{saved:,} engagements saved in {_fmt_time(wall)} ({tally.done / wall:,.1f} eng/s "
        f"computed, {tally.steps / wall:.3g} steps/s, kernel {kfrac:.1%} of wall); "
        f"{len(sw.written)} chunk files written to {sw.scenario.out / sw.scenario.partition}",
        highlight=False,
    )
    first = tally.first_call
    if first and first[0] - tally.t0 > max(5.0, 0.1 * wall) and tally.done > first[1]:
        # the first call loads the kernel, or compiles it on a checkout's first run
        t1, n1, st1 = first
        s1 = t1 - tally.t0
        rest = max(wall - s1, 1e-9)
        console.print(
            f"of which the first kernel call ({n1:,} engagements), which loaded or compiled "
            f"the kernel, took {_fmt_time(s1)}; after it: {(tally.done - n1) / rest:,.1f} "
            f"eng/s, {(tally.steps - st1) / rest:.3g} steps/s", highlight=False)
    if sw.by_others:  # claims: another sweep of this directory computed these
        console.print(
            f"{len(sw.by_others)} chunks ({sum(c.size for c in sw.by_others):,} engagements) "
            "were computed by other processes sharing this directory", highlight=False,
        )
    if tally.unsaved_n:
        console.print(
            f"{tally.unsaved_n:,} engagements of the unfinished chunk were computed but not "
            "saved (not counted above; the resumed run computes them again)",
            highlight=False,
        )
    if sw.interrupted:
        console.print(
            f"[yellow]stopped by {stop.name}[/]: {len(sw.todo)} chunks "
            f"of this shard left, nothing half-written. Resume with:\n  {_resume_command()}",
            highlight=False,
        )
    elif sw.complete:
        console.print("[green]dataset complete[/] (manifest written)")
    else:
        console.print(f"shard {sw.shard} done; other shards still have chunks to run")


def _consume(sw: Sweep, stop: StopSignal, tally: _Tally, quiet: bool, plain: bool,
             log_every: float, run: Callable[[StopSignal], Iterator[Any]]) -> None:
    """Drive the sweep generator, rendering progress (rich bar, plain lines or nothing)."""
    if quiet or not sw.todo:
        for rep in run(stop):
            tally.add(rep)
    elif plain or not console_err.is_terminal:
        last = time.perf_counter()
        for rep in run(stop):
            tally.add(rep)
            if time.perf_counter() - last >= log_every or (rep.path and not sw.todo):
                last = time.perf_counter()
                f = tally.fields()
                done = tally.already + tally.done
                console_err.print(
                    f"{time.strftime('%Y-%m-%d %H:%M:%S')} {done:,}/{tally.total:,} "
                    f"engagements ({done / tally.total:.1%}), {f['rate']}, {f['steps']}, "
                    f"{f['catch']}, {f['eta']}",
                    highlight=False,
                )
    else:
        columns = (
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[rate]} {task.fields[steps]} {task.fields[catch]} "
                       "{task.fields[eta]}"),
        )
        with Progress(*columns, console=console_err) as prog:
            task = prog.add_task(
                sw.scenario.name, total=tally.total, completed=tally.already, **tally.fields()
            )
            for rep in run(stop):
                tally.add(rep)
                prog.update(task, advance=rep.engagements, **tally.fields())


def _sampling_text(key: str, value: Any) -> str:
    if key == "adaptive":  # an adaptive round: its plan, not its 100 focus points
        if not value["points"]:  # round 0: the scenario's own design, nothing focused
            return f"adaptive round {value['round']} (the scenario's own design, none focused)"
        return (f"adaptive round {value['round']} ({len(value['points'])} focus points, "
                f"{value['fraction']:g} focused, half-width {value['half_width']:g})")
    return f"{key} {value}"


def _manifest_text(manifest: bool, missing: int) -> str:
    """Whether the sweep finished, said so that it cannot contradict the chunk count."""
    if not manifest:
        return "not written: the sweep has not finished"
    if missing:
        return (f"written when the sweep finished, but {missing} chunk(s) are missing now: "
                "rerun the sweep to recompute them")
    return "written: the sweep finished and every chunk is present"


def _kernel_text(k: dict[str, Any]) -> str:
    if k["current"] is None:
        return f"{k['hash']} (this checkout's kernel not fingerprinted yet: a sweep does it)"
    if k["same"]:
        return f"{k['hash']} (this kernel)"
    if k["equivalent"]:
        return f"{k['hash']} (proven equivalent to this kernel {k['current']}, stoop.compat)"
    return f"{k['hash']} (not this kernel {k['current']}: cannot be resumed here)"


def _print_notes(sw: Sweep) -> None:
    lines = ([sw.kernel_note] if sw.kernel_note else []) + list(sw.store.notes)
    for line in lines:
        console_err.print(f"note: {line}", highlight=False)


def _execute(sw: Sweep, quiet: bool, plain: bool, log_every: float,
             run: Callable[[StopSignal], Iterator[Any]] | None = None) -> int:
    tally = _Tally(sum(c.size for c in sw.chunks), sum(c.size for c in sw.done))
    _print_notes(sw)
    if sw.removed:
        console_err.print(f"removed {len(sw.removed)} stray temporary files of a killed run")
    for line in sw.set_aside:
        console_err.print(f"[yellow]damaged chunk set aside, to be rerun:[/] {line}",
                          highlight=False)
    with StopSignal() as stop:
        try:
            _consume(sw, stop, tally, quiet, plain, log_every, run or sw.run)
        except KeyboardInterrupt:
            console_err.print(
                "\ninterrupted at once: the unfinished chunk was dropped, nothing half-written."
                f" Resume with:\n  {_resume_command()}",
                highlight=False,
            )
            return 130
    for line in getattr(sw.store, "finalize_set_aside", []):  # found before the manifest
        console_err.print(f"[yellow]damaged chunk set aside before the manifest:[/] {line}; "
                          "rerun the same command to recompute it", highlight=False)
    _print_summary(sw, tally, stop)
    return stop.exit_code if sw.interrupted else 0


@app.command()
def sweep(
    config: ConfigArg = None,
    n: NOpt = None,
    prey: PreyOverrideOpt = None,
    seed: SeedOpt = None,
    out: OutOpt = None,
    threads: ThreadsOpt = None,
    chunk: ChunkOpt = None,
    shard: ShardOpt = None,
    dry_run: DryOpt = False,
    quiet: QuietOpt = False,
    fresh: FreshOpt = False,
    scheduler: SchedulerOpt = None,
    local_cluster: LocalClusterOpt = None,
    return_tables: ReturnTablesOpt = False,
    adaptive: AdaptiveOpt = False,
    rounds: RoundsOpt = 6,
    target_ci: TargetCiOpt = 0.05,
    regret: RegretOpt = 0.01,
    kernel: KernelOpt = None,
    fast: FastOpt = False,
    log_every: LogEveryOpt = 30.0,
    tls_ca_file: TlsCaOpt = None,
    tls_cert: TlsCertOpt = None,
    tls_key: TlsKeyOpt = None,
) -> None:
    """Run a scenario into a partitioned Parquet dataset; rerun the same command to resume.

    Examples: `stoop sweep configs/quick.toml`, `stoop sweep --prey jinking --n 1000000`,
    `stoop sweep configs/baseline-smooth.toml --shard 3/16`,
    `stoop sweep configs/quick.toml --local-cluster 4 --threads 2` (Dask; --threads per worker).
    """
    _check_executor(scheduler, local_cluster, return_tables, shard)
    tls = {"ca_file": tls_ca_file, "cert": tls_cert, "key": tls_key}
    if scheduler is None and any(tls.values()):
        flag = next(f"--tls-{k.replace('_', '-')}" for k, v in tls.items() if v)
        raise ConfigError(flag, next(v for v in tls.values() if v),
                          "only with --scheduler tls://HOST:PORT")
    scenario = resolve_scenario(config, n, prey, seed, out, chunk, kernel, fast)
    sh = Shard.parse(shard) if shard is not None else Shard()
    if threads is not None and threads < 1:
        raise ConfigError("--threads", threads, "an integer >= 1")
    if adaptive:
        other = shard or scheduler or local_cluster
        code = _execute_adaptive(scenario, threads, fresh, quiet, log_every, rounds, target_ci,
                                 regret, other=other, dry_run=dry_run)
        if code:
            raise typer.Exit(code)
        return
    if dry_run:
        _compiling_note(scenario.kernel)
        sw = Sweep(scenario, threads=threads, shard=sh, fresh=fresh, dry_run=True)
        calib = calibrate(sw.scenario, threads=threads) if sw.todo else None
        _print_notes(sw)
        _print_plan(sw, calib, _fast_estimate(sw, threads) if sw.todo else None)
        return
    if scheduler is not None or local_cluster is not None:
        code = _execute_dask(scenario, threads, fresh, quiet, log_every, scheduler,
                             local_cluster, return_tables, tls)
    else:
        if not quiet:
            _compiling_note(scenario.kernel)
        sw = Sweep(scenario, threads=threads, shard=sh, fresh=fresh)
        if not quiet:
            _print_plan(sw, None)
        code = _execute(sw, quiet, plain=False, log_every=log_every)
    if code:
        raise typer.Exit(code)


def _compiling_note(kernel: str) -> None:
    """Say so before a kernel compiles (minutes on two cores): a silent wait reads as a hang."""
    from stoop.fingerprint import kernel_id

    if kernel_id(kernel, compute=False) is None:
        console_err.print(f"compiling the {kernel} kernel (first run only: it is cached) ...",
                          highlight=False)


def _fast_estimate(sw: Sweep, threads: int | None) -> dict[str, Any] | None:
    """What `--fast` would take, timed like the plan's estimate; None when it is on."""
    sc = sw.scenario
    if sc.model.integration.adaptive:
        return None
    try:
        fast = fast_scenario(sc)
    except ConfigError as exc:
        return {"text": f"not valid here ({exc.allowed})"}
    calib = calibrate(replace(fast, kernel=sc.kernel), threads=threads)
    return {"text": _estimate_text(calib, sw.todo_engagements), "calib": calib}


def _execute_adaptive(scenario: Scenario, threads: int | None, fresh: bool, quiet: bool,
                      log_every: float, rounds: int, target_ci: float, regret: float,
                      other: Any, dry_run: bool = False) -> int:
    """Run the rounds of an adaptive sweep (`stoop.adaptive`), one ordinary sweep each."""
    from stoop import adaptive as ad

    if other:
        raise ConfigError("--adaptive", True, "not with --shard, --scheduler or "
                          "--local-cluster: rounds depend on the rounds before them")
    settings = ad.AdaptiveSettings(rounds=rounds, target_ci=target_ci, regret=regret)
    if dry_run or not quiet:
        _compiling_note(scenario.kernel)
        calib = calibrate(scenario, threads=threads, budget_s=3.0 if dry_run else 1.0)
        per = scenario.n / calib["engagements_per_s"]
        console.print(
            f"adaptive plan: {scenario.kernel} kernel, step {_step_text(scenario)}, threads "
            f"{_threads_text(threads)}; up to {rounds} rounds of {scenario.n:,} engagements, "
            f"about {_fmt_time(per)} each ({calib['engagements_per_s']:,.1f} eng/s timed on "
            f"round 0's uniform plan; focused rounds differ), at most {_fmt_time(rounds * per)}"
            " (it stops when converged)", highlight=False)
        if dry_run:
            return 0
    codes = []

    def run_round(sc: Scenario) -> bool:
        sw = Sweep(sc, threads=threads, fresh=fresh)
        if not quiet:
            _print_plan(sw, None)
        codes.append(_execute(sw, quiet, plain=False, log_every=log_every))
        return codes[-1] == 0 and not sw.interrupted

    post = None
    for r, _, post in ad.run(scenario, settings, run_round):
        lo, hi = post.ci
        x = post.x_hat
        console.print(
            f"round {r}: {post.n_rows:,} rows; optimum N {x[0]:.3g}, altitude {x[1]:.0f} m, "
            f"distance {x[2]:.0f} m; max P {post.p_hat:.3f}, 95 % [{lo:.3f}, {hi:.3f}] "
            f"(width {hi - lo:.3f}, target {target_ci:g}); argmax draws agreeing "
            f"{post.agree_share:.0%}, "
            + (f"median regret {post.regret:.3f} (target {regret:g})" if post.regret == post.regret
               else "median regret not computed (the fitted optimum is not supported by the "
                    "raw catch rate around it)")
            + ("  [green]converged[/]" if post.converged(settings) else ""),
            highlight=False,
        )
    if codes and codes[-1]:
        return codes[-1]
    if post is not None and not post.converged(settings):
        console.print(f"stopped after {rounds} rounds without reaching the target")
    return 0


def _check_executor(scheduler: str | None, local_cluster: int | None, return_tables: bool,
                    shard: str | None) -> None:
    """Refuse executor flags that contradict each other (exit 2 before anything is written)."""
    dask_flag = "--scheduler" if scheduler is not None else "--local-cluster"
    if scheduler is not None and local_cluster is not None:
        raise ConfigError("--local-cluster", local_cluster, "not with --scheduler: pick one")
    if local_cluster is not None and local_cluster < 1:
        raise ConfigError("--local-cluster", local_cluster, "an integer >= 1 (worker processes)")
    if scheduler is None and local_cluster is None:
        if return_tables:
            raise ConfigError("--return-tables", True, "only with --scheduler or --local-cluster")
        return
    if shard is not None:
        raise ConfigError(
            "--shard", shard, f"not with {dask_flag}: the Dask cluster shares out every chunk "
            "itself (use --shard for SLURM arrays, a Dask cluster instead of them)"
        )
    if importlib.util.find_spec("distributed") is None:
        raise ConfigError(
            dask_flag, scheduler or local_cluster,
            "needs dask[distributed]: pip install 'stoop[dask]'",
        )


def _execute_dask(scenario: Scenario, threads: int | None, fresh: bool, quiet: bool,
                  log_every: float, scheduler: str | None, local_cluster: int | None,
                  return_tables: bool, tls: dict[str, str | None] | None = None) -> int:
    """Render a sweep on a Dask cluster (`stoop.distributed.cluster_sweep` does the work)."""
    try:
        return _run_dask(scenario, threads, fresh, quiet, log_every, scheduler, local_cluster,
                         return_tables, tls or {})
    except StoopError:
        raise
    except (Exception, CancelledError) as exc:  # the cluster went away under the run
        if not type(exc).__module__.startswith(("distributed", "tornado", "asyncio",
                                                "concurrent")):
            raise
        first = (str(exc).strip().splitlines() or [""])[0][:200]
        raise RunError(
            f"the Dask cluster {scheduler or 'LocalCluster'} failed mid-run "
            f"({type(exc).__name__}: {first}); chunks already written are kept and nothing "
            "is half-written: restart the cluster and rerun the same command to resume"
        ) from None


def _run_dask(scenario: Scenario, threads: int | None, fresh: bool, quiet: bool,
              log_every: float, scheduler: str | None, local_cluster: int | None,
              return_tables: bool, tls: dict[str, str | None]) -> int:
    from stoop import distributed as sd

    security = sd.tls_security(scheduler, **tls)
    warning = sd.plain_tcp_warning(scheduler) if scheduler else None
    if warning:
        console_err.print(f"[yellow]warning:[/] {warning}", highlight=False)
    with sd.cluster_sweep(scenario, threads=threads, fresh=fresh, scheduler=scheduler,
                          local_cluster_workers=local_cluster, return_tables=return_tables,
                          security=security) as dsw:
        sw = dsw.sweep
        if not quiet:
            _print_plan(sw, None)
        if sw.todo:
            t0 = time.perf_counter()
            workers = dsw.warm_up()
            if not quiet:
                w0, each = workers[0], ", ".join(f"{w['warm_s']:.1f}" for w in workers)
                console_err.print(
                    f"{len(workers)} Dask workers ({dsw.client.scheduler.address}): numba "
                    f"{w0['threads']} threads each, {w0['layer']} layer; kernel ready in "
                    f"{time.perf_counter() - t0:.1f} s (per worker "
                    f"{each} s)",
                    highlight=False,
                )
        code = _execute(sw, quiet, plain=False, log_every=log_every, run=dsw.run)
        if dsw.removed:
            console_err.print(f"removed {len(dsw.removed)} temporary files of killed workers")
    return code


@app.command("worker", hidden=True)
def worker(
    config: Annotated[Path, typer.Argument(help="Scenario TOML file.")],
    out: OutOpt = None,
    threads: ThreadsOpt = None,
    shard: ShardOpt = None,
    log_every: LogEveryOpt = 60.0,
) -> None:
    """Cluster worker: one shard from SLURM_ARRAY_TASK_ID/COUNT, plain logs, SIGTERM = stop."""
    if shard is None:
        try:
            shard = f"{os.environ['SLURM_ARRAY_TASK_ID']}/{os.environ['SLURM_ARRAY_TASK_COUNT']}"
        except KeyError:
            raise ConfigError(
                "--shard", None, "I/M, or run inside a SLURM array (SLURM_ARRAY_TASK_ID/COUNT)"
            ) from None
    scenario = resolve_scenario(config, out=out)
    if threads is None and "SLURM_CPUS_PER_TASK" in os.environ:
        threads = int(os.environ["SLURM_CPUS_PER_TASK"])
    sw = Sweep(scenario, threads=threads, shard=Shard.parse(shard))
    console_err.print(
        f"worker {os.getpid()}: {scenario.name} shard {sw.shard}, {len(sw.todo)} chunks to do, "
        f"{len(sw.done)} already finished, threads {threads or 'all'}",
        highlight=False,
    )
    code = _execute(sw, quiet=False, plain=True, log_every=log_every)
    if code:
        raise typer.Exit(code)


@app.command()
def info(
    directory: Annotated[Path, typer.Argument(help="A results directory (any level).")],
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
    quick: Annotated[bool, typer.Option(
        "--quick", help="Read the footers only; skip checking every chunk's checksum.")] = False,
) -> None:
    """What a results directory holds: scenarios, rows, finished and missing chunks, provenance."""
    res = open_results(directory, require_files=False, verify=not quick)
    if not res.scenarios:
        raise DataError(f"{directory}: no stoop scenario directories (no _scenario.json) found")
    infos = [s.description for s in res.scenarios]
    for line in res.notes:
        console_err.print(f"note: {line}", highlight=False)
    if as_json:
        console.print_json(json.dumps(infos, default=str))
        return
    for d in infos:
        ident = d["identity"]
        cfg = ident["config"]
        t = Table(title=f"{ident['name']}", show_header=False, box=None)
        k = len(d["missing"])
        status = "complete" if not k else f"{k} chunk{'s' if k != 1 else ''} missing"
        rows = [
            ("directory", d["directory"]),
            ("partition", ident["partition"]),
            ("rows", f"{d['rows']:,} of {ident['n']:,} ({status})"),
            ("chunks", f"{ident['n_chunks']} of {ident['chunk']:,} engagements"),
            ("finished", d["finished_text"]),
            ("missing", d["missing_text"]),
            ("seed", str(ident["seed"])),
            ("sampling", ", ".join(_sampling_text(k, v) for k, v in cfg["sampling"].items())),
            ("readings", ", ".join(f"{k} = {v}" for k, v in readings_of(cfg).items())),
            ("prey evasion", evasion_of(cfg)),
            ("config hash", ident["config_hash"]),
            ("kernel", _kernel_text(d["kernel"])),
            ("created", f"{ident['created']} by stoop {ident['stoop_version']} "
                        f"(git {ident['git_commit'] or 'unknown'})"),
            ("written on", ", ".join(d["hosts"]) or "-"),
            ("manifest", _manifest_text(bool(d["manifest"]), len(d["missing"]))),
            ("checked", "every chunk's contents against its checksum" if d["verified"]
             else "footers only (--quick): contents not checked"),
        ]
        for e in ident.get("extended", []):
            rows.append(("extended", f"from n = {e['n']:,} on {e['at']}"))
        for dm in d["damaged"]:
            rows.append(("damaged", f"chunk {dm['chunk']}: {dm['path']} ({dm['reason']}); "
                                    "rerunning the sweep sets it aside and recomputes it"))
        if d["quarantined"]:
            rows.append(("quarantined", f"{len(d['quarantined'])} file(s) set aside in "
                                        "_quarantine/ (see its log.jsonl)"))
        for cl in d.get("claims", []):
            rows.append(("claimed", f"chunk {cl['chunk']} by {cl.get('host')} pid "
                                    f"{cl.get('pid')}, {cl['age_s']:.0f} s since its last "
                                    "heartbeat" + (" (owner gone: the next sweep takes it "
                                                   "over)" if cl["gone"] else "")))
        if d["temporaries"]:
            rows.append(("temporaries", f"{len(d['temporaries'])} (a run is active or was killed)"))
        for k, v in rows:
            t.add_row(f"[bold]{k}[/]", v)
        console.print(t)

"""Running the studies' sweeps: round robin over scenarios, chunk by chunk, via `Sweep`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stoop.config import Scenario
from stoop.plan import Shard
from stoop.reproduce.plan import (
    FIG6,
    FIG6_CONTINUOUS,
    FULL_SCALE,
    MECHANISMS,
    PAIRED,
    check_scale,
    chunk_limits,
    needed,
    resolve,
)
from stoop.store import ParquetStore
from stoop.sweep import Sweep


@dataclass
class RunProgress:
    """One finished chunk, as `run_studies` yields it."""

    scenario: str
    chunk: int
    n_chunks: int
    engagements: int
    catches: int
    wall_s: float
    interrupted: bool = False


def phases(studies: Sequence[str], interleave: bool = False) -> list[list[str]]:
    """The scenarios of `studies` in run order: the full-scale ones, then the rest."""
    need = needed(studies)
    first = [s for s in FULL_SCALE if s in need]
    rest = [s for s in (*MECHANISMS, *FIG6, *FIG6_CONTINUOUS, *PAIRED) if s in need]
    if interleave:
        return [first + rest] if first or rest else []
    return [p for p in (first, rest) if p]


def run_studies(
    studies: Sequence[str],
    scale: int,
    out: Path,
    *,
    threads: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    should_stop: Callable[[], bool] | None = None,
    interleave: bool = False,
    fast: bool = False,
) -> Iterable[RunProgress]:
    """Run the sweeps of `studies` through `Sweep`, chunk by chunk, round robin per phase.

    Each step builds a one-chunk `Sweep` (shard c of n_chunks selects chunk c), so the
    work, files, provenance and resume checks are exactly `stoop sweep`'s. Finished chunks
    are skipped. Stops early (after the current kernel call) when `should_stop` is true.
    Phases: the baselines, then the rest; with `interleave`, one phase of all of them, so
    that every scenario advances by the same fraction of its n (round c runs chunk c of
    each), the lagging ones first. A baseline only the paired check needs runs only its
    first chunks (`chunk_limits`).

    Yields
    ------
    RunProgress
        After every chunk written.
    """
    check_scale(scale)
    limits = chunk_limits(studies, scale)
    for phase in phases(studies, interleave):
        scen = {s: resolve(s, scale, out, overrides, fast) for s in phase}
        for p in run_round_robin(scen, threads=threads, should_stop=should_stop,
                                 limits=limits):
            yield p
            if p.interrupted:
                return


def run_round_robin(
    scenarios: Mapping[str, Scenario],
    *,
    threads: int | None = None,
    should_stop: Callable[[], bool] | None = None,
    limits: Mapping[str, int] | None = None,
) -> Iterable[RunProgress]:
    """Run scenarios chunk by chunk, round c running chunk c of each, through `Sweep`.

    Each step builds a one-chunk `Sweep` (shard c of n_chunks), so files, provenance and
    resume checks are exactly `stoop sweep`'s; finished chunks are skipped, and a stopped
    run leaves each scenario an index prefix of about the same fraction of its n. The last
    progress has `interrupted` set when `should_stop` ended it early. `limits` caps a
    scenario at its first chunks (its manifest is then not written: it is not finished).
    """
    limits = dict(limits or {})
    # One store per scenario, shared by its one-chunk Sweeps: a store reads a file's
    # footer and checks its content once per version of the file (inode, size, mtime).
    # Every file's content is checked here, once, and a round whose chunk is finished
    # builds no Sweep. (A Sweep per round with a store of its own re-read every footer
    # of every scenario in every round: a resumed 10^6 run spent 20 min on 475 rounds
    # of 3 500 footers before its first new chunk, and 2 s on each chunk after.)
    stores = {s: ParquetStore(sc.out / sc.partition) for s, sc in scenarios.items()}
    for s, sc in scenarios.items():  # refuse a mismatched directory before running anything
        Sweep(sc, stores[s], threads=threads, dry_run=True)
    for store in stores.values():  # a damaged file is not finished: its round reruns it
        store.verify()
    todo = {s: min(sc.n_chunks, limits.get(s, sc.n_chunks)) for s, sc in scenarios.items()}
    rounds = max(todo.values())
    for c in range(rounds):
        for s, sc in scenarios.items():
            if c >= todo[s] or stores[s].is_finished(c):
                continue
            sw = Sweep(sc, stores[s], threads=threads, shard=Shard(c, sc.n_chunks))
            if not sw.todo:
                continue
            t0 = time.perf_counter()
            catches = 0
            for rep in sw.run(should_stop):
                catches += rep.outcomes[0]
            if sw.interrupted:
                yield RunProgress(s, c, sc.n_chunks, 0, 0, time.perf_counter() - t0, True)
                return
            yield RunProgress(s, c, sc.n_chunks, sw.chunks[0].size, catches,
                              time.perf_counter() - t0)
    for s, sc in scenarios.items():  # every chunk exists now: record the manifests
        if todo[s] == sc.n_chunks:
            Sweep(sc, stores[s], threads=threads).store.finalize()


"""A sweep: scenario -> sampled strategies -> kernel -> store, chunk by chunk.

`Sweep` opens the store (refusing a different scenario), removes leftovers of killed
runs, and works out which chunks of its shard are still to do; `Sweep.run` is a
generator, like emcee's `sample()`, yielding one `BatchReport` per kernel call and
committing each chunk as soon as its last batch is in. Strategy and result i depend only
on (config, seed, i) (MODEL §9), so a chunk computed in any run, shard, thread count or
batch split is the same bit for bit, and resuming is just skipping committed chunks.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path
from typing import Any

import numba
import numpy as np
import pyarrow as pa

import stoop
from stoop._cache import source_hash
from stoop.config import Scenario
from stoop.design import draw
from stoop.errors import DataError
from stoop.fingerprint import kernel_id
from stoop.kernel import OUTCOMES, run_batch
from stoop.plan import Chunk, Shard, plan
from stoop.schedule import LongestFirst
from stoop.store import FORMAT_VERSION, ParquetStore, Store, results_to_table

#: Wall time a kernel call aims at: short enough that Ctrl-C/SIGTERM is answered
#: within seconds, long enough that per-call costs vanish (see benchmarks/bench_sweep.py).
TARGET_BATCH_S = 3.0


@dataclass(frozen=True)
class BatchReport:
    """One kernel call of a sweep.

    Attributes
    ----------
    chunk : int
        Chunk the batch belongs to.
    start, stop : int
        Engagement index range of the batch.
    outcomes : tuple of int
        Counts per outcome, in `stoop.kernel.OUTCOMES` order.
    steps : int
        Integration steps simulated.
    kernel_s : float
        Wall time of the kernel call.
    path : str or None
        The committed chunk, when this batch completed it.
    """

    chunk: int
    start: int
    stop: int
    outcomes: tuple[int, ...]
    steps: int
    kernel_s: float
    path: str | None = None

    @property
    def engagements(self) -> int:
        """Engagements in the batch."""
        return self.stop - self.start


@lru_cache(maxsize=1)
def git_commit() -> str | None:
    """Commit of the stoop checkout (with "-dirty" if modified), or None when unknown.

    A checkout asks git; an installed copy (no .git beside it) reads the commit that
    setup.py recorded at build time in stoop/_build.json.
    """
    repo = Path(stoop.__file__).resolve().parent.parent
    if not (repo / ".git").exists():
        return build_commit()
    try:
        sha = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True,
            timeout=5, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no", "stoop"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return build_commit()
    return f"{sha}-dirty" if dirty else sha or None


def build_commit() -> str | None:
    """The commit recorded when this copy of stoop was built (setup.py), or None."""
    try:
        return json.loads((Path(stoop.__file__).parent / "_build.json").read_text())["git_commit"]
    except (OSError, ValueError, KeyError):
        return None


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def identity(scenario: Scenario) -> dict[str, Any]:
    """What a results directory must match to be resumed (hashes) plus descriptive fields."""
    return {
        "format": FORMAT_VERSION,
        "name": scenario.name,
        "labels": scenario.labels,
        "partition": scenario.partition.as_posix(),
        "n": scenario.n,
        "chunk": scenario.chunk,
        "n_chunks": scenario.n_chunks,
        "seed": scenario.seed,
        "config_hash": scenario.config_hash(),
        "kernel_id": kernel_id(scenario.kernel),
        "config": scenario.resolved(),
        "created": _now(),
        "stoop_version": stoop.__version__,
        "git_commit": git_commit(),
    }


def recorded_kernel(record: Mapping[str, Any]) -> str:
    """The batch kernel a directory's identity was written with (its config's run.kernel,
    recorded whenever it is not the scalar kernel)."""
    return str(record.get("config", {}).get("run", {}).get("kernel", "scalar"))


def settle_kernel(scenario: Scenario, store: Store) -> tuple[Scenario, str | None]:
    """The scenario with the kernel a sweep into `store` must use, and a line saying why
    when that is worth saying.

    A directory keeps the kernel it was written with: a default kernel (no `[run] kernel`,
    no --kernel) gives way to the recorded one; a kernel named explicitly that differs is
    refused, unless no chunk of the old plan is there (then the run re-plans it, and the
    store says so). A scalar default outside the lanes scope says why.
    """
    old = store.recorded()
    if old is None or recorded_kernel(old) == scenario.kernel or not store.has_chunks():
        return scenario, scenario.kernel_note or None
    was = recorded_kernel(old)
    where = getattr(store, "dir", "the store")
    if scenario.kernel_default:
        return replace(scenario, kernel=was, kernel_note=""), (
            f"{was} kernel: {where} was written with it, and a directory never mixes "
            f"kernels (the default here would be {scenario.kernel}; use another --out for it)"
        )
    raise DataError(
        f"{where} was written with the {was} kernel; run.kernel/--kernel = "
        f"{scenario.kernel!r} cannot resume or extend it (a directory never mixes kernels). "
        f"Leave the kernel unset (or --kernel {was}) to resume it, or use another --out."
    )


def environment(kernel: str = "scalar") -> dict[str, Any]:
    """Software and host fields of the provenance (`kernel`: the batch kernel, `[run] kernel`)."""
    env = {
        "stoop_version": stoop.__version__,
        "git_commit": git_commit(),
        "kernel_id": kernel_id(kernel),
        "source_hash": source_hash(),
        "numba_version": numba.__version__,
        "numpy_version": np.__version__,
        "pyarrow_version": pa.__version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }
    env["kernel"] = kernel
    return env


class Sweep:
    """A prepared sweep of one scenario (or one shard of it).

    Parameters
    ----------
    scenario : Scenario
        What to run.
    store : Store, optional
        Where results go; default the scenario's ParquetStore under ``scenario.out``.
    threads : int, optional
        Numba threads per kernel call (results do not depend on it).
    shard : Shard, optional
        Run only chunks c ≡ shard.index (mod shard.count).
    fresh : bool
        Discard a store holding another config instead of refusing it.
    target_batch_s : float
        Wall time a kernel call aims at.
    dry_run : bool
        Only check the store and plan (nothing is written; `run` refuses).

    Raises
    ------
    DataError
        The store holds results of another config or kernel (and not `fresh`).
    """

    def __init__(
        self,
        scenario: Scenario,
        store: Store | None = None,
        *,
        threads: int | None = None,
        shard: Shard | None = None,
        fresh: bool = False,
        target_batch_s: float = TARGET_BATCH_S,
        dry_run: bool = False,
    ) -> None:
        self.store = store if store is not None else ParquetStore(scenario.out / scenario.partition)
        self.kernel_note: str | None = None
        if not fresh:
            scenario, self.kernel_note = settle_kernel(scenario, self.store)
        elif scenario.kernel_note:
            self.kernel_note = scenario.kernel_note
        self.scenario = scenario
        self.threads = threads
        self.shard = shard or Shard()
        self.target_batch_s = target_batch_s
        self.identity = identity(scenario)
        self.dry_run = dry_run
        self.chunks: list[Chunk] = plan(scenario.n, scenario.chunk, self.shard)
        if dry_run:
            finished = set() if fresh else self.store.peek(self.identity)
            self.removed: list[str] = []
            self.set_aside: list[str] = []
        else:
            self.store.open(self.identity, fresh=fresh)
            self.removed = self.store.remove_temporaries(c.id for c in self.chunks)
            # damaged chunk files (unreadable, or failing their checksum) go to _quarantine/
            # (kept, never deleted) and are rerun
            self.set_aside = self.store.set_aside_damaged(c.id for c in self.chunks)
            finished = self.store.finished()
        self.done = [c for c in self.chunks if c.id in finished]
        self.todo = [c for c in self.chunks if c.id not in finished]
        self.written: list[str] = []
        #: Chunks of this run finished by another process sharing the directory (claims).
        self.by_others: list[Chunk] = []
        self.kernel_s = 0.0
        self.interrupted = False
        self.complete = False

    @property
    def todo_engagements(self) -> int:
        """Engagements of this shard still to run."""
        return sum(c.size for c in self.todo)

    def run(self, should_stop: Callable[[], bool] | None = None) -> Iterator[BatchReport]:
        """Run the chunks still to do, yielding after every kernel call.

        Parameters
        ----------
        should_stop : callable, optional
            Polled before every kernel call; when it returns True the sweep stops,
            dropping the unfinished chunk (nothing of it is written) and setting
            `interrupted`.

        Yields
        ------
        BatchReport
        """
        if self.dry_run:
            raise RuntimeError("a dry-run Sweep cannot run")
        sc = self.scenario
        env = environment(sc.kernel)
        sizer = BatchSizer(self.target_batch_s, _first_batch(self.threads))
        order = LongestFirst(sc.ranges)  # learns over the whole run, chunk after chunk
        claims = self.store.claims()  # a chunk another sweep here holds is come back to
        for ch in claims.take(list(self.todo), lambda ch: ch.id, self.store.is_finished,
                              should_stop, on_other=self.done_elsewhere):
            started, t0 = _now(), time.perf_counter()
            parts: list[tuple[np.ndarray, float]] = []
            for res, dk in chunk_batches(sc, ch, self.threads, sizer, should_stop, order):
                claims.beat()
                parts.append((res, dk))
                self.kernel_s += dk
                stop = int(res["index"][-1]) + 1
                path = None
                if stop == ch.stop:
                    out = chunk_output(
                        sc, ch, parts, env, self.identity["config_hash"], started, t0,
                        threads=self.threads, shard=str(self.shard),
                    )
                    path = self.store.write_chunk(ch.id, out.table, out.provenance)
                    claims.release(ch.id)
                    self.written.append(path)
                    self.todo.remove(ch)
                    self.done.append(ch)
                counts = np.bincount(res["outcome"], minlength=len(OUTCOMES))
                yield BatchReport(ch.id, stop - len(res), stop, tuple(int(x) for x in counts),
                                  int(res["n_steps"].sum()), dk, path)
            if ch in self.todo:  # chunk_batches returned early: should_stop fired
                self.interrupted = True
                return
        if claims.stopped:  # should_stop fired while waiting for another sweep's chunk
            self.interrupted = True
            return
        self.complete = self.store.finalize()

    def done_elsewhere(self, ch: Chunk) -> None:
        """Chunk `ch` was finished by another process sharing the directory."""
        self.todo.remove(ch)
        self.done.append(ch)
        self.by_others.append(ch)


def _first_batch(threads: int | None) -> int:
    return max(8, 4 * (threads or numba.get_num_threads()))


class BatchSizer:
    """Engagements per kernel call, aimed at `target_s` seconds from the last call's rate."""

    def __init__(self, target_s: float, size: int) -> None:
        self.target_s = target_s
        self.size = size

    def update(self, engagements: int, seconds: float) -> None:
        """Retarget after a call of `engagements` that took `seconds`."""
        rate = engagements / max(seconds, 1e-6)
        self.size = int(min(max(rate * self.target_s, 8), 1 << 20))


def chunk_batches(
    scenario: Scenario,
    ch: Chunk,
    threads: int | None,
    sizer: BatchSizer,
    should_stop: Callable[[], bool] | None = None,
    order: LongestFirst | None = None,
) -> Iterator[tuple[np.ndarray, float]]:
    """Draw and run chunk `ch` kernel call by kernel call: yields (RESULT_DTYPE rows, seconds).

    Returns early, before a kernel call, once `should_stop()` is True (the caller sees
    fewer rows than ``ch.size``). Rows depend only on (config, seed, index), never on the
    batch split or the order a call runs them in (MODEL §9). `order` (the lanes kernel,
    which takes a call's engagements from one queue) runs each call's predicted longest
    first and learns from its step counts; the rows come back in index order.
    """
    if scenario.kernel != "lanes":  # the scalar kernel's prange splits a call in blocks
        order = None
    pos = ch.start
    while pos < ch.stop:
        if should_stop is not None and should_stop():
            return
        stop = min(ch.stop, pos + sizer.size)
        strategies = draw(scenario.ranges, scenario.design, scenario.seed, pos, stop)
        run = order.order(strategies) if order is not None else slice(None)
        tk = time.perf_counter()
        res = run_batch(
            scenario.model, strategies[run], scenario.seed, threads=threads,
            kernel=scenario.kernel,
        )
        dk = time.perf_counter() - tk
        if order is not None:
            res[run] = res.copy()  # back in index order
            order.learn(strategies, res["n_steps"])
        if not np.array_equal(res["index"], strategies["index"]):
            raise DataError(f"kernel returned rows out of order in [{pos}, {stop})")
        sizer.update(stop - pos, dk)
        yield res, dk
        pos = stop


@dataclass(frozen=True)
class ChunkOutput:
    """A computed chunk, ready for `Store.write_chunk`.

    Attributes
    ----------
    chunk : Chunk
    table : pyarrow.Table
        The rows, `stoop.store.schema()`.
    provenance : dict
        The chunk file's provenance (environment of the process that computed it).
    outcomes : tuple of int
        Counts per outcome, in `stoop.kernel.OUTCOMES` order.
    steps : int
        Integration steps simulated.
    kernel_s : float
        Time spent in the kernel.
    """

    chunk: Chunk
    table: pa.Table
    provenance: dict[str, Any]
    outcomes: tuple[int, ...]
    steps: int
    kernel_s: float


def chunk_output(
    scenario: Scenario,
    ch: Chunk,
    parts: list[tuple[np.ndarray, float]],
    env: dict[str, Any],
    config_hash: str,
    started: str,
    t0: float,
    **extra: Any,
) -> ChunkOutput:
    """Table and provenance of a chunk from its kernel calls (one code path for every executor).

    `extra` adds provenance fields (``threads``, ``shard``, executor details).
    """
    rows = np.concatenate([r for r, _ in parts])
    if len(rows) != ch.size or int(rows["index"][0]) != ch.start:
        raise DataError(f"chunk {ch.id}: {len(rows)} rows, the plan wants [{ch.start}, {ch.stop})")
    kernel_s = sum(dk for _, dk in parts)
    steps = int(rows["n_steps"].sum())
    prov = dict(
        env, config_hash=config_hash, seed=scenario.seed, chunk=ch.id, index_start=ch.start,
        index_stop=ch.stop, n_steps=steps, **extra, started=started, finished=_now(),
        wall_s=round(time.perf_counter() - t0, 6), kernel_s=round(kernel_s, 6),
    )
    counts = np.bincount(rows["outcome"], minlength=len(OUTCOMES))
    table = results_to_table(rows)
    if scenario.design.adaptive is not None:  # every row of an adaptive sweep names its round
        rnd = np.full(len(rows), scenario.design.adaptive.round, np.int32)
        table = table.append_column("round", pa.array(rnd))
    return ChunkOutput(ch, table, prov, tuple(int(x) for x in counts), steps, kernel_s)


def compute_chunk(
    scenario: Scenario,
    ch: Chunk,
    config_hash: str,
    threads: int | None = None,
    target_batch_s: float = TARGET_BATCH_S,
    **extra: Any,
) -> ChunkOutput:
    """Compute one whole chunk in this process (what a distributed task runs).

    The rows are those `Sweep.run` writes for the chunk, bit for bit: both go through
    `chunk_batches` and `chunk_output`.
    """
    started, t0 = _now(), time.perf_counter()
    sizer = BatchSizer(target_batch_s, _first_batch(threads))
    parts = list(chunk_batches(scenario, ch, threads, sizer, order=LongestFirst(scenario.ranges)))
    env = environment(scenario.kernel)
    return chunk_output(scenario, ch, parts, env, config_hash, started, t0,
                        threads=threads, **extra)


def calibrate(scenario: Scenario, threads: int | None = None, budget_s: float = 6.0,
              first: int = 64, most: int = 20_000) -> dict[str, float]:
    """Time engagements spread over [0, n) (for `--dry-run`); nothing is written.

    An engagement lasts from a few hundred steps (an early catch) to 4e5 (a timeout), so
    a few of them say little: the sample grows from `first` engagements until about
    `budget_s` seconds of kernel time (at most `most`, at most n), and the estimate comes
    with its 95 % relative error from the spread of the per-engagement step counts.
    Before timing, one untimed call loads or compiles the kernel.

    Returns
    -------
    dict
        ``engagements``, ``mean_steps``, ``ns_per_step``, ``engagements_per_s``,
        ``kernel_s``, ``rel_error`` (95 % half-width of the rate, relative).
    """
    kw = dict(threads=threads, kernel=scenario.kernel)
    n = scenario.n
    run_batch(scenario.model, draw(scenario.ranges, scenario.design, scenario.seed, 0, 1),
              scenario.seed, **kw)  # load/compile
    # indices j·φ mod 1 of [0, n) (golden ratio): spread over the plan at every sample size
    vals = ((np.arange(4 * min(n, most)) * 0.6180339887498949) % 1.0 * n).astype(np.int64)
    pool = vals[np.sort(np.unique(vals, return_index=True)[1])][: min(n, most)]
    steps: list[np.ndarray] = []
    elapsed, done, k = 0.0, 0, min(first, len(pool))
    while k > 0:
        idx = pool[done : done + k]
        strategies = np.concatenate([draw(scenario.ranges, scenario.design, scenario.seed,
                                          int(i), int(i) + 1) for i in idx])
        t0 = time.perf_counter()
        res = run_batch(scenario.model, strategies, scenario.seed, **kw)
        elapsed += time.perf_counter() - t0
        steps.append(res["n_steps"].astype(np.float64))
        done += len(idx)
        if elapsed >= budget_s:
            break
        # aim the next call at the rest of the budget, at least doubling the sample
        k = min(len(pool) - done, max(done, int(done * (budget_s / max(elapsed, 1e-3) - 1))))
    all_steps = np.concatenate(steps)
    m = len(all_steps)
    mean = float(all_steps.mean())
    rel = 1.96 * float(all_steps.std(ddof=1)) / (mean * m ** 0.5) if m > 1 and mean else 1.0
    return {
        "engagements": m,
        "mean_steps": mean,
        "ns_per_step": elapsed / max(all_steps.sum(), 1) * 1e9,
        "engagements_per_s": m / elapsed,
        "kernel_s": elapsed,
        "rel_error": rel,
    }

"""Sweeps on a Dask cluster: one task per chunk, results in the same directory as a local run.

`DaskSweep` takes a prepared `stoop.sweep.Sweep` (store opened, leftovers removed, the
chunks still to do worked out) and submits each chunk still to do as one task. A task runs
`stoop.sweep.compute_chunk`, the code path of the local loop, so a chunk's rows are the
same bit for bit whichever executor, worker or attempt computed them. By default the task
writes its chunk file itself (``ParquetStore.write_chunk``: hidden temporary, fsync, atomic
rename), which needs the output directory on a file system every worker sees; with
``return_tables=True`` the worker sends the Arrow table back and the client writes it.

Faults: a worker that dies mid-chunk leaves at most a hidden temporary file; Dask reruns
the task on another worker (``distributed.scheduler.allowed-failures`` times), and since a
chunk file is named after its chunk and appears only complete, a rerun after a kill that
came between rename and report rewrites identical rows. Nothing is duplicated or lost;
the client removes the dead workers' temporaries once every task has finished.

Threads: each worker runs one Dask thread (``nthreads=1``) and its kernel calls use
`threads` numba threads. Dask sets OMP/MKL/OpenBLAS threads to 1 but not
NUMBA_NUM_THREADS, so `local_cluster` sets it (the worker's numba pool size) and every
task passes its thread count to `run_batch`. numba's threading layer is picked in each
worker before its first parallel call: with one Dask thread any layer is safe, since only
one thread ever calls a parallel kernel, so numba's choice stands (NUMBA_THREADING_LAYER,
else tbb, omp, workqueue in that order); with more, ``threadsafe`` (tbb or omp), because
two threads calling a parallel kernel at once abort the workqueue layer, and a worker
already on workqueue is refused.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import socket
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import dask
import numba
from distributed import Client, KilledWorker, LocalCluster, TimeoutError, get_worker, wait

from stoop.config import Scenario
from stoop.errors import ConfigError, DataError
from stoop.kernel import run_batch
from stoop.plan import Chunk
from stoop.sampling import draw_strategies
from stoop.store import ParquetStore
from stoop.sweep import BatchReport, ChunkOutput, Sweep, compute_chunk


def available_cores() -> int:
    """Cores this process may run on (the SLURM/cgroup allocation where the OS knows it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return os.cpu_count() or 1


def worker_env(threads: int) -> dict[str, str]:
    """Environment for worker processes that each run kernels on `threads` numba threads."""
    return {"NUMBA_NUM_THREADS": str(threads)}


def local_cluster(workers: int, threads: int | None = None, **kwargs: Any) -> LocalCluster:
    """A `distributed.LocalCluster` of `workers` processes, one Dask thread each by default.

    Parameters
    ----------
    workers : int
        Worker processes.
    threads : int, optional
        Numba threads per worker; default the cores of this process divided among them.
    **kwargs
        Passed on to `LocalCluster` (e.g. ``dashboard_address``, ``threads_per_worker``).
    """
    if workers < 1:
        raise ConfigError("--local-cluster", workers, "an integer >= 1 (worker processes)")
    threads = threads or max(1, available_cores() // workers)
    kwargs.setdefault("dashboard_address", ":0")  # any free port: no clash on shared hosts
    kwargs.setdefault("threads_per_worker", 1)
    # Nanny(env=) is applied in the child after it has imported stoop and so numba (spawn
    # re-imports __main__), too late for NUMBA_NUM_THREADS; pre-spawn-environ is set in
    # os.environ before each (re)start, so restarted workers get it too.
    environ = {
        f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in worker_env(threads).items()
    }
    before = dict(os.environ)
    try:
        with dask.config.set(environ):
            return LocalCluster(n_workers=workers, processes=True, **kwargs)
    finally:
        _restore_environ(before)  # the nanny sets them in this process's os.environ


def _restore_environ(before: dict[str, str]) -> None:
    for k in set(os.environ) - set(before):
        del os.environ[k]
    for k, v in before.items():
        if os.environ.get(k) != v:
            os.environ[k] = v


def is_loopback(address: str) -> bool:
    """Whether a scheduler address (``tcp://HOST:PORT``) names this machine's loopback only."""
    host = address.split("://", 1)[-1].rsplit(":", 1)[0].strip("[]")
    try:
        infos = socket.getaddrinfo(host, None)
    except (OSError, UnicodeError):
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0]).is_loopback for i in infos)


def plain_tcp_warning(address: str) -> str | None:
    """The one-line warning for an unencrypted, unauthenticated scheduler off this machine."""
    if not address.startswith("tcp://") or is_loopback(address):
        return None
    return (f"{address} is plain TCP: anyone who can reach this scheduler can run code on "
            "its workers as the user who started them; use tls:// with certificates "
            "(docs/cluster.md, 'Security')")


def tls_security(scheduler: str | None, ca_file: str | None = None, cert: str | None = None,
             key: str | None = None) -> Any:
    """The `distributed.Security` of a connection to `scheduler`, or None (plain tcp://).

    For ``tls://`` the CA, certificate and key come from the flags (``--tls-ca-file``,
    ``--tls-cert``, ``--tls-key``; the key may sit in the certificate file) or, without
    flags, from the Dask configuration (``distributed.comm.tls.ca-file``,
    ``...tls.client.cert``, ``...tls.client.key``, e.g. in ~/.config/dask/*.yaml).

    Raises
    ------
    ConfigError
        TLS flags without a tls:// scheduler, a missing file, or a tls:// scheduler with
        neither flags nor a configured CA and certificate.
    """
    from distributed.security import Security

    flags = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    given = {k: v for k, v in flags.items() if v is not None}
    if scheduler is None or not scheduler.startswith("tls://"):
        if given:
            flag, value = next(iter(given.items()))
            raise ConfigError(flag, value, "only with --scheduler tls://HOST:PORT")
        return None
    for flag, value in given.items():
        if not Path(value).is_file():
            raise ConfigError(flag, value, "an existing PEM file")
    if given:
        if ca_file is None or cert is None:
            missing = "--tls-ca-file" if ca_file is None else "--tls-cert"
            raise ConfigError(missing, None, "a PEM file: TLS needs the CA and this "
                              "client's certificate (--tls-key if the key is separate)")
        return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key,
                        require_encryption=True)
    sec = Security(require_encryption=True)  # from the Dask configuration
    if not (sec.tls_ca_file and sec.tls_client_cert):
        raise ConfigError(
            "--scheduler", scheduler, "with tls://, --tls-ca-file and --tls-cert (and "
            "--tls-key), or distributed.comm.tls.ca-file and .client.cert in the Dask config"
        )
    return sec


def connect(scheduler: str, timeout: float = 10.0, security: Any = None) -> Client:
    """A client of the running Dask scheduler at `scheduler` (``tcp://`` or ``tls://``).

    `security` is a `distributed.Security` (see `tls_security`); a ``tls://`` scheduler that
    refuses this client (no or a wrong certificate) is a ConfigError naming it.
    """
    try:
        return Client(scheduler, timeout=timeout, security=security)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ConfigError(
            "--scheduler", scheduler, f"the address of a running Dask scheduler that "
            f"accepts this client ({type(exc).__name__}: {exc})"
        ) from None


def _layer_started() -> str | None:
    try:
        return numba.threading_layer()
    except ValueError:  # no parallel kernel has run in this process yet
        return None


def configure_worker(threads: int | None) -> dict[str, Any]:
    """Pick the threading layer and thread count of this Dask worker (see the module notes).

    Returns
    -------
    dict
        ``threads`` (numba threads per kernel call), ``dask_threads``, ``pool`` (numba's
        thread pool size, NUMBA_NUM_THREADS).
    """
    dask_threads = get_worker().state.nthreads
    layer = _layer_started() or numba.config.THREADING_LAYER
    if dask_threads > 1 and layer == "workqueue":
        raise DataError(
            f"worker {get_worker().address}: {dask_threads} Dask threads on numba's "
            "workqueue layer, which aborts on concurrent parallel calls; start workers "
            "with one thread (dask worker --nthreads 1) or with tbb or OpenMP available"
        )
    if dask_threads > 1 and layer == "default" and _layer_started() is None:
        numba.config.THREADING_LAYER = "threadsafe"  # tbb or omp, never workqueue
    pool = numba.config.NUMBA_NUM_THREADS
    default = max(1, pool // dask_threads)
    return {"threads": max(1, min(threads or default, pool)), "dask_threads": dask_threads,
            "pool": pool}


def warm_up(scenario: Scenario, threads: int | None) -> dict[str, Any]:
    """Load (or compile) the kernel in this worker with two of the scenario's engagements.

    Returns the worker's settings (`configure_worker`) with ``pid``, ``host``, ``layer``,
    ``cache_dir`` and ``warm_s`` (import + load/compile + the two engagements).
    """
    info = configure_worker(threads)
    t0 = time.perf_counter()
    strategies = draw_strategies(scenario.ranges, scenario.seed, 0, min(2, scenario.n))
    run_batch(scenario.model, strategies, scenario.seed, threads=info["threads"],
              kernel=scenario.kernel)
    return dict(
        info, warm_s=time.perf_counter() - t0, pid=os.getpid(), host=socket.gethostname(),
        layer=_layer_started(), cache_dir=numba.config.CACHE_DIR,
    )


def chunk_task(
    scenario: Scenario,
    ch: Chunk,
    identity: dict[str, Any],
    directory: str | None,
    threads: int | None,
    extra: dict[str, Any],
) -> ChunkOutput | dict[str, Any]:
    """One chunk on a worker: compute it, then write it into `directory` or return it.

    Returns
    -------
    ChunkOutput
        When `directory` is None (the client writes it).
    dict
        Otherwise: ``path``, ``outcomes``, ``steps``, ``kernel_s``, ``pid``.
    """
    info = configure_worker(threads)
    out = compute_chunk(scenario, ch, identity["config_hash"], threads=info["threads"], **extra)
    if directory is None:
        return out
    store = ParquetStore(directory)
    store.identity = identity
    path = store.write_chunk(ch.id, out.table, out.provenance)
    return {"path": path, "outcomes": out.outcomes, "steps": out.steps,
            "kernel_s": out.kernel_s, "pid": os.getpid()}


class DaskSweep:
    """Run a prepared `Sweep` on a Dask cluster, chunk by chunk.

    Parameters
    ----------
    sweep : Sweep
        The prepared sweep (not a dry run); its `todo`, `done`, `written`, `kernel_s`,
        `interrupted` and `complete` are updated as chunks come back.
    client : distributed.Client
        Client of the cluster.
    threads : int, optional
        Numba threads per worker; default the worker's numba pool divided by its Dask
        threads.
    return_tables : bool
        Workers send the tables back and the client writes them (no shared file system
        needed); default the workers write into the output directory.
    poll_s : float
        Seconds between checks of `should_stop` while waiting for chunks.

    Notes
    -----
    Only the chunks still to do when the `Sweep` was prepared are submitted: finished
    chunks are never resubmitted, so rerunning the same command resumes, as locally.
    """

    def __init__(
        self,
        sweep: Sweep,
        client: Client,
        *,
        threads: int | None = None,
        return_tables: bool = False,
        poll_s: float = 0.5,
    ) -> None:
        if sweep.dry_run:
            raise RuntimeError("a dry-run Sweep cannot run")
        if not return_tables and not isinstance(sweep.store, ParquetStore):
            raise ConfigError(
                "return_tables", False, "True for a store other than ParquetStore (workers "
                "can only write Parquet directories)"
            )
        self.sweep = sweep
        self.client = client
        self.threads = threads
        self.return_tables = return_tables
        self.poll_s = poll_s
        self.workers: list[dict[str, Any]] = []
        self.removed: list[str] = []
        self.claims = sweep.store.claims()

    def warm_up(self) -> list[dict[str, Any]]:
        """Load or compile the kernel on every worker: one first (it fills a cold numba
        cache), then the others at once (they load it). Returns each worker's `warm_up`."""
        addrs = sorted(self.client.scheduler_info(n_workers=-1)["workers"])
        if not addrs:
            raise DataError(f"the Dask cluster {self.client.scheduler.address} has no workers")
        run = f"stoop-warmup-{uuid.uuid4().hex[:8]}"
        sc = self.sweep.scenario

        def submit(addr: str) -> Any:
            return self.client.submit(
                warm_up, sc, self.threads, key=f"{run}-{addr}", workers=[addr],
                allow_other_workers=False, pure=False,
            )

        first = submit(addrs[0]).result()
        rest = self.client.gather([submit(a) for a in addrs[1:]])
        self.workers = [dict(first, address=addrs[0])] + [
            dict(r, address=a) for a, r in zip(addrs[1:], rest, strict=True)
        ]
        return self.workers

    def run(self, should_stop: Callable[[], bool] | None = None) -> Iterator[BatchReport]:
        """Submit the chunks still to do; yield one `BatchReport` per chunk committed.

        Parameters
        ----------
        should_stop : callable, optional
            Polled every `poll_s`; when True, chunks not yet started are cancelled and the
            sweep stops with `interrupted` set (chunks already running on a worker that
            writes them may still appear; they are complete and the next run keeps them).
        """
        sw = self.sweep
        sc = sw.scenario
        identity = dict(sw.store.identity)
        # Absolute: workers run elsewhere (the path must be the same on every node).
        directory = None if self.return_tables else str(Path(sw.store.dir).resolve())
        extra = {"shard": str(sw.shard), "executor": "dask",
                 "scheduler": self.client.scheduler.address}
        run = uuid.uuid4().hex[:8]
        # The client claims each chunk before submitting it (stoop.store.claims): a chunk
        # another sweep of this directory holds is watched until it is finished there or
        # its owner is gone, then claimed and submitted.
        self.claims = claims = sw.store.claims()
        futures: dict[Any, Chunk] = {}
        pending: set[Any] = set()
        others = list(sw.todo)

        def submit_claimable() -> None:
            for ch in list(others):
                if sw.store.is_finished(ch.id):
                    others.remove(ch)
                    sw.done_elsewhere(ch)
                elif claims.claim(ch.id):
                    others.remove(ch)
                    if sw.store.is_finished(ch.id):  # committed just before the claim
                        claims.release(ch.id)
                        sw.done_elsewhere(ch)
                        continue
                    fut = self.client.submit(
                        chunk_task, sc, ch, identity, directory, self.threads, extra,
                        key=f"stoop-{sc.name}-chunk-{ch.id:06d}-{run}", pure=False,
                    )
                    futures[fut] = ch
                    pending.add(fut)

        try:
            submit_claimable()
            while pending or others:
                if should_stop is not None and should_stop():
                    sw.interrupted = True
                    return
                claims.beat()
                if others:
                    submit_claimable()
                if not pending:
                    time.sleep(self.poll_s)
                    continue
                try:
                    done, rest = wait(
                        pending, timeout=self.poll_s, return_when="FIRST_COMPLETED"
                    )
                except TimeoutError:
                    continue
                pending.intersection_update(rest)
                for fut in sorted(done, key=lambda f: futures[f].id):
                    yield self._commit(futures.pop(fut), fut)
        finally:
            if pending:
                self.client.cancel(list(pending))
            claims.release_all()
        # Workers killed mid-write leave hidden temporaries; every task has ended now.
        self.removed = claims.removed + sw.store.remove_temporaries(c.id for c in sw.chunks)
        sw.complete = sw.store.finalize()

    def _commit(self, ch: Chunk, fut: Any) -> BatchReport:
        sw = self.sweep
        try:
            res = fut.result()
        except KilledWorker as exc:
            raise DataError(
                f"chunk {ch.id} [{ch.start}, {ch.stop}): {exc}. The workers died while "
                "running it (memory? signals?); finished chunks are kept, rerun to resume."
            ) from None
        except OSError as exc:
            if type(exc).__module__.startswith(("distributed", "tornado")):
                raise  # the cluster went away (CommClosedError): a RunError, exit 1
            raise DataError(
                f"chunk {ch.id}: a worker could not write it ({exc}). The output directory "
                "must be on a file system every worker sees at the same path; otherwise use "
                "--return-tables (return_tables=True)."
            ) from None
        if isinstance(res, ChunkOutput):
            path = sw.store.write_chunk(ch.id, res.table, res.provenance)
            outcomes, steps, kernel_s = res.outcomes, res.steps, res.kernel_s
        else:
            path, outcomes, steps, kernel_s = (res["path"], res["outcomes"], res["steps"],
                                               res["kernel_s"])
        fut.release()
        self.claims.release(ch.id)
        sw.todo.remove(ch)
        sw.done.append(ch)
        sw.written.append(path)
        sw.kernel_s += kernel_s
        return BatchReport(ch.id, ch.start, ch.stop, tuple(outcomes), steps, kernel_s, path)


__all__ = [
    "DaskSweep", "available_cores", "chunk_task", "configure_worker", "connect",
    "is_loopback", "local_cluster", "plain_tcp_warning", "tls_security", "warm_up", "worker_env",
]


@contextlib.contextmanager
def cluster_sweep(
    scenario: Scenario,
    *,
    threads: int | None = None,
    fresh: bool = False,
    scheduler: str | None = None,
    local_cluster_workers: int | None = None,
    return_tables: bool = False,
    security: Any = None,
) -> Iterator[DaskSweep]:
    """A prepared `DaskSweep` of `scenario`: on a running scheduler, or a LocalCluster.

    The cluster (if started here) and the client are closed on exit. `stoop sweep
    --scheduler / --local-cluster` renders `DaskSweep.run`; a script can drive it alike.

    Parameters
    ----------
    scenario : Scenario
    threads : int, optional
        Numba threads per worker.
    fresh : bool
        Discard a directory holding another config (as `Sweep`).
    scheduler : str, optional
        Address of a running scheduler; else `local_cluster_workers` processes are started.
    local_cluster_workers : int, optional
        Worker processes of a LocalCluster.
    return_tables : bool
        Workers send tables back and the client writes them.
    security : distributed.Security, optional
        TLS settings for a ``tls://`` scheduler (`tls_security`).
    """
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(local_cluster(local_cluster_workers or 1, threads))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(connect(scheduler, security=security))
        sw = Sweep(scenario, threads=threads, fresh=fresh)
        yield DaskSweep(sw, client, threads=threads, return_tables=return_tables)

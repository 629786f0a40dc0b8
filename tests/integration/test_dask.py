"""Sweeps on Dask: a LocalCluster of 2 worker processes gives the local executor's dataset.

Bit for bit with each worker writing its chunks or returning them, after a worker process
is SIGKILLed mid-chunk, and when resuming a directory a local run left half done. dask is
a test dependency: these tests fail, not skip, without it.
"""

from __future__ import annotations

import os
import re
import signal
from pathlib import Path

import dask
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest
from distributed import Client

import stoop
from stoop.config import scenario_from_dict
from stoop.errors import ConfigError, DataError
from stoop.store import MemoryStore
from stoop.sweep import Sweep

from stoop.distributed import DaskSweep, local_cluster  # isort: skip
from tests.conftest import cli
from tests.scenarios import tiny_doc

REPO = Path(stoop.__file__).resolve().parent.parent
N, CHUNK = 240, 40  # 6 chunks of ~0.4 s (t_max = 1 s: mostly timeouts of 10^4 steps)
#: The tiny scenario (tests/scenarios.py) of this module.
DASK = {"name": "dask", "n": N, "seed": 7, "chunk": CHUNK, "span": 60.0, "integration.t_max": 1.0}


def scenario(out: Path | str) -> stoop.config.Scenario:
    return scenario_from_dict(tiny_doc(**DASK, out=str(out)))


@pytest.fixture(scope="module")
def client():
    """One LocalCluster for the module (its start costs seconds): 2 processes, 1 thread each."""
    before = dict(os.environ)
    with local_cluster(2, threads=1) as cluster, Client(cluster) as c:
        assert os.environ.get("NUMBA_NUM_THREADS") == before.get("NUMBA_NUM_THREADS")
        yield c
    # A restarted worker's nanny sets OMP/NUMBA_NUM_THREADS=1 here again: keep them out
    # of later tests' subprocesses.
    os.environ.clear()
    os.environ.update(before)


@pytest.fixture(scope="module")
def reference() -> pa.Table:
    sw = Sweep(scenario("unused"), MemoryStore(), threads=1)
    for _ in sw.run():
        pass
    t = sw.store.read()
    assert len(set(t.column("outcome").to_pylist())) >= 2  # not a degenerate comparison
    return t


def dataset(root: Path) -> pa.Table:
    return ds.dataset(root, format="parquet", partitioning="hive").to_table().sort_by("index")


def check_identical(root: Path, reference: pa.Table) -> None:
    t = dataset(root)
    assert t.column("index").to_pylist() == list(range(N))  # nothing duplicated or missing
    assert t.select(reference.column_names).equals(reference)  # bit for bit
    part = next(root.rglob("_scenario.json")).parent
    assert not [n for n in os.listdir(part) if n.endswith(".tmp")]
    assert (part / "_manifest.json").is_file()


def provenance(path: str | Path) -> dict:
    import json

    return json.loads(pq.read_metadata(path).metadata[b"stoop.provenance"])


def run(dsw: DaskSweep, should_stop=None) -> list:
    return list(dsw.run(should_stop))


def test_two_workers_write_the_local_dataset(client, tmp_path, reference):
    sw = Sweep(scenario(tmp_path))
    dsw = DaskSweep(sw, client, threads=1)
    workers = dsw.warm_up()
    assert len({w["pid"] for w in workers}) == 2
    # One Dask thread and one numba thread per worker: NUMBA_NUM_THREADS reached the pool.
    assert all((w["dask_threads"], w["threads"], w["pool"]) == (1, 1, 1) for w in workers)
    reports = run(dsw)
    assert sorted(r.chunk for r in reports) == list(range(N // CHUNK))
    assert sw.complete and not sw.todo and len(sw.written) == N // CHUNK
    assert sum(sum(r.outcomes) for r in reports) == N
    check_identical(tmp_path, reference)
    pids = {provenance(p)["pid"] for p in sw.written}
    assert pids <= {w["pid"] for w in workers} and os.getpid() not in pids
    assert {provenance(p)["executor"] for p in sw.written} == {"dask"}


def test_returned_tables_written_by_the_client(client, tmp_path, reference):
    sw = Sweep(scenario(tmp_path))
    run(DaskSweep(sw, client, threads=1, return_tables=True))
    check_identical(tmp_path, reference)
    mem = Sweep(scenario(tmp_path), MemoryStore())
    run(DaskSweep(mem, client, return_tables=True))
    assert mem.store.read().equals(reference)
    with pytest.raises(ConfigError, match=r"return_tables = False: True for a store other"):
        DaskSweep(Sweep(scenario(tmp_path), MemoryStore()), client)


def test_killed_worker_mid_chunk_still_gives_the_local_dataset(client, tmp_path, reference):
    client.wait_for_workers(2)
    sw = Sweep(scenario(tmp_path))
    part = sw.store.dir
    # What a worker of this run killed after opening its temporary file leaves behind.
    (part / ".chunk-000005.424242.tmp").write_bytes(b"PAR1 truncated")
    dsw = DaskSweep(sw, client, threads=1, poll_s=0.02)
    pids = client.run(os.getpid)
    killed: dict = {}

    def kill_a_busy_worker() -> bool:
        if not killed:
            busy = client.run(lambda dask_worker: [str(ts.key) for ts in
                                                   dask_worker.state.executing])
            for addr, keys in busy.items():
                chunk_keys = [k for k in keys if "-chunk-" in k]
                if chunk_keys:
                    os.kill(pids[addr], signal.SIGKILL)
                    m = re.search(r"-chunk-(\d+)-", chunk_keys[0])
                    killed.update(pid=pids[addr], chunk=int(m.group(1)))
                    break
        return False

    reports = run(dsw, kill_a_busy_worker)
    assert killed, "no chunk was seen running: the kill tested nothing"
    assert sorted(r.chunk for r in reports) == list(range(N // CHUNK))  # each once
    check_identical(tmp_path, reference)
    # The killed chunk ran again on another worker process (a new pid).
    assert provenance(part / f"chunk-{killed['chunk']:06d}.parquet")["pid"] != killed["pid"]
    assert str(part / ".chunk-000005.424242.tmp") in dsw.removed
    client.wait_for_workers(2, timeout=60)  # the nanny restarted the killed worker


def test_resume_submits_only_unfinished_chunks(client, tmp_path, reference):
    local = Sweep(scenario(tmp_path), threads=1)
    gen = local.run()
    while len(local.written) < 2:  # a local run stopped after two chunks
        next(gen)
    gen.close()
    before = {p: os.stat(p).st_mtime_ns for p in local.written}
    sw = Sweep(scenario(tmp_path))
    finished = {c.id for c in sw.done}
    assert len(finished) == 2 and len(sw.todo) == N // CHUNK - 2
    reports = run(DaskSweep(sw, client, threads=1))
    assert {r.chunk for r in reports} == set(range(N // CHUNK)) - finished
    assert {p: os.stat(p).st_mtime_ns for p in before} == before  # not rewritten
    check_identical(tmp_path, reference)
    again = Sweep(scenario(tmp_path))
    assert not again.todo and run(DaskSweep(again, client)) == [] and again.complete


def test_a_corrupt_chunk_is_found_and_recomputed_on_dask(client, tmp_path, reference):
    """The client checks the same checksum as `stoop info`: one flipped bit, then a rerun."""
    import numpy as np

    run(DaskSweep(Sweep(scenario(tmp_path)), client, threads=1))
    victim = next(tmp_path.rglob("chunk-000003.parquet"))
    t = pq.read_table(victim)
    x = t["t_end"].to_numpy().copy()
    x.view(np.uint64)[5] ^= 1  # a value one bit off, in a file that reads cleanly
    t = t.set_column(t.column_names.index("t_end"), "t_end", pa.array(x))
    pq.write_table(t.replace_schema_metadata(pq.read_schema(victim).metadata), victim,
                   write_page_checksum=True)
    sw = Sweep(scenario(tmp_path))
    assert [c.id for c in sw.todo] == [3] and "content checksum mismatch" in sw.set_aside[0]
    reports = run(DaskSweep(sw, client, threads=1))
    assert [r.chunk for r in reports] == [3] and sw.complete
    check_identical(tmp_path, reference)
    assert len(list(tmp_path.rglob("_quarantine/chunk-000003.*.parquet"))) == 1


def test_two_dask_threads_per_worker_use_a_threadsafe_layer(tmp_path, reference):
    # Both threads of the worker call parallel kernels at once (2 numba threads each).
    with local_cluster(1, threads=2, threads_per_worker=2) as cluster, Client(cluster) as c:
        sw = Sweep(scenario(tmp_path))
        dsw = DaskSweep(sw, c)
        (w,) = dsw.warm_up()
        assert (w["dask_threads"], w["threads"], w["layer"] in ("omp", "tbb")) == (2, 1, True)
        run(dsw)
    check_identical(tmp_path, reference)


def test_workqueue_layer_with_two_dask_threads_is_refused(tmp_path):
    env = {"distributed.nanny.pre-spawn-environ.NUMBA_THREADING_LAYER": "workqueue"}
    with (
        dask.config.set(env),
        local_cluster(1, threads=1, threads_per_worker=2) as cluster,
        Client(cluster) as c,
    ):
        dsw = DaskSweep(Sweep(scenario(tmp_path)), c)
        with pytest.raises(DataError, match=r"2 Dask threads on numba's workqueue layer"):
            dsw.warm_up()




def test_cli_on_a_running_scheduler(client, tmp_path, tiny_scenario, reference):
    tiny_scenario(path=tmp_path / "cfg.toml", **DASK)
    addr = client.scheduler.address
    r = cli("sweep", "cfg.toml", "--scheduler", addr, "--threads", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = " ".join((r.stdout + r.stderr).split())
    assert "2 Dask workers" in text and "dataset complete" in text
    assert "plain TCP" not in text  # a loopback scheduler: no warning
    assert f"{N // CHUNK} chunk files written" in text
    check_identical(tmp_path / "res", reference)
    bad = cli("sweep", "cfg.toml", "--scheduler", addr, "--shard", "0/2", cwd=tmp_path / "res")
    assert bad.returncode == 2
    assert "--shard = '0/2': not with --scheduler" in " ".join(bad.stderr.split())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scheduler": "tcp://h:1", "local_cluster": 2}, r"--local-cluster = 2: not with --sch"),
        ({"local_cluster": 0}, r"--local-cluster = 0: an integer >= 1"),
        ({"return_tables": True}, r"--return-tables = True: only with --scheduler or"),
        ({"local_cluster": 2, "shard": "1/3"}, r"--shard = '1/3': not with --local-cluster"),
    ],
)
def test_cli_refuses_contradicting_executor_flags(kwargs, message):
    from stoop.cli.sweep import _check_executor

    args = {"scheduler": None, "local_cluster": None, "return_tables": False, "shard": None}
    with pytest.raises(ConfigError, match=message):
        _check_executor(**{**args, **kwargs})


# ------------------------------------------------------------------------------ TLS


def _pem_files(sec, where: Path) -> list[str]:
    """A `Security.temporary()`'s CA, certificate and key as the files the flags take."""
    where.mkdir()
    files = []
    for name, pem in (("ca", sec.tls_ca_file), ("cert", sec.tls_client_cert),
                      ("key", sec.tls_client_key)):
        (where / f"{name}.pem").write_text(pem)
        files.append(str(where / f"{name}.pem"))
    return files


def test_tls_cluster_gives_the_local_dataset_and_refuses_others(tmp_path, tiny_scenario,
                                                                reference):
    from distributed.security import Security

    from stoop.distributed import connect, tls_security

    sec = Security.temporary()
    ca, cert, key = _pem_files(sec, tmp_path / "pki")
    tiny_scenario(path=tmp_path / "cfg.toml", **DASK)
    with local_cluster(2, threads=1, security=sec) as cluster:
        addr = cluster.scheduler_address
        assert addr.startswith("tls://")
        r = cli("sweep", "cfg.toml", "--scheduler", addr, "--threads", "1", "--tls-ca-file",
                ca, "--tls-cert", cert, "--tls-key", key, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        text = " ".join((r.stdout + r.stderr).split())
        assert "dataset complete" in text and "plain TCP" not in text
        check_identical(tmp_path / "res", reference)
        # the right one first: a Client started in this process after refused ones once
        # timed out in distributed's own loop start-up (LoopRunner's 10 s) under CI load
        with connect(addr, security=tls_security(addr, ca, cert, key)) as c:
            assert len(c.scheduler_info(n_workers=-1)["workers"]) == 2
        # a client with another CA and certificate, or none, or plain TCP, is refused
        other = tls_security(addr, *_pem_files(Security.temporary(), tmp_path / "other"))
        for bad_addr, bad_sec in ((addr, other), (addr, None),
                                  (addr.replace("tls://", "tcp://"), None)):
            with pytest.raises(ConfigError, match="--scheduler = "):
                connect(bad_addr, timeout=3, security=bad_sec).close()
    r = cli("sweep", "cfg.toml", "--scheduler", "tls://127.0.0.1:1", cwd=tmp_path)
    assert r.returncode == 2 and "--tls-ca-file and --tls-cert" in " ".join(r.stderr.split())
    r = cli("sweep", "cfg.toml", "--tls-cert", cert, cwd=tmp_path)
    assert r.returncode == 2 and "only with --scheduler tls://" in r.stderr


@pytest.mark.parametrize(("address", "warned"), [
    ("tcp://127.0.0.1:8786", False), ("tcp://localhost:8786", False), ("tcp://[::1]:8786", False),
    ("tcp://192.0.2.10:8786", True), ("tls://192.0.2.10:8786", False),
])
def test_plain_tcp_off_this_machine_is_warned(address, warned):
    from stoop.distributed import plain_tcp_warning

    w = plain_tcp_warning(address)
    assert (w is not None) == warned
    if warned:
        assert "\n" not in w and "plain TCP" in w and "tls://" in w

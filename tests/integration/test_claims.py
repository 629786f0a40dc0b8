"""Sweeps that share a directory: claims split the chunks, a dead owner's claim is taken over.

Real `stoop sweep` subprocesses on the tiny scenario (tests/scenarios.py); the reference
is the same config run once in memory.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.dataset as ds
import pytest

import stoop
from stoop.config import load_scenario
from stoop.store import MemoryStore, ParquetStore
from stoop.store import claims as claims_mod
from stoop.store.claims import Claims
from stoop.sweep import Sweep
from tests.scenarios import write_tiny

REPO = Path(stoop.__file__).resolve().parent.parent
#: 24 chunks of ~0.1-0.3 s each (t_max 1 s, mostly timeouts): long enough for two
#: processes started together to overlap.
CONFIG = {"name": "claims", "n": 480, "seed": 7, "chunk": 20, "span": 60.0,
          "integration.t_max": 1.0}
N = 480


def start(cwd: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), COLUMNS="200")
    return subprocess.Popen(
        [sys.executable, "-c", "from stoop.cli import main; main()", "sweep", "cfg.toml",
         "--threads", "1", "--quiet", *extra],
        cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    write_tiny(d / "cfg.toml", **CONFIG)
    sw = Sweep(load_scenario(d / "cfg.toml"), MemoryStore())
    for _ in sw.run():
        pass
    return sw.store.read()


def check_dataset(root: Path, reference) -> None:
    t = ds.dataset(root, format="parquet", partitioning="hive").to_table().sort_by("index")
    assert t.column("index").to_pylist() == list(range(N))  # each index once
    assert t.select(reference.column_names).equals(reference)  # bit for bit


def saved(stdout: str) -> int:
    m = re.search(r"([\d,]+) engagements saved", stdout)
    assert m, stdout
    return int(m.group(1).replace(",", ""))


def test_two_concurrent_sweeps_split_the_chunks(tmp_path, reference):
    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    procs = [start(tmp_path), start(tmp_path)]
    outs = [p.communicate(timeout=240) for p in procs]
    for p, (out, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
        assert "dataset complete" in out, out
    counts = [saved(out) for out, _ in outs]
    # without claims each computes every chunk (2n); with them about n between them
    assert N <= sum(counts) <= N + CONFIG["chunk"], counts
    assert all(c > 0 for c in counts), f"the runs did not overlap: {counts}"
    assert any("computed by other processes" in out for out, _ in outs)
    check_dataset(tmp_path / "res", reference)
    part = tmp_path / "res" / load_scenario(tmp_path / "cfg.toml").partition
    assert list((part / "_claims").iterdir()) == []  # every claim released
    manifest = json.loads((part / "_manifest.json").read_text())
    assert all(f["checksum"].startswith("sha256-rows-1:") for f in manifest["files"])


def test_claim_of_a_sigkilled_owner_is_taken_over(tmp_path, reference):
    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    part = tmp_path / "res" / load_scenario(tmp_path / "cfg.toml").partition
    proc = start(tmp_path)
    t0 = time.monotonic()
    held = []
    while not held:
        held = list((part / "_claims").glob("chunk-*.claim")) if part.is_dir() else []
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() - t0 < 120, "no claim appeared"
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    left = [p for p in (part / "_claims").glob("chunk-*.claim")]
    assert left, "the kill came after the claim was released"
    c = int(left[0].stem.split("-")[1])
    owner = json.loads(left[0].read_text())
    assert owner["pid"] == proc.pid and owner["host"] == socket.gethostname()
    assert not (part / f"chunk-{c:06d}.parquet").exists()
    (cl,) = ParquetStore(part).describe(verify=False)["claims"]  # what `stoop info` shows
    assert cl["chunk"] == c and cl["gone"]

    sc = load_scenario(tmp_path / "cfg.toml", {"out": str(tmp_path / "res")})
    sw = Sweep(sc, threads=1)
    assert c in [ch.id for ch in sw.todo]
    for _ in sw.run():
        pass
    assert sw.complete and not sw.by_others
    assert str(part / f"chunk-{c:06d}.parquet") in sw.written  # taken over, computed here
    assert list((part / "_claims").iterdir()) == []
    check_dataset(tmp_path / "res", reference)


# ------------------------------------------------------------------ the claim itself


def test_claim_is_exclusive_and_released(tmp_path):
    a, b = Claims(tmp_path), Claims(tmp_path)
    assert a.claim(3) and not b.claim(3)  # same process, other owner: alive
    info = b.read(3)
    assert info["pid"] == os.getpid() and info["host"] == socket.gethostname()
    assert {"time", "token"} <= set(info)
    b.release(3)  # not b's: nothing happens
    assert a.read(3) is not None
    a.release(3)
    assert a.read(3) is None and b.claim(3)


def _foreign(tmp_path: Path, c: int, age_s: float, host: str = "elsewhere", pid: int = 1):
    d = tmp_path / claims_mod.CLAIMS_DIR
    d.mkdir(exist_ok=True)
    p = d / f"chunk-{c:06d}.claim"
    p.write_text(json.dumps({"chunk": c, "host": host, "pid": pid, "token": "f00",
                             "time": "then"}))
    os.utime(p, (time.time() - age_s, time.time() - age_s))
    return p


def test_other_hosts_claim_is_respected_until_stale(tmp_path):
    _foreign(tmp_path, 0, age_s=10.0)
    _foreign(tmp_path, 1, age_s=claims_mod.STALE_CLAIM_S + 60)
    cl = Claims(tmp_path)
    assert not cl.claim(0)  # another host, heartbeat recent: alive as far as we can tell
    assert cl.claim(1)  # no heartbeat for too long: taken over
    assert cl.read(1)["token"] == cl.token


def test_dead_pid_of_this_host_is_taken_over(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    _foreign(tmp_path, 0, age_s=1.0, host=socket.gethostname(), pid=p.pid)
    assert Claims(tmp_path).claim(0)


def test_a_claim_taken_over_meanwhile_is_put_back(tmp_path, monkeypatch):
    """Two processes judge the same claim dead; the slower must not remove the new one."""
    dead = {"host": "elsewhere", "pid": 1, "token": "dead", "age_s": 1e9}
    _foreign(tmp_path, 0, age_s=1.0)  # on disk now: a live claim (token f00)
    cl = Claims(tmp_path)
    cl._break(0, dead)  # judged from an earlier read
    assert cl.read(0)["token"] == "f00"


def test_temporaries_of_a_live_claim_are_kept(tmp_path):
    st = ParquetStore(tmp_path)
    other = tmp_path / ".chunk-000004.999-abcd.tmp"
    other.write_bytes(b"being written")
    _foreign(tmp_path, 4, age_s=1.0)  # held by a live process elsewhere
    assert st.remove_temporaries([4]) == [] and other.exists()
    (tmp_path / claims_mod.CLAIMS_DIR / "chunk-000004.claim").unlink()
    assert st.remove_temporaries([4]) == [str(other)]


def test_a_finished_chunk_is_never_rewritten(tmp_path, reference):
    """A second commit of a finished chunk (a wrongly broken claim) keeps the first file."""
    write_tiny(tmp_path / "cfg.toml", **{**CONFIG, "n": 40})
    sc = load_scenario(tmp_path / "cfg.toml", {"out": str(tmp_path / "res")})
    sw = Sweep(sc, threads=1)
    for _ in sw.run():
        pass
    st = sw.store
    path = st.chunk_path(0)
    before = (os.stat(path).st_ino, path.read_bytes())
    table, prov = st.read_chunk(0)
    st.write_chunk(0, table, dict(prov, host="another"))
    assert (os.stat(path).st_ino, path.read_bytes()) == before
    assert not list(path.parent.glob(".chunk-*.tmp"))


def test_an_unreaped_killed_owner_is_dead(tmp_path):
    """A SIGKILLed process whose parent has not waited for it yet (a zombie) holds nothing."""
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        p.send_signal(signal.SIGKILL)
        deadline = time.monotonic() + 10
        while Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[-1].split()[0] != "Z":
            assert time.monotonic() < deadline
            time.sleep(0.01)
        _foreign(tmp_path, 0, age_s=1.0, host=socket.gethostname(), pid=p.pid)
        assert Claims(tmp_path).claim(0)
    finally:
        p.wait()

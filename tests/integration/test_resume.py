"""A real `stoop sweep` subprocess killed (SIGKILL) or stopped (SIGTERM), then resumed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.dataset as ds
import pytest

import stoop
from stoop.config import load_scenario
from stoop.store import MemoryStore
from stoop.sweep import Sweep
from tests.scenarios import write_tiny

REPO = Path(stoop.__file__).resolve().parent.parent
#: The tiny scenario (tests/scenarios.py) in 30 chunks, t_max = 1 s: mostly timeouts of
#: 10^4 steps, half the kernel time of t_max = 2 s (what is tested is the resume, not the
#: outcomes; a chunk still takes ~0.1 s, time enough to kill the sweep mid-run).
CONFIG = {"name": "resume", "n": 480, "seed": 99, "chunk": 16, "span": 60.0,
          "integration.t_max": 1.0}
N_CHUNKS = 30


def start(cwd: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen(
        [sys.executable, "-c", "from stoop.cli import main; main()", "sweep", "cfg.toml",
         "--threads", "1", *extra],
        cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def wait_for_chunks(part: Path, k: int, proc: subprocess.Popen, timeout: float = 90) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if part.is_dir() and len(list(part.glob("chunk-*.parquet"))) >= k:
            return
        if proc.poll() is not None:
            pytest.fail(f"sweep ended before {k} chunks: {proc.stderr.read()}")
        time.sleep(0.01)
    proc.kill()
    pytest.fail("sweep too slow")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    write_tiny(d / "cfg.toml", **CONFIG)
    sw = Sweep(load_scenario(d / "cfg.toml"), MemoryStore())
    for _ in sw.run():
        pass
    return sw.store.read()


def check_dataset(root: Path, reference) -> None:
    t = ds.dataset(root, format="parquet", partitioning="hive").to_table()
    t = t.sort_by("index")
    idx = t.column("index").to_pylist()
    assert idx == list(range(480))  # no duplicate, no missing index
    assert t.select(reference.column_names).equals(reference)  # bit for bit


def test_sigkill_then_resume_is_bit_identical(tmp_path, reference):
    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    part = tmp_path / "res" / load_scenario(tmp_path / "cfg.toml").partition
    proc = start(tmp_path, "--quiet")
    wait_for_chunks(part, 3, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    done = len(list(part.glob("chunk-*.parquet")))
    assert 3 <= done < N_CHUNKS, "the kill came too late to test anything"
    # What a kill mid-write leaves behind (the kill itself may or may not have).
    (part / ".chunk-000029.424242.tmp").write_bytes(b"PAR1 truncated")
    resumed = start(tmp_path, "--quiet")
    out, err = resumed.communicate(timeout=120)
    assert resumed.returncode == 0, err
    assert "removed" in err and "stray temporary" in err
    assert not [n for n in os.listdir(part) if n.endswith(".tmp")]
    assert f"{N_CHUNKS - done} chunk files written" in " ".join(out.split())
    check_dataset(tmp_path / "res", reference)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_stops_cleanly_and_says_how_to_resume(tmp_path, reference, sig, code):
    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    part = tmp_path / "res" / load_scenario(tmp_path / "cfg.toml").partition
    proc = start(tmp_path)
    wait_for_chunks(part, 2, proc)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    text = " ".join(out.split())
    assert f"stopped by {sig.name}" in text and "nothing half-written" in text
    assert "Resume with: stoop sweep cfg.toml --threads 1" in text
    assert not [n for n in os.listdir(part) if n.endswith(".tmp")]
    on_disk = len(list(part.glob("chunk-*.parquet")))
    assert on_disk < N_CHUNKS
    # the summary counts saved rows only, never those of the dropped chunk
    import re

    saved = int(re.search(r"([\d,]+) engagements saved", text).group(1).replace(",", ""))
    table = re.findall(r"(catch|near_miss|timeout|error)[\s│|]+([\d,]+)\s", out)
    assert len(table) == 4, out
    assert saved == 16 * on_disk == sum(int(c.replace(",", "")) for _, c in table), out
    resumed = start(tmp_path, "--quiet")
    assert resumed.wait(timeout=120) == 0
    check_dataset(tmp_path / "res", reference)

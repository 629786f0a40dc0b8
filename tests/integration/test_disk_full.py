"""A sweep into a full disk (a small tmpfs): one clear line, exit 1, nothing half-written,
and the same command completes the dataset once there is space again."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tests.conftest import REPO

#: The tiny scenario (tests/scenarios.py) in 30 chunks; the output directory is --out.
CONFIG = {"name": "full", "n": 480, "seed": 5, "chunk": 16, "span": 60.0, "out": None}


def _mount(where: Path, size: str) -> str | None:
    """Mount a tmpfs of `size` at `where`; the reason when that is impossible here."""
    if shutil.which("mount") is None:
        return "no mount(8) on this machine"
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       capture_output=True, text=True)
    if r.returncode:
        return f"cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN): {r.stderr.strip()}"
    return None


def _sweep(cwd: Path, out: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    env.pop("COLUMNS", None)
    return subprocess.run(
        [sys.executable, "-c", "from stoop.cli import main; main()", "sweep", "cfg.toml",
         "--out", str(out), "--threads", "1", "--quiet"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )


def _check_visible_files(out: Path) -> int:
    """Every visible chunk file is whole (its footer reads); no temporaries are left."""
    chunks = list(out.rglob("chunk-*.parquet"))
    for c in chunks:
        pq.read_metadata(c)
    assert not [p for p in out.rglob("*") if p.name.startswith(".")], list(out.rglob(".*"))
    return len(chunks)


def test_disk_full_fails_clearly_and_resumes(tmp_path, tiny_scenario):
    mnt = tmp_path / f"tmpfs-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    reason = _mount(mnt, "48k")
    if reason:
        pytest.skip(reason)
    try:
        tiny_scenario(path=tmp_path / "cfg.toml", **CONFIG)
        r = _sweep(tmp_path, mnt / "res")
        assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        assert "No space left on device (ENOSPC)" in lines[0] and "rerun" in lines[0]
        assert "chunk-0000" in lines[0], lines[0]  # names the file it could not write
        written = _check_visible_files(mnt / "res")
        assert 0 < written < 30, written
        assert not list((mnt / "res").rglob("_manifest.json"))
        # space is back: the same command finishes the dataset
        subprocess.run(["mount", "-o", "remount,size=16m", str(mnt)], check=True)
        r = _sweep(tmp_path, mnt / "res")
        assert r.returncode == 0, r.stderr
        assert _check_visible_files(mnt / "res") == 30
        ref = _sweep(tmp_path, tmp_path / "ref")
        assert ref.returncode == 0, ref.stderr
        import pyarrow.dataset as ds

        got = ds.dataset(mnt / "res", partitioning="hive").to_table().sort_by("index")
        want = ds.dataset(tmp_path / "ref", partitioning="hive").to_table().sort_by("index")
        assert got.equals(want)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)

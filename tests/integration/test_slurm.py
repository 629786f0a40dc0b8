"""The SLURM scripts for real: a single-node slurmctld + slurmd, `scripts/slurm/submit.sh`
(a 4-task `sweep-array.sh` array and the `verify.sh` job after it), then the union of the
shards against a local run, bit for bit.

Needs SLURM and munge installed (Debian: `apt-get install -y slurm-wlm munge`; `.ci/run`
tries that) and root (slurmd launches the jobs). Skipped with the reason otherwise. The
cluster is private to the test: its own slurm.conf, state, spool and ports under a
temporary directory (`SLURM_CONF`), nothing under /etc but munge's key. The exact
commands are in docs/cluster.md, "Testing the scripts on one machine".
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from tests.conftest import REPO

pytestmark = [pytest.mark.slurm, pytest.mark.slow]

#: The tiny scenario (tests/scenarios.py) in 30 chunks; the output directory is an argument.
CONFIG = {"name": "slurm", "n": 480, "seed": 31, "chunk": 16, "span": 60.0, "out": None}
M = 4


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ok(*cmd: str, env: dict | None = None, timeout: float = 20) -> bool:
    try:
        return subprocess.run(cmd, capture_output=True, env=env, timeout=timeout).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def _munge() -> tuple[int | None, str | None]:
    """Make sure munged answers; (pid we started or None, reason it cannot)."""
    if _ok("sh", "-c", "munge -n | unmunge"):
        return None, None
    key = Path("/etc/munge/munge.key")
    if not key.exists() and not _ok("mungekey", "--create"):
        return None, "cannot create /etc/munge/munge.key (mungekey --create failed)"
    Path("/run/munge").mkdir(parents=True, exist_ok=True)
    shutil.chown("/run/munge", "munge", "munge")
    subprocess.run(["runuser", "-u", "munge", "--", "munged"], capture_output=True)
    for _ in range(50):
        if _ok("sh", "-c", "munge -n | unmunge"):
            pid = Path("/run/munge/munged.pid")
            return (int(pid.read_text()) if pid.exists() else None), None
        time.sleep(0.1)
    return None, "munged did not start (munge -n | unmunge fails)"


def _conf(d: Path) -> str:
    host = socket.gethostname()
    mem = int(Path("/proc/meminfo").read_text().split()[1]) // 1024 // 2
    return f"""ClusterName=stooptest
SlurmctldHost={host}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName={host} CPUs={os.cpu_count()} RealMemory={mem} State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
"""


def _stop(pidfile: Path) -> None:
    try:
        pid = int(pidfile.read_text())
    except (OSError, ValueError):
        return
    try:
        os.kill(pid, signal.SIGTERM)
        for _ in range(50):
            os.kill(pid, 0)
            time.sleep(0.1)
    except ProcessLookupError:
        return


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """SLURM_CONF of a running one-node cluster, or skip with the reason."""
    missing = [x for x in ("slurmctld", "slurmd", "sbatch", "squeue", "munged", "munge")
               if shutil.which(x) is None and not Path("/usr/sbin", x).exists()]
    if missing:
        pytest.skip(f"SLURM not installed ({', '.join(missing)} missing): "
                    "apt-get install -y slurm-wlm munge")
    if os.geteuid() != 0:
        pytest.skip("a private slurmd needs root (it launches jobs as their user)")
    munged, reason = _munge()
    if reason:
        pytest.skip(reason)
    d = tmp_path_factory.mktemp("slurm")
    for sub in ("state", "spool"):
        (d / sub).mkdir()
    (d / "slurm.conf").write_text(_conf(d))
    env = dict(os.environ, SLURM_CONF=str(d / "slurm.conf"))
    subprocess.run(["/usr/sbin/slurmctld", "-i"], env=env, capture_output=True, timeout=30)
    subprocess.run(["/usr/sbin/slurmd"], env=env, capture_output=True, timeout=30)
    try:
        for _ in range(150):
            r = subprocess.run(["sinfo", "-h", "-o", "%T"], env=env, capture_output=True,
                               text=True)
            if r.stdout.strip() in ("idle", "mixed", "allocated"):
                break
            time.sleep(0.2)
        else:
            logs = " | ".join((d / f).read_text()[-300:] for f in ("slurmctld.log", "slurmd.log")
                              if (d / f).exists())
            pytest.skip(f"slurmctld/slurmd did not come up (sinfo: {r.stdout.strip()!r} "
                        f"{r.stderr.strip()!r}; logs: {logs})")
        yield env
    finally:
        _stop(d / "slurmd.pid")
        _stop(d / "slurmctld.pid")
        if munged:
            os.kill(munged, signal.SIGTERM)


def test_array_and_verify_equal_a_local_run(slurm, tmp_path, tiny_scenario):
    tiny_scenario(path=tmp_path / "cfg.toml", **CONFIG)
    env = dict(slurm, PYTHONPATH=str(REPO),
               PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '/usr/bin:/bin')}")
    env.pop("COLUMNS", None)
    local = subprocess.run(
        [sys.executable, "-c", "from stoop.cli import main; main()", "sweep", "cfg.toml",
         "--out", "local", "--threads", "1", "--quiet"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    assert local.returncode == 0, local.stderr
    sub = subprocess.run(
        [str(REPO / "scripts/slurm/submit.sh"), "cfg.toml", "res", str(M), "--cpus-per-task=1",
         "--mem=256M", "--time=00:10:00"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60,
    )
    assert sub.returncode == 0, sub.stderr
    words = sub.stdout.split()
    array, verify = words[2], words[words.index("verify") + 2]
    t0 = time.monotonic()
    while time.monotonic() - t0 < 400:
        q = subprocess.run(["squeue", "-h", "-j", f"{array},{verify}"], env=env,
                           capture_output=True, text=True)
        if not q.stdout.strip():
            break
        time.sleep(1)
    else:
        subprocess.run(["scancel", array, verify], env=env)
        pytest.fail(f"jobs still queued after 400 s: {q.stdout}")
    logs = {p.name: p.read_text() for p in tmp_path.glob("stoop-*.log")}
    assert len([n for n in logs if n.startswith(f"stoop-{array}_")]) == M, sorted(logs)
    vlog = logs[f"stoop-verify-{verify}.log"]
    assert "verify: slurm: complete, 480 rows" in vlog, vlog
    # verify.sh by hand gives its exit code (0: complete)
    r = subprocess.run([str(REPO / "scripts/slurm/verify.sh"), "res", str(M)], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    # each task ran its own shard, and the union is the local run, bit for bit
    files = sorted((tmp_path / "res").rglob("chunk-*.parquet"))
    assert len(files) == 30
    for f in files:
        prov = json.loads(pq.read_schema(f).metadata[b"stoop.provenance"])
        assert prov["shard"] == f"{int(f.stem.split('-')[1]) % M}/{M}", prov
    got = ds.dataset(tmp_path / "res", partitioning="hive").to_table().sort_by("index")
    want = ds.dataset(tmp_path / "local", partitioning="hive").to_table().sort_by("index")
    assert got["index"].to_pylist() == list(range(480))
    assert got.equals(want)

"""Faults, measured: SIGKILL at random moments of a sweep, and the Dask path with a worker
and then the scheduler killed. Writes benchmarks/results/faults.json.

    python scripts/faults.py                    # 20 kills + Dask, ~5 min on 2 cores
    python scripts/faults.py --trials 5 --skip-dask

Every kill is followed by the checks a reader relies on (every visible chunk file whole,
no manifest unless every chunk is there) and by a resume with the same command; the
resumed dataset must equal an uninterrupted run bit for bit (each index once, every
column's bytes). The moments: a random wall-clock time in the run, a random byte offset
inside a chunk's Parquet write, between a chunk's fsync and its rename, and inside or
just after the manifest's write. The last three are placed by the child process itself
(`--child`), which wraps pyarrow/os/stoop functions and SIGKILLs itself at that moment;
the product code has no fault hooks. The disk-full case is a test:
tests/integration/test_disk_full.py.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.dataset as ds
import pyarrow.parquet as pq

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))  # the clone's tests/ (a plain script has only scripts/ on it)
from tests.scenarios import write_tiny  # noqa: E402  (stoop-free: the children pick stoop)

N, CHUNKS = 480, 30
#: The tests' tiny scenario in 30 chunks; the output directory is --out.
CONFIG = {"name": "faults", "n": N, "seed": 2026, "chunk": 16, "span": 60.0, "out": None}
MODES = ["time"] * 10 + ["chunk-write"] * 4 + ["chunk-rename"] * 3 + ["manifest"] * 3


# ----------------------------------------------------------------------------- child


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def child(mode: str, k: int, frac: float, argv: list[str]) -> None:
    """Run `stoop ARGV` with a SIGKILL placed at the k-th chunk write / the manifest."""
    import pyarrow as pa

    import stoop.store.writer as st  # where the writes are made

    if mode == "chunk-write":  # die with `frac` of the k-th chunk's bytes on disk
        real_write, calls = st.pq.write_table, [0]

        def write_table(table: Any, where: Any, **kw: Any) -> None:
            calls[0] += 1
            if calls[0] == k:
                buf = pa.BufferOutputStream()
                real_write(table, buf, **kw)
                data = buf.getvalue().to_pybytes()
                where.write(data[: int(len(data) * frac)])
                where.flush()
                os.fsync(where.fileno())
                _die()
            real_write(table, where, **kw)

        st.pq.write_table = write_table
    elif mode == "chunk-rename":  # die with the k-th chunk whole in its temporary
        real_replace, calls = os.replace, [0]

        def replace(src: Any, dst: Any) -> None:
            if Path(dst).name.startswith("chunk-"):
                calls[0] += 1
                if calls[0] == k:
                    _die()
            real_replace(src, dst)

        st.os.replace = replace
    elif mode == "manifest":  # die inside the manifest's temporary, or just before its rename
        real_json = st.write_json_atomic

        def write_json_atomic(path: Path, obj: Any) -> None:
            if path.name != st.MANIFEST_FILE:
                return real_json(path, obj)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            text = json.dumps(obj, indent=1, sort_keys=True)
            with open(tmp, "w") as f:
                f.write(text if frac >= 0.5 else text[: int(len(text) * frac * 2)])
                f.flush()
                os.fsync(f.fileno())
            _die()

        st.write_json_atomic = write_json_atomic
    from stoop.cli import main

    sys.argv = ["stoop", *argv]
    main()


# ----------------------------------------------------------------------------- parent


def _env() -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(REPO), NUMBA_NUM_THREADS="1")
    env.pop("COLUMNS", None)
    return env


def _sweep_args(out: Path, *extra: str) -> list[str]:
    return ["sweep", "cfg.toml", "--out", str(out), "--threads", "1", "--quiet", *extra]


def _run(cwd: Path, args: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", "from stoop.cli import main; main()", *args],
                          cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=timeout)


def _table_bits(root: Path) -> dict[str, bytes]:
    """Every column's bytes, rows sorted by index; each index exactly once or not equal."""
    t = ds.dataset(root, format="parquet", partitioning="hive").to_table().sort_by("index")
    idx = t["index"].to_numpy()
    if not np.array_equal(idx, np.arange(len(idx))):
        return {"index": b"duplicated or missing rows"}
    out = {}
    for name in t.column_names:
        col = t[name].to_numpy(zero_copy_only=False)
        out[name] = col.view(np.uint64).tobytes() if col.dtype == np.float64 else repr(
            col.tolist()).encode()
    return out


def _inspect(root: Path) -> dict[str, Any]:
    """What a reader would see right after the kill."""
    chunks = sorted(root.rglob("chunk-*.parquet"))
    whole = 0
    for c in chunks:
        try:
            if pq.read_metadata(c).num_rows == 16:
                whole += 1
        except Exception:  # a visible broken chunk: the fault the atomic rename prevents
            pass
    manifest = bool(list(root.rglob("_manifest.json")))
    return {"chunks_visible": len(chunks), "chunks_whole": whole,
            "temporaries": len([p for p in root.rglob(".*") if p.is_file()]),
            "manifest": manifest,
            "ok": whole == len(chunks) and (not manifest or whole == CHUNKS)}


def kill_trials(work: Path, trials: int, rng: random.Random) -> dict[str, Any]:
    write_tiny(work / "cfg.toml", **CONFIG)
    # the reference run, watched: when its first and last chunk files appear, so that the
    # random kills fall while chunks are being computed and written, not during start-up
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", "from stoop.cli import main; main()",
                             *_sweep_args(work / "ref")], cwd=work, env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    t_first = None
    while proc.poll() is None:
        if t_first is None and list((work / "ref").rglob("chunk-*.parquet")):
            t_first = time.perf_counter() - t0
        time.sleep(0.01)
    t_ref = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr.read()
    t_first = t_first if t_first is not None else 0.0
    ref = _table_bits(work / "ref")
    rows = []
    modes = (MODES * (trials // len(MODES) + 1))[:trials]
    rng.shuffle(modes)
    for i, mode in enumerate(modes):
        out = work / f"t{i:02d}"
        k, frac = rng.randint(1, CHUNKS), rng.random()
        delay = rng.uniform(0.8 * t_first, t_ref)
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", mode, str(k), str(frac),
               "--", *_sweep_args(out)]
        if mode == "time":
            cmd = [sys.executable, "-c", "from stoop.cli import main; main()", *_sweep_args(out)]
        ts = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=work, env=_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        if mode == "time":
            try:
                proc.wait(timeout=delay)
            except subprocess.TimeoutExpired:
                proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=300)
        killed = proc.returncode == -signal.SIGKILL
        seen = _inspect(out) if out.exists() else {"chunks_visible": 0, "ok": True}
        r = _run(work, _sweep_args(out))
        same = r.returncode == 0 and _table_bits(out) == ref
        left = [p.name for p in out.rglob(".*") if p.is_file()]
        rows.append({"trial": i, "mode": mode, "k": k if mode.startswith("chunk") else None,
                     "frac": round(frac, 3) if mode != "time" else None,
                     "kill_at_s": round(delay, 2) if mode == "time" else None,
                     "killed": killed, "after_kill": seen, "resume_rc": r.returncode,
                     "identical": same, "temporaries_after_resume": left,
                     "seconds": round(time.perf_counter() - ts, 1)})
        print(f"trial {i:2d} {mode:12s} killed={killed!s:5} visible={seen['chunks_visible']:2d}"
              f" reader-ok={seen['ok']!s:5} resume={r.returncode} identical={same}",
              flush=True)
    good = [x for x in rows if x["identical"] and x["after_kill"]["ok"]
            and not x["temporaries_after_resume"]]
    return {"reference_s": round(t_ref, 1), "first_chunk_s": round(t_first, 2),
            "kill_window_s": [round(0.8 * t_first, 2), round(t_ref, 2)],
            "trials": rows, "passed": len(good),
            "killed_mid_run": sum(x["killed"] for x in rows), "of": len(rows)}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_cluster(port: int, workers: int) -> tuple[subprocess.Popen, list[subprocess.Popen]]:
    bindir = Path(sys.executable).parent
    sched = subprocess.Popen([str(bindir / "dask"), "scheduler", "--port", str(port),
                              "--no-dashboard"], env=_env(), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    time.sleep(2)
    ws = [subprocess.Popen([str(bindir / "dask"), "worker", f"tcp://127.0.0.1:{port}",
                            "--nthreads", "1", "--no-nanny", "--no-dashboard"], env=_env(),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
          for _ in range(workers)]
    time.sleep(3)
    return sched, ws


def _wait_chunks(root: Path, k: int, proc: subprocess.Popen, timeout: float = 180) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        n = len(list(root.rglob("chunk-*.parquet")))
        if n >= k:
            return n
        time.sleep(0.05)
    return len(list(root.rglob("chunk-*.parquet")))


def dask_trial(work: Path) -> dict[str, Any]:
    """A worker SIGKILLed mid-chunk, later the scheduler SIGKILLed; then a rerun."""
    write_tiny(work / "dcfg.toml", **{**CONFIG, "n": 2 * N, "integration.t_max": 4.0})
    r = _run(work, ["sweep", "dcfg.toml", "--out", str(work / "dref"), "--threads", "1",
                    "--quiet"])
    assert r.returncode == 0, r.stderr
    ref = _table_bits(work / "dref")
    port = _free_port()
    sched, ws = _dask_cluster(port, 2)
    out = work / "dask"
    args = ["sweep", "dcfg.toml", "--out", str(out), "--threads", "1", "--quiet",
            "--scheduler", f"tcp://127.0.0.1:{port}"]
    client = subprocess.Popen([sys.executable, "-c", "from stoop.cli import main; main()",
                               *args], cwd=work, env=_env(), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    at_worker_kill = _wait_chunks(out, 4, client)
    ws[0].send_signal(signal.SIGKILL)
    at_sched_kill = _wait_chunks(out, at_worker_kill + 8, client)
    sched.send_signal(signal.SIGKILL)
    t0 = time.perf_counter()
    try:
        cout, cerr = client.communicate(timeout=120)
        hung = False
    except subprocess.TimeoutExpired:
        client.kill()
        cout, cerr = client.communicate()
        hung = True
    client_s = time.perf_counter() - t0
    for w in ws[1:]:
        w.send_signal(signal.SIGKILL)
        w.wait()
    sched.wait()
    ws[0].wait()
    seen = _inspect(out)
    port = _free_port()
    sched, ws = _dask_cluster(port, 2)
    try:
        args[-1] = f"tcp://127.0.0.1:{port}"
        r = _run(work, args, timeout=300)
    finally:
        for p in (*ws, sched):
            p.send_signal(signal.SIGKILL)
            p.wait()
    same = r.returncode == 0 and _table_bits(out) == ref
    err_lines = [ln for ln in cerr.splitlines() if ln.strip()]
    return {
        "engagements": 960, "chunks": 60,
        "chunks_when_worker_killed": at_worker_kill,
        "chunks_when_scheduler_killed": at_sched_kill,
        "client_rc_after_scheduler_kill": client.returncode, "client_hung": hung,
        "client_exit_s": round(client_s, 1), "client_stderr_tail": err_lines[-3:],
        "after_kills": seen, "rerun_rc": r.returncode, "identical": same,
        "rerun_stderr_tail": [ln for ln in r.stderr.splitlines() if ln.strip()][-3:],
    }


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        mode, k, frac = sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
        return child(mode, k, frac, sys.argv[sys.argv.index("--") + 1:])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks/results/faults.json")
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="stoop-faults-"))
    t0 = time.perf_counter()
    try:
        doc: dict[str, Any] = {
            "script": "scripts/faults.py", "machine": {
                "platform": platform.platform(), "cpus": os.cpu_count(),
                "load_avg_start": os.getloadavg()},
            "kills": kill_trials(work, a.trials, random.Random(a.seed)),
        }
        if not a.skip_dask:
            doc["dask"] = dask_trial(work)
        doc["wall_s"] = round(time.perf_counter() - t0, 1)
        doc["machine"]["load_avg_end"] = os.getloadavg()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    k = doc["kills"]
    print(f"kills: {k['passed']}/{k['of']} identical after resume "
          f"({k['killed_mid_run']} killed mid-run)")
    if "dask" in doc:
        d = doc["dask"]
        print(f"dask: identical={d['identical']}, client after scheduler kill: "
              f"rc {d['client_rc_after_scheduler_kill']}, hung={d['client_hung']}")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()

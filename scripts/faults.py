"""Faults, measured: SIGKILL at random moments of a sweep, corrupted chunks, sweeps sharing
a directory (one of them SIGKILLed), and the Dask path with a worker and then the scheduler
killed. Writes benchmarks/results/faults.json.

    python scripts/faults.py                    # all of it, ~8 min on 2 cores
    python scripts/faults.py --trials 5 --skip-dask

Every kill is followed by the checks a reader relies on (every visible chunk file whole,
no manifest unless every chunk is there) and by a resume with the same command; the
resumed dataset must equal an uninterrupted run bit for bit (each index once, every
column's bytes). The moments: a random wall-clock time in the run, a random byte offset
inside a chunk's Parquet write, between a chunk's fsync and its rename, and inside or
just after the manifest's write. The last three are placed by the child process itself
(`--child`), which wraps pyarrow/os/stoop functions and SIGKILLs itself at that moment;
the product code has no fault hooks. A kill trial counts as killed only when the process
died of the SIGKILL (a "time" kill drawn after the run had exited finished first), and as
killed mid-run when the dataset was then incomplete; the three are reported apart.

Corruption: a finished dataset with one chunk damaged (bytes of its data pages flipped
with the footer intact, one bit of one value in a file that still decodes, truncation)
must be listed as damaged by `stoop info`, skipped with a warning by `stoop analyze`
(exit 0, INCOMPLETE), and healed by a resume: the damaged file kept byte for byte in
_quarantine/, the dataset equal to the reference bit for bit.

Concurrent writers: two sweeps started together on one directory (in half the trials one
SIGKILLed at a random moment) must leave the reference dataset with every chunk written
once, the engagements computed adding up to about n (not 2n), and the survivor finishing
alone by taking the dead one's claim over. The disk-full case is a test:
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
        real_replace, real_link, calls = os.replace, os.link, [0]

        def commit(real: Any) -> Any:
            def wrapped(src: Any, dst: Any) -> None:
                if Path(dst).name.startswith("chunk-"):
                    calls[0] += 1
                    if calls[0] == k:
                        _die()
                real(src, dst)
            return wrapped

        # the commit is a hard link (a rename where the file system has none)
        st.os.replace, st.os.link = commit(real_replace), commit(real_link)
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
        outcome = ("finished first" if not killed else
                   "killed after the last chunk" if seen.get("manifest") or
                   seen.get("chunks_visible") == CHUNKS else "killed mid-run")
        r = _run(work, _sweep_args(out))
        same = r.returncode == 0 and _table_bits(out) == ref
        left = [p.name for p in out.rglob(".*") if p.is_file()]
        rows.append({"trial": i, "mode": mode, "k": k if mode.startswith("chunk") else None,
                     "frac": round(frac, 3) if mode != "time" else None,
                     "kill_at_s": round(delay, 2) if mode == "time" else None,
                     "killed": killed, "outcome": outcome, "after_kill": seen,
                     "resume_rc": r.returncode,
                     "identical": same, "temporaries_after_resume": left,
                     "seconds": round(time.perf_counter() - ts, 1)})
        print(f"trial {i:2d} {mode:12s} {outcome:27s} visible={seen['chunks_visible']:2d}"
              f" reader-ok={seen['ok']!s:5} resume={r.returncode} identical={same}",
              flush=True)
    good = [x for x in rows if x["identical"] and x["after_kill"]["ok"]
            and not x["temporaries_after_resume"]]
    by_outcome = {}
    for name in ("killed mid-run", "killed after the last chunk", "finished first"):
        these = [x for x in rows if x["outcome"] == name]
        by_outcome[name] = {"trials": len(these), "passed": sum(x in good for x in these)}
    return {"reference_s": round(t_ref, 1), "first_chunk_s": round(t_first, 2),
            "kill_window_s": [round(0.8 * t_first, 2), round(t_ref, 2)],
            "trials": rows, "passed": len(good), "by_outcome": by_outcome,
            "killed": sum(x["killed"] for x in rows),
            "killed_mid_run": by_outcome["killed mid-run"]["trials"], "of": len(rows)}


# ----------------------------------------------------------------- corruption, sharing


def _flip_pages(path: Path, rng: random.Random) -> None:
    data = bytearray(path.read_bytes())
    footer = len(data) - 8 - int.from_bytes(data[-8:-4], "little")
    for p in rng.sample(range(4, footer), min(1000, footer - 4)):
        data[p] ^= 0xFF
    path.write_bytes(bytes(data))


def _flip_value(path: Path, rng: random.Random) -> None:
    import pyarrow as pa

    t = pq.read_table(path)
    meta = t.schema.metadata
    col = rng.choice(["t_end", "min_distance", "falcon_max_speed", "N"])
    x = t[col].to_numpy().copy()
    x.view(np.uint64)[rng.randrange(len(x))] ^= 1 << rng.randrange(52)  # a mantissa bit
    t = t.set_column(t.column_names.index(col), col, pa.array(x))
    pq.write_table(t.replace_schema_metadata(meta), path, compression="zstd",
                   write_page_checksum=True)


def _truncate(path: Path, rng: random.Random) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: rng.randrange(len(data) // 4, len(data) - 1)])


DAMAGES = {"data pages": _flip_pages, "one value bit": _flip_value, "truncated": _truncate}


def corruption_trials(work: Path, trials: int, rng: random.Random) -> dict[str, Any]:
    """Damage one chunk of a finished dataset; info lists it, analyze skips it, a resume heals."""
    ref = _table_bits(work / "ref")
    rows = []
    kinds = (list(DAMAGES) * trials)[:trials]
    for i, kind in enumerate(kinds):
        out = work / f"c{i:02d}"
        shutil.copytree(work / "ref", out)
        c = rng.randrange(CHUNKS)
        victim = next(out.rglob(f"chunk-{c:06d}.parquet"))
        DAMAGES[kind](victim, rng)
        broken = victim.read_bytes()
        r = _run(work, ["info", str(out), "--json"])
        (d,) = json.loads(r.stdout)
        listed = [x["chunk"] for x in d["damaged"]] == [c] and c in d["missing"]
        a = _run(work, ["analyze", str(out), "--bins", "10", "--splines", "4"])
        err = " ".join(a.stderr.split())
        skipped = (a.returncode == 0 and f"chunk-{c:06d}.parquet" in err
                   and "skipped damaged chunk" in err and "incomplete" in err.lower())
        r = _run(work, _sweep_args(out))
        quarantined = [p.read_bytes() == broken for p in out.rglob("_quarantine/*.parquet")]
        same = r.returncode == 0 and _table_bits(out) == ref
        rows.append({"trial": i, "damage": kind, "chunk": c, "info_lists_it": listed,
                     "info_reason": (d["damaged"] or [{}])[0].get("reason"),
                     "analyze_rc": a.returncode, "analyze_skips_it": skipped,
                     "resume_rc": r.returncode, "kept_in_quarantine": quarantined == [True],
                     "identical": same})
        print(f"corrupt {i:2d} {kind:14s} listed={listed!s:5} analyze-skips={skipped!s:5} "
              f"quarantined={quarantined == [True]!s:5} identical={same}", flush=True)
    good = [x for x in rows if x["info_lists_it"] and x["analyze_skips_it"]
            and x["kept_in_quarantine"] and x["identical"]]
    return {"trials": rows, "passed": len(good), "of": len(rows)}


def _saved(stdout: str) -> int | None:
    import re

    m = re.search(r"([\d,]+) engagements saved", stdout)
    return int(m.group(1).replace(",", "")) if m else None


def concurrent_trials(work: Path, trials: int, rng: random.Random,
                      t_ref: float) -> dict[str, Any]:
    """Two sweeps on one directory at once; in odd trials one is SIGKILLed mid-run."""
    ref = _table_bits(work / "ref")
    rows = []
    for i in range(trials):
        out = work / f"w{i:02d}"
        kill = i % 2 == 1
        procs = [subprocess.Popen([sys.executable, "-c", "from stoop.cli import main; main()",
                                   *_sweep_args(out)], cwd=work, env=_env(),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for _ in range(2)]
        killed = False
        if kill:
            try:
                procs[1].wait(timeout=rng.uniform(0.3, 0.8) * t_ref)
            except subprocess.TimeoutExpired:
                procs[1].send_signal(signal.SIGKILL)
        outs = [None, procs[1].communicate(timeout=300)]  # the killed one first: reaped
        outs[0] = procs[0].communicate(timeout=300)
        killed = procs[1].returncode == -signal.SIGKILL
        finished = [p.returncode == 0 and "dataset complete" in o
                    for p, (o, _) in zip(procs, outs, strict=True)]
        counts = [_saved(o) for o, _ in outs]
        files = sorted(out.rglob("chunk-*.parquet"))
        pids = [json.loads(pq.read_schema(f).metadata[b"stoop.provenance"])["pid"]
                for f in files]
        per_pid = {str(p.pid): pids.count(p.pid) for p in procs}
        claims = [p.name for p in out.rglob("_claims/*")]
        temps = [p.name for p in out.rglob(".*") if p.is_file()]
        same = _table_bits(out) == ref if files else False
        ok = (same and finished[0] and (finished[1] or killed) and not claims and not temps
              and len(files) == CHUNKS)
        rows.append({"trial": i, "killed_one": killed, "finished": finished,
                     "engagements_saved": counts, "chunk_files_by_pid": per_pid,
                     "claims_left": claims, "temporaries_left": temps,
                     "identical": same, "ok": ok})
        print(f"concurrent {i:2d} kill={kill!s:5} killed={killed!s:5} saved={counts} "
              f"files-by-pid={list(per_pid.values())} identical={same} ok={ok}", flush=True)
    return {"trials": rows, "passed": sum(x["ok"] for x in rows), "of": len(rows)}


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
    ap.add_argument("--corruptions", type=int, default=6)
    ap.add_argument("--concurrent", type=int, default=6)
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--parts", default="kills,corruption,concurrent,dask",
                    help="comma-separated parts to run; the others are kept from --out")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks/results/faults.json")
    a = ap.parse_args()
    parts = set(a.parts.split(","))
    if a.skip_dask:
        parts.discard("dask")
    work = Path(tempfile.mkdtemp(prefix="stoop-faults-"))
    t0 = time.perf_counter()
    try:
        doc: dict[str, Any] = json.loads(a.out.read_text()) if a.out.exists() else {}
        doc.update({"script": "scripts/faults.py"})
        machine = {"platform": platform.platform(), "cpus": os.cpu_count(),
                   "load_avg_start": os.getloadavg()}
        # the reference run (work/ref) is made by the kill trials' first step
        kills = kill_trials(work, a.trials if "kills" in parts else 0, random.Random(a.seed))
        if "kills" in parts:
            doc["kills"] = kills
        if "corruption" in parts:
            doc["corruption"] = corruption_trials(work, a.corruptions,
                                                  random.Random(a.seed + 1))
        if "concurrent" in parts:
            doc["concurrent"] = concurrent_trials(work, a.concurrent,
                                                  random.Random(a.seed + 2),
                                                  kills["reference_s"])
        if "dask" in parts:
            doc["dask"] = dask_trial(work)
        machine["load_avg_end"] = os.getloadavg()
        for part in parts:
            doc.setdefault("runs", {})[part] = dict(machine, wall_s=round(
                time.perf_counter() - t0, 1))
        if parts == {"kills", "corruption", "concurrent", "dask"}:
            doc["machine"], doc["wall_s"] = machine, round(time.perf_counter() - t0, 1)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    k = doc.get("kills", {})
    if "by_outcome" in k:
        print(f"kills: {k['passed']}/{k['of']} identical after resume; "
              + ", ".join(f"{name}: {v['passed']}/{v['trials']}"
                          for name, v in k["by_outcome"].items()))
    for key in ("corruption", "concurrent"):
        if key in doc:
            print(f"{key}: {doc[key]['passed']}/{doc[key]['of']}")
    if "dask" in doc:
        d = doc["dask"]
        print(f"dask: identical={d['identical']}, client after scheduler kill: "
              f"rc {d['client_rc_after_scheduler_kill']}, hung={d['client_hung']}")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()

"""What the chunk checksums cost on a 10^6-row dataset: writing, `stoop info`, a resume.

A synthetic dataset (random rows of the results schema, 200 chunks of 5 000, written by
`ParquetStore.write_chunk`, so with checksums and page CRCs exactly as a sweep writes
them) stands in for a 10^6-engagement sweep, which would take hours here. Measured:

* write: all chunks, and the digest's share of it;
* `stoop info DIR` (every chunk verified) and `stoop info --quick DIR` (footers only), as
  subprocesses, import included;
* a resume of the complete dataset (`stoop sweep CFG`: open, verify every chunk, no work,
  manifest), against the same with the content check switched off (footers only, what
  a resume did before);
* per-chunk reads: plain, with pyarrow's page-CRC verification, and stoop's full check.

    python benchmarks/bench_checksums.py [--n 1000000] [--chunk 5000]

Writes benchmarks/results/checksums.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from stoop.config import scenario_from_dict  # noqa: E402
from stoop.machine import cpu_model  # noqa: E402
from stoop.plan import plan  # noqa: E402
from stoop.schema import RESULT_DTYPE  # noqa: E402
from stoop.store import ParquetStore  # noqa: E402
from stoop.store import checksum as ck  # noqa: E402
from stoop.sweep import Sweep, chunk_output, environment, identity  # noqa: E402
from tests.scenarios import tiny_doc, to_toml  # noqa: E402


def synthetic_rows(start: int, stop: int, rng: np.random.Generator) -> np.ndarray:
    rows = np.zeros(stop - start, RESULT_DTYPE)
    for name in RESULT_DTYPE.names:
        kind = RESULT_DTYPE[name].kind
        if name == "index":
            rows[name] = np.arange(start, stop)
        elif name == "outcome":
            rows[name] = rng.integers(0, 3, stop - start)
        elif kind == "f":
            rows[name] = rng.random(stop - start) * 100
        else:
            rows[name] = rng.integers(1, 400_000, stop - start)
    return rows


def timed(cmd: list[str], cwd: Path) -> tuple[float, str]:
    env = dict(os.environ, PYTHONPATH=str(REPO), COLUMNS="200")
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode:
        raise SystemExit(f"{cmd}: exit {r.returncode}\n{r.stderr}")
    return dt, r.stdout + r.stderr


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--chunk", type=int, default=5000)
    args = ap.parse_args()
    stoop_cli = [sys.executable, "-c", "from stoop.cli import main; main()"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        doc = tiny_doc(name="cksum", n=args.n, chunk=args.chunk, out=str(work / "res"))
        (work / "cfg.toml").write_text(to_toml(doc))
        sc = scenario_from_dict(doc)
        st = ParquetStore(sc.out / sc.partition)
        ident = identity(sc)
        st.open(ident)
        env = environment(sc.kernel)
        rng = np.random.default_rng(0)
        write_s = digest_s = 0.0
        for ch in plan(sc.n, sc.chunk):
            out = chunk_output(sc, ch, [(synthetic_rows(ch.start, ch.stop, rng), 0.0)], env,
                               ident["config_hash"], "now", time.perf_counter())
            t0 = time.perf_counter()
            ck.content_digest(out.table, {})
            digest_s += time.perf_counter() - t0
            t0 = time.perf_counter()
            st.write_chunk(ch.id, out.table, out.provenance)
            write_s += time.perf_counter() - t0
        assert st.finalize()
        files = sorted(st.dir.glob("chunk-*.parquet"))
        size = sum(f.stat().st_size for f in files)

        reads = {}
        for name, fn in (
            ("plain read", lambda f: pq.read_table(f)),
            ("read with pyarrow page CRCs", lambda f: pq.read_table(
                f, page_checksum_verification=True)),
            ("stoop check (page CRCs + content digest)", ck.verify_file),
        ):
            t0 = time.perf_counter()
            for f in files:
                fn(f)
            reads[name] = round(time.perf_counter() - t0, 3)

        info_s, text = timed([*stoop_cli, "info", "res"], work)
        assert "every chunk's contents" in text, text
        quick_s, _ = timed([*stoop_cli, "info", "--quick", "res"], work)
        resume_s, text = timed([*stoop_cli, "sweep", "cfg.toml", "--quiet"], work)
        assert "dataset complete" in text, text

        def resume_in_process(check: bool) -> float:
            real = ParquetStore.verify
            if not check:
                ParquetStore.verify = lambda self, chunks=None: {}  # footers only
            try:
                t0 = time.perf_counter()
                sw = Sweep(sc)
                for _ in sw.run():
                    pass
                assert sw.complete
                return time.perf_counter() - t0
            finally:
                ParquetStore.verify = real

        resume_checked = resume_in_process(True)
        resume_footers = resume_in_process(False)

    res = {
        "machine": cpu_model(), "cores": os.cpu_count(), "load_average": os.getloadavg(),
        "n": args.n, "chunk": args.chunk, "files": len(files), "dataset_MiB": size / 2**20,
        "write_s": round(write_s, 3), "digest_at_write_s": round(digest_s, 3),
        "reads_s": reads,
        "info_s": round(info_s, 2), "info_quick_s": round(quick_s, 2),
        "resume_cli_s": round(resume_s, 2),
        "resume_in_process_s": {"checksums": round(resume_checked, 3),
                                "footers only": round(resume_footers, 3)},
    }
    print(json.dumps(res, indent=1))
    out = REPO / "benchmarks" / "results" / "checksums.json"
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

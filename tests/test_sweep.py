"""Sweeps over the real kernel on tiny scenarios: stores agree, provenance, stop/resume, CLI."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pyarrow.parquet as pq
import pytest

import stoop
from stoop.config import CONFIG_DIR, scenario_from_dict
from stoop.fingerprint import kernel_id
from stoop.kernel import OUTCOMES
from stoop.plan import Shard
from stoop.store import MemoryStore
from stoop.sweep import Sweep, calibrate
from tests.conftest import cli
from tests.scenarios import tiny_doc

REPO = Path(stoop.__file__).resolve().parent.parent


def tiny(out: Path | str = "results", **run) -> stoop.config.Scenario:
    """60 short engagements close to the prey: catches, near misses and timeouts in < 1 s."""
    return scenario_from_dict(tiny_doc(**{"n": 60, "out": str(out), **run}))


def run_all(sw: Sweep) -> list:
    return list(sw.run())


def test_memory_and_parquet_stores_hold_the_same_results(tmp_path):
    mem = Sweep(tiny(tmp_path), MemoryStore())
    reports = run_all(mem)
    disk = Sweep(tiny(tmp_path))
    run_all(disk)
    a, b = mem.store.read(), disk.store.read()
    assert a.equals(b)
    assert a.column("index").to_pylist() == list(range(60))
    # The batch reports add up to what was stored.
    counts = np.sum([r.outcomes for r in reports], axis=0)
    stored = [a.column("outcome").to_pylist().count(o) for o in OUTCOMES]
    assert counts.tolist() == stored and sum(stored) == 60
    assert len(set(a.column("outcome").to_pylist())) >= 2  # the scenario is not degenerate
    assert mem.complete and disk.complete
    assert [Path(p).name for p in disk.written] == [f"chunk-{c:06d}.parquet" for c in range(3)]


def test_provenance_in_every_file(tmp_path):
    sc = tiny(tmp_path)
    sw = Sweep(sc, threads=1)
    run_all(sw)
    for c, path in enumerate(sw.written):
        meta = pq.read_metadata(path).metadata
        assert meta[b"stoop.format"] == b"1"
        assert json.loads(meta[b"stoop.config"]) == sc.resolved()
        p = json.loads(meta[b"stoop.provenance"])
        assert p["config_hash"] == sc.config_hash()
        assert p["kernel_id"] == kernel_id(sc.kernel) and p["kernel"] == sc.kernel
        assert (p["seed"], p["chunk"], p["index_start"], p["index_stop"]) == (
            11, c, 20 * c, 20 * c + 20,
        )
        assert p["numba_version"] == numba.__version__
        assert p["stoop_version"] == stoop.__version__
        assert p["host"] == socket.gethostname()
        assert "git_commit" in p and p["started"] <= p["finished"]
        assert 0 < p["kernel_s"] <= p["wall_s"]
        assert p["n_steps"] == sum(pq.read_table(path).column("n_steps").to_pylist())


def test_stop_drops_the_open_chunk_and_resume_completes_it(tmp_path):
    sc = tiny(tmp_path)
    calls = []

    def stop_on_third_call() -> bool:
        calls.append(1)
        return len(calls) >= 3

    # Tiny batches (8 engagements): the third call falls inside chunk 0 or 1.
    first = Sweep(sc, target_batch_s=1e-9)
    run_all_reports = list(first.run(stop_on_third_call))
    assert first.interrupted and not first.complete
    done_before = first.store.finished()
    committed = {r.chunk for r in run_all_reports if r.path}
    assert done_before == committed and len(done_before) < 3
    assert not [n for n in os.listdir(first.store.dir) if n.endswith(".tmp")]
    again = Sweep(sc)
    assert {c.id for c in again.done} == done_before
    run_all(again)
    assert again.complete
    ref = Sweep(tiny(tmp_path), MemoryStore())
    run_all(ref)
    assert again.store.read().equals(ref.store.read())


def test_dry_run_writes_nothing_and_calibrates(tmp_path):
    sc = tiny(tmp_path / "out")
    sw = Sweep(sc, dry_run=True)
    assert len(sw.todo) == 3 and not (tmp_path / "out").exists()
    with pytest.raises(RuntimeError, match="dry-run"):
        next(sw.run())
    cal = calibrate(sc, first=6, budget_s=0.0)  # one call of the first sample only
    assert cal["engagements"] == 6 and cal["mean_steps"] > 0 and cal["ns_per_step"] > 0
    big = calibrate(sc, first=4, budget_s=60.0)  # grows to every engagement of the plan
    assert big["engagements"] == sc.n and 0.0 < big["rel_error"] < 1.0
    assert not (tmp_path / "out").exists()


def test_shard_plans_partition_the_chunks(tmp_path):
    sc = tiny(tmp_path, n=95, chunk=10)
    ids = [[c.id for c in Sweep(sc, shard=Shard(i, 4), dry_run=True).chunks] for i in range(4)]
    assert sorted(sum(ids, [])) == list(range(10))
    assert ids[1] == [1, 5, 9]
    with pytest.raises(stoop.errors.ConfigError, match=r"--shard = '4/4': I/M with 0 <= I < M"):
        Shard.parse("4/4")
    with pytest.raises(stoop.errors.ConfigError, match=r"--shard = 'x': I/M with integers"):
        Shard.parse("x")


# --- the command line (a real subprocess: exit codes, nothing written) --------------------




@pytest.mark.parametrize(
    ("args", "message", "overrides"),
    [
        (["--n", "0"], r"n = 0: an integer in \[1, ", {}),
        (["--chunk", "0"], r"chunk = 0: an integer in \[1, ", {}),
        (["--seed", "-3"], r"seed = -3: an integer in \[0, ", {}),
        (["--shard", "2/2"], r"--shard = '2/2': I/M with 0 <= I < M", {}),
        (["--threads", "0"], r"--threads = 0: an integer >= 1", {}),
        (["--prey", "eagle"], r"'eagle' is not one of 'straight', 'smooth', 'jinking'", {}),
        (["--kernel", "gpu"], r"'gpu' is not one of 'scalar', 'lanes'", {}),
        # what the lanes kernel does not compute (stoop.kernels.scope.check_lanes_model)
        (["--kernel", "lanes", "--prey", "jinking"],
         r"flight.mode_rule = 'paper_text': the lanes kernel supports only code",
         {"flight.mode_rule": "paper_text"}),
        (["--fast"], r"--fast = True: not valid for this scenario: integration.dt_far",
         {"guidance.tau": 0.0005}),
    ],
)
def test_cli_bad_input_exit_2_and_nothing_written(tmp_path, tiny_scenario, args, message,
                                                  overrides):
    tiny_scenario(**overrides)
    r = cli("sweep", "tiny.toml", *args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert __import__("re").search(message, " ".join((r.stderr + r.stdout).split())), r.stderr
    assert sorted(os.listdir(tmp_path)) == ["tiny.toml"]


def test_cli_bad_config_file_exit_2(tmp_path):
    (tmp_path / "bad.toml").write_text('[integration]\ndt = -1.0\nout = "x"\n')
    r = cli("sweep", "bad.toml", cwd=tmp_path)
    assert r.returncode == 2
    assert "integration.out = '/" not in r.stderr
    assert "integration.out = 'x': unknown key; allowed: dt, t_max" in " ".join(r.stderr.split())
    assert sorted(os.listdir(tmp_path)) == ["bad.toml"]


def test_cli_sweep_resume_refuse_fresh_and_info(tmp_path, tiny_scenario):
    tiny_scenario()
    dry = cli("sweep", "tiny.toml", "--dry-run", cwd=tmp_path)
    assert dry.returncode == 0, dry.stderr
    assert "estimate" in dry.stdout and not (tmp_path / "res").exists()
    r = cli("sweep", "tiny.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "dataset complete" in r.stdout and "catch" in r.stdout
    part = tmp_path / "res" / tiny().partition
    assert sorted(p.name for p in part.glob("chunk-*.parquet")) == [
        "chunk-000000.parquet", "chunk-000001.parquet",
    ]
    again = cli("sweep", "tiny.toml", "--quiet", cwd=tmp_path)
    assert again.returncode == 0 and "0 chunk files written" in " ".join(again.stdout.split())
    other = cli("sweep", "tiny.toml", "--seed", "12", "--quiet", cwd=tmp_path)
    assert other.returncode == 2
    text = " ".join(other.stderr.split())
    assert "holds a run of a different config" in text and "run.seed: 11 -> 12" in text
    fresh = cli("sweep", "tiny.toml", "--seed", "12", "--quiet", "--fresh", cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr
    info = cli("info", "res", cwd=tmp_path)
    assert info.returncode == 0, info.stderr
    out = " ".join(info.stdout.split())
    assert "40 of 40 (complete)" in out and "seed 12" in out
    js = json.loads(cli("info", "res", "--json", cwd=tmp_path).stdout)
    assert js[0]["rows"] == 40 and js[0]["identity"]["seed"] == 12


def test_short_form_uses_the_baseline_of_the_prey():
    from stoop.cli.sweep import resolve_scenario

    sc = resolve_scenario(None, n=1000, prey="smooth")
    assert sc.name == "baseline-smooth" and sc.n == 1000
    assert (
        sc.config_hash()
        == resolve_scenario(CONFIG_DIR / "baseline-smooth.toml", n=1000).config_hash()
    )


def test_kernel_flag_overrides_the_file_and_enters_the_hash():
    from stoop.cli.sweep import resolve_scenario

    plain = resolve_scenario(None, n=1000, prey="jinking")  # the default: lanes (issue #20)
    scalar = resolve_scenario(None, n=1000, prey="jinking", kernel="scalar")
    assert (plain.kernel, scalar.kernel) == ("lanes", "scalar")
    assert scalar.config_hash() != plain.config_hash()  # a lanes run never resumes a scalar one
    assert resolve_scenario(None, n=1000, prey="jinking", kernel="lanes").config_hash() == (
        plain.config_hash()
    )


def test_worker_takes_its_shard_from_slurm(tmp_path, tiny_scenario):
    tiny_scenario(n=60)  # 3 chunks
    env = dict(os.environ, PYTHONPATH=str(REPO), SLURM_ARRAY_TASK_ID="1",
               SLURM_ARRAY_TASK_COUNT="2", SLURM_CPUS_PER_TASK="1")
    r = subprocess.run(
        [sys.executable, "-c", "from stoop.cli import main; main()", "worker", "tiny.toml"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "shard 1/2, 1 chunks to do" in r.stderr
    part = tmp_path / "res" / tiny().partition
    assert [p.name for p in part.glob("chunk-*.parquet")] == ["chunk-000001.parquet"]
    missing = cli("worker", "tiny.toml", cwd=tmp_path)  # no SLURM variables, no --shard
    assert missing.returncode == 2 and "SLURM_ARRAY_TASK_ID" in missing.stderr

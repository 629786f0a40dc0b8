"""`stoop reproduce`: studies through `Sweep`, resume, `--only`, bad input, the report.

Tiny scale: 40 engagements per baseline (10 per secondary scenario), dt = 1e-3, t_max 3 s,
and strategies within 60 m of the prey so that some engagements end in a catch.
"""

from __future__ import annotations

import collections
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stoop import reproduce as rp
from stoop.cli import app
from stoop.config import load_scenario

runner = CliRunner()

TINY = [
    "--set", "integration.t_max=3.0", "--set", "integration.dt=1e-3",
    "--set", "sampling.distance=[0.0, 60.0]", "--bins", "8", "--splines", "5",
    "--threads", "1",
]
NEAR = ["--set", "sampling.altitude=[0.0, 60.0]"]


def _run(*args: str):
    r = runner.invoke(app, ["reproduce", *args])
    return r


def _chunks(root: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in root.rglob("chunk-*.parquet")}


@pytest.fixture(scope="module")
def table1_run(tmp_path_factory) -> tuple[Path, Path, str]:
    tmp = tmp_path_factory.mktemp("repro")
    out, rep = tmp / "results", tmp / "report"
    r = _run("--scale", "40", "--out", str(out), "--report", str(rep), "--only", "table1",
             *TINY, *NEAR)
    assert r.exit_code == 0, r.output
    return out, rep, r.output


def test_table1_report_has_paper_and_ours(table1_run) -> None:
    out, rep, _ = table1_run
    text = (rep / "REPORT.md").read_text()
    assert "## Table 1" in text
    for paper in ("| 1–6 |", "| 150–200 |", "| 5.6 |", "| 350 |", "| 1500 |", "| 641 |",
                  "| >105 |", "| 35–45 |"):
        assert paper in text, paper
    for prey in ("jinking", "smooth", "straight"):
        assert f"| baseline-{prey} | 40 / 40 | 10/10 |" in text
        assert f"| {prey} | 40 | N* |" in text  # analysed: a fitted row, not "not analysed"
        assert (rep / f"fig4-{prey}.png").stat().st_size > 1000
    assert "## Mechanisms" not in text and "## Flight envelope" not in text
    # every baseline chunk is a file of the ordinary sweep layout
    assert len(_chunks(out)) == 30


def test_rerun_resumes_without_rerunning(table1_run) -> None:
    out, rep, first = table1_run
    assert first.count("chunk ") == 30
    before = _chunks(out)
    r = _run("--scale", "40", "--out", str(out), "--report", str(rep), "--only", "table1",
             *TINY, *NEAR)
    assert r.exit_code == 0, r.output
    assert "chunk " not in r.output.replace("chunk commits", "")
    assert _chunks(out) == before


def test_resume_reads_each_footer_once(table1_run, monkeypatch) -> None:
    """A resumed round robin reads each chunk file's footer once, not once per round and
    scenario (run_round_robin shares one store per scenario), and runs nothing."""
    from stoop.store import writer

    out, _, _ = table1_run
    ov = {"integration.t_max": 3.0, "integration.dt": 1e-3, "sampling.distance": [0.0, 60.0],
          "sampling.altitude": [0.0, 60.0]}
    reads: collections.Counter[str] = collections.Counter()
    real = writer.pq.read_metadata

    def counting(path, *args, **kwargs):
        reads[str(path)] += 1
        return real(path, *args, **kwargs)

    monkeypatch.setattr(writer.pq, "read_metadata", counting)
    assert list(rp.run_studies(["table1"], 40, out, threads=1, overrides=ov)) == []
    files = {str(p) for p in _chunks(out)}
    assert len(files) == 30 and set(reads) == files
    assert max(reads.values()) == 1, reads.most_common(3)


def test_resume_reruns_a_chunk_with_damaged_content(tmp_path: Path) -> None:
    """A chunk file whose footer reads fine but whose rows fail their checksum is not
    finished: the resumed round robin sets it aside and recomputes the same rows."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    ov = {"integration.t_max": 1.0, "integration.dt": 1e-3, "sampling.distance": [0.0, 60.0]}
    assert len(list(rp.run_studies(["table1"], 40, tmp_path, threads=1, overrides=ov))) == 30
    (path,) = tmp_path.rglob("scenario=baseline-smooth/**/chunk-000003.parquet")
    good = pq.read_table(path)
    x = good["t_end"].to_numpy().copy()
    x.view(np.uint64)[2] ^= 1  # one last mantissa bit, fresh page checksums
    bad = good.set_column(good.column_names.index("t_end"), "t_end", pa.array(x))
    pq.write_table(bad, path, compression="zstd", write_page_checksum=True)
    again = list(rp.run_studies(["table1"], 40, tmp_path, threads=1, overrides=ov))
    assert [(p.scenario, p.chunk) for p in again] == [("baseline-smooth", 3)]
    assert len(list(path.parent.glob("_quarantine/chunk-000003.*.parquet"))) == 1
    redone = pq.read_table(path)
    assert redone.replace_schema_metadata(None).equals(good.replace_schema_metadata(None))


def test_interrupted_run_resumes(tmp_path: Path) -> None:
    ov = {"integration.t_max": 1.0, "integration.dt": 1e-3, "sampling.distance": [0.0, 60.0]}
    calls = {"n": 0}

    def stop_after_some() -> bool:
        calls["n"] += 1
        return calls["n"] > 4

    done = list(rp.run_studies(["table1"], 40, tmp_path, threads=1, overrides=ov,
                               should_stop=stop_after_some))
    assert 0 < len(done) < 30
    # round robin: the scenarios of a phase advance together
    per = {s: sum(d.scenario == s for d in done) for s in rp.BASELINES}
    assert max(per.values()) - min(per.values()) <= 1
    kept = _chunks(tmp_path)
    rest = list(rp.run_studies(["table1"], 40, tmp_path, threads=1, overrides=ov))
    assert done[-1].interrupted and not any(d.interrupted for d in done[:-1] + rest)
    assert len(done) - 1 + len(rest) == 30  # the last of `done` wrote no chunk
    after = _chunks(tmp_path)
    assert all(after[p] == t for p, t in kept.items())  # finished chunks were not redone
    for s in rp.BASELINES:
        sc = rp.resolve(s, 40, tmp_path, ov)
        assert (sc.out / sc.partition / "_manifest.json").exists()


def test_mechanisms_fixed_altitude_and_comparisons(tmp_path: Path) -> None:
    rep = tmp_path / "rep"
    r = _run("--scale", "40", "--out", str(tmp_path / "res"), "--report", str(rep),
             "--only", "mechanisms", *TINY)
    assert r.exit_code == 0, r.output
    text = (rep / "REPORT.md").read_text()
    assert "## Table 1" not in text
    for paper in ("61.0 %", "64.0 %", "51.0 %", "42.0 %", "31.0 %", "26.0 %"):
        assert paper in text
    # the horizontal attack (altitude fixed at 0) is fitted through the dummy altitude axis
    rows = [ln for ln in text.splitlines() if ln.startswith("| mech-horizontal-112 |")]
    assert len(rows) == 2  # the status table and the mechanism table
    row = rows[-1]
    assert "not analysed" not in row, row
    assert "| 10 |" in row
    assert rp.rerender(rep) == text

def test_only_envelope_and_convergence(tmp_path: Path) -> None:
    out = tmp_path / "res"
    r = _run("--scale", "40", "--out", str(out), "--only", "envelope,convergence",
             "--dts", "0.1")
    assert r.exit_code == 0, r.output
    text = (out / "report" / "REPORT.md").read_text()
    assert "## Flight envelope" in text and "## Convergence" in text
    assert "| falcon | level_top_speed | m/s | 28.4–29 | 26.3 | -7.3 % |" in text
    assert "| distance predator to prey (m) | paper | 246 |" in text
    assert "## Table 1" not in text
    assert not list(out.rglob("*.parquet"))  # no sweep for these studies
    assert (out / "report" / "fig3-envelope.png").exists()
    assert rp.rerender(out / "report") == text  # rendered from report.json alone


@pytest.mark.parametrize(
    "args",
    [
        ["--scale", "0"],
        ["--scale", "-5"],
        ["--only", "table2"],
        ["--only", "paired,continuos"],
        ["--fast", "--scale", "1.5"],
        ["--set", "integration.dt=-1.0"],
        ["--set", "novalue"],
        ["--set", "guidance.tua=0.05"],
    ],
)
def test_bad_input_exit_2_writes_nothing(tmp_path: Path, args: list[str]) -> None:
    import subprocess
    import sys

    from stoop.cli import main  # noqa: F401  (registers the commands; main maps errors)

    code = "import sys; from stoop.cli import main; sys.argv = ['stoop', *sys.argv[1:]]; main()"
    out = tmp_path / "res"
    p = subprocess.run([sys.executable, "-c", code, "reproduce", "--out", str(out),
                        "--only", "table1", *args], capture_output=True, text=True)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "error" in (p.stderr + p.stdout).lower()
    assert not out.exists()


def test_scale_resolves_the_shipped_configs(tmp_path: Path) -> None:
    sc = rp.resolve("baseline-jinking", 20000, tmp_path)
    ref = load_scenario(rp.configs_dir() / "baseline-jinking.toml",
                        {"n": 20000, "chunk": 1000, "out": str(tmp_path)})
    assert sc.config_hash() == ref.config_hash()
    assert rp.n_for("robust-tau-0.1", 20000) == 5000
    assert rp.chunk_for(5000) == 500 and rp.chunk_for(20000) == 1000 and rp.chunk_for(3) == 1
    assert rp.parse_only(None) == rp.STUDIES
    assert rp.parse_only(["fig6,table1"]) == ("table1", "fig6")


def test_paper_ranges() -> None:
    assert rp.paper_range("1–6") == (1.0, 6.0)
    assert rp.paper_range("5.6") == (5.6, 5.6)
    assert rp.paper_range(">105") == (105.0, math.inf)
    assert rp.range_difference(3.0, "1–6") == "inside"
    assert rp.range_difference(110.0, ">105") == "inside"
    assert rp.range_difference(100.0, ">105") == "-5"
    assert rp.range_difference(7.0, "5.6") == "+1.4"


def test_interleave_advances_every_scenario(tmp_path: Path) -> None:
    ov = {"integration.t_max": 0.5, "integration.dt": 1e-3}
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 12

    done = list(rp.run_studies(["mechanisms"], 40, tmp_path, threads=1, overrides=ov,
                               should_stop=stop, interleave=True))
    seen = [d.scenario for d in done]
    # the first round already reaches a mechanism scenario (baselines-first would not)
    assert seen[:2] == ["baseline-jinking", "mech-horizontal-112"]

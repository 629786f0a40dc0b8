"""A finished, a partial, an extended and a damaged results directory, as a user meets them.

One small real sweep (module fixture) and copies of it; `stoop info` / `stoop analyze`
run in-process through the CLI.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from stoop.cli import main
from stoop.config import load_scenario
from stoop.sweep import Sweep

CONFIG = """
name = "rd"
n = 240
seed = 11
chunk = 40
out = "res"
[sampling]
altitude = [0.0, 80.0]
distance = [0.0, 80.0]
[integration]
t_max = 2.0
"""
FAST = ["--bins", "10", "--splines", "4"]


def cli(monkeypatch, capsys, *args: object) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["stoop", *map(str, args)])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = exc.code or 0
    out = capsys.readouterr()
    return code, out.out, out.err


def run_sweep(cwd: Path, **overrides: object) -> Sweep:
    (cwd / "cfg.toml").write_text(CONFIG)
    sc = load_scenario(cwd / "cfg.toml", {"out": str(cwd / "res"), **overrides})
    sw = Sweep(sc, threads=1)
    for _ in sw.run():
        pass
    return sw


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("finished")
    assert run_sweep(d).complete
    return d / "res"


@pytest.fixture
def copy(finished, tmp_path) -> Path:
    shutil.copytree(finished, tmp_path / "res")
    return tmp_path / "res"


def test_finished_dataset_gives_no_temporary_warning(finished, monkeypatch, capsys):
    assert list(finished.rglob("_manifest.json")) and list(finished.rglob("_scenario.json"))
    code, out, err = cli(monkeypatch, capsys, "analyze", finished, *FAST)
    assert code == 0, err
    assert "temporary" not in err and "may still be running" not in err, err


def test_killed_write_still_warns(copy, monkeypatch, capsys):
    part = next(copy.rglob("_scenario.json")).parent
    (part / ".chunk-000002.123-abcd.tmp").write_bytes(b"partial")
    code, out, err = cli(monkeypatch, capsys, "analyze", copy, *FAST)
    assert code == 0, err
    assert "1 temporary file(s)" in " ".join(err.split())


def _drop_chunks(root: Path, chunks: list[int]) -> Path:
    """What an interrupted sweep leaves: no manifest, some chunk files not yet written."""
    part = next(root.rglob("_scenario.json")).parent
    (part / "_manifest.json").unlink()
    for c in chunks:
        (part / f"chunk-{c:06d}.parquet").unlink()
    return part


def test_analyze_says_incomplete_and_too_few_rows(copy, monkeypatch, capsys):
    import json

    _drop_chunks(copy, [3, 4, 5])
    code, out, err = cli(monkeypatch, capsys, "analyze", copy, "--json", *FAST)
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    assert s["n_rows"] == 120
    assert s["completeness"] == {
        "complete": False, "rows_planned": 240, "rows_finished": 120, "chunks_missing": 3,
        "chunks_planned": 6, "directories": s["completeness"]["directories"],
    }  # fmt: skip
    assert s["resolution"] == {"n_rows": 120, "min_rows": 20_000, "resolved": False}
    text = " ".join(err.split())
    assert "incomplete dataset: 120 of 240 planned engagements (3 of 6 chunks missing)" in text
    assert "only 120 rows, fewer than the 20,000 an optimum needs" in text
    assert any("incomplete" in w for w in s["warnings"])
    code, out, err = cli(monkeypatch, capsys, "analyze", copy, *FAST)
    assert code == 0, err
    table = " ".join(out.split())
    assert "INCOMPLETE: 120 of 240 planned, 3 chunks missing" in table
    assert "TOO FEW ROWS" in table


def test_complete_dataset_is_not_called_incomplete(finished, monkeypatch, capsys):
    import json

    code, out, err = cli(monkeypatch, capsys, "analyze", finished, "--json", *FAST)
    (s,) = json.loads(out)["scenarios"]
    assert s["completeness"]["complete"] is True and s["completeness"]["rows_finished"] == 240
    assert "incomplete" not in err

"""`stoop analyze` end to end: output, --json, --plot, --by, and bad input → exit 2."""

from __future__ import annotations

import json
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from stoop.analysis.synthetic import Surface, write_synthetic
from stoop.cli import main

FAST = ["--bins", "20", "--splines", "5"]  # small, so each CLI test takes ~1 s


def _cli(monkeypatch, capsys, *args):
    monkeypatch.setattr(sys, "argv", ["stoop", "analyze", *map(str, args)])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    root = tmp_path_factory.mktemp("small")
    write_synthetic(root, 20_000, seed=1, surface=Surface(p_max=0.5))
    labels = {"scenario": "x", "prey": "jinking", "tau": "0.1", "xi": "0.007", "chi": "0.0"}
    write_synthetic(root, 20_000, seed=2, labels=labels, surface=Surface(p_max=0.5), metadata=False)
    return root


def test_table_output(small, monkeypatch, capsys):
    code, out, err = _cli(monkeypatch, capsys, small, *FAST)
    assert code == 0, err
    assert "baseline-smooth" in out and "paper Table 1 (smooth)" in out
    assert "conditional optima" in out and "Fig 6" in out
    # Fig 5 as two labelled tables, not two of different length side by side
    assert "Fig 5a): best N in each intercept-speed band" in out
    assert "Fig 5b): best intercept speed for each N" in out


def test_json_and_plots(small, tmp_path, monkeypatch, capsys):
    code, out, err = _cli(monkeypatch, capsys, small, "--json", "--plot", tmp_path / "png", *FAST)
    assert code == 0, err
    doc = json.loads(out)
    assert len(doc["scenarios"]) == 2
    for s in doc["scenarios"]:
        assert {"labels", "n_rows", "n_catch", "optimum"} <= set(s)
        assert set(s["optimum"]) >= {
            "N",
            "altitude",
            "distance",
            "p",
            "p_lo",
            "p_hi",
            "intercept_speed",
        }
    pngs = sorted(p.name for p in (tmp_path / "png").glob("*.png"))
    assert len(pngs) == 6 and all(p.endswith(("fig4.png", "fig5.png", "fig6.png")) for p in pngs)


def test_by_pools_scenarios(small, monkeypatch, capsys):
    code, out, err = _cli(monkeypatch, capsys, small, "--by", "xi", "--json", *FAST)
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    assert s["labels"] == {"xi": "0.007"} and s["n_rows"] == 40_000


def _write(path, **cols):
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(cols), path)


def _rows(n, catch):
    rng = np.random.default_rng(0)
    return dict(
        N=rng.uniform(1, 20, n),
        altitude=rng.uniform(-200, 1500, n),
        distance=rng.uniform(0, 800, n),
        catch=np.full(n, catch),
        falcon_speed_at_min=np.full(n, 50.0),
    )


@pytest.mark.parametrize(
    "setup, match",
    [
        (lambda d: None, "does not exist"),
        (lambda d: d.mkdir(), "is empty"),
        (lambda d: (d.mkdir(), (d / "notes.txt").write_text("x")), "holds no Parquet files"),
        (
            lambda d: _write(d / "scenario=a" / "chunk-000000.parquet.tmp", **_rows(10, True)),
            "only 1 temporary file",
        ),
        (
            lambda d: _write(
                d / "scenario=a" / "chunk-000000.parquet",
                **{k: v for k, v in _rows(10, True).items() if k != "catch"},
            ),
            "missing column.*catch",
        ),
        (
            lambda d: _write(d / "scenario=a" / "chunk-000000.parquet", **_rows(500, False)),
            "no catches",
        ),
        (
            lambda d: _write(d / "scenario=a" / "chunk-000000.parquet", **_rows(500, True)),
            "all 500 rows are catches",
        ),
        (
            lambda d: (d.mkdir(), (d / "chunk.parquet").write_text("not parquet")),
            "cannot read as Parquet",
        ),
    ],
    ids=[
        "missing",
        "empty",
        "no-parquet",
        "only-tmp",
        "missing-column",
        "no-catch",
        "all-catch",
        "corrupt",
    ],
)
def test_bad_input_exits_2_with_message(tmp_path, monkeypatch, capsys, setup, match):
    d = tmp_path / "results"
    setup(d)
    code, out, err = _cli(monkeypatch, capsys, d, *FAST)
    assert code == 2
    assert "Traceback" not in err + out
    import re

    assert re.search(match, " ".join(err.split())), err


def test_unknown_by_key(small, monkeypatch, capsys):
    code, _, err = _cli(monkeypatch, capsys, small, "--by", "prey,sigma", *FAST)
    assert code == 2 and "'sigma' not a partition key" in " ".join(err.split())


def test_running_sweep_warns_but_analyses(tmp_path, monkeypatch, capsys):
    write_synthetic(tmp_path, 20_000, seed=4, surface=Surface(p_max=0.5))
    chunk = next(tmp_path.rglob("chunk-000000.parquet"))
    (chunk.parent / "chunk-000001.parquet.tmp").write_bytes(b"partial")
    code, out, err = _cli(monkeypatch, capsys, tmp_path, "--json", *FAST)
    assert code == 0
    assert "sweep may still be running" in " ".join(err.split())
    assert json.loads(out)["scenarios"][0]["n_rows"] == 20_000


def test_N_scale_flag(small, monkeypatch, capsys):
    code, out, err = _cli(monkeypatch, capsys, small, "--json", "--N-scale", "linear", *FAST)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["settings"]["N_scale"] == "linear"
    assert {s["fit"]["N_scale"] for s in doc["scenarios"]} == {"linear"}
    code, out, err = _cli(monkeypatch, capsys, small, "--N-scale", "sqrt", *FAST)
    assert code == 2 and "axes.N.scale = 'sqrt': one of log, linear" in err

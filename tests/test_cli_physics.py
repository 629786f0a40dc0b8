"""`stoop envelope`, `stoop trace`, `stoop converge` from the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from stoop.cli import app
from tests.conftest import REPO, cli

runner = CliRunner()

ENVELOPE_KEYS = {
    "level_top_speed", "level_min_speed", "dive_terminal_speed", "max_level_accel",
    "load_factor_21", "roll_acc_3", "roll_acc_6", "roll_acc_100", "stall_speed",
}
TRACE_KEYS = {
    "outcome", "t_end", "min_distance", "t_min_distance", "falcon_speed_at_min",
    "prey_speed_at_min", "falcon_max_speed",
}




def test_envelope_json_keys() -> None:
    r = runner.invoke(app, ["envelope", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert set(doc) == {"falcon", "starling", "readings", "fig3_claims"}
    for sp in (doc["falcon"], doc["starling"]):
        assert set(sp) == ENVELOPE_KEYS
    assert set(doc["fig3_claims"]) == {"span", "eq89"}
    assert doc["falcon"]["dive_terminal_speed"] == pytest.approx(120.1, abs=0.05)


def test_envelope_table_and_plot(tmp_path) -> None:
    png = tmp_path / "fig3.png"
    r = runner.invoke(app, ["envelope", "--species", "falcon", "--plot", str(png)])
    assert r.exit_code == 0, r.output
    assert "dive_terminal_speed" in r.output and "122–123" in r.output
    assert png.stat().st_size > 10_000


def test_trace_json_out_and_plot(tmp_path) -> None:
    out, png = tmp_path / "traj.parquet", tmp_path / "traj.png"
    r = runner.invoke(app, ["trace", "--prey", "smooth", "--N", "5.6", "--altitude", "350",
                            "--distance", "100", "--seed", "3", "--json", "--out", str(out),
                            "--every", "50", "--plot", str(png)])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)  # "wrote PATH" lines go to stderr
    assert f"wrote {out}" in r.stderr and f"wrote {png}" in r.stderr
    assert set(doc) == TRACE_KEYS
    assert doc["outcome"] in {"catch", "near_miss", "timeout"}
    table = pq.read_table(out)
    assert table.num_rows > 10 and "falcon_roll_rate" in table.column_names
    assert table.schema.field("falcon_vx").metadata[b"unit"] == b"m/s"
    assert json.loads(table.schema.metadata[b"stoop.trace"])["t_end"] == doc["t_end"]
    assert png.stat().st_size > 10_000


def test_trace_is_reproducible_by_seed() -> None:
    args = ["trace", "--prey", "jinking", "--altitude", "300", "--distance", "200", "--json"]
    a = json.loads(runner.invoke(app, [*args, "--seed", "4"]).output)
    b = json.loads(runner.invoke(app, [*args, "--seed", "4"]).output)
    c = json.loads(runner.invoke(app, [*args, "--seed", "5"]).output)
    assert a == b and a != c


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["trace", "--every", "0"], "--every = 0"),
        (["trace", "--distance", "-5"], "--distance = -5.0"),
        (["trace", "--N", "nan"], "--N = nan"),
        (["trace", "--prey", "hovering"], "hovering"),
        (["envelope", "--species", "eagle"], "eagle"),
        (["converge", "--catch-n", "-1"], "--catch-n = -1"),
    ],
)
def test_bad_input_exit_2_with_message(args: list[str], fragment: str) -> None:
    r = cli(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert fragment in r.stdout + r.stderr
    assert "Traceback" not in r.stderr


def test_converge_json_quick() -> None:
    r = runner.invoke(app, ["converge", "--horizon", "0.3", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert "distance predator to prey (m)" in doc
    assert set(doc["speed predator (m/s)"]) == {"0.1", "0.01", "0.001", "0.0001", "1e-05"}


def _run80(*args: str, tmp: Path | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    env.update(PYTHONPATH=str(REPO), COLUMNS="80")
    return subprocess.run([sys.executable, "-c", "from stoop.cli import main; main()", *args],
                          env=env, capture_output=True, text=True, timeout=300,
                          cwd=tmp)


def test_converge_fits_80_columns() -> None:
    r = _run80("converge", "--horizon", "0.2", "--catch-n", "8")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert max(len(ln) for ln in lines) <= 80 and "…" not in r.stdout, r.stdout
    # each measure and each dt of the catch row on one line, every number whole
    assert sum(ln.lstrip().startswith(("distance (m)", "falcon speed (m/s)", "prey speed"))
               for ln in lines) == 3
    assert sum(ln.split()[:1] in (["0.01"], ["0.005"], ["0.0001"]) and len(ln.split()) >= 9
               for ln in lines) >= 3, r.stdout


def test_envelope_plot_says_where_it_wrote(tmp_path: Path) -> None:
    r = _run80("envelope", "--species", "starling", "--plot", str(tmp_path / "env.png"))
    assert r.returncode == 0, r.stderr
    assert f"wrote {tmp_path / 'env.png'}" in r.stderr and (tmp_path / "env.png").stat().st_size

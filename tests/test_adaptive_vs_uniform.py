"""scripts/adaptive_vs_uniform.py at a tiny scale: a small reference sweep, one seed, two
adaptive rounds of 40 against uniform checkpoints 40 and 80 (the logic, not the figures)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import SMALL_JINKING, load_script

SETS = [a for k, v in SMALL_JINKING.items() for a in ("--set", f"{k}={v}")]


def _script():
    return load_script("adaptive_vs_uniform")


def test_median_needed_counts_never_as_more_than_any_n() -> None:
    m = _script()
    assert m.median_needed([4, None, 2]) == 4
    assert m.median_needed([None, None, 2]) is None


@pytest.fixture(scope="module")
def reference(small_jinking: Path) -> Path:
    return small_jinking


def test_tiny_run_writes_its_section_and_keeps_the_others(reference: Path, tmp_path: Path,
                                                          capsys) -> None:
    m = _script()
    path = tmp_path / "adaptive.json"
    path.write_text(json.dumps({"synthetic": [1, 2]}))
    args = [str(reference), "--seeds", "1", "--round", "40", "--rounds", "2",
            "--max-uniform", "80", "--checkpoints", "40", "--bins", "8", "--splines", "5",
            "--threads", "1", "--cache", str(tmp_path / "cache"), "--json", str(path), *SETS]
    doc = m.main(args)
    saved = json.loads(path.read_text())
    assert saved["synthetic"] == [1, 2]  # bench_adaptive.py's sections stay
    assert saved[m.SECTION]["reference"]["rows"] == 200
    ref = doc["reference"]
    assert ref["kernel"] == "lanes" and ref["step"]["dt"] == 1e-3
    assert len(ref["split_half_regret"]) == 2
    (run,) = doc["runs"]
    assert [p["n"] for p in run["adaptive"]] == [40, 80]
    assert [p["n"] for p in run["uniform"]] == [40, 80]
    for p in run["adaptive"] + run["uniform"]:
        # the regret is against the reference's own optimum: never below its max by much
        assert p["regret"] >= -1e-9 and p["regret_se"] >= 0
        assert 0 <= p["ci"][0] <= p["p"] <= p["ci"][1] <= 1
    for key in ("adaptive_needed", "uniform_needed"):
        assert set(run[key]) == {"regret", "width", "both"}
    assert set(doc["needed"]) == {"regret", "width", "both"}
    assert doc["engagements_run"] == 160  # 2 rounds of 40 + 80 uniform
    # a rerun takes every row from the cache
    again = m.main(args)
    assert again["engagements_run"] == 0 and again["runs"] == doc["runs"]
    assert "| regret ≤ 0.01 |" in capsys.readouterr().out
    # a reference run with another config is refused, not silently mismatched
    with pytest.raises(SystemExit, match="config hashes differ"):
        m.main(args[:-2])

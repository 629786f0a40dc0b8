"""`stoop reproduce` writes report.json and renders REPORT.md from it alone (issue 23).

Tiny scale: 20 engagements per full-scale scenario (5 per secondary one), --fast at
dt = 5e-4 (so the range-adaptive step is valid for all but τ = 0.1 ms), t_max 3 s, and
strategies within 60 m of the prey so that some engagements end in a catch. Studies
table1, continuous and paired: the three baselines, the continuous-delay jinking
baseline and its τ rows, and the reference path of each baseline.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from stoop import reproduce as rp
from stoop.cli import app
from stoop.reproduce import ridge
from tests.conftest import load_script

runner = CliRunner()

TINY = [
    "--set", "integration.t_max=3.0", "--set", "integration.dt=5e-4",
    "--set", "sampling.distance=[0.0, 60.0]", "--set", "sampling.altitude=[0.0, 60.0]",
    "--bins", "8", "--splines", "5", "--threads", "1",
]
OV = {"integration.t_max": 3.0, "integration.dt": 5e-4, "sampling.distance": [0.0, 60.0],
      "sampling.altitude": [0.0, 60.0]}


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Path, Path, dict]:
    tmp = tmp_path_factory.mktemp("repro-json")
    out, rep = tmp / "results", tmp / "report"
    r = runner.invoke(app, ["reproduce", "--scale", "20", "--fast", "--out", str(out),
                            "--report", str(rep), "--only", "table1,continuous,paired", *TINY])
    assert r.exit_code == 0, r.output
    return out, rep, json.loads((rep / "report.json").read_text())


def _by(doc: dict) -> dict[str, dict]:
    return {e["name"]: e for e in doc["scenarios"]}


def test_report_json_has_every_scenario_with_the_issue_fields(run) -> None:
    _, _, doc = run
    assert doc["format"] == "stoop.reproduce.report" and doc["studies"] == [
        "table1", "continuous", "paired"]
    by = _by(doc)
    assert set(by) == set(rp.needed(["table1", "continuous", "paired"]))
    assert doc["machine"]["cpu"] and doc["machine"]["cores"] >= 1
    assert doc["machine"]["vector_bits"] in (128, 256, 512)  # every figure names its vectors
    assert doc["compute"]["core_hours"] > 0 and doc["compute"]["wall_s"] > 0
    for name, e in by.items():
        assert e["rows"] == e["planned_rows"] == rp.n_for(name, 20), name
        assert e["kernel"]["identity"] and e["kernel"]["name"] in ("lanes", "scalar")
        assert e["step"]["kind"] in ("fixed", "range-adaptive")
        c = e["compute"]
        assert c["wall_s"] > 0 and c["core_hours"] > 0 and c["threads"] == [1]
        if e["role"] == "reference":
            assert e["kernel"]["name"] == "scalar" and e["step"]["kind"] == "fixed"
            assert "reference" in e["step"]["why_fixed"] and e["command"] is None
            continue
        assert e["command"].startswith(f"stoop sweep configs/{name}.toml")
        if e["status"] != "analysed":
            continue
        assert {"N", "altitude", "distance", "p", "p_lo", "p_hi",
                "intercept_speed"} <= set(e["optimum"])
        assert {"N", "altitude", "distance", "spans", "ridge_axes",
                "threshold"} <= set(e["region"])
    # --fast where valid: τ = 0.1 ms is not a multiple of dt_far, so the fixed step, named
    assert by["baseline-jinking"]["step"] | {"source": None} == {
        "kind": "range-adaptive", "dt": 5e-4, "dt_far": 1e-3, "switch_distance": 50.0,
        "source": None, "why_fixed": None}
    assert by["baseline-jinking"]["command"].split()[3] == "--fast"
    tiny = by["robust-tau-0.0001-continuous"]["step"]
    assert tiny["kind"] == "fixed" and "divides guidance.tau" in tiny["why_fixed"]
    assert by["robust-tau-0.025-continuous"]["step"]["kind"] == "range-adaptive"


def test_table1_comparisons_and_verdicts(run) -> None:
    _, _, doc = run
    rows = doc["sections"]["table1"]["rows"]
    assert [r["prey"] for r in rows] == ["jinking", "smooth", "straight"]
    analysed = [r for r in rows if "comparisons" in r]
    assert analysed, "no baseline could be fitted"
    for r in analysed:
        keys = [c["key"] for c in r["comparisons"]]
        assert keys == ["N", "altitude", "distance", "intercept_speed", "p", "point"]
        for c in r["comparisons"]:
            assert c["rule"] in doc["verdict_rules"]
            assert c["verdict"] in (*rp_verdicts(), None)
    jink = next(c for c in rows[0].get("comparisons", []) if c["key"] == "N")
    assert jink["paper"] == "2.8"
    # the continuous-delay jinking baseline is set against the same Table 1 row
    cont = doc["sections"]["continuous"]
    assert cont["scenarios"][0] == rp.CONTINUOUS_BASELINE
    assert cont["delay_forms"]["verdict"] in rp_verdicts()
    assert {c["claim"] for c in cont["claims"]} >= {"catch success declines as τ increases"}
    assert doc["summary"]["gaps_text"] and doc["summary"]["table1"]


def rp_verdicts() -> tuple[str, ...]:
    from stoop.reproduce.verdict import VERDICTS

    return VERDICTS


def test_point_or_ridge_for_jinking_and_smooth(run) -> None:
    _, _, doc = run
    pr = doc["sections"]["table1"]["point_or_ridge"]
    assert set(pr) <= {"baseline-jinking", "baseline-smooth"}
    for stem, rr in pr.items():
        assert rr["seed"] == ridge.SPLIT_SEED and rr["rule"] == ridge.RULE
        if "error" in rr:  # a half without catches at this n
            continue
        assert len(rr["splits"]) == ridge.SPLITS
        for s in rr["splits"]:
            a, b = s["halves"]
            assert a["rows"] + b["rows"] == _by(doc)[stem]["rows_analysed"]
            assert set(s["moves"]) >= {"N", "altitude", "distance"}
        assert {"N", "altitude", "distance", "p"} <= set(rr["determined"])
        assert rr["determined"]["N"]["paper"] == {"baseline-jinking": "2.8",
                                                  "baseline-smooth": "5.6"}[stem]


def test_paired_check_pairs_the_same_strategies(run) -> None:
    _, _, doc = run
    sec = doc["sections"]["paired"]
    assert sec["n"] == 20 and sec["rule"] == doc["verdict_rules"]["paired"]
    for r in sec["rows"]:
        assert r["status"] == "compared", r
        assert r["same_strategies"]
        assert r["default"]["step"]["kind"] == "range-adaptive"
        assert r["reference_path"]["kernel"]["name"] == "scalar"
        d, lo, hi = r["catch_difference"]
        assert lo <= d <= hi and r["verdict"] in ("agrees", "differs", "cannot tell")


def test_markdown_is_rendered_from_the_json(run, tmp_path: Path) -> None:
    _, rep, doc = run
    text = (rep / "REPORT.md").read_text()
    assert rp.rerender(rep) == text
    for png in doc["figures"]:
        assert (rep / png).stat().st_size > 1000
        assert f"({png})" in text
    # change a number in the JSON: the markdown follows it, so it is read from there
    row = next(r for r in doc["sections"]["table1"]["rows"] if "comparisons" in r)
    row["comparisons"][0]["ours"] = 12.3456
    doc["scenarios"][0]["compute"]["core_hours"] = 98.76
    (tmp_path / "report.json").write_text(json.dumps(doc))
    changed = rp.rerender(tmp_path)
    assert "| 12.35 |" in changed and "| 98.76 |" in changed
    assert "12.35" not in text


def test_paired_alone_runs_only_the_baselines_first_chunks(tmp_path: Path) -> None:
    assert rp.chunk_limits(["paired"], 1_000_000) == {b: 20 for b in rp.BASELINES}
    assert rp.chunk_limits(["paired", "table1"], 1_000_000) == {}
    assert rp.chunk_limits(["paired", "fig6"], 1_000_000) == {
        "baseline-smooth": 20, "baseline-straight": 20}
    sc = rp.resolve("baseline-straight", 40, tmp_path, OV | {"integration.t_max": 0.5})
    done = list(rp.run_round_robin({"baseline-straight": sc}, threads=1,
                                   limits={"baseline-straight": 3}))
    assert [d.chunk for d in done] == [0, 1, 2]
    part = sc.out / sc.partition
    assert len(list(part.glob("chunk-*.parquet"))) == 3
    assert not (part / "_manifest.json").exists()  # not finished: no manifest


def test_reference_scenarios_resolve_to_the_reference_path(tmp_path: Path) -> None:
    for b in rp.BASELINES:
        ref = rp.resolve(f"{b}-reference", 1_000_000, tmp_path, fast=True)
        base = rp.resolve(b, 1_000_000, tmp_path, fast=True)
        assert ref.kernel == "scalar" and not ref.model.integration.adaptive
        assert ref.n == rp.PAIRED_N and ref.seed == base.seed and ref.ranges == base.ranges
        assert base.model.integration.adaptive and base.n == 1_000_000 and base.chunk == 1000
    # the continuous-delay scenarios take --fast where it is valid
    for s in (rp.CONTINUOUS_BASELINE, *rp.FIG6_CONTINUOUS):
        sc = rp.resolve(s, 1_000_000, tmp_path, fast=True)
        assert sc.model.guidance.delay == "continuous"
        assert sc.model.integration.adaptive == (s != "robust-tau-0.0001-continuous")


def _readme_script():
    return load_script("readme_reproduction")


def test_readme_block_from_report_json_and_the_archive(run, tmp_path: Path) -> None:
    m = _readme_script()
    _, rep, doc = run
    root = tmp_path / "checkout"
    docs = root / "docs" / "reproduction"
    docs.mkdir(parents=True)
    old = "| jinking (32 000) | 1.56 |"
    (root / "README.md").write_text(f"# stoop\n\nintro\n{m.BEGIN}\n{old}\n{m.END}\n\n## next\n")
    (docs / "REPORT.md").write_text("# hand-written summary of the 32 000-row run\n")
    # no report.json: nothing changes
    assert m.main(["--report", str(tmp_path / "none")], root=root) == 0
    assert old in (root / "README.md").read_text()
    assert m.main(["--report", str(rep), "--archive"], root=root) == 0
    text = (root / "README.md").read_text()
    assert old not in text and text.startswith("# stoop\n\nintro\n") and "## next" in text
    assert "\n".join(m.summary.render(doc["summary"])) in text  # REPORT.md's summary lines
    assert doc["command"] in text and f"{doc['compute']['core_hours']:,.1f} core-hours" in text
    prev = (docs / "REPORT-previous-baseline.md").read_text()
    assert old in prev and "hand-written summary of the 32 000-row run" in prev
    # once: a second archive adds nothing, and a generated REPORT.md is never archived
    (docs / "REPORT.md").write_text((rep / "REPORT.md").read_text())
    assert m.main(["--report", str(rep), "--archive"], root=root) == 0
    assert (docs / "REPORT-previous-baseline.md").read_text() == prev


def test_table1_notes_name_the_support_check_apart_from_the_wider_box(run) -> None:
    """The raw rate that checks the fit (the cells around the optimum) and the average over
    the wider ±10 % box are two different numbers and are named apart in REPORT.md."""
    _, rep, doc = run
    text = (rep / "REPORT.md").read_text()
    e = next(e for e in doc["scenarios"] if e.get("support") and e["support"]["rows"])
    sup, raw = e["support"], e["raw_near"]
    cells = "cell" if sup["radius_cells"] == 1 else "cells"
    assert f"(±{sup['radius_cells']} {cells}, the check against the fit) " \
           f"{sup['catches']}/{sup['rows']}" in text
    assert f"wider box ±10 % of each axis around the optimum {raw['catches']}/{raw['rows']}" \
        in text

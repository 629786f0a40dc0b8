"""The readings study: its scoring rules, and a tiny end-to-end run (resumable, complete)."""

from __future__ import annotations

from pathlib import Path

from stoop.reproduce import readings as rd


def _profile(rates: list[float], n: int = 200, block: str = "base-high") -> rd.Profile:
    k = [round(r * n) for r in rates]
    return rd.Profile(block, list(rd.PROFILE_N), [n] * len(rates), k, [100.0] * len(rates),
                      0.0, "", "")


def test_peak_set_holds_the_n_indistinguishable_from_the_best() -> None:
    p = _profile([0.2, 0.5, 0.8, 0.78, 0.5, 0.3, 0.2, 0.1])
    assert rd.peak_set(p) == [1.5, 2.0]
    sharp = _profile([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    assert rd.peak_set(sharp) == [2.8]


def test_lowers_yes_no_and_cannot_tell() -> None:
    base = _profile([0.1, 0.2, 0.3, 0.5, 0.9, 0.5, 0.3, 0.1])  # peak 2.8
    lower = _profile([0.3, 0.9, 0.5, 0.3, 0.2, 0.1, 0.1, 0.1])  # peak 1.2
    same = _profile([0.1, 0.2, 0.3, 0.5, 0.88, 0.5, 0.3, 0.1])
    flat = _profile([0.5] * 8)
    assert rd.lowers(base, lower) == rd.YES
    assert rd.lowers(base, same) == rd.NO
    assert rd.lowers(lower, base) == rd.NO
    assert rd.lowers(base, flat) == rd.UNSURE
    assert rd.lowers(base, None) == rd.UNSURE
    assert rd.combine(rd.YES, rd.YES) == rd.YES
    assert rd.combine(rd.NO, rd.NO) == rd.NO
    assert rd.combine(rd.YES, rd.NO) == rd.UNSURE


def test_every_reading_is_a_valid_distinct_scenario(tmp_path: Path) -> None:
    plan = rd.StudyPlan(out=tmp_path)
    hashes = {plan.scenario(r).config_hash() for r in plan.rows}
    assert len(hashes) == len(rd.ROWS)
    assert sum(r.baseline for r in rd.ROWS) == 1
    assert plan.scenario(rd.ROWS[0]).n == 20000 and plan.scenario(rd.ROWS[1]).n == 5000


def test_fast_rows_sweep_on_the_fast_path(tmp_path: Path) -> None:
    """Issue #22's rows: profiles at the baseline's fixed step, the sweep through the lanes
    kernel with the range-adaptive step, FAST_SWEEP_N engagements, a baseline beside them."""
    plan = rd.StudyPlan(out=tmp_path)
    fast = [r for r in rd.ROWS if r.fast]
    assert {r.name for r in fast} >= {"baseline+fast_path", "baseline+roll_eq89",
                                      "baseline+prey_reaction_70ms",
                                      "baseline+sample_phase_random"}
    names = set()
    for r in fast:
        sw, pr = plan.sweep_scenario(r), plan.scenario(r)
        assert sw.kernel == "lanes" and sw.model.integration.adaptive and sw.n == 50000
        # the profiles: the fixed step (run_profile runs them through the scalar kernel,
        # whatever the scenario's default kernel)
        assert not pr.model.integration.adaptive
        assert sw.model.flight == pr.model.flight and sw.model.guidance == pr.model.guidance
        assert sw.model.prey_motion == pr.model.prey_motion
        names.add(sw.name)
    assert len(names) == len(fast)
    slow = rd.ROWS[0]
    assert plan.sweep_scenario(slow) == plan.scenario(slow)


class _Fit:
    def __init__(self, x, p, lo, hi) -> None:
        self.fig6 = {"altitude": {"x": x, "p": p, "p_lo": lo, "p_hi": hi}}


def test_altitude_claim_scores_yes_no_and_cannot_tell() -> None:
    x = [-200.0, 200.0, 399.0, 800.0, 1001.0, 1500.0]
    yes = _Fit(x, [0.1, 0.2, 0.25, 0.4, 0.5, 0.6], [0.05, 0.1, 0.2, 0.3, 0.4, 0.5],
               [0.15, 0.3, 0.3, 0.5, 0.6, 0.7])
    assert rd.altitude_drop(yes)[0] == rd.YES  # 0.5 > 0.3: intervals apart
    assert "60 % [50 %, 70 %] at 1500 m" in rd.altitude_drop(yes)[1]
    near = _Fit(x, [0.1, 0.5, 0.2, 0.4, 0.55, 0.3], [0.0, 0.4, 0.1, 0.3, 0.45, 0.2],
                [0.2, 0.6, 0.3, 0.5, 0.65, 0.4])
    assert rd.altitude_drop(near)[0] == rd.UNSURE  # 0.55 vs 0.5, intervals overlap
    low = _Fit(x, [0.1, 0.7, 0.2, 0.4, 0.55, 0.3], [0.0, 0.6, 0.1, 0.3, 0.5, 0.2],
               [0.2, 0.8, 0.3, 0.5, 0.6, 0.4])
    assert rd.altitude_drop(low)[0] == rd.NO
    assert rd.altitude_drop(None)[0] == rd.UNSURE
    assert rd.altitude_drop(_Fit([800.0, 1200.0], [0.3, 0.4], [0.2, 0.3], [0.4, 0.5]))[0] \
        == rd.UNSURE  # no rows below 400 m


def test_tiny_study_runs_resumes_and_reports(tmp_path: Path) -> None:
    fast = next(r for r in rd.ROWS if r.name == "baseline+prey_reaction_70ms")
    rows = (rd.ROWS[0], rd.ROWS[5], fast)  # the baseline, the old baseline, a fast row
    plan = rd.StudyPlan(out=tmp_path, scale=0.002, rows=rows, t_max=0.5)
    assert plan.sweep_scenario(fast).n == 100
    done = [p.what for p in rd.run_study(plan)]
    assert any(w.startswith("sweep") for w in done)
    assert sum(w.startswith("profile") for w in done) == len(rows) * len(rd.blocks())
    assert list(rd.run_study(plan)) == []  # everything finished: a rerun does nothing
    results = rd.collect(plan)
    assert all(len(r.profiles) == len(rd.blocks()) for r in results)
    assert results[0].prey["jinking"]["load_factor"] > results[1].prey["jinking"]["load_factor"]
    path = rd.write_markdown(plan, results, tmp_path / "readings.md", "test", 1.0, "here")
    text = path.read_text()
    for r in rows:
        assert f"| {r.name} |" in text
    assert text.count("| code/rate_bounded |") == 2 + len(rd.blocks()) + 1

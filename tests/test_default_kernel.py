"""Fast by default (issue #20): the kernel a scenario runs with, the kernel a directory
keeps, `--fast`, re-planning an interrupted first run, and the delay line at a variable step.
"""

from __future__ import annotations

import json
import math
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest

from stoop.codes import LAW_CODES, NOISE_CODES
from stoop.config import fast_scenario, scenario_from_dict
from stoop.errors import ConfigError, DataError
from stoop.physics import engagement as stage
from stoop.sweep import Sweep
from tests.integration.test_results_dir import cli  # in-process CLI: (code, out, err)
from tests.scenarios import tiny_doc


def _sc(tmp_path, **over):
    return scenario_from_dict(tiny_doc(**{"n": 30, "chunk": 10, "out": str(tmp_path), **over}))


def _scenario_json(sw: Sweep) -> dict:
    return json.loads((sw.store.dir / "_scenario.json").read_text())


def test_default_is_lanes_in_scope_and_scalar_with_the_reason_outside(tmp_path) -> None:
    sc = _sc(tmp_path)
    assert sc.kernel == "lanes" and sc.kernel_default and not sc.kernel_note
    out = _sc(tmp_path, **{"model.dynamics": "ideal", "guidance.tau": 0.0, "guidance.xi": 0.0,
                           "guidance.delay": "continuous"})
    assert out.kernel == "scalar" and "dynamics = 'ideal'" in out.kernel_note
    sw = Sweep(out, dry_run=True)
    assert sw.kernel_note == out.kernel_note  # the CLI prints it as a note


def test_old_scalar_directory_resumes_on_scalar_and_says_so(tmp_path) -> None:
    old = _sc(tmp_path, **{"run.kernel": "scalar"})
    first = Sweep(old)
    for rep in first.run():  # one chunk of three, then "stopped"
        if rep.path:
            break
    assert len(first.done) == 1
    sw = Sweep(_sc(tmp_path))  # no kernel named: the directory's own
    assert sw.scenario.kernel == "scalar" and "written with it" in sw.kernel_note
    assert sw.identity["config_hash"] == first.identity["config_hash"]
    list(sw.run())
    assert sw.complete
    whole = Sweep(_sc(tmp_path / "ref", **{"run.kernel": "scalar"}))
    list(whole.run())
    assert sw.store.read().equals(whole.store.read())
    # a kernel named explicitly is refused, naming both and the way out
    with pytest.raises(DataError, match="written with the scalar kernel.*'lanes'"):
        Sweep(_sc(tmp_path, **{"run.kernel": "lanes"}))


def test_interrupted_directory_with_no_chunk_is_replanned(tmp_path) -> None:
    sc = _sc(tmp_path, **{"run.kernel": "scalar"})
    assert _scenario_json(Sweep(sc))["config_hash"] == sc.config_hash()  # opened, then
    # killed before any chunk finished
    lane = Sweep(_sc(tmp_path, **{"run.kernel": "lanes"}))  # no --fresh needed
    assert any("re-planned" in n for n in lane.store.notes)
    assert _scenario_json(lane)["config"]["run"]["kernel"] == "lanes"
    fast = Sweep(fast_scenario(_sc(tmp_path)))  # and re-planned again, on the fast step
    assert _scenario_json(fast)["config"]["integration"]["dt_far"] == 1e-3
    list(fast.run())
    assert fast.complete
    # with a finished chunk there, nothing is re-planned: another config is refused
    with pytest.raises(DataError, match="different"):
        Sweep(_sc(tmp_path, **{"run.kernel": "lanes"}))


def test_fast_sets_the_validated_step_and_enters_the_hash(tmp_path) -> None:
    sc = _sc(tmp_path)
    fast = fast_scenario(sc)
    it = fast.model.integration
    assert (it.dt_far, it.switch_distance, it.dt) == (1e-3, 50.0, 1e-4)
    assert fast.config_hash() != sc.config_hash() and fast.kernel == "lanes"
    # the -fast presets are the same scenario as their baseline with --fast
    from stoop.config import load_scenario

    root = Path(__file__).resolve().parent.parent / "configs"
    base = fast_scenario(load_scenario(root / "baseline-jinking.toml"))
    preset = load_scenario(root / "baseline-jinking-fast.toml")
    assert base.model == preset.model


@pytest.mark.parametrize(
    "over, reason",
    [
        ({"guidance.tau": 0.0005}, "divides guidance.tau"),
        ({"prey.c5": 1.0}, "c5 = 1"),
        ({"integration.dt": 1e-3}, "already at least"),
    ],
)
def test_fast_refused_where_it_is_not_valid(tmp_path, over, reason) -> None:
    with pytest.raises(ConfigError, match=r"--fast = True: .*" + reason):
        fast_scenario(_sc(tmp_path, **over))


_S = namedtuple("_S", "noise n_delay tau dt law pursuit")


def test_delay_line_reads_the_newest_sample_at_least_tau_old() -> None:
    """At the range-adaptive step with the continuous delay (docs/model.md §6): the
    command at t comes from the newest sample taken at or before t - τ. Samples every
    dt_far = 1 ms until the switch at 20 ms, then every dt = 0.1 ms; τ = 10 ms. Each
    sample's λ encodes its time u: with r̃ = x and v_d = y/u, λ = z/u, and PPN's
    a* = N λ × v_f with v_f = y/t gives |a*| = 1/(u t): the command names its sample."""
    tau, dt, dt_far = 0.01, 1e-4, 1e-3
    s = _S(noise=NOISE_CODES["rate_bounded"], n_delay=round(tau / dt), tau=tau, dt=dt,
           law=LAW_CODES["ppn"], pursuit=0.0)
    buf = np.zeros((s.n_delay + round(dt_far / dt) + 1, 10))  # contract.delay_rows
    times = [k * dt_far for k in range(1, 21)] + [0.02 + k * dt for k in range(1, 301)]
    line, acmd, used = (0, 0), (0.0, 0.0, 0.0), []
    for t in times:
        v = (0.0, 1.0 / t, 0.0)  # the falcon's v½; the prey at rest: v_d = v
        acmd, line, _ = stage.delayed_command(s, 0.0, 1.0, t, (1.0, 0.0, 0.0), v,
                                              (0.0, 0.0, 0.0), acmd, buf, line, np.uint64(1))
        used.append(1.0 / abs(acmd[0] * t) if acmd[0] else math.nan)
    for t, got in zip(times, used, strict=True):
        older = [u for u in times if u <= t - tau + 1e-12]
        if not older:  # no sample τ old yet: a* = 0
            assert math.isnan(got), t
        else:
            assert got == pytest.approx(max(older), rel=1e-9), t
    # fine steps hold the coarse samples until they reach back τ: at t = 25.0 ms the
    # command is the coarse sample of 15 ms, at t = 30.1 ms the fine one of 20.1 ms
    assert used[times.index(0.02 + 50 * dt)] == pytest.approx(0.015)
    assert used[times.index(0.02 + 101 * dt)] == pytest.approx(0.0201)


def test_cli_fast_refusal_names_the_flag_and_writes_nothing(monkeypatch, capsys, tmp_path):
    from tests.scenarios import to_toml

    cfg = tmp_path / "c.toml"
    cfg.write_text(to_toml(tiny_doc(**{"guidance.tau": 0.0005, "out": str(tmp_path / "o")})))
    code, _, err = cli(monkeypatch, capsys, "sweep", str(cfg), "--fast")
    assert code == 2 and "--fast = True" in err and "divides guidance.tau" in err, err
    assert not (tmp_path / "o").exists()


def test_cli_dry_run_names_kernel_step_threads_and_the_fast_estimate(monkeypatch, capsys,
                                                                     tmp_path):
    from tests.scenarios import to_toml

    cfg = tmp_path / "c.toml"
    cfg.write_text(to_toml(tiny_doc(**{"out": str(tmp_path / "o")})))
    code, out, _ = cli(monkeypatch, capsys, "sweep", str(cfg), "--dry-run", "--threads", "99")
    assert code == 0, out
    text = " ".join(out.split())
    assert "kernel lanes, lanes-" in text and "step fixed, dt 0.0001 s" in text
    assert "--threads 99, but this machine offers" in text
    assert "estimate" in text and "with --fast" in text and "compilation not included" in text
    assert not (tmp_path / "o").exists()


def test_table1_column_matches_on_prey_and_readings_not_the_name() -> None:
    """stoop analyze gives the paper's Table 1 row to any scenario that is a baseline in
    its model and ranges: the -fast presets and --fast runs too, whatever their name."""
    from dataclasses import replace as dc_replace

    from stoop.config import CONFIG_DIR, load_scenario, paper_baseline_prey

    for prey in ("straight", "smooth", "jinking"):
        for stem in (f"baseline-{prey}", f"baseline-{prey}-fast"):
            sc = load_scenario(CONFIG_DIR / f"{stem}.toml", {"name": "renamed", "n": 10})
            assert paper_baseline_prey(sc.resolved()) == prey, stem
            assert paper_baseline_prey(fast_scenario(sc).resolved()) == prey
    sc = load_scenario(CONFIG_DIR / "baseline-jinking.toml")
    for stem in ("robust-tau-0.1", "robust-chi-0.01", "mech-cap-roll"):
        assert paper_baseline_prey(load_scenario(CONFIG_DIR / f"{stem}.toml").resolved()) is None
    model = dc_replace(sc.model, flight=dc_replace(sc.model.flight, mode_rule="paper_text"))
    assert paper_baseline_prey(dc_replace(sc, model=model, kernel="scalar").resolved()) is None


def test_analyze_takes_the_table1_row_from_the_rows_config() -> None:
    from stoop.analysis.optima import baseline_prey
    from stoop.config import CONFIG_DIR, load_scenario

    fast = load_scenario(CONFIG_DIR / "baseline-jinking-fast.toml", {"name": "my-run"})
    assert baseline_prey({"scenario": "my-run"}, fast.resolved()) == "jinking"
    tau = load_scenario(CONFIG_DIR / "robust-tau-0.1.toml", {"name": "baseline-jinking"})
    assert baseline_prey({"scenario": "baseline-jinking"}, tau.resolved()) is None


def test_cli_reproduce_fast_dry_run_names_each_fixed_step_and_writes_nothing(
        monkeypatch, capsys, tmp_path):
    import stoop.sweep

    # the plan, not the timing, is under test: a fixed rate keeps this to the resolving
    monkeypatch.setattr(stoop.sweep, "calibrate",
                        lambda sc, threads=None, budget_s=2.0: {"engagements_per_s": 100.0})
    out = tmp_path / "r"
    code, text, err = cli(monkeypatch, capsys, "reproduce", "--fast", "--dry-run", "--only",
                          "fig6", "--scale", "4000", "--out", str(out))
    assert code == 0, err
    text = " ".join(text.split())
    assert "range-adaptive" in text and "fixed" in text, text
    assert "note:" in err and "guidance.tau" in err, err  # tau = 0.1 ms stays on the fixed step
    assert not out.exists()

"""stoop.adaptive / `stoop sweep --adaptive` (issue 10, item 4): deterministic rounds,
resumable after SIGKILL, every row names its round, and on a synthetic surface fewer
engagements than uniform sampling for the same regret."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

import numpy as np
import pytest

from stoop import adaptive as ad
from stoop.analysis import Settings, analyze_path
from stoop.analysis.dataset import ScenarioData
from stoop.analysis.synthetic import CliffSurface
from stoop.cli import main
from stoop.config import scenario_from_dict
from stoop.design import draw
from stoop.store import ParquetStore
from stoop.sweep import Sweep
from tests.conftest import REPO, cli
from tests.scenarios import tiny_doc

#: The tiny scenario (tests/scenarios.py) in 6 chunks of 10.
TINY = {"n": 60, "chunk": 10}
#: Planning fits on small data: coarse and quick (the GAM resolution is not under test).
QUICK = ad.AdaptiveSettings(rounds=3, target_ci=0.01, n_draws=40, n_grid=21,
                            analysis=Settings(bins=12, n_splines=5))


def _tiny(out: Path):
    return scenario_from_dict(tiny_doc(**TINY, out=str(out)))


def _run(out: Path, threads: int) -> list:
    base = _tiny(out)

    def run_round(sc) -> bool:
        sw = Sweep(sc, threads=threads)
        list(sw.run())
        return sw.complete

    return list(ad.run(base, QUICK, run_round))


def _tables(root: Path) -> dict[str, object]:
    out = {}
    for p in sorted(p.parent for p in root.rglob("_scenario.json")):
        st = ParquetStore(p)
        st.identity = st.read_identity()
        out[p.name] = st.read()
    return out


def test_rounds_are_deterministic_for_any_thread_count(tmp_path):
    a = _run(tmp_path / "t1", threads=1)
    b = _run(tmp_path / "t2", threads=2)
    assert [r for r, _, _ in a] == [0, 1, 2]
    ta, tb = _tables(tmp_path / "t1"), _tables(tmp_path / "t2")
    assert list(ta) == ["round=0", "round=1", "round=2"]
    for k in ta:
        assert ta[k].equals(tb[k]), k
        assert set(ta[k].column("round").to_pylist()) == {int(k.split("=")[1])}
    for (_, sa, pa_), (_, sb, pb) in zip(a, b, strict=True):
        assert sa.config_hash() == sb.config_hash()
        np.testing.assert_array_equal(pa_.argmax, pb.argmax)
    # round 0 is the base design; later rounds focus half their engagements
    base = _tiny(tmp_path)
    r0 = ta["round=0"].column("N").to_numpy()
    assert np.array_equal(r0, draw(base.ranges, base.design, base.seed, 0, 60)["N"])
    sc1 = a[1][1]
    assert len(sc1.design.adaptive.points) == QUICK.n_draws
    assert sc1.seed == ad.round_seed(base.seed, 1) != base.seed
    # `stoop analyze` pools the rounds as one scenario
    run = analyze_path(tmp_path / "t1", settings=Settings(bins=12, n_splines=5))
    (res,) = run.scenarios
    assert res.n_rows == 180 and "round" not in res.labels


def test_focused_engagements_lie_in_their_boxes():
    base = scenario_from_dict({"name": "f", "n": 4000, "seed": 3})
    pts = ((2.0, 500.0, 300.0), (8.0, 1000.0, 100.0))
    f = ad.Focus(round=1, base_seed=3, points=pts, fraction=0.5, half_width=0.05)
    st = draw(base.ranges, ad.round_scenario(base, f).design, 7, 0, 4000)
    uni = draw(base.ranges, base.design, 7, 0, 4000)
    moved = st["N"] != uni["N"]
    assert 0.45 < moved.mean() < 0.55  # the fraction, from the design's own stream
    assert np.array_equal(st["azimuth"], uni["azimuth"])
    logN = np.log(st["N"][moved])
    h = 0.05 * np.log(20.0)
    near = [(np.abs(logN - np.log(p[0])) <= h + 1e-12)
            & (np.abs(st["altitude"][moved] - p[1]) <= 0.05 * 1700 + 1e-9)
            & (np.abs(st["distance"][moved] - p[2]) <= 0.05 * 800 + 1e-9) for p in pts]
    assert np.all(near[0] | near[1])
    assert 0.4 < near[0].mean() < 0.6


def test_resume_after_sigkill_mid_round_gives_the_identical_dataset(tmp_path, tiny_scenario):
    ref, victim = tmp_path / "ref", tmp_path / "victim"
    for d in (ref, victim):
        d.mkdir()
        tiny_scenario(path=d / "tiny.toml", **TINY)
    args = ["sweep", "tiny.toml", "--adaptive", "--rounds", "3", "--quiet", "--threads", "1"]
    env = dict(os.environ, PYTHONPATH=str(REPO))

    def start(cwd: Path, log: int | IO[str]) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-c", "from stoop.cli import main; main()",
                                 *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                                stderr=log, text=True)

    # The uninterrupted reference runs beside the victim and its resume, on the other core
    # (each process: one numba thread, one BLAS thread): most of a run is its GAM plan
    # fits (~7 s each), which need nothing from the other processes.
    with open(tmp_path / "ref.log", "w") as ref_log:
        ref_p = start(ref, ref_log)
        try:
            p = start(victim, subprocess.DEVNULL)
            part = victim / "res/scenario=tiny/prey=jinking/tau=0.05/xi=0.007/chi=0.0/round=1"
            t0 = time.time()
            while not (part / "chunk-000000.parquet").exists():
                assert p.poll() is None and time.time() - t0 < 120, "round 1 never started"
                time.sleep(0.002)
            os.kill(p.pid, signal.SIGKILL)
            p.wait()
            done = len(list(part.glob("chunk-*.parquet")))
            assert 1 <= done < 6, done  # killed inside round 1
            r = cli(*args, cwd=victim)
            assert r.returncode == 0, r.stderr
            assert ref_p.wait(timeout=300) == 0, (tmp_path / "ref.log").read_text()
        finally:
            if ref_p.poll() is None:  # a failed assertion above: no orphan left running
                ref_p.kill()
                ref_p.wait()
    a, b = _tables(ref / "res"), _tables(victim / "res")
    assert list(a) == list(b) and len(a) >= 2
    for k in a:
        assert a[k].equals(b[k]), k


def test_a_changed_config_is_refused_not_resumed_under_the_old_plan(tmp_path, tiny_scenario):
    tiny_scenario(**TINY)
    r = cli("sweep", "tiny.toml", "--adaptive", "--rounds", "1", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    tiny_scenario(**TINY, **{"integration.t_max": 1.5})
    r = cli("sweep", "tiny.toml", "--adaptive", "--rounds", "1", "--quiet", cwd=tmp_path)
    assert r.returncode == 2
    assert "integration.t_max: 2.0 -> 1.5" in " ".join(r.stderr.split()), r.stderr


def test_adaptive_into_a_plain_sweep_is_refused_before_running(tmp_path, tiny_scenario):
    # before: round 0 ran the plain sweep's engagements again under round=0/, then the
    # pooled read failed on the mixed depths, leaving a directory analyze cannot read
    tiny_scenario(**TINY)
    r = cli("sweep", "tiny.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    before = sorted(p.relative_to(tmp_path) for p in (tmp_path / "res").rglob("*"))
    r = cli("sweep", "tiny.toml", "--adaptive", "--rounds", "1", "--quiet", cwd=tmp_path)
    assert r.returncode == 2
    assert "holds a plain sweep of this scenario" in " ".join(r.stderr.split()), r.stderr
    assert sorted(p.relative_to(tmp_path) for p in (tmp_path / "res").rglob("*")) == before


def test_cli_refuses_adaptive_with_shards(tmp_path, tiny_scenario, monkeypatch, capsys):
    tiny_scenario(**TINY)
    monkeypatch.chdir(tmp_path)

    def refused(*args: str) -> str:
        # in this process (main() as the console script runs it): refusals run no sweep,
        # so a subprocess start per case (~2.5 s) bought nothing
        monkeypatch.setattr(sys, "argv", ["stoop", "sweep", "tiny.toml", "--adaptive", *args])
        with pytest.raises(SystemExit) as exc:
            main()
        err = capsys.readouterr().err
        assert exc.value.code == 2, err
        return " ".join(err.split())

    assert "--adaptive = True: not with --shard" in refused("--shard", "0/2")
    assert "--rounds = 0: an integer in [1, 1000]" in refused("--rounds", "0")
    assert "--regret = 1.5: a difference of P in (0, 1)" in refused("--regret", "1.5")
    assert sorted(os.listdir(tmp_path)) == ["tiny.toml"]


CLIFF = CliffSurface()


def _outcome(st: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = CLIFF.probability(st["N"], st["altitude"], st["distance"])
    speed = CLIFF.intercept_speed(st["N"], st["altitude"]) + rng.normal(0, 3, len(st))
    return rng.random(len(st)) < p, speed


def _regret(x: np.ndarray) -> float:
    return CLIFF.p_max - float(CLIFF.probability(*(np.array([v]) for v in x))[0])


@pytest.fixture(scope="module")
def synthetic():
    # The cliff surface (P = 0.6 below N = 1.15, a 0.9 peak at N = 1.4): uniform N spends
    # ~2.5 % of its engagements on [1, 1.5), where the optimum is.
    base = scenario_from_dict({"name": "syn", "n": 3000, "seed": 5})
    s = ad.AdaptiveSettings(rounds=4)
    rounds = list(ad.simulate(base, s, _outcome))
    st = draw(base.ranges, base.design, 99, 0, 24_000)
    catch, speed = _outcome(st, 99)
    X = np.column_stack([st["N"], st["altitude"], st["distance"]])
    ranges = [base.ranges.N, base.ranges.altitude, base.ranges.distance]
    uniform = {m: ad.posterior(ScenarioData({"s": "u"}, X[:m], catch[:m], speed[:m], ranges,
                                            "config"), s, 1)
               for m in (12_000, 24_000)}
    return rounds, uniform


def test_adaptive_reaches_regret_001_with_fewer_engagements_than_uniform(synthetic):
    rounds, uniform = synthetic
    # adaptive: 4 rounds of 3000, 12 000 engagements, regret <= 0.01 after the last
    assert [d.n_rows for _, d, _ in rounds] == [3000, 6000, 9000, 12_000]
    assert _regret(rounds[-1][2].x_hat) <= 0.01
    # uniform: neither the same 12 000 nor twice as many reach it (the margin: 2x)
    for m, p in uniform.items():
        assert _regret(p.x_hat) > 0.01, m


def test_the_regret_rule_stops_where_the_optimum_is_already_good(synthetic):
    # On the cliff surface the argmax draws never agree in location (the peak is a ridge
    # in altitude and distance), so only the median-regret rule can stop the run; when it
    # does, the fitted optimum must really be within the target regret of the truth.
    rounds, _ = synthetic
    s = ad.AdaptiveSettings(rounds=4)
    stops = [r for r, _, p in rounds if p.converged(s)]
    assert stops, [(p.ci_width, p.regret, p.agree_share) for _, _, p in rounds]
    first = rounds[stops[0]][2]
    assert first.agree_share < ad.AGREE_SHARE  # the location rule alone would not stop
    assert first.regret <= s.regret and first.ci_width < s.target_ci
    assert _regret(first.x_hat) <= s.regret
    # before any round has rows around its optimum the rule cannot fire
    assert np.isnan(rounds[0][2].regret) or not rounds[0][2].converged(s)

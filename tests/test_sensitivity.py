"""`stoop sensitivity`: the plumbing against functions with known indices, common random
numbers on the kernel, resume, and bad input (exit 2, nothing written)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from stoop.config import CONFIG_DIR, baseline_scenario, fast_scenario, load_scenario
from stoop.errors import ConfigError
from stoop.plan import Shard
from stoop.sensitivity import (
    Factor,
    FunctionEvaluator,
    KernelEvaluator,
    Spec,
    StrategySet,
    Study,
    base_and_spec,
    profile_peak,
)
from stoop.sensitivity.evaluate import profile_centroid
from stoop.sensitivity.results import document, indices, plot_tornado
from stoop.sensitivity.spec import B_MIN_MARGIN
from tests.conftest import cli

# -- the plumbing, through functions with known indices --------------------------------


def _ishigami(v, a: float = 7.0, b: float = 0.1) -> dict[str, float]:
    x1, x2, x3 = v["x1"], v["x2"], v["x3"]
    return {"y": math.sin(x1) + a * math.sin(x2) ** 2 + b * x3**4 * math.sin(x1)}


def _ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[list[float], list[float]]:
    """Closed-form S1 and ST of the Ishigami function on [-π, π]³ (Ishigami & Homma 1990;
    Sobol' & Levitan 1999): V1 = (1 + bπ⁴/5)²/2, V2 = a²/8, V3 = 0, V13 = b²π⁸(1/18 − 1/50)."""
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return [v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v]


def test_ishigami_sobol_indices_recovered(tmp_path):
    factors = tuple(Factor(f"x{i}", -math.pi, math.pi) for i in (1, 2, 3))
    spec = Spec(factors, method="sobol", samples=1024, seed=3, resamples=200)
    study = Study(spec, FunctionEvaluator(_ishigami, ("y",), "ishigami"), tmp_path,
                  fsync=False)
    list(study.run())
    doc = document(study)
    rows = {r["factor"]: r for r in doc["outputs"]["y"]["indices"]}
    s1, st = _ishigami_indices()
    for i, name in enumerate(("x1", "x2", "x3")):
        # N = 1024 Saltelli estimates: SALib's bootstrap 95 % intervals are ±0.03-0.09, so
        # the truth must lie within 1.5 of them, and within 0.06 absolute, which fails on
        # any mixed-up factor or output (the true indices differ by more than 0.12)
        for k, true in (("S1", s1[i]), ("ST", st[i])):
            err = abs(rows[name][k] - true)
            assert err < 0.06 and err < 1.5 * rows[name][f"{k}_conf"], (name, k, rows[name])
    png = plot_tornado(doc, tmp_path / "sobol.png", outputs=("y",))  # the Sobol panel
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_morris_linear_function_exact(tmp_path):
    """For y = Σ a_i x_i + c [reading = "b"] every elementary effect of x_i is a_i (hi − lo)
    (SALib divides by the step as a fraction of the range), so μ* = |a_i| (hi − lo) and
    σ = 0 exactly; a reading's μ* is the change c from one value to the other."""
    a = {"x1": 2.0, "x2": -0.5, "x3": 0.0}
    bounds = {"x1": (0.0, 1.0), "x2": (-3.0, 5.0), "x3": (1.0, 2.0)}
    factors = (*(Factor(k, *bounds[k]) for k in a), Factor("r", values=("a", "b")))

    def f(v):
        return {"y": sum(a[k] * v[k] for k in a) + (1.5 if v["r"] == "b" else 0.0)}

    spec = Spec(factors, trajectories=5, levels=4, seed=1)
    study = Study(spec, FunctionEvaluator(f, ("y",), "linear"), tmp_path, fsync=False)
    list(study.run())
    rows = {r["factor"]: r for r in document(study)["outputs"]["y"]["indices"]}
    for k in a:
        lo, hi = bounds[k]
        assert rows[k]["mu_star"] == pytest.approx(abs(a[k]) * (hi - lo), abs=1e-9)
        assert rows[k]["sigma"] == pytest.approx(0.0, abs=1e-9)
    assert rows["r"]["mu_star"] == pytest.approx(1.5, abs=1e-9)
    assert rows["r"]["kind"] == "reading"
    assert [r["factor"] for r in document(study)["outputs"]["y"]["indices"]][0] == "x2"


def test_undefined_output_drops_its_trajectory(tmp_path):
    factors = (Factor("x1", 0.0, 1.0), Factor("x2", 0.0, 1.0))

    def f(v):  # undefined in a corner
        return {"y": math.nan if v["x1"] > 0.9 and v["x2"] > 0.9 else v["x1"]}

    spec = Spec(factors, trajectories=20, seed=2)
    study = Study(spec, FunctionEvaluator(f, ("y",), "nan-corner"), tmp_path)
    list(study.run())
    X, Y, done = study.collect()
    rows, dropped = indices(study, X, Y["y"])
    assert done.all() and dropped > 0
    by = {r["factor"]: r for r in rows}
    assert by["x1"]["mu_star"] == pytest.approx(1.0) and by["x2"]["mu_star"] == 0.0


def test_resume_and_shards_skip_finished_points(tmp_path):
    calls = []

    def f(v):
        calls.append(dict(v))
        return {"y": v["x1"] * v["x2"]}

    factors = (Factor("x1", 0.0, 1.0), Factor("x2", 1.0, 2.0))
    spec = Spec(factors, trajectories=4, seed=5)
    ev = FunctionEvaluator(f, ("y",), "product")
    a = Study(spec, ev, tmp_path / "a")
    first = [d.index for d in a.run(Shard(0, 2))]
    assert first == list(range(0, a.n_points, 2))  # no base point: base_values is None
    assert not document(a)["complete"]
    before = {p.name: p.read_bytes() for p in (tmp_path / "a" / "points").iterdir()}
    calls.clear()
    second = [d.index for d in a.run()]
    assert second == list(range(1, a.n_points, 2)) and len(calls) == len(second)
    for name, data in before.items():
        assert (tmp_path / "a" / "points" / name).read_bytes() == data
    assert list(a.run()) == []  # nothing left
    calls.clear()  # a Study built afresh (a Dask task's) reads the stored point
    assert Study(spec, ev, tmp_path / "a").point(3)["outputs"] == a.load(3)["outputs"]
    assert calls == []
    b = Study(spec, ev, tmp_path / "b")
    list(b.run())
    da, db = document(a), document(b)
    assert da["outputs"] == db["outputs"] and da["study"] == db["study"]


def test_other_study_in_the_directory_is_refused(tmp_path):
    ev = FunctionEvaluator(lambda v: {"y": v["x1"]}, ("y",), "id")
    list(Study(Spec((Factor("x1", 0.0, 1.0),), seed=1), ev, tmp_path).run())
    other = Study(Spec((Factor("x1", 0.0, 2.0),), seed=1), ev, tmp_path)
    with pytest.raises(ConfigError, match="--out.*another config, spec or design"):
        list(other.run())


def test_tornado_plot_written(tmp_path):
    ev = FunctionEvaluator(lambda v: {"y": v["x1"] + 2 * v["x2"]}, ("y",), "sum")
    study = Study(Spec((Factor("x1", 0.0, 1.0), Factor("x2", 0.0, 1.0))), ev, tmp_path)
    list(study.run())
    png = plot_tornado(document(study), tmp_path / "t.png", outputs=("y",))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- pieces ------------------------------------------------------------------------------


def test_profile_peak():
    N = np.array([1.0, 1.5, 2.0, 3.0, 4.0])
    x0 = math.log(1.8)
    rates = 0.9 - 0.3 * (np.log(N) - x0) ** 2  # a parabola in log N: its vertex exactly
    assert profile_peak(N, rates) == pytest.approx(1.8, rel=1e-12)
    assert profile_peak(N, np.array([0.9, 0.5, 0.4, 0.2, 0.1])) == 1.0  # at the edge
    assert math.isnan(profile_peak(N, np.zeros(5)))  # no catch: no peak
    plateau = profile_peak(N, np.array([0.1, 0.5, 0.8, 0.8, 0.2]))
    assert plateau == pytest.approx(math.sqrt(2.0 * 3.0))  # midway on log N
    saturated = profile_peak(N, np.ones(5))  # every N catches all: the centre of the grid
    assert saturated == pytest.approx(math.exp(np.log(N).mean()))
    assert profile_centroid(N, np.array([0, 0, 1.0, 0, 0])) == pytest.approx(2.0)
    assert profile_centroid(N, np.array([0, 1.0, 0, 1.0, 0])) == pytest.approx(math.sqrt(4.5))
    assert math.isnan(profile_centroid(N, np.zeros(5)))


def test_categorical_and_quantised_values():
    f = Factor("guidance.delay", values=("sample_hold", "continuous"))
    # Morris levels 0, 1/3, 2/3, 1 with a step of 2/3: every step flips a 2-valued reading
    assert [f.value(x) for x in (0, 1 / 3, 2 / 3, 1)] == ["sample_hold"] * 2 + ["continuous"] * 2
    t = Factor("guidance.tau", 0.025, 0.075, quantum=1e-3)
    assert t.value(0.0416667) == pytest.approx(0.042) and t.value(0.075) == pytest.approx(0.075)


def test_default_factors_physically_bounded():
    base, spec = base_and_spec({"prey": {"motion": "jinking"}})
    by = {f.key: f for f in spec.factors}
    assert base.model.integration.adaptive and len(spec.factors) == 51
    assert by["prey.c6"].high == 1.0 and by["prey.c5"].high <= 1.0
    for role in ("falcon", "prey"):
        assert by[f"species.{role}.b_min"].low > 0
        assert by[f"species.{role}.b_min"].high <= B_MIN_MARGIN * by[f"species.{role}.b_max"].low
    assert by["guidance.tau"].quantum == base.model.integration.dt_far
    assert by["guidance.delay"].values == ("sample_hold", "continuous")
    assert all(f.categorical or 0 < f.low < f.high for f in spec.factors)
    # every point of the default design is a valid model (fails if a bound is missing)
    study = Study(spec, KernelEvaluator(base, spec.strategies), Path("unused"))
    study.check()


def test_sensitivity_table_leaves_the_scenario_hash(tmp_path):
    plain = tmp_path / "a.toml"
    plain.write_text('[prey]\nmotion = "jinking"\n')
    with_table = tmp_path / "b.toml"
    with_table.write_text('[prey]\nmotion = "jinking"\n[sensitivity]\ntrajectories = 3\n')
    assert load_scenario(plain).config_hash() == load_scenario(with_table).config_hash()


# -- the kernel: common random numbers ---------------------------------------------------

TINY = StrategySet(N=(1.5, 2.8, 4.0), high=(300.0, 100.0), low=(100.0, 0.0), azimuths=2)


@pytest.fixture(scope="module")
def tiny_kernel_study(tmp_path_factory):
    base = fast_scenario(baseline_scenario("jinking", {"integration.t_max": 8.0}))
    factors = (Factor("prey.c1", 0.35, 1.05),  # read only by smooth prey: a dummy here
               Factor("start.prey_speed", 5.5, 16.5), Factor("guidance.xi", 0.0035, 0.0105))
    spec = Spec(factors, trajectories=3, seed=4, strategies=TINY)
    study = Study(spec, KernelEvaluator(base, TINY, threads=1),
                  tmp_path_factory.mktemp("kernel"))
    list(study.run())
    return study


def test_a_point_of_a_conditionally_equivalent_kernel_is_reused_only_where_it_holds(
        monkeypatch):
    """A stored point of an older lanes identity that stoop.compat.EQUIVALENT_WHERE equates
    with this one at guidance.chi = 0 is reused at χ = 0 and recomputed at χ > 0."""
    from stoop import compat, fingerprint

    base = fast_scenario(baseline_scenario("jinking"))
    ev = KernelEvaluator(base, TINY)
    old, new = "lanes-" + "a" * 16, "lanes-" + "b" * 16
    monkeypatch.setattr(compat, "EQUIVALENT", {})
    monkeypatch.setattr(compat, "EQUIVALENT_WHERE", {new: (old, "guidance.chi", 0.0)})
    monkeypatch.setattr(fingerprint, "kernel_id", lambda kernel="scalar", compute=True: new)
    rec = {"kernel": "lanes", "kernel_id": old}
    assert ev.accepts(rec, {"guidance.xi": 0.01})
    assert not ev.accepts(rec, {"guidance.chi": 0.01})
    assert not ev.accepts({"kernel": "lanes", "kernel_id": "lanes-" + "c" * 16}, {})
    assert ev.accepts({"kernel": "lanes", "kernel_id": new}, {"guidance.chi": 0.01})


def test_unread_parameter_has_zero_effect_exactly(tiny_kernel_study):
    doc = document(tiny_kernel_study)
    moved = False
    assert doc["outputs"]["catch_rate"]["dropped_groups"] == 0
    for out in doc["outputs"].values():
        if out["dropped_groups"]:  # a flat profile at some point: no peak N there
            continue
        rows = {r["factor"]: r for r in out["indices"]}
        assert rows["prey.c1"]["mu_star"] == 0.0 and rows["prey.c1"]["sigma"] == 0.0
        moved |= (rows["start.prey_speed"]["mu_star"] or 0) > 0
    assert moved  # the check can fail: a factor the kernel reads does move an output


def test_repeated_point_identical(tiny_kernel_study):
    ev = tiny_kernel_study.evaluator
    values = tiny_kernel_study.values(3)
    a, b = ev(values), ev(values)
    assert a["outputs"] == b["outputs"] and a["rates_high"] == b["rates_high"]
    stored = tiny_kernel_study.load(3)
    assert stored["outputs"] == {k: (None if v != v else v) for k, v in a["outputs"].items()}


def test_kernel_point_keys_follow_the_values(tiny_kernel_study):
    st = tiny_kernel_study
    assert st.key(0) == st.evaluator.key(st.values(0))
    assert len({st.key(i) for i in range(st.n_points)}) == len(
        {json.dumps(st.values(i), sort_keys=True) for i in range(st.n_points)})


# -- the command line --------------------------------------------------------------------

_TINY_TOML = """
[prey]
motion = "jinking"
[integration]
t_max = 8.0
[sensitivity]
defaults = false
trajectories = 2
[sensitivity.strategies]
N = [1.5, 2.8, 4.0]
high = [300.0, 100.0]
low = [100.0, 0.0]
azimuths = 2
[sensitivity.parameters]
"start.prey_speed" = [5.5, 16.5]
"guidance.delay" = ["sample_hold", "continuous"]
"""


@pytest.mark.parametrize("param, value, needle", [
    ('"guidance.taux"', "[0.01, 0.02]", "sensitivity.parameters.guidance.taux = [0.01, 0.02]: "
     "unknown parameter; [guidance] allows"),
    ('"guidance.xi"', "[0.02, 0.01]", "sensitivity.parameters.guidance.xi = [0.02, 0.01]: "
     "low must be < high"),
    ('"prey.c5"', "[0.2, 1.5]", "sensitivity.parameters.prey.c5 = [0.2, 1.5]: at 1.5: prey.c5 "
     "= 1.5: a per-step probability in [0, 1]"),
    ('"prey.c5"', "[0.5, 1.5]", "sensitivity.parameters.prey.c5 = [0.5, 1.5]: at 1.0: "
     "integration.dt_far"),  # the centre: a jink every step is not valid on the fast step
    ('"integration.dt"', "[1e-4, 2e-4]", "sensitivity.parameters.integration.dt"),
    ('"guidance.vision_noise"', '["rate_bounded", "later"]',
     "sensitivity.parameters.guidance.vision_noise = ['rate_bounded', 'later']: at 'later': "
     "guidance.vision_noise = 'later': one of"),
])
def test_bad_parameter_exits_2_naming_the_key(tmp_path, param, value, needle):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(_TINY_TOML + f"{param} = {value}\n")
    out = tmp_path / "out"
    r = cli("sensitivity", str(cfg), "--out", str(out))
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


def test_interacting_ranges_refused_at_a_point():
    raw = {"prey": {"motion": "jinking"},
           "sensitivity": {"defaults": False, "trajectories": 10, "parameters": {
               "species.prey.l_w": [0.1, 0.2], "species.prey.b_max": [0.32, 0.5]}}}
    base, spec = base_and_spec(raw)
    with pytest.raises(ConfigError, match=r"species.prey.b_min.*at point \d+ of the "
                       r"\[sensitivity\] design"):
        Study(spec, KernelEvaluator(base, spec.strategies), Path("unused")).check()


def test_cli_end_to_end(tmp_path):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(_TINY_TOML)
    out = tmp_path / "out"
    r = cli("sensitivity", str(cfg), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["complete"] and doc["n_points"] == 2 * 3
    assert {x["factor"] for x in doc["outputs"]["catch_rate"]["indices"]} == {
        "start.prey_speed", "guidance.delay"}
    assert (out / "tornado.png").exists() and json.loads((out / "indices.json").read_text())
    again = cli("sensitivity", str(cfg), "--out", str(out))  # resumes: nothing to do
    assert again.returncode == 0 and "μ*" in again.stdout, again.stderr
    assert "point " not in again.stderr


def test_shipped_config_loads():
    _, spec = base_and_spec(json.loads(json.dumps(
        __import__("tomllib").loads((CONFIG_DIR / "sensitivity-jinking.toml").read_text()))))
    assert spec.method == "morris" and spec.n_points == spec.trajectories * 52

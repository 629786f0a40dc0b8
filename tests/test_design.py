"""stoop.design: [sampling] N_scale = "uniform" | "log"; strategy i stays a pure function of
(seed, i, config), log N is the same uniform draw transformed (issue 10, item 3)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from stoop.config import scenario_from_dict
from stoop.design import Design, draw
from stoop.errors import ConfigError
from stoop.sampling import Ranges, draw_strategies
from stoop.store import MemoryStore, describe_difference
from stoop.sweep import Sweep
from tests.conftest import cli

R = Ranges(N=(1.0, 20.0), altitude=(-200.0, 1500.0), distance=(0.0, 800.0))
LOG = Design("log")


def test_uniform_design_is_the_sampler_bit_for_bit() -> None:
    assert draw(R, Design(), 5, 0, 500).tobytes() == draw_strategies(R, 5, 0, 500).tobytes()


def test_log_is_the_same_uniform_draw_transformed() -> None:
    uni, log = draw_strategies(R, 9, 0, 20_000), draw(R, LOG, 9, 0, 20_000)
    for name in ("index", "altitude", "distance", "azimuth"):
        assert np.array_equal(uni[name], log[name]), name
    u = (uni["N"] - 1.0) / 19.0
    np.testing.assert_allclose(log["N"], 20.0**u, rtol=1e-12)
    assert log["N"].min() >= 1.0 and log["N"].max() <= 20.0
    # log N uniform on [0, log 20]: mean within 6 sd of the centre
    x = np.log(log["N"])
    assert abs(x.mean() - math.log(20) / 2) < 6 * math.log(20) / math.sqrt(12 * len(x))
    # the point of it: a third of the engagements below N = 2.7 (uniform: 9 %)
    assert np.mean(log["N"] < 2.7) == pytest.approx(math.log(2.7) / math.log(20), abs=0.02)
    assert np.mean(uni["N"] < 2.7) == pytest.approx(1.7 / 19, abs=0.02)


def test_log_strategy_i_depends_only_on_seed_and_i() -> None:
    whole = draw(R, LOG, 7, 0, 300)
    parts = np.concatenate([draw(R, LOG, 7, a, b) for a, b in ((0, 1), (1, 128), (128, 300))])
    assert whole.tobytes() == parts.tobytes()
    assert draw(R, LOG, 7, 250, 251).tobytes() == whole[250:251].tobytes()


def test_bad_design_names_key_value_and_allowed() -> None:
    with pytest.raises(ConfigError, match=r"sampling\.N_scale = 'exp': one of uniform, log"):
        Design("exp")
    with pytest.raises(ConfigError, match=r"N_scale = 'log': 'log' needs sampling\.N low"):
        scenario_from_dict({"sampling": {"N_scale": "log", "N": [0.0, 5.0]}})


def test_default_keeps_the_hash_and_log_changes_it() -> None:
    base = scenario_from_dict({"name": "x", "n": 10})
    uniform = scenario_from_dict({"name": "x", "n": 10, "sampling": {"N_scale": "uniform"}})
    log = scenario_from_dict({"name": "x", "n": 10, "sampling": {"N_scale": "log"}})
    assert "N_scale" not in base.resolved()["sampling"]
    assert uniform.config_hash() == base.config_hash() != log.config_hash()
    d = log.resolved()
    assert d["sampling"]["N_scale"] == "log"
    again = scenario_from_dict({k: v for k, v in d.items() if k != "derived"})
    assert again.config_hash() == log.config_hash() and again.design == LOG
    # a directory made before the key existed ran uniform N: the refusal says so
    text = describe_difference(base.resolved(), d)
    assert "sampling.N_scale: 'uniform' (before the key existed) -> 'log'" in text


def test_a_log_sweep_runs_the_drawn_strategies(tmp_path) -> None:
    doc = {"name": "tiny", "n": 40, "seed": 11, "chunk": 20, "out": str(tmp_path),
           "sampling": {"altitude": [0.0, 40.0], "distance": [0.0, 40.0], "N_scale": "log"},
           "integration": {"t_max": 0.5}}
    sc = scenario_from_dict(doc)
    sw = Sweep(sc, MemoryStore())
    list(sw.run())
    rows = sw.store.read()
    want = draw(sc.ranges, sc.design, sc.seed, 0, 40)
    assert np.array_equal(rows.column("N").to_numpy(), want["N"])


def test_cli_refuses_a_bad_N_scale(tmp_path, tiny_scenario) -> None:
    tiny_scenario(path=tmp_path / "bad.toml", n=10, **{"sampling.N_scale": "sqrt"})
    r = cli("sweep", "bad.toml", cwd=tmp_path)
    assert r.returncode == 2
    assert "sampling.N_scale = 'sqrt': one of uniform, log" in " ".join(r.stderr.split())
    assert sorted(os.listdir(tmp_path)) == ["bad.toml"]

"""Scenario TOML -> Scenario: shipped configs, overrides, hashing, and the bad-input table."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from stoop import config, envelope
from stoop.config import CONFIG_DIR, baseline_path, load_scenario, scenario_from_dict
from stoop.errors import ConfigError
from stoop.model import Model
from stoop.sampling import Ranges
from stoop.species import FALCON
from tests.scenarios import tiny_doc

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SHIPPED = sorted(CONFIG_DIR.glob("*.toml"))


def test_shipped_configs_exist():
    names = {p.stem for p in SHIPPED}
    needed = {
        "baseline-straight", "baseline-smooth", "baseline-jinking", "quick",
        "robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1", "robust-tau-0.15",
        "mech-horizontal-112", "mech-cap-load", "mech-cap-roll", "mech-cap-both",
    }
    assert needed <= names
    assert any(n.startswith("robust-xi-") for n in names)
    assert any(n.startswith("robust-chi-") for n in names)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_config_loads_and_name_matches_file(path: Path):
    sc = load_scenario(path)
    assert sc.name == path.stem
    assert sc.n > 0 and sc.chunk > 0
    # The partition path carries the labels the analysis reads back.
    assert sc.partition.parts[0] == f"scenario={sc.name}"
    assert sc.partition.parts[1] == f"prey={sc.model.prey_motion.motion}"


@pytest.mark.parametrize("prey", ["straight", "smooth", "jinking"])
def test_baselines_are_the_model_defaults(prey: str):
    sc = load_scenario(baseline_path(prey))
    base = Model()
    m = sc.model
    assert m.prey_motion.motion == prey
    assert m.guidance == base.guidance
    assert m.integration == base.integration
    assert m.termination == base.termination
    assert m.falcon == base.falcon and m.prey == base.prey
    assert sc.ranges == Ranges()
    assert sc.n == 1_000_000


def test_robustness_and_mechanism_values():
    assert load_scenario(CONFIG_DIR / "robust-tau-0.0001.toml").model.guidance.tau == 1e-4
    assert load_scenario(CONFIG_DIR / "robust-tau-0.15.toml").model.guidance.tau == 0.15
    assert load_scenario(CONFIG_DIR / "robust-xi-0.014.toml").model.guidance.xi > 0.007
    assert load_scenario(CONFIG_DIR / "robust-chi-0.01.toml").model.guidance.chi > 0
    hor = load_scenario(CONFIG_DIR / "mech-horizontal-112.toml")
    assert hor.model.start.falcon_speed == 112.0
    assert hor.ranges.altitude == (0.0, 0.0)


def test_caps_resolve_through_the_envelope_at_30_m_s():
    both = load_scenario(CONFIG_DIR / "mech-cap-both.toml")
    f = both.model.falcon
    assert f.load_factor_cap == pytest.approx(envelope.max_load_factor(FALCON, 30.0), rel=1e-12)
    assert f.roll_acc_cap == pytest.approx(envelope.max_roll_acceleration(FALCON, 30.0), rel=1e-12)
    assert "species.falcon.load_factor_cap" in both.derived
    load = load_scenario(CONFIG_DIR / "mech-cap-load.toml").model.falcon
    assert math.isfinite(load.load_factor_cap) and load.roll_acc_cap == math.inf
    roll = load_scenario(CONFIG_DIR / "mech-cap-roll.toml").model.falcon
    assert load.roll_acc_cap == math.inf and math.isfinite(roll.roll_acc_cap)
    assert roll.load_factor_cap == math.inf


def test_overrides_replace_file_values(tmp_path: Path):
    sc = load_scenario(
        baseline_path("jinking"),
        {"n": 77, "seed": 5, "chunk": 10, "out": str(tmp_path), "prey.motion": "smooth"},
    )
    assert (sc.n, sc.seed, sc.chunk, sc.out) == (77, 5, 10, tmp_path)
    assert sc.model.prey_motion.motion == "smooth"


def test_run_keys_may_sit_in_a_run_table():
    a = scenario_from_dict({"name": "x", "n": 3, "seed": 1})
    b = scenario_from_dict({"run": {"name": "x", "n": 3, "seed": 1}})
    assert a.config_hash() == b.config_hash()


def test_hash_ignores_out_but_not_results_relevant_values():
    a = scenario_from_dict({"name": "x", "n": 10, "out": "a"})
    b = scenario_from_dict({"name": "x", "n": 10, "out": "b"})
    c = scenario_from_dict({"name": "x", "n": 11, "out": "a"})
    d = scenario_from_dict({"name": "x", "n": 10, "guidance": {"tau": 0.1}})
    assert a.config_hash() == b.config_hash()
    assert len({a.config_hash(), c.config_hash(), d.config_hash()}) == 3


def test_resolved_config_is_complete_and_reloads_to_the_same_hash():
    sc = load_scenario(CONFIG_DIR / "mech-cap-both.toml")
    d = sc.resolved()
    assert d["sampling"]["altitude"] == [-200.0, 1500.0]
    assert d["species"]["falcon"]["load_factor_cap"] == sc.model.falcon.load_factor_cap
    assert d["species"]["prey"]["load_factor_cap"] == "inf"
    d2 = {k: v for k, v in d.items() if k != "derived"}
    again = scenario_from_dict(d2)
    assert again.model == sc.model and again.ranges == sc.ranges


def test_labels_and_partition():
    sc = scenario_from_dict({"name": "s1", "guidance": {"tau": 0.1, "xi": 0.014, "chi": 0}})
    assert sc.partition.as_posix() == "scenario=s1/prey=jinking/tau=0.1/xi=0.014/chi=0.0"


# (TOML text, expected message fragment): each names the key, the value, what is allowed.
BAD = [
    ("bogus = 1", r"bogus = 1: unknown key or section; allowed: name, n"),
    ("[guidance]\ntua = 0.05", r"guidance\.tua = 0\.05: unknown key; allowed: law, tau"),
    ("[run]\nthreads = 2", r"run\.threads = 2: unknown key; allowed: name, n, seed"),
    ("[species.falcon]\nwingspan = 1.0", r"species\.falcon\.wingspan = 1\.0: unknown key"),
    ("[species.hawk]\nm = 1.0", r"species\.hawk = .*species roles are falcon and prey"),
    ("n = 0", r"n = 0: an integer in \[1, "),
    ("n = -5", r"n = -5: an integer in \[1, "),
    ("n = 1e6", r"n = 1000000\.0: an integer .*1_000_000"),
    ('n = "many"', r"n = 'many': an integer"),
    ("seed = -1", r"seed = -1: an integer in \[0, "),
    ("chunk = 0", r"chunk = 0: an integer in \[1, "),
    ('name = "a b/c"', r"name = 'a b/c': letters, digits"),
    ("[integration]\ndt = 0", r"integration\.dt = 0\.0: must be a finite number > 0"),
    ("[integration]\ndt = -1e-4", r"integration\.dt = -0\.0001: must be a finite number > 0"),
    ('[integration]\ndt = "small"', r"integration\.dt = 'small': a number, not str"),
    ("[integration]\nt_max = 0.0", r"integration\.t_max = 0\.0: must be a finite number > 0"),
    ('[prey]\nmotion = "zigzag"', r"prey\.motion = 'zigzag': one of straight, smooth, jinking"),
    ("[prey]\nmotion = 3", r"prey\.motion = 3: a string, not int"),
    ("[prey]\nc5 = 1.5", r"prey\.c5 = 1\.5: a per-step probability in \[0, 1\]"),
    ("[sampling]\naltitude = [1500.0, -200.0]", r"altitude = \[1500\.0, -200\.0\]: low must"),
    ("[sampling]\nN = [1.0]", r"sampling\.N = \[1\.0\]: \[low, high\] with 2 finite numbers"),
    ('[sampling]\ndistance = [0, "far"]', r"sampling\.distance = \[0, 'far'\]: \[low, high\]"),
    ("[sampling]\ndistance = [-10.0, 800.0]", r"distance = \[-10\.0, 800\.0\]: distances"),
    ("[sampling]\nN = [-1.0, 5.0]", r"sampling\.N = \[-1\.0, 5\.0\]: navigation constants"),
    ("[guidance]\ntau = -0.05", r"guidance\.tau = -0\.05: must be a finite number > 0"),
    ('[guidance]\nlaw = "magic"', r"guidance\.law = 'magic': one of ppn, tpn"),
    ("[guidance]\nxi = 2.0", r"guidance\.xi = 2\.0: an angular error in rad"),
    ('[termination]\nrule = "loose"', r"termination\.rule = 'loose': one of cone, original"),
    ("[start]\nfalcon_speed = 0", r"start\.falcon_speed = 0\.0: must be a finite number > 0"),
    ('[model]\ndynamics = "toy"', r"model\.dynamics = 'toy': one of full, ideal"),
    ("[model]\ntarget_velocity = [1.0, 2.0]", r"target_velocity = \[1\.0, 2\.0\]: a list of 3"),
    ("[model]\nfalcon = 1", r"model\.falcon = 1: unknown key; allowed: dynamics, target"),
    ("[species.falcon]\nm = -0.5", r"species\.falcon\.m = -0\.5: must be a number > 0"),
    ("[species.prey]\nm = 0", r"species\.prey\.m = 0\.0: must be a number > 0"),
    ('[species.prey]\nbase = "eagle"', r"species\.prey\.base = 'eagle': one of falcon, starling"),
    ("[species.falcon]\nload_factor_cap_at_speed = -30.0", r"load_factor_cap_at_speed = -30\.0: a"),
    (
        "[species.falcon]\nload_factor_cap_at_speed = 30.0\nload_factor_cap = 2.0",
        r"load_factor_cap_at_speed = 30\.0: give either",
    ),
    ("[atmosphere]\nrho = 0.0", r"atmosphere\.rho = 0\.0: a finite number > 0"),
    ('[sampling]\nN_scale = "exp"', r"sampling\.N_scale = 'exp': one of uniform, log"),
    ("[sampling]\nN_scale = 2", r"sampling\.N_scale = 2: one of uniform, log"),
    ('[sampling]\nN_scale = "log"\nN = [0.0, 5.0]', r"sampling\.N_scale = 'log': 'log' needs"),
    ("[sampling]\nN_sale = 1", r"sampling\.N_sale = 1: unknown key; allowed: N, .*, N_scale"),
    ("sampling = 3", r"sampling = 3: a table"),
    ('name = "x"\n[run]\nname = "y"', r"name = 'x': given both at top level and in \[run\]"),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=[b[0].split("\n")[-1] for b in BAD])
def test_bad_input_names_key_value_and_allowed(tmp_path: Path, text: str, message: str):
    tomllib.loads(text)  # valid TOML: the values are what is wrong
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_scenario(path)


def test_a_good_file_loads(tiny_scenario):
    path = tiny_scenario(name="t", n=10, seed=1, chunk=5, **{"sampling.altitude": [0.0, 10.0]})
    sc = load_scenario(path)
    assert (sc.name, sc.n, sc.seed, sc.chunk, sc.ranges.altitude) == ("t", 10, 1, 5, (0.0, 10.0))
    assert sc.ranges.distance == (0.0, 40.0) and sc.model.integration.t_max == 2.0


@pytest.mark.parametrize("overrides", [{}, {"span": 60.0, "n": 480, "out": None},
                                       {"guidance.chi": 0.02, "species.falcon.m": 0.7}])
def test_the_tiny_scenario_file_is_its_dict(tiny_scenario, overrides: dict):
    """tests/scenarios.py writes the TOML of the dict it gives the in-process tests."""
    doc = tiny_doc(**overrides)
    path = tiny_scenario(**overrides)
    assert tomllib.loads(path.read_text()) == doc
    assert load_scenario(path).config_hash() == scenario_from_dict(doc).config_hash()
    assert ("out" in doc) == ("out" not in overrides)  # None removes a key


def test_invalid_toml_and_missing_file(tmp_path: Path):
    p = tmp_path / "broken.toml"
    p.write_text("n = [1,\n")
    with pytest.raises(ConfigError, match=r"config = '.*broken\.toml': not valid TOML: "):
        load_scenario(p)
    with pytest.raises(ConfigError, match=r"config = '.*nope\.toml': a readable TOML file"):
        load_scenario(tmp_path / "nope.toml")


@pytest.mark.parametrize("prey", ["straight", "smooth", "jinking"])
def test_built_in_baseline_equals_the_shipped_file(prey, monkeypatch, tmp_path):
    shipped = load_scenario(baseline_path(prey))
    monkeypatch.setattr(config, "CONFIG_DIR", tmp_path)  # as if installed without configs/
    monkeypatch.chdir(tmp_path)
    assert config.baseline_path(prey) is None
    built = config.baseline_scenario(prey)
    assert built.config_hash() == shipped.config_hash() and built.out == shipped.out


def test_unknown_prey_for_the_short_form():
    with pytest.raises(ConfigError, match=r"prey\.motion = 'eagle': one of straight"):
        baseline_path("eagle")

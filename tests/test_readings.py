"""The model readings (docs/model.md, "Readings"): each selectable, each able to differ.

The kernel = oracle comparison of every reading is in tests/test_reference.py; here each
reading is checked against the identity it must satisfy and shown to change results where
it should, so a reading wired to nothing fails.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stoop.config import scenario_from_dict
from stoop.errors import ConfigError
from stoop.kernel import REC_COLUMNS, run_batch, trace
from stoop.model import Flight, Guidance, Integration, Model, PreyMotion, readings_of
from stoop.sampling import strategies_from_arrays

SHORT = Integration(t_max=2.0)
N_STRAT = 24


def _batch(model: Model, seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(3)
    s = strategies_from_arrays(
        rng.uniform(1, 8, N_STRAT), rng.uniform(0, 100, N_STRAT), rng.uniform(0, 100, N_STRAT),
        rng.uniform(0, 2 * np.pi, N_STRAT),
    )
    return run_batch(model, s, seed)


def _rows_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return all(np.array_equal(a[k], b[k], equal_nan=True) for k in a.dtype.names)


def _model(**kw: object) -> Model:
    kw.setdefault("integration", SHORT)
    return Model(**kw)  # type: ignore[arg-type]


def test_rate_bounded_is_per_sample_at_tau0_and_not_below() -> None:
    """|ε| ≤ ξ τ/τ₀: at τ = τ₀ the two rules are one rule, bit for bit; at τ₀/10 they differ."""
    for tau, same in ((0.05, True), (0.005, False)):
        a = _batch(_model(guidance=Guidance(tau=tau, vision_noise="rate_bounded")))
        b = _batch(_model(guidance=Guidance(tau=tau, vision_noise="per_sample")))
        assert _rows_equal(a, b) is same, tau


def test_rate_bounded_bounds_the_line_of_sight_rate_noise() -> None:
    """At τ = 0.1 ms the unscaled rule's rate noise ≈ ξ/τ = 70 rad/s saturates the falcon's
    lift (docs/model.md §6), so it barely catches a slow stoop at 30 m; the bounded rule
    keeps ξ/τ₀ = 0.14 rad/s and catches (paper Fig 6a: ≈ 100 % at τ = 0.1 ms)."""
    model = _model(integration=Integration(t_max=10.0))
    n = 16
    s = strategies_from_arrays(np.full(n, 3.0), 30.0, 20.0, np.linspace(0, 2 * np.pi, n))
    rates = {}
    for noise in ("rate_bounded", "per_sample"):
        m = dataclasses.replace(model, guidance=Guidance(tau=1e-4, vision_noise=noise))
        rates[noise] = float(np.mean(run_batch(m, s, 1)["outcome"] == 0))
    assert rates["rate_bounded"] >= 0.9, rates
    assert rates["per_sample"] <= 0.5, rates


def test_direction_only_is_per_sample_without_noise_and_differs_with_it() -> None:
    """"direction_only" differences the true positions: at ξ = 0 every rule is Eq 11 exactly."""
    zero = [_batch(_model(guidance=Guidance(xi=0.0, vision_noise=v)))
            for v in ("per_sample", "direction_only", "rate_bounded")]
    assert _rows_equal(zero[0], zero[1]) and _rows_equal(zero[0], zero[2])
    noisy = [_batch(_model(guidance=Guidance(vision_noise=v)))
             for v in ("per_sample", "direction_only")]
    assert not _rows_equal(*noisy)


def test_own_velocity_is_the_rate_of_a_stationary_target() -> None:
    """"own_velocity" (original code N2 = 0) ignores target motion: against a stationary target
    it is Eq 11 bit for bit; against a moving one it is not."""
    for target, velocity, same in (("stationary", (0.0, 0.0, 0.0), True),
                                   ("constant_velocity", (8.0, -3.0, 0.0), False)):
        kw = {"target": target, "target_velocity": velocity}
        a = _batch(_model(guidance=Guidance(xi=0.0, vision_noise="own_velocity"), **kw))
        b = _batch(_model(guidance=Guidance(xi=0.0, vision_noise="per_sample"), **kw))
        assert _rows_equal(a, b) is same, target


@pytest.mark.parametrize("motion", ["smooth", "jinking"])
def test_mode_rules_differ_for_manoeuvring_prey(motion: str) -> None:
    """The two mode rules fly a manoeuvring prey differently (docs/model.md §4.4)."""
    recs = []
    for rule in ("code", "paper_text"):
        m = _model(flight=Flight(mode_rule=rule), prey_motion=PreyMotion(motion=motion))
        _, rec = trace(m, 0.0, 1e6, 0.0, seed=2, every=100)
        recs.append(rec[:, REC_COLUMNS.index("prey_lift")])
    assert not np.array_equal(recs[0], recs[1])
    # the baseline rule gives the prey more lift on average (no L0 cap when flapping)
    assert recs[0].mean() > recs[1].mean()


def test_effective_wing_area_scales_both_birds() -> None:
    """flight.wing_area = "effective": S_w · 2 l_w / b_max (0.65 falcon, 0.95 starling)."""
    m = Model(flight=Flight(wing_area="effective"))
    falcon, prey = m.flown_species()
    assert falcon.S_w / m.falcon.S_w == pytest.approx(2 * 0.284 / 0.873)
    assert prey.S_w / m.prey.S_w == pytest.approx(2 * 0.185 / 0.39)
    assert not _rows_equal(_batch(_model(flight=Flight(wing_area="effective"))), _batch(_model()))


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [
        ("flight", "mode_rule", "closest"),
        ("flight", "wing_area", "huge"),
        ("guidance", "vision_noise", "gaussian"),
        ("guidance", "xi_time", 0.0),
    ],
)
def test_bad_reading_names_key_value_and_choices(section: str, key: str, value: object) -> None:
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({section: {key: value}})
    assert exc.value.key == f"{section}.{key}"
    assert exc.value.value == value


def test_readings_in_config_and_hash() -> None:
    """Each reading is a TOML key, in the resolved config, and changes the config hash."""
    base = scenario_from_dict({})
    assert readings_of(base.resolved())["flight.mode_rule"] == "code"
    assert readings_of(base.resolved())["guidance.vision_noise"] == "rate_bounded"
    hashes = {base.config_hash()}
    for section, key, value in (("flight", "mode_rule", "paper_text"),
                                ("flight", "wing_area", "effective"),
                                ("guidance", "vision_noise", "own_velocity"),
                                ("guidance", "xi_time", 0.1)):
        sc = scenario_from_dict({section: {key: value}})
        assert sc.resolved()[section][key] == value
        hashes.add(sc.config_hash())
    assert len(hashes) == 5


def test_old_config_shows_its_implicit_readings() -> None:
    """A config written before the readings existed is read as the old baseline, labelled."""
    cfg = scenario_from_dict({}).resolved()
    del cfg["flight"]
    del cfg["guidance"]["vision_noise"]
    r = readings_of(cfg)
    assert r["flight.mode_rule"] == "paper_text (before the key existed)"
    assert r["guidance.vision_noise"] == "per_sample (before the key existed)"

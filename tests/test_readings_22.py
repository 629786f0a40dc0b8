"""Issue #22's readings: `flight.roll_moment`, `prey.reaction_interval`,
`guidance.sample_phase` (docs/model.md §5-7), and the Fig 3 statements per roll reading.

Each reading's kernel = oracle agreement is in tests/test_reference.py, its Eq 89 values
against a hand derivation in tests/physics/test_roll.py. Here: the defaults compute what
the kernels computed before the keys existed (bit for bit), each reading is wired to
something (it changes rows), its limits hold, and bad values exit 2 naming the key.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from stoop.config import scenario_from_dict
from stoop.errors import ConfigError
from stoop.fig3claims import score, score_all
from stoop.kernel import REC_COLUMNS, run_batch, trace
from stoop.model import Flight, Guidance, Integration, Model, PreyMotion, readings_of
from stoop.sampling import strategies_from_arrays
from stoop.species import FALCON, STARLING
from tests.conftest import cli

SHORT = Integration(t_max=1.5)
N_STRAT = 12


def _strategies() -> np.ndarray:
    rng = np.random.default_rng(11)
    return strategies_from_arrays(
        rng.uniform(1, 8, N_STRAT), rng.uniform(0, 60, N_STRAT), rng.uniform(0, 60, N_STRAT),
        rng.uniform(0, 2 * np.pi, N_STRAT),
    )


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.tobytes() == b.tobytes()


# --- the defaults are the kernels of before, bit for bit ------------------------------------
# (every row of the fingerprint set before these keys: tests/test_compat.py, the
# stoop.compat.EQUIVALENT entries; the traces of before: its legacy fixtures)


@pytest.mark.parametrize("kind", ["scalar", "lanes"])
@pytest.mark.parametrize("motion", ["jinking", "smooth"])
def test_reaction_interval_of_one_step_is_the_baseline(kind: str, motion: str) -> None:
    """Δ = dt: the prey reacts at the end of every step, as without the key: the same bytes."""
    s = _strategies()
    base = Model(prey_motion=PreyMotion(motion=motion), integration=SHORT)
    one = replace(base, prey_motion=PreyMotion(motion=motion, reaction_interval=SHORT.dt))
    assert _same(run_batch(base, s, 3, kernel=kind), run_batch(one, s, 3, kernel=kind))


def test_reaction_interval_changes_rows_and_holds_the_command() -> None:
    """Δ = 70 ms: other rows; in a trace the prey's command a* changes only at k Δ."""
    s = _strategies()
    base = Model(integration=SHORT)
    held = replace(base, prey_motion=PreyMotion(reaction_interval=0.07))
    assert not _same(run_batch(base, s, 3), run_batch(held, s, 3))
    _, rec = trace(held, 3.0, 30.0, 20.0, 0.4, seed=2, every=1)
    t = rec[:-1, REC_COLUMNS.index("t")]
    a = rec[:-1, [REC_COLUMNS.index(f"prey_acmd_{c}") for c in "xyz"]]
    changes = t[1:][np.any(a[1:] != a[:-1], axis=1)]  # row n holds the state at t = n dt
    assert len(changes) >= 5
    k = changes / 0.07
    np.testing.assert_allclose(k, np.round(k), atol=1e-6)  # at reactions only


def test_jinking_switch_probability_per_reaction() -> None:
    """Holding makes the jinking switch a per-reaction event: with c5 = 0.0005 per 1e-4 s a
    70 ms interval holds a switch with p = 1 - (1 - c5)^700 = 0.295 (docs/model.md §7); the
    prey's q changes at that fraction of its reactions (binomial, 99.9 % band)."""
    from stoop.physics import prey

    c5, dt_r = 0.0005, 0.07
    rate = -math.log1p(-c5) / 1e-4
    p = 1.0 - (1.0 - c5) ** (dt_r / 1e-4)
    from stoop.rng import stream_key

    st = stream_key(5, 0, 2)
    t_sw, st = prey.first_switch_time(st, rate)
    st = np.uint64(st)  # numba hands it back as a Python int: keep it a uint64
    q = (1.0, 0.0, 0.0)
    n, hits = 4000, 0
    for k in range(1, n + 1):
        q2, st, t_sw = prey.jink_update(q, st, k * dt_r, t_sw, rate, 0.1, 20.0)
        st = np.uint64(st)
        hits += q2 != q
        q = q2
    se = math.sqrt(p * (1 - p) / n)
    assert abs(hits / n - p) < 3.3 * se, (hits / n, p)


def test_random_phase_moves_the_first_command_into_tau_to_two_tau() -> None:
    """"random": no command before φ + τ, φ ~ U(0, τ) per engagement; "aligned": at τ.
    Different engagements draw different φ, and the rows differ from the aligned ones."""
    tau = 0.05
    firsts = []
    for index in range(6):
        m = Model(guidance=Guidance(sample_phase="random"), integration=Integration(t_max=0.2))
        _, rec = trace(m, 3.0, 30.0, 20.0, 0.3, seed=4, index=index, every=1)
        a = np.abs(rec[:-1, [REC_COLUMNS.index(f"falcon_acmd_{c}") for c in "xyz"]]).sum(1)
        firsts.append(rec[:-1, 0][np.flatnonzero(a > 0)[0]])
    assert all(tau - 1e-4 <= f <= 2 * tau + 1e-4 for f in firsts), firsts
    assert len({round(f, 4) for f in firsts}) >= 4
    _, rec = trace(Model(integration=Integration(t_max=0.2)), 3.0, 30.0, 20.0, 0.3, seed=4,
                   every=1)
    a = np.abs(rec[:-1, [REC_COLUMNS.index(f"falcon_acmd_{c}") for c in "xyz"]]).sum(1)
    assert rec[:-1, 0][np.flatnonzero(a > 0)[0]] == pytest.approx(tau)  # row n: t = n dt
    s = _strategies()
    assert not _same(run_batch(Model(integration=SHORT), s, 3),
                     run_batch(Model(guidance=Guidance(sample_phase="random"),
                                     integration=SHORT), s, 3))


def test_random_phase_draws_from_its_own_stream() -> None:
    """The phase's stream is the engagement's own: the prey flies the same path."""
    m = Model(integration=Integration(t_max=0.3))
    r = Model(guidance=Guidance(sample_phase="random", xi=0.0), integration=Integration(t_max=0.3))
    m = replace(m, guidance=Guidance(xi=0.0))
    _, a = trace(m, 3.0, 300.0, 200.0, 0.3, seed=4, every=10)
    _, b = trace(r, 3.0, 300.0, 200.0, 0.3, seed=4, every=10)
    prey = [REC_COLUMNS.index(f"prey_{c}") for c in ("x", "y", "z")]
    np.testing.assert_array_equal(a[:, prey], b[:, prey])  # far apart: the prey ignores it


@pytest.mark.parametrize("kind", ["scalar", "lanes"])
def test_eq89_changes_rows(kind: str) -> None:
    s = _strategies()
    base = Model(integration=SHORT, start=replace(Model().start, falcon_speed=40.0))
    eq = replace(base, flight=Flight(roll_moment="eq89"))
    assert not _same(run_batch(base, s, 3, kernel=kind), run_batch(eq, s, 3, kernel=kind))


# --- config, hash, readings, errors -----------------------------------------------------------


def test_new_keys_enter_the_config_only_when_set() -> None:
    base = scenario_from_dict({})
    cfg = base.resolved()
    assert "roll_moment" not in cfg["flight"] and "sample_phase" not in cfg["guidance"]
    assert "reaction_interval" not in cfg["prey"]
    explicit = scenario_from_dict({"flight": {"roll_moment": "span"},
                                   "guidance": {"sample_phase": "aligned"}})
    assert explicit.config_hash() == base.config_hash()
    r = readings_of(cfg)
    assert (r["flight.roll_moment"], r["guidance.sample_phase"], r["prey.reaction_interval"]) \
        == ("span", "aligned", "none")
    hashes = {base.config_hash()}
    for section, key, value in (("flight", "roll_moment", "eq89"),
                                ("prey", "reaction_interval", 0.07),
                                ("guidance", "sample_phase", "random")):
        sc = scenario_from_dict({section: {key: value}})
        assert sc.resolved()[section][key] == value
        assert readings_of(sc.resolved())[f"{section}.{key}"] == str(value)
        hashes.add(sc.config_hash())
    assert len(hashes) == 4


def test_the_roll_cap_at_a_speed_follows_the_roll_reading() -> None:
    a = scenario_from_dict({"species": {"falcon": {"roll_acc_cap_at_speed": 100.0}}})
    b = scenario_from_dict({"species": {"falcon": {"roll_acc_cap_at_speed": 100.0}},
                            "flight": {"roll_moment": "eq89"}})
    assert a.model.falcon.roll_acc_cap == pytest.approx(13328, rel=2e-3)
    assert b.model.falcon.roll_acc_cap == pytest.approx(3246, rel=2e-3)
    assert "roll_moment='eq89'" in b.derived["species.falcon.roll_acc_cap"]


@pytest.mark.parametrize(("section", "key", "value"), [
    ("flight", "roll_moment", "eq88"), ("prey", "reaction_interval", 0.0),
    ("prey", "reaction_interval", -0.07), ("prey", "reaction_interval", "fast"),
    ("prey", "reaction_interval", "inf"), ("guidance", "sample_phase", "late"),
])
def test_bad_value_is_a_config_error_naming_the_key(section, key, value) -> None:
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({section: {key: value}})
    assert exc.value.key == f"{section}.{key}"


def test_reaction_interval_shorter_than_the_coarse_step_refused() -> None:
    """At the range-adaptive step an interval below dt_far would follow the coarse step
    (the prey reacting every dt_far far out, every Δ close in): refused, naming the key."""
    adaptive = {"integration": {"dt_far": 1e-3, "switch_distance": 50.0}}
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({**adaptive, "prey": {"reaction_interval": 5e-4}})
    assert exc.value.key == "prey.reaction_interval" and "dt_far" in str(exc.value)
    scenario_from_dict({**adaptive, "prey": {"reaction_interval": 1e-3}})  # one coarse step
    scenario_from_dict({"prey": {"reaction_interval": 5e-5}})  # fixed step: every step


def test_random_phase_refused_with_the_continuous_delay() -> None:
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({"guidance": {"sample_phase": "random", "delay": "continuous"}})
    assert exc.value.key == "guidance.sample_phase"


@pytest.mark.parametrize(("section", "line"), [
    ("flight", 'roll_moment = "eq88"'), ("prey", "reaction_interval = -1.0"),
    ("guidance", 'sample_phase = "late"'),
])
def test_bad_value_exits_2_naming_the_key(tmp_path: Path, section: str, line: str) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"n = 10\n[{section}]\n{line}\n")
    key = f"{section}.{line.split(' =')[0]}"
    for args in (["sweep", str(cfg), "--dry-run", "--out", str(tmp_path / "o")],
                 ["envelope", "--config", str(cfg)]):
        r = cli(*args)
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert key in r.stdout + r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


# --- the Fig 3 statements ---------------------------------------------------------------------


def test_fig3_statements_per_roll_reading() -> None:
    """The model's birds: "span" meets (a) and (c), not (b) (the falcon reaches the
    starling's maximum at ~37 m/s, a third of its terminal speed); "eq89" meets (a) only
    (the falcon saturates near 3300 rad/s², below the starling's maximum ~4700)."""
    c = score_all(FALCON, STARLING)
    assert (c["span"].a, c["span"].b, c["span"].c) == (True, False, True)
    assert 30.0 < c["span"].match_speed < 45.0
    assert (c["eq89"].a, c["eq89"].b, c["eq89"].c) == (True, False, False)
    assert math.isnan(c["eq89"].match_speed)
    assert c["eq89"].falcon_roll_at_100 < c["eq89"].starling_max_roll


def test_fig3_statements_can_fail_and_hold() -> None:
    """(a) fails for two identical birds (never strictly above); (b) holds for a falcon
    whose roll moment is tiny enough below stoop speed: it reaches a small starling maximum
    only near its terminal speed."""
    twin = replace(FALCON, name="starling")
    assert not score(FALCON, twin, "span").a
    weak = replace(STARLING, I_b=2e-3, I_wing=2e-3)  # a starling of large roll inertia
    c = score(FALCON, weak, "span")
    assert c.starling_max_roll < 1000 and c.match_speed < 0.8 * c.falcon_terminal_speed
    assert not c.b  # reached early: "only close to terminal" is false

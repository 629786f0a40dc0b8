"""The prey's evasion, `[prey] evasion` (stoop's own rule, docs/model.md §7).

What is checked: the paper's prey is untouched (evasion "none", and any tactic that never
detects, give today's rows bit for bit in both kernels); the evasive command asks for
exactly the prey's lift limit, never more (the lift demand of Eq 17-18, from the
kernel's own trace); the oracle (tests/reference.py) flies each tactic as the kernel does;
a prey that sees the falcon sooner escapes more often; the adaptive step is fine before
detection; bad values are refused naming the key; the config hash, `stoop info` and
`stoop trace` carry the evasion.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from stoop.codes import MODE_RULE_CODE
from stoop.config import FAST_STEP, scenario_from_dict
from stoop.errors import ConfigError
from stoop.kernel import REC_COLUMNS, run_batch, trace
from stoop.model import Integration, Model, PreyMotion
from stoop.paper import TABLE1
from stoop.sampling import STRATEGY_DTYPE, Ranges, draw_strategies
from tests.conftest import cli

TACTICS = ("break", "dive", "gambit")
C = {name: i for i, name in enumerate(REC_COLUMNS)}
FAST = Integration(dt=1e-4, t_max=40.0, dt_far=FAST_STEP["integration.dt_far"],
                   switch_distance=FAST_STEP["integration.switch_distance"])


def _evasive(tactic: str, motion: str = "jinking", **kw) -> PreyMotion:
    return PreyMotion(motion=motion, evasion=tactic, **kw)


# ------------------------------------------------------------------ the paper's prey untouched


@pytest.mark.parametrize("kernel", ["scalar", "lanes"])
@pytest.mark.parametrize("step", ["fixed", "adaptive"])
def test_no_detection_gives_todays_rows(kernel: str, step: str) -> None:
    """evasion = "none" (the default) and every tactic at detection_distance = 0 give the
    same rows, bit for bit: the rows of the default model, which tests/test_compat.py
    (the EQUIVALENT entry of this kernel) proves to be the rows of the kernel before the
    evasion existed. Strategies from the paper's box, 3 s of flight."""
    it = Integration(dt=1e-4, t_max=3.0) if step == "fixed" else replace(FAST, t_max=3.0)
    s = draw_strategies(Ranges(), 24, 0, 8)
    base = run_batch(Model(integration=it), s, 24, kernel=kernel)
    for tactic in TACTICS:
        m = Model(integration=it, prey_motion=_evasive(tactic, detection_distance=0.0))
        got = run_batch(m, s, 24, kernel=kernel)
        assert got.tobytes() == base.tobytes(), tactic


# --------------------------------------------------------------------- within the lift limit


def _prey_lift_limit(speed: float) -> float:
    from stoop.physics.aero import max_lift
    from stoop.species import STARLING, Atmosphere, pack_species

    return float(max_lift(pack_species(STARLING, Atmosphere()), speed, MODE_RULE_CODE))


@pytest.mark.parametrize("tactic", TACTICS)
def test_evasive_command_asks_for_the_lift_limit_and_no_more(tactic: str) -> None:
    """From the kernel's trace (every step): after onset, the lift that the recorded a*
    demands (Eq 17-18: m |a* + g e_z| normal to e_x', e_x' of the half-step velocity the
    command was formed from, v + ½ a dt of the row before) is L_max at that speed, to
    rounding (1e-9), never more; and the lift flown never exceeds L_max."""
    from stoop.species import STARLING, Atmosphere

    g, m = Atmosphere().g, STARLING.m
    model = Model(prey_motion=_evasive(tactic, detection_distance=60.0, gambit_distance=20.0),
                  integration=Integration(dt=1e-4, t_max=3.0))
    _, rec, ev = trace(model, 2.8, 40.0, 30.0, 0.3, seed=5, every=1, events=True)
    assert math.isfinite(ev["t_evade"])
    rows = np.flatnonzero(rec[:-1, C["t"]] >= ev["t_evade"] + 1e-4)  # a* of an evasive step
    assert len(rows) > 100
    v = rec[rows - 1][:, [C[f"prey_v{k}"] for k in "xyz"]]
    a = rec[rows - 1][:, [C[f"prey_a{k}"] for k in "xyz"]]
    vh = v + 0.5 * 1e-4 * a
    ex = vh / np.linalg.norm(vh, axis=1)[:, None]
    acmd = rec[rows][:, [C[f"prey_acmd_{k}"] for k in "xyz"]] + np.array([0.0, 0.0, g])
    normal = acmd - np.sum(acmd * ex, axis=1)[:, None] * ex
    demand = m * np.linalg.norm(normal, axis=1)
    limit = np.array([_prey_lift_limit(float(s)) for s in np.linalg.norm(vh, axis=1)])
    assert np.all(limit > m * g)  # so the whole limit can be asked for
    np.testing.assert_allclose(demand, limit, rtol=1e-9)
    # the direction of each tactic, against the line of sight r the command was formed from
    r = (rec[rows][:, [C[f"falcon_{k}"] for k in "xyz"]]
         - rec[rows][:, [C[f"prey_{k}"] for k in "xyz"]])
    u = r / np.linalg.norm(r, axis=1)[:, None]
    a_cmd = rec[rows][:, [C[f"prey_acmd_{k}"] for k in "xyz"]]
    mag = np.linalg.norm(a_cmd, axis=1)
    np.testing.assert_allclose(np.sum(a_cmd * ex, axis=1) / mag, 0.0, atol=1e-9)
    if tactic == "break":  # perpendicular to the line of sight, one sense throughout
        np.testing.assert_allclose(np.sum(a_cmd * u, axis=1) / mag, 0.0, atol=1e-9)
        sense = np.sum(np.cross(u, ex) * a_cmd, axis=1)
        assert np.all(sense > 0) or np.all(sense < 0)
    elif tactic == "dive":  # down and away: along -(u + e_z), less its e_x' part
        assert np.all(np.sum(a_cmd * (-u - np.array([0.0, 0.0, 1.0])), axis=1) > 0)
        assert np.mean(a_cmd[:, 2] < 0) > 0.5  # down, until the prey dives too steeply
    else:  # towards the falcon's flight path
        vf = rec[rows - 1][:, [C[f"falcon_v{k}"] for k in "xyz"]] + 0.5e-4 * rec[rows - 1][
            :, [C[f"falcon_a{k}"] for k in "xyz"]]
        ef = vf / np.linalg.norm(vf, axis=1)[:, None]
        to_path = r - np.sum(r * ef, axis=1)[:, None] * ef
        assert np.all(np.sum(a_cmd * to_path, axis=1) > 0)
    lift = rec[rows][:, C["prey_lift"]]
    speed_now = np.linalg.norm(rec[rows][:, [C[f"prey_v{k}"] for k in "xyz"]], axis=1)
    assert np.all(lift <= np.array([_prey_lift_limit(float(s)) for s in speed_now]) * (1 + 1e-3))


def test_at_lift_limit_never_exceeds_it_on_random_states() -> None:
    """The stage itself, on random headings and directions (dive-like, climb-like, level),
    and with a lift limit below the weight: the demand is min(L_max, ...) never above."""
    from stoop.physics.evasion import at_lift_limit
    from stoop.physics.vec import reject
    from stoop.species import STARLING, Atmosphere, pack_species

    pp = pack_species(STARLING, Atmosphere())
    g, m = Atmosphere().g, STARLING.m
    rng = np.random.default_rng(3)
    for speed in (3.0, 11.0, 25.0):  # 3 m/s: L_max < m g, the prey cannot even glide level
        lim = _prey_lift_limit(speed)
        for _ in range(200):
            ex = rng.normal(size=3)
            ex /= np.linalg.norm(ex)
            d = np.array(reject(tuple(rng.normal(size=3)), tuple(ex)))
            d /= np.linalg.norm(d)
            a = np.array(at_lift_limit(pp, MODE_RULE_CODE, speed, tuple(ex), tuple(d)))
            w = a + np.array([0.0, 0.0, g])
            demand = m * np.linalg.norm(w - np.dot(w, ex) * ex)
            assert np.dot(a, d) >= 0.0  # along d, never against it
            if lim > m * g:
                assert demand == pytest.approx(lim, rel=1e-12)
            else:
                assert demand <= max(lim, m * g * math.sqrt(1 - ex[2] ** 2)) * (1 + 1e-12)


# ------------------------------------------------------------------------------ the oracle


@pytest.mark.parametrize("motion", ["straight", "smooth", "jinking"])
@pytest.mark.parametrize("tactic", TACTICS)
def test_oracle_agrees_for_each_tactic(tactic: str, motion: str) -> None:
    """2000 steps (0.2 s) from 36 m: detection at once, onset after 10 ms (the gambit's
    distance 40 m is already reached), then 0.19 s of evasion, column by column (1e-9 of
    each column's scale, tests/test_reference.py)."""
    from tests.test_reference import Case, assert_match, model_for

    pm = _evasive(tactic, motion, detection_distance=50.0, evasion_delay=0.01,
                  gambit_distance=40.0)
    ref = assert_match(model_for(motion, prey_motion=pm), Case())
    assert ref.outcome == "timeout"


def test_oracle_agrees_on_a_gambit_that_waits_for_its_distance() -> None:
    """The gambit's onset by distance, not by delay (0 here): within 35.9 m, from a start
    36.06 m apart, tens of steps after detection at the first step."""
    from tests.test_reference import Case, assert_match, model_for

    pm = _evasive("gambit", detection_distance=50.0, evasion_delay=0.0, gambit_distance=35.9)
    model = model_for("jinking", prey_motion=pm)
    case = Case(N=3.0, altitude=30.0, distance=20.0)
    _, _, ev = trace(model, case.N, case.altitude, case.distance, case.azimuth, seed=case.seed,
                     index=case.index, events=True)
    assert ev["t_detect"] == pytest.approx(1e-4) and ev["t_evade"] > 0.005
    assert_match(model, case)


# ------------------------------------------------------- evasion and the reaction interval


def test_reaction_interval_holds_the_forcing_not_the_evasion() -> None:
    """docs/model.md §7.1: `prey.reaction_interval` holds the forcing's a* between the
    prey's reactions (k Δ, Δ = 13.7 ms), and the evasion runs on its own clock: onset at
    t_d + evasion_delay = 30 ms (between the reactions at 27.4 and 41.1 ms, not moved to
    either), and from then on a new evasive a* every step. The oracle, which forms the
    evasive command every step, agrees column by column."""
    from tests.test_reference import Case, assert_match, model_for

    pm = _evasive("break", detection_distance=50.0, evasion_delay=0.03,
                  reaction_interval=0.0137)
    model = model_for("jinking", prey_motion=pm)
    case = Case()
    _, rec, ev = trace(model, case.N, case.altitude, case.distance, case.azimuth,
                       seed=case.seed, index=case.index, every=1, events=True)
    assert ev["t_detect"] == pytest.approx(1e-4)
    assert ev["t_evade"] == pytest.approx(0.0301, abs=1e-9)  # the first step end ≥ 30 ms
    t = rec[:, C["t"]]
    acmd = rec[:, [C[f"prey_acmd_{k}"] for k in "xyz"]]
    held = (t > 0.0138) & (t < 0.0273)  # between two reactions, before onset: one a*
    assert held.sum() > 100 and np.all(acmd[held] == acmd[held][0])
    after = np.flatnonzero(t >= ev["t_evade"] - 1e-9)[:-1]  # the last row: the end record
    assert len(after) > 1000
    assert np.all(np.any(acmd[after[1:]] != acmd[after[:-1]], axis=1))  # new every step
    assert_match(model, case)


@pytest.mark.parametrize("kernel", ["scalar", "lanes"])
def test_an_evading_prey_is_not_held_by_the_reaction_interval(kernel: str) -> None:
    """A prey that evades from its first step (every start within 40 m of the falcon,
    detection at 50 m, no delay) never flies its forcing after t = 0, so its rows must not
    depend on `prey.reaction_interval`: with Δ = 70 ms they are those without it (to
    1e-12: the scalar kernel compiles a reaction interval into code of its own, whose
    roundings may differ). Were the evasive command held for Δ, the prey would fly one
    break direction for 70 ms and the rows would differ at the metre scale."""
    s = draw_strategies(Ranges(altitude=(10.0, 25.0), distance=(5.0, 25.0)), 31, 0, 8)
    it = Integration(dt=1e-4, t_max=1.5)
    pm = _evasive("break", detection_distance=50.0, evasion_delay=0.0)
    base = run_batch(Model(integration=it, prey_motion=pm), s, 31, kernel=kernel)
    held = run_batch(Model(integration=it, prey_motion=replace(pm, reaction_interval=0.07)),
                     s, 31, kernel=kernel)
    assert np.array_equal(base["outcome"], held["outcome"])
    assert np.array_equal(base["n_steps"], held["n_steps"])
    for k in ("t_end", "min_distance", "falcon_speed_at_min", "prey_speed_at_min"):
        np.testing.assert_allclose(held[k], base[k], rtol=1e-12, err_msg=k)


def test_info_text_names_the_evasions_own_clock() -> None:
    """`stoop info`'s evasion line says which clock each command keeps (§7.1)."""
    from stoop.model import evasion_of

    both = scenario_from_dict({"name": "a", "n": 10, "prey": {
        "evasion": "break", "reaction_interval": 0.07}}).resolved()
    assert ("the forcing reacts every 0.07 s until then, the evasive command every step"
            in evasion_of(both))
    alone = scenario_from_dict({"name": "a", "n": 10, "prey": {"evasion": "break"}})
    assert "reacts every" not in evasion_of(alone.resolved())


# ------------------------------------------------------------------ earlier detection helps


def _escapes(detect: float, n: int, tactic: str = "dive") -> tuple[int, int]:
    """Engagements not caught, of n, at the paper's jinking optimum (Table 1), fast path."""
    t1 = TABLE1["jinking"]
    s = np.zeros(n, STRATEGY_DTYPE)
    s["index"] = np.arange(n)
    s["N"], s["altitude"], s["distance"] = float(t1["N"]), float(t1["altitude"]), float(
        t1["distance"])
    s["azimuth"] = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    model = Model(integration=FAST, prey_motion=_evasive(tactic, detection_distance=detect))
    rows = run_batch(model, s, 2024, kernel="lanes")
    return int(np.sum(rows["outcome"] != 0)), n


def test_detecting_at_100_m_escapes_more_than_at_10_m() -> None:
    """N 2.8 from 1500 m / 641 m (Table 1's jinking optimum), a diving jinking prey, 400
    engagements each (fixed seed, the fast path): the escape rate at 100 m exceeds the
    rate at 10 m by a one-sided two-proportion z > 3 (p < 0.0013, a margin chance alone
    misses 1 time in 700). At 10 m the dive begins 0.076 s later, about 2 m from the
    falcon: too late to matter, so that rate is the baseline's. The dive is the tactic
    for this check because it is the one that earlier warning helps at this strategy: a
    break or a gambit begun at 100 m is caught more often than one begun at 10 m
    (docs/evasion.md: a sustained, predictable turn replaces the jinking that the
    falcon's delayed guidance cannot follow)."""
    e100, n = _escapes(100.0, 400)
    e10, _ = _escapes(10.0, 400)
    p1, p2 = e100 / n, e10 / n
    pool = (e100 + e10) / (2 * n)
    z = (p1 - p2) / math.sqrt(pool * (1 - pool) * 2 / n)
    assert z > 3.0, (p1, p2, z)


def test_the_adaptive_step_is_fine_before_detection() -> None:
    """Detection at 100 m, beyond the fast step's 50 m switch: the step went fine before the
    prey detected the falcon (contract.pack_model moves the switch out to 100.2 m), so the
    detection instant is a fine step's end."""
    from stoop.kernels.contract import C_SWITCH_D, pack_model

    model = Model(integration=FAST, prey_motion=_evasive("dive", detection_distance=100.0))
    assert pack_model(model)[2][C_SWITCH_D] == pytest.approx(100.2)
    assert pack_model(Model(integration=FAST))[2][C_SWITCH_D] == 50.0
    assert pack_model(replace(model, prey_motion=_evasive("dive", detection_distance=20.0))
                      )[2][C_SWITCH_D] == 50.0
    t1 = TABLE1["jinking"]
    _, rec, ev = trace(model, 2.8, float(t1["altitude"]), float(t1["distance"]), 0.0, seed=1,
                       every=1, events=True)
    k = int(np.searchsorted(rec[:, C["t"]], ev["t_detect"]))
    steps = np.diff(rec[k - 5 : k + 1, C["t"]])
    np.testing.assert_allclose(steps, 1e-4, rtol=1e-6)
    f = rec[k, [C[f"falcon_{c}"] for c in "xyz"]] - rec[k, [C[f"prey_{c}"] for c in "xyz"]]
    assert 99.0 < np.linalg.norm(f) < 100.0


# ------------------------------------------------------------------ configs, hash, commands


@pytest.mark.parametrize("key, value", [
    ("evasion", "jump"), ("evasion", 1), ("detection_distance", -1.0),
    ("detection_distance", "far"), ("evasion_delay", -0.01), ("gambit_distance", 0.0),
    ("gambit_distance", math.inf),
])
def test_bad_values_exit_2_naming_the_key(tmp_path, key: str, value) -> None:
    raw = {"name": "bad", "n": 10, "prey": {"evasion": "break", key: value}}
    with pytest.raises(ConfigError, match=f"prey.{key}"):
        scenario_from_dict(raw)
    text = json.dumps(value) if not isinstance(value, float) or math.isfinite(value) else "inf"
    if key == "evasion" or not isinstance(value, str):
        path = tmp_path / "bad.toml"
        lines = ["name = 'bad'", "n = 10", "[prey]"]
        lines += [f"{key} = {text}"] if key == "evasion" else ["evasion = 'break'",
                                                               f"{key} = {text}"]
        path.write_text("\n".join(lines) + "\n")
        r = cli("sweep", str(path), "--dry-run", "--out", str(tmp_path / "out"))
        assert r.returncode == 2, r.stderr
        assert f"prey.{key}" in r.stderr


def test_evasion_needs_a_prey_and_its_choices_are_the_codes() -> None:
    from stoop import codes, model

    with pytest.raises(ConfigError, match="prey.evasion"):
        Model(target="stationary", prey_motion=_evasive("break"))
    assert tuple(codes.EVASION_CODES) == model.EVASIONS == ("none", *TACTICS)


def test_config_hash_only_when_set() -> None:
    base = scenario_from_dict({"name": "a", "n": 10})
    same = scenario_from_dict({"name": "a", "n": 10, "prey": {
        "evasion": "none", "detection_distance": 50.0, "evasion_delay": 0.076,
        "gambit_distance": 10.0}})
    assert "evasion" not in base.resolved()["prey"]
    assert same.config_hash() == base.config_hash()
    ev = scenario_from_dict({"name": "a", "n": 10, "prey": {"evasion": "gambit"}})
    assert ev.resolved()["prey"]["evasion"] == "gambit"
    assert "detection_distance" not in ev.resolved()["prey"]  # its default: not named
    assert ev.config_hash() != base.config_hash()
    far = scenario_from_dict({"name": "a", "n": 10, "prey": {"evasion": "gambit",
                                                              "detection_distance": 100}})
    assert far.resolved()["prey"]["detection_distance"] == 100.0
    assert far.config_hash() != ev.config_hash()
    # the resolved [prey] reads back as the same prey (provenance names it fully)
    again = scenario_from_dict({"name": "a", "n": 10, "prey": far.resolved()["prey"]})
    assert again.model.prey_motion == far.model.prey_motion


def test_info_names_the_evasion(tmp_path) -> None:
    cfg = tmp_path / "ev.toml"
    cfg.write_text("name = 'ev'\nn = 16\nchunk = 8\n[prey]\nevasion = 'dive'\n"
                   "detection_distance = 30\n[integration]\nt_max = 0.5\n")
    r = cli("sweep", str(cfg), "--out", str(tmp_path / "out"), "--quiet")
    assert r.returncode == 0, r.stderr
    r = cli("info", str(tmp_path / "out"), "--quick")
    assert r.returncode == 0, r.stderr
    out = " ".join(r.stdout.split())
    assert "dive: detects the falcon within 30 m, evades 0.076 s later" in out
    from stoop.store import open_results

    (sd,) = open_results(tmp_path / "out").scenarios
    (prov, *_) = sd.provenance()
    assert prov["config"]["prey"]["evasion"] == "dive"  # every chunk's provenance carries it


def test_trace_reports_and_plots_the_detection(tmp_path) -> None:
    cfg = tmp_path / "ev.toml"
    cfg.write_text("[prey]\nevasion = 'break'\ndetection_distance = 40\n"
                   "[integration]\nt_max = 2.0\n")
    png = tmp_path / "t.png"
    r = cli("trace", "--config", str(cfg), "--altitude", "60", "--distance", "20", "--json",
            "--plot", str(png))
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["evasion"] == "break" and 0.0 < doc["t_detect"] < doc["t_evade"]
    assert doc["t_evade"] == pytest.approx(doc["t_detect"] + 0.076, abs=1e-6)
    assert png.stat().st_size > 10_000
    r = cli("trace", "--altitude", "60", "--distance", "20", "--json")  # the paper's prey
    assert "t_detect" not in json.loads(r.stdout)

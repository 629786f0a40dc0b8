"""stoop.model: checks name the key and the value; variant choices are the kernel's codes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop import codes, model
from stoop.errors import ConfigError
from stoop.kernels.contract import (
    C_DELAY,
    C_LAW,
    C_MODE_RULE,
    C_MOTION,
    C_NOISE,
    C_NSTEPS,
    C_RULE,
    C_SWITCH_RATE,
    pack_model,
)
from stoop.model import (
    Flight,
    Guidance,
    Integration,
    Model,
    PreyMotion,
    Start,
    Termination,
    readings_of,
)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Guidance(law="lqr"), r"guidance\.law = 'lqr': one of ppn, tpn"),
        (lambda: Guidance(tau=-1.0), r"guidance\.tau = -1\.0: must be a finite number > 0"),
        (lambda: Guidance(xi=2.0), r"guidance\.xi = 2\.0: an angular error in rad"),
        (lambda: Guidance(vision_noise="x"), r"guidance\.vision_noise = 'x'"),
        (lambda: Flight(mode_rule="x"), r"flight\.mode_rule = 'x': one of code, paper_text"),
        (lambda: PreyMotion(motion="loop"), r"prey\.motion = 'loop'"),
        (lambda: PreyMotion(c5=1.5), r"prey\.c5 = 1\.5: a per-step probability"),
        (lambda: Integration(dt=1.0, t_max=0.5), r"integration\.dt = 1\.0: must be <= t_max"),
        (lambda: Termination(near_miss_radius=0.1), r"termination\.near_miss_radius = 0\.1"),
        (lambda: Start(heading_error=4.0), r"start\.heading_error = 4\.0"),
        (lambda: Model(target="stationary", target_velocity=(1.0, 0.0, 0.0)),
         r"model\.target_velocity"),
    ],
)
def test_bad_values_name_key_value_and_allowed(make, match) -> None:
    with pytest.raises(ConfigError, match=match):
        make()


def test_tau_zero_only_for_continuous_delay() -> None:
    Guidance(tau=0.0, delay="continuous")
    with pytest.raises(ConfigError, match="guidance.tau"):
        Guidance(tau=0.0)


def test_choices_are_the_codes() -> None:
    assert tuple(codes.MOTION_CODES) == model.PREY_MOTIONS
    assert tuple(codes.LAW_CODES) == model.GUIDANCE_LAWS
    assert tuple(codes.NOISE_CODES) == model.VISION_NOISES
    assert tuple(codes.MODE_RULE_CODES) == model.MODE_RULES
    assert tuple(codes.NEAR_MISS_CODES) == model.NEAR_MISS_RULES
    for table in codes.VARIANTS.values():  # codes are 0..k-1, one per name
        assert sorted(table.values()) == list(range(len(table)))


def test_pack_model_uses_the_codes() -> None:
    m = Model(prey_motion=PreyMotion(motion="smooth"),
              guidance=Guidance(law="tpn", delay="continuous", vision_noise="own_velocity"),
              flight=Flight(mode_rule="paper_text"), termination=Termination(rule="original"),
              integration=Integration(dt=1e-3, t_max=2.0))
    _, _, cfg = pack_model(m)
    assert cfg[C_MOTION] == codes.MOTION_SMOOTH and cfg[C_LAW] == codes.LAW_TPN
    assert cfg[C_DELAY] == codes.DELAY_CONTINUOUS and cfg[C_NOISE] == codes.NOISE_OWN_VELOCITY
    assert cfg[C_MODE_RULE] == codes.MODE_RULE_PAPER_TEXT
    assert cfg[C_RULE] == codes.NEAR_MISS_ORIGINAL and cfg[C_NSTEPS] == 2000
    # c5 = 0.008 per 1e-4 s as a Poisson rate: 1 - exp(-rate 1e-4) = c5
    assert -math.expm1(-cfg[C_SWITCH_RATE] * 1e-4) == pytest.approx(0.008, rel=1e-12)


def test_effective_wing_area() -> None:
    f, p = Model(flight=Flight(wing_area="effective")).flown_species()
    assert f.S_w == pytest.approx(89.7e-3 * 2 * 0.284 / 0.873, rel=1e-12)
    assert p.S_w == pytest.approx(24.14e-3 * 2 * 0.185 / 0.39, rel=1e-12)
    assert Model().flown_species()[0].S_w == 89.7e-3


def test_readings_of_marks_missing_keys() -> None:
    r = readings_of({"flight": {"mode_rule": "code"}, "guidance": {}})
    assert r["flight.mode_rule"] == "code"
    assert r["guidance.vision_noise"] == "per_sample (before the key existed)"


def test_to_dict_round_trips_the_fields() -> None:
    d = Model().to_dict()
    assert d["guidance"]["tau"] == 0.05 and d["prey_motion"]["motion"] == "jinking"
    assert np.isinf(d["falcon"]["load_factor_cap"])

"""`stoop prey`: the prey's own flight against the paper's forcing targets (Sec C.2-C.3).

Limit checks, not tuning: the paper optimised c1..c9 for a mean load factor of 3.4 and a
prey that stays near its start altitude. Under the baseline mode rule (docs/model.md §4.4)
a manoeuvring starling keeps its speed and pulls 2.5-5 g; under "paper_text" it glides at
maximum lift, bleeds speed and sits near stall (the collapse the readings issue measured).
"""

from __future__ import annotations

import dataclasses

import pytest

from stoop.model import Flight, Model
from stoop.preystats import prey_statistics

FLIGHTS = 4


@pytest.mark.parametrize("motion", ["smooth", "jinking"])
def test_baseline_prey_manoeuvres_at_speed(motion: str) -> None:
    s = prey_statistics(Model(), motion, FLIGHTS)
    assert 2.5 <= s.load_factor <= 5.0, s
    assert s.below_stall < 0.05, s
    assert s.mean_speed > 2 * s.stall_speed, s


@pytest.mark.parametrize("motion", ["smooth", "jinking"])
def test_paper_text_rule_collapses_the_prey(motion: str) -> None:
    m = dataclasses.replace(Model(), flight=Flight(mode_rule="paper_text"))
    s = prey_statistics(m, motion, FLIGHTS)
    assert s.load_factor < 2.0, s
    assert s.below_stall > 0.2, s


def test_roll_acceleration_orders_jinking_above_smooth() -> None:
    """Paper: 2012 (jinking) vs 27 rad/s² (smooth), from ω differenced over 25 ms; per step
    bang-bang applies ≈ ω̇_max for both (≈ 4900 rad/s² at 20 m/s)."""
    smooth = prey_statistics(Model(), "smooth", FLIGHTS)
    jink = prey_statistics(Model(), "jinking", FLIGHTS)
    assert jink.roll_acc_window > 20 * smooth.roll_acc_window
    assert 10 < smooth.roll_acc_window < 200 and 500 < jink.roll_acc_window < 5000
    assert smooth.roll_acc_step == pytest.approx(jink.roll_acc_step, rel=0.2)


def test_prey_cli_json_and_bad_flag() -> None:
    import json

    from tests.conftest import cli

    r = cli("prey", "--prey", "smooth", "--seeds", "1", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["readings"]["flight.mode_rule"] == "code"
    assert doc["motions"]["smooth"]["load_factor"]["paper"] == 3.4
    bad = cli("prey", "--seeds", "0")
    assert bad.returncode == 2 and "--seeds" in bad.stderr

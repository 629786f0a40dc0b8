"""The range-adaptive step ([integration] dt_far, switch_distance; docs/model.md §2).

A coarse step while the birds are far apart, the baseline dt from the first step closer
than switch_distance on. These tests check the plumbing: the fixed step is untouched,
the switch happens once and where it should, guidance samples stay at k τ, bad settings
are refused. Whether the catch surface is unchanged is a statistical question answered by
scripts/adaptive_validation.py, not here; the small paired test below only catches a
gross error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stoop.config import scenario_from_dict
from stoop.errors import ConfigError
from stoop.kernel import REC_COLUMNS, run_batch, trace
from stoop.model import Guidance, Integration, Model, PreyMotion
from stoop.sampling import Ranges, draw_strategies
from stoop.stats import paired_difference

COL = {c: i for i, c in enumerate(REC_COLUMNS)}


def _distance(rec: np.ndarray) -> np.ndarray:
    f = rec[:, [COL["falcon_x"], COL["falcon_y"], COL["falcon_z"]]]
    p = rec[:, [COL["prey_x"], COL["prey_y"], COL["prey_z"]]]
    return np.linalg.norm(f - p, axis=1)


@pytest.mark.parametrize("motion", ["straight", "smooth", "jinking"])
def test_dt_far_equal_to_dt_is_the_fixed_step_bit_for_bit(motion: str) -> None:
    s = draw_strategies(Ranges(), 4, 0, 12)
    fixed = Model(prey_motion=PreyMotion(motion=motion), integration=Integration(t_max=3.0))
    same = dataclasses.replace(fixed, integration=Integration(t_max=3.0, dt_far=1e-4))
    assert run_batch(fixed, s, 9).tobytes() == run_batch(same, s, 9).tobytes()


def test_switch_happens_once_at_the_first_step_closer_than_the_switch_distance() -> None:
    model = Model(integration=Integration(t_max=12.0, dt_far=1e-3, switch_distance=60.0))
    _, rec = trace(model, 3.0, 150.0, 100.0, 0.3, seed=3, every=1)
    t = rec[:-1, 0]
    steps = np.round(np.diff(t), 12)
    assert set(np.unique(steps)) == {1e-3, 1e-4}
    k = int(np.argmax(steps == 1e-4))  # rows before k were advanced by dt_far
    assert np.all(steps[:k] == 1e-3) and np.all(steps[k:] == 1e-4)  # one switch, for good
    d = _distance(rec[:-1])
    assert d[k] < 60.0 and np.all(d[:k] >= 60.0)  # the first row closer than the distance
    assert t[k] == pytest.approx(round(t[k] / 1e-3) * 1e-3, abs=1e-12)  # on the coarse grid


def test_guidance_samples_stay_at_multiples_of_tau() -> None:
    tau = 0.05
    model = Model(
        guidance=Guidance(tau=tau),
        integration=Integration(t_max=12.0, dt_far=2.5e-3, switch_distance=60.0),
    )
    _, rec = trace(model, 3.0, 150.0, 100.0, 0.3, seed=3, every=1)
    a = rec[:-1, [COL["falcon_acmd_x"], COL["falcon_acmd_y"], COL["falcon_acmd_z"]]]
    changed = np.flatnonzero(np.any(a[1:] != a[:-1], axis=1)) + 1
    assert changed.size > 50
    times = rec[changed - 1, 0] + np.diff(rec[:-1, 0])[changed - 1]  # end of the sensing step
    k = times / tau
    assert np.all(np.abs(k - np.round(k)) < 1e-6), times[np.abs(k - np.round(k)) >= 1e-6][:5]
    steps = np.round(np.diff(rec[:-1, 0]), 12)
    assert {2.5e-3, 1e-4} <= set(np.unique(steps))  # the check ran across both step sizes


@pytest.mark.parametrize(
    ("section", "value", "message"),
    [
        ({"integration": {"dt_far": 3e-3}}, 3e-3, "divides guidance.tau"),
        ({"integration": {"dt_far": 1e-3}, "guidance": {"tau": 0.0125}}, 1e-3, "divides"),
        ({"integration": {"dt_far": 5e-5}}, 5e-5, "in [dt"),
        ({"integration": {"dt_far": 1e-3}, "prey": {"c5": 1.0}}, 1e-3, "c5 = 1"),
        ({"integration": {"dt_far": 1e-3, "switch_distance": -5.0}}, -5.0, "> 0"),
    ],
)
def test_bad_adaptive_settings_are_refused(section: dict, value: float, message: str) -> None:
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(section)
    assert exc.value.value == value
    assert message in exc.value.allowed
    assert exc.value.key.startswith("integration.")


def test_fixed_step_configs_keep_their_hash_and_adaptive_ones_record_the_keys() -> None:
    fixed = scenario_from_dict({})
    assert "dt_far" not in fixed.resolved()["integration"]
    fast = scenario_from_dict({"integration": {"dt_far": 1e-3, "switch_distance": 100.0}})
    assert fast.resolved()["integration"]["dt_far"] == 1e-3
    assert fast.config_hash() != fixed.config_hash()


def test_adaptive_catch_rate_is_close_to_the_fixed_step_on_straight_prey() -> None:
    """Plumbing, not validation: 300 paired low stoops, |Δ catch rate| within 0.08 and
    inside the 99.9 % McNemar interval; the adaptive run takes ≥ 3× fewer steps."""
    ranges = Ranges(altitude=(0.0, 300.0), distance=(0.0, 300.0))
    s = draw_strategies(ranges, 11, 0, 300)
    base = Model(prey_motion=PreyMotion(motion="straight"), integration=Integration(t_max=15.0))
    fast = dataclasses.replace(
        base, integration=Integration(t_max=15.0, dt_far=1e-3, switch_distance=50.0)
    )
    a, b = run_batch(fast, s, 5), run_batch(base, s, 5)
    d, lo, hi = paired_difference(a["outcome"] == 0, b["outcome"] == 0, z=3.29)
    assert abs(d) < 0.08 and lo <= 0.0 <= hi, (d, lo, hi)
    assert b["n_steps"].sum() > 3 * a["n_steps"].sum()

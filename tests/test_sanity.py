"""Physical sanity of whole engagements, against the paper's statements.

Measured values (this machine, seeds 0-29, 40 s prey flights) are in README
"Validation"; the thresholds below are the paper's claims where we meet them.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from stoop import sanity


@cache
def _excursion(motion: str) -> dict[str, np.ndarray]:
    """The 30 forty-second prey flights that both altitude tests of a motion read, run once
    (measured 12-13 s per motion and call on 2 vCPUs at load 3-5)."""
    return sanity.altitude_excursion(motion, range(30))


def test_stoop_from_1500_m_exceeds_100_m_s() -> None:
    """Paper Table 1 / Fig 4: a stoop from 1500 m intercepts at high speed.

    Over 16 azimuths the falcon's top speed averages above 100 m/s (83 % of its 120.1 m/s
    terminal speed) and never reaches the terminal speed. Single azimuths range 98-108 m/s
    under the docs/model.md baseline, where the prey flies at ~22 m/s and some geometries
    meet it later in the pull-out.
    """
    top = sanity.stoop_top_speed(16)
    assert top.mean() > 100.0, top
    assert np.all(top < 120.1), top


@pytest.mark.xfail(strict=True, reason="gap vs paper (README Validation): mean speed at the "
                   "minimum distance 103 m/s over 16 azimuths, paper Table 1 > 105")
def test_intercept_speed_at_jinking_optimum_paper_claim() -> None:
    """Paper Table 1: intercept speed > 105 m/s at the jinking optimum (2.8, 1500 m, 641 m)."""
    assert sanity.intercept_speed(16).mean() > 105.0


def test_straight_prey_levels_off() -> None:
    """Paper Sec C.1: straight prey turn to within ±2.5° of horizontal 'within 1 or 2 s'.

    The median flight does so by 2 s; from extreme starts (nearly vertical) it takes
    up to ~5 s, so every flight must be level by then.
    """
    assert np.median(sanity.straight_elevation(range(30), 2.0)) <= 2.5
    assert np.all(sanity.straight_elevation(range(30), 5.0) <= 2.5 + 1e-6)


@pytest.mark.parametrize("motion", ["smooth", "jinking"])
def test_prey_mostly_near_start_altitude(motion: str) -> None:
    """The altitude term keeps manoeuvring prey near z0 for most of a 40 s flight."""
    f = _excursion(motion)["fraction_within_20m"]
    assert f.mean() >= 0.75, f.mean()


@pytest.mark.xfail(strict=True, reason="gap vs paper (README Validation): 40 s flights, seeds "
                   "0-29, max |z - z0| exceeds 20 m in 4 smooth flights (up to 34 m) and in 22 "
                   "jinking flights (up to 60 m; 94 % of the time within)")
@pytest.mark.parametrize("motion", ["smooth", "jinking"])
def test_prey_always_within_20_m_paper_claim(motion: str) -> None:
    """Paper Sec C: prey stay within ±20 m. Under docs/model.md §7 some do not (README)."""
    assert np.all(_excursion(motion)["max_abs_dz"] <= 20.0)


def test_jinking_rolls_far_harder_than_smooth() -> None:
    """Paper Sec C.2-C.3: mean roll acceleration 2012 (jinking) vs 27 rad/s² (smooth)."""
    smooth = sanity.mean_roll_acceleration("smooth", range(6))
    jink = sanity.mean_roll_acceleration("jinking", range(6))
    assert jink > 20 * smooth, (jink, smooth)
    assert 5.0 < smooth < 200.0 and 500.0 < jink < 5000.0  # the paper's orders of magnitude

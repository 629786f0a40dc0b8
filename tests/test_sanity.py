"""Physical sanity of whole engagements, against the paper's statements.

Measured values (this machine, seeds 0-29, 40 s prey flights) are in README
"Validation"; the thresholds below are the paper's claims where we meet them.
"""

from __future__ import annotations

import numpy as np
import pytest

from stoop import sanity


def test_stoop_from_1500_m_exceeds_100_m_s() -> None:
    """Paper Table 1 / Fig 4: intercept speed > 100 m/s for stoops from 1500 m."""
    assert np.all(sanity.stoop_top_speed() > 100.0)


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
    f = sanity.altitude_excursion(motion, range(30))["fraction_within_20m"]
    assert f.mean() >= 0.75, f.mean()


@pytest.mark.xfail(strict=True, reason="gap vs paper: MODEL §7 prey stall and leave ±20 m")
@pytest.mark.parametrize("motion", ["smooth", "jinking"])
def test_prey_always_within_20_m_paper_claim(motion: str) -> None:
    """Paper Sec C: prey stay within ±20 m. Under MODEL §7 they often do not (README)."""
    assert np.all(sanity.altitude_excursion(motion, range(30))["max_abs_dz"] <= 20.0)


def test_jinking_rolls_far_harder_than_smooth() -> None:
    """Paper Sec C.2-C.3: mean roll acceleration 2012 (jinking) vs 27 rad/s² (smooth)."""
    smooth = sanity.mean_roll_acceleration("smooth", range(6))
    jink = sanity.mean_roll_acceleration("jinking", range(6))
    assert jink > 20 * smooth, (jink, smooth)
    assert 5.0 < smooth < 200.0 and 500.0 < jink < 5000.0  # the paper's orders of magnitude

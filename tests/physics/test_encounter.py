"""stoop.physics.encounter (MODEL §8): closest approach, near-miss rules, start states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop import rng
from stoop.codes import NEAR_MISS_CONE, NEAR_MISS_ORIGINAL
from stoop.physics.encounter import closest_approach, falcon_start, near_miss, prey_start


def test_closest_approach_closed_form() -> None:
    # the segment from (-1, 2, 0) to (1, 2, 0) passes 2 from the origin at s = 1/2
    d, s = closest_approach((-1.0, 2.0, 0.0), (1.0, 2.0, 0.0))
    assert d == pytest.approx(2.0) and s == pytest.approx(0.5)
    d, s = closest_approach((3.0, 0.0, 0.0), (5.0, 0.0, 0.0))  # receding: the start
    assert d == 3.0 and s == 0.0
    assert closest_approach((1.0, 1.0, 1.0), (1.0, 1.0, 1.0)) == (math.sqrt(3.0), 0.0)


def test_near_miss_rules() -> None:
    ex = (1.0, 0.0, 0.0)
    cos45 = math.cos(math.radians(45.0))
    behind = (6.0, 0.5, 0.0)  # r_f - r_p along +e_x': the prey is behind the falcon
    assert near_miss(NEAR_MISS_CONE, behind, ex, 5.0, cos45, 10.0)
    assert not near_miss(NEAR_MISS_CONE, (6.0, 6.5, 0.0), ex, 5.0, cos45, 10.0)  # outside cone
    assert not near_miss(NEAR_MISS_CONE, (4.0, 0.0, 0.0), ex, 5.0, cos45, 10.0)  # too close
    assert near_miss(NEAR_MISS_ORIGINAL, (0.1, 0.0, 0.0), ex, 5.0, cos45, 10.0)  # plane passed
    assert near_miss(NEAR_MISS_ORIGINAL, (-11.0, 0.0, 0.0), ex, 5.0, cos45, 10.0)  # too far
    assert not near_miss(NEAR_MISS_ORIGINAL, (-9.0, 0.0, 0.0), ex, 5.0, cos45, 10.0)


@pytest.mark.parametrize("h, d, psi", [(1500.0, 641.0, 0.3), (0.0, 100.0, 2.0), (300.0, 0.0, 1.0)])
def test_falcon_starts_pointing_at_the_prey(h, d, psi) -> None:
    x, v, ez = falcon_start(h, d, psi, 16.0, 0.0)
    x, v, ez = map(np.asarray, (x, v, ez))
    assert np.linalg.norm(v) == pytest.approx(16.0)
    np.testing.assert_allclose(v / 16.0, -x / np.linalg.norm(x), atol=1e-12)
    assert abs(ez @ v) < 1e-12 and np.linalg.norm(ez) == pytest.approx(1.0)


def test_prey_start_unit_frame() -> None:
    st = np.uint64(rng.stream_key(3, 1, rng.STREAM_PREY_INIT))
    for _ in range(50):
        v, ez, st = prey_start(st, 11.0)
        assert np.linalg.norm(v) == pytest.approx(11.0)
        assert abs(np.dot(v, ez)) < 1e-12 and np.linalg.norm(ez) == pytest.approx(1.0)

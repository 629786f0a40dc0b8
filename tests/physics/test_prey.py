"""stoop.physics.prey (Eq 13-16): the jinking update, its guard, and the forcing state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop import rng
from stoop.physics import prey


def test_mix_direction_is_unit_and_guarded() -> None:
    q = (1.0, 0.0, 0.0)
    m = prey.mix_direction(q, (0.0, 1.0, 0.0), 0.1)
    assert np.linalg.norm(m) == pytest.approx(1.0) and m[1] > m[0] > 0
    assert prey.mix_direction(q, (-1.0, 0.0, 0.0), 0.5) == q  # c8 q + (1-c8) Q = 0: keep q


def test_jink_step_every_step_for_c5_one() -> None:
    st = np.uint64(rng.stream_key(1, 0, rng.STREAM_PREY_FORCING))
    q = (1.0, 0.0, 0.0)
    q1, st1, t1 = prey.jink_step(q, st, 1e-4, 0.0, math.inf, 0.1, 20.0)
    big_q, st_ref = prey.random_direction(st, 20.0)
    assert st1 == st_ref and t1 == 0.0
    assert q1 == pytest.approx(prey.mix_direction(q, big_q, 0.1))


def test_jink_step_waits_for_the_next_switch() -> None:
    st = np.uint64(rng.stream_key(1, 0, rng.STREAM_PREY_FORCING))
    q = (0.0, 1.0, 0.0)
    assert prey.jink_step(q, st, 0.5, 0.7, 80.0, 0.1, 20.0) == (q, st, 0.7)
    q2, st2, t2 = prey.jink_step(q, st, 0.8, 0.7, 80.0, 0.1, 20.0)
    assert t2 > 0.8 and st2 != st and q2 != q


def test_switch_start() -> None:
    st = np.uint64(rng.stream_key(2, 0, rng.STREAM_PREY_FORCING))
    t, st2 = prey.switch_start(st, 80.0)
    assert t > 0.0 and st2 != st
    assert prey.switch_start(st, math.inf) == (0.0, st)  # c5 = 1
    assert prey.switch_start(st, 0.0) == (math.inf, st)  # c5 = 0: never


def test_forcing_start_draws_heading_side_and_q() -> None:
    st = np.uint64(rng.stream_key(2, 0, rng.STREAM_PREY_INIT))
    d, side, q, _ = prey.forcing_start(st, 20.0)
    assert side in (-1.0, 1.0)
    assert abs(math.degrees(math.asin(d[2]))) <= 2.5 + 1e-9
    assert abs(math.degrees(math.asin(q[2]))) <= 20.0 + 1e-9
    assert np.linalg.norm(d) == pytest.approx(1.0) and np.linalg.norm(q) == pytest.approx(1.0)

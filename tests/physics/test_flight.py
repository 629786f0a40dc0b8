"""stoop.physics.flight: weight support, frames, the one per-bird step (Eq 4-8, 17-36)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stoop import rng
from stoop.physics import flight, libm
from stoop.species import FALCON, STARLING, pack_species

LIBM = (libm.atan2, libm.cbrt, libm.sincos)

FP = pack_species(FALCON)


def test_level_flight_lift_demand_is_the_weight_upwards() -> None:
    L, u = flight.lift_demand(FP, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert pytest.approx(0.528 * 9.81) == L and u == pytest.approx((0.0, 0.0, 1.0))
    # a turn command to the left adds m |a*| along +y
    L, u = flight.lift_demand(FP, (0.0, 9.81, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert pytest.approx(0.528 * 9.81 * math.sqrt(2)) == L and u[1] == pytest.approx(u[2])


def test_no_demand_keeps_the_frame() -> None:
    # straight down with zero command: gravity along e_x', nothing normal to it
    L, u = flight.lift_demand(FP, (0.0, 0.0, -9.81), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    assert L == 0.0 and u == (0.0, 1.0, 0.0)


def test_carry_frame_is_unit_and_normal() -> None:
    ez = flight.carry_frame((0.0, 0.3, 1.0), (0.6, 0.0, 0.8))
    assert abs(np.dot(ez, (0.6, 0.0, 0.8))) < 1e-12 and np.linalg.norm(ez) == pytest.approx(1.0)
    ez = flight.carry_frame((1.0, 0.0, 0.0), (1.0, 0.0, 0.0))  # degenerate: any normal
    assert abs(ez[0]) < 1e-12 and np.linalg.norm(ez) == pytest.approx(1.0)


def test_control_error_within_mode_limit() -> None:
    assert flight.control_error(5.0, 6.0, 0.5, 0.4, 0.0, 1.0, 1e-4) == 5.0  # χ = 0
    assert flight.control_error(5.0, 6.0, 0.5, 0.4, 1.0, 1.0, 1e-4) == 6.0  # capped
    assert flight.control_error(5.0, 6.0, 0.5, 0.4, 1.0, -1.0, 1e-4) == 0.0  # floored


@pytest.mark.parametrize("species", [FALCON, STARLING], ids=["falcon", "starling"])
def test_bird_step_kicks_and_draws_only_with_control_error(species) -> None:
    p = pack_species(species)
    vh, ex, ez = (15.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    st = np.uint64(rng.stream_key(1, 2, rng.STREAM_CONTROL))
    v, a, ez2, w, acc, L, mode, cl, st2 = flight.bird_step(
        p, (0.0, 3.0, 0.0), vh, 15.0, ex, ez, 0.0, 0, 1.0, 1e-4, 0.0, 0.25, st, *LIBM)
    assert st2 == st and cl == 0.25  # χ = 0 draws nothing, keeps c_l
    np.testing.assert_allclose(v, np.asarray(vh) + 0.5e-4 * np.asarray(a), rtol=0, atol=1e-15)
    assert acc != 0.0 and w == pytest.approx(acc * 1e-4)  # rolls towards the +y demand
    *_, cl3, st3 = flight.bird_step(
        p, (0.0, 3.0, 0.0), vh, 15.0, ex, ez, 0.0, 0, 1.0, 1e-4, 0.01, 0.25, st, *LIBM)
    assert st3 != st and cl3 != 0.25

"""Batch driver: determinism, robustness over the full ranges, degenerate starts (MODEL §8-9)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from stoop.kernel import ERROR, OUTCOMES, RESULT_DTYPE, run_batch
from stoop.model import Model, PreyMotion
from stoop.sampling import Ranges, draw_strategies, strategies_from_arrays
from tests.conftest import with_tmax

PREY = ("straight", "smooth", "jinking")


def _model(motion: str, t_max: float = 3.0) -> Model:
    return with_tmax(Model(prey_motion=PreyMotion(motion=motion)), t_max)


@pytest.mark.parametrize("motion", PREY)
def test_identical_for_threads_and_splits(motion: str) -> None:
    m = _model(motion)
    s = draw_strategies(Ranges(), 11, 0, 24)
    serial = run_batch(m, s, 11, parallel=False)
    one = run_batch(m, s, 11, threads=1)
    two = run_batch(m, s, 11, threads=2)
    parts = np.concatenate(
        [run_batch(m, s[a:b], 11, threads=2) for a, b in ((0, 5), (5, 6), (6, 24))]
    )
    reversed_ = run_batch(m, s[::-1].copy(), 11, threads=2)[::-1]
    for other in (one, two, parts, reversed_):
        assert other.tobytes() == serial.tobytes()


def test_engagement_depends_on_index_not_position() -> None:
    """Engagement 17 is the same run alone or in a batch (resume and shards rely on it)."""
    m = _model("jinking")
    s = draw_strategies(Ranges(), 5, 10, 30)
    batch = run_batch(m, s, 5)
    alone = run_batch(m, draw_strategies(Ranges(), 5, 17, 18), 5)
    assert alone.tobytes() == batch[7:8].tobytes()


def test_another_seed_differs() -> None:
    m = _model("jinking")
    s = strategies_from_arrays(np.full(8, 2.8), 300.0, 200.0, np.linspace(0, 6, 8))
    a = run_batch(m, s, 1)
    b = run_batch(m, s, 2)
    assert not np.array_equal(a["min_distance"], b["min_distance"])
    assert not np.array_equal(draw_strategies(Ranges(), 1, 0, 8)["N"],
                              draw_strategies(Ranges(), 2, 0, 8)["N"])


@pytest.mark.parametrize("motion", PREY)
def test_robust_over_full_ranges(motion: str) -> None:
    """10 000 random strategies over the full ranges: finite, never 'error'.

    t_max = 0.5 s keeps this inside the CI budget (every start geometry, speed and
    the first 5000 steps); scripts/robustness.py runs the same at t_max = 40 s.
    """
    m = _model(motion, t_max=0.5)
    s = draw_strategies(Ranges(), 2018, 0, 10_000)
    r = run_batch(m, s, 2018)
    assert r.dtype == RESULT_DTYPE
    assert set(np.unique(r["outcome"])) <= {0, 1, 2}
    for name in ("t_end", "min_distance", "t_min_distance", "falcon_speed_at_min",
                 "prey_speed_at_min", "falcon_max_speed"):
        assert np.all(np.isfinite(r[name])), name


@pytest.mark.parametrize("motion", PREY)
def test_full_length_sample_never_errors(motion: str) -> None:
    """A small full-length (40 s) sample, all outcomes valid and finite."""
    m = Model(prey_motion=PreyMotion(motion=motion))
    s = draw_strategies(Ranges(), 7, 0, 12)
    r = run_batch(m, s, 7)
    assert np.all(r["outcome"] != ERROR)
    assert np.all(np.isfinite(r["min_distance"])) and np.all(r["t_end"] <= 40.0 + 1e-9)


@pytest.mark.parametrize(
    "N, altitude, distance",
    [
        (2.8, 500.0, 0.0),  # straight above: pointing straight down
        (2.8, 0.0, 300.0),  # level
        (2.8, -200.0, 300.0),  # from below
        (2.8, -200.0, 0.0),  # straight below: pointing straight up
        (1.0, 800.0, 400.0),
        (20.0, 800.0, 400.0),
        (2.8, 0.0, 0.0),  # on top of the prey: caught at once
    ],
)
def test_degenerate_starts(N: float, altitude: float, distance: float) -> None:
    s = strategies_from_arrays(np.full(6, N), altitude, distance, np.linspace(0, 6, 6))
    for motion in PREY:
        r = run_batch(Model(prey_motion=PreyMotion(motion=motion)), s, 3)
        assert np.all(r["outcome"] != ERROR), (motion, r["outcome"])
        assert np.all(np.isfinite(r["min_distance"]))
        if altitude == 0.0 and distance == 0.0:
            assert np.all(r["outcome"] == 0) and np.all(r["t_end"] == 0.0)


def test_non_finite_state_is_error_outcome() -> None:
    """A state that becomes non-finite ends as 'error', not as a NaN row."""
    m = replace(_model("straight"), start=replace(Model().start, falcon_speed=1e200))
    s = strategies_from_arrays(np.full(2, 3.0), 100.0, 100.0, 0.0)
    r = run_batch(m, s, 1)
    assert np.all(r["outcome"] == ERROR)
    assert OUTCOMES[ERROR] == "error"


def test_outcome_codes_match_names() -> None:
    # the kernel's integer codes, the names they index and the file's dictionary agree
    from stoop.kernel import CATCH, NEAR_MISS, TIMEOUT
    from stoop.schema import results_to_table

    assert OUTCOMES == ("catch", "near_miss", "timeout", "error")
    assert (CATCH, NEAR_MISS, TIMEOUT, ERROR) == (0, 1, 2, 3)
    rows = np.zeros(4, RESULT_DTYPE)
    rows["outcome"] = [ERROR, TIMEOUT, NEAR_MISS, CATCH]
    assert results_to_table(rows)["outcome"].to_pylist() == ["error", "timeout", "near_miss",
                                                            "catch"]

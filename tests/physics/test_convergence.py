"""Convergence in dt (paper Section L, Table 5, Eq 100).

Measured here (stoop converge): for straight and smooth prey the full stoop from
800 m / 600 m converges about tenfold per decade. With jinking prey single paths stay
close only for the first ~1-2 s: the bang-bang roll controller decides its direction
from the sign of the roll error, and when a jink asks for a roll of nearly ±π, an
O(dt) difference flips that decision and the paths separate (README, Validation).
"""

from __future__ import annotations

import pytest

from stoop.converge import convergence_table
from stoop.model import Model, PreyMotion

DTS = (1e-2, 1e-3, 1e-4)


def _ratios(
    table: dict[str, dict[float, float]], dts: tuple[float, float, float] = DTS
) -> dict[str, tuple[float, float]]:
    return {k: (v[dts[0]] / v[dts[1]], v[dts[1]] / v[dts[2]]) for k, v in table.items()}


@pytest.mark.parametrize("motion", ["straight", "smooth"])
def test_full_stoop_converges_first_order(motion: str) -> None:
    """e_dt falls roughly tenfold per decade over the whole stoop (first-order scheme)."""
    tab = convergence_table(Model(prey_motion=PreyMotion(motion=motion)), DTS, seed=1)
    for label, (r1, r2) in _ratios(tab).items():
        assert r1 * r2 >= 30.0, (label, r1, r2)  # two decades: ~100 for first order
        assert min(r1, r2) >= 1.5, (label, r1, r2)


# Jinking switches come at 80/s (c5 per 1e-4 s step, docs/model.md §7): a step must resolve
# the 12.5 ms mean interval between switches, which dt = 1e-2 does not (several switches fall
# into one step and are merged), so the asymptotic regime starts at 1e-3 for this prey.
JINKING_DTS = (1e-3, 1e-4, 1e-5)


def test_jinking_stoop_converges_over_first_second() -> None:
    """Table 5's jinking stoop, compared over t <= 1 s: each decade at least threefold."""
    tab = convergence_table(Model(), JINKING_DTS, seed=1, horizon=1.0)
    for label, (r1, r2) in _ratios(tab, JINKING_DTS).items():
        assert r1 >= 3.0 and r2 >= 3.0, (label, r1, r2)
        assert r1 * r2 >= 30.0, (label, r1, r2)


def test_paired_difference_matches_mcnemar_by_hand() -> None:
    """n = 10, n10 = 3, n01 = 1: Δ = 0.2, Var = (4 - 0.4)/100, half-width 1.96·0.18974."""
    import numpy as np

    from stoop.stats import paired_difference

    a = np.array([1, 1, 1, 0, 1, 0, 0, 1, 0, 0], bool)
    b = np.array([0, 0, 0, 1, 1, 0, 0, 1, 0, 0], bool)
    d, lo, hi = paired_difference(a, b)
    assert d == pytest.approx(0.2)
    assert hi - d == pytest.approx(1.959964 * (3.6**0.5) / 10)
    assert paired_difference(a, a) == (0.0, 0.0, 0.0)


def test_catch_row_pairs_every_dt_with_the_finest() -> None:
    """Same strategies at every dt: the finest row is identical to itself; costs scale 1/dt."""
    from stoop.converge import catch_row
    from stoop.model import Integration

    model = Model(prey_motion=PreyMotion(motion="straight"), integration=Integration(t_max=3.0))
    rows = catch_row(model, 60, seed=2, dts=(1e-3, 1e-4))
    fine = rows[-1]
    assert fine.dt == 1e-4 and fine.diff == 0.0 and fine.same_outcome == 1.0
    assert 0.0 <= fine.rate_lo <= fine.rate <= fine.rate_hi <= 1.0
    assert rows[0].steps_mean < fine.steps_mean / 5

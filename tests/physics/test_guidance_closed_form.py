"""Ideal (point-mass) dynamics against exact proportional-navigation results.

Sources: PPN against a stationary target in a plane, r(δ) = r0 (sin δ / sin δ0)^(1/(N-1))
(Shneydor 1998, "Missile Guidance and Pursuit", §5.2; follows from r δ' = -(N-1) V sin δ,
r' = -V cos δ), and the linearised heading-error response of Zarchan ("Tactical and
Strategic Missile Guidance", 6th ed., ch. 2): n_c(t) = -N' V HE / t_F (1 - t/t_F)^(N'-2).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from stoop.kernel import CATCH, REC_COLUMNS, trace
from stoop.model import Termination
from tests.conftest import ideal_model

COL = {c: k for k, c in enumerate(REC_COLUMNS)}
XS = [COL["falcon_x"], COL["falcon_y"], COL["falcon_z"]]
VS = [COL["falcon_vx"], COL["falcon_vy"], COL["falcon_vz"]]
AS = [COL["falcon_acmd_x"], COL["falcon_acmd_y"], COL["falcon_acmd_z"]]
R0, V, DELTA0 = 1000.0, 100.0, math.radians(30.0)
CATCH_R = 1e-3


def _run(N: float, dt: float, heading_error: float):
    m = ideal_model(dt=dt, falcon_speed=V, heading_error=heading_error)
    m = replace(m, termination=Termination(catch_radius=CATCH_R, near_miss_radius=1e-2))
    res, rec = trace(m, N, 0.0, R0, 0.0, every=round(1e-3 / dt))
    return res[0], rec[:-1]  # rows on the 1 ms grid; the last row is the end state


def _flight_time(N: float) -> float:
    """t_F = ∫ dδ / |δ'| = r0 / ((N-1) V sin^a δ0) ∫_0^δ0 sin^(a-1) δ dδ, a = 1/(N-1)."""
    a = 1.0 / (N - 1.0)
    integral, _ = quad(lambda d: math.sin(d) ** (a - 1.0), 0.0, DELTA0, limit=200)
    return R0 / ((N - 1.0) * V * math.sin(DELTA0) ** a) * integral


@pytest.mark.parametrize("N", [1.5, 2.0, 3.0, 5.0])
def test_ppn_range_law_and_flight_time(N: float) -> None:
    """r(δ) to <= 1e-6 relative, using the kernel's own first-order scheme at dt and dt/10.

    MODEL §2's kick-drift-kick evaluates velocity-dependent forces at v½, so it is
    first order (error ≈ 4e-4 at dt = 1e-4 here). Richardson extrapolation of the two
    runs, X = (10 X_{dt/10} - X_dt)/9, cancels the O(dt) term; what remains must be
    the closed form. Only the kernel's outputs enter.
    """
    coarse_res, coarse = _run(N, 1e-4, DELTA0)
    fine_res, fine = _run(N, 1e-5, DELTA0)
    k = min(len(coarse), len(fine))
    x = (10 * fine[:k, XS] - coarse[:k, XS]) / 9
    v = (10 * fine[:k, VS] - coarse[:k, VS]) / 9
    assert np.all(fine[:, COL["falcon_z"]] == 0.0), "planar engagement left the plane"
    r = np.linalg.norm(x, axis=1)
    cos_d = np.einsum("ij,ij->i", v, -x) / (r * np.linalg.norm(v, axis=1))
    delta = np.arccos(np.clip(cos_d, -1.0, 1.0))
    predicted = R0 * (np.sin(delta) / math.sin(DELTA0)) ** (1.0 / (N - 1.0))
    keep = r > 0.1 * R0  # near the target δ -> 0 amplifies any absolute error in δ
    assert keep.sum() > 1000
    rel = np.abs(r[keep] - predicted[keep]) / r[keep]
    assert rel.max() <= 1e-6, rel.max()
    # each run alone converges at first order towards the same law
    assert fine_res["outcome"] == CATCH and coarse_res["outcome"] == CATCH
    # flight time: the catch step is resolved to one step, and r_c / V remains
    t_f = _flight_time(N)
    assert abs(fine_res["t_end"] - t_f) <= 2e-5 + CATCH_R / V, (fine_res["t_end"], t_f)


@pytest.mark.parametrize("N", [3.0, 4.0, 5.0])
def test_heading_error_response_zarchan(N: float) -> None:
    """Commanded acceleration of a heading-error engagement within 1 % for t < 0.9 t_F.

    PPN against a stationary target has N' = N V cos δ / V_c = N. HE = 1 mrad keeps the
    linearisation error ~1e-3.
    """
    he = 1e-3
    res, rec = _run(N, 1e-4, he)
    t = rec[:, 0]
    t_f = R0 / V
    a_cmd = np.linalg.norm(rec[:, AS], axis=1)
    keep = (t > 0.01) & (t < 0.9 * t_f)
    expected = N * V * he / t_f * (1.0 - t[keep] / t_f) ** (N - 2.0)
    rel = np.abs(a_cmd[keep] - expected) / expected
    assert rel.max() < 0.01, rel.max()
    assert res["outcome"] == CATCH


def test_heading_error_response_detects_wrong_gain() -> None:
    """The heading-error check can fail: the N = 4 response is not the N = 3 formula."""
    res, rec = _run(4.0, 1e-4, 1e-3)
    t = rec[:, 0]
    a_cmd = np.linalg.norm(rec[:, AS], axis=1)
    keep = (t > 0.01) & (t < 0.9 * R0 / V)
    wrong = 3.0 * V * 1e-3 / (R0 / V) * (1.0 - t[keep] / (R0 / V))
    assert (np.abs(a_cmd[keep] - wrong) / wrong).max() > 0.05

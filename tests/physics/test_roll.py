"""Roll control: inertia (Eq 88), roll acceleration (Sec I) and bang-bang stability (S5 Fig)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from stoop.envelope import max_roll_acceleration
from stoop.physics import libm, roll
from stoop.physics.flight import roll_step
from stoop.species import FALCON, STARLING, pack_species


def test_roll_inertia_eq88() -> None:
    """I_x(φ) written out from Eq 88 for the falcon, at three retractions."""
    p = pack_species(FALCON)
    m, mw, J = FALCON.m, FALCON.m_w, FALCON.J
    for phi in (0.0, 0.5, 1.0):
        expected = FALCON.I_b + 2 * (
            FALCON.I_wing * phi**2 + 0.25 * 0.098**2 * m**0.70 * mw + 0.098 * m**0.35 * J * phi
        )
        assert roll.roll_inertia(p, phi) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("sp", [FALCON, STARLING], ids=lambda s: s.name)
def test_roll_acceleration_low_speed_closed_form(sp) -> None:
    """Below the torque limit φ_ml = 1: ω̇ = q S_w c_l,max b_max / (4 I_x(1))."""
    v = 4.0
    q = 0.5 * 1.2 * v * v
    assert q * sp.S_w * sp.cl_max < 1.7 * sp.m * 9.81  # the regime the formula is for
    i1 = roll.roll_inertia(pack_species(sp), 1.0)
    expected = q * sp.S_w * sp.cl_max * sp.b_max / (4 * i1)
    assert max_roll_acceleration(sp, v) == pytest.approx(expected, rel=1e-12)


def test_starling_out_rolls_falcon_at_equal_speed() -> None:
    """Paper Fig 3d: at the same airspeed the starling rolls faster (3-30 m/s)."""
    for v in np.linspace(3.0, 30.0, 28):
        assert max_roll_acceleration(STARLING, v) > max_roll_acceleration(FALCON, v)


def _bank_reversal(dt: float, t_end: float = 0.1, every_s: float = 1e-4) -> np.ndarray:
    """Bank angle of a π reversal at 100 m/s through the kernel's roll_step."""
    sp = replace(FALCON, roll_acc_cap=5000.0)
    p = pack_species(sp)
    assert roll.max_roll_acceleration(p, 100.0) == 5000.0  # the cap binds at 100 m/s
    ex, ez0 = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    target = (0.0, -1e-12, -1.0)  # π away; the tiny offset fixes the direction of roll
    ez, omega = ez0, 0.0
    n, every = round(t_end / dt), round(every_s / dt)
    out = []
    for k in range(n + 1):
        if k % every == 0:
            out.append(math.atan2(-ez[1], ez[2]))  # bank angle about +x
        ez, omega, _ = roll_step(p, 100.0, ex, ez, target, omega, dt, libm.atan2, libm.sincos)
    return np.unwrap(np.array(out))


def test_bank_reversal_converges_s5_fig() -> None:
    """Paper Sec L / S5 Fig: dt = 1e-4 vs 1e-5 differ by <= 0.01 rad (paper: 0.007)."""
    coarse = _bank_reversal(1e-4)
    fine = _bank_reversal(1e-5)
    err = np.abs(coarse - fine).max()
    assert err <= 0.01, err
    # and the manoeuvre happened: bang-bang reaches π in 2 sqrt(π / 5000) ≈ 0.05 s
    assert abs(abs(fine[-1]) - math.pi) < 1e-3
    t_half = 1e-4 * np.argmax(np.abs(fine) >= math.pi / 2)
    assert t_half == pytest.approx(math.sqrt(math.pi / 5000), rel=0.02)


def test_bang_bang_rule_eq36() -> None:
    """Accelerate towards γ; brake once ω² > 2 ω̇_max |γ| while closing in."""
    assert roll.bang_bang(0.5, 0.0, 100.0) == 100.0
    assert roll.bang_bang(-0.5, 0.0, 100.0) == -100.0
    assert roll.bang_bang(0.5, 11.0, 100.0) == -100.0  # 121 > 100: brake
    assert roll.bang_bang(0.5, 9.0, 100.0) == 100.0  # 81 < 100: keep accelerating
    assert roll.bang_bang(0.5, -11.0, 100.0) == 100.0  # moving away: accelerate back


def test_roll_error_signed_full_range() -> None:
    """γ = atan2((e_z' × u)·e_x', e_z'·u) covers (-π, π] with sign (MODEL §5)."""
    ex, ez = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    for ang in np.linspace(-3.1, 3.1, 25):
        u = (0.0, -math.sin(ang), math.cos(ang))  # ez rotated by ang about +x
        assert roll.roll_error(ez, u, ex, libm.atan2) == pytest.approx(ang, abs=1e-12)


# --- flight.roll_moment = "eq89" (docs/model.md §5) ---------------------------------------


def _eq89_by_hand(sp, v: float) -> float:
    """Eq 89 written out: M = (b_max φ / 4) · q S_w φ c_l,max at the lift-maximising φ,
    with M ≤ M_max = L0 b_max / 4, over I_x(φ) of Eq 88 (constants of docs/model.md §1, §3)."""
    rho, g = 1.2, 9.81
    q = 0.5 * rho * v * v
    l0 = 1.7 * sp.m * g
    phi = min(1.0, math.sqrt(l0 / (q * sp.S_w * sp.cl_max)))  # Eq 19-21
    moment = min(sp.b_max * phi / 4.0 * q * sp.S_w * phi * sp.cl_max, l0 * sp.b_max / 4.0)
    inertia = sp.I_b + 2 * (sp.I_wing * phi**2 + 0.25 * 0.098**2 * sp.m**0.70 * sp.m_w
                            + 0.098 * sp.m**0.35 * sp.J * phi)
    return moment / inertia


@pytest.mark.parametrize("sp", [FALCON, STARLING], ids=lambda s: s.name)
@pytest.mark.parametrize("v", [5.0, 60.0])
def test_eq89_roll_acceleration_by_hand(sp, v: float) -> None:
    """Two speeds per bird: 5 m/s, full span below the torque limit for both (φ_ml = 1), and
    60 m/s, far above it (φ_ml < 1, M = M_max)."""
    q = 0.5 * 1.2 * v * v
    below = q * sp.S_w * sp.cl_max < 1.7 * sp.m * 9.81
    assert below is (v == 5.0)  # each speed in the regime it is meant to test
    assert max_roll_acceleration(sp, v, None, "eq89") == pytest.approx(
        _eq89_by_hand(sp, v), rel=1e-12)


def test_eq89_numbers_for_the_falcon_at_100_m_s() -> None:
    """The issue's numbers, worked through: L0 = 1.7 · 0.528 · 9.81 = 8.805 N, M_max =
    L0 · 0.873 / 4 = 1.922 N m; φ_ml = sqrt(8.805 / (6000 · 0.0897 · 1.6)) = 0.1011, so
    I_x = 448e-6 + 2 (296.6e-6 φ² + 0.25 · 0.098² · 0.528^0.7 · 0.032 + 0.098 · 0.528^0.35
    · 2501.3e-6 φ) = 5.92e-4 kg m², ω̇ = 1.922 / 5.92e-4 ≈ 3246 rad/s² (≈ 3300, saturated),
    against ≈ 13 300 under "span"."""
    assert max_roll_acceleration(FALCON, 100.0, None, "eq89") == pytest.approx(3246, rel=2e-3)
    assert max_roll_acceleration(FALCON, 100.0) == pytest.approx(13328, rel=2e-3)


@pytest.mark.parametrize("sp", [FALCON, STARLING, FALCON.with_overrides(b_min=0.1)],
                         ids=["falcon", "starling", "falcon_bmin"])
def test_span_reading_is_the_baseline_bit_for_bit(sp) -> None:
    """roll_moment "span" packs the same b_min and Δb the baseline read: the same bits."""
    p_span, p_default = pack_species(sp, roll_moment="span"), pack_species(sp)
    for v in (2.0, 9.0, 31.0, 117.0):
        assert roll.max_roll_acceleration(p_span, v) == roll.max_roll_acceleration(p_default, v)
    # and the formula the baseline always had, b_ml = b_min + Δb φ_ml
    v = 40.0
    q = 0.5 * 1.2 * v * v
    phi = math.sqrt(1.7 * sp.m * 9.81 / (q * sp.S_w * sp.cl_max))
    b_ml = sp.span_min + (sp.b_max - sp.span_min) * phi
    expected = q * sp.S_w * phi * sp.cl_max * b_ml / (4 * roll.roll_inertia(p_span, phi))
    assert roll.max_roll_acceleration(p_span, v) == pytest.approx(expected, rel=1e-12)


def test_eq89_equals_span_when_b_min_is_zero() -> None:
    """Eq 89 is the span form with b_min = 0 (a limit both readings share)."""
    sp = FALCON.with_overrides(b_min=0.0)
    for v in (4.0, 30.0, 100.0):
        assert max_roll_acceleration(sp, v, None, "eq89") == pytest.approx(
            max_roll_acceleration(sp, v), rel=1e-14)


def test_unknown_roll_moment_is_refused() -> None:
    with pytest.raises(ValueError, match="roll_moment"):
        pack_species(FALCON, roll_moment="eq88")

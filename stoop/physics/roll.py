"""Roll dynamics: inertia, maximum roll acceleration, bang-bang control (Eq 30-36, 88-89)."""

from __future__ import annotations

from stoop._jit import PHYS, njit
from stoop.physics.aero import dynamic_pressure, glide_lift_limit_uncapped, max_lift_fraction
from stoop.physics.vec import cross, dot
from stoop.species import S_ARM0, S_ARM1, S_IB, S_ICONST, S_IJ, S_IWING, S_RCAP


@njit(**PHYS)
def roll_inertia(p, phi):
    """I_x(φ) = I_b + 2 (I_wing φ² + ¼·0.098²·m^0.70·m_w + 0.098·m^0.35·J·φ) (Eq 88)."""
    return p[S_IB] + 2.0 * (p[S_IWING] * phi * phi + p[S_ICONST] + p[S_IJ] * phi)


@njit(**PHYS)
def max_roll_acceleration(p, v):
    """ω̇_max = L_g,max b_ml / (4 I_x(φ_ml)) at the lift-maximising span (Sec I, MODEL §5).

    b_ml = b0 + b1 φ_ml, packed per `flight.roll_moment`: the span b_min + Δb φ_ml ("span"),
    or Eq 89's b_max φ_ml ("eq89": M = min(q S_w c_l,max, L0) b_max / 4 ≤ L0 b_max / 4).
    """
    q = dynamic_pressure(p, v)
    phi = max_lift_fraction(p, q)
    b_ml = p[S_ARM0] + p[S_ARM1] * phi
    acc = glide_lift_limit_uncapped(p, q) * b_ml / (4.0 * roll_inertia(p, phi))
    return min(acc, p[S_RCAP])


@njit(**PHYS)
def roll_error(ez, u, ex, atan2):
    """Signed angle γ from e_z' to u about e_x' (Eq 30, full range, MODEL §5)."""
    return atan2(dot(cross(ez, u), ex), dot(ez, u))


@njit(**PHYS)
def bang_bang(gamma, omega, acc_max):
    """Roll acceleration: towards γ, reversed once braking must start (Eq 33-36)."""
    if gamma > 0.0:
        s = 1.0
    elif gamma < 0.0:
        s = -1.0
    else:
        s = 0.0
    if omega * gamma > 0.0 and omega * omega > 2.0 * acc_max * abs(gamma):
        s = -s
    return s * acc_max

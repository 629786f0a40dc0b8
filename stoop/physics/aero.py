"""Wingbeat-averaged aerodynamics and the lift controller (Eq 19-29, MODEL §3-4).

`p` is a packed species array (stoop.species.pack_species); v is airspeed (m/s),
q = ½ ρ v² the dynamic pressure, L a lift (N). Forward forces are thrust minus drag.
"""

from __future__ import annotations

import math

from stoop._jit import INLINE, PHYS, njit
from stoop.codes import MODE_RULE_PAPER_TEXT
from stoop.species import (
    S_AR,
    S_BMAX,
    S_BMIN,
    S_CBODY,
    S_CFRIC,
    S_CLMAX,
    S_DB,
    S_FRICTION,
    S_L0,
    S_LCAP,
    S_MU,
    S_RHO,
    S_SB,
    S_SW,
    S_THRUST,
    S_VTHRESH,
)

MODE_FLAP = 0
MODE_GLIDE = 1



@njit(**PHYS)
def dynamic_pressure(p, v):
    """q = ½ ρ v² (Eq 21-23)."""
    return 0.5 * p[S_RHO] * v * v


@njit(**PHYS)
def friction_coefficient(p, v, area, span):
    """Wing friction drag coefficient: Table 4 constant, or Blasius (Eq 42-43, MODEL §3)."""
    if p[S_FRICTION] == 0.0:
        return p[S_CFRIC]
    if area <= 0.0 or span <= 0.0 or v <= 0.0:
        return 0.0  # no wing area exposed: no friction drag to speak of
    chord = area / span  # sqrt(S / AR) with AR = b² / S
    re = p[S_RHO] * v * chord / p[S_MU]
    return 2.0 * 1.328 / math.sqrt(re)


@njit(**PHYS)
def flap_lift_limit(p, q):
    """L_f,max = min(L0, q S_w c_l,max), and the mechanism cap (MODEL §4.2)."""
    return min(p[S_L0], q * p[S_SW] * p[S_CLMAX], p[S_LCAP])


@njit(**PHYS)
def max_lift_fraction(p, q):
    """φ_ml, the span fraction that maximises gliding lift (Eq 19, MODEL §4.3)."""
    qsc = q * p[S_SW] * p[S_CLMAX]
    # the root taken either way, and of abs() (the ratio is >= 0: the same value), so that
    # LLVM emits the sqrt instruction, not libm's (errno), which stops the lanes' vectoriser
    phi = math.sqrt(abs(p[S_L0] / qsc))
    return 1.0 if qsc <= p[S_L0] else phi


@njit(**PHYS)
def glide_lift_limit_uncapped(p, q):
    """L_g,max = q S_w φ_ml c_l,max (Eq 19-21), without the mechanism cap."""
    return q * p[S_SW] * max_lift_fraction(p, q) * p[S_CLMAX]


@njit(**PHYS)
def glide_lift_limit(p, q):
    """L_g,max with the mechanism cap (MODEL §4.3)."""
    return min(glide_lift_limit_uncapped(p, q), p[S_LCAP])


@njit(**PHYS)
def flap_forward_force(p, v, q, lift):
    """D_f: thrust minus drag when flapping at full span (Eq 22-24, MODEL §4.2)."""
    qs = q * p[S_SW]
    cl = lift / qs if qs > 0.0 else 0.0
    clmax = p[S_CLMAX]
    c_torque = min(1.0, p[S_VTHRESH] / v) if v > 0.0 else 1.0
    c_fric = friction_coefficient(p, v, p[S_SW], p[S_BMAX])
    thrust = (1.0 - cl * cl / (clmax * clmax)) * p[S_THRUST] * c_torque
    parasite = q * (p[S_CBODY] * p[S_SB] + c_fric * p[S_SW])
    induced = qs * cl * cl / (math.pi * p[S_AR])
    return thrust - parasite - induced


@njit(**PHYS)
def glide_span(p, v, q, lift, cbrt):
    """Drag-minimising span for a gliding lift (Eq 27-29, MODEL §4.3)."""
    b_min = p[S_BMIN]
    b_max = p[S_BMAX]
    db = p[S_DB]
    if lift <= 0.0:
        return b_min
    rv2 = p[S_RHO] * v * v
    c_fric = friction_coefficient(p, v, p[S_SW], b_max)
    if c_fric > 0.0:
        b = cbrt(8.0 * db * lift * lift / (math.pi * c_fric * p[S_SW] * rv2 * rv2))
    else:
        b = b_max  # guard: c_fric > 0 (Table 4 constants are > 0, Blasius > 0 here)
    b = min(max(b, b_min), b_max, b_min + db * p[S_L0] / lift)
    area = p[S_SW] * (b - b_min) / db
    if area <= 0.0 or lift > q * area * p[S_CLMAX]:
        b = b_min + db * lift / (q * p[S_SW] * p[S_CLMAX])  # Eq 29: c_l = c_l,max
        b = min(max(b, b_min), b_max)
    return b


@njit(**PHYS)
def glide_forward_force(p, v, q, lift, span):
    """D_g = -q c_body S_b - q c_fric S - L²/(π q b²) (MODEL §4.3)."""
    area = p[S_SW] * (span - p[S_BMIN]) / p[S_DB]
    c_fric = friction_coefficient(p, v, area, span)
    induced = lift * lift / (math.pi * q * span * span) if lift > 0.0 else 0.0
    return -q * p[S_CBODY] * p[S_SB] - q * c_fric * area - induced


@njit(**INLINE)
def lift_controller(p, v, lift_desired, rule, cbrt):
    """Choose flap or glide for a desired lift (MODEL §4.2-4.4).

    Returns (lift, forward force, mode, lift limit of the chosen mode, span). Only a
    dispatch on the rule, so inlined at numba IR level everywhere: in the scalar kernel a
    call of its own cost a second copy of the species tuple (23 floats) on the stack per
    call, twice a step, and no arithmetic moves across a function boundary (same bits).
    """
    if rule == MODE_RULE_PAPER_TEXT:
        return lift_controller_paper_text(p, v, lift_desired, cbrt)
    return lift_controller_code(p, v, lift_desired, cbrt)


@njit(**PHYS)
def lift_controller_code(p, v, lift_desired, cbrt):
    """One lift L = min(L*, L_max) for both modes; the larger forward force wins, ties flap."""
    q = dynamic_pressure(p, v)
    l_max = glide_lift_limit(p, q)
    lift = min(lift_desired, l_max)
    df = flap_forward_force(p, v, q, lift)
    bg = glide_span(p, v, q, lift, cbrt)
    dg = glide_forward_force(p, v, q, lift, bg)
    if dg > df:
        return lift, dg, MODE_GLIDE, l_max, bg
    return lift, df, MODE_FLAP, l_max, p[S_BMAX]


@njit(**PHYS)
def lift_controller_paper_text(p, v, lift_desired, cbrt):
    """Flapping capped at L0; the lift closer to L* wins, ties the larger forward force."""
    q = dynamic_pressure(p, v)
    lf_max = flap_lift_limit(p, q)
    lg_max = glide_lift_limit(p, q)
    lf = min(lift_desired, lf_max)
    lg = min(lift_desired, lg_max)
    df = flap_forward_force(p, v, q, lf)
    bg = glide_span(p, v, q, lg, cbrt)
    dg = glide_forward_force(p, v, q, lg, bg)
    short_f = lift_desired - lf
    short_g = lift_desired - lg
    if short_g < short_f or (short_g == short_f and dg > df):
        return lg, dg, MODE_GLIDE, lg_max, bg
    return lf, df, MODE_FLAP, lf_max, p[S_BMAX]


@njit(**PHYS)
def max_lift(p, v, rule):
    """The lift limit at airspeed v (MODEL §4.2, §7): L_max, or under "paper_text" the
    larger of the two modes' limits."""
    q = dynamic_pressure(p, v)
    if rule == MODE_RULE_PAPER_TEXT:
        return max(flap_lift_limit(p, q), glide_lift_limit(p, q))
    return glide_lift_limit(p, q)


@njit(**PHYS)
def lift_coefficient(p, v, lift, span):
    """Wingbeat-averaged c_l = L / (q S) at span b (Eq 22, 25)."""
    q = dynamic_pressure(p, v)
    area = p[S_SW] * (span - p[S_BMIN]) / p[S_DB]
    if area <= 0.0 or q <= 0.0:
        return 0.0
    return lift / (q * area)


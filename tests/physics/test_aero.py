"""Lift controller limits and the flight envelope from hand derivations (MODEL §3-4, §10)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from stoop import codes, envelope
from stoop.physics import aero, libm
from stoop.species import FALCON, S_CLMAX, S_SW, STARLING, pack_species

G, RHO = 9.81, 1.2
SPECIES = [FALCON, STARLING]


@pytest.mark.parametrize("rule", ["code", "paper_text"])
@pytest.mark.parametrize("sp", SPECIES, ids=lambda s: s.name)
def test_lift_within_mode_limits_and_span_bounds(sp, rule) -> None:
    """Over a grid of speeds and demands: 0 <= L <= mode limit, c_l <= c_l,max, b in range."""
    code = codes.MODE_RULE_CODES[rule]
    p = pack_species(sp)
    w = sp.m * G
    b_min = sp.span_min
    for v in np.linspace(0.5, 150.0, 120):
        q = 0.5 * RHO * v * v
        for demand in np.linspace(0.0, 30.0, 61) * w:
            lift, fwd, mode, limit, span = aero.lift_controller(p, v, demand, code, libm.cbrt)
            assert 0.0 <= lift <= limit * (1 + 1e-12)
            assert lift <= demand * (1 + 1e-12)
            assert b_min - 1e-12 <= span <= sp.b_max + 1e-12
            area = sp.S_w * (span - b_min) / (sp.b_max - b_min)
            if lift > 0:
                assert lift / (q * area) <= sp.cl_max * (1 + 1e-9)
            # mode limits from MODEL §4.2-4.3, written out
            lf_max = min(1.7 * w, q * sp.S_w * sp.cl_max)
            phi = min(1.0, math.sqrt(1.7 * w / (q * sp.S_w * sp.cl_max)))
            lg_max = q * sp.S_w * phi * sp.cl_max
            if rule == "code":  # one limit for both modes (MODEL §4.2)
                assert limit == pytest.approx(lg_max, rel=1e-12)
                assert lift == pytest.approx(min(demand, lg_max), rel=1e-12)
            else:
                want = lg_max if mode == aero.MODE_GLIDE else lf_max
                assert limit == pytest.approx(want, rel=1e-12)
            # torque bound: φ L <= L0 in gliding flight (Eq 28)
            if mode == aero.MODE_GLIDE:
                assert (span - b_min) / (sp.b_max - b_min) * lift <= 1.7 * w * (1 + 1e-9)
            assert math.isfinite(fwd)


def test_dive_terminal_speed_falcon_hand_derivation() -> None:
    """Zero lift closes the wings to b_min: m g = ½ ρ v² c_body S_b, v = 120.1 m/s."""
    v = math.sqrt(2 * FALCON.m * G / (RHO * FALCON.c_body * FALCON.S_b))
    assert v == pytest.approx(120.1, abs=0.05)
    assert envelope.summary(FALCON)["dive_terminal_speed"] == pytest.approx(v, rel=1e-8)


def test_dive_terminal_speed_starling_hand_derivation() -> None:
    """Starling: b_min = 0.02 m > 0 still exposes no area at b_min; body drag only."""
    v = math.sqrt(2 * STARLING.m * G / (RHO * STARLING.c_body * STARLING.S_b))
    assert envelope.summary(STARLING)["dive_terminal_speed"] == pytest.approx(v, rel=1e-8)


@pytest.mark.parametrize("sp", SPECIES, ids=lambda s: s.name)
def test_level_top_speed_hand_derivation(sp) -> None:
    """Top level speed: Eq 23 with L = m g and c_torque = v_thresh / v set to zero by hand."""
    thrust = (
        math.pi**3 / 16 * RHO * sp.b_max**2 * math.sin(sp.theta / 2) ** 2 * sp.f**2 * sp.l_w**2
    )

    def forward(v: float) -> float:
        q = 0.5 * RHO * v * v
        cl = sp.m * G / (q * sp.S_w)
        return (
            (1 - cl**2 / sp.cl_max**2) * thrust * min(1.0, sp.v_thresh / v)
            - q * (sp.c_body * sp.S_b + sp.c_fric * sp.S_w)
            - q * sp.S_w * cl**2 / (math.pi * sp.AR)
        )

    v_top = brentq(forward, 15.0, 60.0)
    assert envelope.summary(sp)["level_top_speed"] == pytest.approx(v_top, rel=1e-7)


@pytest.mark.parametrize("sp", SPECIES, ids=lambda s: s.name)
def test_load_factor_21_hand_derivation(sp) -> None:
    """L_max at 21 m/s with retraction: q S_w φ_ml c_l,max, φ_ml = sqrt(L0 / (q S_w c_l,max))."""
    q = 0.5 * RHO * 21.0**2
    qsc = q * sp.S_w * sp.cl_max
    l0 = 1.7 * sp.m * G
    lmax = qsc * min(1.0, math.sqrt(l0 / qsc))
    assert envelope.max_load_factor(sp, 21.0) == pytest.approx(lmax / (sp.m * G), rel=1e-12)


def test_falcon_load_factor_matches_paper_excluding_gravity() -> None:
    """Paper Section K: 2.5 'excluding gravity' at 20-22 m/s, i.e. L/W - 1 (MODEL §10)."""
    assert envelope.max_load_factor(FALCON, 21.0) - 1.0 == pytest.approx(2.5, abs=0.1)


def test_stall_speed_and_lift_coefficient_limit() -> None:
    """At the stall speed the full-span wing carries exactly the weight at c_l,max."""
    p = pack_species(FALCON)
    vs = envelope.stall_speed(FALCON)
    q = 0.5 * RHO * vs * vs
    assert q * p[S_SW] * p[S_CLMAX] == pytest.approx(FALCON.m * G, rel=1e-12)
    assert math.isnan(envelope.level_acceleration(FALCON, 0.99 * vs))


def test_glide_span_minimises_drag() -> None:
    """The controller's gliding span is no worse than any other admissible span (Eq 27-29)."""
    p = pack_species(FALCON)
    b_min, b_max = FALCON.span_min, FALCON.b_max
    for v in (20.0, 40.0, 80.0):
        q = 0.5 * RHO * v * v
        for lift in (1.0, 3.0, 6.0):
            b = aero.glide_span(p, v, q, lift, libm.cbrt)
            best = aero.glide_forward_force(p, v, q, lift, b)
            for other in np.linspace(b_min + 1e-6, b_max, 400):
                area = FALCON.S_w * (other - b_min) / (b_max - b_min)
                ok_cl = lift <= q * area * FALCON.cl_max
                ok_torque = (other - b_min) / (b_max - b_min) * lift <= 1.7 * FALCON.m * G
                if ok_cl and ok_torque:
                    assert aero.glide_forward_force(p, v, q, lift, other) <= best + 1e-9


@pytest.mark.parametrize("sp", SPECIES, ids=lambda s: s.name)
def test_code_rule_flies_the_mode_with_more_forward_force(sp) -> None:
    """MODEL §4.4: at the one lift min(L*, L_max), D = max(D_flap, D_glide), a tie flaps."""
    p = pack_species(sp)
    w = sp.m * G
    for v in np.linspace(2.0, 140.0, 70):
        q = 0.5 * RHO * v * v
        for demand in np.linspace(0.0, 20.0, 41) * w:
            lift, fwd, mode, limit, span = aero.lift_controller(
                p, v, demand, codes.MODE_RULE_CODE, libm.cbrt
            )
            d_flap = aero.flap_forward_force(p, v, q, lift)
            b = aero.glide_span(p, v, q, lift, libm.cbrt)
            d_glide = aero.glide_forward_force(p, v, q, lift, b)
            assert fwd == max(d_flap, d_glide)
            assert mode == (aero.MODE_GLIDE if d_glide > d_flap else aero.MODE_FLAP)


def test_code_rule_flaps_above_l0_at_speed() -> None:
    """Unlike "paper_text", the code rule flaps with L > L0 when flapping pays (original code §2.4).

    A starling at 20 m/s asked for 3 g: L0 = 1.7 m g caps a flapping lift under paper_text,
    so that rule glides; the code rule gives both modes the same 3 m g.
    """
    p = pack_species(STARLING)
    w = STARLING.m * G
    v = 20.0
    lift_c, _, mode_c, _, _ = aero.lift_controller(p, v, 3.0 * w, codes.MODE_RULE_CODE, libm.cbrt)
    lift_p, _, mode_p, _, _ = aero.lift_controller(
        p, v, 3.0 * w, codes.MODE_RULE_PAPER_TEXT, libm.cbrt
    )
    assert lift_c == pytest.approx(3.0 * w, rel=1e-12)
    assert mode_c == aero.MODE_FLAP
    assert mode_p == aero.MODE_GLIDE


@pytest.mark.parametrize("sp", SPECIES, ids=lambda s: s.name)
def test_envelope_does_not_depend_on_the_mode_rule(sp) -> None:
    """Fig 3 (level flight at L = m g, zero-lift dive, maximum load factor) is the same under
    both mode rules (MODEL §4.4: "the flight envelope is the same under both rules")."""
    a = envelope.summary(sp, mode_rule="code")
    b = envelope.summary(sp, mode_rule="paper_text")
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == pytest.approx(b[k], rel=1e-9, nan_ok=True), k

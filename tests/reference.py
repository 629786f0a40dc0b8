"""A slow, plain-Python reference engagement: the oracle for stoop.kernel (like stumpy's naive.py).

Every formula here is written from docs/model.md (and the paper where docs/model.md is silent), not
from stoop/physics. Only conventions that docs/model.md leaves open are taken from the kernel so
that the two can be compared number for number: the random streams and their draw order,
the step order of `_engage`, the small thresholds for degenerate vectors, and what the
trajectory record holds. Where docs/model.md is explicit and the kernel differs, this oracle
follows docs/model.md; `Conventions` can switch it to the kernel's reading so that the rest of
that code path can still be checked (see tests/test_reference.py).

Vectors are numpy float64 arrays of length 3; scalars are Python floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from stoop.model import Model, PreyMotion
from stoop.rng import (
    STREAM_CONTROL,
    STREAM_PREY_FORCING,
    STREAM_PREY_INIT,
    STREAM_SAMPLE_PHASE,
    STREAM_VISION,
    next_uniform,
    stream_key,
)
from stoop.species import Atmosphere, Species

FLAP, GLIDE = 0, 1
EZ = np.array([0.0, 0.0, 1.0])
ZERO = np.zeros(3)


@dataclass(frozen=True)
class Conventions:
    """Readings of points where the kernel and docs/model.md differ (defaults: docs/model.md).

    blasius_length: "sqrt_S_over_AR" is MODEL §3 / Eq 43 (Re = ρ v √(S/AR)/μ, AR the Table 4
        aspect ratio); "S_over_b" is the kernel's mean chord S/b (stoop/physics/aero.py).
    chi_initial_cl: c_l that the first Δc_l of MODEL §4.5 is taken from (docs/model.md is
        silent). "initial", the c_l of the t = 0 force, is the kernel's; "zero" made every
        χ > 0 engagement start with a lift spike to the mode limit.
    """

    blasius_length: str = "sqrt_S_over_AR"
    chi_initial_cl: str = "initial"


KERNEL_CONVENTIONS = Conventions(blasius_length="S_over_b", chi_initial_cl="initial")


# --- vectors -------------------------------------------------------------------------------


def vec(x: float, y: float, z: float) -> np.ndarray:
    """A float64 3-vector."""
    return np.array([x, y, z], dtype=np.float64)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b."""
    return vec(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """a · b."""
    return float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def length(a: np.ndarray) -> float:
    """|a|."""
    return math.sqrt(dot(a, a))


def normalise(a: np.ndarray) -> np.ndarray:
    """a / |a|."""
    return a / length(a)


def perpendicular_pair(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """n1, n2 spanning the plane normal to the unit vector n (the kernel's construction)."""
    n1 = normalise(cross(n, vec(1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else vec(0.0, 1.0, 0.0)))
    return n1, cross(n, n1)


def rotate_about(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: v turned by `angle` about the unit vector `axis` (right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + cross(axis, v) * s + axis * (dot(axis, v) * (1.0 - c))


# --- random draws (MODEL §9) ------------------------------------------------------------------


class Stream:
    """One counter-based stream keyed (seed, index, stream); `draw()` gives U[0, 1)."""

    def __init__(self, seed: int, index: int, stream: int) -> None:
        self.state = np.uint64(stream_key(seed, np.int64(index), stream))

    def draw(self) -> float:
        """Next uniform."""
        state, u = next_uniform(self.state)
        self.state = np.uint64(state)  # numba hands a uint64 back as a Python int
        return float(u)


def random_unit(stream: Stream, elevation_deg: float) -> np.ndarray:
    """Unit vector, azimuth U(0, 2π), elevation U(−e, e) degrees (MODEL §7 Q, §7 heading)."""
    az = 2.0 * math.pi * stream.draw()
    el = math.radians(elevation_deg) * (2.0 * stream.draw() - 1.0)
    return vec(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))


# --- aerodynamics (MODEL §3-4, Eq 19-29) -------------------------------------------------------


@dataclass(frozen=True)
class Bird:
    """A species with the derived constants of MODEL §3 (plain floats)."""

    sp: Species
    air: Atmosphere
    conv: Conventions
    mode_rule: str = "code"  # flight.mode_rule (MODEL §4.2-4.4)
    roll_moment: str = "span"  # flight.roll_moment (MODEL §5)
    b_min: float = field(init=False)
    L0: float = field(init=False)

    def __post_init__(self) -> None:
        b_min = self.sp.b_max - 2.0 * self.sp.l_w if self.sp.b_min is None else self.sp.b_min
        object.__setattr__(self, "b_min", b_min)
        object.__setattr__(self, "L0", 1.7 * self.sp.m * self.air.g)

    @property
    def db(self) -> float:
        """Δb = b_max − b_min (MODEL §3)."""
        return self.sp.b_max - self.b_min

    @property
    def lift_cap(self) -> float:
        """load_factor_cap · m g (mechanism experiments; inf by default)."""
        return self.sp.load_factor_cap * self.sp.m * self.air.g


def dynamic_pressure(b: Bird, v: float) -> float:
    """q = ½ ρ v² (MODEL §4)."""
    return 0.5 * b.air.rho * v**2


def wing_area(b: Bird, span: float) -> float:
    """S = S_w φ, φ = (b − b_min)/Δb (MODEL §3)."""
    return b.sp.S_w * (span - b.b_min) / b.db


def friction_coefficient(b: Bird, v: float, area: float, span: float) -> float:
    """c_fric: Table 4 constant, or Blasius 2·1.328/√Re, Re = ρ v √(S/AR)/μ (Eq 42-43, §3)."""
    if b.sp.friction == "constant":
        return b.sp.c_fric
    if area <= 0.0 or v <= 0.0:
        return 0.0  # q c_fric S ∝ S^(3/4) → 0: no exposed wing, no friction drag
    model_length = b.conv.blasius_length == "sqrt_S_over_AR"
    ell = math.sqrt(area / b.sp.AR) if model_length else area / span
    reynolds = b.air.rho * v * ell / b.air.mu
    return 2.0 * 1.328 / math.sqrt(reynolds)


def flap_lift_limit(b: Bird, v: float) -> float:
    """L_f,max = min(L0, q S_w c_l,max) (MODEL §4.2), and the load-factor cap."""
    return min(b.L0, dynamic_pressure(b, v) * b.sp.S_w * b.sp.cl_max, b.lift_cap)


def lift_maximising_fraction(b: Bird, v: float) -> float:
    """φ_ml = min(1, √(L0/(q S_w c_l,max))) (Eq 19-20, MODEL §4.3)."""
    qsc = dynamic_pressure(b, v) * b.sp.S_w * b.sp.cl_max
    return 1.0 if qsc <= b.L0 else math.sqrt(b.L0 / qsc)


def glide_lift_limit_uncapped(b: Bird, v: float) -> float:
    """L_g,max = q S_w φ_ml c_l,max (Eq 21, MODEL §4.3)."""
    return dynamic_pressure(b, v) * b.sp.S_w * lift_maximising_fraction(b, v) * b.sp.cl_max


def glide_lift_limit(b: Bird, v: float) -> float:
    """L_g,max with the load-factor cap."""
    return min(glide_lift_limit_uncapped(b, v), b.lift_cap)


def flap_thrust(b: Bird) -> float:
    """T = (π³/16) ρ b_max² sin²(θ/2) f² l_w² (Eq 23, MODEL §4.2)."""
    s = b.sp
    return (
        math.pi**3
        / 16.0
        * b.air.rho
        * s.b_max**2
        * math.sin(s.theta / 2.0) ** 2
        * (s.f**2 * s.l_w**2)
    )


def flap_forward_force(b: Bird, v: float, lift: float) -> float:
    """D_f = (1 − c_l²/c_l,max²) T c_torque − q(c_body S_b + c_fric S_w) − q S_w c_l²/(π AR).

    Eq 22-24 with the ½ in q (MODEL §4.2); c_torque = min(1, v_thresh/v).
    """
    s = b.sp
    q = dynamic_pressure(b, v)
    cl = lift / (q * s.S_w)
    c_torque = min(1.0, s.v_thresh / v)
    cf = friction_coefficient(b, v, s.S_w, s.b_max)
    thrust = (1.0 - cl**2 / s.cl_max**2) * flap_thrust(b) * c_torque
    return thrust - q * (s.c_body * s.S_b + cf * s.S_w) - q * s.S_w * cl**2 / (math.pi * s.AR)


def optimal_span(b: Bird, v: float, lift: float) -> float:
    """b* = ∛(8 Δb L² / (π c_fric S_w (ρ v²)²)), clamped, torque bound, stall fix (Eq 27-29).

    MODEL §4.3: clamp to [b_min, b_max] and b ≤ b_min + Δb L0/L; if then L/(q S) > c_l,max,
    b = b_min + Δb L/(q S_w c_l,max), clamped to [b_min, b_max] again. With the Blasius
    variant, c_fric in Eq 27 is taken at full span (docs/model.md is silent; kernel's choice).
    """
    s = b.sp
    if lift <= 0.0:
        return b.b_min
    cf = friction_coefficient(b, v, s.S_w, s.b_max)
    rv2 = b.air.rho * v**2
    span = (8.0 * b.db * lift**2 / (math.pi * cf * s.S_w * rv2**2)) ** (1.0 / 3.0)
    span = max(b.b_min, min(span, s.b_max, b.b_min + b.db * b.L0 / lift))
    q = dynamic_pressure(b, v)
    area = wing_area(b, span)
    if area <= 0.0 or lift / (q * area) > s.cl_max:
        span = b.b_min + b.db * lift / (q * s.S_w * s.cl_max)
        span = max(b.b_min, min(span, s.b_max))
    return span


def glide_forward_force(b: Bird, v: float, lift: float, span: float) -> float:
    """D_g = −q c_body S_b − q c_fric S − L²/(π q b²) (MODEL §4.3)."""
    s = b.sp
    q = dynamic_pressure(b, v)
    area = wing_area(b, span)
    induced = lift**2 / (math.pi * q * span**2) if lift > 0.0 else 0.0
    return -q * s.c_body * s.S_b - q * friction_coefficient(b, v, area, span) * area - induced


@dataclass
class LiftChoice:
    """Outcome of the lift controller (MODEL §4.2-4.4)."""

    lift: float
    forward: float
    mode: int
    limit: float
    span: float


def choose_mode(b: Bird, v: float, demand: float) -> LiftChoice:
    """Flap or glide for the bird's mode rule (MODEL §4.2-4.4)."""
    if b.mode_rule == "code":
        return choose_mode_code(b, v, demand)
    return choose_mode_paper_text(b, v, demand)


def choose_mode_code(b: Bird, v: float, demand: float) -> LiftChoice:
    """One lift min(L*, L_max) for both modes; larger forward force wins, a tie flaps (§4.4)."""
    limit = glide_lift_limit(b, v)
    lift = min(demand, limit)
    flap = LiftChoice(lift, flap_forward_force(b, v, lift), FLAP, limit, b.sp.b_max)
    span = optimal_span(b, v, lift)
    glide = LiftChoice(lift, glide_forward_force(b, v, lift, span), GLIDE, limit, span)
    return glide if glide.forward > flap.forward else flap


def choose_mode_paper_text(b: Bird, v: float, demand: float) -> LiftChoice:
    """Flap or glide: achieved lift closer to L* wins, ties to the larger forward force (§4.4)."""
    lf_max, lg_max = flap_lift_limit(b, v), glide_lift_limit(b, v)
    lf, lg = min(demand, lf_max), min(demand, lg_max)
    flap = LiftChoice(lf, flap_forward_force(b, v, lf), FLAP, lf_max, b.sp.b_max)
    span = optimal_span(b, v, lg)
    glide = LiftChoice(lg, glide_forward_force(b, v, lg, span), GLIDE, lg_max, span)
    gap_f, gap_g = abs(demand - lf), abs(demand - lg)
    if gap_g < gap_f or (gap_g == gap_f and glide.forward > flap.forward):
        return glide
    return flap


def lift_coefficient(b: Bird, v: float, lift: float, span: float) -> float:
    """c_l = L/(q S) at span b (Eq 22, 25)."""
    area = wing_area(b, span)
    q = dynamic_pressure(b, v)
    return 0.0 if area <= 0.0 or q <= 0.0 else lift / (q * area)


def control_error(
    lift: float, limit: float, cl: float, cl_prev: float, chi: float, u: float, dt: float
) -> float:
    """L (1 + χ u |Δc_l|/dt · 1 s), in [0, mode limit] (MODEL §4.5, a reconstruction)."""
    return min(max(lift * (1.0 + chi * u * abs(cl - cl_prev) / dt), 0.0), limit)


def weight_support(
    b: Bird, a_cmd: np.ndarray, ex: np.ndarray, ez: np.ndarray
) -> tuple[float, np.ndarray]:
    """L* = m |a_p|, u = a_p/|a_p|, a_p the part of a* + g e_z normal to e_x' (Eq 17-18, §4.1)."""
    a_s = a_cmd + b.air.g * EZ
    a_p = a_s - dot(a_s, ex) * ex
    n = length(a_p)
    if n <= 1e-9:
        return 0.0, ez
    return b.sp.m * n, a_p / n


def net_acceleration(
    b: Bird, lift: float, forward: float, ex: np.ndarray, ez: np.ndarray
) -> np.ndarray:
    """a = (D e_x' + L e_z' − m g e_z)/m (Eq 4-5, MODEL §4.4)."""
    return (forward * ex + lift * ez - b.sp.m * b.air.g * EZ) / b.sp.m


# --- roll (MODEL §5, Eq 30-36, 88-89) -------------------------------------------------------


def roll_inertia(b: Bird, phi: float) -> float:
    """I_x(φ) = I_b + 2 (I_wing φ² + ¼·0.098²·m^0.70·m_w + 0.098·m^0.35·J·φ) (Eq 32, 88)."""
    s = b.sp
    return s.I_b + 2.0 * (
        s.I_wing * phi**2 + 0.25 * 0.098**2 * s.m**0.70 * s.m_w + 0.098 * s.m**0.35 * s.J * phi
    )


def max_roll_acceleration(b: Bird, v: float) -> float:
    """ω̇_max = L_g,max b_ml / (4 I_x(φ_ml)) (Sec I, Eq 89, MODEL §5), and the roll cap.

    roll_moment "eq89": M = min(q S_w c_l,max, L0) b_max / 4 (MODEL §5, as written there:
    at φ_ml the lift times the b_min = 0 span is q S_w c_l,max φ² b_max, at most L0 b_max).
    """
    phi = lift_maximising_fraction(b, v)
    if b.roll_moment == "eq89":
        moment = min(dynamic_pressure(b, v) * b.sp.S_w * b.sp.cl_max, b.L0) * b.sp.b_max / 4.0
        return min(moment / roll_inertia(b, phi), b.sp.roll_acc_cap)
    b_ml = b.b_min + b.db * phi
    acc = glide_lift_limit_uncapped(b, v) * b_ml / (4.0 * roll_inertia(b, phi))
    return min(acc, b.sp.roll_acc_cap)


def roll_error(ez: np.ndarray, u: np.ndarray, ex: np.ndarray) -> float:
    """γ = atan2((e_z' × u)·e_x', e_z'·u) (Eq 30, signed, MODEL §5)."""
    return math.atan2(dot(cross(ez, u), ex), dot(ez, u))


def bang_bang(gamma: float, omega: float, acc_max: float) -> float:
    """ω̇ = sign(γ) ω̇_max, reversed when ωγ > 0 and ω² > 2 ω̇_max |γ| (Eq 33-36, MODEL §5)."""
    sign = (gamma > 0.0) - (gamma < 0.0)
    if omega * gamma > 0.0 and omega**2 > 2.0 * acc_max * abs(gamma):
        sign = -sign
    return sign * acc_max


def carry_frame(ez: np.ndarray, ex: np.ndarray) -> np.ndarray:
    """e_z' minus its e_x' component, renormalised (MODEL §1)."""
    w = ez - dot(ez, ex) * ex
    if length(w) < 1e-12:
        return perpendicular_pair(ex)[0]
    return normalise(w)


# --- vision and guidance (MODEL §6, Eq 9-12) ---------------------------------------------------


def noisy_line_of_sight(r_d: np.ndarray, xi: float, stream: Stream) -> np.ndarray:
    """r̃_d = r_d + ε |r_d|, ε ⊥ r_d, |ε| ~ U(0, ξ), direction uniform (Eq 10)."""
    u1, u2 = stream.draw(), stream.draw()
    r = length(r_d)
    if xi == 0.0 or r == 0.0:
        return r_d
    n1, n2 = perpendicular_pair(r_d / r)
    eps = xi * u1 * (math.cos(2.0 * math.pi * u2) * n1 + math.sin(2.0 * math.pi * u2) * n2)
    return r_d + eps * r


def line_of_sight_rate(r_d: np.ndarray, v_d: np.ndarray) -> np.ndarray:
    """λ = r_d × v_d / |r_d|² (Eq 9)."""
    r2 = dot(r_d, r_d)
    return ZERO.copy() if r2 == 0.0 else cross(r_d, v_d) / r2


def ppn(n_gain: float, lam: np.ndarray, v: np.ndarray) -> np.ndarray:
    """a* = N λ × v (Eq 12)."""
    return n_gain * cross(lam, v)


# --- prey forcing (MODEL §7, Eq 13-16) ---------------------------------------------------------


def prey_max_acceleration(b: Bird, v: float) -> float:
    """a_max = √(max(0, (L_max/m)² − g²)), L_max of §4.2 (paper_text: the larger mode limit)."""
    if b.mode_rule == "code":
        a = glide_lift_limit(b, v) / b.sp.m
    else:
        a = max(flap_lift_limit(b, v), glide_lift_limit(b, v)) / b.sp.m
    return math.sqrt(max(0.0, a**2 - b.air.g**2))


def straight_command(d: np.ndarray, ex: np.ndarray, a_max: float) -> np.ndarray:
    """w = d − (d·e_x') e_x', normalised if d·e_x' < 0; a* = a_max w (MODEL §7)."""
    w = d - dot(d, ex) * ex
    if dot(d, ex) < 0.0 and length(w) > 1e-12:
        w = normalise(w)
    return a_max * w


def smooth_command(
    side: float,
    t: float,
    kappa: float,
    ex: np.ndarray,
    ey: np.ndarray,
    a_max: float,
    c: tuple[float, ...],
) -> np.ndarray:
    """a* = s h (c1 sin(c2 t) + c1)^c3 a_max − c4 κ e_z, h = unit(e_x' × e_z) (Eq 13-14)."""
    c1, c2, c3, c4 = c[0], c[1], c[2], c[3]
    h = cross(ex, EZ)
    h = ey if length(h) < 1e-12 else normalise(h)  # vertical flight: kernel's choice
    return side * (c1 * math.sin(c2 * t) + c1) ** c3 * a_max * h - c4 * kappa * EZ


def jinking_command(q: np.ndarray, kappa: float, a_max: float, c6: float, c7: float) -> np.ndarray:
    """a* = c6 a_max q − c7 κ e_z (Eq 15, restoring sign per MODEL §7)."""
    return c6 * a_max * q - c7 * kappa * EZ


def jink_mix(q: np.ndarray, big_q: np.ndarray, c8: float) -> np.ndarray:
    """q ← normalise(c8 q + (1 − c8) Q) (Eq 16)."""
    m = c8 * q + (1.0 - c8) * big_q
    return normalise(m) if length(m) > 1e-12 else q


# --- start and end of an engagement (MODEL §8) ---------------------------------------------


def falcon_start(
    h: float, d: float, psi: float, speed: float, heading_error: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (d cos ψ, d sin ψ, h), velocity at the prey, e_y' horizontal (MODEL §8)."""
    x = vec(d * math.cos(psi), d * math.sin(psi), h)
    r = length(x)
    ex = -x / r if r > 0.0 else vec(-math.cos(psi), -math.sin(psi), 0.0)
    ey = cross(EZ, ex)
    if length(ey) < 1e-12:  # straight above or below: e_y' normal to the azimuth
        ey = vec(-math.sin(psi), math.cos(psi), 0.0)
    ey = normalise(ey)
    ez = cross(ex, ey)
    ex = normalise(math.cos(heading_error) * ex + math.sin(heading_error) * ey)
    return x, speed * ex, carry_frame(ez, ex)


def prey_start(stream: Stream, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity uniform on the sphere, bank uniform about e_x' (MODEL §8)."""
    cz = 2.0 * stream.draw() - 1.0
    az = 2.0 * math.pi * stream.draw()
    bank = 2.0 * math.pi * stream.draw()
    sz = math.sqrt(max(0.0, 1.0 - cz * cz))
    ex = vec(sz * math.cos(az), sz * math.sin(az), cz)
    n1, n2 = perpendicular_pair(ex)
    return speed * ex, math.cos(bank) * n1 + math.sin(bank) * n2


def closest_approach(r0: np.ndarray, r1: np.ndarray) -> tuple[float, float]:
    """min over s ∈ [0, 1] of |r0 + s (r1 − r0)| and its s (MODEL §8, linear within a step)."""
    d = r1 - r0
    dd = dot(d, d)
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, -dot(r0, d) / dd))
    return length(r0 + s * d), s


def near_miss(
    rule: str, r1: np.ndarray, ex: np.ndarray, radius: float, cos_cone: float, exit_radius: float
) -> bool:
    """Armed engagement ends: cone rule, or the original code's rule (MODEL §8)."""
    dist = length(r1)
    to_prey = -r1
    if rule == "cone":  # beyond radius, prey within the cone about −e_x'
        return dist > radius and -dot(to_prey, ex) >= cos_cone * dist
    return dist > exit_radius or dot(to_prey, ex) < 0.0


# --- the engagement -----------------------------------------------------------------------


@dataclass
class BirdState:
    """State of one bird plus what the record shows for it."""

    x: np.ndarray
    v: np.ndarray
    ez: np.ndarray
    omega: float = 0.0
    lift: float = 0.0
    mode: int = FLAP
    a_cmd: np.ndarray = field(default_factory=lambda: ZERO.copy())
    roll_acc: float = 0.0
    a: np.ndarray = field(default_factory=lambda: ZERO.copy())

    def row(self) -> list[float]:
        """The 19 stoop.kernel.BIRD_COLUMNS values."""
        return [*self.x, *self.v, *self.ez, self.omega, self.lift, float(self.mode),
                *self.a_cmd, self.roll_acc, *self.a]


@dataclass
class Reference:
    """Per-step record (rows = state at t = k dt, then one end row) and the outcome."""

    rows: np.ndarray
    outcome: str | None
    t_end: float
    steps: int
    min_distance: float
    t_min_distance: float
    falcon_speed_at_min: float
    prey_speed_at_min: float
    falcon_max_speed: float


def fly(
    b: Bird, s: BirdState, v_half: np.ndarray, a_cmd: np.ndarray
) -> tuple[LiftChoice, np.ndarray, np.ndarray, float]:
    """Carry e_z' onto e_x' = v½/|v½|, then lift demand and lift controller (MODEL §1, §4).

    Returns (choice, e_x', desired lift direction u, speed).
    """
    speed = length(v_half)
    ex = v_half / speed
    s.ez = carry_frame(s.ez, ex)
    demand, u = weight_support(b, a_cmd, ex, s.ez)
    choice = choose_mode(b, speed, demand)
    return choice, ex, u, speed


def roll_and_kick(
    b: Bird,
    s: BirdState,
    ex: np.ndarray,
    u: np.ndarray,
    speed: float,
    lift: float,
    forward: float,
    v_half: np.ndarray,
    dt: float,
) -> None:
    """ω += ω̇ dt, e_z' turned by ω dt about e_x', a = F/m, v = v½ + ½ a dt (Eq 2-8, §2, §5)."""
    s.roll_acc = bang_bang(roll_error(s.ez, u, ex), s.omega, max_roll_acceleration(b, speed))
    s.omega = s.omega + s.roll_acc * dt
    s.ez = rotate_about(s.ez, ex, s.omega * dt)
    s.lift = lift
    s.a = net_acceleration(b, lift, forward, ex, s.ez)
    s.v = v_half + 0.5 * dt * s.a


def reference_engagement(
    model: Model,
    N: float,
    altitude: float,
    distance: float,
    azimuth: float,
    seed: int,
    index: int,
    n_steps: int,
    conv: Conventions | None = None,
) -> Reference:
    """Simulate at most `n_steps` steps of one engagement, in plain Python (MODEL §2-8).

    Only the PPN law is implemented (the MODEL §6 baseline).
    """
    conv = conv or Conventions()
    if model.guidance.law != "ppn":
        raise NotImplementedError(f"guidance.law = {model.guidance.law!r}: the oracle has ppn")
    species = [model.falcon, model.prey]
    if model.flight.wing_area == "effective":  # the original code's S_w · 2 l_w / b_max
        species = [replace(sp, S_w=sp.S_w * 2.0 * sp.l_w / sp.b_max) for sp in species]
    fl = model.flight
    falcon = Bird(species[0], model.atmosphere, conv, fl.mode_rule, fl.roll_moment)
    prey = Bird(species[1], model.atmosphere, conv, fl.mode_rule, fl.roll_moment)
    gd, pm, tm = model.guidance, model.prey_motion, model.termination
    dt = model.integration.dt
    n_model = math.ceil(model.integration.t_max / dt - 1e-9)  # t ≥ t_max ends it (timeout)
    ideal = model.dynamics == "ideal"
    real_prey = model.target == "prey"
    tv = vec(*model.target_velocity)
    v_f0 = model.start.falcon_speed
    cos_cone = math.cos(math.radians(tm.near_miss_angle))

    vision = Stream(seed, index, STREAM_VISION)
    forcing = Stream(seed, index, STREAM_PREY_FORCING)
    control = Stream(seed, index, STREAM_CONTROL)
    init = Stream(seed, index, STREAM_PREY_INIT)

    # initial state (MODEL §8) and the prey's per-engagement draws (MODEL §7)
    xf, vf, ezf = falcon_start(altitude, distance, azimuth, v_f0, model.start.heading_error)
    vp, ezp = prey_start(init, model.start.prey_speed)
    heading = random_unit(init, 2.5)
    side = 1.0 if init.draw() < 0.5 else -1.0
    q_jink = random_unit(init, pm.c9)
    rate = -math.log(1.0 - pm.c5) / 1e-4 if pm.c5 < 1.0 else math.inf  # MODEL §7, per 1e-4 s
    t_switch = -math.log(1.0 - forcing.draw()) / rate if 0.0 < rate < math.inf else (
        0.0 if rate > 0.0 else math.inf)
    if not real_prey:
        vp = tv.copy()
    F = BirdState(xf, vf, ezf)
    P = BirdState(ZERO.copy(), vp, ezp)

    # the prey's evasion (docs/model.md §7): detection time, onset, the side of a break
    t_detect = t_evade = math.inf
    evade_side = 0.0

    # first vision sample at t = 0; the first command comes at t = τ (MODEL §6). Random
    # phase: the clock ticks at φ + k τ, φ = τ U(0, 1) from its own stream; the first tick
    # only takes a sample, the first command comes one τ later
    noise = gd.vision_noise
    xi = gd.xi * (gd.tau / gd.xi_time) if noise == "rate_bounded" else gd.xi
    r_prev, xf_prev = F.x - P.x, F.x.copy()
    rt_prev = noisy_line_of_sight(r_prev, xi, vision)
    phase, have_sample = 0.0, True
    if gd.sample_phase == "random":
        phase = gd.tau * Stream(seed, index, STREAM_SAMPLE_PHASE).draw()
        have_sample = False
    next_sample = phase if gd.sample_phase == "random" else gd.tau
    # the prey's reactions (MODEL §7): at k Δ, the forcing held in between; none: every step
    react = pm.reaction_interval
    next_react = react
    delay_steps = round(gd.tau / dt) if gd.delay == "continuous" else 0
    lam_history: list[np.ndarray] = []

    # initial accelerations a_0 = F(x_0, v_0)/m, without roll
    if not ideal:
        ex = F.v / length(F.v)
        demand, _ = weight_support(falcon, F.a_cmd, ex, F.ez)
        c = choose_mode(falcon, length(F.v), demand)
        F.lift, F.mode = c.lift, c.mode
        F.a = net_acceleration(falcon, c.lift, c.forward, ex, F.ez)
        cl0 = lift_coefficient(falcon, length(F.v), c.lift, c.span)
    cl_prev = 0.0 if ideal or conv.chi_initial_cl == "zero" else cl0
    if real_prey:
        speed = length(P.v)
        ex = P.v / speed
        P.a_cmd = prey_command(prey, pm, 0.0, P.x[2], ex, cross(P.ez, ex), speed, heading,
                               side, q_jink)
        demand, _ = weight_support(prey, P.a_cmd, ex, P.ez)
        c = choose_mode(prey, speed, demand)
        P.lift, P.mode = c.lift, c.mode
        P.a = net_acceleration(prey, c.lift, c.forward, ex, P.ez)

    rows: list[list[float]] = []
    min_d, t_min, vf_min, vp_min = math.inf, math.nan, math.nan, math.nan
    vmax = length(F.v)
    armed = False
    outcome: str | None = None
    t_end = math.nan
    steps = 0
    for n in range(min(n_steps, n_model)):
        rows.append([n * dt, *F.row(), *P.row()])
        t = (n + 1) * dt
        r0 = F.x - P.x

        # kick and drift (Eq 2-3, MODEL §2)
        vfh = F.v + 0.5 * dt * F.a
        if ideal:
            vfh = vfh * (v_f0 / length(vfh))
        F.x = F.x + dt * vfh
        if real_prey:
            vph = P.v + 0.5 * dt * P.a
            P.x = P.x + dt * vph
        else:
            vph = tv
            P.x = t * tv
        r1 = F.x - P.x
        steps = n + 1

        # catch: closest approach within the step (MODEL §8)
        d_step, s = closest_approach(r0, r1)
        if d_step < min_d:
            min_d, t_min = d_step, (n + s) * dt
            vf_min, vp_min = length(vfh), length(vph)
        if d_step <= tm.catch_radius:
            outcome, t_end = "catch", (n + s) * dt
            F.v = vfh
            break

        # vision and guidance at the end of the drift, with v½ (Eq 9-12, MODEL §6)
        exf = vfh / length(vfh)
        if gd.delay == "continuous":
            rt = noisy_line_of_sight(r1, xi, vision)
            v_rel = vfh if noise == "own_velocity" else vfh - vph  # exact relative velocity
            lam = line_of_sight_rate(rt, v_rel)
            lam_history.append(lam)
            if n >= delay_steps:
                F.a_cmd = ppn(N, lam_history[n - delay_steps], vfh)
        elif t >= next_sample - 1e-9 * dt and not have_sample:
            rt_prev, r_prev, xf_prev = noisy_line_of_sight(r1, xi, vision), r1, F.x.copy()
            have_sample = True
            next_sample = phase + (math.floor((t - phase) / gd.tau + 1e-9) + 1.0) * gd.tau
        elif t >= next_sample - 1e-9 * dt:
            rt = noisy_line_of_sight(r1, xi, vision)
            if noise == "own_velocity":  # a stationary target's rate: the falcon's own motion
                v_d = (F.x - xf_prev) / gd.tau
            elif noise == "direction_only":  # noise in the sighting, not in the rate
                v_d = (r1 - r_prev) / gd.tau
            else:
                v_d = (rt - rt_prev) / gd.tau  # Eq 11: divide by τ
            lam = line_of_sight_rate(rt, v_d)
            F.a_cmd = ppn(N, lam, vfh)
            rt_prev, r_prev, xf_prev = rt, r1, F.x.copy()
            next_sample = phase + (math.floor((t - phase) / gd.tau + 1e-9) + 1.0) * gd.tau

        # falcon: forces, roll, second kick
        if ideal:
            F.ez = carry_frame(F.ez, exf)
            F.a = F.a_cmd - dot(F.a_cmd, exf) * exf
            vnew = vfh + 0.5 * dt * F.a
            F.v = vnew * (v_f0 / length(vnew))
        else:
            c, ex, u, speed = fly(falcon, F, vfh, F.a_cmd)
            lift = c.lift
            if gd.chi > 0.0:
                cl = lift_coefficient(falcon, speed, c.lift, c.span)
                lift = control_error(c.lift, c.limit, cl, cl_prev, gd.chi,
                                     2.0 * control.draw() - 1.0, dt)
                cl_prev = cl
            F.mode = c.mode
            roll_and_kick(falcon, F, ex, u, speed, lift, c.forward, vfh, dt)

        # prey: detection and evasion (stoop's own, docs/model.md §7)
        evading = False
        if real_prey and pm.evasion != "none":
            dist = length(r1)
            if t_detect == math.inf and dist < pm.detection_distance:
                t_detect = t
            if t_evade == math.inf and t_detect < math.inf:
                if pm.evasion != "gambit":
                    t_evade = t_detect + pm.evasion_delay
                elif dist < pm.gambit_distance:
                    t_evade = max(t_detect + pm.evasion_delay, t)
            evading = t >= t_evade - 1e-9 * dt
            if evading and evade_side == 0.0:  # the break's sense, fixed at onset
                lat = cross(r1, vph / length(vph))
                evade_side = -1.0 if dot(lat, vfh - vph) > 0.0 else 1.0
        if evading:
            speed = length(vph)
            ex = vph / speed
            P.ez = carry_frame(P.ez, ex)
            P.a_cmd = evasive_command(prey, pm.evasion, evade_side, r1, vfh, ex, speed)
            demand, u = weight_support(prey, P.a_cmd, ex, P.ez)
            c = choose_mode(prey, speed, demand)
            P.mode = c.mode
            roll_and_kick(prey, P, ex, u, speed, c.lift, c.forward, vph, dt)
        # prey: jinking switches, forcing, forces, roll, second kick (MODEL §7)
        elif real_prey:
            # the forcing's reaction clock (MODEL §7); an evasive prey is not held by
            # it: the evasive command is formed every step (§7.1)
            reacts = react is None or t >= next_react - 1e-9 * dt
            if reacts and react is not None:
                next_react = (math.floor(t / react + 1e-9) + 1.0) * react
            if pm.motion == "jinking" and reacts:
                if rate == math.inf:
                    q_jink = jink_mix(q_jink, random_unit(forcing, pm.c9), pm.c8)
                elif t_switch <= t:
                    while t_switch <= t:
                        big_q = random_unit(forcing, pm.c9)
                        t_switch += -math.log(1.0 - forcing.draw()) / rate
                    q_jink = jink_mix(q_jink, big_q, pm.c8)
            speed = length(vph)
            ex = vph / speed
            P.ez = carry_frame(P.ez, ex)
            if reacts:  # between reactions the command is held (MODEL §7)
                P.a_cmd = prey_command(prey, pm, t, P.x[2], ex, cross(P.ez, ex), speed,
                                       heading, side, q_jink)
            demand, u = weight_support(prey, P.a_cmd, ex, P.ez)
            c = choose_mode(prey, speed, demand)
            P.mode = c.mode
            roll_and_kick(prey, P, ex, u, speed, c.lift, c.forward, vph, dt)
        else:
            P.v = tv

        state = np.concatenate([F.x, F.v, F.ez, P.x, P.v, P.ez, [F.omega, P.omega]])
        if not np.all(np.isfinite(state)):
            outcome, t_end = "error", t
            break
        vmax = max(vmax, length(F.v))

        # near miss (MODEL §8), armed once the in-step distance fell below the radius
        armed = armed or d_step < tm.near_miss_radius
        if armed and near_miss(tm.rule, r1, exf, tm.near_miss_radius, cos_cone,
                               tm.original_exit_radius):
            outcome, t_end = "near_miss", t
            break
        if n + 1 >= n_model:
            outcome, t_end = "timeout", n_model * dt
    if outcome is not None:
        rows.append([t_end, *F.row(), *P.row()])
    return Reference(np.array(rows), outcome, t_end, steps, min_d, t_min, vf_min, vp_min, vmax)


def prey_command(
    b: Bird,
    pm: PreyMotion,
    t: float,
    z: float,
    ex: np.ndarray,
    ey: np.ndarray,
    speed: float,
    heading: np.ndarray,
    side: float,
    q_jink: np.ndarray,
) -> np.ndarray:
    """The prey's commanded acceleration for its motion (MODEL §7); κ = z − z_0, z_0 = 0."""
    a_max = prey_max_acceleration(b, speed)
    if pm.motion == "straight":
        return straight_command(heading, ex, a_max)
    if pm.motion == "smooth":
        return smooth_command(side, t, z, ex, ey, a_max, (pm.c1, pm.c2, pm.c3, pm.c4))
    return jinking_command(q_jink, z, a_max, pm.c6, pm.c7)


# --- the prey's evasion (stoop's own, docs/model.md §7) ------------------------------------


def prey_lift_limit(b: Bird, v: float) -> float:
    """L_max of §4.2 at speed v (paper_text: the larger mode limit), as in a_max (§7)."""
    if b.mode_rule == "code":
        return glide_lift_limit(b, v)
    return max(flap_lift_limit(b, v), glide_lift_limit(b, v))


def evasive_command(
    b: Bird, tactic: str, side: float, r: np.ndarray, v_f: np.ndarray, ex: np.ndarray,
    speed: float,
) -> np.ndarray:
    """a* = α d: d the tactic's unit direction normal to e_x', α ≥ 0 the root of
    |α d + g⊥| = L_max/m, g⊥ the part of g e_z normal to e_x' (docs/model.md §7)."""
    if tactic == "dive":  # down and away from the falcon
        w = -r / length(r) - EZ
    elif tactic == "gambit":  # towards the nearest point of the falcon's flight path
        ef = v_f / length(v_f)
        w = r - dot(r, ef) * ef
    else:
        w = ZERO.copy()
    d = w - dot(w, ex) * ex
    if length(d) > 1e-9:
        d = normalise(d)
    else:  # the break: side · r × e_x', perpendicular to the line of sight
        lat = cross(r, ex)
        d = side * normalise(lat)
    g_perp = b.air.g * EZ - b.air.g * ex[2] * ex
    a_lim = prey_lift_limit(b, speed) / b.sp.m
    k = dot(d, g_perp)
    alpha = math.sqrt(max(0.0, k * k - dot(g_perp, g_perp) + a_lim * a_lim)) - k
    return max(0.0, alpha) * d

"""The model of one engagement as frozen data (docs/model.md §2-9), with its checks.

Every [variant] of docs/model.md is a field here whose default is the baseline. The
scenario loader (stoop.config) builds these from TOML; the kernel packs them
into arrays (stoop.kernel.pack_model). Error keys follow the TOML layout.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from stoop import codes
from stoop.errors import ConfigError
from stoop.species import FALCON, STARLING, Atmosphere, Species

# The choices of each [variant] are the names of its kernel codes (stoop.codes).
PREY_MOTIONS = tuple(codes.MOTION_CODES)
EVASIONS = tuple(codes.EVASION_CODES)
GUIDANCE_LAWS = tuple(codes.LAW_CODES)
DELAYS = tuple(codes.DELAY_CODES)
NEAR_MISS_RULES = tuple(codes.NEAR_MISS_CODES)
DYNAMICS = tuple(codes.DYNAMICS_CODES)
TARGETS = tuple(codes.TARGET_CODES)
MODE_RULES = tuple(codes.MODE_RULE_CODES)
VISION_NOISES = tuple(codes.NOISE_CODES)
ROLL_MOMENTS = tuple(codes.ROLL_MOMENT_CODES)
SAMPLE_PHASES = tuple(codes.SAMPLE_PHASE_CODES)
WING_AREAS = ("table", "effective")  # applied to the species in Python: no kernel code


#: The model readings (docs/model.md, "Readings"): dotted config key -> the value that a
#: results directory made before the key existed ran implicitly (None: it always existed).
READINGS: dict[str, Any] = {
    "flight.mode_rule": "paper_text",
    "guidance.vision_noise": "per_sample",
    "guidance.delay": None,
    "guidance.law": None,
    "termination.rule": None,
    "flight.wing_area": "table",
    "flight.roll_moment": "span",
    "guidance.sample_phase": "aligned",
    "prey.reaction_interval": "none",
}
#: Readings that enter a resolved config only when set away from their default (so configs
#: without them keep their hash): absent, they ran the default, before and after the key
#: existed. Key -> the default as `readings_of` shows it.
OMITTED_AT_DEFAULT: dict[str, Any] = {
    "flight.roll_moment": "span",
    "guidance.sample_phase": "aligned",
    "prey.reaction_interval": "none",
}
#: Keys added with the readings that are not readings themselves.
ADDED_KEYS: dict[str, Any] = {"guidance.xi_time": 0.05, "sampling.N_scale": "uniform"}


def readings_of(config: Mapping[str, Any]) -> dict[str, str]:
    """The readings of a resolved config (`Scenario.resolved()`), as text.

    A key the config lacks is shown with the value it ran implicitly, marked so.
    """
    out = {}
    for key, before in READINGS.items():
        section, _, name = key.partition(".")
        value = config.get(section, {}).get(name)
        if value is None and key in OMITTED_AT_DEFAULT:
            value = OMITTED_AT_DEFAULT[key]
        out[key] = str(value) if value is not None else f"{before} (before the key existed)"
    return out


def evasion_of(config: Mapping[str, Any]) -> str:
    """The prey's evasion of a resolved config as text (`stoop info`, docs/model.md §7)."""
    prey, base = config.get("prey", {}), PreyMotion()
    tactic = prey.get("evasion", base.evasion)
    if tactic == "none":
        return "none (the paper's prey does not react to the falcon)"
    d = prey.get("detection_distance", base.detection_distance)
    delay = prey.get("evasion_delay", base.evasion_delay)
    text = f"{tactic}: detects the falcon within {d:g} m, evades {delay:g} s later"
    if tactic == "gambit":
        text += f", once within {prey.get('gambit_distance', base.gambit_distance):g} m"
    react = prey.get("reaction_interval")
    if react is not None:  # the evasion has its own clock (docs/model.md §7.1)
        text += (f"; the forcing reacts every {react:g} s until then, the evasive command "
                 "every step")
    return text + " (stoop's own rule)"


def _positive(key: str, value: Any, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(key, value, f"must be a finite number {bound}")


def _choice(key: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(key, value, f"one of {', '.join(allowed)}")


@dataclass(frozen=True)
class Guidance:
    """Falcon vision and guidance (MODEL §6, Eq 9-12)."""

    law: str = "ppn"  # [variant] ppn | tpn | pursuit | ppn_pursuit
    tau: float = 0.05  # differencing time and sample interval, s
    xi: float = 0.007  # visual error bound, rad
    chi: float = 0.0  # control error (MODEL §4.5, a reconstruction)
    delay: str = "sample_hold"  # [variant] sample_hold | continuous
    pursuit_gain: float = 0.0  # 1/s, pure-pursuit turn-rate gain (pursuit, ppn_pursuit)
    # [variant] rate_bounded | per_sample | direction_only | own_velocity (docs/model.md §6)
    vision_noise: str = "rate_bounded"
    xi_time: float = 0.05  # τ₀, s: the differencing time over which ξ is defined
    # [variant] aligned (samples at k τ) | random (at φ + k τ, φ ~ U(0, τ) per engagement)
    sample_phase: str = "aligned"

    def __post_init__(self) -> None:
        _choice("guidance.law", self.law, GUIDANCE_LAWS)
        _choice("guidance.sample_phase", self.sample_phase, SAMPLE_PHASES)
        if self.sample_phase != "aligned" and self.delay != "sample_hold":
            raise ConfigError("guidance.sample_phase", self.sample_phase,
                              'aligned with guidance.delay = "continuous" (it has no '
                              "sampling clock)")
        _choice("guidance.delay", self.delay, DELAYS)
        _choice("guidance.vision_noise", self.vision_noise, VISION_NOISES)
        _positive("guidance.xi_time", self.xi_time)
        _positive("guidance.tau", self.tau, allow_zero=self.delay == "continuous")
        _positive("guidance.xi", self.xi, allow_zero=True)
        _positive("guidance.chi", self.chi, allow_zero=True)
        _positive("guidance.pursuit_gain", self.pursuit_gain, allow_zero=True)
        if self.xi > 1.0:
            raise ConfigError("guidance.xi", self.xi, "an angular error in rad, at most 1")


@dataclass(frozen=True)
class Flight:
    """Readings of the flight controller (docs/model.md §4), for both birds.

    Notes
    -----
    `mode_rule = "code"` (baseline): one lift L = min(L*, L_max) for both modes, L_max
    the Eq 19-21 limit, and the mode with the larger forward force flies. `"paper_text"`:
    flapping lift capped at L0, each mode its own lift, the lift closer to L* wins.
    `wing_area = "effective"` scales each bird's S_w by 2 l_w / b_max, the original
    code's "effective wing area" (0.65 falcon, 0.95 starling).
    """

    mode_rule: str = "code"  # [variant] code | paper_text
    wing_area: str = "table"  # [variant] table | effective
    roll_moment: str = "span"  # [variant] span | eq89 (docs/model.md §5)

    def __post_init__(self) -> None:
        _choice("flight.mode_rule", self.mode_rule, MODE_RULES)
        _choice("flight.wing_area", self.wing_area, WING_AREAS)
        _choice("flight.roll_moment", self.roll_moment, ROLL_MOMENTS)


@dataclass(frozen=True)
class PreyMotion:
    """Prey forcing function (MODEL §7, Eq 13-16, Table 3)."""

    motion: str = "jinking"  # straight | smooth | jinking
    c1: float = 0.7
    c2: float = 3.5
    c3: float = 0.13
    c4: float = 1.5
    c5: float = 0.008
    c6: float = 0.99
    c7: float = 1.6
    c8: float = 0.1
    c9: float = 20.0  # degrees
    # [variant] s between the prey's reactions: the forcing is evaluated at each and held
    # in between (docs/model.md §7); None: every step (the baseline)
    reaction_interval: float | None = None
    # stoop's own, not the paper (docs/model.md §7, docs/evasion.md): the prey detects the
    # falcon within detection_distance (m) and, evasion_delay (s) later, flies an evasive
    # command at its lift limit instead of its forcing; "gambit" turns only once the falcon
    # is also within gambit_distance (m). "none" (the paper): no reaction to the falcon.
    evasion: str = "none"  # none | break | dive | gambit
    detection_distance: float = 50.0
    evasion_delay: float = 0.076  # the starling's reaction time (Hemelrijk et al. 2015)
    gambit_distance: float = 10.0

    def __post_init__(self) -> None:
        _choice("prey.motion", self.motion, PREY_MOTIONS)
        if self.reaction_interval is not None:
            _positive("prey.reaction_interval", self.reaction_interval)
        _choice("prey.evasion", self.evasion, EVASIONS)
        _positive("prey.detection_distance", self.detection_distance, allow_zero=True)
        _positive("prey.evasion_delay", self.evasion_delay, allow_zero=True)
        _positive("prey.gambit_distance", self.gambit_distance)
        for k in ("c1", "c2", "c3", "c4", "c6", "c7", "c9"):
            _positive(f"prey.{k}", getattr(self, k), allow_zero=True)
        if not (isinstance(self.c5, (int, float)) and 0.0 <= self.c5 <= 1.0):
            raise ConfigError("prey.c5", self.c5, "a per-step probability in [0, 1]")
        if not (isinstance(self.c8, (int, float)) and 0.0 <= self.c8 <= 1.0):
            raise ConfigError("prey.c8", self.c8, "a mixing weight in [0, 1]")
        if not self.c9 <= 90.0:
            raise ConfigError("prey.c9", self.c9, "an elevation bound in degrees, at most 90")


@dataclass(frozen=True)
class Integration:
    """Time stepping (MODEL §2)."""

    dt: float = 1e-4  # s
    t_max: float = 40.0  # s
    # range-adaptive step (docs/model.md §2): dt_far while the birds are at least
    # switch_distance apart, dt from the first step closer than that on; None: fixed dt
    dt_far: float | None = None  # s
    switch_distance: float = 50.0  # m (from the pilot: 6.4x fewer jinking steps)

    def __post_init__(self) -> None:
        _positive("integration.dt", self.dt)
        _positive("integration.t_max", self.t_max)
        if self.dt > self.t_max:
            raise ConfigError("integration.dt", self.dt, f"must be <= t_max = {self.t_max}")
        if self.t_max / self.dt > 2**40:
            raise ConfigError("integration.dt", self.dt, "too many steps (t_max/dt > 2**40)")
        _positive("integration.switch_distance", self.switch_distance)
        if self.dt_far is not None:
            _positive("integration.dt_far", self.dt_far)
            if not self.dt <= self.dt_far <= self.t_max:
                raise ConfigError(
                    "integration.dt_far", self.dt_far, f"in [dt = {self.dt}, t_max = {self.t_max}]"
                )

    @property
    def adaptive(self) -> bool:
        """Whether the range-adaptive step is on (dt_far given and coarser than dt)."""
        return self.dt_far is not None and self.dt_far != self.dt


@dataclass(frozen=True)
class Termination:
    """End conditions (MODEL §8)."""

    catch_radius: float = 0.2  # m
    near_miss_radius: float = 5.0  # m
    near_miss_angle: float = 45.0  # degrees, blind cone half-angle about -e_x'
    rule: str = "cone"  # [variant] cone (paper) | original (original code)
    original_exit_radius: float = 10.0  # m, only for rule = "original"

    def __post_init__(self) -> None:
        _positive("termination.catch_radius", self.catch_radius)
        _positive("termination.near_miss_radius", self.near_miss_radius)
        _choice("termination.rule", self.rule, NEAR_MISS_RULES)
        _positive("termination.original_exit_radius", self.original_exit_radius)
        if not (0.0 < self.near_miss_angle <= 180.0):
            raise ConfigError("termination.near_miss_angle", self.near_miss_angle, "in (0, 180]")
        if self.near_miss_radius <= self.catch_radius:
            raise ConfigError(
                "termination.near_miss_radius",
                self.near_miss_radius,
                f"must exceed catch_radius = {self.catch_radius}",
            )


@dataclass(frozen=True)
class Start:
    """Initial speeds (MODEL §8); a heading error only for closed-form checks."""

    falcon_speed: float = 16.0  # m/s
    prey_speed: float = 11.0  # m/s
    heading_error: float = 0.0  # rad, yaw of the falcon's initial velocity off the line of sight

    def __post_init__(self) -> None:
        _positive("start.falcon_speed", self.falcon_speed)
        _positive("start.prey_speed", self.prey_speed)
        if not (
            isinstance(self.heading_error, (int, float)) and abs(self.heading_error) < math.pi
        ):
            raise ConfigError("start.heading_error", self.heading_error, "a number in (-pi, pi)")


@dataclass(frozen=True)
class Model:
    """Everything one engagement needs besides its strategy and seed.

    Notes
    -----
    `dynamics = "ideal"` applies the falcon's commanded acceleration exactly, normal
    to its velocity, at constant speed, with no gravity, aerodynamics or roll (the
    point mass of missile-guidance theory). `target` replaces the prey by a
    stationary point or one moving at `target_velocity` (closed-form checks).
    """

    falcon: Species = FALCON
    prey: Species = STARLING
    guidance: Guidance = field(default_factory=Guidance)
    flight: Flight = field(default_factory=Flight)
    prey_motion: PreyMotion = field(default_factory=PreyMotion)
    integration: Integration = field(default_factory=Integration)
    termination: Termination = field(default_factory=Termination)
    start: Start = field(default_factory=Start)
    atmosphere: Atmosphere = field(default_factory=Atmosphere)
    dynamics: str = "full"
    target: str = "prey"
    target_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust_drag: bool = True  # False: forward force 0 (lift and gravity only; energy checks)

    def __post_init__(self) -> None:
        if not isinstance(self.thrust_drag, bool):
            raise ConfigError("model.thrust_drag", self.thrust_drag, "true or false")
        _choice("model.dynamics", self.dynamics, DYNAMICS)
        _choice("model.target", self.target, TARGETS)
        tv = self.target_velocity
        if len(tv) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in tv):
            raise ConfigError("model.target_velocity", tv, "three finite numbers [vx, vy, vz]")
        if self.target == "stationary" and any(x != 0.0 for x in tv):
            raise ConfigError(
                "model.target_velocity", list(tv),
                '[0, 0, 0] for target = "stationary" (use target = "constant_velocity")',
            )
        if self.prey_motion.evasion != "none" and self.target != "prey":
            raise ConfigError("prey.evasion", self.prey_motion.evasion,
                              'none unless model.target = "prey" (only a prey evades)')
        self._check_adaptive_step()

    def _check_adaptive_step(self) -> None:
        """The range-adaptive step keeps the guidance samples at exactly k τ (MODEL §2, §6)."""
        it, g = self.integration, self.guidance
        if it.dt_far is None:
            return
        for name, step in (("dt_far", it.dt_far), ("dt", it.dt)):
            k = g.tau / step
            if abs(k - round(k)) > 1e-9 * max(1.0, k):
                raise ConfigError(
                    f"integration.{name}", step,
                    f"a step that divides guidance.tau = {g.tau} s (τ/{name} = {k:.6g} is not "
                    "an integer), so guidance samples stay at k τ",
                )
        if self.prey_motion.c5 >= 1.0:
            raise ConfigError("integration.dt_far", it.dt_far, "not with prey.c5 = 1 (a jink "
                              "every step depends on the step); remove dt_far")
        react = self.prey_motion.reaction_interval
        if react is not None and react < it.dt_far:
            # the prey would react every coarse step and every Δ on the fine one: the
            # reading would change with the step, not be the interval it names
            raise ConfigError(
                "prey.reaction_interval", react,
                f"at least integration.dt_far = {it.dt_far} s (a shorter interval would "
                "follow the coarse step); remove dt_far or lengthen the interval",
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (provenance, hashing)."""
        return asdict(self)

    def flown_species(self) -> tuple[Species, Species]:
        """(falcon, prey) as the kernel flies them: `flight.wing_area` applied."""
        if self.flight.wing_area == "table":
            return self.falcon, self.prey
        return tuple(  # type: ignore[return-value]
            s.with_overrides(S_w=s.S_w * 2.0 * s.l_w / s.b_max) for s in (self.falcon, self.prey)
        )

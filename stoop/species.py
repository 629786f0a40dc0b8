"""Bird morphology (paper Table 4, docs/model.md §3) as frozen data, packed for the kernel.

A `Species` holds the Table 4 values; `pack_species` turns it into the float64 array
the @njit code reads through the named indices below (derived constants included, so
nothing is recomputed per step).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from stoop.codes import FRICTION_CODES
from stoop.errors import ConfigError

G = 9.81  # m/s², MODEL §1
RHO = 1.2  # kg/m³, MODEL §1
MU = 1.8e-5  # Pa s, MODEL §1 (Blasius variant only)



@dataclass(frozen=True)
class Species:
    """Morphology of one bird (Table 4); every field may be overridden by a scenario.

    Notes
    -----
    `b_min` defaults to b_max - 2 l_w (MODEL §3). `load_factor_cap` and
    `roll_acc_cap` are the caps of the paper's mechanism experiments (inf = none):
    lift is limited to cap·m·g in both modes, roll acceleration to the cap.
    """

    name: str
    f: float  # wingbeat frequency, Hz
    l_w: float  # wing length, m
    b_max: float  # wing span, m
    m: float  # body mass, kg
    m_w: float  # wing mass, kg
    I_b: float  # body roll inertia, kg m²
    I_wing: float  # wing inertia about the shoulder, kg m²
    J: float  # wing first moment, kg m
    S_w: float  # wing area, m²
    AR: float  # aspect ratio (flapping)
    theta: float  # stroke amplitude, rad
    S_b: float  # frontal body area, m²
    c_body: float  # body drag coefficient
    c_fric: float  # friction drag coefficient
    v_thresh: float  # torque threshold speed, m/s
    cl_max: float  # maximum lift coefficient
    b_min: float | None = None  # minimum span, m [variant]
    friction: str = "constant"  # "constant" | "blasius" [variant]
    load_factor_cap: float = math.inf  # maximum L/(m g), mechanism experiments
    roll_acc_cap: float = math.inf  # maximum roll acceleration, rad/s²

    def __post_init__(self) -> None:
        for f_ in fields(self):
            if f_.name in ("name", "friction", "b_min"):
                continue
            v = getattr(self, f_.name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not v > 0:
                raise ConfigError(f"species.{self.name}.{f_.name}", v, "must be a number > 0")
        if self.friction not in FRICTION_CODES:
            raise ConfigError(
                f"species.{self.name}.friction", self.friction, f"one of {sorted(FRICTION_CODES)}"
            )
        if self.b_min is not None and not (0 <= self.b_min < self.b_max):
            raise ConfigError(
                f"species.{self.name}.b_min", self.b_min, f"must be in [0, b_max={self.b_max})"
            )
        if self.span_min < 0:
            raise ConfigError(
                f"species.{self.name}.b_min",
                self.span_min,
                "b_max - 2 l_w is negative; give b_min explicitly",
            )

    @property
    def span_min(self) -> float:
        """Minimum span b_min (MODEL §3)."""
        return self.b_max - 2.0 * self.l_w if self.b_min is None else self.b_min

    def with_overrides(self, **kw: Any) -> Species:
        """A copy with some fields replaced (validated)."""
        return replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (for provenance)."""
        return asdict(self)


FALCON = Species(
    name="falcon", f=5.1, l_w=0.284, b_max=0.873, m=0.528, m_w=0.032, I_b=448.0e-6,
    I_wing=296.6e-6, J=2501.3e-6, S_w=89.7e-3, AR=8.49, theta=0.4 * math.pi, S_b=4.275e-3,
    c_body=0.14, c_fric=14e-3, v_thresh=16.5, cl_max=1.6,
)
STARLING = Species(
    name="starling", f=10.5, l_w=0.185, b_max=0.39, m=0.070, m_w=0.0037, I_b=15.65e-6,
    I_wing=14.55e-6, J=152.8e-6, S_w=24.14e-3, AR=6.40, theta=0.47 * math.pi, S_b=2.1e-3,
    c_body=0.24, c_fric=9.35e-3, v_thresh=11.62, cl_max=1.6,
)
BUILTIN: dict[str, Species] = {"falcon": FALCON, "starling": STARLING}

# Named indices into the packed species array (read by stoop.physics).
(
    S_M, S_SW, S_AR, S_SB, S_CBODY, S_CFRIC, S_VTHRESH, S_CLMAX, S_BMAX, S_BMIN, S_DB,
    S_L0, S_THRUST, S_IB, S_IWING, S_ICONST, S_IJ, S_FRICTION, S_LCAP, S_RCAP,
    S_RHO, S_G, S_MU, S_ARM0, S_ARM1,
) = range(25)
N_SPECIES_PARAMS = 25
#: The roll moment's span b0 + b1 φ at span fraction φ (docs/model.md §5), per reading:
#: "span" the bird's span b_min + Δb φ; "eq89" the paper's Eq 89, b_max φ (b_min = 0).
ROLL_MOMENTS = ("span", "eq89")


@dataclass(frozen=True)
class Atmosphere:
    """Gravity and air (MODEL §1)."""

    g: float = G
    rho: float = RHO
    mu: float = MU


def pack_species(
    s: Species, air: Atmosphere | None = None, roll_moment: str = "span"
) -> np.ndarray:
    """Pack a species and the derived constants of MODEL §3-5 into a float64 array.

    Notes
    -----
    L0 = 1.7 m g (MODEL §3); thrust T = (π³/16) ρ b_max² sin²(θ/2) f² l_w² (Eq 23);
    the φ-independent and φ-linear parts of the roll inertia of Eq 32/88; the roll
    moment's span b0 + b1 φ of `roll_moment` (`flight.roll_moment`, docs/model.md §5).
    """
    if roll_moment not in ROLL_MOMENTS:
        raise ValueError(f"roll_moment = {roll_moment!r}: one of {', '.join(ROLL_MOMENTS)}")
    air = air or Atmosphere()
    p = np.zeros(N_SPECIES_PARAMS)
    b_min = s.span_min
    p[S_M] = s.m
    p[S_SW] = s.S_w
    p[S_AR] = s.AR
    p[S_SB] = s.S_b
    p[S_CBODY] = s.c_body
    p[S_CFRIC] = s.c_fric
    p[S_VTHRESH] = s.v_thresh
    p[S_CLMAX] = s.cl_max
    p[S_BMAX] = s.b_max
    p[S_BMIN] = b_min
    p[S_DB] = s.b_max - b_min
    p[S_L0] = 1.7 * s.m * air.g
    p[S_THRUST] = (
        math.pi**3 / 16.0 * air.rho * s.b_max**2 * math.sin(0.5 * s.theta) ** 2 * s.f**2 * s.l_w**2
    )
    p[S_IB] = s.I_b
    p[S_IWING] = s.I_wing
    p[S_ICONST] = 0.25 * 0.098**2 * s.m**0.70 * s.m_w
    p[S_IJ] = 0.098 * s.m**0.35 * s.J
    p[S_FRICTION] = FRICTION_CODES[s.friction]
    p[S_LCAP] = s.load_factor_cap * s.m * air.g
    p[S_RCAP] = s.roll_acc_cap
    p[S_RHO] = air.rho
    p[S_G] = air.g
    p[S_MU] = air.mu
    # span: the same two numbers as S_BMIN, S_DB (the same arithmetic, the same bits)
    p[S_ARM0], p[S_ARM1] = (b_min, p[S_DB]) if roll_moment == "span" else (0.0, s.b_max)
    return p

"""The `[sensitivity]` table: which factors vary over which ranges, and the study's size.

A factor is a dotted config key (the TOML layout of stoop.config) with a range
``[low, high]`` of numbers, or a list of values for a reading (a categorical factor).
The default set is ±`spread` (50 %) of every Table 4 constant of both birds (the config's
own values, not the built-in ones), guidance τ and ξ, the prey forcing c1-c9 and the
start speeds, plus the two-valued readings the lanes kernel computes; ranges that ±50 %
would make impossible are bounded (`BOUNDS`). Every error is a ConfigError naming the
key, the value and what is allowed, raised before anything runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from stoop.config import Scenario
from stoop.errors import ConfigError
from stoop.model import Flight, Guidance, PreyMotion, Start, Termination
from stoop.paper import TABLE1
from stoop.species import Atmosphere, Species

METHODS = ("morris", "sobol")
TABLE = "sensitivity"

#: Sections a factor may come from, and their dataclass. [integration] is the fast path's
#: and [sampling] is replaced by the fixed strategy set, so neither may vary.
_SECTIONS: dict[str, type] = {
    "guidance": Guidance, "prey": PreyMotion, "flight": Flight, "start": Start,
    "termination": Termination, "atmosphere": Atmosphere,
    "species.falcon": Species, "species.prey": Species,
}
_NOT_FACTORS = {"species.falcon.name", "species.prey.name", "start.heading_error"}

#: The Table 4 constants of a bird varied by default (the caps are inf: mechanism
#: experiments only). b_min is varied on its own (see `default_factors`).
SPECIES_CONSTANTS = ("f", "l_w", "b_max", "m", "m_w", "I_b", "I_wing", "J", "S_w", "AR",
                     "theta", "S_b", "c_body", "c_fric", "v_thresh", "cl_max")
#: Two-valued readings (docs/model.md, "Readings") in the lanes kernel's scope, the
#: baseline's value first. flight.mode_rule is left out: the lanes kernel does not compute
#: "paper_text", so half the points would run on the ~4x slower scalar kernel.
DEFAULT_READINGS: dict[str, tuple[str, str]] = {
    "guidance.delay": ("sample_hold", "continuous"),
    "guidance.vision_noise": ("rate_bounded", "per_sample"),
    "termination.rule": ("cone", "original"),
    "flight.wing_area": ("table", "effective"),
}
#: Physical bounds on the default ±spread ranges, by key suffix: (low, high, why).
BOUNDS: dict[str, tuple[float, float, str]] = {
    "prey.c5": (0.0, 1.0, "a per-step probability"),
    "prey.c6": (0.0, 1.0, "a fraction of the lift-limited acceleration a_max"),
    "prey.c8": (0.0, 1.0, "a mixing weight"),
    "prey.c9": (0.0, 90.0, "an elevation bound in degrees"),
    "theta": (0.0, math.pi, "a stroke amplitude: thrust ∝ sin²(θ/2) peaks at π"),
}
#: b_min's default range ends this far below the low end of b_max: the span must be
#: able to shrink (b_min < b_max, docs/model.md §3) at every corner of the box.
B_MIN_MARGIN = 0.95


@dataclass(frozen=True)
class Factor:
    """One varied input: a numeric range, or the values of a categorical factor.

    A categorical factor is sampled on [0, 1] and value k of n is taken on
    [k/n, (k+1)/n) (the last one on its closed end). A numeric one may be `quantum`-
    rounded (τ must be a whole number of steps on the fast path, docs/model.md §2).
    """

    key: str
    low: float = 0.0
    high: float = 1.0
    values: tuple[Any, ...] = ()
    quantum: float | None = None

    @property
    def categorical(self) -> bool:
        return bool(self.values)

    @property
    def bounds(self) -> list[float]:
        """The bounds SALib samples on."""
        return [0.0, 1.0] if self.categorical else [self.low, self.high]

    def value(self, x: float) -> Any:
        """The config value of a sampled coordinate x (within `bounds`)."""
        if self.categorical:
            n = len(self.values)
            return self.values[min(int(math.floor(x * n)), n - 1)]
        if self.quantum:
            q = self.quantum
            k = min(max(round(x / q), math.ceil(self.low / q - 1e-9)),
                    math.floor(self.high / q + 1e-9))
            return k * q
        return float(x)

    @property
    def centre(self) -> Any:
        """The value at the middle of the range (the first value of a reading)."""
        return self.values[0] if self.categorical else self.value(0.5 * (self.low + self.high))

    def resolved(self) -> dict[str, Any]:
        if self.categorical:
            return {"key": self.key, "values": list(self.values)}
        return {"key": self.key, "low": self.low, "high": self.high, "quantum": self.quantum}


@dataclass(frozen=True)
class StrategySet:
    """The fixed strategies every point runs (common random numbers).

    The N profile at the paper's jinking optimum (`high`) and at a low stoop (`low`, the
    model's own GAM optimum, README Table 1), from `azimuths` evenly spaced azimuths;
    engagement index = azimuth number, so every N, geometry and point meets the same prey
    and draws the same noise.
    """

    N: tuple[float, ...] = (1.2, 1.5, 2.0, 2.8, 4.0, 5.6)
    high: tuple[float, float] = (float(TABLE1["jinking"]["altitude"]),
                                 float(TABLE1["jinking"]["distance"]))
    low: tuple[float, float] = (281.0, 0.0)
    azimuths: int = 60

    def __post_init__(self) -> None:
        key = f"{TABLE}.strategies"
        if len(self.N) < 3 or any(not (_num(n) and n > 0) for n in self.N) or \
                list(self.N) != sorted(set(self.N)):
            raise ConfigError(f"{key}.N", list(self.N),
                              "at least 3 increasing navigation constants > 0")
        for name in ("high", "low"):
            g = getattr(self, name)
            if len(g) != 2 or not all(map(_num, g)) or g[1] < 0:
                raise ConfigError(f"{key}.{name}", list(g),
                                  "[altitude, distance] in m, distance >= 0")
        if not isinstance(self.azimuths, int) or isinstance(self.azimuths, bool) \
                or not 1 <= self.azimuths <= 100_000:
            raise ConfigError(f"{key}.azimuths", self.azimuths, "an integer in [1, 100000]")

    @property
    def size(self) -> int:
        """Engagements per point."""
        return 2 * len(self.N) * self.azimuths

    def resolved(self) -> dict[str, Any]:
        return {"N": list(self.N), "high": list(self.high), "low": list(self.low),
                "azimuths": self.azimuths}


@dataclass(frozen=True)
class Spec:
    """A sensitivity study: method, factors, design size, strategies, output directory.

    Morris: `trajectories` r, each of k + 1 points on a `levels`-level grid; SALib's μ*
    confidence intervals by `resamples` bootstrap resamples. Sobol: Saltelli's scheme
    with `samples` base samples (a power of 2), N (k + 2) points, first-order and total
    indices.
    """

    factors: tuple[Factor, ...]
    method: str = "morris"
    trajectories: int = 6
    levels: int = 4
    samples: int = 64
    seed: int = 0
    resamples: int = 1000
    strategies: StrategySet = field(default_factory=StrategySet)
    out: str = "sensitivity"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"{TABLE}.method", self.method, f"one of {', '.join(METHODS)}")
        for name, lo in (("trajectories", 2), ("levels", 2), ("samples", 2), ("resamples", 10)):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= 1_000_000:
                raise ConfigError(f"{TABLE}.{name}", v, f"an integer in [{lo}, 1000000]")
        if self.levels % 2:
            raise ConfigError(f"{TABLE}.levels", self.levels,
                              "an even number (Morris steps of levels/(2(levels-1)))")
        if self.samples & (self.samples - 1):
            raise ConfigError(f"{TABLE}.samples", self.samples,
                              "a power of 2 (Sobol sequences lose balance otherwise)")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ConfigError(f"{TABLE}.seed", self.seed, "an integer >= 0")
        if not self.factors:
            raise ConfigError(f"{TABLE}.parameters", [], "at least one factor")
        keys = [f.key for f in self.factors]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ConfigError(f"{TABLE}.parameters", dup[0], "each factor once")

    def centre(self) -> dict[str, Any]:
        """Every factor at its `Factor.centre`."""
        return {f.key: f.centre for f in self.factors}

    @property
    def names(self) -> list[str]:
        return [f.key for f in self.factors]

    @property
    def group(self) -> int:
        """Points per Morris trajectory (k + 1) or per Sobol base sample (k + 2)."""
        k = len(self.factors)
        return k + 1 if self.method == "morris" else k + 2

    @property
    def n_points(self) -> int:
        n = self.trajectories if self.method == "morris" else self.samples
        return n * self.group

    def problem(self) -> dict[str, Any]:
        """The SALib problem dict."""
        return {"num_vars": len(self.factors), "names": self.names,
                "bounds": [f.bounds for f in self.factors]}

    def resolved(self) -> dict[str, Any]:
        """What the design and results depend on (hashed; `out` left out)."""
        d: dict[str, Any] = {"method": self.method, "seed": self.seed,
                             "resamples": self.resamples,
                             "factors": [f.resolved() for f in self.factors],
                             "strategies": self.strategies.resolved()}
        if self.method == "morris":
            d.update(trajectories=self.trajectories, levels=self.levels)
        else:
            d["samples"] = self.samples
        return d


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def factor_keys() -> dict[str, str]:
    """Every key a factor may name -> "number" or "reading"."""
    out = {}
    for section, cls in _SECTIONS.items():
        for f in fields(cls):
            key = f"{section}.{f.name}"
            if key in _NOT_FACTORS:
                continue
            ann = str(f.type).replace(" ", "")
            out[key] = "reading" if ann == "str" else "number"
    return out


def _section_value(scenario: Scenario, key: str) -> Any:
    """The base scenario's value of a factor key (b_min: its resolved span)."""
    m = scenario.model
    section, _, name = key.rpartition(".")
    obj = {"guidance": m.guidance, "prey": m.prey_motion, "flight": m.flight, "start": m.start,
           "termination": m.termination, "atmosphere": m.atmosphere,
           "species.falcon": m.falcon, "species.prey": m.prey}[section]
    if name == "b_min":
        return obj.span_min
    return getattr(obj, name)


def _bounded(key: str, lo: float, hi: float) -> tuple[float, float]:
    b = BOUNDS.get(key) or BOUNDS.get(key.rpartition(".")[2])
    if b is None:
        return lo, hi
    return max(lo, b[0]), min(hi, b[1])


def default_factors(base: Scenario, spread: float = 0.5, quantum: float | None = None
                    ) -> list[Factor]:
    """The default factor set around the base scenario's values (module docstring).

    b_min, which the model derives as b_max - 2 l_w, is given explicitly at every point and
    varied as a factor of its own: with b_max and l_w varied independently by ±50 % the
    derived value would go negative (the starling's is 2 cm). Its range ends at
    `B_MIN_MARGIN` of b_max's low end.
    """
    if not (_num(spread) and 0.0 < spread < 1.0):
        raise ConfigError(f"{TABLE}.spread", spread, "a relative half-width in (0, 1)")

    def around(key: str) -> Factor:
        v = float(_section_value(base, key))
        lo, hi = _bounded(key, v * (1.0 - spread), v * (1.0 + spread))
        return Factor(key, lo, hi, quantum=quantum if key == "guidance.tau" else None)

    out: list[Factor] = []
    for role in ("falcon", "prey"):
        out += [around(f"species.{role}.{c}") for c in SPECIES_CONSTANTS]
        b = float(_section_value(base, f"species.{role}.b_min"))
        b_max_low = float(_section_value(base, f"species.{role}.b_max")) * (1.0 - spread)
        out.append(Factor(f"species.{role}.b_min", b * (1.0 - spread),
                          min(b * (1.0 + spread), B_MIN_MARGIN * b_max_low)))
    out += [around("guidance.tau"), around("guidance.xi")]
    out += [around(f"prey.c{i}") for i in range(1, 10)]
    out += [around("start.falcon_speed"), around("start.prey_speed")]
    for key, (a, b) in DEFAULT_READINGS.items():
        now = _section_value(base, key)  # the base's own value first
        out.append(Factor(key, values=(now, b if now == a else a)))
    return [f for f in out if f.categorical or f.low < f.high]


def _parse_factor(key: str, value: Any, kinds: Mapping[str, str], quantum: float | None
                  ) -> Factor:
    where = f"{TABLE}.parameters.{key}"
    if key not in kinds:
        section = key.rpartition(".")[0]
        near = [k for k in kinds if k.startswith(section + ".")] if section else []
        allowed = (f"unknown parameter; [{section}] allows {', '.join(near)}" if near else
                   "unknown parameter; a key of " + ", ".join(f"[{s}]" for s in _SECTIONS)
                   + " (not [integration]: the fast path's; not [sampling]: the strategy set)")
        raise ConfigError(where, value, allowed)
    if kinds[key] == "reading":
        if not (isinstance(value, list) and len(value) >= 2
                and all(isinstance(v, str) for v in value) and len(set(value)) == len(value)):
            raise ConfigError(where, value, "a reading: a list of at least 2 distinct values")
        return Factor(key, values=tuple(value))
    if not (isinstance(value, list) and len(value) == 2 and all(map(_num, value))):
        raise ConfigError(where, value, "[low, high] with two finite numbers")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise ConfigError(where, value, "low must be < high")
    q = quantum if key == "guidance.tau" else None
    if q and math.floor(hi / q + 1e-9) < math.ceil(lo / q - 1e-9):
        raise ConfigError(where, value, f"must hold a multiple of the step {q} s "
                          "(τ is a whole number of steps on the fast path)")
    return Factor(key, lo, hi, quantum=q)


_SPEC_KEYS = ("method", "trajectories", "levels", "samples", "seed", "resamples", "out",
              "spread", "defaults", "exclude", "parameters", "strategies", "fast")


def parse_spec(table: Mapping[str, Any], base: Scenario, quantum: float | None,
               overrides: Mapping[str, Any] | None = None) -> Spec:
    """A Spec from the `[sensitivity]` table of a config (CLI `overrides` by key).

    Keys: method, trajectories, levels, samples, seed, resamples, out, spread (default
    0.5), defaults (true: start from `default_factors`), exclude (default factors to drop),
    parameters (key -> range or values: adds a factor or replaces a default's range),
    strategies (a `StrategySet` table), fast (true: the validated fast step).
    """
    t = dict(table)
    for k, v in (overrides or {}).items():
        if v is None:
            continue
        head, _, sub = k.partition(".")
        if sub:  # e.g. strategies.azimuths: one key of a sub-table
            t[head] = {**_table_or_error(head, t.get(head, {})), sub: v}
        else:
            t[k] = v
    for k, v in t.items():
        if k not in _SPEC_KEYS:
            raise ConfigError(f"{TABLE}.{k}", v, f"unknown key; allowed: {', '.join(_SPEC_KEYS)}")
    kinds = factor_keys()
    defaults = t.get("defaults", True)
    if not isinstance(defaults, bool):
        raise ConfigError(f"{TABLE}.defaults", defaults, "true or false")
    factors = {f.key: f for f in (default_factors(base, t.get("spread", 0.5), quantum)
                                  if defaults else [])}
    exclude = t.get("exclude", [])
    if not isinstance(exclude, list) or not all(isinstance(x, str) for x in exclude):
        raise ConfigError(f"{TABLE}.exclude", exclude, "a list of parameter keys")
    for x in exclude:
        if x not in factors:
            raise ConfigError(f"{TABLE}.exclude", x, "not a default factor; the defaults are "
                              + ", ".join(factors))
        del factors[x]
    params = t.get("parameters", {})
    if not isinstance(params, dict):
        raise ConfigError(f"{TABLE}.parameters", params, "a table: key = [low, high]")
    for key, value in _flatten(params):
        factors[key] = _parse_factor(key, value, kinds, quantum)
    strat = t.get("strategies", {})
    if not isinstance(strat, dict):
        raise ConfigError(f"{TABLE}.strategies", strat, "a table (N, high, low, azimuths)")
    known = {f.name for f in fields(StrategySet)}
    for k, v in strat.items():
        if k not in known:
            raise ConfigError(f"{TABLE}.strategies.{k}", v,
                              f"unknown key; allowed: {', '.join(sorted(known))}")
    strategies = StrategySet(**{k: (tuple(v) if isinstance(v, list) else v)
                                for k, v in strat.items()})
    kw = {k: t[k] for k in ("method", "trajectories", "levels", "samples", "seed",
                            "resamples", "out") if k in t}
    if "out" in kw and not (isinstance(kw["out"], str) and kw["out"]):
        raise ConfigError(f"{TABLE}.out", kw["out"], "a directory path (string)")
    return Spec(factors=tuple(factors.values()), strategies=strategies, **kw)


def _table_or_error(key: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ConfigError(f"{TABLE}.{key}", v, "a table")
    return v


def _flatten(params: Mapping[str, Any], prefix: str = "") -> Sequence[tuple[str, Any]]:
    """Dotted keys of a parameters table: ``"guidance.tau" = ...`` and ``[...guidance]
    tau = ...`` both name guidance.tau."""
    out: list[tuple[str, Any]] = []
    for k, v in params.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flatten(v, key + ".")
        else:
            out.append((key, v))
    return out

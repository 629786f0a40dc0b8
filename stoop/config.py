"""Scenario configs: TOML -> a frozen `Scenario`, with every check (docs/model.md §2-9).

A scenario file maps onto `stoop.model.Model` section by section::

    name = "baseline-jinking"        # or inside [run]
    n = 1_000_000
    seed = 20180401
    chunk = 5000
    out = "results"

    [sampling]      N, altitude, distance, azimuth = [lo, hi]  (stoop.sampling.Ranges)
                    N_scale = "uniform" | "log"                (stoop.design.Design)
    [prey]          motion, c1..c9, reaction_interval, evasion,
                    detection_distance, evasion_delay,
                    gambit_distance                            (PreyMotion)
    [guidance]      law, tau, xi, chi, delay, pursuit_gain,
                    vision_noise, xi_time, sample_phase        (Guidance)
    [flight]        mode_rule, wing_area, roll_moment          (Flight)
    [integration]   dt, t_max, dt_far, switch_distance          (Integration)
    [termination]   catch_radius, near_miss_radius, ...        (Termination)
    [start]         falcon_speed, prey_speed                   (Start)
    [model]         dynamics, target, target_velocity          (Model)
    [atmosphere]    g, rho, mu                                 (Atmosphere)
    [species.falcon], [species.prey]  any Species field, plus `base` (a built-in
                    species to start from) and `load_factor_cap_at_speed`,
                    `roll_acc_cap_at_speed` (caps at the envelope value at that speed)
    [sensitivity]   the factors of `stoop sensitivity` (stoop.sensitivity.spec); not
                    part of the scenario, its resolved config or its hash

Every error is a `ConfigError` naming the key, the value and what is allowed, and is
raised before anything is written.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from stoop.design import Design
from stoop.errors import ConfigError
from stoop.kernels.scope import KERNELS, check_lanes_model, default_kernel
from stoop.model import (
    PREY_MOTIONS,
    Flight,
    Guidance,
    Integration,
    Model,
    PreyMotion,
    Start,
    Termination,
)
from stoop.sampling import Ranges
from stoop.species import BUILTIN, FALCON, STARLING, Atmosphere, Species

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 needs the tomli backport
    import tomli as tomllib

#: Where the shipped scenario files live (repository checkout).
CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"

RUN_KEYS = ("name", "n", "seed", "chunk", "out", "kernel")
SECTIONS = (
    "run", "sampling", "prey", "guidance", "flight", "integration", "termination", "start",
    "model", "atmosphere", "species",
    "sensitivity",  # read by `stoop sensitivity` (stoop.sensitivity); a sweep ignores it
)
SPECIES_ROLES = {"falcon": FALCON, "prey": STARLING}
CAP_AT_SPEED = {
    "load_factor_cap_at_speed": "load_factor_cap",
    "roll_acc_cap_at_speed": "roll_acc_cap",
}
MODEL_KEYS = ("dynamics", "target", "target_velocity")
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
MAX_N = 2**62
MAX_SEED = 2**63


@dataclass(frozen=True)
class Scenario:
    """One resolved sweep: what to run, how it is cut, where it goes.

    Attributes
    ----------
    name : str
        Scenario label, the `scenario=` partition value (letters, digits, ``._-``).
    n : int
        Number of engagements, index space [0, n).
    seed : int
        Scenario seed (MODEL §9).
    chunk : int
        Engagements per output file.
    out : Path
        Root of the results dataset.
    ranges : Ranges
        Sampling ranges of the attack strategy.
    design : Design
        How strategies are spread over the ranges (uniform or log-uniform N).
    model : Model
        Everything else one engagement needs.
    derived : dict
        Values computed while resolving (e.g. caps at a speed), for provenance.
    kernel : str
        The batch kernel, "scalar" or "lanes" (`[run] kernel`); "auto" (the default) is
        resolved at once to lanes where it computes the model, else scalar.
    kernel_default : bool
        Whether the kernel was chosen by default (not named by the config or a flag): a
        directory written with another kernel is then resumed with that one
        (stoop.sweep.settle_kernel) instead of refused. Not part of the config hash.
    kernel_note : str
        Why the default is the scalar kernel ("" otherwise).
    """

    name: str
    n: int
    seed: int
    chunk: int
    out: Path
    ranges: Ranges = field(default_factory=Ranges)
    model: Model = field(default_factory=Model)
    derived: Mapping[str, str] = field(default_factory=dict)
    design: Design = field(default_factory=Design)
    kernel: str = "auto"
    kernel_default: bool = False
    kernel_note: str = ""

    def __post_init__(self) -> None:
        if self.kernel == "auto":
            kernel, why = default_kernel(self.model)
            object.__setattr__(self, "kernel", kernel)
            object.__setattr__(self, "kernel_default", True)
            object.__setattr__(self, "kernel_note", why or "")
        if self.kernel not in KERNELS:
            raise ConfigError("run.kernel", self.kernel,
                              f"one of {', '.join(KERNELS)} (or leave it out: the default)")
        if self.kernel == "lanes":  # refuse what it does not compute before any run starts
            check_lanes_model(self.model)
        self.design.check(self.ranges)
        _check_int("n", self.n, 1, MAX_N)
        _check_int("seed", self.seed, 0, MAX_SEED - 1)
        _check_int("chunk", self.chunk, 1, MAX_N)
        if not isinstance(self.name, str) or not _NAME_RE.match(self.name):
            raise ConfigError(
                "name", self.name, "letters, digits, '.', '_' or '-', starting with a letter/digit"
            )

    @property
    def n_chunks(self) -> int:
        """Number of chunks of the index space."""
        return -(-self.n // self.chunk)

    @property
    def labels(self) -> dict[str, str]:
        """Hive partition labels, in layout order (scenario, prey, tau, xi, chi[, round])."""
        g = self.model.guidance
        return {
            "scenario": self.name,
            "prey": self.model.prey_motion.motion,
            "tau": _label(g.tau),
            "xi": _label(g.xi),
            "chi": _label(g.chi),
            # an adaptive round is its own sub-dataset (stoop.adaptive)
            **({} if self.design.adaptive is None
               else {"round": str(self.design.adaptive.round)}),
        }

    @property
    def partition(self) -> Path:
        """Relative partition directory ``scenario=../prey=../tau=../xi=../chi=..``."""
        return Path(*(f"{k}={v}" for k, v in self.labels.items()))

    def resolved(self) -> dict[str, Any]:
        """The fully resolved config in the TOML layout (JSON-safe; inf as "inf")."""
        m = self.model
        d: dict[str, Any] = {
            "run": {
                "name": self.name, "n": self.n, "seed": self.seed, "chunk": self.chunk,
                "out": str(self.out),
            },
            "sampling": {**{k: list(getattr(self.ranges, k)) for k in _field_names(Ranges)},
                         **self.design.resolved()},
            "prey": _unless_default(m.prey_motion),
            "guidance": _unless_default(m.guidance),
            "flight": _unless_default(m.flight),
            "integration": _integration(m),
            "termination": dataclasses.asdict(m.termination),
            "start": dataclasses.asdict(m.start),
            "model": {"dynamics": m.dynamics, "target": m.target,
                      "target_velocity": list(m.target_velocity)},
            "atmosphere": dataclasses.asdict(m.atmosphere),
            "species": {"falcon": m.falcon.to_dict(), "prey": m.prey.to_dict()},
            "derived": dict(self.derived),
        }
        if self.kernel != "scalar":  # only then: configs without the key keep their hash
            d["run"]["kernel"] = self.kernel
        return _json_safe(d)

    def config_hash(self) -> str:
        """SHA-256 of the resolved config without `run.out` (what the results depend on)."""
        d = self.resolved()
        del d["run"]["out"]
        return hashlib.sha256(canonical_json(d).encode()).hexdigest()


def rows_hash(resolved: Mapping[str, Any]) -> str:
    """SHA-256 of a resolved config without `run.out`, `run.n` and `run.chunk`.

    Row i depends on everything else and on i alone (MODEL §9), so two configs with the
    same rows hash give the same row i: a directory of the same rows hash and chunk size
    can be extended to a larger n (`stoop.store`).
    """
    d = json.loads(json.dumps(resolved))
    for key in ("out", "n", "chunk"):
        d.get("run", {}).pop(key, None)
    return hashlib.sha256(canonical_json(d).encode()).hexdigest()


#: Keys of a section that enter the resolved config only when set away from their default,
#: so that configs written before the keys existed keep their hash (stoop.model,
#: OMITTED_AT_DEFAULT: what a config without them ran).
_OMITTED_AT_DEFAULT = {
    PreyMotion: ("reaction_interval", "evasion", "detection_distance", "evasion_delay",
                 "gambit_distance"),
    Guidance: ("sample_phase",),
    Flight: ("roll_moment",),
}


def _unless_default(part: Any) -> dict[str, Any]:
    """A model section as a dict, its `_OMITTED_AT_DEFAULT` keys only when not default."""
    d = dataclasses.asdict(part)
    defaults = type(part)()
    for k in _OMITTED_AT_DEFAULT[type(part)]:
        if getattr(part, k) == getattr(defaults, k):
            del d[k]
    return d


def _integration(m: Model) -> dict[str, Any]:
    """[integration] as resolved; the adaptive-step keys only when it is on, so that the
    configs of every fixed-step run keep the hash they had before the keys existed."""
    d = dataclasses.asdict(m.integration)
    if m.integration.dt_far is None:
        del d["dt_far"], d["switch_distance"]
    return d


def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no NaN/inf) used for hashing and metadata."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _label(x: float) -> str:
    return repr(float(x))


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)  # "inf", "-inf", "nan"
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def _field_names(cls: type) -> list[str]:
    return [f.name for f in fields(cls)]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_int(key: str, v: Any, lo: int, hi: int) -> None:
    if not isinstance(v, int) or isinstance(v, bool):
        raise ConfigError(key, v, f"an integer in [{lo}, {hi}] (TOML: write 1000000 or 1_000_000)")
    if not lo <= v <= hi:
        raise ConfigError(key, v, f"an integer in [{lo}, {hi}]")


def _coerce(key: str, value: Any, annotation: str) -> Any:
    """Check `value` against a dataclass field annotation (a string: future annotations)."""
    ann = annotation.replace(" ", "")
    if ann in ("float", "float|None"):
        if ann == "float|None" and value is None:
            return None
        if value == "inf":  # as written by Scenario.resolved()
            return math.inf
        if not _is_number(value):
            raise ConfigError(key, value, f"a number, not {type(value).__name__}")
        return float(value)
    if ann == "int":
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(key, value, f"an integer, not {type(value).__name__}")
        return value
    if ann == "str":
        if not isinstance(value, str):
            raise ConfigError(key, value, f"a string, not {type(value).__name__}")
        return value
    if ann.startswith("tuple[float"):
        size = ann.count("float")
        if not isinstance(value, list) or len(value) != size or not all(map(_is_number, value)):
            shape = "[low, high]" if size == 2 else f"a list of {size} numbers"
            raise ConfigError(key, value, f"{shape} with {size} finite numbers")
        return tuple(float(x) for x in value)
    raise AssertionError(f"unhandled annotation {annotation!r} for {key}")  # pragma: no cover


def _table(key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(key, value, "a table (a [section] in TOML)")
    return value


def _kwargs(cls: type, section: str, table: Mapping[str, Any], skip: tuple[str, ...] = ()):
    """Typed keyword arguments for `cls` from a TOML table; unknown keys rejected."""
    known = {f.name: f for f in fields(cls) if f.name not in skip}
    out = {}
    for k, v in table.items():
        key = f"{section}.{k}"
        if k not in known:
            raise ConfigError(key, v, f"unknown key; allowed: {', '.join(known)}")
        out[k] = _coerce(key, v, str(known[k].type))
    return out


def _species(
    role: str, table: Mapping[str, Any], air: Atmosphere, roll_moment: str = "span"
) -> tuple[Species, dict[str, str]]:
    """A species from a built-in base plus overrides (MODEL §3: species are data)."""
    section = f"species.{role}"
    table = dict(table)
    base_name = table.pop("base", SPECIES_ROLES[role].name)
    if base_name not in BUILTIN:
        raise ConfigError(f"{section}.base", base_name, f"one of {', '.join(BUILTIN)}")
    base = BUILTIN[base_name]
    caps = {k: table.pop(k) for k in list(table) if k in CAP_AT_SPEED}
    kw = _kwargs(Species, section, table)
    derived = {}
    try:
        sp = base.with_overrides(**kw)
        for k, speed in caps.items():
            target = CAP_AT_SPEED[k]
            key = f"{section}.{k}"
            if not _is_number(speed) or not math.isfinite(speed) or speed <= 0:
                raise ConfigError(key, speed, "a speed in m/s, a finite number > 0")
            if target in kw:
                raise ConfigError(key, speed, f"give either {k} or {target}, not both")
            from stoop import limits  # only the mechanism experiments need it

            fn = (
                limits.max_load_factor
                if target == "load_factor_cap"
                else (limits.max_roll_acceleration)
            )
            # The envelope of the uncapped bird: the cap is its level-flight value.
            uncapped = sp.with_overrides(load_factor_cap=math.inf, roll_acc_cap=math.inf)
            # the roll cap under the scenario's roll-moment reading (named unless "span")
            moment = {} if target != "roll_acc_cap" or roll_moment == "span" else {
                "roll_moment": roll_moment}
            value = float(fn(uncapped, float(speed), air, **moment))
            sp = sp.with_overrides(**{target: value})
            extra = "".join(f", {k}={v!r}" for k, v in moment.items())
            derived[f"{section}.{target}"] = (
                f"{fn.__name__}({sp.name}, {float(speed)!r}{extra}) = {value!r}"
            )
    except ConfigError as exc:
        # Species names its keys species.<name>.*; report them under the TOML section.
        k = exc.key.replace(f"species.{kw.get('name', base.name)}.", f"{section}.", 1)
        raise ConfigError(k, exc.value, exc.allowed) from None
    return sp, derived


def scenario_from_dict(raw: Mapping[str, Any], overrides: Mapping[str, Any] | None = None
                       ) -> Scenario:
    """Build and check a Scenario from a parsed TOML document.

    Parameters
    ----------
    raw : mapping
        The parsed TOML (run keys at top level or in ``[run]``).
    overrides : mapping, optional
        Dotted keys replacing values of the file (the CLI flags): ``n``, ``seed``,
        ``chunk``, ``out``, ``name``, ``prey.motion``, or any ``section.key``.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        For an unknown key, a wrong type, an out-of-range or reversed range, ...
    """
    raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    run: dict[str, Any] = dict(_table("run", raw.pop("run", {})))
    for k in list(raw):
        if k in RUN_KEYS:
            if k in run:
                raise ConfigError(k, raw[k], "given both at top level and in [run]; keep one")
            run[k] = raw.pop(k)
        elif k not in SECTIONS:
            allowed = ", ".join(RUN_KEYS + SECTIONS)
            raise ConfigError(k, raw[k], f"unknown key or section; allowed: {allowed}")
    for k, v in (overrides or {}).items():
        if v is None:
            continue
        if k in RUN_KEYS:
            run[k] = v
        else:
            section, _, sub = k.partition(".")
            raw.setdefault(section, {})[sub] = v
    for k, v in run.items():
        if k not in RUN_KEYS:
            raise ConfigError(f"run.{k}", v, f"unknown key; allowed: {', '.join(RUN_KEYS)}")
    sec = {s: _table(s, raw.get(s, {})) for s in SECTIONS if s != "run"}

    sampling = dict(sec["sampling"])
    design = Design(**{k: sampling.pop(k) for k in _field_names(Design) if k in sampling})
    for k, v in sampling.items():  # name the design keys among the allowed ones too
        if k not in _field_names(Ranges):
            allowed = ", ".join([*_field_names(Ranges), "N_scale"])
            raise ConfigError(f"sampling.{k}", v, f"unknown key; allowed: {allowed}")
    ranges = Ranges(**_kwargs(Ranges, "sampling", sampling))
    prey_motion = PreyMotion(**_kwargs(PreyMotion, "prey", sec["prey"]))
    model_kw = _kwargs(Model, "model", sec["model"], skip=tuple(
        f for f in _field_names(Model) if f not in MODEL_KEYS))
    atmosphere = Atmosphere(**_kwargs(Atmosphere, "atmosphere", sec["atmosphere"]))
    for k in _field_names(Atmosphere):
        v = getattr(atmosphere, k)
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"atmosphere.{k}", v, "a finite number > 0")
    species_tab = sec["species"]
    flight = Flight(**_kwargs(Flight, "flight", sec["flight"]))
    derived: dict[str, str] = {}
    birds = {}
    for role, tab in species_tab.items():
        if role not in SPECIES_ROLES:
            raise ConfigError(f"species.{role}", tab, "species roles are falcon and prey")
    for role in SPECIES_ROLES:
        birds[role], d = _species(
            role, _table(f"species.{role}", species_tab.get(role, {})), atmosphere,
            flight.roll_moment,
        )
        derived.update(d)
    model = Model(
        falcon=birds["falcon"],
        prey=birds["prey"],
        guidance=Guidance(**_kwargs(Guidance, "guidance", sec["guidance"])),
        flight=flight,
        prey_motion=prey_motion,
        integration=Integration(**_kwargs(Integration, "integration", sec["integration"])),
        termination=Termination(**_kwargs(Termination, "termination", sec["termination"])),
        start=Start(**_kwargs(Start, "start", sec["start"])),
        atmosphere=atmosphere,
        **model_kw,
    )
    name = run.get("name", f"custom-{prey_motion.motion}")
    out = run.get("out", "results")
    if not isinstance(out, (str, Path)) or not str(out):
        raise ConfigError("out", out, "a directory path (string)")
    for k, default in (("n", 1000), ("seed", 0), ("chunk", 5000)):
        run.setdefault(k, default)
    return Scenario(
        name=name, n=run["n"], seed=run["seed"], chunk=run["chunk"], out=Path(out),
        ranges=ranges, model=model, derived=derived, design=design,
        kernel=run.get("kernel", "auto"),
    )


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read a TOML scenario file and apply CLI overrides.

    Parameters
    ----------
    path : str or Path
        The scenario file.
    overrides : mapping, optional
        See `scenario_from_dict`.

    Returns
    -------
    Scenario
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError("config", str(path), f"a readable TOML file ({exc.strerror})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", str(path), f"not valid TOML: {exc}") from None
    return scenario_from_dict(raw, overrides)


#: The validated range-adaptive step that `--fast` turns on (docs/model.md §2): dt_far
#: while the birds are at least switch_distance apart. Validated on the statistics the
#: paper optimises (docs/validation.md, benchmarks/results/adaptive_step.json).
FAST_STEP = {"integration.dt_far": 1e-3, "integration.switch_distance": 50.0}


def fast_scenario(scenario: Scenario) -> Scenario:
    """`scenario` on the validated range-adaptive step (`--fast`); ConfigError naming
    `--fast` and the reason where that step is not valid for it."""
    it = scenario.model.integration
    dt_far, switch = FAST_STEP.values()
    if it.dt >= dt_far:
        raise ConfigError("--fast", True, f"not with integration.dt = {it.dt} s: the step is "
                          f"already at least the fast step's dt_far = {dt_far} s")
    try:
        new = replace_integration(scenario, dt_far=dt_far, switch_distance=switch)
    except ConfigError as exc:
        raise ConfigError("--fast", True, f"not valid for this scenario: {exc}") from None
    return new


def replace_integration(scenario: Scenario, **changes: Any) -> Scenario:
    """The scenario with [integration] keys changed, checked as a config would be."""
    m = scenario.model
    model = dataclasses.replace(m, integration=dataclasses.replace(m.integration, **changes))
    kernel = "auto" if scenario.kernel_default else scenario.kernel
    return dataclasses.replace(scenario, model=model, kernel=kernel)


def with_overrides(scenario: Scenario, overrides: Mapping[str, Any],
                   rechoose_kernel: bool = True) -> Scenario:
    """`scenario` with dotted-key overrides (``"species.prey.f"``, ``"guidance.tau"``),
    rebuilt from its resolved config so that every check runs; with `rechoose_kernel`, a
    default kernel is chosen afresh for the new model (lanes where it computes it),
    otherwise the scenario's kernel is kept."""
    raw = scenario.resolved()
    raw.pop("derived", None)
    if rechoose_kernel and scenario.kernel_default:
        raw["run"].pop("kernel", None)
    for k, v in overrides.items():
        *path, key = k.split(".")
        table = raw
        for part in path:
            table = table.setdefault(part, {})
        table[key] = v
    return scenario_from_dict(raw)


#: The run keys of the shipped baselines (configs/baseline-<prey>.toml).
BASELINE_RUN = {"n": 1_000_000, "seed": 20180401, "chunk": 5000, "out": "results"}


def baseline_path(prey: str) -> Path | None:
    """The shipped baseline config of a prey motion, or None outside a checkout.

    Looks in the checkout's ``configs/`` and then in ``./configs``.
    """
    if prey not in PREY_MOTIONS:
        raise ConfigError("prey.motion", prey, f"one of {', '.join(PREY_MOTIONS)}")
    for d in (CONFIG_DIR, Path.cwd() / "configs"):
        path = d / f"baseline-{prey}.toml"
        if path.is_file():
            return path
    return None


#: What a scenario may change and still be the paper's baseline of its prey (Table 1):
#: the run keys, the step (`--fast`, the -fast presets) and values derived from the rest.
_NOT_A_READING = (("run",), ("derived",), ("integration", "dt_far"),
                  ("integration", "switch_distance"))


def paper_baseline_prey(resolved: Mapping[str, Any]) -> str | None:
    """The prey motion whose Table 1 baseline a resolved config is, or None: the same
    ranges, model, readings and species as configs/baseline-<prey>.toml, whatever its
    name, run keys or step (so `-fast` presets and `--fast` runs are baselines too)."""
    prey = resolved.get("prey", {}).get("motion")
    if prey not in PREY_MOTIONS:
        return None

    def strip(d: Mapping[str, Any]) -> dict[str, Any]:
        d = json.loads(json.dumps(d))
        for path in _NOT_A_READING:
            where = d
            for key in path[:-1]:
                where = where.get(key, {})
            where.pop(path[-1], None)
        return d

    try:
        base = baseline_scenario(prey).resolved()
    except ConfigError:
        return None
    return prey if strip(resolved) == strip(base) else None


def baseline_scenario(prey: str, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """The paper's baseline optimisation for a prey motion (the `--prey` short form).

    Reads ``configs/baseline-<prey>.toml`` when present; an installed stoop without the
    checkout builds the same scenario from the docs/model.md defaults (the tests check that
    both agree).
    """
    path = baseline_path(prey)
    if path is not None:
        return load_scenario(path, overrides)
    raw = {"name": f"baseline-{prey}", **BASELINE_RUN, "prey": {"motion": prey}}
    return scenario_from_dict(raw, overrides)

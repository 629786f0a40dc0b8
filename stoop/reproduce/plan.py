"""The study plan: which scenario files each study runs, at which n and chunk.

Each sweep study is a list of the shipped scenario files (``configs/*.toml``), run at
``n = scale`` (baselines) or ``n = scale * SECONDARY_FRACTION`` (the others) with
``chunk = min(1000, ceil(n / 10))``, so the same ``--scale`` always resolves the same
configs and a rerun resumes. The τ, ξ, χ of the baseline and of each robustness
scenario are read from those files (`fig6_params`), never written here again.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import cache
from pathlib import Path
from typing import Any

from stoop.config import CONFIG_DIR, Scenario, fast_scenario
from stoop.config import load_scenario as load_config
from stoop.errors import ConfigError

#: Study names, in the order the report lists them.
STUDIES = ("envelope", "convergence", "table1", "fig6", "mechanisms")


#: Scenario files (stems under configs/) of each sweep study.
BASELINES = ("baseline-jinking", "baseline-smooth", "baseline-straight")


FIG6 = (
    "robust-tau-0.0001", "robust-tau-0.025", "robust-tau-0.1", "robust-tau-0.15",
    "robust-xi-0.014", "robust-xi-0.021", "robust-chi-0.001", "robust-chi-0.01",
)


MECHANISMS = (
    "mech-horizontal-112", "mech-cap-roll", "mech-cap-load", "mech-cap-both",
    "mech-horizontal-112-cap-both",
)


#: Scenarios each study needs; fig6 and mechanisms compare against baseline-jinking.
STUDY_SCENARIOS: dict[str, tuple[str, ...]] = {
    "envelope": (),
    "convergence": (),
    "table1": BASELINES,
    "fig6": ("baseline-jinking", *FIG6),
    "mechanisms": ("baseline-jinking", *MECHANISMS),
}


#: n of the robustness and mechanism scenarios as a fraction of --scale.
SECONDARY_FRACTION = 0.25


#: Largest chunk (engagements per file); smaller when n is small, see `chunk_for`.
MAX_CHUNK = 1000


#: The Fig 6 parameters, as `guidance` fields of the configs.
FIG6_KEYS = ("tau", "xi", "chi")


@cache
def _guidance(stem: str) -> dict[str, float]:
    g = load_config(configs_dir() / f"{stem}.toml").model.guidance
    return {k: float(getattr(g, k)) for k in FIG6_KEYS}


def base_params() -> dict[str, float]:
    """τ, ξ, χ of the baseline (``configs/baseline-jinking.toml``)."""
    return dict(_guidance("baseline-jinking"))


def fig6_params() -> dict[str, tuple[str, float]]:
    """Robustness scenario -> (the one parameter it changes, its value), from the configs.

    Raises
    ------
    ConfigError
        If a robustness config changes none, or more than one, of τ, ξ, χ.
    """
    base = base_params()
    out = {}
    for stem in FIG6:
        changed = {k: v for k, v in _guidance(stem).items() if v != base[k]}
        if len(changed) != 1:
            raise ConfigError(f"configs/{stem}.toml", changed, "exactly one of tau, xi, chi "
                              "differing from baseline-jinking")
        ((k, v),) = changed.items()
        out[stem] = (k, v)
    return out


def configs_dir() -> Path:
    """The shipped ``configs/`` folder of this checkout."""
    return CONFIG_DIR


def parse_only(only: Iterable[str] | None) -> tuple[str, ...]:
    """Validate ``--only`` values (comma lists allowed); all studies when empty.

    Raises
    ------
    ConfigError
        For an unknown study name.
    """
    names: list[str] = []
    for item in only or ():
        names += [s.strip() for s in str(item).split(",") if s.strip()]
    for s in names:
        if s not in STUDIES:
            raise ConfigError("--only", s, " | ".join(STUDIES))
    return tuple(s for s in STUDIES if s in names) if names else STUDIES


def n_for(stem: str, scale: int) -> int:
    """Engagements of scenario `stem` at `scale` (baselines get the full scale)."""
    if stem in BASELINES:
        return scale
    return max(1, int(round(scale * SECONDARY_FRACTION)))


def chunk_for(n: int) -> int:
    """Chunk size used for n engagements: at most MAX_CHUNK, at least 10 chunks if n allows."""
    return max(1, min(MAX_CHUNK, -(-n // 10)))


def resolve(
    stem: str, scale: int, out: Path, overrides: Mapping[str, Any] | None = None,
    fast: bool = False,
) -> Scenario:
    """The scenario of ``configs/<stem>.toml`` at `scale` into `out` (plus test overrides);
    with `fast`, on the validated range-adaptive step where it is valid (`fast_or_fixed`)."""
    n = n_for(stem, scale)
    ov: dict[str, Any] = {"n": n, "chunk": chunk_for(n), "out": str(out)}
    ov.update(overrides or {})
    sc = load_config(configs_dir() / f"{stem}.toml", ov)
    return fast_or_fixed(sc)[0] if fast else sc


def fast_or_fixed(sc: Scenario) -> tuple[Scenario, str | None]:
    """`sc` on the `--fast` step, or as it is with the reason where that step is not valid
    (e.g. τ = 0.1 ms, not a multiple of dt_far): (scenario, None or the reason)."""
    if sc.model.integration.adaptive:
        return sc, None
    try:
        return fast_scenario(sc), None
    except ConfigError as exc:
        return sc, f"{sc.name}: the fixed step ({exc.allowed})"


def check_scale(scale: int) -> None:
    """Raise ConfigError unless `scale` is a positive integer."""
    if isinstance(scale, bool) or not isinstance(scale, int) or scale < 1:
        raise ConfigError("--scale", scale, "an integer >= 1 (engagements per baseline scenario)")


"""The study plan: which scenario files each study runs, at which n and chunk.

Each sweep study is a list of the shipped scenario files (``configs/*.toml``), run at
``n = scale`` (the Table 1 baselines and the continuous-delay jinking baseline) or
``n = scale * SECONDARY_FRACTION`` (the others) with ``chunk = min(1000, ceil(n / 10))``,
so the same ``--scale`` always resolves the same configs and a rerun resumes. The τ, ξ, χ
of the baseline and of each robustness scenario are read from those files
(`fig6_params`), never written here again.

The ``paired`` study adds one *reference* scenario per Table 1 baseline,
``<baseline>-reference``: the baseline's config on the scalar kernel and the fixed step
(never ``--fast``), ``n = min(PAIRED_N, scale)``. Its rows pair with the first n rows of
the baseline's own directory (same seed, same strategies); when no other study needs the
baseline in full, ``paired`` runs only the baseline's chunks that hold those rows
(`chunk_limits`), the same files the full run writes.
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
STUDIES = ("envelope", "convergence", "table1", "continuous", "fig6", "mechanisms", "paired")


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


#: The jinking baseline under the continuous delay form (S3 Fig), and Fig 6a's τ rows so.
CONTINUOUS_BASELINE = "baseline-jinking-continuous"
FIG6_CONTINUOUS = (
    "robust-tau-0.0001-continuous", "robust-tau-0.025-continuous",
    "robust-tau-0.1-continuous", "robust-tau-0.15-continuous",
)


#: Scenarios run at the full --scale (the others get SECONDARY_FRACTION of it).
FULL_SCALE = (*BASELINES, CONTINUOUS_BASELINE)


#: The paired check's reference scenarios: a baseline's config, scalar kernel, fixed step.
REFERENCE_SUFFIX = "-reference"
PAIRED = tuple(f"{b}{REFERENCE_SUFFIX}" for b in BASELINES)
#: Engagements of the paired check (fewer when --scale is smaller).
PAIRED_N = 20_000


#: Scenarios each study needs; fig6, continuous and mechanisms compare against
#: baseline-jinking; paired needs the first rows of each baseline (`chunk_limits`).
STUDY_SCENARIOS: dict[str, tuple[str, ...]] = {
    "envelope": (),
    "convergence": (),
    "table1": BASELINES,
    "continuous": ("baseline-jinking", CONTINUOUS_BASELINE, *FIG6_CONTINUOUS),
    "fig6": ("baseline-jinking", *FIG6),
    "mechanisms": ("baseline-jinking", *MECHANISMS),
    "paired": (*BASELINES, *PAIRED),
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


def base_params(base: str = "baseline-jinking") -> dict[str, float]:
    """τ, ξ, χ of the baseline (``configs/baseline-jinking.toml``, or `base`)."""
    return dict(_guidance(base))


def fig6_params(stems: Iterable[str] = FIG6, base: str = "baseline-jinking",
                ) -> dict[str, tuple[str, float]]:
    """Robustness scenario -> (the one parameter it changes, its value), from the configs.

    Raises
    ------
    ConfigError
        If a robustness config changes none, or more than one, of τ, ξ, χ.
    """
    ref = base_params(base)
    out = {}
    for stem in stems:
        changed = {k: v for k, v in _guidance(stem).items() if v != ref[k]}
        if len(changed) != 1:
            raise ConfigError(f"configs/{stem}.toml", changed, "exactly one of tau, xi, chi "
                              f"differing from {base}")
        ((k, v),) = changed.items()
        out[stem] = (k, v)
    return out


def is_reference(stem: str) -> bool:
    """Whether `stem` is a paired check's reference scenario (`PAIRED`)."""
    return stem in PAIRED


def config_stem(stem: str) -> str:
    """The shipped config file a scenario is resolved from (a reference: its baseline's)."""
    return stem[: -len(REFERENCE_SUFFIX)] if is_reference(stem) else stem


def paired_n(scale: int) -> int:
    """Engagements of the paired check at `scale`."""
    return min(PAIRED_N, scale)


def needed(studies: Iterable[str]) -> list[str]:
    """The scenarios `studies` need, each once, in the report's order."""
    return list(dict.fromkeys(s for st in studies for s in STUDY_SCENARIOS[st]))


def chunk_limits(studies: Iterable[str], scale: int) -> dict[str, int]:
    """Scenario -> how many of its first chunks to run, for those not needed in full.

    A baseline needed by ``paired`` alone runs only the chunks that hold the rows its
    reference pairs with; any other study that needs it runs it all.
    """
    studies = tuple(studies)
    full = {s for st in studies if st != "paired" for s in STUDY_SCENARIOS[st]}
    out = {}
    if "paired" in studies:
        for b in BASELINES:
            if b not in full:
                n = paired_n(scale)
                out[b] = -(-n // chunk_for(n_for(b, scale)))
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
    """Engagements of scenario `stem` at `scale` (`FULL_SCALE` gets the full scale)."""
    if stem in FULL_SCALE:
        return scale
    if is_reference(stem):
        return paired_n(scale)
    return max(1, int(round(scale * SECONDARY_FRACTION)))


def chunk_for(n: int) -> int:
    """Chunk size used for n engagements: at most MAX_CHUNK, at least 10 chunks if n allows."""
    return max(1, min(MAX_CHUNK, -(-n // 10)))


def resolve(
    stem: str, scale: int, out: Path, overrides: Mapping[str, Any] | None = None,
    fast: bool = False,
) -> Scenario:
    """The scenario of ``configs/<stem>.toml`` at `scale` into `out` (plus test overrides);
    with `fast`, on the validated range-adaptive step where it is valid (`fast_or_fixed`).

    A reference scenario (`PAIRED`) is its baseline's config named `stem`, on the scalar
    kernel and the config's fixed step whatever `fast` says: it is the reference path.
    """
    n = n_for(stem, scale)
    ov: dict[str, Any] = {"n": n, "chunk": chunk_for(n), "out": str(out)}
    if is_reference(stem):
        ov.update(name=stem, kernel="scalar")
    ov.update(overrides or {})
    sc = load_config(configs_dir() / f"{config_stem(stem)}.toml", ov)
    return fast_or_fixed(sc)[0] if fast and not is_reference(stem) else sc


def sweep_command(stem: str, sc: Scenario) -> str | None:
    """The `stoop sweep` command that resolves to the same scenario as `resolve` (None for
    a reference scenario: `stoop sweep` has no option for its name)."""
    if is_reference(stem):
        return None
    parts = ["stoop sweep", f"configs/{stem}.toml"]
    if sc.model.integration.adaptive:
        parts.append("--fast")
    parts += ["--n", str(sc.n), "--chunk", str(sc.chunk), "--out", str(sc.out)]
    return " ".join(parts)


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


"""A config file with a `[sensitivity]` table -> a ready `Study` on the kernel.

The rest of the file is the base scenario, read as `stoop sweep` reads it, then put on
the validated fast step (`stoop.config.fast_scenario`) unless ``fast = false``; τ is
then rounded to whole steps of dt_far (the guidance samples stay at k τ, docs/model.md
§2).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stoop.config import Scenario, fast_scenario, scenario_from_dict
from stoop.errors import ConfigError
from stoop.sensitivity.evaluate import KernelEvaluator
from stoop.sensitivity.spec import TABLE, Spec, parse_spec
from stoop.sensitivity.study import Study

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 needs the tomli backport
    import tomli as tomllib


def read_toml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise ConfigError("config", str(path), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", str(path), f"not valid TOML: {exc}") from None


def base_and_spec(raw: Mapping[str, Any], overrides: Mapping[str, Any] | None = None
                  ) -> tuple[Scenario, Spec]:
    """The base scenario (fast step unless ``[sensitivity] fast = false``) and the spec."""
    table = raw.get(TABLE, {})
    if not isinstance(table, dict):
        raise ConfigError(TABLE, table, "a table ([sensitivity] in TOML)")
    fast = table.get("fast", True)
    if not isinstance(fast, bool):
        raise ConfigError(f"{TABLE}.fast", fast, "true or false")
    base = scenario_from_dict({k: v for k, v in raw.items() if k != TABLE})
    if fast:
        base = fast_scenario(base)
    it = base.model.integration
    quantum = it.dt_far if it.adaptive else it.dt
    return base, parse_spec(table, base, quantum, overrides)


def load_study(path: str | Path, overrides: Mapping[str, Any] | None = None,
               out: Path | None = None, threads: int | None = None) -> Study:
    """The study of a config file; `overrides` replace [sensitivity] keys (CLI flags)."""
    base, spec = base_and_spec(read_toml(path), overrides)
    return Study(spec, KernelEvaluator(base, spec.strategies, threads),
                 Path(out) if out is not None else Path(spec.out))

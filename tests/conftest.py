"""Shared fixtures: small models, always seeded."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

import stoop
from stoop.model import Guidance, Integration, Model, PreyMotion, Start
from tests.scenarios import write_tiny

REPO = Path(stoop.__file__).resolve().parent.parent


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """`stoop ARGS` in a real subprocess (exit codes, stderr), without SLURM variables."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    env.update(PYTHONPATH=str(REPO), COLUMNS="200")
    return subprocess.run(
        [sys.executable, "-c", "from stoop.cli import main; main()", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=120,
    )


def ideal_model(
    N_delay: str = "continuous", dt: float = 1e-4, t_max: float = 60.0, **start
) -> Model:
    """Point-mass PN pursuer, no noise, no delay: the missile-guidance textbook model."""
    return Model(
        dynamics="ideal",
        target="stationary",
        guidance=Guidance(tau=0.0, xi=0.0, delay=N_delay),
        integration=Integration(dt=dt, t_max=t_max),
        start=Start(**start) if start else Start(),
    )


@pytest.fixture
def tiny_scenario(tmp_path: Path) -> Callable[..., Path]:
    """Writes the tiny scenario of tests/scenarios.py as TOML, with overrides, and returns
    its path: ``tiny_scenario(n=480, seed=5, span=60.0)`` -> tmp_path/tiny.toml
    (``path=`` for another file)."""

    def write(span: float | None = None, path: Path | None = None, **overrides: Any) -> Path:
        return write_tiny(path or tmp_path / "tiny.toml", span, **overrides)

    return write


@pytest.fixture
def baseline() -> Model:
    return Model()


@pytest.fixture(params=["straight", "smooth", "jinking"])
def prey_model(request) -> Model:
    return Model(prey_motion=PreyMotion(motion=request.param))


def with_tmax(model: Model, t_max: float, dt: float | None = None) -> Model:
    it = model.integration
    return replace(model, integration=Integration(dt=dt or it.dt, t_max=t_max))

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


#: configs/baseline-jinking.toml in a 60 m box for 2 s at dt = 1e-3 (the scripts' tests:
#: a real jinking sweep in seconds)
SMALL_JINKING: dict[str, Any] = {
    "integration.t_max": 2.0, "integration.dt": 1e-3, "sampling.distance": [0.0, 60.0],
    "sampling.altitude": [0.0, 60.0]}


def load_script(name: str):
    """scripts/<name>.py as a module (scripts/ is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, REPO / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def small_jinking(tmp_path_factory) -> Path:
    """A results directory: 200 rows of SMALL_JINKING, chunks of 50 (read, never written)."""
    from stoop.config import load_scenario
    from stoop.sweep import Sweep

    out = tmp_path_factory.mktemp("small_jinking")
    sc = load_scenario(REPO / "configs" / "baseline-jinking.toml",
                       {"n": 200, "chunk": 50, "out": str(out), **SMALL_JINKING})
    for _ in Sweep(sc, threads=1).run():
        pass
    return out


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

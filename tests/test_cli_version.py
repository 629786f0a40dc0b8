"""`stoop --version`: the installed version, or the clone's stoop.__version__; exit 0."""

from __future__ import annotations

from importlib import metadata

import stoop
from stoop.cli import _app
from tests.conftest import cli


def _expected() -> str:
    try:
        return metadata.version("stoop")
    except metadata.PackageNotFoundError:
        return stoop.__version__


def test_version_prints_and_exits_0() -> None:
    r = cli("--version")  # a real process: the console script's exit code
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"stoop {_expected()}"
    assert r.stderr == ""


def test_version_without_installed_metadata_is_the_package_attribute(monkeypatch) -> None:
    def missing(name: str) -> str:
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(_app.metadata, "version", missing)
    assert _app.version() == stoop.__version__
    monkeypatch.setattr(_app.metadata, "version", lambda name: "9.9.9")
    assert _app.version() == "9.9.9"

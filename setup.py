"""Build hook: record the git commit a wheel was built from (stoop/_build.json).

`stoop.sweep.git_commit` asks git at run time; an installed copy (`pip install .` from a
clone) has no .git beside it, so it falls back to this file. Everything else about the
build is in pyproject.toml.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(
            ["git", "-C", str(Path(__file__).resolve().parent), *args],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None


class BuildPyWithCommit(build_py):
    """build_py that also writes stoop/_build.json into the build tree."""

    def run(self) -> None:
        super().run()
        sha = _git("rev-parse", "HEAD")
        dirty = _git("status", "--porcelain", "--untracked-files=no", "stoop")
        commit = (f"{sha}-dirty" if dirty else sha) if sha else None
        out = Path(self.build_lib) / "stoop" / "_build.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"git_commit": commit}) + "\n")


setup(cmdclass={"build_py": BuildPyWithCommit})

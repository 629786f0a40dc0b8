"""`pip install .` from a clone records the commit it was built from (provenance git_commit)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile

import pytest

from tests.conftest import REPO


@pytest.mark.slow
def test_wheel_from_a_clone_records_its_commit(tmp_path):
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("needs git and a git checkout of stoop")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True)
    head = subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"], check=True,
                          capture_output=True, text=True).stdout.strip()
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
         "-w", str(tmp_path / "dist"), str(clone)],
        check=True, capture_output=True, text=True, timeout=300,
    )
    (whl,) = (tmp_path / "dist").glob("stoop-*.whl")
    with zipfile.ZipFile(whl) as z:
        assert json.loads(z.read("stoop/_build.json")) == {"git_commit": head}
        z.extractall(tmp_path / "site")
    # the installed copy has no .git beside it: git_commit() reads the build record
    code = "import stoop; from stoop.sweep import git_commit; print(stoop.__file__, git_commit())"
    env = {"PYTHONPATH": str(tmp_path / "site"), "PATH": "/usr/bin:/bin"}
    got = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True, text=True,
                         capture_output=True, env=env).stdout.strip()
    where, commit = got.split()
    assert where.startswith(str(tmp_path / "site")) and commit == head

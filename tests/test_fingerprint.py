"""A kernel's identity is its behaviour on the fingerprint set (stoop.fingerprint).

The set must reach every path of the jitted code: run as plain Python under coverage
(NUMBA_DISABLE_JIT=1), every line and branch of every @njit function in stoop/kernels/
and stoop/physics/ is executed, except the few marked `# guard:` (numerical guards that
no finite engagement reaches, each with its reason on the line). A new path that no
engagement of the set reaches fails here.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

from stoop import fingerprint
from stoop.codes import VARIANTS
from stoop.kernels.scope import in_lanes_scope
from tests.conftest import REPO

JIT_DIRS = ("stoop/kernels", "stoop/physics")


def _jitted_functions(path: Path) -> list[tuple[int, int]]:
    """(first, last) body lines of each @njit-decorated function in `path`."""
    spans = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.FunctionDef):
            continue
        names = {ast.unparse(d.func if isinstance(d, ast.Call) else d) for d in node.decorator_list}
        if names & {"njit", "numba.njit"}:
            body = node.body[1:] if ast.get_docstring(node) else node.body
            spans.append((body[0].lineno, node.end_lineno))
    return spans


def _guards(path: Path) -> set[int]:
    return {i for i, line in enumerate(path.read_text().splitlines(), 1) if "# guard:" in line}


@pytest.fixture(scope="module")
def coverage_data(tmp_path_factory):
    pytest.importorskip("coverage")
    import coverage

    tmp = tmp_path_factory.mktemp("cov")
    rc = tmp / ".coveragerc"
    sources = "\n    ".join(str(REPO / d) for d in JIT_DIRS)
    rc.write_text(f"[run]\nbranch = True\nparallel = True\ndata_file = {tmp}/.coverage\n"
                  f"source =\n    {sources}\n")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(REPO))
    script = str(REPO / "tests" / "fingerprint_coverage.py")
    procs = [subprocess.Popen([sys.executable, "-m", "coverage", "run", f"--rcfile={rc}", script,
                               kernel], env=env, stderr=subprocess.PIPE, text=True)
             for kernel in ("scalar", "lanes")]  # side by side: each takes a core
    for p in procs:
        _, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-3000:]
    cov = coverage.Coverage(config_file=str(rc))
    cov.combine([str(tmp)])
    return cov


def test_set_reaches_every_path_of_the_jitted_code(coverage_data, tmp_path) -> None:
    import json

    report = tmp_path / "coverage.json"
    coverage_data.json_report(outfile=str(report))
    files = json.loads(report.read_text())["files"]
    measured = {str(Path(k).resolve()): v for k, v in files.items()}
    unreached = []
    for path in sorted(f for d in JIT_DIRS for f in (REPO / d).glob("*.py")):
        spans, guards = _jitted_functions(path), _guards(path)

        def jitted(ln: int, spans=spans) -> bool:
            return any(a <= ln <= b for a, b in spans)

        got = measured.get(str(path.resolve()), {"missing_lines": [ln for a, b in spans
                                                         for ln in range(a, b + 1)],
                                        "missing_branches": []})
        unreached += [f"{path.name}:{ln}" for ln in got["missing_lines"]
                      if jitted(ln) and ln not in guards]
        unreached += [f"{path.name}:{a}->{b}" for a, b in got["missing_branches"]
                      if jitted(a) and a not in guards and b not in guards]
    assert not unreached, (
        "paths of the jitted code that no engagement of stoop.fingerprint reaches "
        f"(add a case that reaches them): {unreached}"
    )


def test_every_guard_is_in_jitted_code_and_says_why() -> None:
    for d in JIT_DIRS:
        for path in (REPO / d).glob("*.py"):
            spans = _jitted_functions(path)
            lines = path.read_text().splitlines()
            for ln in _guards(path):
                assert any(a <= ln <= b for a, b in spans), f"{path.name}:{ln} not in @njit code"
                reason = lines[ln - 1].split("# guard:", 1)[1].strip()
                assert len(reason) > 10, f"{path.name}:{ln}: a guard says why it is unreachable"


def _values(models, key: str) -> set:
    part, _, name = key.partition(".")
    out = set()
    for m in models:
        if part == "species":
            out |= {sp.friction for sp in (m.falcon, m.prey)}
        elif part == "model":
            out.add(getattr(m, name))
        else:
            sec = {"prey": m.prey_motion, "guidance": m.guidance, "termination": m.termination,
                   "flight": m.flight}[part]
            out.add(getattr(sec, name))
    return out


@pytest.mark.parametrize("kernel", ["scalar", "lanes"])
def test_each_kernel_part_has_every_variant_in_its_scope(kernel) -> None:
    from stoop.model import Model

    models = [m for _, m, _ in fingerprint.cases_for(kernel)]
    for key, codes in VARIANTS.items():
        allowed = set(codes)
        if kernel == "lanes":  # the values the lanes kernel computes: Model() with one changed
            allowed = {v for v in codes if _scope_allows(Model(), key, v)}
        assert allowed <= _values(models, key), (kernel, key, allowed - _values(models, key))
    steps = {m.integration.adaptive for m in models}
    assert steps == {True, False}, f"{kernel}: fixed and range-adaptive step"


def _scope_allows(model, key: str, value) -> bool:
    from dataclasses import replace

    part, _, name = key.partition(".")
    if part == "species":
        model = replace(model, falcon=replace(model.falcon, friction=value))
    elif part == "model":
        model = replace(model, **{name: value})
    else:
        attr = {"prey": "prey_motion"}.get(part, part)
        model = replace(model, **{attr: replace(getattr(model, attr), **{name: value})})
    return in_lanes_scope(model)


def test_set_is_fixed_and_disjoint() -> None:
    a, b = fingerprint.engagement_set(), fingerprint.engagement_set()
    assert [n for n, _, _ in a] == [n for n, _, _ in b]
    assert all(sa.tobytes() == sb.tobytes() for (_, _, sa), (_, _, sb) in zip(a, b, strict=True))
    idx = [int(i) for _, _, s in a for i in s["index"]]
    assert len(idx) == len(set(idx)), "strategy indices repeat between cases"
    assert all(astuple(m) == astuple(n) for (_, m, _), (_, n, _) in zip(a, b, strict=True))


# ---------------------------------------------- identity by behaviour, not by source bytes

_PROBE = """
import warnings
warnings.filterwarnings("ignore", "overflow", RuntimeWarning)
from stoop import fingerprint as f
name, model, s = f.engagement_set()[2]  # jinking
from stoop.kernel import run_batch
print(f.__file__, f.digest("scalar", {name: run_batch(model, s[:2], seed=f.SEED, parallel=False)}))
"""


def _digest_of_copy(tmp: Path, edit=None) -> str:
    root = tmp / "clone"
    shutil.copytree(REPO / "stoop", root / "stoop")
    if edit:
        path, old, new = edit
        p = root / "stoop" / path
        text = p.read_text()
        assert text.count(old) == 1, (path, old)
        p.write_text(text.replace(old, new))
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=str(root),
               STOOP_CACHE_DIR=str(tmp / "cache"))
    env.pop("STOOP_NUMBA_BASE", None)
    r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                       text=True, timeout=600, cwd=root)  # cwd: the copy, not this checkout
    assert r.returncode == 0, r.stderr[-2000:]
    where, digest = r.stdout.split()
    assert where.startswith(str(root)), where  # the copy ran, not this checkout
    return digest


def test_a_constant_changes_the_identity_and_a_comment_does_not(tmp_path) -> None:
    """The digest of the set's results (plain Python here: no compilation, the same rule
    as compiled) follows the arithmetic: 0.5 -> 0.5000001 in the roll step's half kick
    changes it; a comment, or a function moved, does not, though the source hash does."""
    base = _digest_of_copy(tmp_path / "a")
    doc = '"""a = (D e_x\' + L e_z\')'
    comment = _digest_of_copy(tmp_path / "b", ("physics/flight.py", doc,
                                               "# a comment-only edit\n    " + doc))
    const = _digest_of_copy(tmp_path / "c", ("physics/flight.py",
                                             "return axpy(0.5 * dt, a, vh), a, ez",
                                             "return axpy(0.5000001 * dt, a, vh), a, ez"))
    assert base == comment
    assert base != const


# ------------------------------------------------ this checkout's identity and its fixture

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("kind", ["scalar", "lanes"])
def test_identity_is_the_digest_of_this_kernels_results(kind: str) -> None:
    from stoop.fingerprint import kernel_id

    ident = kernel_id(kind)
    assert ident.startswith(f"{kind}-")
    assert ident == fingerprint.digest(kind, fingerprint.results(kind))  # not a stale cache
    # the serial driver computes the same rows (the identity is the kernel's, not a driver's)
    assert ident == fingerprint.digest(kind, fingerprint.results(kind, parallel=False))
    path = DATA / f"fingerprint-{ident}.npz"
    assert path.is_file(), (
        f"the kernel's results changed: new identity {ident}. Record its fixture "
        "(scripts/fingerprint_fixture.py); directories of the old identity are refused "
        "unless stoop.compat.EQUIVALENT proves them equal"
    )
    stored = np.load(path)
    assert str(stored["identity"]) == ident
    rows = {k: stored[k] for k in stored.files if k != "identity"}
    assert fingerprint.digest(kind, rows) == ident  # the fixture is what its name says


def test_a_changed_row_changes_the_digest() -> None:
    name, _, _ = fingerprint.engagement_set()[0]
    rows = {name: np.zeros(3, fingerprint_dtype())}
    other = {name: rows[name].copy()}
    other[name]["min_distance"][1] = np.nextafter(0.0, 1.0)  # one bit of one field
    assert fingerprint.digest("scalar", rows) != fingerprint.digest("scalar", other)
    assert fingerprint.digest("scalar", rows) != fingerprint.digest("lanes", rows)


def fingerprint_dtype():
    from stoop.schema import RESULT_DTYPE

    return RESULT_DTYPE

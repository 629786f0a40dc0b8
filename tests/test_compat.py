"""Recorded kernel identities this checkout accepts (stoop.compat), each with evidence.

tests/data/equivalence-<hash>.npz holds a legacy kernel's results (a kernel named by its
source hash, before identities by behaviour), written by that kernel's own checkout:
the 16-case set of tests/equivalence.compute(), or, for the last source-hash kernels
(scalar e637f559, lanes 736f915d), the extended set with both drivers. stoop.compat.LEGACY
maps the hash onto an identity; while that identity is this kernel's, the kernel must
reproduce the fixture bit for bit, serially and in parallel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stoop import compat
from stoop.fingerprint import kernel_id
from stoop.schema import FORMAT_VERSION as FORMAT
from tests import equivalence

DATA = Path(__file__).parent / "data"
FIXTURES = sorted(DATA.glob("equivalence-*.npz"))


def _kind(stored) -> str:
    return str(stored["kernel"]) if "kernel" in stored.files else "scalar"


def test_every_legacy_entry_has_its_fixture_and_names_an_identity() -> None:
    stored = {p.stem.removeprefix("equivalence-"): p for p in FIXTURES}
    assert compat.LEGACY, "no entries"
    for old, ident in compat.LEGACY.items():
        assert old in stored, f"LEGACY entry {old} has no tests/data/equivalence-{old}.npz"
        kind = _kind(np.load(stored[old]))
        assert ident.startswith(f"{kind}-"), (old, ident, kind)
    assert set(stored) == set(compat.LEGACY), "a fixture without an entry proves nothing"


@pytest.fixture(scope="module")
def legacy_set() -> dict[str, np.ndarray]:
    return equivalence.compute()


@pytest.mark.parametrize("path", FIXTURES, ids=[p.stem for p in FIXTURES])
def test_legacy_fixture_reproduced_bit_for_bit(path: Path, legacy_set) -> None:
    stored = np.load(path)
    old = str(stored["kernel_hash"])
    assert path.stem == f"equivalence-{old}"
    kind = _kind(stored)
    if not compat.equivalent(compat.LEGACY[old], kernel_id(kind)):
        pytest.skip(f"{old} maps to {compat.LEGACY[old]}, not this kernel {kernel_id(kind)}")
    keys = [k for k in stored.files if k not in ("kernel_hash", "kernel")]
    if any(k.startswith("batch/") for k in keys):  # the 16-case set
        current = legacy_set
    else:  # the extended set of both drivers, and one adaptive trace
        current = {**equivalence.extended(kind), **equivalence.extended_traces(kind)}
    assert sorted(keys) == sorted(current)
    for k in keys:
        a, b = stored[k], current[k]
        assert a.dtype == b.dtype and a.shape == b.shape, k
        # bytes, not values: NaN == NaN and -0.0 != 0.0, i.e. bit for bit
        assert a.tobytes() == b.tobytes(), f"{k}: differs from kernel {old}"


@pytest.mark.parametrize("kind", ["scalar", "lanes"])
def test_extended_fixture_reproduced_by_the_parallel_driver(kind: str) -> None:
    (path,) = [p for p in FIXTURES if _kind(np.load(p)) == kind and "geometry" in
               " ".join(np.load(p).files)]
    stored = np.load(path)
    if not compat.equivalent(compat.LEGACY[str(stored["kernel_hash"])], kernel_id(kind)):
        pytest.skip("not this kernel")
    got = equivalence.extended(kind, parallel=True)
    for k, rows in got.items():
        assert rows.tobytes() == stored[k].tobytes(), k


@pytest.mark.parametrize("new, old", sorted(compat.EQUIVALENT.items()))
def test_equivalent_entry_reproduces_the_older_fixture(new: str, old: str) -> None:
    """An EQUIVALENT entry's evidence: the older identity's fingerprint rows, every one of
    them reproduced bit for bit by this kernel (while it is the newer identity)."""
    from stoop import fingerprint

    kind = new.split("-")[0]
    assert old.startswith(f"{kind}-"), (new, old)
    path = DATA / f"fingerprint-{old}.npz"
    assert path.exists(), f"EQUIVALENT {new} -> {old} has no {path.name}"
    if kernel_id(kind) != new:
        pytest.skip(f"{new} is not this kernel {kernel_id(kind)}")
    stored = np.load(path)
    current = fingerprint.results(kind)
    names = [k for k in stored.files if k != "identity"]
    assert names and set(names) <= set(current)
    for k in names:
        assert stored[k].tobytes() == current[k].tobytes(), k


FINGERPRINTS = sorted(DATA.glob("fingerprint-*.npz"))


@pytest.mark.parametrize("path", FINGERPRINTS, ids=[p.stem for p in FINGERPRINTS])
def test_every_equivalent_fixture_reproduced(path: Path) -> None:
    """Every stored fingerprint set of an identity this kernel is accepted for (directly or
    through a chain of EQUIVALENT entries) is reproduced by it, row for row, byte for byte:
    a chain is only as good as its links against the kernel of today."""
    from stoop import fingerprint

    old = path.stem.removeprefix("fingerprint-")
    kind = old.split("-")[0]
    if not compat.equivalent(old, kernel_id(kind)):
        pytest.skip(f"{old} is not accepted for this kernel {kernel_id(kind)}")
    stored = np.load(path)
    current = fingerprint.results(kind)
    names = [k for k in stored.files if k != "identity"]
    assert names and set(names) <= set(current)
    for k in names:
        assert stored[k].tobytes() == current[k].tobytes(), k


def _cases_where(key: str, value) -> tuple[set[str], set[str]]:
    """Names of the fingerprint cases whose model has key = value, and of the others."""
    from stoop import fingerprint

    hold, other = set(), set()
    for name, model, _ in fingerprint.engagement_set():
        (hold if compat.config_value(model.to_dict(), key) == value else other).add(name)
    return hold, other


@pytest.mark.parametrize("new", sorted(compat.EQUIVALENT_WHERE))
def test_equivalent_where_entry_reproduces_the_rows_where_it_holds(new: str) -> None:
    """An EQUIVALENT_WHERE entry's evidence: every fingerprint row of the older identity
    (and of those EQUIVALENT to it) whose case has key = value, reproduced bit for bit by
    this kernel (while it is the newer identity); and some row of another case differs,
    or the entry would belong in EQUIVALENT."""
    from stoop import fingerprint

    old, key, value = compat.EQUIVALENT_WHERE[new]
    kind = new.split("-")[0]
    assert old.startswith(f"{kind}-"), (new, old)
    assert (DATA / f"fingerprint-{old}.npz").exists(), f"{new} -> {old}: no fixture"
    if kernel_id(kind) != new:
        pytest.skip(f"{new} is not this kernel {kernel_id(kind)}")
    hold, other = _cases_where(key, value)
    current = fingerprint.results(kind)
    differs = set()
    for ident in sorted(compat._class_of(old)):
        path = DATA / f"fingerprint-{ident}.npz"
        if not path.exists():
            continue
        stored = np.load(path)
        names = [k for k in stored.files if k != "identity"]
        assert names and set(names) & hold, (ident, key, value)
        for k in names:
            if k in hold:
                assert stored[k].tobytes() == current[k].tobytes(), (ident, k)
            elif stored[k].tobytes() != current[k].tobytes():
                differs.add(k)
    assert differs and differs <= other, (differs, other)


def test_a_conditional_equivalence_holds_only_for_its_configs(monkeypatch) -> None:
    from stoop.errors import DataError
    from stoop.store.identity import check_identity

    a, b, c = "lanes-" + "a" * 16, "lanes-" + "b" * 16, "lanes-" + "c" * 16
    monkeypatch.setattr(compat, "EQUIVALENT", {b: c})  # b and c: the same bits everywhere
    monkeypatch.setattr(compat, "EQUIVALENT_WHERE", {a: (b, "guidance.chi", 0.0)})
    at0, at1 = {"guidance": {"chi": 0.0}}, {"guidance": {"chi": 0.01}}
    for old in (b, c):  # through the EQUIVALENT class too, both ways
        assert compat.equivalent(old, a, at0) and compat.equivalent(a, old, at0)
        assert not compat.equivalent(old, a, at1)
        assert not compat.equivalent(old, a) and not compat.equivalent(old, a, {})
    ident = {"format": FORMAT, "config_hash": "h", "kernel_id": c}
    notes: list[str] = []
    assert check_identity({**ident, "config": at0}, {**ident, "kernel_id": a}, "d", notes) is False
    assert len(notes) == 1 and c in notes[0] and a in notes[0] and "guidance.chi = 0.0" in notes[0]
    with pytest.raises(DataError, match="different kernel"):
        check_identity({**ident, "config": at1}, {**ident, "kernel_id": a}, "d", [])


def test_equivalence_is_symmetric_and_transitive(monkeypatch) -> None:
    a, b, c, d = "scalar-" + "a" * 16, "scalar-" + "b" * 16, "scalar-" + "c" * 16, "x-d"
    monkeypatch.setattr(compat, "EQUIVALENT", {a: b, b: c})
    assert compat.equivalent(a, c) and compat.equivalent(c, a)
    assert compat.equivalent(d, d)
    assert not compat.equivalent(a, d)
    line = compat.note({"kernel_id": a}, c)
    assert line is not None and a in line and c in line
    assert compat.note({"kernel_id": c}, c) is None
    assert compat.note({"kernel_id": d}, c) is None  # not accepted: no note, refused


def test_a_legacy_hash_reads_as_its_identity() -> None:
    old, ident = next(iter(compat.LEGACY.items()))
    assert compat.recorded_identity({"kernel_hash": old}) == ident
    assert compat.recorded_identity({"kernel_hash": "0" * 16}) == "source-" + "0" * 16
    assert compat.recorded_identity({"kernel_id": ident, "kernel_hash": "x"}) == ident


# ------------------------------------------------------- a directory made before the refactor

OLD = "5d5fbc8fba5c0e29"
OLD_DIR = DATA / f"results-{OLD}"  # chunk 0 of 2 of tests/data/old-sweep.toml, by 30ae13d
OLD_CONFIG = DATA / "old-sweep.toml"
CONFIG_HASHES = DATA / "config-hashes-30ae13d.json"


def _old_copy(tmp_path: Path) -> tuple[Path, Path]:
    import shutil

    root = tmp_path / "results"
    shutil.copytree(OLD_DIR, root)
    (part,) = [p.parent for p in root.rglob("_scenario.json")]
    return root, part


def test_config_hashes_unchanged() -> None:
    import json
    from dataclasses import replace

    from stoop.config import CONFIG_DIR, load_scenario

    want = json.loads(CONFIG_HASHES.read_text())
    scenarios = {p.stem: load_scenario(p) for p in sorted(CONFIG_DIR.glob("*.toml"))}
    # the hash of each shipped config on the scalar kernel, which wrote the directories
    # before lanes became the default (issue #20): they resume on it (stoop.sweep.settle_kernel)
    got = {k: replace(sc, kernel="scalar").config_hash() for k, sc in scenarios.items()}
    assert {k: got[k] for k in want} == want
    for sc in scenarios.values():  # the default is the hash of naming its kernel
        assert sc.kernel_default
        assert sc.config_hash() == replace(sc, kernel=sc.kernel).config_hash()


def test_old_directory_resumes_with_a_note_and_bit_identical_rows(tmp_path: Path) -> None:
    import json

    from stoop.config import load_scenario
    from stoop.store import MemoryStore
    from stoop.sweep import Sweep

    root, part = _old_copy(tmp_path)
    ident = json.loads((part / "_scenario.json").read_text())
    assert ident["kernel_hash"] == OLD and "kernel_id" not in ident
    sc = load_scenario(OLD_CONFIG, {"out": str(root)})

    sw = Sweep(sc)  # the default kernel gives way to the directory's scalar one
    assert sw.scenario.kernel == "scalar" and "written with it" in sw.kernel_note
    assert ident["config_hash"] == sw.identity["config_hash"]  # same config, same hash
    assert [c.id for c in sw.done] == [0] and [c.id for c in sw.todo] == [1]
    (line,) = sw.store.notes
    assert OLD in line and kernel_id() in line and "before identities by behaviour" in line
    list(sw.run())
    assert sw.complete

    fresh = Sweep(sw.scenario, MemoryStore())  # the same scenario, uninterrupted, this kernel
    list(fresh.run())
    assert sw.store.read().equals(fresh.store.read())  # old chunk 0 + new chunk 1 == new


def test_old_directory_refused_without_the_entry(tmp_path: Path, monkeypatch) -> None:
    from stoop.config import load_scenario
    from stoop.errors import DataError
    from stoop.sweep import Sweep

    monkeypatch.setattr(compat, "LEGACY", {})
    root, _ = _old_copy(tmp_path)
    with pytest.raises(DataError, match=r"different kernel \(its results differ\): kernel source-"):
        Sweep(load_scenario(OLD_CONFIG, {"out": str(root)}))


def test_info_and_reader_name_both_hashes(tmp_path: Path) -> None:
    from stoop.store import open_results
    from tests.conftest import cli

    root, _ = _old_copy(tmp_path)
    res = open_results(root)
    (line,) = res.notes
    assert OLD in line and kernel_id() in line
    (sd,) = res.scenarios
    assert sd.kernel["equivalent"] and not sd.kernel["same"] and sd.missing == [1]
    r = cli("info", str(root))
    assert r.returncode == 0, r.stderr
    err, out = " ".join(r.stderr.split()), " ".join(r.stdout.split())
    assert f"note: kernel hash {OLD}" in err and kernel_id() in err
    assert "proven equivalent to this kernel" in out


def test_analyze_notes_an_equivalent_kernel(tmp_path: Path) -> None:
    import json

    from stoop.analysis.synthetic import Surface, write_synthetic
    from tests.conftest import cli

    write_synthetic(tmp_path, 20_000, seed=1, surface=Surface(p_max=0.5))
    (ident_path,) = tmp_path.rglob("_scenario.json")
    ident = json.loads(ident_path.read_text())
    ident.pop("kernel_id")
    ident_path.write_text(json.dumps(dict(ident, kernel_hash=OLD)))
    r = cli("analyze", str(tmp_path), "--bins", "20", "--splines", "5", "--json")
    assert r.returncode == 0, r.stderr
    err = " ".join(r.stderr.split())
    assert f"note: kernel hash {OLD} of these results" in err
    assert json.loads(r.stdout)["notes"] == [compat.note({"kernel_hash": OLD}, kernel_id())]


def test_sweep_command_resumes_an_old_directory_with_a_note(tmp_path: Path) -> None:
    from tests.conftest import cli

    root, part = _old_copy(tmp_path)
    r = cli("sweep", str(OLD_CONFIG), "--out", str(root), "--quiet")
    assert r.returncode == 0, r.stderr
    err = " ".join(r.stderr.split())
    assert f"note: kernel hash {OLD} of these results (recorded before" in err
    assert kernel_id() in err and (part / "_manifest.json").is_file()

"""Proven-equivalent kernels (stoop.compat): each entry is backed by stored results.

tests/data/equivalence-<old hash>.npz holds the results of the engagement set of
tests/equivalence.py as the old kernel computed them (written by that checkout). The
current kernel must reproduce every field of every row bit for bit; only then may
stoop.compat map the old hash onto the current one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stoop import compat
from stoop.kernel import kernel_hash
from tests import equivalence

DATA = Path(__file__).parent / "data"
FIXTURES = sorted(DATA.glob("equivalence-*.npz"))


def test_engagement_set_is_large_and_covers_the_readings() -> None:
    names = set(equivalence.cases())
    assert len(names) * equivalence.PER_CASE >= 500
    for need in ("straight", "smooth", "jinking", "mode_rule_paper_text", "noise_per_sample",
                 "noise_direction_only", "noise_own_velocity", "delay_continuous",
                 "termination_original", "wing_area_effective"):  # fmt: skip
        assert need in names


@pytest.fixture(scope="module")
def current() -> dict[str, np.ndarray]:
    return equivalence.compute()


@pytest.mark.parametrize("path", FIXTURES, ids=[p.stem for p in FIXTURES])
def test_fixture_reproduced_bit_for_bit(path: Path, current) -> None:
    stored = np.load(path)
    old = str(stored["kernel_hash"])
    assert path.stem == f"equivalence-{old}"
    keys = [k for k in stored.files if k != "kernel_hash"]
    assert sorted(keys) == sorted(current)
    for k in keys:
        a, b = stored[k], current[k]
        assert a.dtype == b.dtype and a.shape == b.shape, k
        # bytes, not values: NaN == NaN and -0.0 != 0.0, i.e. bit for bit
        assert a.tobytes() == b.tobytes(), f"{k}: differs from kernel {old}"


@pytest.mark.parametrize("path", FIXTURES, ids=[p.stem for p in FIXTURES])
def test_fixture_reproduced_by_the_parallel_driver(path: Path) -> None:
    from stoop.kernel import run_batch

    stored = np.load(path)
    for k, (name, model) in enumerate(equivalence.cases().items()):
        if name in ("jinking", "chi_0.01", "delay_continuous"):
            got = run_batch(model, equivalence.strategies(k), seed=equivalence.SEED,
                            threads=2, parallel=True)  # fmt: skip
            assert got.tobytes() == stored[f"batch/{name}"].tobytes(), name


def test_every_entry_has_a_fixture_and_reaches_this_kernel() -> None:
    stored = {p.stem.removeprefix("equivalence-") for p in FIXTURES}
    assert compat.EQUIVALENT, "no entries"
    for old in compat.EQUIVALENT:
        assert old in stored, f"compat entry {old} has no tests/data/equivalence-{old}.npz"
        # the fixture test above proves old == this kernel; the entry must say so
        assert compat.current_equivalent(old) == kernel_hash(), (
            f"{old} -> {compat.current_equivalent(old)}, but this kernel is {kernel_hash()}: "
            "rerun this test and add an entry only once the fixtures are reproduced"
        )


def test_equivalence_is_symmetric_and_transitive(monkeypatch) -> None:
    monkeypatch.setattr(compat, "EQUIVALENT", {"a" * 16: "b" * 16, "b" * 16: "c" * 16})
    assert compat.equivalent("a" * 16, "c" * 16) and compat.equivalent("c" * 16, "a" * 16)
    assert compat.equivalent("d" * 16, "d" * 16)
    assert not compat.equivalent("a" * 16, "d" * 16)
    note = compat.note("a" * 16, "c" * 16)
    assert note is not None and "a" * 16 in note and "c" * 16 in note
    assert compat.note("c" * 16, "c" * 16) is None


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

    from stoop.config import CONFIG_DIR, load_scenario

    want = json.loads(CONFIG_HASHES.read_text())
    got = {p.stem: load_scenario(p).config_hash() for p in sorted(CONFIG_DIR.glob("*.toml"))}
    assert {k: got[k] for k in want} == want


def test_old_directory_resumes_with_a_note_and_bit_identical_rows(tmp_path: Path) -> None:
    import json

    from stoop.config import load_scenario
    from stoop.store import MemoryStore
    from stoop.sweep import Sweep

    root, part = _old_copy(tmp_path)
    ident = json.loads((part / "_scenario.json").read_text())
    assert ident["kernel_hash"] == OLD != kernel_hash()
    sc = load_scenario(OLD_CONFIG, {"out": str(root)})
    assert ident["config_hash"] == sc.config_hash()  # same config, same hash

    sw = Sweep(sc)
    assert [c.id for c in sw.done] == [0] and [c.id for c in sw.todo] == [1]
    (line,) = sw.store.notes
    assert OLD in line and kernel_hash() in line and "equivalent" in line
    list(sw.run())
    assert sw.complete

    fresh = Sweep(sc, MemoryStore())  # the same scenario, uninterrupted, with this kernel
    list(fresh.run())
    assert sw.store.read().equals(fresh.store.read())  # old chunk 0 + new chunk 1 == new


def test_old_directory_refused_without_the_entry(tmp_path: Path, monkeypatch) -> None:
    from stoop.config import load_scenario
    from stoop.errors import DataError
    from stoop.sweep import Sweep

    monkeypatch.setattr(compat, "EQUIVALENT", {})
    root, _ = _old_copy(tmp_path)
    with pytest.raises(DataError, match=r"different kernel \(physics code\): kernel_hash"):
        Sweep(load_scenario(OLD_CONFIG, {"out": str(root)}))


def test_info_and_reader_name_both_hashes(tmp_path: Path) -> None:
    from stoop.store import open_results
    from tests.conftest import cli

    root, _ = _old_copy(tmp_path)
    res = open_results(root)
    (line,) = res.notes
    assert OLD in line and kernel_hash() in line
    (sd,) = res.scenarios
    assert sd.kernel["equivalent"] and not sd.kernel["same"] and sd.missing == [1]
    r = cli("info", str(root))
    assert r.returncode == 0, r.stderr
    err, out = " ".join(r.stderr.split()), " ".join(r.stdout.split())
    assert f"note: kernel {OLD}" in err and kernel_hash() in err
    assert "proven equivalent to this kernel" in out


def test_analyze_notes_an_equivalent_kernel(tmp_path: Path) -> None:
    import json

    from stoop.analysis.synthetic import Surface, write_synthetic
    from tests.conftest import cli

    write_synthetic(tmp_path, 20_000, seed=1, surface=Surface(p_max=0.5))
    (ident_path,) = tmp_path.rglob("_scenario.json")
    ident = json.loads(ident_path.read_text())
    ident_path.write_text(json.dumps(dict(ident, kernel_hash=OLD)))
    r = cli("analyze", str(tmp_path), "--bins", "20", "--splines", "5", "--json")
    assert r.returncode == 0, r.stderr
    err = " ".join(r.stderr.split())
    assert f"note: kernel {OLD} of these results is proven equivalent" in err
    assert json.loads(r.stdout)["notes"] == [
        f"kernel {OLD} of these results is proven equivalent to this kernel {kernel_hash()} "
        "(stoop.compat: bit-identical results): accepted"
    ]


def test_sweep_command_resumes_an_old_directory_with_a_note(tmp_path: Path) -> None:
    from tests.conftest import cli

    root, part = _old_copy(tmp_path)
    r = cli("sweep", str(OLD_CONFIG), "--out", str(root), "--quiet")
    assert r.returncode == 0, r.stderr
    err = " ".join(r.stderr.split())
    assert f"note: kernel {OLD} of these results is proven equivalent to this kernel" in err
    assert kernel_hash() in err and (part / "_manifest.json").is_file()

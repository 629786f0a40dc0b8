"""A finished, a partial, an extended and a damaged results directory, as a user meets them.

One small real sweep (module fixture) and copies of it; `stoop info` / `stoop analyze`
run in-process through the CLI.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from stoop.cli import main
from stoop.config import load_scenario
from stoop.sweep import Sweep
from tests.scenarios import write_tiny

#: The tiny scenario (tests/scenarios.py) in 6 chunks.
CONFIG = {"name": "rd", "n": 240, "seed": 11, "chunk": 40, "span": 80.0}
FAST = ["--bins", "10", "--splines", "4"]


def cli(monkeypatch, capsys, *args: object) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["stoop", *map(str, args)])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = exc.code or 0
    out = capsys.readouterr()
    return code, out.out, out.err


def run_sweep(cwd: Path, **overrides: object) -> Sweep:
    write_tiny(cwd / "cfg.toml", **CONFIG)
    sc = load_scenario(cwd / "cfg.toml", {"out": str(cwd / "res"), **overrides})
    sw = Sweep(sc, threads=1)
    for _ in sw.run():
        pass
    return sw


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("finished")
    assert run_sweep(d).complete
    return d / "res"


@pytest.fixture
def copy(finished, tmp_path) -> Path:
    shutil.copytree(finished, tmp_path / "res")
    return tmp_path / "res"


def test_finished_dataset_gives_no_temporary_warning(finished, monkeypatch, capsys):
    assert list(finished.rglob("_manifest.json")) and list(finished.rglob("_scenario.json"))
    code, out, err = cli(monkeypatch, capsys, "analyze", finished, *FAST)
    assert code == 0, err
    assert "temporary" not in err and "may still be running" not in err, err


def test_killed_write_still_warns(copy, monkeypatch, capsys):
    part = next(copy.rglob("_scenario.json")).parent
    (part / ".chunk-000002.123-abcd.tmp").write_bytes(b"partial")
    code, out, err = cli(monkeypatch, capsys, "analyze", copy, *FAST)
    assert code == 0, err
    assert "1 temporary file(s)" in " ".join(err.split())


def _drop_chunks(root: Path, chunks: list[int]) -> Path:
    """What an interrupted sweep leaves: no manifest, some chunk files not yet written."""
    part = next(root.rglob("_scenario.json")).parent
    (part / "_manifest.json").unlink()
    for c in chunks:
        (part / f"chunk-{c:06d}.parquet").unlink()
    return part


def test_analyze_says_incomplete_and_too_few_rows(copy, monkeypatch, capsys):
    import json

    _drop_chunks(copy, [3, 4, 5])
    code, out, err = cli(monkeypatch, capsys, "analyze", copy, "--json", *FAST)
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    assert s["n_rows"] == 120
    assert s["completeness"] == {
        "complete": False, "rows_planned": 240, "rows_finished": 120, "chunks_missing": 3,
        "chunks_planned": 6, "directories": s["completeness"]["directories"],
    }
    # 120 rows: the interval of max P is far wider than 0.10, so the optimum is not resolved
    res = s["resolution"]
    assert res["n_rows"] == 120 and res["resolved"] is False
    assert res["p_interval_width"] > res["max_p_interval_width"] == 0.10
    text = " ".join(err.split())
    assert "incomplete dataset: 120 of 240 planned engagements (3 of 6 chunks missing)" in text
    assert "the optimum is not resolved: the 95 % interval of max P is" in text
    assert any("incomplete" in w for w in s["warnings"])
    code, out, err = cli(monkeypatch, capsys, "analyze", copy, *FAST)
    assert code == 0, err
    table = " ".join(out.split())
    assert "INCOMPLETE: 120 of 240 planned, 3 chunks missing" in table
    assert "NOT RESOLVED" in table


def test_complete_dataset_is_not_called_incomplete(finished, monkeypatch, capsys):
    import json

    code, out, err = cli(monkeypatch, capsys, "analyze", finished, "--json", *FAST)
    (s,) = json.loads(out)["scenarios"]
    assert s["completeness"]["complete"] is True and s["completeness"]["rows_finished"] == 240
    assert "incomplete" not in err


# ----------------------------------------------------------------------------- extension


def bits(table) -> dict:
    """Every column as exact bytes (NaN-safe), rows sorted by index."""
    import numpy as np

    t = table.sort_by("index")
    out = {}
    for name in t.column_names:
        col = t[name].to_numpy(zero_copy_only=False)
        out[name] = col.view(np.uint64).tobytes() if col.dtype == np.float64 else col.tolist()
    return out


def read_all(root: Path):
    from stoop.store import open_results

    res = open_results(root)
    (sd,) = res.scenarios
    assert sd.complete
    return res.read()


@pytest.fixture(scope="module")
def direct320(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("direct")
    assert run_sweep(d, n=320).complete
    return bits(read_all(d / "res"))


@pytest.mark.parametrize("n0", [240, 220], ids=["full-chunks", "short-last-chunk"])
def test_extend_equals_direct_run(n0, direct320, tmp_path, monkeypatch, capsys):
    import json

    monkeypatch.chdir(tmp_path)
    assert run_sweep(tmp_path, n=n0).complete
    code, out, err = cli(monkeypatch, capsys, "sweep", "cfg.toml", "--n", "320", "--threads", "1",
                         "--quiet")
    assert code == 0, err
    assert "extending" in err and "dataset complete" in out
    assert bits(read_all(tmp_path / "res")) == direct320
    code, out, err = cli(monkeypatch, capsys, "info", "res", "--json")
    (d,) = json.loads(out)
    assert d["rows"] == 320 and d["missing"] == [] and d["manifest"]
    assert [e["n"] for e in d["identity"]["extended"]] == [n0]
    code, out, err = cli(monkeypatch, capsys, "info", "res")
    assert "extended from n = " + f"{n0:,}" in " ".join(out.split())
    code, out, err = cli(monkeypatch, capsys, "analyze", "res", "--json", *FAST)
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    assert s["n_rows"] == 320 and s["completeness"]["complete"]
    if n0 % 40:  # the short chunk was set aside, not deleted
        (q,) = (tmp_path / "res").rglob("_quarantine/chunk-000005.*.parquet")
        assert q.stat().st_size > 0


def test_shrink_and_other_chunk_size_are_refused(finished, tmp_path, monkeypatch, capsys):
    shutil.copytree(finished, tmp_path / "res")
    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in (tmp_path / "res").rglob("*"))
    code, out, err = cli(monkeypatch, capsys, "sweep", "cfg.toml", "--n", "200")
    text = " ".join(err.split())
    assert code == 2 and "n = 200 would shrink it" in text and "--n 240" in text, err
    code, out, err = cli(monkeypatch, capsys, "sweep", "cfg.toml", "--n", "400", "--chunk", "20")
    text = " ".join(err.split())
    assert code == 2 and "chunk = 40; here chunk = 20" in text and "--chunk 40" in text, err
    code, out, err = cli(monkeypatch, capsys, "sweep", "cfg.toml", "--n", "400", "--dry-run")
    assert code == 0 and "4 chunks, 160 engagements" in " ".join(out.split()), out
    assert sorted(p.name for p in (tmp_path / "res").rglob("*")) == before  # nothing written


def test_extension_interrupted_between_steps_is_honest(direct320, tmp_path, monkeypatch):
    """A crash after the manifest and the short chunk are gone, before the new plan lands."""
    import stoop.store as store
    from stoop.store import writer

    assert run_sweep(tmp_path, n=220).complete
    real = writer.write_json_atomic

    def crash(path, obj):
        if path.name == "_scenario.json":
            raise KeyboardInterrupt("killed")
        real(path, obj)

    monkeypatch.setattr(writer, "write_json_atomic", crash)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(tmp_path, n=320)
    monkeypatch.setattr(writer, "write_json_atomic", real)
    (sd,) = store.open_results(tmp_path / "res").scenarios
    assert sd.identity["n"] == 220 and not sd.complete and sd.manifest is None
    assert run_sweep(tmp_path, n=320).complete
    assert bits(read_all(tmp_path / "res")) == direct320


# ----------------------------------------------------------------------------- damage


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _garbage(path: Path) -> None:
    import numpy as np

    path.write_bytes(np.random.default_rng(0).bytes(path.stat().st_size))


def _corrupt_pages(path: Path) -> None:
    """The case that once passed for finished: 1000 bytes of the data pages, footer intact."""
    import numpy as np

    data = bytearray(path.read_bytes())
    footer = len(data) - 8 - int.from_bytes(data[-8:-4], "little")
    pos = np.random.default_rng(1).choice(np.arange(4, footer), 1000, replace=False)
    for p in pos:
        data[p] ^= 0xFF
    path.write_bytes(bytes(data))
    pq.read_metadata(path)  # the footer still reads


def _rewrite(path: Path, column: str | None = None, meta_edit=None) -> None:
    """Rewrite `path` as valid Parquet (fresh page CRCs) with one change nobody can decode
    away: one bit of one value of `column`, or an edit of the key-value metadata."""
    import numpy as np
    import pyarrow as pa

    t = pq.read_table(path)
    meta = dict(t.schema.metadata)
    if column is not None:
        x = t[column].to_numpy().copy()
        x.view(np.uint64)[7] ^= 1  # the last bit of the mantissa: still a fine float
        t = t.set_column(t.column_names.index(column), column, pa.array(x))
    if meta_edit is not None:
        meta = meta_edit(meta)
    pq.write_table(t.replace_schema_metadata(meta), path, compression="zstd",
                   write_page_checksum=True)


def _flip_value_bit(path: Path) -> None:
    _rewrite(path, column="t_end")


def _flip_provenance(path: Path) -> None:
    def edit(meta):
        prov = meta[b"stoop.provenance"]
        i = prov.index(b'"seed": ') + len(b'"seed": ')
        digit = prov[i:i + 1]
        new = b"2" if digit != b"2" else b"3"
        return {**meta, b"stoop.provenance": prov[:i] + new + prov[i + 1:]}

    _rewrite(path, meta_edit=edit)


DAMAGES = {_truncate: "unreadable Parquet footer", _garbage: "unreadable Parquet footer",
           _corrupt_pages: "unreadable data", _flip_value_bit: "content checksum mismatch",
           _flip_provenance: "content checksum mismatch"}


@pytest.mark.parametrize("damage", list(DAMAGES),
                         ids=["truncated", "garbage", "pages", "value-bit", "provenance"])
def test_damaged_chunk_is_listed_skipped_and_healed(damage, finished, tmp_path, monkeypatch,
                                                    capsys):
    import json

    shutil.copytree(finished, tmp_path / "res")
    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    monkeypatch.chdir(tmp_path)
    part = next((tmp_path / "res").rglob("_scenario.json")).parent
    bad = part / "chunk-000002.parquet"
    damage(bad)
    broken = bad.read_bytes()

    code, out, err = cli(monkeypatch, capsys, "info", "res", "--json")
    assert code == 0, err
    (d,) = json.loads(out)
    assert [x["chunk"] for x in d["damaged"]] == [2] and d["missing"] == [2]
    assert DAMAGES[damage] in d["damaged"][0]["reason"] and d["rows"] == 200, d["damaged"]
    code, out, err = cli(monkeypatch, capsys, "info", "res")
    assert code == 0 and "damaged" in out and "chunk-000002.parquet" in " ".join(out.split())
    if DAMAGES[damage] != "unreadable Parquet footer":  # --quick reads footers only
        code, out, err = cli(monkeypatch, capsys, "info", "res", "--json", "--quick")
        (d,) = json.loads(out)
        assert d["damaged"] == [] and d["missing"] == [] and not d["verified"]

    code, out, err = cli(monkeypatch, capsys, "analyze", "res", "--json", *FAST)
    assert code == 0, err
    (s,) = json.loads(out)["scenarios"]
    assert s["n_rows"] == 200 and not s["completeness"]["complete"]
    text = " ".join(err.split())
    assert "skipped damaged chunk" in text and "chunk-000002.parquet" in text, err
    assert "INCOMPLETE" in text or "incomplete" in text, err

    code, out, err = cli(monkeypatch, capsys, "sweep", "cfg.toml", "--threads", "1", "--quiet")
    assert code == 0, err
    assert "damaged chunk set aside" in " ".join(err.split()) and "dataset complete" in out
    (q,) = (part / "_quarantine").glob("chunk-000002.*.parquet")
    assert q.read_bytes() == broken  # kept as it was, never deleted
    assert bits(read_all(tmp_path / "res")) == bits(read_all(finished))
    code, out, err = cli(monkeypatch, capsys, "info", "res", "--json")
    (d,) = json.loads(out)
    assert d["damaged"] == [] and len(d["quarantined"]) == 1 and d["manifest"]


def test_output_to_a_pipe_is_not_wrapped_or_cut(finished, monkeypatch, capsys):
    monkeypatch.delenv("COLUMNS", raising=False)
    deep = str(next(finished.rglob("_scenario.json")).parent)
    assert len(deep) > 80
    code, out, err = cli(monkeypatch, capsys, "info", finished)
    assert code == 0, err
    assert "…" not in out
    (line,) = [ln for ln in out.splitlines() if ln.lstrip().startswith("directory")]
    assert line.split()[-1] == deep


def test_pandas_and_pyarrow_read_typed_labels(finished):
    import pandas as pd
    import pyarrow.dataset as ds

    from stoop.config import load_scenario
    from stoop.schema import PARTITION_FIELDS, partitioning

    sc = load_scenario(finished.parent / "cfg.toml")
    assert [k for k, _ in PARTITION_FIELDS] == list(sc.labels)  # one layout
    df = pd.read_parquet(finished, partitioning=partitioning())
    assert len(df) == 240 and df["index"].is_unique
    for key, want in (("tau", sc.model.guidance.tau), ("xi", sc.model.guidance.xi),
                      ("chi", sc.model.guidance.chi)):
        assert df[key].dtype == "float64" and (df[key] == want).all()
    assert df["N"].dtype == "float64" and str(df["outcome"].dtype) == "category"
    t = ds.dataset(finished, format="parquet", partitioning=partitioning()).to_table()
    assert t.schema.field("tau").type == "double" and t.num_rows == 240
    assert t.schema.field("scenario").type == "string"


def test_slurm_verify_checks_the_same_checksum(copy, tmp_path):
    """scripts/slurm/verify.sh (by hand, no SLURM needed) names a chunk that fails it."""
    import os
    import subprocess

    repo = Path(__file__).resolve().parents[2]
    part = next(copy.rglob("_scenario.json")).parent
    env = dict(os.environ, PYTHONPATH=str(repo), COLUMNS="200")
    verify = [str(repo / "scripts/slurm/verify.sh"), str(copy), "3"]
    r = subprocess.run(verify, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    _flip_value_bit(part / "chunk-000002.parquet")
    r = subprocess.run(verify, env=env, capture_output=True, text=True, timeout=120)
    text = " ".join(r.stdout.split())
    assert r.returncode == 1, r.stdout + r.stderr
    assert "damaged chunk 2" in text and "content checksum mismatch" in text, text
    assert "shards with work left: 2 of 3" in text, text


def test_last_shard_checks_the_other_shards_chunks_before_the_manifest(finished, tmp_path):
    """Shard 1/2 checks shard 0's chunks only at the end: a corrupt one is set aside."""
    from stoop.plan import Shard

    write_tiny(tmp_path / "cfg.toml", **CONFIG)
    sc = load_scenario(tmp_path / "cfg.toml", {"out": str(tmp_path / "res")})
    for _ in Sweep(sc, threads=1, shard=Shard(0, 2)).run():
        pass
    part = next((tmp_path / "res").rglob("_scenario.json")).parent
    _flip_value_bit(part / "chunk-000002.parquet")  # a chunk of shard 0
    sw = Sweep(sc, threads=1, shard=Shard(1, 2))
    assert sw.set_aside == []  # its own chunks only, at the start
    for _ in sw.run():
        pass
    assert not sw.complete and not (part / "_manifest.json").exists()
    assert "content checksum mismatch" in sw.store.finalize_set_aside[0]
    assert len(list(part.glob("_quarantine/chunk-000002.*.parquet"))) == 1
    sw = Sweep(sc, threads=1, shard=Shard(0, 2))
    assert [c.id for c in sw.todo] == [2]
    for _ in sw.run():
        pass
    assert sw.complete
    assert bits(read_all(tmp_path / "res")) == bits(read_all(finished))

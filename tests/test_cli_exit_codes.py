"""Exit codes of failures that are not bad input: a lost Dask cluster, an OSError mid-run."""

from __future__ import annotations

import sys

import pytest

import stoop.cli.sweep as cli_sweep
from stoop.cli import main

pytest.importorskip("distributed")


def _main(monkeypatch, capsys, *args: str) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", ["stoop", *args])
    with pytest.raises(SystemExit) as exc:
        main()
    return exc.value.code, capsys.readouterr().err


def test_lost_scheduler_is_one_line_and_exit_1(monkeypatch, capsys, tmp_path):
    from distributed.client import FuturesCancelledError

    def lost(*a, **k):
        raise FuturesCancelledError([])  # what Client raises when its scheduler is gone

    monkeypatch.setattr(cli_sweep, "_run_dask", lost)
    code, err = _main(monkeypatch, capsys, "sweep", "configs/quick.toml", "--out",
                      str(tmp_path), "--scheduler", "tcp://127.0.0.1:1")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1 and len(lines) == 1, err
    assert "Dask cluster tcp://127.0.0.1:1 failed mid-run (FuturesCancelledError" in lines[0]
    assert "rerun the same command" in lines[0]


def test_other_errors_are_not_disguised(monkeypatch, capsys, tmp_path):
    def bug(*a, **k):
        raise ZeroDivisionError("a bug, not the cluster")

    monkeypatch.setattr(cli_sweep, "_run_dask", bug)
    argv = ["stoop", "sweep", "configs/quick.toml", "--out", str(tmp_path), "--scheduler",
            "tcp://127.0.0.1:1"]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(ZeroDivisionError):
        main()


def test_oserror_mid_run_exits_1_naming_the_file(monkeypatch, capsys, tmp_path):
    import errno

    def full(*a, **k):
        where = str(tmp_path / "chunk-000003.parquet")
        raise OSError(errno.ENOSPC, "No space left on device", where)

    monkeypatch.setattr(cli_sweep, "_execute", full)
    code, err = _main(monkeypatch, capsys, "sweep", "configs/quick.toml", "--out", str(tmp_path),
                      "--quiet")
    assert code == 1 and "chunk-000003.parquet: No space left on device (ENOSPC)" in err, err

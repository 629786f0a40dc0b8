"""The end-of-sweep summary keeps a slow first kernel call (loading the kernel, or compiling
it on a checkout's first run) apart from the rate a user can expect (issue #20)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from stoop.cli import sweep as cli_sweep
from stoop.sweep import BatchReport


def _summary(capsys, monkeypatch, first_s: float) -> str:
    clock = [0.0]  # the CLI's clock: the first call takes first_s, the rest 10 s
    monkeypatch.setattr(cli_sweep, "time", SimpleNamespace(perf_counter=lambda: clock[0]))
    tally = cli_sweep._Tally(total=300, already=0)
    clock[0] = first_s
    tally.add(BatchReport(0, 0, 100, (10, 90, 0, 0), 1_000_000, first_s, None))
    clock[0] = first_s + 10.0
    tally.add(BatchReport(0, 100, 300, (20, 180, 0, 0), 2_000_000, 10.0, "chunk-0.parquet"))
    sw = SimpleNamespace(kernel_s=first_s + 10.0, written=["chunk-0.parquet"], by_others=[],
                         scenario=SimpleNamespace(out=Path("results"), partition="p"),
                         interrupted=False, complete=True)
    cli_sweep._print_summary(sw, tally, SimpleNamespace())
    return capsys.readouterr().out


def test_a_slow_first_call_is_named_with_the_rate_after_it(capsys, monkeypatch):
    out = " ".join(_summary(capsys, monkeypatch, 100.0).split())
    assert "300 engagements saved" in out
    assert "first kernel call (100 engagements)" in out
    assert "after it: 20.0 eng/s" in out  # 200 engagements in the last 10 s


def test_a_quick_first_call_is_not_mentioned(capsys, monkeypatch):
    assert "first kernel call" not in _summary(capsys, monkeypatch, 0.5)

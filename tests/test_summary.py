"""The end-of-sweep summary keeps a slow first kernel call (loading the kernel, or compiling
it on a checkout's first run) apart from the rate a user can expect (issue #20)."""

from __future__ import annotations

import time
from pathlib import Path
from types import SimpleNamespace

from stoop.cli import sweep as cli_sweep
from stoop.sweep import BatchReport


def _summary(capsys, first_s: float) -> str:
    tally = cli_sweep._Tally(total=300, already=0)
    tally.t0 = time.perf_counter() - first_s  # the first call ends now, first_s after t0
    tally.add(BatchReport(0, 0, 100, (10, 90, 0, 0), 1_000_000, first_s, None))
    tally.t0 -= 10.0  # and the rest took 10 s more (t0 moved back: first_s is kept)
    tally.add(BatchReport(0, 100, 300, (20, 180, 0, 0), 2_000_000, 10.0, "chunk-0.parquet"))
    sw = SimpleNamespace(kernel_s=first_s + 10.0, written=["chunk-0.parquet"], by_others=[],
                         scenario=SimpleNamespace(out=Path("results"), partition="p"),
                         interrupted=False, complete=True)
    cli_sweep._print_summary(sw, tally, SimpleNamespace())
    return capsys.readouterr().out


def test_a_slow_first_call_is_named_with_the_rate_after_it(capsys):
    out = " ".join(_summary(capsys, 100.0).split())
    assert "300 engagements saved" in out
    assert "first kernel call (100 engagements)" in out
    assert "after it: 20.0 eng/s" in out  # 200 engagements in the last 10 s


def test_a_quick_first_call_is_not_mentioned(capsys):
    assert "first kernel call" not in _summary(capsys, 0.5)

"""Output a biologist can read (issue 21): the wording of messages, help and info lines."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from stoop.cli import main
from stoop.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def _run(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["stoop", *args])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_usage_error_is_one_line(monkeypatch, capsys):
    code, _, err = _run(monkeypatch, capsys, "analyze", "--bogus")
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: No such option: --bogus"), err


def test_help_has_no_bool_placeholder(monkeypatch, capsys):
    code, out, _ = _run(monkeypatch, capsys, "analyze", "--help")
    assert code == 0 and "--json" in out and "--verbose" in out
    assert "<bool>" not in out
    code, out, _ = _run(monkeypatch, capsys, "sweep", "--help")
    assert "<bool>" not in out
    assert "Rounds of --n engagements" in " ".join(out.split())


def test_out_pointing_at_a_file_names_out(tmp_path):
    from stoop.cli.sweep import resolve_scenario

    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match=r"--out = '.*file': a results directory"):
        resolve_scenario(ROOT / "configs/quick.toml", out=f)


def test_info_manifest_line_agrees_with_the_chunks():
    from stoop.cli.sweep import _manifest_text, _sampling_text

    assert _manifest_text(True, 0).startswith("written: the sweep finished")
    assert "1 chunk(s) are missing now" in _manifest_text(True, 1)
    assert _manifest_text(False, 3).startswith("not written")
    # round 0 of an adaptive sweep is the scenario's own design, not "0.5 focused"
    r0 = _sampling_text("adaptive", {"round": 0, "points": [], "fraction": 0.5,
                                     "half_width": 0.05})
    assert "focused" not in r0.replace("none focused", "") and "own design" in r0


def test_empty_scenario_is_named(tmp_path, monkeypatch, capsys):
    from stoop.analysis.synthetic import Surface, write_synthetic

    write_synthetic(tmp_path, 3000, seed=1, surface=Surface(p_max=0.5))
    empty = {"scenario": "empty", "prey": "smooth", "tau": "0.05", "xi": "0.007", "chi": "0.0"}
    for p in write_synthetic(tmp_path, 3000, seed=2, labels=empty, chunk_rows=1000):
        p.unlink()
    code, _, err = _run(monkeypatch, capsys, "analyze", str(tmp_path), "--bins", "10",
                        "--splines", "5")
    assert code == 0, err
    assert "skipped scenario empty (prey=smooth" in " ".join(err.split())
    assert "0 of 3,000 planned engagements finished" in " ".join(err.split())

"""Write README's Table 1 summary and gaps paragraph from a reproduction's report.json.

    python scripts/readme_reproduction.py [--report DIR] [--archive]

Reads DIR/report.json (default docs/reproduction; `stoop reproduce` writes it beside
REPORT.md) and rewrites the text between ``<!-- reproduction:begin -->`` and
``<!-- reproduction:end -->`` in README.md: the summary table (each Table 1 number beside
the paper's, with its verdict), the verdict counts, the gaps paragraph, and how the
report was made (command, machine, kernel identities, compute in core-hours). Every
figure comes from report.json (`stoop.reproduce.summary.render`, the same lines as
REPORT.md's summary). Without a report.json it changes nothing.

`--archive` first moves what it replaces into docs/reproduction/REPORT-previous-baseline.md,
once: README's block as it stands, and docs/reproduction/REPORT.md when that is not yet a
report rendered from report.json (the hand-written 32 000-row report). Run it before the
new report is copied into docs/reproduction.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop.reproduce import summary  # noqa: E402

BEGIN, END = "<!-- reproduction:begin -->", "<!-- reproduction:end -->"
ARCHIVED = "<!-- archived by scripts/readme_reproduction.py -->"
#: What a REPORT.md rendered from report.json says of itself (stoop.reproduce.report).
GENERATED = "Generated from report.json"


def block(doc: dict) -> str:
    """README's reproduction block from report.json's document."""
    c, m = doc["compute"], doc["machine"]
    n = ", ".join(f"{e['name']} {e['rows']:,}" for e in doc["scenarios"]
                  if e["name"].startswith("baseline-") and e["role"] == "sweep")
    lines = [
        "Table 1 against the paper, claim by claim "
        "([docs/reproduction/REPORT.md](docs/reproduction/REPORT.md), every number from "
        "[report.json](docs/reproduction/report.json); the verdict rules are written there):",
        "", *summary.render(doc["summary"]), "",
        f"How it was made: `{doc['command']}` on {m['cpu']} ({m['cores']} cores); rows per "
        f"baseline: {n or '—'}; kernel identities "
        f"{', '.join(doc['kernel_identities_of_the_chunks']) or '—'}; compute "
        f"{c['wall_s'] / 3600:,.1f} h of chunk wall time, {c['core_hours']:,.1f} core-hours "
        "(Σ wall × threads over chunks). The previous report (32 000 rows per baseline) is "
        "[docs/reproduction/REPORT-previous-baseline.md]"
        "(docs/reproduction/REPORT-previous-baseline.md).",
    ]
    return "\n".join(lines)


def split(text: str) -> tuple[str, str, str]:
    """README as (before the block, the block, after it)."""
    if BEGIN not in text or END not in text:
        raise SystemExit(f"README.md has no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    mid, tail = rest.split(END, 1)
    return head, mid.strip("\n"), tail


def archive(old_block: str, report_md: Path, previous: Path) -> bool:
    """Append README's old block (and a hand-written REPORT.md) to `previous`, once."""
    text = previous.read_text() if previous.exists() else ""
    if ARCHIVED in text:
        return False
    parts = [text.rstrip("\n"), "", "---", "", ARCHIVED, "",
             "# README's Table 1 before issue 23 (32 000 engagements per baseline)", "",
             old_block]
    if report_md.exists() and GENERATED not in report_md.read_text():
        parts += ["", "---", "", "# docs/reproduction/REPORT.md before issue 23", "",
                  "Its figures were replaced by those of the issue-23 report.", "",
                  report_md.read_text().rstrip("\n")]
    previous.write_text("\n".join(parts) + "\n")
    return True


def main(argv: Sequence[str] | None = None, root: Path = ROOT) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", type=Path, default=root / "docs" / "reproduction",
                    help="the directory holding report.json")
    ap.add_argument("--archive", action="store_true",
                    help="first move the replaced text into REPORT-previous-baseline.md")
    a = ap.parse_args(argv)
    src = a.report / "report.json"
    if not src.exists():
        print(f"no {src}: README.md unchanged")
        return 0
    doc = json.loads(src.read_text())
    readme = root / "README.md"
    head, old, tail = split(readme.read_text())
    if a.archive:
        rep = root / "docs" / "reproduction"
        done = archive(old, rep / "REPORT.md", rep / "REPORT-previous-baseline.md")
        print("archived the old Table 1" if done else "already archived")
    readme.write_text(f"{head}{BEGIN}\n{block(doc)}\n{END}{tail}")
    print(f"README.md: reproduction block rewritten from {src}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

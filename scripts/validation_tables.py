"""Write docs/validation.md's lanes-vs-scalar table from benchmarks/results/lanes_vs_scalar.json.

    python scripts/lanes_vs_scalar.py --keep --case ...   # measures (long), writes the JSON
    python scripts/validation_tables.py                   # rewrites the table
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- lanes-vs-scalar:begin -->", "<!-- lanes-vs-scalar:end -->"


def table(doc: dict) -> str:
    rows = {**doc.get("per_prey", {}), **doc.get("per_case", {})}
    lines = ["| case | n | catch rate lanes / scalar | catch p | outcomes p | intercept "
             "speed lanes / scalar (m/s), p | same outcome | kernels |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        k = r.get("kernel_id") or r.get("kernel_hash") or {}
        lines.append(
            f"| {name} | {r.get('n', doc.get('n_per_case', doc.get('n_per_prey'))):,} | "
            f"{r['catch_rate_lanes']:.2%} / {r['catch_rate_scalar']:.2%} | {r['catch_p']:.2f} | "
            f"{r['outcomes_p']:.2f} | {r['mean_intercept_speed_lanes']:.1f} / "
            f"{r['mean_intercept_speed_scalar']:.1f}, {r['intercept_speed_p']:.2f} | "
            f"{r['same_outcome']:.2%} | {k.get('lanes', '?')} / {k.get('scalar', '?')} |")
    return "\n".join(lines)


def main() -> None:
    doc = json.loads((ROOT / "benchmarks/results/lanes_vs_scalar.json").read_text())
    path = ROOT / "docs" / "validation.md"
    text = path.read_text()
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(f"{head}{BEGIN}\n{table(doc)}\n{END}{tail}")
    print(f"{path}: lanes-vs-scalar table rewritten")


if __name__ == "__main__":
    main()

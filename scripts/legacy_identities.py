"""Generate stoop.compat.LEGACY: legacy source hashes -> the identity they are proven equal to.

    python scripts/legacy_identities.py

Run once, when identities by behaviour replaced source hashes (issue #19). For every
tests/data/equivalence-<hash>.npz (a legacy kernel's results, written by its own
checkout) it runs the same engagements through this checkout's kernel of that kind; a
fixture reproduced bit for bit maps its hash onto this kernel's identity
(stoop.fingerprint.kernel_id). It prints the table to paste into stoop/compat.py, and
the hashes it could not map (their directories stay refused). tests/test_compat.py checks
the table against the same fixtures.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop.fingerprint import kernel_id  # noqa: E402
from tests import equivalence  # noqa: E402


def main() -> None:
    legacy = None
    table, unmapped = {}, []
    for path in sorted((ROOT / "tests" / "data").glob("equivalence-*.npz")):
        stored = np.load(path)
        old = str(stored["kernel_hash"])
        kind = str(stored["kernel"]) if "kernel" in stored.files else "scalar"
        keys = [k for k in stored.files if k not in ("kernel_hash", "kernel")]
        if any(k.startswith("batch/") for k in keys):
            legacy = legacy if legacy is not None else equivalence.compute()
            current = legacy
        else:
            current = {**equivalence.extended(kind), **equivalence.extended_traces(kind)}
        same = sorted(keys) == sorted(current) and all(
            stored[k].tobytes() == current[k].tobytes() for k in keys
        )
        if same:
            table[old] = kernel_id(kind)
        else:
            unmapped.append(f"{old} ({kind})")
    print("LEGACY: dict[str, str] = {")
    for old, ident in table.items():
        print(f'    "{old}": "{ident}",')
    print("}")
    print("not reproduced, left unmapped:", ", ".join(unmapped) or "none")


if __name__ == "__main__":
    main()

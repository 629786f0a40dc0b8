"""Store this checkout's fingerprint set results: tests/data/fingerprint-<identity>.npz.

    python scripts/fingerprint_fixture.py

One file per kernel (scalar, lanes), named by the identity they digest to
(stoop.fingerprint). A later kernel whose results changed on none of these rows (a set
grown by a case, say) is proven equivalent by reproducing the file: the evidence for a
stoop.compat.EQUIVALENT entry. tests/test_fingerprint.py requires the file of the
current identity, so a change of bits is noticed and recorded.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from stoop import fingerprint  # noqa: E402


def main() -> None:
    for kind in ("scalar", "lanes"):
        rows = fingerprint.results(kind)
        ident = fingerprint.digest(kind, rows)
        assert ident == fingerprint.kernel_id(kind), (ident, fingerprint.kernel_id(kind))
        path = ROOT / "tests" / "data" / f"fingerprint-{ident}.npz"
        np.savez_compressed(path, identity=np.array(ident), **rows)
        print(path.relative_to(ROOT))


if __name__ == "__main__":
    main()

"""Numba cache location keyed by a hash of the jitted sources.

numba's cache=True misses edits to callees in other files (numba#1833), so the
cache directory is named after a hash of every file that holds @njit code; an
edit anywhere gives a fresh directory. The same hash goes into every output file.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

_ROOT = Path(__file__).parent
#: Top-level files that numba compiles or freezes constants from (besides physics/).
_JIT_FILES = ("_jit.py", "codes.py", "kernel.py", "rng.py", "species.py", "sampling.py")


@lru_cache(maxsize=1)
def kernel_hash() -> str:
    """SHA-256 (first 16 hex digits) of the sources that numba compiles."""
    files = sorted((_ROOT / "physics").glob("*.py")) + [_ROOT / f for f in _JIT_FILES]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def configure_numba_cache() -> str:
    """Point numba's cache at <base>/stoop-<hash> before any @njit is decorated.

    base is $NUMBA_CACHE_DIR, else $STOOP_CACHE_DIR, else ~/.cache/stoop.
    """
    base = os.environ.get("STOOP_NUMBA_BASE")
    if base is None:
        base = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("STOOP_CACHE_DIR")
        base = base or str(Path.home() / ".cache" / "stoop")
        os.environ["STOOP_NUMBA_BASE"] = base  # child processes keep the same base
    path = str(Path(base) / f"stoop-{kernel_hash()}")
    os.environ["NUMBA_CACHE_DIR"] = path
    import numba

    numba.config.CACHE_DIR = path
    return path

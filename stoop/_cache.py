"""Numba cache location keyed by a hash of the jitted sources.

numba's cache=True misses edits to callees in other files (numba#1833), so the
cache directory is named after a hash of every file that holds @njit code; an
edit anywhere gives a fresh directory.
"""

from __future__ import annotations

import hashlib
import os
from functools import cache
from pathlib import Path

_ROOT = Path(__file__).parent
#: Top-level files that numba compiles or freezes constants from (besides physics/, kernels/).
_JIT_FILES = ("_jit.py", "codes.py", "rng.py", "species.py", "sampling.py")


@cache
def source_hash() -> str:
    """SHA-256 (first 16 hex digits) of every source numba compiles: the cache key.

    It changes with any edit, a comment included, so it keys the compiled code only;
    what a dataset records is the kernel's behaviour (stoop.fingerprint).
    """
    files = sorted((_ROOT / "physics").glob("*.py")) + sorted((_ROOT / "kernels").glob("*.py"))
    files += [_ROOT / f for f in _JIT_FILES]
    h = hashlib.sha256()
    for f in files:
        h.update(f.relative_to(_ROOT).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _cache_key() -> str:
    """The numba cache directory's key: every jitted source."""
    return source_hash()


def configure_numba_cache() -> str:
    """Point numba's cache at <base>/stoop-<hash> before any @njit is decorated.

    base is $NUMBA_CACHE_DIR, else $STOOP_CACHE_DIR, else ~/.cache/stoop.
    """
    base = os.environ.get("STOOP_NUMBA_BASE")
    if base is None:
        base = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("STOOP_CACHE_DIR")
        base = base or str(Path.home() / ".cache" / "stoop")
        os.environ["STOOP_NUMBA_BASE"] = base  # child processes keep the same base
    path = str(Path(base) / f"stoop-{_cache_key()}")
    os.environ["NUMBA_CACHE_DIR"] = path
    import numba

    numba.config.CACHE_DIR = path
    return path

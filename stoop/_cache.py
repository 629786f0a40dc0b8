"""Numba cache location keyed by a hash of the jitted sources.

numba's cache=True misses edits to callees in other files (numba#1833), so the
cache directory is named after a hash of every file that holds @njit code; an
edit anywhere gives a fresh directory. The same hash goes into every output file.
"""

from __future__ import annotations

import hashlib
import os
from functools import cache
from pathlib import Path

_ROOT = Path(__file__).parent
#: Top-level files that numba compiles or freezes constants from (besides physics/).
_JIT_FILES = ("_jit.py", "codes.py", "kernel.py", "rng.py", "species.py", "sampling.py")
#: The batch kernels (`[run] kernel`) and the files only each adds to the scalar kernel's.
KERNELS = ("scalar", "lanes")
_KERNEL_FILES = {"scalar": (), "lanes": ("lanes.py", "lanemath.py")}


@cache
def kernel_hash(kernel: str = "scalar") -> str:
    """SHA-256 (first 16 hex digits) of the sources that numba compiles for `kernel`.

    The scalar kernel's hash covers the files it always had, so it stays what it was;
    the lanes kernel's covers those, its own file and its name.
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel = {kernel!r}: must be one of {', '.join(KERNELS)}")
    files = sorted((_ROOT / "physics").glob("*.py")) + [_ROOT / f for f in _JIT_FILES]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    if kernel != "scalar":
        h.update(f"kernel={kernel}".encode())
        for name in _KERNEL_FILES[kernel]:
            h.update(name.encode())
            h.update((_ROOT / name).read_bytes())
    return h.hexdigest()[:16]


def _cache_key() -> str:
    """The numba cache directory's key: every jitted source (the lanes kernel's hash covers
    the scalar kernel's files too), so that an edit to any of them gives a fresh cache."""
    return kernel_hash("lanes")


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

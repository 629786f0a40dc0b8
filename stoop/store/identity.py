"""A scenario directory's identity: what may resume or extend it, and how its kernel
relates to this checkout's.

Every check of the kernel identity a directory records (its ``kernel_hash``, compared on
resume through `stoop.compat`, and reported by `kernel_status` for `stoop info` and
`stoop analyze`) is in this module, so it can be replaced in one place. The writer only
copies ``kernel_hash`` into the manifest (`ParquetStore.finalize`) and hands it to
`kernel_status` (`ParquetStore.describe`); `stoop.sweep.identity` sets it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from stoop import _cache, compat
from stoop.config import rows_hash
from stoop.errors import DataError
from stoop.schema import FORMAT_VERSION
from stoop.store.difference import describe_difference


def check_identity(old: Mapping[str, Any], new: Mapping[str, Any], where: str,
                   notes: list[str]) -> bool:  # fmt: skip
    """Refuse `new` where `old` is stored; return True when `new` extends `old`.

    Extending means the same rows (`stoop.config.rows_hash`: everything but run.out,
    run.n and run.chunk), the same chunk size and a larger n: row i depends on
    (config, seed, i) alone and chunk c is [cK, (c+1)K) whatever n, so every full chunk
    already written is a chunk of the larger plan too. A line worth showing the user (an
    equivalent kernel) is appended to `notes`.
    """
    if old.get("format") != FORMAT_VERSION:
        raise DataError(
            f"{where} holds results format {old.get('format')!r}; this stoop writes format "
            f"{FORMAT_VERSION}. Use another --out, or --fresh to discard them."
        )
    extend = False
    for key, what in (("kernel_hash", "kernel (physics code)"), ("config_hash", "config")):
        if old.get(key) == new.get(key):
            continue
        if key == "kernel_hash":
            line = compat.note(str(old.get(key)), str(new.get(key)))
            if line is not None:  # proven bit-identical: resumable (stoop.compat)
                if line not in notes:
                    notes.append(line)
                continue
        elif _extends(old, new, where):
            extend = True
            continue
        diff = describe_difference(old.get("config", {}), new.get("config", {}))
        raise DataError(
            f"{where} holds a run of a different {what}: {key} {old.get(key)} there, "
            f"{new.get(key)} here ({diff}). Results of both cannot be mixed: use "
            "another --out, or --fresh to discard the old results and start afresh."
        )
    return extend


def _extends(old: Mapping[str, Any], new: Mapping[str, Any], where: str) -> bool:
    """True if `new` is `old` with a larger n; refuse a smaller n or another chunk size."""
    if rows_hash(old.get("config", {})) != rows_hash(new.get("config", {})):
        return False
    if old.get("chunk") != new.get("chunk"):
        raise DataError(
            f"{where} holds the same config with chunk = {old.get('chunk')}; here chunk = "
            f"{new.get('chunk')}. A dataset grows only with the chunk size it was started "
            f"with (its chunk files are cut at it): use --chunk {old.get('chunk')}, or "
            "another --out."
        )
    if new["n"] < old["n"]:
        raise DataError(
            f"{where} holds {old['n']:,} planned engagements of this config; --n/n = "
            f"{new['n']:,} would shrink it, which stoop never does (finished rows are not "
            f"discarded): use --n {old['n']} or larger to resume or extend it, or another "
            "--out. To analyse fewer rows, use stoop.store.prefix_rows."
        )
    return new["n"] > old["n"]


def extended_identity(old: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """The identity of `old` grown to `new`'s n: `new`'s plan, `old`'s creation, the history.

    ``extended`` lists every earlier plan ({n, config_hash, at, stoop_version}); chunk
    footers written under an earlier plan carry its config_hash and stay valid.
    """
    ident = dict(new)
    for key in ("created", "stoop_version", "git_commit"):
        if key in old:
            ident[key] = old[key]
    step = {"n": old["n"], "config_hash": old["config_hash"], "at": new.get("created"),
            "stoop_version": new.get("stoop_version")}  # fmt: skip
    ident["extended"] = [*old.get("extended", []), step]
    return ident


def plan_hashes(ident: Mapping[str, Any]) -> set[str]:
    """Config hashes a chunk footer of this directory may carry (current and earlier plans)."""
    return {ident["config_hash"], *(e["config_hash"] for e in ident.get("extended", []))}


def kernel_status(found: str, kernel: str = "scalar") -> dict[str, Any]:
    """How a directory's kernel hash relates to this checkout's kernel (for `info`, `analyze`).

    `kernel` is the batch kernel the directory's config names (`[run] kernel`).

    Returns ``{"hash", "current", "same", "equivalent", "note"}``; `note` is the one line
    of `stoop.compat.note` when the two differ but are proven equivalent, else None.
    """
    current = _cache.kernel_hash(kernel)
    return {
        "hash": found, "current": current, "same": found == current,
        "equivalent": compat.equivalent(found, current), "note": compat.note(found, current),
    }  # fmt: skip


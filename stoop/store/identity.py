"""A scenario directory's identity: what may resume or extend it, and how its kernel
relates to this checkout's.

Every check of the kernel identity a directory records (its ``kernel_id``, the identity by
behaviour of stoop.fingerprint, or an older directory's ``kernel_hash``, both read through
`stoop.compat.recorded_identity`) is in this module: compared on resume, and reported by
`kernel_status` for `stoop info` and `stoop analyze`. `stoop.sweep.identity` sets it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from stoop import compat, fingerprint
from stoop.config import rows_hash
from stoop.errors import DataError
from stoop.schema import FORMAT_VERSION
from stoop.store.difference import describe_difference


def check_identity(old: Mapping[str, Any], new: Mapping[str, Any], where: str,
                   notes: list[str]) -> bool:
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
    found, current = compat.recorded_identity(old), compat.recorded_identity(new)
    if found != current or "kernel_id" not in old:
        line = compat.note(old, current)
        if line is None:
            raise DataError(
                f"{where} holds a run of a different kernel (its results differ): kernel "
                f"{found} there, {current} here. Results of both cannot be mixed: use "
                "another --out, or --fresh to discard the old results and start afresh."
            )
        if line not in notes:  # proven bit-identical: resumable (stoop.compat)
            notes.append(line)
    if old.get("config_hash") == new.get("config_hash"):
        return False
    if _extends(old, new, where):
        return True
    diff = describe_difference(old.get("config", {}), new.get("config", {}))
    raise DataError(
        f"{where} holds a run of a different config: config_hash {old.get('config_hash')} "
        f"there, {new.get('config_hash')} here ({diff}). Results of both cannot be mixed: "
        "use another --out, or --fresh to discard the old results and start afresh."
    )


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
            "--out (a smaller sweep goes into a directory of its own)."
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
            "stoop_version": new.get("stoop_version")}
    ident["extended"] = [*old.get("extended", []), step]
    return ident


def plan_hashes(ident: Mapping[str, Any]) -> set[str]:
    """Config hashes a chunk footer of this directory may carry (current and earlier plans)."""
    return {ident["config_hash"], *(e["config_hash"] for e in ident.get("extended", []))}


def kernel_status(record: Mapping[str, Any], kernel: str = "scalar") -> dict[str, Any]:
    """How a directory's kernel relates to this checkout's (for `info`, `analyze`).

    `record` is the directory's identity, `kernel` the batch kernel its config names
    (`[run] kernel`). This checkout's identity is read from the cache only (`current`
    None until a sweep has compiled and fingerprinted the kernel: reading results never
    compiles one).

    Returns ``{"hash", "current", "same", "equivalent", "note"}``; `note` is the one line
    of `stoop.compat.note` when the two differ but are proven equivalent, else None.
    """
    found = compat.recorded_identity(record)
    current = fingerprint.kernel_id(kernel, compute=False)
    if current is None:
        return {"hash": found, "current": None, "same": None, "equivalent": None,
                "note": None}
    same = found == current and "kernel_id" in record
    return {
        "hash": found, "current": current, "same": same,
        "equivalent": compat.equivalent(found, current, record.get("config")),
        "note": compat.note(record, current),
    }

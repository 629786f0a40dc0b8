"""Which recorded kernel identities this checkout accepts as its own.

A results directory records ``kernel_id``, the identity by behaviour of the kernel that
wrote it (stoop.fingerprint: a digest of its results on a fixed engagement set). A sweep
resumes a directory only under the same identity, or one proven equivalent here.

Two tables map other records onto identities; each entry comes with its evidence:

- `LEGACY`: directories written before identities by behaviour recorded ``kernel_hash``,
  a hash of the jitted source bytes. Every such hash whose kernel was proven to compute
  the same bits as the identity's kernel maps to that identity. The evidence is
  ``tests/data/equivalence-<hash>.npz`` (the old kernel's results on an engagement set,
  written by its own checkout), which tests/test_compat.py requires the kernel of that
  identity to reproduce bit for bit. The table was generated once, when the identity
  replaced the hash (scripts/legacy_identities.py), and is checked by that test.
- `EQUIVALENT`: identity -> identity, for a kernel whose results changed on no engagement
  of the older set (say, the set grew a case for a new variant). The evidence is
  ``tests/data/fingerprint-<old identity>.npz``, reproduced bit for bit
  (tests/test_compat.py).
- `EQUIVALENT_WHERE`: identity -> (identity, config key, value), for a change confined to
  the code of other values of one key (say, the falcon's control-error loop, run only at
  χ > 0). The two kernels computed the same bits on every engagement of the older set
  whose model has key = value, and other bits on some of the rest. A directory of the
  older identity (or of one `EQUIVALENT` to it) resumes under the newer one only when its
  config has key = value. The evidence is the older fingerprint rows of those cases,
  reproduced bit for bit, and at least one other case that differs (else the entry
  belongs in `EQUIVALENT`); tests/test_compat.py checks both.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

#: source hash recorded by an older stoop -> the identity its kernel is proven equal to.
LEGACY: dict[str, str] = {
    # the scalar kernel's hashes, proven bit-identical to each other one by one (the
    # refactors of issues #12-#14) and to the kernels package of issue #19
    "5d5fbc8fba5c0e29": "scalar-803dadabc6e97856",
    "dfc8e8d16c577502": "scalar-803dadabc6e97856",
    "dc440dfd31aeee01": "scalar-803dadabc6e97856",
    "97e208d86a2b0499": "scalar-803dadabc6e97856",
    "e637f559369a5e3d": "scalar-803dadabc6e97856",
    # the lanes kernel's last source hash (issue #13's final code), as compiled afresh;
    # before issue #19 it was also loaded from numba's cache, which gave other last bits
    "736f915dfc7563ce": "lanes-160026a04f80189f",
}

#: identity -> the identity it was proven equivalent to.
EQUIVALENT: dict[str, str] = {
    # issue #20: the set grew the case "adaptive_continuous" (appended: the other cases keep
    # their indices); the scalar kernel's rows of the older set are unchanged
    "scalar-1213e2fe4d92aecd": "scalar-803dadabc6e97856",
    # issue #22: the set grew (after issue #20's case) by the cases of flight.roll_moment,
    # guidance.sample_phase and prey.reaction_interval; every row of the older sets is
    # unchanged, in both kernels (the lanes kernel as loaded from numba's cache)
    "scalar-9feaf56c47b713b2": "scalar-803dadabc6e97856",
    "lanes-296433e14cb2cf27": "lanes-99b68fb53d13e125",
    # issue #24: the set grew (after issue #22's cases) by the prey-evasion cases; every
    # row of the older sets is unchanged, in both kernels (the lanes kernel as loaded from
    # numba's cache)
    "scalar-20e5148588099c66": "scalar-9feaf56c47b713b2",
    "lanes-257fd8a7a94b9896": "lanes-296433e14cb2cf27",
}


#: identity -> (older identity, config key, value): equal where the config has key = value.
EQUIVALENT_WHERE: dict[str, tuple[str, str, Any]] = {
    # issue #20: the falcon's control-error stream moved from a uint64 array into the
    # float64 state (its bits), so LLVM vectorises the χ > 0 flight step (2.5x faster).
    # Its last bits moved (the fingerprint case chi_0.01: <= 4e-16 relative, same outcomes
    # and step counts); every case at χ = 0 is unchanged
    "lanes-32010f2d5cf39b42": ("lanes-257fd8a7a94b9896", "guidance.chi", 0.0),
}


def identity_of(value: str) -> str:
    """An identity ('<kernel>-<hex>') as it is, a legacy source hash as the identity it
    maps to; an unmapped hash stands for itself ('source-<hash>', equal to no kernel)."""
    if "-" in value:
        return value
    return LEGACY.get(value, f"source-{value}")


def recorded_identity(record: Mapping[str, Any]) -> str:
    """The kernel identity a record (a directory's identity, a chunk's provenance) names:
    its ``kernel_id``, or the identity its legacy ``kernel_hash`` maps to."""
    if record.get("kernel_id"):
        return str(record["kernel_id"])
    return identity_of(str(record.get("kernel_hash")))


def _classes() -> list[set[str]]:
    """The EQUIVALENT entries as equivalence classes (symmetric, transitive)."""
    classes: list[set[str]] = []
    for a, b in EQUIVALENT.items():
        hit = [c for c in classes if a in c or b in c]
        merged = {a, b}.union(*hit) if hit else {a, b}
        classes = [c for c in classes if c not in hit] + [merged]
    return classes


def _class_of(ident: str) -> set[str]:
    """The `EQUIVALENT` class of `ident` (itself alone if it has none)."""
    return next((c for c in _classes() if ident in c), {ident})


def config_value(config: Mapping[str, Any] | None, key: str) -> Any:
    """The value of dotted `key` ("guidance.chi") in a config mapping; None if absent."""
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def condition(a: str, b: str, config: Mapping[str, Any] | None) -> str | None:
    """The "key = value" of the `EQUIVALENT_WHERE` entry that makes `a` and `b` equivalent
    for `config`, or None (no such entry, or the config has another value)."""
    for new, (old, key, value) in EQUIVALENT_WHERE.items():
        cn, co = _class_of(new), _class_of(old)
        linked = (a in cn and b in co) or (a in co and b in cn)
        if linked and config_value(config, key) == value:
            return f"{key} = {value!r}"
    return None


def equivalent(a: str, b: str, config: Mapping[str, Any] | None = None) -> bool:
    """Whether identities `a` and `b` are the same or proven equivalent (for results of
    `config`, where an `EQUIVALENT_WHERE` entry holds only for some configs)."""
    return b in _class_of(a) or condition(a, b, config) is not None


def note(record: Mapping[str, Any], current: str) -> str | None:
    """One line for a directory whose record differs from `current` but is accepted;
    None if it is the same identity or not accepted. `record` is a directory's identity
    (its ``config`` decides an `EQUIVALENT_WHERE` entry)."""
    found = recorded_identity(record)
    plain = equivalent(found, current)
    where = None if plain else condition(found, current, record.get("config"))
    if not plain and where is None:
        return None
    if not record.get("kernel_id"):
        return (f"kernel hash {record.get('kernel_hash')} of these results (recorded before "
                f"identities by behaviour) is this kernel's identity {current} (stoop.compat: "
                "bit-identical results): accepted")
    if found != current:
        scope = f" for results with {where}, as these" if where else ""
        return (f"kernel {found} of these results is proven equivalent to this kernel "
                f"{current}{scope} (stoop.compat: bit-identical results): accepted")
    return None

"""The text that names how two resolved configs differ (a refused resume says it)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from stoop.model import ADDED_KEYS, READINGS

#: Keys added after results directories existed, with the value a config without the key
#: ran (docs/model.md, "Readings"), so a refusal can name the reading that changed.
IMPLICIT_BEFORE = {
    **{k: v for k, v in READINGS.items() if v is not None},
    **ADDED_KEYS,
}


def describe_difference(old: Mapping[str, Any], new: Mapping[str, Any], limit: int = 6) -> str:
    """The first few dotted keys where two resolved configs differ, as text.

    A key that the older config lacks is shown with the value it implicitly ran
    (`IMPLICIT_BEFORE`), e.g. ``flight.mode_rule: 'paper_text' (before the key existed)
    -> 'code'``.
    """

    def flat(d: Any, prefix: str = "") -> dict[str, Any]:
        if isinstance(d, Mapping):
            out: dict[str, Any] = {}
            for k, v in d.items():
                out.update(flat(v, f"{prefix}{k}."))
            return out
        return {prefix[:-1]: d}

    a, b = flat(old), flat(new)
    if a:  # an empty old config says nothing about which readings it ran
        for k, v in IMPLICIT_BEFORE.items():
            if k not in a and k in b:
                a[k] = _Implicit(v)
    diffs = [f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in sorted(set(a) | set(b))
             if a.get(k) != b.get(k) and k != "run.out"]
    more = f" (+{len(diffs) - limit} more)" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more if diffs else "only in hashes"


class _Implicit:
    """A value a config ran without naming it (shown as such in differences)."""

    def __init__(self, value: Any) -> None:
        self.value = value

    def __eq__(self, other: object) -> bool:
        return self.value == (other.value if isinstance(other, _Implicit) else other)

    def __repr__(self) -> str:
        return f"{self.value!r} (before the key existed)"

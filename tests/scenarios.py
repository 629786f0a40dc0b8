"""The tiny scenario: short engagements close to the prey (catches, near misses and
timeouts in well under a second each), as a dict or as the TOML file a user would write.

The tests use it through the `tiny_scenario` fixture (tests/conftest.py) or directly;
scripts/faults.py imports it too. It imports nothing from stoop, so a script can use it
before it decides which checkout's stoop its children run.

Overrides are the keys of the file: top-level ones (``n=480``) or ``"table.key"`` ones
(``**{"guidance.chi": 0.02}``, the spelling of stoop's own overrides); None removes a
key. ``span=s`` sets both sampling ranges to [0, s] m.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

#: The defaults (tests/test_sweep.py's tiny scenario).
TINY: dict[str, Any] = {
    "name": "tiny", "n": 40, "seed": 11, "chunk": 20, "out": "res",
    "sampling": {"altitude": [0.0, 40.0], "distance": [0.0, 40.0]},
    "integration": {"t_max": 2.0},
}


def tiny_doc(span: float | None = None, **overrides: Any) -> dict[str, Any]:
    """The tiny scenario as the dict `stoop.config.scenario_from_dict` takes."""
    doc = copy.deepcopy(TINY)
    if span is not None:
        overrides = {"sampling.altitude": [0.0, span], "sampling.distance": [0.0, span],
                     **overrides}
    for key, value in overrides.items():
        *tables, leaf = key.split(".")
        where = doc
        for t in tables:
            where = where.setdefault(t, {})
        if value is None:
            where.pop(leaf, None)
        else:
            where[leaf] = value
    return doc


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)  # keeps 2.0 a float (not 2); inf and nan are TOML's spelling too
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string for the names and paths used here
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"{v!r}: no TOML form here")


def to_toml(doc: dict[str, Any]) -> str:
    """`doc` (scalars and lists, tables nested under dotted headers) as TOML text."""
    lines: list[str] = []

    def table(prefix: str, d: dict[str, Any]) -> None:
        plain = {k: v for k, v in d.items() if not isinstance(v, dict)}
        if prefix and plain:
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in plain.items())
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)

    table("", doc)
    return "\n".join(lines) + "\n"


def tiny_toml(span: float | None = None, **overrides: Any) -> str:
    """The tiny scenario as TOML text (`tiny_doc`'s overrides)."""
    return to_toml(tiny_doc(span, **overrides))


def write_tiny(path: Path, span: float | None = None, **overrides: Any) -> Path:
    """Write the tiny scenario (`tiny_doc`'s overrides) to `path`; returns `path`."""
    path.write_text(tiny_toml(span, **overrides))
    return path

"""How a stoop number is set beside the paper's: one rule for each comparison.

The paper prints ranges ("1–6", "28.4–29", ">105") or single values. A value inside the
range agrees; outside, the difference is taken from the nearest end of the range, never
from its midpoint, so "inside" and a small difference read the same way everywhere
(`stoop envelope`, REPORT.md, the readings study).
"""

from __future__ import annotations

import math
import re


def paper_range(text: str) -> tuple[float, float] | None:
    """``"1–6"`` -> (1, 6); ``"5.6"`` -> (5.6, 5.6); ``">105"`` -> (105, inf); else None."""
    t = text.replace("−", "-").strip()
    m = re.fullmatch(r">\s*([\d.]+)", t)
    if m:
        return float(m.group(1)), math.inf
    m = re.fullmatch(r"([\d.]+)\s*[–-]\s*([\d.]+)", t)
    if m:
        return float(m.group(1)), float(m.group(2))
    try:
        v = float(t)
    except ValueError:
        return None
    return v, v


def nearest_end(value: float, lo: float, hi: float) -> float | None:
    """The end of [lo, hi] nearest to `value`, or None when `value` lies inside."""
    if lo <= value <= hi:
        return None
    return lo if value < lo else hi


def paper_difference(value: float, lo: float, hi: float) -> float:
    """Ours minus the nearest end of the paper's range [lo, hi]; 0 inside it."""
    end = nearest_end(value, lo, hi)
    return 0.0 if end is None else value - end


def relative_difference(value: float, lo: float, hi: float) -> float:
    """`paper_difference` as a fraction of that nearest end; 0 inside the range."""
    end = nearest_end(value, lo, hi)
    return 0.0 if end is None else (value - end) / end


def difference_text(value: float | None, lo: float, hi: float, relative: bool = False) -> str:
    """"inside", the signed difference (``+1.4``, or ``-7.3 %`` if `relative`), or "—"."""
    if value is None or not math.isfinite(value):
        return "—"
    if nearest_end(value, lo, hi) is None:
        return "inside"
    if relative:
        return f"{100 * relative_difference(value, lo, hi):+.1f} %"
    return f"{paper_difference(value, lo, hi):+.3g}"

"""The verdicts of report.json: does a number of ours reproduce the paper's, miss it, or
can the data not tell?

One principle for every rule: **misses** when the data exclude the paper's number (its
range lies outside what ours allows: an interval, or the near-optimal region's extent);
**reproduces** when they include it *and* are precise enough to have excluded values far
from it; **cannot tell** when they include it but are too imprecise for that, or when
the fit itself is not resolved (docs/analysis.md, "Resolution"). The rule of each kind is
`RULES[kind]`, written into report.json beside the verdicts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from stoop.analysis.optima import MAX_P_WIDTH
from stoop.analysis.region import RIDGE_FRACTION

REPRODUCES, MISSES, CANNOT_TELL = "reproduces", "misses", "cannot tell"
VERDICTS = (REPRODUCES, MISSES, CANNOT_TELL)

RULES: dict[str, str] = {
    "location": (
        "N*, altitude*, distance*: 'misses' when the paper's value (or range) lies outside the "
        "near-optimal region's extent along that axis (no strategy that cannot be told from "
        "our optimum has it; a region that reaches the end of the grid, the outermost row, "
        "extends to the end of the sampled range, where no row can exclude anything); "
        "'reproduces' when it lies inside and the region spans less "
        f"than {RIDGE_FRACTION:g} of the sampled range (the axis is determined); "
        "'cannot tell' when it lies inside a wider region (a ridge), or when the optimum is "
        "not resolved."
    ),
    "speed": (
        "intercept speed: the fitted intercept speeds of the near-optimal strategies (the "
        "Fig 5 speed bands whose best fitted P reaches the region's threshold) against the "
        "paper's range: 'misses' when disjoint; 'reproduces' when they overlap and span "
        f"less than {RIDGE_FRACTION:g} of the observed catch speeds; 'cannot tell' "
        "otherwise, or when the optimum is not resolved. Without a speed map the 95 % "
        "interval at the optimum stands in for the bands."
    ),
    "p": (
        "a catch probability: 'misses' when the paper's value (or range) lies outside our "
        "95 % interval; 'reproduces' when it lies inside and the interval is at most "
        f"{MAX_P_WIDTH:g} wide; 'cannot tell' when inside a wider interval, when we have no "
        "interval, when the raw catch rate around the point excludes the fit, or when too "
        "few rows lie around the point for the raw rate to check it (where a fit saturates "
        "over few rows its interval collapses, e.g. to [100 %, 100 %]: narrow, not precise)."
    ),
    "point": (
        "the paper's whole Table 1 strategy: 'misses' when no point of its box has a fitted "
        "P reaching the near-optimal threshold (paper_table1.in_region false); "
        "'reproduces' when one does and the region is a ridge along no axis; 'cannot tell' "
        "when one does but the region is a ridge, or when the optimum is not resolved."
    ),
    "trend": (
        "a claimed direction over parameter values (each scenario's interval: the 95 % "
        "interval of max P, or the near-optimal region's extent for a location): "
        "'reproduces' when the point estimates move the claimed way at every step and the "
        "first and last intervals are disjoint in that direction; 'misses' when some later "
        "interval lies wholly on the wrong side of an earlier one; 'cannot tell' otherwise."
    ),
    "flat": (
        "a claimed robustness (no change): 'reproduces' when all intervals share a point "
        f"and none spans {RIDGE_FRACTION:g} of the range or more; 'misses' when two "
        "intervals are disjoint; 'cannot tell' otherwise."
    ),
    "high": (
        "'a high-altitude stoop is best': per scenario the near-optimal region's altitude "
        "extent against the middle of the sampled altitude range: 'reproduces' when every "
        "region lies wholly above it, 'misses' when some region lies wholly below it, "
        "'cannot tell' otherwise."
    ),
    "similar": (
        "'both delay forms give highly similar results': 'misses' when the two near-optimal "
        "regions' extents are disjoint along some axis or the two 95 % intervals of max P "
        "are disjoint; 'reproduces' when they overlap everywhere and neither region is a "
        "ridge; 'cannot tell' otherwise."
    ),
    "direction": (
        "a claimed sign of a difference of two max P: 'reproduces' when the two 95 % "
        "intervals are disjoint the claimed way, 'misses' when disjoint the other way, "
        "'cannot tell' when they overlap or one has no interval."
    ),
}

Interval = tuple[float, float]


def _finite(*xs: float | None) -> bool:
    return all(x is not None and math.isfinite(x) for x in xs)


def overlaps(a: Interval, b: Interval) -> bool:
    """Whether closed intervals a and b share a point."""
    return a[0] <= b[1] and b[0] <= a[1]


def location(paper: Interval | None, extent: Interval | None, span: float | None,
             resolved: bool) -> str:
    """`RULES["location"]`: paper range against the region's extent (span: its fraction)."""
    if paper is None or extent is None or span is None:
        return CANNOT_TELL
    if not resolved:
        return CANNOT_TELL
    if not overlaps(paper, extent):
        return MISSES
    return REPRODUCES if span < RIDGE_FRACTION else CANNOT_TELL


def speed(paper: Interval | None, extent: Interval | None, span: float | None,
          resolved: bool) -> str:
    """`RULES["speed"]`: the near-optimal intercept speeds against the paper's range."""
    return location(paper, extent, span, resolved)


def raw_checks(support: Mapping[str, Any] | None) -> tuple[bool, bool]:
    """(supported, checkable) of a point's raw-rate check (`Support.as_dict()` in
    report.json; no check recorded: both True), as `probability` takes them."""
    sup = support or {}
    return bool(sup.get("supported", True)), bool(sup.get("checkable", True))


def probability(paper: Interval | None, ours: Interval | None, supported: bool = True,
                checkable: bool = True) -> str:
    """`RULES["p"]`: the paper's value (or range) against our 95 % interval (`supported`,
    `checkable`: the raw-rate check of the point, stoop.analysis.support.Support)."""
    if paper is None or ours is None or not _finite(*ours) or not supported or not checkable:
        return CANNOT_TELL
    if not overlaps(paper, ours):
        return MISSES
    return REPRODUCES if ours[1] - ours[0] <= MAX_P_WIDTH else CANNOT_TELL


def point(in_region: bool | None, ridge_axes: Sequence[str], resolved: bool) -> str:
    """`RULES["point"]`: the paper's whole strategy against the near-optimal region."""
    if in_region is None or not resolved:
        return CANNOT_TELL
    if not in_region:
        return MISSES
    return CANNOT_TELL if ridge_axes else REPRODUCES


def trend(values: Sequence[float], intervals: Sequence[Interval], want: str) -> str:
    """`RULES["trend"]`: `values` (ordered by the parameter) should go `want` ("down"/"up")."""
    if len(values) < 2:
        return CANNOT_TELL
    sign = -1.0 if want == "down" else 1.0
    for i in range(len(intervals)):  # a later interval wholly on the wrong side
        for j in range(i + 1, len(intervals)):
            a, b = intervals[i], intervals[j]
            wrong = b[0] > a[1] if sign < 0 else b[1] < a[0]
            if wrong:
                return MISSES
    steps = [sign * (b - a) for a, b in zip(values, values[1:], strict=False)]
    first, last = intervals[0], intervals[-1]
    apart = last[1] < first[0] if sign < 0 else last[0] > first[1]
    return REPRODUCES if all(d > 0 for d in steps) and apart else CANNOT_TELL


def flat(intervals: Sequence[Interval], spans: Sequence[float] | None = None) -> str:
    """`RULES["flat"]`: the intervals should share a point, none of them a ridge."""
    if len(intervals) < 2:
        return CANNOT_TELL
    if max(lo for lo, _ in intervals) > min(hi for _, hi in intervals):
        return MISSES  # on a line, no common point means two disjoint intervals
    if spans is not None and any(s >= RIDGE_FRACTION for s in spans):
        return CANNOT_TELL
    return REPRODUCES


def high(extents: Sequence[Interval], middle: float) -> str:
    """`RULES["high"]`: every region's altitude extent above `middle`."""
    if not extents:
        return CANNOT_TELL
    if any(hi < middle for _, hi in extents):
        return MISSES
    return REPRODUCES if all(lo > middle for lo, _ in extents) else CANNOT_TELL


def similar(extents_a: Sequence[Interval], extents_b: Sequence[Interval], p_a: Interval,
            p_b: Interval, ridge: bool) -> str:
    """`RULES["similar"]`: two optima's regions (per axis) and max-P intervals."""
    if any(not overlaps(a, b) for a, b in zip(extents_a, extents_b, strict=True)):
        return MISSES
    if not overlaps(p_a, p_b):
        return MISSES
    return CANNOT_TELL if ridge else REPRODUCES


def direction(a: Interval | None, b: Interval | None, want: str) -> str:
    """`RULES["direction"]`: is a below (`want` = "lower") or above ("higher") b?"""
    if a is None or b is None or not _finite(*a, *b):
        return CANNOT_TELL
    below, above = a[1] < b[0], a[0] > b[1]
    if want == "lower":
        return REPRODUCES if below else MISSES if above else CANNOT_TELL
    return REPRODUCES if above else MISSES if below else CANNOT_TELL

"""What one parameter point computes: the evaluator interface and the kernel's evaluator.

An evaluator maps a point's values (dotted key -> value) to named outputs. The study
(stoop.sensitivity.study) only ever calls this interface, so a synthetic function with
known indices runs through the same design, persistence and analysis as the kernel does
(tests/test_sensitivity.py).

`KernelEvaluator` runs the fixed `StrategySet` at the point on the base scenario's kernel
and step (the fast path by default), with common random numbers: every point, N and
geometry runs the same engagement indices (one per azimuth) under the same seed, so two
points differ only by their parameters, and a parameter the kernel does not read changes
no output at all.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from stoop.config import Scenario, canonical_json, rows_hash, with_overrides
from stoop.sensitivity.spec import StrategySet

#: The kernel evaluator's outputs; the first three are the study's (docs/sensitivity.md).
OUTPUTS = ("peak_N", "centroid_N", "contrast", "catch_rate", "best_high", "best_low",
           "peak_N_low")
DESCRIPTIONS = {
    "peak_N": "N of the catch-rate peak at the high stoop (log-parabola through the top 3)",
    "centroid_N": "rate-weighted centre of the high stoop's profile on log N",
    "contrast": "best catch rate over N, high stoop minus low stoop",
    "catch_rate": "catch rate over the whole strategy set",
    "best_high": "best catch rate over N at the high stoop",
    "best_low": "best catch rate over N at the low stoop",
    "peak_N_low": "N of the catch-rate peak at the low stoop",
}


class Evaluator(Protocol):
    """What the study needs from a model of the outputs."""

    outputs: tuple[str, ...]
    #: The values of a reference point evaluated besides the design ({} = the base config
    #: itself), or None for none.
    base_values: Mapping[str, Any] | None

    def identity(self) -> dict[str, Any]:
        """What every point's outputs depend on besides its values (hashed by the study)."""

    def check(self, values: Mapping[str, Any]) -> None:
        """Raise ConfigError if the point cannot be evaluated (before anything runs)."""

    def key(self, values: Mapping[str, Any]) -> str:
        """A digest of everything the point's outputs depend on (resume checks it)."""

    def accepts(self, record: Mapping[str, Any], values: Mapping[str, Any]) -> bool:
        """Whether a stored point record of these values may be reused (e.g. the same or
        an equivalent kernel identity)."""

    def __call__(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """{"outputs": {name: float}, ...anything else to store with the point}."""

    def outputs_of(self, record: Mapping[str, Any]) -> dict[str, float]:
        """A stored point's outputs (the analysis reads them through this, so that an
        evaluator may derive them from what the point stored)."""


def digest(obj: Any) -> str:
    """SHA-256 (hex) of canonical JSON."""
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


class FunctionEvaluator:
    """A plain function of the values, e.g. a test function with known indices."""

    def __init__(self, fn: Callable[[Mapping[str, Any]], Mapping[str, float]],
                 outputs: tuple[str, ...], name: str,
                 base_values: Mapping[str, Any] | None = None) -> None:
        self.fn, self.outputs, self.name = fn, outputs, name
        self.base_values = base_values

    def identity(self) -> dict[str, Any]:
        return {"function": self.name, "outputs": list(self.outputs)}

    def check(self, values: Mapping[str, Any]) -> None:
        return None

    def key(self, values: Mapping[str, Any]) -> str:
        return digest({"function": self.name, "values": dict(values)})

    def accepts(self, record: Mapping[str, Any], values: Mapping[str, Any]) -> bool:
        return True

    def __call__(self, values: Mapping[str, Any]) -> dict[str, Any]:
        return {"outputs": {k: float(v) for k, v in self.fn(values).items()}}

    def outputs_of(self, record: Mapping[str, Any]) -> dict[str, float]:
        return {k: (math.nan if v is None else v) for k, v in record["outputs"].items()}


def profile_peak(N: np.ndarray, rates: np.ndarray) -> float:
    """The N of a catch-rate profile's peak, on log N.

    A single highest rate: the vertex of the parabola in log N through it and its two
    neighbours, kept between those neighbours (at the first or last N: that N). Several
    N tied at the highest rate (a profile saturated at 100 %, say): the centre, in log N,
    of the tied ones. No catch at all: NaN. The vertex moves continuously with the rates,
    where an argmax on the grid would jump by a grid step.
    """
    r = np.asarray(rates, float)
    x = np.log(np.asarray(N, float))
    if not r.max() > 0:
        return math.nan
    top = np.flatnonzero(r == r.max())
    if len(top) > 1:
        return float(math.exp(x[top].mean()))
    i = int(top[0])
    if i in (0, len(r) - 1):
        return float(N[i])
    (x0, x1, x2), (y0, y1, y2) = x[i - 1:i + 2], r[i - 1:i + 2]
    d = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d
    b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d
    return float(math.exp(min(max(-b / (2.0 * a), x0), x2)))  # a < 0: y1 is the only max


def profile_centroid(N: np.ndarray, rates: np.ndarray) -> float:
    """exp of the rate-weighted mean of log N: where along N a profile's catches lie.

    Smoother than the peak (every rate counts, none decides alone), but pulled towards
    the grid's centre by a broad profile. No catch at all: NaN.
    """
    r = np.asarray(rates, float)
    if not r.sum() > 0:
        return math.nan
    return float(math.exp((r * np.log(np.asarray(N, float))).sum() / r.sum()))


def profile_outputs(N: np.ndarray, high: np.ndarray, low: np.ndarray) -> dict[str, float]:
    """The kernel evaluator's outputs (`OUTPUTS`) from the two catch-rate profiles."""
    high, low = np.asarray(high, float), np.asarray(low, float)
    return {
        "peak_N": profile_peak(N, high),
        "centroid_N": profile_centroid(N, high),
        "contrast": float(high.max() - low.max()),
        "catch_rate": float((high.mean() + low.mean()) / 2.0),
        "best_high": float(high.max()),
        "best_low": float(low.max()),
        "peak_N_low": profile_peak(N, low),
    }


class KernelEvaluator:
    """The strategy set on the kernel, at the base scenario with the point's values.

    Parameters
    ----------
    base : Scenario
        The config the factors perturb (its step, seed and kernel choice are kept).
    strategies : StrategySet
        What every point runs.
    threads : int, optional
        Numba threads per kernel call (results do not depend on it).
    """

    outputs = OUTPUTS
    base_values: Mapping[str, Any] | None = {}  # the base config itself

    def __init__(self, base: Scenario, strategies: StrategySet, threads: int | None = None
                 ) -> None:
        from stoop.sampling import strategies_from_arrays

        self.base, self.strategies, self.threads = base, strategies, threads
        s, a = strategies, strategies.azimuths
        n = len(s.N)
        psi = 2.0 * np.pi * np.arange(a) / a
        geoms = (s.high, s.low)
        self.batch = strategies_from_arrays(
            np.tile(np.repeat(np.asarray(s.N, float), a), 2),
            np.repeat([g[0] for g in geoms], n * a), np.repeat([g[1] for g in geoms], n * a),
            np.tile(psi, 2 * n), np.tile(np.arange(a), 2 * n),  # index = azimuth: CRN
        )

    def identity(self) -> dict[str, Any]:
        return {"base_rows": rows_hash(self.base.resolved()),
                "strategies": self.strategies.resolved()}

    def scenario(self, values: Mapping[str, Any]) -> Scenario:
        """The base scenario with the point's values (every model check applied)."""
        return with_overrides(self.base, values)

    def check(self, values: Mapping[str, Any]) -> None:
        self.scenario(values)  # the model's own ConfigError, naming its key

    def key(self, values: Mapping[str, Any]) -> str:
        sc = self.scenario(values)
        return digest({"rows": rows_hash(sc.resolved()), "kernel": sc.kernel,
                       "strategies": self.strategies.resolved()})

    def accepts(self, record: Mapping[str, Any], values: Mapping[str, Any]) -> bool:
        from stoop.compat import equivalent, identity_of
        from stoop.fingerprint import kernel_id

        rec = record.get("kernel_id")
        kernel = record.get("kernel")
        if not (rec and kernel):
            return False
        found, current = identity_of(rec), kernel_id(kernel)
        if equivalent(found, current):
            return True
        # an equivalence that holds for some configs only: the point's model decides (built
        # only here, off the common path of the same identity)
        return equivalent(found, current, self.scenario(values).model.to_dict())

    def outputs_of(self, record: Mapping[str, Any]) -> dict[str, float]:
        """Derived afresh from the stored profiles: an output defined later needs no rerun."""
        return profile_outputs(np.asarray(self.strategies.N), record["rates_high"],
                               record["rates_low"])

    def __call__(self, values: Mapping[str, Any]) -> dict[str, Any]:
        from stoop.fingerprint import kernel_id
        from stoop.kernel import CATCH, run_batch

        sc = self.scenario(values)
        t0 = time.perf_counter()
        res = run_batch(sc.model, self.batch, sc.seed, threads=self.threads, kernel=sc.kernel)
        wall = time.perf_counter() - t0
        n, a = len(self.strategies.N), self.strategies.azimuths
        rates = (res["outcome"] == CATCH).reshape(2, n, a).mean(axis=2)
        out = profile_outputs(np.asarray(self.strategies.N), rates[0], rates[1])
        return {"outputs": out, "rates_high": rates[0].tolist(), "rates_low": rates[1].tolist(),
                "kernel": sc.kernel, "kernel_id": kernel_id(sc.kernel), "wall_s": wall}

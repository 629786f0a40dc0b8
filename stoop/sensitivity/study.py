"""A sensitivity study on disk: the design once, then one file per parameter point.

Layout of the output directory::

    study.json               the spec, the evaluator's identity, the design matrix, the hash
    points/base.json         the base config itself (the reference values)
    points/point-000123.json point 123: its values, outputs, kernel identity, wall time
    indices.json, tornado.png  written by stoop.sensitivity.results once every point is in

Each point is a unit of work, a pure function of (study, index): a rerun skips every
point whose file holds the same study hash and point key under an equivalent kernel
identity, so a stopped study resumes where it stopped and gives the same results as an
uninterrupted one. `Shard` I/M evaluates the points p with p mod M = I, so M processes
(a SLURM array, or M machines on a shared file system) split a study; any of them, or a
last run without a shard, then analyses the whole. Files are written atomically
(temporary, fsync, rename), so concurrent shards never see half a point.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stoop.errors import ConfigError
from stoop.plan import Shard
from stoop.sensitivity import design
from stoop.sensitivity.evaluate import Evaluator, digest
from stoop.sensitivity.spec import TABLE, Spec
from stoop.store import write_json_atomic

FORMAT = 1


@dataclass
class Done:
    """One evaluated point (for progress lines)."""

    index: int | None  # None: the base config
    record: dict[str, Any]
    wall_s: float


class Study:
    """A spec, an evaluator and a directory.

    Parameters
    ----------
    spec : Spec
        Factors, method and size.
    evaluator : Evaluator
        What a point computes.
    out : Path
        The study's directory.
    fsync : bool
        Flush every point file to disk before the next (default). False for evaluators of
        microseconds (tests), where two fsyncs per point would be all of the cost.
    """

    def __init__(self, spec: Spec, evaluator: Evaluator, out: Path, fsync: bool = True
                 ) -> None:
        self.spec, self.evaluator, self.out = spec, evaluator, Path(out)
        self.fsync = fsync
        self.X = design.sample(spec)
        self._keys: dict[int | None, str] = {}
        # the bootstrap resamples change the intervals only, not what a point computes
        spec_id = {k: v for k, v in spec.resolved().items() if k != "resamples"}
        self.hash = digest({"format": FORMAT, "spec": spec_id,
                            "evaluator": evaluator.identity(), "design": self.X.tolist()})

    # -- checks, before anything is written ---------------------------------------------

    def check(self) -> None:
        """ConfigError naming the key for a point the model refuses: the centre of the
        ranges, then each factor's ends (the others at their centres), then every point."""
        centre = self.spec.centre()

        def refuse(f: Any, v: Any, exc: ConfigError) -> ConfigError:
            shown = list(f.values) if f.categorical else [f.low, f.high]
            return ConfigError(f"{TABLE}.parameters.{f.key}", shown, f"at {v!r}: {exc}")

        try:
            self.evaluator.check(centre)
        except ConfigError as exc:
            for f in self.spec.factors:  # the factor that fails at its centre on its own
                try:
                    self.evaluator.check({f.key: f.centre})
                except ConfigError as alone:
                    raise refuse(f, f.centre, alone) from None
            raise ConfigError(exc.key, exc.value, f"{exc.allowed} (with every factor at the "
                              "centre of its range)") from None
        for f in self.spec.factors:
            ends = f.values if f.categorical else (f.value(f.low), f.value(f.high))
            for v in ends:
                try:
                    self.evaluator.check({**centre, f.key: v})
                except ConfigError as exc:
                    raise refuse(f, v, exc) from None
        for i in range(len(self.X)):
            values = self.values(i)
            try:
                self.evaluator.check(values)
            except ConfigError as exc:
                raise ConfigError(exc.key, exc.value, f"{exc.allowed} (at point {i} of the "
                                  f"[{TABLE}] design, where each factor alone is valid: "
                                  "narrow the ranges of the factors that interact, e.g. give "
                                  "species.<role>.b_min as a factor of its own)") from None
        recorded = self._recorded()
        if recorded is not None and recorded.get("hash") != self.hash:
            raise ConfigError("--out", str(self.out), "holds a sensitivity study of another "
                              f"config, spec or design (hash {str(recorded.get('hash'))[:12]}, "
                              f"this one {self.hash[:12]}); use another directory")

    def _recorded(self) -> dict[str, Any] | None:
        path = self.out / "study.json"
        if not path.exists():
            return None
        try:
            return json.loads(path.read_text())
        except ValueError:
            raise ConfigError("--out", str(self.out),
                              f"{path} is not a study record (damaged?); use another "
                              "directory") from None

    # -- points (index None: the evaluator's reference point, the base config) -----------

    @property
    def n_points(self) -> int:
        return len(self.X)

    def values(self, i: int | None) -> dict[str, Any]:
        """Config values of point i (None: the reference point)."""
        if i is None:
            return dict(self.evaluator.base_values or {})
        return design.values(self.spec, self.X[i])

    def path(self, i: int | None) -> Path:
        return self.out / "points" / ("base.json" if i is None else f"point-{i:06d}.json")

    def load(self, i: int | None) -> dict[str, Any] | None:
        """The stored record of point i (None: the base), if it is reusable."""
        try:
            rec = json.loads(self.path(i).read_text())
        except (OSError, ValueError):
            return None
        if rec.get("study") != self.hash or rec.get("key") != self.key(i):
            return None
        return rec if self.evaluator.accepts(rec, self.values(i)) else None

    def key(self, i: int | None) -> str:
        """The evaluator's key of point i (memoised: building a point's model takes ms)."""
        if i not in self._keys:
            self._keys[i] = self.evaluator.key(self.values(i))
        return self._keys[i]

    def _evaluate(self, i: int | None) -> Done:
        values = self.values(i)
        t0 = time.perf_counter()
        rec = {"study": self.hash, "index": i, "values": values, "key": self.key(i),
               **self.evaluator(values)}
        # strict JSON: an undefined output (a flat profile has no peak) is stored as null
        rec["outputs"] = {k: (None if v != v else v) for k, v in rec["outputs"].items()}
        rec.setdefault("wall_s", time.perf_counter() - t0)
        self._write(self.path(i), rec)
        return Done(i, rec, time.perf_counter() - t0)

    def _write(self, path: Path, obj: Any) -> None:
        if self.fsync:
            write_json_atomic(path, obj)
            return
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(obj, indent=1, sort_keys=True))
        os.replace(tmp, path)  # still atomic, just not flushed

    def prepare(self) -> None:
        """Check, then write study.json (same bytes from every shard)."""
        self.check()
        (self.out / "points").mkdir(parents=True, exist_ok=True)
        if self._recorded() is None:
            write_json_atomic(self.out / "study.json", {
                "format": FORMAT, "hash": self.hash, "spec": self.spec.resolved(),
                "evaluator": self.evaluator.identity(), "names": self.spec.names,
                "design": self.X.tolist()})

    def point(self, i: int) -> dict[str, Any]:
        """Point i's record: the stored one, else evaluated and stored now. The unit of
        work of any executor: a Dask task or a batch job may call it on a Study built
        afresh from the same config (docs/sensitivity.md, "On a cluster")."""
        self.prepare()
        return self.load(i) or self._evaluate(i).record

    def todo(self, shard: Shard | None = None) -> list[int]:
        """The points of a shard not yet done."""
        shard = shard or Shard()
        return [i for i in range(shard.index, self.n_points, shard.count)
                if self.load(i) is None]

    def run(self, shard: Shard | None = None, should_stop: Callable[[], bool] | None = None,
            base: bool = True) -> Iterator[Done]:
        """Evaluate the base config (if `base`) and the shard's missing points, in order;
        yields each as it is stored. Stops between points when `should_stop()`."""
        self.prepare()
        stop = should_stop or (lambda: False)
        if base and self.evaluator.base_values is not None and self.load(None) is None:
            yield self._evaluate(None)
        for i in self.todo(shard):
            if stop():
                return
            yield self._evaluate(i)

    # -- what is done -------------------------------------------------------------------

    def collect(self) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """(design, outputs per name with NaN where missing, done mask)."""
        Y = {k: np.full(self.n_points, np.nan) for k in self.evaluator.outputs}
        done = np.zeros(self.n_points, bool)
        for i in range(self.n_points):
            rec = self.load(i)
            if rec is None:
                continue
            done[i] = True
            outputs = self.evaluator.outputs_of(rec)
            for k in Y:
                v = outputs.get(k)
                Y[k][i] = np.nan if v is None else v
        return self.X, Y, done

    def records(self) -> list[dict[str, Any] | None]:
        return [self.load(i) for i in range(self.n_points)]

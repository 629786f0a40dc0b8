"""The studies' data access, through the one reader `stoop.store.open_results`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from stoop import compat
from stoop.analysis import Settings
from stoop.analysis.dataset import ScenarioData
from stoop.analysis.dataset import load_scenario as load_rows
from stoop.analysis.gam import single_threaded_blas
from stoop.analysis.optima import analyze_scenario
from stoop.config import Scenario
from stoop.errors import DataError
from stoop.store import SCENARIO_FILE, Results, open_results


@dataclass
class ScenarioStatus:
    """What a scenario's directory holds (rows, chunks, compute time, provenance)."""

    stem: str
    n_target: int
    rows: int = 0
    chunks: int = 0
    n_chunks: int = 0
    wall_s: float = 0.0
    kernel_s: float = 0.0  # seconds inside the kernel calls, summed over chunks
    #: Σ wall_s × threads over chunks whose footer records its threads; the others in
    #: `wall_s_threads_unrecorded` (they ran on every core numba offered there).
    core_s: float = 0.0
    wall_s_threads_unrecorded: float = 0.0
    hosts: set[str] = field(default_factory=set)
    threads: set[int] = field(default_factory=set)
    first: str | None = None
    last: str | None = None
    commits: set[str] = field(default_factory=set)
    kernels: set[str] = field(default_factory=set)
    kernel_names: set[str] = field(default_factory=set)
    #: The directory's recorded [integration] (the step its rows were run with).
    integration: dict | None = None
    error: str | None = None  # why the reader refused the directory


def scenario_status(sc: Scenario, stem: str) -> ScenarioStatus:
    """Read the chunk footers of `sc`'s directory (no row data).

    A directory the reader refuses (a damaged footer, another format) gives an empty
    status whose `error` says why; the analysis reports the same reason.
    """
    st = ScenarioStatus(stem, sc.n, n_chunks=sc.n_chunks)
    d = sc.out / sc.partition
    if not (d / SCENARIO_FILE).is_file():
        return st
    try:
        (sd,) = open_results(d, require_files=False).scenarios[:1]
        provs = sd.provenance()
    except (DataError, ValueError) as exc:
        st.error = str(exc)
        return st
    st.integration = dict((sd.identity.get("config") or {}).get("integration") or {}) or None
    for prov in provs:
        st.chunks += 1
        st.rows += int(prov["index_stop"]) - int(prov["index_start"])
        wall = float(prov.get("wall_s", 0.0))
        st.wall_s += wall
        st.kernel_s += float(prov.get("kernel_s", 0.0) or 0.0)
        threads = int(prov.get("threads") or 0)
        if threads:
            st.core_s += wall * threads
        else:
            st.wall_s_threads_unrecorded += wall
        st.hosts.add(str(prov.get("host")))
        st.threads.add(threads)
        if prov.get("kernel"):
            st.kernel_names.add(str(prov["kernel"]))
        if prov.get("kernel_id") or prov.get("kernel_hash"):
            st.kernels.add(compat.recorded_identity(prov))
        if prov.get("git_commit"):
            st.commits.add(str(prov["git_commit"]))
        a, b = prov.get("started"), prov.get("finished")
        st.first = a if st.first is None or (a and a < st.first) else st.first
        st.last = b if st.last is None or (b and b > st.last) else st.last
    return st


def analyze_one(sc: Scenario, settings: Any = None) -> tuple[Any | None, str | None]:
    """Fit the analysis GAMs of one scenario's finished chunks.

    Scenarios whose altitude is fixed (the horizontal attacks) get a dummy altitude
    axis, uniform on [-1, 1] and independent of the outcome, so that the package's
    three-way te fit applies; its penalty then makes the surface flat along it.

    Returns
    -------
    (ScenarioResult or None, str or None)
        The result, or None and the reason it could not be fitted.
    """
    settings = Settings() if settings is None else settings
    root = sc.out / sc.partition
    try:
        res = open_results(root)
        fixed_alt = sc.ranges.altitude[0] == sc.ranges.altitude[1]
        if fixed_alt:
            data = rows_with_dummy_altitude(res, sc)
        else:
            data = load_rows({"scenario": sc.name}, res.files)
        with single_threaded_blas():
            res = analyze_scenario(data, settings)
        if fixed_alt:
            res.warnings.append(
                f"altitude fixed at {sc.ranges.altitude[0]} m: fitted with a dummy altitude "
                "axis (independent uniform on [-1, 1]); altitude curves are meaningless"
            )
        return res, None
    except DataError as exc:
        return None, str(exc)


def rows_with_dummy_altitude(res: Results, sc: Scenario) -> ScenarioData:
    """ScenarioData of a fixed-altitude scenario with a dummy altitude axis."""
    t = res.read(["N", "distance", "catch", "falcon_speed_at_min", "index"])
    a = {k: t[k].to_numpy(zero_copy_only=False) for k in t.column_names}
    if not len(a["N"]):
        raise DataError(f"scenario {sc.name}: no rows")
    # deterministic in the engagement index, so a rerun gives the same fit
    rng = np.random.default_rng(12345)
    order = np.argsort(a["index"])
    dummy = np.empty(len(order))
    dummy[order] = rng.uniform(-1.0, 1.0, len(order))
    X = np.column_stack([a["N"], dummy, a["distance"]]).astype(float)
    ranges = [tuple(map(float, sc.ranges.N)), (-1.0, 1.0), tuple(map(float, sc.ranges.distance))]
    return ScenarioData(
        {"scenario": sc.name}, X, a["catch"].astype(bool), a["falcon_speed_at_min"].astype(float),
        ranges, "config (altitude: dummy axis)",
    )


def raw_near(sc: Scenario, r: Any, frac: float = 0.1) -> tuple[int, int]:
    """Rows and catches within ±frac of each sampled axis range of r's optimum.

    A model-free check of the GAM's maximum (axes with a fixed value are not cut).
    """
    t = open_results(sc.out / sc.partition).read(["N", "altitude", "distance", "catch"])
    keep = np.ones(t.num_rows, dtype=bool)
    o = r.optimum
    for axis, x in (("N", o.N), ("altitude", o.altitude), ("distance", o.distance)):
        lo, hi = getattr(sc.ranges, axis)
        if hi > lo:
            v = t[axis].to_numpy()
            keep &= np.abs(v - x) <= frac * (hi - lo)
    c = t["catch"].to_numpy(zero_copy_only=False)
    return int(keep.sum()), int(c[keep].sum())


"""The lanes kernel (stoop.kernels.lanes, issue #13) against itself and against the scalar kernel.

1. A row does not depend on its lane, its lane neighbours, the refill order, threads,
   shares or batch splits: bit-identical rows, as for the scalar kernel.
2. Against the scalar kernel, over tests/equivalence.py's set (every case the lanes
   kernel supports), over the first τ and the first 1 s: the same outcomes and step
   counts; float outputs to 1e-9 relative but in a few engagements, and there no further
   off than a 1-ulp change of the start state moves the scalar kernel's own rows. 1e-9
   for every engagement does not hold, for the scalar kernel against itself either
   (18-30 of 40 rows per case beyond 1e-9 after 1 s): a bird's bang-bang roll chatters
   on its switching surface, where the last bits of γ decide the sign of ω̇
   (docs/kernels.md).
3. Whole engagements, statistically: catch rates (two-proportion z-test), outcome
   distributions (chi-square) and mean intercept speed (Welch) at 99 %, here a few
   hundred strategies per prey; scripts/lanes_vs_scalar.py runs 10^4 per prey.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from stoop.errors import ConfigError
from stoop.kernel import CATCH, OUTCOMES, run_batch
from stoop.kernels import lanes
from stoop.model import Flight, Guidance, Integration, Model, PreyMotion
from stoop.sampling import Ranges, draw_strategies
from tests import equivalence
from tests.conftest import with_tmax

FLOATS = ("t_end", "min_distance", "t_min_distance", "falcon_speed_at_min",
          "prey_speed_at_min", "falcon_max_speed")


def _model(motion: str, t_max: float = 2.0) -> Model:
    return with_tmax(Model(prey_motion=PreyMotion(motion=motion)), t_max)


_GROWN = {  # the scope grown in issue #20: the continuous delay, χ > 0, both with dt_far
    "continuous": Model(guidance=Guidance(delay="continuous", tau=0.02)),
    "chi": Model(guidance=Guidance(chi=0.01)),
    "adaptive_continuous": Model(
        guidance=Guidance(delay="continuous", tau=0.02),
        integration=Integration(dt_far=1e-3, switch_distance=50.0)),
}


@pytest.mark.parametrize("motion", ["straight", "smooth", "jinking", *_GROWN])
def test_row_independent_of_lane_neighbours_order_threads(motion: str) -> None:
    m = with_tmax(_GROWN[motion], 2.0) if motion in _GROWN else _model(motion)
    s = draw_strategies(equivalence.RANGES, 11, 0, 3 * lanes.W + 3)
    serial = lanes.run_batch(m, s, 11, parallel=False)
    runs = {
        "threads=1": lanes.run_batch(m, s, 11, threads=1),
        "threads=2": lanes.run_batch(m, s, 11, threads=2),
        "shares=3": lanes.run_batch(m, s, 11, threads=2, shares=3),
        "splits": np.concatenate([lanes.run_batch(m, s[a:b], 11, threads=2)
                                  for a, b in ((0, 5), (5, 6), (6, len(s)))]),
        "reversed": lanes.run_batch(m, s[::-1].copy(), 11, parallel=False)[::-1],
        "alone": np.concatenate([lanes.run_batch(m, s[i : i + 1], 11) for i in range(len(s))]),
    }
    perm = np.random.default_rng(3).permutation(len(s))
    runs["shuffled"] = lanes.run_batch(m, s[perm], 11, parallel=False)[np.argsort(perm)]
    for name, other in runs.items():
        assert other.tobytes() == serial.tobytes(), name
    # an empty batch: no rows, and no lane started from an engagement that is not there
    for kernel_run in (lanes.run_batch, run_batch):
        assert len(kernel_run(m, s[:0], 11)) == 0
    # the set has catches, near misses and timeouts: lanes were refilled mid-run
    assert len(set(serial["outcome"].tolist())) >= 2


def _supported() -> list[str]:
    names = []
    for name, model in equivalence.cases().items():
        try:
            lanes.check_model(model)
        except ConfigError:
            continue
        names.append(name)
    return names


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest relative difference of the float outputs per row (an absolute µm near 0)."""
    out = []
    for f in FLOATS:
        x, y = a[f], b[f]
        assert np.array_equal(np.isnan(x), np.isnan(y)), f
        d = np.abs(np.nan_to_num(x) - np.nan_to_num(y)) / np.maximum(np.abs(np.nan_to_num(y)), 1e-6)
        out.append(d)
    return np.max(out, axis=0)


def _pair(name: str, t_max: float) -> tuple[np.ndarray, np.ndarray, Model, np.ndarray]:
    k = list(equivalence.cases()).index(name)
    model = equivalence.cases()[name]
    model = replace(model, integration=replace(model.integration, t_max=t_max))
    s = equivalence.strategies(k)
    scalar = run_batch(model, s, equivalence.SEED, parallel=False)
    lane = lanes.run_batch(model, s, equivalence.SEED, parallel=False)
    return lane, scalar, model, s


def test_supported_cases_cover_both_prey_and_the_readings() -> None:
    names = set(_supported())
    assert {"straight", "smooth", "jinking", "jinking_c5_1", "noise_per_sample",
            "noise_direction_only", "noise_own_velocity", "termination_original"} <= names


def _own_rounding(model: Model, s: np.ndarray, scalar: np.ndarray) -> np.ndarray:
    """Per row, the largest change 1-ulp changes of the start distance (up, down) and
    altitude make in the scalar kernel's own rows: what its rows mean to."""
    own = []
    for field, to in (("distance", np.inf), ("distance", -np.inf), ("altitude", np.inf)):
        s2 = s.copy()
        s2[field] = np.nextafter(s[field], to)
        own.append(_rel(run_batch(model, s2, equivalence.SEED, parallel=False), scalar))
    return np.max(own, axis=0)


@pytest.mark.parametrize("horizon", ["tau", "1s"])
@pytest.mark.parametrize("name", _supported())
def test_agrees_with_scalar_kernel_within_its_own_rounding(name: str, horizon: str) -> None:
    """Over the first guidance interval τ and over the first 1 s: the same outcomes and
    step counts for every engagement; float outputs to 1e-9 relative, except in no more
    engagements (+1) than a 1-ulp start change puts beyond 1e-9 in the scalar kernel
    itself, and there by no more than twice the scalar kernel's own largest change."""
    t_max = equivalence.cases()[name].guidance.tau if horizon == "tau" else 1.0
    lane, scalar, model, s = _pair(name, t_max)
    assert np.array_equal(lane["outcome"], scalar["outcome"])
    assert np.array_equal(lane["n_steps"], scalar["n_steps"])
    rel = _rel(lane, scalar)
    own = _own_rounding(model, s, scalar)
    assert np.median(rel) <= 1e-12
    assert int((rel > 1e-9).sum()) <= int((own > 1e-9).sum()) + 1, (rel.max(), own.max())
    assert rel.max() <= max(1e-9, 2.0 * own.max()), (rel.max(), own.max())


def _adaptive(motion: str, t_max: float) -> Model:
    it = Integration(dt=1e-4, t_max=t_max, dt_far=1e-3, switch_distance=50.0)
    return replace(_model(motion), integration=it)


@pytest.mark.parametrize("motion", ["straight", "jinking"])
def test_adaptive_step_rows_independent_and_agree(motion: str) -> None:
    """Lanes on different step lengths (range-adaptive step, MODEL §2) do not disturb each
    other; over 1 s the rows agree with the scalar kernel's as in the fixed step."""
    m = _adaptive(motion, 1.0)
    s = draw_strategies(Ranges(distance=(20.0, 120.0)), 2, 0, 5 * lanes.W + 1)
    a = lanes.run_batch(m, s, 2, parallel=False)
    for other in (lanes.run_batch(m, s, 2, threads=2),
                  np.concatenate([lanes.run_batch(m, s[i : i + 1], 2) for i in range(len(s))])):
        assert other.tobytes() == a.tobytes()
    ref = run_batch(m, s, 2, parallel=False)
    assert np.array_equal(a["outcome"], ref["outcome"])
    assert np.array_equal(a["n_steps"], ref["n_steps"])
    assert len(set(ref["n_steps"].tolist())) > 1  # some went fine: both step lengths
    rel = _rel(a, ref)
    assert np.median(rel) <= 1e-12
    assert int((rel > 1e-9).sum()) <= len(s) // 4, rel.max()


def _two_proportion_p(k1: int, k2: int, n: int) -> float:
    p = (k1 + k2) / (2 * n)
    if p in (0.0, 1.0):
        return 1.0
    z = (k1 - k2) / n / np.sqrt(p * (1 - p) * 2 / n)
    return float(2 * stats.norm.sf(abs(z)))


def compare(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """p-values of the whole-engagement comparisons (also scripts/lanes_vs_scalar.py)."""
    n = len(a)
    ca, cb = int((a["outcome"] == CATCH).sum()), int((b["outcome"] == CATCH).sum())
    counts = np.array([[np.sum(r["outcome"] == c) for c in range(len(OUTCOMES))] for r in (a, b)])
    counts = counts[:, counts.sum(axis=0) > 0]
    p_out = 1.0 if counts.shape[1] < 2 else float(stats.chi2_contingency(counts)[1])
    va = a["falcon_speed_at_min"][a["outcome"] == CATCH]
    vb = b["falcon_speed_at_min"][b["outcome"] == CATCH]
    p_speed = 1.0
    if len(va) > 1 and len(vb) > 1 and (va.std() > 0 or vb.std() > 0):
        p_speed = float(stats.ttest_ind(va, vb, equal_var=False).pvalue)
    return {
        "catch_p": _two_proportion_p(ca, cb, n), "outcomes_p": p_out,
        "intercept_speed_p": p_speed, "catch_rate_a": ca / n, "catch_rate_b": cb / n,
        "same_outcome": float(np.mean(a["outcome"] == b["outcome"])),
    }


@pytest.mark.parametrize("motion", ["straight", "smooth", "jinking"])
def test_whole_engagements_statistically_equal(motion: str) -> None:
    m = _model(motion, 4.0)
    s = draw_strategies(Ranges(), 2018, 0, 300)
    scalar = run_batch(m, s, 2018, threads=2)
    lane = lanes.run_batch(m, s, 2018, threads=2)
    res = compare(lane, scalar)
    for key in ("catch_p", "outcomes_p", "intercept_speed_p"):
        assert res[key] > 0.01, (key, res)


@pytest.mark.parametrize(
    "model, key",
    [
        (Model(flight=Flight(mode_rule="paper_text")), "flight.mode_rule"),
        (Model(target="stationary"), "target"),
        (Model(dynamics="ideal"), "dynamics"),
    ],
)
def test_unsupported_readings_refused(model: Model, key: str) -> None:
    s = draw_strategies(Ranges(), 1, 0, 2)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        lanes.run_batch(model, s, 1)


def test_unknown_kernel_refused() -> None:
    from stoop.kernel import run_batch as any_run_batch

    s = draw_strategies(Ranges(), 1, 0, 1)
    with pytest.raises(ValueError, match="kernel = 'vector': must be one of scalar, lanes"):
        any_run_batch(Model(), s, 1, kernel="vector")


def test_config_key_only_changes_the_hash_when_set() -> None:
    from stoop.config import scenario_from_dict

    base = {"name": "k", "n": 10}
    plain = scenario_from_dict(base)
    scalar = scenario_from_dict({**base, "run": {"kernel": "scalar"}})
    lane = scenario_from_dict({**base, "run": {"kernel": "lanes"}})
    # the default is lanes in its scope (issue #20): the hash of an explicit lanes run
    assert plain.kernel == lane.kernel == "lanes" and scalar.kernel == "scalar"
    assert plain.kernel_default and not lane.kernel_default and not scalar.kernel_default
    assert plain.config_hash() == lane.config_hash() != scalar.config_hash()
    assert "kernel" not in scalar.resolved()["run"]
    assert lane.resolved()["run"]["kernel"] == "lanes"
    with pytest.raises(ConfigError, match="run.kernel = 'simd'"):
        scenario_from_dict({**base, "run": {"kernel": "simd"}})
    # what the lanes kernel does not compute is refused with the scenario, before any run
    with pytest.raises(ConfigError, match=r"flight\.mode_rule = 'paper_text'"):
        scenario_from_dict({**base, "run": {"kernel": "lanes"},
                            "flight": {"mode_rule": "paper_text"}})
    # ... and by default runs on the scalar kernel, with the reason
    out = scenario_from_dict({**base, "flight": {"mode_rule": "paper_text"}})
    assert out.kernel == "scalar" and out.kernel_default
    assert "flight.mode_rule = 'paper_text'" in out.kernel_note
    assert scenario_from_dict({**base, "guidance": {"chi": 0.01}}).kernel == "lanes"


def test_identity_per_kernel() -> None:
    from stoop.fingerprint import kernel_id

    assert kernel_id("lanes").startswith("lanes-") and kernel_id().startswith("scalar-")


def test_sweep_records_the_kernel(tmp_path) -> None:
    import json

    import pyarrow.parquet as pq

    from stoop.fingerprint import kernel_id
    from stoop.sweep import Sweep
    from tests.test_sweep import tiny

    sc = tiny(tmp_path, run={"kernel": "lanes"})
    assert sc.kernel == "lanes"
    sw = Sweep(sc, threads=2)
    list(sw.run())
    for path in sw.written:
        p = json.loads(pq.read_metadata(path).metadata[b"stoop.provenance"])
        assert p["kernel"] == "lanes" and p["kernel_id"] == kernel_id("lanes")
    got = sw.store.read()
    order = np.argsort(got.column("index").to_numpy())
    want = lanes.run_batch(sc.model, draw_strategies(sc.ranges, sc.seed, 0, sc.n), sc.seed)
    assert list(got.column("outcome").to_numpy()[order]) == [OUTCOMES[o] for o in want["outcome"]]
    for col in ("min_distance", "n_steps"):
        assert np.array_equal(got.column(col).to_numpy()[order], want[col]), col


def test_drift_stage_computes_the_shared_kick_drift_and_closest_approach() -> None:
    """The lanes kernel's drift stage is the one stage it still writes out itself (its
    vector loop's shape decides which multiply-adds the compiler fuses, and so its bits;
    docs/kernels.md). It must compute what the shared stages compute: stoop.physics.
    engagement.half_kick and drift, encounter.closest_approach, engagement.closest_so_far
    and step_time, to rounding, on random states including a zero relative motion; and the
    prey's a_max at its new speed (prey.max_normal_acceleration) for the command."""
    from stoop.codes import MODE_RULE_CODE
    from stoop.kernels.contract import pack_model, species_tuple
    from stoop.physics import encounter, prey, vec
    from stoop.physics import engagement as stage

    rng = np.random.default_rng(7)
    S = np.zeros((lanes.NS, lanes.W))
    S[lanes.F0 + lanes.B_X : lanes.F0 + lanes.B_A + 3] = rng.normal(0, 20, (9, lanes.W))
    S[lanes.P0 + lanes.B_X : lanes.P0 + lanes.B_A + 3] = rng.normal(0, 20, (9, lanes.W))
    S[lanes.P0 + lanes.B_X : lanes.P0 + lanes.B_X + 3, 0] = S[lanes.F0 + lanes.B_X :
                                                                lanes.F0 + lanes.B_X + 3, 0]
    for b in (lanes.F0, lanes.P0):  # lane 0: both birds together, at rest: no relative motion
        S[b + lanes.B_V : b + lanes.B_A + 3, 0] = 0.0
    S[lanes.G_HS] = rng.choice([1e-4, 1e-3], lanes.W)
    S[lanes.G_N], S[lanes.G_NBASE] = 7.0, 2.0
    S[lanes.G_TBASE] = rng.uniform(0, 1, lanes.W)
    S[lanes.G_MIND] = np.where(rng.uniform(size=lanes.W) < 0.5, np.inf, 1.0)
    S[lanes.F0 + lanes.R_EZ + 2] = 1.0
    S[lanes.P0 + lanes.R_EZ + 2] = 1.0
    before = S.copy()
    pp = species_tuple(pack_model(Model())[1])
    lanes._drift_stage(S, 0.2, pp)

    def get3(A, r, i):
        return tuple(A[r : r + 3, i])

    for i in range(lanes.W):
        h = before[lanes.G_HS, i]
        x, vh = {}, {}
        for b in (lanes.F0, lanes.P0):
            v, a = get3(before, b + lanes.B_V, i), get3(before, b + lanes.B_A, i)
            vh[b] = stage.half_kick(v, a, h)
            x[b] = stage.drift(get3(before, b + lanes.B_X, i), vh[b], h)
            np.testing.assert_allclose(get3(S, b + lanes.R_VH, i), vh[b], rtol=1e-13, atol=1e-12)
            np.testing.assert_allclose(get3(S, b + lanes.B_X, i), x[b], rtol=1e-13, atol=1e-12)
        r0 = tuple(np.subtract(get3(before, lanes.F0 + lanes.B_X, i),
                               get3(before, lanes.P0 + lanes.B_X, i)))
        r1 = tuple(np.subtract(x[lanes.F0], x[lanes.P0]))
        d, s = encounter.closest_approach(r0, r1)
        assert S[lanes.G_DSTEP, i] == pytest.approx(d, rel=1e-12, abs=1e-12)
        t = stage.step_time(before[lanes.G_TBASE, i], 7.0, 2.0, h, 1.0)
        assert S[lanes.G_T, i] == pytest.approx(t, rel=1e-14)
        best = stage.closest_so_far(tuple(before[lanes.G_MIND : lanes.G_MIND + 4, i]), d,
                                    stage.step_time(before[lanes.G_TBASE, i], 7.0, 2.0, h, s),
                                    vec.norm(vh[lanes.F0]), vec.norm(vh[lanes.P0]))
        np.testing.assert_allclose(S[lanes.G_MIND : lanes.G_VPMIN + 1, i], best, rtol=1e-12)
        assert S[lanes.G_CAUGHT, i] == (1.0 if d <= 0.2 else 0.0)
        speed = float(np.linalg.norm(vh[lanes.P0]))
        assert S[lanes.P0 + lanes.R_SPEED, i] == pytest.approx(speed, rel=1e-14)
        a_max = prey.max_normal_acceleration(pp, S[lanes.P0 + lanes.R_SPEED, i], MODE_RULE_CODE)
        assert S[lanes.G_AMAX, i] == pytest.approx(a_max, rel=1e-14, abs=1e-300)

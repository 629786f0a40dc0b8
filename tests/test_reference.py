"""The Numba kernel matches the plain-Python oracle tests/reference.py, step by step.

Tolerance: every recorded column agrees to 1e-9 of that column's largest magnitude over the
run (the mode column exactly). Both codes do the same operations in the same order, so they
differ only by rounding: fastmath 'contract' (FMA) and 'afn' change the last bits of single
operations, and over 2000 steps the observed gap stays below ~1e-13. 1e-9 leaves four orders
of margin for that, while a misplaced constant or a different step order shows up at 1e-6 or
more within a few steps. Horizons are short (≤ 2000 steps, 0.2 s) so that chaotic growth of
rounding differences (bang-bang roll, mode switches) cannot reach the tolerance.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stoop import kernel
from stoop.kernel import OUTCOMES, REC_COLUMNS
from stoop.model import Flight, Guidance, Integration, Model, PreyMotion, Start, Termination
from stoop.species import FALCON, STARLING
from tests.reference import KERNEL_CONVENTIONS, Conventions, Reference, reference_engagement

RTOL = 1e-9
DT = 1e-4
MODE_COLUMNS = [i for i, c in enumerate(REC_COLUMNS) if c.endswith("_mode")]
MOTIONS = ("straight", "smooth", "jinking")


@dataclasses.dataclass(frozen=True)
class Case:
    """One engagement: geometry, seed and the horizon in steps."""

    N: float = 3.0
    altitude: float = 30.0
    distance: float = 20.0
    azimuth: float = 0.7
    seed: int = 7
    index: int = 3
    n_steps: int = 2000


# At a zero-bank start with a* = 0 the roll error γ is exactly 0 in exact arithmetic, so
# sign(γ) in the first step is decided by rounding (±1e-17) and either code may roll either
# way (MODEL §5 has no deadband). A small heading error makes γ genuinely non-zero.
HEADING_ERROR = 0.1


def model_for(motion: str = "jinking", n_steps: int = 2000, **kw: object) -> Model:
    """A Model whose time limit is the horizon, so the kernel stops there too."""
    kw.setdefault("start", Start(heading_error=HEADING_ERROR))
    return Model(
        prey_motion=kw.pop("prey_motion", PreyMotion(motion=motion)),  # type: ignore[arg-type]
        integration=Integration(dt=DT, t_max=n_steps * DT),
        **kw,  # type: ignore[arg-type]
    )


def assert_match(model: Model, case: Case, conv: Conventions | None = None) -> Reference:
    """Run both, compare every record row and the result; return the oracle's run."""
    res, rec = kernel.trace(
        model, case.N, case.altitude, case.distance, case.azimuth, seed=case.seed,
        index=case.index, every=1,
    )
    ref = reference_engagement(
        model, case.N, case.altitude, case.distance, case.azimuth, case.seed, case.index,
        case.n_steps, conv,
    )
    assert OUTCOMES[int(res["outcome"][0])] == ref.outcome
    assert int(res["n_steps"][0]) == ref.steps
    assert rec.shape == ref.rows.shape
    body, end = rec[:-1], rec[-1]
    scale = np.maximum(np.abs(body).max(axis=0), 1e-300)
    np.testing.assert_array_equal(body[:, MODE_COLUMNS], ref.rows[:-1, MODE_COLUMNS])
    gap = np.abs(ref.rows[:-1] - body) / scale
    bad = np.argwhere(gap > RTOL)
    if len(bad):
        step, col = (int(i) for i in bad[0])
        pytest.fail(
            f"{REC_COLUMNS[col]} first differs at step {step}: kernel {body[step, col]!r}, "
            f"reference {ref.rows[step, col]!r} (gap {gap[step, col]:.3g} of its scale)"
        )
    # the end row: time and positions (what "end state" means for velocities is a convention)
    for k in ("t", "falcon_x", "falcon_y", "falcon_z", "prey_x", "prey_y", "prey_z"):
        i = REC_COLUMNS.index(k)
        assert end[i] == pytest.approx(ref.rows[-1, i], rel=RTOL, abs=RTOL * scale[i]), k
    got = {
        "t_end": ref.t_end, "min_distance": ref.min_distance, "t_min_distance": ref.t_min_distance,
        "falcon_speed_at_min": ref.falcon_speed_at_min, "prey_speed_at_min": ref.prey_speed_at_min,
        "falcon_max_speed": ref.falcon_max_speed,
    }
    for k, v in got.items():
        assert float(res[k][0]) == pytest.approx(v, rel=RTOL), k
    return ref


# Variants of docs/model.md compared over 2000 steps for each prey motion.
VARIANTS: dict[str, dict[str, object]] = {
    "baseline": {},
    "xi0": {"guidance": Guidance(xi=0.0)},
    "tau25": {"guidance": Guidance(tau=0.025)},
    "continuous": {"guidance": Guidance(delay="continuous")},
    "species": {
        "falcon": FALCON.with_overrides(b_min=0.2, cl_max=1.4, v_thresh=20.0, m=0.6),
        "prey": STARLING.with_overrides(I_b=20e-6, c_body=0.3, AR=6.0),
    },
    "chi": {"guidance": Guidance(chi=0.002)},
    "fast_dive": {
        "start": Start(falcon_speed=80.0, heading_error=HEADING_ERROR)
    },  # gliding with retraction, fast roll
    # the readings of docs/model.md §4.4 and §6, each at a τ where it differs from the baseline
    "paper_text": {"flight": Flight(mode_rule="paper_text")},
    "paper_text_fast": {
        "flight": Flight(mode_rule="paper_text"),
        "start": Start(falcon_speed=80.0, heading_error=HEADING_ERROR),
    },
    "effective_area": {"flight": Flight(wing_area="effective")},
    "per_sample_tau10": {"guidance": Guidance(tau=0.01, vision_noise="per_sample")},
    "rate_bounded_tau10": {"guidance": Guidance(tau=0.01, vision_noise="rate_bounded")},
    "direction_only": {"guidance": Guidance(tau=0.01, vision_noise="direction_only")},
    "own_velocity": {"guidance": Guidance(tau=0.01, vision_noise="own_velocity")},
    "continuous_own_velocity": {
        "guidance": Guidance(delay="continuous", vision_noise="own_velocity")
    },
    "continuous_tau10": {"guidance": Guidance(delay="continuous", tau=0.01)},
    # issue #22: Eq 89's roll moment (slow and fast falcon) and a random sampling phase
    "roll_eq89": {"flight": Flight(roll_moment="eq89")},
    "roll_eq89_fast": {
        "flight": Flight(roll_moment="eq89"),
        "start": Start(falcon_speed=80.0, heading_error=HEADING_ERROR),
    },
    "sample_phase_random": {"guidance": Guidance(sample_phase="random")},
    "sample_phase_random_tau10": {"guidance": Guidance(sample_phase="random", tau=0.01)},
}


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_kernel_matches_reference(variant: str, motion: str) -> None:
    """2000 steps (0.2 s) of a timeout engagement agree column by column."""
    ref = assert_match(model_for(motion, **dict(VARIANTS[variant])), Case())
    assert ref.outcome == "timeout"
    assert len(ref.rows) == 2001


def test_both_flight_modes_are_exercised() -> None:
    """The comparisons above cover flapping and gliding (else the mode logic is untested)."""
    ref = assert_match(
        model_for("jinking", start=Start(falcon_speed=80.0, heading_error=HEADING_ERROR)), Case()
    )
    falcon_mode = ref.rows[:, REC_COLUMNS.index("falcon_mode")]
    prey_mode = ref.rows[:, REC_COLUMNS.index("prey_mode")]
    assert set(np.unique(falcon_mode)) | set(np.unique(prey_mode)) == {0.0, 1.0}


END_CASES = {
    # name: (model keywords, case, expected outcome)
    "catch": ({}, Case(altitude=0.3, distance=0.5, azimuth=1.0, seed=1, index=5), "catch"),
    "catch_from_above": (
        {"start": Start(falcon_speed=40.0, heading_error=HEADING_ERROR)},
        Case(altitude=1.0, distance=0.0, azimuth=2.0, seed=1, index=5),
        "catch",
    ),
    "near_miss_cone": (
        {"start": Start(falcon_speed=40.0, heading_error=HEADING_ERROR)},
        Case(altitude=2.0, distance=3.0, azimuth=0.3, seed=1, index=5),
        "near_miss",
    ),
    "near_miss_original": (
        {"termination": Termination(rule="original")},
        Case(altitude=2.0, distance=3.0, azimuth=0.3, seed=11, index=5),
        "near_miss",
    ),
}


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("name", list(END_CASES))
def test_end_conditions_match(name: str, motion: str) -> None:
    """Catch (incl. d = 0, straight above) and both near-miss rules end on the same step."""
    kw, case, expected = END_CASES[name]
    ref = assert_match(model_for(motion, **dict(kw)), case)
    assert ref.outcome == expected


def test_original_rule_over_2000_steps() -> None:
    """termination.rule = "original" on the long engagements: same outcome and record."""
    for motion in MOTIONS:
        assert_match(model_for(motion, termination=Termination(rule="original")), Case())


def test_ideal_dynamics_against_stationary_target() -> None:
    """dynamics = "ideal", target = "stationary": constant-speed PN onto a fixed point."""
    model = model_for(dynamics="ideal", target="stationary", guidance=Guidance(xi=0.0))
    ref = assert_match(model, Case(N=4.0, altitude=10.0, distance=15.0, seed=2, n_steps=2000))
    speed = np.linalg.norm(ref.rows[:-1, 4:7], axis=1)
    np.testing.assert_allclose(speed, 16.0, rtol=1e-12)
    ref = assert_match(model_for(dynamics="ideal", target="stationary"), Case(altitude=1.0,
                       distance=1.5, seed=2))
    assert ref.outcome == "catch"


def test_blasius_with_the_kernels_length_scale() -> None:
    """friction = "blasius", Reynolds length S/b as the kernel has it: the rest agrees."""
    model = model_for(
        "jinking",
        falcon=FALCON.with_overrides(friction="blasius"),
        prey=STARLING.with_overrides(friction="blasius"),
        start=Start(falcon_speed=60.0, heading_error=HEADING_ERROR),
    )
    for motion in MOTIONS:
        model = dataclasses.replace(model, prey_motion=PreyMotion(motion=motion))
        assert_match(model, Case(), KERNEL_CONVENTIONS)


@pytest.mark.xfail(
    strict=True,
    reason="interpretation: the kernel takes AR = b²/S of the current span (Eq 26), so the "
    "Re length sqrt(S/AR) is the mean chord S/b; this oracle reads AR as Table 4's constant",
)
def test_blasius_as_model_md_states() -> None:
    """friction = "blasius" with Re = ρ v √(S/AR)/μ (MODEL §3, Eq 43)."""
    model = model_for(
        "jinking",
        falcon=FALCON.with_overrides(friction="blasius"),
        prey=STARLING.with_overrides(friction="blasius"),
        start=Start(falcon_speed=60.0, heading_error=HEADING_ERROR),
    )
    assert_match(model, Case(), Conventions())


def test_oracle_is_sensitive() -> None:
    """A 1e-6 change of one input is far outside the tolerance: the comparison can fail."""
    base = model_for("jinking")
    nudged = dataclasses.replace(base, falcon=FALCON.with_overrides(I_b=FALCON.I_b * (1 + 1e-6)))
    case = Case(n_steps=2000)
    res, rec = kernel.trace(nudged, case.N, case.altitude, case.distance, case.azimuth,
                            seed=case.seed, index=case.index, every=1)
    ref = reference_engagement(base, case.N, case.altitude, case.distance, case.azimuth,
                               case.seed, case.index, case.n_steps)
    scale = np.maximum(np.abs(rec[:-1]).max(axis=0), 1e-300)
    assert (np.abs(ref.rows[:-1] - rec[:-1]) / scale).max() > 100 * RTOL
    assert math.isfinite(float(res["min_distance"][0]))


def test_control_error_first_step_from_the_initial_lift_coefficient() -> None:
    """χ > 0 with Δc_l of the first step taken from the t = 0 force's c_l."""
    model = model_for("jinking", guidance=Guidance(chi=0.002))
    assert_match(model, Case(), Conventions(chi_initial_cl="initial"))


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("interval", [0.0137, 0.05])
def test_prey_reaction_interval_matches_reference(motion: str, interval: float) -> None:
    """The prey's forcing evaluated at its reactions k Δ and held between (docs/model.md
    §7): Δ = 13.7 ms (not a whole number of steps) and 50 ms, 0.2 s, every motion."""
    pm = PreyMotion(motion=motion, reaction_interval=interval)
    ref = assert_match(model_for(motion, prey_motion=pm), Case())
    assert ref.outcome == "timeout"


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_random_sample_phase_matches_reference_over_seeds(seed: int) -> None:
    """Three draws of the phase φ (the engagement's own stream), jinking prey."""
    assert_match(model_for("jinking", guidance=Guidance(sample_phase="random")),
                 dataclasses.replace(Case(), seed=seed))

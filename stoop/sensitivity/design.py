"""The design: SALib's sample of the factor space, and each row's config values.

Morris (Morris 1991; Campolongo et al. 2007, SALib ``sample.morris``): r trajectories of
k + 1 points on a p-level grid, one factor moved by Δ = p / (2 (p − 1)) of its range per
step. Sobol (Saltelli 2010, SALib ``sample.sobol``): N (k + 2) points of a scrambled Sobol
sequence, no second-order terms. The sample is a pure function of the spec and its seed;
a study directory stores it (stoop.sensitivity.study), so a resume never re-samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stoop.sensitivity.spec import Spec


def sample(spec: Spec) -> np.ndarray:
    """The design matrix, one row per point, in SALib's coordinates (`Factor.bounds`)."""
    problem = spec.problem()
    if spec.method == "morris":
        from SALib.sample import morris

        return morris.sample(problem, spec.trajectories, num_levels=spec.levels,
                             seed=spec.seed)
    from SALib.sample import sobol

    return sobol.sample(problem, spec.samples, calc_second_order=False, seed=spec.seed)


def values(spec: Spec, row: np.ndarray) -> dict[str, Any]:
    """The config values (dotted key -> value) of one design row."""
    return {f.key: f.value(float(x)) for f, x in zip(spec.factors, row, strict=True)}

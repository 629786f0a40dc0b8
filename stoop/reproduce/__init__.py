"""Reproduce the paper's studies (issue #5): run them through `Sweep`, write report.json
and REPORT.md (rendered from report.json alone; issue #23).

The studies and what each compares (Mills et al. 2018):

* ``envelope``: flight performance (Fig 3, Section K) from `stoop.envelope.summary`.
* ``convergence``: Table 5 (Section L, Eq 100) from `stoop.converge.convergence_table`.
* ``table1``: the three baseline optimisations (Table 1, Figs 4 and 5), and whether the
  jinking and smooth optima are points or ridges (split-halves).
* ``continuous``: the jinking baseline and Fig 6a's τ rows under the continuous delay.
* ``fig6``: robustness to the response delay τ, visual error ξ and control error χ.
* ``mechanisms``: horizontal 112 m/s attack, capped roll acceleration / load factor.
* ``paired``: each Table 1 baseline against the reference path (scalar kernel, fixed
  step), engagement by engagement.

Modules: `plan` (which configs each study runs, at which n; their τ, ξ, χ read from the
configs), `run` (round robin over scenarios, chunk by chunk, through `Sweep`: an
interrupted run leaves every scenario of a phase an index prefix of about the same
fraction of its n), `data` (status, fits and raw counts through
`stoop.store.open_results`), `entries` (a scenario's record in report.json), `verdict`
(reproduces / misses / cannot tell, with the rules), `ridge` (split-halves), `markdown`
(the report's helpers), one module per study, `summary` (Table 1 claim by claim and the
gaps), and `report` (report.json from whatever chunks exist, REPORT.md from it).
`readings` is the readings study (`stoop reproduce --readings`, readings.md), imported on
its own.
"""

from __future__ import annotations

from stoop.paper import MECHANISM_P as PAPER_MECH
from stoop.paper import paper_range
from stoop.reproduce.data import ScenarioStatus, analyze_one, raw_near, scenario_status
from stoop.reproduce.markdown import Context, machine, range_difference
from stoop.reproduce.plan import (
    BASELINES,
    CONTINUOUS_BASELINE,
    FIG6,
    FIG6_CONTINUOUS,
    MAX_CHUNK,
    MECHANISMS,
    PAIRED,
    PAIRED_N,
    SECONDARY_FRACTION,
    STUDIES,
    STUDY_SCENARIOS,
    base_params,
    check_scale,
    chunk_for,
    chunk_limits,
    configs_dir,
    fast_or_fixed,
    fig6_params,
    n_for,
    needed,
    parse_only,
    resolve,
)
from stoop.reproduce.report import rerender, write_report
from stoop.reproduce.run import RunProgress, run_round_robin, run_studies
from stoop.stats import wilson

__all__ = [
    "BASELINES", "CONTINUOUS_BASELINE", "FIG6", "FIG6_CONTINUOUS", "MAX_CHUNK", "MECHANISMS",
    "PAIRED", "PAIRED_N", "PAPER_MECH", "SECONDARY_FRACTION", "STUDIES", "STUDY_SCENARIOS",
    "Context", "RunProgress", "ScenarioStatus", "analyze_one", "base_params", "check_scale",
    "chunk_for", "chunk_limits", "configs_dir", "fast_or_fixed", "fig6_params", "machine",
    "n_for", "needed", "paper_range", "parse_only", "range_difference", "raw_near", "rerender",
    "resolve", "run_round_robin", "run_studies", "scenario_status", "wilson", "write_report",
]

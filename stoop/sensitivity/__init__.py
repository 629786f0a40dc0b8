"""Global sensitivity analysis of the model on the fast path (`stoop sensitivity`).

Which assumptions does an answer hinge on? A Morris screening (default) or Sobol
indices, through SALib, of outputs computed at each parameter point on a fixed strategy
set with common random numbers. Modules, in pipeline order:

* `spec`: the `[sensitivity]` table -> factors, ranges, method and size (`Spec`);
* `design`: SALib's sample, and each row's config values;
* `evaluate`: what a point computes (the `Evaluator` interface; `KernelEvaluator`);
* `study`: the design once, one file per point, resume and shards (`Study`);
* `results`: SALib's indices, the JSON document, the tornado plot;
* `load`: a config file -> a ready `Study`.
"""

from __future__ import annotations

from stoop.sensitivity.evaluate import OUTPUTS, FunctionEvaluator, KernelEvaluator, profile_peak
from stoop.sensitivity.load import base_and_spec, load_study
from stoop.sensitivity.spec import Factor, Spec, StrategySet, default_factors, parse_spec
from stoop.sensitivity.study import Study

__all__ = [
    "OUTPUTS", "Factor", "FunctionEvaluator", "KernelEvaluator", "Spec", "StrategySet",
    "Study", "base_and_spec", "default_factors", "load_study", "parse_spec", "profile_peak",
]

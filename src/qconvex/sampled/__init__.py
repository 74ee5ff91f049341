"""Sampled-data DOBs: discrete-time Q(z) with sampling time Ts, designed and verified in z.

The paper's structure Omega(n, k, q) of (2) and problem (29) carry over to a filter
Q(z) written in the delta operator delta = (z - 1) / Ts (:mod:`.delta`): a_i = b_i
for i <= q is exactly "1 - Q has a zero of order q + 1 at z = 1", and the relative
degree in z (in samples) is the degree difference in delta.  The weights live on the
unit circle (:mod:`.weights`), and the problem (:class:`SampledProblem`) is verified
through its exact bilinear image in the w-plane by the project's continuous
evaluator (:mod:`.evaluation`).  Plants with a transport delay e^(-s Td), Td not
necessarily a multiple of Ts, are discretised exactly (zero-order hold,
:mod:`.plants`).

Modules, one idea each:

* :mod:`.frequency`: the unit circle, delta(e^(j w Ts)), the w-plane frequency map,
  Nyquist, grids;
* :mod:`.polynomials`: exact coefficient maps z <-> delta -> w (rational arithmetic);
* :mod:`.delta`: :class:`DeltaFilter`, the sampled Q-filter and its z/w forms;
* :mod:`.weights`: discrete rational weights (certified) and data on the circle (grid only);
* :mod:`.problem`: :class:`SampledProblem` and its w-plane image;
* :mod:`.evaluation`: :func:`evaluate_sampled`, the certified evaluator;
* :mod:`.plants`: exact ZOH discretisation of plants with (fractional) delay and the
  discrete multiplicative-uncertainty checks of the plant family;
* :mod:`.domain`: :class:`SampledDomain`, the evaluation variable delta(e^(j w Ts)) read
  by the gridded convex machinery (:mod:`qconvex.domains`);
* :mod:`.hinf`: the H-infinity synthesis of (29) on the exact w-plane image (k
  samples of delay as k zeros of the pseudo plant at w = 2/Ts), its reduction, and
  the sampled limit of ``qconvex.hinf_limit``;
* :mod:`.design`: :func:`design_sampled`, reached through ``qconvex.design``;
* :mod:`.results`: :class:`SampledDesign` and its JSON form.

Usage
-----
The one entry point is the problem: build a :class:`SampledProblem` (weights with
``dt = Ts``, or continuous/data weights for a grid-only problem) and call
``qconvex.design(problem, structure, method="socp")`` (or ``"lmi"``, ``"hinf"``,
``"binomial"``, ...); the result is a :class:`SampledDesign` with
``q_filter.dt == Ts`` and ``is_discrete``.  ``qconvex.evaluate(problem, q)`` evaluates
any Q(z) on it, and ``qconvex.hinf_limit(problem, k)`` is the sampled limit: the
full-order H-infinity optimum with a certified bound on the whole circle.

References
----------
.. [1] R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall, 1990 (the delta operator).
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", structure (2) and problem (29).
"""

from .delta import DeltaFilter, as_delta_filter, make_delta_filter
from .design import SAMPLED_METHODS, design_sampled
from .domain import SampledDomain
from .evaluation import SampledEvaluation, evaluate_sampled, sampled_gridded_gamma, sampled_stacked_responses
from .frequency import (
    delta_variable,
    from_w_plane_frequency,
    nyquist_frequency,
    sampled_grid,
    to_w_plane_frequency,
    validate_sampled_grid,
)
from .plants import (
    PlantFamilyCheck,
    check_plant_family,
    sampled_multiplicative_errors,
    sampled_plant,
    sampled_plant_response,
    split_delay,
)
from .problem import SampledProblem, WPlaneProblem
from .results import SampledDesign, sampled_design_from_dict, sampled_design_to_dict
from .weights import (
    CircleDataWeight,
    DeltaWeight,
    discrete_integral_weight,
    tustin_weight,
    validate_sampled_weight,
)

__all__ = [
    "design_sampled",
    "SAMPLED_METHODS",
    "SampledDesign",
    "sampled_design_to_dict",
    "sampled_design_from_dict",
    "SampledDomain",
    "sampled_plant",
    "sampled_plant_response",
    "sampled_multiplicative_errors",
    "check_plant_family",
    "PlantFamilyCheck",
    "split_delay",
    "DeltaFilter",
    "make_delta_filter",
    "as_delta_filter",
    "SampledProblem",
    "WPlaneProblem",
    "SampledEvaluation",
    "evaluate_sampled",
    "sampled_stacked_responses",
    "sampled_gridded_gamma",
    "DeltaWeight",
    "CircleDataWeight",
    "validate_sampled_weight",
    "discrete_integral_weight",
    "tustin_weight",
    "delta_variable",
    "nyquist_frequency",
    "to_w_plane_frequency",
    "from_w_plane_frequency",
    "sampled_grid",
    "validate_sampled_grid",
]

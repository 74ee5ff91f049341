"""qconvex: Q-filter design for disturbance observers.

Problem (29) of Song & Nam, "Design Method of Disturbance Observer Guaranteeing
Closed Robust Stability": maximise gamma subject to
|| [gamma W_C (1 - Q); W_TD Q] ||_inf < 1 over Q in Omega(n, k, q).

Public API
----------
Structure, InnerLoopProblem, design, evaluate, Design, Evaluation, and the weight
constructors makeweight, integral_weight, frequency_data_weight.

Closed-loop analysis (paper Section 2, :mod:`qconvex.closed_loop`): DobLoop,
loop_stability, loop_sensitivity (18), loop_complementary_sensitivity (13),
loop_frequency_response, loop_peaks, robust_stability_norm (16), inner_loop_bound
E(w) (23), check_robustness_weight (23), check_performance_weight (27); and the
time-domain simulation of the loop (:mod:`qconvex.closed_loop.simulation`).

Weights of (23) and (27) from the outer loop (:mod:`qconvex.closed_loop.weight_fitting`):
bound_data (frequency data for the gridded methods), robustness_weight_from_bound
and performance_weight_from_sensitivity (stable minimum-phase rational fits,
certified on continuous frequency by :mod:`qconvex.magnitude_bounds`),
certify_robustness_weight, certify_performance_weight, fit_upper_bound.

The closed-loop design problem (20) (:mod:`qconvex.closed_loop.problem`,
:mod:`qconvex.closed_loop.design`): ClosedLoopProblem (Pn, C, W_T, W_SD; checks the
precondition ||W_T T0||_inf < 1), ``design(closed_loop_problem, structure,
method=..., formulation="direct" | "sufficient")`` returning a ClosedLoopDesign,
``evaluate(closed_loop_problem, q)`` returning a ClosedLoopEvaluation (verified gamma
of (20), ||W_T T||_inf of (16)), derive_weights / DerivedWeights (W_TD, W_C of (23),
(27) for the route through (29)); and the checks against the real plant family
(:mod:`qconvex.closed_loop.plant_family`): check_plant_family, low_frequency_attenuation.

Layout
------
The folders are layers and every import points down (``tests/test_layers.py``):
foundations (errors, limits, polynomial, realization, norms, formatting, jsonable,
plotting, magnitude_bounds/), the problem model (structure, qfilter, weights,
families, problem, grids, domains, export), the yardstick (evaluation, results,
serialization), the algorithms (hinf/, convex/), the routes (routes/), the entry
point (pipeline, physical_limit), the problem families (closed_loop/, sampled/) and
the tools (cases/, compare, sweep, spec, cli).  This module re-exports the public API.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability".
"""

from .closed_loop import (
    Attenuation,
    BoundCheck,
    BoundData,
    ClosedLoopDesign,
    ClosedLoopEvaluation,
    ClosedLoopProblem,
    DerivedWeights,
    DobLoop,
    FittedWeight,
    LoopFrequencyResponse,
    LoopPeaks,
    LoopStability,
    PlantCheck,
    PlantFamilyReport,
    PlantSetDesign,
    PlantSetProblem,
    Precondition,
    RobustStability,
    SimulationResult,
    UnstableLoopError,
    band_limited_noise,
    bound_data,
    certify_performance_weight,
    certify_robustness_weight,
    check_performance_weight,
    check_plant_family,
    check_robustness_weight,
    derive_weights,
    fit_upper_bound,
    inner_loop_bound,
    loop_complementary_sensitivity,
    loop_frequency_response,
    loop_peaks,
    loop_sensitivity,
    loop_stability,
    low_frequency_attenuation,
    performance_weight_from_sensitivity,
    robust_stability_norm,
    robustness_weight_from_bound,
    simulate,
    simulate_sensor_noise,
    simulate_step_disturbance,
)
from .errors import (
    InfeasibleError,
    InvalidArgumentError,
    InvalidGridError,
    InvalidOptionError,
    InvalidSpecError,
    InvalidStructureError,
    InvalidWeightError,
    MissingDependencyError,
    QconvexError,
    SolverError,
    TimeLimitError,
    UnknownNameError,
    UnknownOptionError,
)
from .evaluation import Evaluation, evaluate, gridded_gamma, stacked_responses
from .families import classical_filter, family_denominator, family_poles
from .magnitude_bounds import MagnitudeCertificate
from .orders import design_orders
from .physical_limit import HinfLimit, hinf_limit
from .pipeline import available_methods, design
from .problem import InnerLoopProblem, StackedProblem
from .qfilter import FilterCoefficients, make_q_filter
from .results import Design, GammaBracket, SolverStatistics, Status
from .serialization import design_from_dict, design_from_json
from .structure import Structure
from .weights import frequency_data_weight, integral_weight, makeweight

__version__ = "0.1.0"

__all__ = [
    "ClosedLoopProblem",
    "PlantSetProblem",
    "PlantSetDesign",
    "ClosedLoopEvaluation",
    "ClosedLoopDesign",
    "Precondition",
    "DerivedWeights",
    "derive_weights",
    "StackedProblem",
    "check_plant_family",
    "PlantCheck",
    "PlantFamilyReport",
    "low_frequency_attenuation",
    "Attenuation",
    "Structure",
    "InnerLoopProblem",
    "design",
    "available_methods",
    "evaluate",
    "gridded_gamma",
    "stacked_responses",
    "Design",
    "Evaluation",
    "GammaBracket",
    "SolverStatistics",
    "Status",
    "FilterCoefficients",
    "make_q_filter",
    "classical_filter",
    "family_denominator",
    "family_poles",
    "makeweight",
    "integral_weight",
    "frequency_data_weight",
    "hinf_limit",
    "design_orders",
    "HinfLimit",
    "bound_data",
    "BoundData",
    "robustness_weight_from_bound",
    "performance_weight_from_sensitivity",
    "fit_upper_bound",
    "FittedWeight",
    "certify_robustness_weight",
    "certify_performance_weight",
    "MagnitudeCertificate",
    "design_from_dict",
    "design_from_json",
    "QconvexError",
    "InvalidStructureError",
    "InvalidWeightError",
    "InvalidGridError",
    "InvalidSpecError",
    "UnknownNameError",
    "InvalidOptionError",
    "UnknownOptionError",
    "InvalidArgumentError",
    "MissingDependencyError",
    "InfeasibleError",
    "SolverError",
    "TimeLimitError",
    "DobLoop",
    "LoopStability",
    "LoopFrequencyResponse",
    "LoopPeaks",
    "RobustStability",
    "BoundCheck",
    "UnstableLoopError",
    "loop_stability",
    "loop_sensitivity",
    "loop_complementary_sensitivity",
    "loop_frequency_response",
    "loop_peaks",
    "robust_stability_norm",
    "inner_loop_bound",
    "check_robustness_weight",
    "check_performance_weight",
    "SimulationResult",
    "simulate",
    "simulate_step_disturbance",
    "simulate_sensor_noise",
    "band_limited_noise",
]

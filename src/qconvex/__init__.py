"""qconvex: Q-filter design for disturbance observers.

Problem (29) of Song & Nam, "Design Method of Disturbance Observer Guaranteeing
Closed Robust Stability": maximise gamma subject to
|| [gamma W_C (1 - Q); W_TD Q] ||_inf < 1 over Q in Omega(n, k, q).

Public API
----------
Structure, InnerLoopProblem, design, evaluate, Design, Evaluation, and the weight
constructors makeweight, integral_weight, frequency_data_weight; the weights of
(23) and (27) from the outer loop: bound_data (frequency data),
robustness_weight_from_bound and performance_weight_from_sensitivity (certified
rational fits), certify_robustness_weight, certify_performance_weight.
"""

from .design import available_methods, design
from .errors import (
    InfeasibleError,
    InvalidGridError,
    InvalidSpecError,
    InvalidStructureError,
    InvalidWeightError,
    QconvexError,
    SolverError,
    TimeLimitError,
)
from .evaluation import Evaluation, evaluate, gridded_gamma, stacked_responses
from .families import classical_filter, family_denominator, family_poles
from .problem import InnerLoopProblem
from .qfilter import FilterCoefficients, make_q_filter
from .results import Design, GammaBracket, SolverStatistics, Status
from .serialization import design_from_dict, design_from_json
from .structure import Structure
from .magnitude_bounds import MagnitudeCertificate
from .weight_fitting import (
    BoundData,
    FittedWeight,
    bound_data,
    certify_performance_weight,
    certify_robustness_weight,
    fit_upper_bound,
    performance_weight_from_sensitivity,
    robustness_weight_from_bound,
)
from .weights import frequency_data_weight, integral_weight, makeweight

__version__ = "0.1.0"

__all__ = [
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
    "InfeasibleError",
    "SolverError",
    "TimeLimitError",
]

"""The closed loop of the paper's Section 2: the loop with DOB, problem (20), the route through (29).

The DOB of the paper's Fig. 1 sits inside an outer loop with the nominal plant Pn and
the controller C, L = Pn C:

    y_m   = y + n                        measured output (n: sensor noise)
    y     = P (u + d)                    true plant P, input disturbance d
    d_hat = Q (Pn^-1 y_m - u)            the DOB
    u     = C (r - y_m) - d_hat          outer controller C

so that S = (1 - Q) / (1 + L) (18), T = (L + Q) / (1 + L) (13) and, for a
multiplicative uncertainty |Delta| <= |W_T| (15), the loop is robustly stable iff it
is internally stable and ||W_T T||_inf < 1 (16).  The closed-loop problem (20)
maximises gamma with || [gamma W_SD S; W_T T] ||_inf < 1; the paper replaces it by the
inner-loop problem (29) through the weights of (23) and (27).

Modules, one idea each (each builds only on those above it):

* :mod:`.factors`: Pn, C and the outer loop L = Pn C by their factors
  (:class:`~qconvex.closed_loop.factors.OuterLoop`, the one factorisation every module
  reads);
* :mod:`.interconnection`: SISO blocks closed in state space; internal stability;
* :mod:`.simulation`: exact zero-order-hold time responses of an interconnection;
* :mod:`.loop`: :class:`DobLoop`, the loop of Fig. 1, and :func:`loop_stability`;
* :mod:`.responses`: S (18), T (13), T0 as models, frequency responses, peaks;
* :mod:`.robustness`: the robust-stability test (14)/(16) and ||W_T T0||_inf;
* :mod:`.inner_bounds`: E(w) of (23) and the checks of (23), (27) on a grid;
* :mod:`.weight_fitting`: W_TD and W_C of (23), (27), certified on continuous frequency;
* :mod:`.rows`: (20) in the stacked form of (29), and its precondition;
* :mod:`.derived_weights`: the weights of (29) for a closed-loop problem;
* :mod:`.problem`: :class:`ClosedLoopProblem`, checked at construction;
* :mod:`.evaluation`: the verified gamma of (20) (registered with :func:`qconvex.evaluate`);
* :mod:`.design`: (20) directly or through (29) (registered with :func:`qconvex.design`);
* :mod:`.plant_family`: robust stability against the real plant family with its delay;
* :mod:`.plant_set`: :class:`PlantSetProblem`, (20) with one robust-stability row per
  plant instead of a covering W_T (registered with :func:`qconvex.design`).

The mathematics of Section 2 (what each equation asks and how it is computed) is
summarised in ``docs/mathematics.md``.

Usage
-----
Build a :class:`ClosedLoopProblem` (Pn, C, W_T, W_SD) and call
``qconvex.design(problem, structure, method="socp")`` (or ``formulation="sufficient"``,
or ``method="hinf"``); ``qconvex.evaluate(problem, q)`` evaluates any Q on (20).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2, equations (11)-(29).
"""

from .derived_weights import DerivedWeights, derive_weights, low_frequency_slope
from .design import FORMULATIONS, ClosedLoopDesign, design_closed_loop
from .evaluation import ClosedLoopEvaluation, evaluate_closed_loop, nominal_loop_poles
from .factors import UnstableLoopError
from .inner_bounds import BoundCheck, check_performance_weight, check_robustness_weight, inner_loop_bound
from .interconnection import LOOP_INPUTS, LOOP_OUTPUTS, LoopStability
from .loop import DobLoop, loop_stability
from .plant_family import (
    Attenuation,
    PlantCheck,
    PlantFamilyReport,
    check_plant_family,
    low_frequency_attenuation,
    nyquist_unstable_poles,
)
from .plant_set import (PlantSetDesign, PlantSetEvaluation, PlantSetProblem, design_plant_set,
                        evaluate_plant_set)
from .problem import ClosedLoopProblem
from .responses import (
    LoopFrequencyResponse,
    LoopPeaks,
    loop_complementary_sensitivity,
    loop_frequency_response,
    loop_peaks,
    loop_sensitivity,
)
from .robustness import RobustStability, robust_stability_norm
from .rows import ClosedLoopRows, Precondition
from .simulation import (
    SimulationResult,
    band_limited_noise,
    simulate,
    simulate_sensor_noise,
    simulate_step_disturbance,
)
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

__all__ = [
    # the loop with DOB (Fig. 1)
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
    "LOOP_INPUTS",
    "LOOP_OUTPUTS",
    # time responses
    "SimulationResult",
    "simulate",
    "simulate_step_disturbance",
    "simulate_sensor_noise",
    "band_limited_noise",
    # the closed-loop problem (20)
    "ClosedLoopProblem",
    "ClosedLoopRows",
    "Precondition",
    "ClosedLoopEvaluation",
    "evaluate_closed_loop",
    "nominal_loop_poles",
    "ClosedLoopDesign",
    "design_closed_loop",
    "FORMULATIONS",
    # the route through (29)
    "DerivedWeights",
    "derive_weights",
    "low_frequency_slope",
    "BoundData",
    "FittedWeight",
    "bound_data",
    "certify_robustness_weight",
    "certify_performance_weight",
    "fit_upper_bound",
    "robustness_weight_from_bound",
    "performance_weight_from_sensitivity",
    # the real plant family
    "check_plant_family",
    "PlantCheck",
    "PlantFamilyReport",
    "low_frequency_attenuation",
    "Attenuation",
    "nyquist_unstable_poles",
    # designing against the plant set itself
    "PlantSetProblem",
    "PlantSetDesign",
    "PlantSetEvaluation",
    "design_plant_set",
    "evaluate_plant_set",
]

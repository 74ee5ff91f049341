"""Design of sampled Q-filters: ``qconvex.design(SampledProblem, structure, method, ...)``.

The routes of the continuous problem design Q(z) unchanged, in the delta operator:
a route returns coefficient arrays in the problem's variable (delta here), because
everything it evaluates goes through the problem (the weights' ``response`` is
W(e^(j w Ts)) delta^p, the convex rows use the problem's
:mod:`domain <qconvex.domains>`, and ``qconvex.evaluate`` recognises the sampled
problem).  :func:`design_sampled` then does what :func:`qconvex.design` does for
(29), with the sampled evaluator:

1. check the structure against the problem (integrators at z = 1, |W_TD(1)| < 1)
   and the route's fixed poles (stable in the delta disc |1 + Ts p| < 1);
2. run the route under its time limit and check the structure of its filter (k and
   q exact, and n): :func:`qconvex.pipeline.run_route`, shared with (29) and (20);
3. wrap the result as a :class:`~qconvex.sampled.DeltaFilter` and verify it on the
   unit circle
   (:func:`~qconvex.sampled.evaluate_sampled`; certified for rational weights, on the
   grid for grid-only problems);
4. return a :class:`~qconvex.sampled.SampledDesign` whose ``gamma`` is that figure.

Methods: ``"socp"`` (fixed poles given as delta-poles, a family at a bandwidth,
``"hinf"``, or searched; pole updates; grid refinement against the
continuous-circle certificate), ``"lmi"`` (the same poles, the numerator from the
discrete bounded-real lemma in the delta operator, grid-free:
:mod:`qconvex.convex.lmi_discrete`), ``"hinf"`` (the paper's synthesis on the exact
w-plane image, k samples of delay as k zeros of the pseudo plant at w = 2/Ts:
:mod:`qconvex.sampled.hinf`) and the classical ``"binomial"``, ``"butterworth"``,
``"bessel"`` (the family's denominator in delta, tuned by bandwidth).

Options are those of the route (e.g. :class:`qconvex.routes.socp.SocpRoute`);
``poles`` and ``denominator`` are in delta (rad/s-like; z_p = 1 + Ts p), so the
continuous choice carries over as Ts -> 0.  The default pole search of the convex
routes starts, as in continuous time, from the poles of the sampled H-infinity Q
and stops early at its certified bound on the circle (``hinf_start``).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleError, InvalidArgumentError, InvalidStructureError, UnknownNameError
from ..physical_limit import LimitFamily, register_limit_family
from ..pipeline import (ROUTES, canonical_method, make_route, register_designer, returned_structure,
                        run_route)
from ..results import GammaBracket, Status
from ..structure import Structure
from .delta import DeltaFilter
from .evaluation import evaluate_sampled
from .problem import SampledProblem
from .results import SampledDesign

__all__ = ["design_sampled", "SAMPLED_METHODS"]

#: The methods that design sampled filters: the routes with ``designs_sampled`` (every
#: built-in route; a registered route without it is refused for a SampledProblem).
SAMPLED_METHODS = tuple(name for name, route in ROUTES.items() if route.designs_sampled)


def _check_fixed_poles(route: object, problem: SampledProblem, structure: Structure) -> None:
    """Reject given delta-poles or a delta-denominator outside the stable disc."""
    ts = problem.sampling_time
    poles = getattr(route, "poles", None)
    denominator = getattr(route, "denominator", None)
    values = None
    if denominator is not None:
        coefficients = np.asarray(denominator, dtype=float)
        values = np.roots(coefficients[::-1]) if coefficients.size > 1 else np.zeros(0)
    elif poles is not None and not isinstance(poles, str):
        values = np.asarray(poles, dtype=complex)
    if values is None or values.size == 0:
        return
    z = 1.0 + ts * values
    outside = np.flatnonzero(np.abs(z) >= 1.0)
    if outside.size:
        raise InvalidStructureError(
            f"the fixed poles are delta-poles p of Q(z), z = 1 + Ts p; p = {values[outside[0]]:.6g} "
            f"gives z = {z[outside[0]]:.6g} with |z| >= 1 (Ts = {ts:.6g} s).  Stable delta-poles "
            f"satisfy |1 + Ts p| < 1, e.g. real p in (-2/Ts, 0) = (-{2 / ts:.6g}, 0) rad/s"
        )


def design_sampled(
    problem: SampledProblem,
    structure: Structure,
    method: str,
    **options: object,
) -> SampledDesign:
    """Design a sampled Q(z) for the sampled problem (29) and verify it on the unit circle.

    Parameters
    ----------
    problem : SampledProblem
        Weights on the unit circle and the sampling time Ts.
    structure : Structure
        Omega(n, k, q) in the delta operator: n the order of Q(z), k its relative
        degree in z (samples), q the internal-model order (1 - Q has q + 1 zeros at
        z = 1).
    method : str
        One of :data:`SAMPLED_METHODS`.
    **options
        Settings of the method's route; ``poles`` / ``denominator`` are in delta.

    Returns
    -------
    SampledDesign
        ``design.gamma`` is verified on the whole unit circle (rational weights) or
        on the problem's grid (grid-only problems: ``design.evaluation.exact`` is
        False); ``design.q_filter.dt == Ts``.

    Raises
    ------
    UnknownNameError
        (a ``ValueError``) For an unknown method or one that does not design
        sampled filters (every built-in method does).
    InvalidArgumentError, UnknownOptionError, InvalidOptionError
        For a problem or structure of the wrong type, an unknown option (with the
        nearest valid name) or an option that does not apply.
    InvalidStructureError
        If the structure does not fit the problem, given poles are not stable in z,
        or a route returned a filter outside the structure.
    InfeasibleError
        If no filter of the structure meets ||W_TD Q||_inf < 1.

    See Also
    --------
    qconvex.design : the entry point that lands here.
    evaluate_sampled : the verification on the unit circle.

    Examples
    --------
    >>> from qconvex import Structure, design, makeweight
    >>> from qconvex.sampled import SampledProblem, discrete_integral_weight, tustin_weight
    >>> Ts = 1e-3
    >>> problem = SampledProblem(discrete_integral_weight(0, 5.0, Ts),
    ...                          tustin_weight(makeweight(0.01, 300.0, 4.0), Ts), Ts)
    >>> result = design(problem, Structure(2, 2, 0), method="binomial")
    >>> result.is_discrete, result.q_filter.dt == Ts, result.gamma > 0
    (True, True, True)
    """
    if not isinstance(problem, SampledProblem):
        raise InvalidArgumentError(f"problem must be a SampledProblem, got {type(problem).__name__}")
    if not isinstance(structure, Structure):
        raise InvalidArgumentError(f"structure must be a Structure, got {type(structure).__name__}")
    method = canonical_method(method)
    if method not in SAMPLED_METHODS:
        raise UnknownNameError(
            f"method {method!r} designs continuous-time filters only; for a SampledProblem "
            f"choose one of {SAMPLED_METHODS}"
        )
    route = make_route(method, options)
    _check_fixed_poles(route, problem, structure)
    problem.check_structure(structure)
    outcome, statistics = run_route(route, problem, structure)
    delta_filter = DeltaFilter(outcome.filter, problem.sampling_time)
    evaluation = evaluate_sampled(problem, delta_filter)
    if not evaluation.feasible:
        raise InfeasibleError(
            f"method {method!r} returned a sampled filter that fails verification: {evaluation.message}",
            bracket=GammaBracket(0.0, outcome.upper_bound), status=Status.INFEASIBLE,
            statistics=statistics,
        )
    returned = returned_structure(structure, outcome.filter)
    return SampledDesign(
        method=method, structure=returned, requested_structure=None if returned == structure else structure,
        q_filter=delta_filter.to_transfer_function(),
        evaluation=evaluation, statistics=statistics,
        bracket=GammaBracket(evaluation.gamma, outcome.upper_bound),
        claimed_gamma=outcome.claimed_gamma, details=outcome.details, problem=problem,
        delta_filter=delta_filter,
    )


def _limit_internal_model_order(problem: SampledProblem) -> int:
    """(Integrators of W_C at z = 1) - 1, at least 0: q + 1 integral factors in W_C."""
    return max(problem.performance.integrators - 1, 0)


register_designer(SampledProblem, design_sampled)
register_limit_family(SampledProblem, LimitFamily(_limit_internal_model_order, {},
                                                  "(29) on the unit circle"))

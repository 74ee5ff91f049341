"""Designing Q for the closed-loop problem (20): directly, or through (29) as the paper does.

``qconvex.design(closed_loop_problem, structure, method=..., **options)`` lands here
(:func:`qconvex.design` dispatches on the problem's type).  Two formulations:

* ``formulation="direct"`` (the default of ``method="socp"``): (20) itself.  On a
  frequency grid both rows of (20), W_SD (1 - Q) / (1 + L) and
  W_T T0 + W_T S0 Q, are affine in the free coefficients of Q, so the gridded
  problem is a second-order cone program like (29) and needs neither the triangle
  inequality (22) nor the weights (23), (27).  The SOCP route (gamma search,
  continuous-frequency certificate, bandwidth search, pole updates) runs unchanged
  on the rows of :class:`qconvex.closed_loop.rows.ClosedLoopRows` (see "The direct
  route" below).  ``method="hinf", formulation="direct"`` is the full-order
  H-infinity synthesis of the same rows: (20) is a model-matching problem,
  [gamma W_A; c] + [-gamma W_A; W_B] Q, for which the pseudo-plant synthesis of
  :mod:`qconvex.hinf` applies unchanged with c as one more block of the generalised
  plant.  Its certified bound is the limit of (20) over every stable Q of relative
  degree >= k (:func:`qconvex.hinf_limit` on a closed-loop problem).  The routes that
  can do this say so (``Route.solves_closed_loop``).
* ``formulation="sufficient"`` (the default of the other methods, e.g.
  ``method="hinf"``, and the only one of the classical filters and ``"lmi"``): the
  paper's route.  W_TD and W_C satisfying (23) and (27) are
  derived (:func:`qconvex.closed_loop.derive_weights`: certified rational fits,
  or bound data for the gridded methods), problem (29) is designed with the
  method, and the result is evaluated on (20).

Whatever the route, the returned :class:`ClosedLoopDesign` carries the verified gamma
of (20) and ||W_T T||_inf of (16) (:func:`qconvex.closed_loop.evaluate_closed_loop`),
and for the sufficient route also the (29) design (with its own verified gamma on
the derived weights) and the derived weights, so that the conservatism of (29) can
be measured: gamma of (20) of the sufficient design against the direct design.

The direct route
----------------
On a frequency grid w_j the two rows of (20) are

    gamma W_SD (1 - Q) / (1 + L) = gamma W_A (1 - Q),             W_A = W_SD S0,
    W_T (L + Q) / (1 + L)        = W_T T0 + W_B Q,                 W_B = W_T S0,

with S0 = 1 / (1 + L) and T0 = L / (1 + L).  For fixed poles both are affine in the
free numerator coefficients of Q (1 - Q = (N - M) / N with a_i = b_i for i <= q), so

    || [gamma W_A (1 - Q)(j w_j); W_T T0(j w_j) + W_B Q(j w_j)] ||_2 <= t

is one second-order cone per frequency: (20) on the grid is exactly the cone
program of (29) with W_C -> W_SD / (1 + L), W_TD -> W_T / (1 + L) and a constant
W_T T0 in the robustness row (also in the pole-update map, where the constant
multiplies rho = N / N_k; see :mod:`qconvex.convex.frequency_data`).  The paper's
relaxation |L + Q| <= |L| + |Q| (22), which leads to (23)-(29), is not needed.  The
SOCP route's certificate verifies (20) with the exact evaluator on the rows; the
design is then verified again, with the internal stability of the loop with DOB.

The pole search of (20) starts where the other routes end: from the poles of the
full-order H-infinity design of (20) (reduced to n below its order; its certified
bound is the search's upper bound and early stop), from that design reduced to n by
the H-infinity route's own order reduction (a refitted numerator on balanced and
Butterworth pole sets), from the families' bandwidth search, and
(``sufficient_start``) from the filter of the paper's route at the same structure,
embedded exactly.  The search is local, and on loops nobody tuned for
these starts land in different optima (measured on a DC motor loop at Omega(7, 2,
1): 1.00e4 from the search's own starts, 1.09e4 with the (29) route's filter).
For a gamma that never decreases with n, design the orders in turn with
:func:`qconvex.design_orders`.

This module registers :func:`design_closed_loop` with :func:`qconvex.pipeline.design`.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2, equations (20)-(29).
.. [2] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, section 4.4.2 (second-order cone programs).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import control

from .. import pipeline
from ..physical_limit import LimitFamily, register_limit_family
from ..errors import InfeasibleError, InvalidOptionError, InvalidWeightError, QconvexError
from ..qfilter import FilterCoefficients, as_filter_coefficients
from ..results import Design, GammaBracket, RouteDetails, SolverStatistics, Status
from ..structure import Structure
from ..weights import validate_weight
from .derived_weights import DerivedWeights
from .evaluation import ClosedLoopEvaluation, evaluate_closed_loop
from .problem import ClosedLoopProblem

__all__ = ["ClosedLoopDesign", "design_closed_loop", "FORMULATIONS"]

#: ``formulation=`` values for a closed-loop problem: (20) itself, or the paper's
#: sufficient route through (29).
FORMULATIONS = ("direct", "sufficient")


@dataclass(frozen=True, repr=False)
class ClosedLoopDesign:
    """A Q-filter designed for the closed-loop problem (20), with its verified figures.

    Attributes
    ----------
    method : str
        The route (``"socp"``, ``"hinf"``, ``"binomial"``, ...).
    formulation : str
        ``"direct"`` ((20) solved as it is) or ``"sufficient"`` (through (29) with
        derived weights).
    structure : Structure
        The Omega(n, k, q) of the returned filter (that of ``inner_design``: the
        full-order H-infinity filter has its own n).
    q_filter : control.TransferFunction
        Q = M / N with the exact structure.
    evaluation : ClosedLoopEvaluation
        The independent evaluation on (20) and (16).
    statistics : SolverStatistics
        Time (weight derivation included for the sufficient route), solves, status.
    bracket : GammaBracket
        Lower: the verified gamma of (20); upper: a bound on the route's optimum of
        (20) (the direct route with fixed poles), else None.
    claimed_gamma : float or None
        The direct route's gridded gamma of (20) before verification (None for the
        sufficient route: its own figures are in ``inner_design``).
    details : RouteDetails
        The route's record (for the sufficient route, that of the (29) design).
    problem : ClosedLoopProblem
        The problem it was designed for.
    inner_design : Design or None
        The (29) design on the derived weights (sufficient route), with its verified
        gamma of (29) (``inner_design.gamma``).
    derived_weights : DerivedWeights or None
        The W_TD, W_C used by the sufficient route and how they were obtained.
    """

    method: str
    formulation: str
    structure: Structure
    q_filter: control.TransferFunction
    evaluation: ClosedLoopEvaluation
    statistics: SolverStatistics
    bracket: GammaBracket
    claimed_gamma: float | None
    details: RouteDetails
    problem: ClosedLoopProblem = field(compare=False)
    inner_design: Design | None = None
    derived_weights: DerivedWeights | None = field(default=None, compare=False)

    @property
    def gamma(self) -> float:
        """The verified gamma of (20)."""
        return self.evaluation.gamma

    @property
    def robust_stability_norm(self) -> float:
        """||W_T T||_inf of (16) (< 1: robustly stable)."""
        return self.evaluation.robust_stability_norm

    @property
    def inner_gamma(self) -> float | None:
        """The verified gamma of (29) on the derived weights (sufficient route), else None."""
        return None if self.inner_design is None else self.inner_design.gamma

    @property
    def status(self) -> Status:
        """The search status."""
        return self.statistics.status

    @property
    def coefficients(self) -> FilterCoefficients:
        """Ascending numerator and denominator coefficients of Q."""
        return as_filter_coefficients(self.q_filter)

    def summary(self) -> str:
        """A short table: method, formulation, verified gamma of (20), (16), (29) figures."""
        claimed = "-" if self.claimed_gamma is None else f"{self.claimed_gamma:.6g}"
        rows = [
            ("method", f"{self.method} ({self.formulation})"),
            ("structure", str(self.structure)),
            ("gamma of (20) (verified)", f"{self.gamma:.6g}"),
            ("||W_T T||_inf (16)", f"{self.robust_stability_norm:.6g}"),
            ("||W_SD S||_inf (19)", f"{self.evaluation.sensitivity_norm:.6g}"),
            ("gamma (claimed by solver)", claimed),
            ("bracket", str(self.bracket)),
        ]
        if self.inner_design is not None:
            rows.append(("gamma of (29) (verified)", f"{self.inner_design.gamma:.6g}"))
            rows.append(("||W_TD Q||_inf (25)", f"{self.inner_design.robustness_norm:.6g}"))
        if self.derived_weights is not None:
            rows.append(("derived weights", self.derived_weights.description))
        rows += [
            ("status", self.statistics.status.value),
            ("time", f"{self.statistics.wall_time:.3g} s"),
            ("solves / iterations", f"{self.statistics.n_solves} / {self.statistics.n_iterations}"),
        ]
        if self.evaluation.message:
            rows.append(("note", self.evaluation.message))
        if self.statistics.message:
            rows.append(("message", self.statistics.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"ClosedLoopDesign(method={self.method!r}, formulation={self.formulation!r}, "
                f"structure={self.structure}, gamma={self.gamma:.6g})")

    def __str__(self) -> str:
        return self.summary()


def design_closed_loop(
    problem: ClosedLoopProblem,
    structure: Structure,
    method: str,
    *,
    formulation: str | None = None,
    weights: DerivedWeights | Mapping[str, Any] | None = None,
    **options: object,
) -> ClosedLoopDesign:
    """Design Q for the closed-loop problem (20) with a method, and verify it on (20).

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn, C, W_T (15) and W_SD (19).
    structure : Structure
        Omega(n, k, q).
    method : str
        A method of :func:`qconvex.available_methods`.
    formulation : {"direct", "sufficient"}, optional
        Default the route's ``closed_loop_formulation``: "direct" for ``method="socp"``,
        "sufficient" for the others.  ``method="hinf"`` solves (20) directly too when
        asked (``formulation="direct"``): the full-order H-infinity synthesis of the
        model-matching problem (20), the limit of (20) for its relative degree.
    weights : DerivedWeights or mapping, optional
        For the sufficient route: derived weights already computed
        (:meth:`ClosedLoopProblem.derive_weights`), or the keyword arguments of
        :func:`qconvex.closed_loop.derive_weights` (``kind``, ``margin``, orders).
        Default: certified rational fits for a rational problem, bound data for a
        frequency-data problem.
    **options
        The route's options (as for (29); the direct route needs the SOCP's
        ``cone_form="stacked"``, which is (20) itself).  The direct route with the
        default pole search (and ``hinf_start``) also starts from the H-infinity
        design of (20) reduced to the structure (a quarter of the time limit), and
        takes ``sufficient_start`` (default True there):
        the pole search of (20) starts also from the filter of the paper's route
        (the same method on (29) with bound-data weights, half the time limit), so
        the direct design is never below the sufficient route's at the same
        structure; ``time_limit`` bounds both designs together.
        ``sufficient_start=False`` saves that design's time.

    Returns
    -------
    ClosedLoopDesign
        ``gamma`` is the verified gamma of (20).

    Raises
    ------
    InvalidOptionError
        (a ``ValueError``) For an unknown formulation, ``formulation="direct"`` with a
        method that goes through (29) only (the classical filters, "lmi"), or
        ``weights`` given to the direct route.
    InvalidWeightError
        If the method needs rational weights (``"hinf"``, ``"lmi"``) and the derived
        weights are frequency data (the problem is frequency-response data: fit
        rational weights with ``problem.derive_weights(kind="rational")``).
    InvalidStructureError, InfeasibleError, SolverError, TimeLimitError
        As :func:`qconvex.design`; InfeasibleError also when the direct route's filter
        fails the verification of (20).

    See Also
    --------
    qconvex.design : the entry point that lands here.
    qconvex.closed_loop.derive_weights : the weights of the sufficient route.

    Notes
    -----
    The sufficient route returns its design even when the (29)-optimal filter does
    not satisfy (20) (``gamma`` 0, with the reason in ``evaluation.message``): the
    point of the comparison is to measure the conservatism of (29).

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, Structure, design, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> direct = design(problem, Structure(4, 2, 1), "socp", poles="binomial", bandwidth=100.0)
    >>> paper = design(problem, Structure(4, 2, 1), "socp", poles="binomial", bandwidth=100.0,
    ...                formulation="sufficient", weights=dict(kind="data", points=400))
    >>> direct.gamma >= paper.gamma >= paper.inner_gamma > 0
    True
    """
    route = pipeline.route_class(method)
    if formulation is None:
        formulation = route.closed_loop_formulation
    if formulation not in FORMULATIONS:
        raise InvalidOptionError(
            f"formulation must be one of {FORMULATIONS} for a closed-loop problem, got "
            f"{formulation!r} (the SOCP's cone form is the option cone_form=; the direct "
            "route needs the 'stacked' one)"
        )
    if formulation == "direct":
        if not route.solves_closed_loop:
            direct = " or ".join(f"method={name!r}" for name, other in pipeline.ROUTES.items()
                                 if other.solves_closed_loop)
            raise InvalidOptionError(
                f"only {direct} solves (20) directly (both rows are affine in Q on a "
                f"grid); method {method!r} goes through (29): use formulation='sufficient'"
            )
        if weights is not None:
            raise InvalidOptionError("weights are for formulation='sufficient'; the direct route "
                             "solves (20) without derived weights")
        return _design_direct(problem, structure, method, options)
    return _design_sufficient(problem, structure, method, weights, options)


def _design_direct(problem: ClosedLoopProblem, structure: Structure, method: str,
                   options: Mapping[str, object]) -> ClosedLoopDesign:
    """(20) on its rows with the route (see "The direct route" in the module notes)."""
    options = dict(options)
    sufficient_start = options.pop("sufficient_start", None)
    route = pipeline.make_route(method, options)
    if getattr(route, "cone_form", "stacked") != "stacked":
        raise InvalidOptionError("(20) is a stacked norm; the direct route uses the 'stacked' cone form")
    problem.check_structure(structure)
    searches = _searches_poles(route)
    if sufficient_start is None:
        sufficient_start = searches
    elif sufficient_start and not searches:
        raise InvalidOptionError(
            "sufficient_start=True starts the pole search of (20) from the (29) route's "
            f"filter; method {method!r} with these options does not search poles (give "
            "poles=None and no denominator, or leave sufficient_start unset)")
    start_time = time.perf_counter()
    reduced_start = searches and getattr(route, "hinf_start", False)
    if sufficient_start or reduced_start:
        starts = [_sufficient_route_start(problem, structure, method, route)
                  if sufficient_start else None,
                  _reduced_hinf_start(problem, structure, route) if reduced_start else None]
        route = replace(route, extra_starts=tuple(route.extra_starts)
                        + tuple(start for start in starts if start is not None))
        limit = getattr(route, "time_limit", None)
        if limit is not None:   # one time limit for all designs (a tenth at least for this one)
            elapsed = time.perf_counter() - start_time
            route = replace(route, time_limit=max(limit - elapsed, 0.1 * limit))
    outcome, statistics = pipeline.run_route(route, problem.rows, structure)
    if sufficient_start or reduced_start:
        statistics = replace(statistics, wall_time=time.perf_counter() - start_time)
    evaluation = evaluate_closed_loop(problem, outcome.filter)
    if not evaluation.feasible:
        raise InfeasibleError(
            f"method {method!r} returned a filter that fails the verification of (20): "
            f"{evaluation.message}",
            bracket=GammaBracket(0.0, outcome.upper_bound), status=Status.INFEASIBLE,
            statistics=statistics,
        )
    return ClosedLoopDesign(
        method=method, formulation="direct",
        structure=pipeline.returned_structure(structure, outcome.filter),
        q_filter=outcome.filter.to_transfer_function(), evaluation=evaluation,
        statistics=statistics, bracket=GammaBracket(evaluation.gamma, outcome.upper_bound),
        claimed_gamma=outcome.claimed_gamma, details=outcome.details, problem=problem,
    )


def _searches_poles(route: object) -> bool:
    """Whether the route runs the default pole search (it then takes ``extra_starts``)."""
    return (hasattr(route, "extra_starts") and getattr(route, "poles", None) is None
            and getattr(route, "denominator", None) is None)


def _sufficient_route_start(problem: ClosedLoopProblem, structure: Structure, method: str,
                            route: object) -> FilterCoefficients | None:
    """The (29) route's filter at the same structure, a start of the direct pole search.

    The paper's route solves (29) on weights derived from (20) (bound data, which
    is the tightest and needs no fit); its filter is feasible for (20) whenever it
    verifies there, and the pole search of (20) lands in different optima from
    different starts.  Started from it too, the direct design is at least as good
    as the sufficient route's at the same structure (the extra start is refined
    and kept when it wins).  Half the route's time limit; None when that design
    fails (the direct search then runs from its own starts).
    """
    limit = getattr(route, "time_limit", None)
    try:
        derived = problem.derive_weights(kind="data")
        inner = pipeline.design(derived.problem, structure, method,
                                time_limit=None if limit is None else 0.5 * limit)
    except QconvexError:
        return None
    return inner.coefficients


def _reduced_hinf_start(problem: ClosedLoopProblem, structure: Structure,
                        route: object) -> FilterCoefficients | None:
    """The H-infinity design of (20) reduced to the structure, a start of the direct search.

    The full-order synthesis of (20) brought to order n by the H-infinity route's own
    reduction (balanced truncation and Butterworth bases with a pole-scale scan and a
    refitted numerator, :func:`qconvex.hinf.reduction.reduce_filter`), not only its
    slow poles (the search's own "hinf start"): measured on the rigid body under a PD
    loop, Omega(6, 2, 2), the reduced filter verified 0.71 of the limit of (20) and
    the search from its other starts ended at 0.44.  A quarter of the route's time
    limit; None when the structure is at or above the synthesis' order or the design
    fails.
    """
    limit = getattr(route, "time_limit", None)
    try:
        reduced = pipeline.design(problem, structure, "hinf", formulation="direct",
                                  reduce_order=True,
                                  time_limit=None if limit is None else 0.25 * limit)
    except QconvexError:
        return None
    details = reduced.details
    if getattr(details, "full_order", structure.order) <= structure.order or not reduced.gamma > 0.0:
        return None
    return reduced.coefficients


def _design_sufficient(problem: ClosedLoopProblem, structure: Structure, method: str,
                       weights: DerivedWeights | Mapping[str, Any] | None,
                       options: Mapping[str, object]) -> ClosedLoopDesign:
    problem.check_structure(structure)
    route = pipeline.route_class(method)
    start = time.perf_counter()
    if isinstance(weights, DerivedWeights):
        derived = weights
        derivation_time = 0.0
    else:
        settings = dict(weights or {})
        if route.needs_rational_weights and problem.is_frequency_data \
                and settings.get("kind", "data") != "rational":
            raise InvalidWeightError(
                f"method {method!r} needs rational weights W_TD, W_C, but this closed-loop "
                "problem is frequency-response data: fit rational weights first with "
                "problem.derive_weights(kind='rational', ...) (a fit that holds at the data "
                "frequencies only) and pass them as weights=..., or use method='socp', which "
                "works on the data directly"
            )
        # time_limit bounds the (29) design; the derivation has its own limit
        # (weights=dict(time_limit=...)).  Measured with the thorough property
        # profile: handing it the design's limit made short limits fail (0.5 s: 230
        # TimeLimitErrors in 237 calls, after up to 2.9 s, as the fits check their
        # deadline only between refinements) where they had returned designs in 1.1 s
        derived = problem.derive_weights(**settings)
        derivation_time = time.perf_counter() - start
    if route.needs_rational_weights and derived.problem.is_frequency_data:
        raise InvalidWeightError(
            f"method {method!r} needs rational weights W_TD, W_C, but the derived weights are "
            "frequency data; derive them with kind='rational'"
        )
    inner = pipeline.design(derived.problem, structure, method, **options)
    evaluation = evaluate_closed_loop(problem, inner.coefficients)
    statistics = SolverStatistics(
        wall_time=inner.statistics.wall_time + derivation_time,
        n_solves=inner.statistics.n_solves, n_iterations=inner.statistics.n_iterations,
        status=inner.statistics.status,
        message="; ".join(part for part in (
            inner.statistics.message,
            f"weight derivation {derivation_time:.3g} s" if derivation_time else "") if part),
        warnings=inner.statistics.warnings,
    )
    return ClosedLoopDesign(
        method=method, formulation="sufficient", structure=inner.structure, q_filter=inner.q_filter,
        evaluation=evaluation, statistics=statistics,
        bracket=GammaBracket(evaluation.gamma, None), claimed_gamma=None,
        details=inner.details, problem=problem, inner_design=inner, derived_weights=derived,
    )


def _limit_internal_model_order(problem: ClosedLoopProblem) -> int:
    """(Integrators of W_SD) - 1, at least 0: W_SD of (19) carries q + 1 integral factors."""
    sensitivity = validate_weight(problem.sensitivity_weight, "sensitivity_weight W_SD",
                                  allow_integrators=True, allow_improper=False)
    return max(getattr(sensitivity, "integrators", 0) - 1, 0)


pipeline.register_designer(ClosedLoopProblem, design_closed_loop)
register_limit_family(ClosedLoopProblem, LimitFamily(_limit_internal_model_order,
                                                     {"formulation": "direct"}, "(20)"))

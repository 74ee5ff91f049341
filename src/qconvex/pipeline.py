"""The one entry point: ``design(problem, structure, method=..., **options)``.

:func:`design` dispatches to a route (one small class per method, settings in its
constructor, :data:`ROUTES`), then does what every method shares, written once here:

1. check that (29) is well posed for the structure (:meth:`InnerLoopProblem.check_structure`);
2. run the route under its time limit;
3. verify the returned filter independently: the structure (k and q exact, and n
   unless the route documents that it does not honour the order), stability, and
   the gamma of (29) on continuous frequency (:func:`qconvex.evaluate`);
4. return a :class:`Design` whose ``gamma`` is the verified figure.

The problem's type decides what "verified" means.  An :class:`InnerLoopProblem` is
problem (29), designed here.  The problem families above this layer register their
own designer with :func:`register_designer`: :mod:`qconvex.closed_loop` for the
closed-loop problem (20) (:func:`qconvex.closed_loop.design_closed_loop`: directly, or
through (29) with derived weights) and :mod:`qconvex.sampled` for Q(z) on the unit
circle (:func:`qconvex.sampled.design_sampled`).  They use :func:`make_route` and
:func:`run_route` for the shared steps 2 and 3 (options, time limit, statistics,
structure), and each route says what it can take in class attributes
(:class:`qconvex.routes.base.Route`: ``designs_sampled``, ``solves_closed_loop``,
``needs_rational_weights``).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29) and structure (2).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from types import MappingProxyType
from typing import Any, Callable, Mapping

from .errors import (InfeasibleError, InvalidArgumentError, InvalidOptionError, InvalidStructureError,
                     QconvexError, SolverError, TimeLimitError, UnknownNameError, UnknownOptionError,
                     did_you_mean)
from .evaluation import evaluate
from .limits import Deadline, check_time_limit
from .problem import InnerLoopProblem, StackedProblem
from .results import Design, GammaBracket, SolverStatistics, Status
from .routes.base import Route, RouteOutcome
from .routes.classical import BesselRoute, BinomialRoute, ButterworthRoute
from .routes.hinf import HinfRoute
from .routes.lmi import LmiRoute
from .routes.socp import SocpRoute
from .structure import Structure

__all__ = ["design", "ROUTES", "available_methods", "canonical_method", "route_class", "make_route",
           "run_route", "returned_structure", "register_designer", "problem_types", "Designer"]

#: A designer of a problem family: ``designer(problem, structure, method, **options)``.
Designer = Callable[..., Any]

#: The design methods by ``method=`` name (read-only).
ROUTES: Mapping[str, type[Route]] = MappingProxyType({
    route.name: route for route in (BinomialRoute, ButterworthRoute, BesselRoute, SocpRoute, LmiRoute,
                                    HinfRoute)
})


#: Status recorded for a search error raised without one.
_DEFAULT_STATUS = {InfeasibleError: Status.INFEASIBLE, TimeLimitError: Status.TIME_LIMIT,
                   SolverError: Status.SOLVER_FAILED}


#: The designers of the problem types other than (29), by type, in registration order.
_FAMILIES: dict[type, Designer] = {}


def available_methods() -> tuple[str, ...]:
    """Names accepted by ``design(..., method=...)``.

    See Also
    --------
    route_class : the route of a name, with its capabilities.
    """
    return tuple(ROUTES)


def canonical_method(method: object) -> str:
    """The name of a method as :data:`ROUTES` spells it (names are case-insensitive).

    Parameters
    ----------
    method : str
        A method name in any case, e.g. ``"SOCP"``.

    Raises
    ------
    UnknownNameError
        For a name no route has (a ``ValueError``), suggesting the nearest one.

    Examples
    --------
    >>> canonical_method(" SOCP ")
    'socp'
    """
    if isinstance(method, str) and method.strip().lower() in ROUTES:
        return method.strip().lower()
    raise UnknownNameError(
        f"unknown method {method!r}{did_you_mean(method, ROUTES)}; choose one of "
        f"{available_methods()} (names are case-insensitive)"
    )


def route_class(method: str) -> type[Route]:
    """The route of ``method`` (its class: options as fields, capabilities as attributes).

    Parameters
    ----------
    method : str
        One of :func:`available_methods` (case-insensitive).

    Raises
    ------
    UnknownNameError
        For an unknown method (a ``ValueError``).

    Examples
    --------
    >>> route_class("socp").solves_closed_loop, route_class("hinf").needs_rational_weights
    (True, True)
    """
    return ROUTES[canonical_method(method)]


def make_route(method: str, options: Mapping[str, object]) -> Route:
    """Construct the route for ``method`` with ``options``, with clear errors.

    Parameters
    ----------
    method : str
        One of :func:`available_methods`.
    options : mapping
        The route's settings (the fields of its class).

    Raises
    ------
    UnknownNameError
        For an unknown method (a ``ValueError``).
    UnknownOptionError
        For an option the method does not take (a ``TypeError``; the message suggests
        the nearest valid name, or lists them), or an option given under both its old
        and its new name.
    InvalidOptionError
        For an option value the route rejects (a ``ValueError``), ``time_limit``
        included.

    Warns
    -----
    DeprecationWarning
        For an option under its old name (``Route.renamed_options``, e.g. the SOCP's
        ``formulation=`` that is now ``cone_form=``); it is passed on under the new one.

    See Also
    --------
    run_route : runs it under its time limit.
    """
    method = canonical_method(method)
    route_type = ROUTES[method]
    options = _renamed(method, route_type, options)
    valid = [f.name for f in dataclasses.fields(route_type) if f.init]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        hints = "".join(did_you_mean(name, valid) for name in unknown)
        raise UnknownOptionError(
            f"design(method={method!r}) got unknown option(s) {unknown}{hints}; valid options: {valid}"
        )
    try:
        route = route_type(**options)
        check_time_limit(getattr(route, "time_limit", None))
    except QconvexError:
        raise
    except ValueError as error:  # a route's own check of its settings
        raise InvalidOptionError(f"design(method={method!r}): {error}") from error
    return route


def _renamed(method: str, route_type: type[Route], options: Mapping[str, object]) -> Mapping[str, object]:
    """The options with old names (``route_type.renamed_options``) under their new ones."""
    renamed = {old: new for old, new in route_type.renamed_options.items() if old in options}
    if not renamed:
        return options
    options = dict(options)
    for old, new in renamed.items():
        if new in options:
            raise UnknownOptionError(f"design(method={method!r}) got both {old}= and {new}=; {old}= is the "
                            f"old name of {new}=, give {new}= only")
        warnings.warn(
            f"design(method={method!r}, {old}=...) is deprecated: the option is now {new}= "
            f"({old}= is the closed-loop keyword 'direct' | 'sufficient' of a ClosedLoopProblem)",
            DeprecationWarning, stacklevel=4)
        options[new] = options.pop(old)
    return options


def register_designer(problem_type: type, designer: Designer) -> None:
    """Let :func:`design` hand problems of ``problem_type`` to ``designer``.

    Parameters
    ----------
    problem_type : type
        A problem class other than :class:`InnerLoopProblem` (e.g.
        :class:`qconvex.ClosedLoopProblem`); its subclasses are included.
    designer : callable
        ``designer(problem, structure, method, **options)``, returning a verified
        design; it builds its routes with :func:`make_route` and :func:`run_route`.

    Notes
    -----
    The problem families register at import (:mod:`qconvex.closed_loop.design`,
    :mod:`qconvex.sampled.design`), so that this module need not know them.
    """
    _FAMILIES[problem_type] = designer


def problem_types() -> tuple[type, ...]:
    """The problem types :func:`design` accepts: InnerLoopProblem and the registered
    families (:func:`register_designer`), in registration order.

    Examples
    --------
    >>> import qconvex
    >>> qconvex.InnerLoopProblem in problem_types() and qconvex.ClosedLoopProblem in problem_types()
    True
    """
    return (InnerLoopProblem, *_FAMILIES)


def _designer(problem: object) -> Designer | None:
    for problem_type, designer in _FAMILIES.items():
        if isinstance(problem, problem_type):
            return designer
    return None


def run_route(
    route: Route, problem: StackedProblem, structure: Structure
) -> tuple[RouteOutcome, SolverStatistics]:
    """Run a route under its time limit and check the structure of its filter.

    Parameters
    ----------
    route : Route
        The configured route (:func:`make_route`).
    problem : StackedProblem
        What the route solves ((29), or the closed-loop rows of (20)).
    structure : Structure
        Omega(n, k, q).

    Returns
    -------
    outcome : RouteOutcome
        The route's filter and figures, not yet verified.
    statistics : SolverStatistics
        Wall time (verification excluded), solves, iterations, status.

    Raises
    ------
    InfeasibleError, TimeLimitError, SolverError
        As raised by the route, with statistics filled in when it gave none.
    InvalidStructureError
        If the filter does not have the exact requested structure.
    """
    deadline = Deadline(check_time_limit(getattr(route, "time_limit", None)))
    start = time.perf_counter()
    caught: list[str] = []
    try:
        with _SolverWarnings(caught):
            outcome = route.solve(problem, structure, deadline)
    except (InfeasibleError, TimeLimitError, SolverError) as error:
        if error.statistics is None:
            error.statistics = SolverStatistics(
                time.perf_counter() - start, 0, 0, error.status or next(
                    status for kind, status in _DEFAULT_STATUS.items() if isinstance(error, kind)),
                str(error), warnings=tuple(caught),
            )
        raise
    wall_time = time.perf_counter() - start
    _verify_structure(route, structure, outcome.filter)
    statistics = SolverStatistics(
        wall_time=wall_time, n_solves=outcome.n_solves, n_iterations=outcome.n_iterations,
        status=outcome.status, message=outcome.message, warnings=tuple(caught),
    )
    return outcome, statistics


class _SolverWarnings:
    """Collect the solvers' warnings of a route run into ``sink`` instead of the console.

    A solver warning is a :class:`UserWarning` raised while a route runs: qconvex
    itself raises none (its own warnings are DeprecationWarnings), so these are the
    solvers' (cvxpy's "Solution may be inaccurate" on a solve the search cross-checks
    anyway).  They are counted, once per text, into ``sink`` (and so into
    :attr:`SolverStatistics.warnings`).  Every other warning is re-issued unchanged
    after the run, so the caller's filters still decide what it sees (and a filter
    that turns a warning into an error still raises inside the run).
    """

    def __init__(self, sink: list[str]) -> None:
        self.sink = sink
        self._context = warnings.catch_warnings(record=True)
        self._records: list[warnings.WarningMessage] = []

    def __enter__(self) -> "_SolverWarnings":
        self._records = self._context.__enter__()
        warnings.filterwarnings("always", category=UserWarning)
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._context.__exit__(*exc_info)
        counts: dict[str, int] = {}
        for record in self._records:
            if issubclass(record.category, UserWarning):
                text = str(record.message).strip()
                counts[text] = counts.get(text, 0) + 1
            else:
                warnings.warn_explicit(record.message, record.category, record.filename,
                                       record.lineno, source=record.source)
        self.sink.extend(text if count == 1 else f"{text} (x{count})" for text, count in counts.items())


def design(
    problem: InnerLoopProblem | Any,
    structure: Structure,
    method: str,
    **options: object,
) -> Design | Any:
    """Design a Q-filter for problem (29) or (20) with the chosen method, and verify it.

    Parameters
    ----------
    problem : InnerLoopProblem, ClosedLoopProblem or qconvex.sampled.SampledProblem
        Weights W_C and W_TD of (29); or Pn, C, W_T and W_SD of the closed-loop
        problem (20), for which the options and the result are those of
        :func:`qconvex.closed_loop.design_closed_loop` (``formulation``
        "direct" or "sufficient", ``weights``); or a SampledProblem (weights on the
        unit circle, sampling time Ts), which designs a discrete Q(z) in the delta
        operator and returns a :class:`qconvex.sampled.SampledDesign`
        (:func:`qconvex.sampled.design_sampled`).
    structure : Structure
        Omega(n, k, q) of (2).
    method : str
        One of :func:`available_methods` (case-insensitive): ``"binomial"``, ``"butterworth"``,
        ``"bessel"`` (classical filters tuned by bandwidth; they need n = k + q),
        ``"hinf"`` (the paper's H-infinity synthesis, full order unless
        ``reduce_order=True``; :class:`qconvex.routes.hinf.HinfRoute`).
    **options
        Settings of the method's route (see its class, e.g.
        :class:`qconvex.routes.classical.ClassicalRoute`); every route takes
        ``time_limit`` (seconds).

    Returns
    -------
    Design or ClosedLoopDesign
        ``design.gamma`` is the gamma of (29) (of (20) for a ClosedLoopProblem)
        verified on continuous frequency.

    Raises
    ------
    InvalidStructureError
        If the structure does not fit the method or the problem (W_TD Q improper,
        too many integrators in W_C), or a route returned a filter without the
        exact structure (a bug, reported rather than hidden).
    InfeasibleError
        If no filter of the structure satisfies ||W_TD Q||_inf < 1 (carries the
        status and statistics).
    TimeLimitError
        If the time limit expired before the route found any verified candidate
        (carries the status and statistics).
    UnknownNameError, UnknownOptionError, InvalidOptionError, InvalidArgumentError
        For an unknown method (``ValueError``), an option it does not take
        (``TypeError``), an option value it rejects (``ValueError``) or a problem or
        structure of the wrong type (``TypeError``); every one a :class:`QconvexError`.

    See Also
    --------
    qconvex.evaluate : the independent verification every design goes through.
    qconvex.hinf_limit : the full-order H-infinity optimum, an upper limit for the gamma of (29).
    available_methods : the names accepted by ``method=``.

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(0), makeweight(0.01, 100.0, 4.0))
    >>> result = design(problem, Structure(2, 2, 0), method="binomial")
    >>> result.gamma > 0 and result.q_filter.den[0][0].size == 3
    True
    """
    method = canonical_method(method)
    designer = _designer(problem)
    if designer is None and not isinstance(problem, InnerLoopProblem):
        raise InvalidArgumentError(
            f"problem must be an InnerLoopProblem, got {type(problem).__name__} (or a "
            "ClosedLoopProblem for the closed-loop problem (20), or a "
            "qconvex.sampled.SampledProblem for a discrete Q(z))"
        )
    if not isinstance(structure, Structure):
        raise InvalidArgumentError(
            f"structure must be a Structure, got {type(structure).__name__}: give "
            "qconvex.Structure(order, relative_degree, internal_model_order)")
    if designer is not None:
        return designer(problem, structure, method, **options)
    route = make_route(method, options)
    problem.check_structure(structure)
    outcome, statistics = run_route(route, problem, structure)
    coefficients = outcome.filter
    evaluation = evaluate(problem, coefficients)
    if not evaluation.feasible:
        raise InfeasibleError(
            f"method {method!r} returned a filter that fails verification: {evaluation.message}",
            bracket=GammaBracket(0.0, outcome.upper_bound), status=Status.INFEASIBLE,
            statistics=statistics,
        )
    returned = returned_structure(structure, coefficients)
    return Design(
        method=method, structure=returned, q_filter=coefficients.to_transfer_function(),
        evaluation=evaluation, statistics=statistics,
        bracket=GammaBracket(evaluation.gamma, outcome.upper_bound),
        claimed_gamma=outcome.claimed_gamma, details=outcome.details, problem=problem,
        requested_structure=None if returned == structure else structure,
    )


def returned_structure(structure: Structure, coefficients: Any) -> Structure:
    """The structure a design reports: the requested one with n := the filter's order.

    Only a route that does not honour n (the full-order H-infinity synthesis)
    changes it; k and q are verified exactly by :func:`run_route`.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> str(returned_structure(Structure(5, 2, 1), SimpleNamespace(order=7)))
    'Omega(n=7, k=2, q=1)'
    """
    order = coefficients.order
    if order == structure.order:
        return structure
    return Structure(order, structure.relative_degree, structure.internal_model_order)


def _verify_structure(route: Route, structure: Structure, coefficients) -> None:
    """Raise if a route's filter does not have the exact requested structure."""
    k, q = structure.relative_degree, structure.internal_model_order
    problems = []
    if coefficients.relative_degree != k:
        problems.append(f"relative degree {coefficients.relative_degree} != k = {k}")
    if route.honours_internal_model and coefficients.internal_model_order < q:
        problems.append(f"a_i = b_i holds only for i <= {coefficients.internal_model_order} < q = {q}")
    if route.honours_order and coefficients.order != structure.order:
        problems.append(f"order {coefficients.order} != n = {structure.order}")
    if problems:
        raise InvalidStructureError(
            f"method {route.name!r} returned a filter outside {structure}: " + "; ".join(problems)
        )

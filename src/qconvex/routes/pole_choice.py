"""How the convex routes fix or search the poles of Q: the default pole search.

Starts, each a verified fixed-pole design:

* "hinf start": the poles of the full-order H-infinity Q without artefacts (its r
  slow poles, plus poles moved above the band when n > r; balanced truncation when
  n < r).  When it is within ``tolerance`` of the certified H-infinity bound the
  search stops there (no filter of relative degree k can do better);
* "hinf reduced" (n < r): the n slowest of the r poles, scaled together for the best
  gamma (:func:`qconvex.convex.hinf_poles.drop_fastest`,
  :func:`qconvex.convex.poles.scale_search`), and "hinf reduced + far" (n <= r): the
  n - 1 slowest and one pole far above the band;
* "bandwidth search": each family of ``families`` at its best scanned bandwidth;
* "extra start i: ...": the starts given by ``extra_starts`` (pole sets or filters;
  a lower-order filter is embedded with cancelling pole-zero pairs,
  :mod:`qconvex.convex.starts`), each a certified fixed-pole design that is never
  below the filter it came from.

When a pole search follows, the scans rank their candidates by the gamma on the
base grid and its zoomed windows (screening, no exact evaluation); the
``pole_starts`` best starts (ties in the order above) are then certified on
continuous frequency and refined by the trust-region pole search
(:mod:`qconvex.convex.pole_search`), and so is every given start (so a design with
extra starts refines a superset of the starts of one without them and is never
worse); the best verified result wins; the refinement stops early once a result is within
``update_tolerance`` of the certified H-infinity bound.  Every step is bounded
(``pole_steps`` per start) and the whole design by ``time_limit`` (60 s by
default; then the best verified design so far is returned with status
TIME_LIMIT).  Without a time-out the search is deterministic: the same inputs give
the same filter bit for bit.

Measured (``benchmarks/socp_vs_limit.py``, every built-in case, q = 0, 1, 2,
n = k + q + 1 .. k + q + 4): the default reaches the former default's gamma or
more on 57 of the 60 structures (the others within 0.3 %), e.g. 0.973 instead of
0.830 of the H-infinity limit on the two-inertia joint at (n, k, q) = (5, 2, 1);
design times 0.1-14 s against 0.1-59 s.  Several starts are needed because the
pole landscape has several local optima (``benchmarks/pole_landscape.py``).

The H-infinity poles come from :func:`qconvex.convex.hinf_poles.hinf_poles`, which is
handed the full-order synthesis of :class:`qconvex.routes.hinf.HinfRoute` (the
algorithm layer does not import the routes).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1 (the full-order H-infinity Q) and problem (29).
.. [2] A. Karimi and G. Galdos, "Fixed-order H-infinity controller design for
   nonparametric models by convex optimization", Automatica 46 (2010) 1388-1394.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..convex.certificate import FixedPoleResult, FixedPoleSettings, design_fixed_poles
from ..convex.hinf_poles import HinfPoles, drop_fastest, hinf_poles
from ..convex.parametrization import ScaledFilter
from ..convex.pole_search import search_poles
from ..convex.starts import given_start
from ..convex.poles import (
    bandwidth_search,
    denominator_from_coefficients,
    denominator_from_poles,
    scale_search,
    update_poles,
)
from ..domains import domain_of
from ..errors import InfeasibleError, QconvexError, SolverError, TimeLimitError
from ..evaluation import candidate_gamma
from ..families import family_denominator
from ..limits import Deadline
from ..problem import InnerLoopProblem, StackedProblem
from ..results import GammaBracket, Status
from ..structure import Structure
from .convex_common import DEFAULT_POLE_UPDATES, HINF_POLES, ConvexRouteOptions
from .hinf import HinfRoute

__all__ = ["PoleChoice", "choose_poles", "SCAN_TOLERANCE", "REDUCED_SCALE_RANGE"]


#: Relative tolerance of gamma during the bandwidth scan (the winner is re-solved
#: at the full tolerance).
SCAN_TOLERANCE = 1e-2


#: A verified gamma this much above the certified H-infinity bound contradicts it (the
#: bisection of the Riccati boundary stops at a relative width of 1e-7): the bound is
#: then numerical noise and is dropped, neither stopping the search nor reported.
#: Measured on a random sampled problem with |W_TD| rising from 0.01 to 1e8: a bound
#: of 1.5e-6 against verified designs of 7e-4.
LIMIT_CONTRADICTION = 1e-6


#: Scan range of the common scale of the reduced H-infinity poles (n < r): dropping
#: the fastest poles needs the rest slower (measured best factors 0.24-1.0 on the
#: built-in cases).
REDUCED_SCALE_RANGE = (0.1, 1.5)


@dataclass(frozen=True)
class PoleChoice:
    """The denominator chosen for a convex design, with how it was found.

    Attributes
    ----------
    result : FixedPoleResult
        The certified SOCP design at the chosen poles.
    source : str
        See :attr:`SocpDetails.pole_source`.
    family, bandwidth : str or None, float or None
        Family and bandwidth of the starting poles.
    gamma_path : tuple of float
        Verified gamma after the search and each pole update.
    n_updates, n_solves : int
        Accepted pole updates; cone solves spent in total.
    scan_bandwidths, scan_gammas : tuple of float
        Bandwidth scan of the winning family.
    status : Status
        The worst stopping status met on the way (CONVERGED if none).
    message : str
        Details.
    hinf_start_gamma : float or None
        See :attr:`SocpDetails.hinf_start_gamma`.
    hinf_note : str
        See :attr:`SocpDetails.hinf_note`.
    limit_upper : float or None
        The certified H-infinity upper bound for relative degree k (an upper bound
        on the gamma of every filter of the structure), when the H-infinity poles
        were computed.
    pole_search : str
        See :attr:`SocpDetails.pole_search`.
    start_sources, start_gammas : tuple
        See :attr:`SocpDetails.start_sources`.
    """

    result: FixedPoleResult
    source: str
    family: str | None
    bandwidth: float | None
    gamma_path: tuple[float, ...]
    n_updates: int
    n_solves: int
    scan_bandwidths: tuple[float, ...]
    scan_gammas: tuple[float, ...]
    status: Status
    message: str
    hinf_start_gamma: float | None = None
    hinf_note: str = ""
    limit_upper: float | None = None
    pole_search: str = ""
    start_sources: tuple[str, ...] = field(default=())
    start_gammas: tuple[float, ...] = field(default=())

    @property
    def fixed(self) -> bool:
        """Whether the poles were given (not searched) and kept (no pole update)."""
        return self.source in ("poles", "denominator", "family", "hinf") and not self.n_updates

    def upper_bound(self, fixed_pole_upper: float | None) -> float | None:
        """An upper bound on the gamma the route can reach, or None.

        ``fixed_pole_upper`` (the bound of the final fixed-pole solve) counts only for
        fixed poles; the certified H-infinity bound (``limit_upper``) bounds every
        filter of relative degree >= k, searched or not.
        """
        bounds = [b for b in ((fixed_pole_upper if self.fixed else None), self.limit_upper)
                  if b is not None]
        return min(bounds) if bounds else None


def choose_poles(options: ConvexRouteOptions, problem: StackedProblem, structure: Structure,
                 deadline: Deadline) -> PoleChoice:
    """Fix or search the denominator and return the certified SOCP design at it.

    Raises
    ------
    InfeasibleError
        If no searched or given pole set admits ||W_TD Q|| < 1.
    SolverError, TimeLimitError
        If the searches produced no verified filter (with the bracket and status).
    InvalidStructureError, InvalidWeightError
        With ``poles="hinf"``, when the H-infinity route cannot take the problem.
    """
    settings = options.fixed_pole_settings()
    family, bandwidth = None, None
    scan_b: tuple[float, ...] = ()
    scan_g: tuple[float, ...] = ()
    solves = 0
    hinf_gamma: float | None = None
    hinf_note, limit_upper = "", None
    if options.denominator is not None or (options.poles is not None
                                           and not isinstance(options.poles, str)):
        if options.denominator is not None:
            den, source = denominator_from_coefficients(options.denominator, structure), "denominator"
        else:
            den, source = denominator_from_poles(options.poles, structure), "poles"
        start = ScaledFilter.from_denominator(den, structure)
        result = design_fixed_poles(problem, start, settings, deadline)
        solves += result.n_solves
    elif options.poles == HINF_POLES:
        source = "hinf"
        start_poles = hinf_poles(problem, structure, deadline, synthesise=HinfRoute().solve)
        hinf_note, limit_upper = _describe(start_poles), start_poles.upper
        start = ScaledFilter.from_denominator(denominator_from_poles(start_poles.poles, structure),
                                              structure)
        result = design_fixed_poles(problem, start, settings, deadline)
        solves += result.n_solves
        hinf_gamma = result.verified_gamma
        if result.status is Status.INFEASIBLE:
            raise InfeasibleError(
                f"the H-infinity poles ({hinf_note}) admit no filter of {structure} with "
                f"||W_TD Q||_inf < 1 on the grid; use poles=None (the default search falls "
                "back to the families there)",
                bracket=GammaBracket(0.0, limit_upper), status=Status.INFEASIBLE,
            )
    elif isinstance(options.poles, str) and options.bandwidth is not None:
        family, bandwidth, source = options.poles, options.bandwidth, "family"
        start = ScaledFilter.from_denominator(
            family_denominator(family, structure.order, bandwidth), structure)
        result = design_fixed_poles(problem, start, settings, deadline)
        solves += result.n_solves
    else:
        return _searched_poles(options, problem, structure, deadline, settings)
    _raise_without_filter(result, structure, problem)
    start = _Start(result, source, family, bandwidth, scan_b, scan_g)
    return _refine([start], options, problem, deadline, settings, solves, hinf_gamma, hinf_note,
                   limit_upper, options.number_of_updates())


@dataclass(frozen=True)
class _Start:
    """A starting design of the pole search and where it came from."""

    result: FixedPoleResult
    source: str
    family: str | None = None
    bandwidth: float | None = None
    scan_bandwidths: tuple[float, ...] = ()
    scan_gammas: tuple[float, ...] = ()
    loose: bool = False

    @property
    def label(self) -> str:
        """The source with the family, e.g. "bandwidth search: binomial"."""
        return self.source if self.family is None else f"{self.source}: {self.family}"


def _searched_poles(options: ConvexRouteOptions, problem: StackedProblem, structure: Structure,
                    deadline: Deadline, settings: FixedPoleSettings) -> PoleChoice:
    """The default search: H-infinity and family starts, the best refined (module notes)."""
    solves = 0
    hinf_gamma: float | None = None
    hinf_note, limit_upper = "", None
    start_poles: HinfPoles | None = None
    starts: list[_Start] = []
    # with a pole search to follow, the starts need only the scan's accuracy
    searching = options.number_of_updates() != 0
    given, solves = _extra_starts(options, problem, structure, deadline, settings)
    # the synthesis takes the constant part c = W_T T0 of the closed-loop rows of
    # (20) as one more block of its generalised plant, so its poles and its bound
    # belong to the direct (20) problem as well as to (29)
    if options.poles is None and options.hinf_start:
        candidate, hinf_gamma, hinf_note, limit_upper, start_poles = _hinf_candidate(
            problem, structure, settings, deadline)
        if candidate is not None:
            solves += candidate.n_solves
            starts.append(_Start(candidate, "hinf start"))
        full, spent = _full_order_start(problem, structure, start_poles, deadline, settings)
        solves += spent
        if full is not None:
            starts.append(full)
            hinf_note += f"; full-order filter embedded: {full.result.verified_gamma:.6g}"
        if starts:
            best = max(start.result.verified_gamma for start in starts)
            limit_upper, dropped = _checked_limit(limit_upper, [best])
            hinf_note += dropped
            if limit_upper is not None and best >= (1.0 - options.tolerance) * limit_upper:
                hinf_note += (f"; within tolerance={options.tolerance:g} of the certified bound "
                              f"{limit_upper:.6g}: bandwidth search skipped")
                starts += given
                starts.sort(key=lambda start: -start.result.verified_gamma)
                return _refine(starts, options, problem, deadline, settings, solves, hinf_gamma,
                               hinf_note, limit_upper, options.number_of_updates(), given)
        for far in (False, True):
            if start_poles is None or start_poles.slow_order < structure.order + (not far):
                continue
            reduced, spent = _reduced_start(options, problem, structure, deadline, start_poles,
                                            far, refine=not searching)
            solves += spent
            if reduced is not None:
                starts.append(reduced)
                hinf_note += f"; {reduced.source} start: {reduced.result.verified_gamma:.6g}"
    family_starts, spent = _family_starts(options, problem, structure, deadline,
                                          refine=not searching)
    solves += spent
    starts += family_starts
    if not starts and not given:
        families = (options.poles,) if isinstance(options.poles, str) else options.families
        if deadline.expired():
            raise TimeLimitError(
                f"the time limit of {deadline.time_limit} s was reached during the bandwidth "
                f"search of the families {families} before a verified filter of {structure}; "
                "raise time_limit",
                bracket=GammaBracket(0.0, None), status=Status.TIME_LIMIT,
            )
        raise InfeasibleError(
            f"no bandwidth of the families {families} gives a filter of {structure} with "
            f"||{problem.ROW_LABELS[1]}||_inf < 1 on the grid; give poles explicitly or "
            f"relax {problem.WEIGHT_LABELS[1]}",
            bracket=GammaBracket(0.0, 0.0), status=Status.INFEASIBLE,
        )
    # best gamma first; the sort is stable, so ties keep the order above.  The given
    # starts are refined besides the best pole_starts of the search's own, so a
    # design with extra starts refines a superset of the starts of one without them
    starts.sort(key=lambda start: -start.result.verified_gamma)
    chosen, spent = _certify_starts(starts, options.pole_starts, options, problem, deadline)
    solves += spent
    chosen += given
    if not chosen:
        raise (TimeLimitError if deadline.expired() else SolverError)(
            f"no start of the pole search for {structure} could be certified on continuous "
            f"frequency ({len(starts)} screened); raise time_limit or give poles",
            bracket=GammaBracket(0.0, limit_upper),
            status=Status.TIME_LIMIT if deadline.expired() else Status.STALLED)
    chosen.sort(key=lambda start: -start.result.verified_gamma)
    return _refine(chosen, options, problem, deadline, settings, solves,
                   hinf_gamma, hinf_note, limit_upper, options.number_of_updates(), given)


def _extra_starts(options: ConvexRouteOptions, problem: StackedProblem, structure: Structure,
                  deadline: Deadline, settings: FixedPoleSettings) -> tuple[list[_Start], int]:
    """The certified starts of ``options.extra_starts`` (see :mod:`qconvex.convex.starts`).

    Each start is the certified fixed-pole design at its poles; a given filter (a
    lower order embedded) replaces it when its own verified gamma is higher, so the
    start is never below the filter it came from.  Returns (the starts that have a
    verified filter, cone solves spent).
    """
    return _given_starts(options.extra_starts, problem, structure, deadline, settings)


def _given_starts(entries, problem: StackedProblem, structure: Structure, deadline: Deadline,
                  settings: FixedPoleSettings, label: str | None = None
                  ) -> tuple[list[_Start], int]:
    """The certified starts of pole sets or filters (see :func:`_extra_starts`)."""
    starts, solves = [], 0
    for index, entry in enumerate(entries, start=1):
        if deadline.expired():
            break
        given = given_start(entry, structure, index, domain_of(problem))
        denominator = denominator_from_poles(given.poles, structure)
        result = design_fixed_poles(problem, ScaledFilter.from_denominator(denominator, structure),
                                    settings, deadline)
        solves += result.n_solves
        if given.filter is not None:
            warm = _warm_result(problem, given.filter, structure, result)
            if warm is not None and warm.verified_gamma > result.verified_gamma:
                result = warm
        if result.coefficients is not None and result.verified_gamma > 0.0:
            starts.append(_Start(result, given.label if label is None else label))
    return starts, solves


def _warm_result(problem: StackedProblem, q_filter, structure: Structure,
                 at_poles: FixedPoleResult) -> FixedPoleResult | None:
    """The given filter as a :class:`FixedPoleResult` (its exact coefficients, verified).

    The grid of ``at_poles`` (the design at the same poles) is kept for the pole
    search, which starts from the scaled form of the filter.  The coefficients
    returned are the given ones bit for bit or their rounding through the scaled
    form, whichever the evaluator certifies higher (the same transfer function: the
    two figures differ by the evaluator's tolerance, measured up to 2e-12 relative),
    verified as they will be returned.
    """
    q = structure.internal_model_order
    m = structure.order - structure.relative_degree
    try:
        scaled = ScaledFilter.from_denominator(q_filter.denominator, structure,
                                               q_filter.numerator[q + 1:m + 1])
        candidates = [q_filter, scaled.coefficients()]
    except QconvexError:
        return None
    gammas = [candidate_gamma(problem, candidate) for candidate in candidates]
    best = int(np.argmax(gammas))
    coefficients, gamma = candidates[best], gammas[best]
    if not gamma > 0.0:
        return None
    return dataclasses.replace(
        at_poles, filter=scaled, coefficients=coefficients, verified_gamma=gamma,
        gridded_gamma=max(gamma, at_poles.gridded_gamma), upper=None, status=Status.CONVERGED,
        message="the given filter (a lower order embedded): its own verified gamma",
        certified=not problem.is_frequency_data)


def _certify_starts(starts: list[_Start], count: int, options: ConvexRouteOptions,
                    problem: StackedProblem, deadline: Deadline) -> tuple[list[_Start], int]:
    """The screened starts (scan designs checked on the base grid only) certified.

    The scans rank their bandwidths by the gamma on the base grid and its fine
    windows (:attr:`FixedPoleSettings.screen`): one exact evaluation per scan point
    cost more than its cone solves (measured on the two-inertia joint, Omega(5, 2, 1):
    36 evaluations, 1.2 of 2.7 s).  Only the starts the pole search refines are
    certified here, on the grid their screening found.  Returns (the starts with
    certified designs, cone solves spent); a start whose certification finds no
    filter is dropped unless it is the only one.
    """
    certified, solves = [], 0
    settings = options.fixed_pole_settings(tolerance=max(options.tolerance, SCAN_TOLERANCE))
    for start in starts:
        if len(certified) >= count:
            break
        if start.result.certified or problem.is_frequency_data:
            certified.append(start)
            continue
        result = design_fixed_poles(problem, start.result.filter, settings, deadline,
                                    active=start.result.active_grid)
        solves += result.n_solves
        if result.coefficients is not None and result.verified_gamma > 0.0:
            certified.append(dataclasses.replace(start, result=result))
        elif start.result.coefficients is not None and deadline.expired():
            # no time to refine the grid: the screened filter itself, evaluated exactly
            gamma = candidate_gamma(problem, start.result.coefficients)
            if gamma > 0.0:
                certified.append(dataclasses.replace(start, result=dataclasses.replace(
                    start.result, verified_gamma=gamma, certified=True,
                    message="screened filter, evaluated after the time limit")))
    return certified, solves


def _refine(starts: list[_Start], options: ConvexRouteOptions, problem: StackedProblem,
            deadline: Deadline, settings: FixedPoleSettings, solves: int,
            hinf_gamma: float | None, hinf_note: str, limit_upper: float | None,
            updates: int | None, given: list[_Start] | None = None) -> PoleChoice:
    """Run the pole search from each start (best first) and keep the best verified design.

    ``given``: the certified extra starts; one that was not refined still wins when
    its verified gamma beats every refined result (so a given filter is never lost).
    """
    winner, path, n_updates = starts[0], (starts[0].result.verified_gamma,), 0
    result = winner.result
    status, message = result.status, result.message
    limit_upper, dropped = _checked_limit(limit_upper, [s.result.verified_gamma for s in starts])
    hinf_note += dropped
    method = options.pole_search if updates != 0 else ""
    reached: list[tuple[str, float]] = []
    if updates != 0 and limit_upper is not None \
            and result.verified_gamma >= (1.0 - options.update_tolerance) * limit_upper:
        method = ""
        message = (f"pole search skipped: within update_tolerance={options.update_tolerance:g} "
                   f"of the certified H-infinity bound {limit_upper:.6g}")
    for start in starts if method else ():
        if deadline.expired():
            status, message = Status.TIME_LIMIT, (
                f"time limit of {deadline.time_limit} s reached before every start was refined; "
                f"the verified design of the best start so far ({winner.label}) is returned")
            break
        try:
            if method == "trust-region":
                record = search_poles(problem, start.result, settings, deadline,
                                      options.pole_search_settings())
                found, found_path, found_updates = (record.result, record.gamma_path,
                                                    record.n_accepted)
            else:
                bound = DEFAULT_POLE_UPDATES if updates is None else updates
                record = update_poles(problem, start.result, settings, deadline, bound,
                                      options.trust_radius, options.update_tolerance)
                found, found_path, found_updates = (record.result, record.gamma_path,
                                                    record.n_updates)
        except (QconvexError, ArithmeticError, np.linalg.LinAlgError) as error:
            # a numerical failure inside one search costs that start only: the default
            # must return a verified filter whenever a start has one
            reached.append((start.label, start.result.verified_gamma))
            message += f"; {start.label}: pole search failed ({type(error).__name__}: {error})"
            continue
        solves += record.n_solves
        reached.append((start.label, found.verified_gamma))
        limit_upper, dropped = _checked_limit(limit_upper, [found.verified_gamma])
        hinf_note += dropped
        if reached[-1][1] > result.verified_gamma or start is winner:
            winner, result, path, n_updates = start, found, found_path, found_updates
            if record.status is Status.TIME_LIMIT:
                status, message = Status.TIME_LIMIT, f"{method} pole search: {record.message}"
            elif found.status not in (Status.CONVERGED, Status.ITERATION_LIMIT):
                status, message = found.status, found.message
            else:
                status, message = Status.CONVERGED, f"{method} pole search: {record.message}"
        if limit_upper is not None \
                and result.verified_gamma >= (1.0 - options.update_tolerance) * limit_upper:
            message += (f"; within update_tolerance={options.update_tolerance:g} of the "
                        f"certified H-infinity bound {limit_upper:.6g}: remaining starts skipped")
            break
    if result is winner.result and winner.loose and not deadline.expired():
        # the start came from a scan at SCAN_TOLERANCE: solve its poles to full accuracy
        final = design_fixed_poles(problem, result.filter, settings, deadline,
                                   active=result.active_grid)
        solves += final.n_solves
        if final.coefficients is not None and final.verified_gamma >= result.verified_gamma:
            # no pole step was accepted from this start, so its path is the start alone
            result, path = final, (final.verified_gamma,)
            if not method:
                status, message = final.status, final.message
    for start in given or ():
        if start.result.verified_gamma > result.verified_gamma and not start.loose:
            winner, result, path, n_updates = start, start.result, (start.result.verified_gamma,), 0
            reached.append((start.label, start.result.verified_gamma))
            status, message = Status.CONVERGED, (
                f"{start.label} (not refined) kept: its verified gamma beats the refined starts")
    if status is Status.CONVERGED and deadline.expired():
        # a search step (bandwidth scan, pole search) was cut short or skipped
        status, message = Status.TIME_LIMIT, (f"time limit of {deadline.time_limit} s reached"
                                              + (f"; {message}" if message else ""))
    reached.sort(key=lambda item: -item[1])
    return PoleChoice(result=result, source=winner.source, family=winner.family,
                      bandwidth=winner.bandwidth, gamma_path=path, n_updates=n_updates,
                      n_solves=solves, scan_bandwidths=winner.scan_bandwidths,
                      scan_gammas=winner.scan_gammas, status=status, message=message,
                      hinf_start_gamma=hinf_gamma, hinf_note=hinf_note, limit_upper=limit_upper,
                      pole_search=method, start_sources=tuple(label for label, _ in reached),
                      start_gammas=tuple(gamma for _, gamma in reached))


def _checked_limit(limit_upper: float | None, gammas: list[float]) -> tuple[float | None, str]:
    """The certified H-infinity bound, or None when a verified gamma contradicts it.

    Returns (the bound or None, a note for ``hinf_note`` when it is dropped).
    """
    top = max(gammas, default=0.0)
    if limit_upper is None or top <= limit_upper * (1.0 + LIMIT_CONTRADICTION):
        return limit_upper, ""
    return None, (f"; the certified H-infinity bound {limit_upper:.6g} is contradicted by a "
                  f"verified gamma {top:.6g} (its Riccati verdicts are numerical noise): dropped")


def _describe(start: HinfPoles) -> str:
    """One line on how the H-infinity poles were obtained."""
    artefacts = ", ".join(f"{abs(p):.3g}" for p in start.artefacts) or "none"
    return (f"{start.reduction} of the full-order H-infinity Q (order "
            f"{len(start.full_order_poles)}, limit {start.limit_gamma:.6g}); artefact poles "
            f"above {start.threshold:.3g} rad/s: {artefacts}")


def _hinf_candidate(problem: InnerLoopProblem, structure: Structure, settings: FixedPoleSettings,
                    deadline: Deadline) -> tuple[FixedPoleResult | None, float | None, str,
                                                 float | None, HinfPoles | None]:
    """The certified design at the H-infinity poles, or None (never raises a QconvexError).

    Returns (result or None, its verified gamma or None, note, certified H-infinity
    bound, the H-infinity poles or None).
    """
    try:
        start_poles = hinf_poles(problem, structure, deadline, synthesise=HinfRoute().solve)
    except QconvexError as error:
        return (None, None, f"H-infinity poles unavailable ({type(error).__name__}: {error})",
                None, None)
    note = _describe(start_poles)
    start = ScaledFilter.from_denominator(denominator_from_poles(start_poles.poles, structure),
                                          structure)
    result = design_fixed_poles(problem, start, settings, deadline)
    if result.coefficients is None or not result.verified_gamma > 0.0:
        return None, 0.0, note + "; no verified filter at these poles", start_poles.upper, \
            start_poles
    return result, result.verified_gamma, note, start_poles.upper, start_poles


def _full_order_start(problem: StackedProblem, structure: Structure, start_poles: HinfPoles | None,
                      deadline: Deadline, settings: FixedPoleSettings) -> tuple[_Start | None, int]:
    """The full-order H-infinity filter itself as a start, for n at or above its order.

    Embedded with cancelling pole-zero pairs (:mod:`qconvex.convex.starts`), it
    keeps its verified gamma, the limit for k: at n >= its order the design is never
    below it.  The fixed-pole program at its poles alone may lose it when they
    spread over many decades (measured on (20) for the joint, poles from 7e-3 to
    1e7 rad/s: 6.3 against 4176).  Returns (the start or None, cone solves spent).
    """
    if start_poles is None or start_poles.full_filter is None \
            or start_poles.full_filter.order > structure.order:
        return None, 0
    try:
        starts, solves = _given_starts([start_poles.full_filter], problem, structure, deadline,
                                       settings, label="hinf full order")
    except QconvexError:
        return None, 0
    return (starts[0] if starts else None), solves


def _reduced_start(options: ConvexRouteOptions, problem: StackedProblem, structure: Structure,
                   deadline: Deadline, start_poles: HinfPoles, far: bool,
                   refine: bool) -> tuple[_Start | None, int]:
    """The slowest H-infinity poles, scaled together for the best gamma (scan accuracy).

    ``far`` False (needs n < r): the n slowest poles ("hinf reduced").  ``far`` True
    (needs n <= r): the n - 1 slowest and one real pole at the artefact threshold,
    far above the band ("hinf reduced + far"): in-band the filter then rolls off like
    relative degree k - 1, which weights with a proper W_TD allow (measured: the best
    optimum found on hdd_nss_v1 at (5, 2, 1), 0.950 of the limit against 0.851).
    See :func:`qconvex.convex.hinf_poles.drop_fastest`.  Returns (the start or None,
    cone solves spent).
    """
    n = structure.order
    if far:
        shape = np.concatenate([drop_fastest(start_poles.slow_poles, n - 1),
                                [-start_poles.threshold]]) if n > 1 else \
            np.array([-start_poles.threshold], dtype=complex)
    else:
        shape = drop_fastest(start_poles.slow_poles, n)
    loose = dataclasses.replace(
        options.fixed_pole_settings(tolerance=max(options.tolerance, SCAN_TOLERANCE)),
        screen=not refine)
    search = scale_search(problem, structure, shape, loose, deadline, options.scan_points,
                          REDUCED_SCALE_RANGE, SCAN_TOLERANCE, refine=refine)
    if search.result is None or search.result.coefficients is None:
        return None, search.n_solves
    source = "hinf reduced + far" if far else "hinf reduced"
    return _Start(search.result, source, None, search.bandwidth, search.bandwidths,
                  search.gammas, loose=True), search.n_solves


def _family_starts(options: ConvexRouteOptions, problem: StackedProblem, structure: Structure,
                   deadline: Deadline, refine: bool) -> tuple[list[_Start], int]:
    """Bandwidth search over the families: each family's best design (scan accuracy).

    ``refine``: Brent-refine each scan (when no pole search follows).  Returns (the
    starts of the families that admit a filter, cone solves spent).
    """
    families = (options.poles,) if isinstance(options.poles, str) else options.families
    loose = dataclasses.replace(
        options.fixed_pole_settings(tolerance=max(options.tolerance, SCAN_TOLERANCE)),
        screen=not refine)
    starts = []
    solves = 0
    for name in families:
        search = bandwidth_search(problem, structure, name, loose, deadline,
                                  options.scan_points, options.scan_decades, SCAN_TOLERANCE,
                                  refine=refine)
        solves += search.n_solves
        if search.result is not None and search.result.coefficients is not None:
            starts.append(_Start(search.result, "bandwidth search", search.family,
                                 search.bandwidth, search.bandwidths, search.gammas, loose=True))
    return starts, solves


def _raise_without_filter(result: FixedPoleResult, structure: Structure,
                          problem: StackedProblem) -> None:
    """Raise the typed error of a fixed-pole design that found no feasible filter."""
    if result.coefficients is not None and result.verified_gamma > 0.0:
        return
    bracket = GammaBracket(0.0, result.upper)
    if result.status is Status.INFEASIBLE:
        raise InfeasibleError(
            f"for the given poles no filter of {structure} has ||{problem.ROW_LABELS[1]}||_inf < 1 "
            f"{'' if structure.free_coefficients == 0 else 'on the grid '}({result.message}); move the poles (e.g. a lower bandwidth) or relax "
            f"{problem.WEIGHT_LABELS[1]}",
            bracket=bracket, status=Status.INFEASIBLE,
        )
    if result.status is Status.TIME_LIMIT:
        raise TimeLimitError(
            f"the fixed-pole search ran out of time before a verified filter: {result.message}",
            bracket=bracket, status=result.status,
        )
    raise SolverError(
        f"the fixed-pole search produced no verified filter ({result.status.value}: "
        f"{result.message}; solve statuses {result.outcomes[-3:]}); try more "
        "solver_max_iterations, a larger time limit, or other poles",
        bracket=bracket, status=result.status,
    )

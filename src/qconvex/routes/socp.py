"""The fixed-pole convex route of (29): gridded SOCP, gamma search, certificate, pole choice.

``design(problem, structure, method="socp", poles=..., **options)``:

1. the denominator N is fixed (given poles, a given polynomial, a named family at
   a bandwidth, or ``poles="hinf"``: the poles of the full-order H-infinity Q
   without its artefacts, reduced to order n, :mod:`qconvex.convex.hinf_poles`) or
   chosen (the H-infinity poles and a bandwidth search over families, the better of
   the two, then convex-concave pole updates, :mod:`qconvex.convex.poles`);
2. the free numerator coefficients b_{q+1}..b_m are found by the gamma search of
   :mod:`qconvex.convex.gamma_search` on the cone program of
   :mod:`qconvex.convex.socp` (one second-order cone per grid frequency for the
   stacked norm of (29), or separate cones), in the well-conditioned coordinates of
   :mod:`qconvex.convex.parametrization`;
3. the grid is refined until the continuous-frequency gamma (the exact evaluator)
   is within ``certificate_tolerance`` of the gridded one
   (:mod:`qconvex.convex.certificate`);
4. the filter is assembled with :func:`qconvex.make_q_filter` (a_i = b_i bit for
   bit) and :func:`qconvex.design` verifies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import InfeasibleError, QconvexError, SolverError, TimeLimitError
from ..families import FAMILIES, family_denominator
from ..limits import Deadline
from ..problem import InnerLoopProblem, StackedProblem
from ..results import GammaBracket, RouteDetails, Status
from ..structure import Structure
from ..convex.certificate import FixedPoleResult, FixedPoleSettings, design_fixed_poles
from ..convex.frequency_data import FORMULATIONS
from ..convex.hinf_poles import HinfPoles, hinf_poles
from ..convex.gamma_search import GammaSearchSettings
from ..convex.parametrization import ScaledFilter
from ..convex.poles import (
    bandwidth_search,
    denominator_from_coefficients,
    denominator_from_poles,
    update_poles,
)
from ..convex.socp import SolverSettings
from .base import Route, RouteOutcome

__all__ = ["SocpRoute", "SocpDetails", "PoleChoice", "choose_poles", "ConvexRouteOptions",
           "HINF_POLES"]

#: The pole source "the poles of the H-infinity design reduced to order n".
HINF_POLES = "hinf"
#: Families whose bandwidth is searched when no poles are given.
DEFAULT_FAMILIES = ("binomial", "butterworth")
#: Pole updates made by default when no poles are given (0 when poles are given).
DEFAULT_POLE_UPDATES = 10
#: Relative tolerance of gamma during the bandwidth scan (the winner is re-solved
#: at the full tolerance).
SCAN_TOLERANCE = 1e-2


@dataclass(frozen=True)
class SocpDetails(RouteDetails):
    """Record of a fixed-pole convex design.

    Attributes
    ----------
    formulation : str
        "stacked" (one cone per frequency) or "separate" (|W_TD Q| and
        gamma |W_C (1 - Q)| bounded separately); "lmi" for the grid-free route.
    pole_source : str
        "poles", "denominator", "family" (given bandwidth), "bandwidth search",
        "hinf" (``poles="hinf"``) or "hinf start" (the default search chose the
        H-infinity poles over the families).
    family : str or None
        The family of the starting poles.
    bandwidth : float or None
        Its bandwidth (rad/s).
    poles : tuple of complex
        The final poles of Q (rad/s).
    gridded_gamma : float
        The solver's gamma on the final grid (for the LMI: its own bisection figure).
    grid_size : int
        Frequencies in the final solving grid (0 for the LMI).
    base_grid_size : int
        Size of the base grid checked with numpy.
    n_refinements : int
        Certificate rounds of the final design.
    certified : bool
        True when verified on continuous frequency (False for frequency data).
    upper_bound : float or None
        Certified upper bound on the optimum for the final poles.
    gamma_path : tuple of float
        Verified gamma after the bandwidth search and after each pole update.
    n_pole_updates : int
        Accepted pole updates.
    scan_bandwidths, scan_gammas : tuple of float
        The bandwidth scan of the winning family (verified gamma; 0 = infeasible).
    note : str
        Remarks (frequency data, stopping reasons).
    hinf_start_gamma : float or None
        Verified gamma of the fixed-pole design at the H-infinity poles (0 when they
        make the robustness bound infeasible; None when not tried or the H-infinity
        route failed, see ``hinf_note``).
    hinf_note : str
        How the H-infinity poles were obtained (reduction, artefacts), or why not.
    """

    formulation: str
    pole_source: str
    family: str | None
    bandwidth: float | None
    poles: tuple[complex, ...]
    gridded_gamma: float
    grid_size: int
    base_grid_size: int
    n_refinements: int
    certified: bool
    upper_bound: float | None
    gamma_path: tuple[float, ...] = field(default=())
    n_pole_updates: int = 0
    scan_bandwidths: tuple[float, ...] = field(default=())
    scan_gammas: tuple[float, ...] = field(default=())
    note: str = ""
    hinf_start_gamma: float | None = None
    hinf_note: str = ""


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


@dataclass(frozen=True)
class ConvexRouteOptions(Route):
    """Options shared by the convex routes (``method="socp"`` and ``method="lmi"``).

    Parameters
    ----------
    poles : None, str or sequence of complex, optional
        None: search (the H-infinity poles if ``hinf_start``, and a bandwidth search
        over ``families``; the better start gets the pole updates); a family name
        ("binomial", "butterworth", "bessel") at ``bandwidth`` (searched if None);
        "hinf": the poles of the full-order H-infinity Q without its artefacts,
        reduced to order n (:mod:`qconvex.convex.hinf_poles`); or the n poles of Q
        (rad/s, stable, conjugate pairs).
    denominator : sequence of float, optional
        N as ascending coefficients a_0..a_n (stable); overrides ``poles``.
    bandwidth : float, optional
        Bandwidth (rad/s) of a family given by ``poles``.
    families : tuple of str, optional
        Families searched when ``poles`` is None.
    hinf_start : bool, optional
        With ``poles=None``, also try the H-infinity poles as a start (default
        True).  When their design is within ``tolerance`` of the certified
        H-infinity bound, no family can do better and the bandwidth search is
        skipped; when the H-infinity route fails, the families alone are used.
        Not used for the closed-loop rows of (20) (their constant part W_T T0 is
        outside the H-infinity synthesis of (29)).
    pole_updates : int, optional
        Bound on the convex-concave pole updates (default: see Notes).
    trust_radius : float, optional
        r in (0, 1) of the pole-update trust region |N / N_k - 1| <= r.
    update_tolerance : float, optional
        Relative gain below which the pole updates stop.
    formulation : {"stacked", "separate"}, optional
        Cone form of (29) on the grid (SOCP and pole search).
    grid : sequence of float, optional
        Base grid (rad/s); default ``grid_points`` log-spaced points.
    grid_points : int, optional
        Size of the default base grid.
    grid_decades : float, optional
        Margin of the default grid beyond the weights' corners.
    initial_points : int, optional
        Size of the first (coarse) solving grid.
    tolerance : float, optional
        Relative tolerance of the gamma search.
    certificate_tolerance : float, optional
        Allowed relative gap between verified and gridded gamma (default: tolerance).
    max_solves : int, optional
        Cone solves per gamma search.
    max_refinements : int, optional
        Certificate rounds per fixed-pole design.
    solver_max_iterations : int, optional
        Clarabel iteration cap per solve.
    solver_time_limit : float, optional
        Clarabel time cap per solve (s).
    scan_points : int, optional
        Bandwidth scan points.
    scan_decades : float, optional
        Scan band: characteristic frequencies widened by this on each side.
    time_limit : float or None, optional
        Seconds for the whole design.

    Notes
    -----
    Pole updates default to ``DEFAULT_POLE_UPDATES`` when ``poles`` is None and to 0
    otherwise, so that given poles stay fixed unless updates are asked for.
    """

    poles: object = None
    denominator: tuple[float, ...] | None = None
    bandwidth: float | None = None
    families: tuple[str, ...] = DEFAULT_FAMILIES
    hinf_start: bool = True
    pole_updates: int | None = None
    trust_radius: float = 0.9
    update_tolerance: float = 1e-3
    formulation: str = "stacked"
    grid: tuple[float, ...] | None = None
    grid_points: int = 1000
    grid_decades: float = 3.0
    initial_points: int = 40
    tolerance: float = 1e-3
    certificate_tolerance: float | None = None
    max_solves: int = 40
    max_refinements: int = 30
    solver_max_iterations: int = 100
    solver_time_limit: float = 10.0
    scan_points: int = 9
    scan_decades: float = 1.0
    time_limit: float | None = 60.0

    def __post_init__(self) -> None:
        if self.poles is not None and not isinstance(self.poles, str):
            object.__setattr__(self, "poles", tuple(complex(p) for p in np.ravel(self.poles)))
        if isinstance(self.poles, str) and self.poles not in FAMILIES + (HINF_POLES,):
            raise ValueError(f"unknown pole family {self.poles!r}; choose one of {FAMILIES}, "
                             f"{HINF_POLES!r} (the reduced H-infinity poles) or give the poles "
                             "as numbers")
        if self.poles == HINF_POLES and self.bandwidth is not None:
            raise ValueError("bandwidth applies to a pole family, not to poles='hinf'")
        if not isinstance(self.hinf_start, bool):
            raise ValueError(f"hinf_start must be True or False, got {self.hinf_start!r}")
        if self.denominator is not None:
            object.__setattr__(self, "denominator", tuple(float(a) for a in self.denominator))
        if self.grid is not None:
            object.__setattr__(self, "grid", tuple(float(w) for w in self.grid))
        object.__setattr__(self, "families", tuple(self.families))
        for family in self.families:
            if family not in FAMILIES:
                raise ValueError(f"unknown pole family {family!r} in families; choose from {FAMILIES}")
        if not self.families:
            raise ValueError("families must name at least one family")
        if self.bandwidth is not None and not (math.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise ValueError(f"bandwidth must be finite and > 0 rad/s, got {self.bandwidth!r}")
        if self.pole_updates is not None and self.pole_updates < 0:
            raise ValueError(f"pole_updates must be >= 0, got {self.pole_updates!r}")
        if not 0 < self.trust_radius < 1:
            raise ValueError(f"trust_radius must be in (0, 1), got {self.trust_radius!r}")
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")
        if self.grid_points < 2 or self.initial_points < 2:
            raise ValueError("grid_points and initial_points must be >= 2, got "
                             f"{self.grid_points!r} and {self.initial_points!r}")
        if self.scan_points < 3:
            raise ValueError(f"scan_points must be >= 3, got {self.scan_points!r}")
        if self.max_refinements < 1:
            raise ValueError(f"max_refinements must be >= 1, got {self.max_refinements!r}")
        if self.certificate_tolerance is not None and not 0 < self.certificate_tolerance < 1:
            raise ValueError(
                f"certificate_tolerance must be in (0, 1), got {self.certificate_tolerance!r}")
        # remaining checks (tolerance, limits) are made by the settings objects
        self.fixed_pole_settings()

    def fixed_pole_settings(self, tolerance: float | None = None) -> FixedPoleSettings:
        """The settings of the certified fixed-pole design for these options."""
        tol = self.tolerance if tolerance is None else tolerance
        certificate = self.certificate_tolerance if self.certificate_tolerance is not None else tol
        if tolerance is not None:
            certificate = max(certificate, tolerance)
        return FixedPoleSettings(
            formulation=self.formulation, grid_points=self.grid_points,
            grid_decades=self.grid_decades, grid=self.grid, initial_points=self.initial_points,
            certificate_tolerance=certificate, max_refinements=self.max_refinements,
            search=GammaSearchSettings(tolerance=tol, max_solves=self.max_solves),
            solver=SolverSettings(max_iterations=self.solver_max_iterations,
                                  time_limit=self.solver_time_limit),
        )

    def number_of_updates(self) -> int:
        """Pole updates to make (see Notes of the class)."""
        if self.pole_updates is not None:
            return self.pole_updates
        return DEFAULT_POLE_UPDATES if self.poles is None and self.denominator is None else 0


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
        if problem.robustness_offset is not None:
            raise ValueError(
                "poles='hinf' takes the poles of the H-infinity Q of (29); the closed-loop rows "
                "of (20) have a constant part W_T T0 that synthesis does not see.  Give the "
                "poles explicitly (e.g. design(problem, structure, 'hinf').details) or use "
                "poles=None"
            )
        source = "hinf"
        start_poles = hinf_poles(problem, structure, deadline)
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
        candidate = None
        # the H-infinity synthesis solves rows W_A (1 - Q), W_B Q without a constant
        # part: for the closed-loop rows of (20) (c = W_T T0) neither its poles nor its
        # bound belong to the problem, so the families start alone
        if options.poles is None and options.hinf_start and problem.robustness_offset is None:
            candidate, hinf_gamma, hinf_note, limit_upper = _hinf_candidate(
                problem, structure, settings, deadline)
            if candidate is not None:
                solves += candidate.n_solves
        if candidate is not None and limit_upper is not None \
                and candidate.verified_gamma >= (1.0 - options.tolerance) * limit_upper:
            result, source = candidate, "hinf start"
            hinf_note += (f"; within tolerance={options.tolerance:g} of the certified bound "
                          f"{limit_upper:.6g}: bandwidth search skipped")
        else:
            result, source, family, bandwidth, scan_b, scan_g, spent = _family_start(
                options, problem, structure, deadline, candidate)
            solves += spent
    _raise_without_filter(result, structure, problem)
    path: tuple[float, ...] = (result.verified_gamma,)
    updates = options.number_of_updates()
    status, message = result.status, result.message
    n_updates = 0
    if updates and limit_upper is not None \
            and result.verified_gamma >= (1.0 - options.update_tolerance) * limit_upper:
        updates = 0
        message = (f"pole updates skipped: within update_tolerance={options.update_tolerance:g} "
                   f"of the certified H-infinity bound {limit_upper:.6g}")
    if updates and not deadline.expired():
        record = update_poles(problem, result, settings, deadline, updates,
                              options.trust_radius, options.update_tolerance)
        solves += record.n_solves
        result, path, n_updates = record.result, record.gamma_path, record.n_updates
        if record.status is Status.TIME_LIMIT:
            status, message = Status.TIME_LIMIT, "pole updates: " + record.message
        elif result.status is not Status.CONVERGED:
            status, message = result.status, result.message
        else:
            status, message = Status.CONVERGED, "pole updates: " + record.message
    return PoleChoice(result=result, source=source, family=family, bandwidth=bandwidth,
                      gamma_path=path, n_updates=n_updates, n_solves=solves,
                      scan_bandwidths=scan_b, scan_gammas=scan_g, status=status, message=message,
                      hinf_start_gamma=hinf_gamma, hinf_note=hinf_note, limit_upper=limit_upper)


def _describe(start: HinfPoles) -> str:
    """One line on how the H-infinity poles were obtained."""
    artefacts = ", ".join(f"{abs(p):.3g}" for p in start.artefacts) or "none"
    return (f"{start.reduction} of the full-order H-infinity Q (order "
            f"{len(start.full_order_poles)}, limit {start.limit_gamma:.6g}); artefact poles "
            f"above {start.threshold:.3g} rad/s: {artefacts}")


def _hinf_candidate(problem: InnerLoopProblem, structure: Structure, settings: FixedPoleSettings,
                    deadline: Deadline) -> tuple[FixedPoleResult | None, float | None, str,
                                                 float | None]:
    """The certified design at the H-infinity poles, or None (never raises a QconvexError).

    Returns (result or None, its verified gamma or None, note, certified H-infinity bound).
    """
    try:
        start_poles = hinf_poles(problem, structure, deadline)
    except QconvexError as error:
        return None, None, f"H-infinity poles unavailable ({type(error).__name__}: {error})", None
    note = _describe(start_poles)
    start = ScaledFilter.from_denominator(denominator_from_poles(start_poles.poles, structure),
                                          structure)
    result = design_fixed_poles(problem, start, settings, deadline)
    if result.coefficients is None or not result.verified_gamma > 0.0:
        return None, 0.0, note + "; no verified filter at these poles", start_poles.upper
    return result, result.verified_gamma, note, start_poles.upper


def _family_start(options: ConvexRouteOptions, problem: StackedProblem, structure: Structure,
                  deadline: Deadline, candidate: FixedPoleResult | None) -> tuple:
    """Bandwidth search over the families; the better of its winner and ``candidate``.

    Returns (result, source, family, bandwidth, scan bandwidths, scan gammas, solves);
    the solves exclude those of ``candidate``.
    """
    families = (options.poles,) if isinstance(options.poles, str) else options.families
    loose = options.fixed_pole_settings(tolerance=max(options.tolerance, SCAN_TOLERANCE))
    best = None
    solves = 0
    for name in families:
        search = bandwidth_search(problem, structure, name, loose, deadline,
                                  options.scan_points, options.scan_decades, SCAN_TOLERANCE)
        solves += search.n_solves
        if search.result is not None and (best is None or
                                          search.result.verified_gamma > best.result.verified_gamma):
            best = search
    if best is None:
        if candidate is not None:
            return candidate, "hinf start", None, None, (), (), solves
        raise InfeasibleError(
            f"no bandwidth of the families {families} gives a filter of {structure} with "
            f"||{problem.ROW_LABELS[1]}||_inf < 1 on the grid; give poles explicitly or "
            f"relax {problem.WEIGHT_LABELS[1]}",
            bracket=GammaBracket(0.0, 0.0), status=Status.INFEASIBLE,
        )
    start = ScaledFilter.from_denominator(
        family_denominator(best.family, structure.order, best.bandwidth), structure)
    result = design_fixed_poles(problem, start, options.fixed_pole_settings(), deadline,
                                active=best.result.active_grid)
    scan = (best.bandwidths, best.gammas)
    solves += result.n_solves
    if candidate is not None and candidate.verified_gamma > result.verified_gamma:
        return candidate, "hinf start", best.family, best.bandwidth, *scan, solves
    return result, "bandwidth search", best.family, best.bandwidth, *scan, solves


def _raise_without_filter(result: FixedPoleResult, structure: Structure,
                          problem: StackedProblem) -> None:
    """Raise the typed error of a fixed-pole design that found no feasible filter."""
    if result.coefficients is not None and result.verified_gamma > 0.0:
        return
    bracket = GammaBracket(0.0, result.upper)
    if result.status is Status.INFEASIBLE:
        raise InfeasibleError(
            f"for the given poles no filter of {structure} has ||{problem.ROW_LABELS[1]}||_inf < 1 "
            f"on the grid ({result.message}); move the poles (e.g. a lower bandwidth) or relax "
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


@dataclass(frozen=True)
class SocpRoute(ConvexRouteOptions):
    """Fixed-pole gridded SOCP with gamma search and continuous certificate.

    See :class:`ConvexRouteOptions` for the options and the module docstring for
    the method.

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(1, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> result = design(problem, Structure(4, 2, 1), method="socp", poles="binomial",
    ...                 bandwidth=20.0)
    >>> result.gamma > 300 and result.details.certified
    True
    """

    name: ClassVar[str] = "socp"

    def solve(self, problem: StackedProblem, structure: Structure, deadline: Deadline) -> RouteOutcome:
        """Choose or fix the poles, solve and certify; see the module docstring.

        ``problem`` is (29) or any other stacked problem (the closed-loop rows of
        (20) are solved directly this way).
        """
        choice = choose_poles(self, problem, structure, deadline)
        result = choice.result
        note = "" if result.certified else (
            "frequency-data weights: solved and verified only at the data frequencies; no "
            "certificate between them is possible")
        details = SocpDetails(
            formulation=self.formulation, pole_source=choice.source, family=choice.family,
            bandwidth=choice.bandwidth, poles=tuple(complex(p) for p in result.filter.poles()),
            gridded_gamma=result.gridded_gamma, grid_size=int(result.active_grid.size),
            base_grid_size=result.base_grid_size, n_refinements=result.n_refinements,
            certified=result.certified, upper_bound=result.upper, gamma_path=choice.gamma_path,
            n_pole_updates=choice.n_updates, scan_bandwidths=choice.scan_bandwidths,
            scan_gammas=choice.scan_gammas, note=note, hinf_start_gamma=choice.hinf_start_gamma,
            hinf_note=choice.hinf_note,
        )
        return RouteOutcome(
            filter=result.coefficients, claimed_gamma=result.gridded_gamma,
            upper_bound=choice.upper_bound(result.upper),
            n_solves=choice.n_solves, n_iterations=len(choice.gamma_path),
            status=choice.status, message=choice.message, details=details,
        )

"""Trust-region pole search for (29): linearise in the poles, keep the numerator exact.

Notes
-----
Let gamma*(theta) be the optimum of (29) on a grid Omega for the fixed poles theta
(:mod:`.pole_parameters`).  One step about the current poles theta_k and their
optimal numerator solves the cone program of :mod:`.socp` on the *linearised* rows
of :func:`.pole_gradient.linearised_rows`,

    maximise gamma  s.t.  || [gamma u_j(d, z); v_j(d, z)] || <= 1  (w_j in Omega),
                          ||d||_2 <= Delta,

whose rows are exact in the numerator z and first-order in the pole step d, by the
gamma search of :mod:`.gamma_search` (the current filter, d = z = 0, is feasible, so
the model's gamma never falls below gamma*(theta_k)).  This is a minimax
Gauss-Newton step (Madsen's trust-region method for minimax problems): the max
over the frequencies stays in the model, so the kinks where the binding
frequencies change do not stall it as they stall a smooth quasi-Newton step.
The trial poles theta_k + d are then solved exactly (fixed-pole gamma search) and
the step is judged by

    ratio = (log gamma*(theta_k + d) - log gamma*(theta_k)) / (log gamma_model - log gamma*(theta_k)):

a trial with ratio > ``ACCEPT_RATIO`` is accepted; Delta shrinks by ``SHRINK`` after
a ratio below ``GOOD_RATIO`` and doubles, up to ``max_radius``, after a ratio above
``VERY_GOOD_RATIO`` on a step that reached the ball.  A phase ends when the model's
own certified upper bound shows that no step within the ball gains more than the
tolerance (first-order stationarity), or Delta falls below ``min_radius``.

Phases alternate between the two parametrisations of :mod:`.pole_parameters`
("factors", then "coefficients", ...), until a phase gains less than the
tolerance: each one moves where the other is blind (shared roots of the factors;
the stability of the coefficients, whose trials are checked in the problem's
domain) and, measured on the built-in cases, the alternation leaves the curved
valleys where a first-order step crawls.  The end point of every phase is verified
on continuous frequency (:func:`.certificate.continuous_gamma`) and kept only when
its *verified* gamma is higher than at the start of the phase; ``gamma_path``
records these verified values.

Grids.  Each fixed-pole solve runs on all frequencies known so far, with cutting
planes: the solved filter is checked with numpy on the base grid, and the local
minima where it falls below its gridded gamma are added (as in
:mod:`.certificate`); the continuous verification adds its binding frequency too.
The result is never worse than the start.

Every quantity is a deterministic function of the inputs (no randomness, no
wall-clock decision unless the deadline is hit).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..domains import domain_of
from ..limits import Deadline
from ..problem import StackedProblem
from ..results import Status
from .certificate import (FixedPoleResult, FixedPoleSettings, local_minima, base_grid,
                          continuous_gamma, design_fixed_poles, shortfall_cuts, cluster)
from .frequency_data import affine_rows, apply_step
from .direct import ProgramCache, maximise_gamma
from .gamma_search import GammaSearchSettings
from .parametrization import ScaledFilter, orthonormal_transform
from .pole_gradient import filter_at, linearised_rows
from .pole_parameters import KINDS, PoleParameters

__all__ = ["PoleSearchSettings", "PoleSearch", "search_poles"]

#: A step whose gain is at least this fraction of the model's is accepted.
ACCEPT_RATIO = 0.1
#: Below this ratio the trust radius shrinks.
GOOD_RATIO = 0.25
#: Above this ratio (on a step that reached the ball) the trust radius grows.
VERY_GOOD_RATIO = 0.75
#: Factor by which the trust radius shrinks.
SHRINK = 4.0
#: The stationarity test asks for a model gain below the tolerance times the radius
#: over the initial radius, but not below this fraction of the tolerance: a ball
#: shrunk by the ratio test predicts little because it is small (measured: a phase
#: declared stationary at radius 0.0078 and 4150 where the search went on to 6320),
#: while judging every radius alike doubled the steps on hdd_nss_v2, Omega(5, 2, 1).
STATIONARY_FLOOR = 0.25
#: Relative accuracy of the exact fixed-pole gamma, as a fraction of the search
#: tolerance (the ratio test compares gains of that size).
EVALUATION_ACCURACY = 0.1
#: Largest upward step of the model's gamma search before it has an upper bound (a
#: trust-region step rarely gains more than this factor; the search keeps expanding
#: if it does).
MODEL_EXPANSION = 1.5
#: A verification that falls short of the gridded gamma re-solves (each time with
#: the frequencies where the filter falls short) until this many re-solves in a row
#: have not raised its best verified gamma, at most ``max_refinements`` times: see
#: :meth:`_Search.verify`.
VERIFY_STALL = 2
#: A verification still short of the gridded gamma by more than this (relative)
#: after its re-solves asks for the certified fixed-pole design at the same poles.
FALLBACK_SHORTFALL = 1e-2


@dataclass(frozen=True)
class PoleSearchSettings:
    """Limits of :func:`search_poles`.

    Attributes
    ----------
    max_steps : int
        Bound on the trust-region steps (accepted or not) over all phases.
    max_accepted : int or None
        Bound on the accepted steps (None: no bound beyond ``max_steps``).
    initial_radius : float
        Delta at the start of each phase (natural-log units of the pole
        parameters: 0.5 lets a pole frequency move by a factor e^0.5 = 1.65).
    max_radius : float
        Largest Delta.
    min_radius : float
        A phase stops when Delta falls below this.
    tolerance : float
        Relative gain in gamma below which a phase counts as no progress, and the
        accuracy of the model's gamma search.
    max_phases : int
        Bound on the alternating phases (factors, coefficients, factors, ...).
    """

    max_steps: int = 60
    max_accepted: int | None = None
    initial_radius: float = 0.5
    max_radius: float = 2.0
    min_radius: float = 1e-3
    tolerance: float = 1e-3
    max_phases: int = 4

    def __post_init__(self) -> None:
        if self.max_steps < 0:
            raise ValueError(f"max_steps must be >= 0, got {self.max_steps!r}")
        if self.max_accepted is not None and self.max_accepted < 0:
            raise ValueError(f"max_accepted must be >= 0 or None, got {self.max_accepted!r}")
        if not 0 < self.min_radius <= self.initial_radius <= self.max_radius:
            raise ValueError(
                "need 0 < min_radius <= initial_radius <= max_radius, got "
                f"{self.min_radius!r}, {self.initial_radius!r}, {self.max_radius!r}")
        if not 0 < self.tolerance < 1:
            raise ValueError(f"pole search tolerance must be in (0, 1), got {self.tolerance!r}")
        if self.max_phases < 1:
            raise ValueError(f"max_phases must be >= 1, got {self.max_phases!r}")


@dataclass(frozen=True)
class PoleSearch:
    """The record of a trust-region pole search.

    Attributes
    ----------
    result : FixedPoleResult
        The verified design at the best poles found (never worse than the start).
    gamma_path : tuple of float
        Verified gamma of the start and at the end of each phase that raised it.
    n_steps, n_accepted : int
        Trust-region steps tried, and accepted on the way to ``result`` (those of a
        phase whose end point failed its verification do not count).
    n_phases : int
        Phases run (alternating parametrisations).
    n_solves : int
        Cone solves spent.
    status : Status
        CONVERGED (stationary to the tolerance), ITERATION_LIMIT or TIME_LIMIT.
    message : str
        Why it stopped.
    """

    result: FixedPoleResult
    gamma_path: tuple[float, ...]
    n_steps: int
    n_accepted: int
    n_phases: int
    n_solves: int
    status: Status
    message: str = field(default="")


@dataclass(frozen=True)
class _Point:
    """Poles with their optimal numerator, gamma on their grid, and verified gamma."""

    parameters: PoleParameters
    filter: ScaledFilter
    gamma: float
    active: NDArray[np.float64]
    verified: float = 0.0


class _Search:
    """The state of one search: problem, settings, known frequencies, counters."""

    def __init__(self, problem: StackedProblem, structure, settings: FixedPoleSettings,
                 search: PoleSearchSettings, deadline: Deadline, omega: NDArray) -> None:
        self.problem, self.structure, self.settings = problem, structure, settings
        self.search, self.deadline, self.omega = search, deadline, np.asarray(omega, dtype=float)
        self.domain = domain_of(problem)
        self.solves = self.iterations = 0
        # one solver per kind of program, reused while its pattern stays the same
        self.exact_cache, self.model_cache = ProgramCache(), ProgramCache()
        self.exact = GammaSearchSettings(
            tolerance=max(EVALUATION_ACCURACY * search.tolerance, 1e-6),
            max_solves=settings.search.max_solves)
        self.model = GammaSearchSettings(tolerance=search.tolerance,
                                         max_solves=settings.search.max_solves,
                                         expansion=MODEL_EXPANSION)

    def _ratios(self, candidate: ScaledFilter, omega: NDArray) -> NDArray:
        rows = affine_rows(self.problem, candidate, omega)
        return rows.ratios(np.zeros(rows.n_variables), self.settings.cone_form)

    def solve(self, parameters: PoleParameters, probe: float | None,
              active: NDArray) -> _Point | None:
        """The fixed-pole optimum with cutting planes (None when unstable or infeasible)."""
        start = filter_at(parameters, self.structure)
        if not self.domain.is_stable(start.poles()):
            return None
        cone_form = self.settings.cone_form
        tol = self.settings.certificate_tolerance
        point = None
        for _ in range(self.settings.max_refinements):
            rows = affine_rows(self.problem, start, active)
            transform = rows.conditioning_transform()
            rows_t = rows.transformed(transform)
            result = maximise_gamma(rows_t, self.settings.solver, self.exact, cone_form,
                                    self.deadline, probe=probe, cache=self.exact_cache)
            self.solves += result.n_solves
            self.iterations += result.n_iterations
            if result.best is None or not result.lower > 0.0:
                return None
            candidate = apply_step(start, transform @ result.best, False)
            point = _Point(parameters, candidate, result.lower, active)
            # cutting planes: the known frequencies, then the base grid
            added = self._violations(candidate, self.omega, result.lower * (1.0 - tol))
            if added.size == 0:
                grid = base_grid(self.problem, self.settings, candidate.poles())
                added = self._violations(candidate, grid, result.lower * (1.0 - tol))
                self.omega = np.unique(np.concatenate([self.omega, added]))
            if added.size == 0 or self.deadline.expired():
                break
            active = np.unique(np.concatenate([active, added]))
            probe = result.lower
        return point

    def _violations(self, candidate: ScaledFilter, omega: NDArray, threshold: float) -> NDArray:
        ratios = self._ratios(candidate, omega)
        return omega[local_minima(ratios, threshold, self.settings.max_added)]

    def verify(self, point: _Point) -> _Point:
        """The point with its verified gamma, re-solved while the verification falls short.

        Each re-solve adds the frequencies of :meth:`_cuts`, until ``VERIFY_STALL``
        re-solves in a row have not raised the best verified gamma (at most
        ``max_refinements``), and the best verified of the solutions is kept.
        A shortfall that remains larger than ``FALLBACK_SHORTFALL`` is a peak the grid
        missed, and the certified fixed-pole design at the same poles
        (:func:`.certificate.design_fixed_poles`: fine windows, the limit at infinite
        frequency) is tried before the point is given up: measured on the two-inertia
        joint, Omega(6, 2, 2), a phase that had raised the gridded gamma from 4478 to
        26158 verified 0 (|W_TD Q| = 1.0002 between grid points, then 1 at infinite
        frequency after the re-solve), and the fixed-pole design at its poles
        verified 26055.  A smaller shortfall is the flat band of an active constraint,
        where each cut moves the dip beside it (measured on the rotary link,
        Omega(6, 2, 2): a shortfall of 1.3e-3 over 13-37 rad/s, 30 re-solves of one
        verification, 4.6 s of a 4.9 s design, none of them above the first); more
        cuts gain at most the shortfall.  The point returned carries its gridded gamma
        on every known frequency (:meth:`_regridded`).
        """
        tol = self.settings.certificate_tolerance
        best: _Point | None = None
        stalled = 0
        for resolves in range(self.settings.max_refinements + 1):
            if self.problem.is_frequency_data:
                omega = base_grid(self.problem, self.settings, point.filter.poles())
                verified, binding = float(np.min(self._ratios(point.filter, omega))), []
            else:
                verified, binding, _ = continuous_gamma(self.problem, point.filter.coefficients(),
                                                        self.settings.cone_form)
            checked = _Point(point.parameters, point.filter, point.gamma, point.active, verified)
            if best is None or checked.verified > best.verified:
                best, stalled = checked, 0
            else:
                stalled += 1
            if verified >= point.gamma * (1.0 - tol) or self.problem.is_frequency_data:
                return self._regridded(best)
            extra = self._cuts(point, binding)
            if stalled >= VERIFY_STALL or resolves == self.settings.max_refinements \
                    or extra.size == 0 or self.deadline.expired():
                break
            self.omega = np.unique(np.concatenate([self.omega, extra]))
            solved = self.solve(point.parameters, verified,
                                np.unique(np.concatenate([point.active, extra])))
            if solved is None:
                break
            point = solved
        claimed, best = best.gamma, self._regridded(best)
        if best.verified >= claimed * (1.0 - FALLBACK_SHORTFALL):
            return best
        return self._fixed_pole_fallback(best)

    def _regridded(self, point: _Point) -> _Point:
        """``point`` with its gridded gamma on every frequency known now (the cuts of
        later re-solves included): the next phase measures its steps against it, and
        a gridded gamma from a smaller grid overstates it (measured on the joint,
        Omega(5, 2, 2): 2862 against 2846 verified, and the next phase found no step
        that beat it)."""
        gamma = min(point.gamma, self.achieved(point, self.omega))
        return _Point(point.parameters, point.filter, gamma, self.omega, point.verified)

    def _cuts(self, point: _Point, binding: list[float]) -> NDArray:
        """Frequencies to add after a verification fell short, as the fixed-pole design
        adds them (:func:`.certificate.shortfall_cuts`): the binding frequency (a decade
        and ``FAR_CUT_FACTOR`` beyond the base grid for the limit at infinite
        frequency) and the minima of the fine windows around the base grid's
        minima that fall below the gridded gamma, each with close neighbours (a cut at
        the dip alone lets the next solve move the dip beside it; on a flat band it
        moves anyway, which :meth:`verify` stops).
        """
        grid = base_grid(self.problem, self.settings, point.filter.poles())
        threshold = point.gamma * (1.0 - self.settings.certificate_tolerance)
        exact, windows = shortfall_cuts(self.problem, point.filter, grid,
                                        self._ratios(point.filter, grid), binding, threshold,
                                        self.settings)
        return np.concatenate([cluster(exact), cluster(windows)])

    def _fixed_pole_fallback(self, point: _Point) -> _Point:
        """The better of ``point`` (verified below its gridded gamma) and the certified
        fixed-pole design at its poles."""
        if self.deadline.expired() or self.problem.is_frequency_data:
            return point
        fixed = design_fixed_poles(self.problem, point.filter, replace(self.settings, screen=False),
                                   self.deadline, active=point.active)
        self.solves += fixed.n_solves
        self.iterations += fixed.n_iterations
        if fixed.coefficients is None or not fixed.verified_gamma > point.verified:
            return point
        self.omega = np.unique(np.concatenate([self.omega, fixed.active_grid]))
        return _Point(point.parameters, fixed.filter, fixed.gridded_gamma, fixed.active_grid,
                      fixed.verified_gamma)

    def achieved(self, point: _Point, omega: NDArray) -> float:
        """The gamma ``point``'s filter (its numerator fixed) achieves on ``omega``."""
        return float(np.min(self._ratios(point.filter, omega)))

    def model_step(self, point: _Point, radius: float) -> tuple[NDArray | None, float, float]:
        """(step d, model gamma, model upper bound) of the linearised program."""
        rows = linearised_rows(self.problem, point.filter, point.parameters, point.active)
        m = point.parameters.order
        # condition only the numerator block; the ball acts on d in its own units
        numerator = rows.transformed(np.eye(rows.n_variables)[:, m:])
        transform = np.eye(rows.n_variables)
        transform[m:, m:] = orthonormal_transform(np.vstack([
            numerator.performance_matrix.real, numerator.performance_matrix.imag,
            numerator.robustness_matrix.real, numerator.robustness_matrix.imag]))
        rows_t = rows.transformed(transform)
        ball = (np.eye(rows_t.n_variables)[:m], radius)
        cone_form = self.settings.cone_form
        result = maximise_gamma(rows_t, self.settings.solver, self.model, cone_form,
                                self.deadline, lower=point.gamma,
                                best=np.zeros(rows_t.n_variables), ball=ball,
                                cache=self.model_cache)
        self.solves += result.n_solves
        self.iterations += result.n_iterations
        upper = math.inf if result.upper is None else result.upper
        if result.best is None or not result.lower > point.gamma:
            return None, point.gamma, upper
        return (transform @ result.best)[:m], result.lower, upper


def _as_result(point: _Point, state: _Search, certified: bool, status: Status,
               message: str) -> FixedPoleResult:
    """The FixedPoleResult of a verified point (no fixed-pole bound: the poles moved)."""
    grid_size = base_grid(state.problem, state.settings, point.filter.poles()).size
    return FixedPoleResult(
        filter=point.filter, coefficients=point.filter.coefficients(),
        verified_gamma=point.verified, gridded_gamma=point.gamma, upper=None,
        active_grid=point.active, base_grid_size=int(grid_size), n_solves=state.solves,
        n_iterations=state.iterations, n_refinements=0, status=status, message=message,
        certified=certified,
    )


def search_poles(problem: StackedProblem, start: FixedPoleResult, settings: FixedPoleSettings,
                 deadline: Deadline, search: PoleSearchSettings = PoleSearchSettings()
                 ) -> PoleSearch:
    """Raise the verified gamma of a fixed-pole design by trust-region pole steps.

    Parameters
    ----------
    problem : StackedProblem
        The weights (any domain: the stability of every trial is checked in it).
    start : FixedPoleResult
        A verified design (its poles are the first point; its active grid the first
        known frequencies).
    settings : FixedPoleSettings
        Settings of the cone solves, the cutting planes and the verification.
    deadline : Deadline
        Wall-clock budget.
    search : PoleSearchSettings, optional
        Step limits, trust radii and tolerance.

    Returns
    -------
    PoleSearch
        The best verified design found (``start`` if none is better).

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, integral_weight, makeweight
    >>> from qconvex.families import family_denominator
    >>> from qconvex.convex.certificate import FixedPoleSettings, design_fixed_poles
    >>> problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> den = ScaledFilter.from_denominator(family_denominator("binomial", 3, 20.0), Structure(3, 2, 0))
    >>> start = design_fixed_poles(problem, den, FixedPoleSettings(), Deadline(None))
    >>> found = search_poles(problem, start, FixedPoleSettings(), Deadline(None))
    >>> found.result.verified_gamma > start.verified_gamma
    True
    """
    structure = start.filter.structure
    path = [start.verified_gamma]
    state = _Search(problem, structure, settings, search, deadline, start.active_grid)
    steps = accepted = kept = phases = 0
    status, message = Status.ITERATION_LIMIT, f"max_steps={search.max_steps} reached"
    point = None
    if start.coefficients is not None and search.max_steps and search.max_accepted != 0:
        point = state.solve(PoleParameters.from_poles(start.filter.poles()), start.gridded_gamma,
                            start.active_grid)
    if point is None:
        return PoleSearch(start, tuple(path), 0, 0, 0, state.solves, Status.STALLED,
                          "no pole search: the start has no filter or no steps are allowed")
    point = _Point(point.parameters, point.filter, point.gamma, point.active, start.verified_gamma)
    best: _Point | None = None  # the best verified point above the start
    while phases < search.max_phases:
        kind = KINDS[phases % len(KINDS)]
        phases += 1
        try:
            parameters = PoleParameters.from_poles(point.filter.poles(), kind)
        except (ValueError, ArithmeticError):
            continue
        anchor = _Point(parameters, point.filter, point.gamma, state.omega, point.verified)
        point, steps, accepted, status, message = _phase(state, anchor, steps, accepted)
        if point is anchor:
            if status is not Status.CONVERGED or phases > 1:
                break
            continue
        # verify the phase's end point; a shortfall re-solves on the frequencies it found
        verified = state.verify(point)
        if not verified.verified > anchor.verified:
            point = anchor
            if status is not Status.CONVERGED:
                break
            continue
        point = _Point(verified.parameters, verified.filter, verified.gamma, state.omega,
                       verified.verified)
        path.append(point.verified)
        best, kept = point, accepted
        if status is not Status.CONVERGED or point.verified < anchor.verified * (1.0 + search.tolerance):
            break
    if best is None:
        return PoleSearch(start, tuple(path), steps, 0, phases, state.solves, status,
                          message or "no step raised the verified gamma")
    result = _as_result(best, state, certified=not problem.is_frequency_data, status=status,
                        message=message)
    return PoleSearch(result=result, gamma_path=tuple(path), n_steps=steps, n_accepted=kept,
                      n_phases=phases, n_solves=state.solves, status=status, message=message)


def _phase(state: _Search, point: _Point, steps: int, accepted: int
           ) -> tuple[_Point, int, int, Status, str]:
    """Trust-region steps in one parametrisation until stationary or a limit.

    Returns (the last accepted point, or ``point`` itself if none), steps, accepted,
    status, message).
    """
    search, deadline = state.search, state.deadline
    radius = search.initial_radius
    while True:
        if steps >= search.max_steps:
            return point, steps, accepted, Status.ITERATION_LIMIT, f"max_steps={search.max_steps} reached"
        if search.max_accepted is not None and accepted >= search.max_accepted:
            return point, steps, accepted, Status.ITERATION_LIMIT, \
                f"max_accepted={search.max_accepted} reached"
        if deadline.expired():
            return point, steps, accepted, Status.TIME_LIMIT, \
                f"time limit of {deadline.time_limit} s reached"
        steps += 1
        step, model_gamma, model_upper = state.model_step(point, radius)
        # first-order stationarity: the model's gain per unit radius, not its gain
        # within a radius the ratio test has shrunk (a shrunk ball predicts little
        # because it is small, not because the poles are stationary)
        allowed = search.tolerance * min(1.0, max(radius / search.initial_radius, STATIONARY_FLOOR))
        if model_upper <= point.gamma * (1.0 + allowed):
            return point, steps, accepted, Status.CONVERGED, (
                f"stationary: no step within radius {radius:.3g} gains more than "
                f"{allowed:.3g} (tolerance={search.tolerance:g} per initial radius) to "
                "first order")
        ratio, trial = -math.inf, None
        if step is not None:
            trial = state.solve(point.parameters.moved(step), model_gamma, point.active)
            if trial is not None:
                # the cutting planes may have added frequencies: the current filter's
                # gamma there bounds its optimum on the larger grid from below
                current = min(point.gamma, state.achieved(point, trial.active))
                ratio = math.inf if current <= 0.0 else \
                    math.log(trial.gamma / current) / math.log(model_gamma / point.gamma)
        if ratio > ACCEPT_RATIO:
            point = _Point(trial.parameters, trial.filter, trial.gamma, state.omega, point.verified)
            accepted += 1
            if ratio > VERY_GOOD_RATIO and np.linalg.norm(step) >= 0.99 * radius:
                radius = min(2.0 * radius, search.max_radius)
        if ratio < GOOD_RATIO:
            length = radius if step is None else float(np.linalg.norm(step))
            radius = min(radius, length) / SHRINK
            if radius < search.min_radius:
                return point, steps, accepted, Status.CONVERGED, "trust radius below min_radius"

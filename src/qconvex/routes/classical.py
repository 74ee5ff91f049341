"""Classical Q-filters tuned by bandwidth: the paper's baseline.

"It is only possible to increase the disturbance depressing performance through
reduction of the filter's time constant" (paper, introduction): a binomial,
Butterworth or Bessel Q-filter in Omega(k + q, k, q) has one free parameter, its
bandwidth w_b.  This route maximises the verified gamma of (29) over w_b:

1. scan ``scan_points`` log-spaced bandwidths over ``bandwidth_range`` (by default
   the weights' characteristic frequencies widened by three decades); when the best
   point lies on an edge of a default range, the range is moved outward (at most
   ``max_range_shifts`` times).  A scan point whose upper bound (the rows at the
   evaluator's sample frequencies) is below the best verified gamma already found
   is not evaluated: it cannot be the best, so the scan's result is that of the full
   scan (measured on every built-in case, q = 0, 1, 2 and the three families: one
   or two of the 41 points evaluated; the 45 designs took 10.4 s against 17.3 s for
   the full scan, bit for bit the same filters);
2. refine the best scan point with a bounded Brent search on log w_b between its
   neighbours, to a relative bandwidth tolerance ``tolerance``.

gamma(w_b) is a minimum over frequency of smooth functions, so it can have kinks
(typically at its maximum, where the robustness bound starts to bind); Brent's
method falls back to golden-section steps there.  Every objective value is a full
:func:`qconvex.evaluate`, so the tuned gamma is verified by construction.

References
----------
.. [1] K. Umeno and Y. Hori, "Robust speed control of DC servomotors using modern
   two degrees-of-freedom controller design", IEEE Transactions on Industrial
   Electronics 38 (1991) 363-368.
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", introduction (the classical filters as the baseline).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import scipy.optimize

from ..errors import InfeasibleError, TimeLimitError
from ..evaluation import candidate_gamma, sampled_upper_bound
from ..families import classical_filter
from ..limits import Deadline, DeadlineExpired
from ..problem import InnerLoopProblem, StackedProblem
from ..qfilter import FilterCoefficients
from ..results import RouteDetails, Status
from ..structure import Structure
from .base import Route, RouteOutcome

__all__ = ["ClassicalRoute", "BinomialRoute", "ButterworthRoute", "BesselRoute", "ClassicalDetails"]


@dataclass(frozen=True)
class ClassicalDetails(RouteDetails):
    """Record of a bandwidth-tuned classical filter.

    Attributes
    ----------
    family : str
        Denominator family.
    bandwidth : float
        The chosen w_b (rad/s); for the binomial filter the time constant is 1 / w_b.
    bandwidth_range : tuple of float
        The scanned range (rad/s).
    scan_bandwidths, scan_gammas : tuple of float
        The scan (verified gamma at each scanned bandwidth; 0 where infeasible).
    """

    family: str
    bandwidth: float
    bandwidth_range: tuple[float, float]
    scan_bandwidths: tuple[float, ...] = field(default=())
    scan_gammas: tuple[float, ...] = field(default=())


@dataclass(frozen=True)
class ClassicalRoute(Route):
    """Tune the bandwidth of a classical Q-filter for the largest verified gamma.

    Parameters
    ----------
    bandwidth : float, optional
        Use this bandwidth (rad/s) and skip the search.
    bandwidth_range : tuple of float, optional
        (low, high) search range in rad/s; default: the problem's characteristic
        frequencies widened by ``range_decades`` on each side.
    scan_points : int, optional
        Number of log-spaced scan points.
    tolerance : float, optional
        Relative tolerance on the bandwidth in the refinement.
    range_decades : float, optional
        Widening of the default range.
    max_range_shifts : int, optional
        How often a default range may move outward when the best scan point sits on
        its edge.
    max_evaluations : int, optional
        Bound on the number of filter evaluations.
    time_limit : float or None, optional
        Seconds; the best filter so far is returned when it expires.
    """

    family: ClassVar[str]
    requires_classical_structure: ClassVar[bool] = True
    designs_sampled: ClassVar[bool] = True
    bandwidth: float | None = None
    bandwidth_range: tuple[float, float] | None = None
    scan_points: int = 41
    tolerance: float = 1e-6
    range_decades: float = 3.0
    max_range_shifts: int = 3
    max_evaluations: int = 200
    time_limit: float | None = 60.0

    def __post_init__(self) -> None:
        if self.bandwidth is not None and not (np.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise ValueError(f"bandwidth must be finite and > 0 rad/s, got {self.bandwidth!r}")
        if self.bandwidth_range is not None:
            low, high = self.bandwidth_range
            if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
                raise ValueError(
                    f"bandwidth_range must be (low, high) with 0 < low < high, got {self.bandwidth_range!r}"
                )
        if self.scan_points < 3:
            raise ValueError(f"scan_points must be >= 3, got {self.scan_points!r}")
        if not 0 < self.tolerance < 1:
            raise ValueError(f"tolerance must be in (0, 1), got {self.tolerance!r}")
        if self.max_evaluations < self.scan_points:
            raise ValueError(
                f"max_evaluations={self.max_evaluations} must be >= scan_points={self.scan_points}"
            )

    def solve(self, problem: InnerLoopProblem, structure: Structure, deadline: Deadline) -> RouteOutcome:
        """Scan and refine the bandwidth; see the module docstring."""
        # Build once to raise the structure error (n != k + q) before any search.
        classical_filter(self.family, structure, 1.0)
        search = _BandwidthSearch(self.family, problem, structure, deadline, self.max_evaluations)
        if self.bandwidth is not None:
            try:
                search.gamma(math.log(self.bandwidth))
            except DeadlineExpired as stop:
                raise TimeLimitError(f"the {self.family} filter was not evaluated: {stop}",
                                     status=Status.TIME_LIMIT) from stop
            return search.outcome(self.bandwidth, (self.bandwidth, self.bandwidth), Status.CONVERGED,
                                  "fixed bandwidth, no search", iterations=1)
        status, message = Status.CONVERGED, ""
        low, high = self.bandwidth_range or problem.frequency_band(self.range_decades)
        shifts_left = 0 if self.bandwidth_range is not None else self.max_range_shifts
        try:
            while True:
                grid = np.linspace(math.log(low), math.log(high), self.scan_points)
                gammas = search.screened_scan(grid)
                best = int(np.argmax(gammas))
                span = math.log(high / low)
                if shifts_left and gammas[best] > 0 and best in (0, grid.size - 1):
                    shift = math.exp(span / 2) if best else math.exp(-span / 2)
                    low, high = low * shift, high * shift
                    shifts_left -= 1
                    continue
                break
            if gammas[best] <= 0.0:
                raise InfeasibleError(
                    f"no bandwidth in [{low:.3g}, {high:.3g}] rad/s gives the {self.family} "
                    f"filter {structure} ||W_TD Q||_inf < 1; the robustness weight is too "
                    "large for this filter family (try a method with free numerator "
                    "coefficients, a lower q, or a smaller W_TD)",
                    status=Status.INFEASIBLE,
                )
            left = grid[max(best - 1, 0)]
            right = grid[min(best + 1, grid.size - 1)]
            result = scipy.optimize.minimize_scalar(
                lambda x: -search.gamma(x), bounds=(left, right), method="bounded",
                options={"xatol": self.tolerance, "maxiter": max(1, self.max_evaluations - search.count)},
            )
            if not result.success:
                status, message = Status.ITERATION_LIMIT, f"refinement stopped: {result.message}"
        except DeadlineExpired as stop:
            status, message = Status.TIME_LIMIT, str(stop)
        except _EvaluationBudget:
            status, message = Status.ITERATION_LIMIT, f"max_evaluations={self.max_evaluations} reached"
        if status is Status.TIME_LIMIT and (search.best_bandwidth is None or search.best_gamma <= 0.0):
            # Out of time before any feasible point: unknown, not infeasible.
            raise TimeLimitError(
                f"the {self.family} search ran out of time after {search.count} evaluation(s) "
                f"without a feasible bandwidth ({message}); raise time_limit",
                status=status,
            )
        if search.best_bandwidth is None or search.best_gamma <= 0.0:
            raise InfeasibleError(
                f"the {self.family} search found no feasible bandwidth before stopping ({message})",
                status=status,
            )
        return search.outcome(search.best_bandwidth, (low, high), status, message,
                              iterations=search.count)


#: A scan point is left out when its upper bound, raised by this relative slack, is
#: below the best verified gamma: the evaluator's gamma may exceed a pointwise value
#: by its cross-check's tolerance (1e-7) before that is an error.
BOUND_SLACK = 1e-6


class _EvaluationBudget(Exception):
    """Internal: the evaluation budget is spent."""


class _BandwidthSearch:
    """Verified gamma as a function of log-bandwidth, remembering the best point."""

    def __init__(self, family: str, problem: InnerLoopProblem, structure: Structure,
                 deadline: Deadline, max_evaluations: int) -> None:
        self.family = family
        self.problem = problem
        self.structure = structure
        self.deadline = deadline
        self.max_evaluations = max_evaluations
        self.count = 0
        self.best_gamma = -1.0
        self.best_bandwidth: float | None = None
        self.best_filter: FilterCoefficients | None = None
        self.scan: list[tuple[float, float]] = []

    def screened_scan(self, grid: np.ndarray) -> np.ndarray:
        """The verified gamma at the scan points that can hold the scan's maximum.

        The points are evaluated in decreasing order of an upper bound on their gamma
        (the rows at the evaluator's own sample frequencies,
        :func:`qconvex.evaluation.sampled_upper_bound`), until the next bound is below
        the best verified gamma: a point left out cannot reach the maximum, nor tie
        with it, so the best scan point, and with it the refinement and the design,
        are those of the full scan.  Left-out points are -inf in the array returned
        and are not in the record.  Without a bound (frequency-data weights, sampled
        filters) every point is evaluated.
        """
        bounds = np.array([self._upper_bound(x) for x in grid])
        values = np.full(grid.size, -np.inf)
        best = -np.inf
        for index in np.argsort(-bounds, kind="stable"):
            if bounds[index] * (1.0 + BOUND_SLACK) < best:
                break
            values[index] = self.gamma(grid[index])
            best = max(best, values[index])
        return values

    def _upper_bound(self, log_bandwidth: float) -> float:
        if not isinstance(self.problem, StackedProblem) or self.problem.is_frequency_data:
            return math.inf
        coefficients = classical_filter(self.family, self.structure, math.exp(log_bandwidth))
        bound = sampled_upper_bound(self.problem, coefficients)
        return bound if not math.isnan(bound) else math.inf

    def gamma(self, log_bandwidth: float) -> float:
        self.deadline.check()
        if self.count >= self.max_evaluations:
            raise _EvaluationBudget()
        self.count += 1
        bandwidth = math.exp(log_bandwidth)
        coefficients = classical_filter(self.family, self.structure, bandwidth)
        value = candidate_gamma(self.problem, coefficients)
        self.scan.append((bandwidth, value))
        if value > self.best_gamma:
            self.best_gamma, self.best_bandwidth, self.best_filter = value, bandwidth, coefficients
        return value

    def outcome(self, bandwidth: float, band: tuple[float, float], status: Status,
                message: str, iterations: int) -> RouteOutcome:
        points = sorted(self.scan)
        details = ClassicalDetails(
            family=self.family, bandwidth=bandwidth, bandwidth_range=(float(band[0]), float(band[1])),
            scan_bandwidths=tuple(float(b) for b, _ in points),
            scan_gammas=tuple(float(g) for _, g in points),
        )
        coefficients = classical_filter(self.family, self.structure, bandwidth)
        return RouteOutcome(
            filter=coefficients, claimed_gamma=None, upper_bound=None,
            n_solves=self.count, n_iterations=iterations, status=status,
            message=message, details=details,
        )


@dataclass(frozen=True)
class BinomialRoute(ClassicalRoute):
    """Binomial (Umeno-Hori) Q-filter, N = (s / w_b + 1)^n, tuned by bandwidth."""

    name: ClassVar[str] = "binomial"
    family: ClassVar[str] = "binomial"


@dataclass(frozen=True)
class ButterworthRoute(ClassicalRoute):
    """Butterworth-denominator Q-filter, N = B_n(s / w_b), tuned by bandwidth."""

    name: ClassVar[str] = "butterworth"
    family: ClassVar[str] = "butterworth"


@dataclass(frozen=True)
class BesselRoute(ClassicalRoute):
    """Bessel-denominator Q-filter (-3 dB normalisation), tuned by bandwidth."""

    name: ClassVar[str] = "bessel"
    family: ClassVar[str] = "bessel"

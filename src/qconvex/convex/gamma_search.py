"""The gamma search of (29) on the monotone peak function t*(gamma).

Notes
-----
For fixed gamma the convex programs of :mod:`.socp` and :mod:`.lmi` return
t*(gamma) = min over the filter of the peak of || [gamma W_C (1 - Q); W_TD Q] ||
(always feasible), and gamma is achievable iff t*(gamma) <= 1.  Two facts about
t*(gamma) drive the search:

* it is nondecreasing, and t*(gamma) / gamma is nonincreasing: for g2 > g1 and any
  filter, || [g2 A; B] || <= (g2 / g1) || [g1 A; B] ||.  Hence a solve at g with a
  *certified* lower bound t_lo > 1 on t*(g) (the dual objective) proves every
  gamma > g / t_lo infeasible: that is the upper end of the bracket;
* the lower end never relies on the solver: the primal filter of every solve is
  evaluated by the caller (``achieved``: its gamma on the grid, or on continuous
  frequency), and that achieved gamma is at least g / t for a solve with t <= 1.

Between the bounds the next gamma comes from a secant step on t^2 against
gamma^2 through the two solves that bracket t = 1 (or the two nearest, to
extrapolate; one solve alone uses a prior slope, half its chord t^2 / gamma^2).
In these coordinates the slope lies in [0, t^2 / gamma^2] by the two facts above,
the robustness-only solve at gamma = 0 is a model point like any other, and the
model is exact for a single binding frequency with a fixed filter
(t^2 = gamma^2 |u|^2 + |v|^2), which matters when ||W_TD Q|| nearly binds on its
own: there t* is nearly flat in gamma and a secant on log t against log gamma,
whose slope is then tiny, creeps (measured: 15-25 solves instead of 4-6).  The
step is nudged by a quarter of the tolerance towards the looser end of the
bracket, and safeguarded as in Dekker's method: steps are kept inside the bracket,
and after two model steps in a row that did not halve it the next gamma is the
geometric midpoint.  The search stops when (upper - lower) <= tolerance * upper, after
``max_solves`` solves, at the deadline, or after ``max_failures`` consecutive
unusable solves (stalled); whatever happens it returns the bracket, the best filter
and every solve's status.  An inaccurate or failed solve is "unknown", never
"infeasible".  A solve that claims t <= 1 but whose filter does not achieve the
gamma (``achieved`` disagrees, e.g. an unstable pole update) is also unusable.

References
----------
.. [1] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, chapter 5 (the dual bound on t*(gamma)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from ..limits import Deadline
from ..results import Status
from .socp import PeakSolution, SolveOutcome

__all__ = ["GammaSearchSettings", "GammaSearchResult", "search_gamma"]

#: Slope of t*^2 against gamma^2 assumed when only one solve is known, as a fraction
#: of its chord t^2 / gamma^2 (the slope lies in [0, 1] times the chord; 1/2 is the
#: prior of the equivalent log-log secant).
_PRIOR_SLOPE = 0.5
#: Relative shortfall of the achieved gamma, below the solved-for gamma of a solve
#: that claims t <= 1, at which the solve is treated as unusable (e.g. its filter is
#: unstable between grid points).
_CONSISTENCY = 1e-6
#: Smallest secant slope, as a fraction of the chord t^2 / gamma^2 (keeps the step
#: finite; the bracket and the expansion bound it anyway).
_MIN_SLOPE = 1e-9


@dataclass(frozen=True)
class GammaSearchSettings:
    """Stopping rules of :func:`search_gamma`.

    Attributes
    ----------
    tolerance : float
        Relative bracket width at which the search stops.
    max_solves : int
        Bound on the number of convex solves.
    max_failures : int
        Consecutive unusable solves after which the search reports STALLED.
    expansion : float
        Factor by which gamma is raised while no upper bound is known and the model
        gives no root (also the largest single upward step).
    """

    tolerance: float = 1e-3
    max_solves: int = 40
    max_failures: int = 3
    expansion: float = 4.0

    def __post_init__(self) -> None:
        if not 0 < self.tolerance < 1:
            raise ValueError(f"tolerance must be in (0, 1), got {self.tolerance!r}")
        if self.max_solves < 1:
            raise ValueError(f"max_solves must be >= 1, got {self.max_solves!r}")
        if self.max_failures < 1:
            raise ValueError(f"max_failures must be >= 1, got {self.max_failures!r}")
        if not self.expansion > 1:
            raise ValueError(f"expansion must be > 1, got {self.expansion!r}")


@dataclass(frozen=True)
class GammaSearchResult:
    """The outcome of a gamma search.

    Attributes
    ----------
    lower : float
        The gamma achieved by ``best`` (per the caller's ``achieved``); 0 if none.
    upper : float or None
        A certified upper bound on the program's optimal gamma, if one was found.
    best : ndarray or None
        Coordinates of the best filter.
    status : Status
        CONVERGED, INFEASIBLE (t*(0) > 1 certified), ITERATION_LIMIT, TIME_LIMIT or
        STALLED.
    message : str
        Details.
    n_solves : int
        Convex solves made.
    n_iterations : int
        Interior-point iterations summed over the solves.
    gammas, peaks : tuple of float
        Each solve's gamma and primal t (nan when failed).
    outcomes : tuple of str
        Each solve's :class:`SolveOutcome` value and solver status.
    """

    lower: float
    upper: float | None
    best: NDArray[np.float64] | None
    status: Status
    message: str
    n_solves: int
    n_iterations: int
    gammas: tuple[float, ...] = field(default=())
    peaks: tuple[float, ...] = field(default=())
    outcomes: tuple[str, ...] = field(default=())

    @property
    def converged(self) -> bool:
        """True when the bracket closed to the tolerance."""
        return self.status is Status.CONVERGED


def _secant(a: tuple[float, float], b: tuple[float, float] | None) -> float:
    """gamma where the line through two (gamma^2, t^2) solves reaches t = 1.

    With one point the slope is ``_PRIOR_SLOPE`` times its chord t^2 / gamma^2.  The
    slope lies in [0, chord] (t* nondecreasing, t*/gamma nonincreasing); it is
    clipped to [``_MIN_SLOPE`` chord, chord] with the chord of the point of larger
    gamma (the smaller chord).
    """
    (ga, ta) = a
    if b is None or b[0] == ga:
        chord = ta**2 / ga**2
        slope = _PRIOR_SLOPE * chord
    else:
        (gb, tb) = b
        if gb < ga:
            (ga, ta), (gb, tb) = (gb, tb), (ga, ta)
        chord = tb**2 / gb**2
        slope = (tb**2 - ta**2) / (gb**2 - ga**2)
    slope = min(max(slope, _MIN_SLOPE * chord), chord)
    return math.sqrt(max(ga**2 + (1.0 - ta**2) / slope, 0.0))


def search_gamma(
    solve: Callable[[float], PeakSolution],
    achieved: Callable[[NDArray[np.float64]], float],
    settings: GammaSearchSettings,
    deadline: Deadline,
    lower: float = 0.0,
    best: NDArray[np.float64] | None = None,
    upper: float | None = None,
    probe: float | None = None,
) -> GammaSearchResult:
    """Find the largest gamma with t*(gamma) <= 1 (see the module notes).

    Parameters
    ----------
    solve : callable
        gamma -> :class:`PeakSolution` of the peak program.
    achieved : callable
        coordinates -> the gamma that filter achieves (a verified lower bound on the
        optimum; 0 when it fails the robustness bound or is unstable).
    settings : GammaSearchSettings
        Stopping rules.
    deadline : Deadline
        Wall-clock budget.
    lower, best : float and ndarray, optional
        A warm start: a filter already known and its achieved gamma.
    upper : float, optional
        A known upper bound.
    probe : float, optional
        A gamma to try first when no filter is known (``lower`` = 0), e.g. the
        previous optimum after frequencies were added; the robustness-only solve at
        gamma = 0 follows only if the probe gives no filter.

    Returns
    -------
    GammaSearchResult
        Never raises on a solver failure: the status says what happened.

    Examples
    --------
    >>> from qconvex.limits import Deadline
    >>> from qconvex.convex.socp import PeakSolution, SolveOutcome
    >>> import numpy as np
    >>> def solve(g):  # t*(g) = sqrt(0.01 + (g / 10)^2): optimum 10 sqrt(0.99)
    ...     t = float(np.hypot(0.1, g / 10))
    ...     return PeakSolution(g, SolveOutcome.SOLVED, t, t, np.array([max(g, 1.0) / t]), 5, 0.0, "Solved")
    >>> achieved = lambda y: min(float(y[0]), 10 * 0.99 ** 0.5)  # a filter's true gamma
    >>> result = search_gamma(solve, achieved, GammaSearchSettings(), Deadline(None))
    >>> result.converged, round(result.lower, 3)
    (True, 9.95)
    """
    lo = float(lower)
    hi = None if upper is None else float(upper)
    y_best = best
    points: list[tuple[float, float]] = []
    gammas: list[float] = []
    peaks: list[float] = []
    outcomes: list[str] = []
    iterations = 0
    failures = 0
    last_failed: float | None = None
    tol = settings.tolerance

    def result(status: Status, message: str) -> GammaSearchResult:
        upper_bound = None if hi is None else max(hi, lo)
        return GammaSearchResult(lo, upper_bound, y_best, status, message, len(gammas), iterations,
                                 tuple(gammas), tuple(peaks), tuple(outcomes))

    def run(gamma: float) -> PeakSolution:
        nonlocal lo, hi, y_best, iterations, failures, last_failed
        solution = solve(gamma)
        gammas.append(float(gamma))
        peaks.append(solution.t)
        outcomes.append(f"{solution.outcome.value}:{solution.solver_status}")
        iterations += solution.iterations
        value = achieved(solution.y) if solution.y is not None else 0.0
        if solution.y is not None and math.isfinite(value) and value > lo:
            lo, y_best = value, solution.y
        # cross-check: a solve claiming t <= 1 must yield a filter achieving gamma
        consistent = solution.t > 1.0 or value >= gamma * (1.0 - _CONSISTENCY)
        if solution.outcome is SolveOutcome.SOLVED and consistent:
            failures, last_failed = 0, None
            points.append((float(gamma), solution.t))
            if solution.t_lower is not None and solution.t_lower > 1.0 and gamma > 0:
                bound = gamma / solution.t_lower
                hi = bound if hi is None else min(hi, bound)
        else:
            failures += 1
            last_failed = float(gamma)
        return solution

    if lo <= 0.0 and probe is not None and probe > 0.0 and not deadline.expired():
        run(float(probe))
    if lo <= 0.0:
        if deadline.expired():
            return result(Status.TIME_LIMIT, "time limit reached before the first solve")
        first = run(0.0)
        if first.outcome is SolveOutcome.SOLVED and first.t_lower is not None and first.t_lower > 1.0:
            hi = 0.0
            return result(Status.INFEASIBLE,
                          f"the robustness row alone (gamma = 0) peaks at >= {first.t_lower:.6g} > 1 "
                          "on the grid for these poles")
        if first.outcome is not SolveOutcome.SOLVED and y_best is None:
            return result(Status.STALLED,
                          f"the robustness-only solve (gamma = 0) failed: {first.solver_status}")
    width = math.inf if hi is None else hi - lo
    stagnant = 0
    while True:
        if hi is not None and hi - lo <= tol * hi:
            return result(Status.CONVERGED, "")
        if len(gammas) >= settings.max_solves:
            return result(Status.ITERATION_LIMIT, f"max_solves={settings.max_solves} reached")
        if failures >= settings.max_failures:
            return result(Status.STALLED, f"{failures} consecutive unusable solves ({outcomes[-1]})")
        if deadline.expired():
            return result(Status.TIME_LIMIT, f"time limit of {deadline.time_limit} s reached")
        if lo <= 0.0:
            return result(Status.STALLED, "no filter meeting the robustness bound was found")
        # Dekker-style safeguard: bisect when two model steps in a row failed to
        # halve the bracket.
        bisect = stagnant >= 2
        run(_next_gamma(lo, hi, points, last_failed, settings, bisect))
        new_width = math.inf if hi is None else hi - lo
        stagnant = 0 if bisect or new_width <= 0.5 * width else stagnant + 1
        width = new_width


def _next_gamma(lo: float, hi: float | None, points: list[tuple[float, float]],
                last_failed: float | None, settings: GammaSearchSettings,
                bisect: bool) -> float:
    """The next gamma to solve for (model step with safeguards)."""
    tol = settings.tolerance
    top = hi if hi is not None else lo * settings.expansion
    if bisect and hi is not None:
        return math.sqrt(lo * hi)
    if last_failed is not None:
        # after an unusable solve: bisect towards it (it is not a bound)
        top = min(top, last_failed)
        return math.sqrt(lo * top) if top > lo else lo * (1.0 + tol)
    measured = [p for p in points if p[1] > 0]
    feasible = sorted(p for p in measured if p[1] <= 1.0)
    infeasible = sorted(p for p in measured if p[1] > 1.0)
    if feasible and infeasible:
        root = _secant(feasible[-1], infeasible[0])
    elif len(measured) >= 2:
        near = sorted(measured, key=lambda p: abs(math.log(p[1])))[:2]
        root = _secant(near[0], near[1])
    elif measured and measured[0][0] > 0:
        root = _secant(measured[0], None)
    else:
        return math.sqrt(lo * top) if hi is not None else top
    # nudge towards the looser end so the next solve tightens it
    if hi is None or hi - root > root - lo:
        root *= 1.0 + tol / 4.0
    else:
        root *= 1.0 - tol / 4.0
    if hi is None:
        return min(max(root, lo * (1.0 + tol)), top)
    inset = 0.25 * tol * hi
    if hi - lo <= 2.0 * inset:
        return 0.5 * (lo + hi)
    return min(max(root, lo + inset), hi - inset)

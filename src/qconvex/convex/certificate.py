"""Fixed-pole design of (29) with a continuous-frequency certificate (grid refinement).

Notes
-----
A filter that meets (29) on a grid can violate it between grid points.  The fixed
-pole design therefore runs a cutting-plane loop over three sets of frequencies:

1. the **active grid**, on which the cone programs are solved: it starts as a
   coarse subset (``initial_points`` log-spaced points of the base grid, plus the
   weights' corners and the pole magnitudes) because only a handful of frequencies
   are active at the optimum (a gridded min-max problem in p variables is decided
   by at most p + 1 of its constraints, and measured: a few dozen of 1000);
2. the **base grid** (``grid_points`` log-spaced points, 1000 by default, or the
   user's grid): after each gamma search the best filter is checked on it with
   numpy, and the local minima of the admissible-gamma ratio that fall below the
   gridded gamma by more than the tolerance are added to the active grid;
3. **fine windows** (numpy): around each local minimum of the ratio on the base
   grid, 24 log-spaced points between its neighbours; minima there that fall below
   the gridded gamma are added without calling the evaluator (skipped in the last
   round, which must end with a verified filter);
4. **continuous frequency**: the filter is then verified with the exact evaluator
   (:func:`qconvex.evaluate`, Hamiltonian method).  If the verified gamma is below
   the gridded one by more than ``certificate_tolerance``, the evaluator's binding
   frequency and the continuous minima found between base-grid points are added,
   and the search resumes from the bracket it had (adding frequencies can only
   lower the optimum, so the upper bound stays valid, and the previous filter's
   gamma on the larger grid is the new lower bound).

The loop ends when the verified gamma is within the tolerance of the gridded one.
For frequency-data weights the problem exists only at the data frequencies: the
base grid is the data grid, step 3 is skipped and the result is marked uncertified.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..evaluation import Evaluation, candidate_evaluation
from ..errors import SolverError
from ..domains import domain_of
from ..limits import Deadline
from ..problem import StackedProblem
from ..qfilter import FilterCoefficients
from ..results import Status
from .frequency_data import AffineRows, affine_rows, apply_step
from .direct import ProgramCache, maximise_gamma
from .gamma_search import GammaSearchSettings
from .parametrization import ScaledFilter
from .socp import SolverSettings

__all__ = ["FixedPoleSettings", "FixedPoleResult", "design_fixed_poles", "base_grid"]

#: Points per refinement window when continuous minima are sought between base points.
_WINDOW_POINTS = 24
#: Zoom stages of each window around its best point (each narrows it 11.5-fold).
_WINDOW_ZOOMS = 3
#: Relative spacing of the neighbours added with each cut (:func:`cluster`).
_CLUSTER_SPACING = 2e-3


@dataclass(frozen=True)
class FixedPoleSettings:
    """Options of the certified fixed-pole design.

    Attributes
    ----------
    cone_form : {"stacked", "separate"}
        One cone per frequency for the stacked norm of (29), or separate cones for
        |W_TD Q| <= 1 and gamma |W_C (1 - Q)| <= 1.
    grid_points : int
        Size of the base grid when no grid is given.
    grid_decades : float
        Margin of the base grid beyond the weights' characteristic frequencies.
    grid : tuple of float or None
        A user base grid (validated against the problem).
    initial_points : int
        Log-spaced base points in the first active grid.
    certificate_tolerance : float
        Relative gap allowed between the verified and the gridded gamma.
    max_refinements : int
        Bound on the refinement rounds.
    max_added : int
        Most frequencies added per round.
    search : GammaSearchSettings
        Tolerance and limits of each gamma search.
    solver : SolverSettings
        Limits of each cone solve.
    screen : bool
        Screening only: the refinement stops at the base grid and its fine windows
        (numpy), without the continuous evaluator; ``verified_gamma`` is then the
        smallest gamma found on them (an upper bound on the filter's certified gamma)
        and ``certified`` is False.  For ranking the candidates of a search before the
        few that can win are certified.
    """

    cone_form: str = "stacked"
    grid_points: int = 1000
    grid_decades: float = 3.0
    grid: tuple[float, ...] | None = None
    initial_points: int = 40
    certificate_tolerance: float = 1e-3
    max_refinements: int = 30
    max_added: int = 8
    search: GammaSearchSettings = GammaSearchSettings()
    solver: SolverSettings = SolverSettings()
    screen: bool = False


@dataclass(frozen=True)
class FixedPoleResult:
    """A certified fixed-pole design.

    Attributes
    ----------
    filter : ScaledFilter
        The best filter (highest verified gamma).
    coefficients : FilterCoefficients or None
        The same, assembled with :func:`qconvex.make_q_filter` (None when no filter
        passed the base-grid check: then ``verified_gamma`` is 0).
    verified_gamma : float
        Its gamma on continuous frequency (for the chosen cone form; at the data
        frequencies for frequency-data weights).
    gridded_gamma : float
        Its gamma on the final active grid (the solver's own figure).
    upper : float or None
        Certified upper bound on the fixed-pole optimum (from the duals).
    active_grid : ndarray
        The final active grid (rad/s).
    base_grid_size : int
        Size of the base grid.
    n_solves, n_iterations, n_refinements : int
        Cone solves, interior-point iterations, refinement rounds.
    status : Status
        How it ended.
    message : str
        Details.
    certified : bool
        False for frequency-data weights (no continuous check exists).
    outcomes : tuple of str
        The status of every cone solve.
    """

    filter: ScaledFilter
    coefficients: FilterCoefficients | None
    verified_gamma: float
    gridded_gamma: float
    upper: float | None
    active_grid: NDArray[np.float64]
    base_grid_size: int
    n_solves: int
    n_iterations: int
    n_refinements: int
    status: Status
    message: str
    certified: bool
    outcomes: tuple[str, ...] = ()


def base_grid(problem: StackedProblem, settings: FixedPoleSettings,
              poles: ArrayLike = ()) -> NDArray[np.float64]:
    """The base grid: the data frequencies, the user's grid, or a log grid with the poles."""
    domain = domain_of(problem)
    data = problem.data_frequencies()
    if data is not None:
        return data if settings.grid is None else domain.validate_grid(problem, settings.grid)
    if settings.grid is not None:
        return domain.validate_grid(problem, settings.grid)
    magnitudes = np.abs(np.asarray(poles, dtype=complex))
    return domain.frequency_grid(problem, settings.grid_points, settings.grid_decades, include=magnitudes)


def continuous_gamma(problem: StackedProblem, coefficients: FilterCoefficients,
                     cone_form: str) -> tuple[float, list[float], Evaluation | None]:
    """The verified gamma of a cone form and the frequencies that bind it.

    A candidate the evaluator cannot verify (SolverError: inconsistent norms on an
    ill-conditioned realisation) counts as gamma 0, with no binding frequency and
    no evaluation.
    """
    try:
        evaluation = candidate_evaluation(problem, coefficients)
    except SolverError:
        return 0.0, [], None
    if cone_form == "stacked":
        value = evaluation.gamma
        binding = [evaluation.binding_frequency]
    else:
        feasible = evaluation.stable and evaluation.robustness_norm < 1.0
        value = 1.0 / evaluation.performance_norm if feasible and evaluation.performance_norm > 0 else 0.0
        binding = [evaluation.robustness_peak_frequency if not feasible
                   else evaluation.performance_peak_frequency]
    if not evaluation.stable:
        binding = []
    return value, [b for b in binding if b is not None], evaluation


def local_minima(values: NDArray[np.float64], threshold: float, limit: int) -> NDArray[np.int64]:
    """Indices of local minima of ``values`` below ``threshold``, most violated first."""
    if values.size == 0:
        return np.zeros(0, dtype=int)
    padded = np.concatenate([[np.inf], values, [np.inf]])
    minima = np.flatnonzero((padded[1:-1] <= padded[:-2]) & (padded[1:-1] <= padded[2:])
                            & (values < threshold))
    order = np.argsort(values[minima])
    return minima[order][:limit]


def window_minima(problem: StackedProblem, current: ScaledFilter, grid: NDArray,
                   centres: NDArray[np.int64], cone_form: str) -> tuple[NDArray, NDArray]:
    """Minima of the ratio on fine windows around the given base-grid indices.

    Each window (``_WINDOW_POINTS`` log-spaced points between the neighbours of its
    centre) is sampled, then ``_WINDOW_ZOOMS`` times again around its best point over
    two of its steps, all windows in one vectorised evaluation per stage: a dip
    narrower than the window's step (a lightly damped plant mode) is located before
    the exact evaluator is asked (measured on the two-inertia joint, Omega(6, 2, 1),
    binomial poles: the one-level windows missed the dip at 111.8 rad/s three times,
    each time found by the evaluator, 8 refinement rounds and 3 evaluations).
    """
    low = grid[np.maximum(centres - 1, 0)]
    high = grid[np.minimum(centres + 1, grid.size - 1)]
    fractions = np.linspace(0.0, 1.0, _WINDOW_POINTS)
    index = np.arange(centres.size)
    log_low, span = np.log(low), np.log(high / low)
    best_w, best_r = np.full(centres.size, np.nan), np.full(centres.size, np.inf)
    for _ in range(_WINDOW_ZOOMS + 1):
        windows = np.exp(log_low[:, None] + span[:, None] * fractions[None, :])
        rows = affine_rows(problem, current, windows.ravel())
        ratios = rows.ratios(np.zeros(rows.n_variables), cone_form).reshape(windows.shape)
        best = np.argmin(ratios, axis=1)
        better = ratios[index, best] < best_r
        best_w = np.where(better, windows[index, best], best_w)
        best_r = np.where(better, ratios[index, best], best_r)
        step = span / (_WINDOW_POINTS - 1)
        log_low, span = np.log(windows[index, best]) - step, 2.0 * step
    return best_w, best_r


#: A binding limit at infinite frequency is also cut this far beyond the base grid:
#: the solver puts the bound at the cut to within its tolerance, and a decade beyond
#: the grid is not close enough to the limit (measured on the two-inertia joint,
#: Omega(5, 2, 1), at the poles of the default design: |W_TD Q| = 1 - 4.8e-10 at the
#: decade cut and 1 + 3.6e-9 at infinite frequency, so no verified filter; the gap
#: to the limit falls like 1 / w^2, 4e-15 at this factor).
FAR_CUT_FACTOR = 1e4


def shortfall_cuts(problem: StackedProblem, candidate: ScaledFilter, grid: NDArray[np.float64],
                   ratios: NDArray[np.float64], binding: list[float], threshold: float,
                   settings: FixedPoleSettings) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The frequencies to add after a continuous verification fell short of ``threshold``.

    Returns (the evaluator's finite binding frequencies, with a decade and
    ``FAR_CUT_FACTOR`` beyond ``grid`` for a binding limit at infinite frequency; the
    minima of the fine windows around the base grid's minima, ``ratios`` being the
    candidate's on ``grid``, that fall below the threshold).
    """
    centres = local_minima(ratios, np.inf, settings.max_added)
    window_w, window_r = window_minima(problem, candidate, grid, centres, settings.cone_form)
    exact = [w for w in binding if math.isfinite(w) and w > 0]
    if any(math.isinf(w) for w in binding):
        exact += [float(grid[-1] * 10.0), float(grid[-1] * FAR_CUT_FACTOR)]
    return np.asarray(exact, dtype=float), window_w[window_r < threshold]


def cluster(frequencies: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each frequency with neighbours at relative distances +-``_CLUSTER_SPACING``.

    A cut at a dip of the ratio alone lets the next solve move the dip beside it:
    measured on the two-inertia joint, Omega(6, 2, 1), binomial poles, the dip at
    111.8 rad/s (a lightly damped mode) took six rounds of one cut each.
    """
    if frequencies.size == 0:
        return frequencies
    factors = np.array([1.0 / (1.0 + _CLUSTER_SPACING), 1.0, 1.0 + _CLUSTER_SPACING])
    return (frequencies[:, None] * factors[None, :]).ravel()


def _fixed_filter(problem: StackedProblem, start: ScaledFilter, cone_form: str,
                  omega: NDArray[np.float64]) -> FixedPoleResult:
    """n = k + q: the poles fix the whole filter (no free numerator coefficient).

    The fallback of :func:`design_fixed_poles` when the cone program failed on such a
    filter (Clarabel ended one-variable solves ``AlmostSolved`` for an improper W_TD
    with gain 7e7 s^2, found by the thorough property profile): the filter is
    evaluated exactly, and its verified gamma is both the lower and the upper end.
    """
    coefficients = start.coefficients()
    verified, _, evaluation = continuous_gamma(problem, coefficients, cone_form)
    common = dict(filter=start, gridded_gamma=verified, active_grid=np.zeros(0),
                  base_grid_size=int(omega.size), n_solves=0, n_iterations=0, n_refinements=0,
                  certified=True)
    if evaluation is None:
        return FixedPoleResult(coefficients=None, verified_gamma=0.0, upper=None,
                               status=Status.STALLED, message=(
                                   "the fixed filter (no free numerator coefficient) could not "
                                   "be verified"), **common)
    if verified <= 0.0:
        return FixedPoleResult(coefficients=None, verified_gamma=0.0, upper=0.0,
                               status=Status.INFEASIBLE, message=(
                                   f"the poles fix the whole filter (n = k + q) and its "
                                   f"||{problem.ROW_LABELS[1]}||_inf = "
                                   f"{evaluation.robustness_norm:.6g} >= 1"), **common)
    upper = evaluation.gamma_upper if cone_form == "stacked" else verified
    return FixedPoleResult(coefficients=coefficients, verified_gamma=verified, upper=upper,
                           status=Status.CONVERGED,
                           message="the poles fix the whole filter (n = k + q): evaluated exactly",
                           **common)


def design_fixed_poles(
    problem: StackedProblem,
    denominator: ScaledFilter,
    settings: FixedPoleSettings,
    deadline: Deadline,
    grid: NDArray[np.float64] | None = None,
    active: ArrayLike = (),
) -> FixedPoleResult:
    """Certified fixed-pole SOCP design of (29) (see the module notes).

    Parameters
    ----------
    problem : StackedProblem
        W_C and W_TD.
    denominator : ScaledFilter
        The fixed denominator N (its free numerator is ignored).
    settings : FixedPoleSettings
        Options.
    deadline : Deadline
        Wall-clock budget.
    grid : ndarray, optional
        The base grid (default :func:`base_grid`).
    active : array_like, optional
        Frequencies to include in the first active grid (e.g. from an earlier
        design).

    Returns
    -------
    FixedPoleResult
        ``status`` is CONVERGED, INFEASIBLE (robustness bound infeasible for these
        poles: ``verified_gamma`` is 0), ITERATION_LIMIT, TIME_LIMIT or STALLED.
    """
    structure = denominator.structure
    start = ScaledFilter(structure, denominator.frequency_scale, denominator.denominator,
                         np.zeros(structure.free_coefficients))
    cone_form = settings.cone_form
    certify = not problem.is_frequency_data
    continuous = certify and not settings.screen
    if not domain_of(problem).is_stable(start.poles()):
        # only possible in a domain whose stable region is bounded (a sampled problem's
        # delta-disc, e.g. a family bandwidth beyond 2 / Ts): no filter to design
        return FixedPoleResult(
            filter=start, coefficients=None, verified_gamma=0.0, gridded_gamma=0.0, upper=None,
            active_grid=np.zeros(0), base_grid_size=0, n_solves=0, n_iterations=0,
            n_refinements=0, status=Status.INFEASIBLE,
            message="the fixed poles are not stable in the problem's domain", certified=certify,
        )
    omega = base_grid(problem, settings, start.poles()) if grid is None else grid
    base = affine_rows(problem, start, omega)
    transform = base.conditioning_transform()
    base_t = base.transformed(transform)
    picks = np.unique(np.linspace(0, omega.size - 1, min(settings.initial_points, omega.size)).astype(int))
    marks = np.concatenate([problem.characteristic_frequencies(), np.abs(start.poles()),
                            np.asarray(active, dtype=float).ravel()])
    marks = marks[np.isfinite(marks) & (marks > 0)]
    if problem.is_frequency_data:
        near = np.clip(np.searchsorted(omega, marks), 0, omega.size - 1)
        frequencies = omega[np.unique(np.concatenate([picks, near]))]
    else:
        frequencies = np.unique(np.concatenate([omega[picks], marks]))

    def rows_at(freqs: NDArray) -> AffineRows:
        return affine_rows(problem, start, freqs).transformed(transform)

    def to_filter(y: NDArray) -> ScaledFilter:
        return apply_step(start, transform @ y, free_denominator=False)

    lower, best_y, upper = 0.0, None, None
    n_solves = n_iterations = 0
    outcomes: list[str] = []
    best: tuple[float, float, ScaledFilter, FilterCoefficients] | None = None
    status, message = Status.ITERATION_LIMIT, f"max_refinements={settings.max_refinements} reached"
    rounds = 0
    tol = settings.certificate_tolerance
    cache = ProgramCache()
    for rounds in range(1, settings.max_refinements + 1):
        active_rows = rows_at(frequencies)
        probe = lower * (1.0 - tol)
        if best_y is not None:
            lower = active_rows.achieved_gamma(best_y, cone_form)
        search = maximise_gamma(active_rows, settings.solver, settings.search, cone_form,
                                deadline, lower=lower, best=best_y, upper=upper, probe=probe,
                                cache=cache)
        n_solves += search.n_solves
        n_iterations += search.n_iterations
        outcomes += search.outcomes
        upper, best_y, lower = search.upper, search.best, search.lower
        if search.status is Status.INFEASIBLE:
            status, message = Status.INFEASIBLE, search.message
            break
        if best_y is None or lower <= 0.0:
            status, message = search.status, search.message or "no feasible filter found"
            break
        # base-grid check (numpy)
        ratios = base_t.ratios(best_y, cone_form)
        threshold = lower * (1.0 - tol)
        worst = local_minima(ratios, threshold, settings.max_added)
        new = omega[worst]
        candidate = to_filter(best_y)
        coefficients = candidate.coefficients()
        gridded = lower
        if new.size == 0 and certify and rounds < settings.max_refinements:
            # finer windows around the base grid's minima first (numpy): a violation
            # there is found without the exact evaluator (not in the last round, which
            # must end with a verified filter)
            centres = local_minima(ratios, np.inf, settings.max_added)
            window_w, window_r = window_minima(problem, candidate, omega, centres, cone_form)
            new = cluster(window_w[window_r < threshold])
        if new.size == 0 and certify and not continuous:
            # screening: the last round's windows are checked too, not certified
            centres = local_minima(ratios, np.inf, settings.max_added)
            _, window_r = window_minima(problem, candidate, omega, centres, cone_form)
            screened = min(float(np.min(ratios)), float(np.min(window_r, initial=np.inf)))
            if best is None or screened > best[0]:
                best = (screened, gridded, candidate, coefficients)
            status, message = search.status, search.message or "screened on the base grid"
            break
        if new.size == 0:
            if continuous:
                verified, binding, _ = continuous_gamma(problem, coefficients, cone_form)
            else:
                verified, binding = float(np.min(ratios)), []
            if best is None or verified > best[0]:
                best = (verified, gridded, candidate, coefficients)
            if verified >= threshold or not certify:
                status = search.status
                message = search.message
                break
            exact, windows = shortfall_cuts(problem, candidate, omega, ratios, binding,
                                            threshold, settings)
            new = np.concatenate([exact, cluster(windows)])
        if deadline.expired():
            status, message = Status.TIME_LIMIT, f"time limit of {deadline.time_limit} s reached"
            break
        if search.status in (Status.STALLED, Status.TIME_LIMIT):
            status, message = search.status, search.message
            break
        grown = np.unique(np.concatenate([frequencies, new]))
        if grown.size == frequencies.size:
            status, message = Status.STALLED, "refinement added no new frequency"
            break
        frequencies = grown
    if best is None:
        candidate = to_filter(best_y) if best_y is not None else start
        best = (0.0, lower, candidate, None)
        if status is Status.CONVERGED:
            status = Status.STALLED
    verified, gridded, candidate, coefficients = best
    if structure.free_coefficients == 0 and continuous and coefficients is None \
            and status is Status.STALLED:
        # the poles fix the whole filter: a failed cone solve says nothing about it
        # (Clarabel AlmostSolved on a one-variable program, a case the property tests found), the
        # exact evaluation does.  Only as a fallback: the cone solution's grid and
        # duals feed the pole search (measured: using the shortcut always cut the
        # closed-loop socp (20) design at Omega(3, 2, 1) from 570 to 72)
        exact = _fixed_filter(problem, start, cone_form, omega)
        return dataclasses.replace(exact, n_solves=n_solves, n_iterations=n_iterations,
                                   outcomes=tuple(outcomes))
    return FixedPoleResult(
        filter=candidate, coefficients=coefficients, verified_gamma=verified,
        gridded_gamma=gridded, upper=upper, active_grid=frequencies, base_grid_size=int(omega.size),
        n_solves=n_solves, n_iterations=n_iterations, n_refinements=rounds, status=status,
        message=message, certified=continuous, outcomes=tuple(outcomes),
    )


"""The gridded (29) for fixed poles as one cone program: maximise gamma directly.

Notes
-----
For rows u(y), v(y) affine in the coordinates y (fixed poles: rho = 1, see
:mod:`.frequency_data`) the stacked constraint of (29) at a grid frequency,
gamma^2 |u_j|^2 + |v_j|^2 <= 1, reads with tau = 1 / gamma^2

    |u_j(y)|^2 / tau + |v_j(y)|^2 <= 1,

and the left side is jointly convex in (y, tau) for tau > 0 (a quadratic-over-linear
function plus a convex quadratic).  Maximising gamma is therefore the convex program
"minimise tau", without the search over gamma of :mod:`.gamma_search`.  With one
split variable s_j per frequency it is a second-order cone program:

    minimise tau  subject to  |u_j|^2 <= s_j tau     (|| (2 u_j, s_j - tau) || <= s_j + tau),
                              |v_j|^2 <= 1 - s_j     (|| (2 v_j, s_j) ||      <= 2 - s_j),

two 4-cones per frequency.  The separate cone form (|v_j| <= 1, gamma |u_j| <= 1) is
"minimise sigma = 1 / gamma subject to |u_j| <= sigma, |v_j| <= 1", two 3-cones per
frequency.  An optional ball ||S y|| <= r (the trust region of the pole search)
keeps the program convex.

The variable is scaled, u -> g0 u with g0 a guess of the optimum, so that tau (or
sigma) is near 1 where Clarabel's absolute tolerances act; a solve whose optimum
lands far from 1 is repeated once with g0 at the optimum found.

Measured on the built-in cases (two-inertia joint, Omega(5, 2, 1), 58 frequencies):
one solve of this program takes 2.2 ms (16 interior-point iterations) where the
gamma search on the peak program of :mod:`.socp` needs 5 solves of 1.0 ms on average
for a 1e-3 bracket (1e-4 in the pole search: 6-8), and it returns the optimum to the
solver's accuracy.

Measured against the alternatives for the data changing between solves (peak program
at fixed gamma, J = 80 frequencies, p = 3, machine under load, cpu time): a cvxpy
problem with gamma as a ``Parameter``, compiled once (103 ms), re-solves in 7.0 ms; a
fresh Clarabel solver in 3.2 ms; Clarabel's in-place ``update`` of A and b in 2.0 ms;
this program, which replaces the whole gamma search, in 4.4 ms.

Nothing returned relies on the solver beyond its "Solved" status: the lower end is
the gamma that the primal filter achieves on the grid (:meth:`AffineRows.achieved_gamma`),
the upper end comes from the dual objective (a lower bound on tau*).  A solve that
ends otherwise (infeasible on the grid, inaccurate, failed) is reported as such and
the callers fall back to the gamma search (:func:`maximise_gamma`), which never asks
the solver to prove a program empty.

References
----------
.. [1] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, sections 3.1.5 (quadratic-over-linear), 4.4.2 (second-order cone
   programs) and 5 (duality).
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import math
from typing import Callable

import clarabel
import numpy as np
import scipy.sparse
from numpy.typing import NDArray

from ..limits import Deadline
from ..results import Status
from .frequency_data import AffineRows
from .gamma_search import GammaSearchResult, GammaSearchSettings, search_gamma
from .socp import PeakSolution, SolverSettings, solve_peak

__all__ = ["solve_max_gamma", "maximise_gamma", "ProgramCache", "RESCALE_RANGE"]

#: A scaled optimum tau (or sigma) outside this range is solved again with the scale
#: at the optimum found: Clarabel's absolute gap and feasibility tolerances (1e-8)
#: would otherwise be coarse relative to tau (measured: g0 = 1 on the two-inertia
#: joint, gamma 1456, puts tau at 5e-7 and the gap criterion at 2 % of it).
RESCALE_RANGE = (0.1, 10.0)
#: Solves of one program at most (the first and one or two rescaled repeats).
MAX_RESCALES = 3
#: Clarabel's gap and feasibility tolerance for this program (the peak program's
#: 1e-8 is kept where it is tighter).  Measured on the two-inertia joint, Omega(5, 2, 1),
#: 58 frequencies, scales 300-1300: at 1e-8 most solves end AlmostSolved after 15-18
#: iterations (the split variables make the program degenerate at the optimum), at
#: 1e-7 some do; at 1e-6 all end Solved in 9-14 iterations and the primal filter
#: achieves the optimum to 1e-7 relative, the dual objective bounds it within 2e-7
#: (the gamma searches it replaces stop at a 1e-3 or 1e-4 bracket).
DIRECT_TOLERANCE = 1e-6
#: The bound 1 of (29) is tightened to 1 - this for a second solve when the primal
#: filter of the first, feasible only to the solver's tolerance, exceeds |W_TD Q| = 1
#: on the grid (and so achieves no gamma there) or falls short of the program's
#: gamma by more than ``SHORTFALL``: measured on the two-inertia joint, Omega(5, 2, 1),
#: 35 of 334 programs of a default design, where |W_TD Q| binds at high frequency.
FEASIBILITY_MARGIN = 1e-5
#: Relative shortfall of the achieved gamma below the program's own figure that
#: asks for the tightened solve.
SHORTFALL = 1e-4
#: Relative margin added to the dual bound: the dual point is feasible only to the
#: solver's tolerance, so its objective bounds the optimum up to about that much.
DUAL_MARGIN = 1e-5


def _settings(settings: SolverSettings, time_limit: float | None) -> clarabel.DefaultSettings:
    solver_settings = clarabel.DefaultSettings()
    solver_settings.verbose = False
    solver_settings.max_iter = settings.max_iterations
    limit = settings.time_limit if time_limit is None else min(settings.time_limit, time_limit)
    solver_settings.time_limit = max(limit, 1e-3)
    tolerance = max(settings.tolerance, DIRECT_TOLERANCE)
    solver_settings.tol_gap_rel = tolerance
    solver_settings.tol_gap_abs = tolerance
    solver_settings.tol_feas = tolerance
    solver_settings.equilibrate_enable = settings.equilibrate
    # a fixed pattern, so that a solver can take new data in place (ProgramCache)
    solver_settings.presolve_enable = False
    solver_settings.input_sparse_dropzeros = False
    return solver_settings


class ProgramCache:
    """A Clarabel solver kept for the next program of the same sparsity pattern.

    Clarabel's ``DefaultSolver.update`` replaces the data (the values of A, b and
    the settings) of a solver built with presolve off and zeros kept, and skips its
    set-up (the symbolic factorisation of the KKT matrix).  The stacked program's
    pattern depends only on (J, p, the ball's size), so the successive programs of
    one grid (rescaled or tightened repeats, trust-region model steps at the same
    point) share it.  Measured: the solution is the same bit for bit as a fresh
    solve's; 2.48 ms against 2.76 ms a solve (J = 80, p = 3).  Owned by one search;
    there is no module-level state.
    """

    def __init__(self) -> None:
        self._key: tuple | None = None
        self._solver: clarabel.DefaultSolver | None = None

    def solve(self, program: tuple, settings: clarabel.DefaultSettings, key: tuple | None):
        """Solve ``program`` = (P, q, A, b, cones), in place when ``key`` matches the last."""
        P, q, A, b, cones = program
        if key is not None and key == self._key and self._solver is not None:
            self._solver.update(A=A.data, b=b, settings=settings)
        else:
            self._solver = clarabel.DefaultSolver(P, q, A, b, cones, settings)
            self._key = key
        return self._solver.solve()


def _program(rows: AffineRows, scale: float, cone_form: str,
             ball: tuple[NDArray[np.float64], float] | None, margin: float = 0.0,
             dense: bool = False):
    """(P, q, A, b, cones) of the module notes; ``margin`` > 0 tightens the bound 1 of
    (29) to 1 - margin (both rows divided by sqrt(1 - margin), resp. 1 - margin).

    The stacked form is assembled column by column in compressed sparse column form
    (:func:`_stacked_program`); ``dense`` assembles it from dense blocks instead (the
    reference the tests compare it with)."""
    J, p = rows.size, rows.n_variables
    shrink = 1.0 / (math.sqrt(1.0 - margin) if cone_form == "stacked" else 1.0 - margin)
    U, V = scale * shrink * rows.performance_matrix, shrink * rows.robustness_matrix
    u, v = scale * shrink * rows.performance, shrink * rows.robustness
    index = np.arange(J)
    if cone_form == "stacked" and not dense:
        return _stacked_program(U, V, u, v, ball)
    if cone_form == "stacked":
        nx = 1 + p + J
        split = 1 + p + index
        first = np.zeros((J, 4, nx))
        first_b = np.zeros((J, 4))
        first[:, 0, 0] = -1.0
        first[index, 0, split] = -1.0
        first[:, 1, 1:1 + p] = -2.0 * U.real
        first[:, 2, 1:1 + p] = -2.0 * U.imag
        first_b[:, 1], first_b[:, 2] = 2.0 * u.real, 2.0 * u.imag
        first[:, 3, 0] = 1.0
        first[index, 3, split] = -1.0
        second = np.zeros((J, 4, nx))
        second_b = np.zeros((J, 4))
        second[index, 0, split] = 1.0
        second_b[:, 0] = 2.0
        second[:, 1, 1:1 + p] = -2.0 * V.real
        second[:, 2, 1:1 + p] = -2.0 * V.imag
        second_b[:, 1], second_b[:, 2] = 2.0 * v.real, 2.0 * v.imag
        second[index, 3, split] = -1.0
        blocks = [np.concatenate([first, second], axis=1).reshape(8 * J, nx)]
        vectors = [np.concatenate([first_b, second_b], axis=1).reshape(8 * J)]
        cones = [clarabel.SecondOrderConeT(4)] * (2 * J)
    else:
        nx = 1 + p
        first = np.zeros((J, 3, nx))
        first_b = np.zeros((J, 3))
        first[:, 0, 0] = -1.0
        first[:, 1, 1:] = -U.real
        first[:, 2, 1:] = -U.imag
        first_b[:, 1], first_b[:, 2] = u.real, u.imag
        second = np.zeros((J, 3, nx))
        second_b = np.zeros((J, 3))
        second_b[:, 0] = 1.0
        second[:, 1, 1:] = -V.real
        second[:, 2, 1:] = -V.imag
        second_b[:, 1], second_b[:, 2] = v.real, v.imag
        blocks = [np.concatenate([first, second], axis=1).reshape(6 * J, nx)]
        vectors = [np.concatenate([first_b, second_b], axis=1).reshape(6 * J)]
        cones = [clarabel.SecondOrderConeT(3)] * (2 * J)
    if ball is not None:
        shape, radius = ball
        a = np.zeros((shape.shape[0] + 1, nx))
        a[1:, 1:1 + p] = -shape
        b = np.zeros(shape.shape[0] + 1)
        b[0] = radius
        blocks.append(a)
        vectors.append(b)
        cones = cones + [clarabel.SecondOrderConeT(shape.shape[0] + 1)]
    q_vector = np.zeros(nx)
    q_vector[0] = 1.0
    return (scipy.sparse.csc_matrix((nx, nx)), q_vector,
            scipy.sparse.csc_matrix(np.vstack(blocks)), np.concatenate(vectors), cones)


def _stacked_program(U: NDArray, V: NDArray, u: NDArray, v: NDArray,
                     ball: tuple[NDArray[np.float64], float] | None):
    """The stacked program's (P, q, A, b, cones), A built directly in CSC form.

    Variables (tau, y_1..y_p, s_1..s_J); rows 8 j .. 8 j + 7 hold the two 4-cones of
    frequency j, then the ball.  Every entry of the pattern is stored, zeros
    included, so the pattern depends only on (J, p, ball) (measured: 0.25 ms against
    0.8 ms for the dense blocks and their conversion at J = 60).
    """
    J, p = U.shape
    rows8 = 8 * np.arange(J)
    m = 0 if ball is None else ball[0].shape[0]
    n_rows = 8 * J + (m + 1 if ball is not None else 0)
    # tau: rows 8j (-1) and 8j + 3 (+1)
    tau_rows = np.stack([rows8, rows8 + 3], axis=1).ravel()
    tau_data = np.tile([-1.0, 1.0], J)
    # y_k: rows 8j + 1, 2 (-2 U) and 8j + 5, 6 (-2 V), then the ball rows
    y_rows = np.stack([rows8 + 1, rows8 + 2, rows8 + 5, rows8 + 6], axis=1).ravel()
    y_data = -2.0 * np.stack([U.real, U.imag, V.real, V.imag], axis=1)  # (J, 4, p)
    y_data = np.transpose(y_data, (2, 0, 1)).reshape(p, 4 * J)
    if ball is not None:
        y_rows = np.concatenate([y_rows, 8 * J + 1 + np.arange(m)])
        y_data = np.hstack([y_data, -np.asarray(ball[0], dtype=float).T])
    # s_j: rows 8j (-1), 8j + 3 (-1), 8j + 4 (+1), 8j + 7 (-1)
    s_rows = np.stack([rows8, rows8 + 3, rows8 + 4, rows8 + 7], axis=1).ravel()
    s_data = np.tile([-1.0, -1.0, 1.0, -1.0], J)
    per_y = y_rows.size
    indices = np.concatenate([tau_rows, np.tile(y_rows, p), s_rows])
    data = np.concatenate([tau_data, y_data.ravel(), s_data])
    indptr = np.concatenate([[0, 2 * J], 2 * J + per_y * np.arange(1, p + 1),
                             2 * J + per_y * p + 4 * np.arange(1, J + 1)])
    nx = 1 + p + J
    A = scipy.sparse.csc_matrix((data, indices.astype(np.int64), indptr.astype(np.int64)),
                                shape=(n_rows, nx))
    b = np.zeros(n_rows)
    b[rows8 + 1], b[rows8 + 2] = 2.0 * u.real, 2.0 * u.imag
    b[rows8 + 4] = 2.0
    b[rows8 + 5], b[rows8 + 6] = 2.0 * v.real, 2.0 * v.imag
    cones = [clarabel.SecondOrderConeT(4)] * (2 * J)
    if ball is not None:
        b[8 * J] = ball[1]
        cones = cones + [clarabel.SecondOrderConeT(m + 1)]
    q_vector = np.zeros(nx)
    q_vector[0] = 1.0
    return scipy.sparse.csc_matrix((nx, nx)), q_vector, A, b, cones


def _gamma_of(objective: float, scale: float, cone_form: str) -> float:
    """gamma from the scaled objective tau (stacked) or sigma (separate)."""
    if not objective > 0.0:
        return math.inf
    return scale / (math.sqrt(objective) if cone_form == "stacked" else objective)


def solve_max_gamma(
    rows: AffineRows,
    settings: SolverSettings,
    cone_form: str,
    deadline: Deadline,
    scale: float | None = None,
    ball: tuple[NDArray[np.float64], float] | None = None,
    cache: ProgramCache | None = None,
) -> GammaSearchResult:
    """The largest gamma of the gridded (29) for fixed poles, by one cone program.

    Parameters
    ----------
    rows : AffineRows
        Fixed-pole rows (rho = 1) in well-conditioned coordinates y.
    settings : SolverSettings
        Limits and tolerances of each Clarabel solve.
    cone_form : {"stacked", "separate"}
        The cone form of (29) (module notes).
    deadline : Deadline
        Wall-clock budget.
    scale : float, optional
        A guess of the optimal gamma (default: the gamma that y = 0 achieves on the
        grid, or 1 when it achieves none).
    ball : (ndarray, float), optional
        (S, r): the constraint ||S y||_2 <= r.
    cache : ProgramCache, optional
        A solver to reuse for programs of the same pattern (default: a new one).

    Returns
    -------
    GammaSearchResult
        CONVERGED with ``lower`` the gamma the primal filter achieves on the grid and
        ``upper`` the dual bound; otherwise (INFEASIBLE on the grid as Clarabel
        reports it, STALLED, TIME_LIMIT) without a usable filter, the status telling
        the caller to fall back to the gamma search.

    Examples
    --------
    >>> import numpy as np
    >>> from qconvex.limits import Deadline
    >>> from qconvex.convex.frequency_data import AffineRows
    >>> # one frequency: u = 1 + y, v = 0.5 y; the optimum is gamma = inf at y = -1
    >>> # unless the ball keeps |y| <= 0.5: then u = 0.5, v = 0.25, gamma^2 = 0.9375 / 0.25
    >>> rows = AffineRows(np.ones(1), np.ones(1, complex), np.ones((1, 1), complex),
    ...                   np.zeros(1, complex), 0.5 * np.ones((1, 1), complex),
    ...                   np.zeros((1, 1), complex))
    >>> found = solve_max_gamma(rows, SolverSettings(), "stacked", Deadline(None),
    ...                         ball=(np.eye(1), 0.5))
    >>> round(found.lower, 6), found.lower <= found.upper <= found.lower * (1 + 2e-5)
    (1.936492, True)
    """
    p = rows.n_variables
    if scale is None or not (math.isfinite(scale) and scale > 0.0):
        start = rows.achieved_gamma(np.zeros(p), cone_form)
        scale = start if math.isfinite(start) and start > 0.0 else 1.0
    cache = ProgramCache() if cache is None else cache
    # the pattern of the stacked program (the separate one is built from dense blocks)
    key = (rows.size, p, None if ball is None else ball[0].shape[0]) \
        if cone_form == "stacked" else None
    outcomes: list[str] = []
    gammas: list[float] = []
    peaks: list[float] = []
    iterations = 0
    status, message = Status.STALLED, ""
    best: NDArray[np.float64] | None = None
    lower, upper = 0.0, None
    for _ in range(MAX_RESCALES):
        if deadline.expired():
            status, message = Status.TIME_LIMIT, f"time limit of {deadline.time_limit} s reached"
            break
        solution = cache.solve(_program(rows, scale, cone_form, ball),
                               _settings(settings, deadline.remaining()), key)
        state = str(solution.status)
        iterations += int(solution.iterations)
        outcomes.append(f"direct:{state}")
        gammas.append(float(scale))
        x = np.asarray(solution.x, dtype=float)
        finite = x.size >= 1 + p and bool(np.all(np.isfinite(x)))
        solved = state.endswith("Solved") and not state.endswith("AlmostSolved") and finite
        # an almost solved program's primal filter is used (its gamma is measured on
        # the grid below), never its dual bound; a solve cut short by a limit or
        # stalled leaves the decision to the gamma search
        usable = solved or (finite and state.endswith("AlmostSolved"))
        peaks.append(float(x[0]) if finite else math.nan)
        if not usable:
            status = Status.INFEASIBLE if state.endswith("PrimalInfeasible") else Status.STALLED
            message = f"the direct cone program ended {state}"
            break
        y = x[1:1 + p].copy()
        achieved = rows.achieved_gamma(y, cone_form)
        claimed = _gamma_of(float(x[0]), scale, cone_form)
        if not achieved >= claimed * (1.0 - SHORTFALL) and not deadline.expired():
            # the filter is feasible only to the solver's tolerance: solve once more
            # with the bound tightened, for its primal filter only
            tight = cache.solve(_program(rows, scale, cone_form, ball, FEASIBILITY_MARGIN),
                                _settings(settings, deadline.remaining()), key)
            tight_state = str(tight.status)
            iterations += int(tight.iterations)
            outcomes.append(f"direct tightened:{tight_state}")
            gammas.append(float(scale))
            tight_x = np.asarray(tight.x, dtype=float)
            peaks.append(float(tight_x[0]) if tight_x.size else math.nan)
            if tight_x.size >= 1 + p and bool(np.all(np.isfinite(tight_x))):
                tight_y = tight_x[1:1 + p].copy()
                tight_gamma = rows.achieved_gamma(tight_y, cone_form)
                if math.isfinite(tight_gamma) and tight_gamma > achieved:
                    achieved, y = tight_gamma, tight_y
        if math.isfinite(achieved) and achieved > lower:
            lower, best = achieved, y
        if solved:
            bound = _gamma_of(float(solution.obj_val_dual), scale, cone_form) * (1.0 + DUAL_MARGIN)
            upper = bound if upper is None else min(upper, bound)
        status, message = Status.CONVERGED, ""
        objective = float(x[0])
        if RESCALE_RANGE[0] <= objective <= RESCALE_RANGE[1] or not objective > 0.0:
            break
        scale = _gamma_of(objective, scale, cone_form)
    if status is Status.CONVERGED and (best is None or not lower > 0.0):
        status, message = Status.STALLED, "the direct program's filter achieves no gamma on the grid"
    return GammaSearchResult(lower, upper, best, status, message, len(gammas), iterations,
                             tuple(gammas), tuple(peaks), tuple(outcomes))


def maximise_gamma(
    rows: AffineRows,
    settings: SolverSettings,
    search: GammaSearchSettings,
    cone_form: str,
    deadline: Deadline,
    lower: float = 0.0,
    best: NDArray[np.float64] | None = None,
    upper: float | None = None,
    probe: float | None = None,
    ball: tuple[NDArray[np.float64], float] | None = None,
    cache: ProgramCache | None = None,
) -> GammaSearchResult:
    """The gridded fixed-pole optimum: the direct program, else the gamma search.

    The direct program (:func:`solve_max_gamma`) is solved first, scaled at
    ``probe`` or ``lower`` when given.  When it does not end "Solved" (for example
    the robustness row alone is infeasible on the grid), the gamma search of
    :func:`.gamma_search.search_gamma` on the always-feasible peak program decides,
    with the warm start given (it proves infeasibility from a solved program).  A
    known filter (``lower``, ``best``) and bound (``upper``) are merged into the
    result either way, so the result is never below the warm start.

    Parameters
    ----------
    rows : AffineRows
        Fixed-pole rows in coordinates y.
    settings : SolverSettings
        Limits of each cone solve.
    search : GammaSearchSettings
        Rules of the fallback gamma search.
    cone_form : {"stacked", "separate"}
    deadline : Deadline
    lower, best, upper, probe : optional
        As for :func:`.gamma_search.search_gamma`.
    ball : (ndarray, float), optional
        (S, r): the constraint ||S y||_2 <= r (both programs).
    cache : ProgramCache, optional
        A solver to reuse (see :class:`ProgramCache`).

    Returns
    -------
    GammaSearchResult
    """
    guess = probe if probe is not None and probe > 0.0 else (lower if lower > 0.0 else None)
    direct = solve_max_gamma(rows, settings, cone_form, deadline, scale=guess, ball=ball,
                             cache=cache)
    if direct.status is Status.CONVERGED:
        found_lower, found_best = direct.lower, direct.best
        if best is not None and lower > found_lower:
            found_lower, found_best = lower, best
        bounds = [b for b in (direct.upper, upper) if b is not None]
        bound = min(bounds) if bounds else None
        if bound is not None:
            bound = max(bound, found_lower)
        return GammaSearchResult(found_lower, bound, found_best, Status.CONVERGED, "",
                                 direct.n_solves, direct.n_iterations, direct.gammas,
                                 direct.peaks, direct.outcomes)
    if direct.status is Status.TIME_LIMIT:
        return GammaSearchResult(lower, upper, best, Status.TIME_LIMIT, direct.message,
                                 direct.n_solves, direct.n_iterations, direct.gammas,
                                 direct.peaks, direct.outcomes)
    solve: Callable[[float], PeakSolution] = lambda g: solve_peak(
        rows, g, settings, cone_form, time_limit=deadline.remaining(), ball=ball)
    # after Clarabel's own infeasibility verdict, start the search at gamma = 0: the
    # robustness-only peak program proves it from a solved program in one solve
    fallback = search_gamma(solve, lambda y: rows.achieved_gamma(y, cone_form), search,
                            deadline, lower=lower, best=best, upper=upper,
                            probe=None if direct.status is Status.INFEASIBLE else probe)
    return GammaSearchResult(
        fallback.lower, fallback.upper, fallback.best, fallback.status, fallback.message,
        fallback.n_solves + direct.n_solves, fallback.n_iterations + direct.n_iterations,
        direct.gammas + fallback.gammas, direct.peaks + fallback.peaks,
        direct.outcomes + fallback.outcomes)

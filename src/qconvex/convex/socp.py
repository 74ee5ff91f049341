"""The gridded cone program of (29) for a fixed gamma: minimise the peak t.

Notes
-----
For fixed gamma and rows u(y), v(y), rho(y) of :mod:`.frequency_data` the program is

    minimise t  subject to, at every grid frequency w_j,
        || [gamma u_j(y); v_j(y)] ||_2 <= t - 1 + Re rho_j(y)          ("stacked")

(one second-order cone of dimension 5 per frequency: real and imaginary parts), or
with two cones |gamma u_j| <= t - 1 + Re rho_j and |v_j| <= t - 1 + Re rho_j
("separate").  For fixed poles rho = 1 and the right side is t.  The program is
always feasible (t large), so gamma is accepted iff t*(gamma) <= 1 and no
infeasibility certificate is ever needed (the solver never has to prove that a
cone program is empty, the case interior-point solvers handle worst).  An optional trust
region |rho_j - 1| <= r (one 3-cone per frequency, and the same bound on the limit
at infinite frequency) is used by the convex-concave pole update, and optional
linear bounds B y <= c (``bounds``) or a ball ||S y|| <= r (``ball``) by the
trust-region pole search.

The solver's dual objective is a lower bound on t*(gamma): it certifies gamma
infeasible on the grid when it exceeds 1, and the primal y gives, through
:meth:`AffineRows.achieved_gamma`, a gamma that the filter achieves on the grid.
Neither bound trusts the solver's status beyond "Solved"; anything else
(``AlmostSolved``, iteration or time limit, insufficient progress) is reported as
inaccurate or failed, never as infeasible.

Why Clarabel directly and not cvxpy: the program has p + 1 variables and a few
dozen cones, and its grid grows during the certificate loop (which would force a
cvxpy recompilation each time); canonicalisation through cvxpy costs more than the
solve itself at this size (measured: 0.4-0.9 s per rebuilt step against ~95 ms for
a direct Clarabel call on 1000 points; ``benchmarks/socp_speed.py``).  The matrices
are assembled here with numpy in a few microseconds per cone.

References
----------
.. [1] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, section 4.4.2 (second-order cone programs) and chapter 5 (the dual
   bound).
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import clarabel
import numpy as np
import scipy.sparse
from numpy.typing import NDArray

from .frequency_data import AffineRows

__all__ = ["SolveOutcome", "PeakSolution", "SolverSettings", "solve_peak"]


class SolveOutcome(str, Enum):
    """How a single cone solve ended, from the search's point of view."""

    #: Solved to tolerance: primal and dual objectives can be used.
    SOLVED = "solved"
    #: An approximate solution: its primal point is used (and checked), no bound.
    INACCURATE = "inaccurate"
    #: No usable point (stall, limit, numerical error).
    FAILED = "failed"


@dataclass(frozen=True)
class SolverSettings:
    """Limits and tolerances of one interior-point solve.

    Attributes
    ----------
    max_iterations : int
        Clarabel's ``max_iter``.
    time_limit : float
        Seconds for one solve (Clarabel's ``time_limit``).
    tolerance : float
        Clarabel's relative gap and feasibility tolerance.
    equilibrate : bool
        Clarabel's Ruiz equilibration.  Off by default: the rows are already in
        orthonormal coordinates (:mod:`.parametrization`), and measured on 360
        programs of the built-in cases (5 cases, q = 0..2, two orders, three
        bandwidths, four gammas) equilibration changed no optimum and no status but
        cost 57 % more interior-point iterations (5230 against 3321).
    """

    max_iterations: int = 100
    time_limit: float = 10.0
    tolerance: float = 1e-8
    equilibrate: bool = False

    def __post_init__(self) -> None:
        if self.max_iterations < 1:
            raise ValueError(f"solver max_iterations must be >= 1, got {self.max_iterations!r}")
        if not self.time_limit > 0:
            raise ValueError(f"solver time_limit must be > 0 s, got {self.time_limit!r}")
        if not 0 < self.tolerance < 1e-2:
            raise ValueError(f"solver tolerance must be in (0, 1e-2), got {self.tolerance!r}")


@dataclass(frozen=True)
class PeakSolution:
    """Result of one solve of the peak program at a fixed gamma.

    Attributes
    ----------
    gamma : float
        The gamma solved for.
    outcome : SolveOutcome
        Usability of the result.
    t : float
        Primal objective (nan when failed).
    t_lower : float or None
        A lower bound on t*(gamma) (the dual objective), only when solved.
    y : ndarray or None
        The primal coordinates.
    iterations : int
        Interior-point iterations.
    solve_time : float
        Seconds.
    solver_status : str
        Clarabel's own status string.
    duals : ndarray or None
        The cone duals z of the frequency constraints, one row per frequency (5
        entries for "stacked", 6 for "separate", in the order of the slack
        (t - 1 + Re rho, gamma u, v), resp. (t - 1 + Re rho, gamma u, t - 1 + Re rho, v)),
        when solved; they give the derivative of t* with respect to the data
        (:mod:`.pole_gradient`).
    """

    gamma: float
    outcome: SolveOutcome
    t: float
    t_lower: float | None
    y: NDArray[np.float64] | None
    iterations: int
    solve_time: float
    solver_status: str
    duals: NDArray[np.float64] | None = None


def cone_blocks(rows: AffineRows, gamma: float, cone_form: str) -> tuple[list, list, list]:
    """(A blocks, b blocks, cones) for the constraints of every row."""
    p = rows.n_variables
    J = rows.size
    rho = rows.denominator_matrix.real
    u, U = rows.performance, rows.performance_matrix
    v, V = rows.robustness, rows.robustness_matrix
    head = np.zeros((J, 1, p + 1))
    head[:, 0, 0] = -1.0
    head[:, 0, 1:] = -rho
    def block(values, matrix, scale):
        a = np.zeros((J, 2, p + 1))
        a[:, 0, 1:] = -scale * matrix.real
        a[:, 1, 1:] = -scale * matrix.imag
        b = np.stack([scale * values.real, scale * values.imag], axis=1)
        return a, b
    au, bu = block(u, U, gamma)
    av, bv = block(v, V, 1.0)
    zero = np.zeros((J, 1))
    if cone_form == "stacked":
        a = np.concatenate([head, au, av], axis=1).reshape(J * 5, p + 1)
        b = np.concatenate([zero, bu, bv], axis=1).reshape(J * 5)
        cones = [clarabel.SecondOrderConeT(5)] * J
    else:
        a = np.concatenate([head, au, head, av], axis=1).reshape(J * 6, p + 1)
        b = np.concatenate([zero, bu, zero, bv], axis=1).reshape(J * 6)
        cones = [clarabel.SecondOrderConeT(3)] * (2 * J)
    return [a], [b], cones


def solve_peak(
    rows: AffineRows,
    gamma: float,
    settings: SolverSettings,
    cone_form: str = "stacked",
    trust_radius: float | None = None,
    leading_row: NDArray[np.float64] | None = None,
    time_limit: float | None = None,
    stability_rows: NDArray[np.float64] | None = None,
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ball: tuple[NDArray[np.float64], float] | None = None,
) -> PeakSolution:
    """Solve min t of the module notes at one gamma with Clarabel.

    Parameters
    ----------
    rows : AffineRows
        The grid rows (in well-conditioned coordinates y).
    gamma : float
        >= 0.
    settings : SolverSettings
        Iteration, time and tolerance limits.
    cone_form : {"stacked", "separate"}
        One 5-cone per frequency, or two 3-cones.
    trust_radius : float, optional
        r of the trust region |rho_j - 1| <= r (pole update only).
    leading_row : ndarray, optional
        Real row c with rho(inf) - 1 = c @ y, bounded by the trust radius too.
    time_limit : float, optional
        Seconds left for this solve (the smaller of it and ``settings.time_limit``).
    stability_rows : ndarray, optional
        Real matrix R with Re rho - 1 = R @ y on a stability grid; the linear
        constraints Re rho >= 1 - trust_radius keep the pole update stable.
    bounds : (ndarray, ndarray), optional
        (B, c): the linear constraints B @ y <= c (a box trust region of the
        trust-region pole search).
    ball : (ndarray, float), optional
        (S, r): the second-order cone ||S @ y||_2 <= r (a ball trust region).

    Returns
    -------
    PeakSolution
    """
    p = rows.n_variables
    a_blocks, b_blocks, cones = cone_blocks(rows, gamma, cone_form)
    if trust_radius is not None:
        J = rows.size
        a = np.zeros((J, 3, p + 1))
        a[:, 1, 1:] = -rows.denominator_matrix.real
        a[:, 2, 1:] = -rows.denominator_matrix.imag
        b = np.zeros((J, 3))
        b[:, 0] = trust_radius
        a_blocks.append(a.reshape(3 * J, p + 1))
        b_blocks.append(b.reshape(3 * J))
        cones = cones + [clarabel.SecondOrderConeT(3)] * J
        if stability_rows is not None and stability_rows.size:
            a = np.zeros((stability_rows.shape[0], p + 1))
            a[:, 1:] = -stability_rows
            a_blocks.append(a)
            b_blocks.append(np.full(stability_rows.shape[0], trust_radius))
            cones = cones + [clarabel.NonnegativeConeT(stability_rows.shape[0])]
        if leading_row is not None:
            a = np.zeros((2, p + 1))
            a[0, 1:], a[1, 1:] = leading_row, -leading_row
            a_blocks.append(a)
            b_blocks.append(np.full(2, trust_radius))
            cones = cones + [clarabel.NonnegativeConeT(2)]
    if bounds is not None:
        rows_b, limits = bounds
        a = np.zeros((rows_b.shape[0], p + 1))
        a[:, 1:] = rows_b
        a_blocks.append(a)
        b_blocks.append(np.asarray(limits, dtype=float))
        cones = cones + [clarabel.NonnegativeConeT(rows_b.shape[0])]
    if ball is not None:
        shape, radius = ball
        a = np.zeros((shape.shape[0] + 1, p + 1))
        a[1:, 1:] = -shape
        b = np.zeros(shape.shape[0] + 1)
        b[0] = radius
        a_blocks.append(a)
        b_blocks.append(b)
        cones = cones + [clarabel.SecondOrderConeT(shape.shape[0] + 1)]
    a_matrix = scipy.sparse.csc_matrix(np.vstack(a_blocks))
    b_vector = np.concatenate(b_blocks)
    q_vector = np.zeros(p + 1)
    q_vector[0] = 1.0
    p_matrix = scipy.sparse.csc_matrix((p + 1, p + 1))
    solver_settings = clarabel.DefaultSettings()
    solver_settings.verbose = False
    solver_settings.max_iter = settings.max_iterations
    limit = settings.time_limit if time_limit is None else min(settings.time_limit, time_limit)
    solver_settings.time_limit = max(limit, 1e-3)
    solver_settings.tol_gap_rel = settings.tolerance
    solver_settings.tol_gap_abs = settings.tolerance
    solver_settings.tol_feas = settings.tolerance
    solver_settings.equilibrate_enable = settings.equilibrate
    solver = clarabel.DefaultSolver(p_matrix, q_vector, a_matrix, b_vector, cones, solver_settings)
    solution = solver.solve()
    status = str(solution.status)
    x = np.asarray(solution.x, dtype=float)
    finite = x.size == p + 1 and bool(np.all(np.isfinite(x)))
    if status.endswith("Solved") and not status.endswith("AlmostSolved") and finite:
        outcome = SolveOutcome.SOLVED
    elif finite and status.endswith(("AlmostSolved", "MaxIterations", "MaxTime",
                                     "InsufficientProgress")):
        outcome = SolveOutcome.INACCURATE
    else:
        outcome = SolveOutcome.FAILED
    lower = float(solution.obj_val_dual) if outcome is SolveOutcome.SOLVED else None
    duals = None
    if outcome is SolveOutcome.SOLVED:
        width = 5 if cone_form == "stacked" else 6
        duals = np.asarray(solution.z, dtype=float)[: rows.size * width].reshape(rows.size, width)
    return PeakSolution(
        gamma=float(gamma), outcome=outcome,
        t=float(x[0]) if finite else float("nan"), t_lower=lower,
        y=x[1:].copy() if finite else None, iterations=int(solution.iterations),
        solve_time=float(solution.solve_time), solver_status=status, duals=duals,
    )

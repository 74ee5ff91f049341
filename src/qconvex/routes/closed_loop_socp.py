"""The direct SOCP of the closed-loop problem (20): no triangle inequality, no derived weights.

Notes
-----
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
relaxation |L + Q| <= |L| + |Q| (22), which leads to (23)-(29), is not needed.

This module runs :class:`qconvex.routes.socp.SocpRoute` (gamma search, grid
refinement with the continuous-frequency certificate of (20), bandwidth search, pole
updates; all its options apply) on the rows
:class:`qconvex.closed_loop_problem.ClosedLoopRows`.  The certificate verifies (20)
with the exact evaluator on those rows; :func:`qconvex.design` then verifies the
result again, with the internal stability of the loop with DOB
(:func:`qconvex.closed_loop_problem.evaluate_closed_loop`).
"""

from __future__ import annotations

from typing import Mapping

from ..closed_loop_problem import ClosedLoopProblem
from ..results import SolverStatistics
from ..structure import Structure
from .base import RouteOutcome

__all__ = ["DIRECT_METHODS", "solve_direct"]

#: Methods that solve (20) directly.
DIRECT_METHODS = ("socp",)


def solve_direct(
    problem: ClosedLoopProblem,
    structure: Structure,
    method: str,
    options: Mapping[str, object],
) -> tuple[RouteOutcome, SolverStatistics]:
    """Solve (20) on its rows with the SOCP route (see the module notes).

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn, C, W_T and W_SD.
    structure : Structure
        Omega(n, k, q).
    method : str
        One of :data:`DIRECT_METHODS`.
    options : mapping
        Options of :class:`qconvex.routes.socp.SocpRoute` (``poles``, ``bandwidth``,
        ``pole_updates``, ``grid_points``, ``tolerance``, ``time_limit``, ...).

    Returns
    -------
    outcome : RouteOutcome
        The filter (not yet verified on (20) by :func:`evaluate_closed_loop`), its
        gridded gamma of (20) and the SOCP record.
    statistics : SolverStatistics
        Time, solves, status.

    Raises
    ------
    ValueError
        For a method that does not solve (20) directly, or the "separate" cone form.
    InvalidStructureError, InfeasibleError, SolverError, TimeLimitError
        As :func:`qconvex.design`.
    """
    # imported here: qconvex.design dispatches closed-loop problems to this package
    from ..design import make_route, run_route

    if method not in DIRECT_METHODS:
        raise ValueError(f"method {method!r} does not solve (20) directly; use one of {DIRECT_METHODS}")
    route = make_route(method, options)
    if getattr(route, "formulation", "stacked") != "stacked":
        raise ValueError("(20) is a stacked norm; the direct route uses the 'stacked' cone form")
    problem.check_structure(structure)
    return run_route(route, problem.rows, structure)

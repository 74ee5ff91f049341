"""The grid-free fixed-pole design of (29): bounded-real (KYP) LMI in the numerator.

Notes
-----
With N fixed, both rows of (29) have state-space realisations with *fixed* (A, B)
and output matrices affine in the free numerator coordinates y.  In the scaled
variable s' = s / w0 (see :mod:`.frequency_data` for the factorisation):

    W_C (1 - Q) = W_C,red(s') * w0^-r s'^(q+1-r) (A'_hi - G')(s') / N'(s'),
    W_TD Q      = [W_TD(s') / (s' + 1)^e] * (s' + 1)^e M'(s') / N'(s'),

where W_C,red is W_C without its r integrators and e the excess of an improper
W_TD.  Each factor p(s') / N'(s') is realised in companion form on the fixed N', so
its (C, D) are linear in the coefficients of p; the weight comes first in the
series connection, so A and B of the product do not depend on y.  Stacking the two
rows on the common input gives G(y) = (A, B, C(y), D(y)) with

    C(y) = [gamma C_1(y); C_2(y)],   D(y) = [gamma D_1(y); D_2(y)].

By the bounded-real lemma ||G(y)||_inf <= t iff there is P = P^T >= 0 with

    [ A^T P + P A   P B    C(y)^T ]
    [ B^T P         -t I   D(y)^T ]  <=  0,
    [ C(y)          D(y)   -t I   ]

which is jointly linear in (P, y, t).  For fixed gamma, minimising t is an SDP that
is always feasible (the same "minimise the peak" form as the SOCP), so the gamma
search of :mod:`.gamma_search` applies unchanged; the achieved gamma of each
solution is the exact evaluator's.  This is the grid-free counterpart of the SOCP.

The SDP is compiled once by cvxpy with gamma as a parameter (DPP) and solved by
Clarabel's PSD cones; cvxpy is used here, unlike for the SOCP, because the
program's shape never changes during a design and the PSD bookkeeping is what
cvxpy is good at.  cvxpy does not return Clarabel's dual objective, so an optimal
solve's t is taken as a lower bound only after deflating it by the duality-gap
tolerance.

References
----------
.. [1] P. Gahinet and P. Apkarian, "A linear matrix inequality approach to
   H-infinity control", International Journal of Robust and Nonlinear Control 4
   (1994) 421-448.
.. [2] S. Boyd, L. El Ghaoui, E. Feron and V. Balakrishnan, *Linear Matrix
   Inequalities in System and Control Theory*, SIAM, 1994 (the bounded-real lemma).
.. [3] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidWeightError
from ..evaluation import candidate_gamma
from ..problem import InnerLoopProblem, StackedProblem
from ..realization import Realization, companion, series, stack_outputs
from ..weights import RationalWeight
from .frequency_data import apply_step
from .parametrization import ScaledFilter
from .socp import PeakSolution, SolveOutcome, SolverSettings

__all__ = ["AffineRealization", "affine_realization", "LmiProgram"]

#: Relative deflation of an optimal SDP value before it is used as a lower bound
#: (Clarabel's duality-gap tolerance is 1e-8 by default).
GAP_DEFLATION = 1e-7


@dataclass(frozen=True)
class AffineRealization:
    """Stacked realisation of [W_C (1 - Q); W_TD Q] with outputs affine in y.

    Attributes
    ----------
    a, b : ndarray
        Fixed state matrices (in s').
    c0, d0 : ndarray, shapes (2, nx), (2, 1)
        Output matrices at y = 0 (row 0: performance, row 1: robustness).
    c, d : ndarray, shapes (p, 2, nx), (p, 2, 1)
        Their derivatives with respect to each coordinate y_j.
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c0: NDArray[np.float64]
    d0: NDArray[np.float64]
    c: NDArray[np.float64]
    d: NDArray[np.float64]

    def realization(self, y: NDArray[np.float64], gamma: float) -> Realization:
        """The realisation at coordinates y with the performance row scaled by gamma."""
        c = self.c0 + np.tensordot(y, self.c, axes=1)
        d = self.d0 + np.tensordot(y, self.d, axes=1)
        scale = np.array([[gamma], [1.0]])
        return Realization(self.a, self.b, scale * c, scale * d)


def _stacked(problem: InnerLoopProblem, current: ScaledFilter) -> Realization:
    """Realisation of the two rows for the filter ``current`` (in s')."""
    performance, robustness = problem.performance, problem.robustness
    structure = current.structure
    q = structure.internal_model_order
    w0 = current.frequency_scale
    den = current.denominator
    free = current.free_numerator
    high = den[q + 1:].copy()
    high[: free.size] -= free
    # W_C (1 - Q) = [W_C(s) s^(q+1)] w0^-(q+1) R'(s') / N'(s') with R' = A'_hi - G': the
    # q + 1 zeros at s = 0 go with the weight (its integrators cancelled there, see
    # RationalWeight.power_realization), the filter part stays affine in G'.
    weight_part, extra = performance.power_realization(w0, q + 1)
    perf_num = np.convolve(high, _binomial(extra)) * w0 ** (-(q + 1))
    e = max(robustness.excess, 0)
    numerator = np.concatenate([den[: q + 1], free])
    rob_num = np.convolve(numerator, _binomial(e))
    row1 = series([weight_part, companion(perf_num, den)])
    row2 = series([robustness.realization(w0, extra_poles=e), companion(rob_num, den)])
    return stack_outputs([row1, row2])


def _binomial(power: int) -> NDArray[np.float64]:
    """Ascending coefficients of (s' + 1)^power."""
    from math import comb

    return np.array([comb(power, i) for i in range(power + 1)], dtype=float)


def affine_realization(problem: StackedProblem, denominator: ScaledFilter,
                       transform: NDArray[np.float64]) -> AffineRealization:
    """The affine realisation of the module notes, in coordinates y (z = transform @ y).

    Raises
    ------
    InvalidWeightError
        If a weight is frequency-response data (the LMI needs rational weights).
    ValueError
        If the robustness row has a constant part c (the closed-loop rows of (20)):
        this realisation covers W_B Q only.
    """
    if problem.robustness_offset is not None:
        raise ValueError(
            "the LMI realisation covers rows W_A (1 - Q) and W_B Q without a constant part; "
            "solve the closed-loop problem (20) directly with method='socp', or through "
            "(29) with derived weights"
        )
    for weight, role in ((problem.performance, "W_C"), (problem.robustness, "W_TD")):
        if not isinstance(weight, RationalWeight):
            raise InvalidWeightError(
                f"method='lmi' needs rational weights, but {role} is frequency-response data; "
                "use method='socp', which works on the data's frequencies"
            )
    structure = denominator.structure
    base = ScaledFilter(structure, denominator.frequency_scale, denominator.denominator,
                        np.zeros(structure.free_coefficients))
    zero = _stacked(problem, base)
    cs, ds = [], []
    for column in transform.T:
        moved = _stacked(problem, apply_step(base, column, free_denominator=False))
        if not np.array_equal(moved.a, zero.a) or not np.array_equal(moved.b, zero.b):
            raise AssertionError("the realisation's (A, B) depend on the numerator")  # pragma: no cover
        cs.append(moved.c - zero.c)
        ds.append(moved.d - zero.d)
    p = transform.shape[1]
    nx = zero.a.shape[0]
    c = np.array(cs).reshape(p, 2, nx)
    d = np.array(ds).reshape(p, 2, 1)
    return AffineRealization(zero.a, zero.b, zero.c, zero.d, c, d)


def output_rows(system: AffineRealization, gamma: cp.Parameter, y: cp.Variable
                ) -> tuple[cp.Expression, cp.Expression]:
    """C(y) and D(y) of the stacked rows [gamma row 0; row 1], affine in y.

    Parameters
    ----------
    system : AffineRealization
        The stacked rows, C = C0 + sum_i y_i C_i and D = D0 + sum_i y_i D_i.
    gamma : cvxpy.Parameter
        The weight of the performance row.
    y : cvxpy.Variable
        The free numerator coefficients.
    """
    nx = system.a.shape[0]
    p = system.c.shape[0]
    rows_c, rows_d = [], []
    for row, scale in ((0, gamma), (1, 1.0)):
        c_row = system.c0[row] + (y @ system.c[:, row, :] if p else 0)
        d_row = system.d0[row] + (y @ system.d[:, row, :] if p else 0)
        rows_c.append(cp.reshape(scale * c_row, (1, nx), order="C"))
        rows_d.append(cp.reshape(scale * d_row, (1, 1), order="C"))
    return cp.vstack(rows_c), cp.vstack(rows_d)


class LmiProgram:
    """min t s.t. the bounded-real LMI of the module notes, compiled once (gamma a parameter).

    Parameters
    ----------
    system : AffineRealization
        The stacked rows.
    settings : SolverSettings
        Clarabel iteration and time caps.
    """

    def __init__(self, system: AffineRealization, settings: SolverSettings) -> None:
        self.system = system
        self.settings = settings
        nx = system.a.shape[0]
        p = system.c.shape[0]
        self.gamma = cp.Parameter(nonneg=True, value=0.0)
        self.y = cp.Variable(p)
        self.t = cp.Variable()
        self.p_matrix = cp.Variable((nx, nx), symmetric=True)
        c, d = output_rows(system, self.gamma, self.y)
        a, b, P = system.a, system.b, self.p_matrix
        lmi = cp.bmat([
            [a.T @ P + P @ a, P @ b, c.T],
            [b.T @ P, -self.t * np.eye(1), d.T],
            [c, d, -self.t * np.eye(2)],
        ])
        # the block matrix is symmetric; cvxpy needs that visible in the expression
        self.problem = cp.Problem(cp.Minimize(self.t), [(lmi + lmi.T) / 2 << 0, P >> 0])

    def solve(self, gamma: float, time_limit: float | None = None) -> PeakSolution:
        """Solve at one gamma; the result has the same meaning as for the SOCP."""
        self.gamma.value = float(gamma)
        limit = self.settings.time_limit if time_limit is None else min(self.settings.time_limit,
                                                                        time_limit)
        start = time.perf_counter()
        try:
            self.problem.solve(solver=cp.CLARABEL, max_iter=self.settings.max_iterations,
                               time_limit=max(limit, 1e-3), tol_gap_rel=self.settings.tolerance,
                               tol_gap_abs=self.settings.tolerance, tol_feas=self.settings.tolerance)
            status = str(self.problem.status)
        except cp.error.SolverError as error:
            status = f"solver error: {error}"
        elapsed = time.perf_counter() - start
        iterations = int(getattr(self.problem.solver_stats, "num_iters", 0) or 0) \
            if self.problem.solver_stats is not None else 0
        y = self.y.value
        t = self.t.value
        finite = y is not None and t is not None and np.all(np.isfinite(y)) and np.isfinite(t)
        if status == cp.OPTIMAL and finite:
            outcome = SolveOutcome.SOLVED
        elif finite and status == cp.OPTIMAL_INACCURATE:
            outcome = SolveOutcome.INACCURATE
        else:
            outcome = SolveOutcome.FAILED
        t_value = float(t) if finite else float("nan")
        lower = t_value * (1.0 - GAP_DEFLATION) if outcome is SolveOutcome.SOLVED else None
        return PeakSolution(gamma=float(gamma), outcome=outcome, t=t_value, t_lower=lower,
                            y=np.asarray(y, dtype=float).copy() if finite else None,
                            iterations=iterations, solve_time=elapsed, solver_status=status)


def exact_gamma(problem: InnerLoopProblem, denominator: ScaledFilter,
                transform: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """The verified gamma of the filter at coordinates y (0 if it cannot be built)."""
    candidate = apply_step(denominator, transform @ y, free_denominator=False)
    try:
        coefficients = candidate.coefficients()
    except ValueError:
        return 0.0
    return candidate_gamma(problem, coefficients)

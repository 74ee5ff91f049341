"""First-order information on the poles: linearised rows and the dual gradient of gamma*.

For fixed poles theta (:mod:`.pole_parameters`) the optimum of (29) on a grid,
gamma*(theta), is found by convex programs in the numerator only.  How it changes
with theta is read off two objects built here.

Linearised rows
---------------
About a filter (N, M) the rows of (29) at a frequency, u = W_C (1 - Q) and
v = W_TD Q (as in :mod:`.frequency_data`), are exact in the free numerator and, to
first order, linear in theta:

    u(theta + d, z) ~ u + U_z z + (dU / da') (da' / dtheta) d,
    dU / da'_i = (dU_num / da'_i - u x^i) / N'(x)       (x = j w / w0),

and the same for v, where dU_num / da'_i is the numerator column of
:func:`.frequency_data.affine_rows` with ``free_denominator=True`` (a_i enters
N - M for i > q and M for i <= q, since a_i = b_i there) and -u x^i / N' is the
derivative of 1 / N'.  :func:`linearised_rows` returns these rows (columns: theta
first, then the free numerator) as :class:`.frequency_data.AffineRows` with rho = 1.

Dual gradient (envelope theorem)
--------------------------------
For fixed gamma the peak program of :mod:`.socp` is min t s.t. s_j = (t, gamma u_j,
v_j) in the second-order cone, i.e. A x + s = b.  With its optimal cone duals z_j
(:attr:`.socp.PeakSolution.duals`), the Lagrangian t - sum_j z_j^T s_j gives, at the
optimum (the numerator is the inner variable, so its own change does not count),

    d t* / d theta = - sum_j z_j^T (d s_j / d theta),
    d t* / d gamma = - sum_j z_{j,u}^T u_j,

and since gamma* solves t*(gamma*, theta) = 1,

    d log gamma* / d theta = - (d t* / d theta) / (gamma* d t* / d gamma).

This is exact where the optimum is differentiable (a unique active set); at a kink it
is one element of the generalised gradient.  It costs one cone solve at gamma.

References
----------
.. [1] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, chapter 5 (duality and sensitivity of the optimal value).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SolverError
from ..problem import InnerLoopProblem
from ..results import GammaBracket, Status
from .frequency_data import AffineRows, affine_rows, apply_step
from .parametrization import ScaledFilter
from .pole_parameters import PoleParameters
from .socp import SolveOutcome, SolverSettings, cone_blocks, solve_peak

__all__ = ["linearised_rows", "PoleGradient", "pole_gradient", "filter_at"]


def filter_at(parameters: PoleParameters, structure, free_numerator: ArrayLike | None = None
              ) -> ScaledFilter:
    """The scaled filter with denominator N(theta) (and an unscaled free numerator)."""
    return ScaledFilter.from_denominator(parameters.denominator(), structure, free_numerator)


def _pole_columns(problem: InnerLoopProblem, current: ScaledFilter, parameters: PoleParameters,
                  omega: NDArray) -> tuple[AffineRows, NDArray, NDArray]:
    """Rows about ``current`` (fixed poles) and the theta columns dU/dtheta, dV/dtheta."""
    n = current.structure.order
    full = affine_rows(problem, current, omega, free_denominator=True)
    u0, v0 = full.performance, full.robustness
    rho = full.denominator_matrix[:, :n]
    # d a' / d theta in the scaled variable of ``current`` (a'_i = a_i w0^i)
    scale = current.frequency_scale ** np.arange(1, n + 1)
    da = parameters.jacobian()[1:, :] * scale[:, None]
    du = (full.performance_matrix[:, :n] - u0[:, None] * rho) @ da
    dv = (full.robustness_matrix[:, :n] - v0[:, None] * rho) @ da
    fixed = AffineRows(omega, u0, full.performance_matrix[:, n:], v0,
                       full.robustness_matrix[:, n:],
                       np.zeros((omega.size, current.structure.free_coefficients), dtype=complex))
    return fixed, du, dv


def linearised_rows(problem: InnerLoopProblem, current: ScaledFilter, parameters: PoleParameters,
                    omega: ArrayLike) -> AffineRows:
    """The rows of (29) about ``current``, linear in (d theta, z) (module notes).

    Parameters
    ----------
    problem : InnerLoopProblem
        W_C and W_TD.
    current : ScaledFilter
        The filter about which to linearise; its denominator must be
        ``parameters.denominator()`` (up to the frequency scaling).
    parameters : PoleParameters
        theta of that denominator.
    omega : array_like
        Frequencies (rad/s).

    Returns
    -------
    AffineRows
        Columns: the n pole parameters, then the free numerator coefficients of
        ``current`` (scaled); rho = 1.
    """
    omega = np.asarray(omega, dtype=float)
    fixed, du, dv = _pole_columns(problem, current, parameters, omega)
    columns = du.shape[1] + fixed.n_variables
    return AffineRows(omega, fixed.performance, np.hstack([du, fixed.performance_matrix]),
                      fixed.robustness, np.hstack([dv, fixed.robustness_matrix]),
                      np.zeros((omega.size, columns), dtype=complex))


@dataclass(frozen=True)
class PoleGradient:
    """The derivative of the fixed-pole optimum with respect to the pole parameters.

    Attributes
    ----------
    gamma : float
        The gamma at which the peak program was solved.
    peak : float
        t*(gamma) on the grid.
    peak_gradient : ndarray
        d t* / d theta.
    peak_slope : float
        d t* / d gamma (> 0).
    """

    gamma: float
    peak: float
    peak_gradient: NDArray[np.float64]
    peak_slope: float

    @property
    def log_gamma_gradient(self) -> NDArray[np.float64]:
        """d log gamma* / d theta = -(d t*/d theta) / (gamma d t*/d gamma), at t* = 1."""
        return -self.peak_gradient / (self.gamma * self.peak_slope)


def pole_gradient(problem: InnerLoopProblem, parameters: PoleParameters, structure,
                  omega: ArrayLike, gamma: float, settings: SolverSettings = SolverSettings(),
                  cone_form: str = "stacked") -> PoleGradient:
    """d t*(gamma, theta) / d theta and d t* / d gamma from the cone duals (module notes).

    Parameters
    ----------
    problem : InnerLoopProblem
        W_C and W_TD.
    parameters : PoleParameters
        theta (the fixed poles).
    structure : Structure
        Omega(n, k, q).
    omega : array_like
        The grid of the peak program (rad/s).
    gamma : float
        > 0; near gamma*(theta) for :attr:`PoleGradient.log_gamma_gradient`.
    settings : SolverSettings, optional
        Solver limits.
    cone_form : {"stacked", "separate"}, optional
        Cone form (:mod:`.socp`).

    Returns
    -------
    PoleGradient

    Raises
    ------
    SolverError
        If the cone solve is not solved to tolerance (no reliable duals).

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> theta = PoleParameters.from_poles([-20.0 + 10.0j, -20.0 - 10.0j, -40.0])
    >>> g = pole_gradient(problem, theta, Structure(3, 2, 0), np.logspace(-1, 3, 50), 10.0)
    >>> g.peak_gradient.shape, g.peak_slope > 0
    ((3,), True)
    """
    omega = np.asarray(omega, dtype=float)
    start = filter_at(parameters, structure)
    rows = affine_rows(problem, start, omega)
    transform = rows.conditioning_transform()
    solution = solve_peak(rows.transformed(transform), gamma, settings, cone_form)
    if solution.outcome is not SolveOutcome.SOLVED or solution.duals is None:
        raise SolverError(
            f"the peak program at gamma = {gamma:.6g} was not solved to tolerance "
            f"({solution.solver_status}); no dual gradient",
            bracket=GammaBracket(0.0, None), status=Status.SOLVER_FAILED,
        )
    optimum = apply_step(start, transform @ solution.y, free_denominator=False)
    fixed, du, dv = _pole_columns(problem, optimum, parameters, omega)
    # s = b - A x: the theta columns of A for rows (0, dU, dV) give -ds/dtheta, and b of
    # the rows (u*, 0) at gamma = 1 gives ds/dgamma (the layout of cone_blocks)
    zero = np.zeros_like(du)
    a_theta = cone_blocks(AffineRows(omega, fixed.performance * 0, du, fixed.robustness * 0, dv,
                                      zero), gamma, cone_form)[0][0][:, 1:]
    b_gamma = cone_blocks(AffineRows(omega, fixed.performance, zero[:, :0],
                                      fixed.robustness * 0, zero[:, :0], zero[:, :0]),
                           1.0, cone_form)[1][0]
    z = solution.duals.ravel()
    return PoleGradient(gamma=float(gamma), peak=float(solution.t),
                        peak_gradient=z @ a_theta, peak_slope=float(-z @ b_gamma))

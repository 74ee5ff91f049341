"""The inner-loop bounds (23) and (27) on a frequency grid: E(w) and the weight checks.

Section 2.3 replaces the closed-loop test (16) by the inner-loop bound (25),
||W_TD Q||_inf < 1, through

    E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,   |W_TD^-1(jw)| < E(w),      (23)

and the sensitivity condition (19) by (28) through |W_SD / (1 + L)| < |W_C| (27).
E > 0 everywhere is equivalent to ||W_T T0||_inf < 1.  The checks here hold at the
grid frequencies only; :mod:`qconvex.closed_loop.weight_fitting` certifies (23) and
(27) on continuous frequency.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, equations (21)-(28).

See Also
--------
qconvex.closed_loop.weight_fitting : the same inequalities certified between grid points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..weights import validate_frequencies, validate_weight
from .factors import OuterLoop, factors, readonly

__all__ = ["BoundCheck", "inner_loop_bound", "check_robustness_weight", "check_performance_weight"]


def inner_loop_bound(
    nominal_plant: object, controller: object, uncertainty_weight: object, omega: ArrayLike
) -> NDArray[np.float64]:
    """E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)| of (23), vectorised.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    uncertainty_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_T of (15) (frequency data: ``omega`` must be its data frequencies).
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    ndarray
        E at each frequency; ``inf`` where W_T(jw) = 0.  E > 0 everywhere is
        equivalent to |W_T T0| < 1 (section 2.3).

    Raises
    ------
    InvalidGridError
        If ``omega`` is not a valid grid, or not the data frequencies of a
        frequency-data W_T.
    InvalidStructureError, InvalidWeightError
        For inadmissible systems or weight.

    See Also
    --------
    check_robustness_weight : (23) for a given W_TD on a grid.
    qconvex.robustness_weight_from_bound : a W_TD meeting (23) on continuous frequency.

    Notes
    -----
    Evaluated as E = (1 + 2 Re L + |L|^2 (1 - |W_T|^2)) / (|W_T| (|1 + L| + |W_T| |L|)),
    the same number as (23) without the cancellation of |1 + L| / |W_T| - |L| where
    |L| is large (low frequency with integrators in L).

    Examples
    --------
    >>> import control, numpy as np
    >>> s = control.tf('s')
    >>> E = inner_loop_bound(1 / s, control.tf(1.0, 1), 0.5 + 0 * s, [1.0])
    >>> bool(abs(E[0] - (2 * np.sqrt(2) - 1)) < 1e-12)
    True
    """
    grid = validate_frequencies(omega, "omega")
    nominal = factors(nominal_plant, "nominal_plant Pn")
    control_factors = factors(controller, "controller C")
    weight = validate_weight(uncertainty_weight, "uncertainty_weight W_T",
                             allow_integrators=False, allow_improper=True)
    gain = OuterLoop(nominal, control_factors).response(grid)
    magnitude = np.abs(weight.response(grid))
    absolute = np.abs(gain)
    numerator = 1.0 + 2.0 * gain.real + absolute**2 * (1.0 - magnitude**2)
    denominator = magnitude * (np.abs(1.0 + gain) + magnitude * absolute)
    bound = np.full(grid.shape, math.inf)
    nonzero = magnitude > 0.0
    bound[nonzero] = numerator[nonzero] / denominator[nonzero]
    return bound


@dataclass(frozen=True, repr=False)
class BoundCheck:
    """A frequency-wise condition |required(jw)| < limit(w) checked on a grid.

    Attributes
    ----------
    equation : str
        The paper's equation, e.g. "(23)".
    statement : str
        The condition in words, e.g. "|W_TD^-1(jw)| < E(w)".
    omega : ndarray
        The grid (rad/s).
    required : ndarray
        The left-hand side at each frequency.
    limit : ndarray
        The right-hand side at each frequency.
    ratio : ndarray
        required / limit (inf where limit <= 0 and required > 0).
    holds : bool
        max(ratio) < 1: the condition holds at every grid frequency.
    worst_ratio : float
        max(ratio).
    worst_frequency : float
        Where it occurs (rad/s).

    Notes
    -----
    A grid check only: between grid points the condition is not verified.  The
    continuous-frequency fit of derived weights is a separate step.  The arrays are
    read-only copies.
    """

    equation: str
    statement: str
    omega: NDArray[np.float64]
    required: NDArray[np.float64]
    limit: NDArray[np.float64]
    ratio: NDArray[np.float64]
    holds: bool
    worst_ratio: float
    worst_frequency: float

    def __bool__(self) -> bool:
        return self.holds

    def __repr__(self) -> str:
        return (f"BoundCheck({self.equation}, holds={self.holds}, "
                f"worst_ratio={self.worst_ratio:.6g})")

    def __str__(self) -> str:
        margin = -20.0 * math.log10(self.worst_ratio) if 0 < self.worst_ratio < math.inf else (
            math.inf if self.worst_ratio == 0 else -math.inf)
        return "\n".join([
            f"{self.equation} {self.statement}: {'holds' if self.holds else 'FAILS'} on "
            f"{self.omega.size} grid frequencies ({self.omega[0]:.4g} .. {self.omega[-1]:.4g} rad/s)",
            f"  worst ratio   {self.worst_ratio:.6g} at {self.worst_frequency:.6g} rad/s "
            f"(margin {margin:.3g} dB)",
            "  grid check only: not verified between grid points",
        ])


def _bound_check(
    equation: str, statement: str, omega: NDArray[np.float64],
    required: NDArray[np.float64], limit: NDArray[np.float64],
) -> BoundCheck:
    ratio = np.full(omega.shape, math.inf)
    positive = limit > 0.0
    with np.errstate(over="ignore"):
        ratio[positive] = required[positive] / limit[positive]
    ratio[~positive & (required == 0.0)] = 0.0
    index = int(np.argmax(ratio))
    worst = float(ratio[index])
    return BoundCheck(
        equation=equation, statement=statement, omega=readonly(omega),
        required=readonly(required), limit=readonly(limit), ratio=readonly(ratio),
        holds=bool(worst < 1.0), worst_ratio=worst, worst_frequency=float(omega[index]),
    )


def check_robustness_weight(
    nominal_plant: object,
    controller: object,
    uncertainty_weight: object,
    robustness_weight: object,
    omega: ArrayLike,
) -> BoundCheck:
    """Check |W_TD^-1(jw)| < E(w) of (23) on a frequency grid.

    Parameters
    ----------
    nominal_plant, controller, uncertainty_weight
        As :func:`inner_loop_bound`.
    robustness_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_TD, the robustness weight of problem (29) (may be improper).
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    BoundCheck
        ``required`` = |W_TD^-1|, ``limit`` = E.

    Raises
    ------
    InvalidGridError, InvalidStructureError, InvalidWeightError
        As :func:`inner_loop_bound`, or for an inadmissible W_TD.

    See Also
    --------
    qconvex.certify_robustness_weight : the same condition proven between grid points.

    Notes
    -----
    (23) with (22): if |W_TD^-1| < E then every Q with ||W_TD Q||_inf < 1 (25)
    satisfies (21), hence the closed-loop test (16).  Checked at the grid
    frequencies only.

    Examples
    --------
    >>> import control, numpy as np
    >>> s = control.tf('s')
    >>> check = check_robustness_weight(1 / s, control.tf(1.0, 1), 0.1 * (s + 1),
    ...                                 0.2 * (s + 1), np.logspace(-2, 3, 200))
    >>> check.holds
    True
    """
    grid = validate_frequencies(omega, "omega")
    bound = inner_loop_bound(nominal_plant, controller, uncertainty_weight, grid)
    weight = validate_weight(robustness_weight, "robustness_weight W_TD",
                             allow_integrators=False, allow_improper=True)
    magnitude = np.abs(weight.response(grid))
    required = np.full(grid.shape, math.inf)
    nonzero = magnitude > 0.0
    required[nonzero] = 1.0 / magnitude[nonzero]
    return _bound_check("(23)", "|W_TD^-1(jw)| < E(w)", grid, required, bound)


def check_performance_weight(
    nominal_plant: object,
    controller: object,
    sensitivity_weight: object,
    performance_weight: object,
    omega: ArrayLike,
) -> BoundCheck:
    """Check |W_SD(jw) / (1 + L(jw))| < |W_C(jw)| of (27) on a frequency grid.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    sensitivity_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_SD of (19); integrators allowed.
    performance_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_C of (28)/(29); integrators allowed.
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    BoundCheck
        ``required`` = |W_SD / (1 + L)|, ``limit`` = |W_C|.

    Raises
    ------
    InvalidGridError, InvalidStructureError, InvalidWeightError
        For an invalid grid, systems or weights.

    See Also
    --------
    qconvex.certify_performance_weight : the same condition proven between grid points.

    Notes
    -----
    (27) makes (28), ||gamma W_C (1 - Q)||_inf < 1, sufficient for (19)/(26).
    Checked at the grid frequencies only.

    Examples
    --------
    >>> import control, numpy as np
    >>> s = control.tf('s')
    >>> check = check_performance_weight(1 / s, control.tf(1.0, 1), 1 / s, 1 / s,
    ...                                  np.logspace(-2, 2, 100))
    >>> check.holds, round(check.worst_ratio, 6)
    (True, 0.99995)
    """
    grid = validate_frequencies(omega, "omega")
    nominal = factors(nominal_plant, "nominal_plant Pn")
    control_factors = factors(controller, "controller C")
    sensitivity = validate_weight(sensitivity_weight, "sensitivity_weight W_SD",
                                  allow_integrators=True, allow_improper=False)
    performance = validate_weight(performance_weight, "performance_weight W_C",
                                  allow_integrators=True, allow_improper=False)
    gain = OuterLoop(nominal, control_factors).response(grid)
    required = np.abs(sensitivity.response(grid) / (1.0 + gain))
    limit = np.abs(performance.response(grid))
    return _bound_check("(27)", "|W_SD(jw) / (1 + L(jw))| < |W_C(jw)|", grid, required, limit)

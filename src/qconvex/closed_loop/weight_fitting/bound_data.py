"""The bounds of (23) and (27) as frequency data, for the gridded methods.

:func:`bound_data` evaluates 1/E(w) = |W_T S0| / (1 - |W_T T0|) and |W_SD S0| at given
frequencies (after proving ||W_T T0||_inf < 1 on continuous frequency), and
:class:`BoundData` turns them into zero-phase frequency-data weights with a margin,
|W_TD| = (1 + margin) / E and |W_C| = (1 + margin) |W_SD S0|, which the SOCP uses
directly (no fit, but (29) is then defined at the grid frequencies only).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, equations (21)-(28).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from ...errors import InvalidWeightError
from ...weights import validate_frequencies
from ..factors import OuterLoop
from .inequalities import (
    CERTIFICATE_TIME_LIMIT,
    DEFAULT_MARGIN,
    check_precondition,
    outer_loop,
    factored_sensitivity_weight,
    factored_uncertainty_weight,
)
from ...magnitude_bounds import FactoredMagnitude
from .arrays import FloatArray

__all__ = ["BoundData", "bound_data", "check_margin"]


@dataclass(frozen=True, repr=False)
class BoundData:
    """The bounds of (23) and (27) at given frequencies, for the gridded methods.

    Attributes
    ----------
    frequencies : ndarray
        rad/s.
    inverse_e : ndarray or None
        1 / E(w) (None without W_T): (23) asks |W_TD^-1| < E, i.e. |Q| < E suffices.
    sensitivity_bound : ndarray or None
        |W_SD(jw) / (1 + L(jw))| (None without W_SD): (27) asks |W_C| above it.
    """

    frequencies: FloatArray
    inverse_e: FloatArray | None
    sensitivity_bound: FloatArray | None

    def robustness_weight(self, margin: float = DEFAULT_MARGIN) -> control.FrequencyResponseData:
        """W_TD as frequency data, |W_TD| = (1 + margin) / E (zero phase).

        Parameters
        ----------
        margin : float, optional
            Relative margin of (23), >= 0.

        Returns
        -------
        control.FrequencyResponseData

        Raises
        ------
        ValueError
            Without W_T data, or for a margin that is not finite and >= 0.
        """
        if self.inverse_e is None:
            raise ValueError("no uncertainty_weight was given to bound_data: 1/E is unknown")
        return control.frd((1.0 + check_margin(margin)) * self.inverse_e, self.frequencies)

    def performance_weight(self, margin: float = DEFAULT_MARGIN) -> control.FrequencyResponseData:
        """W_C as frequency data, |W_C| = (1 + margin) |W_SD S0| (zero phase).

        Parameters
        ----------
        margin : float, optional
            Relative margin of (27), >= 0.

        Returns
        -------
        control.FrequencyResponseData

        Raises
        ------
        ValueError
            Without W_SD data, or for an invalid margin.
        """
        if self.sensitivity_bound is None:
            raise ValueError("no sensitivity_weight was given to bound_data: |W_SD S0| is unknown")
        return control.frd((1.0 + check_margin(margin)) * self.sensitivity_bound, self.frequencies)

    def __repr__(self) -> str:
        parts = [f"{self.frequencies.size} frequencies in [{self.frequencies[0]:.3g}, "
                 f"{self.frequencies[-1]:.3g}] rad/s"]
        if self.inverse_e is not None:
            parts.append(f"max 1/E = {np.max(self.inverse_e):.4g}")
        if self.sensitivity_bound is not None:
            parts.append(f"max |W_SD S0| = {np.max(self.sensitivity_bound):.4g}")
        return "BoundData(" + ", ".join(parts) + ")"


def check_margin(margin: float) -> float:
    if isinstance(margin, bool) or not isinstance(margin, (int, float, np.floating)) \
            or not math.isfinite(margin) or margin < 0:
        raise ValueError(f"margin must be a finite number >= 0, got {margin!r}")
    return float(margin)


def bound_data(
    plant: object,
    controller: object,
    frequencies: ArrayLike,
    *,
    uncertainty_weight: object = None,
    sensitivity_weight: object = None,
) -> BoundData:
    """1/E(w) of (23) and |W_SD/(1 + L)| of (27) at given frequencies.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (C must stabilise Pn).
    frequencies : array_like
        Positive, strictly increasing frequencies (rad/s).
    uncertainty_weight : control.TransferFunction, optional
        W_T of (15); gives ``inverse_e``.
    sensitivity_weight : control.TransferFunction, optional
        W_SD of (19); gives ``sensitivity_bound``.

    Returns
    -------
    BoundData

    Raises
    ------
    InvalidGridError
        For an unusable frequency grid.
    InvalidWeightError
        For inadmissible systems, or when neither weight is given.
    InfeasibleError
        If C does not stabilise Pn, or ||W_T T0||_inf >= 1 (E(w) <= 0 somewhere; the
        message says where), proven on continuous frequency.

    See Also
    --------
    robustness_weight_from_bound, performance_weight_from_sensitivity : rational weights above these bounds.

    Notes
    -----
    1/E = |W_T S0| / (1 - |W_T T0|) and |W_SD S0| are evaluated from the factored
    loop functions, so the integrators of L and W_SD cancel analytically.

    Examples
    --------
    >>> import numpy as np
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> data = bound_data(case.nominal_plant, case.controller, np.logspace(-1, 4, 50),
    ...                   uncertainty_weight=case.uncertainty_weight)
    >>> hand = np.abs(case.robustness_weight(1j * data.frequencies))
    >>> bool(np.all(hand >= 1.1 * data.inverse_e))   # the case's W_TD meets (23) with margin 0.1
    True
    """
    omega = validate_frequencies(frequencies, "frequencies")
    if uncertainty_weight is None and sensitivity_weight is None:
        raise InvalidWeightError("give uncertainty_weight (for 1/E) and/or sensitivity_weight (for |W_SD S0|)")
    loop = outer_loop(plant, controller)
    inverse_e = None
    sensitivity_bound = None
    if uncertainty_weight is not None:
        uncertainty = factored_uncertainty_weight(uncertainty_weight)
        check_precondition(loop, uncertainty, CERTIFICATE_TIME_LIMIT)
        inverse_e = _inverse_e(loop, uncertainty, omega)
    if sensitivity_weight is not None:
        sensitivity, _ = factored_sensitivity_weight(sensitivity_weight)
        sensitivity_bound = (sensitivity * loop.sensitivity_magnitude()).magnitude(omega)
    return BoundData(omega, inverse_e, sensitivity_bound)


def _inverse_e(loop: OuterLoop, uncertainty: FactoredMagnitude, omega: FloatArray) -> FloatArray:
    """1/E = |W_T S0| / (1 - |W_T T0|) (the caller has proven |W_T T0| < 1)."""
    numerator = (uncertainty * loop.sensitivity_magnitude()).magnitude(omega)
    offset = (uncertainty * loop.complementary_magnitude()).magnitude(omega)
    return numerator / (1.0 - offset)

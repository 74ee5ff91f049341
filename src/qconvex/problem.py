"""The inner-loop Q-filter design problem (29).

    maximise gamma  subject to  || [gamma W_C (1 - Q); W_TD Q] ||_inf < 1,
                                Q in Omega(n, k, q), Q stable.                (29)

W_C is the performance (disturbance-rejection) weight; the paper derives it from the
closed-loop sensitivity weight through (27), |W_SD / (1 + L)| < |W_C|.  W_TD bounds
|Q| for robust stability and noise rejection, (23)-(25): |Q| < |W_TD^-1| < E(w).

Admissible weights (checked here, with messages that say how to fix them):

* both SISO and continuous time, given as python-control objects;
* W_C stable and proper; it may carry r exact integrators (poles at s = 0), the
  q + 1 integral factors of (7)-(8), and then needs q + 1 >= r;
* W_TD stable; it may be improper (a high-pass that grows like s^e) as long as
  W_TD Q is proper, i.e. e <= k;
* frequency-response data (``control.FrequencyResponseData``) for either weight;
  such a problem is only defined on the data's frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from .errors import InfeasibleError, InvalidStructureError
from .structure import Structure
from .weights import Weight, validate_weight

__all__ = ["InnerLoopProblem"]

# Search band for the 0 dB crossings that give a weight its frequency scale.
_CROSSOVER_SEARCH = (1e-12, 1e12)


@dataclass(frozen=True)
class InnerLoopProblem:
    """Problem (29): the performance weight W_C and the robustness weight W_TD.

    Parameters
    ----------
    performance_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_C.  Stable and proper; exact integrators allowed (q + 1 integral factors).
    robustness_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_TD.  Stable; may be improper by e <= k.

    Raises
    ------
    InvalidWeightError
        If a weight is not admissible (see the module notes); the message names the
        weight, the offending pole or degree, and the fix.

    Examples
    --------
    >>> import control
    >>> from qconvex import InnerLoopProblem, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(0, 10.0), makeweight(0.1, 100.0, 5.0))
    >>> problem.performance.integrators
    1
    """

    performance_weight: object
    robustness_weight: object
    performance: Weight = field(init=False, repr=False, compare=False)
    robustness: Weight = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        performance = validate_weight(
            self.performance_weight, "performance_weight W_C",
            allow_integrators=True, allow_improper=False,
        )
        robustness = validate_weight(
            self.robustness_weight, "robustness_weight W_TD",
            allow_integrators=False, allow_improper=True,
        )
        object.__setattr__(self, "performance", performance)
        object.__setattr__(self, "robustness", robustness)

    @property
    def is_frequency_data(self) -> bool:
        """True when either weight is frequency-response data (no continuous check)."""
        return self.performance.is_frequency_data or self.robustness.is_frequency_data

    def data_frequencies(self) -> NDArray[np.float64] | None:
        """The common frequencies of frequency-data weights, or None if rational.

        Raises
        ------
        InvalidStructureError
            Never; see :meth:`check_structure` for structural problems.
        ValueError
            If both weights are data on different frequency grids.
        """
        grids = [w.frequencies for w in (self.performance, self.robustness) if w.is_frequency_data]
        if not grids:
            return None
        if len(grids) == 2 and (grids[0].shape != grids[1].shape
                                or not np.allclose(grids[0], grids[1], rtol=1e-12, atol=0)):
            raise ValueError(
                "W_C and W_TD are frequency data on different grids; resample them on "
                "one set of frequencies"
            )
        return grids[0].copy()

    def characteristic_frequencies(self) -> NDArray[np.float64]:
        """Sorted frequencies (rad/s) that set the problem's scale.

        The nonzero pole and zero magnitudes of both weights and the frequencies
        where each weight crosses 0 dB; for frequency data, the data's range.
        """
        values: list[float] = []
        for weight in (self.performance, self.robustness):
            values.extend(weight.corner_frequencies.tolist())
            if not weight.is_frequency_data:
                values.extend(_unit_crossings(weight))
        result = np.unique(np.asarray(values, dtype=float))
        return result[np.isfinite(result) & (result > 0)]

    def frequency_band(self, decades: float = 2.0) -> tuple[float, float]:
        """A band covering the characteristic frequencies with ``decades`` of margin.

        Parameters
        ----------
        decades : float, optional
            Margin below the lowest and above the highest characteristic frequency.

        Returns
        -------
        tuple of float
            (low, high) in rad/s.  For a problem without any characteristic
            frequency (constant weights), the band is centred on 1 rad/s.
        """
        corners = self.characteristic_frequencies()
        if corners.size == 0:
            return 10.0 ** (-decades), 10.0**decades
        return float(corners[0] * 10.0 ** (-decades)), float(corners[-1] * 10.0**decades)

    def check_structure(self, structure: Structure) -> None:
        """Check that (29) is well posed for a structure, before any design.

        Parameters
        ----------
        structure : Structure
            The Omega(n, k, q) to be designed.

        Raises
        ------
        InvalidStructureError
            If W_TD Q is improper (W_TD grows like s^e with e > k), or W_C has more
            integrators than 1 - Q has zeros at s = 0 (r > q + 1).
        InfeasibleError
            If |W_TD(0)| >= 1: every Q of (2) has Q(0) = 1, so ||W_TD Q||_inf >= 1.
        """
        k, q = structure.relative_degree, structure.internal_model_order
        excess = self.robustness.excess
        if excess > k:
            raise InvalidStructureError(
                f"W_TD grows like s^{excess} but {structure} has relative degree k={k}: "
                f"W_TD Q is improper.  Use relative_degree >= {excess} or a proper "
                "robustness weight"
            )
        integrators = self.performance.integrators
        if integrators > q + 1:
            raise InvalidStructureError(
                f"W_C has {integrators} integrators at s = 0 but {structure} gives 1 - Q "
                f"only q + 1 = {q + 1} zeros there, so W_C (1 - Q) is unbounded.  Use "
                f"internal_model_order >= {integrators - 1}, or regularise W_C as in (8) "
                "with integral_weight(..., regularisation=lambda)"
            )
        low = self.robustness_at_zero()
        if low is not None and low >= 1.0:
            raise InfeasibleError(
                f"|W_TD(0)| = {low:.6g} >= 1, but every Q in Omega(n, k, q) has Q(0) = 1, "
                "so ||W_TD Q||_inf < 1 is impossible.  Lower the robustness weight at "
                "low frequency below 1"
            )

    def robustness_at_zero(self) -> float | None:
        """|W_TD(j0)| for a rational weight (lowest data frequency for data)."""
        weight = self.robustness
        if weight.is_frequency_data:
            return float(abs(weight.values[0]))
        return float(abs(weight.response(np.array([0.0]))[0]))


def _unit_crossings(weight: Weight) -> list[float]:
    """Frequencies where |W(jw)| crosses 1, found on a log grid and refined."""
    grid = np.logspace(np.log10(_CROSSOVER_SEARCH[0]), np.log10(_CROSSOVER_SEARCH[1]), 1201)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        level = np.log(np.abs(weight.response(grid)))
    finite = np.isfinite(level)

    def log_gain(x: float) -> float:
        return float(np.log(np.abs(weight.response(np.array([np.exp(x)]))[0])))

    # A crossover on a grid point (makeweight/integral_weight put it on round
    # frequencies, and the grid holds every power of ten) gives a level of exactly
    # 0 or a rounding-sized value of either sign there: classify 0 as "not above",
    # and take the endpoint when rounding leaves no sign change for brentq.
    above = level > 0.0
    crossings: list[float] = []
    for index in np.flatnonzero(finite[:-1] & finite[1:] & (above[:-1] != above[1:])):
        lo, hi = np.log(grid[index]), np.log(grid[index + 1])
        f_lo, f_hi = log_gain(lo), log_gain(hi)
        if f_lo == 0.0 or f_hi == 0.0 or np.sign(f_lo) == np.sign(f_hi):
            crossings.append(float(grid[index] if abs(f_lo) <= abs(f_hi) else grid[index + 1]))
            continue
        root = scipy.optimize.brentq(log_gain, lo, hi, xtol=1e-12)
        crossings.append(float(np.exp(root)))
    return crossings

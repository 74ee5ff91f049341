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

:class:`StackedProblem` is the form every evaluator and gridded method reads:
|| [gamma W_A (1 - Q); W_B Q + c] ||_inf < 1, of which (29) is the case c = 0 and
the closed-loop problem (20) another instance (c = W_T T0, see
:mod:`qconvex.closed_loop.problem`).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29) and structure (2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from .errors import InfeasibleError, InvalidStructureError
from .structure import Structure
from .weights import Weight, validate_weight

__all__ = ["StackedProblem", "InnerLoopProblem"]

# Search band for the 0 dB crossings that give a weight its frequency scale.
_CROSSOVER_SEARCH = (1e-12, 1e12)


class StackedProblem:
    """The common form of (29) and (20): two rows affine in Q, stacked.

        maximise gamma  subject to  || [gamma W_A (1 - Q); W_B Q + c] ||_inf < 1.

    (29) is the case W_A = W_C, W_B = W_TD, c = 0 (:class:`InnerLoopProblem`).  The
    closed-loop problem (20) has W_A = W_SD / (1 + L), W_B = W_T / (1 + L) and the
    constant row part c = W_T T0, since W_T (L + Q) / (1 + L) = W_T T0 + W_T S0 Q
    (:class:`qconvex.closed_loop.rows.ClosedLoopRows`).  Every evaluator and
    gridded method of the library reads a problem through this interface only.

    Subclasses provide the validated weights ``performance`` (W_A), ``robustness``
    (W_B) and ``robustness_offset`` (c, or None; it must be proper), and may set
    ``ROW_LABELS``, ``WEIGHT_LABELS`` and ``EQUATION``, the names used in messages.
    """

    #: Names of the rows A and B, and of the weights W_A and W_B, in messages.
    ROW_LABELS: ClassVar[tuple[str, str]] = ("W_C (1 - Q)", "W_TD Q")
    WEIGHT_LABELS: ClassVar[tuple[str, str]] = ("W_C", "W_TD")
    #: The paper's equation the problem is.
    EQUATION: ClassVar[str] = "(29)"

    performance: Weight
    robustness: Weight

    @property
    def robustness_offset(self) -> Weight | None:
        """c, the constant part of the robustness row W_B Q + c (None: c = 0)."""
        return None

    def with_performance_weight(self, weight: Weight) -> "StackedProblem":
        """The same problem with W_A replaced by ``weight``.

        The H-infinity synthesis uses it to give W_A integral factors it lacks; a
        subclass that supports it overrides this method.

        Parameters
        ----------
        weight : Weight
            The new W_A, validated (:func:`qconvex.weights.validate_weight`).

        Returns
        -------
        StackedProblem

        Raises
        ------
        NotImplementedError
            For a stacked problem that cannot rebuild itself.
        """
        raise NotImplementedError(f"{type(self).__name__} cannot replace its performance weight")

    def _weights(self) -> tuple[Weight, ...]:
        offset = self.robustness_offset
        return (self.performance, self.robustness) + (() if offset is None else (offset,))

    @property
    def is_frequency_data(self) -> bool:
        """True when a weight is frequency-response data (no continuous check)."""
        return any(weight.is_frequency_data for weight in self._weights())

    def data_frequencies(self) -> NDArray[np.float64] | None:
        """The common frequencies of frequency-data weights, or None if rational.

        Raises
        ------
        ValueError
            If the data weights are given on different frequency grids.
        """
        grids = [w.frequencies for w in self._weights() if w.is_frequency_data]
        if not grids:
            return None
        for other in grids[1:]:
            if other.shape != grids[0].shape or not np.allclose(grids[0], other, rtol=1e-12, atol=0):
                raise ValueError(
                    f"the weights of {self.ROW_LABELS[0]} and {self.ROW_LABELS[1]} are "
                    "frequency data on different grids; resample them on one set of "
                    "frequencies"
                )
        return grids[0].copy()

    def characteristic_frequencies(self) -> NDArray[np.float64]:
        """Sorted frequencies (rad/s) that set the problem's scale.

        The nonzero pole and zero magnitudes of the weights and the frequencies
        where each weight crosses 0 dB; for frequency data, the data's range.

        Computed once per problem (the 0 dB crossings are found by root finding,
        about 1 ms per weight, and the searches ask for them at every grid they
        build) and returned as a fresh copy.
        """
        memo = getattr(self, "__dict__", None)
        cached = None if memo is None else memo.get("_characteristic_frequencies")
        if cached is None:
            values: list[float] = []
            for weight in self._weights():
                values.extend(weight.corner_frequencies.tolist())
                if not weight.is_frequency_data:
                    values.extend(_unit_crossings(weight))
            result = np.unique(np.asarray(values, dtype=float))
            cached = result[np.isfinite(result) & (result > 0)]
            if memo is not None:
                memo["_characteristic_frequencies"] = cached
        return cached.copy()

    def frequency_band(self, decades: float = 2.0) -> tuple[float, float]:
        """A band covering the characteristic frequencies with ``decades`` of margin.

        Parameters
        ----------
        decades : float, optional
            Margin on each side, in decades.

        Notes
        -----
        For a problem without any characteristic frequency (constant weights), the
        band is centred on 1 rad/s.
        """
        corners = self.characteristic_frequencies()
        if corners.size == 0:
            return 10.0 ** (-decades), 10.0**decades
        return float(corners[0] * 10.0 ** (-decades)), float(corners[-1] * 10.0**decades)

    def robustness_at_zero(self) -> float | None:
        """|B(j0)| = |W_B(j0) + c(j0)| (Q(0) = 1 for every Q of (2)).

        For frequency data, the value at the lowest data frequency with Q = 1.
        """
        values = []
        for weight in (self.robustness, self.robustness_offset):
            if weight is None:
                continue
            if weight.is_frequency_data:
                values.append(complex(weight.values[0]))
            else:
                values.append(complex(weight.response(np.array([0.0]))[0]))
        return float(abs(sum(values)))


@dataclass(frozen=True)
class InnerLoopProblem(StackedProblem):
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

    def with_performance_weight(self, weight: Weight) -> "InnerLoopProblem":
        """Problem (29) with W_C replaced by ``weight``.

        Parameters
        ----------
        weight : Weight
            The new W_C (see :meth:`StackedProblem.with_performance_weight`).

        Returns
        -------
        InnerLoopProblem
        """
        system = weight.system if not weight.is_frequency_data else self.performance_weight
        return InnerLoopProblem(system, self.robustness_weight)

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

"""Problem (20) in the stacked form of (29): the rows W_SD S and W_T T, and the precondition.

The closed-loop problem of the paper's Section 2 is

    maximise gamma  subject to
        || [ gamma W_SD (1 - Q) / (1 + L) ;  W_T (L + Q) / (1 + L) ] ||_inf < 1,     (20)
        Q in Omega(n, k, q), the loop with DOB internally stable,

with L = Pn C, W_T the multiplicative-uncertainty bound (15) and W_SD the sensitivity
weight (19).  The first row is gamma W_SD S with S of (18); the second is W_T T with T
of (13), whose norm below 1 is the robust-stability test (16).

The rows in the form of (29)
----------------------------
With S0 = 1 / (1 + L) and T0 = L / (1 + L), W_T (L + Q) / (1 + L) = W_T T0 + W_T S0 Q,
so (20) reads

    || [gamma W_A (1 - Q); W_B Q + c] ||_inf < 1,   W_A = W_SD S0,  W_B = W_T S0,  c = W_T T0:

problem (29) with W_C -> W_SD / (1 + L), W_TD -> W_T / (1 + L) and a constant part c in
the second row (:class:`ClosedLoopRows`, a :class:`qconvex.problem.StackedProblem`).
Both rows are affine in Q: on a frequency grid (20) is a second-order cone program
and needs no triangle inequality (22) (the direct SOCP route), and on continuous
frequency the exact evaluator of (29) applies unchanged
(:func:`qconvex.closed_loop.evaluate_closed_loop`).

Exact factors
-------------
W_A, W_B and c are formed from poles and zeros, never from values of 1 / (1 + L)
(:func:`product_weight`):

    S0 = prod(s - p_L) / prod(s - p_cl) / (1 + L(inf)),
    T0 = g_L prod(s - z_L) / prod(s - p_cl) / (1 + L(inf)),

with p_L, z_L, g_L the poles (exact integrators included, as exact zeros of S0 at
s = 0), zeros and gain of L, and p_cl the closed-loop poles of
:class:`~qconvex.closed_loop.factors.OuterLoop`.  The exact integrators of W_SD
cancel against the exact zeros of S0 symbolically; the integrators left over meet the
q + 1 zeros of 1 - Q = (N - M) / N exactly as in the evaluator of (29).

Precondition (section 2.3)
--------------------------
E(w) = |W_T^-1 (1 + L)| - |L| of (23) is positive at every frequency iff
||W_T T0||_inf < 1 (:class:`Precondition`).  Without it no W_TD satisfies (23), so the
paper's route through (29) does not exist.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2, equations (13)-(20) and (23).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import control
import numpy as np
from numpy.typing import NDArray

from ..formatting import frequency_text
from ..problem import StackedProblem
from ..weights import RationalWeight, Weight

__all__ = ["ClosedLoopRows", "Precondition", "product_weight"]


@dataclass(frozen=True, repr=False)
class ClosedLoopRows(StackedProblem):
    """Problem (20) in the stacked form of (29): W_A = W_SD S0, W_B = W_T S0, c = W_T T0.

    Built by :class:`ClosedLoopProblem` (``problem.rows``); every gridded method and
    the exact evaluator read (20) through this object.

    Attributes
    ----------
    performance : RationalWeight or FrequencyDataWeight
        W_A = W_SD / (1 + L): the first row is W_A (1 - Q) = W_SD S, S of (18).
    robustness : RationalWeight or FrequencyDataWeight
        W_B = W_T / (1 + L).
    offset : RationalWeight or FrequencyDataWeight
        c = W_T T0 = W_T L / (1 + L) (proper); the second row is W_B Q + c = W_T T.
    """

    ROW_LABELS: ClassVar[tuple[str, str]] = ("W_SD S", "W_T T")
    WEIGHT_LABELS: ClassVar[tuple[str, str]] = ("W_SD / (1 + L)", "W_T / (1 + L)")
    EQUATION: ClassVar[str] = "(20)"

    performance: Weight
    robustness: Weight
    offset: Weight

    @property
    def robustness_offset(self) -> Weight:
        """c = W_T T0, the part of W_T T that does not depend on Q."""
        return self.offset

    def with_performance_weight(self, weight: Weight) -> "ClosedLoopRows":
        """The rows with W_A replaced by ``weight``.

        The H-infinity synthesis adds integral factors to W_A = W_SD S0 when the zeros
        of S0 at s = 0 (the integrators of L) cancel those of W_SD.

        Parameters
        ----------
        weight : Weight
            The new W_A.

        Returns
        -------
        ClosedLoopRows
        """
        return dataclasses.replace(self, performance=weight)

    def __repr__(self) -> str:
        kind = "frequency data" if self.is_frequency_data else "rational"
        return f"ClosedLoopRows({kind}, {self.EQUATION})"


@dataclass(frozen=True, repr=False)
class Precondition:
    """The precondition ||W_T T0||_inf < 1 of section 2.3 (E(w) > 0 for every w).

    Attributes
    ----------
    norm : float
        ||W_T T0||_inf, T0 = L / (1 + L) (the largest value at the data frequencies
        for frequency-response data).
    peak_frequency : float or None
        Where it peaks (rad/s; inf: the limit at infinite frequency).
    holds : bool
        ``norm < 1``.
    exact : bool
        True: on continuous frequency; False: at the data frequencies only.
    """

    norm: float
    peak_frequency: float | None
    holds: bool
    exact: bool

    def __bool__(self) -> bool:
        return self.holds

    def __repr__(self) -> str:
        return f"Precondition(norm={self.norm:.6g}, holds={self.holds})"

    def __str__(self) -> str:
        where = frequency_text(self.peak_frequency)
        scope = "continuous frequency" if self.exact else "data frequencies only"
        return (f"||W_T T0||_inf = {self.norm:.6g} at {where} ({scope}): "
                + ("holds (E(w) > 0)" if self.holds else "FAILS (E(w) <= 0 there)"))


def product_weight(weight: RationalWeight, factors: tuple[NDArray, NDArray, float]) -> RationalWeight:
    """W times a factored system, the integrators of W cancelled against its zeros at 0."""
    zeros, poles, gain = factors
    z = np.concatenate([weight.zeros, zeros]).astype(complex)
    p = np.concatenate([weight.poles, poles]).astype(complex)
    integrators = weight.integrators
    cancel = min(integrators, int(np.count_nonzero(z == 0)))
    z = np.delete(z, np.flatnonzero(z == 0)[:cancel])
    integrators -= cancel
    g = float(weight.gain * gain)
    system = control.zpk(z, np.concatenate([p, np.zeros(integrators)]), g)
    return RationalWeight(z, p, g, integrators, system)

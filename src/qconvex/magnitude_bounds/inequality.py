"""The normal form of a magnitude inequality: (1 + mu) |A(jw)| + sum_i |B_i(jw)| <= 1.

margin(w) := (1 - sum_i |B_i(jw)|) / |A(jw)| - 1 >= mu for all w in [0, inf]
(:class:`MagnitudeInequality`); :func:`upper_bound_inequality` (|W| above a target)
and :func:`norm_inequality` (||G||_inf < 1 / (1 + mu)) build the common cases, and
the inequalities of the paper's (23) and (27) are built by
:mod:`qconvex.closed_loop.weight_fitting`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InvalidWeightError
from .charts import Chart, FloatArray
from .factored import FactoredMagnitude

__all__ = ["MagnitudeInequality", "upper_bound_inequality", "norm_inequality", "margin_values"]


@dataclass(frozen=True, eq=False)
class MagnitudeInequality:
    """margin(w) = (1 - sum_i |B_i(jw)|) / |A(jw)| - 1 >= mu for all w, normal form (*).

    Attributes
    ----------
    main : FactoredMagnitude
        A.
    offsets : tuple of FactoredMagnitude
        B_1, ..., B_m (may be empty).
    description : str
        What the inequality states, for messages (e.g. ``"(23): E |W_TD| >= 1 + mu"``).

    Examples
    --------
    >>> import control
    >>> G = FactoredMagnitude.from_system(control.tf([1], [1, 1]))
    >>> inequality = MagnitudeInequality(G.scaled(0.5))   # margin(w) = 1 / (0.5 |G|) - 1
    >>> float(inequality.margin([0.0])[0])
    1.0
    """

    main: FactoredMagnitude
    offsets: tuple = field(default=())
    description: str = ""

    def __post_init__(self) -> None:
        terms = (self.main,) + tuple(self.offsets)
        for term in terms:
            if not isinstance(term, FactoredMagnitude):
                raise InvalidWeightError(
                    f"inequality terms must be FactoredMagnitude objects, got {type(term).__name__}"
                )
        object.__setattr__(self, "offsets", tuple(self.offsets))

    @property
    def terms(self) -> tuple[FactoredMagnitude, ...]:
        """(A, B_1, ..., B_m)."""
        return (self.main,) + self.offsets

    def corner_frequencies(self) -> FloatArray:
        """Sorted positive corner frequencies of all terms."""
        values = np.concatenate([term.corner_frequencies for term in self.terms])
        values = values[np.isfinite(values) & (values > 0)]
        return np.unique(values)

    def split_frequency(self) -> float:
        """Where the chart t = w hands over to t = 1/w (geometric mean of the extreme corners)."""
        corners = self.corner_frequencies()
        if corners.size == 0:
            return 1.0
        return float(math.sqrt(corners[0] * corners[-1]))

    def margin(self, omega: ArrayLike) -> FloatArray:
        """margin(w) evaluated from the factored forms (w = inf allowed: the limit).

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s, >= 0.
        """
        w = np.asarray(omega, dtype=float)
        finite = np.isfinite(w)
        result = np.empty(w.shape)
        if np.any(finite):
            result[finite] = margin_values(
                [t.low_chart() for t in self.terms], w[finite]
            )
        if np.any(~finite):
            result[~finite] = margin_values(
                [t.high_chart() for t in self.terms], np.zeros(int(np.sum(~finite)))
            )
        return result


def upper_bound_inequality(
    lower: FactoredMagnitude, upper: FactoredMagnitude, description: str = ""
) -> MagnitudeInequality:
    """The inequality (1 + mu) |lower(jw)| <= |upper(jw)|, i.e. A = lower / upper.

    margin(w) = |upper| / |lower| - 1.
    """
    return MagnitudeInequality(lower * upper.inverse(), (), description or "|lower| (1 + mu) <= |upper|")


def norm_inequality(system: FactoredMagnitude, description: str = "") -> MagnitudeInequality:
    """||G||_inf (1 + mu) <= 1: margin(w) = 1 / |G(jw)| - 1."""
    return MagnitudeInequality(system, (), description or "|G| (1 + mu) <= 1")


def margin_values(charts: list[Chart], t: FloatArray) -> FloatArray:
    """margin at chart points t (exact evaluation, numpy conventions for 0 and inf)."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        a = np.exp(charts[0].log_value(t))
        offsets = np.zeros(t.shape)
        for chart in charts[1:]:
            offsets = offsets + np.exp(chart.log_value(t))
        value = (1.0 - offsets) / a - 1.0
    return value

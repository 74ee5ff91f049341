"""Q-filter coefficients with the exact structure of (2) and (7).

A Q-filter is stored as its ascending coefficient arrays (b_0..b_m, a_0..a_n), the
objects that (2) and (7) speak about.  :func:`make_q_filter` is the one place where
a filter is assembled from a denominator and free numerator coefficients: it *copies*
a_0..a_q into b_0..b_q, so a_i = b_i holds bit for bit, and it checks that b_m is
nonzero, so the relative degree is exactly k.

The sensitivity 1 - Q is computed as (N - M) / N from the coefficients; its first
q + 1 coefficients are then exact zeros, and 1 - Q = s^(q+1) R(s) / N(s) is formed
with R from the remaining ones.  It is never computed as 1 - M/N from values of Q:
below the bandwidth Q(jw) = 1 - O(w^(q+1)), so 1 - Q(jw) from values loses all its
digits (at w = 1e-6 of the bandwidth with q = 1 nothing but rounding is left), while
the coefficients of N - M carry it exactly (``docs/mathematics.md``, "Numerics").

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", equations (2) and (7).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from . import polynomial
from .errors import InvalidStructureError
from .realization import Realization, companion
from .structure import Structure

__all__ = ["FilterCoefficients", "make_q_filter", "as_filter_coefficients"]


@dataclass(frozen=True)
class FilterCoefficients:
    """Numerator and denominator of Q = M / N, ascending powers of s.

    Parameters
    ----------
    numerator : ndarray
        b_0, ..., b_m (b_m != 0).
    denominator : ndarray
        a_0, ..., a_n (a_n != 0).
    """

    numerator: NDArray[np.float64]
    denominator: NDArray[np.float64]

    def __post_init__(self) -> None:
        num = polynomial.as_coefficients(self.numerator, "Q numerator")
        den = polynomial.as_coefficients(self.denominator, "Q denominator")
        num, den = polynomial.trim(num), polynomial.trim(den)
        if not np.any(den):
            raise InvalidStructureError("Q denominator is identically zero")
        if not np.any(num):
            raise InvalidStructureError("Q numerator is identically zero: Q(0) = 1 is required")
        if num.size > den.size:
            raise InvalidStructureError(
                f"Q is improper: numerator degree {num.size - 1} > denominator degree "
                f"{den.size - 1}"
            )
        object.__setattr__(self, "numerator", num)
        object.__setattr__(self, "denominator", den)

    @property
    def order(self) -> int:
        """n = deg N."""
        return self.denominator.size - 1

    @property
    def relative_degree(self) -> int:
        """deg N - deg M."""
        return self.denominator.size - self.numerator.size

    @property
    def internal_model_order(self) -> int:
        """Largest q with a_i = b_i exactly for i = 0..q; -1 if a_0 != b_0."""
        count = min(self.numerator.size, self.denominator.size)
        equal = self.numerator[:count] == self.denominator[:count]
        mismatch = np.flatnonzero(~equal)
        return int(mismatch[0]) - 1 if mismatch.size else count - 1

    def structure(self) -> Structure | None:
        """The Omega(n, k, q) this filter belongs to (largest q), or None."""
        k, q = self.relative_degree, self.internal_model_order
        if k < 1 or q < 0:
            return None
        return Structure(self.order, k, q)

    def has_structure(self, structure: Structure) -> bool:
        """True when n and k match exactly and a_i = b_i for every i <= q.

        Parameters
        ----------
        structure : Structure
            The Omega(n, k, q) to test against.
        """
        return (
            self.order == structure.order
            and self.relative_degree == structure.relative_degree
            and self.internal_model_order >= structure.internal_model_order
        )

    @property
    def frequency_scale(self) -> float:
        """w0 = (|a_0| / |a_n|)^(1/n), the geometric mean of the pole magnitudes."""
        a0, an = abs(self.denominator[0]), abs(self.denominator[-1])
        if a0 == 0.0:
            nonzero = np.flatnonzero(self.denominator)
            low = nonzero[0]
            a0 = abs(self.denominator[low])
            return float((a0 / an) ** (1.0 / (self.order - low))) if self.order > low else 1.0
        return float((a0 / an) ** (1.0 / self.order))

    def poles(self) -> NDArray[np.complex128]:
        """Roots of N (rad/s), computed in the scaled variable for accuracy."""
        w0 = self.frequency_scale
        return np.roots(polynomial.scale_variable(self.denominator, w0)[::-1]) * w0

    def bandwidth(self, level: float = 2.0**-0.5) -> float:
        """Lowest frequency (rad/s) where |Q(jw)| falls below ``level`` (-3 dB).

        Parameters
        ----------
        level : float, optional
            The magnitude |Q| that defines the bandwidth (default 1/sqrt(2), -3 dB).

        Notes
        -----
        The search runs on a log grid of 40 points per decade over eight decades
        around the filter's frequency scale, then refines the crossing with Brent's
        method; ``inf`` if |Q| never falls below the level there.
        """
        w0 = self.frequency_scale
        grid = w0 * np.logspace(-4.0, 4.0, 321)
        below = np.flatnonzero(np.abs(self.response(grid)) < level)
        if below.size == 0:
            return float("inf")
        index = int(below[0])
        if index == 0:
            return float(grid[0])

        def excess(x: float) -> float:
            return float(abs(self.response(np.array([np.exp(x)]))[0]) - level)

        # the bracket's ends evaluated as Brent evaluates them: where |Q| equals the
        # level at a grid point to rounding (a Butterworth filter at w0, where
        # |Q| = 1/sqrt(2) exactly), the grid's test and this one can disagree
        low, high = float(np.log(grid[index - 1])), float(np.log(grid[index]))
        if excess(low) <= 0.0:
            return float(np.exp(low))
        if excess(high) >= 0.0:
            return float(np.exp(high))
        crossing = scipy.optimize.brentq(excess, low, high, xtol=1e-12)
        return float(np.exp(crossing))

    def sensitivity_numerator(self) -> NDArray[np.float64]:
        """N - M, ascending; its first q + 1 entries are exact zeros (eq. (7))."""
        difference = self.denominator.copy()
        difference[: self.numerator.size] -= self.numerator
        return difference

    def response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Q(jw), evaluated in the scaled variable.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        w0 = self.frequency_scale
        x = 1j * np.asarray(omega, dtype=float) / w0
        num = polynomial.evaluate(polynomial.scale_variable(self.numerator, w0), x)
        den = polynomial.evaluate(polynomial.scale_variable(self.denominator, w0), x)
        return num / den

    def sensitivity_response(self, omega: ArrayLike, s_power: int = 0) -> NDArray[np.complex128]:
        """(jw)^s_power (1 - Q(jw)) from (N - M) / N, without cancellation.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        s_power : int, optional
            A (usually negative) power of s applied exactly: the j0 exact zeros of
            N - M at s = 0 are cancelled against it before evaluation.
        """
        w0 = self.frequency_scale
        difference = self.sensitivity_numerator()
        j0 = polynomial.origin_multiplicity(difference)
        reduced = polynomial.scale_variable(difference[j0:], w0)
        x = 1j * np.asarray(omega, dtype=float) / w0
        value = polynomial.evaluate(reduced, x) / polynomial.evaluate(
            polynomial.scale_variable(self.denominator, w0), x
        )
        # 1 - Q = s^j0 R(s) / N(s) and R(s) = reduced(s / w0): the exact zeros at
        # s = 0 are applied as a power of s, together with s_power.
        power = j0 + s_power
        if power:
            with np.errstate(divide="ignore", invalid="ignore"):
                value = value * (1j * np.asarray(omega, dtype=float)) ** power
        return value

    def q_realization(self, w0: float, numerator_factor: ArrayLike = (1.0,)) -> Realization:
        """Realisation in s' = s / w0 of numerator_factor(s') M(w0 s') / N(w0 s').

        Parameters
        ----------
        w0 : float
            Frequency scale of the variable s' = s / w0.
        numerator_factor : array_like, optional
            Ascending coefficients of a polynomial in s' multiplying M (used for
            (s' + 1)^e when an improper W_TD is made proper).
        """
        num = np.convolve(polynomial.scale_variable(self.numerator, w0), numerator_factor)
        return companion(num, polynomial.scale_variable(self.denominator, w0))

    def sensitivity_realization(self, w0: float, origin_power: int) -> Realization:
        """Realisation in s' of s'^(j0 + origin_power) R(s') / N(s'), 1 - Q = s^j0 R / N.

        Parameters
        ----------
        w0 : float
            Frequency scale of the variable s' = s / w0.
        origin_power : int
            A power (<= 0) of s applied exactly: it removes integrators of the
            weight; the caller checks that j0 + origin_power >= 0.
        """
        difference = self.sensitivity_numerator()
        j0 = polynomial.origin_multiplicity(difference)
        power = j0 + origin_power
        if power < 0:
            raise ValueError("more integrators than zeros of 1 - Q at s = 0")
        reduced = polynomial.scale_variable(difference[j0:], w0)
        # s^j0 = w0^j0 s'^j0; the factor w0^j0 of the zeros and w0^(-r) of the
        # cancelled integrators are folded into the numerator coefficients.
        numerator = np.concatenate([np.zeros(power), reduced * w0 ** (j0 + origin_power)])
        return companion(numerator, polynomial.scale_variable(self.denominator, w0))

    def to_transfer_function(self) -> control.TransferFunction:
        """Q as a python-control TransferFunction (descending coefficients)."""
        return control.tf(polynomial.to_descending(self.numerator),
                          polynomial.to_descending(self.denominator))

    def sensitivity_transfer_function(self) -> control.TransferFunction:
        """1 - Q = (N - M) / N as a python-control TransferFunction."""
        return control.tf(polynomial.to_descending(self.sensitivity_numerator()),
                          polynomial.to_descending(self.denominator))


def as_filter_coefficients(q_filter: object) -> FilterCoefficients:
    """Coefficients of a SISO continuous-time python-control Q-filter.

    Parameters
    ----------
    q_filter : control.TransferFunction, control.StateSpace or FilterCoefficients
        The filter.  A StateSpace is converted to a transfer function first (its
        coefficients are then rounded, so a_i = b_i is not exact unless the
        conversion preserves it; pass a TransferFunction to keep it exact).

    Raises
    ------
    InvalidStructureError
        If the object is not a SISO continuous-time LTI system with finite
        coefficients, or is improper.
    """
    if isinstance(q_filter, FilterCoefficients):
        return q_filter
    if not isinstance(q_filter, (control.TransferFunction, control.StateSpace)):
        raise InvalidStructureError(
            "q_filter must be a python-control TransferFunction or StateSpace, got "
            f"{type(q_filter).__name__}"
        )
    if q_filter.ninputs != 1 or q_filter.noutputs != 1:
        raise InvalidStructureError(
            f"q_filter must be SISO, got {q_filter.noutputs} outputs x {q_filter.ninputs} inputs"
        )
    if not q_filter.isctime():
        raise InvalidStructureError(
            f"q_filter must be continuous time (dt = 0), got dt = {q_filter.dt}"
        )
    transfer = control.tf(q_filter)
    try:
        return FilterCoefficients(
            polynomial.from_descending(transfer.num[0][0]),
            polynomial.from_descending(transfer.den[0][0]),
        )
    except ValueError as error:
        if isinstance(error, InvalidStructureError):
            raise
        raise InvalidStructureError(f"q_filter coefficients are not usable: {error}") from error


def make_q_filter(
    denominator: ArrayLike,
    free_numerator: ArrayLike,
    structure: Structure,
) -> FilterCoefficients:
    """Assemble Q = M / N in Omega(n, k, q) from N and b_{q+1}, ..., b_m.

    Parameters
    ----------
    denominator : array_like
        a_0, ..., a_n (ascending), a_n != 0, n = structure.order.
    free_numerator : array_like
        b_{q+1}, ..., b_m: the ``structure.free_coefficients`` numerator
        coefficients not fixed by (7).  b_m must be nonzero.
    structure : Structure
        Omega(n, k, q).

    Returns
    -------
    FilterCoefficients
        With b_i = a_i (the same floats) for i <= q.

    Raises
    ------
    InvalidStructureError
        If the lengths do not match the structure or b_m = 0 (relative degree would
        exceed k).

    See Also
    --------
    qconvex.classical_filter : the classical filters, assembled with it.

    Examples
    --------
    >>> from qconvex import Structure
    >>> f = make_q_filter([1.0, 3.0, 3.0, 1.0], [0.5], Structure(3, 1, 1))
    >>> f.numerator.tolist(), f.internal_model_order
    ([1.0, 3.0, 0.5], 1)
    """
    den = polynomial.as_coefficients(denominator, "denominator")
    free = np.array(free_numerator, dtype=float, copy=True).reshape(-1)
    if den.size != structure.order + 1 or den[-1] == 0.0:
        raise InvalidStructureError(
            f"denominator must have exactly n + 1 = {structure.order + 1} coefficients "
            f"with a_n != 0 for {structure}, got {den.size} (a_n = {den[-1]!r})"
        )
    if free.size != structure.free_coefficients:
        raise InvalidStructureError(
            f"{structure} has {structure.free_coefficients} free numerator coefficients "
            f"(b_{structure.internal_model_order + 1}..b_{structure.numerator_degree}), "
            f"got {free.size}"
        )
    if not np.all(np.isfinite(free)):
        raise InvalidStructureError(f"free numerator coefficients must be finite, got {free}")
    q = structure.internal_model_order
    numerator = np.concatenate([den[: q + 1], free])
    if numerator[-1] == 0.0:
        raise InvalidStructureError(
            f"b_m = 0 (m = {structure.numerator_degree}): the relative degree would exceed "
            f"k = {structure.relative_degree}; the structure requires a nonzero b_m"
        )
    return FilterCoefficients(numerator, den)

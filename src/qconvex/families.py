"""Denominator families and the classical Q-filters built on them.

The classical DOB Q-filters fix the whole coefficient structure and leave only a time
constant (bandwidth) to choose, which is the limitation the paper's introduction
starts from.  With numerator = the first q + 1 denominator coefficients, the
internal-model condition (7) holds exactly and the relative degree is n - q:

* binomial (Umeno & Hori 1991): N(s) = (tau s + 1)^n, so
  Q = sum_{i<=q} C(n, i) (tau s)^i / (tau s + 1)^n;
* Butterworth: N(s) = B_n(s / w_b), the normalised Butterworth polynomial;
* Bessel: N(s) = the Bessel polynomial with its -3 dB point at w_b (``norm="mag"``).

All denominators are normalised to a_0 = 1.  For q >= 1 the numerator lifts |Q|
above 1 near the bandwidth (measured: binomial n = 3, q = 1, +2.27 dB), the price of
the q + 1 zeros of 1 - Q at s = 0.

References
----------
.. [1] K. Umeno and Y. Hori, "Robust speed control of DC servomotors using modern
   two degrees-of-freedom controller design", IEEE Transactions on Industrial
   Electronics 38(5), 1991 (the binomial Q-filters).
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", introduction (the classical filters as the baseline).

See Also
--------
qconvex.routes.classical : the bandwidth tuning of these filters for (29).
"""

from __future__ import annotations

from math import comb
from typing import Literal

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from .errors import InvalidStructureError
from .qfilter import FilterCoefficients, make_q_filter
from .structure import Structure

__all__ = [
    "FAMILIES",
    "Family",
    "family_denominator",
    "family_poles",
    "classical_filter",
]

Family = Literal["binomial", "butterworth", "bessel"]
FAMILIES: tuple[str, ...] = ("binomial", "butterworth", "bessel")


def family_poles(family: str, order: int, bandwidth: float) -> NDArray[np.complex128]:
    """Poles (rad/s) of a denominator family of the given order and bandwidth.

    Parameters
    ----------
    family : {"binomial", "butterworth", "bessel"}
        The family.
    order : int
        n >= 1.
    bandwidth : float
        w_b > 0 in rad/s (binomial: 1 / tau; Butterworth and Bessel: -3 dB point
        of 1 / N).

    Raises
    ------
    ValueError
        For an unknown family, n < 1 or a non-positive bandwidth.

    See Also
    --------
    family_denominator : the same family as a polynomial.
    """
    _check(family, order, bandwidth)
    if family == "binomial":
        return np.full(order, -float(bandwidth), dtype=complex)
    if family == "butterworth":
        _, poles, _ = scipy.signal.buttap(order)
    else:
        _, poles, _ = scipy.signal.besselap(order, norm="mag")
    return np.asarray(poles, dtype=complex) * float(bandwidth)


def family_denominator(family: str, order: int, bandwidth: float) -> NDArray[np.float64]:
    """Ascending coefficients a_0..a_n of a family's denominator, with a_0 = 1.

    Parameters
    ----------
    family : {"binomial", "butterworth", "bessel"}
        The family.
    order : int
        n >= 1.
    bandwidth : float
        w_b > 0 in rad/s (binomial: 1 / tau; Butterworth and Bessel: -3 dB point
        of 1 / N).

    Returns
    -------
    ndarray
        a_0, ..., a_n with a_0 = 1.

    Raises
    ------
    ValueError
        For an unknown family, n < 1 or a non-positive bandwidth.

    See Also
    --------
    family_poles : the same polynomial by its roots.
    classical_filter : the Q-filter on it.

    Notes
    -----
    The binomial coefficients are formed exactly as C(n, i) tau^i.  Butterworth and
    Bessel come from their unit-bandwidth poles: the monic polynomial of the poles is
    divided by its constant term and a_i is scaled by w_b^(-i).
    """
    _check(family, order, bandwidth)
    tau = 1.0 / float(bandwidth)
    if family == "binomial":
        return np.array([comb(order, i) * tau**i for i in range(order + 1)], dtype=float)
    unit_poles = family_poles(family, order, 1.0)
    descending = np.real(np.poly(unit_poles))
    ascending = descending[::-1] / descending[-1]
    return ascending * tau ** np.arange(order + 1)


def classical_filter(family: str, structure: Structure, bandwidth: float) -> FilterCoefficients:
    """The classical Q-filter of a family: numerator = a_0..a_q of the denominator.

    Parameters
    ----------
    family : {"binomial", "butterworth", "bessel"}
        Denominator family.
    structure : Structure
        Must satisfy n = k + q (:attr:`Structure.is_classical`).
    bandwidth : float
        w_b in rad/s.

    Returns
    -------
    FilterCoefficients

    Raises
    ------
    InvalidStructureError
        If n != k + q: a classical filter has no free numerator coefficient, so its
        relative degree is n - q.

    See Also
    --------
    family_denominator : the denominator alone.
    family_poles : its poles.

    Examples
    --------
    >>> from qconvex import Structure
    >>> f = classical_filter("binomial", Structure(3, 2, 1), 10.0)
    >>> f.numerator.tolist()
    [1.0, 0.30000000000000004]
    """
    if not structure.is_classical:
        n, k, q = structure.order, structure.relative_degree, structure.internal_model_order
        raise InvalidStructureError(
            f"the {family} Q-filter fits only structures with n = k + q; {structure} has "
            f"n = {n} but k + q = {k + q}.  Use Structure({k + q}, {k}, {q}), or a "
            "method with free numerator coefficients (method='socp', 'lmi' or 'hinf')"
        )
    return make_q_filter(family_denominator(family, structure.order, bandwidth), [], structure)


def _check(family: str, order: int, bandwidth: float) -> None:
    if family not in FAMILIES:
        raise ValueError(f"unknown pole family {family!r}; choose one of {FAMILIES}")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"order must be an integer >= 1, got {order!r}")
    if not np.isfinite(bandwidth) or bandwidth <= 0:
        raise ValueError(f"bandwidth must be finite and > 0 rad/s, got {bandwidth!r}")

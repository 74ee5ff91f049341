"""Exact coefficient maps between the z, delta and w variables (ascending arrays).

Every map here is a change of variable in a polynomial, linear in the coefficients:

* delta -> z (``delta_to_z``): P(delta) with delta = (z - 1) / Ts,
  c_l = sum_{i >= l} a_i Ts^-i C(i, l) (-1)^(i - l);
* z -> delta (``z_to_delta``): P(z) with z = 1 + Ts delta,
  d_i = Ts^i sum_{l >= i} c_l C(l, i);
* delta -> w (``delta_to_w``): (1 - Ts w / 2)^D P(delta) with
  delta = w / (1 - Ts w / 2) (the bilinear w-plane), whose coefficient of w^l is
  sum_{i <= l} a_i C(D - i, l - i) (-Ts / 2)^(l - i).

The sums are evaluated in exact rational arithmetic (:class:`fractions.Fraction`:
every float is a dyadic rational) and each result is rounded once, so the output is
the correctly rounded image of the input: "exact as far as floating point allows".
This matters for the structure of (7): if a_i = b_i for i <= q, the first q + 1
w-coefficients of N and M are computed from identical inputs by identical exact
sums, so they are equal bit for bit; and the z-coefficients of N and M, rounded
once each from exact values whose difference has a zero of order q + 1 at z = 1,
leave (N - M)^(j)(1) (j <= q) within one unit roundoff of the coefficients' size
(:func:`z_derivative_residuals`).  The cost is a few hundred big-integer
operations per polynomial of order <= 12 (well below a millisecond).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "delta_to_z",
    "z_to_delta",
    "delta_to_w",
    "z_derivative_residuals",
    "deflate_unit_root",
    "UNIT_ROUNDOFF",
]

#: u = 2^-53, the unit roundoff of IEEE double precision.
UNIT_ROUNDOFF = 2.0**-53


def _exact(values: ArrayLike) -> list[Fraction]:
    array = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"coefficients must be finite, got {array!r}")
    return [Fraction(float(v)) for v in array]


def _round(values: Sequence[Fraction]) -> NDArray[np.float64]:
    # float(Fraction) is correctly rounded (integer true division in CPython).
    return np.array([float(v) for v in values], dtype=float)


def _delta_to_z_exact(coefficients: Sequence[Fraction], ts: Fraction) -> list[Fraction]:
    size = len(coefficients)
    inverse = 1 / ts
    out = []
    for l in range(size):
        total = Fraction(0)
        for i in range(l, size):
            if coefficients[i]:
                term = coefficients[i] * inverse**i * math.comb(i, l)
                total += term if (i - l) % 2 == 0 else -term
        out.append(total)
    return out


def delta_to_z(
    coefficients: ArrayLike,
    sampling_time: float,
    normaliser: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Ascending z-coefficients of P((z - 1) / Ts), correctly rounded.

    Parameters
    ----------
    coefficients : array_like
        Ascending delta-coefficients a_0..a_n.
    sampling_time : float
        Ts in seconds.
    normaliser : array_like, optional
        Ascending delta-coefficients of a second polynomial D: the result is divided
        (exactly, before rounding) by the leading z-coefficient of D, so that a
        numerator and its denominator can be scaled together to a monic denominator.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> delta_to_z([1.0, 0.5], 0.5).tolist()   # 1 + 0.5 (z - 1) / 0.5 = z
    [0.0, 1.0]
    """
    ts = Fraction(float(sampling_time))
    values = _delta_to_z_exact(_exact(coefficients), ts)
    if normaliser is not None:
        lead = _delta_to_z_exact(_exact(normaliser), ts)
        top = next((v for v in reversed(lead) if v), None)
        if top is None:
            raise ValueError("the normalising polynomial is zero")
        values = [v / top for v in values]
    return _round(values)


def z_to_delta(coefficients: ArrayLike, sampling_time: float) -> NDArray[np.float64]:
    """Ascending delta-coefficients of P(1 + Ts delta), correctly rounded.

    Parameters
    ----------
    coefficients : array_like
        Ascending z-coefficients c_0..c_n.
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> z_to_delta([-1.0, 1.0], 0.25).tolist()   # z - 1 = Ts delta
    [0.0, 0.25]
    """
    return _round(_z_to_delta_exact(_exact(coefficients), Fraction(float(sampling_time))))


def _z_to_delta_exact(coefficients: Sequence[Fraction], ts: Fraction) -> list[Fraction]:
    size = len(coefficients)
    out = []
    for i in range(size):
        total = sum((coefficients[l] * math.comb(l, i) for l in range(i, size)), Fraction(0))
        out.append(total * ts**i)
    return out


def delta_to_w(coefficients: ArrayLike, degree: int, sampling_time: float) -> NDArray[np.float64]:
    """Ascending w-coefficients of (1 - alpha w)^degree P(w / (1 - alpha w)), alpha = Ts / 2.

    Parameters
    ----------
    coefficients : array_like
        Ascending delta-coefficients a_0..a_m, m <= ``degree``.
    degree : int
        D, the power of (1 - alpha w) (the denominator degree n for both N and M of a
        filter, so that Q = M / N is unchanged).
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    ndarray of length ``degree + 1``

    Notes
    -----
    Coefficient l is sum_{i <= min(l, m)} a_i C(D - i, l - i) (-alpha)^(l - i); it
    depends only on a_0..a_l, so polynomials that share their first q + 1
    coefficients share their first q + 1 w-coefficients exactly.

    Examples
    --------
    >>> delta_to_w([0.0, 1.0], 1, 2.0).tolist()   # (1 - w) * w / (1 - w) = w
    [0.0, 1.0]
    """
    values = _exact(coefficients)
    if len(values) > degree + 1:
        raise ValueError(f"polynomial degree {len(values) - 1} exceeds degree={degree}")
    alpha = -Fraction(float(sampling_time)) / 2
    out = []
    for l in range(degree + 1):
        total = Fraction(0)
        for i in range(min(l, len(values) - 1) + 1):
            if values[i]:
                total += values[i] * math.comb(degree - i, l - i) * alpha ** (l - i)
        out.append(total)
    return _round(out)


def z_derivative_residuals(
    numerator: ArrayLike, denominator: ArrayLike, orders: int
) -> NDArray[np.float64]:
    """Relative size of (N - M)^(j)(1), j = 0..orders - 1, from z-coefficients.

    Parameters
    ----------
    numerator, denominator : array_like
        Ascending z-coefficients of M and N as stored (floats).
    orders : int
        How many derivatives (q + 1 for the internal model of (7)).

    Returns
    -------
    ndarray
        r_j = |sum_l (n_l - m_l) C(l, j)| / sum_l (|n_l| + |m_l|) C(l, j), computed
        exactly from the stored floats.  (N - M)^(j)(1) = j! sum_l (n_l - m_l) C(l, j),
        so r_j = 0 means 1 - Q(z) has a zero of order > j at z = 1.

    Notes
    -----
    If each stored coefficient is the correctly rounded value of an exact
    coefficient whose N - M has a zero of order q + 1 at z = 1 (what
    :func:`delta_to_z` produces), then r_j <= u (1 + u) / (1 - u) < 2 u for j <= q,
    u = 2^-53: the rounding errors are at most u times the terms of the sum.
    """
    num = _exact(numerator)
    den = _exact(denominator)
    size = max(len(num), len(den))
    num = num + [Fraction(0)] * (size - len(num))
    den = den + [Fraction(0)] * (size - len(den))
    out = []
    for j in range(orders):
        value = sum(((den[l] - num[l]) * math.comb(l, j) for l in range(j, size)), Fraction(0))
        scale = sum(((abs(den[l]) + abs(num[l])) * math.comb(l, j) for l in range(j, size)), Fraction(0))
        out.append(float(abs(value) / scale) if scale else 0.0)
    return np.array(out, dtype=float)


def deflate_unit_root(
    coefficients: ArrayLike, root: int, tolerance: float
) -> tuple[int, NDArray[np.float64]]:
    """Divide out the factor (z - root), root = +1 or -1, as often as it divides.

    Parameters
    ----------
    coefficients : array_like
        Ascending z-coefficients.
    root : {1, -1}
        z = 1 (integrators/differentiators) or z = -1 (zeros at the Nyquist frequency).
    tolerance : float
        The factor counts as present when |P(root)| <= tolerance * sum |c_l| (the
        remainder of an exact factor in rounded coefficients is a few unit roundoffs
        of that sum).

    Returns
    -------
    multiplicity : int
    quotient : ndarray
        Ascending coefficients of P / (z - root)^multiplicity (exact division with the
        remainder dropped, rounded once).

    Examples
    --------
    >>> count, rest = deflate_unit_root([1.0, -2.0, 1.0], 1, 1e-12)   # (z - 1)^2
    >>> count, rest.tolist()
    (2, [1.0])
    """
    if root not in (1, -1):
        raise ValueError(f"root must be 1 or -1, got {root!r}")
    values = _exact(coefficients)
    while len(values) > 1 and values[-1] == 0:
        values.pop()
    count = 0
    while len(values) > 1:
        scale = sum((abs(v) for v in values), Fraction(0))
        remainder = sum((v * root**l for l, v in enumerate(values)), Fraction(0))
        if abs(remainder) > Fraction(tolerance) * scale:
            break
        # synthetic division (descending Horner) by (z - root)
        quotient = [Fraction(0)] * (len(values) - 1)
        carry = Fraction(0)
        for l in range(len(values) - 1, 0, -1):
            carry = values[l] + root * carry
            quotient[l - 1] = carry
        values = quotient
        count += 1
    return count, _round(values)

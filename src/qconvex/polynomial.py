"""Polynomial coefficient helpers in the paper's ascending convention.

The paper writes N(s) = sum_i a_i s^i with a_0 the constant term (eq. (2)); this
module and the rest of the library keep coefficient arrays in that *ascending*
order.  python-control and numpy's ``polyval`` use *descending* order; the
conversion happens only at the boundary (:func:`from_descending`,
:func:`to_descending`), so the index of an array element is the power of s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_coefficients",
    "from_descending",
    "to_descending",
    "trim",
    "origin_multiplicity",
    "scale_variable",
    "evaluate",
    "degree",
]

FloatArray = NDArray[np.float64]


def as_coefficients(values: ArrayLike, name: str = "coefficients") -> FloatArray:
    """Return a finite, one-dimensional float copy of ``values``.

    Raises
    ------
    ValueError
        If the values are not a non-empty 1-D array of finite real numbers.
    """
    array = np.array(values, dtype=float, copy=True)
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array!r}")
    return array


def from_descending(values: ArrayLike) -> FloatArray:
    """Ascending coefficients from python-control/numpy descending order, trimmed."""
    return trim(np.asarray(values, dtype=float)[::-1].copy())


def to_descending(coefficients: ArrayLike) -> FloatArray:
    """Descending coefficients (python-control order) from ascending ones."""
    return np.asarray(coefficients, dtype=float)[::-1].copy()


def trim(coefficients: ArrayLike) -> FloatArray:
    """Drop exactly-zero highest-power coefficients (keeps at least one entry)."""
    array = np.asarray(coefficients, dtype=float)
    nonzero = np.flatnonzero(array)
    if nonzero.size == 0:
        return np.zeros(1)
    return array[: nonzero[-1] + 1].copy()


def degree(coefficients: ArrayLike) -> int:
    """Degree of the polynomial (index of the last nonzero coefficient; -1 if zero)."""
    nonzero = np.flatnonzero(np.asarray(coefficients, dtype=float))
    return int(nonzero[-1]) if nonzero.size else -1


def origin_multiplicity(coefficients: ArrayLike) -> int:
    """Number of exactly-zero lowest-order coefficients: the multiplicity of s = 0."""
    nonzero = np.flatnonzero(np.asarray(coefficients, dtype=float))
    if nonzero.size == 0:
        raise ValueError("the zero polynomial has no finite root multiplicity")
    return int(nonzero[0])


def scale_variable(coefficients: ArrayLike, factor: float) -> FloatArray:
    """Coefficients of p(factor * x) from those of p(s).

    Notes
    -----
    Element i is multiplied by ``factor ** i``.  Equal coefficients stay bitwise
    equal, so the internal-model condition a_i = b_i of (7) survives scaling exactly.
    """
    array = np.asarray(coefficients, dtype=float)
    return array * float(factor) ** np.arange(array.size)


def evaluate(coefficients: ArrayLike, points: ArrayLike) -> NDArray[np.complex128]:
    """Evaluate an ascending-coefficient polynomial at complex points (Horner)."""
    array = np.asarray(coefficients, dtype=float)
    x = np.asarray(points, dtype=complex)
    result = np.zeros_like(x)
    for coefficient in array[::-1]:
        result = result * x + coefficient
    return result

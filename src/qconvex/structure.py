"""The Q-filter structure Omega(n, k, q) of the paper's equation (2).

A filter in Omega(n, k, q) is

    Q(s) = M(s) / N(s),  N(s) = sum_{i=0}^{n} a_i s^i,  M(s) = sum_{j=0}^{m} b_j s^j,

with relative degree k = n - m and internal-model order q: a_i = b_i for i = 0..q,
equation (7).  Equivalently 1 - Q = (N - M) / N has a zero of order q + 1 at s = 0,
so the DOB rejects a disturbance polynomial in t of degree q without steady-state
error (a step needs q = 0, a ramp q = 1).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", equations (2) and (7).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

from .errors import InvalidStructureError

__all__ = ["Structure"]


def _as_int(name: str, value: object) -> int:
    """Return ``value`` as an int, or raise naming the argument."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidStructureError(
            f"{name} must be an integer, got {value!r} of type {type(value).__name__}"
        )
    return int(value)


@dataclass(frozen=True)
class Structure:
    """Omega(n, k, q): order, relative degree and internal-model order of Q, eq. (2).

    Parameters
    ----------
    order : int
        n, the degree of the denominator N.
    relative_degree : int
        k = n - m, the relative degree of Q.  Must satisfy 1 <= k <= n (a DOB needs a
        strictly proper Q so that Pn^-1 Q is realisable for Pn of relative degree k).
    internal_model_order : int
        q, the number of low-order coefficients shared by M and N minus one
        (a_i = b_i for i = 0..q, eq. (7)).  Must satisfy 0 <= q <= n - k.

    Raises
    ------
    InvalidStructureError
        If a value is not an integer or a rule of (2) is violated; the message names
        the rule.

    Examples
    --------
    >>> Structure(order=3, relative_degree=2, internal_model_order=1)
    Structure(order=3, relative_degree=2, internal_model_order=1)
    >>> Structure(3, 2, 1).numerator_degree
    1
    """

    order: int
    relative_degree: int
    internal_model_order: int

    def __post_init__(self) -> None:
        n = _as_int("order", self.order)
        k = _as_int("relative_degree", self.relative_degree)
        q = _as_int("internal_model_order", self.internal_model_order)
        if n < 1:
            raise InvalidStructureError(
                f"order n={n} violates n >= 1: a Q-filter needs at least one pole"
            )
        if k < 1:
            raise InvalidStructureError(
                f"relative_degree k={k} violates k >= 1: Q must be strictly proper so "
                "that Pn^-1 Q is realisable; use k >= the relative degree of Pn"
            )
        if k > n:
            raise InvalidStructureError(
                f"relative_degree k={k} violates k <= n (order n={n}): the numerator "
                f"degree m = n - k would be negative; raise the order to at least {k}"
            )
        if q < 0:
            raise InvalidStructureError(
                f"internal_model_order q={q} violates q >= 0: Q(0) = 1 (a_0 = b_0) is "
                "part of every DOB Q-filter"
            )
        if q > n - k:
            raise InvalidStructureError(
                f"internal_model_order q={q} violates q <= n - k = {n - k} "
                f"(order n={n}, relative_degree k={k}): a_i = b_i for i <= q needs "
                f"numerator degree m >= q; raise the order to at least {k + q}"
            )
        object.__setattr__(self, "order", n)
        object.__setattr__(self, "relative_degree", k)
        object.__setattr__(self, "internal_model_order", q)

    @property
    def numerator_degree(self) -> int:
        """m = n - k, the degree of the numerator M."""
        return self.order - self.relative_degree

    @property
    def free_coefficients(self) -> int:
        """Number of numerator coefficients not fixed by (7): b_{q+1}, ..., b_m."""
        return self.numerator_degree - self.internal_model_order

    @property
    def is_classical(self) -> bool:
        """True when n = k + q, the structures the binomial/Butterworth filters fill.

        Then every numerator coefficient is fixed by a_i = b_i, so the only freedom
        left is the denominator (the filter's time constant).
        """
        return self.free_coefficients == 0

    def __str__(self) -> str:
        return (
            f"Omega(n={self.order}, k={self.relative_degree}, "
            f"q={self.internal_model_order})"
        )

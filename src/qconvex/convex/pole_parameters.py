"""Two parametrisations of the stable denominators of order n (the pole search's variables).

The fixed-pole convex routes of (29) solve for the numerator with N fixed; the pole
search moves N (a_0 = 1 is the normalisation of (2)).  Two sets of variables theta
are used, because each has a blind spot the other has not.

**Factors** (``kind="factors"``): real quadratic factors,

    N(s) = prod_{i=1}^{n // 2} (1 + 2 zeta_i s / w_i + s^2 / w_i^2)  *  (1 + s / p)^(n mod 2),

theta = (log w_1, log zeta_1, ..., log w_{n//2}, log zeta_{n//2}[, log p]).  Every theta
gives an N stable in continuous time, and every such N of order n is reached:
(2 zeta / w, 1 / w^2) covers all positive coefficient pairs, a complex pair for
zeta < 1 and two real poles for zeta >= 1, so two real poles meeting and splitting
into a complex pair is a smooth path through zeta = 1.  Blind spot: the map from
the factors to the product N has the Sylvester matrix of the factors as Jacobian,
singular when two factors share a root (e.g. a binomial start, or poles that
cluster during the search), where first-order steps lose directions.

**Coefficients** (``kind="coefficients"``): theta_i = log a_i, i = 1..n (every
stable N has a_i > 0, in continuous time and in the delta operator).  The Jacobian
diag(a) is never singular, but theta does not keep N stable: a step must be
checked.

The map theta -> (a_1, ..., a_n) is smooth in both, with the Jacobian of
:meth:`PoleParameters.jacobian`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidStructureError

__all__ = ["PoleParameters", "REAL_TOLERANCE", "KINDS"]

#: A pole whose imaginary part is at most this times its magnitude counts as real.
REAL_TOLERANCE = 1e-12
#: The two parametrisations (module notes).
KINDS = ("factors", "coefficients")


def _factor(theta: NDArray, index: int, quadratic: bool) -> tuple[NDArray, list[NDArray]]:
    """Ascending coefficients of one factor and their derivatives by its parameters."""
    if quadratic:
        w, zeta = math.exp(theta[index]), math.exp(theta[index + 1])
        c = np.array([1.0, 2.0 * zeta / w, 1.0 / w**2])
        # d/d log w: (0, -c1, -2 c2); d/d log zeta: (0, c1, 0)
        return c, [np.array([0.0, -c[1], -2.0 * c[2]]), np.array([0.0, c[1], 0.0])]
    c = np.array([1.0, math.exp(-theta[index])])
    return c, [np.array([0.0, -c[1]])]


@dataclass(frozen=True)
class PoleParameters:
    """Denominator parameters theta of the module notes, for a filter of order n.

    Parameters
    ----------
    order : int
        n >= 1.
    values : ndarray
        theta, length n (factors: two per quadratic factor, one for the real factor
        of odd n; coefficients: log a_1 .. log a_n).
    kind : {"factors", "coefficients"}, optional
        The parametrisation.

    Examples
    --------
    >>> p = PoleParameters.from_poles([-1.0 + 1.0j, -1.0 - 1.0j, -3.0])
    >>> np.round(p.denominator() * 6, 12).tolist()  # (s^2 + 2 s + 2)(s + 3) / 6
    [6.0, 8.0, 5.0, 1.0]
    >>> np.allclose(np.sort_complex(p.poles()), [-3.0, -1.0 - 1.0j, -1.0 + 1.0j])
    True
    """

    order: int
    values: NDArray[np.float64]
    kind: str = "factors"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        values = np.asarray(self.values, dtype=float).ravel()
        if self.order < 1 or values.size != self.order or not np.all(np.isfinite(values)):
            raise ValueError(f"order {self.order} needs {self.order} finite parameters, got "
                             f"{values.tolist()}")
        object.__setattr__(self, "values", values)

    @classmethod
    def from_poles(cls, poles: ArrayLike, kind: str = "factors") -> "PoleParameters":
        """Parameters of prod (1 - s / p) for stable, conjugate-closed poles p (rad/s).

        "factors": complex pairs give one quadratic factor each; the real poles,
        sorted by magnitude, are paired from the slowest (zeta >= 1), and for odd n the
        fastest is the first-order factor.  "coefficients": log a_1 .. log a_n.

        Raises
        ------
        InvalidStructureError
            If a pole is not strictly stable or the set is not closed under
            conjugation.
        ValueError
            For an unknown ``kind``.
        """
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        values = np.asarray(poles, dtype=complex).ravel()
        if values.size == 0 or not np.all(np.isfinite(values)) or np.any(values.real >= 0.0):
            raise InvalidStructureError(
                f"poles must be finite with negative real parts, got {values.tolist()}")
        if kind == "coefficients":
            monic = np.real(np.poly(values / np.exp(np.mean(np.log(np.abs(values))))))[::-1]
            scale = np.exp(np.mean(np.log(np.abs(values))))
            ascending = monic / monic[0] / scale ** np.arange(values.size + 1)
            if np.any(ascending <= 0.0):
                raise InvalidStructureError(
                    f"the denominator of the poles {values.tolist()} has a coefficient <= 0")
            return cls(values.size, np.log(ascending[1:]), kind)
        magnitude = np.abs(values)
        real = np.abs(values.imag) <= REAL_TOLERANCE * magnitude
        upper = values[~real & (values.imag > 0)]
        if 2 * upper.size + int(np.sum(real)) != values.size:
            raise InvalidStructureError(
                f"poles must come in complex-conjugate pairs, got {values.tolist()}")
        theta: list[float] = []
        for p in upper[np.argsort(np.abs(upper), kind="stable")]:
            theta += [math.log(abs(p)), math.log(-p.real / abs(p))]
        reals = np.sort(np.abs(values[real].real))
        for a, b in zip(reals[0:-1:2], reals[1::2]):
            w = math.sqrt(a * b)
            theta += [math.log(w), math.log((a + b) / (2.0 * w))]
        if reals.size % 2:
            theta.append(math.log(reals[-1]))
        return cls(values.size, np.array(theta))

    @property
    def n_quadratic(self) -> int:
        """Number of quadratic factors, n // 2."""
        return self.order // 2

    def moved(self, step: ArrayLike) -> "PoleParameters":
        """The parameters theta + step."""
        return PoleParameters(self.order, self.values + np.asarray(step, dtype=float), self.kind)

    def _factors(self) -> list[tuple[NDArray, list[NDArray]]]:
        factors = [_factor(self.values, 2 * i, True) for i in range(self.n_quadratic)]
        if self.order % 2:
            factors.append(_factor(self.values, self.order - 1, False))
        return factors

    def denominator(self) -> NDArray[np.float64]:
        """Ascending coefficients a_0..a_n of N (a_0 = 1)."""
        if self.kind == "coefficients":
            return np.concatenate([[1.0], np.exp(self.values)])
        coefficients = np.array([1.0])
        for factor, _ in self._factors():
            coefficients = np.convolve(coefficients, factor)
        return coefficients

    def jacobian(self) -> NDArray[np.float64]:
        """d a_i / d theta_j, shape (n + 1, n) (row 0, of a_0 = 1, is zero).

        Notes
        -----
        With N = prod_k f_k, dN / d theta = (prod_{l != k} f_l) df_k / d theta for
        the parameters theta of factor k (exact polynomial products).
        """
        if self.kind == "coefficients":
            return np.vstack([np.zeros(self.order), np.diag(np.exp(self.values))])
        factors = self._factors()
        columns = []
        for k, (_, derivatives) in enumerate(factors):
            others = np.array([1.0])
            for index, (factor, _) in enumerate(factors):
                if index != k:
                    others = np.convolve(others, factor)
            columns += [np.convolve(others, d) for d in derivatives]
        return np.column_stack(columns)

    def poles(self) -> NDArray[np.complex128]:
        """The n poles (rad/s): exact per factor, or the roots of N for coefficients."""
        if self.kind == "coefficients":
            return np.roots(self.denominator()[::-1])
        poles: list[complex] = []
        for i in range(self.n_quadratic):
            w, zeta = math.exp(self.values[2 * i]), math.exp(self.values[2 * i + 1])
            if zeta < 1.0:
                root = w * math.sqrt(1.0 - zeta**2)
                poles += [complex(-zeta * w, root), complex(-zeta * w, -root)]
            else:
                spread = w * math.sqrt(zeta**2 - 1.0)
                # -zeta w + spread loses digits when zeta >> 1: use the product w^2
                fast = -zeta * w - spread
                poles += [complex(w**2 / fast), complex(fast)]
        if self.order % 2:
            poles.append(complex(-math.exp(self.values[-1])))
        return np.array(poles, dtype=complex)

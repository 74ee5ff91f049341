"""|G(jw)| of a rational function known by its poles and zeros: :class:`FactoredMagnitude`.

|G(jw)| = K w^nu prod_i |w - c_i|^(s_i), with c_i = -j r_i for each root r_i (zeros
s_i = +1, poles s_i = -1) and nu the net number of exact roots at s = 0, because
|jw - r| = |w + j r|.  Products and inverses stay factored, exact roots at s = 0 cancel
analytically, and the magnitude is written in the two charts t = w and t = 1/w
(:mod:`qconvex.magnitude_bounds.charts`) that the certificate works in.  Factoring
coefficients numerically is checked: the discrepancy between the factored form and
the coefficients on a grid over the corners (:func:`factorisation_error`) inflates the
certificate's slack.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
from numpy.typing import ArrayLike

from .. import polynomial
from ..errors import InvalidWeightError
from .charts import Chart, ComplexArray, FloatArray

__all__ = ["FactoredMagnitude", "factorisation_error", "check_grid", "CHECK_POINTS_PER_DECADE",
           "CHECK_DECADES"]


#: Points per decade of the grid on which the factorisation discrepancy is measured.
CHECK_POINTS_PER_DECADE = 10


#: Decades beyond the corners covered by that check grid.
CHECK_DECADES = 2.0


@dataclass(frozen=True, eq=False)
class FactoredMagnitude:
    """|G(jw)| = gain * w^origin * prod|jw - z_i| / prod|jw - p_j| of a rational G.

    Only the magnitude matters, so G need not be stable: poles and zeros may lie
    anywhere except that a pole on the imaginary axis makes |G| unbounded there
    (a certificate then fails at that frequency).

    Attributes
    ----------
    gain : float
        |leading coefficient ratio| (> 0).
    origin : int
        Net number of exact roots at s = 0 (zeros minus poles): |G| ~ w^origin as
        w -> 0 when no other root is at the origin.
    zeros, poles : ndarray of complex
        The nonzero roots.
    log_error : float
        Measured bound on |log|G|_factored - log|G|_coefficients| when G was built
        from polynomial coefficients (the roots are computed numerically); 0 for a
        G given by its roots.  Products add the errors of their factors.

    Examples
    --------
    >>> import control
    >>> G = FactoredMagnitude.from_system(control.tf([1, 0], [1, 2, 100]))
    >>> G.origin, G.poles.size
    (1, 2)
    >>> round(float(G.magnitude([10.0])[0]), 12)
    0.5
    """

    gain: float
    origin: int
    zeros: ComplexArray
    poles: ComplexArray
    log_error: float = 0.0

    def __post_init__(self) -> None:
        zeros = np.array(self.zeros, dtype=complex, copy=True).ravel()
        poles = np.array(self.poles, dtype=complex, copy=True).ravel()
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise InvalidWeightError(f"gain of a factored magnitude must be finite and > 0, got {self.gain!r}")
        for name, roots in (("zeros", zeros), ("poles", poles)):
            if not np.all(np.isfinite(roots)):
                raise InvalidWeightError(f"{name} must be finite, got {roots}")
            if np.any(roots == 0):
                raise InvalidWeightError(
                    f"{name} must not contain exact roots at s = 0: count them in 'origin'"
                )
        object.__setattr__(self, "zeros", zeros)
        object.__setattr__(self, "poles", poles)
        object.__setattr__(self, "origin", int(self.origin))
        object.__setattr__(self, "gain", float(self.gain))
        if not (math.isfinite(self.log_error) and self.log_error >= 0):
            raise InvalidWeightError(f"log_error must be finite and >= 0, got {self.log_error!r}")
        object.__setattr__(self, "log_error", float(self.log_error))

    # -- constructors ------------------------------------------------------ #

    @classmethod
    def from_roots(
        cls, gain: float, zeros: ArrayLike = (), poles: ArrayLike = ()
    ) -> "FactoredMagnitude":
        """From a gain and roots; exact roots at s = 0 are counted into ``origin``.

        Parameters
        ----------
        gain : float
            The leading coefficient ratio (its absolute value is used; nonzero).
        zeros, poles : array_like of complex
            Roots of the numerator and the denominator.
        """
        zeros = np.asarray(zeros, dtype=complex).ravel()
        poles = np.asarray(poles, dtype=complex).ravel()
        origin = int(np.count_nonzero(zeros == 0) - np.count_nonzero(poles == 0))
        return cls(abs(float(gain)), origin, zeros[zeros != 0], poles[poles != 0])

    @classmethod
    def from_polynomials(
        cls, numerators: Sequence[ArrayLike], denominators: Sequence[ArrayLike] = ()
    ) -> "FactoredMagnitude":
        """|prod numerators / prod denominators| from ascending coefficient arrays.

        Each polynomial is factored separately (its exact zeros at s = 0 are counted
        from its zero low-order coefficients, the rest by ``numpy.roots``), which
        is more accurate than factoring the product.

        Raises
        ------
        InvalidWeightError
            If a polynomial is zero or has non-finite coefficients.
        """
        gain = 1.0
        origin = 0
        roots: dict[int, list[ComplexArray]] = {1: [], -1: []}
        references: list[tuple[int, FloatArray]] = []
        for sign, group in ((1, numerators), (-1, denominators)):
            for values in group:
                coefficients = polynomial.trim(np.asarray(values, dtype=float))
                if not np.all(np.isfinite(coefficients)) or not np.any(coefficients):
                    raise InvalidWeightError(
                        f"polynomial coefficients must be finite and not all zero, got {coefficients}"
                    )
                multiplicity = polynomial.origin_multiplicity(coefficients)
                reduced = coefficients[multiplicity:]
                origin += sign * multiplicity
                gain *= abs(float(reduced[-1])) ** sign
                roots[sign].append(np.roots(reduced[::-1]).astype(complex))
                references.append((sign, coefficients.copy()))
        zeros = np.concatenate(roots[1]) if roots[1] else np.zeros(0, complex)
        poles = np.concatenate(roots[-1]) if roots[-1] else np.zeros(0, complex)
        factored = cls(gain, origin, zeros, poles)
        return cls(gain, origin, zeros, poles, factorisation_error(factored, references))

    @classmethod
    def from_system(cls, system: object) -> "FactoredMagnitude":
        """|G(jw)| of a SISO continuous python-control TransferFunction or StateSpace.

        Raises
        ------
        InvalidWeightError
            If ``system`` is not a SISO continuous-time TransferFunction/StateSpace.
        """
        if not isinstance(system, (control.TransferFunction, control.StateSpace)):
            raise InvalidWeightError(
                f"expected a python-control TransferFunction or StateSpace, got {type(system).__name__}"
            )
        if system.ninputs != 1 or system.noutputs != 1:
            raise InvalidWeightError(
                f"expected a SISO system, got {system.noutputs} outputs x {system.ninputs} inputs"
            )
        if not system.isctime():
            raise InvalidWeightError(f"expected a continuous-time system (dt = 0), got dt = {system.dt}")
        transfer = control.tf(system)
        return cls.from_polynomials(
            [polynomial.from_descending(transfer.num[0][0])],
            [polynomial.from_descending(transfer.den[0][0])],
        )

    # -- algebra ----------------------------------------------------------- #

    def __mul__(self, other: "FactoredMagnitude") -> "FactoredMagnitude":
        if not isinstance(other, FactoredMagnitude):
            return NotImplemented
        return FactoredMagnitude(
            self.gain * other.gain,
            self.origin + other.origin,
            np.concatenate([self.zeros, other.zeros]),
            np.concatenate([self.poles, other.poles]),
            self.log_error + other.log_error,
        )

    def inverse(self) -> "FactoredMagnitude":
        """|1 / G|."""
        return FactoredMagnitude(1.0 / self.gain, -self.origin, self.poles, self.zeros, self.log_error)

    def scaled(self, factor: float) -> "FactoredMagnitude":
        """|factor * G| (factor nonzero)."""
        return FactoredMagnitude(
            self.gain * abs(float(factor)), self.origin, self.zeros, self.poles, self.log_error
        )

    # -- evaluation -------------------------------------------------------- #

    @property
    def roots(self) -> tuple[ComplexArray, FloatArray]:
        """All nonzero roots and their signs (+1 zeros, -1 poles)."""
        points = np.concatenate([self.zeros, self.poles])
        signs = np.concatenate([np.ones(self.zeros.size), -np.ones(self.poles.size)])
        return points, signs

    @property
    def corner_frequencies(self) -> FloatArray:
        """Sorted magnitudes of the nonzero roots (rad/s)."""
        points, _ = self.roots
        return np.unique(np.abs(points))

    @property
    def low_frequency_power(self) -> int:
        """nu such that |G(jw)| ~ c w^nu as w -> 0."""
        return self.origin

    @property
    def high_frequency_power(self) -> int:
        """rho such that |G(jw)| ~ gain w^rho as w -> infinity."""
        return self.origin + self.zeros.size - self.poles.size

    @property
    def low_frequency_coefficient(self) -> float:
        """c in |G(jw)| ~ c w^nu as w -> 0."""
        return float(self.gain * np.prod(np.abs(self.zeros)) / np.prod(np.abs(self.poles)))

    def log_magnitude(self, omega: ArrayLike) -> FloatArray:
        """log|G(jw)| from the factored form (w = 0 gives +-inf when origin != 0)."""
        w = np.asarray(omega, dtype=float)
        return self.low_chart().log_value(w)

    def magnitude(self, omega: ArrayLike) -> FloatArray:
        """|G(jw)| from the factored form."""
        with np.errstate(over="ignore"):
            return np.exp(self.log_magnitude(omega))

    # -- charts ------------------------------------------------------------ #

    def low_chart(self) -> Chart:
        """t = w: |jw - r| = |w - c| with c = -j r."""
        points, signs = self.roots
        return Chart(math.log(self.gain), self.origin, -1j * points, signs)

    def high_chart(self) -> Chart:
        """t = 1/w: |w - c| = |c| |t - 1/c| / t."""
        points, signs = self.roots
        c = -1j * points
        log_constant = math.log(self.gain) + float(np.sum(signs * np.log(np.abs(c))))
        return Chart(log_constant, -self.high_frequency_power, 1.0 / c, signs)


def check_grid(corners: FloatArray) -> FloatArray:
    """Log grid over the corners widened by CHECK_DECADES (around 1 rad/s without corners)."""
    corners = corners[np.isfinite(corners) & (corners > 0)]
    if corners.size == 0:
        corners = np.array([1.0])
    low = math.log10(corners.min()) - CHECK_DECADES
    high = math.log10(corners.max()) + CHECK_DECADES
    return np.logspace(low, high, int(math.ceil((high - low) * CHECK_POINTS_PER_DECADE)) + 1)


def factorisation_error(factored: FactoredMagnitude, references: list[tuple[int, FloatArray]]) -> float:
    """max |log|G|_factored - log|G|_coefficients| on a check grid over G's corners."""
    omega = check_grid(factored.corner_frequencies)
    s = 1j * omega
    reference = np.zeros(omega.shape)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for sign, coefficients in references:
            reference = reference + sign * np.log(np.abs(polynomial.evaluate(coefficients, s)))
    value = factored.log_magnitude(omega)
    usable = np.isfinite(reference) & np.isfinite(value)
    if not np.any(usable):
        return 0.0
    return float(np.max(np.abs(value[usable] - reference[usable])))

"""The parametrised weight W(s) = g s^(-r) prod_i Z_i(s) / prod_j P_j(s) of the fits.

The factors are normalised to 1 at s = 0: quadratics s^2/w^2 + 2 zeta s/w + 1 and,
for an odd degree, one s/w + 1.  The parameters (log w, log zeta) make every factor
stable and minimum phase by construction (zeta > 0 covers complex and real pairs);
:class:`Shape` gives log|W(jw)| and its Jacobian in closed form, the roots of a
parameter vector and the parameters of given roots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .arrays import ComplexArray, FloatArray

__all__ = ["Shape", "factor_parameters", "MIN_DAMPING", "MAX_DAMPING", "PARAMETER_DECADES"]


#: Damping range of the fitted quadratic factors (zeta > 1: a real pair).
MIN_DAMPING, MAX_DAMPING = 1e-4, 1e3


#: The factor frequencies may lie this many decades beyond the grid.
PARAMETER_DECADES = 2.0


@dataclass(frozen=True)
class Shape:
    """Factor layout of W = g s^-r prod Z_i / prod P_j (normalised factors).

    ``kinds`` lists (is_quadratic, sign) per factor, zeros (+1) first; parameters are
    (log w, log zeta) for a quadratic and (log w) for a linear factor.
    """

    kinds: tuple[tuple[bool, int], ...]
    integrators: int

    @classmethod
    def of_degrees(cls, zeros: int, poles: int, integrators: int) -> "Shape":
        kinds: list[tuple[bool, int]] = []
        for count, sign in ((zeros, 1), (poles, -1)):
            kinds += [(True, sign)] * (count // 2) + ([(False, sign)] if count % 2 else [])
        return cls(tuple(kinds), integrators)

    @property
    def size(self) -> int:
        return sum(2 if quadratic else 1 for quadratic, _ in self.kinds)

    def log_magnitude(self, theta: FloatArray, omega: FloatArray,
                      jacobian: bool = True) -> tuple[FloatArray, FloatArray | None]:
        """log|W(jw)/g| (integrators included) and its Jacobian in theta."""
        value = -self.integrators * np.log(omega)
        columns: list[FloatArray] = []
        index = 0
        for quadratic, sign in self.kinds:
            u = omega / math.exp(theta[index])
            if quadratic:
                zeta2 = math.exp(2.0 * theta[index + 1])
                u2 = u * u
                f = (1.0 - u2) ** 2 + 4.0 * zeta2 * u2
                value = value + sign * 0.5 * np.log(f)
                if jacobian:
                    columns.append(sign * (2.0 * u2 * (1.0 - u2) - 4.0 * zeta2 * u2) / f)
                    columns.append(sign * 4.0 * zeta2 * u2 / f)
                index += 2
            else:
                f = 1.0 + u * u
                value = value + sign * 0.5 * np.log(f)
                if jacobian:
                    columns.append(sign * (-u * u / f))
                index += 1
        if not jacobian:
            return value, None
        matrix = np.column_stack(columns) if columns else np.zeros((omega.size, 0))
        return value, matrix

    def roots(self, theta: FloatArray) -> tuple[ComplexArray, ComplexArray, float]:
        """Zeros, poles (integrators excluded) and the factor that makes factors monic."""
        zeros: list[complex] = []
        poles: list[complex] = []
        scale = 0.0  # log of prod (1/w^2 or 1/w) over zeros minus poles
        index = 0
        for quadratic, sign in self.kinds:
            w = math.exp(theta[index])
            if quadratic:
                zeta = math.exp(theta[index + 1])
                if zeta < 1.0:
                    root = complex(-zeta * w, w * math.sqrt(1.0 - zeta * zeta))
                    pair = [root, root.conjugate()]
                else:
                    first = -w * (zeta + math.sqrt(zeta * zeta - 1.0))
                    pair = [complex(first), complex(w * w / first)]
                scale -= sign * 2.0 * math.log(w)
                index += 2
            else:
                pair = [complex(-w)]
                scale -= sign * math.log(w)
                index += 1
            (zeros if sign > 0 else poles).extend(pair)
        return np.array(zeros, dtype=complex), np.array(poles, dtype=complex), scale

    def parameters_from_roots(self, zeros: ArrayLike, poles: ArrayLike, floor: float,
                              bounds: tuple[FloatArray, FloatArray]) -> FloatArray | None:
        """theta for given roots (reflected to the left half plane; None if the counts differ)."""
        theta: list[float] = []
        groups = {1: factor_parameters(zeros, floor), -1: factor_parameters(poles, floor)}
        for sign in (1, -1):
            expected = [quadratic for quadratic, s in self.kinds if s == sign]
            got = groups[sign]
            if [item[0] for item in got] != expected:
                return None
            for quadratic, values in got:
                theta.extend(values)
        return np.clip(np.array(theta), bounds[0], bounds[1])

    def bounds(self, omega: FloatArray) -> tuple[FloatArray, FloatArray]:
        low_w = math.log(omega[0]) - PARAMETER_DECADES * math.log(10.0)
        high_w = math.log(omega[-1]) + PARAMETER_DECADES * math.log(10.0)
        lower: list[float] = []
        upper: list[float] = []
        for quadratic, _ in self.kinds:
            lower.append(low_w)
            upper.append(high_w)
            if quadratic:
                lower.append(math.log(MIN_DAMPING))
                upper.append(math.log(MAX_DAMPING))
        return np.array(lower), np.array(upper)


def factor_parameters(roots: ArrayLike, floor: float) -> list[tuple[bool, list[float]]]:
    """Group roots into normalised factors: complex pairs, paired reals, one lone real.

    Roots are reflected into the left half plane (the magnitude is unchanged) and
    their magnitudes floored at ``floor`` (a zero at s = 0 becomes a slow real zero).
    Quadratics come first, as in :meth:`Shape.of_degrees`.
    """
    values = np.asarray(roots, dtype=complex).ravel()
    values = -np.abs(values.real) + 1j * values.imag
    magnitudes = np.abs(values)
    complex_roots = values[(values.imag > 1e-9 * magnitudes) & (magnitudes > floor)]
    reals = np.sort(np.maximum(np.abs(values[np.abs(values.imag) <= 1e-9 * magnitudes].real), floor))
    # a complex pair below the floor counts as two slow reals
    small = values[(values.imag > 1e-9 * magnitudes) & (magnitudes <= floor)]
    reals = np.sort(np.concatenate([reals, np.full(2 * small.size, floor)]))
    factors: list[tuple[bool, list[float]]] = []
    for root in complex_roots:
        w = abs(root)
        zeta = min(max(-root.real / w, MIN_DAMPING), MAX_DAMPING)
        factors.append((True, [math.log(w), math.log(zeta)]))
    lone: list[tuple[bool, list[float]]] = []
    start = 0
    if reals.size % 2:
        lone.append((False, [math.log(reals[0])]))
        start = 1
    for first, second in zip(reals[start::2], reals[start + 1::2]):
        w = math.sqrt(first * second)
        zeta = min(max(0.5 * (first + second) / w, 1.0), MAX_DAMPING)
        factors.append((True, [math.log(w), math.log(zeta)]))
    return factors + lone

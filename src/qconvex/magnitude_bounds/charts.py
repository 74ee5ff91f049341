"""A factored magnitude in one chart variable, with closed-form interval enclosures.

|G| = exp(log_constant) t^origin prod |t - points|^signs on t in [0, t_max]: the chart
t = w covers low frequencies, t = 1/w high frequencies (w -> infinity is t = 0).
:meth:`Chart.log_range` encloses log|G| over intervals (the natural enclosure: each
factor |t - c| has a closed-form range), :meth:`Chart.log_derivative_range` its
derivative (for the mean-value form of :func:`qconvex.magnitude_bounds.certify`).

References
----------
.. [1] R. E. Moore, R. B. Kearfott and M. J. Cloud, *Introduction to Interval
   Analysis*, SIAM, 2009, ch. 6 (mean-value form).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Chart", "FloatArray", "ComplexArray"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True, eq=False)
class Chart:
    """A factored magnitude written in one chart variable t (t = w or t = 1/w)."""

    log_constant: float
    origin: int
    points: ComplexArray
    signs: FloatArray

    def log_value(self, t: FloatArray) -> FloatArray:
        t = np.asarray(t, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            value = np.full(t.shape, self.log_constant)
            if self.origin:
                value = value + self.origin * np.log(t)
            if self.points.size:
                distance = np.abs(t[..., None] - self.points)
                value = value + np.sum(self.signs * np.log(distance), axis=-1)
        return value

    def log_range(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Enclosure [lo, hi] of log|G(t)| over each interval [t1, t2]."""
        lo = np.full(t1.shape, self.log_constant)
        hi = lo.copy()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.origin:
                end1, end2 = self.origin * np.log(t1), self.origin * np.log(t2)
                lo = lo + np.minimum(end1, end2)
                hi = hi + np.maximum(end1, end2)
            if self.points.size:
                re, im = self.points.real, np.abs(self.points.imag)
                a, b = t1[:, None], t2[:, None]
                gap = np.maximum(np.maximum(re - b, a - re), 0.0)
                log_min = np.log(np.hypot(im, gap))
                log_max = np.log(np.maximum(np.hypot(a - re, im), np.hypot(b - re, im)))
                zero = self.signs > 0
                lo = lo + np.sum(np.where(zero, log_min, -log_max), axis=1)
                hi = hi + np.sum(np.where(zero, log_max, -log_min), axis=1)
        return lo, hi

    def log_derivative_range(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Enclosure of d/dt log|G(t)| over [t1, t2] (t1 > 0; +-inf where singular)."""
        lo = np.zeros(t1.shape)
        hi = np.zeros(t1.shape)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.origin:
                end1, end2 = self.origin / t1, self.origin / t2
                lo = lo + np.minimum(end1, end2)
                hi = hi + np.maximum(end1, end2)
            if self.points.size:
                re, h = self.points.real, np.abs(self.points.imag)
                u1, u2 = t1[:, None] - re, t2[:, None] - re
                g1, g2 = u1 / (u1**2 + h**2), u2 / (u2**2 + h**2)
                term_lo, term_hi = np.minimum(g1, g2), np.maximum(g1, g2)
                with_h = h > 0
                peak = 0.5 / np.where(with_h, h, 1.0)
                term_hi = np.where(with_h & (u1 <= h) & (h <= u2), peak, term_hi)
                term_lo = np.where(with_h & (u1 <= -h) & (-h <= u2), -peak, term_lo)
                singular = ~with_h & (u1 <= 0) & (u2 >= 0)
                term_lo = np.where(singular, -np.inf, term_lo)
                term_hi = np.where(singular, np.inf, term_hi)
                zero = self.signs > 0
                lo = lo + np.sum(np.where(zero, term_lo, -term_hi), axis=1)
                hi = hi + np.sum(np.where(zero, term_hi, -term_lo), axis=1)
        return lo, hi

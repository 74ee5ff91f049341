"""The result of a weight fit: :class:`FittedWeight` and its :class:`Tightness`.

The tightness of an upper bound |W| >= m is log10(|W| / m) on the fit grid; its mean
is the trapezoid integral over log10 w divided by the band's width in decades, the
quantity the fit minimises (:mod:`qconvex.closed_loop.weight_fitting.fit`).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, (23) and (27).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import ArrayLike

from ...errors import InvalidGridError
from ...formatting import frequency_text
from ...magnitude_bounds import FactoredMagnitude, MagnitudeCertificate
from ...weights import validate_frequencies
from .arrays import ComplexArray, FloatArray

__all__ = ["Tightness", "FittedWeight", "tightness", "tightness_of", "log_weights", "check_target"]


@dataclass(frozen=True)
class Tightness:
    """How tightly |W| bounds the target m from above: log10(|W| / m) on the fit grid.

    Attributes
    ----------
    maximum, mean, minimum : float
        Over the grid; ``mean`` is the integral over log10 w divided by the band's
        width in decades (trapezoid rule).  ``minimum`` >= 0 on the grid.
    points : int
        Grid size.
    band : tuple of float
        (lowest, highest) grid frequency, rad/s.
    """

    maximum: float
    mean: float
    minimum: float
    points: int
    band: tuple[float, float]

    def __str__(self) -> str:
        return (f"log10(|W|/m): max {self.maximum:.4f}, mean {self.mean:.4f}, min "
                f"{self.minimum:.2e} over {self.points} points in "
                f"[{self.band[0]:.3g}, {self.band[1]:.3g}] rad/s")


def check_target(target: ArrayLike, omega: FloatArray) -> FloatArray:
    values = np.array(target, dtype=float, copy=True)
    if values.shape != omega.shape:
        raise InvalidGridError(
            f"target must have one value per frequency: got {values.shape} for {omega.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(values) | (values <= 0))
    if bad.size:
        raise InvalidGridError(
            f"target must be finite and > 0, got {values[bad[0]]!r} at {omega[bad[0]]:.6g} rad/s "
            f"(index {bad[0]})"
        )
    return values


def tightness(weight: object, frequencies: ArrayLike, target: ArrayLike) -> Tightness:
    """log10(|W(jw)| / m(w)) statistics of any weight against target data.

    Parameters
    ----------
    weight : control.TransferFunction or control.StateSpace
        The weight (integrators allowed).
    frequencies : array_like
        Positive increasing frequencies (rad/s).
    target : array_like
        m(w) > 0 at those frequencies.

    Returns
    -------
    Tightness
    """
    omega = validate_frequencies(frequencies, "frequencies")
    values = check_target(target, omega)
    magnitude = FactoredMagnitude.from_system(weight).magnitude(omega)
    return tightness_of(np.log(magnitude) - np.log(values), omega)


def tightness_of(log_ratio: FloatArray, omega: FloatArray) -> Tightness:
    ratio = log_ratio / math.log(10.0)
    weights = log_weights(omega)
    return Tightness(float(np.max(ratio)), float(weights @ ratio), float(np.min(ratio)),
                     int(omega.size), (float(omega[0]), float(omega[-1])))


def log_weights(omega: FloatArray) -> FloatArray:
    """Trapezoid weights in log w, normalised to sum 1 (uniform for a single point)."""
    if omega.size == 1:
        return np.ones(1)
    x = np.log(omega)
    weights = np.zeros(omega.size)
    steps = np.diff(x)
    weights[:-1] += 0.5 * steps
    weights[1:] += 0.5 * steps
    return weights / weights.sum()


@dataclass(frozen=True, repr=False)
class FittedWeight:
    """A fitted stable, minimum-phase rational weight and its certificate.

    Attributes
    ----------
    system : control.TransferFunction
        The weight W (W_TD or W_C).
    zeros, poles : ndarray of complex
        Its zeros and poles other than the exact integrators (all Re < 0).
    gain : float
        Leading-coefficient ratio: W = gain prod(s - z) / (s^integrators prod(s - p)).
    integrators : int
        Exact poles at s = 0 (the q + 1 integral factors kept from W_SD for W_C).
    order : int
        Number of poles other than the integrators.
    excess : int
        Numerator degree minus ``order`` (> 0: an improper W_TD).
    margin : float
        The relative margin the weight was fitted and certified for.
    tightness : Tightness
        log10(|W| / m) on the fit grid, m the target including the margin.
    certificate : MagnitudeCertificate or None
        Proof of the continuous-frequency bound ((23) or (27)); None for a plain data fit.
    frequencies : ndarray
        The fit grid (rad/s), refinement points included.
    refinements : int
        Grid refinements made after continuous-frequency violations.
    gain_raises : int
        Final gain raises needed.
    fits : int
        Local optimisations run.
    elapsed : float
        Seconds.
    description : str
        What was fitted.
    """

    system: control.TransferFunction
    zeros: ComplexArray
    poles: ComplexArray
    gain: float
    integrators: int
    order: int
    excess: int
    margin: float
    tightness: Tightness
    certificate: MagnitudeCertificate | None
    frequencies: FloatArray = field(repr=False)
    refinements: int = 0
    gain_raises: int = 0
    fits: int = 0
    elapsed: float = 0.0
    description: str = ""

    @property
    def certified(self) -> bool:
        """True when the continuous-frequency certificate holds."""
        return self.certificate is not None and self.certificate.proven

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("weight", self.description or "-"),
            ("order / excess / integrators", f"{self.order} / {self.excess} / {self.integrators}"),
            ("margin", f"{self.margin:.6g}"),
            ("tightness", str(self.tightness)),
            ("certificate", "none (grid only)" if self.certificate is None else
             f"{self.certificate.status.value}, worst margin {self.certificate.worst_margin:.6g} at "
             f"{frequency_text(self.certificate.worst_frequency)}"),
            ("refinements / gain raises / fits", f"{self.refinements} / {self.gain_raises} / {self.fits}"),
            ("time", f"{self.elapsed:.3g} s"),
        ]
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        certified = "grid only" if self.certificate is None else self.certificate.status.value
        return (f"FittedWeight(order={self.order}, margin={self.margin:.4g}, tightness max="
                f"{self.tightness.maximum:.4g} mean={self.tightness.mean:.4g}, {certified})")

    def __str__(self) -> str:
        return self.summary()

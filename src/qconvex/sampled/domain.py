"""The evaluation domain of sampled problems: delta(e^(j w Ts)) on the unit circle.

A :class:`SampledDomain` is what a :class:`~qconvex.sampled.SampledProblem` hands to
the gridded convex machinery (see :mod:`qconvex.domains`): the rows of (29) are the
same polynomials of the filter, evaluated at x = delta(e^(j w Ts)) instead of j w,
so the fixed-pole SOCP, its certificate and the pole updates of
:mod:`qconvex.convex` design Q(z) in the delta operator without a second
implementation.  Only four facts change:

* the variable: delta(w) = (e^(j w Ts) - 1) / Ts (:func:`delta_variable`);
* stability: a delta-pole p is stable iff |1 + Ts p| < 1 (z-pole inside the circle);
* the stability grid of a pole update: Re(N / N_k) > 0 must hold on the whole unit
  circle (argument principle on |z| = 1), so it is a log grid up to pi / Ts joined
  with a uniform grid on (0, pi / Ts] (the circle's linear frequency scale near
  Nyquist);
* base grids stop at the Nyquist frequency (:meth:`SampledProblem.frequency_grid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domains import STABILITY_MARGIN_DECADES, STABILITY_POINTS_PER_DECADE
from .frequency import check_sampling_time, delta_variable, nyquist_frequency, sampled_grid

__all__ = ["SampledDomain", "UNIFORM_STABILITY_POINTS"]

#: Uniformly spaced points on (0, pi/Ts] added to the log stability grid.
UNIFORM_STABILITY_POINTS = 256


@dataclass(frozen=True)
class SampledDomain:
    """Sampled time: x(w) = delta(e^(j w Ts)), stability in the disc |1 + Ts delta| < 1.

    Parameters
    ----------
    sampling_time : float
        Ts in seconds.

    Examples
    --------
    >>> domain = SampledDomain(0.1)
    >>> domain.is_stable([-5.0]), domain.is_stable([-25.0])   # z = 0.5 and z = -1.5
    (True, False)
    """

    sampling_time: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "sampling_time", check_sampling_time(self.sampling_time))

    def variable(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """delta(e^(j w Ts)).

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        return delta_variable(omega, self.sampling_time)

    def is_stable(self, poles: ArrayLike) -> bool:
        """Every z-pole 1 + Ts p strictly inside the unit circle.

        Parameters
        ----------
        poles : array_like
            Roots of N in delta.
        """
        z = 1.0 + self.sampling_time * np.asarray(poles, dtype=complex)
        return bool(np.all(np.abs(z) < 1.0))

    def stability_grid(self, frequencies: NDArray, poles: NDArray) -> NDArray[np.float64]:
        """A log grid up to pi/Ts joined with a uniform one (see the module notes).

        Parameters
        ----------
        frequencies : ndarray
            The active grid (rad/s).
        poles : ndarray
            The current delta-poles (their magnitudes set the low end).
        """
        nyquist = nyquist_frequency(self.sampling_time)
        magnitudes = np.abs(np.asarray(poles, dtype=complex))
        low = min(float(np.min(frequencies)), float(magnitudes.min())) * 10.0 ** (-STABILITY_MARGIN_DECADES)
        low = min(low, nyquist * 10.0 ** (-STABILITY_MARGIN_DECADES))
        points = int(math.ceil(math.log10(nyquist / low) * STABILITY_POINTS_PER_DECADE)) + 2
        uniform = np.linspace(0.0, nyquist, UNIFORM_STABILITY_POINTS + 1)[1:]
        return sampled_grid(self.sampling_time, low, points,
                            include=np.concatenate([uniform, magnitudes]))

    def frequency_grid(self, problem: Any, points: int, decades: float,
                       include: ArrayLike = ()) -> NDArray[np.float64]:
        """The problem's base grid up to Nyquist (:meth:`SampledProblem.frequency_grid`).

        Parameters
        ----------
        problem : SampledProblem
            The problem.
        points : int
            Log-spaced points.
        decades : float
            Margin below the lowest characteristic frequency.
        include : array_like, optional
            Further frequencies.
        """
        return problem.frequency_grid(points, decades, include)

    def validate_grid(self, problem: Any, grid: ArrayLike) -> NDArray[np.float64]:
        """:meth:`SampledProblem.validate_grid`.

        Parameters
        ----------
        problem : SampledProblem
            The problem.
        grid : array_like
            Frequencies in rad/s (at most pi/Ts).
        """
        return problem.validate_grid(grid)

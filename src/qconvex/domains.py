"""Where the responses of (29) live: the evaluation variable of the gridded methods.

The gridded convex machinery (:mod:`qconvex.convex`) evaluates polynomials of the
filter at a complex variable x(w) for each grid frequency w and needs four facts
about that variable; a problem states them through its ``domain``:

=====================  =====================================  ===================================
                       continuous time (this module)          sampled (:mod:`qconvex.sampled`)
=====================  =====================================  ===================================
variable x(w)          s = j w                                delta = (e^(j w Ts) - 1) / Ts
stable poles           Re p < 0                               |1 + Ts p| < 1
stability grid         log grid beyond the band and poles     the unit circle, 0 < w <= pi / Ts
base grid              :func:`qconvex.grids.frequency_grid`   up to the Nyquist frequency
=====================  =====================================  ===================================

A problem without a ``domain`` attribute is continuous time (:func:`domain_of`), so
problem types written before this hook keep working unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Domain", "ContinuousDomain", "CONTINUOUS", "domain_of",
           "STABILITY_POINTS_PER_DECADE", "STABILITY_MARGIN_DECADES"]

#: Points per decade of the stability grid of a pole update.
STABILITY_POINTS_PER_DECADE = 30
#: Decades the continuous stability grid extends beyond the active grid and the poles.
STABILITY_MARGIN_DECADES = 3.0


class Domain(Protocol):
    """The evaluation variable of a problem, as the gridded methods use it."""

    def variable(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """x(w) at frequencies w (rad/s)."""

    def is_stable(self, poles: ArrayLike) -> bool:
        """Whether roots of N in this variable give a stable filter."""

    def stability_grid(self, frequencies: NDArray, poles: NDArray) -> NDArray[np.float64]:
        """Frequencies on which Re(N / N_k) > 0 keeps a pole update stable."""

    def frequency_grid(self, problem: Any, points: int, decades: float,
                       include: ArrayLike = ()) -> NDArray[np.float64]:
        """A default base grid for the problem."""

    def validate_grid(self, problem: Any, grid: ArrayLike) -> NDArray[np.float64]:
        """A checked copy of a user base grid."""


@dataclass(frozen=True)
class ContinuousDomain:
    """Continuous time: x(w) = j w, stability in the open left half plane.

    Examples
    --------
    >>> CONTINUOUS.variable([2.0]).tolist()
    [2j]
    >>> CONTINUOUS.is_stable([-1.0, -2.0 + 3.0j])
    True
    """

    def variable(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """j w.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        return 1j * np.asarray(omega, dtype=float)

    def is_stable(self, poles: ArrayLike) -> bool:
        """All poles strictly in the open left half plane.

        Parameters
        ----------
        poles : array_like
            Roots of N in s.
        """
        return bool(np.all(np.real(np.asarray(poles, dtype=complex)) < 0.0))

    def stability_grid(self, frequencies: NDArray, poles: NDArray) -> NDArray[np.float64]:
        """Log grid reaching STABILITY_MARGIN_DECADES past the grid and the poles.

        Parameters
        ----------
        frequencies : ndarray
            The active grid (rad/s).
        poles : ndarray
            The current poles (their magnitudes are included).

        Notes
        -----
        Re(N / N_k) >= 1 - r > 0 on the imaginary axis keeps the number of unstable
        zeros of N equal to that of N_k (none), by the argument principle; the grid
        samples the axis where N / N_k varies (near the poles) and far beyond.
        """
        magnitudes = np.abs(np.asarray(poles, dtype=complex))
        low = min(np.min(frequencies), magnitudes.min()) * 10.0 ** (-STABILITY_MARGIN_DECADES)
        high = max(np.max(frequencies), magnitudes.max()) * 10.0**STABILITY_MARGIN_DECADES
        points = int(math.ceil(math.log10(high / low) * STABILITY_POINTS_PER_DECADE))
        return np.unique(np.concatenate([np.logspace(math.log10(low), math.log10(high), points),
                                         magnitudes]))

    def frequency_grid(self, problem: Any, points: int, decades: float,
                       include: ArrayLike = ()) -> NDArray[np.float64]:
        """:func:`qconvex.grids.frequency_grid`.

        Parameters
        ----------
        problem : StackedProblem
            The problem.
        points : int
            Log-spaced points.
        decades : float
            Margin beyond the characteristic frequencies.
        include : array_like, optional
            Further frequencies.
        """
        from .grids import frequency_grid

        return frequency_grid(problem, points, decades, include=include)

    def validate_grid(self, problem: Any, grid: ArrayLike) -> NDArray[np.float64]:
        """:func:`qconvex.grids.validate_grid`.

        Parameters
        ----------
        problem : StackedProblem
            The problem.
        grid : array_like
            Frequencies in rad/s.
        """
        from .grids import validate_grid

        return validate_grid(problem, grid)


#: The domain of every continuous-time problem.
CONTINUOUS = ContinuousDomain()


def domain_of(problem: object) -> Domain:
    """The problem's ``domain``, or :data:`CONTINUOUS` when it declares none.

    Parameters
    ----------
    problem : object
        An InnerLoopProblem, a SampledProblem, or another problem type.

    Examples
    --------
    >>> domain_of(object()) is CONTINUOUS
    True
    """
    return getattr(problem, "domain", CONTINUOUS)

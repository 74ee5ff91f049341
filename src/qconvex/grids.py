"""Frequency grids for the gridded methods, and the check that a grid fits a problem.

A gridded design is only as good as its grid: a grid that stops short of a weight's
corner frequency, or steps over it, lets the optimiser violate the bound where it
matters.  :func:`validate_grid` rejects such grids with a message naming the corner;
the continuous-frequency certificate of the gridded methods then catches what
happens between grid points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidGridError
from .problem import StackedProblem
from .weights import validate_frequencies

__all__ = ["frequency_grid", "validate_grid", "MAX_GRID_SPACING_DECADES"]

#: Largest log10 step allowed around a corner frequency by :func:`validate_grid`.
MAX_GRID_SPACING_DECADES = 0.25


def frequency_grid(
    problem: StackedProblem,
    points: int = 1000,
    decades: float = 3.0,
    include: ArrayLike = (),
) -> NDArray[np.float64]:
    """A log-spaced grid over the problem's band, with its corner frequencies added.

    Parameters
    ----------
    problem : StackedProblem
        Sets the band (:meth:`StackedProblem.frequency_band`) and the corners.
    points : int, optional
        Number of log-spaced points (before the corners and ``include`` are merged).
    decades : float, optional
        Margin beyond the outermost characteristic frequencies.
    include : array_like, optional
        Further frequencies (rad/s) to include, e.g. a filter's pole magnitudes.

    Returns
    -------
    ndarray
        Sorted unique frequencies in rad/s.  For frequency-data weights, the data's
        own frequencies (the problem is defined only there).
    """
    data = problem.data_frequencies()
    if data is not None:
        return data
    if points < 2:
        raise InvalidGridError(f"points must be >= 2, got {points}")
    low, high = problem.frequency_band(decades)
    extra = np.asarray(include, dtype=float).ravel()
    extra = extra[np.isfinite(extra) & (extra > 0)]
    if extra.size:
        low, high = min(low, extra.min() / 10), max(high, extra.max() * 10)
    grid = np.logspace(np.log10(low), np.log10(high), points)
    return np.unique(np.concatenate([grid, problem.characteristic_frequencies(), extra]))


def validate_grid(
    problem: StackedProblem,
    grid: ArrayLike,
    max_spacing_decades: float = MAX_GRID_SPACING_DECADES,
) -> NDArray[np.float64]:
    """Check a user grid against a problem and return a validated copy.

    Rules: finite, positive, strictly increasing; every characteristic frequency of
    the weights (pole/zero magnitudes, 0 dB crossings) lies inside the grid's range;
    and around each of them the grid steps by at most ``max_spacing_decades``.

    Raises
    ------
    InvalidGridError
        Naming the first violated rule, the offending value and the fix.
    """
    omega = validate_frequencies(grid, "grid")
    data = problem.data_frequencies()
    if data is not None:
        missing = np.setdiff1d(omega, data)
        if missing.size:
            raise InvalidGridError(
                f"grid point {missing[0]:.6g} rad/s is not a data frequency of the "
                "frequency-response weights; use a subset of weight.frequencies"
            )
        return omega
    log_grid = np.log10(omega)
    for corner in problem.characteristic_frequencies():
        if corner < omega[0] or corner > omega[-1]:
            raise InvalidGridError(
                f"grid [{omega[0]:.4g}, {omega[-1]:.4g}] rad/s misses the weights' corner "
                f"frequency {corner:.6g} rad/s; extend it to cover "
                f"{problem.frequency_band(1.0)[0]:.3g}..{problem.frequency_band(1.0)[1]:.3g} rad/s"
            )
        index = int(np.searchsorted(omega, corner))
        left = log_grid[max(index - 1, 0)]
        right = log_grid[min(index, omega.size - 1)]
        if right - left > max_spacing_decades:
            raise InvalidGridError(
                f"grid steps from {10 ** left:.4g} to {10 ** right:.4g} rad/s over the "
                f"weights' corner frequency {corner:.6g} rad/s ({right - left:.2f} decades > "
                f"{max_spacing_decades}); add points near the corner"
            )
    return omega

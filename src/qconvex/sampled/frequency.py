"""Frequencies of a sampled-data problem: the unit circle, the delta variable, the w-plane.

A discrete-time filter with sampling time Ts is evaluated on the unit circle
z = e^(j w Ts), 0 <= w <= pi / Ts (the Nyquist frequency; beyond it the responses
repeat).  Two changes of variable are used throughout :mod:`qconvex.sampled`:

* the **delta operator** delta = (z - 1) / Ts (Middleton and Goodwin), in which Q is
  designed: on the circle

      delta(w) = (e^(j w Ts) - 1) / Ts = (2 j / Ts) sin(w Ts / 2) e^(j w Ts / 2),

  computed in the product form so that it has full relative accuracy at low
  frequency (e^(j w Ts) - 1 cancels).  delta(w) = j w (1 + O(w Ts)), so the
  delta-domain coefficients of a filter tend to its continuous-time ones as Ts -> 0;
* the **w-plane** (bilinear transform) w = (2 / Ts) (z - 1) / (z + 1), in which it
  is verified: it maps the unit circle onto the imaginary axis,

      w(e^(j w Ts)) = j nu,   nu = (2 / Ts) tan(w Ts / 2),

  0 <= w < pi / Ts onto 0 <= nu < inf (Nyquist goes to infinity), so the
  H-infinity norm on the unit circle *is* a continuous-time H-infinity norm in w, and
  the project's continuous evaluator (:func:`qconvex.evaluate`, Hamiltonian method)
  certifies discrete designs without a second implementation.  In terms of delta,
  w = delta / (1 + delta Ts / 2).

References
----------
R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A Unified
Approach*, Prentice Hall, 1990 (the delta operator).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidGridError
from ..weights import validate_frequencies

__all__ = [
    "check_sampling_time",
    "nyquist_frequency",
    "delta_variable",
    "z_variable",
    "to_w_plane_frequency",
    "from_w_plane_frequency",
    "validate_sampled_grid",
    "sampled_grid",
    "NYQUIST_TOLERANCE",
]

#: Relative slack allowed above pi / Ts before a frequency counts as above Nyquist
#: (a user's own pi / Ts may differ from ours in the last bits); such frequencies are
#: set to pi / Ts exactly.
NYQUIST_TOLERANCE = 1e-12


def check_sampling_time(sampling_time: object) -> float:
    """Validate a sampling time Ts and return it as a float.

    Parameters
    ----------
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If Ts is not a finite number > 0 (``True``, python-control's "unspecified"
        sampling time, is rejected too).

    Examples
    --------
    >>> check_sampling_time(1e-3)
    0.001
    """
    if isinstance(sampling_time, bool) or not isinstance(sampling_time, (int, float, np.floating, np.integer)):
        raise ValueError(
            f"sampling_time must be a positive number of seconds, got {sampling_time!r}"
        )
    value = float(sampling_time)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(
            f"sampling_time must be finite and > 0 s, got {sampling_time!r}"
        )
    return value


def nyquist_frequency(sampling_time: float) -> float:
    """pi / Ts in rad/s.

    Parameters
    ----------
    sampling_time : float
        Ts in seconds.

    Examples
    --------
    >>> round(nyquist_frequency(1e-3), 6)
    3141.592654
    """
    return math.pi / check_sampling_time(sampling_time)


def delta_variable(omega: ArrayLike, sampling_time: float) -> NDArray[np.complex128]:
    """delta(e^(j w Ts)) = (e^(j w Ts) - 1) / Ts on the unit circle.

    Parameters
    ----------
    omega : array_like
        Frequencies in rad/s.
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    ndarray of complex

    Notes
    -----
    Computed as (2 j / Ts) sin(w Ts / 2) e^(j w Ts / 2): no cancellation, so
    |delta(w)| / w has full relative accuracy for w Ts down to the underflow range.

    Examples
    --------
    >>> import numpy as np
    >>> d = delta_variable([1.0], 1e-6)
    >>> bool(abs(d[0] - 1j) < 1e-6)
    True
    """
    ts = check_sampling_time(sampling_time)
    theta = np.asarray(omega, dtype=float) * ts
    return (2j / ts) * np.sin(theta / 2.0) * np.exp(0.5j * theta)


def z_variable(omega: ArrayLike, sampling_time: float) -> NDArray[np.complex128]:
    """z = e^(j w Ts).

    Parameters
    ----------
    omega : array_like
        Frequencies in rad/s.
    sampling_time : float
        Ts in seconds.
    """
    return np.exp(1j * np.asarray(omega, dtype=float) * check_sampling_time(sampling_time))


def to_w_plane_frequency(omega: ArrayLike, sampling_time: float) -> NDArray[np.float64]:
    """nu = (2 / Ts) tan(w Ts / 2), the w-plane frequency of w (Nyquist -> inf).

    Parameters
    ----------
    omega : array_like
        Frequencies in rad/s, 0 <= w <= pi / Ts.
    sampling_time : float
        Ts in seconds.
    """
    ts = check_sampling_time(sampling_time)
    omega = np.asarray(omega, dtype=float)
    nyquist = math.pi / ts
    with np.errstate(over="ignore"):
        nu = (2.0 / ts) * np.tan(omega * ts / 2.0)
    return np.where(omega >= nyquist, np.inf, nu)


def from_w_plane_frequency(nu: ArrayLike, sampling_time: float) -> NDArray[np.float64]:
    """w = (2 / Ts) arctan(nu Ts / 2), the inverse of :func:`to_w_plane_frequency`.

    Parameters
    ----------
    nu : array_like
        w-plane frequencies (rad/s of the variable w); ``inf`` maps to pi / Ts.
    sampling_time : float
        Ts in seconds.
    """
    ts = check_sampling_time(sampling_time)
    return (2.0 / ts) * np.arctan(np.asarray(nu, dtype=float) * ts / 2.0)


def validate_sampled_grid(
    grid: ArrayLike,
    sampling_time: float,
    name: str = "grid",
    allow_nyquist: bool = True,
) -> NDArray[np.float64]:
    """Check a frequency grid of a sampled problem and return a validated copy.

    Parameters
    ----------
    grid : array_like
        Frequencies in rad/s.
    sampling_time : float
        Ts in seconds.
    name : str, optional
        Name used in messages.
    allow_nyquist : bool, optional
        Whether w = pi / Ts itself is allowed (it is not for frequency-data weights:
        the w-plane maps it to infinity).

    Returns
    -------
    ndarray

    Raises
    ------
    InvalidGridError
        If the grid is not finite, positive and strictly increasing, or a frequency
        lies above the Nyquist frequency (at it, when ``allow_nyquist`` is False).

    Examples
    --------
    >>> validate_sampled_grid([1.0, 10.0], 1e-3).tolist()
    [1.0, 10.0]
    """
    omega = validate_frequencies(grid, name)
    nyquist = nyquist_frequency(sampling_time)
    near = np.abs(omega - nyquist) <= NYQUIST_TOLERANCE * nyquist
    omega = np.where(near, nyquist, omega)
    above = np.flatnonzero(omega > nyquist)
    if above.size:
        raise InvalidGridError(
            f"{name} has {omega[above[0]]:.6g} rad/s above the Nyquist frequency pi/Ts = "
            f"{nyquist:.6g} rad/s (Ts = {sampling_time:.6g} s); discrete-time responses "
            "repeat beyond it, so keep the grid in (0, pi/Ts]"
        )
    if not allow_nyquist and np.any(omega >= nyquist):
        raise InvalidGridError(
            f"{name} reaches the Nyquist frequency {nyquist:.6g} rad/s; frequency data "
            "must lie strictly below pi/Ts (the w-plane maps pi/Ts to infinity)"
        )
    if np.unique(omega).size != omega.size:
        raise InvalidGridError(f"{name} has two points that both round to pi/Ts; drop one")
    return omega


def sampled_grid(
    sampling_time: float,
    low: float,
    points: int,
    include: ArrayLike = (),
    include_nyquist: bool = True,
) -> NDArray[np.float64]:
    """A log-spaced grid from ``low`` to the Nyquist frequency.

    Parameters
    ----------
    sampling_time : float
        Ts in seconds.
    low : float
        Lowest frequency (rad/s), below pi / Ts.
    points : int
        Number of log-spaced points (>= 2).
    include : array_like, optional
        Further frequencies to merge in (those outside (0, pi/Ts] are dropped).
    include_nyquist : bool, optional
        End at pi / Ts itself (rational weights) or one log step below it
        (frequency data).

    Returns
    -------
    ndarray
        Sorted unique frequencies in rad/s.

    Raises
    ------
    InvalidGridError
        If ``points`` < 2 or ``low`` is not in (0, pi/Ts).
    """
    nyquist = nyquist_frequency(sampling_time)
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InvalidGridError(f"points must be an integer >= 2, got {points!r}")
    if not (math.isfinite(low) and 0.0 < low < nyquist):
        raise InvalidGridError(
            f"the lowest grid frequency must lie in (0, pi/Ts) = (0, {nyquist:.6g}) rad/s, got {low!r}"
        )
    if include_nyquist:
        grid = np.logspace(math.log10(low), math.log10(nyquist), points)
        grid[-1] = nyquist
    else:
        grid = np.logspace(math.log10(low), math.log10(nyquist), points + 1)[:-1]
    extra = np.asarray(include, dtype=float).ravel()
    top = nyquist if include_nyquist else grid[-1]
    extra = extra[np.isfinite(extra) & (extra > 0.0) & (extra <= top)]
    return np.unique(np.concatenate([grid, extra]))

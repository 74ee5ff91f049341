"""Plants with a transport delay e^(-s Td), discretised exactly (zero-order hold).

A sampled-data DOB sees the plant through a zero-order hold and a sampler.  For
P(s) = C (sI - A)^-1 B + D with an input delay Td = l Ts + tau (l an integer,
0 <= tau < Ts: Td need not be a multiple of Ts), the held input reaches the plant
as u[k - l - 1] during [k Ts, k Ts + tau) and u[k - l] during [k Ts + tau, (k+1) Ts),
so, exactly (Astrom and Wittenmark, section 2.3),

    x[k+1] = Phi x[k] + Gamma_1 u[k - l - 1] + Gamma_0 u[k - l],
    y[k]   = C x[k] + D u[k - l - 1]          (tau > 0; D u[k - l] when tau = 0),

    Phi = e^(A Ts),  Gamma_0 = int_0^(Ts - tau) e^(A s) ds B,
    Gamma_1 = e^(A (Ts - tau)) int_0^tau e^(A s) ds B,

and the discrete transfer function is

    P_d(z) = z^-l [ C (zI - Phi)^-1 (Gamma_0 + Gamma_1 z^-1) + D z^-1 ].

:func:`sampled_plant` returns this as a python-control ``StateSpace`` (the delay as
l + 1 extra states); :func:`sampled_plant_response` evaluates it on the unit circle
in the delta form zI - Phi = Ts (delta I - A_delta), A_delta = (Phi - I) / Ts = A Psi /
Ts with Psi = int_0^Ts e^(A s) ds computed by one matrix exponential (no
cancellation in Phi - I for fast sampling).

The plant family checks use these exact responses: the discrete multiplicative error
Delta_i = P_d,i / Pn_d - 1 (:func:`sampled_multiplicative_errors`) and the inner-loop
robust-stability condition (12) on the unit circle, |Delta_i Q| < 1
(:func:`check_plant_family`).  For *design*, the delay is carried by the weights
(W_TD bounds |Delta|), not by Q.

References
----------
K. J. Astrom and B. Wittenmark, *Computer-Controlled Systems*, 3rd ed., 1997,
section 2.3 (sampling of systems with time delay).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .delta import as_delta_filter
from .frequency import check_sampling_time, delta_variable, validate_sampled_grid, z_variable

__all__ = [
    "DelaySplit",
    "split_delay",
    "sampled_plant",
    "sampled_plant_response",
    "sampled_multiplicative_errors",
    "PlantFamilyCheck",
    "check_plant_family",
    "DELAY_SNAP_TOLERANCE",
]

#: A fractional delay within this fraction of a sample of an integer number of
#: samples is taken as that integer (Td = 2 Ts computed in floating point).
DELAY_SNAP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class DelaySplit:
    """Td = samples * Ts + fraction, 0 <= fraction < Ts.

    Attributes
    ----------
    samples : int
        l, the whole samples of delay.
    fraction : float
        tau in seconds.
    """

    samples: int
    fraction: float


def split_delay(delay: float, sampling_time: float) -> DelaySplit:
    """Split a delay into whole samples and a fraction of a sample.

    Parameters
    ----------
    delay : float
        Td >= 0 in seconds.
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    DelaySplit

    Raises
    ------
    ValueError
        If Td is negative or not finite, or Ts is invalid.

    Examples
    --------
    >>> split_delay(1e-5, 60 / 7200 / 220).samples
    0
    >>> split_delay(2e-3, 1e-3)
    DelaySplit(samples=2, fraction=0.0)
    """
    ts = check_sampling_time(sampling_time)
    if not (isinstance(delay, (int, float)) and math.isfinite(delay) and delay >= 0):
        raise ValueError(f"delay must be finite and >= 0 s, got {delay!r}")
    ratio = float(delay) / ts
    nearest = round(ratio)
    if abs(ratio - nearest) <= DELAY_SNAP_TOLERANCE:
        return DelaySplit(int(nearest), 0.0)
    samples = int(math.floor(ratio))
    return DelaySplit(samples, float(delay) - samples * ts)


def _continuous_ss(plant: object) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    if not isinstance(plant, (control.TransferFunction, control.StateSpace)):
        raise TypeError(f"plant must be a python-control TransferFunction or StateSpace, got {type(plant).__name__}")
    if not plant.isctime():
        raise ValueError(f"plant must be continuous time (dt = 0), got dt = {plant.dt!r}")
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise ValueError(f"plant must be SISO, got {plant.noutputs} x {plant.ninputs}")
    system = control.ss(plant)
    return (np.asarray(system.A, dtype=float), np.asarray(system.B, dtype=float),
            np.asarray(system.C, dtype=float), np.asarray(system.D, dtype=float))


def _integrals(a: NDArray, b: NDArray, t: float) -> tuple[NDArray, NDArray]:
    """(e^(A t), int_0^t e^(A s) ds B) from one matrix exponential."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a * t
    block[:n, n:] = b * t
    exponential = scipy.linalg.expm(block)
    return exponential[:n, :n], exponential[:n, n:]


def _hold_matrices(a, b, ts, tau):
    """Phi, Gamma_0, Gamma_1 and A_delta = (Phi - I) / Ts of the module notes."""
    n = a.shape[0]
    phi, _ = _integrals(a, b, ts)
    _, psi = _integrals(a, np.eye(n), ts)            # int_0^Ts e^(A s) ds
    a_delta = a @ psi / ts
    exp_rest, gamma0 = _integrals(a, b, ts - tau)
    if tau > 0:
        _, partial = _integrals(a, b, tau)
        gamma1 = exp_rest @ partial
    else:
        gamma1 = np.zeros_like(b)
    return phi, gamma0, gamma1, a_delta


def sampled_plant(plant: object, sampling_time: float, delay: float = 0.0) -> control.StateSpace:
    """The exact zero-order-hold equivalent of P(s) e^(-s Td).

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        P(s), continuous time, SISO, proper.
    sampling_time : float
        Ts in seconds.
    delay : float, optional
        Td >= 0 in seconds (any value, not only multiples of Ts).

    Returns
    -------
    control.StateSpace
        ``dt = Ts``; states: those of P, then one for the fractional delay (if
        tau > 0), then l for the whole samples.

    Raises
    ------
    TypeError, ValueError
        For a plant that is not a SISO continuous python-control system, or an
        invalid Ts or Td.

    Examples
    --------
    >>> import control
    >>> Pd = sampled_plant(control.tf([1.0], [1.0, 1.0]), 0.1, delay=0.25)
    >>> Pd.nstates, Pd.dt    # 1 plant state + 1 fractional + 2 whole samples
    (4, 0.1)
    """
    ts = check_sampling_time(sampling_time)
    split = split_delay(delay, ts)
    a, b, c, d = _continuous_ss(plant)
    n = a.shape[0]
    phi, gamma0, gamma1, _ = _hold_matrices(a, b, ts, split.fraction)
    fractional = 1 if split.fraction > 0 else 0
    l = split.samples
    size = n + fractional + l
    ad = np.zeros((size, size))
    bd = np.zeros((size, 1))
    cd = np.zeros((1, size))
    dd = np.zeros((1, 1))
    ad[:n, :n] = phi
    cd[0, :n] = c[0]
    shift = n + fractional
    # shift register eta_1..eta_l: eta_1[k+1] = u[k], eta_(i+1)[k+1] = eta_i[k]
    if l:
        bd[shift, 0] = 1.0
        for i in range(1, l):
            ad[shift + i, shift + i - 1] = 1.0

    def feed_state(rows: slice, vector: NDArray) -> None:
        """Add vector * u[k - l] to the update of the given states."""
        if l:
            ad[rows, shift + l - 1] += vector
        else:
            bd[rows, 0] += vector

    feed_state(slice(0, n), gamma0[:, 0])
    if fractional:
        # xi[k] = u[k - l - 1]: x gets Gamma_1 xi, y gets D xi
        feed_state(slice(n, n + 1), np.ones(1))
        ad[:n, n] = gamma1[:, 0]
        cd[0, n] = d[0, 0]
    elif l:
        cd[0, shift + l - 1] = d[0, 0]
    else:
        dd[0, 0] = d[0, 0]
    return control.ss(ad, bd, cd, dd, ts)


def sampled_plant_response(
    plant: object, sampling_time: float, omega: ArrayLike, delay: float = 0.0
) -> NDArray[np.complex128]:
    """P_d(e^(j w Ts)) of the exact ZOH equivalent of P(s) e^(-s Td), in delta form.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        P(s), continuous time, SISO.
    sampling_time : float
        Ts in seconds.
    omega : array_like
        Frequencies in (0, pi/Ts], rad/s.
    delay : float, optional
        Td >= 0 in seconds.

    Returns
    -------
    ndarray of complex

    Raises
    ------
    InvalidGridError
        If a frequency is above the Nyquist frequency.

    Notes
    -----
    P_d = z^-l [ C (delta I - A_delta)^-1 (Gamma_0 + Gamma_1 z^-1) / Ts + D z^-1 ]
    (the D z^-1 term and Gamma_1 only when tau > 0; D alone when tau = 0).
    """
    ts = check_sampling_time(sampling_time)
    omega = validate_sampled_grid(np.atleast_1d(np.asarray(omega, dtype=float)), ts, "omega")
    split = split_delay(delay, ts)
    a, b, c, d = _continuous_ss(plant)
    n = a.shape[0]
    _, gamma0, gamma1, a_delta = _hold_matrices(a, b, ts, split.fraction)
    z = z_variable(omega, ts)
    delta = delta_variable(omega, ts)
    if n:
        shifted = delta[:, None, None] * np.eye(n) - a_delta
        inputs = (gamma0[None, :, :] + gamma1[None, :, :] / z[:, None, None]) / ts
        states = np.linalg.solve(shifted, inputs)
        value = (c[None, :, :] @ states)[:, 0, 0]
    else:
        value = np.zeros(omega.shape, dtype=complex)
    value = value + (d[0, 0] / z if split.fraction > 0 else d[0, 0])
    return value * z ** (-split.samples)


def sampled_multiplicative_errors(
    plants: Sequence[object],
    nominal_plant: object,
    sampling_time: float,
    omega: ArrayLike,
    delay: float = 0.0,
    nominal_delay: float = 0.0,
) -> NDArray[np.complex128]:
    """Delta_i(e^(j w Ts)) = P_d,i / Pn_d - 1 for a plant family (discrete form of (11)).

    Parameters
    ----------
    plants : sequence of control.TransferFunction or control.StateSpace
        The continuous plants P_i (delay-free rational parts).
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn: continuous (discretised here by ZOH with ``nominal_delay``) or already
        discrete with ``dt = Ts``.
    sampling_time : float
        Ts in seconds.
    omega : array_like
        Frequencies in (0, pi/Ts].
    delay : float, optional
        Td of the plants (s).
    nominal_delay : float, optional
        Delay included in the nominal model, if it is continuous.

    Returns
    -------
    ndarray of complex, shape (len(plants), len(omega))
    """
    ts = check_sampling_time(sampling_time)
    omega = validate_sampled_grid(np.atleast_1d(np.asarray(omega, dtype=float)), ts, "omega")
    if isinstance(nominal_plant, (control.TransferFunction, control.StateSpace)) and \
            nominal_plant.isdtime(strict=True):
        if nominal_plant.dt is True or float(nominal_plant.dt) != ts:
            raise ValueError(f"the discrete nominal plant has dt = {nominal_plant.dt!r}, not Ts = {ts!r}")
        nominal = np.asarray(nominal_plant(z_variable(omega, ts)), dtype=complex).reshape(-1)
    else:
        nominal = sampled_plant_response(nominal_plant, ts, omega, nominal_delay)
    return np.array([sampled_plant_response(p, ts, omega, delay) / nominal - 1.0 for p in plants])


@dataclass(frozen=True)
class PlantFamilyCheck:
    """The sampled inner-loop robust-stability check (12) over a plant family, on a grid.

    Attributes
    ----------
    frequencies : ndarray
        The grid (rad/s).
    peaks : ndarray
        max_w |Delta_i Q| for each plant i.
    peak : float
        The largest of them.
    peak_frequency : float
        Where it occurs (rad/s).
    worst_plant : int
        Its index in the family.
    holds : bool
        True when peak < 1 (robust stability of the inner loop by the small-gain
        condition (12), at the grid frequencies).
    """

    frequencies: NDArray[np.float64]
    peaks: NDArray[np.float64]
    peak: float
    peak_frequency: float
    worst_plant: int
    holds: bool


def check_plant_family(
    q_filter: object,
    plants: Sequence[object],
    nominal_plant: object,
    sampling_time: float,
    omega: ArrayLike,
    delay: float = 0.0,
    nominal_delay: float = 0.0,
) -> PlantFamilyCheck:
    """max |Delta_i(e^(j w Ts)) Q(e^(j w Ts))| over a plant family, with exact delayed responses.

    Parameters
    ----------
    q_filter : DeltaFilter or control.TransferFunction
        Q(z) with ``dt = Ts``.
    plants, nominal_plant, sampling_time, omega, delay, nominal_delay
        As in :func:`sampled_multiplicative_errors`.

    Returns
    -------
    PlantFamilyCheck

    Examples
    --------
    >>> import control
    >>> from qconvex.sampled import make_delta_filter
    >>> from qconvex import Structure
    >>> Ts = 1e-3
    >>> q = make_delta_filter([1.0, 1e-2], [], Structure(1, 1, 0), Ts)
    >>> P = control.tf([1.0], [1.0, 0.0])
    >>> check = check_plant_family(q, [1.2 * P], P, Ts, [1.0, 10.0, 100.0], delay=2.5e-4)
    >>> check.holds
    True
    """
    ts = check_sampling_time(sampling_time)
    f = as_delta_filter(q_filter, ts)
    omega = validate_sampled_grid(np.atleast_1d(np.asarray(omega, dtype=float)), ts, "omega")
    errors = sampled_multiplicative_errors(plants, nominal_plant, ts, omega, delay, nominal_delay)
    values = np.abs(errors * f.response(omega)[None, :])
    peaks = values.max(axis=1)
    worst = int(np.argmax(peaks))
    index = int(np.argmax(values[worst]))
    return PlantFamilyCheck(
        frequencies=omega, peaks=peaks, peak=float(peaks[worst]),
        peak_frequency=float(omega[index]), worst_plant=worst, holds=bool(peaks[worst] < 1.0),
    )

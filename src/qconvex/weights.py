"""Weighting functions of problem (29): constructors and validated internal forms.

Users pass weights as python-control objects (``TransferFunction``, ``StateSpace``
or ``FrequencyResponseData``).  This module provides

* constructors users expect: :func:`makeweight` (DC gain, crossover, high-frequency
  gain, order), :func:`integral_weight` (the regularised integral weight
  1/(s + lambda)^(q+1) of (8)) and :func:`frequency_data_weight` (measured data);
* :func:`validate_weight`, which turns a user object into a
  :class:`RationalWeight` or :class:`FrequencyDataWeight`: SISO, continuous time,
  finite, stable (poles strictly in the left half plane; the performance weight may
  also have exact integrators, the q + 1 integral factors of (7)-(8)), and proper
  unless the role allows an improper high-pass.

The internal forms evaluate W(jw) (jw)^p from poles and zeros with integrators
cancelled symbolically, which is what the exact evaluation of W_C (1 - Q) needs
when 1 - Q has a zero of order q + 1 at s = 0.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", the weights of (8) and (29).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import polynomial
from .errors import InvalidGridError, InvalidWeightError
from .realization import Realization, zpk_cascade

__all__ = [
    "RationalWeight",
    "FrequencyDataWeight",
    "Weight",
    "makeweight",
    "integral_weight",
    "frequency_data_weight",
    "validate_weight",
    "validate_frequencies",
]

#: A pole counts as unstable when Re(p) >= -STABILITY_MARGIN * |p| (damping ratio
#: below 1e-10 is a marginal weight in any finite precision).
STABILITY_MARGIN = 1e-10


@dataclass(frozen=True)
class RationalWeight:
    """A validated rational weight W(s) = gain * prod(s - z) / (s^r prod(s - p)).

    Attributes
    ----------
    zeros : ndarray of complex
        Finite zeros (exact zeros at s = 0 included, after cancelling integrators).
    poles : ndarray of complex
        Poles other than the r integrators; all with Re < 0.
    gain : float
        The leading-coefficient ratio.
    integrators : int
        r, the number of exact poles at s = 0.
    system : control.TransferFunction
        The weight as a python-control object.
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    integrators: int
    system: control.TransferFunction = field(repr=False)

    @property
    def is_frequency_data(self) -> bool:
        """False: this weight is known on continuous frequency."""
        return False

    @property
    def excess(self) -> int:
        """deg(numerator) - deg(denominator): > 0 for an improper (high-pass) weight."""
        return self.zeros.size - self.poles.size - self.integrators

    @property
    def corner_frequencies(self) -> NDArray[np.float64]:
        """Sorted magnitudes of the nonzero poles and zeros (rad/s)."""
        values = np.abs(np.concatenate([self.zeros, self.poles]))
        return np.unique(values[values > 0])

    def response(self, omega: ArrayLike, s_power: int = 0) -> NDArray[np.complex128]:
        """W(jw) (jw)^s_power, with the integrators cancelled against s_power first.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s (w = 0 allowed when the result is finite there).
        s_power : int, optional
            Power of s multiplying the weight.
        """
        s = 1j * np.asarray(omega, dtype=float)
        value = np.full(s.shape, self.gain, dtype=complex)
        for zero in self.zeros:
            value = value * (s - zero)
        for pole in self.poles:
            value = value / (s - pole)
        power = s_power - self.integrators
        if power:
            with np.errstate(divide="ignore", invalid="ignore"):
                value = value * s**power
        return value

    def realization(self, frequency_scale: float, extra_poles: int = 0) -> Realization:
        """Cascade realisation of W(w0 s') / (s' + 1)^extra_poles, integrators excluded.

        Parameters
        ----------
        frequency_scale : float
            w0 of the scaled variable s' = s / w0.
        extra_poles : int, optional
            Number of poles at s' = -1 to add; used to make an improper weight
            proper (the callers multiply the Q part by (s' + 1)^extra_poles).

        Returns
        -------
        Realization
            Realisation in s' of gain * prod(s - z) / prod(s - p) / (s'+1)^extra.
        """
        w0 = float(frequency_scale)
        zeros = self.zeros / w0
        poles = np.concatenate([self.poles / w0, -np.ones(extra_poles)])
        gain = self.gain * w0 ** (self.zeros.size - self.poles.size)
        return zpk_cascade(zeros, poles, gain)

    def power_realization(self, frequency_scale: float, s_power: int) -> tuple[Realization, int]:
        """Cascade realisation of W(s) s^s_power, made proper, in s' = s / w0.

        The r integrators of W cancel against s^s_power exactly (s_power >= r), and
        the remaining s_power - r zeros at s = 0 join the weight's own zeros, so the
        cascade pairs them with its slowest poles: realising them apart (next to a
        filter part) loses the weight's low-frequency gain for a regularised weight
        1/(s + lambda)^(q+1) with small lambda.

        Parameters
        ----------
        frequency_scale : float
            w0 of the scaled variable.
        s_power : int
            Power of s multiplying the weight; at least the number of integrators.

        Returns
        -------
        realization : Realization
            Realisation in s' of W(w0 s') (w0 s')^s_power / (s' + 1)^extra.
        extra : int
            Poles at s' = -1 added to make it proper; the caller multiplies the
            other factor of the product by (s' + 1)^extra.

        Raises
        ------
        ValueError
            If s_power is below the number of integrators.
        """
        if s_power < self.integrators:
            raise ValueError(
                f"s^{s_power} cannot cancel the {self.integrators} integrators of the weight"
            )
        w0 = float(frequency_scale)
        zeros = np.concatenate([self.zeros / w0, np.zeros(s_power - self.integrators)])
        extra = max(zeros.size - self.poles.size, 0)
        poles = np.concatenate([self.poles / w0, -np.ones(extra)])
        # W(w0 s') (w0 s')^p = gain w0^(nz + p - r - np) prod(s' - z/w0) s'^(p - r) / prod(s' - p/w0)
        gain = self.gain * w0 ** (self.zeros.size + s_power - self.integrators - self.poles.size)
        return zpk_cascade(zeros, poles, gain), extra


@dataclass(frozen=True)
class FrequencyDataWeight:
    """A weight known only at given frequencies (measured or derived data).

    Attributes
    ----------
    frequencies : ndarray
        Strictly increasing positive frequencies in rad/s.
    values : ndarray of complex
        W(j frequencies).
    system : control.FrequencyResponseData
        The weight as a python-control object.
    """

    frequencies: NDArray[np.float64]
    values: NDArray[np.complex128]
    system: control.FrequencyResponseData = field(repr=False)

    @property
    def is_frequency_data(self) -> bool:
        """True: this weight is known only at :attr:`frequencies`."""
        return True

    @property
    def integrators(self) -> int:
        """Frequency data carries no exact integrators."""
        return 0

    @property
    def excess(self) -> int:
        """Frequency data is treated as proper (its growth is in the data)."""
        return 0

    @property
    def corner_frequencies(self) -> NDArray[np.float64]:
        """The data's lowest and highest frequency."""
        return np.array([self.frequencies[0], self.frequencies[-1]])

    def response(self, omega: ArrayLike, s_power: int = 0) -> NDArray[np.complex128]:
        """W(jw) (jw)^s_power at frequencies that belong to the data.

        Raises
        ------
        InvalidGridError
            If a frequency is not one of the data frequencies (frequency data are
            not interpolated: the gridded methods use the data's own grid).
        """
        omega = np.asarray(omega, dtype=float)
        index = np.searchsorted(self.frequencies, omega)
        index = np.clip(index, 0, self.frequencies.size - 1)
        matched = np.isclose(self.frequencies[index], omega, rtol=1e-12, atol=0.0)
        if not np.all(matched):
            missing = omega[~matched].ravel()[:3]
            raise InvalidGridError(
                f"frequency-data weight is not known at {missing} rad/s; use the "
                "data's own frequencies (weight.frequencies) as the grid"
            )
        value = self.values[index]
        if s_power:
            value = value * (1j * omega) ** s_power
        return value


Weight = Union[RationalWeight, FrequencyDataWeight]


def validate_frequencies(frequencies: ArrayLike, name: str = "frequencies") -> NDArray[np.float64]:
    """Return a copy of a frequency grid after checking it is usable.

    Raises
    ------
    InvalidGridError
        If the grid is empty, not 1-D, has NaN/inf, non-positive or non-increasing
        entries; the message shows the first offending entry.
    """
    grid = np.array(frequencies, dtype=float, copy=True)
    if grid.ndim != 1 or grid.size == 0:
        raise InvalidGridError(f"{name} must be a non-empty 1-D array, got shape {grid.shape}")
    bad = np.flatnonzero(~np.isfinite(grid))
    if bad.size:
        raise InvalidGridError(
            f"{name} contains a non-finite value {grid[bad[0]]} at index {bad[0]}; "
            "remove NaN/inf entries"
        )
    bad = np.flatnonzero(grid <= 0)
    if bad.size:
        raise InvalidGridError(
            f"{name} must be positive (rad/s), got {grid[bad[0]]} at index {bad[0]}"
        )
    bad = np.flatnonzero(np.diff(grid) <= 0)
    if bad.size:
        raise InvalidGridError(
            f"{name} must be strictly increasing, got {grid[bad[0]]} then "
            f"{grid[bad[0] + 1]} at index {bad[0]}; sort it and drop duplicates"
        )
    return grid


def frequency_data_weight(frequencies: ArrayLike, values: ArrayLike) -> control.FrequencyResponseData:
    """A weight given by frequency-response data, as a python-control FRD object.

    Parameters
    ----------
    frequencies : array_like
        Strictly increasing positive frequencies in rad/s.
    values : array_like
        Complex (or real, taken as zero-phase) weight values at those frequencies.

    Returns
    -------
    control.FrequencyResponseData

    Raises
    ------
    InvalidGridError
        If the frequencies are not usable (see :func:`validate_frequencies`), the
        values are not finite, or the two lengths differ.

    See Also
    --------
    makeweight, integral_weight : rational weights.

    Examples
    --------
    >>> import numpy as np
    >>> w = np.logspace(0, 3, 50)
    >>> W = frequency_data_weight(w, 0.1 * (1 + 1j * w / 10))
    >>> W.omega.size
    50
    """
    grid = validate_frequencies(frequencies)
    data = np.array(values, dtype=complex, copy=True)
    if data.shape != grid.shape:
        raise InvalidGridError(
            f"values must have one entry per frequency: got {data.shape} values for "
            f"{grid.shape} frequencies"
        )
    bad = np.flatnonzero(~np.isfinite(data))
    if bad.size:
        raise InvalidGridError(
            f"values contain a non-finite entry {data[bad[0]]} at index {bad[0]} "
            f"(frequency {grid[bad[0]]} rad/s); remove or repair that sample"
        )
    return control.frd(data, grid)


def makeweight(
    dc_gain: float,
    crossover_frequency: float,
    high_frequency_gain: float,
    order: int = 1,
    crossover_gain: float = 1.0,
) -> control.TransferFunction:
    """A first- or higher-order shaping weight, as MATLAB's ``makeweight``.

    Parameters
    ----------
    dc_gain : float
        |W(0)| (>= 0).
    crossover_frequency : float
        Frequency (rad/s) where |W(jw)| = ``crossover_gain``.
    high_frequency_gain : float
        |W(j inf)| (>= 0).
    order : int, optional
        Number of identical first-order factors.
    crossover_gain : float, optional
        Gain at ``crossover_frequency`` (default 1, i.e. 0 dB); it must lie strictly
        between ``dc_gain`` and ``high_frequency_gain``.

    Returns
    -------
    control.TransferFunction
        W(s) = ((g_inf s + w g_0) / (s + w))^order with g_0 = dc_gain^(1/order),
        g_inf = high_frequency_gain^(1/order).

    Raises
    ------
    InvalidWeightError
        If the gains are negative or not finite, or ``crossover_gain`` does not lie
        strictly between the DC and high-frequency gains.

    See Also
    --------
    integral_weight : the weight of (8) with q + 1 integral factors.
    frequency_data_weight : a weight from measured magnitudes.

    Notes
    -----
    For one factor with gains g_0, g_inf and target magnitude c at w_c,
    |W(j w_c)|^2 = (g_inf^2 w_c^2 + w^2 g_0^2) / (w_c^2 + w^2) = c^2 gives
    w = w_c sqrt((c^2 - g_inf^2) / (g_0^2 - c^2)), with c = crossover_gain^(1/order).

    Examples
    --------
    >>> W = makeweight(0.01, 100.0, 10.0)
    >>> print(round(abs(W(100j)), 12))
    1.0
    """
    values = {"dc_gain": dc_gain, "crossover_frequency": crossover_frequency,
              "high_frequency_gain": high_frequency_gain, "crossover_gain": crossover_gain}
    for name, value in values.items():
        if not np.isfinite(value) or value < 0:
            raise InvalidWeightError(f"{name} must be finite and >= 0, got {value!r}")
    if crossover_frequency <= 0:
        raise InvalidWeightError(
            f"crossover_frequency must be > 0 rad/s, got {crossover_frequency!r}"
        )
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise InvalidWeightError(f"order must be an integer >= 1, got {order!r}")
    low, high = sorted((dc_gain, high_frequency_gain))
    if not low < crossover_gain < high:
        raise InvalidWeightError(
            f"crossover_gain={crossover_gain!r} must lie strictly between dc_gain="
            f"{dc_gain!r} and high_frequency_gain={high_frequency_gain!r}"
        )
    g0 = dc_gain ** (1.0 / order)
    ginf = high_frequency_gain ** (1.0 / order)
    c = crossover_gain ** (1.0 / order)
    corner = crossover_frequency * np.sqrt((c**2 - ginf**2) / (g0**2 - c**2))
    factor = control.tf([ginf, corner * g0], [1.0, corner])
    weight = factor
    for _ in range(order - 1):
        weight = weight * factor
    return weight


def integral_weight(
    internal_model_order: int,
    crossover_frequency: float = 1.0,
    regularisation: float = 0.0,
) -> control.TransferFunction:
    """The integral performance weight (w_c / (s + lambda))^(q+1) of equation (8).

    Parameters
    ----------
    internal_model_order : int
        q >= 0; the weight has q + 1 integral factors, so a Q with a_i = b_i for
        i <= q (eq. (7)) makes W_C (1 - Q) finite at s = 0.
    crossover_frequency : float, optional
        w_c in rad/s; for lambda = 0, |W(j w_c)| = 1.
    regularisation : float, optional
        lambda >= 0 of (8).  lambda = 0 gives exact integrators, which the
        frequency-domain methods and the evaluator handle exactly; the H-infinity
        route needs lambda > 0 (no poles on the imaginary axis).

    Returns
    -------
    control.TransferFunction

    Raises
    ------
    InvalidWeightError
        If q < 0 or the frequencies are not finite and admissible.

    See Also
    --------
    makeweight : a first- or higher-order shaping weight.

    Examples
    --------
    >>> W = integral_weight(1, crossover_frequency=10.0)
    >>> print(round(abs(W(10j)), 12))
    1.0
    """
    q = internal_model_order
    if isinstance(q, bool) or not isinstance(q, (int, np.integer)) or q < 0:
        raise InvalidWeightError(f"internal_model_order must be an integer >= 0, got {q!r}")
    if not np.isfinite(crossover_frequency) or crossover_frequency <= 0:
        raise InvalidWeightError(
            f"crossover_frequency must be finite and > 0 rad/s, got {crossover_frequency!r}"
        )
    if not np.isfinite(regularisation) or regularisation < 0:
        raise InvalidWeightError(
            f"regularisation (lambda) must be finite and >= 0, got {regularisation!r}"
        )
    factor = control.tf([float(crossover_frequency)], [1.0, float(regularisation)])
    weight = factor
    for _ in range(q):
        weight = weight * factor
    return weight


def _siso_continuous(system: object, role: str) -> None:
    """Check that ``system`` is a SISO continuous-time python-control object."""
    if not isinstance(system, (control.TransferFunction, control.StateSpace,
                               control.FrequencyResponseData)):
        raise InvalidWeightError(
            f"{role} must be a python-control TransferFunction, StateSpace or "
            f"FrequencyResponseData, got {type(system).__name__}; build one with "
            "control.tf(...), qconvex.makeweight(...) or qconvex.frequency_data_weight(...)"
        )
    if system.ninputs != 1 or system.noutputs != 1:
        raise InvalidWeightError(
            f"{role} must be SISO, got {system.noutputs} outputs x {system.ninputs} inputs"
        )
    if not isinstance(system, control.FrequencyResponseData) and not system.isctime():
        raise InvalidWeightError(
            f"{role} must be continuous time (dt = 0), got dt = {system.dt}"
        )


def validate_weight(
    system: object,
    role: str,
    *,
    allow_integrators: bool,
    allow_improper: bool,
) -> Weight:
    """Validate a user weight and return its internal form.

    Parameters
    ----------
    system : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        The weight.
    role : str
        Name used in messages, e.g. ``"performance_weight W_C"``.
    allow_integrators : bool
        Accept exact poles at s = 0 (the integral factors of (7)-(8)).
    allow_improper : bool
        Accept more zeros than poles (a high-pass bound growing like s^e).

    Returns
    -------
    RationalWeight or FrequencyDataWeight

    Raises
    ------
    InvalidWeightError
        If the weight is not SISO continuous time, not finite, zero, unstable,
        has a forbidden integrator, or is improper where that is not allowed.
    """
    _siso_continuous(system, role)
    if isinstance(system, control.FrequencyResponseData):
        frequencies = np.asarray(system.omega, dtype=float)
        values = np.asarray(system.frdata, dtype=complex).reshape(-1)
        try:
            validate_frequencies(frequencies, f"{role} frequencies")
        except InvalidGridError as error:
            raise InvalidWeightError(str(error)) from error
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InvalidWeightError(
                f"{role} has a non-finite value {values[bad[0]]} at "
                f"{frequencies[bad[0]]} rad/s; repair or drop that sample"
            )
        if not np.any(values):
            raise InvalidWeightError(f"{role} is zero at every frequency")
        return FrequencyDataWeight(frequencies.copy(), values.copy(), system)

    transfer = control.tf(system)
    numerator = polynomial.from_descending(transfer.num[0][0])
    denominator = polynomial.from_descending(transfer.den[0][0])
    for name, coefficients in (("numerator", numerator), ("denominator", denominator)):
        if not np.all(np.isfinite(coefficients)):
            raise InvalidWeightError(f"{role} has non-finite {name} coefficients {coefficients}")
    if not np.any(numerator):
        raise InvalidWeightError(f"{role} is identically zero")
    origin_zeros = polynomial.origin_multiplicity(numerator)
    origin_poles = polynomial.origin_multiplicity(denominator)
    cancelled = min(origin_zeros, origin_poles)
    numerator = numerator[cancelled:]
    denominator = denominator[cancelled:]
    integrators = origin_poles - cancelled
    reduced_denominator = denominator[integrators:]
    zeros = np.roots(numerator[::-1]).astype(complex)
    poles = np.roots(reduced_denominator[::-1]).astype(complex)
    gain = float(numerator[-1] / reduced_denominator[-1])
    unstable = poles[poles.real >= -STABILITY_MARGIN * np.abs(poles)]
    if unstable.size:
        raise InvalidWeightError(
            f"{role} has a pole at {unstable[0]:.6g} (Re >= 0): weights must be "
            "stable; move the pole into the left half plane"
            + (" or, for an integral factor, make it an exact pole at s = 0"
               if allow_integrators else "")
        )
    if integrators and not allow_integrators:
        raise InvalidWeightError(
            f"{role} has {integrators} pole(s) at s = 0: it must be stable; use "
            "s + lambda with lambda > 0 instead of s"
        )
    weight = RationalWeight(zeros, poles, gain, integrators, transfer)
    if weight.excess > 0 and not allow_improper:
        raise InvalidWeightError(
            f"{role} is improper (numerator degree exceeds denominator degree by "
            f"{weight.excess}); it must be proper, e.g. add poles far above the band"
        )
    return weight

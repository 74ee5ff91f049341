"""Weights of a sampled problem (29): discrete rational (certified) or frequency data (grid only).

Two kinds of weight are accepted, and the difference decides what can be verified:

* **discrete-time rational weights** (python-control objects with ``dt = Ts``):
  converted exactly to the delta operator (:class:`DeltaWeight`: poles, zeros and
  gain in delta = (z - 1) / Ts, exact integrators at z = 1 and exact zeros at
  z = -1 found by exact deflation).  Their bilinear image (:meth:`DeltaWeight.w_plane`)
  is a rational continuous-time weight in w, so the verified gamma holds on the whole
  unit circle (**certified**);
* **frequency data on the circle** (:class:`CircleDataWeight`): a
  ``FrequencyResponseData`` (values of W(e^(j w Ts)) at its frequencies, below
  Nyquist), or a *continuous-time* weight W(s) evaluated at s = j w on the problem's
  grid.  W(j w) is not a rational function of z, so no statement between grid
  points is possible: designs with such a weight are **grid only**.  A continuous
  weight can be made certifiable by discretising it first (:func:`tustin_weight`:
  its w-plane image is the continuous weight itself, at warped frequencies).

Both kinds evaluate ``response(omega, s_power)`` as W(e^(j w Ts)) delta(w)^s_power,
the power of the *evaluation variable* delta (with integrators cancelled exactly),
which is what the rows of (29) need: W_C (1 - Q) = [W_C delta^(q+1)] (N - M) /
(delta^(q+1) N).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Union

import control
import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..errors import InvalidGridError, InvalidWeightError
from ..weights import STABILITY_MARGIN, FrequencyDataWeight, RationalWeight, validate_weight
from .frequency import (
    check_sampling_time,
    delta_variable,
    nyquist_frequency,
    to_w_plane_frequency,
    validate_sampled_grid,
)
from .polynomials import deflate_unit_root, z_to_delta

__all__ = [
    "DeltaWeight",
    "CircleDataWeight",
    "SampledWeight",
    "validate_sampled_weight",
    "circle_data_weight",
    "discrete_integral_weight",
    "tustin_weight",
    "delta_rational_weight",
    "EXACT_ROOT_TOLERANCE",
]

#: |P(+-1)| <= this * sum |c_l| makes z = +-1 an exact root of a weight's z-polynomial
#: (an integrator at z = 1, a zero at Nyquist for z = -1).  Rounded coefficients of
#: an exact factor leave a remainder of a few unit roundoffs of that sum; a genuine
#: pole at z = 1 - 1e-12 is an integrator for every practical purpose.
EXACT_ROOT_TOLERANCE = 1e-12


@dataclass(frozen=True)
class DeltaWeight:
    """A validated discrete rational weight in the delta operator.

    W(z) = gain * prod(delta - zeros) / prod(delta - poles) * delta^-r * (z + 1)^b
    with delta = (z - 1) / Ts.

    Attributes
    ----------
    zeros : ndarray of complex
        Zeros in delta other than those at z = -1 (exact zeros at delta = 0 left over
        after cancelling integrators included).
    poles : ndarray of complex
        Poles in delta other than the r integrators; all with |1 + Ts p| < 1.
    gain : float
        The constant in the formula above.
    integrators : int
        r, the number of exact poles at z = 1 (delta = 0).
    nyquist_zeros : int
        b, the number of exact zeros at z = -1 (e.g. from a Tustin discretisation).
    sampling_time : float
        Ts in seconds.
    system : control.TransferFunction
        The weight as given (``dt = Ts``).
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    integrators: int
    nyquist_zeros: int
    sampling_time: float
    system: control.TransferFunction = field(repr=False)

    @property
    def is_frequency_data(self) -> bool:
        """False: this weight is known on the whole unit circle."""
        return False

    @property
    def excess(self) -> int:
        """deg numerator - deg denominator in z (<= 0: discrete weights are causal)."""
        return self.zeros.size + self.nyquist_zeros - self.poles.size - self.integrators

    @property
    def corner_frequencies(self) -> NDArray[np.float64]:
        """Sorted frequencies |log z_i| / Ts (rad/s) of the nonzero poles and zeros, <= pi/Ts."""
        ts = self.sampling_time
        roots = 1.0 + ts * np.concatenate([self.zeros, self.poles])
        roots = roots[(roots != 0.0) & (roots != 1.0)]
        values = np.abs(np.log(roots.astype(complex))) / ts
        if self.nyquist_zeros:
            values = np.concatenate([values, [math.pi / ts]])
        values = np.minimum(values, math.pi / ts)
        return np.unique(values[np.isfinite(values) & (values > 0)])

    def response(self, omega: ArrayLike, s_power: int = 0) -> NDArray[np.complex128]:
        """W(e^(j w Ts)) delta(w)^s_power, integrators cancelled against s_power first.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s (0 allowed when the result is finite there).
        s_power : int, optional
            Power of the evaluation variable delta multiplying the weight.
        """
        omega = np.asarray(omega, dtype=float)
        delta = delta_variable(omega, self.sampling_time)
        value = np.full(delta.shape, self.gain, dtype=complex)
        for zero in self.zeros:
            value = value * (delta - zero)
        for pole in self.poles:
            value = value / (delta - pole)
        if self.nyquist_zeros:
            # z + 1 = 2 cos(w Ts / 2) e^(j w Ts / 2): an exact zero at Nyquist
            half = 0.5 * omega * self.sampling_time
            value = value * (2.0 * np.cos(half) * np.exp(1j * half)) ** self.nyquist_zeros
        power = s_power - self.integrators
        if power:
            with np.errstate(divide="ignore", invalid="ignore"):
                value = value * delta**power
        return value

    def __mul__(self, other: object) -> "DeltaWeight":
        """The product with a number, a DeltaWeight or a discrete system with dt = Ts.

        Parameters
        ----------
        other : float, DeltaWeight, control.TransferFunction or control.StateSpace
            The other factor (a python-control system is converted exactly to delta).

        Notes
        -----
        Zeros and poles are concatenated (no rounding of coefficients); exact zeros at
        delta = 0 cancel integrators.

        Raises
        ------
        InvalidWeightError
            If the other factor is not a weight of this sampling time.
        """
        if isinstance(other, (int, float, np.integer, np.floating)) and not isinstance(other, bool):
            if not (np.isfinite(other) and other != 0):
                raise InvalidWeightError(f"a weight can be scaled by a finite nonzero number, got {other!r}")
            return dataclasses.replace(self, gain=self.gain * float(other), system=self.system * float(other))
        if not isinstance(other, DeltaWeight):
            if weight_kind(other, "factor", self.sampling_time) != "discrete":
                raise InvalidWeightError(
                    f"a DeltaWeight multiplies numbers, DeltaWeights and discrete systems with dt = "
                    f"{self.sampling_time!r}, got {other!r}")
            other = _discrete_weight(other, "factor", self.sampling_time, allow_integrators=True)
        elif other.sampling_time != self.sampling_time:
            raise InvalidWeightError(
                f"cannot multiply weights with dt = {self.sampling_time!r} and dt = {other.sampling_time!r}")
        zeros = list(np.concatenate([self.zeros, other.zeros]))
        integrators = self.integrators + other.integrators
        while integrators and any(z == 0 for z in zeros):
            zeros.remove(next(z for z in zeros if z == 0))
            integrators -= 1
        return DeltaWeight(np.array(zeros, dtype=complex), np.concatenate([self.poles, other.poles]),
                           self.gain * other.gain, integrators, self.nyquist_zeros + other.nyquist_zeros,
                           self.sampling_time, self.system * other.system)

    __rmul__ = __mul__

    def w_plane(self) -> RationalWeight:
        """The bilinear image W~(w), w = (2 / Ts)(z - 1)/(z + 1), as a continuous weight.

        Notes
        -----
        With alpha = Ts / 2, delta = w / (1 - alpha w), so
        delta - c = (1 + alpha c)(w - c / (1 + alpha c)) / (1 - alpha w),
        delta^-r = w^-r (1 - alpha w)^r and z + 1 = 2 / (1 - alpha w).  Hence

            W~(w) = gain 2^b prod(1 + alpha z_i) / prod(1 + alpha p_j)
                    * prod(w - z~_i) / prod(w - p~_j) * w^-r * (1 - alpha w)^e,

        e = #poles + r - #zeros - b >= 0, and (1 - alpha w)^e = (-alpha)^e
        (w - 1/alpha)^e: the zeros of W at z = infinity sit at w = 2 / Ts.  The
        integrators stay exact poles at w = 0; W~(j nu) = W(e^(j w Ts)).
        """
        alpha = 0.5 * self.sampling_time
        zeros_w = self.zeros / (1.0 + alpha * self.zeros)
        poles_w = self.poles / (1.0 + alpha * self.poles)
        extra = self.poles.size + self.integrators - self.zeros.size - self.nyquist_zeros
        gain = self.gain * 2.0**self.nyquist_zeros * (-alpha) ** extra
        gain *= np.prod(1.0 + alpha * self.zeros) / np.prod(1.0 + alpha * self.poles)
        zeros_w = np.concatenate([zeros_w, np.full(extra, 1.0 / alpha, dtype=complex)])
        gain = float(np.real(gain))
        system = control.zpk(zeros_w, np.concatenate([poles_w, np.zeros(self.integrators)]), gain)
        return RationalWeight(zeros_w, poles_w, gain, self.integrators, system)


@dataclass(frozen=True)
class CircleDataWeight:
    """A weight known only at given frequencies on the unit circle (grid only).

    Attributes
    ----------
    frequencies : ndarray
        Strictly increasing frequencies in (0, pi/Ts), rad/s.
    values : ndarray of complex
        W at those frequencies.
    sampling_time : float
        Ts in seconds.
    source : str
        "frequency data" or "continuous-time weight at s = j w".
    system : object
        The weight as given.
    """

    frequencies: NDArray[np.float64]
    values: NDArray[np.complex128]
    sampling_time: float
    source: str
    system: object = field(repr=False)

    @property
    def is_frequency_data(self) -> bool:
        """True: known only at :attr:`frequencies`."""
        return True

    @property
    def integrators(self) -> int:
        """Frequency data carries no exact integrators."""
        return 0

    @property
    def excess(self) -> int:
        """Frequency data is treated as proper."""
        return 0

    @property
    def corner_frequencies(self) -> NDArray[np.float64]:
        """The data's lowest and highest frequency."""
        return np.array([self.frequencies[0], self.frequencies[-1]])

    def _data(self) -> FrequencyDataWeight:
        return FrequencyDataWeight(self.frequencies, self.values, self.system)

    def response(self, omega: ArrayLike, s_power: int = 0) -> NDArray[np.complex128]:
        """W delta(w)^s_power at frequencies that belong to the data.

        Parameters
        ----------
        omega : array_like
            Data frequencies (rad/s).
        s_power : int, optional
            Power of the evaluation variable delta.

        Raises
        ------
        InvalidGridError
            If a frequency is not one of the data frequencies.
        """
        value = self._data().response(omega)
        if s_power:
            value = value * delta_variable(omega, self.sampling_time) ** s_power
        return value

    def w_plane(self) -> FrequencyDataWeight:
        """The same data at the w-plane frequencies nu = (2 / Ts) tan(w Ts / 2)."""
        nu = to_w_plane_frequency(self.frequencies, self.sampling_time)
        return FrequencyDataWeight(nu, self.values.copy(), control.frd(self.values, nu))


SampledWeight = Union[DeltaWeight, CircleDataWeight]


def delta_rational_weight(weight: SampledWeight, role: str = "weight") -> RationalWeight:
    """A discrete rational weight as a rational function of delta (a RationalWeight in delta).

    W = gain prod(delta - z_i) / prod(delta - p_j) delta^-r (z + 1)^b with
    z + 1 = Ts (delta + 2/Ts): the zeros at z = -1 become zeros at delta = -2/Ts and
    the gain takes Ts^b.  Its "frequency response" as a continuous weight means
    nothing (delta is not j w on the circle); the object is a realisation source.

    Parameters
    ----------
    weight : DeltaWeight
        The validated weight.
    role : str, optional
        Name used in messages.

    Raises
    ------
    InvalidWeightError
        For a weight known only on a grid.

    Examples
    --------
    >>> import control
    >>> W = tustin_weight(control.tf([1.0], [1.0, 0.0]), 0.1)   # 0.5 (z + 1) / delta
    >>> image = delta_rational_weight(W)
    >>> image.zeros.tolist(), image.integrators, round(image.gain, 12)
    ([(-20+0j)], 1, 0.05)
    """
    if not isinstance(weight, DeltaWeight):
        raise InvalidWeightError(
            f"{role} is known only on a grid ({getattr(weight, 'source', 'data')}); the grid-free "
            "methods need discrete rational weights (dt = Ts, e.g. tustin_weight(W, Ts))")
    ts = weight.sampling_time
    zeros = np.concatenate([weight.zeros, np.full(weight.nyquist_zeros, -2.0 / ts, dtype=complex)])
    gain = weight.gain * ts**weight.nyquist_zeros
    system = control.zpk(zeros, np.concatenate([weight.poles, np.zeros(weight.integrators)]), gain)
    return RationalWeight(zeros, weight.poles.copy(), float(gain), weight.integrators, system)


def weight_kind(system: object, role: str, sampling_time: float) -> str:
    """'delta', 'discrete', 'continuous' or 'data', after the checks common to all kinds."""
    if isinstance(system, DeltaWeight):
        if system.sampling_time != sampling_time:
            raise InvalidWeightError(
                f"{role} has dt = {system.sampling_time!r} but the problem's sampling time is "
                f"Ts = {sampling_time!r} s; build it at the problem's sampling time"
            )
        return "delta"
    if not isinstance(system, (control.TransferFunction, control.StateSpace,
                               control.FrequencyResponseData)):
        raise InvalidWeightError(
            f"{role} must be a python-control TransferFunction, StateSpace or "
            f"FrequencyResponseData, got {type(system).__name__}"
        )
    if system.ninputs != 1 or system.noutputs != 1:
        raise InvalidWeightError(
            f"{role} must be SISO, got {system.noutputs} outputs x {system.ninputs} inputs"
        )
    if isinstance(system, control.FrequencyResponseData):
        return "data"
    if system.isctime():
        return "continuous"
    if system.dt is True or float(system.dt) != sampling_time:
        raise InvalidWeightError(
            f"{role} has dt = {system.dt!r} but the problem's sampling time is Ts = "
            f"{sampling_time!r} s; give discrete weights with dt = Ts (e.g. "
            "tustin_weight(W, Ts)), or a continuous weight (evaluated at s = j w on the grid)"
        )
    return "discrete"


def validate_sampled_weight(
    system: object,
    role: str,
    sampling_time: float,
    *,
    allow_integrators: bool,
    grid: NDArray[np.float64] | None = None,
) -> SampledWeight:
    """Validate a weight of a sampled problem and return its internal form.

    Parameters
    ----------
    system : DeltaWeight, control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        A DeltaWeight (e.g. from :func:`tustin_weight`; used as it is), discrete time
        with ``dt = Ts`` (rational, certified), continuous time
        (evaluated at s = j w on ``grid``: grid only), or frequency data (its own
        frequencies, below Nyquist: grid only).
    role : str
        Name used in messages, e.g. ``"performance_weight W_C"``.
    sampling_time : float
        Ts in seconds.
    allow_integrators : bool
        Accept exact poles at z = 1 (discrete) or s = 0 (continuous).
    grid : ndarray, optional
        Frequencies (rad/s, below Nyquist) at which a continuous weight is sampled;
        required for continuous weights.

    Returns
    -------
    DeltaWeight or CircleDataWeight

    Raises
    ------
    InvalidWeightError
        If the weight is not SISO, has another sampling time, is non-causal,
        unstable (a pole on or outside the unit circle, or in the right half plane
        for a continuous weight), zero, or has a forbidden integrator.
    InvalidGridError
        If frequency data reaches the Nyquist frequency, or a continuous weight is
        given without a grid.
    """
    ts = check_sampling_time(sampling_time)
    kind = weight_kind(system, role, ts)
    if kind == "delta":
        if system.integrators and not allow_integrators:
            raise InvalidWeightError(
                f"{role} has {system.integrators} pole(s) at z = 1: it must be stable; use a "
                "pole inside the unit circle"
            )
        return system
    if kind == "data":
        frequencies = np.asarray(system.omega, dtype=float)
        values = np.asarray(system.frdata, dtype=complex).reshape(-1)
        frequencies = validate_sampled_grid(frequencies, ts, f"{role} frequencies", allow_nyquist=False)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InvalidWeightError(
                f"{role} has a non-finite value {values[bad[0]]} at {frequencies[bad[0]]} rad/s"
            )
        if not np.any(values):
            raise InvalidWeightError(f"{role} is zero at every frequency")
        return CircleDataWeight(frequencies.copy(), values.copy(), ts, "frequency data", system)
    if kind == "continuous":
        if grid is None:
            raise InvalidGridError(f"{role} is continuous time: a grid is needed to sample it at s = j w")
        weight = validate_weight(system, role, allow_integrators=allow_integrators, allow_improper=True)
        omega = validate_sampled_grid(grid, ts, "grid", allow_nyquist=False)
        return circle_data_weight(weight.response(omega), omega, ts,
                                  "continuous-time weight at s = j w", system)
    return _discrete_weight(system, role, ts, allow_integrators)


def circle_data_weight(values: ArrayLike, frequencies: ArrayLike, sampling_time: float,
                       source: str, system: object) -> CircleDataWeight:
    """A :class:`CircleDataWeight` from values at frequencies below Nyquist.

    Parameters
    ----------
    values : array_like
        Complex weight values.
    frequencies : array_like
        Frequencies in (0, pi/Ts), rad/s.
    sampling_time : float
        Ts in seconds.
    source : str
        Where the values come from (shown in summaries).
    system : object
        The original weight.

    Raises
    ------
    InvalidGridError
        If the frequencies are not usable or the values not finite.
    """
    omega = validate_sampled_grid(frequencies, sampling_time, "frequencies", allow_nyquist=False)
    data = np.array(values, dtype=complex, copy=True).reshape(-1)
    if data.shape != omega.shape or not np.all(np.isfinite(data)):
        raise InvalidGridError(
            f"values must be finite, one per frequency: got {data.shape} values for {omega.shape} frequencies"
        )
    return CircleDataWeight(omega, data, float(sampling_time), source, system)


def _discrete_weight(system: object, role: str, ts: float, allow_integrators: bool) -> DeltaWeight:
    """Exact delta form of a discrete rational weight (see the module notes)."""
    transfer = control.tf(system)
    num_z = polynomial.from_descending(transfer.num[0][0])
    den_z = polynomial.from_descending(transfer.den[0][0])
    for name, coefficients in (("numerator", num_z), ("denominator", den_z)):
        if not np.all(np.isfinite(coefficients)):
            raise InvalidWeightError(f"{role} has non-finite {name} coefficients {coefficients}")
    if not np.any(num_z):
        raise InvalidWeightError(f"{role} is identically zero")
    if num_z.size > den_z.size:
        raise InvalidWeightError(
            f"{role} is not causal (numerator degree {num_z.size - 1} > denominator degree "
            f"{den_z.size - 1} in z); a discrete weight must be proper in z"
        )
    origin_zeros, num_z = deflate_unit_root(num_z, 1, EXACT_ROOT_TOLERANCE)
    origin_poles, den_z = deflate_unit_root(den_z, 1, EXACT_ROOT_TOLERANCE)
    nyquist_zeros, num_z = deflate_unit_root(num_z, -1, EXACT_ROOT_TOLERANCE)
    nyquist_poles, den_z = deflate_unit_root(den_z, -1, EXACT_ROOT_TOLERANCE)
    if nyquist_poles:
        raise InvalidWeightError(
            f"{role} has a pole at z = -1 (on the unit circle): weights must be stable; "
            "move it inside the unit circle"
        )
    cancelled = min(origin_zeros, origin_poles)
    integrators = origin_poles - cancelled
    differentiators = origin_zeros - cancelled
    if integrators and not allow_integrators:
        raise InvalidWeightError(
            f"{role} has {integrators} pole(s) at z = 1: it must be stable; use a pole "
            "inside the unit circle, e.g. z - (1 - lambda Ts) with lambda > 0"
        )
    num_d = polynomial.trim(z_to_delta(num_z, ts))
    den_d = polynomial.trim(z_to_delta(den_z, ts))
    zeros = np.concatenate([_delta_roots(num_d), np.zeros(differentiators, dtype=complex)])
    poles = _delta_roots(den_d)
    # (z - 1)^j = Ts^j delta^j: the deflated factors enter the gain as powers of Ts
    gain = float(num_d[-1] / den_d[-1]) * ts ** (origin_zeros - origin_poles)
    unstable = _unstable(poles, ts)
    if unstable.size:
        raise InvalidWeightError(
            f"{role} has a pole at z = {1.0 + ts * unstable[0]:.6g} (|z| = "
            f"{abs(1.0 + ts * unstable[0]):.6g} >= 1): weights must be stable; move it "
            "inside the unit circle"
            + (" or, for an integral factor, make it an exact pole at z = 1"
               if allow_integrators else "")
        )
    return DeltaWeight(zeros, poles, gain, integrators, nyquist_zeros, ts, transfer)


def _delta_roots(coefficients: NDArray) -> NDArray[np.complex128]:
    """Roots of an ascending delta polynomial, computed in a scaled variable."""
    if coefficients.size <= 1:
        return np.zeros(0, dtype=complex)
    nonzero = np.flatnonzero(coefficients)
    low = nonzero[0]
    top = coefficients.size - 1
    if top > low:
        scale = float((abs(coefficients[low]) / abs(coefficients[-1])) ** (1.0 / (top - low)))
    else:
        scale = 1.0
    scaled = polynomial.scale_variable(coefficients, scale)
    return np.roots(scaled[::-1]).astype(complex) * scale


def _unstable(poles: NDArray[np.complex128], ts: float) -> NDArray[np.complex128]:
    """Delta-poles that are not strictly stable, judged on their w-plane images.

    The w-plane pole p / (1 + p Ts / 2) must satisfy Re < -STABILITY_MARGIN |.|, the
    rule of the continuous-time weights (the evaluator works in the w-plane).
    """
    denominator = 1.0 + 0.5 * ts * poles
    with np.errstate(divide="ignore", invalid="ignore"):
        images = poles / denominator
    bad = (denominator == 0) | ~(images.real < -STABILITY_MARGIN * np.abs(images))
    return poles[bad]


def discrete_integral_weight(
    internal_model_order: int,
    crossover_frequency: float,
    sampling_time: float,
) -> control.TransferFunction:
    """The discrete integral performance weight (w_c / delta)^(q+1), delta = (z - 1) / Ts.

    Parameters
    ----------
    internal_model_order : int
        q >= 0: q + 1 exact integrators at z = 1, matching the q + 1 zeros of 1 - Q
        at z = 1 of a filter in Omega(n, k, q) (the sampled form of (7)-(8); no
        regularisation lambda is needed, the evaluator handles exact integrators).
    crossover_frequency : float
        w_c in rad/s (|W(e^(j w Ts))| = 1 near w_c when w_c Ts << 1).
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    control.TransferFunction
        (w_c Ts)^(q+1) / (z - 1)^(q+1) with ``dt = Ts`` (integer coefficients in the
        denominator, so z = 1 is an exact root).

    Raises
    ------
    InvalidWeightError
        If q < 0 or w_c is not finite and positive.
    ValueError
        If Ts is invalid.

    Examples
    --------
    >>> W = discrete_integral_weight(0, 10.0, 1e-3)
    >>> W.dt, W.num[0][0].tolist(), W.den[0][0].tolist()
    (0.001, [0.01], [1.0, -1.0])
    """
    ts = check_sampling_time(sampling_time)
    q = internal_model_order
    if isinstance(q, bool) or not isinstance(q, (int, np.integer)) or q < 0:
        raise InvalidWeightError(f"internal_model_order must be an integer >= 0, got {q!r}")
    if not (np.isfinite(crossover_frequency) and crossover_frequency > 0):
        raise InvalidWeightError(
            f"crossover_frequency must be finite and > 0 rad/s, got {crossover_frequency!r}"
        )
    power = q + 1
    denominator = [math.comb(power, i) * (-1.0) ** i for i in range(power + 1)]
    return control.tf([(float(crossover_frequency) * ts) ** power], denominator, ts)


def tustin_weight(
    weight: object,
    sampling_time: float,
    prewarp_frequency: float | None = None,
) -> DeltaWeight:
    """A continuous weight discretised by the bilinear (Tustin) map, for certified designs.

    Parameters
    ----------
    weight : control.TransferFunction or control.StateSpace
        W(s), continuous time, stable, proper; integrators allowed (they map to z = 1).
    sampling_time : float
        Ts in seconds.
    prewarp_frequency : float, optional
        w_p in (0, pi/Ts): match W exactly at w_p (default: no pre-warping).

    Returns
    -------
    DeltaWeight
        W_d(z) = W(c (z - 1)/(z + 1)), c = 2 / Ts or w_p / tan(w_p Ts / 2), built
        directly in delta from the poles and zeros of W (its ``system`` is the same
        weight as a python-control TransferFunction with ``dt = Ts``, for display).
        Pass it to :class:`~qconvex.sampled.SampledProblem` as it is: the
        z-coefficients of ``system`` crowd near z = 1 for fast sampling, and
        converting them back to delta loses the digits this form keeps.

    Raises
    ------
    InvalidWeightError
        If the weight is not continuous time, unstable or improper (an improper W(s)
        would have poles at z = -1, on the unit circle).
    ValueError
        For an invalid Ts or pre-warp frequency.

    Notes
    -----
    With beta = c Ts / 2 and alpha = Ts / 2, s = beta delta / (1 + alpha delta) and
    1 + alpha delta = (z + 1) / 2, so each factor maps exactly:

        s - r = (beta - alpha r)(delta - r / (beta - alpha r)) / (1 + alpha delta),
        s^-1 = (z + 1) / (2 beta delta):

    a pole or zero r goes to the delta-root r / (beta - alpha r), integrators stay at
    delta = 0, and the relative degree e of W(s) becomes e zeros at z = -1.  Without
    pre-warping, the w-plane image of W_d is W itself: W_d(e^(j w Ts)) = W(j nu) with
    nu = (2 / Ts) tan(w Ts / 2) >= w, so W_d follows W closely below about a tenth of
    the Nyquist frequency and compresses W's response above it into (w, pi/Ts).

    Examples
    --------
    >>> import control
    >>> W = tustin_weight(control.tf([1.0], [1.0, 0.0]), 0.1)   # 1/s -> (Ts/2)(z+1)/(z-1)
    >>> W.integrators, W.nyquist_zeros, W.gain      # 0.5 (z + 1) / delta
    (1, 1, 0.5)
    >>> W.system.num[0][0].tolist(), W.system.den[0][0].tolist()
    ([0.05, 0.05], [1.0, -1.0])
    """
    ts = check_sampling_time(sampling_time)
    if not isinstance(weight, (control.TransferFunction, control.StateSpace)) or not weight.isctime():
        raise InvalidWeightError(
            f"tustin_weight needs a continuous-time TransferFunction or StateSpace, got {weight!r}"
        )
    nyquist = nyquist_frequency(ts)
    if prewarp_frequency is None:
        c = 2.0 / ts
    else:
        if not (np.isfinite(prewarp_frequency) and 0 < prewarp_frequency < nyquist):
            raise ValueError(
                f"prewarp_frequency must lie in (0, pi/Ts) = (0, {nyquist:.6g}) rad/s, got {prewarp_frequency!r}"
            )
        c = prewarp_frequency / math.tan(prewarp_frequency * ts / 2.0)
    try:
        continuous = validate_weight(weight, "weight", allow_integrators=True, allow_improper=False)
    except InvalidWeightError as error:
        raise InvalidWeightError(
            f"tustin_weight needs a stable proper weight (an improper W(s) has poles at z = -1 "
            f"after the bilinear map): {error}"
        ) from error
    alpha, beta = 0.5 * ts, 0.5 * c * ts
    zeros, poles = continuous.zeros, continuous.poles
    r = continuous.integrators
    extra = poles.size + r - zeros.size
    gain = continuous.gain * np.prod(beta - alpha * zeros) / np.prod(beta - alpha * poles)
    gain = float(np.real(gain)) * beta ** (-r) * 2.0 ** (-extra)
    zd, pd, kd = scipy.signal.bilinear_zpk(zeros, np.concatenate([poles, np.zeros(r)]),
                                           continuous.gain, fs=c / 2.0)
    system = control.tf(np.real(np.poly(zd)) * kd, np.real(np.poly(pd)), ts)
    return DeltaWeight(zeros / (beta - alpha * zeros), poles / (beta - alpha * poles), gain, r, extra,
                       ts, system)

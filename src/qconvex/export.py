"""Export a designed Q-filter for deployment: discretised second-order sections.

DOBs run on microcontrollers and DSPs, so a continuous design is only useful once
it is discretised at the sampling time of the servo and written as a cascade of
second-order sections (biquads), the numerically robust form for fixed- and
floating-point filters.  Two discretisations are offered:

* ``"tustin"`` (bilinear) with optional pre-warping at w_p:
  s = c (z - 1)/(z + 1), c = 2/T, or c = w_p / tan(w_p T / 2) to match the response
  exactly at w_p.  It maps s = 0 to z = 1, so Q_d(1) = Q(0) = 1 and 1 - Q_d keeps
  its zero of order q + 1 at z = 1 (the internal model of (7) survives);
* ``"zoh"`` (zero-order hold), the exact discretisation of Q preceded by a hold.

The export reports the discretisation error, max |Q_d(e^{jwT}) - Q(jw)| over a log
grid up to a stated fraction of the Nyquist frequency, and the DC error |Q_d(1) - 1|.

The DOB also needs Pn^-1 Q (the filtered plant inverse, Fig. 1); it is proper when
the relative degree of Q is at least that of Pn, and is exported the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.signal
from numpy.typing import NDArray

from .errors import InvalidStructureError
from .qfilter import as_filter_coefficients

__all__ = ["DiscreteFilter", "discretize", "plant_inverse_filter"]

#: Error band of the export report, as a fraction of the Nyquist frequency.
ERROR_BAND_FRACTION = 0.5
#: Points of the log grid on which the discretisation error is measured.
ERROR_GRID_POINTS = 2000


@dataclass(frozen=True, repr=False)
class DiscreteFilter:
    """A discretised filter as second-order sections, with its error report.

    Attributes
    ----------
    sos : ndarray, shape (sections, 6)
        Rows [b0, b1, b2, 1, a1, a2] in powers of z^-1 (scipy.signal ``sosfilt`` form).
    sampling_time : float
        T in seconds.
    method : str
        ``"tustin"`` or ``"zoh"``.
    prewarp_frequency : float or None
        w_p in rad/s for Tustin with pre-warping.
    max_error : float
        max |H_d(e^{jwT}) - H(jw)| over the error band.
    max_relative_error : float
        The same divided by max |H(jw)| over the band.
    error_band : tuple of float
        (low, high) in rad/s; high = ERROR_BAND_FRACTION * pi / T by default.
    dc_gain : float
        H_d(z = 1).
    """

    sos: NDArray[np.float64]
    sampling_time: float
    method: str
    prewarp_frequency: float | None
    max_error: float
    max_relative_error: float
    error_band: tuple[float, float]
    dc_gain: float

    @property
    def transfer_function(self) -> control.TransferFunction:
        """The discrete filter as a python-control TransferFunction (dt = T)."""
        num, den = scipy.signal.sos2tf(self.sos)
        return control.tf(num, den, self.sampling_time)

    def response(self, omega: NDArray) -> NDArray[np.complex128]:
        """H_d(e^{j w T}) at frequencies w in rad/s."""
        _, values = scipy.signal.sosfreqz(self.sos, worN=np.asarray(omega) * self.sampling_time)
        return values

    def to_c_array(self, name: str = "q_filter_sos") -> str:
        """The sections as a C array initialiser (double precision, sosfilt row order)."""
        rows = ",\n".join(
            "    {" + ", ".join(f"{value:.17g}" for value in row) + "}" for row in self.sos
        )
        return (f"/* {self.method} at T = {self.sampling_time:.9g} s; rows b0 b1 b2 a0 a1 a2 */\n"
                f"static const double {name}[{self.sos.shape[0]}][6] = {{\n{rows}\n}};\n")

    def summary(self) -> str:
        """A short report of the export."""
        warp = "" if self.prewarp_frequency is None else f", prewarped at {self.prewarp_frequency:.6g} rad/s"
        return (f"{self.sos.shape[0]} second-order sections, {self.method}{warp}, T = {self.sampling_time:.6g} s\n"
                f"max |H_d - H| = {self.max_error:.3g} ({self.max_relative_error:.3g} relative) over "
                f"{self.error_band[0]:.4g}..{self.error_band[1]:.4g} rad/s; H_d(1) = {self.dc_gain:.12g}")

    def __repr__(self) -> str:
        return (f"DiscreteFilter({self.sos.shape[0]} sections, {self.method}, T={self.sampling_time:.6g}, "
                f"max_error={self.max_error:.3g})")

    def __str__(self) -> str:
        return self.summary()


def _zpk(system: control.TransferFunction) -> tuple[NDArray, NDArray, float]:
    transfer = control.tf(system)
    num = np.trim_zeros(np.asarray(transfer.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(transfer.den[0][0], dtype=float), "f")
    return np.roots(num), np.roots(den), float(num[0] / den[0])


def discretize(
    system: object,
    sampling_time: float,
    method: str = "tustin",
    prewarp_frequency: float | None = None,
    error_band_fraction: float = ERROR_BAND_FRACTION,
) -> DiscreteFilter:
    """Discretise a stable proper continuous filter into second-order sections.

    Parameters
    ----------
    system : control.TransferFunction or FilterCoefficients
        The continuous filter (a Q-filter, or Pn^-1 Q from :func:`plant_inverse_filter`).
    sampling_time : float
        T > 0 in seconds.
    method : {"tustin", "zoh"}
        Discretisation.
    prewarp_frequency : float, optional
        For Tustin: w_p in rad/s, 0 < w_p < pi / T.
    error_band_fraction : float, optional
        Upper end of the error band as a fraction of the Nyquist frequency pi / T.

    Returns
    -------
    DiscreteFilter

    Raises
    ------
    ValueError
        For a bad sampling time, method or pre-warp frequency, or an improper or
        unstable filter.

    Notes
    -----
    Tustin with pre-warping maps each pole/zero p to (c + p)/(c - p) with
    c = w_p / tan(w_p T / 2) (c = 2/T without pre-warping), and adds zeros at z = -1
    for the relative degree (scipy.signal.bilinear_zpk with fs = c / 2).  ZOH uses the
    exact matrix exponential of a balanced state-space realisation
    (scipy.signal.cont2discrete).

    Examples
    --------
    >>> import control
    >>> q = control.tf([1.0], [1e-4, 2e-2, 1.0])
    >>> d = discretize(q, 1e-4)
    >>> d.sos.shape
    (1, 6)
    """
    if not (isinstance(sampling_time, (int, float)) and math.isfinite(sampling_time) and sampling_time > 0):
        raise ValueError(f"sampling_time must be a positive number of seconds, got {sampling_time!r}")
    if method not in ("tustin", "zoh"):
        raise ValueError(f"method must be 'tustin' or 'zoh', got {method!r}")
    if not 0 < error_band_fraction <= 1:
        raise ValueError(f"error_band_fraction must be in (0, 1], got {error_band_fraction!r}")
    nyquist = math.pi / sampling_time
    if prewarp_frequency is not None:
        if method != "tustin":
            raise ValueError("prewarp_frequency applies to method='tustin' only")
        if not (math.isfinite(prewarp_frequency) and 0 < prewarp_frequency < nyquist):
            raise ValueError(
                f"prewarp_frequency must lie in (0, pi/T) = (0, {nyquist:.6g}) rad/s, got {prewarp_frequency!r}"
            )
    transfer = system.to_transfer_function() if hasattr(system, "to_transfer_function") else control.tf(system)
    if not transfer.isctime():
        raise ValueError(f"the filter must be continuous time, got dt = {transfer.dt}")
    zeros, poles, gain = _zpk(transfer)
    if zeros.size > poles.size:
        raise ValueError(f"the filter is improper ({zeros.size} zeros, {poles.size} poles)")
    if poles.size and np.max(poles.real) >= 0:
        raise ValueError(f"the filter is unstable (pole {poles[np.argmax(poles.real)]:.6g})")
    if method == "tustin":
        c = 2.0 / sampling_time if prewarp_frequency is None else \
            prewarp_frequency / math.tan(prewarp_frequency * sampling_time / 2.0)
        zd, pd, kd = scipy.signal.bilinear_zpk(zeros, poles, gain, fs=c / 2.0)
    else:
        zd, pd, kd = _zoh_zpk(transfer, poles, sampling_time)
    sos = _sections(zd, pd, kd)
    low = min(1e-3 * nyquist, 0.1 * (np.min(np.abs(poles)) if poles.size else nyquist))
    band = (float(low), float(error_band_fraction * nyquist))
    omega = np.logspace(np.log10(band[0]), np.log10(band[1]), ERROR_GRID_POINTS)
    continuous = transfer(1j * omega)
    _, discrete = scipy.signal.sosfreqz(sos, worN=omega * sampling_time)
    error = np.abs(discrete - continuous)
    _, dc = scipy.signal.sosfreqz(sos, worN=[0.0])
    return DiscreteFilter(
        sos=sos, sampling_time=float(sampling_time), method=method,
        prewarp_frequency=None if prewarp_frequency is None else float(prewarp_frequency),
        max_error=float(error.max()), max_relative_error=float(error.max() / np.abs(continuous).max()),
        error_band=band, dc_gain=float(dc[0].real),
    )


def _sections(zeros: NDArray, poles: NDArray, gain: float) -> NDArray[np.float64]:
    """Second-order sections of k prod(z - z_i) / prod(z - p_j), delays included.

    scipy's zpk2sos pads missing zeros with zeros at z = 0, which would advance the
    filter by one sample per missing zero.  Instead the missing zeros are added at
    z = 0 explicitly and then divided out as z^-1 factors, by shifting the numerator
    of the sections that hold them: b0 + b1 z^-1 (+ 0 z^-2) -> 0 + b0 z^-1 + b1 z^-2.
    """
    delay = poles.size - zeros.size
    sos = scipy.signal.zpk2sos(np.concatenate([zeros, np.zeros(delay)]), poles, gain, pairing="nearest")
    for row in sos:
        while delay and row[2] == 0.0 and (row[0] != 0.0 or row[1] != 0.0):
            row[0:3] = [0.0, row[0], row[1]]
            delay -= 1
    if delay:
        raise ValueError("could not place the delay of the discretised filter in its sections")
    return sos


def _zoh_zpk(transfer: control.TransferFunction, poles: NDArray, sampling_time: float):
    """Zeros, poles and gain of the ZOH discretisation.

    The poles map exactly as exp(p T).  The numerator comes from the discretised
    state-space model; with D = 0 its leading coefficients are round-off of exact
    zeros and are dropped (relative size below 1e-12) before taking roots.
    """
    a, b, c, d = control.ssdata(control.ss(transfer))
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), sampling_time, method="zoh")
    num, den = scipy.signal.ss2tf(ad, bd, cd, dd)
    num = np.asarray(num, dtype=float).ravel()
    scale = np.max(np.abs(num))
    first = int(np.flatnonzero(np.abs(num) > 1e-12 * scale)[0])
    num = num[first:]
    return np.roots(num), np.exp(poles * sampling_time), float(num[0] / den[0])


def plant_inverse_filter(nominal_plant: object, q_filter: object) -> control.TransferFunction:
    """Pn^-1 Q, the filtered inverse of the nominal plant in the DOB (paper Fig. 1).

    Parameters
    ----------
    nominal_plant : control.TransferFunction
        Pn, minimum phase (its zeros become poles of Pn^-1 Q).
    q_filter : control.TransferFunction or FilterCoefficients
        Q, with relative degree >= that of Pn.

    Returns
    -------
    control.TransferFunction
        den(Pn) M / (num(Pn) N), proper.

    Raises
    ------
    InvalidStructureError
        If Q's relative degree is below Pn's (Pn^-1 Q improper) or Pn is not minimum
        phase (Pn^-1 Q unstable).
    """
    coefficients = as_filter_coefficients(q_filter)
    plant = control.tf(nominal_plant)
    num = np.trim_zeros(np.asarray(plant.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(plant.den[0][0], dtype=float), "f")
    plant_degree = den.size - num.size
    if coefficients.relative_degree < plant_degree:
        raise InvalidStructureError(
            f"Pn has relative degree {plant_degree} but Q only {coefficients.relative_degree}: "
            f"Pn^-1 Q is improper; design Q with relative_degree >= {plant_degree}"
        )
    zeros = np.roots(num) if num.size > 1 else np.array([])
    if zeros.size and np.max(zeros.real) >= 0:
        raise InvalidStructureError(
            f"Pn has a zero at {zeros[np.argmax(zeros.real)]:.6g} (Re >= 0): Pn^-1 Q would be unstable; "
            "a DOB needs a minimum-phase nominal model"
        )
    q_transfer = coefficients.to_transfer_function()
    return control.tf(np.polymul(den, q_transfer.num[0][0]), np.polymul(num, q_transfer.den[0][0]))

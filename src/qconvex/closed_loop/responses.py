"""S, T and T0 of the loop with DOB: state-space models, frequency responses, peaks.

With L = Pn C and P = Pn the loop of Fig. 1 has

    S  = (1 - Q) / (1 + L)               sensitivity, (18)
    T  = (L + Q) / (1 + L)               complementary sensitivity, (13)
    T0 = L / (1 + L)                     the same loop without DOB (section 2.3)

and (17): y = T0 r + Pn S d - T n (the sign of the noise term is the paper's
convention).  1 - Q is always formed from the coefficients as (N - M) / N
(:meth:`FilterCoefficients.sensitivity_realization`), never as 1 - M/N, and T is
realised directly as y_L + Q e (e the loop error), not as 1 - S, so its
feedthrough is an exact zero when L and Q are strictly proper.  The outer loop
1 / (1 + L) is :meth:`OuterLoop.feedback_realization
<qconvex.closed_loop.factors.OuterLoop.feedback_realization>`; Q is realised in its
own scaled variable.  The peaks are H-infinity norms by the Hamiltonian method
(:mod:`qconvex.norms`).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.2, equations (13), (17) and (18).
.. [2] N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the
   H-infinity-norm of a transfer function matrix", Systems & Control Letters 14,
   1990 (SLICOT AB13DD).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..formatting import at_frequency
from ..norms import hinf_norm
from ..realization import Realization, series
from ..weights import validate_frequencies
from .factors import readonly, scaled, unscaled
from .loop import DobLoop

__all__ = [
    "LoopFrequencyResponse",
    "LoopPeaks",
    "loop_sensitivity",
    "loop_complementary_sensitivity",
    "loop_frequency_response",
    "loop_peaks",
    "sensitivity_realization",
    "complementary_realization",
    "loop_scale",
]


def sensitivity_realization(loop: DobLoop) -> Realization:
    """S = (1 - Q) / (1 + L) in s; (1 - Q) = (N - M) / N from the coefficients."""
    outer = loop.outer_loop.feedback_realization()
    error = Realization(outer.a, outer.b, outer.c_error, np.array([[outer.d_error]]))
    coefficients = loop.filter_coefficients
    if coefficients is None:
        return error
    w0 = coefficients.frequency_scale
    return series([error, scaled(coefficients.sensitivity_realization(w0, 0), w0)])


def complementary_realization(loop: DobLoop, without_observer: bool = False) -> Realization:
    """T = y_L + Q e = (L + Q) / (1 + L) in s (T0 = y_L without the DOB)."""
    outer = loop.outer_loop.feedback_realization()
    coefficients = None if without_observer else loop.filter_coefficients
    if coefficients is None:
        return Realization(outer.a, outer.b, outer.c_output, np.array([[outer.d_output]]))
    w0 = coefficients.frequency_scale
    q_block = scaled(coefficients.q_realization(w0), w0)
    n1, n2 = outer.a.shape[0], q_block.n_states
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = outer.a
    a[n1:, :n1] = q_block.b @ outer.c_error
    a[n1:, n1:] = q_block.a
    b = np.vstack([outer.b, q_block.b * outer.d_error])
    c = np.hstack([outer.c_output + q_block.d @ outer.c_error, q_block.c])
    d = np.array([[outer.d_output + float(q_block.d[0, 0]) * outer.d_error]])
    return Realization(a, b, c, d)


def to_state_space(real: Realization) -> control.StateSpace:
    return control.ss(real.a, real.b, real.c, real.d)


def loop_sensitivity(nominal_plant: object, controller: object, q_filter: object | None) -> control.StateSpace:
    """The sensitivity S = (1 - Q) / (1 + Pn C) of the loop with DOB, (18).

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper, minimum phase).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    q_filter : control.TransferFunction, FilterCoefficients or None
        Q; None gives S0 = 1 / (1 + L), the loop without DOB.

    Returns
    -------
    control.StateSpace
        A realisation of S: the loop 1 / (1 + L) (cascades of sections of Pn and C)
        in series with 1 - Q = (N - M) / N realised from the coefficients.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    See Also
    --------
    loop_complementary_sensitivity : T of (13), with S + T = 1.
    loop_frequency_response : L, S, T, T0 at given frequencies.
    loop_peaks : their H-infinity norms.

    Notes
    -----
    (18): S = S_DOB / (1 + L), S_DOB = 1 - Q; by (17) it is the transfer function
    from the input disturbance d to y divided by Pn.  For Q in Omega(n, k, q), S has
    a zero of order q + 1 (plus the integrators of L) at s = 0.  A state-space
    model computes those zeros by cancellation, so its values are accurate relative
    to the loop's O(1) values (about 1e-16 absolute), not relative to a tiny |S|
    near s = 0; :func:`loop_frequency_response` evaluates S from the factors and
    (N - M) / N with full relative accuracy there.  Norms (peaks) are unaffected.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> S = loop_sensitivity(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> round(float(abs(S(10j))), 6)  # closed form 0.1 s^2 / ((0.1 s + 1)(s + 1))
    0.703598
    """
    loop = DobLoop(nominal_plant, controller, q_filter)
    return to_state_space(sensitivity_realization(loop))


def loop_complementary_sensitivity(
    nominal_plant: object, controller: object, q_filter: object | None
) -> control.StateSpace:
    """The complementary sensitivity T = (Pn C + Q) / (1 + Pn C) of the loop with DOB, (13).

    Parameters
    ----------
    nominal_plant, controller, q_filter
        As :func:`loop_sensitivity`; ``q_filter=None`` gives T0 = L / (1 + L).

    Returns
    -------
    control.StateSpace
        A realisation of T with the states of 1 / (1 + L) and of Q, output y_L + Q e
        (e the loop error), so S + T = 1 holds without forming T as 1 - S.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    See Also
    --------
    loop_sensitivity : S of (18).
    qconvex.robust_stability_norm : ||W_T T||_inf of (16).

    Notes
    -----
    (13): T = (L + T_DOB) / (1 + L), T_DOB = Q.  It is the map from the output of
    Delta to its input in Fig. 2, hence the robust-stability test (14)/(16), and
    by (17) the map from sensor noise to the output.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> T = loop_complementary_sensitivity(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> S = loop_sensitivity(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> bool(abs(S(3j) + T(3j) - 1) < 1e-12)
    True
    """
    loop = DobLoop(nominal_plant, controller, q_filter)
    return to_state_space(complementary_realization(loop))


@dataclass(frozen=True, repr=False)
class LoopFrequencyResponse:
    """L, S, T and T0 of the nominal loop at given frequencies.

    Attributes
    ----------
    omega : ndarray
        Frequencies (rad/s).
    loop_gain : ndarray of complex
        L(jw) = Pn(jw) C(jw).
    sensitivity : ndarray of complex
        S(jw) of (18), with 1 - Q from (N - M) / N.
    complementary_sensitivity : ndarray of complex
        T(jw) of (13).
    outer_complementary_sensitivity : ndarray of complex
        T0(jw) = L / (1 + L) (the loop without DOB).

    Notes
    -----
    The arrays are read-only copies.
    """

    omega: NDArray[np.float64]
    loop_gain: NDArray[np.complex128]
    sensitivity: NDArray[np.complex128]
    complementary_sensitivity: NDArray[np.complex128]
    outer_complementary_sensitivity: NDArray[np.complex128]

    def __repr__(self) -> str:
        return f"LoopFrequencyResponse({self.omega.size} frequencies)"

    def __str__(self) -> str:
        peak_s = int(np.argmax(np.abs(self.sensitivity)))
        peak_t = int(np.argmax(np.abs(self.complementary_sensitivity)))
        return "\n".join([
            f"loop frequency response on {self.omega.size} frequencies "
            f"({self.omega[0]:.4g} .. {self.omega[-1]:.4g} rad/s)",
            f"  max |S|   {abs(self.sensitivity[peak_s]):.6g} at {self.omega[peak_s]:.6g} rad/s (grid)",
            f"  max |T|   {abs(self.complementary_sensitivity[peak_t]):.6g} at "
            f"{self.omega[peak_t]:.6g} rad/s (grid)",
        ])


def loop_frequency_response(
    nominal_plant: object, controller: object, q_filter: object | None, omega: ArrayLike
) -> LoopFrequencyResponse:
    """L, S (18), T (13) and T0 of the nominal loop at the given frequencies.

    Parameters
    ----------
    nominal_plant, controller, q_filter
        As :func:`loop_sensitivity` (``q_filter=None``: S = S0 and T = T0).
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    LoopFrequencyResponse

    Raises
    ------
    InvalidGridError
        If ``omega`` is not a valid grid.
    InvalidStructureError
        As :class:`DobLoop`.

    See Also
    --------
    loop_sensitivity, loop_complementary_sensitivity : the same as state-space models.

    Notes
    -----
    Evaluated from the factors (poles, zeros) of Pn and C and from the coefficients
    of Q: S = S_Q / (1 + L) with S_Q = (N - M)(jw) / N(jw), T = (L + Q) / (1 + L).
    """
    grid = validate_frequencies(omega, "omega")
    loop = DobLoop(nominal_plant, controller, q_filter)
    return _responses(loop, grid)


def _responses(loop: DobLoop, omega: NDArray[np.float64]) -> LoopFrequencyResponse:
    gain = loop.outer_loop.response(omega)
    one_plus = 1.0 + gain
    t0 = gain / one_plus
    coefficients = loop.filter_coefficients
    if coefficients is None:
        s, t = 1.0 / one_plus, t0
    else:
        s = coefficients.sensitivity_response(omega) / one_plus
        t = (gain + coefficients.response(omega)) / one_plus
    return LoopFrequencyResponse(
        readonly(omega), readonly(gain, complex), readonly(s, complex),
        readonly(t, complex), readonly(t0, complex),
    )


@dataclass(frozen=True, repr=False)
class LoopPeaks:
    """||S||_inf and ||T||_inf of the nominal loop, on continuous frequency.

    Attributes
    ----------
    sensitivity_peak : float
        ||S||_inf, S of (18) (S0 = 1/(1 + L) without DOB); ``inf`` for a loop that
        is not internally stable.
    sensitivity_peak_frequency : float or None
        Where it peaks (rad/s; inf: the limit at infinite frequency).
    complementary_peak : float
        ||T||_inf, T of (13) (T0 without DOB); ``inf`` for an unstable loop.
    complementary_peak_frequency : float or None
        Where it peaks (rad/s).
    internally_stable : bool
        The nominal loop (P = Pn) is internally stable.
    message : str
        Why the peaks are missing.
    """

    sensitivity_peak: float
    sensitivity_peak_frequency: float | None
    complementary_peak: float
    complementary_peak_frequency: float | None
    internally_stable: bool
    message: str = ""

    def __repr__(self) -> str:
        return (f"LoopPeaks(sensitivity_peak={self.sensitivity_peak:.6g}, "
                f"complementary_peak={self.complementary_peak:.6g})")

    def __str__(self) -> str:
        rows = [
            ("||S||_inf (18)", f"{self.sensitivity_peak:.6g}" + at_frequency(self.sensitivity_peak_frequency)),
            ("||T||_inf (13)", f"{self.complementary_peak:.6g}" + at_frequency(self.complementary_peak_frequency)),
            ("internally stable", str(self.internally_stable)),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def loop_peaks(nominal_plant: object, controller: object, q_filter: object | None) -> LoopPeaks:
    """The peaks ||S||_inf and ||T||_inf of the nominal loop with DOB.

    Parameters
    ----------
    nominal_plant, controller, q_filter
        As :func:`loop_sensitivity` (``q_filter=None``: S0 and T0).

    Returns
    -------
    LoopPeaks
        Norms by the Hamiltonian method (SLICOT AB13DD) on the realisations of
        :func:`loop_sensitivity` and :func:`loop_complementary_sensitivity`, after
        checking internal stability.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    See Also
    --------
    loop_frequency_response : the values on a grid.

    Notes
    -----
    ||S||_inf is the usual robustness/waterbed figure of the loop (its inverse is the
    distance of the loop's Nyquist plot from -1 when Q = 0); ||T||_inf bounds the
    noise amplification of (17).

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> peaks = loop_peaks(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> round(peaks.sensitivity_peak, 6), round(peaks.complementary_peak, 6)
    (1.0, 1.060222)
    """
    loop = DobLoop(nominal_plant, controller, q_filter)
    stability = loop.stability()
    if not stability.stable:
        return LoopPeaks(
            math.inf, None, math.inf, None, False,
            message=(f"the loop is not internally stable (pole with real part "
                     f"{stability.spectral_abscissa:.6g} rad/s): no peak is meaningful"),
        )
    w0 = loop_scale(loop)
    sensitivity = hinf_norm(unscaled(sensitivity_realization(loop), w0))
    complementary = hinf_norm(unscaled(complementary_realization(loop), w0))
    return LoopPeaks(
        sensitivity.value, sensitivity.peak_frequency * w0,
        complementary.value, complementary.peak_frequency * w0, True,
    )


def loop_scale(loop: DobLoop) -> float:
    """A frequency (rad/s) where the loop's dynamics sit, for scaling realisations."""
    if loop.filter_coefficients is not None:
        return loop.filter_coefficients.frequency_scale
    nominal, controller = loop.outer_loop.nominal, loop.outer_loop.controller
    values = np.abs(np.concatenate([nominal.poles, nominal.zeros, controller.poles, controller.zeros]))
    values = values[values > 0]
    return float(np.exp(np.mean(np.log(values)))) if values.size else 1.0

"""SISO systems by their poles and zeros, and the outer loop L = Pn C factored once.

Every module of the closed loop reads the nominal plant Pn, the outer controller C
and the loop gain L = Pn C through the two classes of this module:

* :class:`Factors`: a proper SISO rational system gain * prod(s - z) / prod(s - p),
  validated and factored once (:func:`factors`), evaluated at s = jw from its
  factors (no polynomial is expanded) and realised as a cascade of first- and
  second-order sections (:func:`qconvex.realization.zpk_cascade`), so that lightly
  damped modes from 1 to 1e5 rad/s never meet in one companion matrix;
* :class:`OuterLoop`: the loop of Fig. 1 without the DOB, L = Pn C, with every view
  of it the package needs: its factors and values, the unity-feedback loop
  1 / (1 + L) in state space (for S, T and T0 of (13), (18)), the poles of
  1 / (1 + L) with the checks that C stabilises Pn (for (20)), and the
  characteristic polynomial Dn Dc + Nn Nc with the factored magnitudes
  |S0| = |Dn Dc / chi| and |T0| = |Nn Nc / chi| (for the certified weights of (23)
  and (27)).

The poles of 1 / (1 + L) are computed as the eigenvalues of the unity feedback
around the cascade realisation of L (:meth:`OuterLoop.closed_loop_poles`); the
weight fits factor the characteristic polynomial instead, which they need anyway for
their magnitude bounds (:meth:`OuterLoop.characteristic`).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2 (the loop of Fig. 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..errors import InvalidStructureError, QconvexError
from ..magnitude_bounds import FactoredMagnitude
from ..realization import Realization, series, zpk_cascade
from ..weights import STABILITY_MARGIN

__all__ = [
    "UnstableLoopError",
    "Factors",
    "FeedbackRealization",
    "OuterLoop",
    "factors",
    "roots",
    "unstable",
    "readonly",
    "scaled",
    "unscaled",
]


class UnstableLoopError(QconvexError, ValueError):
    """The loop with DOB is not internally stable where stability is required."""


@dataclass(frozen=True)
class Factors:
    """A proper SISO rational system gain * prod(s - z) / prod(s - p).

    Attributes
    ----------
    zeros, poles : ndarray of complex
        Exact zeros at s = 0 first, the rest from the scaled roots (:func:`roots`).
    gain : float
        Ratio of the leading coefficients.
    role : str
        What the system is ("nominal_plant Pn", "controller C", ...), for messages.
    numerator, denominator : ndarray or None
        The ascending coefficients the factors were computed from, as given (before
        common factors s^j were cancelled); None for a system built from its roots.
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    role: str
    numerator: NDArray[np.float64] | None = field(default=None, compare=False)
    denominator: NDArray[np.float64] | None = field(default=None, compare=False)

    @property
    def relative_degree(self) -> int:
        """Number of poles minus number of zeros."""
        return int(self.poles.size - self.zeros.size)

    def response(self, omega: NDArray[np.float64]) -> NDArray[np.complex128]:
        """Value at s = j omega from the factors (no polynomial is expanded).

        Parameters
        ----------
        omega : ndarray
            Frequencies in rad/s.
        """
        s = 1j * np.asarray(omega, dtype=float)
        value = np.full(s.shape, self.gain, dtype=complex)
        # Alternate zeros and poles so that partial products stay near |value|.
        for index in range(max(self.zeros.size, self.poles.size)):
            if index < self.zeros.size:
                value = value * (s - self.zeros[index])
            if index < self.poles.size:
                value = value / (s - self.poles[index])
        return value

    def realization(self) -> Realization:
        """Cascade of balanced first/second-order sections (in s, rad/s)."""
        return zpk_cascade(self.zeros, self.poles, self.gain)


def roots(coefficients: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Roots of an ascending polynomial: exact zeros at s = 0, the rest scaled.

    The variable is scaled by the geometric mean of the root magnitudes before
    ``numpy.roots``, as :meth:`FilterCoefficients.poles` does.

    Parameters
    ----------
    coefficients : ndarray
        Ascending coefficients.

    Examples
    --------
    >>> roots(np.array([0.0, 2.0, 1.0])).tolist()
    [0j, (-2+0j)]
    """
    j0 = polynomial.origin_multiplicity(coefficients)
    reduced = polynomial.trim(coefficients[j0:])
    degree = reduced.size - 1
    if degree == 0:
        return np.zeros(j0, dtype=complex)
    scale = float((abs(reduced[0]) / abs(reduced[-1])) ** (1.0 / degree))
    found = np.roots(polynomial.scale_variable(reduced, scale)[::-1]) * scale
    return np.concatenate([np.zeros(j0, dtype=complex), found.astype(complex)])


def factors(system: object, role: str,
            error: type[QconvexError] = InvalidStructureError) -> Factors:
    """Validate a SISO, continuous-time, proper python-control system; factor it.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        The system.
    role : str
        Its name in messages, e.g. "nominal_plant Pn".
    error : type, optional
        The error raised for an inadmissible system (the weight fits raise
        :class:`qconvex.InvalidWeightError`, the loop analysis
        :class:`qconvex.InvalidStructureError`).

    Returns
    -------
    Factors

    Raises
    ------
    InvalidStructureError
        (or ``error``) If the object is not a SISO continuous-time
        TransferFunction/StateSpace with finite coefficients, is zero, or is improper.

    Examples
    --------
    >>> import control
    >>> plant = factors(control.tf([1.0], [1.0, 3.0, 2.0]), "plant")
    >>> sorted(float(p.real) for p in plant.poles), plant.relative_degree
    ([-2.0, -1.0], 2)
    """
    if not isinstance(system, (control.TransferFunction, control.StateSpace)):
        raise error(
            f"{role} must be a python-control TransferFunction or StateSpace, got "
            f"{type(system).__name__}; build one with control.tf(...) or control.ss(...)"
        )
    if system.ninputs != 1 or system.noutputs != 1:
        raise error(
            f"{role} must be SISO, got {system.noutputs} outputs x {system.ninputs} inputs"
        )
    if not system.isctime():
        raise error(f"{role} must be continuous time (dt = 0), got dt = {system.dt}")
    transfer = control.tf(system)
    given_numerator = polynomial.from_descending(transfer.num[0][0])
    given_denominator = polynomial.from_descending(transfer.den[0][0])
    numerator, denominator = given_numerator, given_denominator
    for name, coefficients in (("numerator", numerator), ("denominator", denominator)):
        if not np.all(np.isfinite(coefficients)):
            raise error(f"{role} has non-finite {name} coefficients {coefficients}")
    if not np.any(numerator):
        raise error(f"{role} is identically zero")
    if not np.any(denominator):
        raise error(f"{role} has a zero denominator")
    # Cancel exact common factors s^j (a user's s/(s^2 + s) is 1/(s + 1)).
    cancelled = min(polynomial.origin_multiplicity(numerator),
                    polynomial.origin_multiplicity(denominator))
    numerator, denominator = numerator[cancelled:], denominator[cancelled:]
    if numerator.size > denominator.size:
        raise error(
            f"{role} is improper: numerator degree {numerator.size - 1} > denominator "
            f"degree {denominator.size - 1}; add poles above the band (for example a "
            "filtered derivative kd s / (s / wf + 1))"
        )
    return Factors(
        zeros=roots(numerator), poles=roots(denominator),
        gain=float(numerator[-1] / denominator[-1]), role=role,
        numerator=given_numerator, denominator=given_denominator,
    )


def readonly(values: ArrayLike, dtype: type = float) -> NDArray:
    """A read-only copy, so that frozen results hold frozen arrays.

    Parameters
    ----------
    values : array_like
        The values.
    dtype : type, optional
        The dtype of the copy.
    """
    array = np.array(values, dtype=dtype, copy=True)
    array.setflags(write=False)
    return array


def scaled(real: Realization, w0: float) -> Realization:
    """Realisation in s (rad/s) of a realisation given in s' = s / w0.

    Parameters
    ----------
    real : Realization
        In s'.
    w0 : float
        The frequency scale (rad/s).
    """
    return Realization(real.a * w0, real.b * w0, real.c, real.d)


def unscaled(real: Realization, w0: float) -> Realization:
    """Realisation in s' = s / w0 of a realisation given in s.

    Parameters
    ----------
    real : Realization
        In s.
    w0 : float
        The frequency scale (rad/s).
    """
    return Realization(real.a / w0, real.b / w0, real.c, real.d)


def unstable(poles: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Poles that count as unstable: Re(p) >= -STABILITY_MARGIN |p| (so s = 0 counts).

    Parameters
    ----------
    poles : ndarray of complex
        Poles (rad/s).

    Examples
    --------
    >>> unstable(np.array([-1.0 + 0j, 0j, 1j])).tolist()
    [False, True, True]
    """
    return poles.real >= -STABILITY_MARGIN * np.abs(poles)


@dataclass(frozen=True)
class FeedbackRealization:
    """1/(1 + L) in state space: x' = A x + B w, e = Ce x + De w, y_L = Cy x + Dy w.

    Attributes
    ----------
    a, b : ndarray
        The unity-feedback loop e = w - L e around a realisation of L.
    c_error, d_error : ndarray, float
        Output e (the loop error): S0 = 1 / (1 + L).
    c_output, d_output : ndarray, float
        Output y_L = L e: T0 = L / (1 + L).
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c_error: NDArray[np.float64]
    d_error: float
    c_output: NDArray[np.float64]
    d_output: float


@dataclass(frozen=True, eq=False)
class OuterLoop:
    """The outer loop L = Pn C of the paper's Fig. 1 (the loop without DOB).

    Parameters
    ----------
    nominal : Factors
        Pn.
    controller : Factors
        C.

    Notes
    -----
    With Pn = Nn / Dn and C = Nc / Dc the closed loop 1 / (1 + L) has the
    characteristic polynomial chi = Dn Dc + Nn Nc, S0 = Dn Dc / chi and
    T0 = Nn Nc / chi.  The factors of L are those of Pn and C side by side (no
    cancellation), and the poles of 1 / (1 + L) are the eigenvalues of the unity
    feedback around the cascade realisation of L; the polynomial chi serves the
    magnitude bounds of the weight fits.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> loop = OuterLoop(factors(1 / s, "Pn"), factors(control.tf(2.0, 1), "C"))
    >>> loop.require_stable().closed_loop_poles.tolist(), loop.integrators
    ([(-2+0j)], 1)
    """

    nominal: Factors
    controller: Factors

    # -- L by its factors ----------------------------------------------------

    @cached_property
    def factors(self) -> Factors:
        """L = Pn C: the zeros and the poles of Pn and C side by side, the product gain."""
        return Factors(
            zeros=np.concatenate([self.nominal.zeros, self.controller.zeros]),
            poles=np.concatenate([self.nominal.poles, self.controller.poles]),
            gain=self.nominal.gain * self.controller.gain, role="loop gain L = Pn C",
        )

    @property
    def relative_degree(self) -> int:
        """Relative degree of L."""
        return self.factors.relative_degree

    @property
    def integrators(self) -> int:
        """Exact poles of L at s = 0."""
        return int(np.count_nonzero(self.factors.poles == 0))

    @property
    def feedthrough(self) -> float:
        """L(inf): the gain of a biproper L, 0 for a strictly proper one."""
        return self.factors.gain if self.relative_degree == 0 else 0.0

    def response(self, omega: NDArray[np.float64]) -> NDArray[np.complex128]:
        """L(jw) = Pn(jw) C(jw), each from its factors.

        Parameters
        ----------
        omega : ndarray
            Frequencies in rad/s.
        """
        return self.nominal.response(omega) * self.controller.response(omega)

    # -- 1 / (1 + L) by its poles ---------------------------------------------

    @cached_property
    def closed_loop_poles(self) -> NDArray[np.complex128]:
        """Poles of 1 / (1 + L) (rad/s): eigenvalues of the feedback around L's cascade."""
        loop = self.factors
        real = zpk_cascade(loop.zeros, loop.poles, loop.gain)
        # unity feedback e = r - L e: x' = (A - B C / (1 + D)) x + ...
        a = real.a - real.b @ real.c / (1.0 + float(real.d[0, 0]))
        return np.linalg.eigvals(a).astype(complex) if a.size else np.zeros(0, dtype=complex)

    def require_stable(self) -> "OuterLoop":
        """Check that the outer loop is well posed and that C stabilises Pn.

        Returns
        -------
        OuterLoop
            This loop (for chaining).

        Raises
        ------
        InvalidStructureError
            If 1 + L(inf) = 0 (the loop is not well posed).
        UnstableLoopError
            If the outer loop is not stable (C does not stabilise Pn), also through an
            exact cancellation of an integrator by a zero at s = 0 (a hidden mode).
        """
        loop = self.factors
        if min(np.count_nonzero(loop.zeros == 0), np.count_nonzero(loop.poles == 0)):
            raise UnstableLoopError(
                "a zero at s = 0 of Pn or C cancels an integrator of the other: the outer loop "
                "has a hidden mode at s = 0 and is not internally stable; remove the cancellation"
            )
        feedthrough = self.feedthrough
        if abs(1.0 + feedthrough) <= 1e-12 * max(1.0, abs(feedthrough)):
            raise InvalidStructureError(
                f"the loop is not well posed: 1 + L(inf) = {1.0 + feedthrough:.3g}; make the "
                "plant or the controller strictly proper"
            )
        closed = self.closed_loop_poles
        bad = closed[unstable(closed)]
        if bad.size:
            raise UnstableLoopError(
                f"the outer loop is not stable: 1 + Pn C has a closed-loop pole at "
                f"{bad[0]:.6g} (Re >= 0).  (20) and the weights (23), (27) presume that C "
                "stabilises Pn; redesign C first"
            )
        return self

    @property
    def sensitivity_factors(self) -> tuple[NDArray, NDArray, float]:
        """(zeros, poles, gain) of S0 = 1 / (1 + L)."""
        return self.factors.poles, self.closed_loop_poles, 1.0 / (1.0 + self.feedthrough)

    @property
    def complementary_factors(self) -> tuple[NDArray, NDArray, float]:
        """(zeros, poles, gain) of T0 = L / (1 + L)."""
        return (self.factors.zeros, self.closed_loop_poles,
                self.factors.gain / (1.0 + self.feedthrough))

    # -- 1 / (1 + L) in state space ---------------------------------------------

    def feedback_realization(self) -> FeedbackRealization:
        """The unity-feedback loop e = w - L e around L = Pn C, in s.

        L is realised as the series of the cascades of C and Pn.  The caller
        guarantees 1 + L(inf) != 0 (:class:`qconvex.closed_loop.DobLoop` has checked
        the well-posedness of its interconnection, which for P = Pn is singular
        exactly when 1 + L(inf) = 0).
        """
        open_loop = series([self.controller.realization(), self.nominal.realization()])
        feedthrough = float(open_loop.d[0, 0])
        inverse = 1.0 / (1.0 + feedthrough)
        c_error = -open_loop.c * inverse
        return FeedbackRealization(
            a=open_loop.a + open_loop.b @ c_error,
            b=open_loop.b * inverse,
            c_error=c_error,
            d_error=inverse,
            c_output=open_loop.c * inverse,
            d_output=feedthrough * inverse,
        )

    # -- 1 / (1 + L) by its characteristic polynomial ---------------------------

    @cached_property
    def characteristic(self) -> NDArray[np.float64]:
        """chi = Dn Dc + Nn Nc (ascending, trimmed) from the coefficients as given."""
        numerator = np.convolve(self._polynomial(self.nominal, 0), self._polynomial(self.controller, 0))
        denominator = np.convolve(self._polynomial(self.nominal, 1),
                                  self._polynomial(self.controller, 1))
        width = max(numerator.size, denominator.size)
        characteristic = np.zeros(width)
        characteristic[: numerator.size] += numerator
        characteristic[: denominator.size] += denominator
        return polynomial.trim(characteristic)

    def sensitivity_magnitude(self) -> FactoredMagnitude:
        """|S0| = |Dn Dc / chi|, each polynomial factored apart."""
        return FactoredMagnitude.from_polynomials(
            [self._polynomial(self.nominal, 1), self._polynomial(self.controller, 1)],
            [self.characteristic],
        )

    def complementary_magnitude(self) -> FactoredMagnitude:
        """|T0| = |Nn Nc / chi|."""
        return FactoredMagnitude.from_polynomials(
            [self._polynomial(self.nominal, 0), self._polynomial(self.controller, 0)],
            [self.characteristic],
        )

    def corner_frequencies(self) -> NDArray[np.float64]:
        """The positive corner frequencies of |S0| and |T0| (rad/s)."""
        values = np.concatenate([
            self.sensitivity_magnitude().corner_frequencies,
            self.complementary_magnitude().corner_frequencies,
        ])
        return values[values > 0]

    @staticmethod
    def _polynomial(system: Factors, which: int) -> NDArray[np.float64]:
        coefficients = system.numerator if which == 0 else system.denominator
        if coefficients is None:
            raise ValueError(f"{system.role} was built from its roots: no coefficients are known")
        return coefficients

"""Weights W_TD and W_C that satisfy (23) and (27) strictly, certified on continuous frequency.

The paper (Section 2.3) replaces the closed-loop problem (20) by the inner-loop
problem (29) through two weights that must satisfy, strictly and for every w,

    (23)  |W_TD^-1(jw)| < E(w) := |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,    L = Pn C,
    (27)  |W_SD(jw) / (1 + L(jw))| < |W_C(jw)|.

E(w) > 0 for all w requires ||W_T T0||_inf < 1 with T0 = L / (1 + L).  With
S0 = 1 / (1 + L), E = (1 - |W_T T0|) / |W_T S0|, which is how it is evaluated here (no
cancellation at low frequency, where both terms of E grow like |L|).

This module gives

* :func:`bound_data`: 1/E(w) and |W_SD S0| on a grid, the frequency data the gridded
  methods use directly (with :meth:`BoundData.robustness_weight` and
  :meth:`BoundData.performance_weight` as frequency-data weights);
* :func:`robustness_weight_from_bound` and :func:`performance_weight_from_sensitivity`:
  stable, minimum-phase rational weights of a chosen order for the H-infinity method,
  fitted to bound the targets m = (1 + margin)/E and |W_SD S0| (1 + margin) from above as
  tightly as possible, and *certified* on continuous frequency against the true E(w)
  and |W_SD S0| by :mod:`qconvex.magnitude_bounds` (a fit that violates the bound
  between grid points is refined or raised, never returned);
* :func:`fit_upper_bound`: the same fit for plain magnitude data (checked on the grid);
* :func:`certify_robustness_weight`, :func:`certify_performance_weight`: certificates of
  (23) and (27) for any given weights (e.g. hand-fitted ones).

The fit
-------
W(s) = g s^(-r) prod_i Z_i(s) / prod_j P_j(s), with r exact integrators (kept from W_SD
for W_C; none for W_TD) and factors normalised to 1 at s = 0:
quadratics s^2/w^2 + 2 zeta s/w + 1 and, for an odd degree, one s/w + 1.  The parameters
(log w, log zeta) make every factor stable and minimum phase by construction (zeta > 0
covers complex and real pairs).  With d_k = log|W(jw_k)| - log m(w_k), the fit solves

    minimise  sum_k c_k d_k   subject to   d_k >= 0 on the grid,

c_k the trapezoid weights of the grid in log w (the integral of log(|W|/m) over log
frequency).  With a floor f > 0, d_k in the objective is replaced by
log(|W_k|^2 + f^2)/2 - log(m_k^2 + f^2)/2, so that decades where both |W| and m are
far below f (for W_TD: below the loop's crossover, where |W_TD Q| < 1 is slack for any
fit) do not dominate the integral; the constraints d_k >= 0 are unchanged.  The
problem is solved by SLSQP with analytic gradients, started from several points: a chain
that raises the order one step at a time from the best constant weight (inserting a
cancelling pole-zero pair, so each order starts as good as the previous one), a
model-based start (balanced truncation of the loop function that dominates the
target: W_T S0 for (23), the non-integral part of W_SD S0 for (27)), each with and
without a preliminary least-squares fit of log|W| to log m.  The best is certified on
continuous frequency; if the certificate finds a violation between grid points, its
frequency is added to the grid and the fit is repeated (``max_refinements``), and as a
last resort the gain is raised by exactly the missing factor (``max_gain_raises``),
then certified again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import control
import numpy as np
import scipy.optimize
import scipy.special
from numpy.typing import ArrayLike, NDArray

from . import polynomial
from .errors import InfeasibleError, InvalidGridError, InvalidWeightError, TimeLimitError
from .limits import Deadline, check_time_limit
from .magnitude_bounds import (
    DEFAULT_TIME_LIMIT as CERTIFICATE_TIME_LIMIT,
    FactoredMagnitude,
    MagnitudeCertificate,
    MagnitudeInequality,
    certify,
    norm_inequality,
)
from .weights import STABILITY_MARGIN, RationalWeight, validate_frequencies, validate_weight

__all__ = [
    "BoundData",
    "Tightness",
    "FittedWeight",
    "tightness",
    "bound_data",
    "robustness_inequality",
    "performance_inequality",
    "certify_robustness_weight",
    "certify_performance_weight",
    "fit_upper_bound",
    "robustness_weight_from_bound",
    "performance_weight_from_sensitivity",
    "DEFAULT_MARGIN",
]

#: Default relative margin of (23) and (27): E |W_TD| >= 1.1 and |W_C| >= 1.1 |W_SD S0|.
DEFAULT_MARGIN = 0.1
#: Default floor of the W_TD objective: magnitudes well below it do not count in the
#: tightness being minimised.  |Q| is at most about 1 (Q(0) = 1), so where |W_TD|
#: < 0.1 the bound |W_TD Q| < 1 of (25) is slack whatever the fit; without a floor
#: the decades where 1/E is tiny (below the loop's crossover) dominate the integral.
ROBUSTNESS_FLOOR = 0.1
#: Default number of log-spaced points of a fit grid.
DEFAULT_POINTS = 400
#: Default decades by which a fit grid extends beyond the loop's corner frequencies.
DEFAULT_DECADES = 2.0
#: Default bound on grid refinements after a continuous-frequency violation.
DEFAULT_MAX_REFINEMENTS = 6
#: Default bound on the final gain raises.
DEFAULT_MAX_GAIN_RAISES = 4
#: Default time limit of one fit (seconds), certificates included.
DEFAULT_TIME_LIMIT = 120.0
#: Relative amount by which the grid target is raised so that the fitted weight has
#: room between grid points and the strict certificate can succeed.
FIT_PAD = 1e-4
#: Relative pad of a plain data fit: absorbs the rounding between the fitted factored
#: form and the returned coefficients, so that |W| >= m holds at the grid points however
#: the TransferFunction is evaluated.
DATA_PAD = 1e-9
#: Extra relative factor on a gain raise beyond the exact missing factor.
GAIN_RAISE_PAD = 1e-6
#: Damping range of the fitted quadratic factors (zeta > 1: a real pair).
MIN_DAMPING, MAX_DAMPING = 1e-4, 1e3
#: The factor frequencies may lie this many decades beyond the grid.
PARAMETER_DECADES = 2.0
#: Iteration limit of each SLSQP run and of each least-squares run (function evaluations).
SLSQP_ITERATIONS = 200
LEAST_SQUARES_EVALUATIONS = 400
#: SLSQP tolerance on the objective (mean log ratio, in nepers; far below what matters).
SLSQP_TOLERANCE = 1e-7
#: Points added around each violating frequency, as fractions of the local grid step.
REFINEMENT_OFFSETS = (-0.5, -0.25, 0.0, 0.25, 0.5)

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


# --------------------------------------------------------------------------- #
# The outer loop and the inequalities (23), (27)
# --------------------------------------------------------------------------- #


def _rational(system: object, role: str) -> tuple[FloatArray, FloatArray]:
    """Ascending (numerator, denominator) of a SISO continuous TF/SS, validated."""
    if not isinstance(system, (control.TransferFunction, control.StateSpace)):
        raise InvalidWeightError(
            f"{role} must be a python-control TransferFunction or StateSpace, got "
            f"{type(system).__name__}"
        )
    if system.ninputs != 1 or system.noutputs != 1:
        raise InvalidWeightError(
            f"{role} must be SISO, got {system.noutputs} outputs x {system.ninputs} inputs"
        )
    if not system.isctime():
        raise InvalidWeightError(f"{role} must be continuous time (dt = 0), got dt = {system.dt}")
    transfer = control.tf(system)
    numerator = polynomial.from_descending(transfer.num[0][0])
    denominator = polynomial.from_descending(transfer.den[0][0])
    for name, values in (("numerator", numerator), ("denominator", denominator)):
        if not np.all(np.isfinite(values)) or not np.any(values):
            raise InvalidWeightError(f"{role} has a zero or non-finite {name}: {values}")
    if numerator.size > denominator.size:
        raise InvalidWeightError(
            f"{role} is improper (numerator degree {numerator.size - 1} > denominator "
            f"degree {denominator.size - 1}); the outer loop must be proper"
        )
    return numerator, denominator


@dataclass(frozen=True, eq=False)
class _OuterLoop:
    """L = Pn C with its sensitivity S0 = dL / chi and T0 = nL / chi, chi = dL + nL."""

    plant: tuple[FloatArray, FloatArray]
    controller: tuple[FloatArray, FloatArray]
    characteristic: FloatArray

    @classmethod
    def build(cls, plant: object, controller: object) -> "_OuterLoop":
        plant_parts = _rational(plant, "plant Pn")
        controller_parts = _rational(controller, "controller C")
        numerator = np.convolve(plant_parts[0], controller_parts[0])
        denominator = np.convolve(plant_parts[1], controller_parts[1])
        width = max(numerator.size, denominator.size)
        characteristic = np.zeros(width)
        characteristic[: numerator.size] += numerator
        characteristic[: denominator.size] += denominator
        characteristic = polynomial.trim(characteristic)
        if characteristic.size < 2 and not np.any(characteristic):
            raise InfeasibleError("1 + L is identically zero: the loop is not well posed")
        poles = np.roots(characteristic[::-1])
        unstable = poles[poles.real >= -STABILITY_MARGIN * np.abs(poles)]
        if unstable.size or characteristic[0] == 0:
            pole = unstable[0] if unstable.size else 0.0
            raise InfeasibleError(
                f"the outer loop is not stable: 1 + Pn C has a closed-loop pole at {pole:.6g} "
                "(Re >= 0).  (23) and (27) presume that C stabilises Pn; redesign C"
            )
        return cls(plant_parts, controller_parts, characteristic)

    def sensitivity(self) -> FactoredMagnitude:
        """|S0| = |dP dC / chi|."""
        return FactoredMagnitude.from_polynomials(
            [self.plant[1], self.controller[1]], [self.characteristic]
        )

    def complementary(self) -> FactoredMagnitude:
        """|T0| = |nP nC / chi|."""
        return FactoredMagnitude.from_polynomials(
            [self.plant[0], self.controller[0]], [self.characteristic]
        )

    def corner_frequencies(self) -> FloatArray:
        values = np.concatenate([
            self.sensitivity().corner_frequencies, self.complementary().corner_frequencies,
        ])
        return values[values > 0]


def _uncertainty_weight(system: object) -> FactoredMagnitude:
    weight = validate_weight(system, "uncertainty_weight W_T", allow_integrators=False, allow_improper=True)
    if not isinstance(weight, RationalWeight):
        raise InvalidWeightError(
            "uncertainty_weight W_T must be rational (TransferFunction/StateSpace) for a "
            "continuous-frequency bound; for measured data use bound_data on its grid"
        )
    return FactoredMagnitude.from_system(weight.system)


def _sensitivity_weight(system: object) -> tuple[FactoredMagnitude, int]:
    weight = validate_weight(system, "sensitivity_weight W_SD", allow_integrators=True, allow_improper=False)
    if not isinstance(weight, RationalWeight):
        raise InvalidWeightError(
            "sensitivity_weight W_SD must be rational (TransferFunction/StateSpace); "
            "for measured data use bound_data on its grid"
        )
    return FactoredMagnitude.from_system(weight.system), weight.integrators


def _precondition(loop: _OuterLoop, uncertainty: FactoredMagnitude, time_limit: float | None) -> None:
    """Prove ||W_T T0||_inf < 1 (E(w) > 0 for all w) or raise, saying where it fails."""
    product = uncertainty * loop.complementary()
    certificate = certify(
        norm_inequality(product, "||W_T T0||_inf < 1 (E(w) > 0)"), 0.0, time_limit=time_limit
    )
    if certificate.proven:
        return
    where = _frequency_text(certificate.worst_frequency)
    peak = 1.0 / (1.0 + certificate.worst_margin) if certificate.worst_margin > -1 else math.inf
    if certificate.worst_margin <= 0:
        raise InfeasibleError(
            f"||W_T T0||_inf >= 1: |W_T T0| = {peak:.6g} at {where}, so E(w) = "
            "|W_T^-1 (1 + L)| - |L| <= 0 there and no W_TD satisfies (23).  Lower the "
            "outer-loop bandwidth or the uncertainty weight until ||W_T T0||_inf < 1"
        )
    raise InfeasibleError(
        f"could not prove ||W_T T0||_inf < 1 (E(w) > 0): |W_T T0| reaches {peak:.6g} at "
        f"{where} ({certificate.message}); the loop is too close to the bound"
    )


def _frequency_text(value: float) -> str:
    return "w -> infinity" if math.isinf(value) else f"w = {value:.6g} rad/s"


def robustness_inequality(
    plant: object, controller: object, uncertainty_weight: object, robustness_weight: object
) -> MagnitudeInequality:
    """(23) in the normal form of :mod:`qconvex.magnitude_bounds`: margin(w) = E(w) |W_TD(jw)| - 1.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (SISO, continuous, proper; C must stabilise Pn).
    uncertainty_weight : control.TransferFunction or control.StateSpace
        W_T of (15) (stable; may be improper).
    robustness_weight : control.TransferFunction or control.StateSpace
        W_TD.

    Returns
    -------
    MagnitudeInequality
        A = W_T S0 / W_TD, B_1 = W_T T0.

    Raises
    ------
    InvalidWeightError
        For inadmissible systems.
    InfeasibleError
        If C does not stabilise Pn.

    Notes
    -----
    E = |W_T^-1 (1 + L)| - |L| = |1 + L| (1 - |W_T T0|) / |W_T|, so
    E |W_TD| - 1 = (1 - |W_T T0|) / |W_T S0 / W_TD| - 1.
    """
    loop = _OuterLoop.build(plant, controller)
    uncertainty = _uncertainty_weight(uncertainty_weight)
    robustness = FactoredMagnitude.from_system(
        validate_weight(robustness_weight, "robustness_weight W_TD", allow_integrators=False,
                        allow_improper=True).system
    )
    main = uncertainty * loop.sensitivity() * robustness.inverse()
    return MagnitudeInequality(main, (uncertainty * loop.complementary(),),
                               "(23): E(w) |W_TD(jw)| >= 1 + margin")


def performance_inequality(
    plant: object, controller: object, sensitivity_weight: object, performance_weight: object
) -> MagnitudeInequality:
    """(27) in normal form: margin(w) = |W_C (1 + L) / W_SD| - 1.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C.
    sensitivity_weight : control.TransferFunction or control.StateSpace
        W_SD of (19) (stable up to exact integrators, proper).
    performance_weight : control.TransferFunction or control.StateSpace
        W_C.

    Returns
    -------
    MagnitudeInequality
        A = W_SD S0 / W_C (exact integrators cancel analytically).
    """
    loop = _OuterLoop.build(plant, controller)
    sensitivity, _ = _sensitivity_weight(sensitivity_weight)
    performance = FactoredMagnitude.from_system(
        validate_weight(performance_weight, "performance_weight W_C", allow_integrators=True,
                        allow_improper=False).system
    )
    main = sensitivity * loop.sensitivity() * performance.inverse()
    return MagnitudeInequality(main, (), "(27): |W_C(jw)| >= (1 + margin) |W_SD(jw) / (1 + L(jw))|")


def certify_robustness_weight(
    plant: object,
    controller: object,
    uncertainty_weight: object,
    robustness_weight: object,
    margin: float = 0.0,
    *,
    time_limit: float | None = CERTIFICATE_TIME_LIMIT,
) -> MagnitudeCertificate:
    """Certificate of (23) with a margin, E(w) |W_TD(jw)| > 1 + margin for all w.

    Parameters
    ----------
    plant, controller, uncertainty_weight, robustness_weight : control.TransferFunction
        Pn, C, W_T and W_TD (see :func:`robustness_inequality`).
    margin : float, optional
        Required relative margin (0: plain strict (23)).
    time_limit : float or None, optional
        Seconds for the certificate.

    Returns
    -------
    MagnitudeCertificate

    Examples
    --------
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> certificate = certify_robustness_weight(case.nominal_plant, case.controller,
    ...     case.uncertainty_weight, case.robustness_weight, margin=0.1)
    >>> certificate.proven, round(certificate.worst_margin, 3)
    (True, 0.107)
    """
    inequality = robustness_inequality(plant, controller, uncertainty_weight, robustness_weight)
    return certify(inequality, margin, time_limit=time_limit)


def certify_performance_weight(
    plant: object,
    controller: object,
    sensitivity_weight: object,
    performance_weight: object,
    margin: float = 0.0,
    *,
    time_limit: float | None = CERTIFICATE_TIME_LIMIT,
) -> MagnitudeCertificate:
    """Certificate of (27) with a margin, |W_C| > (1 + margin) |W_SD / (1 + L)| for all w.

    Parameters
    ----------
    plant, controller, sensitivity_weight, performance_weight : control.TransferFunction
        Pn, C, W_SD and W_C (see :func:`performance_inequality`).
    margin : float, optional
        Required relative margin.
    time_limit : float or None, optional
        Seconds for the certificate.

    Returns
    -------
    MagnitudeCertificate
    """
    inequality = performance_inequality(plant, controller, sensitivity_weight, performance_weight)
    return certify(inequality, margin, time_limit=time_limit)


# --------------------------------------------------------------------------- #
# Frequency data for the gridded methods
# --------------------------------------------------------------------------- #


@dataclass(frozen=True, repr=False)
class BoundData:
    """The bounds of (23) and (27) at given frequencies, for the gridded methods.

    Attributes
    ----------
    frequencies : ndarray
        rad/s.
    inverse_e : ndarray or None
        1 / E(w) (None without W_T): (23) asks |W_TD^-1| < E, i.e. |Q| < E suffices.
    sensitivity_bound : ndarray or None
        |W_SD(jw) / (1 + L(jw))| (None without W_SD): (27) asks |W_C| above it.
    """

    frequencies: FloatArray
    inverse_e: FloatArray | None
    sensitivity_bound: FloatArray | None

    def robustness_weight(self, margin: float = DEFAULT_MARGIN) -> control.FrequencyResponseData:
        """W_TD as frequency data, |W_TD| = (1 + margin) / E (zero phase).

        Parameters
        ----------
        margin : float, optional
            Relative margin of (23), >= 0.

        Returns
        -------
        control.FrequencyResponseData

        Raises
        ------
        ValueError
            Without W_T data, or for a margin that is not finite and >= 0.
        """
        if self.inverse_e is None:
            raise ValueError("no uncertainty_weight was given to bound_data: 1/E is unknown")
        return control.frd((1.0 + _check_margin(margin)) * self.inverse_e, self.frequencies)

    def performance_weight(self, margin: float = DEFAULT_MARGIN) -> control.FrequencyResponseData:
        """W_C as frequency data, |W_C| = (1 + margin) |W_SD S0| (zero phase).

        Parameters
        ----------
        margin : float, optional
            Relative margin of (27), >= 0.

        Returns
        -------
        control.FrequencyResponseData

        Raises
        ------
        ValueError
            Without W_SD data, or for an invalid margin.
        """
        if self.sensitivity_bound is None:
            raise ValueError("no sensitivity_weight was given to bound_data: |W_SD S0| is unknown")
        return control.frd((1.0 + _check_margin(margin)) * self.sensitivity_bound, self.frequencies)

    def __repr__(self) -> str:
        parts = [f"{self.frequencies.size} frequencies in [{self.frequencies[0]:.3g}, "
                 f"{self.frequencies[-1]:.3g}] rad/s"]
        if self.inverse_e is not None:
            parts.append(f"max 1/E = {np.max(self.inverse_e):.4g}")
        if self.sensitivity_bound is not None:
            parts.append(f"max |W_SD S0| = {np.max(self.sensitivity_bound):.4g}")
        return "BoundData(" + ", ".join(parts) + ")"


def _check_margin(margin: float) -> float:
    if isinstance(margin, bool) or not isinstance(margin, (int, float, np.floating)) \
            or not math.isfinite(margin) or margin < 0:
        raise ValueError(f"margin must be a finite number >= 0, got {margin!r}")
    return float(margin)


def bound_data(
    plant: object,
    controller: object,
    frequencies: ArrayLike,
    *,
    uncertainty_weight: object = None,
    sensitivity_weight: object = None,
) -> BoundData:
    """1/E(w) of (23) and |W_SD/(1 + L)| of (27) at given frequencies.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (C must stabilise Pn).
    frequencies : array_like
        Positive, strictly increasing frequencies (rad/s).
    uncertainty_weight : control.TransferFunction, optional
        W_T of (15); gives ``inverse_e``.
    sensitivity_weight : control.TransferFunction, optional
        W_SD of (19); gives ``sensitivity_bound``.

    Returns
    -------
    BoundData

    Raises
    ------
    InvalidGridError
        For an unusable frequency grid.
    InvalidWeightError
        For inadmissible systems, or when neither weight is given.
    InfeasibleError
        If C does not stabilise Pn, or ||W_T T0||_inf >= 1 (E(w) <= 0 somewhere; the
        message says where), proven on continuous frequency.

    Notes
    -----
    1/E = |W_T S0| / (1 - |W_T T0|) and |W_SD S0| are evaluated from the factored
    loop functions, so the integrators of L and W_SD cancel analytically.

    Examples
    --------
    >>> import numpy as np
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> data = bound_data(case.nominal_plant, case.controller, np.logspace(-1, 4, 50),
    ...                   uncertainty_weight=case.uncertainty_weight)
    >>> hand = np.abs(case.robustness_weight(1j * data.frequencies))
    >>> bool(np.all(hand >= 1.1 * data.inverse_e))   # the case's W_TD meets (23) with margin 0.1
    True
    """
    omega = validate_frequencies(frequencies, "frequencies")
    if uncertainty_weight is None and sensitivity_weight is None:
        raise InvalidWeightError("give uncertainty_weight (for 1/E) and/or sensitivity_weight (for |W_SD S0|)")
    loop = _OuterLoop.build(plant, controller)
    inverse_e = None
    sensitivity_bound = None
    if uncertainty_weight is not None:
        uncertainty = _uncertainty_weight(uncertainty_weight)
        _precondition(loop, uncertainty, CERTIFICATE_TIME_LIMIT)
        inverse_e = _inverse_e(loop, uncertainty, omega)
    if sensitivity_weight is not None:
        sensitivity, _ = _sensitivity_weight(sensitivity_weight)
        sensitivity_bound = (sensitivity * loop.sensitivity()).magnitude(omega)
    return BoundData(omega, inverse_e, sensitivity_bound)


def _inverse_e(loop: _OuterLoop, uncertainty: FactoredMagnitude, omega: FloatArray) -> FloatArray:
    """1/E = |W_T S0| / (1 - |W_T T0|) (the caller has proven |W_T T0| < 1)."""
    numerator = (uncertainty * loop.sensitivity()).magnitude(omega)
    offset = (uncertainty * loop.complementary()).magnitude(omega)
    return numerator / (1.0 - offset)


# --------------------------------------------------------------------------- #
# The parametrised weight
# --------------------------------------------------------------------------- #


@dataclass(frozen=True)
class _Shape:
    """Factor layout of W = g s^-r prod Z_i / prod P_j (normalised factors).

    ``kinds`` lists (is_quadratic, sign) per factor, zeros (+1) first; parameters are
    (log w, log zeta) for a quadratic and (log w) for a linear factor.
    """

    kinds: tuple[tuple[bool, int], ...]
    integrators: int

    @classmethod
    def of_degrees(cls, zeros: int, poles: int, integrators: int) -> "_Shape":
        kinds: list[tuple[bool, int]] = []
        for count, sign in ((zeros, 1), (poles, -1)):
            kinds += [(True, sign)] * (count // 2) + ([(False, sign)] if count % 2 else [])
        return cls(tuple(kinds), integrators)

    @property
    def size(self) -> int:
        return sum(2 if quadratic else 1 for quadratic, _ in self.kinds)

    def log_magnitude(self, theta: FloatArray, omega: FloatArray,
                      jacobian: bool = True) -> tuple[FloatArray, FloatArray | None]:
        """log|W(jw)/g| (integrators included) and its Jacobian in theta."""
        value = -self.integrators * np.log(omega)
        columns: list[FloatArray] = []
        index = 0
        for quadratic, sign in self.kinds:
            u = omega / math.exp(theta[index])
            if quadratic:
                zeta2 = math.exp(2.0 * theta[index + 1])
                u2 = u * u
                f = (1.0 - u2) ** 2 + 4.0 * zeta2 * u2
                value = value + sign * 0.5 * np.log(f)
                if jacobian:
                    columns.append(sign * (2.0 * u2 * (1.0 - u2) - 4.0 * zeta2 * u2) / f)
                    columns.append(sign * 4.0 * zeta2 * u2 / f)
                index += 2
            else:
                f = 1.0 + u * u
                value = value + sign * 0.5 * np.log(f)
                if jacobian:
                    columns.append(sign * (-u * u / f))
                index += 1
        if not jacobian:
            return value, None
        matrix = np.column_stack(columns) if columns else np.zeros((omega.size, 0))
        return value, matrix

    def roots(self, theta: FloatArray) -> tuple[ComplexArray, ComplexArray, float]:
        """Zeros, poles (integrators excluded) and the factor that makes factors monic."""
        zeros: list[complex] = []
        poles: list[complex] = []
        scale = 0.0  # log of prod (1/w^2 or 1/w) over zeros minus poles
        index = 0
        for quadratic, sign in self.kinds:
            w = math.exp(theta[index])
            if quadratic:
                zeta = math.exp(theta[index + 1])
                if zeta < 1.0:
                    root = complex(-zeta * w, w * math.sqrt(1.0 - zeta * zeta))
                    pair = [root, root.conjugate()]
                else:
                    first = -w * (zeta + math.sqrt(zeta * zeta - 1.0))
                    pair = [complex(first), complex(w * w / first)]
                scale -= sign * 2.0 * math.log(w)
                index += 2
            else:
                pair = [complex(-w)]
                scale -= sign * math.log(w)
                index += 1
            (zeros if sign > 0 else poles).extend(pair)
        return np.array(zeros, dtype=complex), np.array(poles, dtype=complex), scale

    def parameters_from_roots(self, zeros: ArrayLike, poles: ArrayLike, floor: float,
                              bounds: tuple[FloatArray, FloatArray]) -> FloatArray | None:
        """theta for given roots (reflected to the left half plane; None if the counts differ)."""
        theta: list[float] = []
        groups = {1: _factor_parameters(zeros, floor), -1: _factor_parameters(poles, floor)}
        for sign in (1, -1):
            expected = [quadratic for quadratic, s in self.kinds if s == sign]
            got = groups[sign]
            if [item[0] for item in got] != expected:
                return None
            for quadratic, values in got:
                theta.extend(values)
        return np.clip(np.array(theta), bounds[0], bounds[1])

    def bounds(self, omega: FloatArray) -> tuple[FloatArray, FloatArray]:
        low_w = math.log(omega[0]) - PARAMETER_DECADES * math.log(10.0)
        high_w = math.log(omega[-1]) + PARAMETER_DECADES * math.log(10.0)
        lower: list[float] = []
        upper: list[float] = []
        for quadratic, _ in self.kinds:
            lower.append(low_w)
            upper.append(high_w)
            if quadratic:
                lower.append(math.log(MIN_DAMPING))
                upper.append(math.log(MAX_DAMPING))
        return np.array(lower), np.array(upper)


def _factor_parameters(roots: ArrayLike, floor: float) -> list[tuple[bool, list[float]]]:
    """Group roots into normalised factors: complex pairs, paired reals, one lone real.

    Roots are reflected into the left half plane (the magnitude is unchanged) and
    their magnitudes floored at ``floor`` (a zero at s = 0 becomes a slow real zero).
    Quadratics come first, as in :meth:`_Shape.of_degrees`.
    """
    values = np.asarray(roots, dtype=complex).ravel()
    values = -np.abs(values.real) + 1j * values.imag
    magnitudes = np.abs(values)
    complex_roots = values[(values.imag > 1e-9 * magnitudes) & (magnitudes > floor)]
    reals = np.sort(np.maximum(np.abs(values[np.abs(values.imag) <= 1e-9 * magnitudes].real), floor))
    # a complex pair below the floor counts as two slow reals
    small = values[(values.imag > 1e-9 * magnitudes) & (magnitudes <= floor)]
    reals = np.sort(np.concatenate([reals, np.full(2 * small.size, floor)]))
    factors: list[tuple[bool, list[float]]] = []
    for root in complex_roots:
        w = abs(root)
        zeta = min(max(-root.real / w, MIN_DAMPING), MAX_DAMPING)
        factors.append((True, [math.log(w), math.log(zeta)]))
    lone: list[tuple[bool, list[float]]] = []
    start = 0
    if reals.size % 2:
        lone.append((False, [math.log(reals[0])]))
        start = 1
    for first, second in zip(reals[start::2], reals[start + 1::2]):
        w = math.sqrt(first * second)
        zeta = min(max(0.5 * (first + second) / w, 1.0), MAX_DAMPING)
        factors.append((True, [math.log(w), math.log(zeta)]))
    return factors + lone


# --------------------------------------------------------------------------- #
# Results
# --------------------------------------------------------------------------- #


@dataclass(frozen=True)
class Tightness:
    """How tightly |W| bounds the target m from above: log10(|W| / m) on the fit grid.

    Attributes
    ----------
    maximum, mean, minimum : float
        Over the grid; ``mean`` is the integral over log10 w divided by the band's
        width in decades (trapezoid rule).  ``minimum`` >= 0 on the grid.
    points : int
        Grid size.
    band : tuple of float
        (lowest, highest) grid frequency, rad/s.
    """

    maximum: float
    mean: float
    minimum: float
    points: int
    band: tuple[float, float]

    def __str__(self) -> str:
        return (f"log10(|W|/m): max {self.maximum:.4f}, mean {self.mean:.4f}, min "
                f"{self.minimum:.2e} over {self.points} points in "
                f"[{self.band[0]:.3g}, {self.band[1]:.3g}] rad/s")


def tightness(weight: object, frequencies: ArrayLike, target: ArrayLike) -> Tightness:
    """log10(|W(jw)| / m(w)) statistics of any weight against target data.

    Parameters
    ----------
    weight : control.TransferFunction or control.StateSpace
        The weight (integrators allowed).
    frequencies : array_like
        Positive increasing frequencies (rad/s).
    target : array_like
        m(w) > 0 at those frequencies.

    Returns
    -------
    Tightness
    """
    omega = validate_frequencies(frequencies, "frequencies")
    values = _check_target(target, omega)
    magnitude = FactoredMagnitude.from_system(weight).magnitude(omega)
    return _tightness(np.log(magnitude) - np.log(values), omega)


def _tightness(log_ratio: FloatArray, omega: FloatArray) -> Tightness:
    ratio = log_ratio / math.log(10.0)
    weights = _log_weights(omega)
    return Tightness(float(np.max(ratio)), float(weights @ ratio), float(np.min(ratio)),
                     int(omega.size), (float(omega[0]), float(omega[-1])))


def _log_weights(omega: FloatArray) -> FloatArray:
    """Trapezoid weights in log w, normalised to sum 1 (uniform for a single point)."""
    if omega.size == 1:
        return np.ones(1)
    x = np.log(omega)
    weights = np.zeros(omega.size)
    steps = np.diff(x)
    weights[:-1] += 0.5 * steps
    weights[1:] += 0.5 * steps
    return weights / weights.sum()


@dataclass(frozen=True, repr=False)
class FittedWeight:
    """A fitted stable, minimum-phase rational weight and its certificate.

    Attributes
    ----------
    system : control.TransferFunction
        The weight W (W_TD or W_C).
    zeros, poles : ndarray of complex
        Its zeros and poles other than the exact integrators (all Re < 0).
    gain : float
        Leading-coefficient ratio: W = gain prod(s - z) / (s^integrators prod(s - p)).
    integrators : int
        Exact poles at s = 0 (the q + 1 integral factors kept from W_SD for W_C).
    order : int
        Number of poles other than the integrators.
    excess : int
        Numerator degree minus ``order`` (> 0: an improper W_TD).
    margin : float
        The relative margin the weight was fitted and certified for.
    tightness : Tightness
        log10(|W| / m) on the fit grid, m the target including the margin.
    certificate : MagnitudeCertificate or None
        Proof of the continuous-frequency bound ((23) or (27)); None for a plain data fit.
    frequencies : ndarray
        The fit grid (rad/s), refinement points included.
    refinements : int
        Grid refinements made after continuous-frequency violations.
    gain_raises : int
        Final gain raises needed.
    fits : int
        Local optimisations run.
    elapsed : float
        Seconds.
    description : str
        What was fitted.
    """

    system: control.TransferFunction
    zeros: ComplexArray
    poles: ComplexArray
    gain: float
    integrators: int
    order: int
    excess: int
    margin: float
    tightness: Tightness
    certificate: MagnitudeCertificate | None
    frequencies: FloatArray = field(repr=False)
    refinements: int = 0
    gain_raises: int = 0
    fits: int = 0
    elapsed: float = 0.0
    description: str = ""

    @property
    def certified(self) -> bool:
        """True when the continuous-frequency certificate holds."""
        return self.certificate is not None and self.certificate.proven

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("weight", self.description or "-"),
            ("order / excess / integrators", f"{self.order} / {self.excess} / {self.integrators}"),
            ("margin", f"{self.margin:.6g}"),
            ("tightness", str(self.tightness)),
            ("certificate", "none (grid only)" if self.certificate is None else
             f"{self.certificate.status.value}, worst margin {self.certificate.worst_margin:.6g} at "
             f"{_frequency_text(self.certificate.worst_frequency)}"),
            ("refinements / gain raises / fits", f"{self.refinements} / {self.gain_raises} / {self.fits}"),
            ("time", f"{self.elapsed:.3g} s"),
        ]
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        certified = "grid only" if self.certificate is None else self.certificate.status.value
        return (f"FittedWeight(order={self.order}, margin={self.margin:.4g}, tightness max="
                f"{self.tightness.maximum:.4g} mean={self.tightness.mean:.4g}, {certified})")

    def __str__(self) -> str:
        return self.summary()


# --------------------------------------------------------------------------- #
# The fit
# --------------------------------------------------------------------------- #


@dataclass(frozen=True, eq=False)
class _Problem:
    """Grid data of one fit: frequencies, log target, objective weights and floor.

    The objective weights are the trapezoid weights in log w of the caller's grid;
    points added by a refinement carry weight 0 (they only add constraints), so the
    objective stays the integral over the caller's band.  With a floor f > 0 the
    integrand is log(|W|, f) - log(m, f), where log(x, f) = log(x^2 + f^2) / 2 is a
    smooth log max(x, f): magnitudes well below the floor do not count.
    """

    omega: FloatArray
    log_target: FloatArray
    weights: FloatArray
    log_floor: float = -math.inf

    @classmethod
    def build(cls, omega: FloatArray, log_target: FloatArray,
              objective_grid: FloatArray | None = None, floor: float = 0.0) -> "_Problem":
        log_floor = math.log(floor) if floor > 0 else -math.inf
        if objective_grid is None:
            return cls(omega, log_target, _log_weights(omega), log_floor)
        weights = np.zeros(omega.size)
        index = np.searchsorted(omega, objective_grid)
        weights[index] = _log_weights(objective_grid)
        return cls(omega, log_target, weights, log_floor)

    def floored(self, log_value: FloatArray) -> FloatArray:
        """log(x, f) of the class notes, from log x."""
        if self.log_floor == -math.inf:
            return log_value
        return 0.5 * np.logaddexp(2.0 * log_value, 2.0 * self.log_floor)

    def slope(self, log_value: FloatArray) -> FloatArray | float:
        """d log(x, f) / d log x = x^2 / (x^2 + f^2)."""
        if self.log_floor == -math.inf:
            return 1.0
        return scipy.special.expit(2.0 * (log_value - self.log_floor))

    def objective(self, log_weight: FloatArray) -> float:
        """sum_k c_k (log(|W_k|, f) - log(m_k, f))."""
        return float(self.weights @ (self.floored(log_weight) - self.floored(self.log_target)))


@dataclass(frozen=True, eq=False)
class _Candidate:
    """A fitted shape with its exact gain (min_k d_k = 0) and its objective."""

    shape: _Shape
    theta: FloatArray
    log_gain: float
    objective: float

    def log_ratio(self, problem: _Problem) -> FloatArray:
        value, _ = self.shape.log_magnitude(self.theta, problem.omega, jacobian=False)
        return self.log_gain + value - problem.log_target


def _exact_gain(problem: _Problem, shape: _Shape, theta: FloatArray) -> _Candidate:
    """The smallest gain with d_k >= 0 on the grid, and the objective it gives."""
    value, _ = shape.log_magnitude(theta, problem.omega, jacobian=False)
    log_gain = float(np.max(problem.log_target - value))
    return _Candidate(shape, theta.copy(), log_gain, problem.objective(log_gain + value))


def _least_squares(problem: _Problem, shape: _Shape, theta: FloatArray) -> FloatArray:
    """Fit log(|W|, f) to log(m, f) in weighted least squares (two-sided), gain free."""
    omega = problem.omega
    root = np.sqrt(problem.weights)
    lower, upper = shape.bounds(omega)
    interior = 1e-9 * (upper - lower)
    start_value, _ = shape.log_magnitude(theta, omega, jacobian=False)
    x0 = np.concatenate([[problem.weights @ (problem.log_target - start_value)],
                         np.clip(theta, lower + interior, upper - interior)])
    target = problem.floored(problem.log_target)

    def residual(x: FloatArray) -> FloatArray:
        value, _ = shape.log_magnitude(x[1:], omega, jacobian=False)
        return root * (problem.floored(x[0] + value) - target)

    def jacobian(x: FloatArray) -> FloatArray:
        value, matrix = shape.log_magnitude(x[1:], omega)
        slope = root * problem.slope(x[0] + value)
        return slope[:, None] * np.column_stack([np.ones(omega.size), matrix])

    result = scipy.optimize.least_squares(
        residual, x0, jac=jacobian, method="trf",
        bounds=(np.concatenate([[-np.inf], lower]), np.concatenate([[np.inf], upper])),
        max_nfev=LEAST_SQUARES_EVALUATIONS,
    )
    return np.clip(result.x[1:], lower, upper)


def _one_sided(problem: _Problem, shape: _Shape, theta: FloatArray) -> FloatArray:
    """SLSQP: minimise the objective subject to d_k >= 0 (gain and shape together)."""
    omega = problem.omega
    lower, upper = shape.bounds(omega)
    start = _exact_gain(problem, shape, np.clip(theta, lower, upper))
    x0 = np.concatenate([[start.log_gain], start.theta])

    def objective(x: FloatArray) -> tuple[float, FloatArray]:
        value, matrix = shape.log_magnitude(x[1:], omega)
        log_weight = x[0] + value
        weights = problem.weights * problem.slope(log_weight)
        return problem.objective(log_weight), np.concatenate([[np.sum(weights)], weights @ matrix])

    def constraint(x: FloatArray) -> FloatArray:
        value, _ = shape.log_magnitude(x[1:], omega, jacobian=False)
        return x[0] + value - problem.log_target

    def constraint_jacobian(x: FloatArray) -> FloatArray:
        _, matrix = shape.log_magnitude(x[1:], omega)
        return np.column_stack([np.ones(omega.size), matrix])

    bounds = [(None, None)] + list(zip(lower, upper))
    result = scipy.optimize.minimize(
        objective, x0, jac=True, method="SLSQP", bounds=bounds,
        constraints=[{"type": "ineq", "fun": constraint, "jac": constraint_jacobian}],
        options={"maxiter": SLSQP_ITERATIONS, "ftol": SLSQP_TOLERANCE},
    )
    x = result.x if np.all(np.isfinite(result.x)) else x0
    return np.clip(x[1:], lower, upper)


def _polish(problem: _Problem, shape: _Shape, theta: FloatArray, least_squares_first: bool) -> _Candidate:
    """One local optimisation from theta; the result always has its exact gain."""
    if shape.size == 0:
        return _exact_gain(problem, shape, theta)
    if least_squares_first:
        theta = _least_squares(problem, shape, theta)
    candidate = _exact_gain(problem, shape, _one_sided(problem, shape, theta))
    start = _exact_gain(problem, shape, theta)
    return candidate if candidate.objective <= start.objective else start


def _search(
    problem: _Problem,
    order: int,
    excess: int,
    integrators: int,
    initial: Sequence[tuple[ArrayLike, ArrayLike]],
    deadline: Deadline,
) -> tuple[_Candidate, int]:
    """Best local optimum over the order chain and the given starts; returns (best, fits).

    The chain starts from the best weight with no poles (a constant, or ``excess`` fast
    zeros) and raises the order by one pole and one zero at a time, inserting the new
    pair as a cancelling real pair (so the start is as good as the previous order) at
    the frequency of the largest log ratio and at the band's centre.
    """
    omega = problem.omega
    root_floor = omega[0] / 10.0**PARAMETER_DECADES
    shape = _Shape.of_degrees(excess, 0, integrators)
    theta = shape.parameters_from_roots(np.full(excess, -omega[-1]), [], root_floor, shape.bounds(omega))
    assert theta is not None
    current = _polish(problem, shape, theta, least_squares_first=False)
    fits = 1
    for step in range(1, order + 1):
        if deadline.expired():
            break
        ratio = current.log_ratio(problem)
        places = (float(omega[int(np.argmax(ratio))]), math.sqrt(omega[0] * omega[-1]))
        zeros, poles, _ = current.shape.roots(current.theta)
        shape = _Shape.of_degrees(step + excess, step, integrators)
        best: _Candidate | None = None
        for place in places:
            theta = shape.parameters_from_roots(
                np.append(zeros, -place), np.append(poles, -place), root_floor, shape.bounds(omega))
            if theta is None:  # pragma: no cover - the root counts match by construction
                continue
            for least_squares_first in (False, True):
                candidate = _polish(problem, shape, theta, least_squares_first)
                fits += 1
                if best is None or candidate.objective < best.objective:
                    best = candidate
        assert best is not None
        current = best
    final_shape = _Shape.of_degrees(order + excess, order, integrators)
    candidates = [current] if current.shape == final_shape else []
    for start_zeros, start_poles in initial:
        if deadline.expired():
            break
        theta = final_shape.parameters_from_roots(start_zeros, start_poles, root_floor, final_shape.bounds(omega))
        if theta is None:
            continue
        for least_squares_first in (False, True):
            candidates.append(_polish(problem, final_shape, theta, least_squares_first))
            fits += 1
    if not candidates:
        raise TimeLimitError(
            f"the time limit of {deadline.time_limit} s was reached before a weight of order "
            f"{order} was fitted; raise time_limit or lower the order"
        )
    return _best(candidates), fits


def _best(candidates: Sequence[_Candidate]) -> _Candidate:
    return min(candidates, key=lambda item: item.objective)


def _system(candidate: _Candidate, extra_gain: float = 1.0) -> tuple[control.TransferFunction, ComplexArray, ComplexArray, float]:
    """The weight as a TransferFunction, with its roots and leading gain."""
    zeros, poles, scale = candidate.shape.roots(candidate.theta)
    gain = math.exp(candidate.log_gain + scale) * extra_gain
    numerator = gain * np.real(np.poly(zeros)) if zeros.size else np.array([gain])
    denominator = np.real(np.poly(poles)) if poles.size else np.array([1.0])
    denominator = np.concatenate([denominator, np.zeros(candidate.shape.integrators)])
    return control.tf(numerator, denominator), zeros, poles, gain


def _check_target(target: ArrayLike, omega: FloatArray) -> FloatArray:
    values = np.array(target, dtype=float, copy=True)
    if values.shape != omega.shape:
        raise InvalidGridError(
            f"target must have one value per frequency: got {values.shape} for {omega.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(values) | (values <= 0))
    if bad.size:
        raise InvalidGridError(
            f"target must be finite and > 0, got {values[bad[0]]!r} at {omega[bad[0]]:.6g} rad/s "
            f"(index {bad[0]})"
        )
    return values


def _check_order(order: int, excess: int, integrators: int) -> None:
    for name, value in (("order", order), ("excess", excess), ("integrators", integrators)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {value!r}")


def _check_asymptotes(high_power: int, order: int, excess: int, integrators: int, role: str) -> None:
    """Can W = g s^-r (order + excess zeros)/(order poles) bound a target ~ w^high as w -> inf?

    At w -> 0 no check is needed: the targets of (23) and (27) behave like w^nu with
    nu >= -r there (W_T has no integrators, S0 vanishes at the integrators of L, and
    W_C keeps the r integrators of W_SD), and W ~ g w^-r.
    """
    if excess - integrators < high_power:
        raise InfeasibleError(
            f"the requested {role} of order {order} with numerator degree {order + excess} "
            f"behaves like w^{excess - integrators} as w -> infinity, but its target grows like "
            f"w^{high_power}, so no gain reaches the margin: use excess >= "
            f"{high_power + integrators} (an improper W_TD is allowed up to the relative "
            "degree k of (2))"
        )


def _model_starts(model: control.TransferFunction | None, order: int, excess: int,
                  omega: FloatArray) -> list[tuple[ComplexArray, ComplexArray]]:
    """Roots of a balanced truncation of ``model`` to ``order``, padded to the shape."""
    if model is None:
        return []
    try:
        states = control.ss(model)
        full_order = states.nstates
        if full_order > order and order > 0:
            states = control.balred(states, order, method="truncate")
        elif full_order > order:
            return []
        zeros = np.asarray(control.zeros(states), dtype=complex)
        poles = np.asarray(control.poles(states), dtype=complex)
    except Exception:  # a model that balred cannot reduce only loses one start
        return []
    zeros = zeros[np.isfinite(zeros)]
    centre = math.sqrt(omega[0] * omega[-1])
    missing = order - poles.size
    poles = np.concatenate([poles, np.full(max(missing, 0), -centre)])
    zeros = np.concatenate([zeros, np.full(max(missing, 0), -centre)])
    extra = order + excess - zeros.size
    if extra < 0:
        return []
    zeros = np.concatenate([zeros, np.full(extra, -10.0 * omega[-1])])
    return [(zeros, poles)]


def _default_grid(corners: FloatArray, points: int, decades: float) -> FloatArray:
    corners = corners[np.isfinite(corners) & (corners > 0)]
    if corners.size == 0:
        corners = np.array([1.0])
    low = math.log10(corners.min()) - decades
    high = math.log10(corners.max()) + decades
    return np.logspace(low, high, points)


def _fit_grid(frequencies: ArrayLike | None, corners: FloatArray, points: int, decades: float) -> FloatArray:
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InvalidGridError(f"points must be an integer >= 2, got {points!r}")
    if not (math.isfinite(decades) and decades >= 0):
        raise InvalidGridError(f"decades must be finite and >= 0, got {decades!r}")
    if frequencies is None:
        return _default_grid(corners, points, decades)
    return validate_frequencies(frequencies, "frequencies")


def _refinement_points(omega: FloatArray, certificate: MagnitudeCertificate) -> FloatArray:
    """Frequencies to add after a failed certificate: around the worst point and the unproven intervals."""
    centres = [certificate.worst_frequency]
    for low, high in certificate.unproven_intervals[:8]:
        if math.isfinite(high) and low > 0:
            centres.append(math.sqrt(low * high))
    log_omega = np.log(omega)
    added: list[float] = []
    for centre in centres:
        if not (math.isfinite(centre) and centre > 0):
            continue
        index = int(np.clip(np.searchsorted(omega, centre), 1, omega.size - 1))
        step = log_omega[index] - log_omega[index - 1]
        added.extend(centre * math.exp(offset * step) for offset in REFINEMENT_OFFSETS)
    return np.array(added)


def _fit_and_certify(
    *,
    omega: FloatArray,
    log_target: Callable[[FloatArray], FloatArray],
    order: int,
    excess: int,
    integrators: int,
    margin: float,
    initial: Sequence[tuple[ArrayLike, ArrayLike]],
    inequality_of: Callable[[control.TransferFunction], MagnitudeInequality] | None,
    max_refinements: int,
    max_gain_raises: int,
    time_limit: float | None,
    description: str,
    floor: float = 0.0,
) -> FittedWeight:
    """Fit on the grid, then certify, refine the grid, raise the gain; see the module notes."""
    floor = _check_floor(floor)
    for name, value in (("max_refinements", max_refinements), ("max_gain_raises", max_gain_raises)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    deadline = Deadline(check_time_limit(time_limit))
    original = omega
    original_target = log_target(original)
    # the pad gives the strict continuous certificate room; plain data fits need none
    pad = math.log1p(FIT_PAD if inequality_of is not None else DATA_PAD)
    problem = _Problem.build(omega, original_target + pad, floor=floor)
    candidate, fits = _search(problem, order, excess, integrators, initial, deadline)
    system = _system(candidate)[0]
    certificate: MagnitudeCertificate | None = None
    refinements = 0
    raises = 0
    extra_gain = 1.0
    if inequality_of is not None:
        certificate = certify(inequality_of(system), margin, time_limit=_remaining(deadline))
        while not certificate.proven and refinements < max_refinements and not deadline.expired():
            added = _refinement_points(problem.omega, certificate)
            if added.size == 0:
                break
            omega = np.unique(np.concatenate([problem.omega, added]))
            problem = _Problem.build(omega, log_target(omega) + pad, original, floor)
            refined = _polish(problem, candidate.shape, candidate.theta, least_squares_first=False)
            fits += 1
            refinements += 1
            candidate = refined
            system = _system(candidate)[0]
            certificate = certify(inequality_of(system), margin, time_limit=_remaining(deadline))
        while not certificate.proven and raises < max_gain_raises:
            worst = certificate.worst_margin
            if not worst > -1.0:
                raise InfeasibleError(
                    f"the fitted {description} cannot satisfy the bound at "
                    f"{_frequency_text(certificate.worst_frequency)} by any gain "
                    f"(margin {worst:.6g}): {certificate.message}"
                )
            factor = (1.0 + margin) / (1.0 + min(worst, margin)) * (1.0 + GAIN_RAISE_PAD)
            if worst >= margin:  # undecided: nudge the gain so the bound is not touched
                factor = 1.0 + max(GAIN_RAISE_PAD, 10.0 * certificate.slack) * 10.0 ** raises
            extra_gain *= factor
            raises += 1
            system = _system(candidate, extra_gain)[0]
            certificate = certify(inequality_of(system), margin, time_limit=_remaining(deadline))
        if not certificate.proven:
            raise InfeasibleError(
                f"could not certify the fitted {description} of order {order} with margin "
                f"{margin:g} on continuous frequency after {refinements} refinements and "
                f"{raises} gain raises: {certificate.message}"
            )
    system, zeros, poles, gain = _system(candidate, extra_gain)
    final_ratio = np.log(FactoredMagnitude.from_system(system).magnitude(original)) - original_target
    return FittedWeight(
        system=system, zeros=zeros, poles=poles, gain=gain, integrators=integrators,
        order=order, excess=excess, margin=margin,
        tightness=_tightness(final_ratio, original), certificate=certificate,
        frequencies=problem.omega.copy(), refinements=refinements, gain_raises=raises,
        fits=fits, elapsed=deadline.elapsed(), description=description,
    )


def _check_floor(floor: float) -> float:
    if isinstance(floor, bool) or not isinstance(floor, (int, float, np.floating)) \
            or not math.isfinite(floor) or floor < 0:
        raise ValueError(f"floor must be a finite number >= 0, got {floor!r}")
    return float(floor)


def _remaining(deadline: Deadline) -> float | None:
    """Time for one certificate: what is left, but at least its own default share."""
    if deadline.time_limit is None:
        return CERTIFICATE_TIME_LIMIT
    return max(min(deadline.remaining(), CERTIFICATE_TIME_LIMIT), 1.0)


def fit_upper_bound(
    frequencies: ArrayLike,
    target: ArrayLike,
    order: int,
    *,
    excess: int = 0,
    integrators: int = 0,
    initial: Sequence[tuple[ArrayLike, ArrayLike]] = (),
    floor: float = 0.0,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> FittedWeight:
    """Fit a stable, minimum-phase W with |W(jw_k)| >= m_k on a grid, as tightly as possible.

    Parameters
    ----------
    frequencies : array_like
        Positive, strictly increasing frequencies (rad/s).
    target : array_like
        m(w_k) > 0 (include any margin in it).
    order : int
        Number of poles of W other than the integrators.
    excess : int, optional
        Numerator degree minus ``order`` (> 0 for an improper high-pass weight).
    integrators : int, optional
        Exact poles at s = 0 of W (W = F / s^integrators).
    initial : sequence of (zeros, poles), optional
        Further starting points (roots of a weight of the requested degrees).
    floor : float, optional
        Magnitude below which the tightness does not count in the objective (0: the
        plain integral of log(|W|/m)); see Notes.
    time_limit : float or None, optional
        Seconds.

    Returns
    -------
    FittedWeight
        ``certificate`` is None: plain data say nothing between the grid points.

    Raises
    ------
    InvalidGridError
        For unusable frequencies or target data.
    ValueError
        For a negative order, excess or integrator count.
    TimeLimitError
        If no fit was completed in time.

    Notes
    -----
    Minimises the trapezoid integral of log(|W|/m) over log w subject to |W| >= m at
    every grid point (module notes); the gain is the smallest that satisfies the bound
    at the grid points, raised by the relative pad ``DATA_PAD`` against rounding.  With
    a floor f > 0 the integrand is log(|W|^2 + f^2)/2 - log(m^2 + f^2)/2, a smooth
    log max(|W|, f) - log max(m, f).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.logspace(-1, 3, 200)
    >>> m = np.abs(10 / (1j * w + 10))
    >>> fit = fit_upper_bound(w, m, 1)
    >>> bool(np.all(np.abs(fit.system(1j * w)) >= m)), fit.tightness.maximum < 1e-3
    (True, True)
    """
    omega = validate_frequencies(frequencies, "frequencies")
    values = _check_target(target, omega)
    _check_order(order, excess, integrators)
    table = dict(zip(omega.tolist(), np.log(values).tolist()))

    def log_target(points: FloatArray) -> FloatArray:
        return np.array([table[value] for value in points.tolist()])

    return _fit_and_certify(
        omega=omega, log_target=log_target, order=order, excess=excess,
        integrators=integrators, margin=0.0, initial=initial, inequality_of=None,
        max_refinements=0, max_gain_raises=0, time_limit=time_limit,
        description="upper bound of magnitude data", floor=floor,
    )


def robustness_weight_from_bound(
    plant: object,
    controller: object,
    uncertainty_weight: object,
    order: int,
    *,
    margin: float = DEFAULT_MARGIN,
    excess: int = 0,
    floor: float = ROBUSTNESS_FLOOR,
    frequencies: ArrayLike | None = None,
    points: int = DEFAULT_POINTS,
    decades: float = DEFAULT_DECADES,
    max_refinements: int = DEFAULT_MAX_REFINEMENTS,
    max_gain_raises: int = DEFAULT_MAX_GAIN_RAISES,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> FittedWeight:
    """A rational W_TD of a chosen order with E(w) |W_TD(jw)| > 1 + margin for all w, certified.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (SISO, continuous, proper; C stabilises Pn; integrators allowed).
    uncertainty_weight : control.TransferFunction or control.StateSpace
        W_T of (15), stable (improper allowed).
    order : int
        Number of poles of W_TD.
    margin : float, optional
        Relative margin of (23): the target is m = (1 + margin) / E(w).
    excess : int, optional
        Numerator degree minus ``order`` (W_TD may be improper by up to k, (29)).
    floor : float, optional
        Magnitude below which the tightness of W_TD does not count in the objective
        (see :func:`fit_upper_bound` and ``ROBUSTNESS_FLOOR``); 0 minimises the plain
        integral of log(|W_TD| / m) over the grid.
    frequencies : array_like, optional
        The fit grid; default ``points`` log-spaced frequencies over the loop's and
        W_T's corner frequencies widened by ``decades``.  The objective is the
        integral of log(|W_TD| / m) over this grid's band (points added by a
        refinement only add constraints): a grid restricted to the band where m is
        not negligible gives a tighter fit there, but outside it W_TD is only held
        above m by the certificate (|W_TD(0)| may then exceed 1, which (29) rejects).
    points : int, optional
        Size of the default grid.
    decades : float, optional
        Widening of the default grid.
    max_refinements, max_gain_raises : int, optional
        Bounds on the continuous-frequency repair steps (module notes).
    time_limit : float or None, optional
        Seconds for the fit (each certificate has its own bounded budget).

    Returns
    -------
    FittedWeight
        ``system`` is W_TD; ``certificate`` proves (23) with ``margin`` on continuous
        frequency against the true E(w) (not the grid data); ``tightness`` is
        log10(|W_TD| E / (1 + margin)) on the grid.

    Raises
    ------
    InvalidWeightError
        For inadmissible systems.
    InfeasibleError
        If C does not stabilise Pn; if ||W_T T0||_inf >= 1 (E(w) <= 0: the message
        says where); if the requested order/excess cannot bound 1/E asymptotically;
        if (1 + margin)/E(0) >= 1 (then |W_TD(0)| >= 1 and no Q with Q(0) = 1 meets
        (25)); or if the fit could not be certified.
    TimeLimitError
        If no fit was completed in time.

    Notes
    -----
    (23) reads |W_TD^-1| < E = |W_T^-1 (1 + L)| - |L|; with margin, E |W_TD| >= 1 + margin,
    certified in the form (1 + margin) |W_T S0 / W_TD| + |W_T T0| <= 1.

    Examples
    --------
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> fit = robustness_weight_from_bound(case.nominal_plant, case.controller,
    ...                                    case.uncertainty_weight, 3, points=200)
    >>> fit.certified
    True
    """
    margin = _check_margin(margin)
    _check_order(order, excess, 0)
    loop = _OuterLoop.build(plant, controller)
    uncertainty = _uncertainty_weight(uncertainty_weight)
    _precondition(loop, uncertainty, CERTIFICATE_TIME_LIMIT)
    main = uncertainty * loop.sensitivity()
    offset = uncertainty * loop.complementary()
    _check_asymptotes(main.high_frequency_power, order, excess, 0, "robustness weight W_TD")
    if main.low_frequency_power == 0:
        dc_target = (1.0 + margin) * main.low_frequency_coefficient / (
            1.0 - float(offset.magnitude(np.zeros(1))[0]))
        if dc_target >= 1.0:
            raise InfeasibleError(
                f"(23) with margin {margin:g} forces |W_TD(0)| >= (1 + margin)/E(0) = "
                f"{dc_target:.6g} >= 1, but every Q of (2) has Q(0) = 1, so ||W_TD Q||_inf < 1 "
                "(25) is impossible: add an integrator to C or lower W_T at low frequency"
            )
    corners = np.concatenate([loop.corner_frequencies(), uncertainty.corner_frequencies])
    omega = _fit_grid(frequencies, corners, points, decades)
    scale = math.log1p(margin)

    def log_target(points_: FloatArray) -> FloatArray:
        return scale + main.log_magnitude(points_) - np.log1p(-offset.magnitude(points_))

    model = _loop_model(plant, controller, uncertainty_weight)

    def inequality_of(system: control.TransferFunction) -> MagnitudeInequality:
        weight = FactoredMagnitude.from_system(system)
        return MagnitudeInequality(main * weight.inverse(), (offset,), "(23): E(w) |W_TD(jw)| >= 1 + margin")

    return _fit_and_certify(
        omega=omega, log_target=log_target, order=order, excess=excess, integrators=0,
        margin=margin, initial=_model_starts(model, order, excess, omega),
        inequality_of=inequality_of, max_refinements=max_refinements,
        max_gain_raises=max_gain_raises, time_limit=time_limit,
        description="robustness weight W_TD of (23)", floor=floor,
    )


def performance_weight_from_sensitivity(
    plant: object,
    controller: object,
    sensitivity_weight: object,
    order: int,
    *,
    margin: float = DEFAULT_MARGIN,
    floor: float = 0.0,
    frequencies: ArrayLike | None = None,
    points: int = DEFAULT_POINTS,
    decades: float = DEFAULT_DECADES,
    max_refinements: int = DEFAULT_MAX_REFINEMENTS,
    max_gain_raises: int = DEFAULT_MAX_GAIN_RAISES,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> FittedWeight:
    """A rational W_C with |W_C| > (1 + margin) |W_SD / (1 + L)| for all w (27), certified.

    The exact integrators of W_SD (its q + 1 integral factors) are kept as exact
    integrators of W_C: W_C = F / s^(q+1) with F stable, minimum phase, proper, of
    ``order`` poles.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (C stabilises Pn).
    sensitivity_weight : control.TransferFunction or control.StateSpace
        W_SD of (19), e.g. ``integral_weight(q, w_s)``.
    order : int
        Number of poles of F (W_C has ``order`` + q + 1 poles).
    margin : float, optional
        Relative margin: the target is (1 + margin) |W_SD S0|.
    floor : float, optional
        As for :func:`fit_upper_bound`; 0 (the default) because W_C (1 - Q) matters at
        every frequency below the crossover, where |W_C| is large.
    frequencies, points, decades, max_refinements, max_gain_raises, time_limit
        As for :func:`robustness_weight_from_bound`.

    Returns
    -------
    FittedWeight
        ``system`` is W_C, ``integrators`` = q + 1, ``certificate`` proves (27) with the
        margin on continuous frequency.

    Raises
    ------
    InvalidWeightError
        For inadmissible systems.
    InfeasibleError
        If C does not stabilise Pn, or the fit could not be certified.
    TimeLimitError
        If no fit was completed in time.

    Notes
    -----
    With S0 = 1/(1 + L), (27) is |W_SD S0| < |W_C|; certified as (1 + margin)
    |W_SD S0 / W_C| <= 1, the integrators of W_SD and W_C cancelling analytically.
    Order 0 gives W_C = c W_SD with c = (1 + margin) sup |W_SD s^(q+1) S0| / |W_SD s^(q+1)|
    when W_SD is a pure integral weight (the paper's choice W_C = 1.2 W_SD).

    Examples
    --------
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> fit = performance_weight_from_sensitivity(case.nominal_plant, case.controller,
    ...                                           case.sensitivity_weight(1), 0, points=200)
    >>> fit.integrators, fit.certified
    (2, True)
    """
    margin = _check_margin(margin)
    _check_order(order, 0, 0)
    loop = _OuterLoop.build(plant, controller)
    sensitivity, integrators = _sensitivity_weight(sensitivity_weight)
    main = sensitivity * loop.sensitivity()
    _check_asymptotes(main.high_frequency_power, order, 0, integrators, "performance weight W_C")
    corners = np.concatenate([loop.corner_frequencies(), sensitivity.corner_frequencies])
    omega = _fit_grid(frequencies, corners, points, decades)
    scale = math.log1p(margin)

    def log_target(points_: FloatArray) -> FloatArray:
        return scale + main.log_magnitude(points_)

    model = _loop_model(plant, controller, control.tf(sensitivity_weight) * control.tf([1, 0], [1]) ** integrators)

    def inequality_of(system: control.TransferFunction) -> MagnitudeInequality:
        weight = FactoredMagnitude.from_system(system)
        return MagnitudeInequality(main * weight.inverse(), (),
                                   "(27): |W_C(jw)| >= (1 + margin) |W_SD(jw) / (1 + L(jw))|")

    return _fit_and_certify(
        omega=omega, log_target=log_target, order=order, excess=0, integrators=integrators,
        margin=margin, initial=_model_starts(model, order, 0, omega),
        inequality_of=inequality_of, max_refinements=max_refinements,
        max_gain_raises=max_gain_raises, time_limit=time_limit,
        description="performance weight W_C of (27)", floor=floor,
    )


def _loop_model(plant: object, controller: object,
                weight: object | None) -> control.TransferFunction | None:
    """weight * S0 (or S0) as a TransferFunction, for the model-based starting point."""
    try:
        loop = control.tf(plant) * control.tf(controller)
        sensitivity = control.tf(loop.den[0][0], np.polyadd(loop.den[0][0], loop.num[0][0]))
        model = sensitivity if weight is None else control.tf(weight) * sensitivity
        return control.minreal(model, verbose=False)
    except Exception:  # only a starting point is lost
        return None

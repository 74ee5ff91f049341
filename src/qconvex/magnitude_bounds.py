"""Certified magnitude inequalities on continuous frequency (for (23), (27) and fits).

The sufficient conditions of the paper's Section 2.3,

    (23)  |W_TD^-1(jw)| < E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,
    (27)  |W_SD(jw) / (1 + L(jw))| < |W_C(jw)|,

must hold for *every* w >= 0.  A check on a frequency grid can miss a violation
squeezed between two grid points (a lightly damped resonance), so this module proves
such inequalities on the whole axis, w = 0 and w -> infinity included.

The inequality
--------------
Every condition is brought to one normal form,

    margin(w) := (1 - sum_i |B_i(jw)|) / |A(jw)| - 1  >=  mu   for all w in [0, inf],   (*)

that is, (1 + mu) |A| + sum_i |B_i| <= 1, where A and B_i are rational functions known
by their poles and zeros (:class:`FactoredMagnitude`) and mu >= 0 is the required
margin.  With S0 = 1 / (1 + L) and T0 = L / (1 + L):

* (23) is A = W_T S0 / W_TD, B_1 = W_T T0, because E = (1 - |W_T T0|) / |W_T S0|, so
  margin(w) = E(w) |W_TD(jw)| - 1 (no cancellation at low frequency, where both
  terms of E grow like |L|);
* (27) is A = W_SD S0 / W_C without B: margin(w) = |W_C (1 + L) / W_SD| - 1;
* ||G||_inf < 1 / (1 + mu) is A = G.

Enclosures on an interval
-------------------------
Write |G(jw)| = K w^nu prod_i |w - c_i|^(s_i), with c_i = -j r_i for each root r_i
(zeros s_i = +1, poles s_i = -1) and nu the net number of exact roots at s = 0,
because |jw - r| = |w + j r|.  Over w in [w1, w2] each factor has a closed-form range:

    min |w - c| = sqrt(Im(c)^2 + dist(Re(c), [w1, w2])^2),   max |w - c| = max(|w1 - c|, |w2 - c|),

which bounds every |A| and |B_i| on the interval (the natural enclosure) and hence
margin(w) from below by monotonicity of (*) in each term.  This bound is only first
order in the interval width, so near the tightest frequency (where the margin has a
minimum) it is complemented by the *mean-value form*

    margin(w) >= margin(c) - sup_[w1, w2] |margin'| (w2 - w1) / 2,   c = (w1 + w2) / 2,
    margin' = -[sum_i |B_i| (log|B_i|)' + (1 - sum_i |B_i|) (log|A|)'] / |A|,

with d/dw log|w - c_i| = u / (u^2 + Im(c_i)^2), u = w - Re(c_i), enclosed in closed form
(its extrema are at the interval ends or at u = +-|Im(c_i)|).  Its overestimation is
second order in the width, so tight margins are proven with few intervals.  The
larger of the two lower bounds is used.

The whole axis
--------------
Frequencies up to a split frequency w_s (the geometric mean of the extreme corner
frequencies) are handled in the chart t = w, the rest in the chart t = 1/w, where

    |w - c| = |c| |t - 1/c| / t,   so |G| = K prod|c_i|^(s_i) t^(-nu - sum s_i) prod |t - 1/c_i|^(s_i)

has the same form.  Both charts cover a closed interval [0, t_max]: the limits
w -> 0 and w -> infinity are the points t = 0, where the enclosures remain valid (the
power t^nu of the exact roots at s = 0, or of the relative degree, is enclosed
exactly: integrators of L, zeros of W_T at s = 0 and the high-frequency roll-off are
handled analytically).  Intervals that are neither proven nor violated are bisected
(geometrically; [0, t] at t / 16) up to a depth, an interval budget and a time limit.

Rounding
--------
The enclosures are computed in floating point and inflated by a relative slack that
covers rounding (``rounding_slack``) plus ten times the measured discrepancy between
the factored form and the polynomial coefficients it came from (the roots are
computed numerically).  The certificate is therefore rigorous for the factored form
and, up to that measured discrepancy, for the coefficients.

References
----------
R. E. Moore, R. B. Kearfott and M. J. Cloud, *Introduction to Interval Analysis*,
SIAM, 2009, ch. 6 (mean-value form).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import Enum
from typing import Sequence

import control
import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from . import polynomial
from .errors import InvalidWeightError
from .limits import check_time_limit

__all__ = [
    "FactoredMagnitude",
    "MagnitudeInequality",
    "MagnitudeCertificate",
    "CertificateStatus",
    "certify",
    "upper_bound_inequality",
    "norm_inequality",
    "DEFAULT_MAX_DEPTH",
    "DEFAULT_MAX_INTERVALS",
    "DEFAULT_TIME_LIMIT",
    "ROUNDING_SLACK",
]

#: Relative slack on every enclosure for floating-point rounding (a few hundred
#: rounding errors of products of up to a few hundred factors).
ROUNDING_SLACK = 1e-12
#: Multiplier of the measured factored-versus-coefficient discrepancy added to the slack.
FACTORISATION_SAFETY = 10.0
#: Default bisection depth (a depth-60 interval is 2^-60 of its initial width).
DEFAULT_MAX_DEPTH = 60
#: Default bound on the number of intervals examined.
DEFAULT_MAX_INTERVALS = 200_000
#: Default time limit of one certificate (seconds).
DEFAULT_TIME_LIMIT = 30.0
#: Initial log-spaced intervals per decade between the corner frequencies.
INITIAL_INTERVALS_PER_DECADE = 8
#: The initial partition extends this many decades beyond the extreme corners.
OUTER_DECADES = 3.0
#: An interval [0, t] touching w = 0 or w = inf is split at t / ZERO_SPLIT_RATIO.
ZERO_SPLIT_RATIO = 16.0
#: A geometric bisection is used while t2 / t1 exceeds this ratio, else arithmetic.
GEOMETRIC_SPLIT_RATIO = 2.0
#: Function evaluations of the local search that polishes the worst margin found.
POLISH_EVALUATIONS = 80
#: Bisection levels still run after the first counterexample (to find others), before
#: the search stops: near a crossing margin(w) = mu the proven side needs ever
#: finer intervals, so refining to the depth limit there would be wasted work.
LEVELS_AFTER_VIOLATION = 6
#: Times the polishing bracket may move when the minimum lies at its edge.
POLISH_EXTENSIONS = 8
#: A polished minimum this close to its bracket's edge (relative) moves the bracket.
POLISH_EDGE = 1e-3
#: Number of the smallest sampled margins that are polished.
POLISHED_CANDIDATES = 3
#: Points per decade of the grid on which the factorisation discrepancy is measured.
CHECK_POINTS_PER_DECADE = 10
#: Decades beyond the corners covered by that check grid.
CHECK_DECADES = 2.0

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


# --------------------------------------------------------------------------- #
# Factored magnitudes
# --------------------------------------------------------------------------- #


@dataclass(frozen=True, eq=False)
class FactoredMagnitude:
    """|G(jw)| = gain * w^origin * prod|jw - z_i| / prod|jw - p_j| of a rational G.

    Only the magnitude matters, so G need not be stable: poles and zeros may lie
    anywhere except that a pole on the imaginary axis makes |G| unbounded there
    (a certificate then fails at that frequency).

    Attributes
    ----------
    gain : float
        |leading coefficient ratio| (> 0).
    origin : int
        Net number of exact roots at s = 0 (zeros minus poles): |G| ~ w^origin as
        w -> 0 when no other root is at the origin.
    zeros, poles : ndarray of complex
        The nonzero roots.
    log_error : float
        Measured bound on |log|G|_factored - log|G|_coefficients| when G was built
        from polynomial coefficients (the roots are computed numerically); 0 for a
        G given by its roots.  Products add the errors of their factors.

    Examples
    --------
    >>> import control
    >>> G = FactoredMagnitude.from_system(control.tf([1, 0], [1, 2, 100]))
    >>> G.origin, G.poles.size
    (1, 2)
    >>> round(float(G.magnitude([10.0])[0]), 12)
    0.5
    """

    gain: float
    origin: int
    zeros: ComplexArray
    poles: ComplexArray
    log_error: float = 0.0

    def __post_init__(self) -> None:
        zeros = np.array(self.zeros, dtype=complex, copy=True).ravel()
        poles = np.array(self.poles, dtype=complex, copy=True).ravel()
        if not (math.isfinite(self.gain) and self.gain > 0):
            raise InvalidWeightError(f"gain of a factored magnitude must be finite and > 0, got {self.gain!r}")
        for name, roots in (("zeros", zeros), ("poles", poles)):
            if not np.all(np.isfinite(roots)):
                raise InvalidWeightError(f"{name} must be finite, got {roots}")
            if np.any(roots == 0):
                raise InvalidWeightError(
                    f"{name} must not contain exact roots at s = 0: count them in 'origin'"
                )
        object.__setattr__(self, "zeros", zeros)
        object.__setattr__(self, "poles", poles)
        object.__setattr__(self, "origin", int(self.origin))
        object.__setattr__(self, "gain", float(self.gain))
        if not (math.isfinite(self.log_error) and self.log_error >= 0):
            raise InvalidWeightError(f"log_error must be finite and >= 0, got {self.log_error!r}")
        object.__setattr__(self, "log_error", float(self.log_error))

    # -- constructors ------------------------------------------------------ #

    @classmethod
    def from_roots(
        cls, gain: float, zeros: ArrayLike = (), poles: ArrayLike = ()
    ) -> "FactoredMagnitude":
        """From a gain and roots; exact roots at s = 0 are counted into ``origin``.

        Parameters
        ----------
        gain : float
            The leading coefficient ratio (its absolute value is used; nonzero).
        zeros, poles : array_like of complex
            Roots of the numerator and the denominator.
        """
        zeros = np.asarray(zeros, dtype=complex).ravel()
        poles = np.asarray(poles, dtype=complex).ravel()
        origin = int(np.count_nonzero(zeros == 0) - np.count_nonzero(poles == 0))
        return cls(abs(float(gain)), origin, zeros[zeros != 0], poles[poles != 0])

    @classmethod
    def from_polynomials(
        cls, numerators: Sequence[ArrayLike], denominators: Sequence[ArrayLike] = ()
    ) -> "FactoredMagnitude":
        """|prod numerators / prod denominators| from ascending coefficient arrays.

        Each polynomial is factored separately (its exact zeros at s = 0 are counted
        from its zero low-order coefficients, the rest by ``numpy.roots``), which
        is more accurate than factoring the product.

        Raises
        ------
        InvalidWeightError
            If a polynomial is zero or has non-finite coefficients.
        """
        gain = 1.0
        origin = 0
        roots: dict[int, list[ComplexArray]] = {1: [], -1: []}
        references: list[tuple[int, FloatArray]] = []
        for sign, group in ((1, numerators), (-1, denominators)):
            for values in group:
                coefficients = polynomial.trim(np.asarray(values, dtype=float))
                if not np.all(np.isfinite(coefficients)) or not np.any(coefficients):
                    raise InvalidWeightError(
                        f"polynomial coefficients must be finite and not all zero, got {coefficients}"
                    )
                multiplicity = polynomial.origin_multiplicity(coefficients)
                reduced = coefficients[multiplicity:]
                origin += sign * multiplicity
                gain *= abs(float(reduced[-1])) ** sign
                roots[sign].append(np.roots(reduced[::-1]).astype(complex))
                references.append((sign, coefficients.copy()))
        zeros = np.concatenate(roots[1]) if roots[1] else np.zeros(0, complex)
        poles = np.concatenate(roots[-1]) if roots[-1] else np.zeros(0, complex)
        factored = cls(gain, origin, zeros, poles)
        return cls(gain, origin, zeros, poles, _factorisation_error(factored, references))

    @classmethod
    def from_system(cls, system: object) -> "FactoredMagnitude":
        """|G(jw)| of a SISO continuous python-control TransferFunction or StateSpace.

        Raises
        ------
        InvalidWeightError
            If ``system`` is not a SISO continuous-time TransferFunction/StateSpace.
        """
        if not isinstance(system, (control.TransferFunction, control.StateSpace)):
            raise InvalidWeightError(
                f"expected a python-control TransferFunction or StateSpace, got {type(system).__name__}"
            )
        if system.ninputs != 1 or system.noutputs != 1:
            raise InvalidWeightError(
                f"expected a SISO system, got {system.noutputs} outputs x {system.ninputs} inputs"
            )
        if not system.isctime():
            raise InvalidWeightError(f"expected a continuous-time system (dt = 0), got dt = {system.dt}")
        transfer = control.tf(system)
        return cls.from_polynomials(
            [polynomial.from_descending(transfer.num[0][0])],
            [polynomial.from_descending(transfer.den[0][0])],
        )

    # -- algebra ----------------------------------------------------------- #

    def __mul__(self, other: "FactoredMagnitude") -> "FactoredMagnitude":
        if not isinstance(other, FactoredMagnitude):
            return NotImplemented
        return FactoredMagnitude(
            self.gain * other.gain,
            self.origin + other.origin,
            np.concatenate([self.zeros, other.zeros]),
            np.concatenate([self.poles, other.poles]),
            self.log_error + other.log_error,
        )

    def inverse(self) -> "FactoredMagnitude":
        """|1 / G|."""
        return FactoredMagnitude(1.0 / self.gain, -self.origin, self.poles, self.zeros, self.log_error)

    def scaled(self, factor: float) -> "FactoredMagnitude":
        """|factor * G| (factor nonzero)."""
        return FactoredMagnitude(
            self.gain * abs(float(factor)), self.origin, self.zeros, self.poles, self.log_error
        )

    # -- evaluation -------------------------------------------------------- #

    @property
    def roots(self) -> tuple[ComplexArray, FloatArray]:
        """All nonzero roots and their signs (+1 zeros, -1 poles)."""
        points = np.concatenate([self.zeros, self.poles])
        signs = np.concatenate([np.ones(self.zeros.size), -np.ones(self.poles.size)])
        return points, signs

    @property
    def corner_frequencies(self) -> FloatArray:
        """Sorted magnitudes of the nonzero roots (rad/s)."""
        points, _ = self.roots
        return np.unique(np.abs(points))

    @property
    def low_frequency_power(self) -> int:
        """nu such that |G(jw)| ~ c w^nu as w -> 0."""
        return self.origin

    @property
    def high_frequency_power(self) -> int:
        """rho such that |G(jw)| ~ gain w^rho as w -> infinity."""
        return self.origin + self.zeros.size - self.poles.size

    @property
    def low_frequency_coefficient(self) -> float:
        """c in |G(jw)| ~ c w^nu as w -> 0."""
        return float(self.gain * np.prod(np.abs(self.zeros)) / np.prod(np.abs(self.poles)))

    def log_magnitude(self, omega: ArrayLike) -> FloatArray:
        """log|G(jw)| from the factored form (w = 0 gives +-inf when origin != 0)."""
        w = np.asarray(omega, dtype=float)
        return _low_chart(self).log_value(w)

    def magnitude(self, omega: ArrayLike) -> FloatArray:
        """|G(jw)| from the factored form."""
        with np.errstate(over="ignore"):
            return np.exp(self.log_magnitude(omega))



def _check_grid(corners: FloatArray) -> FloatArray:
    """Log grid over the corners widened by CHECK_DECADES (around 1 rad/s without corners)."""
    corners = corners[np.isfinite(corners) & (corners > 0)]
    if corners.size == 0:
        corners = np.array([1.0])
    low = math.log10(corners.min()) - CHECK_DECADES
    high = math.log10(corners.max()) + CHECK_DECADES
    return np.logspace(low, high, int(math.ceil((high - low) * CHECK_POINTS_PER_DECADE)) + 1)


def _factorisation_error(factored: FactoredMagnitude, references: list[tuple[int, FloatArray]]) -> float:
    """max |log|G|_factored - log|G|_coefficients| on a check grid over G's corners."""
    omega = _check_grid(factored.corner_frequencies)
    s = 1j * omega
    reference = np.zeros(omega.shape)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for sign, coefficients in references:
            reference = reference + sign * np.log(np.abs(polynomial.evaluate(coefficients, s)))
    value = factored.log_magnitude(omega)
    usable = np.isfinite(reference) & np.isfinite(value)
    if not np.any(usable):
        return 0.0
    return float(np.max(np.abs(value[usable] - reference[usable])))


# --------------------------------------------------------------------------- #
# Charts: |G| = exp(log_constant) t^origin prod |t - points|^signs on t in [0, t_max]
# --------------------------------------------------------------------------- #


@dataclass(frozen=True, eq=False)
class _Chart:
    """A factored magnitude written in one chart variable t (t = w or t = 1/w)."""

    log_constant: float
    origin: int
    points: ComplexArray
    signs: FloatArray

    def log_value(self, t: FloatArray) -> FloatArray:
        t = np.asarray(t, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            value = np.full(t.shape, self.log_constant)
            if self.origin:
                value = value + self.origin * np.log(t)
            if self.points.size:
                distance = np.abs(t[..., None] - self.points)
                value = value + np.sum(self.signs * np.log(distance), axis=-1)
        return value

    def log_range(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Enclosure [lo, hi] of log|G(t)| over each interval [t1, t2]."""
        lo = np.full(t1.shape, self.log_constant)
        hi = lo.copy()
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.origin:
                end1, end2 = self.origin * np.log(t1), self.origin * np.log(t2)
                lo = lo + np.minimum(end1, end2)
                hi = hi + np.maximum(end1, end2)
            if self.points.size:
                re, im = self.points.real, np.abs(self.points.imag)
                a, b = t1[:, None], t2[:, None]
                gap = np.maximum(np.maximum(re - b, a - re), 0.0)
                log_min = np.log(np.hypot(im, gap))
                log_max = np.log(np.maximum(np.hypot(a - re, im), np.hypot(b - re, im)))
                zero = self.signs > 0
                lo = lo + np.sum(np.where(zero, log_min, -log_max), axis=1)
                hi = hi + np.sum(np.where(zero, log_max, -log_min), axis=1)
        return lo, hi

    def log_derivative_range(self, t1: FloatArray, t2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Enclosure of d/dt log|G(t)| over [t1, t2] (t1 > 0; +-inf where singular)."""
        lo = np.zeros(t1.shape)
        hi = np.zeros(t1.shape)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.origin:
                end1, end2 = self.origin / t1, self.origin / t2
                lo = lo + np.minimum(end1, end2)
                hi = hi + np.maximum(end1, end2)
            if self.points.size:
                re, h = self.points.real, np.abs(self.points.imag)
                u1, u2 = t1[:, None] - re, t2[:, None] - re
                g1, g2 = u1 / (u1**2 + h**2), u2 / (u2**2 + h**2)
                term_lo, term_hi = np.minimum(g1, g2), np.maximum(g1, g2)
                with_h = h > 0
                peak = 0.5 / np.where(with_h, h, 1.0)
                term_hi = np.where(with_h & (u1 <= h) & (h <= u2), peak, term_hi)
                term_lo = np.where(with_h & (u1 <= -h) & (-h <= u2), -peak, term_lo)
                singular = ~with_h & (u1 <= 0) & (u2 >= 0)
                term_lo = np.where(singular, -np.inf, term_lo)
                term_hi = np.where(singular, np.inf, term_hi)
                zero = self.signs > 0
                lo = lo + np.sum(np.where(zero, term_lo, -term_hi), axis=1)
                hi = hi + np.sum(np.where(zero, term_hi, -term_lo), axis=1)
        return lo, hi


def _low_chart(magnitude: FactoredMagnitude) -> _Chart:
    """t = w: |jw - r| = |w - c| with c = -j r."""
    points, signs = magnitude.roots
    return _Chart(math.log(magnitude.gain), magnitude.origin, -1j * points, signs)


def _high_chart(magnitude: FactoredMagnitude) -> _Chart:
    """t = 1/w: |w - c| = |c| |t - 1/c| / t."""
    points, signs = magnitude.roots
    c = -1j * points
    log_constant = math.log(magnitude.gain) + float(np.sum(signs * np.log(np.abs(c))))
    return _Chart(log_constant, -magnitude.high_frequency_power, 1.0 / c, signs)


# --------------------------------------------------------------------------- #
# Inequalities and certificates
# --------------------------------------------------------------------------- #


@dataclass(frozen=True, eq=False)
class MagnitudeInequality:
    """margin(w) = (1 - sum_i |B_i(jw)|) / |A(jw)| - 1 >= mu for all w, normal form (*).

    Attributes
    ----------
    main : FactoredMagnitude
        A.
    offsets : tuple of FactoredMagnitude
        B_1, ..., B_m (may be empty).
    description : str
        What the inequality states, for messages (e.g. ``"(23): E |W_TD| >= 1 + mu"``).

    Examples
    --------
    >>> import control
    >>> G = FactoredMagnitude.from_system(control.tf([1], [1, 1]))
    >>> inequality = MagnitudeInequality(G.scaled(0.5))   # margin(w) = 1 / (0.5 |G|) - 1
    >>> float(inequality.margin([0.0])[0])
    1.0
    """

    main: FactoredMagnitude
    offsets: tuple = field(default=())
    description: str = ""

    def __post_init__(self) -> None:
        terms = (self.main,) + tuple(self.offsets)
        for term in terms:
            if not isinstance(term, FactoredMagnitude):
                raise InvalidWeightError(
                    f"inequality terms must be FactoredMagnitude objects, got {type(term).__name__}"
                )
        object.__setattr__(self, "offsets", tuple(self.offsets))

    @property
    def terms(self) -> tuple[FactoredMagnitude, ...]:
        """(A, B_1, ..., B_m)."""
        return (self.main,) + self.offsets

    def corner_frequencies(self) -> FloatArray:
        """Sorted positive corner frequencies of all terms."""
        values = np.concatenate([term.corner_frequencies for term in self.terms])
        values = values[np.isfinite(values) & (values > 0)]
        return np.unique(values)

    def split_frequency(self) -> float:
        """Where the chart t = w hands over to t = 1/w (geometric mean of the extreme corners)."""
        corners = self.corner_frequencies()
        if corners.size == 0:
            return 1.0
        return float(math.sqrt(corners[0] * corners[-1]))

    def margin(self, omega: ArrayLike) -> FloatArray:
        """margin(w) evaluated from the factored forms (w = inf allowed: the limit).

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s, >= 0.
        """
        w = np.asarray(omega, dtype=float)
        finite = np.isfinite(w)
        result = np.empty(w.shape)
        if np.any(finite):
            result[finite] = _margin_values(
                [_low_chart(t) for t in self.terms], w[finite]
            )
        if np.any(~finite):
            result[~finite] = _margin_values(
                [_high_chart(t) for t in self.terms], np.zeros(int(np.sum(~finite)))
            )
        return result


def upper_bound_inequality(
    lower: FactoredMagnitude, upper: FactoredMagnitude, description: str = ""
) -> MagnitudeInequality:
    """The inequality (1 + mu) |lower(jw)| <= |upper(jw)|, i.e. A = lower / upper.

    margin(w) = |upper| / |lower| - 1.
    """
    return MagnitudeInequality(lower * upper.inverse(), (), description or "|lower| (1 + mu) <= |upper|")


def norm_inequality(system: FactoredMagnitude, description: str = "") -> MagnitudeInequality:
    """||G||_inf (1 + mu) <= 1: margin(w) = 1 / |G(jw)| - 1."""
    return MagnitudeInequality(system, (), description or "|G| (1 + mu) <= 1")


def _margin_values(charts: list[_Chart], t: FloatArray) -> FloatArray:
    """margin at chart points t (exact evaluation, numpy conventions for 0 and inf)."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        a = np.exp(charts[0].log_value(t))
        offsets = np.zeros(t.shape)
        for chart in charts[1:]:
            offsets = offsets + np.exp(chart.log_value(t))
        value = (1.0 - offsets) / a - 1.0
    return value


class CertificateStatus(str, Enum):
    """Outcome of :func:`certify`."""

    #: margin(w) > mu proven on every interval of a partition of [0, inf].
    PROVEN = "proven"
    #: A frequency with margin(w) <= mu was found: the inequality is false.
    VIOLATED = "violated"
    #: Neither: a depth, interval or time limit stopped the bisection first.
    UNDECIDED = "undecided"


@dataclass(frozen=True, repr=False)
class MagnitudeCertificate:
    """The result of :func:`certify`: a proof (or refutation) of (*) on [0, inf].

    Attributes
    ----------
    proven : bool
        True iff margin(w) > ``required_margin`` holds for every w >= 0 (limits included).
    status : CertificateStatus
        PROVEN, VIOLATED (a counterexample was found) or UNDECIDED (limits reached).
    required_margin : float
        mu of (*).
    worst_margin : float
        Smallest margin(w) found at an evaluated frequency (an attained value, so an
        upper bound on the true infimum; refined by a local search).
    worst_frequency : float
        Where it was found (rad/s; ``inf`` is the limit w -> infinity).
    margin_lower_bound : float
        Certified: margin(w) >= this for every w (the minimum of the interval bounds).
    intervals : int
        Number of intervals of the final partition of [0, inf].
    evaluations : int
        Number of interval enclosures computed.
    unproven_intervals : tuple of (float, float)
        Frequency intervals (rad/s, merged) on which the bound was not proven.
    depth : int
        Deepest bisection level reached.
    slack : float
        Relative inflation of every enclosure (rounding plus measured factorisation error).
    elapsed : float
        Seconds spent.
    description : str
        The inequality's description.
    message : str
        Why it is not proven, or empty.
    """

    proven: bool
    status: CertificateStatus
    required_margin: float
    worst_margin: float
    worst_frequency: float
    margin_lower_bound: float
    intervals: int
    evaluations: int
    unproven_intervals: tuple
    depth: int
    slack: float
    elapsed: float
    description: str = ""
    message: str = ""

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("inequality", self.description or "-"),
            ("status", self.status.value),
            ("required margin", f"{self.required_margin:.6g}"),
            ("worst margin found", f"{self.worst_margin:.6g} at {_format_frequency(self.worst_frequency)}"),
            ("certified lower bound", f"{self.margin_lower_bound:.6g}"),
            ("intervals / enclosures", f"{self.intervals} / {self.evaluations}"),
            ("unproven intervals", str(len(self.unproven_intervals))),
            ("depth, slack, time", f"{self.depth}, {self.slack:.2g}, {self.elapsed:.3g} s"),
        ]
        if self.message:
            rows.append(("message", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"MagnitudeCertificate(status={self.status.value!r}, worst_margin="
                f"{self.worst_margin:.6g} at {_format_frequency(self.worst_frequency)}, "
                f"intervals={self.intervals})")

    def __str__(self) -> str:
        return self.summary()


def _format_frequency(value: float) -> str:
    return "w -> infinity" if math.isinf(value) else f"{value:.6g} rad/s"


def _interval_product(
    x_lo: FloatArray, x_hi: FloatArray, y_lo: FloatArray, y_hi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """[x] * [y] elementwise (NaN where an infinity meets a zero)."""
    products = np.stack([x_lo * y_lo, x_lo * y_hi, x_hi * y_lo, x_hi * y_hi])
    return np.min(products, axis=0), np.max(products, axis=0)


@dataclass(frozen=True)
class _Bounds:
    lower: FloatArray      # certified lower bound of margin on each interval
    sample: FloatArray     # margin at the sample point
    centre: FloatArray     # the sample point (chart variable)


def _bound_intervals(charts: list[_Chart], t1: FloatArray, t2: FloatArray, slack: float) -> _Bounds:
    """Lower bounds of margin over [t1, t2] (natural and mean-value forms) and centre samples."""
    main, offsets = charts[0], charts[1:]
    up, down = 1.0 + slack, 1.0 - slack
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        la_lo, la_hi = main.log_range(t1, t2)
        a_lo, a_hi = np.exp(la_lo) * down, np.exp(la_hi) * up
        b_ranges = [chart.log_range(t1, t2) for chart in offsets]
        b_lo = [np.exp(lo) * down for lo, _ in b_ranges]
        b_hi = [np.exp(hi) * up for _, hi in b_ranges]
        sum_lo = np.sum(b_lo, axis=0) if offsets else np.zeros(t1.shape)
        sum_hi = np.sum(b_hi, axis=0) if offsets else np.zeros(t1.shape)
        numerator_lo = 1.0 - sum_hi
        natural = np.where(numerator_lo >= 0, numerator_lo / a_hi, numerator_lo / a_lo) - 1.0
        natural = np.where(np.isnan(natural), -np.inf, natural)

        centre = 0.5 * (t1 + t2)
        a_c = np.exp(main.log_value(centre))
        b_c = [np.exp(chart.log_value(centre)) for chart in offsets]
        sum_c = np.sum(b_c, axis=0) if offsets else np.zeros(t1.shape)
        sample = (1.0 - sum_c) / a_c - 1.0
        numerator_c = 1.0 - sum_c * up
        sample_lo = np.where(numerator_c >= 0, numerator_c / (a_c * up), numerator_c / (a_c * down)) - 1.0

        lower = natural
        usable = (t1 > 0) & (a_lo > 0) & np.isfinite(a_hi)
        if np.any(usable):
            index = np.flatnonzero(usable)
            s1, s2 = t1[index], t2[index]
            da_lo, da_hi = main.log_derivative_range(s1, s2)
            x_lo, x_hi = _interval_product(1.0 - sum_hi[index], 1.0 - sum_lo[index], da_lo, da_hi)
            for chart, lo_i, hi_i in zip(offsets, b_lo, b_hi):
                db_lo, db_hi = chart.log_derivative_range(s1, s2)
                p_lo, p_hi = _interval_product(lo_i[index], hi_i[index], db_lo, db_hi)
                x_lo, x_hi = x_lo + p_lo, x_hi + p_hi
            d_lo, d_hi = _interval_product(x_lo, x_hi, 1.0 / a_hi[index], 1.0 / a_lo[index])
            slope = np.maximum(np.abs(d_lo), np.abs(d_hi)) * up
            mean_value = sample_lo[index] - slope * 0.5 * (s2 - s1)
            mean_value = np.where(np.isfinite(mean_value), mean_value, -np.inf)
            lower = lower.copy()
            lower[index] = np.maximum(lower[index], mean_value)
    return _Bounds(lower, sample, centre)


def _initial_partition(charts: list[_Chart], t_max: float) -> FloatArray:
    """Breakpoints 0 < t_0 < ... < t_max: log-spaced over the corners, plus resonances."""
    corners = np.concatenate([np.abs(chart.points) for chart in charts])
    peaks = np.concatenate([chart.points.real for chart in charts])
    corners = corners[(corners > 0) & (corners < t_max)]
    low = (corners.min() if corners.size else t_max) / 10.0**OUTER_DECADES
    decades = math.log10(t_max / low)
    count = max(2, int(math.ceil(decades * INITIAL_INTERVALS_PER_DECADE)) + 1)
    points = np.logspace(math.log10(low), math.log10(t_max), count)
    points[-1] = t_max
    peaks = peaks[(peaks > low) & (peaks < t_max)]
    return np.unique(np.concatenate([[0.0], points, peaks]))


def _slack(inequality: MagnitudeInequality, rounding_slack: float) -> float:
    """Relative inflation: rounding plus the factorisation errors of all terms."""
    error = sum(term.log_error for term in inequality.terms)
    # a log-error e is a relative error of exp(e) - 1
    return rounding_slack + FACTORISATION_SAFETY * math.expm1(error)


def _check_limits(margin: float, max_depth: int, max_intervals: int, rounding_slack: float) -> None:
    if not (math.isfinite(margin) and margin > -1.0):
        raise ValueError(f"margin must be finite and > -1, got {margin!r}")
    for name, value, minimum in (("max_depth", max_depth, 0), ("max_intervals", max_intervals, 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if not (math.isfinite(rounding_slack) and 0 <= rounding_slack < 1e-3):
        raise ValueError(f"rounding_slack must be in [0, 1e-3), got {rounding_slack!r}")


def certify(
    inequality: MagnitudeInequality,
    margin: float = 0.0,
    *,
    max_depth: int = DEFAULT_MAX_DEPTH,
    max_intervals: int = DEFAULT_MAX_INTERVALS,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    rounding_slack: float = ROUNDING_SLACK,
) -> MagnitudeCertificate:
    """Prove or refute margin(w) > ``margin`` for every w in [0, inf] (normal form (*)).

    Parameters
    ----------
    inequality : MagnitudeInequality
        The terms A, B_i of margin(w) = (1 - sum |B_i|) / |A| - 1.
    margin : float, optional
        mu, the required margin (0: the plain strict inequality).
    max_depth : int, optional
        Maximum number of bisections of an initial interval.
    max_intervals : int, optional
        Maximum number of interval enclosures.
    time_limit : float or None, optional
        Seconds (checked between bisection levels).
    rounding_slack : float, optional
        Relative inflation of the enclosures for floating-point rounding.

    Returns
    -------
    MagnitudeCertificate
        ``proven`` is True only if every interval of a partition of [0, inf] has a
        certified lower bound above ``margin``.

    Raises
    ------
    ValueError
        For an invalid margin, limit or slack.

    Notes
    -----
    See the module docstring: natural and mean-value enclosures of (*) on intervals
    of the charts t = w on [0, w_s] and t = 1/w on [0, 1/w_s], adaptive bisection of
    the intervals that are neither proven (lower bound > mu) nor refuted (the margin
    at the interval's centre is <= mu).  The worst sampled margin is polished by a
    bounded scalar search around the smallest samples.

    Examples
    --------
    >>> import control
    >>> G = FactoredMagnitude.from_system(control.tf([100], [1, 2, 100]))   # peak 5.03
    >>> certify(norm_inequality(G.scaled(0.19))).proven    # 0.19 * 5.03 < 1
    True
    >>> certify(norm_inequality(G.scaled(0.2))).status.value
    'violated'
    """
    _check_limits(margin, max_depth, max_intervals, rounding_slack)
    time_limit = check_time_limit(time_limit)
    start = time.perf_counter()
    slack = _slack(inequality, rounding_slack)
    split = inequality.split_frequency()
    charts = ([_low_chart(t) for t in inequality.terms], [_high_chart(t) for t in inequality.terms])
    t_max = (split, 1.0 / split)

    # pending leaves: chart id, t1, t2, depth
    ids, lows, highs = [], [], []
    for chart_id in (0, 1):
        breakpoints = _initial_partition(charts[chart_id], t_max[chart_id])
        ids.append(np.full(breakpoints.size - 1, chart_id))
        lows.append(breakpoints[:-1])
        highs.append(breakpoints[1:])
    chart_of = np.concatenate(ids)
    t1 = np.concatenate(lows)
    t2 = np.concatenate(highs)
    depth = np.zeros(t1.size, dtype=int)

    final: list[tuple[NDArray, FloatArray, FloatArray, FloatArray, NDArray]] = []  # id, t1, t2, lower, proven
    samples: list[tuple[NDArray, FloatArray, FloatArray, FloatArray, FloatArray]] = []  # id, t, value, t1, t2
    evaluations = 0
    deepest = 0
    level = 0
    violation_level: int | None = None
    stop_message = ""
    while t1.size:
        lower = np.empty(t1.size)
        sample = np.empty(t1.size)
        centre = np.empty(t1.size)
        for chart_id in (0, 1):
            index = np.flatnonzero(chart_of == chart_id)
            if index.size:
                bounds = _bound_intervals(charts[chart_id], t1[index], t2[index], slack)
                lower[index], sample[index], centre[index] = bounds.lower, bounds.sample, bounds.centre
        evaluations += t1.size
        deepest = max(deepest, int(depth.max()))
        samples.append((chart_of, centre, sample, t1, t2))
        proven = lower > margin
        violated = sample <= margin
        if violation_level is None and np.any(violated):
            violation_level = level
        settled = proven | violated
        final.append((chart_of[settled], t1[settled], t2[settled], lower[settled], proven[settled]))
        open_ = ~settled
        if not np.any(open_):
            break
        can_split = open_ & (depth < max_depth)
        reason = ""
        if not np.all(can_split[open_]):
            reason = f"depth limit {max_depth} reached"
        if evaluations + 2 * int(np.sum(can_split)) > max_intervals:
            can_split[:] = False
            reason = f"interval limit {max_intervals} reached"
        elif time_limit is not None and time.perf_counter() - start > time_limit:
            can_split[:] = False
            reason = f"time limit {time_limit} s reached"
        elif violation_level is not None and level >= violation_level + LEVELS_AFTER_VIOLATION:
            can_split[:] = False
            reason = f"stopped {LEVELS_AFTER_VIOLATION} levels after the first counterexample"
        stuck = open_ & ~can_split
        if np.any(stuck):
            stop_message = reason
            final.append((chart_of[stuck], t1[stuck], t2[stuck], lower[stuck], np.zeros(int(stuck.sum()), bool)))
        if not np.any(can_split):
            break
        a, b = t1[can_split], t2[can_split]
        middle = np.where(
            a == 0, b / ZERO_SPLIT_RATIO,
            np.where(b > GEOMETRIC_SPLIT_RATIO * a, np.sqrt(a * np.maximum(b, 0)), 0.5 * (a + b)),
        )
        chart_of = np.repeat(chart_of[can_split], 2)
        t1 = np.column_stack([a, middle]).ravel()
        t2 = np.column_stack([middle, b]).ravel()
        depth = np.repeat(depth[can_split] + 1, 2)
        level += 1

    final_id = np.concatenate([f[0] for f in final])
    final_t1 = np.concatenate([f[1] for f in final])
    final_t2 = np.concatenate([f[2] for f in final])
    final_lower = np.concatenate([f[3] for f in final])
    final_proven = np.concatenate([f[4] for f in final])

    worst_margin, worst_frequency = _worst_sample(charts, t_max, samples)
    all_proven = bool(np.all(final_proven))
    if all_proven:
        status, message = CertificateStatus.PROVEN, ""
    elif worst_margin <= margin:
        status = CertificateStatus.VIOLATED
        message = (f"margin {worst_margin:.6g} <= required {margin:.6g} at "
                   f"{_format_frequency(worst_frequency)}")
    else:
        status = CertificateStatus.UNDECIDED
        message = (f"{stop_message or 'limits reached'}: {int(np.sum(~final_proven))} intervals "
                   f"not proven (worst margin found {worst_margin:.6g} at "
                   f"{_format_frequency(worst_frequency)}, required > {margin:.6g})")
    unproven = _frequency_intervals(final_id[~final_proven], final_t1[~final_proven], final_t2[~final_proven])
    return MagnitudeCertificate(
        proven=all_proven,
        status=status,
        required_margin=float(margin),
        worst_margin=float(worst_margin),
        worst_frequency=float(worst_frequency),
        margin_lower_bound=float(np.min(final_lower)),
        intervals=int(final_t1.size),
        evaluations=int(evaluations),
        unproven_intervals=unproven,
        depth=deepest,
        slack=float(slack),
        elapsed=time.perf_counter() - start,
        description=inequality.description,
        message=message,
    )


def _to_frequency(chart_id: int, t: float) -> float:
    if chart_id == 0:
        return float(t)
    return math.inf if t == 0 else 1.0 / float(t)


def _worst_sample(
    charts: tuple[list[_Chart], list[_Chart]],
    t_max: tuple[float, float],
    samples: list,
) -> tuple[float, float]:
    """Smallest margin over the samples, the limits w = 0, inf, and a local polish."""
    ids = np.concatenate([s[0] for s in samples])
    points = np.concatenate([s[1] for s in samples])
    values = np.concatenate([s[2] for s in samples])
    lefts = np.concatenate([s[3] for s in samples])
    rights = np.concatenate([s[4] for s in samples])
    values = np.where(np.isnan(values), np.inf, values)
    best_value, best_frequency = math.inf, math.nan
    for chart_id in (0, 1):
        limit = float(_margin_values(charts[chart_id], np.zeros(1))[0])
        if not math.isnan(limit) and limit < best_value:
            best_value, best_frequency = limit, _to_frequency(chart_id, 0.0)
    order = np.argsort(values)
    seen: list[tuple[int, float]] = []
    for index in order[: 4 * POLISHED_CANDIDATES]:
        chart_id, left, right = int(ids[index]), float(lefts[index]), float(rights[index])
        if values[index] < best_value:
            best_value, best_frequency = float(values[index]), _to_frequency(chart_id, points[index])
        if any(c == chart_id and abs(p - points[index]) <= (right - left) for c, p in seen):
            continue
        if len(seen) >= POLISHED_CANDIDATES:
            continue
        seen.append((chart_id, float(points[index])))
        chart = charts[chart_id]

        def objective(t: float, chart: list[_Chart] = chart) -> float:
            value = float(_margin_values(chart, np.array([t]))[0])
            return value if math.isfinite(value) else (-1e300 if value < 0 else 1e300)

        width = right - left
        low, high = max(0.0, left - width), min(t_max[chart_id], right + width)
        for _ in range(POLISH_EXTENSIONS):
            if not high > low:
                break
            result = scipy.optimize.minimize_scalar(
                objective, bounds=(low, high), method="bounded",
                options={"xatol": 1e-14 * max(high, 1e-300), "maxiter": POLISH_EVALUATIONS},
            )
            x = float(result.x)
            value = float(_margin_values(chart, np.array([x]))[0])
            if not math.isnan(value) and value < best_value:
                best_value, best_frequency = value, _to_frequency(chart_id, x)
            span = high - low
            at_low = x - low < POLISH_EDGE * span and low > 0.0
            at_high = high - x < POLISH_EDGE * span and high < t_max[chart_id]
            if not (at_low or at_high):
                break
            # the minimum lies beyond the bracket: move the bracket there, twice as wide
            low, high = max(0.0, x - span), min(t_max[chart_id], x + span)
    return best_value, best_frequency


def _frequency_intervals(ids: NDArray, t1: FloatArray, t2: FloatArray) -> tuple:
    """Chart intervals as merged frequency intervals (rad/s), sorted."""
    pairs = []
    for chart_id, a, b in zip(ids, t1, t2):
        if chart_id == 0:
            pairs.append((float(a), float(b)))
        else:
            pairs.append((1.0 / float(b), math.inf if a == 0 else 1.0 / float(a)))
    pairs.sort()
    merged: list[list[float]] = []
    for a, b in pairs:
        if merged and a <= merged[-1][1] * (1 + 1e-12):
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return tuple((a, b) for a, b in merged)

"""The internal model of (7)-(10): from the synthesised Q to exact coefficients.

The regularised weight (8) replaces the q + 1 integrators of W_C by 1/(s + lambda);
the pseudo controller then has q + 1 poles at -lambda (9), i.e. 1 - Q = (N - M)/N
has q + 1 zeros there (measured: they sit at -lambda to the accuracy a cluster of
q + 1 roots allows).  The approximation (10) replaces them by integrators:

    K~_lambda = K~_lambda,0 / s^(q+1)   <=>   N - M = (s + lambda)^(q+1) R  ->  s^(q+1) R,

so the filter becomes

    Q = M / (M + s^(q+1) R),                                                   (10')

whose sensitivity numerator N - M = s^(q+1) R has exact zero coefficients of
order 0..q: a_i = b_i holds exactly for i <= q (7), and the relative degree is
deg(M + s^(q+1) R) - deg M, exactly.  Here M is built from the zeros and gain of Q
and R from the zeros of 1 - Q other than the q + 1 nearest s = 0 (taken as a
conjugate-closed set: real zeros and complex pairs whole); the polynomials are
formed in the scaled variable s' = s / w0 and assembled with
:func:`qconvex.make_q_filter`.

Without (10) (``internal_model="regularised"``) the filter is M / (M + (N - M)) with
all zeros of 1 - Q kept: it belongs to the regularised problem, and against exact
integrators of W_C its gamma is 0.

Roots are computed as generalised eigenvalues of the descriptor realisation (poles:
(A, E); zeros of 1 - Q: (A + B C, E); zeros of Q: the Rosenbrock pencil), never
from polynomial coefficients.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, equations (7)-(10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..qfilter import FilterCoefficients, make_q_filter
from ..structure import Structure
from .riccati import DescriptorFilter

__all__ = ["FilterRoots", "CandidateError", "filter_roots", "integrator_filter",
           "regularised_filter", "projected_filter", "nearest_conjugate_closed",
           "CANCELLATION_TOLERANCE"]

#: Relative distance below which a zero of Q and a zero of 1 - Q are one common
#: factor of M and N - M (a pole-zero cancellation in Q) and are removed together.
CANCELLATION_TOLERANCE = 1e-8
#: Largest relative imaginary part accepted in the gain of Q and in real
#: polynomials built from conjugate-closed root sets.
REALNESS_TOLERANCE = 1e-6
#: A "finite" zero of the Rosenbrock pencil this many times above the largest pole
#: is a numerically infinite eigenvalue (measured: 3.7e16 against poles below 400).
INFINITE_ZERO_RATIO = 1e8
#: The gain of Q is fixed at s' = GAIN_POINT (s = j w0, the middle of the band).
GAIN_POINT = 1j
#: Largest relative imaginary part accepted in the gain of Q computed from its
#: roots at GAIN_POINT (the real part is used).  Clustered roots (poles of the
#: synthesised Q spread over many decades) leave rounding-sized imaginary parts:
#: measured 1.4e-6..1.1e-5 on random problems whose candidates then verified at
#: 93-99.96 % of the Riccati claim; every candidate is verified by the evaluator.
GAIN_REALNESS_TOLERANCE = 1e-3
#: Points of the fallback search for a consistent gain (see ``_gain``).
GAIN_SAMPLES = 25


class CandidateError(Exception):
    """A synthesised filter cannot be turned into coefficients (reported, not raised)."""


@dataclass(frozen=True)
class FilterRoots:
    """Roots of Q = gain prod(s' - zeros) / prod(s' - poles), in s' = s / w0.

    Attributes
    ----------
    poles : ndarray
        Poles of Q (n of them).
    zeros : ndarray
        Zeros of Q (n - k of them).
    sensitivity_zeros : ndarray
        Zeros of 1 - Q (n of them).
    gain : float
        Leading coefficient of the numerator over that of the denominator, in s'.
    frequency_scale : float
        w0 in rad/s.
    """

    poles: NDArray[np.complex128]
    zeros: NDArray[np.complex128]
    sensitivity_zeros: NDArray[np.complex128]
    gain: float
    frequency_scale: float

    @property
    def order(self) -> int:
        """n."""
        return int(self.poles.size)

    @property
    def relative_degree(self) -> int:
        """n - number of zeros."""
        return int(self.poles.size - self.zeros.size)

    def fastest_pole(self) -> float:
        """Largest pole magnitude in rad/s."""
        return float(np.max(np.abs(self.poles)) * self.frequency_scale)


def _finite(values: NDArray) -> NDArray:
    return values[np.isfinite(values)]


def filter_roots(descriptor: DescriptorFilter, relative_degree: int) -> FilterRoots:
    """Poles, zeros, zeros of 1 - Q and gain of a descriptor Q with relative degree k.

    Parameters
    ----------
    descriptor : DescriptorFilter
        Q in s' (d must be 0: Q is strictly proper).
    relative_degree : int
        The expected relative degree k of Q.  Zeros of the Rosenbrock pencil above
        INFINITE_ZERO_RATIO times the largest pole count as infinite; of the
        others the n - k smallest are kept.

    Raises
    ------
    CandidateError
        If Q is not strictly proper, has fewer than n - k finite zeros (its relative
        degree exceeds k) or its gain is not real.
    """
    e, a, b, c = descriptor.e, descriptor.a, descriptor.b, descriptor.c
    n = a.shape[0]
    if descriptor.d != 0.0:
        raise CandidateError(f"Q has a feedthrough {descriptor.d:.3g}: relative degree 0")
    poles = _finite(scipy.linalg.eigvals(a, e))
    if poles.size != n:
        raise CandidateError(f"Q has {n - poles.size} infinite pole(s): E = U1 is singular")
    sensitivity_zeros = _finite(scipy.linalg.eigvals(a + b @ c, e))
    if sensitivity_zeros.size != n:
        raise CandidateError("1 - Q has infinite zeros: E = U1 is singular")
    pencil = np.block([[a, b], [c, np.zeros((1, 1))]])
    mass = scipy.linalg.block_diag(e, np.zeros((1, 1)))
    zeros = _finite(scipy.linalg.eigvals(pencil, mass))
    zeros = zeros[np.abs(zeros) <= INFINITE_ZERO_RATIO * np.max(np.abs(poles))]
    expected = n - relative_degree
    if zeros.size < expected:
        raise CandidateError(
            f"Q has only {zeros.size} finite zeros, so relative degree {n - zeros.size} > "
            f"k = {relative_degree}"
        )
    zeros = zeros[np.argsort(np.abs(zeros))][:expected]
    zeros = _conjugate_closed(zeros)
    gain = _gain(descriptor, poles, zeros)
    if not abs(gain.imag) <= GAIN_REALNESS_TOLERANCE * abs(gain):
        raise CandidateError(f"the gain of Q is not real (relative imaginary part "
                             f"{abs(gain.imag) / abs(gain):.2e}): inconsistent roots")
    return FilterRoots(poles, zeros, sensitivity_zeros, float(gain.real),
                       descriptor.frequency_scale)


def _gain(descriptor: DescriptorFilter, poles: NDArray, zeros: NDArray) -> complex:
    """gain = Q(s') prod(s' - p) / prod(s' - z), at the most consistent of several points.

    First at s' = GAIN_POINT; if its imaginary part exceeds the tolerance, at points
    s' = j 10^m spread over the poles' band, keeping the one with the smallest relative
    imaginary part.  (Measured on random problems with rel(P~) = 3: the solve at s' = j
    had a condition number of 1.7e15 and the gain an imaginary part of 1.6 %; at
    s' = 1e4 j, 2e-7.)
    """
    e, a, b, c = descriptor.e, descriptor.a, descriptor.b, descriptor.c

    def at(point: complex) -> complex:
        value = (c @ np.linalg.solve(point * e - a, b))[0, 0]
        return complex(value * np.prod(point - poles) / np.prod(point - zeros))

    gain = at(GAIN_POINT)
    if abs(gain.imag) <= GAIN_REALNESS_TOLERANCE * abs(gain):
        return gain
    magnitudes = np.abs(poles[poles != 0])
    low, high = np.log10(magnitudes.min()) - 1.0, np.log10(magnitudes.max()) + 1.0
    for exponent in np.linspace(low, high, GAIN_SAMPLES):
        try:
            other = at(1j * 10.0**exponent)
        except np.linalg.LinAlgError:
            continue
        if np.isfinite(other) and abs(other) > 0 and \
                abs(other.imag) / abs(other) < abs(gain.imag) / abs(gain):
            gain = other
    return gain


def _conjugate_closed(roots: NDArray) -> NDArray:
    """Return ``roots`` after checking that they are closed under conjugation."""
    roots = np.asarray(roots, dtype=complex)
    polynomial = np.poly(roots)
    if np.any(np.abs(polynomial.imag) > REALNESS_TOLERANCE * np.maximum(np.abs(polynomial.real), 1.0)):
        raise CandidateError("a root set of Q is not closed under conjugation")
    return roots


def _conjugate_groups(roots: NDArray) -> list[NDArray]:
    """Split a conjugate-closed root set into real roots and conjugate pairs."""
    roots = np.asarray(roots, dtype=complex)
    scale = np.maximum(np.abs(roots), np.finfo(float).tiny)
    real = np.abs(roots.imag) <= REALNESS_TOLERANCE * scale
    groups = [np.array([complex(root.real)]) for root in roots[real]]
    upper = [root for root in roots[~real] if root.imag > 0]
    lower = [root for root in roots[~real] if root.imag < 0]
    for root in upper:
        if not lower:
            raise CandidateError("a root set of Q is not closed under conjugation")
        distances = np.abs(np.asarray(lower) - np.conj(root))
        match = int(np.argmin(distances))
        if distances[match] > REALNESS_TOLERANCE * max(abs(root), 1.0):
            raise CandidateError("a root set of Q is not closed under conjugation")
        partner = lower.pop(match)
        groups.append(np.array([root, partner]))
    if lower:
        raise CandidateError("a root set of Q is not closed under conjugation")
    return groups


def nearest_conjugate_closed(roots: NDArray, count: int) -> tuple[NDArray, NDArray]:
    """The ``count`` roots nearest s = 0 that form a conjugate-closed set, and the rest.

    The q + 1 zeros of 1 - Q that (10) moves to s = 0 must be closed under
    conjugation, or M + s^(q+1) R is not real.  Taking the q + 1 smallest zeros splits
    a complex pair whenever the pair straddles the cut (measured on closed loops whose
    derived W_C has no integrators, and on clusters of q + 1 roots near -lambda that
    rounding breaks into a ring).  Here real roots and pairs are taken whole: of the
    sets of exactly ``count`` roots built from them, the one whose farthest root is
    nearest s = 0 (ties: the smaller sum of magnitudes).

    Parameters
    ----------
    roots : ndarray
        A conjugate-closed root set.
    count : int
        How many roots to take (q + 1).

    Returns
    -------
    chosen, rest : ndarray

    Raises
    ------
    CandidateError
        If the roots are not closed under conjugation, or no conjugate-closed subset
        of ``count`` roots exists (every root is complex and ``count`` is odd).
    """
    groups = sorted(_conjugate_groups(roots), key=lambda group: float(np.abs(group[0])))
    sizes = [group.size for group in groups]
    # best[i][c]: (farthest, total, chosen indices) over groups[:i] with c roots
    best: list[dict[int, tuple[float, float, tuple[int, ...]]]] = [{0: (0.0, 0.0, ())}]
    for index, group in enumerate(groups):
        magnitude = float(np.abs(group[0]))
        layer = dict(best[-1])
        for taken, (farthest, total, chosen) in best[-1].items():
            grown = taken + sizes[index]
            if grown > count:
                continue
            candidate = (max(farthest, magnitude), total + sizes[index] * magnitude, chosen + (index,))
            if grown not in layer or candidate[:2] < layer[grown][:2]:
                layer[grown] = candidate
        best.append(layer)
    if count not in best[-1]:
        raise CandidateError(f"no conjugate-closed set of {count} zeros of 1 - Q exists "
                             "(every zero is complex)")
    chosen = set(best[-1][count][2])
    picked = [groups[i] for i in range(len(groups)) if i in chosen]
    rest = [groups[i] for i in range(len(groups)) if i not in chosen]
    empty = np.zeros(0, dtype=complex)
    return (np.concatenate(picked) if picked else empty, np.concatenate(rest) if rest else empty)


def _real_polynomial(roots: NDArray) -> NDArray[np.float64]:
    """Monic real polynomial (descending) of a conjugate-closed root set."""
    return np.real(np.poly(_conjugate_closed(roots))) if roots.size else np.ones(1)


def _cancel_common(first: NDArray, second: NDArray) -> tuple[NDArray, NDArray, int]:
    """Remove pairs of (numerically) equal roots from two root sets."""
    first, second = list(first), list(second)
    removed = 0
    index = 0
    while index < len(first):
        root = first[index]
        if second:
            distances = np.abs(np.asarray(second) - root)
            match = int(np.argmin(distances))
            if distances[match] <= CANCELLATION_TOLERANCE * max(abs(root), 1.0):
                first.pop(index)
                second.pop(match)
                removed += 1
                continue
        index += 1
    return np.asarray(first, dtype=complex), np.asarray(second, dtype=complex), removed


def _ascending(descending: NDArray, frequency_scale: float) -> NDArray[np.float64]:
    """Ascending coefficients in s of a polynomial given descending in s' = s / w0."""
    ascending = np.asarray(descending, dtype=float)[::-1]
    return ascending / frequency_scale ** np.arange(ascending.size)


def integrator_filter(roots: FilterRoots, internal_model_order: int) -> tuple[FilterCoefficients, NDArray]:
    """The filter (10'): the q + 1 zeros of 1 - Q nearest s = 0 moved to s = 0.

    The moved zeros are a conjugate-closed set (:func:`nearest_conjugate_closed`).

    Parameters
    ----------
    roots : FilterRoots
        The synthesised (regularised) Q.
    internal_model_order : int
        q.

    Returns
    -------
    filter : FilterCoefficients
        Q = M / (M + s^(q+1) R), assembled by :func:`make_q_filter` (a_i = b_i
        bit for bit for i <= q), normalised to a_0 = 1.
    moved : ndarray
        The moved zeros of 1 - Q in rad/s (they approximate -lambda).

    Raises
    ------
    CandidateError
        If the moved zeros are not closed under conjugation or the assembled
        filter is degenerate.
    """
    q = internal_model_order
    moved, kept = nearest_conjugate_closed(roots.sensitivity_zeros, q + 1)
    zeros, kept, _ = _cancel_common(roots.zeros, kept)
    numerator = roots.gain * _real_polynomial(zeros)
    remainder = _real_polynomial(kept)
    shifted = np.concatenate([remainder, np.zeros(q + 1)])
    denominator = np.polyadd(shifted, numerator)
    w0 = roots.frequency_scale
    den = _ascending(denominator, w0)
    num = _ascending(numerator, w0)
    if not (np.all(np.isfinite(den)) and np.all(np.isfinite(num))) or den[0] == 0.0:
        raise CandidateError("the assembled filter has non-finite or zero coefficients")
    scale = den[0]
    den, num = den / scale, num / scale
    n = den.size - 1
    k = n - (num.size - 1)
    try:
        structure = Structure(n, k, q)
        return make_q_filter(den, num[q + 1:], structure), moved * w0
    except ValueError as error:
        raise CandidateError(f"the assembled filter does not fit Omega(n, k, q): {error}") from error


def projected_filter(roots: FilterRoots, internal_model_order: int) -> FilterCoefficients:
    """The synthesised Q with a_i copied into b_i for i <= q: a second form of (10).

    N = prod(s - p) from the synthesised (stable) poles, M = gain prod(s - z), and
    b_0..b_q := a_0..a_q (:func:`qconvex.make_q_filter`).  Only the numerator changes,
    by the low-order part of N - M, so the filter keeps the synthesised poles and is
    stable whatever the zeros of 1 - Q do; where the q + 1 zeros of 1 - Q nearest
    s = 0 sit near -lambda the change is of the order of lambda, as in (10').  It is
    the fallback of the candidate loop when (10') does not verify: measured on random
    problems (k = 3, low-pass W_C without integrators, the added integral factor's
    zero and not -lambda nearest s = 0), (10') put a pole at +9e-6 rad/s, while this
    filter verified at 0.3 and 0.8 of the Riccati claim.

    Raises
    ------
    CandidateError
        If the assembled filter does not fit Omega(n, k, q).
    """
    q = internal_model_order
    w0 = roots.frequency_scale
    den = _ascending(_real_polynomial(roots.poles), w0)
    num = _ascending(roots.gain * _real_polynomial(roots.zeros), w0)
    if not (np.all(np.isfinite(den)) and np.all(np.isfinite(num))) or den[0] == 0.0:
        raise CandidateError("the projected filter has non-finite or zero coefficients")
    den, num = den / den[0], num / den[0]
    n = den.size - 1
    try:
        return make_q_filter(den, num[q + 1:], Structure(n, n - (num.size - 1), q))
    except ValueError as error:
        raise CandidateError(f"the projected filter does not fit Omega(n, k, q): {error}") from error


def regularised_filter(roots: FilterRoots) -> FilterCoefficients:
    """The regularised filter M / (M + prod(s - z_S)) without (10), a_0 normalised.

    Its 1 - Q keeps the zeros near -lambda, so a_i != b_i in general.
    """
    zeros, kept, _ = _cancel_common(roots.zeros, roots.sensitivity_zeros)
    numerator = roots.gain * _real_polynomial(zeros)
    denominator = np.polyadd(_real_polynomial(kept), numerator)
    w0 = roots.frequency_scale
    den, num = _ascending(denominator, w0), _ascending(numerator, w0)
    if den[0] == 0.0 or not np.all(np.isfinite(den)):
        raise CandidateError("the regularised filter has a zero or non-finite a_0")
    return FilterCoefficients(num / den[0], den / den[0])

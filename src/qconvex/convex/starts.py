"""Given starts of the pole search: pole sets and filters, lower orders embedded.

Notes
-----
A filter Q' = M'/N' of Omega(m, k, q') with m <= n and q' >= q is a member of the
closure of Omega(n, k, q): with n - m cancelling pole-zero pairs,

    Q = M' (s + c)^(n - m) / (N' (s + c)^(n - m)),

the numerator has degree n - k, the denominator degree n, and N - M =
(N' - M') (s + c)^(n - m) keeps its q + 1 zeros at s = 0, so a_i = b_i for i <= q
(the products are formed by the same floating-point operations on equal
coefficients, so the equalities hold bit for bit).  Q is the same transfer function
as Q', so the fixed-pole optimum at the poles of N' and -c (with multiplicity) is at
least the gamma of Q', and a search started there can only gain: a design of order
n started from the best design of order n - 1 is never worse (up to the evaluator's
tolerance: the two realisations are certified separately).

The extra pole c is put ``EXTRA_POLE_FACTOR`` times above the fastest pole of Q',
where it leaves the band of Q' alone and the pole search can move it.  A filter whose
relative degree differs from k or whose internal-model order is below q is not in
the closure; its poles alone are used (the n slowest, or padded with poles above
the fastest), without its numerator.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", structure (2) of Omega(n, k, q).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..domains import CONTINUOUS, Domain
from ..errors import InvalidStructureError
from ..qfilter import FilterCoefficients, as_filter_coefficients
from ..structure import Structure
from .hinf_poles import drop_fastest

__all__ = ["GivenStart", "given_start", "embedded_filter", "EXTRA_POLE_FACTOR"]

#: The cancelling pole-zero pairs (and padded poles) sit this factor above the
#: fastest pole of the given filter.
EXTRA_POLE_FACTOR = 3.0


@dataclass(frozen=True)
class GivenStart:
    """A start given to the pole search.

    Attributes
    ----------
    poles : ndarray of complex
        The n poles of the start (rad/s), stable and conjugate-closed.
    filter : FilterCoefficients or None
        A filter of Omega(n, k, q) with these poles (the given filter, embedded),
        whose verified gamma the start must reach; None for a pole set.
    label : str
        How the start was given ("extra start 1: poles", "extra start 2: filter of
        order 5", ...).
    """

    poles: NDArray[np.complex128]
    filter: FilterCoefficients | None
    label: str


def embedded_filter(coefficients: FilterCoefficients, structure: Structure,
                    domain: Domain = CONTINUOUS) -> FilterCoefficients | None:
    """The filter of the closure of Omega(n, k, q) equal to a lower-order one (notes).

    Parameters
    ----------
    coefficients : FilterCoefficients
        Q' of order m <= n.
    structure : Structure
        Omega(n, k, q).
    domain : Domain, optional
        Where the poles live (default continuous time; for a sampled problem the
        delta plane): c is lowered until -c is a stable pole there.

    Returns
    -------
    FilterCoefficients or None
        Q' with n - m cancelling pole-zero pairs at s = -c; None when Q' is not in
        the closure (order above n, relative degree other than k, or a_i = b_i
        failing for some i <= q).

    Examples
    --------
    >>> from qconvex import Structure, make_q_filter
    >>> q1 = make_q_filter([1.0, 2.0, 1.0], [], Structure(2, 2, 0))   # 1 / (s + 1)^2
    >>> q2 = embedded_filter(q1, Structure(3, 2, 0))
    >>> q2.order, q2.relative_degree, q2.internal_model_order >= 0
    (3, 2, True)
    """
    m = coefficients.order
    if m > structure.order or coefficients.relative_degree != structure.relative_degree \
            or coefficients.internal_model_order < structure.internal_model_order:
        return None
    if m == structure.order:
        return coefficients
    c = _padding_pole(coefficients.poles(), domain)
    factor = np.array([1.0])
    for _ in range(structure.order - m):
        factor = np.convolve(factor, [1.0, 1.0 / c])  # (1 + s / c): a_0 stays
    numerator = np.convolve(coefficients.numerator, factor)
    denominator = np.convolve(coefficients.denominator, factor)
    return FilterCoefficients(numerator, denominator)


def _padding_pole(poles: NDArray[np.complex128], domain: Domain) -> float:
    """c > 0 with -c stable in the domain: EXTRA_POLE_FACTOR times the fastest pole.

    In the delta plane -c is stable for c < 2 / Ts; c is halved until it is (a
    cancelling pair is exact wherever it sits, so only its conditioning moves).
    """
    c = EXTRA_POLE_FACTOR * float(np.max(np.abs(poles))) if poles.size else 1.0
    for _ in range(64):
        if domain.is_stable(np.array([-c])):
            break
        c *= 0.5
    return c


def _adapted_poles(poles: NDArray[np.complex128], order: int,
                   domain: Domain) -> NDArray[np.complex128]:
    """``order`` poles from a set: its slowest, or padded with real poles above it."""
    if poles.size >= order:
        return drop_fastest(poles, order)
    return np.concatenate([poles, -_padding_pole(poles, domain) * np.ones(order - poles.size)])


def _given_coefficients(entry: object) -> FilterCoefficients | None:
    """The filter of an entry in the route's variable, or None for a pole set.

    A sampled design or a :class:`qconvex.sampled.DeltaFilter` gives its delta
    coefficients (the variable of the sampled routes); a design, transfer function
    or FilterCoefficients its coefficients in s.
    """
    entry = getattr(entry, "delta_filter", entry)
    inner = getattr(entry, "coefficients", None)
    if isinstance(inner, FilterCoefficients) and hasattr(entry, "sampling_time"):
        return inner
    q_filter = getattr(entry, "q_filter", entry)
    if isinstance(q_filter, FilterCoefficients) or hasattr(q_filter, "ninputs"):
        return as_filter_coefficients(q_filter)
    return None


def given_start(entry: object, structure: Structure, index: int,
                domain: Domain = CONTINUOUS) -> GivenStart:
    """A :class:`GivenStart` from an ``extra_starts`` entry.

    Parameters
    ----------
    entry : sequence of complex, FilterCoefficients, control.TransferFunction or Design
        A pole set (rad/s; in the delta plane for a sampled problem), or a filter
        (a :class:`qconvex.Design` gives its ``q_filter``, a sampled design or
        ``DeltaFilter`` its delta coefficients): embedded when it lies in the
        closure of Omega(n, k, q), else its poles (adapted to n) alone.
    structure : Structure
        Omega(n, k, q).
    index : int
        Its position (1-based) for the label.
    domain : Domain, optional
        Where the poles must be stable (default continuous time).

    Raises
    ------
    InvalidStructureError
        If the entry is neither a pole set nor a filter, or its poles are not stable.
    """
    coefficients = _given_coefficients(entry)
    if coefficients is not None:
        embedded = embedded_filter(coefficients, structure, domain)
        if embedded is not None and domain.is_stable(embedded.poles()):
            label = f"extra start {index}: filter of order {coefficients.order}"
            return GivenStart(embedded.poles(), embedded, label)
        poles = _adapted_poles(coefficients.poles(), structure.order, domain)
        label = f"extra start {index}: poles of a filter of order {coefficients.order}"
    else:
        try:
            poles = np.asarray(entry, dtype=complex).ravel()
        except (TypeError, ValueError) as error:
            raise InvalidStructureError(
                f"extra_starts entry {index} must be a pole set or a filter, got "
                f"{type(entry).__name__}") from error
        poles = _adapted_poles(poles, structure.order, domain)
        label = f"extra start {index}: poles"
    if poles.size == 0 or not np.all(np.isfinite(poles)) or not domain.is_stable(poles):
        raise InvalidStructureError(
            f"extra_starts entry {index} has poles that are not finite and stable: "
            f"{np.asarray(poles).tolist()}")
    return GivenStart(np.asarray(poles, dtype=complex), None, label)

"""A discrete-time Q-filter in the delta operator, with the exact structure of (2), (7).

Representation
--------------
A sampled Q-filter with sampling time Ts is stored as two ascending coefficient
arrays in the delta operator delta = (z - 1) / Ts,

    Q(z) = M(delta) / N(delta),  N = sum_{i<=n} a_i delta^i,  M = sum_{j<=m} b_j delta^j,

and the structure Omega(n, k, q) of (2) carries over *literally*:

* a_i = b_i for i <= q (the same floats, copied by :func:`qconvex.make_q_filter`) is
  exactly "1 - Q = (N - M) / N has a zero of order q + 1 at delta = 0", i.e. at
  z = 1: the internal model of (7) for sampled disturbances (a step needs q = 0,
  a ramp q = 1);
* deg M = n - k in delta is deg M = n - k in z, so the relative degree in z (the
  number of samples before the impulse response of Q starts) is k;
* Q is stable iff every root of N lies in the disc |1 + Ts delta| < 1.

Why delta and not z: for fast sampling the z-poles of a filter crowd near z = 1 and
its z-coefficients lose the information in cancellation (those of (z - 0.99)^6 span
binomial sizes with alternating signs); delta-coefficients stay close to the
continuous-time coefficients (delta -> s as Ts -> 0), which is also what makes
sampled designs approach continuous ones.

Users get the filter as a python-control ``TransferFunction`` with ``dt = Ts`` (the
z-coefficients, each correctly rounded from the exact image of the delta
coefficients, denominator monic: :func:`~qconvex.sampled.polynomials.delta_to_z`)
*and* its delta coefficients.  The structure is a fact of the delta form (exact); in
z it is checked as a consequence: (N - M)^(j)(1) for j <= q is zero to within the
rounding of the z-coefficients (:meth:`DeltaFilter.z_structure_residuals`, bounded
by 2 u = 2^-52 relative to the size of the terms).

A z-domain filter from elsewhere (for example a Tustin discretisation) is converted
by :func:`as_delta_filter`; its a_i = b_i hold only to rounding, so coefficients that
agree to ``structure_tolerance`` (relative to the size of their terms) are made
equal, and the largest relative change is kept in :attr:`DeltaFilter.snapped_mismatch`.

References
----------
.. [1] R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall, 1990 (the delta operator).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..errors import InvalidStructureError
from ..qfilter import FilterCoefficients, make_q_filter
from ..structure import Structure
from .frequency import check_sampling_time, delta_variable
from .polynomials import delta_to_w, delta_to_z, z_derivative_residuals, z_to_delta

__all__ = [
    "DeltaFilter",
    "make_delta_filter",
    "as_delta_filter",
    "STRUCTURE_TOLERANCE",
    "Z_STRUCTURE_TOLERANCE",
]

#: Relative mismatch (to the size of the terms) below which a_i and b_i of a filter
#: converted from z-coefficients are taken as equal.  Rounding in a z-domain
#: computation of order <= 20 stays below 1e-13; a filter that lacks the internal
#: model has mismatches of order one.
STRUCTURE_TOLERANCE = 1e-9
#: Bound on :meth:`DeltaFilter.z_structure_residuals` for filters converted by
#: :meth:`DeltaFilter.to_transfer_function`: 2 u, u = 2^-53 (see
#: :func:`qconvex.sampled.polynomials.z_derivative_residuals`).
Z_STRUCTURE_TOLERANCE = 2.0**-52


@dataclass(frozen=True)
class DeltaFilter:
    """Q = M(delta) / N(delta) with delta = (z - 1) / Ts.

    Parameters
    ----------
    coefficients : FilterCoefficients
        b_0..b_m and a_0..a_n, ascending powers of delta.
    sampling_time : float
        Ts in seconds.
    snapped_mismatch : float, optional
        For filters converted from z-coefficients: the largest relative change made
        to b_i (i <= q) to make a_i = b_i exact (0 for filters built in delta).

    Raises
    ------
    ValueError
        If Ts is not finite and positive.

    Examples
    --------
    >>> from qconvex import Structure
    >>> f = make_delta_filter([1.0, 2e-3, 1e-6], [], Structure(2, 2, 0), 1e-4)
    >>> f.internal_model_order, f.relative_degree, f.is_stable
    (0, 2, True)
    """

    coefficients: FilterCoefficients
    sampling_time: float
    snapped_mismatch: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "sampling_time", check_sampling_time(self.sampling_time))
        if not isinstance(self.coefficients, FilterCoefficients):
            raise InvalidStructureError(
                f"coefficients must be a FilterCoefficients, got {type(self.coefficients).__name__}"
            )

    # -- the coefficients and their structure -------------------------------------

    @property
    def numerator(self) -> NDArray[np.float64]:
        """b_0..b_m (ascending powers of delta)."""
        return self.coefficients.numerator

    @property
    def denominator(self) -> NDArray[np.float64]:
        """a_0..a_n (ascending powers of delta)."""
        return self.coefficients.denominator

    @property
    def order(self) -> int:
        """n = deg N (also the order of Q(z))."""
        return self.coefficients.order

    @property
    def relative_degree(self) -> int:
        """deg N - deg M: the relative degree of Q(z), in samples."""
        return self.coefficients.relative_degree

    @property
    def internal_model_order(self) -> int:
        """Largest q with a_i = b_i exactly for i <= q (1 - Q has q + 1 zeros at z = 1)."""
        return self.coefficients.internal_model_order

    def structure(self) -> Structure | None:
        """The Omega(n, k, q) the filter belongs to (largest q), or None."""
        return self.coefficients.structure()

    def has_structure(self, structure: Structure) -> bool:
        """True when n and k match and a_i = b_i for i <= q.

        Parameters
        ----------
        structure : Structure
            The Omega(n, k, q) to test against.
        """
        return self.coefficients.has_structure(structure)

    def sensitivity_numerator(self) -> NDArray[np.float64]:
        """N - M in delta; its first q + 1 entries are exact zeros."""
        return self.coefficients.sensitivity_numerator()

    @property
    def frequency_scale(self) -> float:
        """w0 = (|a_0| / |a_n|)^(1/n), the geometric mean of the delta-pole magnitudes."""
        return self.coefficients.frequency_scale

    # -- poles and stability -------------------------------------------------------

    def poles(self) -> NDArray[np.complex128]:
        """Roots of N(delta) (rad/s-like: delta-poles tend to the s-poles as Ts -> 0)."""
        return self.coefficients.poles()

    def z_poles(self) -> NDArray[np.complex128]:
        """Poles of Q(z): 1 + Ts delta_p."""
        return 1.0 + self.sampling_time * self.poles()

    @property
    def spectral_radius(self) -> float:
        """max |z_p| over the poles of Q(z)."""
        return float(np.max(np.abs(self.z_poles())))

    @property
    def is_stable(self) -> bool:
        """All z-poles strictly inside the unit circle."""
        return self.spectral_radius < 1.0

    # -- frequency responses on the unit circle --------------------------------------

    def _scaled(self, values: NDArray, omega: ArrayLike) -> tuple[NDArray, NDArray]:
        w0 = self.frequency_scale
        x = delta_variable(omega, self.sampling_time) / w0
        return polynomial.evaluate(polynomial.scale_variable(values, w0), x), x

    def response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Q(e^(j w Ts)) from the delta coefficients (scaled variable).

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        num, _ = self._scaled(self.numerator, omega)
        den, _ = self._scaled(self.denominator, omega)
        return num / den

    def sensitivity_response(self, omega: ArrayLike, s_power: int = 0) -> NDArray[np.complex128]:
        """delta^s_power (1 - Q) on the unit circle, from (N - M) / N without cancellation.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        s_power : int, optional
            A (usually negative) power of delta applied exactly: the j0 exact zeros of
            N - M at delta = 0 are cancelled against it before evaluation.
        """
        difference = self.sensitivity_numerator()
        j0 = polynomial.origin_multiplicity(difference)
        w0 = self.frequency_scale
        reduced, x = self._scaled(difference[j0:], omega)
        den, _ = self._scaled(self.denominator, omega)
        value = reduced / den
        power = j0 + s_power
        if power:
            delta = x * w0
            with np.errstate(divide="ignore", invalid="ignore"):
                value = value * delta**power
        return value

    # -- conversions -----------------------------------------------------------------

    def z_coefficients(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Ascending z-coefficients (numerator, denominator), denominator monic.

        Each coefficient is the correctly rounded value of the exact image of the
        delta coefficients (:func:`~qconvex.sampled.polynomials.delta_to_z`).
        """
        ts = self.sampling_time
        return (delta_to_z(self.numerator, ts, normaliser=self.denominator),
                delta_to_z(self.denominator, ts, normaliser=self.denominator))

    def to_transfer_function(self) -> control.TransferFunction:
        """Q(z) as a python-control TransferFunction with ``dt = Ts``."""
        num, den = self.z_coefficients()
        return control.tf(polynomial.to_descending(polynomial.trim(num)),
                          polynomial.to_descending(den), self.sampling_time)

    def sensitivity_transfer_function(self) -> control.TransferFunction:
        """1 - Q(z) = (N - M) / N with ``dt = Ts`` (from the exact N - M in delta)."""
        ts = self.sampling_time
        num = delta_to_z(self.sensitivity_numerator(), ts, normaliser=self.denominator)
        den = delta_to_z(self.denominator, ts, normaliser=self.denominator)
        return control.tf(polynomial.to_descending(polynomial.trim(num)),
                          polynomial.to_descending(den), ts)

    def z_structure_residuals(self) -> NDArray[np.float64]:
        """Relative |(N - M)^(j)(1)| of the z-coefficients, j = 0..q.

        Returns
        -------
        ndarray
            Each entry is at most :data:`Z_STRUCTURE_TOLERANCE` (2 u) for the
            coefficients of :meth:`z_coefficients` (see
            :func:`~qconvex.sampled.polynomials.z_derivative_residuals`).
        """
        num, den = self.z_coefficients()
        return z_derivative_residuals(num, den, max(self.internal_model_order, -1) + 1)

    def w_plane(self) -> FilterCoefficients:
        """Q in the w-plane, w = (2 / Ts)(z - 1)/(z + 1): M~(w) / N~(w), both of degree n.

        N~ = (1 - Ts w / 2)^n N(delta) and M~ = (1 - Ts w / 2)^n M(delta) with
        delta = w / (1 - Ts w / 2); their first q + 1 coefficients are equal bit for
        bit (see :func:`~qconvex.sampled.polynomials.delta_to_w`), and M~ carries the
        k zeros of Q at z = infinity as zeros at w = 2 / Ts.  Q~(j nu) = Q(e^(j w Ts))
        for nu = (2 / Ts) tan(w Ts / 2), and Q~ is stable iff Q(z) is.
        """
        n = self.order
        ts = self.sampling_time
        return FilterCoefficients(delta_to_w(self.numerator, n, ts), delta_to_w(self.denominator, n, ts))

    def __repr__(self) -> str:
        return (f"DeltaFilter(n={self.order}, k={self.relative_degree}, "
                f"q={self.internal_model_order}, Ts={self.sampling_time:.6g})")


def make_delta_filter(
    denominator: ArrayLike,
    free_numerator: ArrayLike,
    structure: Structure,
    sampling_time: float,
) -> DeltaFilter:
    """Assemble a sampled Q in Omega(n, k, q) from N(delta) and b_{q+1}..b_m.

    Parameters
    ----------
    denominator : array_like
        a_0..a_n, ascending powers of delta (a_n != 0).
    free_numerator : array_like
        b_{q+1}..b_m (``structure.free_coefficients`` values; b_m != 0).
    structure : Structure
        Omega(n, k, q): k is the relative degree in z (samples).
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    DeltaFilter
        With b_i = a_i (the same floats) for i <= q, by :func:`qconvex.make_q_filter`.

    Raises
    ------
    InvalidStructureError
        If the lengths do not fit the structure or b_m = 0.
    ValueError
        If Ts is not finite and positive.

    Examples
    --------
    >>> from qconvex import Structure
    >>> f = make_delta_filter([1.0, 3e-2, 3e-4, 1e-6], [2e-5], Structure(3, 1, 1), 1e-3)
    >>> f.numerator.tolist(), f.internal_model_order, f.relative_degree
    ([1.0, 0.03, 2e-05], 1, 1)
    """
    return DeltaFilter(make_q_filter(denominator, free_numerator, structure), sampling_time)


def as_delta_filter(
    q_filter: object,
    sampling_time: float,
    structure_tolerance: float = STRUCTURE_TOLERANCE,
) -> DeltaFilter:
    """A sampled Q-filter as a :class:`DeltaFilter` (exact structure).

    Parameters
    ----------
    q_filter : DeltaFilter, FilterCoefficients, control.TransferFunction or control.StateSpace
        A DeltaFilter is returned unchanged (after checking Ts); FilterCoefficients
        are read as delta coefficients (the routes' output for a sampled problem); a
        python-control system must be SISO with ``dt = Ts``.
    sampling_time : float
        The problem's Ts.
    structure_tolerance : float, optional
        b_i is replaced by a_i for i = 0..q, where q is the largest index with
        |a_j - b_j| <= structure_tolerance * (size of the terms of a_j and b_j) for
        all j <= q; the size is sum_l (|c_l^N| + |c_l^M|) C(l, j) Ts^j over the
        z-coefficients c_l.

    Returns
    -------
    DeltaFilter

    Raises
    ------
    InvalidStructureError
        If the object is not a SISO discrete system with this Ts, or is improper
        (non-causal).
    ValueError
        If Ts is invalid.

    Notes
    -----
    The delta coefficients are the exact images of the stored z-coefficients
    (:func:`~qconvex.sampled.polynomials.z_to_delta`), rounded once.

    Examples
    --------
    >>> import control
    >>> q = control.tf([0.5], [1.0, -0.5], 0.1)      # Q(1) = 1
    >>> f = as_delta_filter(q, 0.1)
    >>> f.internal_model_order, f.relative_degree
    (0, 1)
    """
    ts = check_sampling_time(sampling_time)
    if isinstance(q_filter, FilterCoefficients):
        # coefficients in the problem's variable, as the design routes return them
        return DeltaFilter(q_filter, ts)
    if isinstance(q_filter, DeltaFilter):
        if q_filter.sampling_time != ts:
            raise InvalidStructureError(
                f"the filter has sampling time {q_filter.sampling_time!r} s but the problem "
                f"has {ts!r} s; design or convert it at the problem's sampling time"
            )
        return q_filter
    if not isinstance(q_filter, (control.TransferFunction, control.StateSpace)):
        raise InvalidStructureError(
            "q_filter must be a DeltaFilter or a python-control TransferFunction/StateSpace "
            f"with dt = Ts, got {type(q_filter).__name__}"
        )
    if q_filter.ninputs != 1 or q_filter.noutputs != 1:
        raise InvalidStructureError(
            f"q_filter must be SISO, got {q_filter.noutputs} outputs x {q_filter.ninputs} inputs"
        )
    if not q_filter.isdtime(strict=True) or q_filter.dt is True or float(q_filter.dt) != ts:
        raise InvalidStructureError(
            f"q_filter must be discrete time with dt = Ts = {ts!r} s, got dt = {q_filter.dt!r}; "
            "discretise it at the problem's sampling time (e.g. qconvex.export.discretize)"
        )
    transfer = control.tf(q_filter)
    num_z = polynomial.from_descending(transfer.num[0][0])
    den_z = polynomial.from_descending(transfer.den[0][0])
    if num_z.size > den_z.size:
        raise InvalidStructureError(
            f"Q(z) is improper (numerator degree {num_z.size - 1} > denominator degree "
            f"{den_z.size - 1}): it is not causal"
        )
    numerator = z_to_delta(num_z, ts)
    denominator = z_to_delta(den_z, ts)
    numerator, mismatch = _snap_structure(numerator, denominator, num_z, den_z, ts, structure_tolerance)
    return DeltaFilter(FilterCoefficients(numerator, denominator), ts, snapped_mismatch=mismatch)


def _snap_structure(
    numerator: NDArray, denominator: NDArray, num_z: NDArray, den_z: NDArray,
    ts: float, tolerance: float,
) -> tuple[NDArray, float]:
    """Make b_i = a_i for the leading i where they agree to ``tolerance`` (see as_delta_filter)."""
    count = min(numerator.size, denominator.size)
    size = max(num_z.size, den_z.size)
    magnitude = np.zeros(size)
    magnitude[: num_z.size] += np.abs(num_z)
    magnitude[: den_z.size] += np.abs(den_z)
    snapped = numerator.copy()
    worst = 0.0
    for i in range(count):
        scale = sum(magnitude[l] * comb(l, i) for l in range(i, size)) * ts**i
        mismatch = abs(denominator[i] - numerator[i]) / scale if scale else 0.0
        if mismatch > tolerance:
            break
        snapped[i] = denominator[i]
        worst = max(worst, mismatch)
    if not np.any(snapped):
        raise InvalidStructureError("Q(z) has a zero numerator")
    return snapped, float(worst)

"""Well-conditioned coordinates for the free coefficients of a Q-filter, eq. (2) and (7).

With the denominator N fixed (or linearised about N_k), the decision variables of the
convex routes are the free numerator coefficients b_{q+1}, ..., b_m (and, in a pole
update, the denominator coefficients a_1, ..., a_n).  Raw monomial coefficients on a
grid from 1e-4 to 1e7 rad/s are hopeless (s^6 alone spans 60 decades, so the columns
of the affine map differ by more than double precision can hold), so two changes of
variable are made, both exact and invertible:

1. **frequency scaling** s' = s / w0 with w0 = (a_0 / a_n)^(1/n), the geometric mean
   of the pole magnitudes: the scaled coefficients are a'_i = a_i w0^i and
   b'_i = b_i w0^i, and x = j w / w0 is O(1) where the filter acts;
2. **discrete orthonormalisation**: the affine map from the scaled coefficients to
   the stacked responses on the frequency grid is a real matrix Z (real and
   imaginary parts of every row stacked); with its thin SVD Z = U S V^T the
   coordinates y = S V^T z make the columns orthonormal, i.e. the basis functions
   x^j / N'(x) (weighted by W_C, W_TD) become an orthonormal rational basis for the
   grid's inner product.  Rank-deficient directions (singular values below
   ``RANK_TOLERANCE`` times the largest) are kept with a floored scale so the map
   stays invertible.

The filter itself is always assembled by :func:`qconvex.make_q_filter`, which copies
a_0..a_q into b_0..b_q so that a_i = b_i holds bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..errors import InvalidStructureError
from ..qfilter import FilterCoefficients, make_q_filter
from ..structure import Structure

__all__ = ["ScaledFilter", "orthonormal_transform", "RANK_TOLERANCE"]

#: Relative singular-value floor of :func:`orthonormal_transform`.
RANK_TOLERANCE = 1e-12


@dataclass(frozen=True)
class ScaledFilter:
    """A Q-filter of Omega(n, k, q) in the frequency-scaled variable s' = s / w0.

    Parameters
    ----------
    structure : Structure
        Omega(n, k, q).
    frequency_scale : float
        w0 (rad/s).
    denominator : ndarray
        a'_0..a'_n with a'_i = a_i w0^i.
    free_numerator : ndarray
        b'_{q+1}..b'_m with b'_i = b_i w0^i (length ``structure.free_coefficients``).

    Examples
    --------
    >>> from qconvex import Structure
    >>> f = ScaledFilter.from_denominator([1.0, 2.0, 1.0], Structure(2, 1, 0))
    >>> f.frequency_scale, f.denominator.tolist()
    (1.0, [1.0, 2.0, 1.0])
    """

    structure: Structure
    frequency_scale: float
    denominator: NDArray[np.float64]
    free_numerator: NDArray[np.float64]

    @classmethod
    def from_denominator(
        cls,
        denominator: ArrayLike,
        structure: Structure,
        free_numerator: ArrayLike | None = None,
    ) -> "ScaledFilter":
        """Scale an (unscaled, ascending) denominator and free numerator.

        Parameters
        ----------
        denominator : array_like
            a_0..a_n (a_0 != 0, a_n != 0).
        structure : Structure
            Omega(n, k, q).
        free_numerator : array_like, optional
            b_{q+1}..b_m; zeros by default.

        Raises
        ------
        InvalidStructureError
            If the denominator does not have n + 1 coefficients with a_0, a_n != 0.
        """
        den = polynomial.as_coefficients(denominator, "denominator")
        if den.size != structure.order + 1 or den[-1] == 0.0 or den[0] == 0.0:
            raise InvalidStructureError(
                f"denominator must have n + 1 = {structure.order + 1} coefficients with "
                f"a_0 != 0 and a_n != 0 for {structure}, got {den.tolist()}"
            )
        w0 = FilterCoefficients(np.ones(1), den).frequency_scale
        q = structure.internal_model_order
        free = np.zeros(structure.free_coefficients) if free_numerator is None else \
            np.asarray(free_numerator, dtype=float).reshape(-1)
        if free.size != structure.free_coefficients:
            raise InvalidStructureError(
                f"{structure} has {structure.free_coefficients} free numerator "
                f"coefficients, got {free.size}"
            )
        powers = np.arange(q + 1, q + 1 + free.size)
        return cls(structure, w0, polynomial.scale_variable(den, w0), free * w0**powers)

    def coefficients(self) -> FilterCoefficients:
        """The unscaled filter, assembled by :func:`qconvex.make_q_filter`.

        Raises
        ------
        InvalidStructureError
            If b_m = 0 (relative degree above k) or coefficients are not finite.
        """
        q = self.structure.internal_model_order
        w0 = self.frequency_scale
        den = polynomial.scale_variable(self.denominator, 1.0 / w0)
        powers = np.arange(q + 1, q + 1 + self.free_numerator.size)
        free = self.free_numerator * w0 ** (-powers.astype(float))
        return make_q_filter(den, free, self.structure)

    def poles(self) -> NDArray[np.complex128]:
        """Roots of N in rad/s."""
        return np.roots(self.denominator[::-1]) * self.frequency_scale

    def is_stable(self) -> bool:
        """All poles strictly in the open left half plane."""
        return bool(np.all(self.poles().real < 0.0))


def orthonormal_transform(stacked: NDArray[np.float64]) -> NDArray[np.float64]:
    """T with ``stacked @ T`` having orthonormal columns (floored for rank loss).

    Parameters
    ----------
    stacked : ndarray, shape (rows, p)
        Real affine map from coordinates to responses on a grid.

    Returns
    -------
    ndarray, shape (p, p)
        Invertible T = V S^-1 from the thin SVD stacked = U S V^T (S floored at
        ``RANK_TOLERANCE`` * S_max); coordinates y relate by z = T y.

    Notes
    -----
    stacked @ T = U S V^T V S^-1 = U, whose columns are orthonormal.
    """
    p = stacked.shape[1]
    if p == 0:
        return np.zeros((0, 0))
    _, singular, vt = np.linalg.svd(stacked, full_matrices=False)
    if singular.size == 0 or singular[0] == 0.0:
        return np.eye(p)
    floor = np.maximum(singular, RANK_TOLERANCE * singular[0])
    return vt.T / floor[None, :]

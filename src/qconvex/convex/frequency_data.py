"""The responses of (29) on a frequency grid as affine maps of the decision variables.

Notes
-----
In the scaled variable x = j w / w0 (see :mod:`.parametrization`; for a sampled
problem x = delta(e^(j w Ts)) / w0, the problem's :mod:`domain <qconvex.domains>`,
and W(jw) below reads W(e^(j w Ts))) write
N'(x) = sum a'_i x^i, split at the internal-model order q,

    A'_lo(x) = sum_{i<=q} a'_i x^i,        A'_hi(x) = sum_{i>q} a'_i x^(i-q-1),

and G'(x) = sum_{j=0}^{p-1} b'_{q+1+j} x^j for the free numerator part, so that
M' = A'_lo + x^(q+1) G' and N' - M' = x^(q+1) (A'_hi - G') exactly (eq. (7)).  Then

    W_C (1 - Q)(jw) = [W_C(jw) (jw)^(q+1)] w0^-(q+1) (A'_hi - G')(x) / N'(x),
    W_TD Q (jw)     = W_TD(jw) (A'_lo + x^(q+1) G')(x) / N'(x),

where the bracketed factor is ``problem.performance.response(w, s_power=q+1)``: the
integrators of W_C cancel against the q + 1 zeros of 1 - Q symbolically, and 1 - Q
is never formed as 1 - M/N.  With N fixed both rows are affine in G'.

For a **pole update** about a current stable filter (N'_k, G'_k), the denominator is
a variable too, N' = N'_k + dN' with dN'(0) = 0 (a_0 stays fixed: the normalisation),
and both rows are divided by the *fixed* N'_k(x):

    u = [W_C (jw)^(q+1)] w0^-(q+1) (A'_hi - G') / N'_k,
    v = W_TD (A'_lo + x^(q+1) G') / N'_k,      rho = N' / N'_k = 1 + dN' / N'_k,

all affine in z = (dN', dG').  The filter M'/N' then satisfies (29) at w with value
|| [gamma u; v] || / |rho|, and the convex-concave restriction of the pole update
uses Re(rho) <= |rho| (Karimi-Galdos style; see :mod:`.poles`).  A fixed-pole map is
the special case with rho = 1.

:class:`AffineRows` holds u, v and rho as constant parts plus complex matrices.

**A constant row part.**  For a :class:`qconvex.problem.StackedProblem` whose second
row is W_B Q + c (the closed-loop problem (20): W_B = W_T / (1 + L), c = W_T T0, and
W_A = W_SD / (1 + L) in place of W_C), the robustness row is v + c for fixed poles
and, in the pole update, (W_B M' + c N') / N'_k = v + c rho: c enters the constant
part and, multiplied by dN' / N'_k, the denominator columns.  Both rows stay affine,
so (20) on a grid is a second-order cone program like (29), without the triangle
inequality (22).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29) and structure (2), (7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..domains import domain_of
from ..problem import StackedProblem
from .parametrization import ScaledFilter, orthonormal_transform

__all__ = ["AffineRows", "affine_rows", "denominator_rows", "apply_step", "CONE_FORMS"]

#: The two cone forms: one stacked cone per frequency, or two separate ones.
CONE_FORMS = ("stacked", "separate")


@dataclass(frozen=True)
class AffineRows:
    """u(z), v(z), rho(z) of (29) at the frequencies ``omega``, affine in z.

    Attributes
    ----------
    omega : ndarray, shape (J,)
        Frequencies in rad/s.
    performance, performance_matrix : ndarray, shapes (J,), (J, p)
        u = performance + performance_matrix @ z  (W_C (1 - Q) up to rho).
    robustness, robustness_matrix : ndarray, shapes (J,), (J, p)
        v = robustness + robustness_matrix @ z  (W_TD Q up to rho).
    denominator_matrix : ndarray, shape (J, p)
        rho = 1 + denominator_matrix @ z (zero for fixed poles).
    """

    omega: NDArray[np.float64]
    performance: NDArray[np.complex128]
    performance_matrix: NDArray[np.complex128]
    robustness: NDArray[np.complex128]
    robustness_matrix: NDArray[np.complex128]
    denominator_matrix: NDArray[np.complex128]

    @property
    def size(self) -> int:
        """Number of frequencies J."""
        return int(self.omega.size)

    @property
    def n_variables(self) -> int:
        """Number of coordinates p."""
        return int(self.performance_matrix.shape[1])

    @property
    def fixed_denominator(self) -> bool:
        """True when rho = 1 identically (fixed poles)."""
        return not np.any(self.denominator_matrix)

    def take(self, index: ArrayLike) -> "AffineRows":
        """The rows at ``index`` (an integer array or a boolean mask)."""
        return AffineRows(self.omega[index], self.performance[index],
                          self.performance_matrix[index], self.robustness[index],
                          self.robustness_matrix[index], self.denominator_matrix[index])

    def transformed(self, transform: NDArray[np.float64]) -> "AffineRows":
        """The same rows in coordinates y with z = transform @ y."""
        return AffineRows(self.omega, self.performance, self.performance_matrix @ transform,
                          self.robustness, self.robustness_matrix @ transform,
                          self.denominator_matrix @ transform)

    def values(self, z: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """u, v and rho at the coordinates z."""
        z = np.asarray(z, dtype=float)
        return (self.performance + self.performance_matrix @ z,
                self.robustness + self.robustness_matrix @ z,
                1.0 + self.denominator_matrix @ z)

    def ratios(self, z: ArrayLike, cone_form: str = "stacked") -> NDArray[np.float64]:
        """The largest gamma each row allows for the filter at z (0 where none does).

        Notes
        -----
        Stacked: (gamma^2 |u|^2 + |v|^2) / |rho|^2 <= 1 gives
        gamma <= sqrt(|rho|^2 - |v|^2) / |u|.  Separate: |v| <= |rho| and
        gamma |u| <= |rho| give gamma <= |rho| / |u| where |v| <= |rho|.
        """
        u, v, rho = self.values(z)
        a, b, r = np.abs(u), np.abs(v), np.abs(rho)
        with np.errstate(divide="ignore", invalid="ignore"):
            if cone_form == "stacked":
                bound = np.sqrt(np.maximum(r**2 - b**2, 0.0)) / a
            else:
                bound = r / a
        bound = np.where(b >= r, 0.0, bound)
        return np.where(np.isnan(bound), np.inf, bound)

    def achieved_gamma(self, z: ArrayLike, cone_form: str = "stacked") -> float:
        """min over the rows of :meth:`ratios`: the gamma the filter at z achieves here."""
        if self.size == 0:
            return float("inf")
        return float(np.min(self.ratios(z, cone_form)))

    def conditioning_transform(self) -> NDArray[np.float64]:
        """The orthonormalising transform of the stacked real map (see parametrization)."""
        blocks = []
        for matrix in (self.performance_matrix, self.robustness_matrix, self.denominator_matrix):
            norm = np.linalg.norm(matrix)
            if norm > 0:
                blocks += [matrix.real / norm, matrix.imag / norm]
        if not blocks:
            return np.eye(self.n_variables)
        return orthonormal_transform(np.vstack(blocks))


def affine_rows(
    problem: StackedProblem,
    current: ScaledFilter,
    omega: ArrayLike,
    free_denominator: bool = False,
) -> AffineRows:
    """The affine maps of (29) at ``omega`` about the filter ``current``.

    Parameters
    ----------
    problem : StackedProblem
        W_C and W_TD of (29), or the rows of another stacked problem (with a
        constant part c of the robustness row); for frequency-data weights
        ``omega`` must be data frequencies.
    current : ScaledFilter
        The fixed (or linearisation) denominator N'_k and free numerator G'_k.
    omega : array_like
        Frequencies in rad/s (> 0, finite).
    free_denominator : bool, optional
        False: z = dG' (the free numerator, relative to ``current``), rho = 1.
        True: z = (da'_1..da'_n, dG'), the pole-update map of the module notes.

    Returns
    -------
    AffineRows
        In the raw scaled coordinates z (apply :meth:`AffineRows.transformed` for
        the orthonormal ones).
    """
    structure = current.structure
    q = structure.internal_model_order
    p = structure.free_coefficients
    n = structure.order
    w0 = current.frequency_scale
    omega = np.asarray(omega, dtype=float)
    # the evaluation variable: j w, or delta(e^(j w Ts)) for a sampled problem
    x = domain_of(problem).variable(omega) / w0
    den = current.denominator
    nk = polynomial.evaluate(den, x)
    performance_weight = problem.performance.response(omega, s_power=q + 1) * w0 ** (-(q + 1))
    robustness_weight = problem.robustness.response(omega)
    numerator_free = polynomial.evaluate(current.free_numerator, x) if p else np.zeros_like(x)
    a_hi = polynomial.evaluate(den[q + 1:], x)
    a_lo = polynomial.evaluate(den[: q + 1], x)
    xq = x ** (q + 1)
    offset = problem.robustness_offset
    offset_values = None if offset is None else offset.response(omega)
    u0 = performance_weight * (a_hi - numerator_free) / nk
    v0 = robustness_weight * (a_lo + xq * numerator_free) / nk
    if offset_values is not None:
        v0 = v0 + offset_values
    powers_g = x[:, None] ** np.arange(p)[None, :]
    u_g = -performance_weight[:, None] * powers_g / nk[:, None]
    v_g = robustness_weight[:, None] * xq[:, None] * powers_g / nk[:, None]
    if not free_denominator:
        return AffineRows(omega, u0, u_g, v0, v_g, np.zeros((omega.size, p), dtype=complex))
    # d a'_i for i = 1..n: enters A'_lo (i <= q) as x^i, A'_hi (i > q) as x^(i-q-1).
    powers_n = x[:, None] ** np.arange(1, n + 1)[None, :]
    high = np.arange(1, n + 1) > q
    u_n = np.zeros((omega.size, n), dtype=complex)
    v_n = np.zeros((omega.size, n), dtype=complex)
    u_n[:, high] = performance_weight[:, None] * (x[:, None] ** (np.arange(1, n + 1)[high] - q - 1)) \
        / nk[:, None]
    v_n[:, ~high] = robustness_weight[:, None] * powers_n[:, ~high] / nk[:, None]
    rho_n = powers_n / nk[:, None]
    if offset_values is not None:
        v_n = v_n + offset_values[:, None] * rho_n  # c N' / N'_k = c rho
    return AffineRows(
        omega, u0, np.hstack([u_n, u_g]), v0, np.hstack([v_n, v_g]),
        np.hstack([rho_n, np.zeros((omega.size, p), dtype=complex)]),
    )


def denominator_rows(current: ScaledFilter, points: ArrayLike) -> NDArray[np.complex128]:
    """The pole-update columns of rho = N' / N'_k, shape (J, p + n).

    The same matrix as ``affine_rows(..., free_denominator=True).denominator_matrix``
    (d rho / d a'_i = x^i / N'_k for i = 1..n, zero for the numerator), without the
    weights: it is evaluated where the weights may be unknown (the stability grid of
    a pole update for frequency-data weights).

    Parameters
    ----------
    current : ScaledFilter
        The linearisation point N'_k.
    points : array_like
        Values of the evaluation variable, unscaled: s = j w (rad/s) in continuous
        time, delta(e^(j w Ts)) for a sampled problem (``domain_of(problem).variable``;
        x = points / w0 is formed here).
    """
    x = np.asarray(points, dtype=complex) / current.frequency_scale
    n, p = current.structure.order, current.structure.free_coefficients
    nk = polynomial.evaluate(current.denominator, x)
    rho_n = x[:, None] ** np.arange(1, n + 1)[None, :] / nk[:, None]
    return np.hstack([rho_n, np.zeros((x.size, p), dtype=complex)])


def apply_step(current: ScaledFilter, z: ArrayLike, free_denominator: bool) -> ScaledFilter:
    """The filter at raw coordinates z of :func:`affine_rows` about ``current``."""
    z = np.asarray(z, dtype=float)
    n = current.structure.order
    if free_denominator:
        den = current.denominator.copy()
        den[1:] += z[:n]
        free = current.free_numerator + z[n:]
    else:
        den = current.denominator
        free = current.free_numerator + z
    return ScaledFilter(current.structure, current.frequency_scale, den, free)

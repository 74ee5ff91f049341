"""Well-conditioned state-space realisations of the SISO factors of (29).

The norms of (29) are computed on state-space models (Hamiltonian method), so the
realisation decides the accuracy.  Two rules are followed here:

* everything is realised in a frequency-scaled variable s' = s / w0, chosen so that
  the Q-filter's poles sit near |s'| = 1 (raw monomials over 1e-4..1e7 rad/s span
  dozens of decades: s^6 alone spans 60, so a companion matrix in s is numerically
  meaningless; ``docs/mathematics.md``, "Numerics");
* weights, which are known by their poles and zeros, are realised as a cascade of
  first- and second-order sections, and only the Q-filter parts, whose coefficients
  *are* the data, use a (balanced) companion form.

A realisation in s' with matrices (A, B, C, D) is the realisation (w0 A, w0 B, C, D)
in s; the H-infinity norm is the same and peak frequencies scale by w0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from . import polynomial

__all__ = ["Realization", "companion", "companion_outputs", "zpk_cascade", "series", "parallel",
           "stack_outputs", "weighted_outputs", "add_to_output"]


@dataclass(frozen=True)
class Realization:
    """A state-space model (A, B, C, D), real, with explicit dimensions.

    Parameters
    ----------
    a, b, c, d : ndarray
        Matrices of shapes (n, n), (n, m), (p, n) and (p, m).
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c: NDArray[np.float64]
    d: NDArray[np.float64]

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.a.shape[0])

    def scale_outputs(self, factors: ArrayLike) -> "Realization":
        """Realisation of diag(factors) G."""
        scale = np.asarray(factors, dtype=float).reshape(-1, 1)
        return Realization(self.a, self.b, scale * self.c, scale * self.d)

    def frequency_response(self, points: ArrayLike) -> NDArray[np.complex128]:
        """G(x) at complex points x, shape (len(points), p, m) (for tests/debugging)."""
        x = np.atleast_1d(np.asarray(points, dtype=complex))
        identity = np.eye(self.n_states)
        out = np.empty((x.size, self.c.shape[0], self.b.shape[1]), dtype=complex)
        for index, value in enumerate(x):
            if self.n_states:
                out[index] = self.c @ np.linalg.solve(value * identity - self.a, self.b) + self.d
            else:
                out[index] = self.d
        return out


def _balance(a: NDArray, b: NDArray, c: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Diagonal similarity balancing of A (powers of two: exact, no rounding)."""
    if a.shape[0] == 0:
        return a, b, c
    _, (scale, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    return (a * scale[None, :]) / scale[:, None], b / scale[:, None], c * scale[None, :]


def companion(numerator: ArrayLike, denominator: ArrayLike) -> Realization:
    """Balanced controllable-companion realisation of a proper ratio of polynomials.

    Parameters
    ----------
    numerator, denominator : array_like
        Ascending coefficients (index = power of the variable); deg num <= deg den.

    Returns
    -------
    Realization
        SISO realisation of numerator / denominator.

    Notes
    -----
    With monic denominator s^n + alpha_{n-1} s^{n-1} + ... + alpha_0 and numerator
    beta (padded to n + 1 terms), D = beta_n and C_i = beta_i - D alpha_i.  When the
    numerator has exact zero low-order coefficients (zeros at s = 0) they stay exact
    zeros of C only if D = 0, which is why the callers cancel integrators and factor
    s^(q+1) out of 1 - Q before realising it.
    """
    return companion_outputs([numerator], denominator)


def zpk_cascade(zeros: ArrayLike, poles: ArrayLike, gain: float) -> Realization:
    """Cascade-of-sections realisation of gain * prod(s - z) / prod(s - p).

    Parameters
    ----------
    zeros, poles : array_like
        Complex zeros and poles, closed under conjugation; len(zeros) <= len(poles).
    gain : float
        Real gain.

    Returns
    -------
    Realization
        SISO realisation, one balanced companion block per first- or second-order
        section (see :func:`_pair_sections`).

    Raises
    ------
    ValueError
        If there are more zeros than poles, or the values are not closed under
        conjugation.
    """
    z = np.asarray(zeros, dtype=complex).ravel()
    p = np.asarray(poles, dtype=complex).ravel()
    if z.size > p.size:
        raise ValueError(f"improper: {z.size} zeros but only {p.size} poles")
    if p.size == 0:
        return Realization(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(gain)]]))
    sections = _pair_sections(z, p)
    blocks = [companion(numerator, denominator) for numerator, denominator in sections]
    blocks[0] = blocks[0].scale_outputs([float(gain)])
    return series(blocks)


def _conjugate_groups(values: NDArray[np.complex128]) -> tuple[list[NDArray], NDArray]:
    """Split roots into conjugate pairs (upper-half-plane member) and real roots."""
    upper = values[values.imag > 0]
    lower = list(values[values.imag < 0])
    if upper.size != len(lower):
        raise ValueError(f"roots are not closed under conjugation: {values}")
    pairs = []
    for root in upper:
        index = int(np.argmin([abs(root - np.conj(other)) for other in lower]))
        partner = lower.pop(index)
        pairs.append(np.array([root, partner]))
    real = np.sort(values[values.imag == 0].real)
    return pairs, real


def _from_roots(roots: Sequence[complex]) -> NDArray[np.float64]:
    """Ascending real coefficients of the monic polynomial with these roots."""
    if len(roots) == 2 and roots[0].imag != 0:
        root = 0.5 * (roots[0] + np.conj(roots[1]))  # exactly conjugate pair
        return np.array([abs(root) ** 2, -2.0 * root.real, 1.0])
    return np.real(np.poly(np.asarray(roots, dtype=complex)))[::-1].copy()


def companion_outputs(numerators: Sequence[ArrayLike], denominator: ArrayLike) -> Realization:
    """Balanced companion realisation of a column of ratios with one denominator.

    Parameters
    ----------
    numerators : sequence of array_like
        Ascending coefficients of each output's numerator (each proper).
    denominator : array_like
        Ascending coefficients of the common denominator.

    Returns
    -------
    Realization
        One input, ``len(numerators)`` outputs, deg(denominator) states: the A and B
        of :func:`companion`, one row of C and D per numerator (balanced together).

    Examples
    --------
    >>> both = companion_outputs([[1.0], [0.0, 1.0]], [2.0, 3.0, 1.0])
    >>> both.n_states, both.c.shape
    (2, (2, 2))
    """
    den = polynomial.trim(denominator)
    n = den.size - 1
    lead = den[-1]
    alpha = den[:-1] / lead
    c_rows, d_rows = [], []
    for numerator in numerators:
        num = polynomial.trim(numerator)
        if num.size - 1 > n:
            raise ValueError(
                f"improper ratio: numerator degree {num.size - 1} > denominator degree {n}")
        beta = np.zeros(n + 1)
        beta[: num.size] = num / lead
        c_rows.append(beta[:n] - beta[n] * alpha)
        d_rows.append(beta[n])
    if n == 0:
        return Realization(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((len(numerators), 0)),
                           np.array(d_rows).reshape(-1, 1))
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = -alpha
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    a, b, c = _balance(a, b, np.array(c_rows))
    return Realization(a, b, c, np.array(d_rows).reshape(-1, 1))


def weighted_outputs(system: Realization, weights: Sequence[Realization]) -> Realization:
    """Realisation of diag(W_1, W_2, ...) G: output i of ``system`` through SISO W_i.

    The states of ``system`` come first, then those of each weight; a column G of
    ratios with one denominator (:func:`companion_outputs`) keeps its states shared,
    where stacking whole rows (:func:`stack_outputs`) would repeat them once per row.
    """
    if len(weights) != system.c.shape[0]:
        raise ValueError(f"{len(weights)} weights for a system with {system.c.shape[0]} outputs")
    n0 = system.n_states
    sizes = [weight.n_states for weight in weights]
    total = n0 + sum(sizes)
    a = np.zeros((total, total))
    a[:n0, :n0] = system.a
    b = np.zeros((total, system.b.shape[1]))
    b[:n0] = system.b
    c = np.zeros((len(weights), total))
    d = np.zeros((len(weights), system.d.shape[1]))
    start = n0
    for index, weight in enumerate(weights):
        stop = start + weight.n_states
        row_c, row_d = system.c[index:index + 1], system.d[index:index + 1]
        a[start:stop, :n0] = weight.b @ row_c
        a[start:stop, start:stop] = weight.a
        b[start:stop] = weight.b @ row_d
        c[index, :n0] = (weight.d @ row_c)[0]
        c[index, start:stop] = weight.c[0]
        d[index] = (weight.d @ row_d)[0]
        start = stop
    return Realization(a, b, c, d)


def add_to_output(system: Realization, block: Realization, index: int) -> Realization:
    """Realisation of G + e_index H: the SISO ``block`` H added to output ``index`` of
    ``system`` (a parallel branch from the same input; its states are appended)."""
    n1, n2 = system.n_states, block.n_states
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = system.a
    a[n1:, n1:] = block.a
    b = np.vstack([system.b, block.b])
    c = np.zeros((system.c.shape[0], n1 + n2))
    c[:, :n1] = system.c
    c[index, n1:] = block.c[0]
    d = system.d.copy()
    d[index] += block.d[0]
    return Realization(a, b, c, d)


def _pair_sections(
    zeros: NDArray[np.complex128], poles: NDArray[np.complex128]
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Monic first/second-order sections (numerator, denominator), ascending.

    Pole sections are the conjugate pairs and the real poles taken two by two in
    sorted order (at most one first-order section).  Zeros are placed smallest
    magnitude first, each in the section with room whose poles are nearest; a
    conjugate zero pair needs a second-order section without zeros, and a real zero
    takes such a section only while enough of them are left for the pairs still to
    place (there are enough since #zeros <= #poles).  Smallest-first matters: the
    zeros at s = 0 that the evaluator hands to W_C must meet the slow poles of a
    regularised integral weight (8) in one section, otherwise a section with a huge
    low-frequency gain is followed by one whose exact zeros at s = 0 a biproper
    companion form cannot keep (measured: relative error 1 in W_C (1 - Q) with
    zeros {-1, -1} and poles {-1e-4, -1e-4, -10, -10}).  scipy.signal.zpk2sos(...,
    analog=True) is not used: it raised IndexError for some admissible weights,
    e.g. zeros {-1, -0.2 +- 2j} with poles {-0.1, -300, -1 +- 10j}.
    """
    pole_pairs, real_poles = _conjugate_groups(poles)
    groups: list[list[complex]] = [list(pair) for pair in pole_pairs]
    groups += [list(real_poles[i:i + 2].astype(complex)) for i in range(0, real_poles.size, 2)]
    assigned: list[list[complex]] = [[] for _ in groups]

    def distance(zero: complex, index: int) -> float:
        return min(abs(zero - pole) for pole in groups[index])

    def fresh_second_order() -> list[int]:
        return [i for i, group in enumerate(groups) if len(group) == 2 and not assigned[i]]

    zero_pairs, real_zeros = _conjugate_groups(zeros)
    items = [(abs(pair[0]), list(pair)) for pair in zero_pairs]
    items += [(abs(zero), [complex(zero)]) for zero in real_zeros]
    pairs_left = len(zero_pairs)
    for _, item in sorted(items, key=lambda entry: entry[0]):
        fresh = fresh_second_order()
        if len(item) == 2:
            options = fresh
            pairs_left -= 1
        else:
            spare = len(fresh) > pairs_left
            options = [i for i, group in enumerate(groups)
                       if len(assigned[i]) < len(group) and (assigned[i] or len(group) == 1 or spare)]
        best = min(options, key=lambda i: distance(item[0], i))
        assigned[best] += item
    return [(_from_roots(assigned[i]) if assigned[i] else np.ones(1), _from_roots(groups[i]))
            for i in range(len(groups))]


def series(blocks: Sequence[Realization]) -> Realization:
    """Realisation of G_last ... G_2 G_1 for SISO blocks applied first to last."""
    result = blocks[0]
    for block in blocks[1:]:
        n1, n2 = result.n_states, block.n_states
        a = np.zeros((n1 + n2, n1 + n2))
        a[:n1, :n1] = result.a
        a[n1:, :n1] = block.b @ result.c
        a[n1:, n1:] = block.a
        b = np.vstack([result.b, block.b @ result.d])
        c = np.hstack([block.d @ result.c, block.c])
        d = block.d @ result.d
        result = Realization(a, b, c, d)
    return result


def parallel(first: Realization, second: Realization) -> Realization:
    """Realisation of the sum G_1 + G_2 of two SISO systems (block-diagonal states).

    Parameters
    ----------
    first, second : Realization
        SISO realisations in the same variable.

    Returns
    -------
    Realization
        A = diag(A_1, A_2), B = [B_1; B_2], C = [C_1, C_2], D = D_1 + D_2.
    """
    n1, n2 = first.n_states, second.n_states
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = first.a
    a[n1:, n1:] = second.a
    b = np.vstack([first.b, second.b])
    c = np.hstack([first.c, second.c])
    return Realization(a, b, c, first.d + second.d)


def stack_outputs(rows: Sequence[Realization]) -> Realization:
    """Realisation of the column [G_1; G_2; ...] of SISO systems sharing one input."""
    sizes = [row.n_states for row in rows]
    a = scipy.linalg.block_diag(*[row.a for row in rows]) if sum(sizes) else np.zeros((0, 0))
    b = np.vstack([row.b for row in rows])
    c = scipy.linalg.block_diag(*[row.c for row in rows])
    c = c.reshape(len(rows), sum(sizes))
    d = np.vstack([row.d for row in rows])
    return Realization(a, b, c, d)

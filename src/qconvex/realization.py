"""Well-conditioned state-space realisations of the SISO factors of (29).

The norms of (29) are computed on state-space models (Hamiltonian method), so the
realisation decides the accuracy.  Two rules are followed here:

* everything is realised in a frequency-scaled variable s' = s / w0, chosen so that
  the Q-filter's poles sit near |s'| = 1 (raw monomials over 1e-4..1e7 rad/s span
  dozens of decades, DESIGN.md section 3);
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
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from . import polynomial

__all__ = ["Realization", "companion", "zpk_cascade", "series", "stack_outputs"]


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
    den = polynomial.trim(denominator)
    num = polynomial.trim(numerator)
    n = den.size - 1
    if num.size - 1 > n:
        raise ValueError(
            f"improper ratio: numerator degree {num.size - 1} > denominator degree {n}"
        )
    lead = den[-1]
    alpha = den[:-1] / lead
    beta = np.zeros(n + 1)
    beta[: num.size] = num / lead
    d = np.array([[beta[n]]])
    if n == 0:
        return Realization(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), d)
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = -alpha
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    c = (beta[:n] - beta[n] * alpha).reshape(1, n)
    a, b, c = _balance(a, b, c)
    return Realization(a, b, c, d)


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
        SISO realisation, one balanced companion block per second-order section
        (pairing by :func:`scipy.signal.zpk2sos` with ``analog=True``).
    """
    z = np.asarray(zeros, dtype=complex)
    p = np.asarray(poles, dtype=complex)
    if z.size > p.size:
        raise ValueError(f"improper: {z.size} zeros but only {p.size} poles")
    if p.size == 0:
        return Realization(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(gain)]]))
    try:
        sections = scipy.signal.zpk2sos(z, p, float(gain), pairing="minimal", analog=True)
    except (IndexError, AssertionError):
        # scipy's analog "minimal" pairing fails when a real pole pair is given the
        # only real zero and only complex zeros remain (seen with a zero at s = 0
        # and a repeated real zero that np.roots splits into complex pairs).
        sections = _simple_sections(z, p, float(gain))
    blocks = [companion(row[2::-1], row[5:2:-1]) for row in sections]
    return series(blocks)


def _simple_sections(zeros: NDArray[np.complex128], poles: NDArray[np.complex128], gain: float) -> NDArray[np.float64]:
    """Second-order sections (rows b0 b1 b2 a0 a1 a2, descending) by a plain pairing.

    Poles: each conjugate pair is a section, real poles are grouped two by two in
    order of magnitude (one left over if odd).  Zeros: conjugate pairs go to the
    second-order sections nearest in magnitude, real zeros fill what is left.  Any
    such grouping realises the same transfer function; the nearness only keeps the
    sections' gains moderate.  Needs len(zeros) <= len(poles).
    """
    def split(values: NDArray[np.complex128]) -> tuple[list[complex], list[float]]:
        upper = sorted((v for v in values if v.imag > 0), key=abs)
        real = sorted((float(v.real) for v in values if v.imag == 0), key=abs)
        return upper, real

    zeros = np.where(np.abs(zeros.imag) <= 1e-14 * np.abs(zeros), zeros.real, zeros)
    poles = np.where(np.abs(poles.imag) <= 1e-14 * np.abs(poles), poles.real, poles)
    pole_pairs, real_poles = split(poles)
    zero_pairs, real_zeros = split(zeros)
    groups = [[p, np.conj(p)] for p in pole_pairs]
    groups += [real_poles[i:i + 2] for i in range(0, len(real_poles), 2)]
    assigned: list[list[complex]] = [[] for _ in groups]
    for pair in zero_pairs:
        free = [i for i, g in enumerate(groups) if len(g) == 2 and not assigned[i]]
        best = min(free, key=lambda i: abs(abs(groups[i][0]) - abs(pair)))
        assigned[best] = [pair, np.conj(pair)]
    for zero in real_zeros:
        free = [i for i, g in enumerate(groups) if len(assigned[i]) < len(g)]
        best = min(free, key=lambda i: abs(abs(groups[i][0]) - abs(zero)))
        assigned[best].append(zero)
    rows = []
    for group, section_zeros in zip(groups, assigned):
        numerator = np.real(np.poly(section_zeros)) if section_zeros else np.ones(1)
        denominator = np.real(np.poly(group))
        rows.append(np.concatenate([np.pad(numerator, (3 - numerator.size, 0)),
                                    np.pad(denominator, (3 - denominator.size, 0))]))
    sections = np.array(rows)
    sections[0, :3] *= gain
    return sections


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


def stack_outputs(rows: Sequence[Realization]) -> Realization:
    """Realisation of the column [G_1; G_2; ...] of SISO systems sharing one input."""
    sizes = [row.n_states for row in rows]
    a = scipy.linalg.block_diag(*[row.a for row in rows]) if sum(sizes) else np.zeros((0, 0))
    b = np.vstack([row.b for row in rows])
    c = scipy.linalg.block_diag(*[row.c for row in rows])
    c = c.reshape(len(rows), sum(sizes))
    d = np.vstack([row.d for row in rows])
    return Realization(a, b, c, d)

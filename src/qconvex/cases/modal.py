"""Plants given as sums of second-order modes, built without huge polynomials.

The hard-disk-drive benchmarks define their plants as

    P(s) = K sum_i (c1_i s + c0_i) / (s^2 + 2 zeta_i w_i s + w_i^2),

with modes up to 16.4 kHz (w ~ 1e5 rad/s) and K ~ 1e9.  Multiplying the
denominators out as coefficient polynomials (degree 14, coefficients from 1e0 to
1e70) and adding the numerators cross-wise loses digits; instead each mode is
realised as a well-scaled 2-state block

    A_i = [[0, w_i], [-w_i, -2 zeta_i w_i]],  B_i = [0, 1]^T,  C_i = [c0_i / w_i, c1_i],

(the states are w_i x / den and s x / den, both of the size of the input), the
blocks are stacked into one block-diagonal model, and python-control converts that
model to a transfer function (SLICOT TB04AD).  The conversion is checked against
the defining formula in the test suite (relative error below 1e-9 on a dense grid
through every resonance).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Mode", "modal_sum", "modal_sum_response", "hertz_modes"]


@dataclass(frozen=True)
class Mode:
    """One second-order mode (c1 s + c0) / (s^2 + 2 zeta w s + w^2).

    Attributes
    ----------
    frequency : float
        w in rad/s (> 0).
    damping : float
        zeta (> 0: the plants are stable apart from explicit rigid-body poles).
    numerator : tuple of float
        (c1, c0): the mode's numerator c1 s + c0.
    """

    frequency: float
    damping: float
    numerator: tuple[float, float]

    def __post_init__(self) -> None:
        if not (np.isfinite(self.frequency) and self.frequency > 0):
            raise ValueError(f"mode frequency must be finite and > 0 rad/s, got {self.frequency!r}")
        if not (np.isfinite(self.damping) and self.damping > 0):
            raise ValueError(
                f"mode damping must be finite and > 0, got {self.damping!r}; an undamped "
                "mode has |P/Pn - 1| = inf at its frequency and no W_T can cover it"
            )
        if len(self.numerator) != 2 or not np.all(np.isfinite(self.numerator)):
            raise ValueError(f"mode numerator must be (c1, c0), finite, got {self.numerator!r}")


def hertz_modes(
    frequencies_hz: ArrayLike,
    dampings: ArrayLike,
    gains: ArrayLike,
) -> tuple[Mode, ...]:
    """Modes g_i / (s^2 + 2 zeta_i w_i s + w_i^2) with w_i = 2 pi f_i (NSS benchmark form).

    Parameters
    ----------
    frequencies_hz, dampings, gains : array_like
        f_i in Hz, zeta_i and g_i, one entry per mode.

    Raises
    ------
    ValueError
        If the three arrays differ in length (or a mode is invalid, see :class:`Mode`).

    Examples
    --------
    >>> hertz_modes([90.0], [0.5], [1.0])[0].numerator
    (0.0, 1.0)
    """
    f, z, g = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (frequencies_hz, dampings, gains))
    if not f.shape == z.shape == g.shape:
        raise ValueError(
            f"frequencies, dampings and gains must have one entry per mode, got lengths "
            f"{f.size}, {z.size}, {g.size}"
        )
    return tuple(Mode(2.0 * np.pi * float(fi), float(zi), (0.0, float(gi))) for fi, zi, gi in zip(f, z, g))


def modal_sum(modes: tuple[Mode, ...], gain: float = 1.0) -> control.TransferFunction:
    """gain * sum of the modes, via a block-diagonal modal realisation.

    Parameters
    ----------
    modes : tuple of Mode
        The modes (at least one).
    gain : float, optional
        Common factor K.

    Returns
    -------
    control.TransferFunction
        Strictly proper; relative degree 1 if some c1 != 0, else 2.

    Raises
    ------
    ValueError
        If ``modes`` is empty.

    Notes
    -----
    Block i realises (c1_i s + c0_i) / (s^2 + 2 zeta_i w_i s + w_i^2) with
    A_i = [[0, w_i], [-w_i, -2 zeta_i w_i]], B_i = [0; 1], C_i = gain [c0_i / w_i, c1_i]:
    from s x_1 = w_i x_2 and s x_2 = -w_i x_1 - 2 zeta_i w_i x_2 + u follow
    x_2 = s u / den_i and x_1 = w_i u / den_i.

    Examples
    --------
    >>> P = modal_sum(hertz_modes([1.0], [0.5], [2.0]))
    >>> w = 2 * np.pi
    >>> bool(np.isclose(P(1j * w), 2.0 / (2j * 0.5 * w * w)))
    True
    """
    if not modes:
        raise ValueError("modal_sum needs at least one mode")
    size = 2 * len(modes)
    a = np.zeros((size, size))
    b = np.zeros((size, 1))
    c = np.zeros((1, size))
    for index, mode in enumerate(modes):
        block = slice(2 * index, 2 * index + 2)
        w, zeta = mode.frequency, mode.damping
        a[block, block] = [[0.0, w], [-w, -2.0 * zeta * w]]
        b[2 * index + 1, 0] = 1.0
        c1, c0 = mode.numerator
        c[0, block] = [gain * c0 / w, gain * c1]
    return control.tf(control.ss(a, b, c, 0.0))


def modal_sum_response(modes: tuple[Mode, ...], omega: ArrayLike, gain: float = 1.0) -> NDArray[np.complex128]:
    """The defining formula gain * sum (c1 s + c0)/(s^2 + 2 zeta w s + w^2) at s = j omega.

    Parameters
    ----------
    modes : tuple of Mode
    omega : array_like
        Frequencies in rad/s.
    gain : float, optional

    Returns
    -------
    ndarray of complex
    """
    s = 1j * np.asarray(omega, dtype=float)
    total = np.zeros(s.shape, dtype=complex)
    for mode in modes:
        c1, c0 = mode.numerator
        w, zeta = mode.frequency, mode.damping
        total = total + (c1 * s + c0) / (s**2 + 2.0 * zeta * w * s + w**2)
    return gain * total

"""H-infinity norms on continuous frequency (Hamiltonian method, SLICOT AB13DD).

AB13DD implements the Bruinsma-Steinbuch / Boyd-Balakrishnan iteration: the level
set of sigma_max(G(jw)) = gamma is read off the imaginary-axis eigenvalues of a
Hamiltonian matrix, so the peak is found on continuous frequency, not on a grid,
to a relative accuracy ``tol``.

References
----------
N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the H-infinity norm of
a transfer function matrix", Systems & Control Letters 14 (1990) 287-293.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import slycot

from .errors import SolverError
from .realization import Realization

__all__ = ["NormResult", "hinf_norm", "NORM_TOLERANCE"]

#: Relative accuracy asked of AB13DD for every norm in the library.
NORM_TOLERANCE = 1e-10


@dataclass(frozen=True)
class NormResult:
    """The H-infinity norm of a stable system and the frequency where it peaks.

    Attributes
    ----------
    value : float
        sup_w sigma_max(G(jw)).
    peak_frequency : float
        A frequency (in the realisation's variable) where the supremum is attained;
        ``inf`` when the supremum is the limit at infinite frequency.
    """

    value: float
    peak_frequency: float


def hinf_norm(system: Realization, tol: float = NORM_TOLERANCE) -> NormResult:
    """H-infinity norm of a stable continuous-time realisation.

    Parameters
    ----------
    system : Realization
        A stable realisation (all eigenvalues of A in the open left half plane; the
        callers check this on the Q-filter and weights before calling).
    tol : float, optional
        Relative accuracy of the norm, passed to AB13DD.

    Returns
    -------
    NormResult

    Raises
    ------
    SolverError
        If AB13DD reports a failure (for example no convergence of the QR algorithm).
    """
    n = system.n_states
    p, m = system.d.shape
    if n == 0:
        value = float(np.linalg.svd(system.d, compute_uv=False)[0])
        return NormResult(value, 0.0)
    jobd = "Z" if not np.any(system.d) else "D"
    try:
        value, frequency = slycot.ab13dd(
            "C", "I", "S", jobd, n, m, p,
            np.asfortranarray(system.a), np.eye(n), np.asfortranarray(system.b),
            np.asfortranarray(system.c), np.asfortranarray(system.d), tol,
        )
    except Exception as error:  # slycot raises its own SlycotError subclasses
        raise SolverError(
            f"SLICOT AB13DD failed to compute an H-infinity norm of a {n}-state "
            f"system: {error}"
        ) from error
    value = float(value)
    frequency = abs(float(frequency))
    # AB13DD may report a finite frequency when the supremum is the limit at
    # infinite frequency (seen for s/(s+1): frequency 0).  Check the reported
    # frequency against the norm and fall back to infinity when D attains it.
    attained = _gain(system, frequency) if np.isfinite(frequency) else value
    if attained < value * (1.0 - 1e3 * tol):
        feedthrough = float(np.linalg.svd(system.d, compute_uv=False)[0])
        if feedthrough >= value * (1.0 - 1e3 * tol):
            frequency = float("inf")
    return NormResult(value, frequency)


def _gain(system: Realization, frequency: float) -> float:
    """sigma_max(G(j frequency))."""
    response = system.frequency_response([1j * frequency])[0]
    return float(np.linalg.svd(response, compute_uv=False)[0])

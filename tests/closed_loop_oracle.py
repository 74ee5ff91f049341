"""An independent oracle for the closed-loop problem (20), shared by the closed-loop tests.

:func:`dense_gamma_20` computes the gamma of (20) and ||W_T T||_inf on a dense log
grid without the library's factorisations or realisations: S and T come from
python-control's values of Pn, C and the weights and from numpy's values of M, N
and N - M (exact zeros at s = 0), then the grid minimum of
sqrt(1 - |W_T T|^2) / |W_SD S| is refined by a bounded scalar minimisation.  Every
point is an upper bound on the certified gamma.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from qconvex.qfilter import as_filter_coefficients


def dense_gamma_20(problem, q_filter, low: float = -4.0, high: float = 6.0,
                   points: int = 20001) -> tuple[float, float]:
    """(gamma of (20), ||W_T T||_inf) on a dense grid, refined near the binding frequency."""
    coefficients = as_filter_coefficients(q_filter)
    numerator = coefficients.numerator[::-1]
    denominator = coefficients.denominator[::-1]
    difference = np.polysub(denominator, numerator)
    w_sd, w_t = problem.sensitivity_weight, problem.uncertainty_weight

    def values(omega):
        x = 1j * omega
        loop = problem.nominal_plant(x) * problem.controller(x)
        n_values = np.polyval(denominator, x)
        a = np.abs(w_sd(x) * np.polyval(difference, x) / n_values / (1 + loop))
        b = np.abs(w_t(x) * (loop + np.polyval(numerator, x) / n_values) / (1 + loop))
        return a, b

    omega = np.logspace(low, high, points)
    a, b = values(omega)
    ratio = np.sqrt(np.maximum(1 - b**2, 0)) / a

    def at(x):
        aa, bb = values(np.array([math.exp(x)]))
        return float(np.sqrt(max(1 - bb[0] ** 2, 0)) / aa[0])

    # every sampled local minimum within 5 % of the best is refined: a lightly damped
    # mode can make a dip narrower than the grid step in another basin (measured:
    # 394.2416 at 105.49 rad/s, missed by the global sampled minimum's basin alone)
    inner = np.flatnonzero((ratio[1:-1] <= ratio[:-2]) & (ratio[1:-1] <= ratio[2:])) + 1
    found = float(ratio.min())
    for i in inner[ratio[inner] <= 1.05 * found]:
        lo, hi = np.log(omega[i - 1]), np.log(omega[i + 1])
        best = scipy.optimize.minimize_scalar(at, bounds=(lo, hi), method="bounded",
                                              options={"xatol": 1e-10})
        found = min(found, float(best.fun))
    return found, float(b.max())

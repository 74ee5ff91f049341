"""Shared test configuration: hypothesis profiles and independent reference oracles.

Hypothesis profiles
-------------------
``ci`` (default): derandomised, a fixed small number of examples, no deadline, so
the suite is reproducible and fast.  ``thorough``: many more (random) examples for
a local soak run::

    python -m pytest -q tests --hypothesis-profile=thorough   (or HYPOTHESIS_PROFILE=thorough)

Oracles
-------
The ``oracle`` fixture gives computations that do not share code with the
evaluator's norm machinery:

* :meth:`Oracle.dense_gamma`: the gamma of (29) on a dense log grid (the
  library's exact pointwise values from ``stacked_responses``) refined with a
  bounded scalar minimisation around the grid minimum.  Every pointwise value is
  an upper bound on the true gamma, so a certified gamma must lie below it;
* :meth:`Oracle.exact_rows`: |W_C (1 - Q)| and |W_TD Q| at a rational frequency
  in exact rational arithmetic (``fractions.Fraction``) from the coefficients.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import pytest
import scipy.optimize
from hypothesis import HealthCheck, settings

from qconvex import stacked_responses

settings.register_profile(
    "ci",
    derandomize=True,
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.register_profile(
    "thorough",
    max_examples=400,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@dataclass(frozen=True)
class DenseGamma:
    """Result of the dense-grid reference computation."""

    gamma: float
    frequency: float
    robustness_peak: float


def _pointwise_gamma(problem, q_filter, omega: np.ndarray) -> np.ndarray:
    """sqrt(1 - |W_TD Q|^2) / |W_C (1 - Q)| at each frequency (0 where |W_TD Q| >= 1)."""
    performance, robustness = stacked_responses(problem, q_filter, omega)
    a, b = np.abs(performance), np.abs(robustness)
    with np.errstate(divide="ignore"):
        return np.where(b < 1.0, np.sqrt(np.clip(1.0 - b**2, 0.0, None)) / a, 0.0)


def _poly_exact(coefficients, x: tuple[Fraction, Fraction]) -> tuple[Fraction, Fraction]:
    """p(x) for ascending float coefficients at the complex rational x = (re, im)."""
    re, im = Fraction(0), Fraction(0)
    for c in reversed(list(coefficients)):
        re, im = re * x[0] - im * x[1] + Fraction(float(c)), re * x[1] + im * x[0]
    return re, im


def _abs2(z: tuple[Fraction, Fraction]) -> Fraction:
    return z[0] * z[0] + z[1] * z[1]


class Oracle:
    """Independent reference computations for the evaluator (see module notes)."""

    @staticmethod
    def dense_gamma(problem, q_filter, low: float, high: float, points: int = 100_000) -> DenseGamma:
        """Dense log grid on [low, high] plus local refinement of the minimum."""
        omega = np.logspace(math.log10(low), math.log10(high), points)
        values = _pointwise_gamma(problem, q_filter, omega)
        _, robustness = stacked_responses(problem, q_filter, omega)
        index = int(np.argmin(values))
        best, where = float(values[index]), float(omega[index])
        if 0 < index < points - 1 and best > 0:
            result = scipy.optimize.minimize_scalar(
                lambda x: float(_pointwise_gamma(problem, q_filter, np.array([math.exp(x)]))[0]),
                bounds=(math.log(omega[index - 1]), math.log(omega[index + 1])),
                method="bounded", options={"xatol": 1e-12},
            )
            if result.fun < best:
                best, where = float(result.fun), float(math.exp(result.x))
        return DenseGamma(best, where, float(np.abs(robustness).max()))

    @staticmethod
    def exact_rows(weight_c, weight_td, numerator, denominator, omega: Fraction):
        """|W_C(jw)(1 - Q(jw))| and |W_TD(jw) Q(jw)| in exact rational arithmetic.

        ``weight_c``, ``weight_td`` and the filter are given by ascending float
        coefficient arrays (numerator, denominator); 1 - Q is (N - M) / N formed
        exactly.  Returned as floats of the exact values (sqrt of a Fraction).
        """
        x = (Fraction(0), Fraction(omega))
        m = _poly_exact(numerator, x)
        n = _poly_exact(denominator, x)
        n_minus_m_coefficients = [Fraction(float(a)) - (Fraction(float(numerator[i])) if i < len(numerator) else 0)
                                  for i, a in enumerate(denominator)]
        re, im = Fraction(0), Fraction(0)
        for c in reversed(n_minus_m_coefficients):
            re, im = re * x[0] - im * x[1] + c, re * x[1] + im * x[0]
        sensitivity2 = _abs2((re, im)) / _abs2(n)
        q2 = _abs2(m) / _abs2(n)
        wc2 = _abs2(_poly_exact(weight_c[0], x)) / _abs2(_poly_exact(weight_c[1], x))
        wtd2 = _abs2(_poly_exact(weight_td[0], x)) / _abs2(_poly_exact(weight_td[1], x))
        return math.sqrt(wc2 * sensitivity2), math.sqrt(wtd2 * q2)


@pytest.fixture(scope="session")
def oracle() -> type[Oracle]:
    """The independent reference computations (a session fixture, hypothesis-safe)."""
    return Oracle

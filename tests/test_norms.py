"""The vectorised peak polish of :mod:`qconvex.norms` against the scalar search and dense grids.

The polish raises a sampled peak of sigma_max(G(jw)) to the local maximum; its value
must be a gain attained at the frequency it returns, never below the start, and as
high as the bounded scalar search (Brent) and a dense grid over the same window find.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from qconvex import Structure
from qconvex.cases import load_case
from qconvex.families import classical_filter
from qconvex import polynomial
from qconvex.evaluation import _offset_realization, _performance_parts, _robustness_parts, _row
from qconvex.norms import SAMPLES_PER_DECADE, _gains, _polish, _polish_many, hinf_norm
from qconvex.realization import companion, stack_outputs
from qconvex.qfilter import as_filter_coefficients

#: (case, q, family, bandwidth as a multiple of the case's middle characteristic frequency)
CASES = [("two_inertia_joint", 1, "binomial", 0.3), ("hdd_nss_v1", 2, "butterworth", 1.0),
         ("hdd_fpw", 0, "bessel", 3.0), ("rotary_flexible_link", 1, "binomial", 0.5)]


def _rows(case: str, q: int, family: str, factor: float):
    """The two rows of (29) (scaled realisations), their stack and Q of a classical filter."""
    problem = load_case(case).inner_loop_problem(q)
    corners = problem.characteristic_frequencies()
    bandwidth = factor * float(np.sqrt(corners[0] * corners[-1]))
    coefficients = as_filter_coefficients(classical_filter(family, Structure(2 + q, 2, q), bandwidth))
    w0 = coefficients.frequency_scale
    j0 = q + 1
    denominator = polynomial.scale_variable(coefficients.denominator, w0)
    performance = _row(_performance_parts(problem.performance, coefficients, w0, j0), denominator)
    robustness = _row(_robustness_parts(problem, coefficients, w0), denominator,
                      _offset_realization(problem, w0))
    return [robustness, performance, stack_outputs([performance.scale_outputs([0.01]), robustness]),
            coefficients.q_realization(w0)]


def _window_peaks(system) -> np.ndarray:
    """Local maxima of the gain on a log grid of SAMPLES_PER_DECADE points per decade."""
    grid = np.logspace(-4, 4, 8 * SAMPLES_PER_DECADE + 1)
    gains = _gains(system, grid)
    inner = np.flatnonzero((gains[1:-1] >= gains[:-2]) & (gains[1:-1] >= gains[2:])) + 1
    return grid[inner]


@pytest.mark.parametrize("case, q, family, factor", CASES)
def test_polish_many_matches_scalar_search_and_dense_grid(case, q, family, factor) -> None:
    peaks = 0
    for system in _rows(case, q, family, factor):
        starts = _window_peaks(system)
        if starts.size == 0:
            continue
        values, where = _polish_many(system, starts, 1e-10)
        # attained: the value is the gain at the frequency returned
        np.testing.assert_array_equal(values, _gains(system, where))
        assert np.all(values >= _gains(system, starts))
        width = math.log(10.0) / SAMPLES_PER_DECADE
        for start, value, found in zip(starts, values, where):
            assert abs(math.log(found / start)) <= width * (1 + 1e-12)
            scalar, _ = _polish(system, float(start), 1e-10)
            # the local maximum nearest the start: Brent may find another one in the
            # window, so compare with a dense grid between the start's neighbours
            dense = np.exp(np.linspace(math.log(start) - width, math.log(start) + width, 20001))
            gains = _gains(system, dense)
            local = _nearest_local_max(gains, dense, start)
            assert value >= local * (1 - 1e-12), (value, local)
            if abs(scalar - local) <= 1e-9 * local:
                assert value >= scalar * (1 - 1e-12), (value, scalar)
            peaks += 1
    assert peaks >= 2


def _nearest_local_max(gains: np.ndarray, grid: np.ndarray, start: float) -> float:
    """The dense-grid value of the local maximum reached by climbing from ``start``."""
    index = int(np.argmin(np.abs(grid - start)))
    while True:
        left = gains[index - 1] if index > 0 else -np.inf
        right = gains[index + 1] if index < gains.size - 1 else -np.inf
        if gains[index] >= left and gains[index] >= right:
            return float(gains[index])
        index = index - 1 if left > right else index + 1


def test_polish_many_at_a_closed_form_peak() -> None:
    """|G(jw)| of w_n^2 / (s^2 + 2 zeta w_n s + w_n^2) peaks at w_n sqrt(1 - 2 zeta^2)."""
    zeta, wn = 0.05, 3.0
    system = companion([wn**2], [wn**2, 2 * zeta * wn, 1.0])
    peak = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2))
    where = wn * math.sqrt(1 - 2 * zeta**2)
    values, found = _polish_many(system, np.array([where * 1.2, where / 1.1]), 1e-10)
    np.testing.assert_allclose(values, peak, rtol=1e-13)
    np.testing.assert_allclose(found, where, rtol=1e-6)
    assert hinf_norm(system).value == pytest.approx(peak, rel=1e-12)


def test_polish_many_falls_back_to_the_scalar_search_for_mimo() -> None:
    single = companion([2.0], [2.0, 0.3, 1.0])
    mimo = stack_outputs([single, single])
    mimo = type(mimo)(mimo.a, np.hstack([mimo.b, 0.5 * mimo.b]), mimo.c,
                      np.zeros((2, 2)))
    values, where = _polish_many(mimo, np.array([1.3]), 1e-10)
    scalar, at = _polish(mimo, 1.3, 1e-10)
    assert values[0] == scalar and where[0] == at


# ------------------------------------------------ the check of AB13DD's answer

@pytest.mark.parametrize("shortfall", [1e-9, 1e-6, 1e-2, 0.5])
@pytest.mark.parametrize("case, q, family, factor", CASES)
def test_check_raises_a_low_ab13dd_answer_to_the_peak(monkeypatch, shortfall, case, q,
                                                      family, factor) -> None:
    """A value below the peak (at a wrong frequency) is raised to the peak.

    AB13DD's answer is replaced by one too low by ``shortfall`` (relative) at a
    frequency a decade off; the check (samples, polish, one Hamiltonian level at the
    requested accuracy, level-set steps) must still return the norm of the honest
    call, and a gain attained at the frequency it reports.
    """
    import qconvex.norms as norms

    for system in _rows(case, q, family, factor):
        honest = hinf_norm(system)
        if not 0.0 < honest.peak_frequency < math.inf:
            continue
        low = (honest.value * (1.0 - shortfall), honest.peak_frequency * 10.0)
        monkeypatch.setattr(norms, "_ab13dd", lambda *args, low=low: low)
        checked = hinf_norm(system)
        monkeypatch.undo()
        assert checked.value == pytest.approx(honest.value, rel=1e-10)
        attained = float(_gains(system, np.array([checked.peak_frequency]))[0])
        assert attained == pytest.approx(checked.value, rel=1e-12)


def test_check_near_the_feedthrough_gain_finds_the_interior_peak() -> None:
    """1 - Q with sigma_max(D) = 1 and an interior peak above it (coarse level first).

    For the binomial filter of Omega(5, 3, 2) at 30 rad/s, |1 - Q| peaks near
    39 rad/s at about 1.95 while AB13DD has been seen to return sigma_max(D) = 1;
    the norm must be the dense grid's peak, polished.
    """
    f = as_filter_coefficients(classical_filter("binomial", Structure(5, 3, 2), 30.0))
    w0 = f.frequency_scale
    system = f.sensitivity_realization(w0, 0)
    result = hinf_norm(system)
    dense = np.logspace(-3, 3, 200001)
    grid_peak = float(_gains(system, dense).max())
    assert result.value >= grid_peak * (1 - 1e-12)
    assert result.value <= grid_peak * (1 + 1e-8)
    assert result.value > 1.9

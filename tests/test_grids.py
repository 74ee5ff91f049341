"""frequency_grid covers the weights' corners; validate_grid rejects grids that miss them."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from qconvex import InnerLoopProblem, InvalidGridError, frequency_data_weight, integral_weight
from qconvex.grids import MAX_GRID_SPACING_DECADES, frequency_grid, validate_grid

s = control.tf("s")
ROBUST = 0.02 * (s**2 / 3e3**2 + 2 * 0.05 * s / 3e3 + 1) / ((s / 1e5 + 1) ** 2)  # resonant bound, corners 3e3, 1e5
PROBLEM = InnerLoopProblem(integral_weight(1, 10.0) * control.tf([1 / 0.5, 1], [1 / 0.05, 1]), ROBUST)


def corners_of(problem) -> np.ndarray:
    """Pole/zero magnitudes computed here with numpy, plus the problem's 0 dB crossings."""
    values = []
    for weight in (problem.performance_weight, problem.robustness_weight):
        transfer = control.tf(weight)
        for coefficients in (transfer.num[0][0], transfer.den[0][0]):
            roots = np.roots(np.asarray(coefficients, dtype=float))
            values.extend(np.abs(roots[np.abs(roots) > 0]).tolist())
    return np.unique(np.round(values, 9))


def test_characteristic_frequencies_contain_every_corner() -> None:
    corners = PROBLEM.characteristic_frequencies()
    for corner in corners_of(PROBLEM):
        assert np.min(np.abs(corners / corner - 1)) < 1e-6, (corner, corners)


@pytest.mark.parametrize(("points", "decades"), [(200, 3.0), (1000, 1.0), (50, 0.5)])
def test_frequency_grid_covers_the_corners(points: int, decades: float) -> None:
    grid = frequency_grid(PROBLEM, points=points, decades=decades)
    assert np.all(np.diff(grid) > 0) and np.all(np.isfinite(grid)) and grid[0] > 0
    corners = PROBLEM.characteristic_frequencies()
    assert np.all(np.isin(corners, grid))  # exact members
    assert grid[0] <= corners[0] * 10 ** (-decades) * (1 + 1e-12)
    assert grid[-1] >= corners[-1] * 10**decades * (1 - 1e-12)
    assert grid.size >= points
    validate_grid(PROBLEM, grid)  # a grid the library builds passes its own check


def test_include_extends_the_grid() -> None:
    grid = frequency_grid(PROBLEM, points=100, decades=1.0, include=[1e-6, 3.3, 1e9, math.nan, -1.0, 0.0])
    for value in (1e-6, 3.3, 1e9):
        assert value in grid
    assert grid[0] <= 1e-7 * (1 + 1e-12) and grid[-1] >= 1e10 * (1 - 1e-12)
    assert np.all(np.isfinite(grid)) and np.all(grid > 0)


def test_frequency_grid_points_error() -> None:
    with pytest.raises(InvalidGridError, match=r"points must be >= 2, got 1"):
        frequency_grid(PROBLEM, points=1)


def test_frequency_grid_of_data_weights_is_the_data() -> None:
    omega = np.logspace(-1, 4, 77)
    problem = InnerLoopProblem(integral_weight(0, 10.0), frequency_data_weight(omega, ROBUST(1j * omega)))
    np.testing.assert_array_equal(frequency_grid(problem, points=5000), omega)
    np.testing.assert_array_equal(validate_grid(problem, omega[::3]), omega[::3])
    with pytest.raises(InvalidGridError, match=r"grid point 2\.5 rad/s is not a data frequency"):
        validate_grid(problem, [omega[0], 2.5])


def test_validate_grid_rejects_a_grid_that_misses_a_corner() -> None:
    corners = PROBLEM.characteristic_frequencies()
    top = corners[-1]
    grid = np.logspace(-4, math.log10(top) - 0.5, 2000)
    with pytest.raises(InvalidGridError, match=rf"misses the weights' corner frequency {top:.6g} rad/s; extend it"):
        validate_grid(PROBLEM, grid)
    low = corners[0]
    grid = np.logspace(math.log10(low) + 0.3, 8, 2000)
    with pytest.raises(InvalidGridError, match=rf"misses the weights' corner frequency {low:.6g} rad/s"):
        validate_grid(PROBLEM, grid)


def test_validate_grid_rejects_a_grid_that_steps_over_a_corner() -> None:
    corner = 3e3  # the resonance of W_TD
    fine = frequency_grid(PROBLEM, points=2000)
    gap = fine[(fine > corner / 10**0.2) & (fine < corner * 10**0.2)]
    grid = np.setdiff1d(fine, gap)
    with pytest.raises(InvalidGridError, match=r"grid steps from .* over the weights' corner frequency 3000 rad/s "
                                               r"\(0\.4\d decades > 0\.25\); add points near the corner"):
        validate_grid(PROBLEM, grid)
    # a step just under the limit is accepted
    spacing = 0.9 * MAX_GRID_SPACING_DECADES
    ok = np.setdiff1d(fine, fine[(fine > corner / 10 ** (spacing / 2)) & (fine < corner * 10 ** (spacing / 2))])
    validate_grid(PROBLEM, ok)
    # and the limit is an option
    with pytest.raises(InvalidGridError, match=r"> 0\.1\)"):
        validate_grid(PROBLEM, ok, max_spacing_decades=0.1)


@pytest.mark.parametrize(
    ("grid", "match"),
    [
        ([1.0, math.nan, 10.0], r"grid contains a non-finite value nan at index 1"),
        ([1.0, math.inf], r"grid contains a non-finite value inf at index 1"),
        ([-1.0, 1.0], r"grid must be positive \(rad/s\), got -1\.0 at index 0"),
        ([0.0, 1.0], r"grid must be positive"),
        ([1.0, 10.0, 5.0], r"grid must be strictly increasing, got 10\.0 then 5\.0 at index 1"),
        ([1.0, 1.0], r"strictly increasing"),
        ([], r"grid must be a non-empty 1-D array"),
        ([[1.0, 2.0]], r"non-empty 1-D array, got shape \(1, 2\)"),
    ],
)
def test_validate_grid_rejects_bad_values(grid, match: str) -> None:
    with pytest.raises(InvalidGridError, match=match):
        validate_grid(PROBLEM, grid)


def test_validate_grid_returns_a_copy() -> None:
    grid = frequency_grid(PROBLEM, points=300)
    checked = validate_grid(PROBLEM, grid)
    checked[0] = -1.0
    assert grid[0] > 0

"""The direct cone program of the gridded fixed-pole (29) against the gamma search.

The two are independent: ``solve_max_gamma`` solves "minimise 1/gamma^2" once,
``search_gamma`` finds the root of t*(gamma) = 1 of the peak program by many solves.
Both bracket the same gridded optimum, so each one's bracket must contain the
other's filter figure.
"""

from __future__ import annotations

import numpy as np
import pytest

from qconvex import InnerLoopProblem, Structure, family_denominator, integral_weight, makeweight
from qconvex.convex.direct import maximise_gamma, solve_max_gamma
from qconvex.convex.frequency_data import affine_rows
from qconvex.convex.gamma_search import GammaSearchSettings, search_gamma
from qconvex.convex.parametrization import ScaledFilter
from qconvex.convex.socp import SolverSettings, solve_peak
from qconvex.limits import Deadline
from qconvex.results import Status

ROBUSTNESS = makeweight(0.01, 50.0, 3.0, order=2)
GRID = np.logspace(-1, 3, 80)
SEARCH = GammaSearchSettings(tolerance=1e-7, max_solves=80)


def rows_for(q: int, n: int, bandwidth: float):
    problem = InnerLoopProblem(integral_weight(q, 1.0), ROBUSTNESS)
    structure = Structure(n, 2, q)
    start = ScaledFilter.from_denominator(family_denominator("binomial", n, bandwidth), structure)
    rows = affine_rows(problem, start, GRID)
    return rows.transformed(rows.conditioning_transform())


@pytest.mark.parametrize("cone_form", ["stacked", "separate"])
@pytest.mark.parametrize("q, n, bandwidth", [(0, 4, 10.0), (1, 5, 15.0), (2, 6, 20.0)])
def test_direct_program_matches_the_gamma_search(cone_form, q, n, bandwidth) -> None:
    rows = rows_for(q, n, bandwidth)
    direct = solve_max_gamma(rows, SolverSettings(), cone_form, Deadline(None))
    search = search_gamma(lambda g: solve_peak(rows, g, SolverSettings(tolerance=1e-10), cone_form),
                          lambda y: rows.achieved_gamma(y, cone_form), SEARCH, Deadline(None))
    assert direct.status is Status.CONVERGED and search.converged
    # each lower end is achieved by a filter, each upper end bounds every filter
    assert direct.lower <= search.upper * (1 + 1e-9)
    assert search.lower <= direct.upper * (1 + 1e-9)
    assert direct.lower == pytest.approx(search.lower, rel=1e-5)
    # the direct filter achieves its figure on the grid (measured, not claimed)
    assert rows.achieved_gamma(direct.best, cone_form) == direct.lower
    assert direct.n_solves <= 3


def test_direct_program_reports_infeasibility_and_falls_back() -> None:
    # a robustness weight above 1 at the filter's band: no numerator gives |W_TD Q| < 1
    problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.5, 2.0, 3.0))
    structure = Structure(3, 2, 0)
    start = ScaledFilter.from_denominator(family_denominator("binomial", 3, 1e4), structure)
    rows = affine_rows(problem, start, GRID)
    rows = rows.transformed(rows.conditioning_transform())
    direct = solve_max_gamma(rows, SolverSettings(), "stacked", Deadline(None))
    assert direct.status is Status.INFEASIBLE and direct.best is None
    # the fallback proves it from a solved peak program (gamma = 0 first)
    found = maximise_gamma(rows, SolverSettings(), GammaSearchSettings(), "stacked", Deadline(None))
    assert found.status is Status.INFEASIBLE
    assert any(outcome.startswith("solved") for outcome in found.outcomes)


def test_warm_start_is_never_lost() -> None:
    rows = rows_for(1, 5, 15.0)
    best = solve_max_gamma(rows, SolverSettings(), "stacked", Deadline(None))
    # a claimed warm start above the optimum (a known filter's figure) is kept
    found = maximise_gamma(rows, SolverSettings(), GammaSearchSettings(), "stacked", Deadline(None),
                           lower=best.lower * 1.5, best=best.best, upper=None)
    assert found.lower == best.lower * 1.5
    assert found.upper >= found.lower


def test_sparse_assembly_equals_the_dense_blocks() -> None:
    from qconvex.convex.direct import _program
    rows = rows_for(1, 5, 15.0)
    for ball in (None, (np.eye(rows.n_variables)[:2], 0.3)):
        sparse = _program(rows, 3.0, "stacked", ball)
        dense = _program(rows, 3.0, "stacked", ball, dense=True)
        assert sparse[2].shape == dense[2].shape
        assert abs(sparse[2] - dense[2]).max() == 0.0
        np.testing.assert_array_equal(sparse[3], dense[3])
        assert [c.__repr__() for c in sparse[4]] == [c.__repr__() for c in dense[4]]


def test_in_place_updates_give_the_fresh_solutions() -> None:
    """ProgramCache: Clarabel's update of A, b and settings against a new solver."""
    from qconvex.convex.direct import ProgramCache
    cache = ProgramCache()
    for bandwidth in (12.0, 15.0, 19.0):  # same grid and variables: one pattern
        rows = rows_for(1, 5, bandwidth)
        reused = solve_max_gamma(rows, SolverSettings(), "stacked", Deadline(None), cache=cache)
        fresh = solve_max_gamma(rows, SolverSettings(), "stacked", Deadline(None))
        np.testing.assert_allclose(reused.best, fresh.best, rtol=1e-9, atol=1e-12)
        assert reused.lower == pytest.approx(fresh.lower, rel=1e-12)
        assert reused.upper == pytest.approx(fresh.upper, rel=1e-12)

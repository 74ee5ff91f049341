"""Tests of the pole choice of the convex routes: parametrisations, dual gradient,
trust-region pole search, the reduced H-infinity start and the default search."""

from __future__ import annotations

import numpy as np
import pytest

from qconvex import (
    InnerLoopProblem,
    SolverError,
    Structure,
    design,
    evaluate,
    family_denominator,
    hinf_limit,
    integral_weight,
    makeweight,
)
from qconvex.convex.certificate import FixedPoleSettings, design_fixed_poles
from qconvex.convex.frequency_data import affine_rows
from qconvex.convex.gamma_search import GammaSearchSettings, search_gamma
from qconvex.convex.hinf_poles import drop_fastest
from qconvex.convex.parametrization import ScaledFilter
from qconvex.convex.pole_gradient import filter_at, linearised_rows, pole_gradient
from qconvex.convex.pole_parameters import KINDS, PoleParameters
from qconvex.convex.pole_search import PoleSearchSettings, search_poles
from qconvex.convex.socp import SolverSettings, solve_peak
from qconvex.limits import Deadline

ROBUSTNESS = makeweight(0.01, 50.0, 3.0, order=2)
POLES = np.array([-3.0 + 4.0j, -3.0 - 4.0j, -20.0, -2.0, -7.0])
GRID = np.logspace(-1, 3, 60)
TIGHT = SolverSettings(tolerance=1e-10)


def problem_for(q: int) -> InnerLoopProblem:
    return InnerLoopProblem(integral_weight(q, 1.0), ROBUSTNESS)


def peak(problem, parameters, structure, gamma, omega=GRID) -> float:
    """t*(gamma) at fixed poles by a direct cone solve (no duals involved)."""
    rows = affine_rows(problem, filter_at(parameters, structure), omega)
    return solve_peak(rows.transformed(rows.conditioning_transform()), gamma, TIGHT).t


def gridded_optimum(problem, parameters, structure, omega=GRID) -> float:
    """gamma* on the grid at fixed poles, to 1e-9 (the gamma search, no duals)."""
    rows = affine_rows(problem, filter_at(parameters, structure), omega)
    rows_t = rows.transformed(rows.conditioning_transform())
    result = search_gamma(lambda g: solve_peak(rows_t, g, TIGHT), rows_t.achieved_gamma,
                          GammaSearchSettings(tolerance=1e-9, max_solves=60), Deadline(None))
    return result.lower


@pytest.mark.parametrize("kind", KINDS)
def test_parameters_round_trip_and_jacobian(kind: str) -> None:
    theta = PoleParameters.from_poles(POLES, kind)
    expected = np.polynomial.polynomial.polyfromroots(POLES).real
    assert np.allclose(theta.denominator(), expected / expected[0], rtol=1e-12)
    assert np.allclose(np.sort_complex(theta.poles()), np.sort_complex(POLES), rtol=1e-9)
    step = 1e-6
    for j in range(theta.order):
        e = np.eye(theta.order)[j] * step
        difference = (theta.moved(e).denominator() - theta.moved(-e).denominator()) / (2 * step)
        assert np.allclose(theta.jacobian()[:, j], difference, rtol=1e-6, atol=1e-14)
    assert theta.jacobian()[0].tolist() == [0.0] * theta.order  # a_0 = 1 stays fixed


def test_factor_jacobian_is_singular_at_shared_roots_but_coefficients_are_not() -> None:
    """The blind spot that the alternating phases of the search work around."""
    binomial = np.full(4, -10.0 + 0.0j)
    factors = PoleParameters.from_poles(binomial, "factors").jacobian()[1:]
    coefficients = PoleParameters.from_poles(binomial, "coefficients").jacobian()[1:]
    assert np.linalg.matrix_rank(factors, tol=1e-9 * np.abs(factors).max()) < 4
    assert np.linalg.matrix_rank(coefficients) == 4


def test_linearised_rows_are_first_order_in_the_poles() -> None:
    problem, structure = problem_for(1), Structure(5, 2, 1)
    theta = PoleParameters.from_poles(POLES)
    current = filter_at(theta, structure, free_numerator=[0.05, 0.002])
    rows = linearised_rows(problem, current, theta, GRID)
    direction = np.array([0.3, -0.2, 0.1, 0.4, -0.5])
    errors = []
    for h in (1e-2, 1e-3):
        moved = filter_at(theta.moved(h * direction), structure, free_numerator=[0.05, 0.002])
        exact = affine_rows(problem, moved, GRID)
        z = np.concatenate([h * direction, np.zeros(structure.free_coefficients)])
        u, v, _ = rows.values(z)
        errors.append(max(np.max(np.abs(u - exact.performance)),
                          np.max(np.abs(v - exact.robustness))))
    assert errors[1] < errors[0] / 50  # second order: a factor 100 for h / 10


def test_dual_gradient_matches_finite_differences() -> None:
    """d t*/d theta and d t*/d gamma from the cone duals (envelope theorem) against
    central differences of t* solved directly, and d log gamma*/d theta against
    differences of the gridded optimum."""
    problem, structure = problem_for(1), Structure(5, 2, 1)
    theta = PoleParameters.from_poles(POLES)
    optimum = gridded_optimum(problem, theta, structure)
    gamma = 0.999 * optimum
    gradient = pole_gradient(problem, theta, structure, GRID, gamma, TIGHT)
    step = 1e-5
    for j in range(theta.order):
        e = np.eye(theta.order)[j] * step
        difference = (peak(problem, theta.moved(e), structure, gamma)
                      - peak(problem, theta.moved(-e), structure, gamma)) / (2 * step)
        assert gradient.peak_gradient[j] == pytest.approx(difference, rel=1e-4, abs=1e-7)
    slope = (peak(problem, theta, structure, gamma * (1 + step))
             - peak(problem, theta, structure, gamma * (1 - step))) / (2 * step * gamma)
    assert gradient.peak_slope == pytest.approx(slope, rel=1e-4)
    at_optimum = pole_gradient(problem, theta, structure, GRID, optimum * (1 - 1e-7), TIGHT)
    log_step = 1e-4
    for j in range(theta.order):
        e = np.eye(theta.order)[j] * log_step
        difference = (np.log(gridded_optimum(problem, theta.moved(e), structure))
                      - np.log(gridded_optimum(problem, theta.moved(-e), structure))) / (2 * log_step)
        assert at_optimum.log_gamma_gradient[j] == pytest.approx(difference, rel=2e-3, abs=1e-5)


def test_dual_gradient_needs_a_solved_program() -> None:
    theta = PoleParameters.from_poles(POLES)
    with pytest.raises(SolverError, match="not solved to tolerance"):
        pole_gradient(problem_for(1), theta, Structure(5, 2, 1), GRID, 10.0,
                      SolverSettings(max_iterations=1))


def test_search_raises_the_verified_gamma_and_never_falls_below_the_start() -> None:
    problem, structure = problem_for(0), Structure(4, 2, 0)
    start_filter = ScaledFilter.from_denominator(family_denominator("binomial", 4, 20.0),
                                                 structure)
    start = design_fixed_poles(problem, start_filter, FixedPoleSettings(), Deadline(None))
    found = search_poles(problem, start, FixedPoleSettings(), Deadline(None))
    path = found.gamma_path
    assert path[0] == start.verified_gamma and path[-1] == found.result.verified_gamma
    assert all(b > a for a, b in zip(path, path[1:]))
    assert found.result.verified_gamma > 1.2 * start.verified_gamma
    # the reported gamma is the independent evaluator's, for a stable filter of Omega(4, 2, 0)
    check = evaluate(problem, found.result.coefficients)
    assert check.gamma == pytest.approx(found.result.verified_gamma, rel=1e-9)
    assert found.result.coefficients.has_structure(structure)
    assert np.all(found.result.coefficients.poles().real < 0)
    # no steps allowed: the start comes back unchanged
    none = search_poles(problem, start, FixedPoleSettings(), Deadline(None),
                        PoleSearchSettings(max_steps=0))
    assert none.result is start and none.n_steps == 0


def test_drop_fastest_keeps_conjugate_pairs_closed() -> None:
    poles = [-2000 + 1.5j, -2000 - 1.5j, -1500, -165.4, -35.2 + 32j, -35.2 - 32j]
    reduced = drop_fastest(poles, 5)
    assert np.allclose(np.sort_complex(reduced),
                       np.sort_complex([-abs(poles[0]), -1500, -165.4, -35.2 + 32j, -35.2 - 32j]))
    assert drop_fastest(poles, 2).tolist() == [-35.2 - 32j, -35.2 + 32j]
    with pytest.raises(ValueError, match="order must be in"):
        drop_fastest(poles, 7)


def test_default_search_reaches_095_of_the_limit_on_the_joint() -> None:
    """Issue 4's target at n = k + q + 2 on the built-in joint, q = 1 (measured 0.9735;
    the former default, family start with convex-concave updates, reached 0.830)."""
    from qconvex.cases import load_case

    problem = load_case("two_inertia_joint").inner_loop_problem(1)
    limit = hinf_limit(problem, 2)
    result = design(problem, Structure(5, 2, 1), method="socp")
    assert result.gamma >= 0.95 * limit.gamma
    assert result.gamma <= limit.upper
    details = result.details
    assert details.pole_search == "trust-region" and details.n_pole_updates >= 1
    assert details.start_gammas[0] == result.gamma
    assert list(details.start_gammas) == sorted(details.start_gammas, reverse=True)
    assert result.bracket.upper == limit.upper


def test_a_phase_that_fails_its_verification_keeps_the_fixed_pole_design_at_its_end() -> None:
    """The joint, Omega(6, 2, 2), one start: its first phase raises the gridded gamma
    from 4478 to 26158, but the filter at its end has |W_TD Q| = 1.0002 between the
    grid points (after a re-solve, 1 at infinite frequency).  The certified
    fixed-pole design at those poles verifies 26055 (measured: 0.853 of the limit, and
    0.958 once the verified points are re-gridded for the next phase), where the
    search used to give the whole phase up and return the start (0.147)."""
    from qconvex.cases import load_case

    problem = load_case("two_inertia_joint").inner_loop_problem(2)
    limit = hinf_limit(problem, 2)
    result = design(problem, Structure(6, 2, 2), method="socp", pole_starts=1)
    assert result.gamma >= 0.5 * limit.upper
    assert result.gamma <= limit.upper
    again = evaluate(problem, result.coefficients)
    assert again.gamma == pytest.approx(result.gamma, rel=1e-8)
    assert result.details.n_pole_updates >= 1


def test_a_verification_short_on_a_flat_band_is_bounded_in_re_solves() -> None:
    """The rotary link, Omega(6, 2, 2): the filter at the end of the search falls
    1.3e-3 short of its gridded gamma over a flat band (13-37 rad/s) where each cut
    moves the dip beside it.  The verification keeps its best filter once re-solves
    stop raising it (measured: 9 cone solves in the whole design, 123 when every
    re-solve added one frequency until max_refinements), at the same verified gamma,
    which the limit bounds and a second evaluation reproduces."""
    from qconvex.cases import load_case
    from qconvex.convex.pole_search import VERIFY_STALL

    problem = load_case("rotary_flexible_link").inner_loop_problem(2)
    limit = hinf_limit(problem, 2)
    result = design(problem, Structure(6, 2, 2), method="socp")
    assert 0.999 * limit.upper <= result.gamma <= limit.upper
    assert evaluate(problem, result.coefficients).gamma == pytest.approx(result.gamma, rel=1e-8)
    assert result.statistics.n_solves <= 30 + 2 * VERIFY_STALL


def test_default_design_is_deterministic() -> None:
    problem, structure = problem_for(0), Structure(3, 2, 0)
    first = design(problem, structure, method="socp")
    second = design(problem, structure, method="socp")
    assert first.details.n_pole_updates >= 1
    assert first.coefficients.numerator.tobytes() == second.coefficients.numerator.tobytes()
    assert first.coefficients.denominator.tobytes() == second.coefficients.denominator.tobytes()
    assert first.gamma == second.gamma and first.details == second.details


def test_convex_concave_updates_stay_available() -> None:
    problem, structure = problem_for(0), Structure(3, 2, 0)
    result = design(problem, structure, method="socp", pole_search="convex-concave",
                    hinf_start=False, pole_starts=1)
    assert result.details.pole_search == "convex-concave"
    assert 1 <= result.details.n_pole_updates <= 10
    fixed = design(problem, structure, method="socp", hinf_start=False, pole_updates=0)
    assert fixed.details.pole_search == "" and fixed.details.n_pole_updates == 0
    assert result.gamma > fixed.gamma


def test_pole_updates_bound_the_accepted_steps_from_given_poles() -> None:
    problem, structure = problem_for(1), Structure(4, 2, 1)
    fixed = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0)
    moved = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0,
                   pole_updates=2)
    assert fixed.details.n_pole_updates == 0 and fixed.details.pole_search == ""
    assert moved.details.n_pole_updates == 2
    assert moved.gamma > fixed.gamma


@pytest.mark.parametrize("options, match", [
    (dict(pole_search="newton"), "pole_search must be one of"),
    (dict(pole_starts=0), "pole_starts must be >= 1"),
    (dict(pole_steps=-1), "max_steps must be >= 0"),
    (dict(pole_radius=0.0), "need 0 < min_radius"),
])
def test_pole_search_option_errors(options: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        design(problem_for(0), Structure(3, 2, 0), method="socp", **options)


def test_parameter_errors() -> None:
    with pytest.raises(ValueError, match="kind must be one of"):
        PoleParameters.from_poles(POLES, "roots")
    with pytest.raises(ValueError, match="needs 3 finite parameters"):
        PoleParameters(3, np.zeros(2))
    from qconvex import InvalidStructureError

    with pytest.raises(InvalidStructureError, match="negative real parts"):
        PoleParameters.from_poles([-1.0, 1.0])
    with pytest.raises(InvalidStructureError, match="conjugate pairs"):
        PoleParameters.from_poles([-1.0 + 1.0j, -2.0])

"""Tests of the fixed-pole SOCP route (method="socp") and its building blocks."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.optimize

from qconvex import (
    Design,
    InfeasibleError,
    InnerLoopProblem,
    InvalidStructureError,
    InvalidWeightError,
    SolverError,
    Status,
    Structure,
    design,
    evaluate,
    family_denominator,
    frequency_data_weight,
    integral_weight,
    make_q_filter,
    makeweight,
)
from qconvex.cases import load_case
from qconvex.convex.gamma_search import GammaSearchSettings, search_gamma
from qconvex.evaluation import stacked_responses
from qconvex.convex.parametrization import ScaledFilter
from qconvex.convex.socp import PeakSolution, SolveOutcome
from qconvex.limits import Deadline

ROBUSTNESS = makeweight(0.01, 50.0, 3.0, order=2)


def problem_for(q: int) -> InnerLoopProblem:
    return InnerLoopProblem(integral_weight(q, 1.0), ROBUSTNESS)


def assert_exact_structure(result: Design, structure: Structure) -> None:
    coefficients = result.coefficients
    n, k, q = structure.order, structure.relative_degree, structure.internal_model_order
    assert coefficients.order == n
    assert coefficients.numerator.size - 1 == n - k
    # a_i = b_i bit for bit
    assert np.array_equal(coefficients.numerator[: q + 1], coefficients.denominator[: q + 1])
    assert coefficients.has_structure(structure)
    assert np.all(coefficients.poles().real < 0)


def brute_force_optimum(problem: InnerLoopProblem, denominator: np.ndarray,
                        structure: Structure) -> float:
    """max over the single free coefficient b_1 of the verified gamma (dense scan + refine)."""
    def gamma(b1: float) -> float:
        return evaluate(problem, make_q_filter(denominator, [b1], structure)).gamma

    scale = denominator[1]
    values = np.linspace(-2.0 * scale, 2.0 * scale, 401)
    values = values[values != 0.0]
    gammas = np.array([gamma(v) for v in values])
    best = int(np.argmax(gammas))
    result = scipy.optimize.minimize_scalar(
        lambda b: -gamma(b), bounds=(values[max(best - 1, 0)], values[min(best + 1, values.size - 1)]),
        method="bounded", options={"xatol": 1e-10 * scale})
    return max(-result.fun, gammas[best])


def test_brute_force_one_free_coefficient() -> None:
    structure = Structure(2, 1, 0)
    problem = problem_for(0)
    denominator = family_denominator("binomial", 2, 20.0)
    optimum = brute_force_optimum(problem, denominator, structure)
    for method in ("socp", "lmi"):
        result = design(problem, structure, method=method, denominator=denominator)
        assert result.gamma == pytest.approx(optimum, rel=2e-3)
        assert result.gamma <= optimum * (1 + 1e-6)  # cannot beat the enumerated optimum
        assert_exact_structure(result, structure)


@pytest.mark.parametrize("n, k, q", [(3, 1, 0), (4, 2, 0), (4, 2, 1), (5, 2, 2), (6, 3, 1)])
def test_socp_agrees_with_lmi(n: int, k: int, q: int) -> None:
    structure = Structure(n, k, q)
    problem = problem_for(q)
    socp = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0)
    lmi = design(problem, structure, method="lmi", poles="binomial", bandwidth=20.0,
                 warm_start=False)
    assert socp.gamma == pytest.approx(lmi.gamma, rel=3e-3)
    # both are bounded by the other's certified upper bound
    assert socp.gamma <= lmi.bracket.upper * (1 + 1e-6)
    assert lmi.gamma <= socp.bracket.upper * (1 + 1e-6)
    for result in (socp, lmi):
        assert_exact_structure(result, structure)
        assert result.status is Status.CONVERGED


def test_certificate_relation_and_record() -> None:
    structure = Structure(5, 2, 1)
    result = design(problem_for(1), structure, method="socp", poles="butterworth", bandwidth=30.0)
    details = result.details
    assert details.certified
    assert details.gridded_gamma >= result.gamma * (1 - 1e-9) or \
        result.gamma >= details.gridded_gamma * (1 - 1e-3)
    assert result.gamma >= details.gridded_gamma * (1 - 1e-3)
    assert result.claimed_gamma == details.gridded_gamma
    assert details.grid_size < details.base_grid_size
    assert result.bracket.lower == result.gamma
    assert result.bracket.upper >= result.gamma


def test_certificate_catches_a_coarse_grid() -> None:
    structure = Structure(6, 2, 1)
    problem = problem_for(1)
    options = dict(poles="binomial", bandwidth=40.0, grid_points=20, initial_points=20)
    uncertified = design(problem, structure, method="socp", max_refinements=1, **options)
    # on the coarse grid alone the solution violates (29) between grid points
    assert uncertified.claimed_gamma > uncertified.gamma * 1.01
    certified = design(problem, structure, method="socp", **options)
    assert certified.details.n_refinements > 1
    assert certified.details.grid_size > uncertified.details.grid_size
    assert certified.gamma >= certified.claimed_gamma * (1 - 1e-3)
    assert certified.gamma > uncertified.gamma


def test_separate_cone_form_is_recorded_and_verified() -> None:
    structure = Structure(4, 2, 1)
    problem = problem_for(1)
    stacked = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0)
    separate = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0,
                      cone_form="separate")
    assert separate.details.cone_form == "separate"
    # separate cones are a relaxation of the stacked norm: claimed >= stacked optimum,
    # but the verified (stacked) gamma of its filter cannot beat the stacked design
    assert separate.claimed_gamma >= stacked.gamma * (1 - 1e-3)
    assert separate.gamma <= stacked.bracket.upper * (1 + 1e-6)
    assert separate.evaluation.robustness_norm < 1.0


def test_default_search_and_pole_updates_raise_gamma() -> None:
    structure = Structure(3, 2, 0)
    problem = problem_for(0)
    classical = design(problem, Structure(2, 2, 0), method="binomial")
    result = design(problem, structure, method="socp", families=("binomial",), hinf_start=False)
    path = result.details.gamma_path
    assert result.details.pole_source == "bandwidth search"
    assert result.details.hinf_start_gamma is None and result.bracket.upper is None
    assert all(b >= a for a, b in zip(path, path[1:]))
    assert result.gamma >= path[0] * (1 - 1e-3)
    assert result.gamma > classical.gamma
    assert_exact_structure(result, structure)


def test_frequency_data_weights_use_the_data_grid() -> None:
    omega = np.logspace(-2, 4, 300)
    performance = frequency_data_weight(omega, 1.0 / (1j * omega + 0.01))
    robustness = frequency_data_weight(omega, control.frequency_response(ROBUSTNESS, omega).complex.ravel())
    problem = InnerLoopProblem(performance, robustness)
    result = design(problem, Structure(3, 2, 0), method="socp", poles="binomial", bandwidth=20.0)
    assert not result.details.certified
    assert "data frequencies" in result.details.note
    assert not result.evaluation.exact
    assert result.gamma == pytest.approx(result.claimed_gamma, rel=1e-9)


def test_infeasible_poles_raise_with_status() -> None:
    problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.5, 2.0, 3.0))
    with pytest.raises(InfeasibleError, match="no filter of .* has \\|\\|W_TD Q\\|\\|_inf < 1") as info:
        design(problem, Structure(3, 2, 0), method="socp", poles=[-1e4, -1e4, -1e4])
    assert info.value.status is Status.INFEASIBLE
    assert info.value.bracket.upper == 0.0


def test_failed_solves_return_a_bracket() -> None:
    with pytest.raises(SolverError, match="no verified filter") as info:
        design(problem_for(1), Structure(4, 2, 1), method="socp", poles="binomial",
               bandwidth=20.0, solver_max_iterations=1)
    assert info.value.status is Status.STALLED
    assert info.value.bracket is not None and info.value.bracket.lower == 0.0
    # one cone program per grid decides the fixed-pole optimum (max_solves bounds the
    # gamma search that backs it up), so the refinement rounds are what can run out
    limited = design(problem_for(1), Structure(6, 2, 1), method="socp", poles="binomial",
                     bandwidth=40.0, max_refinements=3)
    assert limited.status is not Status.CONVERGED
    assert limited.gamma > 0


def test_search_gamma_closed_form_and_failures() -> None:
    def solve(g: float) -> PeakSolution:  # t*(g) = hypot(0.1, g / 10): optimum 10 sqrt(0.99)
        t = float(np.hypot(0.1, g / 10.0))
        return PeakSolution(g, SolveOutcome.SOLVED, t, t, np.array([max(g, 1.0) / t]), 5, 0.0, "Solved")

    optimum = 10 * math.sqrt(0.99)
    # the filter of a solve achieves g / t, never more than the optimum
    result = search_gamma(solve, lambda y: min(float(y[0]), optimum),
                          GammaSearchSettings(tolerance=1e-6), Deadline(None))
    assert result.converged
    assert result.lower == pytest.approx(10 * math.sqrt(0.99), rel=1e-6)
    assert result.lower <= 10 * math.sqrt(0.99) <= result.upper
    assert result.n_solves <= 8

    def failing(g: float) -> PeakSolution:
        return PeakSolution(g, SolveOutcome.FAILED, math.nan, None, None, 100, 0.0, "NumericalError")

    stalled = search_gamma(failing, lambda y: 1.0, GammaSearchSettings(), Deadline(None))
    assert stalled.status is Status.STALLED and stalled.best is None
    assert "NumericalError" in stalled.outcomes[0]

    def infeasible(g: float) -> PeakSolution:
        return PeakSolution(g, SolveOutcome.SOLVED, 1.5, 1.5, np.zeros(1), 5, 0.0, "Solved")

    none = search_gamma(infeasible, lambda y: 0.0, GammaSearchSettings(), Deadline(None))
    assert none.status is Status.INFEASIBLE and none.upper == 0.0


def test_artefact_split_keeps_the_slow_partial_fractions() -> None:
    """Q = 2e4 / ((s+1)(s+2)(s+1e4)): the slow part is the partial-fraction sum over the
    poles -1 and -2 (residues of Q there); the pole -1e4 is the artefact."""
    from qconvex.convex.hinf_poles import split_artefacts
    from qconvex.qfilter import FilterCoefficients

    roots = (-1.0, -2.0, -1e4)
    gain = -np.prod(roots)
    coefficients = FilterCoefficients([1.0], np.polynomial.polynomial.polyfromroots(roots) / gain)
    a, b, c, artefacts = split_artefacts(coefficients, threshold=100.0)
    assert np.allclose(artefacts, [-1e4], rtol=1e-9)
    w0 = coefficients.frequency_scale
    assert np.allclose(np.sort(np.linalg.eigvals(a).real * w0), [-2.0, -1.0], rtol=1e-9)
    residues = {p: gain / np.prod([p - r for r in roots if r != p]) for p in roots[:2]}
    for omega in (0.1, 1.0, 30.0):
        x = 1j * omega / w0
        slow = (c @ np.linalg.solve(x * np.eye(a.shape[0]) - a, b))[0, 0]
        expected = sum(r / (1j * omega - p) for p, r in residues.items())
        assert slow == pytest.approx(expected, rel=1e-9)


def test_hinf_poles_are_the_fixed_poles_and_bound_the_design() -> None:
    """poles="hinf": the poles are the H-infinity ones (artefacts moved), gamma <= the
    certified H-infinity bound, and the default search starting there does better."""
    from qconvex import hinf_limit
    from qconvex.convex.hinf_poles import hinf_poles
    from qconvex.routes.hinf import HinfRoute

    problem, structure = problem_for(1), Structure(4, 2, 1)
    start = hinf_poles(problem, structure, Deadline(None), synthesise=HinfRoute().solve)
    limit = hinf_limit(problem, 2)
    assert start.upper == pytest.approx(limit.upper, rel=1e-12)
    assert start.limit_gamma == pytest.approx(limit.gamma, rel=1e-12)
    assert start.artefacts and all(abs(p) > start.threshold for p in start.artefacts)
    assert start.reduction == "slow poles + moved" and start.slow_order < structure.order
    result = design(problem, structure, method="socp", poles="hinf")
    assert result.details.pole_source == "hinf" and result.details.n_pole_updates == 0
    assert np.allclose(np.sort_complex(np.asarray(result.details.poles)),
                       np.sort_complex(start.poles), rtol=1e-9)
    assert 0.0 < result.gamma <= result.bracket.upper <= limit.upper
    assert result.details.hinf_start_gamma == result.gamma
    assert "artefact poles above" in result.details.hinf_note
    assert_exact_structure(result, structure)
    searched = design(problem, structure, method="socp")
    assert searched.details.pole_source in ("hinf start", "bandwidth search")
    assert searched.details.hinf_start_gamma == pytest.approx(result.gamma, rel=1e-9)
    assert result.gamma <= searched.gamma <= limit.upper
    assert searched.bracket.upper == limit.upper


def test_default_search_stops_at_the_hinf_limit() -> None:
    """Joint, q = 0, n = 5 = slow order: the H-infinity poles come within the tolerance
    of the certified bound, so neither the families nor the pole updates are run."""
    from qconvex.cases import load_case

    problem = load_case("two_inertia_joint").inner_loop_problem(0)
    result = design(problem, Structure(5, 2, 0), method="socp")
    assert result.details.pole_source == "hinf start"
    assert result.details.scan_bandwidths == () and result.details.n_pole_updates == 0
    assert "bandwidth search skipped" in result.details.hinf_note
    assert result.gamma >= (1.0 - 1e-3) * result.bracket.upper
    with pytest.raises(InfeasibleError, match="the H-infinity poles .* admit no filter"):
        design(problem, Structure(3, 2, 0), method="socp", poles="hinf")


def test_default_search_falls_back_to_the_families() -> None:
    """Frequency-data weights: the H-infinity route needs rational ones, so the default
    search starts from the families' bandwidth search."""
    s = control.tf("s")
    omega = np.logspace(-2, 4, 300)
    performance = integral_weight(1, 1.0) * (s + 0.5) / (s + 5.0)
    problem = InnerLoopProblem(frequency_data_weight(omega, performance(1j * omega)),
                               frequency_data_weight(omega, ROBUSTNESS(1j * omega)))
    result = design(problem, Structure(4, 2, 1), method="socp", pole_updates=0)
    assert result.details.pole_source == "bandwidth search"
    assert result.details.hinf_start_gamma is None
    assert "H-infinity poles unavailable (InvalidWeightError" in result.details.hinf_note
    with pytest.raises(InvalidWeightError, match="needs rational weights"):
        design(problem, Structure(4, 2, 1), method="socp", poles="hinf")


def test_round_trip_keeps_details() -> None:
    result = design(problem_for(1), Structure(4, 2, 1), method="socp", poles="binomial",
                    bandwidth=20.0)
    again = Design.from_dict(result.to_dict())
    assert again.details == result.details
    assert again.gamma == result.gamma


@pytest.mark.parametrize("options, error, match", [
    (dict(poles="chebyshev"), ValueError, "unknown pole family"),
    (dict(families=("nope",)), ValueError, "unknown pole family"),
    (dict(poles=[-1.0, 2.0, -3.0]), InvalidStructureError, "negative real parts"),
    (dict(poles=[-1.0, -2.0]), InvalidStructureError, "needs n = 3 poles"),
    (dict(poles=[-1.0 + 1j, -2.0, -3.0]), InvalidStructureError, "conjugate pairs"),
    (dict(denominator=[1.0, -1.0, 1.0, 1.0]), InvalidStructureError, "must be stable"),
    (dict(denominator=[1.0, 1.0]), InvalidStructureError, "n \\+ 1 = 4"),
    (dict(cone_form="sum"), ValueError, "cone_form must be one of"),
    (dict(trust_radius=1.5), ValueError, "trust_radius"),
    (dict(bandwidth=-1.0), ValueError, "bandwidth must be finite"),
    (dict(tolerance=2.0), ValueError, "tolerance must be in"),
    (dict(pole_updates=-1), ValueError, "pole_updates"),
    (dict(poles="hinf", bandwidth=20.0), ValueError, "not to poles='hinf'"),
    (dict(hinf_start="yes"), ValueError, "hinf_start must be True or False"),
])
def test_option_errors(options: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        design(problem_for(0), Structure(3, 2, 0), method="socp", **options)


def test_the_old_name_of_the_cone_form_is_accepted_with_a_warning() -> None:
    """``formulation=`` meant the SOCP's cone form before it was renamed ``cone_form=``
    (``formulation`` is the closed-loop keyword "direct" | "sufficient")."""
    structure, problem = Structure(4, 2, 1), problem_for(1)
    with pytest.warns(DeprecationWarning, match=r"formulation=\.\.\.\) is deprecated: the option is now cone_form="):
        old = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0,
                     formulation="separate")
    new = design(problem, structure, method="socp", poles="binomial", bandwidth=20.0,
                 cone_form="separate")
    assert old.details.cone_form == "separate" and old.gamma == new.gamma
    with pytest.raises(TypeError, match="got both formulation= and cone_form="):
        design(problem, structure, method="socp", formulation="separate", cone_form="separate")


def test_scaled_filter_round_trip_is_exact() -> None:
    structure = Structure(4, 2, 1)
    denominator = family_denominator("bessel", 4, 300.0)
    scaled = ScaledFilter.from_denominator(denominator, structure, free_numerator=[2e-3])
    rebuilt = scaled.coefficients()
    assert np.array_equal(rebuilt.numerator[:2], rebuilt.denominator[:2])
    assert rebuilt.numerator[2] == pytest.approx(2e-3, rel=1e-14)
    assert rebuilt.denominator == pytest.approx(denominator, rel=1e-14)


def test_given_poles_with_the_bound_binding_at_infinite_frequency_verify() -> None:
    """The poles of a verified design, given back, give a verified design.

    These are the poles of an earlier default design of the two-inertia joint,
    Omega(5, 2, 1) (gamma 1456.78).  Its optimum at these poles has |W_TD Q| binding
    at infinite frequency; the fixed-pole design used to cut it only a decade beyond
    its grid, where the solver put |W_TD Q| = 1 - 4.8e-10 while the limit was
    1 + 3.6e-9, and it stopped with no verified filter.  The far cut closes the gap.
    The figure is checked against a fresh evaluation, and the bound near infinite
    frequency by |W_TD Q| at 1e12 rad/s.
    """
    case = load_case("two_inertia_joint")
    problem = case.inner_loop_problem(1)
    poles = (-698.4267559241019 + 574.3821072493907j, -698.4267559241019 - 574.3821072493907j,
             -161.27760644555792 + 0j, -34.9940618238061 + 31.93218240378092j,
             -34.9940618238061 - 31.93218240378092j)
    structure = Structure(5, 2, 1)
    result = design(problem, structure, method="socp", poles=poles)
    assert_exact_structure(result, structure)
    check = evaluate(problem, result.q_filter)
    assert result.gamma == pytest.approx(check.gamma, rel=1e-8)
    # within the default gridded tolerance of the pole search's own design
    assert result.gamma >= 0.998 * 1456.78
    assert check.robustness_norm < 1.0
    top = np.abs(stacked_responses(problem, result.coefficients, np.array([1e12]))[1][0])
    assert top < 1.0

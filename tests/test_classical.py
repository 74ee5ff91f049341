"""The classical routes (binomial, Butterworth, Bessel) tuned by bandwidth."""

from __future__ import annotations

import math
import time

import control
import numpy as np
import pytest

import qconvex.routes.classical as classical_module
from qconvex.cases import load_case
from qconvex import (
    InfeasibleError,
    InnerLoopProblem,
    InvalidStructureError,
    Status,
    Structure,
    TimeLimitError,
    classical_filter,
    design,
    evaluate,
    integral_weight,
    makeweight,
)
from qconvex.routes.classical import BesselRoute, BinomialRoute, ButterworthRoute, ClassicalDetails

ROBUST = makeweight(0.01, 100.0, 4.0)


def problem_for(q: int) -> InnerLoopProblem:
    return InnerLoopProblem(integral_weight(q, 10.0), ROBUST)


def scan(family: str, structure: Structure, problem, bandwidths) -> np.ndarray:
    return np.array([evaluate(problem, classical_filter(family, structure, w)).gamma for w in bandwidths])


@pytest.mark.parametrize(
    ("family", "structure"),
    [("binomial", Structure(3, 3, 0)), ("butterworth", Structure(3, 2, 1)), ("bessel", Structure(4, 2, 2))],
    ids=str,
)
def test_tuned_gamma_beats_a_brute_force_bandwidth_scan(family: str, structure: Structure) -> None:
    """Coarse scan over four decades (independent of the route's range), then a fine one."""
    problem = problem_for(structure.internal_model_order)
    coarse = np.logspace(0, 4, 81)
    gammas = scan(family, structure, problem, coarse)
    best = int(np.argmax(gammas))
    assert 0 < best < coarse.size - 1 and gammas[best] > 0
    fine = np.logspace(np.log10(coarse[best - 1]), np.log10(coarse[best + 1]), 41)
    fine_gammas = scan(family, structure, problem, fine)
    scan_best, scan_bandwidth = float(fine_gammas.max()), float(fine[np.argmax(fine_gammas)])
    result = design(problem, structure, method=family)
    assert result.status is Status.CONVERGED
    assert result.gamma >= scan_best * (1 - 1e-9)
    step = fine[1] / fine[0]
    assert scan_bandwidth / step <= result.details.bandwidth <= scan_bandwidth * step
    # the reported gamma is the evaluation of the reported bandwidth's filter
    direct = evaluate(problem, classical_filter(family, structure, result.details.bandwidth))
    assert result.gamma == direct.gamma
    assert result.gamma == max(result.details.scan_gammas)
    assert result.claimed_gamma is None and result.bracket.lower == result.gamma
    assert result.statistics.n_solves == len(result.details.scan_bandwidths)


def test_fixed_bandwidth_skips_the_search() -> None:
    problem = problem_for(1)
    structure = Structure(3, 2, 1)
    result = design(problem, structure, method="butterworth", bandwidth=42.0)
    f = classical_filter("butterworth", structure, 42.0)
    assert result.details.bandwidth == 42.0 and result.details.bandwidth_range == (42.0, 42.0)
    assert result.statistics.n_solves == 1 and result.statistics.n_iterations == 1
    assert result.status is Status.CONVERGED and "fixed bandwidth" in result.statistics.message
    np.testing.assert_array_equal(result.coefficients.denominator, f.denominator)
    np.testing.assert_array_equal(result.coefficients.numerator, f.numerator)
    assert result.gamma == evaluate(problem, f).gamma


def test_fixed_infeasible_bandwidth_is_reported() -> None:
    with pytest.raises(InfeasibleError, match=r"returned a filter that fails verification: .*>= 1") as caught:
        design(problem_for(0), Structure(2, 2, 0), method="binomial", bandwidth=1e4)
    assert caught.value.status is Status.INFEASIBLE and caught.value.statistics is not None


def test_bandwidth_range_is_honoured() -> None:
    """The optimum (about 81 rad/s) lies above the range: the edge is returned, no shift."""
    problem = problem_for(1)
    structure = Structure(3, 2, 1)
    result = design(problem, structure, method="binomial", bandwidth_range=(5.0, 20.0))
    assert result.details.bandwidth_range == (5.0, 20.0)
    assert 5.0 <= result.details.bandwidth <= 20.0
    assert result.details.bandwidth == pytest.approx(20.0, rel=1e-4)
    assert min(result.details.scan_bandwidths) >= 5.0 * (1 - 1e-12)
    assert max(result.details.scan_bandwidths) <= 20.0 * (1 + 1e-12)
    free = design(problem, structure, method="binomial")
    assert free.gamma > result.gamma


def test_default_range_moves_outward_when_the_best_point_is_on_its_edge() -> None:
    """W_C = 1/s, W_TD = 0.5, Q = w/(s + w): gamma = w sqrt(3)/2 grows without bound.

    The default range [10^-0.5, 10^0.5] (range_decades = 0.5 around the 1 rad/s
    crossover) is moved up by half its span three times: [10, 100] rad/s.
    """
    problem = InnerLoopProblem(integral_weight(0, 1.0), control.tf([0.5], [1.0]))
    result = design(problem, Structure(1, 1, 0), method="binomial", range_decades=0.5)
    low, high = result.details.bandwidth_range
    assert low == pytest.approx(10.0, rel=1e-9) and high == pytest.approx(100.0, rel=1e-9)
    assert result.details.bandwidth == pytest.approx(100.0, rel=1e-5)
    assert result.gamma == pytest.approx(result.details.bandwidth * math.sqrt(3) / 2, rel=1e-7)
    no_shift = design(problem, Structure(1, 1, 0), method="binomial", range_decades=0.5, max_range_shifts=0)
    assert no_shift.details.bandwidth_range[1] == pytest.approx(10**0.5, rel=1e-9)


def test_max_evaluations_gives_iteration_limit() -> None:
    """The budget binds in the refinement (the screened scan evaluates few points)."""
    problem = problem_for(0)
    result = design(problem, Structure(2, 2, 0), method="bessel", scan_points=5, max_evaluations=5)
    assert result.status is Status.ITERATION_LIMIT
    assert result.statistics.n_solves == 5
    assert "max_evaluations=5" in result.statistics.message or "refinement stopped" in result.statistics.message
    assert result.gamma > 0
    generous = design(problem, Structure(2, 2, 0), method="bessel", scan_points=5, max_evaluations=200)
    assert generous.status is Status.CONVERGED and generous.statistics.n_solves <= 200
    assert generous.gamma >= result.gamma * (1 - 1e-12)


def test_time_limit_stops_the_search_with_the_best_so_far(monkeypatch) -> None:
    """Each evaluation is slowed to 5 ms, the limit is 60 ms: the scan cannot finish."""
    original = classical_module.candidate_gamma

    def slow(problem, q_filter):
        time.sleep(0.005)
        return original(problem, q_filter)

    monkeypatch.setattr(classical_module, "candidate_gamma", slow)
    problem = problem_for(0)
    start = time.perf_counter()
    result = design(problem, Structure(2, 2, 0), method="binomial", time_limit=0.06)
    assert time.perf_counter() - start < 2.0
    assert result.status is Status.TIME_LIMIT
    assert "time limit of 0.06 s reached" in result.statistics.message
    assert 1 <= result.statistics.n_solves < 41
    assert result.gamma > 0 and result.gamma == max(result.details.scan_gammas)


def test_time_limit_before_any_evaluation_is_a_time_limit_error() -> None:
    """Before the fix: InfeasibleError('found no feasible bandwidth'), though nothing was tried."""
    with pytest.raises(TimeLimitError, match=r"ran out of time after 0 evaluation\(s\) without a feasible "
                                             r"bandwidth .*raise time_limit") as caught:
        design(problem_for(0), Structure(2, 2, 0), method="butterworth", time_limit=1e-9)
    assert caught.value.status is Status.TIME_LIMIT
    assert caught.value.statistics is not None and caught.value.statistics.status is Status.TIME_LIMIT
    assert isinstance(caught.value, TimeoutError)


def test_fixed_bandwidth_with_expired_deadline() -> None:
    """Before the fix the internal DeadlineExpired escaped from design()."""
    with pytest.raises(TimeLimitError, match=r"the binomial filter was not evaluated: time limit"):
        design(problem_for(0), Structure(2, 2, 0), method="binomial", bandwidth=10.0, time_limit=1e-9)


@pytest.mark.parametrize("method", ["binomial", "butterworth", "bessel"])
@pytest.mark.parametrize("structure", [Structure(3, 1, 0), Structure(4, 2, 1), Structure(5, 2, 2)], ids=str)
def test_structure_without_n_equal_k_plus_q_is_rejected(method: str, structure: Structure) -> None:
    with pytest.raises(InvalidStructureError, match=rf"the {method} Q-filter fits only structures with n = k \+ q"):
        design(problem_for(structure.internal_model_order), structure, method=method)


def test_family_that_cannot_meet_the_bound_is_infeasible() -> None:
    """|Q| of the q = 1 binomial filter peaks at 1.299 for every bandwidth; 0.8 * 1.299 > 1."""
    problem = InnerLoopProblem(integral_weight(1, 10.0), control.tf([0.8], [1.0]))
    with pytest.raises(InfeasibleError, match=r"no bandwidth in .* gives the binomial filter "
                                              r"Omega\(n=3, k=2, q=1\) \|\|W_TD Q\|\|_inf < 1") as caught:
        design(problem, Structure(3, 2, 1), method="binomial")
    assert caught.value.status is Status.INFEASIBLE
    assert caught.value.statistics is not None and caught.value.statistics.status is Status.INFEASIBLE
    # the q = 0 binomial filter never exceeds 1, so it is feasible there
    assert design(InnerLoopProblem(integral_weight(0, 10.0), control.tf([0.8], [1.0])),
                  Structure(3, 3, 0), method="binomial").gamma > 0


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"bandwidth": -1.0}, r"bandwidth must be finite and > 0 rad/s, got -1\.0"),
        ({"bandwidth": math.nan}, r"bandwidth must be finite and > 0"),
        ({"bandwidth_range": (10.0, 1.0)}, r"bandwidth_range must be \(low, high\) with 0 < low < high"),
        ({"bandwidth_range": (0.0, 1.0)}, r"bandwidth_range must be"),
        ({"bandwidth_range": (1.0, math.inf)}, r"bandwidth_range must be"),
        ({"scan_points": 2}, r"scan_points must be >= 3, got 2"),
        ({"tolerance": 0.0}, r"tolerance must be in \(0, 1\)"),
        ({"tolerance": 1.5}, r"tolerance must be in \(0, 1\)"),
        ({"max_evaluations": 10}, r"max_evaluations=10 must be >= scan_points=41"),
        ({"time_limit": -1.0}, r"time_limit must be a positive number of seconds or None, got -1\.0"),
        ({"time_limit": 0}, r"time_limit must be a positive number"),
        ({"time_limit": True}, r"time_limit must be a positive number"),
    ],
)
def test_route_options_are_validated(options, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        design(problem_for(0), Structure(2, 2, 0), method="binomial", **options)


def test_routes_and_details() -> None:
    assert (BinomialRoute.name, ButterworthRoute.name, BesselRoute.name) == ("binomial", "butterworth", "bessel")
    assert BinomialRoute().time_limit == 60.0 and BinomialRoute().scan_points == 41
    result = design(problem_for(0), Structure(2, 2, 0), method="butterworth")
    details = result.details
    assert isinstance(details, ClassicalDetails) and details.family == "butterworth"
    assert list(details.scan_bandwidths) == sorted(details.scan_bandwidths)
    assert len(details.scan_bandwidths) == len(details.scan_gammas)
    rows = dict(details.rows())
    assert "scan bandwidths" not in rows and rows["family"] == "butterworth"
    assert float(rows["bandwidth"]) == pytest.approx(details.bandwidth, rel=1e-5)
    for bandwidth, gamma in list(zip(details.scan_bandwidths, details.scan_gammas))[::15]:
        f = classical_filter("butterworth", Structure(2, 2, 0), bandwidth)
        assert evaluate(problem_for(0), f).gamma == gamma


@pytest.mark.parametrize("family, q", [("binomial", 0), ("butterworth", 1), ("bessel", 2)])
def test_screened_scan_gives_the_full_scans_design(monkeypatch, family: str, q: int) -> None:
    """Leaving out scan points whose upper bound is below the best verified gamma
    changes nothing: the same bandwidth and gamma bit for bit as evaluating every
    scan point, with fewer evaluations; every left-out point's verified gamma is
    indeed below the best (checked by evaluating it)."""
    problem = load_case("hdd_fpw").inner_loop_problem(q)
    structure = Structure(2 + q, 2, q)
    screened = design(problem, structure, method=family)
    evaluated = set(screened.details.scan_bandwidths)
    monkeypatch.setattr(classical_module._BandwidthSearch, "screened_scan",
                        lambda self, grid: np.array([self.gamma(x) for x in grid]))
    full = design(problem, structure, method=family)
    assert screened.gamma == full.gamma
    assert screened.details.bandwidth == full.details.bandwidth
    assert screened.statistics.n_solves < full.statistics.n_solves
    left_out = [(b, g) for b, g in zip(full.details.scan_bandwidths, full.details.scan_gammas)
                if b not in evaluated]
    assert left_out and all(g < screened.gamma for _, g in left_out)

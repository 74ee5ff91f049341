"""Sampled designs through qconvex.design: brute force, the Ts -> 0 limit, the API, errors."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
import scipy.optimize

from qconvex import (
    InnerLoopProblem,
    Structure,
    design,
    evaluate,
    family_denominator,
    integral_weight,
    makeweight,
)
from qconvex.errors import InvalidGridError, InvalidStructureError, InvalidWeightError
from qconvex.sampled import (
    SampledDesign,
    SampledEvaluation,
    SampledProblem,
    discrete_integral_weight,
    evaluate_sampled,
    make_delta_filter,
    tustin_weight,
)

W_C = integral_weight(0, 5.0)
W_TD = makeweight(0.01, 300.0, 4.0)
TINY = Structure(3, 2, 0)          # one free numerator coefficient, b_1


def tustin_problem(ts: float, performance=W_C, robustness=W_TD) -> SampledProblem:
    return SampledProblem(tustin_weight(performance, ts), tustin_weight(robustness, ts), ts)


def test_socp_matches_brute_force_on_a_one_parameter_case():
    ts = 1e-3
    problem = tustin_problem(ts)
    den = family_denominator("binomial", 3, 300.0)

    def gamma(b1: float) -> float:
        return evaluate_sampled(problem, make_delta_filter(den, [b1], TINY, ts)).gamma

    scan = np.linspace(-3 * den[1], 3 * den[1], 120)   # even: b_1 = 0 (k would be 3) is skipped
    values = [gamma(b) for b in scan]
    best = int(np.argmax(values))
    refined = scipy.optimize.minimize_scalar(
        lambda b: -gamma(b), bounds=(scan[best - 1], scan[best + 1]), method="bounded",
        options={"xatol": 1e-10 * den[1]})
    brute = -refined.fun
    result = design(problem, TINY, method="socp", poles="binomial", bandwidth=300.0, tolerance=1e-5)
    assert result.gamma == pytest.approx(brute, rel=2e-5)
    assert result.gamma <= brute * (1 + 1e-6)            # brute force is the true optimum here
    # gamma(b_1) is flat near its maximum (4e-6 in gamma for 1e-3 in b_1): the argmax
    # is known to a few 1e-3 only
    assert result.delta_filter.numerator[1] == pytest.approx(refined.x, rel=1e-2)
    assert result.details.certified and result.evaluation.exact


def test_sampled_designs_approach_the_continuous_design_as_ts_shrinks():
    continuous = design(InnerLoopProblem(W_C, W_TD), TINY, method="socp", poles="binomial", bandwidth=300.0)
    gaps = []
    for ts in (1e-3, 1e-4, 1e-5):
        sampled = design(tustin_problem(ts), TINY, method="socp", poles="binomial", bandwidth=300.0)
        gaps.append(abs(sampled.gamma / continuous.gamma - 1.0))
        # the delta coefficients approach the continuous ones
        np.testing.assert_allclose(sampled.delta_filter.denominator, continuous.coefficients.denominator,
                                   rtol=1e-12)
    assert gaps[0] > 5 * gaps[1] > 25 * gaps[2]
    assert gaps[2] < 5e-3


def test_design_returns_a_verified_discrete_design():
    ts = 1e-3
    problem = tustin_problem(ts)
    result = design(problem, Structure(4, 2, 0), method="socp", poles="binomial", bandwidth=400.0)
    assert isinstance(result, SampledDesign) and isinstance(result.evaluation, SampledEvaluation)
    assert result.is_discrete and result.sampling_time == ts and result.q_filter.dt == ts
    assert result.delta_filter.has_structure(Structure(4, 2, 0))
    assert result.coefficients is result.delta_filter
    assert "discrete, Ts = 0.001 s" in result.summary() and "Ts=0.001" in repr(result)
    # qconvex.evaluate recognises the problem; the z-domain filter gives the same gamma
    again = evaluate(problem, result.q_filter)
    assert isinstance(again, SampledEvaluation)
    assert again.gamma == pytest.approx(result.gamma, rel=1e-7)
    assert result.sensitivity.dt == ts
    # continuous designs say they are continuous
    continuous = design(InnerLoopProblem(W_C, W_TD), Structure(2, 2, 0), method="binomial")
    assert not continuous.is_discrete and continuous.sampling_time is None


def test_classical_sampled_design_beats_a_bandwidth_scan():
    ts = 1e-3
    problem = tustin_problem(ts)
    structure = Structure(2, 2, 0)
    result = design(problem, structure, method="binomial")
    scan = max(evaluate_sampled(problem, make_delta_filter(
        family_denominator("binomial", 2, b), [], structure, ts)).gamma for b in np.geomspace(30, 3000, 60))
    assert result.gamma >= scan * (1 - 1e-3)
    assert result.details.bandwidth < 2 / ts         # a stable delta-binomial


def test_pole_updates_keep_the_filter_stable_and_improve_gamma():
    ts = 1e-3
    problem = tustin_problem(ts)
    fixed = design(problem, Structure(4, 2, 0), method="socp", poles="binomial", bandwidth=400.0)
    updated = design(problem, Structure(4, 2, 0), method="socp", poles="binomial", bandwidth=400.0,
                     pole_updates=3)
    assert updated.delta_filter.is_stable
    assert updated.gamma >= fixed.gamma * (1 - 1e-9)


def test_json_round_trip_is_bit_exact():
    ts = 1e-3
    result = design(tustin_problem(ts), TINY, method="socp", poles="binomial", bandwidth=300.0)
    back = SampledDesign.from_dict(json.loads(result.to_json()))
    assert back.delta_filter.numerator.tolist() == result.delta_filter.numerator.tolist()
    assert back.delta_filter.denominator.tolist() == result.delta_filter.denominator.tolist()
    assert back.gamma == result.gamma and back.sampling_time == ts and back.q_filter.dt == ts
    assert back.problem.performance_weight.sampling_time == ts
    assert back.problem.performance_weight.zeros.tolist() == result.problem.performance_weight.zeros.tolist()
    assert evaluate_sampled(back.problem, back.delta_filter).gamma == pytest.approx(result.gamma, rel=1e-12)
    with pytest.raises(ValueError, match="not a qconvex sampled design"):
        SampledDesign.from_dict({"format": "qconvex.design", "version": 1})


def test_grid_only_design_is_marked_uncertified():
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(0, 5.0, ts), W_TD, ts, grid_points=300)
    result = design(problem, TINY, method="socp", poles="binomial", bandwidth=300.0)
    assert not result.evaluation.exact and not result.details.certified
    back = SampledDesign.from_dict(result.to_dict())
    assert np.array_equal(back.problem.data_frequencies(), problem.data_frequencies())
    # the default search, pole updates included (their stability rows need no weight values)
    searched = design(problem, TINY, method="socp", pole_updates=2, scan_points=5)
    assert searched.delta_filter.is_stable and not searched.evaluation.exact
    assert searched.details.n_pole_updates == 2
    path = searched.details.gamma_path
    assert all(b > a for a, b in zip(path, path[1:])) and searched.gamma == pytest.approx(path[-1], rel=1e-9)


def test_plot_stays_below_nyquist():
    ts = 1e-3
    result = design(tustin_problem(ts), Structure(2, 2, 0), method="binomial")
    figure = result.plot()
    line = figure.axes[0].get_lines()[1]
    assert np.max(line.get_xdata()) <= math.pi / ts
    with pytest.raises(InvalidGridError, match="above the Nyquist"):
        result.plot(frequencies=[1.0, 1e5])


# -- errors ------------------------------------------------------------------------------


@pytest.mark.parametrize("method, options", [("lmi", {"poles": "binomial", "bandwidth": 300.0}),
                                             ("hinf", {})])
def test_grid_only_problems_refuse_the_grid_free_methods(method, options):
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(0, 5.0, ts), W_TD, ts, grid_points=300)
    with pytest.raises(InvalidWeightError, match="rational"):
        design(problem, TINY, method=method, **options)


def test_the_sampled_hinf_start_is_the_default():
    problem = tustin_problem(1e-3)
    result = design(problem, TINY, method="socp", pole_updates=0)
    assert result.details.hinf_start_gamma is not None and "H-infinity Q" in result.details.hinf_note
    # the certified bound of the sampled limit bounds the searched design
    assert result.bracket.upper is not None and result.gamma <= result.bracket.upper
    fixed = design(problem, TINY, method="socp", poles="hinf")
    assert fixed.details.pole_source == "hinf" and fixed.delta_filter.is_stable
    families = design(problem, TINY, method="socp", pole_updates=0, hinf_start=False)
    assert families.details.pole_source == "bandwidth search" and not families.details.hinf_note


def test_unknown_options_and_methods():
    with pytest.raises(TypeError, match="unknown option"):
        design(tustin_problem(1e-3), TINY, method="socp", sampling_time=1e-3)
    with pytest.raises(ValueError, match="unknown method 'nonsense'"):
        design(tustin_problem(1e-3), TINY, method="nonsense")


def test_fixed_poles_outside_the_delta_disc_are_rejected():
    ts = 1e-3
    with pytest.raises(InvalidStructureError, match=r"\|z\| >= 1"):
        design(tustin_problem(ts), TINY, method="socp", poles=[-3000.0, -3000.0, -3000.0])
    with pytest.raises(InvalidStructureError, match=r"\|z\| >= 1"):
        design(tustin_problem(ts), TINY, method="socp", denominator=[1.0, 3 / 2500.0, 3 / 2500.0**2, 1 / 2500.0**3])


def test_grid_above_nyquist_is_rejected():
    ts = 1e-3
    with pytest.raises(InvalidGridError, match="above the Nyquist"):
        design(tustin_problem(ts), TINY, method="socp", poles="binomial", bandwidth=300.0,
               grid=tuple(np.logspace(-3, 4, 400)))


def test_structure_must_fit_the_integrators():
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(1, 5.0, ts), tustin_weight(W_TD, ts), ts)
    with pytest.raises(InvalidStructureError, match="integrators at z = 1"):
        design(problem, TINY, method="socp")


def test_design_sampled_type_errors():
    from qconvex.sampled import design_sampled

    with pytest.raises(TypeError, match="SampledProblem"):
        design_sampled(InnerLoopProblem(W_C, W_TD), TINY, "socp")
    with pytest.raises(TypeError, match="Structure"):
        design_sampled(tustin_problem(1e-3), (3, 2, 0), "socp")


def test_discrete_weights_with_another_sampling_time_are_rejected_by_design():
    from qconvex.errors import InvalidWeightError

    with pytest.raises(InvalidWeightError, match="dt = 0.002"):
        SampledProblem(tustin_weight(W_C, 2e-3), tustin_weight(W_TD, 1e-3), 1e-3)
    weight = control.tf([1.0], [1.0, -0.5], 1e-3)
    problem = SampledProblem(discrete_integral_weight(0, 1.0, 1e-3), 0.1 * weight / weight.dcgain(), 1e-3)
    assert problem.robustness.sampling_time == 1e-3

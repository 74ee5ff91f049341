"""Extreme inputs (issue 7, item 2): a verified design or a typed error naming the input.

Frequency ranges from 1e-6 to 1e9 rad/s, weight gains of 1e-8 and 1e8, nearly
cancelling poles and zeros, regularisations lambda from 1e-8 to 1 and orders at the
top of the range.  Every gamma is checked against the dense-grid oracle of
``conftest.py`` (an upper bound on the true gamma: a certified gamma must lie below
it, and close to it), and every failure is a :class:`qconvex.QconvexError` whose
message names what failed.  Behind every certified figure stands the exact
pointwise cross-check of :func:`qconvex.evaluate` (a norm contradicted by a value
its row attains is a SolverError, never a reported figure); searches skip such
candidates (:func:`qconvex.evaluation.candidate_gamma`).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

import qconvex
import qconvex.evaluation as evaluation_module
from qconvex import (
    InnerLoopProblem,
    SolverError,
    Structure,
    classical_filter,
    design,
    evaluate,
    gridded_gamma,
    integral_weight,
    makeweight,
)
from qconvex.norms import NormResult, hinf_norm

s = control.tf("s")

#: Relative gap allowed between a certified gamma and the dense-grid upper bound.
GRID_GAP = 1e-6
#: Relative excess of a certified gamma over the dense grid allowed by the accuracy
#: of the norms (the evaluator's bracket tolerance; measured: 4.5e-9 for the rows of
#: a weight with gain 1e8 whose balanced realisation still has ||A|| = 1e8).
NORM_ACCURACY = evaluation_module.GAMMA_TOLERANCE


def _assert_verified(problem, q_filter, gamma, oracle, low, high):
    """gamma is certified (below the dense grid) and tight (within GRID_GAP of it)."""
    reference = oracle.dense_gamma(problem, q_filter, low, high, points=20_000).gamma
    assert math.isfinite(gamma) and gamma > 0.0
    assert gamma <= reference * (1.0 + NORM_ACCURACY)
    assert gamma >= reference * (1.0 - GRID_GAP)


# ---------------------------------------------------------------------------
# Regressions of the norm computation (each failed before its fix)
# ---------------------------------------------------------------------------


def test_row_with_poles_over_sixteen_decades_is_verified(oracle):
    # W_TD's pole at 3.9e13 rad/s and the filter's at 1e-3 rad/s: AB13DD took the
    # slow poles for poles on the axis and returned inf; the peak check then built
    # a Hamiltonian of NaNs (numpy LinAlgError).  Now the level-set fallback of
    # hinf_norm gives the verified figure (FAILURES.md #1, #2).
    problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 1e13, 4.0))
    q_filter = classical_filter("binomial", Structure(2, 2, 0), 1e-3)
    result = evaluate(problem, q_filter)
    _assert_verified(problem, q_filter, result.gamma, oracle, 1e-8, 1e2)
    assert result.robustness_norm == pytest.approx(0.01, rel=1e-9)


def test_large_output_gain_is_normalised_before_ab13dd(oracle):
    # (w_c / (s + 1e-8))^3 at a filter scale of 3.7e-8 rad/s: a row with |C| ~ 1e22
    # for which AB13DD (with its own equilibration) returned an infinite norm
    problem = InnerLoopProblem(integral_weight(2, 1.0, 1e-8), makeweight(0.01, 100.0, 4.0))
    q_filter = classical_filter("butterworth", Structure(4, 2, 2), 3.7e-8)
    result = evaluate(problem, q_filter)
    _assert_verified(problem, q_filter, result.gamma, oracle, 1e-12, 1e-3)


def test_huge_feedthrough_weight_does_not_inflate_the_certified_gamma(oracle):
    # makeweight(0.01, 100, 1e8): gain 1e8 up to a pole at 1e10 rad/s.  The cascade
    # realisation of W_TD Q had ||A|| = 1e16; AB13DD missed the peak of the stacked
    # rows and the evaluator certified gamma = 2224.9 where the rows give 2166.9
    problem = InnerLoopProblem(integral_weight(1, 1.0), makeweight(0.01, 100.0, 1e8))
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 81.7006365258729)
    result = evaluate(problem, q_filter)
    _assert_verified(problem, q_filter, result.gamma, oracle, 1e-4, 1e6)
    assert result.robustness_norm == pytest.approx(
        np.abs(qconvex.stacked_responses(problem, q_filter, np.logspace(1, 3, 20001))[1]).max(),
        rel=1e-8)


def test_regularisation_far_below_the_filter_is_resolved(oracle):
    # lambda = 1e-8 rad/s against a filter at 1e5 rad/s (1e-13 of its scale): AB13DD
    # took the pole at -lambda for one on the imaginary axis (infinite norm)
    problem = InnerLoopProblem(integral_weight(0, 1.0, 1e-8), makeweight(0.01, 100.0, 4.0))
    q_filter = classical_filter("binomial", Structure(2, 2, 0), 1e5)
    result = evaluate(problem, q_filter)
    exact = evaluate(InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 100.0, 4.0)),
                     q_filter)
    assert result.performance_norm == pytest.approx(exact.performance_norm, rel=1e-10)
    assert result.robustness_norm >= 1.0 and result.gamma == 0.0


def test_a_norm_contradicted_by_an_exact_value_is_an_error(monkeypatch):
    # the safety net: a stacked norm 1 % too low must not become a certified gamma (it
    # is below the gains the stacked rows attain at the sampled frequencies, or it
    # would certify a gamma above their pointwise bound)
    problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 100.0, 4.0))
    q_filter = classical_filter("butterworth", Structure(2, 2, 0), 60.0)  # binds at 37.9 rad/s

    def low_stacked_norm(system, **options):
        result = hinf_norm(system, **options)
        return NormResult(result.value * 0.99, result.peak_frequency) if system.c.shape[0] == 2 \
            else result

    monkeypatch.setattr(evaluation_module, "hinf_norm", low_stacked_norm)
    with pytest.raises(SolverError, match=r"inconsistent: (the certified gamma .* exceeds|the "
                                          r"stacked rows .* above their computed norm)"):
        evaluate(problem, q_filter)


# ---------------------------------------------------------------------------
# The supported range, end to end
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e-6, 1e9])
def test_frequency_scale_changes_nothing(scale):
    # (29) is invariant under s -> s / scale: every realisation is frequency-scaled
    def gamma_at(factor, method, structure):
        problem = InnerLoopProblem(integral_weight(1, factor), makeweight(0.01, 100.0 * factor, 4.0))
        return design(problem, structure, method).gamma

    # exact methods to 1e-6; the socp search to its gamma tolerance (1e-3 by default:
    # its grid and pole search see the rounding of the scaled weights)
    for method, structure, rel in (("binomial", Structure(3, 2, 1), 1e-6),
                                   ("hinf", Structure(4, 2, 1), 1e-6),
                                   ("socp", Structure(4, 2, 1), 1e-3)):
        assert gamma_at(scale, method, structure) == pytest.approx(
            gamma_at(1.0, method, structure), rel=rel)


@pytest.mark.parametrize("gain", [1e-8, 1e8])
def test_performance_weight_gain_scales_gamma(gain):
    # gamma of (29) is inversely proportional to the gain of W_C
    def problem(factor):
        return InnerLoopProblem(factor * integral_weight(1, 1.0), makeweight(0.01, 100.0, 4.0))

    structure = Structure(3, 2, 1)
    reference = design(problem(1.0), structure, "binomial").gamma
    assert design(problem(gain), structure, "binomial").gamma * gain == pytest.approx(reference, rel=1e-6)


@pytest.mark.parametrize("dc_gain, high_gain", [(1e-8, 4.0), (0.01, 1e8)])
def test_extreme_robustness_weight_gains_are_verified(dc_gain, high_gain, oracle):
    problem = InnerLoopProblem(integral_weight(1, 1.0), makeweight(dc_gain, 100.0, high_gain))
    result = design(problem, Structure(3, 2, 1), "binomial")
    _assert_verified(problem, result.q_filter, result.gamma, oracle, 1e-4, 1e6)


@pytest.mark.parametrize("regularisation", [1e-8, 1e-6, 1e-2, 1.0])
def test_regularisation_range_is_verified(regularisation, oracle):
    problem = InnerLoopProblem(integral_weight(2, 1.0, regularisation), makeweight(0.01, 100.0, 4.0))
    result = design(problem, Structure(4, 2, 2), "binomial")
    _assert_verified(problem, result.q_filter, result.gamma, oracle, 1e-10, 1e6)


@pytest.mark.parametrize("delta", [1e-4, 1e-8, 1e-12])
def test_nearly_cancelling_pole_and_zero_change_gamma_by_their_distance(delta):
    base = makeweight(0.01, 100.0, 4.0)
    structure = Structure(3, 2, 1)
    reference = design(InnerLoopProblem(integral_weight(1, 1.0), base), structure, "binomial").gamma
    for weight_c, weight_td in (
        (integral_weight(1, 1.0), base * (s + 10.0 * (1.0 + delta)) / (s + 10.0)),
        (integral_weight(1, 1.0) * (s + 0.1 * (1.0 + delta)) / (s + 0.1), base),
        (integral_weight(1, 1.0), base * (s**2 + 0.02 * s + 100.0 * (1.0 + delta))
         / (s**2 + 0.02 * s + 100.0)),
    ):
        gamma = design(InnerLoopProblem(weight_c, weight_td), structure, "binomial").gamma
        assert gamma == pytest.approx(reference, rel=10.0 * delta + 1e-7)


@pytest.mark.parametrize("family", ["binomial", "butterworth", "bessel"])
def test_high_order_classical_filters_are_verified(family, oracle):
    problem = InnerLoopProblem(integral_weight(1, 1.0), makeweight(0.01, 100.0, 4.0, order=2))
    q_filter = classical_filter(family, Structure(40, 39, 1), 30.0 if family == "binomial" else 5.0)
    result = evaluate(problem, q_filter)
    _assert_verified(problem, q_filter, result.gamma, oracle, 1e-3, 1e5)


def test_results_are_never_nan():
    problem = InnerLoopProblem(integral_weight(0, 1.0, 1e-8), makeweight(1e-8, 100.0, 1e8))
    result = design(problem, Structure(2, 2, 0), "binomial")
    evaluation = result.evaluation
    for value in (result.gamma, evaluation.gamma_upper, evaluation.robustness_norm,
                  evaluation.performance_norm, evaluation.sensitivity_peak, evaluation.q_peak):
        assert math.isfinite(value)
    assert gridded_gamma(problem, result.q_filter, np.logspace(-10, 12, 2001)) >= result.gamma


def test_a_wrong_norm_on_an_ill_conditioned_row_is_caught_not_reported():
    # W_TD with a gain range of 1e16 (zero at 1e-6, pole at 1e10 rad/s) and a filter at
    # 1e-9 rad/s: W_TD's DC gain 1e-8 is D + C (-A)^-1 B with D = 1e8, lost to
    # cancellation.  AB13DD and the level-set check both said ||W_TD Q|| = 5e-12
    # where |W_TD Q(0)| = 1e-8 (3.2e-12 at 6.3e-10 rad/s in the scan of the test
    # below); the evaluator returned that figure.  Now the exact
    # pointwise cross-check of evaluate() turns it into a SolverError.
    problem = InnerLoopProblem(integral_weight(0, 1.0, 1e-8), makeweight(1e-8, 100.0, 1e8))
    q_filter = classical_filter("binomial", Structure(2, 2, 0), 1e-9)
    with pytest.raises(SolverError, match=r"inconsistent: \|W_TD Q\| = 1e-08 at 0 rad/s exceeds"):
        evaluate(problem, q_filter)


def test_a_scan_skips_unverifiable_candidates_and_returns_the_verified_optimum(oracle):
    # the same weights: the binomial scan meets unverifiable candidates at tiny
    # bandwidths (SolverError above) and must still return the verified optimum
    problem = InnerLoopProblem(integral_weight(0, 1.0, 1e-8), makeweight(1e-8, 100.0, 1e8))
    result = design(problem, Structure(2, 2, 0), "binomial")
    _assert_verified(problem, result.q_filter, result.gamma, oracle, 1e-3, 1e6)


def test_a_pole_computed_as_zero_does_not_break_the_peak_check(oracle):
    # lambda = 1e-8 rad/s in the q = 1 performance row at a filter scale near 60 rad/s:
    # eigvals of the cascade gave |p| = 0 for the pole at -lambda and the sampling
    # grid of the peak check took log10(0) (ValueError: math domain error)
    problem = InnerLoopProblem(integral_weight(0, 1.0, 1e-8), makeweight(1e-6, 100.0, 1e6))
    result = design(problem, Structure(3, 2, 1), "binomial")
    _assert_verified(problem, result.q_filter, result.gamma, oracle, 1e-3, 1e6)


#: The Q(delta) a time-limited sampled SOCP scan returned on a random problem of the
#: thorough property profile (Omega(8, 2, 1), eight poles at 9.12e-5 rad/s), exact.
_CLUSTERED_NUMERATOR = ['0x1.0000000000000p+0', '0x1.b718f9c21d600p+15', '0x1.af8fc873054a9p+29',
                        '0x1.a3607a86f057ep+43', '0x1.4644adeca9ec4p+56', '0x1.19687c1feb6f5p+69',
                        '0x1.0c08e52695e4ap+72']
_CLUSTERED_DENOMINATOR = ['0x1.0000000000000p+0', '0x1.b718f9c21d600p+15', '0x1.78935583c4682p+30',
                          '0x1.a31900ec6f05ep+44', '0x1.49cf47a0814dep+58', '0x1.776bd4586aa02p+71',
                          '0x1.2e2ceb721b443p+84', '0x1.3ba00e522ca55p+96', '0x1.49ac71fcdbe0cp+107']


def _second_order(numerator, denominator):
    """((s/wz)^2 + 2 zz s/wz + 1) / ((s/wp)^2 + 2 zp s/wp + 1), as in tests/properties."""
    def factor(pair):
        return [1.0] if pair is None else [1.0 / pair[0] ** 2, 2 * pair[1] / pair[0], 1.0]
    return control.tf(factor(numerator), factor(denominator))


def test_a_missed_basin_of_the_pointwise_gamma_is_caught():
    # eight nearly coincident poles: the norm machinery certified gamma = 0.00190393
    # (0.0019113 with OpenBLAS's Haswell kernels) while the rows give 0.00190371 at
    # 9.67e-5 rad/s.  The cross-check's samples lay in the other basin of the pointwise
    # gamma (0.0019152 at 5.3e-5 rad/s) and refined only there, so the too-high figure
    # was reported.  It now refines every basin within 5 % of the best: whatever the
    # norm machinery computes on this realisation (it depends on the BLAS kernel), the
    # evaluation either reports a gamma at or below the deeper basin's minimum, or
    # raises a SolverError naming that minimum.
    import re

    from qconvex.qfilter import FilterCoefficients
    from qconvex.sampled import DeltaFilter, SampledProblem, evaluate_sampled, tustin_weight
    from qconvex.sampled import sampled_stacked_responses

    ts, corner = 0.14427023950489973, 6.823386941416693e-06
    weight_c = integral_weight(0, 0.025118864315095794) * _second_order(
        (2.5118864315095792, 0.05), (0.0004355118736855683, 0.7))
    weight_td = (0.00017338039977541375 * _second_order((corner, 0.3), None) * (s / corner + 1)
                 / (s / 0.0002377503991441414 + 1) / (s / 251.18864315095792 + 1) ** 2)
    problem = SampledProblem(tustin_weight(weight_c, ts), tustin_weight(weight_td, ts), ts)
    q_filter = DeltaFilter(FilterCoefficients(
        np.array([float.fromhex(x) for x in _CLUSTERED_NUMERATOR]),
        np.array([float.fromhex(x) for x in _CLUSTERED_DENOMINATOR])), ts)
    # the pointwise gamma of (29), sampled densely over both basins: an upper bound on
    # the true gamma at every sample, and within 1e-6 of the deeper minimum here
    omega = np.logspace(-5.0, -3.0, 400_001)
    rows = sampled_stacked_responses(problem, q_filter, omega)
    a, b = np.abs(rows[0]), np.abs(rows[1])
    pointwise = np.where(b < 1.0, np.sqrt(1.0 - b**2) / a, 0.0)
    deepest = float(pointwise.min())
    assert 9.0e-5 < omega[int(np.argmin(pointwise))] < 1.0e-4    # the basin the old check missed
    try:
        result = evaluate_sampled(problem, q_filter)
    except SolverError as error:
        found = re.search(r"certified gamma ([0-9.e+-]+) exceeds ([0-9.e+-]+), the gamma of \(29\) "
                          r"at ([0-9.e+-]+) rad/s", str(error))
        assert found, str(error)
        certified, bound, where = (float(value) for value in found.groups())
        assert certified > bound
        assert bound == pytest.approx(deepest, rel=1e-6)
        assert 9.0e-5 < where < 1.0e-4
    else:
        assert result.gamma <= deepest * (1 + 1e-9)

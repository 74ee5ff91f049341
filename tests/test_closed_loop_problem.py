"""The closed-loop problem (20): rows, precondition, exact evaluation, derived weights.

Reference loop (worked by hand): Pn = 1/s^2, C = (20 s + 100) / (s/200 + 1), so

    L  = 200 (20 s + 100) / (s^2 (s + 200)),
    S0 = s^2 (s + 200) / chi,   T0 = 200 (20 s + 100) / chi,
    chi = s^3 + 200 s^2 + 4000 s + 20000,

W_T = 0.05 (s/10 + 1) / (s/2000 + 1) and W_SD = 1/s^2 (q = 1), so W_SD S0 =
(s + 200) / chi: the two integrators of W_SD cancel the two of L exactly and
W_SD S0 (0) = 200 / 20000 = 0.01.  The independent references are python-control's
own frequency responses, the closed-loop analysis module (state-space
realisations of T and T0, norms by AB13DD) and the dense-grid oracle of
``closed_loop_oracle``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (
    ClosedLoopEvaluation,
    ClosedLoopProblem,
    InfeasibleError,
    InvalidGridError,
    InvalidStructureError,
    InvalidWeightError,
    Structure,
    UnstableLoopError,
    check_performance_weight,
    check_robustness_weight,
    classical_filter,
    evaluate,
    gridded_gamma,
    inner_loop_bound,
    integral_weight,
    robust_stability_norm,
    stacked_responses,
)
from qconvex.closed_loop import evaluate_closed_loop, nominal_loop_poles
from qconvex.convex.frequency_data import affine_rows, apply_step
from qconvex.convex.parametrization import ScaledFilter
from closed_loop_oracle import dense_gamma_20
from qconvex.closed_loop import low_frequency_slope
from qconvex.closed_loop import certify_performance_weight, certify_robustness_weight

s = control.tf("s")

PN = 1 / s**2
C = (20 * s + 100) / (s / 200 + 1)
W_T = 0.05 * (s / 10 + 1) / (s / 2000 + 1)
CHI = [1.0, 200.0, 4000.0, 20000.0]  # descending


def hand_problem(q: int = 1, **options) -> ClosedLoopProblem:
    return ClosedLoopProblem(PN, C, W_T, integral_weight(q, 1.0), **options)


# ---------------------------------------------------------------------------
# rows
# ---------------------------------------------------------------------------


def test_rows_match_the_closed_forms():
    problem = hand_problem()
    omega = np.logspace(-5, 5, 41)
    x = 1j * omega
    chi = np.polyval(CHI, x)
    s0 = x**2 * (x + 200) / chi
    t0 = 200 * (20 * x + 100) / chi
    rows = problem.rows
    w_t = W_T(x)
    np.testing.assert_allclose(rows.performance.response(omega), (x + 200) / chi, rtol=1e-12)
    np.testing.assert_allclose(rows.robustness.response(omega), w_t * s0, rtol=1e-12)
    np.testing.assert_allclose(rows.offset.response(omega), w_t * t0, rtol=1e-12)
    # exact cancellation: W_SD S0 (0) = 0.01, no integrator left, zeros of S0 at 0
    assert rows.performance.integrators == 0
    assert abs(rows.performance.response(np.array([0.0]))[0] - 0.01) < 1e-15
    assert np.count_nonzero(rows.robustness.zeros == 0) == 2
    assert problem.loop_integrators == 2 and problem.nominal_relative_degree == 2
    np.testing.assert_allclose(np.sort_complex(problem.outer_closed_loop_poles),
                               np.sort_complex(np.roots(CHI)), rtol=1e-12)


def test_integrators_left_over_after_those_of_the_loop():
    problem = hand_problem(q=2)  # W_SD = 1/s^3, L has two integrators
    assert problem.rows.performance.integrators == 1
    problem.check_structure(Structure(4, 2, 2))
    problem.check_structure(Structure(3, 2, 0))  # one integrator left: q + 1 = 1 suffices
    single = ClosedLoopProblem(1 / s, control.tf(5.0, 1), 0.05 * (s / 10 + 1) / (s / 2000 + 1),
                               integral_weight(2, 1.0))
    assert single.rows.performance.integrators == 2
    with pytest.raises(InvalidStructureError,
                       match=r"W_SD has 2 integrators at s = 0 that L does not cancel, but "
                             r"Omega\(n=2, k=1, q=0\) gives 1 - Q only q \+ 1 = 1"):
        single.check_structure(Structure(2, 1, 0))


def test_loop_gain_and_crossover():
    problem = hand_problem()
    omega = np.logspace(-2, 4, 13)
    np.testing.assert_allclose(problem.loop_gain(omega), PN(1j * omega) * C(1j * omega), rtol=1e-12)
    crossover = problem.crossover_frequency()
    assert abs(abs(PN(1j * crossover) * C(1j * crossover)) - 1.0) < 1e-3


# ---------------------------------------------------------------------------
# precondition and admissibility
# ---------------------------------------------------------------------------


def test_precondition_matches_the_closed_loop_module_and_a_dense_grid():
    problem = hand_problem()
    reference = robust_stability_norm(PN, C, None, W_T)
    assert problem.precondition.holds and problem.precondition.exact
    assert abs(problem.precondition.norm - reference.nominal_norm) < 1e-9 * reference.nominal_norm
    omega = np.logspace(-3, 6, 200001)
    x = 1j * omega
    grid = np.max(np.abs(W_T(x) * 200 * (20 * x + 100) / np.polyval(CHI, x)))
    assert grid <= problem.precondition.norm * (1 + 1e-9)
    assert grid >= problem.precondition.norm * (1 - 1e-6)


def test_failing_precondition_raises_clearly_and_can_be_waived():
    big = 12.0 * W_T
    with pytest.raises(InfeasibleError,
                       match=r"precondition of section 2\.3 fails: \|\|W_T T0\|\|_inf = 1\.2\d* >= 1 at "
                             r"[\d.]+ rad/s, so E\(w\) = \|W_T\^-1 \(1 \+ L\)\| - \|L\| <= 0 there"):
        ClosedLoopProblem(PN, C, big, integral_weight(1, 1.0))
    waived = ClosedLoopProblem(PN, C, big, integral_weight(1, 1.0), require_precondition=False)
    assert not waived.precondition.holds
    assert abs(waived.precondition.norm - 12 * hand_problem().precondition.norm) < 1e-8
    with pytest.raises(InfeasibleError, match=r"no W_TD satisfies \(23\)"):
        waived.derive_weights(kind="data")


def test_unstable_outer_loop_raises():
    with pytest.raises(UnstableLoopError, match=r"the outer loop is not stable: 1 \+ Pn C has a "
                                                r"closed-loop pole at"):
        ClosedLoopProblem(PN, control.tf(5.0, 1), W_T, integral_weight(1, 1.0))


def test_cancelled_integrator_is_a_hidden_unstable_mode():
    with pytest.raises(UnstableLoopError, match=r"a zero at s = 0 of Pn or C cancels an integrator "
                                                r"of the other: the outer loop has a hidden mode"):
        ClosedLoopProblem(PN, s * C / (s / 500 + 1), W_T, integral_weight(1, 1.0))


def test_nominal_loop_poles_are_q_twice_and_the_outer_loop():
    problem = hand_problem()
    q_filter = classical_filter("butterworth", Structure(3, 2, 1), 50.0)  # simple poles
    poles = nominal_loop_poles(problem, q_filter)
    expected = np.concatenate([q_filter.poles(), q_filter.poles(), np.roots(CHI)])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), rtol=1e-9)
    # the state-space interconnection has the same poles (double ones to ~sqrt(eps))
    actual = problem.loop(q_filter).poles()
    assert actual.size == expected.size
    distance = np.abs(actual[:, None] - expected[None, :]) / np.abs(expected)[None, :]
    assert np.max(np.min(distance, axis=0)) < 1e-6 and np.max(np.min(distance, axis=1)) < 1e-6


def test_non_minimum_phase_nominal_plant_raises():
    with pytest.raises(InvalidStructureError, match=r"nominal_plant Pn is not minimum phase: zero at 5"):
        ClosedLoopProblem((1 - s / 5) / s**2, C, W_T, integral_weight(1, 1.0))


def test_uncertainty_weight_growing_faster_than_t0_decays_raises():
    with pytest.raises(InvalidWeightError, match=r"W_T grows like s\^3 but L = Pn C has relative "
                                                 r"degree 2: W_T T0 is improper"):
        ClosedLoopProblem(PN, C, 1e-6 * (s / 10 + 1) ** 3, integral_weight(1, 1.0))


def test_invalid_inputs_raise():
    with pytest.raises(InvalidWeightError, match=r"uncertainty_weight W_T has 1 pole\(s\) at s = 0"):
        ClosedLoopProblem(PN, C, 1 / s, integral_weight(1, 1.0))
    with pytest.raises(InvalidStructureError, match=r"controller C must be a python-control"):
        ClosedLoopProblem(PN, "pid", W_T, integral_weight(1, 1.0))
    with pytest.raises(InvalidStructureError, match=r"controller C is improper"):
        ClosedLoopProblem(PN, 20 * s + 100, W_T, integral_weight(1, 1.0))


def test_check_structure_errors():
    problem = hand_problem()
    with pytest.raises(InvalidStructureError, match=r"Pn has relative degree 2 but Omega\(n=3, k=1, "
                                                    r"q=1\) has k=1: Pn\^-1 Q is improper"):
        problem.check_structure(Structure(3, 1, 1))
    grow = ClosedLoopProblem(1 / s, 5 / (s / 100 + 1), 1e-3 * (s / 10 + 1) ** 2,
                             integral_weight(0, 1.0))
    grow.check_structure(Structure(3, 2, 0))
    with pytest.raises(InvalidStructureError, match=r"W_T grows like s\^2 but Omega\(n=2, k=1, q=0\) "
                                                    r"has relative degree k=1: W_T T = W_T \(L \+ Q\) / "
                                                    r"\(1 \+ L\) is improper"):
        grow.check_structure(Structure(2, 1, 0))
    low = ClosedLoopProblem(1 / (s + 1), control.tf(1.0, 1), 1.2 / (s / 0.01 + 1) + 0 * s,
                            integral_weight(0, 1.0), require_precondition=False)
    with pytest.raises(InfeasibleError, match=r"\|W_T\(0\)\| = 1\.2 >= 1, but T\(0\) = 1 for every Q"):
        low.check_structure(Structure(2, 1, 0))


# ---------------------------------------------------------------------------
# evaluation of (20)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("structure, bandwidth", [(Structure(3, 2, 1), 20.0), (Structure(3, 2, 1), 150.0),
                                                  (Structure(2, 2, 0), 60.0)])
def test_evaluation_against_dense_grid_and_closed_loop_norm(structure, bandwidth):
    q = structure.internal_model_order
    problem = hand_problem(q)
    q_filter = classical_filter("binomial", structure, bandwidth)
    result = evaluate_closed_loop(problem, q_filter)
    grid_gamma, grid_norm = dense_gamma_20(problem, q_filter)
    assert result.feasible and result.exact and result.internally_stable
    assert result.gamma <= grid_gamma * (1 + 1e-9)        # certified: below every point
    assert result.gamma >= grid_gamma * (1 - 1e-6)
    assert result.gamma_upper >= result.gamma
    reference = robust_stability_norm(PN, C, q_filter, W_T)
    assert abs(result.robust_stability_norm - reference.norm) < 1e-8 * reference.norm
    assert result.robustly_stable == reference.robustly_stable
    assert abs(result.nominal_norm - reference.nominal_norm) < 1e-8


def test_evaluate_dispatches_on_the_problem_type():
    problem = hand_problem()
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 50.0)
    result = evaluate(problem, q_filter)
    assert isinstance(result, ClosedLoopEvaluation)
    assert result.gamma == evaluate_closed_loop(problem, q_filter).gamma
    assert result.gamma == problem.evaluate(q_filter).gamma
    assert "gamma of (20) (verified)" in result.summary()
    with pytest.raises(TypeError, match=r"problem must be an InnerLoopProblem, a ClosedLoopProblem"):
        evaluate(object(), q_filter)


def test_robustness_failure_gives_gamma_zero_with_the_reason():
    problem = hand_problem()
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 1000.0)
    result = evaluate_closed_loop(problem, q_filter)
    _, grid_norm = dense_gamma_20(problem, q_filter)
    assert result.gamma == 0.0 and not result.feasible and not result.robustly_stable
    assert result.internally_stable
    assert grid_norm <= result.robust_stability_norm * (1 + 1e-9)
    assert grid_norm >= result.robust_stability_norm * (1 - 1e-6)
    assert "||W_T T||_inf = 5.07" in result.message and "no gamma satisfies (20)" in result.message
    # a biproper C and Q Pn^-1 with feedthroughs 4e3 and 3e6 (the interconnection's
    # algebraic loop is resolved after balancing); the nominal loop's poles are those
    # of Q (twice) and of 1 + L, Pn having no zeros
    expected = max(np.max(q_filter.poles().real), np.max(np.roots(CHI).real))
    assert abs(result.spectral_abscissa - expected) < 1e-9 * abs(expected)


def test_unstable_filter_makes_the_loop_unstable():
    problem = hand_problem()
    unstable = control.tf([3.0, 1.0], [1.0, -0.1, 3.0, 1.0])  # a_i = b_i, i <= 1; poles Re > 0
    result = evaluate_closed_loop(problem, unstable)
    assert result.gamma == 0.0 and not result.internally_stable and result.stability_verified
    assert result.spectral_abscissa > 0
    assert "the loop with DOB is not internally stable" in result.message


def test_filter_below_the_relative_degree_of_pn_raises():
    with pytest.raises(InvalidStructureError, match=r"Q has relative degree 1 but Pn has relative "
                                                    r"degree 2: Pn\^-1 Q is improper"):
        evaluate_closed_loop(hand_problem(), classical_filter("binomial", Structure(2, 1, 1), 10.0))


# ---------------------------------------------------------------------------
# frequency-response data
# ---------------------------------------------------------------------------


def frd(system, omega):
    return control.frd(system(1j * omega), omega)


def test_frequency_data_rows_equal_the_model_rows_at_the_data():
    omega = np.logspace(-3, 5, 400)
    model = hand_problem()
    data = ClosedLoopProblem(frd(PN, omega), frd(C, omega), frd(W_T, omega), integral_weight(1, 1.0))
    assert data.is_frequency_data and not data.precondition.exact
    for name in ("performance", "robustness", "offset"):
        np.testing.assert_allclose(getattr(data.rows, name).response(omega),
                                   getattr(model.rows, name).response(omega), rtol=1e-9)
    assert data.precondition.norm <= model.precondition.norm * (1 + 1e-9)
    assert data.precondition.norm >= model.precondition.norm * (1 - 1e-3)
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 50.0)
    result = evaluate_closed_loop(data, q_filter)
    assert not result.exact and not result.stability_verified
    assert "outer loop's internal stability is assumed" in result.message
    assert abs(result.gamma - gridded_gamma(model.rows, q_filter, omega)) < 1e-8 * result.gamma
    np.testing.assert_allclose(data.loop_gain(omega[:5]), model.loop_gain(omega[:5]), rtol=1e-12)
    with pytest.raises(InvalidStructureError, match=r"the loop in state space .* needs rational Pn and C"):
        data.loop(q_filter)


def test_frequency_data_on_different_grids_raises():
    omega = np.logspace(-3, 5, 400)
    with pytest.raises(InvalidGridError, match=r"nominal_plant Pn and uncertainty_weight W_T are "
                                               r"frequency-response data on different grids"):
        ClosedLoopProblem(frd(PN, omega), C, frd(W_T, omega[:-1]), integral_weight(1, 1.0))


def test_frequency_data_precondition_failure_names_the_data_frequency():
    omega = np.logspace(-3, 5, 400)
    with pytest.raises(InfeasibleError, match=r"\|\|W_T T0\|\|_inf = 1\.2\d* >= 1 at [\d.]+ rad/s"):
        ClosedLoopProblem(frd(PN, omega), C, 12 * W_T, integral_weight(1, 1.0))


# ---------------------------------------------------------------------------
# derived weights (23), (27)
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rational_weights():
    return hand_problem().derive_weights(robustness_order=2, points=200)


def test_rational_weights_satisfy_23_and_27_on_continuous_frequency(rational_weights):
    derived = rational_weights
    assert derived.kind == "rational" and derived.certified
    w_td, w_c = derived.problem.robustness_weight, derived.problem.performance_weight
    # independent certificates (recomputed from the returned weights) with the margin
    assert certify_robustness_weight(PN, C, W_T, w_td, margin=0.1 * (1 - 1e-6)).proven
    assert certify_performance_weight(PN, C, integral_weight(1, 1.0), w_c, margin=0.1 * (1 - 1e-6)).proven
    # and a dense grid with the closed-loop module's E(w) and |W_SD / (1 + L)|
    omega = np.logspace(-5, 7, 200001)
    robust = check_robustness_weight(PN, C, W_T, w_td, omega)
    perform = check_performance_weight(PN, C, integral_weight(1, 1.0), w_c, omega)
    assert robust.holds and robust.worst_ratio <= 1 / 1.1 * (1 + 1e-9)
    assert perform.holds and perform.worst_ratio <= 1 / 1.1 * (1 + 1e-9)
    # W_SD S0 = (s + 200) / chi exactly: the fit follows its slopes (the integrators of
    # W_SD cancel those of L, so none; a roll-off of 2) and lies on (1 + margin) |W_SD S0|
    fit = derived.performance_fit
    assert fit.integrators == 0 and fit.order == 3 and fit.excess == -2
    exact = 1.1 * np.abs(np.polyval([1.0, 200.0], 1j * omega) / np.polyval(CHI, 1j * omega))
    ratio = np.abs(w_c(1j * omega)) / exact
    assert ratio.min() >= 1.0 - 1e-9 and ratio.max() <= 1.0 + 1e-3
    assert "certified on continuous frequency" in derived.description


def test_data_weights_are_the_bounds_with_the_margin():
    problem = hand_problem()
    derived = problem.derive_weights(kind="data", margin=0.25, points=300)
    omega = derived.frequencies
    assert derived.kind == "data" and not derived.certified and derived.problem.is_frequency_data
    e = inner_loop_bound(PN, C, W_T, omega)
    w_td = np.abs(derived.problem.robustness.values)
    np.testing.assert_allclose(w_td * e, 1.25, rtol=1e-9)
    loop = PN(1j * omega) * C(1j * omega)
    bound = np.abs(integral_weight(1, 1.0)(1j * omega) / (1 + loop))
    np.testing.assert_allclose(np.abs(derived.problem.performance.values), 1.25 * bound, rtol=1e-9)


def test_derive_weights_errors():
    problem = hand_problem()
    with pytest.raises(ValueError, match=r"kind must be one of \('rational', 'data'\), got 'spline'"):
        problem.derive_weights(kind="spline")
    with pytest.raises(ValueError, match=r"margin must be a finite number >= 0, got -0\.1"):
        problem.derive_weights(kind="data", margin=-0.1)
    with pytest.raises(ValueError, match=r"performance_integrators is for fits to frequency data"):
        problem.derive_weights(performance_integrators=2)
    omega = np.logspace(-3, 5, 50)
    data = ClosedLoopProblem(frd(PN, omega), C, W_T, integral_weight(1, 1.0))
    with pytest.raises(ValueError, match=r"frequencies of a frequency-data problem must be data frequencies"):
        data.derive_weights(kind="data", frequencies=[1.0, 2.0])


def test_low_frequency_slope_reads_the_integrators():
    omega = np.logspace(-3, 2, 100)
    assert low_frequency_slope(omega, np.abs(1 / (1j * omega) ** 2 / (1 + 1j * omega))) == 2
    assert low_frequency_slope(omega, np.abs(1 / (1 + 1j * omega))) == 0


# ---------------------------------------------------------------------------
# the affine rows of (20) used by the direct SOCP
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("free_denominator", [False, True])
def test_affine_rows_of_20_reproduce_the_rows_of_the_stepped_filter(free_denominator):
    """u / rho = W_SD S and v / rho = W_T T of the filter at z (c enters v as c rho)."""
    problem = hand_problem()
    structure = Structure(5, 2, 1)
    current = ScaledFilter.from_denominator(
        classical_filter("binomial", Structure(5, 4, 1), 40.0).denominator, structure, [0.3, -0.02])
    omega = np.logspace(-2, 4, 37)
    rows = affine_rows(problem.rows, current, omega, free_denominator=free_denominator)
    rng = np.random.default_rng(5)
    z = 0.05 * rng.standard_normal(rows.n_variables)
    u, v, rho = rows.values(z)
    stepped = apply_step(current, z, free_denominator).coefficients()
    a, b = stacked_responses(problem.rows, stepped, omega)
    np.testing.assert_allclose(u / rho, a, rtol=1e-9)
    np.testing.assert_allclose(v / rho, b, rtol=1e-9)
    # and b is W_T T of the stepped filter, from python-control's values
    x = 1j * omega
    loop = PN(x) * C(x)
    q_values = np.polyval(stepped.numerator[::-1], x) / np.polyval(stepped.denominator[::-1], x)
    np.testing.assert_allclose(b, W_T(x) * (loop + q_values) / (1 + loop), rtol=1e-9)

"""The exact evaluator against closed forms, dense grids, exact arithmetic and linfnorm.

Notation: A = W_C (1 - Q), B = W_TD Q, x = w^2.  The gamma of (29) is
gamma*^2 = min_w g(w), g = (1 - |B|^2) / |A|^2, when ||B||_inf < 1.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import control
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from qconvex import (
    InnerLoopProblem,
    InvalidStructureError,
    Structure,
    classical_filter,
    evaluate,
    frequency_data_weight,
    gridded_gamma,
    integral_weight,
    makeweight,
    stacked_responses,
)
from qconvex.evaluation import GAMMA_TOLERANCE
from qconvex.families import FAMILIES

s = control.tf("s")
ROBUST = makeweight(0.01, 100.0, 4.0)


def assert_no_nan(evaluation) -> None:
    """No field of an Evaluation is NaN (inf and None are allowed where documented)."""
    for item in dataclasses.fields(evaluation):
        value = getattr(evaluation, item.name)
        if isinstance(value, float):
            assert not math.isnan(value), f"{item.name} is NaN"
    assert "nan" not in evaluation.summary().lower().replace("binding", "")


def assert_certified(evaluation, dense, tolerance: float = 10 * GAMMA_TOLERANCE) -> None:
    """gamma is a lower end: below the dense-grid gamma, and within the tolerance of it."""
    assert evaluation.gamma <= dense.gamma * (1 + 1e-12), (evaluation.gamma, dense.gamma)
    assert evaluation.gamma >= dense.gamma * (1 - tolerance), (evaluation.gamma, dense.gamma)
    assert evaluation.gamma <= evaluation.gamma_upper


# ------------------------------------------------------------------------ closed forms


FIRST_ORDER = [  # (c, p, w): W_TD = c s / (s + p), Q = w / (s + w)
    (0.5, 100.0, 10.0),   # c w < p: binds at w = 0, gamma = w
    (1.5, 1e3, 1e3),      # c w >= p: binds inside the band
    (0.9, 1e-3, 2e-3),
    (1.2, 2.0, 4.0),
    (0.2, 1e6, 3e5),
]


@pytest.mark.parametrize(("c", "p", "w"), FIRST_ORDER)
def test_first_order_closed_form(c: float, p: float, w: float) -> None:
    """W_C = 1/s, W_TD = c s/(s + p), Q = w/(s + w).

    A = 1/(s + w), |B|^2 = c^2 w^2 x / ((x + p^2)(x + w^2)), so with y = x + p^2,
    g = y + K/y + w^2 - p^2 - c^2 w^2, K = (c w p)^2.  If c w >= p the minimum is at
    y = c w p: gamma^2 = w^2 - (c w - p)^2 at w* = sqrt(p (c w - p)); otherwise at
    x = 0: gamma = w.  ||B|| = c w / (p + w) at sqrt(p w); ||A|| = 1/w at 0.
    """
    problem = InnerLoopProblem(1 / s, c * s / (s + p))
    result = evaluate(problem, w / (s + w))
    if c * w >= p:
        gamma, binding = math.sqrt(w**2 - (c * w - p) ** 2), math.sqrt(p * (c * w - p))
    else:
        gamma, binding = w, 0.0
    assert result.feasible and result.stable and result.exact and result.message == ""
    assert result.gamma <= gamma * (1 + 1e-12)
    assert result.gamma == pytest.approx(gamma, rel=GAMMA_TOLERANCE)
    assert result.gamma_upper == pytest.approx(gamma, rel=GAMMA_TOLERANCE)
    assert result.robustness_norm == pytest.approx(c * w / (p + w), rel=1e-10)
    assert result.robustness_peak_frequency == pytest.approx(math.sqrt(p * w), rel=1e-6)
    assert result.performance_norm == pytest.approx(1 / w, rel=1e-10)
    assert result.performance_peak_frequency == pytest.approx(0.0, abs=1e-6 * w)
    # g is flat at its minimum: the binding frequency is known to ~sqrt(tolerance)
    assert result.binding_frequency == pytest.approx(binding, rel=1e-3, abs=1e-3 * w)
    assert result.q_peak == pytest.approx(1.0, rel=1e-10)
    assert result.sensitivity_peak == pytest.approx(1.0, rel=1e-10)
    assert (result.order, result.relative_degree, result.internal_model_order) == (1, 1, 0)
    assert result.structure == Structure(1, 1, 0)
    assert result.spectral_abscissa == pytest.approx(-w)


@pytest.mark.parametrize(("c", "p", "w"), [(2.0, 10.0, 10.0), (3.0, 5.0, 4.0)])
def test_first_order_robustness_bound_violated(c: float, p: float, w: float) -> None:
    """c w / (p + w) >= 1: no gamma; the robustness peak is still reported exactly."""
    result = evaluate(InnerLoopProblem(1 / s, c * s / (s + p)), w / (s + w))
    assert result.gamma == 0.0 and result.gamma_upper == 0.0 and not result.feasible
    assert result.robustness_norm == pytest.approx(c * w / (p + w), rel=1e-10)
    assert "no gamma satisfies (29)" in result.message
    assert_no_nan(result)


def test_docstring_example_of_evaluate() -> None:
    result = evaluate(InnerLoopProblem(1 / s, 0.5 * s / (s + 100)), 10 / (s + 10))
    assert round(result.robustness_norm, 6) == 0.045455


@pytest.mark.parametrize("w", [1e-2, 10.0, 3e4])
@pytest.mark.parametrize("c", [1e-4, 0.5, 0.9])
def test_second_order_closed_form(w: float, c: float) -> None:
    """W_C = 1/s, W_TD = c, Q = w^2 / (s^2 + sqrt(2) w s + w^2) (zeta = 1/sqrt 2).

    With b = 4 zeta^2 w^2 = 2 w^2 and y = x + b, g = y - (b + 2 w^2) + K / y,
    K = 2 w^2 b + w^4 (1 - c^2) = w^4 (5 - c^2).  The minimum y = sqrt(K) >= b gives
    gamma^2 = w^2 (2 sqrt(5 - c^2) - 4) at w*^2 = w^2 (sqrt(5 - c^2) - 2).
    """
    z = 1 / math.sqrt(2)
    problem = InnerLoopProblem(1 / s, control.tf([c], [1.0]))
    result = evaluate(problem, w**2 / (s**2 + 2 * z * w * s + w**2))
    gamma = w * math.sqrt(2 * math.sqrt(5 - c**2) - 4)
    assert result.gamma <= gamma * (1 + 1e-12)
    assert result.gamma == pytest.approx(gamma, rel=GAMMA_TOLERANCE)
    assert result.binding_frequency == pytest.approx(w * math.sqrt(math.sqrt(5 - c**2) - 2), rel=1e-3)
    assert result.robustness_norm == pytest.approx(c, rel=1e-10)  # Butterworth |Q| <= 1 = Q(0)
    assert result.robustness_peak_frequency == pytest.approx(0.0, abs=1e-6 * w)


@pytest.mark.parametrize(("c", "p", "w"), [(0.5, 100.0, 10.0), (0.2, 3.0, 1e3), (0.99, 1.0, 1.0)])
def test_biproper_performance_weight_with_integrator(c: float, p: float, w: float) -> None:
    """W_C = (s + w)/s with Q = w/(s + w): W_C (1 - Q) = 1 at every frequency.

    So gamma = sqrt(1 - ||B||^2) with ||B|| = c w/(p + w) (W_TD = c s/(s + p)).
    Before the fix, evaluate raised "ValueError: improper: 1 zeros but only 0
    poles": W_C without its integrator was realised on its own, and (s + w) alone
    is improper, although the admissible W_C (1 - Q) is biproper.
    """
    problem = InnerLoopProblem((s + w) / s, c * s / (s + p))
    result = evaluate(problem, w / (s + w))
    norm = c * w / (p + w)
    assert result.performance_norm == pytest.approx(1.0, rel=1e-10)
    assert result.robustness_norm == pytest.approx(norm, rel=1e-10)
    assert result.gamma <= math.sqrt(1 - norm**2) * (1 + 1e-12)
    assert result.gamma == pytest.approx(math.sqrt(1 - norm**2), rel=GAMMA_TOLERANCE)
    assert result.binding_frequency == pytest.approx(math.sqrt(p * w), rel=1e-3)


@pytest.mark.parametrize(("c", "a", "w"), [(0.05, 1.0, 10.0), (1e-3, 10.0, 500.0), (0.5, 0.1, 1.9)])
def test_improper_robustness_weight_peaks_at_infinity(c: float, a: float, w: float) -> None:
    """W_TD = c (s + a) (grows like s^k, k = 1), Q = w/(s + w), W_C = 1/s, a < w.

    |B|^2 = c^2 w^2 (x + a^2)/(x + w^2) increases to its supremum c w at w -> inf.
    g = (1 - c^2 w^2) x + w^2 (1 - c^2 a^2) is smallest at x = 0 when c w < 1:
    gamma = w sqrt(1 - c^2 a^2).
    """
    problem = InnerLoopProblem(1 / s, c * (s + a))
    result = evaluate(problem, w / (s + w))
    assert result.robustness_norm == pytest.approx(c * w, rel=1e-10)
    assert result.robustness_peak_frequency == math.inf
    assert result.gamma == pytest.approx(w * math.sqrt(1 - (c * a) ** 2), rel=GAMMA_TOLERANCE)
    assert result.gamma <= w * math.sqrt(1 - (c * a) ** 2) * (1 + 1e-12)
    assert_no_nan(result)


def test_sensitivity_peak_at_infinite_frequency() -> None:
    """W_C = 1 (biproper, no integrator): |W_C (1 - Q)| -> 1 at w -> inf for Q = w/(s + w)."""
    problem = InnerLoopProblem(control.tf([1.0], [1.0]), control.tf([0.6], [1.0]))
    result = evaluate(problem, 10 / (s + 10))
    assert result.performance_norm == pytest.approx(1.0, rel=1e-10)
    assert result.performance_peak_frequency == math.inf
    # g = (1 - 0.36 w^2/(x + w^2)) (x + w^2)/x = 1 + 0.64 w^2 / x: infimum 1 at w -> inf
    assert result.gamma == pytest.approx(1.0, rel=GAMMA_TOLERANCE)
    assert result.gamma <= 1.0 + 1e-12
    assert result.binding_frequency == math.inf


@pytest.mark.parametrize("k", [2, 3])
def test_robustness_weight_growing_like_s_to_the_k(oracle, k: int) -> None:
    robust = 0.01 * (s / 20 + 1) ** k
    problem = InnerLoopProblem(integral_weight(0, 5.0), robust)
    f = classical_filter("binomial", Structure(k, k, 0), 40.0)
    result = evaluate(problem, f)
    dense = oracle.dense_gamma(problem, f, 1e-6, 1e9)
    assert_certified(result, dense)
    # W_TD Q is biproper: its limit at infinity is 0.01 (40/20)^k
    assert result.robustness_norm >= 0.01 * 2.0**k * (1 - 1e-10)
    assert result.robustness_norm == pytest.approx(max(dense.robustness_peak, 0.01 * 2.0**k), rel=1e-6)


# ------------------------------------------------------------------ degenerate filters


@pytest.mark.parametrize(
    "q_filter",
    [1 / (s - 1), 10 / (s**2 - 0.1 * s + 100), (s + 5) / ((s + 1) * (s - 2) * (s + 3)), 1 / (s**2 + 4)],
)
def test_unstable_filter_gives_zero_gamma_and_infinite_norms(q_filter) -> None:
    result = evaluate(InnerLoopProblem(integral_weight(0, 10.0), ROBUST), q_filter)
    assert not result.stable and not result.feasible
    assert result.gamma == 0.0 and result.gamma_upper == 0.0
    assert result.robustness_norm == math.inf and result.performance_norm == math.inf
    assert result.q_peak == math.inf and result.sensitivity_peak == math.inf
    assert result.spectral_abscissa >= -1e-9
    assert "unstable" in result.message
    assert_no_nan(result)
    assert "gamma (verified)" in result.summary() and "feasible=False" in repr(result)


@pytest.mark.parametrize(("integrators", "q"), [(2, 0), (3, 1), (4, 2)])
def test_more_integrators_than_zeros_of_the_sensitivity(integrators: int, q: int) -> None:
    """r > q + 1: W_C (1 - Q) is unbounded at s = 0, gamma = 0 with a message."""
    problem = InnerLoopProblem(integral_weight(integrators - 1, 10.0), ROBUST)
    f = classical_filter("binomial", Structure(q + 1, 1, q), 10.0)
    result = evaluate(problem, f)
    assert result.gamma == 0.0 and not result.feasible
    assert result.performance_norm == math.inf and result.performance_peak_frequency == 0.0
    assert f"W_C has {integrators} integrators but 1 - Q has only {q + 1} zeros at s = 0" in result.message
    assert result.robustness_norm < 1  # the other figures are still computed
    assert_no_nan(result)


def test_filter_equal_to_one_is_rejected() -> None:
    """Q = M/N with M = N: 1 - Q = 0 identically (before the fix: IndexError)."""
    problem = InnerLoopProblem(integral_weight(0, 10.0), ROBUST)
    with pytest.raises(InvalidStructureError, match=r"M = N: Q = 1 and 1 - Q is identically zero"):
        evaluate(problem, control.tf([1.0, 1.0], [1.0, 1.0]))
    with pytest.raises(InvalidStructureError, match=r"1 - Q is identically zero"):
        stacked_responses(problem, control.tf([2.0, 3.0], [2.0, 3.0]), [1.0])


@pytest.mark.parametrize(("excess", "k"), [(2, 1), (3, 2)])
def test_improper_robustness_row_is_rejected(excess: int, k: int) -> None:
    problem = InnerLoopProblem(1 / s, 0.01 * (s + 1) ** excess)
    f = classical_filter("binomial", Structure(k, k, 0), 10.0)
    with pytest.raises(InvalidStructureError,
                       match=rf"W_TD grows like s\^{excess} but the Q-filter has relative degree {k}"):
        evaluate(problem, f)


def test_transfer_function_and_coefficient_inputs_agree() -> None:
    problem = InnerLoopProblem(integral_weight(0, 10.0), ROBUST)
    f = classical_filter("butterworth", Structure(2, 2, 0), 30.0)
    assert evaluate(problem, f) == evaluate(problem, f.to_transfer_function())


def test_statespace_filter_loses_exactness_and_says_so() -> None:
    """A StateSpace Q is converted to a transfer function, which rounds a_0 vs b_0.

    The evaluator must then report the unbounded W_C (1 - Q) (or, if the
    conversion happened to keep a_0 = b_0, the same gamma), never a wrong number.
    """
    problem = InnerLoopProblem(integral_weight(0, 10.0), ROBUST)
    f = classical_filter("butterworth", Structure(2, 2, 0), 30.0)
    exact = evaluate(problem, f)
    converted = evaluate(problem, control.ss(f.to_transfer_function()))
    if converted.internal_model_order >= 0:
        assert converted.gamma == pytest.approx(exact.gamma, rel=1e-6)
    else:
        assert converted.gamma == 0.0 and "1 - Q has only 0 zeros at s = 0" in converted.message
    assert converted.robustness_norm == pytest.approx(exact.robustness_norm, rel=1e-8)


# ----------------------------------------------------------- dense grids, q = 0, 1, 2


DENSE_CASES = [
    (family, Structure(n, n - q, q), lam)
    for q in (0, 1, 2)
    for n in (q + 1, q + 2, q + 3)
    for family in ("binomial", "butterworth")
    for lam in (0.0, 1e-6, 1e-3, 1.0)
    if not (family == "butterworth" and lam == 1e-6)
]


@pytest.mark.parametrize(("family", "structure", "lam"), DENSE_CASES, ids=str)
def test_gamma_against_a_dense_grid(oracle, family: str, structure: Structure, lam: float) -> None:
    """W_C = (10/(s + lambda))^(q+1) (exact integrators for lambda = 0), W_TD = makeweight.

    Before the fix of the W_C (1 - Q) realisation, the regularised weight (8) with
    lambda = 1e-3 and q = 2 gave a "certified" gamma 49 % (n = 4) and 63 % (n = 5)
    above this dense-grid gamma, and 1.2e-8 - 1.8e-8 above it for q = 1.
    """
    q = structure.internal_model_order
    problem = InnerLoopProblem(integral_weight(q, 10.0, lam), ROBUST)
    f = classical_filter(family, structure, 25.0 if family == "binomial" else 15.0)
    result = evaluate(problem, f)
    assert result.feasible, result.message
    dense = oracle.dense_gamma(problem, f, 1e-9, 1e7)
    assert_certified(result, dense)
    assert result.robustness_norm == pytest.approx(dense.robustness_peak, rel=1e-7)
    assert result.robustness_norm >= dense.robustness_peak * (1 - 1e-12)
    omega = np.logspace(-9, 7, 20001)
    assert result.q_peak >= np.abs(f.response(omega)).max() * (1 - 1e-12)
    assert result.sensitivity_peak >= np.abs(f.sensitivity_response(omega)).max() * (1 - 1e-12)


@pytest.mark.parametrize("q", [0, 1, 2])
def test_exact_integrators_versus_regularised_weight(q: int) -> None:
    """|w_c/(jw + lambda)| < |w_c/(jw)|, so gamma(lambda) >= gamma(0), -> gamma(0) as lambda -> 0."""
    f = classical_filter("binomial", Structure(q + 2, 2, q), 30.0)
    exact = evaluate(InnerLoopProblem(integral_weight(q, 10.0), ROBUST), f).gamma
    previous = math.inf
    for lam in (1.0, 1e-2, 1e-4, 1e-6):
        regularised = evaluate(InnerLoopProblem(integral_weight(q, 10.0, lam), ROBUST), f).gamma
        assert regularised >= exact * (1 - 2 * GAMMA_TOLERANCE)
        assert regularised <= previous * (1 + 2 * GAMMA_TOLERANCE)  # decreasing in lambda -> 0
        previous = regularised
    assert previous == pytest.approx(exact, rel=1e-5)


# --------------------------------------------- exact pointwise values at low frequency


@pytest.mark.parametrize(("q", "n"), [(1, 2), (1, 3), (2, 3), (2, 4)])
def test_stacked_responses_agree_with_exact_rational_arithmetic(oracle, q: int, n: int) -> None:
    """At low frequency 1 - Q ~ s^(q+1): the library must not cancel, the naive formula does."""
    weight_c = integral_weight(q, 10.0)
    problem = InnerLoopProblem(weight_c, ROBUST)
    f = classical_filter("binomial", Structure(n, n - q, q), 50.0)
    coefficients_c = (np.asarray(weight_c.num[0][0])[::-1], np.asarray(weight_c.den[0][0])[::-1])
    coefficients_td = (np.asarray(ROBUST.num[0][0])[::-1], np.asarray(ROBUST.den[0][0])[::-1])
    naive_failed = 0
    for omega in (Fraction(1, 10**9), Fraction(1, 10**6), Fraction(1, 10**3), Fraction(3, 2), Fraction(70), Fraction(10**5)):
        exact_a, exact_b = oracle.exact_rows(coefficients_c, coefficients_td, f.numerator, f.denominator, omega)
        a, b = stacked_responses(problem, f, np.array([float(omega)]))
        assert abs(a[0]) == pytest.approx(exact_a, rel=1e-12)
        assert abs(b[0]) == pytest.approx(exact_b, rel=1e-12)
        # the naive 1 - M/N in floating point
        x = 1j * float(omega)
        naive = complex(weight_c(x)) * (1 - np.polyval(f.numerator[::-1], x) / np.polyval(f.denominator[::-1], x))
        if not abs(naive) == pytest.approx(exact_a, rel=1e-6):
            naive_failed += 1
    assert naive_failed >= 2  # at 1e-9 and 1e-6 rad/s the naive formula is wrong


def test_naive_sensitivity_is_wrong_by_orders_of_magnitude_for_q2() -> None:
    f = classical_filter("binomial", Structure(3, 1, 2), 50.0)
    omega = 1e-6
    x = 1j * omega
    naive = 1 - np.polyval(f.numerator[::-1], x) / np.polyval(f.denominator[::-1], x)
    exact = abs(f.denominator[3]) * omega**3  # 1 - Q = a_3 s^3 / N, N(0) = 1
    library = abs(f.sensitivity_response([omega])[0])
    assert library == pytest.approx(exact, rel=1e-10)
    assert abs(naive) == 0.0 or abs(abs(naive) / exact - 1) > 1.0


# --------------------------------------------------- certificate, second method: linfnorm


def stacked_system(gamma: float, q: int, crossover: float, robust, f):
    """[gamma W_C (1 - Q); W_TD Q] built with python-control, integrators cancelled by hand.

    W_C = (w_c / s)^(q+1) and 1 - Q = s^(q+1) R / N, so W_C (1 - Q) = w_c^(q+1) R / N.
    """
    reduced = f.sensitivity_numerator()[q + 1:]
    performance = control.tf(gamma * crossover ** (q + 1) * reduced[::-1], f.denominator[::-1])
    robustness = robust * f.to_transfer_function()
    rows = [control.tf(performance), control.tf(robustness)]
    return control.tf([[rows[0].num[0][0]], [rows[1].num[0][0]]], [[rows[0].den[0][0]], [rows[1].den[0][0]]])


@pytest.mark.parametrize(
    ("family", "structure", "bandwidth"),
    [("binomial", Structure(1, 1, 0), 40.0), ("butterworth", Structure(2, 2, 0), 60.0),
     ("binomial", Structure(3, 2, 1), 30.0), ("bessel", Structure(3, 1, 2), 25.0),
     ("binomial", Structure(4, 2, 2), 25.0)],
    ids=str,
)
def test_gamma_is_certified_by_an_independent_norm(family, structure, bandwidth) -> None:
    q = structure.internal_model_order
    problem = InnerLoopProblem(integral_weight(q, 10.0), ROBUST)
    f = classical_filter(family, structure, bandwidth)
    result = evaluate(problem, f)
    assert result.feasible
    at_gamma, _ = control.linfnorm(stacked_system(result.gamma, q, 10.0, ROBUST, f), tol=1e-12)
    assert at_gamma <= 1.0 + 1e-9
    above, _ = control.linfnorm(stacked_system(result.gamma_upper * (1 + 1e-5), q, 10.0, ROBUST, f), tol=1e-12)
    assert above > 1.0
    # the robustness row alone agrees with linfnorm too
    norm, _ = control.linfnorm(ROBUST * f.to_transfer_function(), tol=1e-12)
    assert result.robustness_norm == pytest.approx(norm, rel=1e-8)


def test_regularised_weight_certified_by_linfnorm() -> None:
    """lambda = 1: W_C (1 - Q) has no cancellation to do, python-control realises it directly."""
    for q, structure in ((1, Structure(3, 2, 1)), (2, Structure(4, 2, 2))):
        weight_c = integral_weight(q, 10.0, 1.0)
        problem = InnerLoopProblem(weight_c, ROBUST)
        f = classical_filter("binomial", structure, 30.0)
        result = evaluate(problem, f)
        for gamma, inside in ((result.gamma, True), (result.gamma_upper * (1 + 1e-5), False)):
            top = control.tf(gamma * weight_c * f.sensitivity_transfer_function())
            bottom = control.tf(ROBUST * f.to_transfer_function())
            stacked = control.tf([[top.num[0][0]], [bottom.num[0][0]]], [[top.den[0][0]], [bottom.den[0][0]]])
            norm, _ = control.linfnorm(stacked, tol=1e-12)
            assert (norm <= 1 + 1e-9) if inside else (norm > 1.0)


def test_one_iteration_still_gives_a_certified_lower_bound(oracle) -> None:
    problem = InnerLoopProblem(integral_weight(1, 10.0), makeweight(0.05, 60.0, 4.0))
    f = classical_filter("binomial", Structure(3, 2, 1), 45.0)
    dense = oracle.dense_gamma(problem, f, 1e-6, 1e7)
    full = evaluate(problem, f)
    short = evaluate(problem, f, max_iterations=1)
    assert short.gamma <= dense.gamma * (1 + 1e-12)
    assert short.gamma <= full.gamma * (1 + 1e-12)
    assert short.gamma_upper >= full.gamma * (1 - 1e-12)
    if short.gamma_upper - short.gamma > max(GAMMA_TOLERANCE, 1e-6) * short.gamma_upper:
        assert "gamma certified within [" in short.message
    assert full.message == ""  # a closed bracket carries no note
    loose = evaluate(problem, f, tolerance=1e-3)
    assert loose.gamma <= dense.gamma * (1 + 1e-12)
    assert loose.gamma >= dense.gamma * (1 - 2e-3)


# ----------------------------------------------------------------- gridded gamma, data


def test_gridded_gamma_is_an_upper_bound() -> None:
    problem = InnerLoopProblem(integral_weight(1, 10.0), ROBUST)
    f = classical_filter("butterworth", Structure(3, 2, 1), 50.0)
    exact = evaluate(problem, f).gamma
    for grid in (np.logspace(-3, 5, 50), np.logspace(-3, 5, 5000), np.array([0.5, 120.0])):
        assert gridded_gamma(problem, f, grid) >= exact * (1 - 1e-12)
    assert gridded_gamma(problem, f, np.logspace(-3, 5, 20000)) == pytest.approx(exact, rel=1e-4)
    infeasible = InnerLoopProblem(integral_weight(1, 10.0), makeweight(0.9, 100.0, 4.0))
    assert gridded_gamma(infeasible, f, np.logspace(-3, 5, 500)) == 0.0


def test_frequency_data_weights_are_evaluated_on_their_frequencies() -> None:
    omega = np.logspace(-2, 5, 400)
    data = frequency_data_weight(omega, ROBUST(1j * omega))
    rational = InnerLoopProblem(integral_weight(0, 10.0), ROBUST)
    problem = InnerLoopProblem(integral_weight(0, 10.0), data)
    f = classical_filter("binomial", Structure(2, 2, 0), 30.0)
    result = evaluate(problem, f)
    assert not result.exact and result.feasible
    assert "data frequencies" in result.message
    assert result.gamma == result.gamma_upper == gridded_gamma(rational, f, omega)
    assert result.gamma >= evaluate(rational, f).gamma * (1 - 1e-12)
    a, b = stacked_responses(problem, f, omega)
    assert result.robustness_norm == np.abs(b).max()
    assert result.performance_norm == np.abs(a).max()
    assert result.binding_frequency in omega
    assert_no_nan(result)


# --------------------------------------------------------------- hypothesis properties


decade = st.floats(-3.0, 3.0, allow_nan=False)


@st.composite
def random_problem(draw):
    """Stable first/second-order shaped weights with corners over several decades."""
    q = draw(st.integers(0, 2))
    k = draw(st.integers(1, 3))
    crossover = 10.0 ** draw(decade)
    lam = draw(st.sampled_from([0.0, 0.0, 1e-4, 1e-2, 0.3])) * crossover
    performance = integral_weight(q, crossover, lam)
    shape = draw(st.sampled_from(["none", "first", "second"]))
    corners = []
    if shape == "first":
        zero, pole = crossover * 10.0 ** draw(decade), crossover * 10.0 ** draw(decade)
        corners += [zero, pole]
        performance = performance * control.tf([1 / zero, 1.0], [1 / pole, 1.0])
    elif shape == "second":
        wz, wp = crossover * 10.0 ** draw(decade), crossover * 10.0 ** draw(decade)
        corners += [wz, wp]
        zz, zp = draw(st.floats(0.05, 1.0)), draw(st.floats(0.1, 1.0))
        performance = performance * control.tf([1 / wz**2, 2 * zz / wz, 1.0], [1 / wp**2, 2 * zp / wp, 1.0])
    robust_crossover = crossover * 10.0 ** draw(st.floats(-1.0, 3.0))
    if draw(st.booleans()):
        robust = makeweight(10.0 ** draw(st.floats(-4.0, -0.5)), robust_crossover,
                            10.0 ** draw(st.floats(0.2, 2.0)), order=draw(st.integers(1, 2)))
    else:  # a lightly damped second-order high-pass bound, e.g. a resonance
        zeta = draw(st.floats(0.02, 0.7))
        low = 10.0 ** draw(st.floats(-4.0, -0.5))
        robust = low * control.tf([1 / robust_crossover**2, 2 * zeta / robust_crossover, 1.0],
                                  [1 / (100 * robust_crossover) ** 2, 2 * 0.7 / (100 * robust_crossover), 1.0])
    family = draw(st.sampled_from(FAMILIES))
    bandwidth = crossover * 10.0 ** draw(st.floats(-1.0, 2.5))
    structure = Structure(k + q, k, q)
    corners += [crossover, robust_crossover, 100 * robust_crossover, bandwidth] + ([lam] if lam else [])
    return InnerLoopProblem(performance, robust), classical_filter(family, structure, bandwidth), corners


@given(case=random_problem())
def test_property_evaluate_is_certified_against_a_dense_grid(oracle, case) -> None:
    problem, f, corners = case
    result = evaluate(problem, f)
    assert_no_nan(result)
    assert result.stable
    low, high = min(corners) * 1e-5, max(corners) * 1e5
    dense = oracle.dense_gamma(problem, f, low, high, points=20_000)
    # the evaluated robustness norm is the supremum of the pointwise values
    assert result.robustness_norm >= dense.robustness_peak * (1 - 1e-10)
    if not result.feasible:
        assert result.robustness_norm >= 1.0 - 1e-9
        return
    assume(dense.robustness_peak < 1.0)
    assert result.gamma <= dense.gamma * (1 + 1e-10)
    assert result.gamma >= dense.gamma * (1 - 1e-6)


def test_the_bracket_closes_where_the_robustness_row_nearly_binds():
    """A fixed-pole SOCP filter of HDD v2, Omega(5, 2, 1), with ||W_TD Q|| = 0.9999996:
    the chord from f(0) = ||W_TD Q||^2 is weak there (its lower end lies about
    (f(u) - 1) / (1 - f(0)) below u), and the Newton steps from the performance peak
    used to stop with a bracket 2.8e-4 wide.  Started from the refined pointwise
    bound, with one probe below it, the bracket closes to the tolerance; its lower end
    is checked against a dense grid around the binding frequency (an upper bound that
    the smooth minimum makes accurate to about 1e-10)."""
    from qconvex import design
    from qconvex.cases import load_case

    problem = load_case("hdd_nss_v2").inner_loop_problem(1)
    result = design(problem, Structure(5, 2, 1), method="socp", poles="binomial")
    evaluation = evaluate(problem, result.coefficients)
    assert evaluation.robustness_norm > 0.9999
    assert evaluation.gamma_upper - evaluation.gamma <= 2 * GAMMA_TOLERANCE * evaluation.gamma_upper
    w = evaluation.binding_frequency
    omega = np.sort(np.concatenate([np.logspace(-2, 7, 20001), w * np.logspace(-0.01, 0.01, 20001)]))
    dense = gridded_gamma(problem, result.coefficients, omega)
    assert dense * (1 - 1e-8) <= evaluation.gamma <= dense * (1 + 1e-10)


@pytest.mark.parametrize("case, q", [("two_inertia_joint", 1), ("hdd_fpw", 0),
                                     ("rotary_flexible_link", 1)])
def test_one_stacked_norm_when_the_pointwise_bound_is_the_minimum(monkeypatch, case, q):
    """The first stacked norm is taken just below the refined pointwise bound, by a
    margin set by the slope of f at the pointwise binding frequency: where that bound
    is the minimum, this one norm certifies the lower end and closes the bracket.
    A binomial filter just below its tuned bandwidth has ||W_TD Q|| > 0.99, so the
    chord from f(0) = ||W_TD Q||^2 alone is weak (the bracket used to need a second
    stacked norm), while |W_TD Q| is small where gamma binds; its rows are smooth, so
    the refined pointwise bound is the minimum.  (Not so where gamma binds at w = 0
    behind q + 1 cancelled integrators, hdd_nss_v1 with q = 2: the realisation's gain
    there differs from the exact rows by about 1e-9, more than the margin, and the
    chord takes a second norm.)  The figure is checked against a
    dense grid around the binding frequency (an upper bound, accurate to about 1e-10
    at a smooth minimum)."""
    import qconvex.evaluation as evaluation_module
    from qconvex import design
    from qconvex.cases import load_case

    problem = load_case(case).inner_loop_problem(q)
    k = load_case(case).relative_degree
    structure = Structure(k + q, k, q)
    tuned = design(problem, structure, method="binomial").details.bandwidth
    f = classical_filter("binomial", structure, 0.999 * tuned)
    stacked = []
    original = evaluation_module.hinf_norm

    def counting(system, *args, **kwargs):
        if system.d.shape[0] == 2:
            stacked.append(system)
        return original(system, *args, **kwargs)

    monkeypatch.setattr(evaluation_module, "hinf_norm", counting)
    result = evaluate(problem, f)
    assert result.feasible and 0.99 < result.robustness_norm < 1.0
    assert len(stacked) == 1
    assert result.gamma_upper - result.gamma <= 2 * GAMMA_TOLERANCE * result.gamma_upper
    w = result.binding_frequency
    omega = np.sort(np.concatenate([np.logspace(-3, 7, 20001), w * np.logspace(-0.01, 0.01, 20001)]))
    dense = gridded_gamma(problem, f, omega)
    assert dense * (1 - 2e-8) <= result.gamma <= dense * (1 + 1e-10)


#: Fixed-pole SOCP filters of the two-inertia joint, Omega(n, 2, 1), q = 1:
#: ``design(problem, Structure(n, 2, 1), "socp", poles="binomial", pole_updates=0)``
#: on an AVX2 machine (binomial bandwidths 83.35 and 82.25 rad/s).  Stored, because the
#: design's bandwidth search lands elsewhere under other BLAS kernels (Prescott: 81.97
#: rad/s at n = 6, binding at 62 rad/s, away from the robustness peak).
VALLEY_FILTERS = {
    5: ([1.0, 0.05998958096931372, 0.0001625770328044935, 5.44741495322458e-06],
        [1.0, 0.05998958096931372, 0.001439499929949538, 1.7270999520605848e-05,
         1.0360800241623628e-07, 2.486160260007063e-10]),
    6: ([1.0, 0.07294919050196529, 0.0009473420906908383, 7.5150104201446785e-06,
         7.39308793530799e-08],
        [1.0, 0.07294919050196529, 0.00221732683120501, 3.594493275882074e-05,
         3.277692184254434e-07, 1.594033277039863e-09, 3.230095477590361e-12]),
}


@pytest.mark.parametrize("n", [5, 6])
def test_refined_bound_finds_the_valley_beside_the_peak_of_the_robustness_row(n: int) -> None:
    """For fixed-pole SOCP filters of the two-inertia joint, Omega(n, 2, 1), gamma
    binds in a valley about 1 % wide beside the peak of |W_TD Q| (0.998: 1 - |B|^2 is
    small there), between the samples 10 per decade: the sampled bound missed it by
    2e-4 to 4e-4 and the bracket took Newton steps.  With the rows' peaks among the
    samples and a zoom in every basin, the refined pointwise bound is the certified
    gamma to the bracket's width (it is an upper bound, so it is never below it)."""
    import qconvex.evaluation as evaluation_module
    from qconvex.cases import load_case
    from qconvex.qfilter import FilterCoefficients

    problem = load_case("two_inertia_joint").inner_loop_problem(1)
    f = FilterCoefficients(*(np.array(c) for c in VALLEY_FILTERS[n]))
    assert (f.order, f.relative_degree, f.internal_model_order) == (n, 2, 1)
    result = evaluate(problem, f)
    assert abs(result.binding_frequency / result.robustness_peak_frequency - 1.0) < 0.01
    samples = evaluation_module._pointwise_samples(
        problem, f, f.poles(), (result.robustness_peak_frequency, result.performance_peak_frequency))
    bound, _ = evaluation_module._refined_grid_gamma(problem, f, *samples)
    assert result.gamma <= bound <= result.gamma_upper * (1.0 + 1e-9)
    coarse = gridded_gamma(problem, f, np.logspace(0, 3, 31))
    assert coarse > result.gamma * (1.0 + 1e-4)


@pytest.mark.parametrize("closed_loop", [False, True])
@pytest.mark.parametrize("case, q, family", [("two_inertia_joint", 1, "binomial"),
                                             ("hdd_nss_v1", 2, "butterworth"),
                                             ("hdd_fpw", 0, "bessel"),
                                             ("rotary_flexible_link", 2, "binomial")])
def test_shared_state_stacked_realisation_is_the_stacked_rows(case, q, family, closed_loop) -> None:
    """The column [W_A (1 - Q); W_B Q + c] with the filter's states shared has the
    transfer matrix of the rows evaluated exactly (polynomials, no state space), with n
    states fewer than the two row realisations stacked."""
    from qconvex.cases import load_case
    from qconvex.compare import closed_loop_problem_of
    from qconvex import polynomial
    from qconvex.evaluation import (_column, _offset_realization, _performance_parts,
                                    _robustness_parts, _row, _sensitivity_zeros)
    from qconvex.families import classical_filter
    from qconvex.qfilter import as_filter_coefficients
    from qconvex.realization import stack_outputs
    problem = closed_loop_problem_of(case, q).rows if closed_loop else \
        load_case(case).inner_loop_problem(q)
    corners = problem.characteristic_frequencies()
    bandwidth = float(np.sqrt(corners[0] * corners[-1]))
    coefficients = as_filter_coefficients(classical_filter(family, Structure(2 + q, 2, q), bandwidth))
    w0, j0 = coefficients.frequency_scale, _sensitivity_zeros(coefficients)
    denominator = polynomial.scale_variable(coefficients.denominator, w0)
    performance = _performance_parts(problem.performance, coefficients, w0, j0)
    robustness = _robustness_parts(problem, coefficients, w0)
    offset = _offset_realization(problem, w0)
    joint = _column(performance, robustness, denominator, offset)
    stacked = stack_outputs([_row(performance, denominator), _row(robustness, denominator, offset)])
    assert joint.n_states == stacked.n_states - coefficients.order
    omega = np.unique(np.concatenate([np.logspace(np.log10(corners[0]) - 2,
                                                  np.log10(corners[-1]) + 2, 200),
                                      np.abs(coefficients.poles())]))
    exact = np.stack(stacked_responses(problem, coefficients, omega), axis=1)
    response = joint.frequency_response(1j * omega / w0)[:, :, 0]
    # both rows to the accuracy of a solve with the realisation (well scaled: s' = s / w0);
    # the bound is set by the closed-loop row W_B Q + c, which cancels W_B Q against c
    # far below the band (measured: 2e-10 relative at 0.006 rad/s on the joint, q = 1,
    # and 8e-11 with the two row realisations stacked; 6e-12 at most on (29))
    np.testing.assert_allclose(response, exact, rtol=1e-9, atol=1e-12 * np.abs(exact).max())

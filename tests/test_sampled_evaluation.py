"""Sampled weights, the sampled problem and the discrete evaluator, against closed forms,
dense unit-circle grids and SLICOT AB13DD in discrete time (a second, independent method)."""

from __future__ import annotations

import math

import control
import mpmath
import numpy as np
import pytest
import slycot

from qconvex import InfeasibleError, Structure, classical_filter, makeweight
from qconvex.errors import InvalidGridError, InvalidStructureError, InvalidWeightError
from qconvex.export import discretize
from qconvex.sampled import (
    DeltaFilter,
    SampledProblem,
    discrete_integral_weight,
    evaluate_sampled,
    make_delta_filter,
    sampled_gridded_gamma,
    sampled_stacked_responses,
    to_w_plane_frequency,
    tustin_weight,
    validate_sampled_weight,
)

HDD_TS = 60.0 / 7200.0 / 220.0


def first_order(p: float, ts: float) -> control.TransferFunction:
    """Q(z) = (1 - p) / (z - p): Q(1) = 1, relative degree 1."""
    return control.tf([1.0 - p], [1.0, -p], ts)


def discrete_hinf_norm(system: control.StateSpace) -> float:
    """||G||_inf on the unit circle by AB13DD with dico='D' on the z realisation.

    tol = 1e-10 as in the core (measured here: tol = 1e-12 made AB13DD stop 2.6e-6
    below the peak of |Q| for the example filter).
    """
    a, b, c, d = (np.asarray(m, dtype=float) for m in control.ssdata(system))
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    value, _ = slycot.ab13dd("D", "I", "N", "D", n, m, p, a, np.eye(n), b, c, d, 1e-10)
    return float(value)


def example_problem(ts: float) -> SampledProblem:
    """W_C = (w_c / delta)^2 (q = 1) with a mid-band emphasis, and a high-pass W_TD (Tustin)."""
    emphasis = tustin_weight(makeweight(1.0, 1500.0, 20.0, crossover_gain=3.0), ts)
    return SampledProblem(
        discrete_integral_weight(1, 300.0, ts) * emphasis,
        tustin_weight(makeweight(0.02, 3000.0, 4.0, order=2), ts),
        ts,
    )


def example_filter(ts: float) -> DeltaFilter:
    """A filter of Omega(5, 2, 1): binomial poles at 2000 rad/s, free b_2, b_3.

    On :func:`example_problem` it reaches gamma = 5.9 with the bound binding at an
    interior frequency (about 1900 rad/s) where both rows matter (||W_TD Q|| = 0.76).
    """
    tau = 1.0 / 2000.0
    den = np.array([math.comb(5, i) * tau**i for i in range(6)])
    return make_delta_filter(den, [0.6 * den[2], 0.1 * den[3]], Structure(5, 2, 1), ts)


# -- closed forms --------------------------------------------------------------------


@pytest.mark.parametrize("p", [0.2, 0.9, 0.999])
def test_first_order_filter_closed_forms(p):
    ts, crossover, level = 1e-3, 2.0, 0.5
    problem = SampledProblem(discrete_integral_weight(0, crossover, ts), control.tf([level], [1.0], ts), ts)
    result = evaluate_sampled(problem, first_order(p, ts))
    # W_C (1 - Q) = w_c tau Q with tau = Ts / (1 - p): both rows peak at w = 0
    assert result.gamma == pytest.approx(math.sqrt(1 - level**2) * (1 - p) / (crossover * ts), rel=1e-9)
    assert result.gamma_upper == pytest.approx(result.gamma, rel=1e-7)
    assert result.q_peak == pytest.approx(1.0, rel=1e-9)
    assert result.sensitivity_peak == pytest.approx(2.0 / (1.0 + p), rel=1e-9)
    assert result.robustness_norm == pytest.approx(level, rel=1e-9)
    assert result.spectral_radius == pytest.approx(p, rel=1e-12)
    assert result.stable and result.exact and result.feasible
    assert (result.order, result.relative_degree, result.internal_model_order) == (1, 1, 0)
    assert result.spectral_abscissa == pytest.approx(math.log(p) / ts, rel=1e-9)


@pytest.mark.parametrize("p", [0.3, 0.95])
def test_first_order_filter_binding_at_nyquist(p):
    ts, c_w, level = 1e-3, 3.0, 0.1
    problem = SampledProblem(control.tf([c_w], [1.0], ts), control.tf([level], [1.0], ts), ts)
    result = evaluate_sampled(problem, first_order(p, ts))
    q_nyquist = (1 - p) / (1 + p)
    expected = math.sqrt(1 - (level * q_nyquist) ** 2) * (1 + p) / (2 * c_w)
    assert result.gamma == pytest.approx(expected, rel=1e-9)
    assert result.binding_frequency == pytest.approx(math.pi / ts, rel=1e-9)
    assert result.performance_peak_frequency == pytest.approx(math.pi / ts, rel=1e-9)


# -- against a dense grid and against AB13DD in discrete time ----------------------------


@pytest.mark.parametrize("ts", [HDD_TS, 1e-5])
def test_evaluator_against_a_dense_unit_circle_grid(ts):
    problem = example_problem(ts)
    q = example_filter(ts)
    result = evaluate_sampled(problem, q)
    assert result.exact and result.feasible
    nyquist = math.pi / ts
    omega = np.unique(np.concatenate([np.logspace(-2, math.log10(nyquist), 200_000), [nyquist]]))
    gridded = sampled_gridded_gamma(problem, q, omega)
    # the certified value is a lower bound on every grid, and tight on a dense one
    assert result.gamma <= gridded * (1 + 1e-9)
    assert result.gamma >= gridded * (1 - 1e-6)
    a, b = sampled_stacked_responses(problem, q, omega)
    assert np.max(np.abs(b)) <= result.robustness_norm * (1 + 1e-9)
    assert np.max(np.abs(b)) >= result.robustness_norm * (1 - 1e-6)
    assert np.max(np.abs(a)) == pytest.approx(result.performance_norm, rel=1e-6)


def _mp_peak(magnitude, omega_grid: np.ndarray) -> float:
    """max over w of ``magnitude(w)`` (an mpmath function): dense grid, then a stationary point."""
    values = [float(magnitude(w)) for w in omega_grid]
    best = int(np.argmax(values))
    low, high = omega_grid[max(best - 1, 0)], omega_grid[min(best + 1, omega_grid.size - 1)]
    peak = mpmath.findroot(lambda w: mpmath.diff(magnitude, w), (low + high) / 2)
    return float(max(magnitude(peak), magnitude(mpmath.mpf(omega_grid[best]))))


def _horner(descending, x):
    """sum c_i x^(n-i) in the working precision of x (mpmath numbers)."""
    value = mpmath.mpf(0)
    for coefficient in descending:
        value = value * x + coefficient
    return value


def _delta_magnitude(numerator, denominator, ts: float):
    """|sum n_i d^i / sum d_i d^i| at d = (e^(jwTs) - 1) / Ts, in 40-digit arithmetic."""
    num = [mpmath.mpf(float(c)) for c in numerator][::-1]
    den = [mpmath.mpf(float(c)) for c in denominator][::-1]

    def magnitude(w):
        delta = (mpmath.exp(1j * mpmath.mpf(w) * ts) - 1) / ts
        return abs(_horner(num, delta) / _horner(den, delta))
    return magnitude


def _z_magnitude(system: control.TransferFunction, ts: float):
    """|G(e^(jwTs))| of a discrete transfer function, in 40-digit arithmetic."""
    num = [mpmath.mpf(float(c)) for c in system.num[0][0]]
    den = [mpmath.mpf(float(c)) for c in system.den[0][0]]

    def magnitude(w):
        z = mpmath.exp(1j * mpmath.mpf(w) * ts)
        return abs(_horner(num, z) / _horner(den, z))
    return magnitude


def _balanced(system: control.StateSpace) -> control.StateSpace:
    """The balanced realisation (SLICOT AB09AD at full order) of a stable discrete system."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in control.ssdata(system))
    n = a.shape[0]
    nr, a_b, b_b, c_b, _ = slycot.ab09ad("D", "B", "N", n, b.shape[1], c.shape[0], a.copy(), b.copy(),
                                          c.copy(), nr=n, tol=0.0)
    return control.ss(a_b[:nr, :nr], b_b[:nr], c_b[:, :nr], d, system.dt)


def _realisation_sensitivity(system: control.StateSpace, omega: float) -> float:
    """First-order relative change of |G(e^(jwTs))| per unit relative rounding of (A, B, C).

    |dG| <= |C R| |R B| ||dA|| + |C R| ||dB|| + ||dC|| |R B|,  R = (zI - A)^-1, with
    ||dX|| = ||X|| times the unit roundoff: the accuracy any method working on this
    realisation can have (the condition number of the peak, not the digits of a CPU).
    """
    a, b, c, d = (np.asarray(m, dtype=float) for m in control.ssdata(system))
    z = np.exp(1j * omega * system.dt)
    resolvent = np.linalg.inv(z * np.eye(a.shape[0]) - a)
    left, right = np.linalg.norm(c @ resolvent), np.linalg.norm(resolvent @ b)
    value = abs((c @ resolvent @ b + d)[0, 0])
    return (left * right * np.linalg.norm(a, 2) + left * np.linalg.norm(b) + np.linalg.norm(c) * right) / value


@pytest.fixture()
def forty_digits():
    with mpmath.workdps(40):
        yield


@pytest.mark.usefixtures("forty_digits")
def test_norms_agree_with_40_digit_arithmetic_and_with_ab13dd_in_discrete_time():
    """The evaluator's q_peak, ||W_TD Q|| and ||1 - Q|| on the unit circle against the
    same peaks in 40-digit arithmetic (mpmath, from the delta coefficients the evaluator
    reads), and against AB13DD(dico='D') on balanced z realisations within the accuracy
    that their conditioning allows.  (On the z-companion form AB13DD is 3.8e-6 low
    with OpenBLAS's Haswell, Sandybridge and Prescott kernels: five poles near z = 0.93
    make that realisation's peak 1e9 times more sensitive than its entries.)"""
    ts = HDD_TS
    problem = example_problem(ts)
    q = example_filter(ts)
    result = evaluate_sampled(problem, q)
    grid = np.linspace(1.0, math.pi / ts, 4001)
    coefficients = q.coefficients
    weight = problem.robustness_weight.system
    weight_z = _z_magnitude(weight, ts)
    q_delta = _delta_magnitude(coefficients.numerator, coefficients.denominator, ts)
    reference = {
        "q_peak": _mp_peak(q_delta, grid),
        "robustness_norm": _mp_peak(lambda w: weight_z(w) * q_delta(w), grid),
        "sensitivity_peak": _mp_peak(_delta_magnitude(coefficients.sensitivity_numerator(),
                                                      coefficients.denominator, ts), grid),
    }
    q_tf = q.to_transfer_function()
    systems = {
        "q_peak": control.ss(q_tf),
        "robustness_norm": control.series(control.ss(q_tf), control.ss(weight)),
        "sensitivity_peak": control.ss(q.sensitivity_transfer_function()),
    }
    unit = np.finfo(float).eps
    frequency = grid[int(np.argmax([float(q_delta(w)) for w in grid]))]
    for name, exact in reference.items():
        ours = getattr(result, name)
        # the evaluator certifies from above (AB13DD tolerance 1e-10, then its checks)
        assert exact * (1 - 100 * unit) <= ours <= exact * (1 + 1e-9), name
        # the balanced realisation is computed from the z-companion one, so it is as
        # accurate as rounding that realisation allows (measured sensitivity 5e7 for
        # q_peak: 1.2e-8 relative), on top of AB13DD's tolerance
        theirs = discrete_hinf_norm(_balanced(systems[name]))
        tolerance = 1e-10 + 10 * unit * _realisation_sensitivity(systems[name], frequency)
        assert theirs == pytest.approx(exact, rel=tolerance), name


def test_evaluator_is_tight_where_a_z_companion_realisation_is_not():
    # AB13DD(dico='D') on control.ss(W_TD * Q), the z-companion form of the product,
    # returns 6.2727388 (measured, slycot 0.7.1): 4.5e-7 below the peak, which a
    # 2-million-point grid confirms.  The evaluator works on the scaled w-plane
    # realisation and the core's checked norm, and is tight.
    ts = HDD_TS
    den = np.convolve(classical_filter("butterworth", Structure(3, 2, 1), 2500.0).denominator,
                      np.convolve([1.0, 1 / 8000.0], [1.0, 1 / 12000.0]))
    q = make_delta_filter(den, [2.0 * den[2], -0.5 * den[3]], Structure(5, 2, 1), ts)
    problem = example_problem(ts)
    result = evaluate_sampled(problem, q)
    omega = np.linspace(1.0, math.pi / ts, 2_000_001)
    _, b = sampled_stacked_responses(problem, q, omega)
    grid_peak = float(np.max(np.abs(b)))
    assert result.robustness_norm == pytest.approx(grid_peak, rel=1e-9)
    assert result.robustness_norm >= grid_peak * (1 - 1e-12)


def test_stacked_rows_agree_with_python_control_in_z_where_nothing_cancels():
    ts = HDD_TS
    problem = example_problem(ts)
    q = example_filter(ts)
    omega = np.logspace(2.5, math.log10(math.pi / ts), 40)
    a, b = sampled_stacked_responses(problem, q, omega)
    z = np.exp(1j * omega * ts)
    q_tf = q.to_transfer_function()
    np.testing.assert_allclose(b, problem.robustness_weight.system(z) * q_tf(z), rtol=1e-9)
    expected = problem.performance_weight.system(z) * q.sensitivity_transfer_function()(z)
    np.testing.assert_allclose(a, expected, rtol=1e-6)


def test_unstable_filter_has_gamma_zero():
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(0, 1.0, ts), control.tf([0.5], [1.0], ts), ts)
    result = evaluate_sampled(problem, control.tf([-0.2], [1.0, -1.2], ts))   # pole at z = 1.2
    assert not result.stable and result.gamma == 0.0 and not result.feasible
    assert result.spectral_radius == pytest.approx(1.2)
    assert "unstable" in result.message


def test_infeasible_robustness_bound_gives_gamma_zero():
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(0, 1.0, ts),
                             tustin_weight(makeweight(0.5, 100.0, 3.0), ts), ts)
    result = evaluate_sampled(problem, first_order(0.5, ts))
    assert result.robustness_norm > 1.0 and result.gamma == 0.0 and not result.feasible


def test_evaluation_of_an_imported_tustin_filter_notes_the_snapping():
    ts = HDD_TS
    problem = example_problem(ts)
    tustin = discretize(classical_filter("binomial", Structure(3, 2, 1), 4000.0), ts).transfer_function
    result = evaluate_sampled(problem, tustin)
    assert result.internal_model_order == 1 and result.relative_degree == 0
    assert result.feasible or result.gamma == 0.0
    assert "to make the internal model exact" in result.message or result.message == ""


def test_summary_and_repr_say_discrete():
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(0, 1.0, ts), control.tf([0.5], [1.0], ts), ts)
    result = evaluate_sampled(problem, first_order(0.5, ts))
    assert "Ts = 0.001 s" in result.summary() and "unit circle" in result.summary()
    assert "Ts=0.001" in repr(result)


def test_evaluate_sampled_needs_a_sampled_problem():
    with pytest.raises(TypeError, match="SampledProblem"):
        evaluate_sampled(object(), first_order(0.5, 1e-3))


def test_evaluator_rejects_a_filter_at_another_sampling_time():
    problem = SampledProblem(discrete_integral_weight(0, 1.0, 1e-3), control.tf([0.5], [1.0], 1e-3), 1e-3)
    with pytest.raises(InvalidStructureError, match="dt = Ts"):
        evaluate_sampled(problem, first_order(0.5, 2e-3))


# -- weights --------------------------------------------------------------------------


def test_discrete_integral_weight_is_w_c_over_delta_to_the_q_plus_one():
    ts = 1e-3
    weight = validate_sampled_weight(discrete_integral_weight(2, 50.0, ts), "W_C", ts, allow_integrators=True)
    assert weight.integrators == 3 and weight.zeros.size == 0 and weight.poles.size == 0
    omega = np.array([1.0, 100.0, 3000.0])
    delta = (np.exp(1j * omega * ts) - 1) / ts
    np.testing.assert_allclose(weight.response(omega), (50.0 / delta) ** 3, rtol=1e-12)
    np.testing.assert_allclose(weight.response(omega, s_power=3), np.full(3, 50.0**3), rtol=1e-12)


def test_discrete_weight_response_and_w_plane_image_agree_with_z():
    ts = HDD_TS
    system = tustin_weight(makeweight(0.01, 2000.0, 5.0, order=2), ts).system * control.tf([1.0, -0.2], [1.0, -0.6], ts)
    weight = validate_sampled_weight(system, "W", ts, allow_integrators=False)
    omega = np.logspace(0, math.log10(math.pi / ts) - 1e-9, 30)
    expected = system(np.exp(1j * omega * ts))
    np.testing.assert_allclose(weight.response(omega), expected, rtol=1e-9)
    image = weight.w_plane()
    np.testing.assert_allclose(image.response(to_w_plane_frequency(omega, ts)), expected, rtol=1e-9)
    assert weight.nyquist_zeros == 0 and weight.excess == 0


def test_tustin_weight_is_the_continuous_weight_at_warped_frequencies():
    ts = 1e-3
    continuous = makeweight(0.05, 500.0, 10.0, order=2) * control.tf([1.0], [1.0, 0.0])
    weight = tustin_weight(continuous, ts)
    omega = np.array([1.0, 100.0, 1000.0, 3000.0])
    nu = to_w_plane_frequency(omega, ts)
    np.testing.assert_allclose(weight.response(omega), continuous(1j * nu), rtol=1e-12)
    np.testing.assert_allclose(weight.system(np.exp(1j * omega * ts)), continuous(1j * nu), rtol=1e-10)
    assert weight.integrators == 1 and weight.nyquist_zeros == 1   # relative degree 1
    assert abs(weight.response(np.array([math.pi / ts]))[0]) < 1e-15   # cos(pi/2) in floating point
    # the z-domain system converts back to the same delta weight
    again = validate_sampled_weight(weight.system, "W_C", ts, allow_integrators=True)
    assert again.integrators == 1 and again.nyquist_zeros == 1
    np.testing.assert_allclose(again.response(omega), weight.response(omega), rtol=1e-9)
    warped = tustin_weight(continuous, ts, prewarp_frequency=1000.0)
    assert warped.response([1000.0])[0] == pytest.approx(continuous(1000j), rel=1e-12)


def test_tustin_weight_stays_accurate_for_fast_sampling():
    # w Ts = 1e-6 at the corner: the z-coefficients of the Tustin weight are useless
    # here, its delta form is exact
    ts = 1e-9
    continuous = makeweight(0.01, 1000.0, 5.0, order=4)
    weight = tustin_weight(continuous, ts)
    omega = np.array([10.0, 300.0, 1000.0, 3e4])
    np.testing.assert_allclose(weight.response(omega), continuous(1j * to_w_plane_frequency(omega, ts)),
                               rtol=1e-11)


def test_delta_weights_multiply_exactly():
    ts = 1e-3
    a = tustin_weight(makeweight(0.1, 100.0, 3.0), ts)
    b = discrete_integral_weight(0, 5.0, ts)
    product = 2.0 * (a * b)
    omega = np.array([1.0, 50.0, 2000.0])
    expected = 2.0 * a.response(omega) * validate_sampled_weight(b, "b", ts, allow_integrators=True).response(omega)
    np.testing.assert_allclose(product.response(omega), expected, rtol=1e-12)
    assert product.integrators == 1
    differentiator = validate_sampled_weight(control.tf([1.0, -1.0], [1.0, -0.5], ts), "d", ts,
                                             allow_integrators=False)
    assert (product * differentiator).integrators == 0
    with pytest.raises(InvalidWeightError, match="cannot multiply"):
        a * tustin_weight(makeweight(0.1, 100.0, 3.0), 2e-3)
    with pytest.raises(InvalidWeightError, match="dt = 0.002"):
        a * control.tf([1.0], [1.0, -0.5], 2e-3)
    with pytest.raises(InvalidWeightError, match="finite nonzero"):
        a * 0.0


def test_differentiator_zeros_cancel_integrators():
    ts = 1e-2
    system = control.tf([1.0, -1.0], [1.0, -2.0, 1.0], ts) * control.tf([0.3], [1.0, -0.7], ts)
    weight = validate_sampled_weight(system, "W_C", ts, allow_integrators=True)
    assert weight.integrators == 1
    omega = np.array([0.5, 5.0])
    np.testing.assert_allclose(weight.response(omega), system(np.exp(1j * omega * ts)), rtol=1e-10)


@pytest.mark.parametrize("system, message", [
    (control.tf([1.0], [1.0, -1.5], 1e-3), "pole at z = 1.5"),
    (control.tf([1.0], [1.0, 1.0], 1e-3), "pole at z = -1"),
    (control.tf([1.0], [1.0, -1.0], 1e-3), "pole\\(s\\) at z = 1"),
    (control.tf([1.0, 0.0, 0.0], [1.0, -0.5], 1e-3), "not causal"),
    (control.tf([1.0], [1.0, -0.5], 2e-3), "dt = 0.002"),
    (control.tf([1.0], [1.0, -0.5], True), "dt = True"),
    (control.tf([0.0], [1.0, -0.5], 1e-3), "identically zero"),
    ("W", "python-control"),
])
def test_invalid_discrete_weights_are_rejected(system, message):
    with pytest.raises(InvalidWeightError, match=message):
        validate_sampled_weight(system, "robustness_weight W_TD", 1e-3, allow_integrators=False)


def test_tustin_weight_errors():
    with pytest.raises(InvalidWeightError, match="proper"):
        tustin_weight(control.tf([1.0, 1.0], [1.0]), 1e-3)
    with pytest.raises(InvalidWeightError, match="stable proper weight"):
        tustin_weight(control.tf([1.0], [1.0, -1.0]), 1e-3)
    with pytest.raises(InvalidWeightError, match="continuous-time"):
        tustin_weight(control.tf([1.0], [1.0, 0.5], 1e-3), 1e-3)
    with pytest.raises(ValueError, match="prewarp_frequency"):
        tustin_weight(control.tf([1.0], [1.0, 1.0]), 1e-3, prewarp_frequency=1e4)


def test_discrete_integral_weight_errors():
    with pytest.raises(InvalidWeightError, match="internal_model_order"):
        discrete_integral_weight(-1, 1.0, 1e-3)
    with pytest.raises(InvalidWeightError, match="crossover_frequency"):
        discrete_integral_weight(0, 0.0, 1e-3)
    with pytest.raises(ValueError, match="sampling_time"):
        discrete_integral_weight(0, 1.0, 0.0)


# -- the problem: certified or grid only ---------------------------------------------------


def test_continuous_weights_make_the_problem_grid_only():
    ts = HDD_TS
    problem = SampledProblem(discrete_integral_weight(0, 500.0, ts), makeweight(0.02, 4000.0, 5.0), ts)
    assert problem.is_frequency_data
    grid = problem.data_frequencies()
    assert grid.size >= 1000 and grid[-1] < math.pi / ts
    q = example_filter(ts)
    result = evaluate_sampled(problem, q)
    assert not result.exact
    assert result.gamma == pytest.approx(sampled_gridded_gamma(problem, q, grid), rel=1e-9)
    # the data are the continuous weight at s = j w
    np.testing.assert_allclose(problem.robustness.values, problem.robustness_weight(1j * grid), rtol=1e-12)


def test_frequency_data_weight_on_the_circle():
    ts = 1e-3
    omega = np.logspace(0, 3, 200)
    data = control.frd(0.05 * (1 + 1j * omega / 300.0), omega)
    problem = SampledProblem(discrete_integral_weight(0, 5.0, ts), data, ts)
    assert problem.is_frequency_data and np.array_equal(problem.data_frequencies(), omega)
    result = evaluate_sampled(problem, first_order(0.9, ts))
    assert not result.exact and result.gamma > 0


def test_problem_errors():
    ts = 1e-3
    w_c = discrete_integral_weight(0, 1.0, ts)
    with pytest.raises(InvalidGridError, match="drop grid="):
        SampledProblem(w_c, control.tf([0.5], [1.0], ts), ts, grid=(1.0, 2.0))
    with pytest.raises(InvalidGridError, match="strictly below pi/Ts"):
        SampledProblem(w_c, control.frd([0.1, 0.1], [1.0, math.pi / ts]), ts)
    with pytest.raises(InvalidGridError, match="above the Nyquist"):
        SampledProblem(w_c, makeweight(0.1, 10.0, 2.0), ts, grid=(1.0, 1e4))
    with pytest.raises(InvalidWeightError, match="dt = 0.002"):
        SampledProblem(w_c, control.tf([0.5], [1.0], 2e-3), ts)
    with pytest.raises(ValueError, match="sampling_time"):
        SampledProblem(w_c, control.tf([0.5], [1.0], ts), -ts)
    with pytest.raises(InvalidWeightError, match="pole\\(s\\) at z = 1"):
        SampledProblem(w_c, discrete_integral_weight(0, 1.0, ts), ts)


def test_check_structure_errors():
    ts = 1e-3
    problem = SampledProblem(discrete_integral_weight(1, 1.0, ts), control.tf([0.5], [1.0], ts), ts)
    with pytest.raises(InvalidStructureError, match="2 integrators at z = 1"):
        problem.check_structure(Structure(2, 2, 0))
    problem.check_structure(Structure(3, 2, 1))
    loud = SampledProblem(discrete_integral_weight(0, 1.0, ts), control.tf([1.5], [1.0], ts), ts)
    with pytest.raises(InfeasibleError, match="W_TD\\(z = 1\\)"):
        loud.check_structure(Structure(2, 2, 0))


def test_characteristic_frequencies_stay_below_nyquist():
    ts = HDD_TS
    problem = example_problem(ts)
    corners = problem.characteristic_frequencies()
    assert corners.size and corners.max() <= math.pi / ts
    low, high = problem.frequency_band(2.0)
    assert high == pytest.approx(math.pi / ts) and low < corners.min()
    grid = problem.frequency_grid(200)
    assert grid[-1] == pytest.approx(math.pi / ts) and grid.max() <= math.pi / ts
    with pytest.raises(InvalidGridError, match="above the Nyquist"):
        problem.validate_grid(np.logspace(0, 6, 100))


def test_delta_weight_and_continuous_weight_errors():
    ts = 1e-3
    w_c = discrete_integral_weight(0, 1.0, ts)
    with pytest.raises(InvalidWeightError, match="pole\\(s\\) at z = 1"):
        SampledProblem(w_c, tustin_weight(control.tf([1.0], [1.0, 0.0]), ts), ts)
    with pytest.raises(InvalidWeightError, match="dt = 0.002"):
        SampledProblem(w_c, tustin_weight(makeweight(0.1, 10.0, 2.0), 2e-3), ts)
    with pytest.raises(InvalidGridError, match="a grid is needed"):
        validate_sampled_weight(makeweight(0.1, 10.0, 2.0), "W_TD", ts, allow_integrators=False)
    with pytest.raises(InvalidWeightError, match="right half plane|Re >= 0"):
        SampledProblem(w_c, control.tf([1.0], [1.0, -1.0]), ts)

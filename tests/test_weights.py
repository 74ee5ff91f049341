"""Weights of (29): constructors against their defining properties, validation errors."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from qconvex import (
    InnerLoopProblem,
    InvalidGridError,
    InvalidWeightError,
    frequency_data_weight,
    integral_weight,
    makeweight,
)
from qconvex.weights import FrequencyDataWeight, RationalWeight, validate_weight

s = control.tf("s")
ROBUST = makeweight(0.01, 100.0, 4.0)


def magnitude(system, omega: float) -> float:
    return float(abs(system(1j * omega)))


# ----------------------------------------------------------------------------- makeweight


@pytest.mark.parametrize(
    ("dc", "crossover", "hf", "order", "level"),
    [
        (0.01, 100.0, 4.0, 1, 1.0),       # high-pass (robustness-type)
        (100.0, 10.0, 0.1, 1, 1.0),      # low-pass (performance-type)
        (1e-3, 1e3, 10.0, 2, 1.0),
        (1e3, 0.5, 1e-2, 3, 1.0),
        (0.0, 20.0, 2.0, 2, 0.5),        # exact zero DC gain, crossover at -6 dB
        (50.0, 3.0, 0.0, 1, 2.0),        # exact zero HF gain (strictly proper)
    ],
)
def test_makeweight_defining_properties(dc, crossover, hf, order, level) -> None:
    weight = makeweight(dc, crossover, hf, order=order, crossover_gain=level)
    numerator = np.trim_zeros(np.asarray(weight.num[0][0], dtype=float), "f")
    denominator = np.asarray(weight.den[0][0], dtype=float)
    # order: `order` identical first-order factors, all poles real and stable
    assert denominator.size - 1 == order
    poles = np.roots(denominator)
    assert np.all(poles.real < 0)
    np.testing.assert_allclose(poles, poles[0], rtol=1e-4)  # a repeated root: ~eps^(1/order)
    # DC gain = N(0)/D(0), HF gain = ratio of the s^order coefficients
    dc_value = numerator[-1] / denominator[-1] if numerator.size else 0.0
    assert dc_value == pytest.approx(dc, rel=1e-12, abs=1e-300)
    hf_value = numerator[0] / denominator[0] if numerator.size == denominator.size else 0.0
    assert hf_value == pytest.approx(hf, rel=1e-12, abs=1e-300)
    # crossover: |W(j w_c)| = crossover_gain
    assert magnitude(weight, crossover) == pytest.approx(level, rel=1e-12)
    # monotone between the two gains
    values = np.abs(weight(1j * np.logspace(-4, 4, 201) * crossover))
    steps = np.diff(values)
    assert np.all(steps >= -1e-12) or np.all(steps <= 1e-12)


def test_makeweight_docstring_example() -> None:
    assert round(abs(makeweight(0.01, 100.0, 10.0)(100j)), 12) == 1.0


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ((-0.1, 10.0, 2.0), r"dc_gain must be finite and >= 0, got -0\.1"),
        ((0.1, 10.0, math.nan), r"high_frequency_gain must be finite"),
        ((0.1, math.inf, 2.0), r"crossover_frequency must be finite"),
        ((0.1, 0.0, 2.0), r"crossover_frequency must be > 0 rad/s"),
        ((0.1, 10.0, 0.5), r"crossover_gain=1\.0 must lie strictly between dc_gain=0\.1 and high_frequency_gain=0\.5"),
        ((2.0, 10.0, 3.0), r"must lie strictly between"),
        ((1.0, 10.0, 3.0), r"must lie strictly between"),
    ],
)
def test_makeweight_rejects_bad_gains(arguments, match: str) -> None:
    with pytest.raises(InvalidWeightError, match=match):
        makeweight(*arguments)


@pytest.mark.parametrize("order", [0, -1, 1.5, True])
def test_makeweight_rejects_bad_order(order) -> None:
    with pytest.raises(InvalidWeightError, match=r"order must be an integer >= 1"):
        makeweight(0.01, 10.0, 2.0, order=order)


# ------------------------------------------------------------------------- integral_weight


@pytest.mark.parametrize("q", [0, 1, 2, 3])
@pytest.mark.parametrize("crossover", [1.0, 7.5, 1e3])
def test_integral_weight_exact_integrators(q: int, crossover: float) -> None:
    weight = integral_weight(q, crossover)
    # (w_c / s)^(q+1): numerator w_c^(q+1), denominator s^(q+1)
    assert np.asarray(weight.den[0][0]).tolist() == [1.0] + [0.0] * (q + 1)
    assert float(weight.num[0][0][-1]) == pytest.approx(crossover ** (q + 1), rel=1e-14)
    assert magnitude(weight, crossover) == pytest.approx(1.0, rel=1e-13)
    internal = validate_weight(weight, "W_C", allow_integrators=True, allow_improper=False)
    assert isinstance(internal, RationalWeight)
    assert internal.integrators == q + 1
    assert internal.poles.size == 0 and internal.zeros.size == 0
    assert internal.excess == -(q + 1)


@pytest.mark.parametrize("q", [0, 1, 2])
def test_integral_weight_regularised_equation_8(q: int) -> None:
    crossover, lam = 10.0, 0.25
    weight = integral_weight(q, crossover, regularisation=lam)
    internal = validate_weight(weight, "W_C", allow_integrators=True, allow_improper=False)
    assert internal.integrators == 0
    np.testing.assert_allclose(internal.poles, -lam, rtol=1e-4)  # (q+1)-fold pole at -lambda
    assert internal.poles.size == q + 1
    # W(0) = (w_c / lambda)^(q+1) and |W(jw)| = (w_c / sqrt(w^2 + lambda^2))^(q+1)
    assert abs(weight(0j)) == pytest.approx((crossover / lam) ** (q + 1), rel=1e-12)
    for omega in (0.1, 3.0, 100.0):
        expected = (crossover / math.hypot(omega, lam)) ** (q + 1)
        assert magnitude(weight, omega) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ((-1,), r"internal_model_order must be an integer >= 0, got -1"),
        ((1.0,), r"internal_model_order must be an integer >= 0"),
        ((True,), r"internal_model_order must be an integer >= 0"),
        ((0, 0.0), r"crossover_frequency must be finite and > 0"),
        ((0, math.nan), r"crossover_frequency must be finite and > 0"),
        ((0, 1.0, -1e-3), r"regularisation \(lambda\) must be finite and >= 0"),
        ((0, 1.0, math.inf), r"regularisation \(lambda\) must be finite and >= 0"),
    ],
)
def test_integral_weight_errors(arguments, match: str) -> None:
    with pytest.raises(InvalidWeightError, match=match):
        integral_weight(*arguments)


# ------------------------------------------------------------------- frequency_data_weight


def test_frequency_data_weight_keeps_the_data() -> None:
    omega = np.logspace(0, 3, 50)
    values = 0.1 * (1 + 1j * omega / 10)
    weight = frequency_data_weight(omega, values)
    assert isinstance(weight, control.FrequencyResponseData)
    np.testing.assert_array_equal(weight.omega, omega)
    np.testing.assert_array_equal(np.asarray(weight.frdata).reshape(-1), values)
    internal = validate_weight(weight, "W_TD", allow_integrators=False, allow_improper=True)
    assert isinstance(internal, FrequencyDataWeight)
    assert internal.is_frequency_data and internal.integrators == 0 and internal.excess == 0
    np.testing.assert_array_equal(internal.response(omega[3:7]), values[3:7])
    np.testing.assert_allclose(internal.response(omega[:2], s_power=1), values[:2] * 1j * omega[:2])
    with pytest.raises(InvalidGridError, match=r"not known at .* rad/s"):
        internal.response([1.5])


def test_frequency_data_weight_does_not_alias_the_callers_arrays() -> None:
    omega = np.logspace(0, 2, 5)
    values = np.ones(5, dtype=complex)
    weight = frequency_data_weight(omega, values)
    omega[0], values[0] = 123.0, 7.0
    assert weight.omega[0] == 1.0 and np.asarray(weight.frdata).reshape(-1)[0] == 1.0


@pytest.mark.parametrize(
    ("frequencies", "values", "match"),
    [
        ([1.0, math.nan, 3.0], [1, 1, 1], r"non-finite value nan at index 1"),
        ([1.0, 2.0, math.inf], [1, 1, 1], r"non-finite value inf at index 2"),
        ([-1.0, 2.0, 3.0], [1, 1, 1], r"must be positive \(rad/s\), got -1\.0 at index 0"),
        ([0.0, 2.0, 3.0], [1, 1, 1], r"must be positive"),
        ([1.0, 3.0, 2.0], [1, 1, 1], r"strictly increasing, got 3\.0 then 2\.0 at index 1"),
        ([1.0, 2.0, 2.0], [1, 1, 1], r"strictly increasing"),
        ([], [], r"non-empty 1-D array"),
        ([[1.0, 2.0]], [[1, 1]], r"non-empty 1-D array"),
        ([1.0, 2.0, 3.0], [1, math.nan, 1], r"non-finite entry .* at index 1 \(frequency 2\.0 rad/s\)"),
        ([1.0, 2.0, 3.0], [1, 1, complex(0, math.inf)], r"non-finite entry"),
        ([1.0, 2.0, 3.0], [1, 1], r"one entry per frequency"),
    ],
)
def test_frequency_data_weight_errors(frequencies, values, match: str) -> None:
    with pytest.raises(InvalidGridError, match=match):
        frequency_data_weight(frequencies, values)


@pytest.mark.parametrize(
    ("values", "frequencies", "match"),
    [
        ([1.0, math.nan, 1.0], [1.0, 2.0, 3.0], r"W_C has a non-finite value .* at 2\.0 rad/s"),
        ([1.0, 1.0, 1.0], [1.0, 2.0, 2.0], r"W_C frequencies must be strictly increasing"),
        ([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], r"W_C is zero at every frequency"),
    ],
)
def test_raw_frequency_response_data_is_validated(values, frequencies, match: str) -> None:
    raw = control.frd(np.array(values, dtype=complex), np.array(frequencies))
    with pytest.raises(InvalidWeightError, match=match):
        InnerLoopProblem(raw, ROBUST)


# -------------------------------------------------------------------- validation errors


@pytest.mark.parametrize(
    ("performance", "robustness", "match"),
    [
        (1 / (s - 1), ROBUST, r"performance_weight W_C has a pole at 1\+0j \(Re >= 0\).*stable"),
        (control.ss(1 / (s - 1)), ROBUST, r"performance_weight W_C has a pole at 1.*\(Re >= 0\)"),
        (1 / s, 0.5 * s / ((s - 3) * (s + 2)), r"robustness_weight W_TD has a pole at 3.*\(Re >= 0\)"),
        (1 / s, control.ss(0.5 / (s - 3)), r"robustness_weight W_TD has a pole at 3"),
        (1 / (s**2 + 1), ROBUST, r"W_C has a pole at .*1j \(Re >= 0\)"),
        (1 / s, 0.5 / (s**2 + 4), r"W_TD has a pole at .*2j \(Re >= 0\)"),
        (1 / (s**2 + 1e-12 * s + 1), ROBUST, r"W_C has a pole at .*1j \(Re >= 0\)"),
        (1 / s, 1 / s, r"robustness_weight W_TD has 1 pole\(s\) at s = 0: it must be stable"),
        (1 / s, 0.1 * (s + 1) / (s * (s + 10)), r"W_TD has 1 pole\(s\) at s = 0"),
        (s + 1, ROBUST, r"performance_weight W_C is improper .* by 1"),
        ((s + 1) ** 2 / s, ROBUST, r"performance_weight W_C is improper .* by 1"),
        (control.tf([[[1], [1]]], [[[1, 1], [1, 2]]]), ROBUST, r"W_C must be SISO, got 1 outputs x 2 inputs"),
        (1 / s, control.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]]), r"W_TD must be SISO, got 2 outputs x 1 inputs"),
        (control.tf([1], [1, -0.5], 0.1), ROBUST, r"W_C must be continuous time \(dt = 0\), got dt = 0\.1"),
        (1 / s, control.tf([0.5], [1, -0.5], True), r"W_TD must be continuous time"),
        ("1/s", ROBUST, r"must be a python-control TransferFunction, StateSpace or FrequencyResponseData, got str"),
        (1 / s, np.array([1.0]), r"W_TD must be a python-control .* got ndarray"),
        (control.tf([0.0], [1.0, 1.0]), ROBUST, r"W_C is identically zero"),
        (control.tf([math.nan], [1.0, 1.0]), ROBUST, r"W_C has non-finite numerator coefficients"),
    ],
)
def test_problem_rejects_inadmissible_weights(performance, robustness, match: str) -> None:
    with pytest.raises(InvalidWeightError, match=match):
        InnerLoopProblem(performance, robustness)


def test_performance_pole_message_suggests_an_exact_integrator() -> None:
    with pytest.raises(InvalidWeightError, match=r"make it an exact pole at s = 0"):
        InnerLoopProblem(1 / (s - 1e-3), ROBUST)


def test_improper_robustness_weight_is_admissible() -> None:
    problem = InnerLoopProblem(1 / s, 0.01 * (s + 1) ** 2)
    assert problem.robustness.excess == 2


def test_biproper_performance_weight_with_integrator_is_admissible() -> None:
    problem = InnerLoopProblem((s + 10) / s, ROBUST)
    assert problem.performance.integrators == 1 and problem.performance.excess == 0


def test_statespace_weight_with_integrator_is_recognised() -> None:
    problem = InnerLoopProblem(control.ss(10 / (s * (s + 3))), ROBUST)
    assert problem.performance.integrators == 1
    np.testing.assert_allclose(problem.performance.poles, [-3.0])


def test_cancelled_origin_pole_zero_pair_is_not_an_integrator() -> None:
    weight = validate_weight(s / (s * (s + 2)), "W_TD", allow_integrators=False, allow_improper=False)
    assert weight.integrators == 0
    np.testing.assert_allclose(weight.poles, [-2.0])


def test_weights_are_not_modified() -> None:
    performance = integral_weight(1, 10.0)
    before = [np.array(performance.num[0][0]), np.array(performance.den[0][0])]
    InnerLoopProblem(performance, ROBUST)
    np.testing.assert_array_equal(performance.num[0][0], before[0])
    np.testing.assert_array_equal(performance.den[0][0], before[1])


# ------------------------------------------------------------------ internal weight forms


@pytest.mark.parametrize(
    "system",
    [
        ROBUST,
        makeweight(100.0, 10.0, 0.1, order=3),
        10 * (s + 1) * (s**2 + 0.4 * s + 4) / ((s + 0.1) * (s**2 + 2 * s + 100) * (s + 300)),
        0.01 * (s + 1) ** 2,
        25 * (s**2 + 2 * s + 5) / (s**2 * (s + 5) * (s + 7)),
        (s + 10) / s,
    ],
)
def test_response_and_realization_match_python_control(system) -> None:
    weight = validate_weight(system, "W", allow_integrators=True, allow_improper=True)
    omega = np.logspace(-3, 4, 29)
    r = weight.integrators
    # response with the integrators cancelled: W(jw) (jw)^r
    expected = np.array([complex(system(1j * w)) for w in omega]) * (1j * omega) ** r
    np.testing.assert_allclose(weight.response(omega, s_power=r), expected, rtol=1e-11)
    np.testing.assert_allclose(weight.response(omega), expected / (1j * omega) ** r, rtol=1e-11)
    # the realisation in s' = s / w0 of W(s) s^r / (s' + 1)^extra
    extra = max(weight.excess + r, 0)
    for w0 in (1.0, 37.0):
        realization = weight.realization(w0, extra_poles=extra)
        values = realization.frequency_response(1j * omega / w0)[:, 0, 0]
        np.testing.assert_allclose(values, expected / (1j * omega / w0 + 1) ** extra, rtol=1e-10)


def test_response_at_zero_frequency_is_finite_when_integrators_are_cancelled() -> None:
    weight = validate_weight(integral_weight(1, 10.0), "W_C", allow_integrators=True, allow_improper=False)
    assert weight.response([0.0], s_power=2)[0] == pytest.approx(100.0)
    with np.errstate(all="raise"):
        assert weight.response([1.0], s_power=2)[0] == pytest.approx(100.0)


def test_corner_frequencies_exclude_the_origin() -> None:
    weight = validate_weight(5 * s * (s + 2) / ((s + 40) * (s**2 + 6 * s + 25)), "W",
                             allow_integrators=False, allow_improper=False)
    np.testing.assert_allclose(weight.corner_frequencies, [2.0, 5.0, 40.0], rtol=1e-12)


# ------------------------------------------------- characteristic frequencies of a problem


@pytest.mark.parametrize(
    ("performance_crossover", "robustness_crossover"),
    [(10.0, 100.0), (1.0, 1e3), (7.3, 137.0), (1e-2, 1e4)],
)
def test_characteristic_frequencies_hold_every_crossover(performance_crossover, robustness_crossover) -> None:
    """Round crossovers sit on the 0 dB search grid (it holds every power of ten).

    Before the fix ``InnerLoopProblem.characteristic_frequencies`` raised
    "ValueError: f(a) and f(b) must have different signs" from brentq (or skipped
    the crossing) for makeweight(0.01, 100, 4) and integral_weight(0, 10): the
    exact crossover was a grid point, so the grid's sign change disappeared after
    the exp(log(.)) round trip at the bracket ends.
    """
    robust = makeweight(0.01, robustness_crossover, 4.0)
    problem = InnerLoopProblem(integral_weight(0, performance_crossover), robust)
    corners = problem.characteristic_frequencies()
    for expected in (performance_crossover, robustness_crossover):
        assert np.min(np.abs(corners / expected - 1)) < 1e-9, corners
    internal = problem.robustness
    for pole_or_zero in internal.corner_frequencies:
        assert np.min(np.abs(corners / pole_or_zero - 1)) < 1e-12
    assert np.all(np.diff(corners) > 0)
    # and each reported 0 dB crossing is one
    for corner in corners:
        if not np.any(np.isclose(corner, internal.corner_frequencies, rtol=1e-9)):
            levels = [abs(problem.performance.response([corner])[0]), abs(internal.response([corner])[0])]
            assert min(abs(level - 1) for level in levels) < 1e-8


def test_frequency_band_and_constant_weights() -> None:
    problem = InnerLoopProblem(integral_weight(0, 10.0), ROBUST)
    low, high = problem.frequency_band(2.0)
    corners = problem.characteristic_frequencies()
    assert low == pytest.approx(corners[0] / 100) and high == pytest.approx(corners[-1] * 100)
    constant = InnerLoopProblem(control.tf([2.0], [1.0]), control.tf([0.5], [1.0]))
    assert constant.characteristic_frequencies().size == 0
    assert constant.frequency_band(3.0) == (1e-3, 1e3)


def test_data_frequencies() -> None:
    omega = np.logspace(-1, 3, 40)
    data = frequency_data_weight(omega, ROBUST(1j * omega))
    problem = InnerLoopProblem(integral_weight(0, 10.0), data)
    assert problem.is_frequency_data
    np.testing.assert_array_equal(problem.data_frequencies(), omega)
    assert InnerLoopProblem(integral_weight(0, 10.0), ROBUST).data_frequencies() is None
    other = frequency_data_weight(omega[:-1], np.ones(omega.size - 1))
    with pytest.raises(ValueError, match=r"frequency data on different grids"):
        InnerLoopProblem(other, data).data_frequencies()

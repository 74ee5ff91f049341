"""FilterCoefficients and make_q_filter: the exact coefficient structure of (2) and (7)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from qconvex import FilterCoefficients, InvalidStructureError, Structure, make_q_filter
from qconvex.qfilter import as_filter_coefficients

s = control.tf("s")


def random_denominator(rng: np.random.Generator, order: int, scale: float) -> np.ndarray:
    """Ascending coefficients of a stable polynomial with poles around ``scale``."""
    poles = -scale * rng.uniform(0.2, 5.0, order)
    return np.real(np.poly(poles))[::-1].copy()


STRUCTURES = [Structure(n, k, q) for n in range(1, 7) for k in range(1, n + 1) for q in range(0, n - k + 1)]


@pytest.mark.parametrize("structure", STRUCTURES, ids=str)
def test_make_q_filter_structure_is_exact(structure: Structure) -> None:
    rng = np.random.default_rng(structure.order * 100 + structure.relative_degree * 10
                                + structure.internal_model_order)
    den = random_denominator(rng, structure.order, scale=10.0 ** rng.uniform(-3, 4))
    free = rng.normal(size=structure.free_coefficients) * den[structure.internal_model_order + 1:][
        : structure.free_coefficients] if structure.free_coefficients else []
    if structure.free_coefficients:
        free[-1] = free[-1] or 1.0
    q = structure.internal_model_order
    f = make_q_filter(den, free, structure)
    # a_i = b_i bit for bit for i <= q (same float objects' values, not approximately)
    assert np.array_equal(f.numerator[: q + 1], f.denominator[: q + 1])
    assert all(f.numerator[i] == f.denominator[i] for i in range(q + 1))
    np.testing.assert_array_equal(f.numerator[q + 1:], free)
    np.testing.assert_array_equal(f.denominator, den)
    assert f.order == structure.order
    assert f.relative_degree == structure.relative_degree
    assert f.numerator[-1] != 0
    assert f.internal_model_order >= q
    assert f.has_structure(structure)
    # the structure found in the coefficients contains the requested one
    found = f.structure()
    assert found is not None and found.order == structure.order
    assert found.relative_degree == structure.relative_degree
    # N - M has exactly q + 1 leading zeros (exact, so 1 - Q = s^(q+1) R / N)
    difference = f.sensitivity_numerator()
    assert np.all(difference[: q + 1] == 0.0)
    assert difference[-1] == den[-1]


def test_make_q_filter_docstring_example() -> None:
    f = make_q_filter([1.0, 3.0, 3.0, 1.0], [0.5], Structure(3, 1, 1))
    assert f.numerator.tolist() == [1.0, 3.0, 0.5]
    assert f.internal_model_order == 1
    assert f.sensitivity_numerator().tolist() == [0.0, 0.0, 2.5, 1.0]


def test_make_q_filter_does_not_alias_inputs() -> None:
    den = np.array([1.0, 3.0, 3.0, 1.0])
    free = np.array([0.5])
    f = make_q_filter(den, free, Structure(3, 1, 1))
    den[0], free[0] = 99.0, 99.0
    assert f.denominator[0] == 1.0 and f.numerator[0] == 1.0 and f.numerator[-1] == 0.5


@pytest.mark.parametrize(
    ("den", "free", "structure", "match"),
    [
        ([1.0, 2.0, 1.0], [], Structure(3, 3, 0), r"exactly n \+ 1 = 4 coefficients .* got 3"),
        ([1.0, 2.0, 1.0, 0.0], [], Structure(3, 3, 0), r"a_n != 0 .* \(a_n = (np\.float64\()?0\.0"),
        ([1.0, 3.0, 3.0, 1.0], [], Structure(3, 1, 1), r"has 1 free numerator coefficients \(b_2\.\.b_2\), got 0"),
        ([1.0, 3.0, 3.0, 1.0], [1.0, 2.0], Structure(3, 2, 0), r"has 1 free numerator coefficients \(b_1\.\.b_1\), got 2"),
        ([1.0, 3.0, 3.0, 1.0], [0.0], Structure(3, 1, 1), r"b_m = 0 \(m = 2\): the relative degree would exceed k = 1"),
        ([1.0, 3.0, 3.0, 1.0], [1.0, 0.0], Structure(3, 1, 0), r"b_m = 0"),
        ([1.0, 3.0, 3.0, 1.0], [math.nan], Structure(3, 1, 1), r"free numerator coefficients must be finite"),
        ([1.0, 3.0, 3.0, 1.0], [math.inf], Structure(3, 1, 1), r"must be finite"),
    ],
)
def test_make_q_filter_errors(den, free, structure, match: str) -> None:
    with pytest.raises(InvalidStructureError, match=match):
        make_q_filter(den, free, structure)


def test_make_q_filter_rejects_non_finite_denominator() -> None:
    with pytest.raises(ValueError, match=r"denominator must be finite"):
        make_q_filter([1.0, math.nan, 1.0], [], Structure(2, 2, 0))


def test_classical_structure_needs_a_nonzero_a_q() -> None:
    # n = k + q: b_m = a_q, so a_q = 0 would lower the numerator degree
    with pytest.raises(InvalidStructureError, match=r"b_m = 0"):
        make_q_filter([1.0, 0.0, 1.0], [], Structure(2, 1, 1))


@pytest.mark.parametrize(
    ("numerator", "denominator", "match"),
    [
        ([1.0, 1.0, 1.0], [1.0, 1.0], r"Q is improper: numerator degree 2 > denominator degree 1"),
        ([0.0], [1.0, 1.0], r"Q numerator is identically zero"),
        ([1.0], [0.0, 0.0], r"Q denominator is identically zero"),
    ],
)
def test_filter_coefficients_errors(numerator, denominator, match: str) -> None:
    with pytest.raises(InvalidStructureError, match=match):
        FilterCoefficients(np.array(numerator), np.array(denominator))


def test_filter_coefficients_trims_and_finds_structure() -> None:
    f = FilterCoefficients(np.array([2.0, 1.0, 0.0, 0.0]), np.array([2.0, 1.0, 0.5, 0.25, 0.0]))
    assert f.numerator.tolist() == [2.0, 1.0]
    assert f.denominator.tolist() == [2.0, 1.0, 0.5, 0.25]
    assert (f.order, f.relative_degree, f.internal_model_order) == (3, 2, 1)
    assert f.structure() == Structure(3, 2, 1)
    assert f.has_structure(Structure(3, 2, 0)) and not f.has_structure(Structure(3, 1, 0))
    mismatch = FilterCoefficients(np.array([1.0 + 2**-52]), np.array([1.0, 1.0]))
    assert mismatch.internal_model_order == -1 and mismatch.structure() is None
    biproper = FilterCoefficients(np.array([1.0, 2.0]), np.array([1.0, 1.0]))
    assert biproper.relative_degree == 0 and biproper.structure() is None


def test_internal_model_order_uses_exact_equality() -> None:
    a = np.array([1.0, 0.3, 0.03, 0.001])
    close = a[:3].copy()
    close[2] = np.nextafter(close[2], 1.0)
    f = FilterCoefficients(close, a)
    assert f.internal_model_order == 1  # one ulp apart is not a_2 = b_2


def test_transfer_function_round_trip_is_bit_exact() -> None:
    rng = np.random.default_rng(7)
    den = random_denominator(rng, 5, 123.0)
    f = make_q_filter(den, rng.normal(size=1) * den[3], Structure(5, 2, 2))
    transfer = f.to_transfer_function()
    # python-control stores descending powers
    np.testing.assert_array_equal(np.asarray(transfer.den[0][0]), den[::-1])
    np.testing.assert_array_equal(np.asarray(transfer.num[0][0]), f.numerator[::-1])
    back = as_filter_coefficients(transfer)
    assert np.array_equal(back.numerator, f.numerator) and np.array_equal(back.denominator, f.denominator)
    assert back.internal_model_order >= 2
    sensitivity = f.sensitivity_transfer_function()
    np.testing.assert_array_equal(np.asarray(sensitivity.num[0][0])[::-1], f.sensitivity_numerator())


def test_responses_and_poles_match_python_control() -> None:
    rng = np.random.default_rng(11)
    den = random_denominator(rng, 4, 3e3)
    f = make_q_filter(den, [den[2] * 0.7], Structure(4, 2, 1))
    transfer = f.to_transfer_function()
    omega = np.logspace(0, 6, 25)
    expected = np.array([complex(transfer(1j * w)) for w in omega])
    np.testing.assert_allclose(f.response(omega), expected, rtol=1e-11)
    np.testing.assert_allclose(f.sensitivity_response(omega), 1 - expected, rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(f.poles()), np.sort_complex(np.roots(den[::-1])), rtol=1e-9)
    assert f.frequency_scale == pytest.approx((den[0] / den[-1]) ** 0.25)


def test_sensitivity_response_has_the_exact_low_frequency_zero() -> None:
    """1 - Q ~ c s^(q+1) at low frequency: (1 - Q)/s^(q+1) tends to R(0)/N(0)."""
    den = np.array([1.0, 0.3, 0.03, 0.001])  # (0.1 s + 1)^3
    f = make_q_filter(den, [], Structure(3, 1, 2))
    limit = den[3] / den[0]  # R(0) / N(0): N - M = a_3 s^3
    for omega in (1e-12, 1e-8, 1e-4, 1.0):
        n_value = np.polyval(den[::-1], 1j * omega)
        value = f.sensitivity_response([omega], s_power=-3)[0]
        assert value == pytest.approx(limit / n_value, rel=1e-13)
        full = f.sensitivity_response([omega])[0]
        assert full == pytest.approx(limit * (1j * omega) ** 3 / n_value, rel=1e-13)
    assert f.sensitivity_response([0.0])[0] == 0.0
    assert f.sensitivity_response([0.0], s_power=-3)[0] == pytest.approx(limit)


def test_realizations_match_the_responses() -> None:
    den = np.array([1.0, 0.3, 0.03, 0.001])
    f = make_q_filter(den, [0.01], Structure(3, 1, 1))
    omega = np.logspace(-3, 4, 15)
    w0 = f.frequency_scale
    q_values = f.q_realization(w0).frequency_response(1j * omega / w0)[:, 0, 0]
    np.testing.assert_allclose(q_values, f.response(omega), rtol=1e-11)
    # s^(j0 + origin_power) R / N, here with the two exact zeros at s = 0 removed
    values = f.sensitivity_realization(w0, -2).frequency_response(1j * omega / w0)[:, 0, 0]
    np.testing.assert_allclose(values, f.sensitivity_response(omega, s_power=-2), rtol=1e-10)
    with pytest.raises(ValueError, match=r"more integrators than zeros of 1 - Q"):
        f.sensitivity_realization(w0, -3)


@pytest.mark.parametrize(
    ("system", "match"),
    [
        ("Q", r"q_filter must be a python-control TransferFunction or StateSpace, got str"),
        (np.array([1.0, 2.0]), r"got ndarray"),
        (control.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]]), r"q_filter must be SISO, got 2 outputs x 1 inputs"),
        (control.tf([1], [1, 0.5], 0.01), r"q_filter must be continuous time \(dt = 0\), got dt = 0\.01"),
        (control.tf([math.nan], [1, 1]), r"q_filter coefficients are not usable: Q numerator must be finite"),
        (control.tf([1, 1, 1], [1, 1]), r"Q is improper"),
    ],
)
def test_as_filter_coefficients_errors(system, match: str) -> None:
    with pytest.raises(InvalidStructureError, match=match):
        as_filter_coefficients(system)


def test_statespace_filter_is_accepted() -> None:
    f = as_filter_coefficients(control.ss(10 / (s + 10)))
    assert f.order == 1 and f.relative_degree == 1
    np.testing.assert_allclose(f.numerator / f.denominator[-1], [10.0])


def test_bandwidth_where_the_level_is_met_at_a_grid_point() -> None:
    """A second-order Butterworth filter has |Q(j w_b)| = 1/sqrt(2) exactly, and w_b is
    its frequency scale, a point of the search grid: there the grid's test and the
    refinement's saw the level on different sides (rounding) and Brent's method
    raised.  This filter came out of the classical route on hdd_fpw, q = 0."""
    f = make_q_filter([1.0, 3.60160788e-04, 6.48578966e-08], [], Structure(2, 2, 0))
    coefficients = as_filter_coefficients(f)
    w_b = 1.0 / math.sqrt(6.48578966e-08)
    assert coefficients.bandwidth() == pytest.approx(w_b, rel=1e-6)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_butterworth_bandwidth_is_its_corner(order: int) -> None:
    """|B_n(j w / w_b)| = 1 / sqrt(1 + (w / w_b)^(2 n)): the -3 dB point is w_b, over
    bandwidths spread over decades (each a grid point of the search)."""
    from qconvex.families import classical_filter

    for w_b in np.logspace(-2, 5, 29):
        coefficients = as_filter_coefficients(classical_filter("butterworth", Structure(order, order, 0), w_b))
        assert coefficients.bandwidth() == pytest.approx(w_b, rel=1e-9)

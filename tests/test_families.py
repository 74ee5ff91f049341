"""Binomial, Butterworth and Bessel denominators and the classical Q-filters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from qconvex import InvalidStructureError, Structure, classical_filter, family_denominator, family_poles
from qconvex.families import FAMILIES

CLASSICAL = [Structure(k + q, k, q) for k in range(1, 5) for q in range(0, 4)]


def polyval_ascending(coefficients, x):
    return np.polyval(np.asarray(coefficients)[::-1], x)


@pytest.mark.parametrize("order", range(1, 9))
@pytest.mark.parametrize("bandwidth", [1e-3, 1.0, 37.5, 2e5])
def test_binomial_denominator_is_exact(order: int, bandwidth: float) -> None:
    tau = 1.0 / bandwidth
    den = family_denominator("binomial", order, bandwidth)
    assert den.tolist() == [math.comb(order, i) * tau**i for i in range(order + 1)]
    assert den[0] == 1.0
    np.testing.assert_array_equal(family_poles("binomial", order, bandwidth), np.full(order, -bandwidth))


@pytest.mark.parametrize("order", range(1, 9))
@pytest.mark.parametrize("bandwidth", [0.01, 1.0, 250.0])
def test_butterworth_denominator(order: int, bandwidth: float) -> None:
    den = family_denominator("butterworth", order, bandwidth)
    assert den[0] == 1.0 and den.size == order + 1
    # |N(j w)|^2 = 1 + (w / w_b)^(2n): maximally flat, -3 dB at w_b
    omega = bandwidth * np.logspace(-2, 2, 41)
    np.testing.assert_allclose(np.abs(polyval_ascending(den, 1j * omega)) ** 2,
                               1 + (omega / bandwidth) ** (2 * order), rtol=1e-9)
    poles = family_poles("butterworth", order, bandwidth)
    np.testing.assert_allclose(np.abs(poles), bandwidth, rtol=1e-12)
    assert np.all(poles.real < 0)
    np.testing.assert_allclose(np.sort_complex(np.roots(den[::-1])), np.sort_complex(poles), rtol=1e-7)


@pytest.mark.parametrize("order", range(1, 9))
@pytest.mark.parametrize("bandwidth", [0.5, 1e3])
def test_bessel_denominator_has_its_3db_point_at_the_bandwidth(order: int, bandwidth: float) -> None:
    den = family_denominator("bessel", order, bandwidth)
    assert den[0] == 1.0 and den.size == order + 1
    assert abs(polyval_ascending(den, 1j * bandwidth)) == pytest.approx(math.sqrt(2), rel=1e-9)
    # Bessel polynomial shape: coefficients of theta_n(s) = sum (2n-k)!/(2^(n-k) k!(n-k)!) s^k, rescaled
    theta = np.array([math.factorial(2 * order - k) / (2 ** (order - k) * math.factorial(k)
                                                        * math.factorial(order - k)) for k in range(order + 1)])
    theta /= theta[0]
    ratio = den / theta  # = c^k for the frequency normalisation c
    c = ratio[1]
    np.testing.assert_allclose(ratio, c ** np.arange(order + 1), rtol=1e-9)
    poles = family_poles("bessel", order, bandwidth)
    np.testing.assert_allclose(np.sort_complex(np.roots(den[::-1])), np.sort_complex(poles), rtol=1e-6)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("structure", CLASSICAL, ids=str)
def test_classical_filter_structure_is_exact(family: str, structure: Structure) -> None:
    q = structure.internal_model_order
    f = classical_filter(family, structure, 12.5)
    den = family_denominator(family, structure.order, 12.5)
    np.testing.assert_array_equal(f.denominator, den)
    assert np.array_equal(f.numerator, den[: q + 1])  # b_i = a_i bit for bit, nothing else
    assert f.relative_degree == structure.relative_degree
    assert f.order == structure.order
    assert f.internal_model_order == q
    assert f.structure() == structure
    difference = f.sensitivity_numerator()
    assert np.all(difference[: q + 1] == 0.0) and difference[q + 1] != 0.0


def test_classical_filter_docstring_example() -> None:
    assert classical_filter("binomial", Structure(3, 2, 1), 10.0).numerator.tolist() == [1.0, 0.30000000000000004]


def test_binomial_overshoot_for_q1_matches_design_notes() -> None:
    """DESIGN.md section 4: binomial n = 3, q = 1 overshoots 1 by +2.27 dB."""
    f = classical_filter("binomial", Structure(3, 2, 1), 1.0)
    omega = np.logspace(-2, 2, 20001)
    peak_db = 20 * np.log10(np.abs(f.response(omega)).max())
    assert peak_db == pytest.approx(2.27, abs=0.005)
    # and with q = 0 the binomial filter never exceeds 1
    assert np.abs(classical_filter("binomial", Structure(3, 3, 0), 1.0).response(omega)).max() <= 1.0


@pytest.mark.parametrize("structure", [Structure(3, 1, 0), Structure(4, 2, 1), Structure(5, 1, 1)], ids=str)
@pytest.mark.parametrize("family", FAMILIES)
def test_classical_filter_needs_n_equal_k_plus_q(family: str, structure: Structure) -> None:
    k, q = structure.relative_degree, structure.internal_model_order
    with pytest.raises(InvalidStructureError,
                       match=rf"fits only structures with n = k \+ q; .* Use Structure\({k + q}, {k}, {q}\)"):
        classical_filter(family, structure, 1.0)


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        (("chebyshev", 3, 1.0), r"unknown pole family 'chebyshev'"),
        (("binomial", 0, 1.0), r"order must be an integer >= 1, got 0"),
        (("butterworth", 2.0, 1.0), r"order must be an integer >= 1, got 2\.0"),
        (("bessel", True, 1.0), r"order must be an integer >= 1, got True"),
        (("binomial", 2, 0.0), r"bandwidth must be finite and > 0 rad/s, got 0\.0"),
        (("binomial", 2, -3.0), r"bandwidth must be finite and > 0"),
        (("butterworth", 2, math.nan), r"bandwidth must be finite and > 0"),
        (("bessel", 2, math.inf), r"bandwidth must be finite and > 0"),
    ],
)
def test_family_errors(arguments, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        family_denominator(*arguments)
    with pytest.raises(ValueError, match=match):
        family_poles(*arguments)


@given(
    family=st.sampled_from(FAMILIES),
    k=st.integers(1, 5),
    q=st.integers(0, 4),
    log_bandwidth=st.floats(-4.0, 6.0),
)
def test_property_classical_filter_structure_is_exact(family, k, q, log_bandwidth) -> None:
    structure = Structure(k + q, k, q)
    bandwidth = 10.0**log_bandwidth
    f = classical_filter(family, structure, bandwidth)
    assert np.array_equal(f.numerator, f.denominator[: q + 1])
    assert (f.order, f.relative_degree, f.internal_model_order) == (k + q, k, q)
    assert np.all(f.sensitivity_numerator()[: q + 1] == 0.0)
    poles = f.poles()
    assert np.all(poles.real < 0)
    # repeated binomial roots are ill-conditioned (error ~ eps^(1/n)); compare the
    # polynomials they reconstruct (backward stable) in the scaled variable s / w_b
    expected = np.real(np.poly(family_poles(family, k + q, bandwidth) / bandwidth))
    np.testing.assert_allclose(np.real(np.poly(poles / bandwidth)), expected, rtol=1e-9, atol=1e-9)

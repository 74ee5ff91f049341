"""Sampled Q-filters in the delta operator: exact maps, structure in delta and in z, frequencies."""

from __future__ import annotations

import math
from fractions import Fraction

import control
import numpy as np
import pytest
import scipy.signal

from qconvex import Structure, classical_filter
from qconvex.errors import InvalidGridError, InvalidStructureError
from qconvex.export import discretize
from qconvex.sampled import (
    DeltaFilter,
    as_delta_filter,
    delta_variable,
    from_w_plane_frequency,
    make_delta_filter,
    nyquist_frequency,
    sampled_grid,
    to_w_plane_frequency,
    validate_sampled_grid,
)
from qconvex.sampled.delta import Z_STRUCTURE_TOLERANCE
from qconvex.sampled.polynomials import (
    UNIT_ROUNDOFF,
    deflate_unit_root,
    delta_to_w,
    delta_to_z,
    z_derivative_residuals,
    z_to_delta,
)

HDD_TS = 60.0 / 7200.0 / 220.0


def random_delta_filter(rng, structure: Structure, bandwidth: float, ts: float) -> DeltaFilter:
    """A stable filter of the structure with poles spread around the bandwidth."""
    n = structure.order
    poles = -bandwidth * rng.uniform(0.5, 2.0, n)
    denominator = np.real(np.poly(poles / bandwidth))[::-1]
    denominator = denominator / denominator[0] * bandwidth ** -np.arange(n + 1.0)
    free = rng.normal(size=structure.free_coefficients) * bandwidth ** -np.arange(
        structure.internal_model_order + 1.0, structure.numerator_degree + 1.0)
    return make_delta_filter(denominator, free, structure, ts)


# -- exact coefficient maps ------------------------------------------------------------


def test_delta_to_z_is_the_correctly_rounded_exact_image():
    ts = 0.3
    delta = np.array([1.0, 0.7, 0.11, 0.013])
    exact = [Fraction(0)] * 4
    for i, a in enumerate(delta):          # a_i ((z - 1) / Ts)^i, expanded by hand
        for l in range(i + 1):
            exact[l] += Fraction(a) * math.comb(i, l) * (-1) ** (i - l) / Fraction(ts) ** i
    assert delta_to_z(delta, ts).tolist() == [float(v) for v in exact]


def test_z_to_delta_inverts_delta_to_z_on_exact_inputs():
    ts = 0.25                               # a power of two: both maps are exact here
    delta = np.array([1.0, 0.5, 0.125, 0.0625])
    assert z_to_delta(delta_to_z(delta, ts), ts).tolist() == delta.tolist()


def test_delta_to_w_matches_the_substitution_at_random_points():
    rng = np.random.default_rng(1)
    ts, degree = 0.01, 4
    coefficients = rng.normal(size=3)
    w = rng.normal(size=5) * 30 + 1j * rng.normal(size=5) * 30
    alpha = ts / 2
    expected = (1 - alpha * w) ** degree * np.polyval(coefficients[::-1], w / (1 - alpha * w))
    got = np.polyval(delta_to_w(coefficients, degree, ts)[::-1], w)
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_deflate_unit_root_counts_exact_factors_only():
    count, rest = deflate_unit_root(np.poly([1.0, 1.0, -1.0, 0.3])[::-1], 1, 1e-12)
    assert count == 2
    np.testing.assert_allclose(rest, np.poly([-1.0, 0.3])[::-1], rtol=1e-14)
    count, _ = deflate_unit_root(np.poly([1.0 - 1e-6, 0.3])[::-1], 1, 1e-12)
    assert count == 0
    count, rest = deflate_unit_root(np.poly([-1.0, 0.5])[::-1], -1, 1e-12)
    assert count == 1 and rest.tolist() == [-0.5, 1.0]


def test_deflate_unit_root_rejects_other_roots():
    with pytest.raises(ValueError, match="root must be 1 or -1"):
        deflate_unit_root([1.0, 1.0], 2, 1e-12)


# -- structure in delta and its consequence in z --------------------------------------


@pytest.mark.parametrize("n, k, q", [(1, 1, 0), (3, 2, 1), (4, 1, 2), (6, 3, 2), (5, 2, 3)])
@pytest.mark.parametrize("bandwidth_ts", [0.3, 1e-2, 1e-4])
def test_structure_is_exact_in_delta_and_holds_in_z_to_the_stated_tolerance(n, k, q, bandwidth_ts):
    rng = np.random.default_rng(n * 100 + k * 10 + q)
    ts = HDD_TS
    f = random_delta_filter(rng, Structure(n, k, q), bandwidth_ts / ts, ts)
    assert (f.order, f.relative_degree, f.internal_model_order) == (n, k, q)
    assert np.all(f.numerator[: q + 1] == f.denominator[: q + 1])
    residuals = f.z_structure_residuals()
    assert residuals.shape == (q + 1,)
    assert np.all(residuals <= Z_STRUCTURE_TOLERANCE)
    # one derivative beyond q is not a zero, so the check can fail.  Its relative size
    # shrinks like (w Ts)^(n - q - 1): for slow filters z-coefficients barely tell the
    # orders apart, which is why the structure lives in delta.
    num, den = f.z_coefficients()
    beyond = z_derivative_residuals(num, den, q + 2)[-1]
    assert beyond > 1e3 * Z_STRUCTURE_TOLERANCE or (bandwidth_ts < 1e-3 and beyond > 0)


def test_relative_degree_in_z_is_the_delay_of_the_impulse_response_in_samples():
    ts = 1e-3
    for k in (1, 2, 3):
        f = random_delta_filter(np.random.default_rng(k), Structure(4, k, 0), 200.0, ts)
        num, den = f.z_coefficients()
        _, (response,) = scipy.signal.dimpulse((num[::-1], den[::-1], ts), n=8)
        response = response.ravel()
        assert np.all(response[:k] == 0.0) and response[k] != 0.0


def test_poles_in_z_are_one_plus_ts_times_the_delta_poles():
    ts = 1e-2
    f = random_delta_filter(np.random.default_rng(3), Structure(4, 2, 1), 20.0, ts)
    _, den = f.z_coefficients()
    np.testing.assert_allclose(np.sort_complex(np.roots(den[::-1])), np.sort_complex(f.z_poles()),
                               rtol=1e-9)
    assert f.is_stable and f.spectral_radius == pytest.approx(np.max(np.abs(f.z_poles())))


def test_response_on_the_circle_matches_python_control_in_z():
    ts = HDD_TS
    f = random_delta_filter(np.random.default_rng(4), Structure(5, 2, 2), 3e3, ts)
    omega = np.logspace(0, math.log10(nyquist_frequency(ts)), 50)
    tf = f.to_transfer_function()
    assert tf.dt == ts
    expected = tf(np.exp(1j * omega * ts))
    np.testing.assert_allclose(f.response(omega), expected, rtol=1e-9)
    # 1 - Q from z-coefficients cancels at low frequency (the reason for delta): compare
    # where |1 - Q| > 1e-3 only; the low end is checked against its asymptote below
    sensitivity = f.sensitivity_transfer_function()(np.exp(1j * omega * ts))
    keep = np.abs(sensitivity) > 1e-3
    assert keep.sum() > 10
    np.testing.assert_allclose(f.sensitivity_response(omega)[keep], sensitivity[keep], rtol=1e-6)


def test_sensitivity_response_is_accurate_where_one_minus_q_cancels():
    ts, q = 1e-3, 2
    f = random_delta_filter(np.random.default_rng(5), Structure(5, 2, q), 100.0, ts)
    omega = np.array([1e-6, 1e-4])
    # 1 - Q = delta^(q+1) R / N: its leading behaviour is (N - M)_(q+1) delta^(q+1) / a_0
    expected = (f.sensitivity_numerator()[q + 1] / f.denominator[0]) * delta_variable(omega, ts) ** (q + 1)
    np.testing.assert_allclose(f.sensitivity_response(omega), expected, rtol=1e-3)
    assert np.all(np.abs(f.sensitivity_response(omega, s_power=-(q + 1))) > 0)


def test_delta_response_approaches_the_continuous_response_as_ts_shrinks():
    structure = Structure(3, 2, 1)
    continuous = classical_filter("binomial", structure, 100.0)
    omega = np.array([10.0, 100.0, 300.0])
    errors = []
    for ts in (1e-3, 1e-4, 1e-5):
        f = DeltaFilter(continuous, ts)   # the same coefficients, now in delta
        errors.append(np.max(np.abs(f.response(omega) - continuous.response(omega))))
    assert errors[0] > 5 * errors[1] > 25 * errors[2] and errors[2] < 1e-2


def test_tustin_of_a_continuous_binomial_filter_has_the_internal_model():
    ts = HDD_TS
    for q in (0, 1, 2):
        structure = Structure(q + 2, 2, q)
        continuous = classical_filter("binomial", structure, 2e4)
        discrete = discretize(continuous, ts, method="tustin").transfer_function
        f = as_delta_filter(discrete, ts)
        assert f.internal_model_order == q
        assert f.relative_degree == 0            # Tustin puts the k zeros at z = -1
        assert f.snapped_mismatch < 1e-12
        num_z = np.asarray(discrete.num[0][0], dtype=float)[::-1]
        den_z = np.asarray(discrete.den[0][0], dtype=float)[::-1]
        assert np.all(z_derivative_residuals(num_z, den_z, q + 1) < 1e-12)


def test_zoh_keeps_only_the_step_internal_model():
    ts = 1e-3
    continuous = classical_filter("binomial", Structure(3, 2, 1), 300.0)
    f = as_delta_filter(discretize(continuous, ts, method="zoh").transfer_function, ts)
    assert f.internal_model_order == 0    # ZOH keeps Q(1) = 1 but not the ramp model


def test_round_trip_through_z_keeps_the_filter():
    ts = HDD_TS
    f = random_delta_filter(np.random.default_rng(6), Structure(4, 2, 1), 5e3, ts)
    g = as_delta_filter(f.to_transfer_function(), ts)
    assert g.internal_model_order == 1 and g.relative_degree == 2
    scale = f.denominator[0] / g.denominator[0]
    np.testing.assert_allclose(g.denominator * scale, f.denominator, rtol=1e-8)
    np.testing.assert_allclose(g.numerator * scale, f.numerator, rtol=1e-8)


def test_w_plane_image_keeps_the_structure_bit_for_bit_and_the_response():
    ts = HDD_TS
    f = random_delta_filter(np.random.default_rng(7), Structure(5, 2, 2), 4e3, ts)
    w = f.w_plane()
    assert w.order == 5 and w.internal_model_order >= 2
    assert np.all(w.numerator[:3] == w.denominator[:3])
    omega = np.array([10.0, 1e3, 3e4, 8e4])
    nu = to_w_plane_frequency(omega, ts)
    np.testing.assert_allclose(w.response(nu), f.response(omega), rtol=1e-9)
    # the relative degree in z is k zeros at w = 2 / Ts
    zeros = np.roots(w.numerator[::-1])
    assert np.sum(np.abs(zeros - 2 / ts) < 1e-4 * 2 / ts) == 2


# -- errors ------------------------------------------------------------------------------


@pytest.mark.parametrize("ts", [0.0, -1e-3, math.nan, math.inf, True, "1e-3"])
def test_invalid_sampling_time_is_rejected(ts):
    with pytest.raises(ValueError, match="sampling_time must be"):
        make_delta_filter([1.0, 1.0], [], Structure(1, 1, 0), ts)


def test_as_delta_filter_rejects_continuous_and_other_sampling_times():
    with pytest.raises(InvalidStructureError, match="discrete time with dt = Ts"):
        as_delta_filter(control.tf([1.0], [1.0, 1.0]), 0.1)
    with pytest.raises(InvalidStructureError, match="discrete time with dt = Ts"):
        as_delta_filter(control.tf([0.5], [1.0, -0.5], 0.2), 0.1)
    with pytest.raises(InvalidStructureError, match="discrete time with dt = Ts"):
        as_delta_filter(control.tf([0.5], [1.0, -0.5], True), 0.1)
    f = make_delta_filter([1.0, 1.0], [], Structure(1, 1, 0), 0.2)
    with pytest.raises(InvalidStructureError, match="sampling time 0.2"):
        as_delta_filter(f, 0.1)


def test_as_delta_filter_rejects_non_causal_and_non_siso_filters():
    with pytest.raises(InvalidStructureError, match="not causal"):
        as_delta_filter(control.tf([1.0, 0.0, 0.0], [1.0, -0.5], 0.1), 0.1)
    with pytest.raises(InvalidStructureError, match="SISO"):
        as_delta_filter(control.tf([[[1.0], [1.0]]], [[[1.0, -0.5], [1.0, -0.5]]], 0.1), 0.1)
    with pytest.raises(InvalidStructureError, match="TransferFunction"):
        as_delta_filter("Q", 0.1)


def test_make_delta_filter_checks_the_structure():
    with pytest.raises(InvalidStructureError, match="free numerator"):
        make_delta_filter([1.0, 2.0, 1.0], [1.0], Structure(2, 2, 0), 0.1)


# -- frequencies ------------------------------------------------------------------------


def test_delta_variable_is_exact_where_the_exponential_cancels():
    ts = 1e-3
    omega = np.array([1e-9, 1e-3, 1.0, 1000.0, math.pi / ts])
    direct = (np.exp(1j * omega * ts) - 1) / ts
    np.testing.assert_allclose(delta_variable(omega[2:], ts), direct[2:], rtol=1e-12)
    np.testing.assert_allclose(delta_variable(omega[:1], ts), 1j * omega[:1], rtol=1e-12)
    assert delta_variable([math.pi / ts], ts)[0] == pytest.approx(-2 / ts, rel=1e-15)


def test_w_plane_frequency_map_round_trip_and_nyquist():
    ts = HDD_TS
    omega = np.array([1.0, 1e3, 5e4, 8e4])
    np.testing.assert_allclose(from_w_plane_frequency(to_w_plane_frequency(omega, ts), ts), omega, rtol=1e-13)
    assert to_w_plane_frequency([math.pi / ts], ts)[0] == math.inf
    assert from_w_plane_frequency([math.inf], ts)[0] == pytest.approx(math.pi / ts, rel=1e-15)


def test_grid_validation_rejects_frequencies_above_nyquist():
    ts = 1e-3
    nyquist = math.pi / ts
    assert validate_sampled_grid([1.0, nyquist * (1 + 1e-14)], ts)[-1] == nyquist
    with pytest.raises(InvalidGridError, match="above the Nyquist frequency"):
        validate_sampled_grid([1.0, 1.01 * nyquist], ts)
    with pytest.raises(InvalidGridError, match="strictly below pi/Ts"):
        validate_sampled_grid([1.0, nyquist], ts, allow_nyquist=False)
    with pytest.raises(InvalidGridError, match="positive"):
        validate_sampled_grid([-1.0, 1.0], ts)


def test_sampled_grid_ends_at_or_below_nyquist():
    ts = 1e-3
    grid = sampled_grid(ts, 1.0, 100, include=[5.0, 1e6])
    assert grid[-1] == math.pi / ts and 5.0 in grid and grid.max() <= math.pi / ts
    assert sampled_grid(ts, 1.0, 100, include_nyquist=False)[-1] < math.pi / ts
    with pytest.raises(InvalidGridError, match="lowest grid frequency"):
        sampled_grid(ts, 1e4, 100)
    with pytest.raises(InvalidGridError, match="points must be"):
        sampled_grid(ts, 1.0, 1)


def test_unit_roundoff_constant():
    assert UNIT_ROUNDOFF == np.finfo(float).eps / 2

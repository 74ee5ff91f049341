"""Continuous-frequency certificates of magnitude inequalities (qconvex.magnitude_bounds).

Every certificate is compared with an independent computation: python-control's own
frequency response on dense grids, closed-form peaks of second-order sections, and
cases with a violation squeezed between grid points or touching the bound.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.optimize

from qconvex.errors import InvalidWeightError
from qconvex.magnitude_bounds import (
    CertificateStatus,
    FactoredMagnitude,
    MagnitudeInequality,
    certify,
    norm_inequality,
    upper_bound_inequality,
)

RESONANCE_DAMPING = 0.1
RESONANCE = control.tf([100.0], [1.0, 2.0 * RESONANCE_DAMPING * 10.0, 100.0])
#: closed-form peak of 100 / (s^2 + 2 zeta 10 s + 100)
RESONANCE_PEAK = 1.0 / (2.0 * RESONANCE_DAMPING * math.sqrt(1.0 - RESONANCE_DAMPING**2))


def random_system(rng: np.random.Generator, order: int) -> control.TransferFunction:
    """A stable random SISO system with poles and zeros spread over 1e-1..1e3 rad/s."""
    poles = []
    while len(poles) < order:
        w = 10 ** rng.uniform(-1, 3)
        if order - len(poles) >= 2 and rng.uniform() < 0.6:
            zeta = 10 ** rng.uniform(-2.5, -0.3)
            poles += [complex(-zeta * w, w * math.sqrt(1 - zeta**2)), complex(-zeta * w, -w * math.sqrt(1 - zeta**2))]
        else:
            poles.append(complex(-w))
    zeros = [complex(-10 ** rng.uniform(-1, 3)) * rng.choice([1, -1]) for _ in range(order - rng.integers(0, 2))]
    num = np.real(np.poly(zeros)) if zeros else np.array([1.0])
    return control.tf(num, np.real(np.poly(poles)))


def dense_peak(system: control.TransferFunction, points: int = 400_001) -> tuple[float, float]:
    """sup |G(jw)| by python-control on a dense grid with w = 0, refined by Brent's method."""
    omega = np.concatenate([[0.0], np.logspace(-4, 6, points)])
    values = np.abs(system(1j * omega))
    index = int(np.argmax(values))
    if 0 < index < omega.size - 1:
        result = scipy.optimize.minimize_scalar(
            lambda w: -abs(system(1j * w)), bounds=(omega[index - 1], omega[index + 1]),
            method="bounded", options={"xatol": 1e-12 * omega[index]})
        if -result.fun > values[index]:
            return float(-result.fun), float(result.x)
    return float(values[index]), float(omega[index])


# --------------------------------------------------------------------------- #
# factored magnitudes and enclosures
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("seed", range(5))
def test_factored_magnitude_matches_python_control(seed):
    rng = np.random.default_rng(seed)
    system = random_system(rng, 5)
    omega = np.logspace(-3, 5, 500)
    factored = FactoredMagnitude.from_system(system)
    np.testing.assert_allclose(factored.magnitude(omega), np.abs(system(1j * omega)), rtol=1e-9)
    assert factored.log_error < 1e-9


def test_exact_roots_at_the_origin_cancel_analytically():
    s = control.tf("s")
    loop_den = np.array([0.0, 0.0, 1.0, 1.0])  # s^2 (s + 1), ascending
    sensitivity = FactoredMagnitude.from_polynomials([loop_den], [[10.0, 0.0, 1.0, 1.0]])
    assert sensitivity.origin == 2
    weight = FactoredMagnitude.from_system(3 / s**2)
    product = sensitivity * weight
    assert product.origin == 0 and product.low_frequency_power == 0
    # |S0 W| -> 3 / 10 as w -> 0, computed without forming 0 * inf
    assert product.magnitude(np.array([0.0]))[0] == pytest.approx(0.3, rel=1e-14)
    assert product.low_frequency_coefficient == pytest.approx(0.3, rel=1e-14)
    assert product.high_frequency_power == -2


@pytest.mark.parametrize("seed", range(4))
def test_interval_enclosures_contain_every_sample(seed):
    """log|G| and its derivative stay inside the closed-form enclosures (both charts)."""
    rng = np.random.default_rng(100 + seed)
    magnitude = FactoredMagnitude.from_system(random_system(rng, 6) * control.tf([1, 0], [1]))
    for chart in (magnitude.low_chart(), magnitude.high_chart()):
        for _ in range(40):
            a = 10 ** rng.uniform(-3, 3)
            b = a * (1 + 10 ** rng.uniform(-4, 0.5))
            t = np.linspace(a, b, 2001)
            values = chart.log_value(t)
            lo, hi = chart.log_range(np.array([a]), np.array([b]))
            assert np.all(values >= lo[0] - 1e-12) and np.all(values <= hi[0] + 1e-12)
            derivative = np.gradient(values, t)[1:-1]
            dlo, dhi = chart.log_derivative_range(np.array([a]), np.array([b]))
            spread = 1e-6 * max(abs(dlo[0]), abs(dhi[0]), 1.0)
            assert np.all(derivative >= dlo[0] - spread) and np.all(derivative <= dhi[0] + spread)


def test_high_frequency_chart_is_the_same_function():
    magnitude = FactoredMagnitude.from_system(RESONANCE * control.tf([1, 3], [1, 50]))
    omega = np.logspace(-2, 4, 200)
    np.testing.assert_allclose(magnitude.high_chart().log_value(1.0 / omega),
                               magnitude.low_chart().log_value(omega), rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- #
# certificates against dense grids and closed forms
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("gap", [0.05, 1e-3])
def test_certificate_agrees_with_a_dense_grid(seed, gap):
    """Scaled to peak 1/(1+gap): proven; scaled to peak (1+gap): violated, at the peak."""
    rng = np.random.default_rng(seed)
    system = random_system(rng, int(rng.integers(2, 7)))
    peak, where = dense_peak(system)
    magnitude = FactoredMagnitude.from_system(system)

    below = certify(norm_inequality(magnitude.scaled(1.0 / (peak * (1 + gap)))))
    assert below.proven and below.status is CertificateStatus.PROVEN
    # the true minimum margin is 1/(peak_true * scale) - 1 <= gap (dense grid peak <= true peak)
    assert below.margin_lower_bound <= below.worst_margin <= gap * (1 + 1e-9)
    assert below.worst_margin == pytest.approx(gap, rel=1e-6)
    assert below.margin_lower_bound > 0

    above = certify(norm_inequality(magnitude.scaled((1 + gap) / peak)))
    assert not above.proven and above.status is CertificateStatus.VIOLATED
    assert above.worst_margin == pytest.approx(1 / (1 + gap) - 1, rel=1e-6)
    # the worst frequency found is where python-control sees the peak (or w -> 0 for a DC peak)
    worst = above.worst_frequency
    assert abs(system(1j * worst)) == pytest.approx(peak, rel=1e-6)
    assert worst == pytest.approx(where, rel=1e-3, abs=1e-6)  # a flat DC peak: anywhere near 0
    assert above.unproven_intervals


def test_resonance_squeezed_between_grid_points_is_found_and_refused():
    """A grid misses the narrow violation; a dense grid on the interval and the certificate find it."""
    grid = np.logspace(-2, 4, 601)
    index = 400
    w_r = math.sqrt(grid[index] * grid[index + 1])
    zeta = 1e-4
    # |G| = 0.5 away from w_r, 1.5 at w_r: |G| <= 1 fails only within ~zeta w_r of w_r
    system = 0.5 * control.tf([1, 6 * zeta * w_r, w_r**2], [1, 2 * zeta * w_r, w_r**2])
    assert np.max(np.abs(system(1j * grid))) < 0.51
    between = np.linspace(grid[index], grid[index + 1], 200_001)
    assert np.max(np.abs(system(1j * between))) > 1.49
    certificate = certify(norm_inequality(FactoredMagnitude.from_system(system)))
    assert not certificate.proven and certificate.status is CertificateStatus.VIOLATED
    assert certificate.worst_margin == pytest.approx(1 / 1.5 - 1, abs=1e-6)
    assert certificate.worst_frequency == pytest.approx(w_r, rel=1e-6)
    assert any(low <= w_r <= high for low, high in certificate.unproven_intervals)


def test_touching_the_bound_is_not_proven_and_a_tiny_gap_is():
    magnitude = FactoredMagnitude.from_system(RESONANCE)
    touching = certify(norm_inequality(magnitude.scaled(1.0 / RESONANCE_PEAK)))
    assert not touching.proven
    assert abs(touching.worst_margin) < 1e-9
    assert touching.worst_frequency == pytest.approx(10 * math.sqrt(1 - 2 * RESONANCE_DAMPING**2), rel=1e-6)
    tiny = certify(norm_inequality(magnitude.scaled((1 - 1e-8) / RESONANCE_PEAK)))
    assert tiny.proven
    assert tiny.worst_margin == pytest.approx(1e-8, rel=1e-3)
    assert 0 < tiny.margin_lower_bound <= tiny.worst_margin


def test_required_margin_is_honoured():
    magnitude = FactoredMagnitude.from_system(RESONANCE).scaled(1.0 / (RESONANCE_PEAK * 1.2))
    assert certify(norm_inequality(magnitude), 0.19).proven
    refused = certify(norm_inequality(magnitude), 0.21)
    assert refused.status is CertificateStatus.VIOLATED
    assert refused.worst_margin == pytest.approx(0.2, rel=1e-7)


@pytest.mark.parametrize(
    "system, where",
    [
        (control.tf([1, 0], [1, 1]), math.inf),  # |s/(s+1)| -> 1 as w -> inf: touches in the limit
        (control.tf([1], [1, 1]), 0.0),          # |1/(s+1)| = 1 at w = 0
        (control.tf([1], [1, 0]), 0.0),          # unbounded at w = 0
    ],
)
def test_limits_at_zero_and_infinity_count(system, where):
    certificate = certify(norm_inequality(FactoredMagnitude.from_system(system)))
    assert certificate.status is CertificateStatus.VIOLATED
    assert certificate.worst_frequency == where


def test_asymptotes_with_integrators_are_proven():
    """|W S0| with W = 1/s^2 and S0 of L = 10/(s^2 (s+1)): finite at w = 0, certified."""
    s = control.tf("s")
    loop = 10 / (s**2 * (s + 1))
    sensitivity = FactoredMagnitude.from_polynomials([[0, 0, 1, 1]], [[10, 0, 1, 1]])
    product = sensitivity * FactoredMagnitude.from_system(1 / s**2)
    omega = np.logspace(-5, 4, 400_001)
    values = np.abs(1 / (1 + loop(1j * omega))) / omega**2
    peak = max(float(values.max()), 0.1)
    certificate = certify(norm_inequality(product.scaled(1 / (peak * 1.01))))
    assert certificate.proven
    assert certificate.worst_margin == pytest.approx(0.01, rel=1e-4)


def test_imaginary_axis_pole_is_refused_at_its_frequency():
    certificate = certify(norm_inequality(FactoredMagnitude.from_system(control.tf([0.1], [1, 0, 4]))))
    assert certificate.status is CertificateStatus.VIOLATED
    assert certificate.worst_frequency == pytest.approx(2.0, rel=1e-6)


def test_offsets_and_upper_bound_form_agree_with_a_dense_grid():
    """(1 + mu)|A| + |B| <= 1 and |lower| (1 + mu) <= |upper| against direct evaluation."""
    s = control.tf("s")
    a = 0.3 * RESONANCE
    b = 0.5 * s / (s + 30)
    inequality = MagnitudeInequality(FactoredMagnitude.from_system(a), (FactoredMagnitude.from_system(b),))
    omega = np.logspace(-3, 5, 400_001)
    direct = (1 - np.abs(b(1j * omega))) / np.abs(a(1j * omega)) - 1
    np.testing.assert_allclose(inequality.margin(omega[::1000]), direct[::1000], rtol=1e-10)
    certificate = certify(inequality)
    assert certificate.worst_margin == pytest.approx(direct.min(), rel=1e-5)
    assert certificate.proven == (direct.min() > 0)

    upper = upper_bound_inequality(FactoredMagnitude.from_system(a), FactoredMagnitude.from_system(2 + 0 * s))
    ratio = 2 / np.abs(a(1j * omega)) - 1
    assert certify(upper).worst_margin == pytest.approx(ratio.min(), rel=1e-5)


def test_margin_at_infinity_is_the_limit():
    inequality = norm_inequality(FactoredMagnitude.from_system(control.tf([0.5, 0], [1, 1])))
    assert inequality.margin(np.array([np.inf]))[0] == pytest.approx(1.0)


# --------------------------------------------------------------------------- #
# limits and errors
# --------------------------------------------------------------------------- #


def test_limits_stop_the_search_and_say_so():
    magnitude = FactoredMagnitude.from_system(RESONANCE).scaled((1 - 1e-10) / RESONANCE_PEAK)
    by_depth = certify(norm_inequality(magnitude), max_depth=1)
    assert by_depth.status is CertificateStatus.UNDECIDED and "depth limit 1" in by_depth.message
    by_count = certify(norm_inequality(magnitude), max_intervals=60)
    assert by_count.status is CertificateStatus.UNDECIDED and "interval limit 60" in by_count.message
    assert by_count.unproven_intervals
    assert "undecided" in by_count.summary() and "undecided" in repr(by_count)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"margin": -1.0}, "margin must be finite and > -1"),
        ({"margin": math.nan}, "margin must be finite"),
        ({"max_depth": -1}, "max_depth must be an integer >= 0"),
        ({"max_intervals": 0}, "max_intervals must be an integer >= 1"),
        ({"rounding_slack": 0.1}, r"rounding_slack must be in \[0, 1e-3\)"),
        ({"time_limit": 0.0}, "time_limit must be a positive number"),
    ],
)
def test_invalid_certificate_options_are_rejected(options, match):
    inequality = norm_inequality(FactoredMagnitude.from_system(RESONANCE))
    with pytest.raises(ValueError, match=match):
        certify(inequality, **options)


def test_invalid_factored_magnitudes_are_rejected():
    with pytest.raises(InvalidWeightError, match="gain of a factored magnitude must be finite and > 0"):
        FactoredMagnitude(0.0, 0, [], [])
    with pytest.raises(InvalidWeightError, match="must not contain exact roots at s = 0"):
        FactoredMagnitude(1.0, 0, [0.0], [])
    with pytest.raises(InvalidWeightError, match="must be finite"):
        FactoredMagnitude(1.0, 0, [np.nan], [])
    with pytest.raises(InvalidWeightError, match="not all zero"):
        FactoredMagnitude.from_polynomials([[0.0, 0.0]])
    with pytest.raises(InvalidWeightError, match="TransferFunction or StateSpace"):
        FactoredMagnitude.from_system(control.frd([1.0, 1.0], [1.0, 2.0]))
    with pytest.raises(InvalidWeightError, match="continuous-time"):
        FactoredMagnitude.from_system(control.tf([1], [1, 0.5], 0.1))
    with pytest.raises(InvalidWeightError, match="SISO"):
        FactoredMagnitude.from_system(control.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))))
    with pytest.raises(InvalidWeightError, match="FactoredMagnitude objects"):
        MagnitudeInequality(RESONANCE)


def test_from_roots_counts_origin_roots():
    magnitude = FactoredMagnitude.from_roots(-2.0, [0.0, -1.0], [0.0, 0.0, -3.0])
    assert magnitude.origin == -1 and magnitude.gain == 2.0
    omega = np.array([0.5, 2.0])
    expected = 2 * np.abs(1j * omega + 1) / (omega**2 * np.abs(1j * omega + 3)) * omega
    np.testing.assert_allclose(magnitude.magnitude(omega), expected, rtol=1e-14)

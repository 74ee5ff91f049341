"""Exact zero-order-hold discretisation of plants with (fractional) delay, and the plant-family check."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from qconvex import Structure
from qconvex.errors import InvalidGridError
from qconvex.sampled import delta_variable, make_delta_filter
from qconvex.sampled.plants import (
    check_plant_family,
    sampled_multiplicative_errors,
    sampled_plant,
    sampled_plant_response,
    split_delay,
)

HDD_TS = 60.0 / 7200.0 / 220.0


def first_order_closed_form(a: float, b: float, ts: float, delay: float, z: np.ndarray) -> np.ndarray:
    """ZOH equivalent of b / (s + a) e^(-s Td), by the modified z-transform."""
    split = split_delay(delay, ts)
    tau = split.fraction
    phi = math.exp(-a * ts)
    gamma0 = b * (1 - math.exp(-a * (ts - tau))) / a
    gamma1 = math.exp(-a * (ts - tau)) * b * (1 - math.exp(-a * tau)) / a
    return z ** (-split.samples) * (gamma0 * z + gamma1) / (z * (z - phi))


@pytest.mark.parametrize("delay", [0.0, 0.03, 0.1, 0.2, 0.25, 0.37])
def test_first_order_plant_with_fractional_delay_matches_the_modified_z_transform(delay):
    ts, a, b = 0.1, 3.0, 2.0
    plant = control.tf([b], [1.0, a])
    omega = np.array([0.5, 3.0, 20.0, math.pi / ts])
    z = np.exp(1j * omega * ts)
    expected = first_order_closed_form(a, b, ts, delay, z)
    np.testing.assert_allclose(sampled_plant_response(plant, ts, omega, delay), expected, rtol=1e-12)
    discrete = sampled_plant(plant, ts, delay)
    assert discrete.dt == ts
    np.testing.assert_allclose(discrete(z), expected, rtol=1e-12)


def test_impulse_response_matches_the_sampled_continuous_response():
    # a unit pulse held for one sample, delayed by Td = 1.4 Ts, into b / (s + a)
    ts, a, b, delay = 0.1, 2.0, 1.5, 0.14
    discrete = sampled_plant(control.tf([b], [1.0, a]), ts, delay)
    t = np.arange(8) * ts
    on, off = delay, delay + ts
    level = lambda time: (b / a) * (1 - np.exp(-a * np.clip(time - on, 0.0, None)))
    expected = np.where(t <= off, level(t), level(off) * np.exp(-a * (t - off)))
    expected = np.where(t <= on, 0.0, expected)
    u = np.zeros(8)
    u[0] = 1.0
    response = control.forced_response(discrete, T=t, U=u).outputs
    np.testing.assert_allclose(response, expected, atol=1e-14)


def test_integer_delays_match_python_control_zoh_and_pure_delays():
    ts = 1e-3
    plant = control.tf([4e4, 2e6], [1.0, 30.0, 4e5, 1e6])
    omega = np.logspace(0, math.log10(math.pi / ts), 25)
    z = np.exp(1j * omega * ts)
    zoh = control.sample_system(plant, ts, method="zoh")
    for samples in (0, 1, 3):
        expected = zoh(z) * z ** (-samples)
        np.testing.assert_allclose(sampled_plant_response(plant, ts, omega, samples * ts), expected, rtol=1e-9)
        np.testing.assert_allclose(sampled_plant(plant, ts, samples * ts)(z), expected, rtol=1e-9)


def test_delta_form_response_is_accurate_for_fast_sampling():
    # double integrator: ZOH equivalent Ts^2 (z + 1) / (2 (z - 1)^2) exactly
    ts = 1e-6
    omega = np.array([1e-2, 1.0, 1e3, 1e5])
    z = np.exp(1j * omega * ts)
    # (z - 1) = Ts delta without cancellation: exact = (z + 1) / (2 delta^2)
    exact = (z + 1) / (2 * delta_variable(omega, ts) ** 2)
    got = sampled_plant_response(control.tf([1.0], [1.0, 0.0, 0.0]), ts, omega)
    np.testing.assert_allclose(got, exact, rtol=1e-9)
    # the same computed naively in z loses digits at low frequency
    naive = ts**2 * (z + 1) / (2 * (z - 1) ** 2)
    assert abs(naive[0] / exact[0] - 1) > 1e-9


def test_split_delay():
    assert split_delay(0.0, 1e-3).samples == 0
    split = split_delay(1e-5, HDD_TS)
    assert split.samples == 0 and split.fraction == pytest.approx(1e-5)
    assert split_delay(3 * HDD_TS, HDD_TS) == split_delay(3 * HDD_TS, HDD_TS)
    assert split_delay(3 * HDD_TS, HDD_TS).fraction == 0.0
    split = split_delay(2.5e-3, 1e-3)
    assert split.samples == 2 and split.fraction == pytest.approx(5e-4)
    with pytest.raises(ValueError, match="delay must be finite and >= 0"):
        split_delay(-1e-3, 1e-3)
    with pytest.raises(ValueError, match="sampling_time"):
        split_delay(1e-3, 0.0)


def test_plant_family_check_against_a_direct_computation():
    ts, delay = 1e-3, 3.5e-4
    nominal = control.tf([1.0], [1.0, 0.0, 0.0])
    plants = [nominal * k for k in (0.8, 1.2)] + [nominal * control.tf([1.0], [1 / 3000.0**2, 0.1 / 3000, 1.0])]
    q = make_delta_filter([1.0, 3e-3, 3e-6, 1e-9], [], Structure(3, 3, 0), ts)
    omega = np.logspace(0, math.log10(math.pi / ts), 300)
    check = check_plant_family(q, plants, nominal, ts, omega, delay=delay)
    errors = sampled_multiplicative_errors(plants, nominal, ts, omega, delay=delay)
    direct = np.abs(errors * q.response(omega)).max(axis=1)
    np.testing.assert_allclose(check.peaks, direct, rtol=1e-12)
    assert check.peak == direct.max() and check.worst_plant == int(np.argmax(direct))
    assert check.holds == (direct.max() < 1.0)
    # a discrete nominal model gives the same errors as the continuous one discretised here
    discrete_nominal = sampled_plant(nominal, ts)
    np.testing.assert_allclose(
        sampled_multiplicative_errors(plants, discrete_nominal, ts, omega, delay=delay), errors, rtol=1e-9)


def test_plant_errors():
    with pytest.raises(TypeError, match="python-control"):
        sampled_plant("P", 1e-3)
    with pytest.raises(ValueError, match="continuous time"):
        sampled_plant(control.tf([1.0], [1.0, -0.5], 1e-3), 1e-3)
    with pytest.raises(InvalidGridError, match="above the Nyquist"):
        sampled_plant_response(control.tf([1.0], [1.0, 1.0]), 1e-3, [1e4])
    with pytest.raises(ValueError, match="not Ts"):
        sampled_multiplicative_errors([control.tf([1.0], [1.0, 1.0])], control.tf([1.0], [1.0, -0.5], 2e-3),
                                      1e-3, [1.0])

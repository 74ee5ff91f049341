"""Deployment export: discretised second-order sections of Q and Pn^-1 Q."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal

from qconvex import InvalidStructureError, Structure, classical_filter
from qconvex.export import discretize, plant_inverse_filter

Q = classical_filter("butterworth", Structure(3, 2, 1), 40.0).to_transfer_function()


@pytest.mark.parametrize("sampling_time", [1e-3, 1e-4])
def test_tustin_matches_the_continuous_response_below_nyquist(sampling_time):
    exported = discretize(Q, sampling_time)
    omega = np.logspace(0, np.log10(0.5 * math.pi / sampling_time), 500)
    _, values = scipy.signal.sosfreqz(exported.sos, worN=omega * sampling_time)
    error = np.max(np.abs(values - Q(1j * omega)))
    assert error <= exported.max_error * (1 + 1e-9) + 1e-15
    # Tustin's error is the frequency warping w -> (2/T) tan(wT/2): second order in wT
    assert exported.max_error < 0.05 * (40.0 * sampling_time) ** 2 * 1e3
    assert exported.dc_gain == pytest.approx(1.0, abs=1e-9)


def test_prewarping_makes_the_response_exact_at_the_prewarp_frequency():
    sampling_time, warp = 1e-3, 300.0
    exported = discretize(Q, sampling_time, prewarp_frequency=warp)
    _, value = scipy.signal.sosfreqz(exported.sos, worN=[warp * sampling_time])
    assert abs(value[0] - Q(1j * warp)) < 1e-10
    unwarped = discretize(Q, sampling_time)
    _, plain = scipy.signal.sosfreqz(unwarped.sos, worN=[warp * sampling_time])
    assert abs(plain[0] - Q(1j * warp)) > 1e-4


def test_zoh_step_response_equals_the_continuous_one_at_the_samples():
    """ZOH is exact for piecewise-constant inputs: the step response matches at t = iT."""
    sampling_time = 2e-3
    exported = discretize(Q, sampling_time, method="zoh")
    steps = 200
    discrete = scipy.signal.sosfilt(exported.sos, np.ones(steps))
    times = sampling_time * np.arange(steps)
    continuous = control.step_response(Q, T=times).outputs
    np.testing.assert_allclose(discrete, continuous, atol=1e-9)


def test_export_is_stable_and_has_second_order_sections():
    exported = discretize(Q, 1e-3)
    assert exported.sos.shape == (2, 6)
    poles = np.concatenate([np.roots(row[3:]) for row in exported.sos])
    assert np.all(np.abs(poles) < 1)
    assert "static const double q_filter_sos[2][6]" in exported.to_c_array()
    tf = exported.transfer_function
    assert tf.dt == 1e-3


def test_plant_inverse_filter_is_pn_inverse_times_q():
    plant = control.tf([0.372], [3.27e-4, 9.3e-3, 0.0])
    inverse = plant_inverse_filter(plant, Q)
    omega = np.logspace(-1, 3, 50)
    np.testing.assert_allclose(inverse(1j * omega), Q(1j * omega) / plant(1j * omega), rtol=1e-10)
    exported = discretize(inverse, 1e-4)
    assert exported.max_relative_error < 1e-3


def test_plant_inverse_filter_rejects_an_improper_product():
    plant = control.tf([1.0], [1.0, 0.0, 0.0, 0.0])  # relative degree 3 > k = 2
    with pytest.raises(InvalidStructureError, match="Pn has relative degree 3 but Q only 2"):
        plant_inverse_filter(plant, Q)


def test_plant_inverse_filter_rejects_a_non_minimum_phase_plant():
    plant = control.tf([-1.0, 1.0], [1.0, 2.0, 1.0, 0.0])
    with pytest.raises(InvalidStructureError, match="minimum-phase"):
        plant_inverse_filter(plant, Q)


@pytest.mark.parametrize("kwargs, message", [
    ({"sampling_time": 0.0}, "sampling_time must be a positive number"),
    ({"sampling_time": 1e-3, "method": "euler"}, "method must be 'tustin' or 'zoh'"),
    ({"sampling_time": 1e-3, "prewarp_frequency": 5000.0}, r"prewarp_frequency must lie in \(0, pi/T\)"),
    ({"sampling_time": 1e-3, "method": "zoh", "prewarp_frequency": 10.0}, "applies to method='tustin' only"),
])
def test_bad_export_arguments_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        discretize(Q, **kwargs)


def test_unstable_or_improper_filters_are_rejected():
    with pytest.raises(ValueError, match="unstable"):
        discretize(control.tf([1.0], [1.0, -1.0]), 1e-3)
    with pytest.raises(ValueError, match="improper"):
        discretize(control.tf([1.0, 0.0, 1.0], [1.0, 1.0]), 1e-3)

"""Time-domain simulation of the DOB loop against closed-form inverse Laplace transforms.

Reference case: Pn = P = 1/(J s), C = Kp, Q = 1/(tau s + 1), a = 1/tau, b = Kp/J.

* step disturbance d = 1 with DOB: Y = Pn S / s = tau / ((tau s + 1)(J s + Kp)), so
  y(t) = (e^{-b t} - e^{-a t}) / (J (a - b)); y(0) = 0, peak at t* = ln(a/b)/(a - b),
  y -> 0.  From the loop equations, u = J y' - d and d_hat = d - Kp y - J y'.
* without DOB: Y = 1 / (s (J s + Kp)), y(t) = (1 - e^{-b t}) / Kp -> 1/Kp.
* constant sensor noise n = c: y = -T c, T / s has the inverse transform
  1 - (b e^{-b t} - a e^{-a t}) / (b - a).
* reference step: y = T0 r, y(t) = 1 - e^{-b t}.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from qconvex import (
    DobLoop,
    Structure,
    UnstableLoopError,
    band_limited_noise,
    classical_filter,
    simulate,
    simulate_sensor_noise,
    simulate_step_disturbance,
)

s = control.tf("s")
J, KP, TAU = 0.5, 2.0, 0.05
A_POLE, B_POLE = 1.0 / TAU, KP / J


def hand_loop(**changes):
    parts = dict(nominal_plant=1 / (J * s), controller=control.tf(KP, 1), q_filter=1 / (TAU * s + 1))
    parts.update(changes)
    return DobLoop(**parts)


def y_dob(t):
    return (np.exp(-B_POLE * t) - np.exp(-A_POLE * t)) / (J * (A_POLE - B_POLE))


def dy_dob(t):
    return (-B_POLE * np.exp(-B_POLE * t) + A_POLE * np.exp(-A_POLE * t)) / (J * (A_POLE - B_POLE))


def test_step_disturbance_matches_inverse_laplace_transform():
    result = simulate_step_disturbance(hand_loop(), 2.0, points=20001)
    np.testing.assert_allclose(result.y, y_dob(result.t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.u, J * dy_dob(result.t) - 1.0, rtol=0, atol=1e-10)
    np.testing.assert_allclose(result.d_hat, 1.0 - KP * y_dob(result.t) - J * dy_dob(result.t),
                               rtol=0, atol=1e-10)
    assert result.y[0] == 0.0
    peak_time = math.log(A_POLE / B_POLE) / (A_POLE - B_POLE)
    assert result.peak_error == pytest.approx(float(y_dob(peak_time)), rel=1e-7)
    assert result.peak_time == pytest.approx(peak_time, abs=1e-4)
    assert result.rms_error == pytest.approx(float(np.sqrt(np.mean(y_dob(result.t) ** 2))), rel=1e-10)
    np.testing.assert_array_equal(result.error, -result.y)


def test_step_disturbance_final_value_with_and_without_dob():
    with_dob = simulate_step_disturbance(hand_loop(), 8.0, amplitude=0.3)
    without = simulate_step_disturbance(hand_loop().without_observer(), 8.0, amplitude=0.3)
    assert abs(with_dob.final_error) < 1e-12
    assert with_dob.d_hat[-1] == pytest.approx(0.3, rel=1e-12)
    assert without.final_error == pytest.approx(-0.3 / KP, rel=1e-12)
    np.testing.assert_allclose(without.y, 0.3 * (1 - np.exp(-B_POLE * without.t)) / KP, atol=1e-13)
    np.testing.assert_array_equal(without.d_hat, 0.0)


@pytest.mark.parametrize("order, q", [(1, 0), (3, 1), (4, 2)])
def test_zero_steady_state_error_for_a_type_zero_plant(order, q):
    damping = 0.7
    plant = 1 / (J * s + damping)
    q_filter = classical_filter("binomial", Structure(order, order - q, q), 40.0)
    loop = DobLoop(plant, control.tf(KP, 1), q_filter)
    with_dob = simulate_step_disturbance(loop, 10.0)
    without = simulate_step_disturbance(loop.without_observer(), 10.0)
    assert abs(with_dob.final_error) < 1e-10
    assert without.final_error == pytest.approx(-1 / (damping + KP), rel=1e-10)


def test_constant_sensor_noise_gives_minus_t_step_response():
    t = np.linspace(0.0, 2.0, 4001)
    result = simulate(hand_loop(), t, noise=np.full(t.size, 0.01))
    t_step = 1 - (B_POLE * np.exp(-B_POLE * t) - A_POLE * np.exp(-A_POLE * t)) / (B_POLE - A_POLE)
    np.testing.assert_allclose(result.y, -0.01 * t_step, rtol=0, atol=1e-14)
    np.testing.assert_allclose(result.measured_output, result.y + 0.01, rtol=0, atol=0)


def test_reference_step_follows_t0():
    t = np.linspace(0.0, 3.0, 3001)
    result = simulate(hand_loop(), t, reference=np.ones(t.size))
    np.testing.assert_allclose(result.y, 1 - np.exp(-B_POLE * t), rtol=0, atol=1e-12)
    assert result.final_error == pytest.approx(0.0, abs=1e-5)


def test_sensor_noise_is_reproducible_for_a_seed():
    loop = hand_loop()
    a = simulate_sensor_noise(loop, 2.0, rms=0.01, sample_time=1e-3, seed=11)
    b = simulate_sensor_noise(loop, 2.0, rms=0.01, sample_time=1e-3, seed=11)
    c = simulate_sensor_noise(loop, 2.0, rms=0.01, sample_time=1e-3, seed=12)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.noise, b.noise)
    assert a.rms_error == b.rms_error and a.peak_error == b.peak_error
    assert not np.array_equal(a.noise, c.noise)
    generator = np.random.default_rng(11)
    d = simulate_sensor_noise(loop, 2.0, rms=0.01, sample_time=1e-3, seed=generator)
    np.testing.assert_array_equal(a.y, d.y)


def test_sensor_noise_is_held_band_limited_white_noise():
    result = simulate_sensor_noise(hand_loop(), 10.0, rms=0.02, sample_time=1e-3, seed=3,
                                   steps_per_sample=4)
    assert result.t.size == 40000
    assert result.t[1] == pytest.approx(2.5e-4, rel=1e-12)
    held = result.noise.reshape(-1, 4)
    np.testing.assert_array_equal(held, held[:, :1].repeat(4, axis=1))
    assert np.std(held[:, 0]) == pytest.approx(0.02, rel=0.03)
    np.testing.assert_array_equal(held[:, 0], band_limited_noise(0.02, 10000, seed=3))


def test_sensor_noise_output_variance_against_the_h2_norm():
    # White noise of two-sided PSD rms^2 Ts through -T: var(y) = rms^2 Ts ||T||_2^2.
    j, kp, tau = 0.5, 20.0, 0.005
    loop = DobLoop(1 / (j * s), control.tf(kp, 1), 1 / (tau * s + 1))
    rms, ts = 0.1, 1e-4
    result = simulate_sensor_noise(loop, 20.0, rms=rms, sample_time=ts, seed=5, steps_per_sample=1)
    w = np.logspace(-4, 7, 200001)
    x = 1j * w
    t_values = (kp * (tau * x + 1) + j * x) / ((tau * x + 1) * (j * x + kp))
    h2_squared = np.trapezoid(np.abs(t_values) ** 2, w) / np.pi
    settled = result.y[result.t > 0.5]
    assert np.mean(settled**2) == pytest.approx(rms**2 * ts * h2_squared, rel=0.1)


def test_robot_joint_step_disturbance_final_values():
    # DESIGN.md section 4 flexible joint, motor side; rigid nominal model.
    jm, dm, gear, jl, dl, ks, ds, kt = 2.07e-4, 8.1e-3, 100, 1.20, 12.0, 1.12e4, 18.5, 0.372
    jl, dl, ks, ds = jl / gear**2, dl / gear**2, ks / gear**2, ds / gear**2
    zm = jm * s**2 + (dm + ds) * s + ks
    zl = jl * s**2 + (dl + ds) * s + ks
    plant = kt * zl / (zm * zl - (ds * s + ks) ** 2)
    nominal = kt / ((jm + jl) * s**2 + (dm + dl) * s)
    wc = 20.0
    kp, kd = (jm + jl) * wc**2 / kt, 2 * 0.7 * wc * (jm + jl) / kt
    controller = kp + kd * s / (s / (10 * wc) + 1)
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 1000.0)
    loop = DobLoop(nominal, controller, q_filter, plant=plant)
    with_dob = simulate_step_disturbance(loop, 4.0, amplitude=0.1)
    without = simulate_step_disturbance(loop.without_observer(), 4.0, amplitude=0.1)
    # Without DOB the integrating plant needs u = -d, so y = d / Kp; with it, y -> 0.
    assert without.final_error == pytest.approx(-0.1 / kp, rel=1e-6)
    assert abs(with_dob.final_error) < 1e-6 * 0.1 / kp
    assert with_dob.peak_error < 0.05 * without.peak_error
    assert "step disturbance" in str(with_dob)


def test_stiff_loop_is_simulated_exactly_at_the_samples():
    # Modes up to 1e5 rad/s with 1 ms samples: the exact discretisation is stable and
    # the final value is the DC value of Pn S (zero with q = 1).
    plant = 1 / (s * (s + 1))
    for p in (1e2, 1e3, 1e4, 1e5):
        z = 0.7 * p
        plant = plant * (s**2 + 0.02 * z * s + z**2) / (s**2 + 0.04 * p * s + p**2) * (p**2 / z**2)
    controller = 9 * (1 + 1.4 * s / 3) / (s / 90 + 1)
    loop = DobLoop(plant, controller, classical_filter("binomial", Structure(3, 2, 1), 300.0))
    result = simulate_step_disturbance(loop, 20.0, points=20001)
    assert np.all(np.isfinite(result.y))
    assert abs(result.final_error) < 1e-9


def test_unstable_loop_raises_unless_allowed():
    theta = 0.5
    loop = hand_loop(plant=(1 - theta * s / 2) / (J * s * (1 + theta * s / 2)))
    with pytest.raises(UnstableLoopError, match=r"not internally stable"):
        simulate_step_disturbance(loop, 1.0)
    with pytest.raises(UnstableLoopError, match=r"allow_unstable=True"):
        loop.simulate_sensor_noise(1.0, rms=0.01, sample_time=1e-2, seed=0)
    result = simulate_step_disturbance(loop, 1.0, points=101, allow_unstable=True)
    assert result.spectral_abscissa > 0 and "UNSTABLE" in str(result)


def test_methods_on_the_loop_delegate():
    loop = hand_loop()
    a = loop.simulate_step_disturbance(1.0, points=11)
    b = simulate_step_disturbance(loop, 1.0, points=11)
    np.testing.assert_array_equal(a.y, b.y)
    c = loop.simulate_sensor_noise(1.0, rms=0.01, sample_time=0.1, seed=1)
    assert c.kind == "sensor noise" and c.t.size == 40


def test_results_are_frozen():
    result = simulate_step_disturbance(hand_loop(), 1.0, points=11)
    with pytest.raises(ValueError, match=r"read-only"):
        result.y[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.peak_error = 0.0
    assert "peak |e|" in str(result) and "SimulationResult" in repr(result)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda loop: simulate_step_disturbance(loop, 0.0), r"duration must be a finite number > 0"),
        (lambda loop: simulate_step_disturbance(loop, math.inf), r"duration must be a finite number > 0"),
        (lambda loop: simulate_step_disturbance(loop, 1.0, amplitude=0.0), r"amplitude must be a finite nonzero"),
        (lambda loop: simulate_step_disturbance(loop, 1.0, points=1), r"points must be an integer >= 2"),
        (lambda loop: simulate_step_disturbance(loop, 1.0, points=2.5), r"points must be an integer"),
        (lambda loop: simulate_sensor_noise(loop, 1.0, rms=0.0, sample_time=0.1, seed=0), r"rms must be"),
        (lambda loop: simulate_sensor_noise(loop, 1.0, rms=0.1, sample_time=-1.0, seed=0), r"sample_time must be"),
        (lambda loop: simulate_sensor_noise(loop, 0.1, rms=0.1, sample_time=1.0, seed=0), r"shorter than one sample_time"),
        (lambda loop: simulate_sensor_noise(loop, 1.0, rms=0.1, sample_time=0.1, seed=0, steps_per_sample=0),
         r"steps_per_sample must be an integer >= 1"),
        (lambda loop: simulate_sensor_noise(loop, 1.0, rms=0.1, sample_time=0.1, seed=None), r"seed must be an int"),
        (lambda loop: simulate_sensor_noise(loop, 1.0, rms=0.1, sample_time=0.1, seed=1.5), r"unseeded noise"),
        (lambda loop: simulate(loop, [0.0, 0.1, 0.3]), r"uniformly spaced"),
        (lambda loop: simulate(loop, [0.1, 0.2]), r"starting at 0"),
        (lambda loop: simulate(loop, [0.0, 0.1], disturbance=[1.0]), r"disturbance must have one finite value per sample"),
        (lambda loop: simulate(loop, [0.0, 0.1], noise=[1.0, math.nan]), r"noise must have one finite value"),
    ],
)
def test_invalid_simulation_arguments_raise(call, match):
    with pytest.raises(ValueError, match=match):
        call(hand_loop())


def test_invalid_noise_arguments_raise():
    with pytest.raises(ValueError, match=r"samples must be an integer >= 1"):
        band_limited_noise(0.1, 0, seed=0)
    with pytest.raises(ValueError, match=r"rms must be a finite number > 0"):
        band_limited_noise(-0.1, 3, seed=0)

"""Checks of a Q-filter against the real plant family, against closed forms.

Reference loop (by hand): Pn = 1/(J s), C = Kp, Q = 1/(tau s + 1) with J = 0.5,
Kp = 2, tau = 0.05, so L = 4/s (crossover 4 rad/s) and for P = Pn

    y = Pn S d,   Pn S = tau s / ((tau s + 1)(J s + Kp)),

and a unit step d gives y(t) = (1/J) (e^(-4t) - e^(-20t)) / 16 = 0.125 (e^(-4t) - e^(-20t)),
with its peak 0.125 (5^(-1/4) - 5^(-5/4)) at t = ln 5 / 16.  For P = Pn / g the
multiplicative error is the constant 1/g - 1, so (14) is |1/g - 1| max |T|.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from qconvex import (
    ClosedLoopProblem,
    DobLoop,
    InvalidStructureError,
    check_plant_family,
    integral_weight,
    loop_frequency_response,
    low_frequency_attenuation,
)
from qconvex.cases import load_case
from qconvex.closed_loop import nominal_loop_poles, nyquist_unstable_poles

s = control.tf("s")
J, KP, TAU = 0.5, 2.0, 0.05
PN = 1 / (J * s)
C = control.tf(KP, 1)
Q = 1 / (TAU * s + 1)
W_T = 0.1 * (s / 5 + 1) / (s / 500 + 1)


@pytest.fixture(scope="module")
def problem():
    return ClosedLoopProblem(PN, C, W_T, integral_weight(0, 1.0))


def test_nominal_plant_step_response_matches_the_closed_form(problem):
    report = check_plant_family(problem, Q, [PN], duration=2.0, labels=["nominal"])
    check = report.checks[0]
    assert report.with_observer and report.all_stable and check.internally_stable
    assert check.small_gain_peak < 1e-12 and check.coverage < 1e-12
    peak = 0.125 * (5 ** -0.25 - 5 ** -1.25)
    assert check.disturbance_peak == pytest.approx(peak, rel=1e-5)
    t = np.linspace(0.0, 2.0, 200001)
    rms = math.sqrt(np.mean((0.125 * (np.exp(-4 * t) - np.exp(-20 * t))) ** 2))
    assert check.disturbance_rms == pytest.approx(rms, rel=1e-3)
    assert check.label == "nominal" and "nominal" in report.summary()


def test_gain_perturbation_small_gain_is_the_constant_error_times_t(problem):
    omega = np.logspace(-2, 4, 500)
    report = check_plant_family(problem, Q, [PN / 1.3, PN * 0.8], frequencies=omega, duration=2.0)
    x = 1j * omega
    t = (KP * (TAU * x + 1) + J * x) / ((TAU * x + 1) * (J * x + KP))
    for check, error in zip(report.checks, (1 / 1.3 - 1, 0.8 - 1)):
        assert check.small_gain_peak == pytest.approx(abs(error) * np.max(np.abs(t)), rel=1e-12)
        assert check.coverage == pytest.approx(np.max(abs(error) / np.abs(W_T(x))), rel=1e-12)
        assert check.internally_stable and check.small_gain_holds
    assert report.grid_size == omega.size and report.worst_small_gain == max(
        c.small_gain_peak for c in report.checks)


def test_unstable_plant_is_reported_without_time_figures(problem):
    report = check_plant_family(problem, Q, [PN, -PN], labels=["nominal", "sign flip"], duration=1.0)
    bad = report.checks[1]
    assert not bad.internally_stable and bad.spectral_abscissa > 0
    assert bad.disturbance_peak is None and bad.noise_rms is None
    assert not report.all_stable and report.stable_count == 1
    assert report.worst_disturbance_peak is None
    assert "NO" in report.summary()


def test_baseline_without_observer_uses_t0(problem):
    omega = np.logspace(-2, 4, 300)
    report = check_plant_family(problem, None, [PN / 1.3], frequencies=omega, duration=5.0)
    t0 = KP / (J * 1j * omega + KP)
    assert not report.with_observer
    assert report.checks[0].small_gain_peak == pytest.approx((1 - 1 / 1.3) * np.max(np.abs(t0)), rel=1e-12)
    # without DOB a step disturbance leaves the error 1/Kp (type-1 plant, P controller;
    # time constant 1.3 J / Kp = 0.325 s, so 5 s settle it to 2e-7)
    assert report.checks[0].disturbance_peak == pytest.approx(1 / KP, rel=1e-6)


def test_noise_is_reproducible_with_the_seed(problem):
    a = check_plant_family(problem, Q, [PN], duration=1.0, seed=3)
    b = check_plant_family(problem, Q, [PN], duration=1.0, seed=3)
    c = check_plant_family(problem, Q, [PN], duration=1.0, seed=4)
    assert a.checks[0].noise_rms == b.checks[0].noise_rms
    assert a.checks[0].noise_rms != c.checks[0].noise_rms
    assert a.noise_sample_time == pytest.approx(math.pi / (100 * 4.0), rel=1e-3)


def test_joint_family_with_delay_against_the_case_module():
    joint = load_case("two_inertia_joint")
    problem = ClosedLoopProblem(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                joint.sensitivity_weight(1))
    tau = 0.05  # binomial, n = 3, q = 1, bandwidth about 1 / tau
    q_filter = control.tf([3 * tau, 1.0], [tau**3, 3 * tau**2, 3 * tau, 1.0])
    omega = np.logspace(-2, 5, 3000)
    report = check_plant_family(problem, q_filter, joint.perturbed_plants,
                                labels=joint.perturbation_labels, delay=joint.delay,
                                frequencies=omega, duration=2.0)
    errors = joint.multiplicative_errors(omega)          # exact delay, the case's own code
    t = loop_frequency_response(joint.nominal_plant, joint.controller, q_filter,
                                omega).complementary_sensitivity
    for check, error in zip(report.checks, errors):
        assert check.small_gain_peak == pytest.approx(np.max(np.abs(error * t)), rel=1e-9)
        assert check.coverage <= 1.0           # W_T covers the family (15)
        # small gain (14) holds, so the loop must be stable for this perturbation
        assert check.small_gain_holds and check.internally_stable
    assert report.pade_order == 6 and report.delay == joint.delay
    # the same verdicts with another Pade order
    other = check_plant_family(problem, q_filter, joint.perturbed_plants, delay=joint.delay,
                               pade_order=3, frequencies=omega, duration=2.0)
    assert [c.internally_stable for c in other.checks] == [c.internally_stable for c in report.checks]


def test_low_frequency_attenuation_matches_the_closed_form(problem):
    result = low_frequency_attenuation(problem, Q)
    assert result.crossover_frequency == pytest.approx(KP / J, rel=1e-9)
    w = 0.1 * KP / J
    assert result.frequency == pytest.approx(w, rel=1e-9)
    x = 1j * w
    observer = abs(TAU * x / (TAU * x + 1))
    assert result.observer_db == pytest.approx(20 * math.log10(observer), abs=1e-6)
    assert result.sensitivity_db == pytest.approx(20 * math.log10(observer / abs(1 + KP / (J * x))), abs=1e-6)


def test_low_frequency_attenuation_keeps_its_accuracy_for_q_1(problem):
    """q = 1: |1 - Q| ~ w^2 is tiny at low frequency; computed from N - M exactly."""
    q_filter = control.tf([3 * TAU, 1.0], [TAU**3, 3 * TAU**2, 3 * TAU, 1.0])
    result = low_frequency_attenuation(problem, q_filter, 1e-4)
    x = 1j * 1e-4
    exact = abs((TAU**3 * x**3 + 3 * TAU**2 * x**2) / (TAU**3 * x**3 + 3 * TAU**2 * x**2 + 3 * TAU * x + 1))
    assert result.observer_db == pytest.approx(20 * math.log10(exact), abs=1e-9)


def test_errors(problem):
    with pytest.raises(ValueError, match=r"2 plants but 1 labels; give one label per plant"):
        check_plant_family(problem, Q, [PN, PN], labels=["a"])
    with pytest.raises(ValueError, match=r"delay must be finite and >= 0 s, got -0\.1"):
        check_plant_family(problem, Q, [PN], delay=-0.1)
    with pytest.raises(ValueError, match=r"pade_order must be an integer >= 1, got 0"):
        check_plant_family(problem, Q, [PN], delay=0.01, pade_order=0)
    with pytest.raises(ValueError, match=r"plants must contain at least one plant"):
        check_plant_family(problem, Q, [])
    with pytest.raises(ValueError, match=r"frequency must be finite and > 0 rad/s, got -1"):
        low_frequency_attenuation(problem, Q, -1.0)
    omega = np.logspace(-2, 3, 50)
    data = ClosedLoopProblem(control.frd(PN(1j * omega), omega), C, W_T, integral_weight(0, 1.0))
    with pytest.raises(InvalidStructureError, match=r"check_plant_family needs a rational Pn and C"):
        check_plant_family(data, Q, [PN])
    double = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
                               0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    with pytest.raises(InvalidStructureError, match=r"Pn\^-1 Q is improper"):
        check_plant_family(double, Q, [1 / s**2], duration=1.0)


def test_stiff_loop_simulation_does_not_depend_on_the_step():
    """An H-infinity Q of the HDD case (poles up to 3.6e7 rad/s) around a perturbed plant
    with a Pade delay: the interconnection's A has ||A h|| ~ 1e16 unbalanced.  Without
    balancing, expm returned a Phi with spectral radius > 1 and the 20001-point run
    reported a peak of 6.6e7 instead of 518."""
    case = load_case("hdd_nss_v1")
    q_filter = control.tf(
        [5.802970975507862e-20, 3.0994023666935232e-15, 6.943252191635136e-11,
         6.763578799085141e-07, 0.0015735144667435419, 1.0],
        [8.216615877800191e-33, 4.689187934750133e-25, 6.253610711932229e-18,
         6.147038786310052e-14, 3.7838516038122285e-10, 1.0547604570291787e-06,
         0.0015735144667435419, 1.0])
    plant = case.perturbed_plants[28] * control.tf(*control.pade(case.delay, 6))
    loop = DobLoop(case.nominal_plant, case.controller, q_filter, plant)
    assert loop.is_stable()
    peaks = [loop.simulate_step_disturbance(0.0196, points=points).peak_error
             for points in (2001, 20001)]
    assert peaks[0] == pytest.approx(peaks[1], rel=1e-3)
    assert peaks[1] < 1e3


def test_report_warns_when_the_state_space_loop_is_unreliable(problem):
    """The direct SOCP's Q on the rotary flexible link (pole updates pushed poles to
    1.2e7 and 1.9e8 rad/s; the slowest is 0.055 rad/s): the interconnection's
    eigenvalues put a pole at +35.6 rad/s although the nominal loop's exact
    factorisation N^2 Nn (Dn Dc + Nn Nc) is stable, and the report says so."""
    case = load_case("rotary_flexible_link")
    rotary = ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                               case.sensitivity_weight(1))
    q_filter = control.tf(
        [0.04787544615620568, 0.5948080176169936, 18.386575292121602, 1.0],
        [4.3121330121944485e-17, 8.799220186080209e-09, 0.09769640817830261,
         1.185301175427079, 18.386575292121602, 1.0])
    exact = nominal_loop_poles(rotary, q_filter)
    assert np.all(exact.real < 0) and not rotary.loop(q_filter).is_stable()
    report = check_plant_family(rotary, q_filter, [case.nominal_plant], duration=1.0)
    assert not report.state_space_consistent and "WARNING" in report.summary()
    evaluation = rotary.evaluate(q_filter)
    assert evaluation.internally_stable and evaluation.gamma > 0
    assert "disagree with the exact factorisation" in evaluation.message
    good = check_plant_family(problem, Q, [PN], duration=1.0)
    assert good.state_space_consistent and "WARNING" not in good.summary()


def test_nyquist_count_matches_the_delay_quasi_polynomial(problem):
    """P = Pn e^(-s theta): chi(s) = tau J s^2 + e^(-s theta) ((Kp tau + J) s + Kp).  A root
    pair crosses the imaginary axis at w_c with (tau J w_c^2)^2 = Kp^2 + ((Kp tau + J) w_c)^2,
    for theta_k = (atan2((Kp tau + J) w_c, Kp) + 2 pi k) / w_c: 0, 2 then 4 unstable poles."""
    b = KP * TAU + J
    w2 = (b**2 + math.sqrt(b**4 + 4 * (TAU * J) ** 2 * KP**2)) / (2 * (TAU * J) ** 2)
    wc = math.sqrt(w2)
    first = math.atan2(b * wc, KP) / wc
    second = first + 2 * math.pi / wc
    for theta, expected in ((0.5 * first, 0), (1.5 * first, 2), (0.5 * (first + second), 2),
                            (1.05 * second, 4)):
        assert nyquist_unstable_poles(problem, Q, PN, delay=theta) == expected
    # without a delay: the state-space verdict, and the criterion for the loop without DOB
    assert nyquist_unstable_poles(problem, Q, PN / 1.3) == 0
    assert nyquist_unstable_poles(problem, None, PN, delay=1.5 * first) == 0
    # P with an unstable pole that Pn lacks: Delta is unstable, the criterion does not apply
    assert nyquist_unstable_poles(problem, Q, PN * 2 / (s - 1)) is None


def test_family_verdicts_agree_where_the_state_space_is_reliable(problem):
    report = check_plant_family(problem, Q, [PN, -PN, PN * control.tf(*control.pade(0.1, 8))],
                                labels=["nominal", "flip", "delay"], duration=1.0)
    assert report.disagreements == 0
    assert [c.internally_stable for c in report.checks] == [True, False, False]
    assert report.checks[1].unstable_poles >= 1

"""Closed-loop analysis (paper Section 2) against closed forms and dense grids.

Reference case (worked by hand): Pn = 1/(J s), C = Kp, Q = 1/(tau s + 1):

    L  = Kp / (J s)
    S  = tau J s^2 / ((tau s + 1)(J s + Kp))                      (18)
    T  = (Kp (tau s + 1) + J s) / ((tau s + 1)(J s + Kp))          (13)
    T0 = Kp / (J s + Kp)

and for a true plant P = Np / Dp the characteristic polynomial of the loop is
chi = (N - M) Dp Dc Nn + Np Nc N Nn + Np Dc M Dn = tau s Dp + Np (Kp (tau s + 1) + J s);
the realised interconnection has the roots of chi and, once more, the root of N.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from qconvex import (
    BoundCheck,
    DobLoop,
    InvalidGridError,
    InvalidStructureError,
    InvalidWeightError,
    Structure,
    check_performance_weight,
    check_robustness_weight,
    classical_filter,
    frequency_data_weight,
    inner_loop_bound,
    loop_complementary_sensitivity,
    loop_frequency_response,
    loop_peaks,
    loop_sensitivity,
    loop_stability,
    robust_stability_norm,
)
from qconvex.qfilter import FilterCoefficients

s = control.tf("s")

J, KP, TAU = 0.5, 2.0, 0.05
A_POLE, B_POLE = 1.0 / TAU, KP / J  # roots -20 (Q) and -4 (outer loop)


def hand_pn():
    return 1 / (J * s)


def hand_c():
    return control.tf(KP, 1)


def hand_q():
    return 1 / (TAU * s + 1)


def s_closed(w):
    x = 1j * np.asarray(w)
    return TAU * J * x**2 / ((TAU * x + 1) * (J * x + KP))


def t_closed(w):
    x = 1j * np.asarray(w)
    return (KP * (TAU * x + 1) + J * x) / ((TAU * x + 1) * (J * x + KP))


def evaluate_ss(system, w):
    return np.array([complex(system(1j * x)) for x in np.atleast_1d(w)])


def match_roots(expected, actual, rtol):
    """Greedy nearest-neighbour matching; returns the largest relative distance."""
    remaining = list(np.asarray(actual, dtype=complex))
    worst = 0.0
    assert len(remaining) == len(expected)
    for root in expected:
        distances = [abs(root - value) for value in remaining]
        index = int(np.argmin(distances))
        worst = max(worst, distances[index] / max(abs(root), 1.0))
        remaining.pop(index)
    assert worst < rtol, worst
    return worst


# ---------------------------------------------------------------------------
# S and T in closed form
# ---------------------------------------------------------------------------

OMEGA = np.logspace(-3, 4, 57)


def test_sensitivity_matches_closed_form():
    S = loop_sensitivity(hand_pn(), hand_c(), hand_q())
    # The realisation is accurate relative to the loop's O(1) values: where |S| is
    # tiny (the zeros at s = 0) the error is ~1e-16 absolute, not relative.
    np.testing.assert_allclose(evaluate_ss(S, OMEGA), s_closed(OMEGA), rtol=1e-10, atol=1e-15)


def test_complementary_sensitivity_matches_closed_form():
    T = loop_complementary_sensitivity(hand_pn(), hand_c(), hand_q())
    np.testing.assert_allclose(evaluate_ss(T, OMEGA), t_closed(OMEGA), rtol=1e-10)


def test_s_plus_t_is_one_for_the_nominal_loop():
    S = loop_sensitivity(hand_pn(), hand_c(), hand_q())
    T = loop_complementary_sensitivity(hand_pn(), hand_c(), hand_q())
    total = evaluate_ss(S, OMEGA) + evaluate_ss(T, OMEGA)
    np.testing.assert_allclose(total, 1.0, rtol=0, atol=1e-12)
    response = loop_frequency_response(hand_pn(), hand_c(), hand_q(), OMEGA)
    np.testing.assert_allclose(response.sensitivity + response.complementary_sensitivity,
                               1.0, rtol=0, atol=1e-14)


def test_frequency_response_matches_closed_form():
    response = loop_frequency_response(hand_pn(), hand_c(), hand_q(), OMEGA)
    np.testing.assert_allclose(response.loop_gain, KP / (J * 1j * OMEGA), rtol=1e-14)
    np.testing.assert_allclose(response.sensitivity, s_closed(OMEGA), rtol=1e-12)
    np.testing.assert_allclose(response.complementary_sensitivity, t_closed(OMEGA), rtol=1e-12)
    np.testing.assert_allclose(response.outer_complementary_sensitivity,
                               KP / (J * 1j * OMEGA + KP), rtol=1e-14)
    assert "max |T|" in str(response)


def test_sensitivity_keeps_the_low_frequency_zeros():
    # q = 1: 1 - Q ~ s^2, and L has one integrator, so S ~ s^3 near s = 0.
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 20.0)
    w = np.array([1e-4, 1e-3])
    response = loop_frequency_response(hand_pn(), hand_c(), q_filter, w)
    x = 1j * w
    tau = 1 / 20.0
    # (tau s + 1)^3 - (3 tau s + 1) = 3 tau^2 s^2 + tau^3 s^3, expanded by hand.
    expected = (3 * tau**2 * x**2 + tau**3 * x**3) / (tau * x + 1) ** 3 * J * x / (J * x + KP)
    np.testing.assert_allclose(response.sensitivity, expected, rtol=1e-12)


def test_without_observer_gives_s0_and_t0():
    S0 = loop_sensitivity(hand_pn(), hand_c(), None)
    T0 = loop_complementary_sensitivity(hand_pn(), hand_c(), None)
    x = 1j * OMEGA
    np.testing.assert_allclose(evaluate_ss(S0, OMEGA), J * x / (J * x + KP), rtol=1e-12)
    np.testing.assert_allclose(evaluate_ss(T0, OMEGA), KP / (J * x + KP), rtol=1e-12)


def test_filter_coefficients_and_transfer_function_agree():
    coefficients = FilterCoefficients(np.array([1.0]), np.array([1.0, TAU]))
    a = evaluate_ss(loop_complementary_sensitivity(hand_pn(), hand_c(), coefficients), OMEGA)
    b = evaluate_ss(loop_complementary_sensitivity(hand_pn(), hand_c(), hand_q()), OMEGA)
    np.testing.assert_allclose(a, b, rtol=1e-13)


def test_loop_peaks_against_dense_grid():
    peaks = loop_peaks(hand_pn(), hand_c(), hand_q())
    grid = np.logspace(-3, 5, 200001)
    t_grid = np.abs(t_closed(grid))
    assert peaks.complementary_peak >= t_grid.max() * (1 - 1e-12)
    assert abs(t_closed(peaks.complementary_peak_frequency)) == pytest.approx(
        peaks.complementary_peak, rel=1e-9)
    # |S| increases monotonically to its limit 1 at infinite frequency.
    assert peaks.sensitivity_peak == pytest.approx(1.0, rel=1e-9)
    assert "||T||_inf" in str(peaks)


# ---------------------------------------------------------------------------
# Robust stability (14)/(16) and the precondition of section 2.3
# ---------------------------------------------------------------------------


def uncertainty_weight():
    return 0.2 * (s / 5 + 1) / (s / 500 + 1)


def w_t_closed(w):
    x = 1j * np.asarray(w)
    return 0.2 * (x / 5 + 1) / (x / 500 + 1)


def test_robust_stability_norm_against_dense_grid():
    result = robust_stability_norm(hand_pn(), hand_c(), hand_q(), uncertainty_weight())
    grid = np.logspace(-3, 6, 200001)
    values = np.abs(w_t_closed(grid) * t_closed(grid))
    assert result.norm >= values.max() * (1 - 1e-12)
    assert result.norm == pytest.approx(values.max(), rel=1e-6)
    at_peak = abs(w_t_closed(result.peak_frequency) * t_closed(result.peak_frequency))
    assert at_peak == pytest.approx(result.norm, rel=1e-9)
    t0 = np.abs(w_t_closed(grid) * KP / (J * 1j * grid + KP))
    assert result.nominal_norm == pytest.approx(t0.max(), rel=1e-6)
    assert result.nominal_norm >= t0.max() * (1 - 1e-12)
    assert result.robustly_stable and result.internally_stable and result.precondition_holds
    assert result.norm < 1 and result.message == ""
    assert "(16)" in str(result)


def test_robust_stability_fails_for_a_large_weight():
    result = robust_stability_norm(hand_pn(), hand_c(), hand_q(), 3 * uncertainty_weight())
    assert result.internally_stable
    assert not result.robustly_stable
    assert result.norm > 1
    assert "(16) fails" in result.message


def test_improper_uncertainty_weight_uses_the_limit_at_infinity():
    # W_T = 0.01 s + 0.1 grows like s; T decays like (Kp tau + J) / (tau J s).
    weight = 0.01 * s + 0.1
    result = robust_stability_norm(hand_pn(), hand_c(), hand_q(), weight)
    grid = np.logspace(-3, 8, 200001)
    values = np.abs((0.01 * 1j * grid + 0.1) * t_closed(grid))
    limit = 0.01 * (KP * TAU + J) / (TAU * J)
    assert result.norm >= values.max() * (1 - 1e-12)
    assert result.norm == pytest.approx(max(values.max(), limit), rel=1e-6)


def test_improper_weight_with_too_much_growth_raises():
    with pytest.raises(InvalidWeightError, match=r"W_T T is improper"):
        robust_stability_norm(hand_pn(), hand_c(), hand_q(), 0.01 * (s + 1) ** 2)


def test_unstable_outer_loop_is_reported_not_normed():
    result = robust_stability_norm(hand_pn(), control.tf(-KP, 1), hand_q(), uncertainty_weight())
    assert not result.internally_stable and not result.outer_loop_stable
    assert result.norm == math.inf and result.nominal_norm == math.inf
    assert not result.robustly_stable and not result.precondition_holds
    assert "not internally stable" in result.message
    assert "loop without DOB is unstable" in result.message


def test_unstable_q_filter_makes_the_loop_internally_unstable():
    result = robust_stability_norm(hand_pn(), hand_c(), 1 / (-TAU * s + 1), uncertainty_weight())
    assert result.outer_loop_stable and result.precondition_holds
    assert not result.internally_stable and result.norm == math.inf
    # The pole at +1/tau is double (Q and Q Pn^-1): computed to ~sqrt(eps).
    assert result.spectral_abscissa == pytest.approx(1 / TAU, rel=1e-6)
    peaks = loop_peaks(hand_pn(), hand_c(), 1 / (-TAU * s + 1))
    assert peaks.sensitivity_peak == math.inf and not peaks.internally_stable
    assert "not internally stable" in peaks.message


def test_precondition_is_positivity_of_e():
    # ||W_T T0|| >= 1 <=> E(w) <= 0 somewhere (section 2.3).
    grid = np.logspace(-3, 5, 4001)
    for gain, expected in ((0.2, True), (1.5, False)):
        weight = gain * (s / 5 + 1) / (s / 500 + 1)
        result = robust_stability_norm(hand_pn(), hand_c(), hand_q(), weight)
        bound = inner_loop_bound(hand_pn(), hand_c(), weight, grid)
        assert result.precondition_holds is expected
        assert bool(np.all(bound > 0)) is expected
    assert "E(w) of (23) is not positive" in result.message


def test_frequency_data_uncertainty_weight_is_refused_for_the_norm():
    data = frequency_data_weight(np.logspace(0, 2, 10), np.full(10, 0.1))
    with pytest.raises(InvalidWeightError, match=r"frequency-response data"):
        robust_stability_norm(hand_pn(), hand_c(), hand_q(), data)


# ---------------------------------------------------------------------------
# A plant with modes from 1 to 1e5 rad/s
# ---------------------------------------------------------------------------

WIDE_POLES = np.array([1e2, 1e3, 1e4, 1e5])
WIDE_ZEROS = 0.7 * WIDE_POLES
WIDE_DAMPING_POLES, WIDE_DAMPING_ZEROS = 0.02, 0.01
WC = 3.0


def wide_plant():
    plant = 1 / (s * (s + 1))
    for p, z in zip(WIDE_POLES, WIDE_ZEROS):
        plant = plant * (s**2 + 2 * WIDE_DAMPING_ZEROS * z * s + z**2) / (
            s**2 + 2 * WIDE_DAMPING_POLES * p * s + p**2) * (p**2 / z**2)
    return plant


def wide_controller():
    return WC**2 * (1 + 1.4 * s / WC) / (s / (30 * WC) + 1)


def wide_reference(w):
    """L(jw) and Q(jw) straight from the parameters (no library code)."""
    x = 1j * np.asarray(w)
    loop = 1 / (x * (x + 1))
    for p, z in zip(WIDE_POLES, WIDE_ZEROS):
        loop = loop * (x**2 + 2 * WIDE_DAMPING_ZEROS * z * x + z**2) / (
            x**2 + 2 * WIDE_DAMPING_POLES * p * x + p**2) * (p**2 / z**2)
    loop = loop * WC**2 * (1 + 1.4 * x / WC) / (x / (30 * WC) + 1)
    tau = 1 / 300.0
    q = (1 + 3 * tau * x) / (tau * x + 1) ** 3
    return loop, q


@pytest.mark.parametrize(
    "weight, weight_values",
    [
        (0.2 * (s / 30 + 1) / (s / 3e5 + 1), lambda x: 0.2 * (x / 30 + 1) / (x / 3e5 + 1)),
        # Peaks at the 1e5 rad/s mode: W_T grows like s^2 and is improper.
        (1e-4 * (s / 10 + 1) ** 2, lambda x: 1e-4 * (x / 10 + 1) ** 2),
    ],
)
def test_wide_range_plant_norms_against_dense_grid(weight, weight_values):
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 300.0)
    result = robust_stability_norm(wide_plant(), wide_controller(), q_filter, weight)
    assert result.internally_stable
    grid = np.logspace(-3, 7, 100001)
    grid = np.sort(np.concatenate([grid, result.peak_frequency * (1 + np.linspace(-1e-3, 1e-3, 2001))]))
    loop, q = wide_reference(grid)
    values = np.abs(weight_values(1j * grid) * (loop + q) / (1 + loop))
    assert result.norm >= values.max() * (1 - 1e-10)
    assert result.norm == pytest.approx(values.max(), rel=1e-9)


def test_wide_range_plant_peaks_against_dense_grid():
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 300.0)
    peaks = loop_peaks(wide_plant(), wide_controller(), q_filter)
    grid = np.logspace(-3, 7, 100001)
    for value, frequency, which in (
        (peaks.sensitivity_peak, peaks.sensitivity_peak_frequency, "S"),
        (peaks.complementary_peak, peaks.complementary_peak_frequency, "T"),
    ):
        local = np.sort(np.concatenate([grid, frequency * (1 + np.linspace(-1e-3, 1e-3, 2001))]))
        loop, q = wide_reference(local)
        function = (1 - q) / (1 + loop) if which == "S" else (loop + q) / (1 + loop)
        assert value >= np.abs(function).max() * (1 - 1e-10), which
        assert value == pytest.approx(np.abs(function).max(), rel=1e-9), which


# ---------------------------------------------------------------------------
# E(w) of (23) and the grid checks (23), (27)
# ---------------------------------------------------------------------------


def test_inner_loop_bound_matches_its_formula():
    grid = np.logspace(-2, 4, 301)
    bound = inner_loop_bound(hand_pn(), hand_c(), uncertainty_weight(), grid)
    loop = KP / (J * 1j * grid)
    expected = np.abs((1 + loop) / w_t_closed(grid)) - np.abs(loop)
    np.testing.assert_allclose(bound, expected, rtol=1e-10)


def test_inner_loop_bound_is_accurate_where_the_loop_gain_is_huge():
    # Pn = 1/s, C = 1, W_T = 1: E = |1 + 1/(jw)| - 1/w = w / (sqrt(w^2 + 1) + 1) exactly;
    # the textbook form cancels to 0 at w = 1e-9.
    w = np.array([1e-9, 1e-6, 1.0])
    bound = inner_loop_bound(1 / s, control.tf(1.0, 1), control.tf(1.0, 1), w)
    np.testing.assert_allclose(bound, w / (np.sqrt(w**2 + 1) + 1), rtol=1e-12)
    naive = np.abs(1 + 1 / (1j * w)) - 1 / w
    assert naive[0] == 0.0  # what the cancellation would give


def test_inner_loop_bound_is_infinite_at_a_zero_of_the_weight():
    weight = (s**2 + 1) / (s + 1) ** 2
    bound = inner_loop_bound(hand_pn(), hand_c(), weight, [0.5, 1.0, 2.0])
    assert bound[1] == math.inf and np.all(np.isfinite(bound[[0, 2]]))


def test_inner_loop_bound_accepts_frequency_data():
    w = np.logspace(0, 2, 20)
    data = frequency_data_weight(w, 0.2 * (1j * w / 5 + 1))
    bound = inner_loop_bound(hand_pn(), hand_c(), data, w)
    loop = KP / (J * 1j * w)
    expected = np.abs((1 + loop) / (0.2 * (1j * w / 5 + 1))) - np.abs(loop)
    np.testing.assert_allclose(bound, expected, rtol=1e-10)
    with pytest.raises(InvalidGridError, match=r"not known at"):
        inner_loop_bound(hand_pn(), hand_c(), data, [1.5])


def test_check_robustness_weight_holds_and_fails():
    grid = np.logspace(-2, 4, 301)
    bound = inner_loop_bound(hand_pn(), hand_c(), uncertainty_weight(), grid)
    # E -> 1/|W_T| where |L| -> 0, so W_TD = 2 W_T fits and W_TD = W_T / 2 does not.
    good = check_robustness_weight(hand_pn(), hand_c(), uncertainty_weight(),
                                   2.0 * uncertainty_weight(), grid)
    np.testing.assert_allclose(good.limit, bound, rtol=0)
    np.testing.assert_allclose(good.required, 1 / np.abs(2.0 * w_t_closed(grid)), rtol=1e-12)
    assert isinstance(good, BoundCheck) and good.holds and bool(good)
    assert good.worst_ratio == pytest.approx(np.max(good.required / bound), rel=1e-14)
    assert good.equation == "(23)" and "grid check only" in str(good)
    bad = check_robustness_weight(hand_pn(), hand_c(), uncertainty_weight(),
                                  0.5 * uncertainty_weight(), grid)
    assert not bad.holds and bad.worst_ratio > 1
    assert bad.worst_frequency == grid[int(np.argmax(bad.required / bound))]
    assert "FAILS" in str(bad)


def test_check_robustness_weight_fails_where_e_is_not_positive():
    grid = np.logspace(-2, 4, 101)
    weight = 1.5 * (s / 5 + 1) / (s / 500 + 1)  # ||W_T T0|| > 1: E <= 0 somewhere
    check = check_robustness_weight(hand_pn(), hand_c(), weight, 0.01 + 0 * s, grid)
    assert check.worst_ratio == math.inf and not check.holds


def test_check_performance_weight_holds_and_fails():
    grid = np.logspace(-2, 3, 201)
    sensitivity_weight = 10 / s
    loop = KP / (J * 1j * grid)
    required = np.abs(10 / (1j * grid) / (1 + loop))
    good = check_performance_weight(hand_pn(), hand_c(), sensitivity_weight, 12 / s, grid)
    np.testing.assert_allclose(good.required, required, rtol=1e-12)
    np.testing.assert_allclose(good.limit, 12 / grid, rtol=1e-12)
    assert good.holds and good.equation == "(27)"
    # |W_SD/(1+L)| = 10 / |jw + Kp/J| crosses |W_C| = 3/w: fails at high frequency.
    bad = check_performance_weight(hand_pn(), hand_c(), sensitivity_weight, 3 / s, grid)
    assert not bad.holds
    assert bad.worst_ratio == pytest.approx(np.max(required * grid / 3), rel=1e-12)


# ---------------------------------------------------------------------------
# Internal stability against hand-computed characteristic polynomials
# ---------------------------------------------------------------------------


def test_nominal_poles_are_q_twice_and_the_outer_loop():
    loop = DobLoop(hand_pn(), hand_c(), hand_q())
    chi = np.polymul([TAU, 1], [J, KP])  # (tau s + 1)(J s + Kp)
    expected = np.concatenate([np.roots(chi), [-A_POLE]])
    match_roots(expected, loop.poles(), rtol=1e-7)
    report = loop.stability()
    assert report.stable and report.spectral_abscissa == pytest.approx(-B_POLE, rel=1e-12)
    assert "internally stable" in str(report)


def test_other_inertia_moves_the_poles_as_computed_by_hand():
    inertia = 3.0 * J
    loop = DobLoop(hand_pn(), hand_c(), hand_q(), plant=1 / (inertia * s))
    chi = [TAU * inertia, KP * TAU + J, KP]  # tau J' s^2 + (Kp tau + J) s + Kp
    match_roots(np.concatenate([np.roots(chi), [-A_POLE]]), loop.poles(), rtol=1e-7)
    assert loop.is_stable()


@pytest.mark.parametrize("delay, stable", [(0.01, True), (0.5, False)])
def test_delayed_true_plant_destabilises_as_computed_by_hand(delay, stable):
    # P = (1 - theta s/2) / (J s (1 + theta s/2)): Np = 1 - theta s/2, Dp = J s (1 + theta s/2).
    theta = delay
    plant = (1 - theta * s / 2) / (J * s * (1 + theta * s / 2))
    numerator_p = np.array([-theta / 2, 1.0])
    denominator_p = np.polymul([J, 0.0], [theta / 2, 1.0])
    chi = np.polyadd(np.polymul([TAU, 0.0], denominator_p),
                     np.polymul(numerator_p, [KP * TAU + J, KP]))
    result = loop_stability(hand_pn(), hand_c(), hand_q(), plant=plant)
    match_roots(np.concatenate([np.roots(chi), [-A_POLE]]), result.poles, rtol=1e-7)
    assert result.stable is stable
    assert result.spectral_abscissa == pytest.approx(np.roots(chi).real.max(), rel=1e-7)
    # Routh: the s^2 coefficient tau J - theta (Kp tau + J) / 2 changes sign.
    assert (TAU * J - theta * (KP * TAU + J) / 2 > 0) is stable
    if not stable:
        assert result.unstable_poles.size == 2 and "NOT internally stable" in str(result)


# ---------------------------------------------------------------------------
# The flexible robot joint of DESIGN.md section 4 (motor side)
# ---------------------------------------------------------------------------

JM, DM, GEAR, JL, DL, KS, DS, KT = 2.07e-4, 8.1e-3, 100, 1.20, 12.0, 1.12e4, 18.5, 0.372


def robot_polynomials():
    jl, dl, ks, ds = JL / GEAR**2, DL / GEAR**2, KS / GEAR**2, DS / GEAR**2
    zm = np.array([JM, DM + ds, ks])
    zl = np.array([jl, dl + ds, ks])
    numerator = KT * zl
    denominator = np.polysub(np.polymul(zm, zl), np.polymul([ds, ks], [ds, ks]))
    return numerator, denominator


def robot_loop_parts(inertia_factor):
    inertia, damping = JM + JL / GEAR**2, DM + DL / GEAR**2
    nominal_den = np.array([inertia_factor * inertia, damping, 0.0])
    wc = 20.0
    kp, kd = inertia_factor * inertia * wc**2 / KT, 2 * 0.7 * wc * inertia_factor * inertia / KT
    controller_num = np.polyadd(np.polymul([kp], [1 / (10 * wc), 1]), [kd, 0.0])
    controller_den = np.array([1 / (10 * wc), 1.0])
    return nominal_den, controller_num, controller_den


@pytest.mark.parametrize("inertia_factor, order, stable", [(1.0, 3, True), (10.0, 4, False), (10.0, 3, True)])
def test_robot_joint_stability_against_characteristic_polynomial(inertia_factor, order, stable):
    numerator_p, denominator_p = robot_polynomials()
    nominal_den, controller_num, controller_den = robot_loop_parts(inertia_factor)
    structure = Structure(order, order - 1, 1)
    q_filter = classical_filter("butterworth", structure, 1000.0)
    m = q_filter.numerator[::-1]
    n = q_filter.denominator[::-1]
    nn = np.array([KT])
    chi = np.polyadd(
        np.polyadd(
            np.polymul(np.polymul(np.polysub(n, m), denominator_p), np.polymul(controller_den, nn)),
            np.polymul(np.polymul(numerator_p, controller_num), np.polymul(n, nn)),
        ),
        np.polymul(np.polymul(numerator_p, controller_den), np.polymul(m, nominal_den)),
    )
    result = loop_stability(
        control.tf(KT, nominal_den), control.tf(controller_num, controller_den), q_filter,
        plant=control.tf(numerator_p, denominator_p),
    )
    roots = np.roots(chi)
    assert result.stable is stable
    assert result.spectral_abscissa == pytest.approx(roots.real.max(), rel=1e-6, abs=1e-6)
    match_roots(np.concatenate([roots, q_filter.poles()]), result.poles, rtol=1e-6)


# ---------------------------------------------------------------------------
# DobLoop object and error paths
# ---------------------------------------------------------------------------


def test_dob_loop_objects():
    loop = DobLoop(hand_pn(), hand_c(), hand_q())
    system = loop.state_space()
    assert system.input_labels == ["r", "d", "n"]
    assert system.output_labels == ["y", "u", "d_hat"]
    # y / d = Pn S = tau s / ((tau s + 1)(J s + Kp)).
    w = 3.0
    expected = TAU * 1j * w / ((TAU * 1j * w + 1) * (J * 1j * w + KP))
    assert complex(system(1j * w)[0, 1]) == pytest.approx(expected, rel=1e-10)
    # y / n = -T (the true output; the measured output is S n).
    assert complex(system(1j * w)[0, 2]) == pytest.approx(-t_closed(w), rel=1e-10)
    assert loop.without_observer().realization.n_states == 1
    assert not loop.without_observer().has_observer and loop.has_observer
    moved = loop.with_plant(1 / (2 * J * s))
    assert moved.nominal_plant is loop.nominal_plant and moved.plant is not None
    assert loop.filter_coefficients.order == 1
    assert "DobLoop" in str(loop) and "internally stable" in str(loop)
    assert "observer=True" in repr(loop)
    report = loop.stability()
    assert bool(report) is True
    with pytest.raises(ValueError, match=r"read-only"):
        report.poles[0] = 0.0
    response = loop_frequency_response(hand_pn(), hand_c(), hand_q(), [1.0, 2.0])
    with pytest.raises(ValueError, match=r"read-only"):
        response.sensitivity[0] = 0.0


def test_state_space_inputs_are_accepted():
    a = DobLoop(control.ss(hand_pn()), control.ss(hand_c()), hand_q())
    b = DobLoop(hand_pn(), hand_c(), hand_q())
    match_roots(b.poles(), a.poles(), rtol=1e-7)


def test_relative_degree_of_q_below_that_of_pn_raises():
    with pytest.raises(InvalidStructureError, match=r"Q has relative degree k=1 but Pn has relative degree 2"):
        DobLoop(1 / s**2, hand_c(), hand_q())


def test_non_minimum_phase_nominal_plant_raises():
    with pytest.raises(InvalidStructureError, match=r"not minimum phase: zero at"):
        DobLoop((1 - s) / (s * (s + 1)), hand_c(), hand_q())
    with pytest.raises(InvalidStructureError, match=r"not minimum phase"):
        loop_sensitivity(s / (s + 1) ** 2, hand_c(), hand_q())


def test_improper_controller_raises():
    with pytest.raises(InvalidStructureError, match=r"controller C is improper: numerator degree 1"):
        DobLoop(hand_pn(), KP + 0.1 * s, hand_q())


def test_invalid_systems_raise():
    with pytest.raises(InvalidStructureError, match=r"TransferFunction or StateSpace, got float"):
        DobLoop(1.0, hand_c(), hand_q())
    with pytest.raises(InvalidStructureError, match=r"must be SISO"):
        DobLoop(control.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, 2.0]]]), hand_c(), hand_q())
    with pytest.raises(InvalidStructureError, match=r"continuous time"):
        DobLoop(control.tf([1.0], [1.0, -0.5], 0.1), hand_c(), hand_q())
    with pytest.raises(InvalidStructureError, match=r"identically zero"):
        DobLoop(hand_pn(), control.tf(0.0, 1), hand_q())
    with pytest.raises(InvalidStructureError, match=r"plant P is improper"):
        DobLoop(hand_pn(), hand_c(), hand_q(), plant=s + 1)


def test_ill_posed_algebraic_loop_raises():
    with pytest.raises(InvalidStructureError, match=r"not well posed"):
        DobLoop(control.tf(-1.0, 1), control.tf(1.0, 1), None)
    with pytest.raises(InvalidStructureError, match=r"not well posed"):
        DobLoop(control.tf(-1.0, 1), control.tf(1.0, 1), hand_q())


def test_invalid_grid_raises():
    with pytest.raises(InvalidGridError, match=r"strictly increasing"):
        loop_frequency_response(hand_pn(), hand_c(), hand_q(), [1.0, 1.0])
    with pytest.raises(InvalidGridError, match=r"positive"):
        inner_loop_bound(hand_pn(), hand_c(), uncertainty_weight(), [0.0, 1.0])


def test_invalid_weights_raise():
    grid = np.logspace(-1, 1, 5)
    with pytest.raises(InvalidWeightError, match=r"uncertainty_weight W_T has a pole"):
        inner_loop_bound(hand_pn(), hand_c(), 1 / (s - 1), grid)
    with pytest.raises(InvalidWeightError, match=r"robustness_weight W_TD has 1 pole\(s\) at s = 0"):
        check_robustness_weight(hand_pn(), hand_c(), uncertainty_weight(), 1 / s, grid)
    with pytest.raises(InvalidWeightError, match=r"performance_weight W_C is improper"):
        check_performance_weight(hand_pn(), hand_c(), 1 / s, s + 1, grid)


# ---------------------------------------------------------------------------
# The built-in two-inertia case: the paper's chain (23) + (25) => (16)
# ---------------------------------------------------------------------------


def test_joint_case_precondition_against_python_control():
    from qconvex.cases import load_case

    case = load_case("two_inertia_joint")
    result = robust_stability_norm(case.nominal_plant, case.controller, None, case.uncertainty_weight)
    # Second method: python-control's linfnorm on the (minimal) transfer function.
    reference, _ = control.linfnorm(control.minreal(
        case.uncertainty_weight * control.feedback(case.loop_gain, 1), verbose=False))
    assert result.nominal_norm == pytest.approx(float(reference), rel=1e-8)
    assert result.norm == result.nominal_norm  # no DOB: T = T0
    grid = np.logspace(-3, 6, 4001)
    assert check_robustness_weight(case.nominal_plant, case.controller, case.uncertainty_weight,
                                   case.robustness_weight, grid).holds
    assert check_performance_weight(case.nominal_plant, case.controller, case.sensitivity_weight(1),
                                    case.performance_weight(1), grid).holds


@pytest.mark.parametrize("bandwidth", [5.0, 20.0])
def test_joint_case_inner_loop_bound_implies_closed_loop_robust_stability(bandwidth):
    from qconvex import evaluate
    from qconvex.cases import load_case

    case = load_case("two_inertia_joint")
    q_filter = classical_filter("butterworth", Structure(3, 2, 1), bandwidth)
    assert evaluate(case.inner_loop_problem(1), q_filter).robustness_norm < 1  # (25)
    result = robust_stability_norm(case.nominal_plant, case.controller, q_filter,
                                   case.uncertainty_weight)
    assert result.robustly_stable and result.norm < 1  # (16), by (21)-(24)
    for plant, label in zip(case.perturbed_plants, case.perturbation_labels):
        assert loop_stability(case.nominal_plant, case.controller, q_filter, plant=plant).stable, label

"""Weights W_TD and W_C satisfying (23) and (27), against independent computations.

Closed forms of E(w) for L = kp / s, dense grids (up to 1e6 points) evaluated with
python-control, the built-in two-inertia case and its hand-fitted W_TD.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.optimize

from qconvex import InnerLoopProblem, Structure, integral_weight
from qconvex.cases import load_case
from qconvex.errors import InfeasibleError, InvalidGridError, InvalidWeightError, TimeLimitError
from qconvex.magnitude_bounds import CertificateStatus
from qconvex.closed_loop.weight_fitting import (
    bound_data,
    certify_performance_weight,
    certify_robustness_weight,
    fit_upper_bound,
    performance_weight_from_sensitivity,
    robustness_weight_from_bound,
    tightness,
)

S = control.tf("s")
KP = 10.0
INTEGRATOR_PLANT = 1 / S
GAIN_CONTROLLER = KP + 0 * S
FAST_POINTS = 150


@pytest.fixture(scope="module")
def joint():
    return load_case("two_inertia_joint")


def sensitivity_peak(loop: control.TransferFunction) -> float:
    """||S0||_inf from a dense grid refined by Brent's method (python-control's linfnorm,
    SLICOT AB13DD at tol 1e-10, returns 1.0 for this S0: its true peak is 1.1277)."""
    omega = np.logspace(-3, 5, 400_001)
    values = np.abs(1 / (1 + loop(1j * omega)))
    index = int(np.argmax(values))
    result = scipy.optimize.minimize_scalar(
        lambda w: -abs(1 / (1 + loop(1j * w))), bounds=(omega[index - 1], omega[index + 1]),
        method="bounded", options={"xatol": 1e-12 * omega[index]})
    return max(float(values[index]), float(-result.fun))


def dense_e(case, omega):
    """E(w) = |W_T^-1 (1 + L)| - |L| straight from python-control, as in (23)."""
    loop = case.loop_gain(1j * omega)
    return np.abs(1 + loop) / np.abs(case.uncertainty_weight(1j * omega)) - np.abs(loop)


# --------------------------------------------------------------------------- #
# E(w) and the frequency data
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("level", [0.3, 0.9])
def test_inverse_e_matches_the_closed_form_for_a_constant_uncertainty_weight(level):
    """Pn = 1/s, C = kp, W_T = c: E = (sqrt(w^2 + kp^2) - c kp) / (c w)."""
    omega = np.logspace(-4, 4, 300)
    data = bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, omega, uncertainty_weight=level + 0 * S)
    closed_form = (np.sqrt(omega**2 + KP**2) - level * KP) / (level * omega)
    np.testing.assert_allclose(data.inverse_e, 1 / closed_form, rtol=1e-11)


def test_inverse_e_matches_the_closed_form_for_a_first_order_uncertainty_weight():
    """W_T = 0.5 (s + 1)/(s + 10): E = |jw + kp| |jw + 10| / (0.5 w |jw + 1|) - kp / w."""
    omega = np.logspace(-4, 5, 300)
    weight = 0.5 * (S + 1) / (S + 10)
    data = bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, omega, uncertainty_weight=weight)
    s = 1j * omega
    closed_form = np.abs(s + KP) * np.abs(s + 10) / (0.5 * omega * np.abs(s + 1)) - KP / omega
    np.testing.assert_allclose(data.inverse_e, 1 / closed_form, rtol=1e-10)


def test_sensitivity_bound_keeps_the_integrators_exact():
    """W_SD = (ws/s)^2 and L = kp/s: |W_SD S0| = ws^2 / (w |jw + kp|), accurate at 1e-8 rad/s."""
    omega = np.logspace(-8, 4, 200)
    data = bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, omega, sensitivity_weight=integral_weight(1, 3.0))
    closed_form = 9.0 / (omega * np.abs(1j * omega + KP))
    np.testing.assert_allclose(data.sensitivity_bound, closed_form, rtol=1e-12)
    frd = data.performance_weight(0.2)
    np.testing.assert_allclose(np.abs(frd.frdata[0, 0]), 1.2 * closed_form, rtol=1e-12)


def test_bound_data_of_the_joint_case_matches_a_direct_evaluation(joint):
    omega = np.logspace(-2, 4, 500)
    data = bound_data(joint.nominal_plant, joint.controller, omega,
                      uncertainty_weight=joint.uncertainty_weight, sensitivity_weight=joint.sensitivity_weight(1))
    np.testing.assert_allclose(data.inverse_e, 1 / dense_e(joint, omega), rtol=1e-9)
    direct = np.abs(joint.sensitivity_weight(1)(1j * omega) / (1 + joint.loop_gain(1j * omega)))
    np.testing.assert_allclose(data.sensitivity_bound, direct, rtol=1e-9)
    weight = data.robustness_weight(0.1)
    np.testing.assert_allclose(np.abs(weight.frdata[0, 0]), 1.1 / dense_e(joint, omega), rtol=1e-9)
    assert "500 frequencies" in repr(data)


def test_inverse_e_agrees_with_the_closed_loop_module(joint):
    """A second, independent formula for E (qconvex.closed_loop.inner_loop_bound)."""
    from qconvex.closed_loop import inner_loop_bound

    omega = np.logspace(-5, 6, 400)
    data = bound_data(joint.nominal_plant, joint.controller, omega, uncertainty_weight=joint.uncertainty_weight)
    other = inner_loop_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight, omega)
    np.testing.assert_allclose(data.inverse_e * other, 1.0, rtol=1e-9)


# --------------------------------------------------------------------------- #
# certificates of given weights
# --------------------------------------------------------------------------- #


def test_the_hand_fitted_joint_weight_is_certified_as_the_case_says(joint):
    """The case's W_TD meets (23) with margin 0.1; the certificate agrees with a 1e6-point grid."""
    certificate = certify_robustness_weight(joint.nominal_plant, joint.controller,
                                            joint.uncertainty_weight, joint.robustness_weight, 0.1)
    omega = np.logspace(-4, 7, 1_000_000)
    ratio = dense_e(joint, omega) * np.abs(joint.robustness_weight(1j * omega))
    assert certificate.proven
    assert certificate.worst_margin == pytest.approx(ratio.min() - 1, rel=1e-6)
    assert certificate.worst_frequency == pytest.approx(omega[np.argmax(-ratio)], rel=1e-4)
    refused = certify_robustness_weight(joint.nominal_plant, joint.controller,
                                        joint.uncertainty_weight, joint.robustness_weight, 0.11)
    assert refused.status is CertificateStatus.VIOLATED


def test_performance_certificate_matches_the_peak_of_the_sensitivity(joint):
    """W_C = c W_SD meets (27) with margin mu iff c > (1 + mu) ||S0||_inf (dense grid)."""
    peak = sensitivity_peak(joint.loop_gain)
    for factor, proven in ((1.0001, True), (0.9999, False)):
        weight = factor * 1.1 * peak * joint.sensitivity_weight(1)
        certificate = certify_performance_weight(joint.nominal_plant, joint.controller,
                                                 joint.sensitivity_weight(1), weight, 0.1)
        assert certificate.proven is proven


# --------------------------------------------------------------------------- #
# fitted weights
# --------------------------------------------------------------------------- #


def hand_equation_23_part(case):
    """The case's W_TD without its sensor-noise roll-off (1 + s/2000)^2: the part fitted to (23)."""
    return control.minreal(case.robustness_weight / (1 + S / 2000) ** 2, verbose=False)


@pytest.mark.parametrize("order", [2, 4])
def test_fitted_joint_robustness_weight_is_certified_on_a_dense_grid(joint, order):
    fit = robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                       order, margin=0.1, points=FAST_POINTS)
    assert fit.certified and fit.certificate.worst_margin >= 0.1
    assert np.all(fit.poles.real < 0) and np.all(fit.zeros.real < 0)
    assert len(fit.poles) == order and len(fit.zeros) == order
    # 1e6-point check of (23) with the margin, E from python-control; the certificate's
    # worst point may lie beyond the grid (the limit w -> inf), so it can only be lower
    omega = np.logspace(-4, 7, 1_000_000)
    ratio = dense_e(joint, omega) * np.abs(fit.system(1j * omega))
    assert ratio.min() >= 1.1
    assert fit.certificate.margin_lower_bound <= fit.certificate.worst_margin <= ratio.min() - 1 + 1e-12
    assert fit.certificate.worst_margin == pytest.approx(ratio.min() - 1, rel=1e-4)
    assert 0 <= fit.tightness.minimum < 1e-3
    # the weight is usable in problem (29)
    InnerLoopProblem(joint.performance_weight(1), fit.system).check_structure(Structure(4, 2, 1))


def test_fitted_joint_robustness_weight_is_tighter_than_the_hand_fit(joint):
    """Order 4 beats the hand-fitted (order-3) W_E in max and mean of log10(|W| E / 1.1), both
    on the whole fit band and where 1.1 / E >= 0.1; order 3 beats it in the means."""
    fits = {order: robustness_weight_from_bound(joint.nominal_plant, joint.controller,
                                                joint.uncertainty_weight, order, points=FAST_POINTS)
            for order in (3, 4)}
    band = fits[4].tightness.band
    grid = np.logspace(math.log10(band[0]), math.log10(band[1]), FAST_POINTS)
    target = 1.1 / dense_e(joint, grid)
    active = target >= 0.1
    hand = hand_equation_23_part(joint)
    for mask in (np.ones(grid.size, bool), active):
        reference = tightness(hand, grid[mask], target[mask])
        four = tightness(fits[4].system, grid[mask], target[mask])
        three = tightness(fits[3].system, grid[mask], target[mask])
        assert four.mean < reference.mean and four.maximum < reference.maximum
        assert three.mean < reference.mean
    assert tightness(fits[4].system, grid, target).mean == pytest.approx(fits[4].tightness.mean, rel=1e-9)


def test_the_floor_trades_low_frequency_tightness_for_tightness_where_it_matters(joint):
    """floor = 0 minimises the plain integral over the band; the default floor counts only
    where |W_TD| is not negligible, and wins there."""
    plain = robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                         4, floor=0.0, points=FAST_POINTS)
    floored = robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                           4, points=FAST_POINTS)
    assert plain.certified and floored.certified
    grid = np.logspace(math.log10(plain.tightness.band[0]), math.log10(plain.tightness.band[1]), FAST_POINTS)
    target = 1.1 / dense_e(joint, grid)
    active = target >= 0.1
    assert plain.tightness.mean < floored.tightness.mean
    assert tightness(floored.system, grid[active], target[active]).mean < \
        tightness(plain.system, grid[active], target[active]).mean
    assert abs(floored.system(0j)) < 0.1


def test_fitted_performance_weight_keeps_the_integrators_and_is_certified(joint):
    sensitivity_weight = joint.sensitivity_weight(1)
    constant = performance_weight_from_sensitivity(joint.nominal_plant, joint.controller,
                                                   sensitivity_weight, 0, margin=0.1, points=FAST_POINTS)
    peak = sensitivity_peak(joint.loop_gain)
    # order 0: W_C = c W_SD with c = 1.1 ||S0||_inf up to the grid and the certificate's pads
    assert constant.integrators == 2 and constant.certified
    assert constant.gain == pytest.approx(1.1 * peak, rel=2e-3) and constant.gain > 1.1 * peak
    fit = performance_weight_from_sensitivity(joint.nominal_plant, joint.controller,
                                              sensitivity_weight, 2, margin=0.1, points=FAST_POINTS)
    assert fit.certified and fit.integrators == 2
    denominator = fit.system.den[0][0]
    assert denominator[-1] == 0.0 and denominator[-2] == 0.0 and denominator[-3] != 0.0
    omega = np.logspace(-6, 6, 1_000_000)
    ratio = np.abs(fit.system(1j * omega)) / np.abs(
        sensitivity_weight(1j * omega) / (1 + joint.loop_gain(1j * omega)))
    assert ratio.min() >= 1.1
    assert fit.tightness.mean < constant.tightness.mean
    InnerLoopProblem(fit.system, joint.robustness_weight).check_structure(Structure(3, 2, 1))


def test_improper_uncertainty_weight_needs_an_improper_robustness_weight():
    """W_T = (s + 10)/100 grows like w: 1/E does too, so W_TD needs excess 1 (the default
    takes it from the target's slope; an explicit excess 0 is refused)."""
    uncertainty = (S + 10) / 100
    with pytest.raises(InfeasibleError, match="use excess >= 1"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, uncertainty, 1, excess=0,
                                     points=FAST_POINTS)
    fit = robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, uncertainty, 1,
                                       points=FAST_POINTS)
    assert fit.excess == 1
    assert fit.certified and len(fit.zeros) == 2 and len(fit.poles) == 1
    omega = np.logspace(-5, 7, 200_000)
    loop = KP / (1j * omega)
    e = np.abs(1 + loop) / np.abs(uncertainty(1j * omega)) - np.abs(loop)
    assert np.min(e * np.abs(fit.system(1j * omega))) >= 1.1


def test_first_order_fit_is_the_brute_force_optimum_of_the_closed_form_bound():
    """L = kp/s, W_T = 0.5: 1/E = 0.5 w / (sqrt(w^2 + kp^2) - kp/2).  The fitted
    W = g (s/wz + 1)/(s/wp + 1) beats every (wz, wp) of a 120 x 120 log grid with exact gain."""
    margin = 0.05
    fit = robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, 0.5 + 0 * S, 1,
                                       margin=margin, floor=0.0, points=FAST_POINTS)
    omega = np.logspace(-6, 8, 400_000)
    inverse = 0.5 * omega / (np.sqrt(omega**2 + KP**2) - 0.5 * KP)
    ratio = np.abs(fit.system(1j * omega)) / inverse
    assert fit.certified and ratio.min() >= 1 + margin

    grid = np.logspace(math.log10(fit.tightness.band[0]), math.log10(fit.tightness.band[1]), FAST_POINTS)
    log_target = np.log((1 + margin) * 0.5 * grid / (np.sqrt(grid**2 + KP**2) - 0.5 * KP))
    steps = np.diff(np.log(grid))
    weights = np.r_[steps, 0] / 2 + np.r_[0, steps] / 2   # trapezoid rule in log w
    weights /= weights.sum()
    corners = np.logspace(-3, 5, 120)
    wz, wp = corners[:, None, None], corners[None, :, None]
    shape = 0.5 * (np.log1p((grid / wz) ** 2) - np.log1p((grid / wp) ** 2))
    d = shape - log_target
    d = d - d.min(axis=2, keepdims=True)          # exact gain: min d = 0
    brute = np.min(np.sum(weights * d, axis=2)) / math.log(10)
    assert fit.tightness.mean <= brute + 1e-4
    assert fit.tightness.mean == pytest.approx(brute, abs=5e-3)


def test_data_fit_recovers_rational_targets_and_holds_on_the_grid():
    omega = np.logspace(-2, 4, 300)
    resonant = 200.0 * (S + 5) / (S**2 + 4 * S + 400)
    target = np.abs(resonant(1j * omega))
    fit = fit_upper_bound(omega, target, 2)
    assert np.all(np.abs(fit.system(1j * omega)) >= target)
    assert fit.tightness.maximum < 1e-4 and fit.certificate is None
    constant = fit_upper_bound(omega, np.abs(1 / (1j * omega + 1)), 0)
    assert constant.gain == pytest.approx(np.max(np.abs(1 / (1j * omega + 1))), rel=1e-8)
    integrating = fit_upper_bound(omega, 3.0 / omega, 0, integrators=1)
    assert integrating.integrators == 1 and integrating.gain == pytest.approx(3.0, rel=1e-8)
    assert "grid only" in repr(fit) and "order / excess" in fit.summary()


def test_a_certificate_failure_between_grid_points_is_repaired(joint):
    """A coarse grid misses the resonance; the certificate catches it and the fit is repaired."""
    coarse = np.logspace(-1, 4, 40)
    repaired = robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                            2, frequencies=coarse)
    assert repaired.certified
    assert repaired.refinements + repaired.gain_raises >= 1
    raised = robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                          2, frequencies=coarse, max_refinements=0)
    assert raised.certified and raised.gain_raises >= 1 and raised.refinements == 0
    with pytest.raises(InfeasibleError, match="could not certify the fitted robustness weight"):
        robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                     2, frequencies=coarse, max_refinements=0, max_gain_raises=0)


# --------------------------------------------------------------------------- #
# errors
# --------------------------------------------------------------------------- #


def test_precondition_failure_says_where_e_is_not_positive():
    """W_T = 3 s/(s + 10), T0 = 10/(s + 10): |W_T T0| peaks at 1.5 at w = 10 rad/s."""
    uncertainty = 3 * S / (S + 10)
    match = r"\|\|W_T T0\|\|_inf >= 1: \|W_T T0\| = 1\.5 at 10 rad/s"
    with pytest.raises(InfeasibleError, match=match):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, uncertainty, 2)
    with pytest.raises(InfeasibleError, match=match):
        bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, np.logspace(-1, 2, 10), uncertainty_weight=uncertainty)


def test_dc_bound_that_no_filter_can_meet_is_rejected():
    """No integrator in L: (1 + mu)/E(0) = 3.3 >= 1, while Q(0) = 1 needs |W_TD(0)| < 1."""
    with pytest.raises(InfeasibleError, match=r"forces \|W_TD\(0\)\| >= \(1 \+ margin\)/E\(0\) = 3\.3"):
        robustness_weight_from_bound(1 / (S + 1), 1 + 0 * S, 1.5 + 0 * S, 1)


def test_unstable_and_malformed_inputs_are_rejected(joint):
    with pytest.raises(InvalidWeightError, match="uncertainty_weight W_T has a pole at"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, 0.5 / (S - 1), 1)
    with pytest.raises(InfeasibleError, match="the outer loop is not stable"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, -2 + 0 * S, 0.5 + 0 * S, 1)
    with pytest.raises(InvalidWeightError, match="plant Pn must be continuous time"):
        bound_data(control.tf([1], [1, -1], 0.1), GAIN_CONTROLLER, [1.0], uncertainty_weight=0.5 + 0 * S)
    with pytest.raises(InvalidWeightError, match="controller C is improper"):
        bound_data(INTEGRATOR_PLANT, S + 1, [1.0], uncertainty_weight=0.5 + 0 * S)
    with pytest.raises(InvalidWeightError, match="must be rational"):
        bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, [1.0], uncertainty_weight=control.frd([0.5], [1.0]))
    with pytest.raises(InvalidWeightError, match="give uncertainty_weight"):
        bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, [1.0])
    with pytest.raises(InvalidWeightError, match="sensitivity_weight W_SD has a pole at"):
        performance_weight_from_sensitivity(INTEGRATOR_PLANT, GAIN_CONTROLLER, 1 / (S - 2), 0)
    with pytest.raises(InvalidGridError, match="strictly increasing"):
        bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, [2.0, 1.0], uncertainty_weight=0.5 + 0 * S)
    data = bound_data(INTEGRATOR_PLANT, GAIN_CONTROLLER, [1.0], sensitivity_weight=1 / S)
    with pytest.raises(ValueError, match="no uncertainty_weight was given"):
        data.robustness_weight()
    with pytest.raises(ValueError, match="margin must be a finite number >= 0"):
        data.performance_weight(-0.1)


def test_invalid_fit_options_are_rejected(joint):
    omega = np.logspace(0, 2, 10)
    with pytest.raises(InvalidGridError, match="target must be finite and > 0"):
        fit_upper_bound(omega, np.r_[np.ones(9), 0.0], 1)
    with pytest.raises(InvalidGridError, match="one value per frequency"):
        fit_upper_bound(omega, np.ones(3), 1)
    with pytest.raises(ValueError, match="order must be an integer >= 0"):
        fit_upper_bound(omega, np.ones(10), -1)
    with pytest.raises(ValueError, match="margin must be a finite number >= 0"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, 0.5 + 0 * S, 1, margin=-1.0)
    with pytest.raises(InvalidGridError, match="points must be an integer >= 2"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, 0.5 + 0 * S, 1, points=1)
    with pytest.raises(ValueError, match="floor must be a finite number >= 0"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, 0.5 + 0 * S, 1, floor=-1.0)
    with pytest.raises(ValueError, match="max_refinements must be an integer >= 0"):
        robustness_weight_from_bound(INTEGRATOR_PLANT, GAIN_CONTROLLER, 0.5 + 0 * S, 1, max_refinements=-1)


def test_time_limit_is_honoured(joint):
    with pytest.raises(TimeLimitError, match="time limit"):
        robustness_weight_from_bound(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                     4, time_limit=1e-6)

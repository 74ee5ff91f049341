"""The built-in cases are internally consistent (DESIGN.md section 4, paper Section 2).

Every case must pass every consistency test: coverage (15) of its perturbation set
by W_T with the delay applied exactly, the precondition ||W_T T0||_inf < 1 of
section 2.3, (23) and (27) strictly, a well-posed problem (29), and a feasible
verified classical design for each internal-model order it is built for.  The
plant data are checked against the defining formulas typed in from the sources.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import scipy.optimize

import qconvex
from qconvex import InnerLoopProblem, Structure
from qconvex.cases import CASE_NAMES, BenchmarkCase, load_case
from qconvex.cases.hdd_fpw import fpw_plant
from qconvex.cases.hdd_nss import NSS_V1, NSS_V2
from qconvex.cases.modal import Mode, hertz_modes, modal_sum, modal_sum_response
from qconvex.cases.rotary_flexible_link import LINK, SRV02, flexible_link_plant
from qconvex.cases.shapes import band_rise, high_pass, lead, pi_lead, resonance_bump
from qconvex.cases.two_inertia_joint import elastic_joint_plant
from qconvex.norms import hinf_norm
from qconvex.realization import Realization, zpk_cascade

OMEGA = np.logspace(-3, 7, 40001)
TWO_PI = 2.0 * np.pi


@pytest.fixture(scope="module", params=CASE_NAMES)
def case(request):
    return load_case(request.param)


def resonance_grid(case: BenchmarkCase) -> np.ndarray:
    """OMEGA plus |Im p| of every lightly damped pole of the set (the peaks of |Delta|)."""
    extra = [np.abs(p.poles().imag) for p in case.perturbed_plants]
    extra = np.concatenate([e[e > 0] for e in extra] + [np.zeros(0)])
    return np.unique(np.concatenate([OMEGA, extra]))


def refined_minimum(func, omega: np.ndarray, candidates: int = 5) -> float:
    """min of a positive function of w: on the grid, then refined between grid points.

    The few smallest grid values are refined by a bounded scalar search in log w over
    the two neighbouring grid intervals, so a dip between grid points is found.
    """
    values = func(omega)
    best = float(values.min())
    for index in np.argsort(values)[:candidates]:
        low = math.log(omega[max(index - 1, 0)])
        high = math.log(omega[min(index + 1, omega.size - 1)])
        if high <= low:
            continue
        result = scipy.optimize.minimize_scalar(
            lambda x: float(func(np.array([math.exp(x)]))[0]), bounds=(low, high),
            method="bounded", options={"xatol": 1e-10})
        best = min(best, float(result.fun))
    return best


# ----------------------------------------------------------------------------- registry


def test_unknown_case_is_rejected():
    with pytest.raises(ValueError, match="unknown case 'nope'; choose one of"):
        load_case("nope")


def test_registry_holds_the_benchmark_cases():
    assert CASE_NAMES == ("two_inertia_joint", "hdd_nss_v1", "hdd_nss_v2", "hdd_fpw",
                          "rotary_flexible_link")
    for name in CASE_NAMES:
        assert load_case(name).name == name


# ------------------------------------------------------------------ consistency (all)


def test_every_perturbed_plant_is_covered_by_the_uncertainty_weight(case):
    """(15): |P e^(-s Td)/Pn - 1| <= |W_T| / 1.1 on a dense grid through every resonance."""
    omega = resonance_grid(case)
    nominal = case.nominal_plant(1j * omega)
    bound = np.abs(case.uncertainty_weight(1j * omega))
    delay = np.exp(-1j * omega * case.delay)
    for plant, label in zip(case.perturbed_plants, case.perturbation_labels):
        delta = np.abs(plant(1j * omega) * delay / nominal - 1.0)
        assert np.all(1.1 * delta <= bound), label


def test_coverage_holds_between_grid_points(case):
    """The coverage margin min |W_T| / max_i |Delta_i| refined on continuous frequency."""
    def ratio(omega):
        return np.abs(case.uncertainty_weight(1j * omega)) / case.uncertainty_envelope(omega)

    assert refined_minimum(ratio, resonance_grid(case)) >= 1.1


def test_outer_loop_meets_the_precondition_of_section_2_3(case):
    """||W_T T0||_inf < 1, so E(w) > 0 can hold (T0 strictly proper: AB13DD is safe)."""
    loop = case.loop_gain
    t0 = control.feedback(loop, 1)
    assert np.all(t0.poles().real < 0)
    norm, _ = control.linfnorm(control.minreal(case.uncertainty_weight * t0, verbose=False))
    assert norm < 1.0
    grid = np.max(np.abs(case.uncertainty_weight(1j * OMEGA) * t0(1j * OMEGA)))
    assert grid <= norm * (1 + 1e-9)


def test_robustness_weight_satisfies_23_strictly(case):
    """|W_TD^-1| < E(w) = |W_T^-1 (1 + L)| - |L| on a dense grid, with margin 1.05."""
    loop = case.loop_gain(1j * OMEGA)
    e = np.abs(1 + loop) / np.abs(case.uncertainty_weight(1j * OMEGA)) - np.abs(loop)
    assert np.all(e > 0)
    assert np.all(1.05 / np.abs(case.robustness_weight(1j * OMEGA)) < e)
    np.testing.assert_allclose(case.robustness_bound(OMEGA), e, rtol=1e-12)


def test_23_holds_between_grid_points(case):
    def margin(omega):
        return case.robustness_bound(omega) * np.abs(case.robustness_weight(1j * omega))

    assert refined_minimum(margin, OMEGA) > 1.05


@pytest.mark.parametrize("q", [0, 1, 2])
def test_performance_weight_satisfies_27_strictly(case, q):
    """|W_SD / (1 + L)| < |W_C| (the ratio is sup |1/(1+L)| / margin, w-independent)."""
    sensitivity = 1.0 / (1.0 + case.loop_gain(1j * OMEGA))
    ratio = np.abs(case.sensitivity_weight(q)(1j * OMEGA) * sensitivity) / np.abs(
        case.performance_weight(q)(1j * OMEGA))
    assert np.all(ratio < 1.0)


def test_sensitivity_peak_stays_below_the_performance_margin(case):
    """sup |1/(1 + L)| < margin on continuous frequency, by two methods.

    Grid plus refinement, and the core's checked Hamiltonian norm.  (Plain SLICOT
    AB13DD, e.g. python-control's linfnorm, returns 1.0 for S0 of the hdd_fpw case,
    whose real poles and D = 1 defeat its starting estimate; the peak is 1.27.)
    """
    def inverse(omega):
        return np.abs(1.0 + case.loop_gain(1j * omega))

    gridded = 1.0 / refined_minimum(inverse, OMEGA)
    s0 = control.ss(control.feedback(1, case.loop_gain))
    norm = hinf_norm(Realization(s0.A, s0.B, s0.C, s0.D)).value
    assert norm == pytest.approx(gridded, rel=1e-6)
    assert norm < case.performance_margin


@pytest.mark.parametrize("q", [0, 1, 2])
def test_inner_loop_problem_is_well_posed(case, q):
    problem = case.inner_loop_problem(q)
    assert isinstance(problem, InnerLoopProblem)
    assert problem.performance.integrators == q + 1
    for structure in case.structures(q):
        problem.check_structure(structure)
        assert structure.relative_degree == case.relative_degree
    assert [s.order for s in case.structures(q)] == [case.relative_degree + q + o for o in case.order_offsets]


def test_weights_keep_their_values_through_validation(case):
    """The pole/zero form the evaluator uses matches the transfer functions (high orders)."""
    problem = case.inner_loop_problem(0)
    omega = np.logspace(-1, 6, 2001)
    np.testing.assert_allclose(problem.robustness.response(omega),
                               case.robustness_weight(1j * omega), rtol=1e-9)


def test_nominal_plant_is_minimum_phase_with_the_stated_relative_degree(case):
    nominal = control.tf(case.nominal_plant)
    den = np.trim_zeros(nominal.den[0][0], "f")
    num = np.trim_zeros(nominal.num[0][0], "f")
    assert den.size - num.size == case.relative_degree
    assert np.all(nominal.zeros().real < 0)


def test_true_plant_belongs_to_the_set_and_every_plant_is_stable_but_for_rigid_poles(case):
    omega = np.logspace(-1, 5, 101)
    truth = case.true_plant(1j * omega)
    assert any(np.array_equal(plant(1j * omega), truth) for plant in case.perturbed_plants)
    assert len(set(case.perturbation_labels)) == len(case.perturbation_labels)
    for plant in case.perturbed_plants:
        poles = plant.poles()
        assert np.all(poles.real[np.abs(poles) > 1e-9] < 0)


@pytest.mark.parametrize("q", [0, 1, 2])
def test_butterworth_design_is_feasible_and_verified(case, q):
    """design(problem, Omega(k + q, k, q), 'butterworth') gives a verified gamma > 0.

    A coarse bandwidth search (11 scan points, tolerance 1e-3) keeps the test fast;
    ``python -m qconvex.cases.summary`` runs the default search.
    """
    if q not in case.internal_model_orders:
        pytest.skip(f"{case.name} is not built for q = {q}")
    k = case.relative_degree
    problem = case.inner_loop_problem(q)
    result = qconvex.design(problem, Structure(k + q, k, q), method="butterworth",
                            scan_points=11, tolerance=1e-3)
    assert result.gamma > 0
    assert result.robustness_norm < 1
    check = qconvex.evaluate(problem, result.q_filter)
    assert check.feasible and check.gamma == pytest.approx(result.gamma, rel=1e-6)


# ------------------------------------------------------------------------ delays


def test_plant_response_applies_the_delay_exactly(case):
    omega = np.array([1.0, 1e3, 3e4, 1e5])
    for plant in case.perturbed_plants[:3]:
        expected = plant(1j * omega) * (np.cos(omega * case.delay) - 1j * np.sin(omega * case.delay))
        np.testing.assert_allclose(case.plant_response(plant, omega), expected, rtol=1e-13)
    errors = case.multiplicative_errors(omega)
    assert errors.shape == (len(case.perturbed_plants), omega.size)
    np.testing.assert_allclose(
        errors[1], case.plant_response(case.perturbed_plants[1], omega) / case.nominal_plant(1j * omega) - 1,
        rtol=1e-13)
    np.testing.assert_allclose(case.uncertainty_envelope(omega), np.abs(errors).max(axis=0), rtol=0)


def test_delays_and_sampling_times_are_the_benchmarks():
    assert load_case("hdd_nss_v1").delay == 10e-6
    assert load_case("hdd_nss_v2").sampling_time == pytest.approx(60 / 7200 / 220, rel=1e-15)
    assert load_case("hdd_fpw").delay == 1e-5
    assert load_case("two_inertia_joint").delay == 2e-4
    assert load_case("rotary_flexible_link").sampling_time is None


def test_the_delay_is_what_makes_the_hdd_envelope_grow():
    """Far above the modes P/Pn -> sum g_i (1 + dKp) = 1.04 (1 + dKp): |Delta| <= 0.15
    without the delay, 1 + 1.04 (1 + dKp) >= 1.9 where e^(-j w Td) = -1."""
    case = load_case("hdd_nss_v1")
    omega = np.array([21.0, 41.0]) * np.pi / case.delay
    undelayed = dataclasses.replace(case, delay=0.0)
    assert np.all(undelayed.uncertainty_envelope(omega) < 0.15)
    assert np.all(case.uncertainty_envelope(omega) > 1.9)


# --------------------------------------------------------------- plant data (sources)


def _nss_formula(frequencies, dampings, gains, kf, omega):
    s = 1j * omega
    total = sum(g / (s**2 + 2 * z * TWO_PI * f * s + (TWO_PI * f) ** 2)
                for f, z, g in zip(frequencies, dampings, gains))
    return kf / 1e-3 / 2.54e-7 * total


def test_nss_full_models_match_the_parameter_files():
    """Pf of hdd_plantparam_v1.m / v2.m, typed in here, against the built transfer functions."""
    omega = np.unique(np.concatenate([np.logspace(1, 6, 3001),
                                      TWO_PI * np.array([90, 3000, 4100, 5000, 7000, 8200, 12300, 16400.0])]))
    v1 = _nss_formula([90, 4100, 8200, 12300, 16400, 3000, 5000], [.5, .02, .02, .02, .02, .005, .001],
                      [1, -1, 1, -1, 1, .01, .03], 0.9512, omega)
    v2 = _nss_formula([90, 3000, 4100, 5000, 7000, 12300, 16400], [.5, .01, .03, .01, .01, .005, .005],
                      [1, -.01, -1, .3, -1, 1, -1], 1.0, omega)
    np.testing.assert_allclose(load_case("hdd_nss_v1").true_plant(1j * omega), v1, rtol=1e-9)
    np.testing.assert_allclose(load_case("hdd_nss_v2").true_plant(1j * omega), v2, rtol=1e-9)
    nominal = _nss_formula([90], [.5], [1], 0.9512, omega)
    np.testing.assert_allclose(load_case("hdd_nss_v1").nominal_plant(1j * omega), nominal, rtol=1e-12)


def test_nss_perturbation_sets_follow_pert_idx_and_delta_kp():
    v1, v2 = load_case("hdd_nss_v1"), load_case("hdd_nss_v2")
    assert len(v1.perturbed_plants) == 30 and len(v2.perturbed_plants) == 54
    label = "DeltaFn row 3, DeltaZeta row 2, DeltaGain row 2, DeltaKp -10%"
    plant = v2.perturbed_plants[v2.perturbation_labels.index(label)]
    f = np.array([90, 3000, 4100, 5000, 7000, 12300, 16400]) * (1 + np.array([0, -2, -5, -2, -2, -2, -2]) / 100)
    z = np.array([.5, .01, .03, .01, .01, .005, .005]) * (1 + np.array([0, 0, 0, 0, -50, -50, -50]) / 100)
    g = np.array([1, -.01, -1, .3, -1, 1, -1]) * (1 + np.array([0, -200, 20, -200, 0, 0, 0]) / 100)
    omega = np.unique(np.concatenate([np.logspace(2, 6, 2001), TWO_PI * f]))
    np.testing.assert_allclose(plant(1j * omega), 0.9 * _nss_formula(f, z, g, 1.0, omega), rtol=1e-9)
    label = "DeltaFn row 4, DeltaZeta row 1, DeltaGain row 2, DeltaKp +10%"
    plant = v1.perturbed_plants[v1.perturbation_labels.index(label)]
    f = np.array([90, 4100, 8200, 12300, 16400, 3000, 5000]) * (1 + np.array([0, 15, -15, -10, 10, 5, 5]) / 100)
    g = np.array([1, -1, 1, -1, 1, -.01, -.03])
    omega = np.unique(np.concatenate([np.logspace(2, 6, 2001), TWO_PI * f]))
    np.testing.assert_allclose(plant(1j * omega),
                               1.1 * _nss_formula(f, [.5, .02, .02, .02, .02, .005, .001], g, 0.9512, omega),
                               rtol=1e-9)
    assert NSS_V1.perturbation_index[-1] == (5, 1, 2) and NSS_V2.perturbation_index[-1] == (3, 3, 2)


def test_fpw_plant_matches_the_mathworks_model():
    omega = np.unique(np.concatenate([np.logspace(0, 6, 3001), TWO_PI * np.array([70, 2200, 4000, 9000.0])]))
    s = 1j * omega
    data = [(.0000115, -.00575, .05, 70), (0, .0230, .005, 2200), (0, .8185, .05, 4000), (.0273, .1642, .005, 9000)]
    gf = sum(TWO_PI * f * (a * s + b * TWO_PI * f) / (s**2 + 2 * z * TWO_PI * f * s + (TWO_PI * f) ** 2)
             for a, b, z, f in data)
    case = load_case("hdd_fpw")
    np.testing.assert_allclose(case.true_plant(s), 1e6 / (s * (s + 12.5)) * gf, rtol=1e-9)
    np.testing.assert_allclose(case.nominal_plant(s), 1e6 / (s * (s + 12.5)), rtol=1e-13)
    assert sum(b for _, b, _, _ in data) == pytest.approx(0.99995, rel=1e-12)  # Gf(0): Pn is the rigid part
    num, den = (np.trim_zeros(x[0][0], "f") for x in (case.true_plant.num, case.true_plant.den))
    assert den.size - num.size == 3
    scaled = fpw_plant(frequency_scale=1.1, damping_scale=0.5, gain_scale=0.9)
    data = [(a, b, z * 0.5, f * 1.1) for a, b, z, f in data]
    gf = sum(TWO_PI * f * (a * s + b * TWO_PI * f) / (s**2 + 2 * z * TWO_PI * f * s + (TWO_PI * f) ** 2)
             for a, b, z, f in data)
    np.testing.assert_allclose(scaled(s), 0.9e6 / (s * (s + 12.5)) * gf, rtol=1e-9)


def test_rotary_link_numbers_are_the_courseware_ones():
    assert LINK.inertia == pytest.approx(3.145e-3, rel=1e-3)
    assert LINK.stiffness == pytest.approx(1.118, rel=1e-3)
    # Quanser config_srv02.m, high gear, tachometer, ROTFLEX clamp
    assert SRV02.torque_constant == pytest.approx(7.683e-3, rel=1e-3)
    assert SRV02.back_emf_constant == pytest.approx(7.678e-3, rel=1e-3)
    assert SRV02.equivalent_inertia == pytest.approx(2.584e-3, rel=1e-3)
    assert SRV02.total_damping == pytest.approx(0.015 + 0.9 * 0.69 * 7.683e-3 * 7.678e-3 * 4900 / 2.6, rel=1e-3)


def test_rotary_link_antiresonance_is_the_clamped_3_hz_mode_and_pn_its_rigid_part():
    case = load_case("rotary_flexible_link")
    zeros = case.true_plant.zeros()
    np.testing.assert_allclose(np.abs(zeros), 6 * np.pi, rtol=1e-9)
    omega = np.logspace(-1, 2, 200)
    stiff = flexible_link_plant(stiffness_scale=1e8)(1j * omega)
    np.testing.assert_allclose(stiff, case.nominal_plant(1j * omega), rtol=1e-5)
    assert np.count_nonzero(case.true_plant.den[0][0][-1:] == 0.0) == 1


def test_joint_nominal_plant_is_the_rigid_part_of_the_elastic_plant():
    """Pn = lim_{Ks -> inf} P for the two-inertia model."""
    case = load_case("two_inertia_joint")
    omega = np.logspace(-1, 3, 200)
    stiff = elastic_joint_plant(stiffness_scale=1e8)(1j * omega)
    np.testing.assert_allclose(stiff, case.nominal_plant(1j * omega), rtol=1e-5)
    # and the elastic plant has its free rigid-body pole at s = 0 exactly
    assert np.count_nonzero(case.true_plant.den[0][0][-1:] == 0.0) == 1


def test_joint_resonance_lies_where_the_docstring_says():
    poles = load_case("two_inertia_joint").true_plant.poles()
    resonant = poles[np.abs(poles.imag) > 0]
    assert np.all((np.abs(resonant) > 110) & (np.abs(resonant) < 130))


@pytest.mark.parametrize("name, crossover, phase_margin", [
    ("hdd_nss_v1", 1600.0, 51.7), ("hdd_fpw", 1000.0, 55.6), ("rotary_flexible_link", 4.0, 74.7),
])
def test_outer_loops_cross_over_where_the_docstrings_say(name, crossover, phase_margin):
    loop = load_case(name).loop_gain(1j * crossover)
    assert abs(loop) == pytest.approx(1.0, rel=1e-12)
    assert 180 + np.degrees(np.angle(loop)) == pytest.approx(phase_margin, abs=0.1)


# ----------------------------------------------------------- record and building blocks


def test_case_record_rejects_inconsistent_data():
    case = load_case("two_inertia_joint")
    with pytest.raises(ValueError, match="9 perturbed plants but 8 labels"):
        dataclasses.replace(case, perturbation_labels=case.perturbation_labels[:-1])
    with pytest.raises(ValueError, match="delay must be finite and >= 0 s, got -1e-06"):
        dataclasses.replace(case, delay=-1e-6)
    with pytest.raises(ValueError, match="sampling_time must be None or finite and > 0 s"):
        dataclasses.replace(case, sampling_time=0.0)
    with pytest.raises(ValueError, match="performance_margin must be finite and > 0"):
        dataclasses.replace(case, performance_margin=float("nan"))
    with pytest.raises(ValueError, match="order_offsets must be non-empty and >= 0"):
        dataclasses.replace(case, order_offsets=())


def test_modal_sum_matches_its_defining_formula():
    modes = (Mode(10.0, 0.5, (0.0, 3.0)), Mode(1e5, 1e-3, (2.0, -5e4)), Mode(400.0, 0.02, (1.0, 7.0)))
    omega = np.array([0.1, 10.0, 400.0, 9.99e4, 1e5, 1e7])
    np.testing.assert_allclose(modal_sum(modes, 2.0)(1j * omega), modal_sum_response(modes, omega, 2.0),
                               rtol=1e-10)
    s = 1j * omega
    np.testing.assert_allclose(
        modal_sum_response(modes[:1], omega, 2.0), 6.0 / (s**2 + 10.0 * s + 100.0), rtol=1e-14)


def test_modal_building_blocks_reject_bad_input():
    with pytest.raises(ValueError, match="mode damping must be finite and > 0, got 0.0; an undamped"):
        Mode(1.0, 0.0, (0.0, 1.0))
    with pytest.raises(ValueError, match="mode frequency must be finite and > 0 rad/s"):
        Mode(-1.0, 0.1, (0.0, 1.0))
    with pytest.raises(ValueError, match=r"mode numerator must be \(c1, c0\)"):
        Mode(1.0, 0.1, (1.0,))
    with pytest.raises(ValueError, match="one entry per mode, got lengths 2, 1, 2"):
        hertz_modes([1.0, 2.0], [0.1], [1.0, 1.0])
    with pytest.raises(ValueError, match="modal_sum needs at least one mode"):
        modal_sum(())


def test_shapes_have_their_closed_forms():
    w = band_rise(0.2, 10.0, 1000.0, 3)
    assert abs(w(0j)) == pytest.approx(0.2, rel=1e-14)
    assert abs(w(1e12j)) == pytest.approx(0.2 * 100.0**3, rel=1e-6)
    assert abs(resonance_bump(50.0, 0.3, 0.03)(50j)) == pytest.approx(10.0, rel=1e-12)
    assert abs(resonance_bump(50.0, 0.3, 0.03)(0j)) == pytest.approx(1.0, rel=1e-14)
    assert abs(high_pass(7.0)(7j)) == pytest.approx(math.sqrt(0.5), rel=1e-14)
    plant = control.tf([3.0], [1.0, 2.0, 0.0])
    c = lead(plant, 20.0, 9.0)
    assert abs(plant(20j) * c(20j)) == pytest.approx(1.0, rel=1e-12)
    assert np.degrees(np.angle(c(20j))) == pytest.approx(np.degrees(np.arcsin(8.0 / 10.0)), rel=1e-9)
    c = pi_lead(plant, 20.0, 4.0, 5.0)
    assert abs(plant(20j) * c(20j)) == pytest.approx(1.0, rel=1e-12)
    assert c.poles().real.max() == 0.0  # the PI integrator


def test_shapes_reject_bad_input():
    with pytest.raises(ValueError, match="band_rise needs zero < pole"):
        band_rise(1.0, 10.0, 5.0, 2)
    with pytest.raises(ValueError, match="power must be an integer >= 1, got 0"):
        band_rise(1.0, 1.0, 5.0, 0)
    with pytest.raises(ValueError, match="gain must be finite and > 0"):
        band_rise(-1.0, 1.0, 5.0, 1)
    with pytest.raises(ValueError, match="numerator_damping > denominator_damping"):
        resonance_bump(10.0, 0.01, 0.1)
    with pytest.raises(ValueError, match="corner must be finite and > 0"):
        high_pass(0.0)
    with pytest.raises(ValueError, match="ratio must be finite and >= 1, got 0.5"):
        lead(control.tf([1.0], [1.0, 0.0]), 1.0, 0.5)
    with pytest.raises(ValueError, match="integral_ratio must be finite and > 0"):
        pi_lead(control.tf([1.0], [1.0, 0.0]), 1.0, 2.0, -1.0)


def test_zpk_cascade_survives_the_pairing_scipy_rejects():
    """Regression: a zero at 0 plus split repeated zeros (the HDD W_TD) made scipy's zpk2sos fail."""
    weight = load_case("hdd_nss_v1").inner_loop_problem(0).robustness
    zeros, poles = weight.zeros / 1e3, weight.poles / 1e3
    realization = zpk_cascade(zeros, poles, 2.0)
    x = 1j * np.logspace(-3, 3, 13)
    expected = np.array([2.0 * np.prod(v - zeros) / np.prod(v - poles) for v in x])
    np.testing.assert_allclose(realization.frequency_response(x)[:, 0, 0], expected, rtol=1e-8)


def test_summary_figures_agree_with_direct_computations():
    from qconvex.cases.summary import summarize

    case = load_case("hdd_fpw")
    figures = summarize(case)
    assert abs(case.loop_gain(1j * figures.crossover)) == pytest.approx(1.0, rel=1e-9)
    assert figures.crossover == pytest.approx(1000.0, rel=1e-9)
    s = 1j * OMEGA
    t0 = case.loop_gain(s) / (1 + case.loop_gain(s))
    grid_norm = np.max(np.abs(case.uncertainty_weight(s) * t0))
    assert grid_norm <= figures.precondition_norm * (1 + 1e-9)
    assert figures.precondition_norm == pytest.approx(grid_norm, rel=1e-4)
    assert figures.sensitivity_peak == pytest.approx(np.max(1 / np.abs(1 + case.loop_gain(s))), rel=1e-4)
    assert figures.plants == 27 and figures.robustness_at_zero == 0.0
    assert 1.1 < figures.coverage_margin and 1.1 < figures.robustness_margin


def test_summary_command_prints_the_table(capsys):
    from qconvex.cases.summary import main

    assert main(["--no-designs", "rotary_flexible_link", "hdd_fpw"]) == 0
    out = capsys.readouterr().out
    assert "| rotary_flexible_link | 9      | 0      | 4" in out
    assert "| hdd_fpw              | 27     | 1e-05  | 1000" in out
    assert "gamma" not in out


@pytest.mark.parametrize("name", ["hdd_nss_v1", "hdd_nss_v2"])
def test_nss_uncertainty_weight_also_covers_a_half_sample_hold_delay(name):
    """The module docstring's claim: W_T covers the set with Td + Ts/2 (ZOH stand-in)."""
    case = load_case(name)
    held = dataclasses.replace(case, delay=case.delay + case.sampling_time / 2)
    omega = resonance_grid(case)
    ratio = np.abs(case.uncertainty_weight(1j * omega)) / held.uncertainty_envelope(omega)
    assert ratio.min() > 1.15

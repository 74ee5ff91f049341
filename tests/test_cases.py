"""The built-in cases are internally consistent (DESIGN.md section 4, paper Section 2)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import InnerLoopProblem, Structure
from qconvex.cases import CASE_NAMES, load_case
from qconvex.cases.two_inertia_joint import elastic_joint_plant

OMEGA = np.logspace(-3, 6, 40001)


@pytest.fixture(scope="module", params=CASE_NAMES)
def case(request):
    return load_case(request.param)


def test_unknown_case_is_rejected():
    with pytest.raises(ValueError, match="unknown case 'nope'; choose one of"):
        load_case("nope")


def test_every_perturbed_plant_is_covered_by_the_uncertainty_weight(case):
    """(15): |P/Pn - 1| <= |W_T| on a dense grid, for every plant of the set."""
    nominal = case.nominal_plant(1j * OMEGA)
    bound = np.abs(case.uncertainty_weight(1j * OMEGA))
    for plant, label in zip(case.perturbed_plants, case.perturbation_labels):
        delta = np.abs(case.plant_response(plant, OMEGA) / nominal - 1.0)
        assert np.all(delta <= bound), label


def test_outer_loop_meets_the_precondition_of_section_2_3(case):
    """||W_T T0||_inf < 1, so E(w) > 0 can hold."""
    loop = case.loop_gain
    t0 = control.feedback(loop, 1)
    assert np.all(t0.poles().real < 0)
    norm, _ = control.linfnorm(control.minreal(case.uncertainty_weight * t0, verbose=False))
    assert norm < 1.0


def test_robustness_weight_satisfies_23_strictly(case):
    """|W_TD^-1| < E(w) = |W_T^-1 (1 + L)| - |L| on a dense grid."""
    loop = case.loop_gain(1j * OMEGA)
    e = np.abs(1 + loop) / np.abs(case.uncertainty_weight(1j * OMEGA)) - np.abs(loop)
    assert np.all(e > 0)
    assert np.all(1.0 / np.abs(case.robustness_weight(1j * OMEGA)) < e)


@pytest.mark.parametrize("q", [0, 1, 2])
def test_performance_weight_satisfies_27_strictly(case, q):
    """|W_SD / (1 + L)| < |W_C| (the ratio is sup |1/(1+L)| / margin, w-independent)."""
    sensitivity = 1.0 / (1.0 + case.loop_gain(1j * OMEGA))
    ratio = np.abs(case.sensitivity_weight(q)(1j * OMEGA) * sensitivity) / np.abs(
        case.performance_weight(q)(1j * OMEGA))
    assert np.all(ratio < 1.0)


@pytest.mark.parametrize("q", [0, 1, 2])
def test_inner_loop_problem_is_well_posed(case, q):
    problem = case.inner_loop_problem(q)
    assert isinstance(problem, InnerLoopProblem)
    assert problem.performance.integrators == q + 1
    for structure in case.structures(q):
        problem.check_structure(structure)
        assert structure.relative_degree == case.relative_degree


def test_nominal_plant_is_minimum_phase_with_the_stated_relative_degree(case):
    nominal = control.tf(case.nominal_plant)
    den = np.trim_zeros(nominal.den[0][0], "f")
    num = np.trim_zeros(nominal.num[0][0], "f")
    assert den.size - num.size == case.relative_degree
    assert np.all(nominal.zeros().real < 0)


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

"""Designing against the plant set itself: (20) with one robust-stability row per plant.

Checked against the W_T problem it generalises (one plant whose perturbation is W_T
is the W_T problem), against the plant-family check (every returned filter
stabilises every plant of its set, by the Nyquist criterion with the exact delay),
against a dense grid of every plant's row, and on sets that no filter can stabilise.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (ClosedLoopProblem, InfeasibleError, InvalidWeightError, PlantSetProblem,
                     Structure, design, evaluate, integral_weight)
from qconvex.cases import load_case

s = control.tf("s")
PN = 1 / s**2
C = (20 * s + 100) / (s / 200 + 1)
W_T = 0.05 * (s / 10 + 1) / (s / 2000 + 1)
W_SD = integral_weight(1, 1.0)
FIXED = dict(poles="binomial", bandwidth=100.0)
STRUCTURE = Structure(4, 2, 1)


def test_one_plant_whose_perturbation_is_w_t_gives_the_w_t_design():
    """P = Pn (1 + W_T): Delta = W_T, so the plant-set problem is the W_T problem (20)."""
    plant_set = PlantSetProblem(PN, C, [PN * (1 + W_T)], W_SD)
    assert plant_set.exact
    result = design(plant_set, STRUCTURE, "socp", **FIXED)
    reference = design(ClosedLoopProblem(PN, C, W_T, W_SD), STRUCTURE, "socp", **FIXED)
    # the same cone program on two grids, both verified on continuous frequency
    assert result.gamma == pytest.approx(reference.gamma, rel=1e-3)
    again = evaluate(ClosedLoopProblem(PN, C, W_T, W_SD), result.q_filter)
    assert again.gamma == pytest.approx(result.gamma, rel=1e-9)
    assert result.verified_on == "continuous frequency"


def test_the_verified_gamma_is_the_weakest_plant_row_on_a_dense_grid():
    plants = [1.3 / s**2, 0.7 / s**2, PN / (s / 400 + 1), PN * (s / 300 + 1) / (s / 250 + 1)]
    result = design(PlantSetProblem(PN, C, plants, W_SD), STRUCTURE, "socp", **FIXED)
    omega = np.logspace(-3, 6, 200_001)
    x = 1j * omega
    loop = PN(x) * C(x)
    q = result.q_filter(x)
    sensitivity = W_SD(x) * (1 - q) / (1 + loop)
    complementary = (loop + q) / (1 + loop)
    dense = []
    for plant in plants:
        row = np.abs((plant(x) / PN(x) - 1) * complementary)
        assert row.max() < 1.0
        dense.append(np.min(np.sqrt(1 - row**2) / np.abs(sensitivity)))
    # every grid value bounds the certified gamma from above, and a dense grid is tight
    assert result.gamma <= min(dense) * (1 + 1e-7)
    assert result.gamma >= min(dense) * (1 - 1e-3)
    assert result.plant_gammas[int(np.argmin(dense))] == pytest.approx(result.gamma, rel=1e-12)
    assert result.family.all_stable


def test_every_returned_filter_stabilises_every_plant_of_a_case_with_a_delay():
    """The Franklin-Powell-Workman HDD model: its perturbation set with the 10 us delay
    (grid-verified rows), every plant stable with DOB by the exact-delay Nyquist check."""
    case = load_case("hdd_fpw")
    plant_set = PlantSetProblem(case.nominal_plant, case.controller, case.perturbed_plants,
                                case.sensitivity_weight(1), delay=case.delay,
                                labels=case.perturbation_labels)
    assert not plant_set.exact
    result = design(plant_set, Structure(5, 2, 1), "socp", pole_updates=0, hinf_start=False,
                    family=dict(duration=0.05))
    assert result.verified_on.startswith("a grid of")
    assert result.gamma > 0 and max(result.robust_stability_norms) < 1.0
    assert result.family.all_stable and result.family.small_gain_holds
    # the covering W_T is above the envelope, so the plant-set design at the same
    # structure and search is at least as good on the plants' rows
    assert result.gamma >= result.grid_design.gamma * (1 - 1e-2)


def test_a_plant_no_filter_can_stabilise_is_infeasible():
    """|Delta(0)| >= 1: T(0) = 1 for every Q of (2), so (14) fails at s = 0 for every filter."""
    with pytest.raises(InfeasibleError, match=r"T\(0\) = 1 for every Q"):
        design(PlantSetProblem(PN, C, [1.1 / s**2, 2.5 / s**2], W_SD), STRUCTURE, "socp", **FIXED)


def test_an_unstable_perturbation_is_rejected():
    """P has an unstable pole Pn lacks: Delta is unstable and (14) says nothing."""
    with pytest.raises(InvalidWeightError, match=r"small-gain condition \(14\) needs every perturbation"):
        PlantSetProblem(PN, C, [1 / (s**2 * (s - 5))], W_SD)


def test_input_errors():
    with pytest.raises(ValueError, match="at least one plant"):
        PlantSetProblem(PN, C, [], W_SD)
    with pytest.raises(ValueError, match="one label per plant"):
        PlantSetProblem(PN, C, [PN], W_SD, labels=["a", "b"])
    with pytest.raises(ValueError, match="delay must be finite"):
        PlantSetProblem(PN, C, [PN], W_SD, delay=-1.0)
    with pytest.raises(ValueError, match="does not solve \\(20\\) on a grid"):
        design(PlantSetProblem(PN, C, [PN], W_SD), Structure(3, 2, 1), "binomial")


def test_evaluate_reads_a_plant_set_problem():
    """qconvex.evaluate hands a PlantSetProblem to its evaluator: the rows of a filter
    designed for W_T, on the plants that W_T covers, are at least the W_T figure."""
    plants = [1.02 / s**2, 0.98 / s**2]
    plant_set = PlantSetProblem(PN, C, plants, W_SD)
    covering = design(ClosedLoopProblem(PN, C, W_T, W_SD), STRUCTURE, "socp", **FIXED)
    evaluation = evaluate(plant_set, covering.q_filter)
    assert evaluation.verified_on == "continuous frequency" and len(evaluation.plant_gammas) == 2
    # |Delta_i| = 0.02 <= |W_T| everywhere: each row is easier than the W_T row
    assert evaluation.gamma >= covering.gamma * (1 - 1e-9)

"""Tests of the grid-free LMI route (method="lmi")."""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (
    InnerLoopProblem,
    InvalidWeightError,
    Structure,
    design,
    evaluate,
    family_denominator,
    frequency_data_weight,
    integral_weight,
    makeweight,
)
from qconvex.convex.frequency_data import affine_rows
from qconvex.convex.lmi import affine_realization
from qconvex.convex.parametrization import ScaledFilter
from qconvex.norms import hinf_norm

ROBUSTNESS = makeweight(0.01, 50.0, 3.0, order=2)


@pytest.mark.parametrize("q, improper", [(0, False), (1, False), (1, True)])
def test_affine_realization_matches_frequency_rows(q: int, improper: bool) -> None:
    structure = Structure(5, 2, q)
    robustness = control.tf([0.02, 0.01], [1.0]) if improper else ROBUSTNESS  # W_TD ~ s
    problem = InnerLoopProblem(integral_weight(q, 1.0), robustness)
    _check_affine_realization(problem, structure)


@pytest.mark.parametrize("regularisation", [1e-3, 1e-6])
def test_affine_realization_with_a_regularised_weight(regularisation: float) -> None:
    """(8) with small lambda: the realisation's norm is the rows' peak on a dense grid.

    Regression: with the zeros of 1 - Q at s = 0 realised next to the filter instead
    of with the weight's poles at -lambda, the performance row's H-infinity norm came
    out 200.9 instead of 1.6e-4 for lambda = 1e-6 (the SDP saw a wrong system).
    """
    from qconvex import makeweight
    from qconvex.realization import Realization

    problem = InnerLoopProblem(integral_weight(2, 1.0, regularisation=regularisation),
                               makeweight(0.01, 50.0, 3.0, order=2))
    structure = Structure(5, 2, 2)
    _check_affine_realization(problem, structure)
    denominator = ScaledFilter.from_denominator(family_denominator("binomial", 5, 40.0), structure)
    omega = np.logspace(-6, 5, 20001)
    rows = affine_rows(problem, denominator, omega)
    transform = rows.conditioning_transform()
    y = np.linspace(-0.5, 0.7, structure.free_coefficients)
    u, v, _ = rows.transformed(transform).values(y)
    stacked = affine_realization(problem, denominator, transform).realization(y, 1.0)
    for row, values in ((0, u), (1, v)):
        single = Realization(stacked.a, stacked.b, stacked.c[row:row + 1], stacked.d[row:row + 1])
        assert hinf_norm(single).value == pytest.approx(np.abs(values).max(), rel=1e-6)


def _check_affine_realization(problem: InnerLoopProblem, structure: Structure) -> None:
    denominator = ScaledFilter.from_denominator(family_denominator("butterworth", 5, 30.0), structure)
    omega = np.logspace(-1, 4, 50)
    transform = affine_rows(problem, denominator, omega).conditioning_transform()
    system = affine_realization(problem, denominator, transform)
    rows = affine_rows(problem, denominator, omega).transformed(transform)
    y = np.linspace(-0.5, 0.7, structure.free_coefficients)
    gamma = 3.0
    response = system.realization(y, gamma).frequency_response(1j * omega / denominator.frequency_scale)
    u, v, _ = rows.values(y)
    assert np.allclose(response[:, 0, 0], gamma * u, rtol=1e-9, atol=1e-12)
    assert np.allclose(response[:, 1, 0], v, rtol=1e-9, atol=1e-12)


def test_lmi_norm_is_the_stacked_norm_of_the_evaluator() -> None:
    structure = Structure(4, 2, 1)
    problem = InnerLoopProblem(integral_weight(1, 1.0), ROBUSTNESS)
    result = design(problem, structure, method="lmi", poles="binomial", bandwidth=20.0)
    gamma = result.gamma
    denominator = ScaledFilter.from_denominator(result.coefficients.denominator, structure,
                                                result.coefficients.numerator[2:])
    zero = ScaledFilter.from_denominator(result.coefficients.denominator, structure)
    system = affine_realization(problem, zero, np.eye(structure.free_coefficients))
    norm = hinf_norm(system.realization(denominator.free_numerator, gamma)).value
    assert norm == pytest.approx(1.0, abs=1e-6)
    assert evaluate(problem, result.q_filter).gamma == gamma


def test_lmi_warm_start_never_loses_to_the_socp() -> None:
    structure = Structure(5, 2, 1)
    problem = InnerLoopProblem(integral_weight(1, 1.0), ROBUSTNESS)
    socp = design(problem, structure, method="socp", poles="bessel", bandwidth=40.0)
    lmi = design(problem, structure, method="lmi", poles="bessel", bandwidth=40.0)
    assert lmi.gamma >= socp.gamma * (1 - 1e-9)
    assert lmi.details.cone_form == "lmi"
    assert lmi.details.grid_size == 0


def test_lmi_rejects_frequency_data() -> None:
    omega = np.logspace(-2, 4, 100)
    problem = InnerLoopProblem(
        frequency_data_weight(omega, 1.0 / (1j * omega + 0.01)),
        frequency_data_weight(omega, control.frequency_response(ROBUSTNESS, omega).complex.ravel()),
    )
    with pytest.raises(InvalidWeightError, match="needs rational weights"):
        design(problem, Structure(3, 2, 0), method="lmi", poles="binomial", bandwidth=20.0)


def test_lmi_rejects_separate_cone_form() -> None:
    problem = InnerLoopProblem(integral_weight(0, 1.0), ROBUSTNESS)
    with pytest.raises(ValueError, match="stacked norm of \\(29\\) only"):
        design(problem, Structure(3, 2, 0), method="lmi", cone_form="separate")


def test_lmi_with_a_regularised_integral_weight_matches_the_socp() -> None:
    """(8) with a small lambda: the zeros of 1 - Q at s = 0 must sit with the weight's
    slow poles in the realisation, otherwise the SDP sees a wrong system."""
    from qconvex import integral_weight, makeweight

    problem = InnerLoopProblem(integral_weight(2, 1.0, regularisation=1e-6),
                               makeweight(0.01, 50.0, 3.0, order=2))
    structure = Structure(5, 2, 2)
    options = dict(poles="binomial", bandwidth=30.0)
    socp = design(problem, structure, method="socp", **options)
    lmi = design(problem, structure, method="lmi", **options)
    assert lmi.gamma == pytest.approx(socp.gamma, rel=2e-3)

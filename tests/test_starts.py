"""Extra starts of the pole search and the order-(n - 1) warm start: monotone in n.

A filter of Omega(n - 1, k, q) embedded with a cancelling pole-zero pair is the same
transfer function in Omega(n, k, q), so a design of order n started from it is never
below its verified gamma (up to the evaluator's tolerance, 1e-8 relative).
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (
    ClosedLoopProblem,
    InnerLoopProblem,
    InvalidStructureError,
    Structure,
    design,
    design_orders,
    evaluate,
    integral_weight,
    make_q_filter,
    makeweight,
)
from qconvex.cases import load_case
from qconvex.convex.starts import embedded_filter, given_start
from qconvex.evaluation import GAMMA_TOLERANCE

ROBUSTNESS = makeweight(0.01, 50.0, 3.0, order=2)
#: Monotonicity holds to the evaluator's certified accuracy.
MONOTONE = 10 * GAMMA_TOLERANCE


def problem_for(q: int) -> InnerLoopProblem:
    return InnerLoopProblem(integral_weight(q, 1.0), ROBUSTNESS)


@pytest.mark.parametrize("q, m, n", [(0, 3, 4), (1, 4, 6), (2, 5, 6)])
def test_embedded_filter_is_the_same_transfer_function(q: int, m: int, n: int) -> None:
    low = design(problem_for(q), Structure(m, 2, q), method="socp", poles="binomial",
                 bandwidth=10.0).coefficients
    high = embedded_filter(low, Structure(n, 2, q))
    assert (high.order, high.relative_degree) == (n, 2)
    # a_i = b_i bit for bit for i <= q
    assert np.array_equal(high.numerator[: q + 1], high.denominator[: q + 1])
    assert high.internal_model_order >= q
    omega = np.logspace(-3, 4, 400)
    np.testing.assert_allclose(high.response(omega), low.response(omega), rtol=1e-12, atol=0)
    # the same figure on (29), certified on two realisations
    assert evaluate(problem_for(q), high).gamma == pytest.approx(
        evaluate(problem_for(q), low).gamma, rel=MONOTONE)


def test_filters_outside_the_closure_give_their_poles_only() -> None:
    low = make_q_filter([1.0, 3.0, 3.0, 1.0], [], Structure(3, 3, 0))   # k = 3
    assert embedded_filter(low, Structure(4, 2, 0)) is None
    start = given_start(low, Structure(4, 2, 0), 1)
    assert start.filter is None and start.poles.size == 4
    assert np.all(start.poles.real < 0)
    with pytest.raises(InvalidStructureError, match="not finite and stable"):
        given_start([1.0, -2.0], Structure(2, 2, 0), 1)


def test_extra_start_filter_of_lower_order_is_never_lost() -> None:
    problem = problem_for(1)
    # without the H-infinity start, whose full-order filter would win at n = 5
    low = design(problem, Structure(4, 2, 1), method="socp", hinf_start=False)
    high = design(problem, Structure(5, 2, 1), method="socp", extra_starts=[low], hinf_start=False)
    assert high.gamma >= low.gamma * (1 - MONOTONE)
    assert any(label.startswith("extra start 1") for label in high.details.start_sources) \
        or high.details.pole_source.startswith("extra start")
    # the same inputs, the same filter bit for bit
    again = design(problem, Structure(5, 2, 1), method="socp", extra_starts=[low], hinf_start=False)
    assert np.array_equal(again.coefficients.numerator, high.coefficients.numerator)
    assert np.array_equal(again.coefficients.denominator, high.coefficients.denominator)
    assert again.gamma == high.gamma


def test_extra_start_poles_are_ranked_with_the_other_starts() -> None:
    problem = problem_for(1)
    structure = Structure(5, 2, 1)
    best = design(problem, structure, method="socp")
    # no pole search: the given poles compete as a fixed-pole start only
    fixed = design(problem, structure, method="socp", poles=best.details.poles)
    kept = design(problem, structure, method="socp", pole_updates=0,
                  extra_starts=[best.details.poles])
    assert kept.gamma >= fixed.gamma * (1 - 1e-3)


def test_extra_starts_need_searched_poles() -> None:
    with pytest.raises(ValueError, match="extra_starts"):
        design(problem_for(0), Structure(3, 2, 0), method="socp", poles=[-1.0, -2.0, -3.0],
               extra_starts=[[-1.0, -2.0, -4.0]])
    with pytest.raises(ValueError, match="sequence of starts"):
        design(problem_for(0), Structure(3, 2, 0), method="socp",
               extra_starts=control.tf([1.0], [1.0, 2.0, 1.0]))


def test_design_orders_is_monotone_where_the_plain_search_is_not() -> None:
    """rotary_flexible_link, q = 0: the plain default dropped from n = 5 to n = 6."""
    problem = load_case("rotary_flexible_link").inner_loop_problem(0)
    orders = [4, 5, 6]
    designs = design_orders(problem, orders, 2, 0)
    gammas = [d.gamma for d in designs]
    for low, high in zip(gammas, gammas[1:]):
        assert high >= low * (1 - MONOTONE), gammas
    assert [d.structure.order for d in designs] == orders


def test_design_orders_on_the_closed_loop_rows() -> None:
    """The direct SOCP of (20) runs the same pole search: monotone there too."""
    joint = load_case("two_inertia_joint")
    problem = ClosedLoopProblem(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                joint.sensitivity_weight(1))
    designs = design_orders(problem, [3, 4, 5], 2, 1)
    gammas = [d.gamma for d in designs]
    for low, high in zip(gammas, gammas[1:]):
        assert high >= low * (1 - MONOTONE), gammas


def test_design_orders_rejects_unsorted_orders() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        design_orders(problem_for(0), [4, 3], 2, 0)

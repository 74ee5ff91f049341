"""The H-infinity route (paper Section 1): verified gamma, exact structure, limits, errors.

Every number is checked against an independent computation: the exact evaluator,
a closed form, SLICOT's own synthesis (python-control ``hinfsyn``), or the
classical filters tuned by the core.
"""

from __future__ import annotations

import time
import warnings

import control
import numpy as np
import pytest

from qconvex import (HinfLimit, InfeasibleError, InnerLoopProblem, InvalidStructureError,
                     InvalidWeightError, SolverError, Status, Structure, TimeLimitError, design,
                     design_from_json, evaluate, frequency_data_weight, hinf_limit,
                     integral_weight, makeweight)
from qconvex.cases import load_case
from qconvex.hinf.synthesis import REGULARISATION_RATIO
from qconvex.evaluation import GAMMA_TOLERANCE
from qconvex.qfilter import FilterCoefficients

S = control.tf("s")


@pytest.fixture(scope="module")
def joint():
    return load_case("two_inertia_joint")


@pytest.fixture(scope="module")
def joint_designs(joint):
    """Full-order designs of the built-in joint (k = 2) for q = 0, 1, 2."""
    return {q: design(joint.inner_loop_problem(q), Structure(2 + q, 2, q), method="hinf")
            for q in (0, 1, 2)}


def _simple_problem(q: int) -> InnerLoopProblem:
    """DESIGN.md-like weights (crossovers off the decade grid)."""
    return InnerLoopProblem(integral_weight(q, 7.0), makeweight(0.01, 150.0, 5.0))


@pytest.mark.parametrize("q", [0, 1, 2])
def test_every_returned_filter_passes_the_evaluator(joint, joint_designs, q):
    """design.gamma is evaluate's figure, re-computed here from the returned TF."""
    result = joint_designs[q]
    again = evaluate(joint.inner_loop_problem(q), result.q_filter)
    assert again.feasible and again.stable
    assert again.gamma == pytest.approx(result.gamma, rel=1e-9)
    assert result.gamma > 0.0


@pytest.mark.parametrize("q", [0, 1, 2])
def test_structure_is_exact_and_order_is_the_full_order(joint_designs, q):
    """k exactly 2, a_i = b_i bit for bit for i <= q; order = generalised plant order."""
    result = joint_designs[q]
    coefficients = result.coefficients
    assert coefficients.relative_degree == 2
    assert np.array_equal(coefficients.numerator[:q + 1], coefficients.denominator[:q + 1])
    assert coefficients.internal_model_order >= q
    assert coefficients.order == result.details.full_order == result.details.generalized_plant_order
    assert result.details.returned_order == coefficients.order


@pytest.mark.parametrize("q", [0, 1, 2])
def test_verified_gamma_approaches_the_riccati_claim(joint_designs, q):
    """verified <= claimed <= certified upper, and the gaps are small."""
    result = joint_designs[q]
    claimed, upper = result.claimed_gamma, result.bracket.upper
    assert result.gamma <= upper
    assert claimed <= upper
    assert result.gamma >= (1.0 - 1e-3) * claimed
    # W_TD is improper by k: no control-effort row, so the synthesis problem is the
    # relaxed one; the claim is below the certified bound only by the bisection and
    # the uncertain verdicts next to the optimum (measured: 1.1e-6 relative for q = 2)
    assert result.details.control_effort == 0.0
    assert claimed >= (1.0 - 1e-5) * upper


def test_internal_model_change_is_reported(joint_designs):
    """(10) moves q + 1 zeros of 1 - Q (near -lambda, rounding-limited) to s = 0."""
    details = joint_designs[2].details
    assert len(details.moved_zeros) == 3
    assert max(abs(z) for z in details.moved_zeros) < 1e-2
    assert details.internal_model_change == pytest.approx(
        details.full_order_gamma / details.synthesis_gamma - 1.0)
    assert abs(details.internal_model_change) < 1e-3


def test_default_regularisation_follows_the_lowest_corner(joint_designs, joint):
    corners = joint.inner_loop_problem(0).characteristic_frequencies()
    assert joint_designs[0].details.regularisation == pytest.approx(REGULARISATION_RATIO * corners[0])


def test_known_analytic_optimum():
    """W_C = a/s, W_TD = c s, k = 1: the optimum is gamma* = 1/(a c).

    Q_tau = 1/(tau s + 1), tau > c, reaches gamma = 1/(a tau) exactly: |W_TD Q| < c/tau
    < 1 and gamma^2 a^2 tau^2 <= 1 + (tau^2 - c^2) w^2 holds for all w iff
    gamma a tau <= 1.  Letting tau -> c gives gamma* >= 1/(a c); at tau = c the
    stacked magnitude is 1 at every frequency (an equalising solution, which is what
    the optimum of this two-block problem looks like), and the Riccati bound agrees.
    """
    a, c = 2.0, 0.05
    problem = InnerLoopProblem(a / S, c * S)
    tau = 1.01 * c
    closed_form = evaluate(problem, FilterCoefficients([1.0], [1.0, tau]))
    assert closed_form.gamma == pytest.approx(1.0 / (a * tau), rel=1e-6)
    limit = hinf_limit(problem, relative_degree=1)
    optimum = 1.0 / (a * c)
    assert limit.gamma == pytest.approx(optimum, rel=2e-4)
    assert limit.gamma <= optimum
    assert limit.upper_certified
    assert optimum <= limit.upper <= optimum * (1.0 + 1e-5)
    # W_TD improper by k = 1: the pseudo plant has relative degree k and the
    # non-central controller supplies the relative degree exactly
    assert not limit.design.details.central_controller
    assert limit.design.coefficients.relative_degree == 1


def test_agrees_with_python_control_hinfsyn():
    """At a fixed performance scale the minimal closed-loop norm equals SLICOT's.

    python-control's ``augw`` builds [w1 S; w2 K S; w3 T] for the pseudo plant P~;
    ``hinfsyn`` (SLICOT SB10AD) returns its optimal norm.  The same plant is our
    generalised plant of (6) with rows gamma W_C, eps, W_TD; the smallest level L
    our Riccati test accepts for the plant scaled by 1/L must be that norm.
    """
    import dataclasses
    import math

    from qconvex.hinf.generalized_plant import build_generalized_plant
    from qconvex.hinf.pseudo_plant import default_pseudo_plant
    from qconvex.hinf.riccati import riccati_test

    wc, wtd = integral_weight(0, 7.0, 0.5), makeweight(0.01, 150.0, 5.0)
    pseudo, eps, scale = default_pseudo_plant(1, 40.0), 1e-2, 5.0
    plant = build_generalized_plant(InnerLoopProblem(wc, wtd), pseudo, 40.0, None, eps)
    with warnings.catch_warnings():  # python-control 0.10: augw calls the deprecated connect()
        warnings.simplefilter("ignore", FutureWarning)
        augmented = control.augw(pseudo.system, scale * wc, control.tf([eps], [1.0]), wtd)
    _, _, slicot_norm, _ = control.hinfsyn(augmented, 1, 1)

    def accepted(level: float) -> bool:
        m = plant.matrices(scale)
        return riccati_test(dataclasses.replace(m, c1=m.c1 / level, d11=m.d11 / level,
                                                d12=m.d12 / level)).feasible

    low, high = 1e-3, 1e3
    for _ in range(70):
        middle = math.sqrt(low * high)
        low, high = (low, middle) if accepted(middle) else (middle, high)
    assert high == pytest.approx(slicot_norm, rel=1e-6)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_relative_degrees_on_a_simple_problem(k):
    """k = 1 (P~ = 1), 2 and 3 (effort row): exact k, verified within 0.2 % of the claim."""
    problem = InnerLoopProblem(integral_weight(1, 7.0), makeweight(0.01, 150.0, 5.0, order=2 if k == 3 else 1))
    result = design(problem, Structure(k + 1, k, 1), method="hinf")
    assert result.coefficients.relative_degree == k
    assert result.details.pseudo_plant_relative_degree == k - 1
    assert result.gamma >= (1.0 - 2e-3) * result.claimed_gamma
    assert result.gamma <= result.bracket.upper


def _improper_by_k_problem(q: int) -> InnerLoopProblem:
    """W_TD = makeweight(0.01, 15, 5) (1 + s/2000)^2, improper by k = 2 (as the joint's).

    W_TD P~ is biproper, so there is no control-effort row, and (A, B2, C1, D12) has
    near-invariant zeros at the zeros -2000 of W_TD, where the W_C row is tiny: X >= 0
    has a near-kernel (eigenvalues ~1e-17 ||X||) at every gamma.
    """
    return InnerLoopProblem(integral_weight(q, 1.0), makeweight(0.01, 15.0, 5.0) * (1 + S / 2000) ** 2)


@pytest.mark.parametrize("q", [1, 2])
def test_w_td_improper_by_k_with_internal_model(q):
    """Regression: the Riccati test took the near-kernel of X for the optimum and
    rejected every gamma (InfeasibleError).  The claim must agree with a second
    synthesis whose tiny effort row lifts the near-kernel."""
    problem, structure = _improper_by_k_problem(q), Structure(2 + q, 2, q)
    result = design(problem, structure, method="hinf")
    details = result.details
    assert details.control_effort == 0.0 and not details.central_controller
    assert details.pseudo_plant_relative_degree == 2
    coefficients = result.coefficients
    assert coefficients.relative_degree == 2
    assert np.array_equal(coefficients.numerator[:q + 1], coefficients.denominator[:q + 1])
    assert (1.0 - 2e-3) * result.claimed_gamma <= result.gamma <= result.bracket.upper
    with_effort = design(problem, structure, method="hinf", control_effort=1e-5)
    assert with_effort.details.control_effort == 1e-5
    assert with_effort.claimed_gamma == pytest.approx(result.claimed_gamma, rel=1e-5)
    assert with_effort.gamma == pytest.approx(result.gamma, rel=1e-4)


def test_certified_bound_survives_uncertain_verdicts_at_the_optimum(joint, joint_designs):
    """With eps = 1e-5 the claim lands in the band of uncertain verdicts of the relaxed
    problem; the boundary search steps above it until a rejection is certain."""
    default = joint_designs[2]
    result = design(joint.inner_loop_problem(2), Structure(4, 2, 2), method="hinf",
                    control_effort=1e-5)
    assert result.details.relaxed_upper is not None
    assert result.gamma <= result.claimed_gamma <= result.bracket.upper
    assert result.bracket.upper == pytest.approx(default.bracket.upper, rel=1e-5)


def test_pseudo_plant_pole_does_not_change_the_optimum():
    """Q ranges over P~ RH-infinity whatever p: the optimum moves only through eps."""
    problem = _simple_problem(1)
    structure = Structure(3, 2, 1)
    gammas = [design(problem, structure, method="hinf", pseudo_plant_pole=p).gamma
              for p in (5.0, 50.0, 500.0)]
    assert max(gammas) / min(gammas) - 1.0 < 2e-3
    user = design(problem, structure, method="hinf", pseudo_plant=1 / (S / 50.0 + 1))
    assert user.gamma == pytest.approx(gammas[1], rel=1e-6)


def test_smaller_control_effort_moves_the_claim_towards_the_certified_bound():
    """The effort row is a weight eps |P~^-1| on |Q|: the claim increases as eps -> 0."""
    problem = _simple_problem(0)
    structure = Structure(2, 2, 0)
    claims = [design(problem, structure, method="hinf", control_effort=eps).claimed_gamma
              for eps in (1e-2, 1e-3, 1e-4)]
    upper = design(problem, structure, method="hinf").bracket.upper
    assert claims[0] < claims[1] < claims[2] <= upper


def test_reduced_order_filter_keeps_k_and_q_and_beats_the_classical_filter(joint):
    problem = joint.inner_loop_problem(1)
    classical = design(problem, Structure(3, 2, 1), method="butterworth")
    reduced = design(problem, Structure(4, 2, 1), method="hinf", reduce_order=True)
    coefficients = reduced.coefficients
    assert (coefficients.order, coefficients.relative_degree) == (4, 2)
    assert np.array_equal(coefficients.numerator[:2], coefficients.denominator[:2])
    assert reduced.gamma == pytest.approx(evaluate(problem, reduced.q_filter).gamma, rel=1e-9)
    assert classical.gamma <= reduced.gamma <= reduced.details.full_order_gamma
    assert reduced.details.full_order == reduced.details.generalized_plant_order > 4
    assert reduced.details.returned_order == 4


def test_reduce_order_at_the_full_order_returns_the_full_filter(joint_designs, joint):
    full = joint_designs[0]
    same = design(joint.inner_loop_problem(0), Structure(full.coefficients.order, 2, 0),
                  method="hinf", reduce_order=True)
    assert same.gamma == full.gamma


@pytest.mark.parametrize("extra", [1, 3])
def test_reduce_order_above_the_full_order_raises_the_order(joint, joint_designs, extra):
    """n above the full order: the full-order Q with n - n_f cancelling pole-zero pairs
    (or a refitted numerator for that denominator), never below the full-order gamma."""
    full = joint_designs[0]
    n = full.coefficients.order + extra
    raised = design(joint.inner_loop_problem(0), Structure(n, 2, 0), method="hinf", reduce_order=True)
    coefficients = raised.coefficients
    assert (coefficients.order, coefficients.relative_degree, coefficients.internal_model_order) == (n, 2, 0)
    assert raised.details.returned_order == n and raised.details.full_order == full.coefficients.order
    # the evaluator's bracket is GAMMA_TOLERANCE wide: the embedding is the same filter
    assert raised.gamma >= full.gamma * (1 - GAMMA_TOLERANCE)
    assert raised.gamma <= raised.bracket.upper


def test_regularised_filter_on_a_regularised_weight():
    """internal_model='regularised' returns the Q of (8) as synthesised, q not honoured."""
    problem = InnerLoopProblem(integral_weight(1, 7.0, 1e-2), makeweight(0.01, 150.0, 5.0))
    result = design(problem, Structure(3, 1, 1), method="hinf", internal_model="regularised")
    assert result.evaluation.internal_model_order < 1
    assert result.gamma >= (1.0 - 1e-3) * result.claimed_gamma
    exact = design(problem, Structure(3, 1, 1), method="hinf")
    assert exact.coefficients.internal_model_order >= 1
    # (10) changes the filter (here, W_C without exact integrators, after the synthesis
    # gave W_C its integral factors); the change is reported
    assert exact.coefficients.order != result.coefficients.order or not np.array_equal(
        exact.coefficients.denominator, result.coefficients.denominator)
    assert exact.details.internal_model_change == exact.gamma / exact.details.synthesis_gamma - 1.0


def test_regularised_filter_against_exact_integrators_has_gamma_zero(joint):
    with pytest.raises(SolverError, match="1 - Q has only 0 zeros at s = 0"):
        design(joint.inner_loop_problem(0), Structure(2, 2, 0), method="hinf",
               internal_model="regularised")


def test_hinf_limit_contract(joint, joint_designs):
    limit = hinf_limit(joint.inner_loop_problem(1), 2)
    assert isinstance(limit, HinfLimit)
    assert limit.gamma == limit.design.gamma == pytest.approx(joint_designs[1].gamma, rel=1e-12)
    assert limit.claimed_gamma == limit.design.claimed_gamma
    assert limit.upper_certified and limit.gamma <= limit.upper
    assert limit.internal_model_order == 1 and limit.relative_degree == 2
    assert 0.0 <= limit.gap < 1e-3
    assert "certified" in limit.summary()
    with pytest.raises(TypeError, match="reduce_order is not an option"):
        hinf_limit(joint.inner_loop_problem(1), 2, reduce_order=True)


def test_design_round_trips_through_json(joint_designs):
    result = joint_designs[1]
    again = design_from_json(result.to_json())
    assert again.details == result.details
    assert again.gamma == result.gamma


def test_iteration_limit_returns_the_best_verified_filter():
    result = design(_simple_problem(0), Structure(1, 1, 0), method="hinf", max_iterations=3)
    assert result.status is Status.ITERATION_LIMIT
    assert result.gamma > 0.0 and result.gamma <= result.bracket.upper


def test_time_limit_returns_quickly_with_the_status():
    start = time.perf_counter()
    with pytest.raises(TimeLimitError, match="time limit") as caught:
        design(_simple_problem(2), Structure(3, 1, 2), method="hinf", time_limit=1e-6)
    assert time.perf_counter() - start < 2.0
    assert caught.value.status is Status.TIME_LIMIT


@pytest.mark.parametrize("weight_c, structure", [
    (makeweight(100.0, 7.0, 0.5), Structure(3, 1, 2)),      # low-pass, biproper: no integrator
    (makeweight(100.0, 7.0, 0.5), Structure(2, 1, 0)),
    (integral_weight(0, 7.0), Structure(4, 1, 2)),          # one integrator of the three needed
])
def test_w_c_with_too_few_integrators_gets_them_for_the_synthesis(weight_c, structure):
    """(10) needs q + 1 integral factors in W_C: the synthesis adds the missing ones as
    (s + mu) / s; the filter is verified, and the bound certified, on the user's W_C,
    and the bound holds for an independent design (the fixed-order SOCP)."""
    problem = InnerLoopProblem(weight_c, makeweight(0.01, 150.0, 5.0))
    result = design(problem, structure, method="hinf")
    coefficients = result.coefficients
    assert coefficients.relative_degree == structure.relative_degree
    assert coefficients.internal_model_order == structure.internal_model_order
    assert result.details.regularisation is not None
    k, q = structure.relative_degree, structure.internal_model_order
    socp = design(problem, Structure(k + q + 2, k, q), method="socp")
    assert max(result.gamma, socp.gamma) <= result.bracket.upper
    assert result.gamma >= 0.95 * socp.gamma   # the full-order filter is the better one (measured 1.0)


def test_infeasible_robustness_bound_is_reported():
    problem = InnerLoopProblem(integral_weight(0, 7.0), 1.5 * (S + 3) / (S + 1))
    with pytest.raises(InfeasibleError, match=r"\|W_TD\(0\)\|"):
        design(problem, Structure(1, 1, 0), method="hinf")


def test_rejected_bracket_reports_the_lowest_gamma_tried():
    """From (1e6, 1e8) two steps of 10 reach 1e4, still above the optimum (about 17)."""
    with pytest.raises(InfeasibleError, match=r"rejected every gamma down to 1e\+04") as caught:
        design(_simple_problem(0), Structure(1, 1, 0), method="hinf", max_bracket_steps=2,
               gamma_bracket=(1e6, 1e8))
    assert caught.value.status is Status.INFEASIBLE


def test_frequency_data_weights_are_rejected():
    omega = np.logspace(-1, 3, 50)
    data = frequency_data_weight(omega, makeweight(0.01, 150.0, 5.0)(1j * omega))
    with pytest.raises(InvalidWeightError, match="needs rational weights"):
        design(InnerLoopProblem(integral_weight(0, 7.0), data), Structure(1, 1, 0), method="hinf")


def test_zero_control_effort_with_a_strictly_proper_w_td_p_is_rejected():
    with pytest.raises(InvalidStructureError, match="D12 is rank deficient"):
        design(_simple_problem(0), Structure(2, 2, 0), method="hinf", control_effort=0.0)


@pytest.mark.parametrize("plant, message", [
    (1 / (S / 50.0 + 1) ** 3, "relative degree 3"),
    (1 / (S - 1.0), "Re >= 0"),
    ((S - 5.0) / (S + 1.0) ** 2, "minimum"),
])
def test_bad_pseudo_plants_are_rejected(plant, message):
    with pytest.raises(InvalidStructureError, match=message):
        design(_simple_problem(0), Structure(2, 2, 0), method="hinf", pseudo_plant=plant)


@pytest.mark.parametrize("options, error, message", [
    ({"internal_model": "exact"}, ValueError, "internal_model must be one of"),
    ({"reduce_order": True, "internal_model": "regularised"}, ValueError, "reduce_order=True needs"),
    ({"backoff": 2.0}, ValueError, "backoff must be in"),
    ({"bracket_factor": 1.0}, ValueError, "bracket_factor must be > 1"),
    ({"max_iterations": 0}, ValueError, "max_iterations must be an integer"),
    ({"regularisation": -1.0}, ValueError, "regularisation must be a finite number > 0"),
    ({"gamma_bracket": (5.0, 1.0)}, ValueError, "0 < low < high"),
    ({"pseudo_plant_pole": 10.0, "pseudo_plant": 1 / (S + 1)}, ValueError, "not both"),
    ({"nonsense": 1}, TypeError, "unknown option"),
])
def test_option_errors(options, error, message):
    with pytest.raises(error, match=message):
        design(_simple_problem(0), Structure(2, 2, 0), method="hinf", **options)


def test_gamma_bracket_is_only_a_starting_guess():
    problem = _simple_problem(0)
    free = design(problem, Structure(1, 1, 0), method="hinf")
    guided = design(problem, Structure(1, 1, 0), method="hinf", gamma_bracket=(1e-3, 2e-3))
    assert guided.claimed_gamma == pytest.approx(free.claimed_gamma, rel=1e-6)


def test_a_reduction_cut_by_the_time_limit_is_a_time_limit_error(joint, monkeypatch):
    """The thorough property profile on a loaded machine: with time_limit = 0.5 s the
    deadline expired inside the reduction's scan before any candidate, and the route
    said SolverError ("no reduced candidate meets ...") instead of the time limit."""
    import qconvex.hinf.reduction as reduction
    from qconvex.limits import DeadlineExpired

    def expired(*args, **kwargs):
        raise DeadlineExpired("time limit of 0.5 s reached")

    monkeypatch.setattr(reduction, "fit_numerator", expired)
    with pytest.raises(TimeLimitError, match="ended the order reduction") as caught:
        design(joint.inner_loop_problem(0), Structure(4, 2, 0), method="hinf", reduce_order=True)
    assert caught.value.status is Status.TIME_LIMIT and caught.value.bracket.lower > 0

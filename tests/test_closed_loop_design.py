"""Designing Q for the closed-loop problem (20): direct SOCP, the route through (29), data.

The case is the built-in two-inertia joint with q = 1 (W_SD = 1/s^2): Pn = rigid
body, C = filtered PD, W_T covering the elastic plants with a 0.2 ms delay.  The
paper's claims are checked numerically:

* sufficiency: a Q with gamma_29 > 0 on the derived weights satisfies (16) and (19)
  with gamma_29 (the paper's statement, through (22)-(28));
* the direct SOCP of (20) reaches a gamma of (20) at least that of the route
  through (29), with the same fixed poles (it optimises (20) itself over the same
  numerators) and with the default pole search;
* frequency-response data sampled from the model give the model's design.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (
    ClosedLoopDesign,
    ClosedLoopProblem,
    Design,
    InfeasibleError,
    InnerLoopProblem,
    InvalidWeightError,
    Structure,
    check_performance_weight,
    check_robustness_weight,
    design,
    evaluate,
    frequency_data_weight,
    gridded_gamma,
    hinf_limit,
    integral_weight,
    makeweight,
    robust_stability_norm,
)
from qconvex.cases import load_case
from qconvex.routes.socp import SocpDetails
from closed_loop_oracle import dense_gamma_20

Q_ORDER = 1
STRUCTURE = Structure(4, 2, 1)
FIXED = dict(poles="binomial", bandwidth=20.0)
DATA_GRID = np.logspace(-3, 6, 1500)


@pytest.fixture(scope="module")
def joint():
    return load_case("two_inertia_joint")


@pytest.fixture(scope="module")
def problem(joint):
    return ClosedLoopProblem(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                             joint.sensitivity_weight(Q_ORDER))


@pytest.fixture(scope="module")
def derived(problem):
    return problem.derive_weights(robustness_order=3)


@pytest.fixture(scope="module")
def sufficient_fixed(problem, derived):
    return design(problem, STRUCTURE, "socp", formulation="sufficient", weights=derived, **FIXED)


@pytest.fixture(scope="module")
def direct_fixed(problem):
    return design(problem, STRUCTURE, "socp", **FIXED)


def test_derived_weights_of_the_joint_satisfy_23_and_27(joint, problem, derived):
    """Certified on continuous frequency (weight_fitting) and, independently, on a dense
    grid with the closed-loop module's E(w) of (23) and |W_SD / (1 + L)| of (27)."""
    assert derived.certified
    omega = np.logspace(-4, 7, 200001)
    robust = check_robustness_weight(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                                     derived.problem.robustness_weight, omega)
    perform = check_performance_weight(joint.nominal_plant, joint.controller,
                                       joint.sensitivity_weight(Q_ORDER),
                                       derived.problem.performance_weight, omega)
    assert robust.worst_ratio <= 1 / 1.1 * (1 + 1e-9)
    assert perform.worst_ratio <= 1 / 1.1 * (1 + 1e-9)


def test_sufficiency_of_29_socp(problem, sufficient_fixed):
    result = sufficient_fixed
    gamma_29 = result.inner_gamma
    assert result.formulation == "sufficient" and gamma_29 > 0
    # (25) => (16) and (28) => (19) with the same gamma (the paper's claim)
    reference = robust_stability_norm(problem.nominal_plant, problem.controller, result.q_filter,
                                      problem.uncertainty_weight)
    assert reference.robustly_stable and reference.norm < 1
    assert abs(result.robust_stability_norm - reference.norm) < 1e-8
    assert gamma_29 * result.evaluation.sensitivity_norm < 1
    # the stacked (20) holds at gamma_29 too, here (not implied in general: see the notes)
    assert result.gamma >= gamma_29


def test_sufficiency_of_29_hinf(problem, derived):
    result = design(problem, Structure(3, 2, 1), "hinf", weights=derived)
    gamma_29 = result.inner_gamma
    assert result.formulation == "sufficient" and gamma_29 > 0
    assert result.robust_stability_norm < 1
    assert gamma_29 * result.evaluation.sensitivity_norm < 1
    assert result.gamma >= gamma_29
    assert result.inner_design.method == "hinf"


def test_direct_reaches_at_least_the_sufficient_gamma_on_the_same_poles(sufficient_fixed, direct_fixed):
    assert direct_fixed.formulation == "direct"
    assert direct_fixed.details.poles == pytest.approx(sufficient_fixed.details.poles, rel=1e-9)
    assert direct_fixed.gamma >= sufficient_fixed.gamma * (1 - 1e-3)
    # measured: the direct problem avoids the triangle inequality and (23), (27)
    assert direct_fixed.gamma > 1.2 * sufficient_fixed.gamma


def test_direct_with_pole_search_beats_the_sufficient_route(problem, derived):
    direct = design(problem, STRUCTURE, "socp")
    sufficient = design(problem, STRUCTURE, "socp", formulation="sufficient", weights=derived)
    assert direct.gamma >= sufficient.gamma
    assert direct.details.n_pole_updates >= 1 and direct.details.gamma_path[-1] == pytest.approx(
        direct.gamma, rel=1e-9)


def test_direct_gamma_is_certified_against_a_dense_grid(problem, direct_fixed):
    grid_gamma, grid_norm = dense_gamma_20(problem, direct_fixed.q_filter)
    assert direct_fixed.gamma <= grid_gamma * (1 + 1e-9)
    assert direct_fixed.gamma >= grid_gamma * (1 - 1e-6)
    assert direct_fixed.robust_stability_norm >= grid_norm * (1 - 1e-9)
    # the route's own gridded figure and the certificate agree to the tolerance
    assert direct_fixed.claimed_gamma >= direct_fixed.gamma * (1 - 1e-9)
    assert direct_fixed.gamma >= direct_fixed.claimed_gamma * (1 - 1e-3)
    assert direct_fixed.bracket.upper >= direct_fixed.gamma


def test_closed_loop_design_record(problem, derived, sufficient_fixed, direct_fixed):
    result = sufficient_fixed
    assert isinstance(result, ClosedLoopDesign) and isinstance(result.inner_design, Design)
    assert result.derived_weights is derived
    assert result.inner_design.gamma == evaluate(derived.problem, result.q_filter).gamma
    assert result.evaluation.gamma == evaluate(problem, result.q_filter).gamma
    assert result.coefficients.has_structure(STRUCTURE)
    assert isinstance(result.details, SocpDetails) and result.claimed_gamma is None
    text = result.summary()
    for line in ("socp (sufficient)", "gamma of (20) (verified)", "gamma of (29) (verified)",
                 "||W_T T||_inf (16)", "derived weights"):
        assert line in text
    assert repr(result).startswith("ClosedLoopDesign(method='socp', formulation='sufficient'")
    assert direct_fixed.inner_design is None and direct_fixed.inner_gamma is None
    assert "gamma of (29)" not in direct_fixed.summary()


def test_classical_method_goes_through_29(problem):
    result = design(problem, Structure(3, 2, 1), "binomial", weights=dict(kind="data", points=400))
    assert result.formulation == "sufficient" and result.derived_weights.kind == "data"
    assert result.gamma >= result.inner_gamma > 0


def test_formulation_and_option_errors(problem, derived):
    with pytest.raises(ValueError, match=r"only method='socp' or method='hinf' solves \(20\) directly "
                                         r".* method 'binomial' goes through \(29\)"):
        design(problem, Structure(3, 2, 1), "binomial", formulation="direct")
    with pytest.raises(ValueError, match=r"formulation must be one of \('direct', 'sufficient'\) for a "
                                         r"closed-loop problem, got 'stacked'"):
        design(problem, STRUCTURE, "socp", formulation="stacked")
    with pytest.raises(ValueError, match=r"weights are for formulation='sufficient'"):
        design(problem, STRUCTURE, "socp", weights=derived)
    with pytest.raises(ValueError, match=r"unknown method 'socp2'"):
        design(problem, STRUCTURE, "socp2")
    with pytest.raises(TypeError, match=r"design\(method='socp'\) got unknown option\(s\) \['bandwith'\]"):
        design(problem, STRUCTURE, "socp", bandwith=3.0)
    with pytest.raises(InvalidWeightError, match=r"method 'hinf' needs rational weights W_TD, W_C, but "
                                                 r"the derived weights are frequency data"):
        design(problem, Structure(3, 2, 1), "hinf", weights=dict(kind="data", points=200))


def test_direct_route_reports_infeasible_poles(problem):
    with pytest.raises(InfeasibleError, match=r"for the given poles no filter of Omega\(n=4, k=2, q=1\)"
                                              r" has \|\|W_T T\|\|_inf < 1 on the grid \(the robustness row alone"
                                              r" \(gamma = 0\) peaks at >= [\d.]+ > 1") as error:
        design(problem, STRUCTURE, "socp", poles="binomial", bandwidth=2000.0)
    assert error.value.statistics is not None


# ---------------------------------------------------------------------------
# frequency-response data sampled from the model
# ---------------------------------------------------------------------------


def frd(system):
    return control.frd(system(1j * DATA_GRID), DATA_GRID)


@pytest.fixture(scope="module")
def data_problem(joint):
    return ClosedLoopProblem(frd(joint.nominal_plant), frd(joint.controller),
                             frd(joint.uncertainty_weight), joint.sensitivity_weight(Q_ORDER))


def test_frequency_data_direct_design_matches_the_model(problem, data_problem):
    model = design(problem, STRUCTURE, "socp", grid=tuple(DATA_GRID), **FIXED)
    data = design(data_problem, STRUCTURE, "socp", **FIXED)
    assert not data.evaluation.exact and model.evaluation.exact
    assert data.details.note.startswith("frequency-data weights")
    assert abs(data.gamma - model.gamma) <= 1e-2 * model.gamma
    np.testing.assert_allclose(data.coefficients.denominator, model.coefficients.denominator, rtol=1e-12)
    np.testing.assert_allclose(data.coefficients.numerator, model.coefficients.numerator, rtol=5e-3)
    # the data design is exactly the model's gridded problem at the data frequencies ...
    assert data.gamma == pytest.approx(gridded_gamma(problem.rows, data.q_filter, DATA_GRID), rel=1e-9)
    # ... and nothing holds between them: ||W_T T||_inf ~ 1 at the W_T peak (105.5 rad/s)
    # halves its continuous gamma of (20) (measured 193 against 394)
    assert evaluate(problem, data.q_filter).gamma < model.gamma


def test_frequency_data_sufficient_route_matches_the_model(problem, data_problem):
    data = design(data_problem, STRUCTURE, "socp", formulation="sufficient", **FIXED)
    model = design(problem, STRUCTURE, "socp", formulation="sufficient",
                   weights=dict(kind="data", frequencies=DATA_GRID), **FIXED)
    assert data.derived_weights.kind == "data"
    assert data.inner_gamma == pytest.approx(model.inner_gamma, rel=1e-6)
    assert data.gamma == pytest.approx(evaluate(data_problem, model.q_filter).gamma, rel=1e-6)


def test_hinf_on_frequency_data_requires_a_rational_fit_and_says_so(data_problem):
    with pytest.raises(InvalidWeightError, match=r"method 'hinf' needs rational weights W_TD, W_C, but "
                                                 r"this closed-loop problem is frequency-response data: "
                                                 r"fit rational weights first"):
        design(data_problem, Structure(3, 2, 1), "hinf")
    fitted = data_problem.derive_weights(kind="rational", robustness_order=3)
    assert fitted.kind == "rational" and not fitted.certified
    assert "fit to data" in fitted.description
    assert fitted.performance_fit.integrators == Q_ORDER + 1
    result = design(data_problem, Structure(3, 2, 1), "hinf", weights=fitted)
    assert result.gamma >= result.inner_gamma > 0


def test_frequency_data_inner_loop_problem_with_pole_updates():
    """The SOCP pole updates work on frequency-data weights (they once asked for the
    weights on the stability grid) and match the rational design on the same grid."""
    omega = np.logspace(-2, 4, 300)
    w_c, w_td = integral_weight(0, 1.0), makeweight(0.01, 50.0, 3.0, order=2)
    data = InnerLoopProblem(frequency_data_weight(omega, w_c(1j * omega)),
                            frequency_data_weight(omega, w_td(1j * omega)))
    rational = InnerLoopProblem(w_c, w_td)
    a = design(data, Structure(3, 2, 0), method="socp")
    b = design(rational, Structure(3, 2, 0), method="socp", grid=tuple(omega))
    assert a.details.n_pole_updates >= 1
    assert a.gamma == pytest.approx(b.gamma, rel=1e-3)


def dc_motor_loop() -> ClosedLoopProblem:
    """A DC motor with an integrator under a lead controller (not a built-in case)."""
    s = control.tf("s")
    return ClosedLoopProblem(50 / (s * (0.02 * s + 1)), 0.5 * (s / 10 + 1) / (s / 100 + 1),
                             makeweight(0.1, 150.0, 4.0, order=2), 1 / ((s + 1e-3) * (s + 2e-3)))


def test_the_direct_pole_search_starts_from_the_h_infinity_design_of_20(problem):
    """The synthesis of (20) itself (offset block W_T T0) gives the direct SOCP a start
    and a certified bound; the design stays below that bound."""
    direct = design(problem, STRUCTURE, "socp", sufficient_start=False)
    # Omega(4, 2, 1) is below the synthesis' full order: its reduced poles start
    assert any(source.startswith("hinf") for source in direct.details.start_sources)
    limit = hinf_limit(problem, 2, Q_ORDER)
    assert direct.bracket.upper == pytest.approx(limit.upper, rel=1e-6)
    assert direct.gamma <= limit.upper


def test_at_the_full_order_the_direct_design_keeps_the_h_infinity_filter_of_20(problem):
    """At n >= the synthesis' order its filter is embedded: the direct design reaches
    the limit of (20), where the fixed-pole program at those poles alone (spread over
    nine decades) loses almost all of it."""
    limit = hinf_limit(problem, 2, Q_ORDER)
    order = limit.design.coefficients.order
    direct = design(problem, Structure(order, 2, Q_ORDER), "socp", sufficient_start=False)
    assert direct.gamma >= limit.gamma * (1 - 1e-8)
    assert direct.gamma <= limit.upper


def test_the_direct_route_is_never_below_the_route_through_29_at_the_same_structure():
    """The paper's route (bound-data weights) lands in another optimum of the pole
    search on this loop; as a start of the direct search its filter is embedded
    exactly, so the direct design is at least as good (measured: without that start
    1.00e4 against 1.09e4 at Omega(7, 2, 1))."""
    loop = dc_motor_loop()
    structure = Structure(7, 2, 1)
    paper = design(loop, structure, "socp", formulation="sufficient",
                   weights=loop.derive_weights(kind="data"), time_limit=30.0)
    direct = design(loop, structure, "socp", time_limit=60.0)
    assert any(source.startswith("extra start") for source in direct.details.start_sources)
    assert direct.gamma >= paper.gamma * (1 - 1e-8)
    with pytest.raises(ValueError, match="does not search poles"):
        design(loop, structure, "socp", sufficient_start=True, **FIXED)


def test_the_start_from_the_route_through_29_shares_the_time_limit(problem, monkeypatch):
    """One time limit for the designs that give starts and the direct search: the
    (29) design (at most half the limit), the H-infinity design of (20) reduced to n
    (at most a quarter), then the direct route with what they left."""
    import qconvex.closed_loop.design as closed_loop_design
    from qconvex import pipeline

    limits = []
    original = pipeline.run_route

    def recording(route, rows, structure):
        limits.append(route.time_limit)
        return original(route, rows, structure)

    monkeypatch.setattr(pipeline, "run_route", recording)
    result = closed_loop_design.design_closed_loop(problem, Structure(5, 2, 1), "socp", time_limit=30.0)
    # run_route ran three times: the (29) design, the reduced H-infinity design of (20),
    # then (20) with the rest
    assert len(limits) == 3 and limits[0] <= 15.0 and limits[1] <= 7.5
    spent = result.statistics.wall_time
    assert 30.0 - spent - 1e-9 <= limits[2] < 30.0

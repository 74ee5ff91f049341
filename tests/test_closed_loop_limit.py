"""The limit of the closed-loop problem (20) and the weights of the route through (29).

(20) is a model-matching problem, [gamma W_SD S0; W_T T0] + [-gamma W_SD S0; W_T S0] Q,
so the full-order H-infinity synthesis of :mod:`qconvex.hinf` applies to its rows
(``design(problem, structure, "hinf", formulation="direct")``), and its certified
bound (``qconvex.hinf_limit(problem, k).upper``) lies above the gamma of (20) of every
stable Q of relative degree >= k.  Checked here on small loops against a dense grid of
(20) computed without the library's factorisations (``closed_loop_oracle``) and against
every other route: the direct SOCP, the routes through (29) with rational and data
weights, the classical filters.  The derived weights are checked against closed forms:
|W_SD S0| is itself rational, so the fitted W_C must lie on (1 + margin) |W_SD S0|.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (ClosedLoopProblem, Structure, design, evaluate, hinf_limit, integral_weight,
                     makeweight)
from qconvex.closed_loop import (check_performance_weight, check_robustness_weight,
                                 performance_weight_from_sensitivity)
from closed_loop_oracle import dense_gamma_20

s = control.tf("s")


def rigid_body_loop(q: int = 1) -> ClosedLoopProblem:
    """Pn = 1/s^2 under a filtered PD controller, integral W_SD (W_SD S0 is exact)."""
    return ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(q, 1.0))


def dc_motor_loop() -> ClosedLoopProblem:
    """A DC motor with an integrator under a lead controller; W_SD has two poles near s = 0."""
    return ClosedLoopProblem(50 / (s * (0.02 * s + 1)), 0.5 * (s / 10 + 1) / (s / 100 + 1),
                             makeweight(0.1, 150.0, 4.0, order=2), 1 / ((s + 1e-3) * (s + 2e-3)))


LOOPS = {"rigid body": (rigid_body_loop, 1), "dc motor": (dc_motor_loop, 1)}


@pytest.fixture(scope="module", params=sorted(LOOPS))
def loop(request):
    make, q = LOOPS[request.param]
    problem = make()
    return problem, q, hinf_limit(problem, 2, q)


def test_the_direct_hinf_design_is_verified_on_20_against_a_dense_grid(loop):
    problem, q, limit = loop
    result = limit.design
    assert result.formulation == "direct" and result.method == "hinf"
    assert result.coefficients.relative_degree == 2
    assert result.coefficients.internal_model_order == q
    again = evaluate(problem, result.q_filter)
    assert again.gamma == pytest.approx(result.gamma, rel=1e-9)
    # every grid value bounds the true gamma from above, and a dense grid is tight
    dense, robustness = dense_gamma_20(problem, result.q_filter)
    assert result.gamma <= dense * (1 + 1e-7)
    assert result.gamma >= dense * (1 - 1e-4)
    assert robustness < 1.0


def test_the_limit_of_20_bounds_every_route(loop):
    problem, q, limit = loop
    assert limit.equation == "(20)" and limit.upper_certified
    assert 0 < limit.gamma <= limit.upper
    assert limit.gap < 1e-2          # the full-order filter nearly reaches the bound
    structure = Structure(2 + q + 2, 2, q)
    routes = {
        "socp direct": design(problem, structure, "socp"),
        "socp (29), data": design(problem, structure, "socp", formulation="sufficient",
                                  weights=dict(kind="data", points=400)),
        "hinf (29)": design(problem, Structure(2 + q, 2, q), "hinf"),
        "binomial (29)": design(problem, Structure(2 + q, 2, q), "binomial"),
    }
    for name, result in routes.items():
        assert result.gamma <= limit.upper, name
    # the direct SOCP optimises (20) itself over its structure; the (29) routes do not
    assert routes["socp direct"].gamma >= routes["socp (29), data"].gamma * (1 - 1e-6)


def test_the_direct_socp_is_not_below_the_reduced_hinf_design_of_20():
    """A rigid body 1/(0.01 s^2) under a filtered PD loop, q = 2, Omega(6, 2, 2): the
    H-infinity design of (20) reduced to n (balanced and Butterworth pole sets with a
    refitted numerator) verified 0.71 of the limit of (20), while the pole search from
    its slow poles, the families and the (29) route's filter ended at 0.44 (measured).
    Started also from the reduced filter, the direct design is at least as good (it
    reached 0.87)."""
    problem = ClosedLoopProblem(1 / (0.01 * s**2), 1.0 + 0.14 * s / (s / 500 + 1),
                                makeweight(0.05, 200.0, 3.0, order=1), integral_weight(2, 2.0))
    structure = Structure(6, 2, 2)
    limit = hinf_limit(problem, 2, 2)
    reduced = design(problem, structure, "hinf", formulation="direct", reduce_order=True)
    direct = design(problem, structure, "socp")
    assert direct.gamma >= reduced.gamma * (1 - 1e-6)
    assert direct.gamma >= 0.6 * limit.upper
    assert direct.gamma <= limit.upper


def test_the_direct_hinf_design_at_a_given_order(loop):
    problem, q, limit = loop
    n = 2 + q + 2
    result = design(problem, Structure(n, 2, q), "hinf", formulation="direct", reduce_order=True)
    coefficients = result.coefficients
    assert (coefficients.order, coefficients.relative_degree, coefficients.internal_model_order) == (n, 2, q)
    assert 0 < result.gamma <= limit.upper


def test_hinf_is_not_direct_unless_asked():
    problem = rigid_body_loop()
    result = design(problem, Structure(3, 2, 1), "hinf", weights=dict(kind="rational", points=200))
    assert result.formulation == "sufficient" and result.inner_design is not None


def test_the_fitted_performance_weight_of_a_loop_with_an_integrator_has_a_zero_at_the_origin():
    """DC motor loop: L has one integrator and W_SD none, so |W_SD S0| ~ w at s = 0 and
    ~ w^-2 at high frequency; W_SD S0 is rational of order 5, so the slope-matched fit
    lies on (1 + margin) |W_SD S0| (the former default, a W_C with the integrators of
    W_SD, was a constant up to 8.5 decades above it)."""
    problem = dc_motor_loop()
    fit = performance_weight_from_sensitivity(problem.nominal_plant, problem.controller,
                                              problem.sensitivity_weight)
    assert fit.certified and fit.integrators == -1 and fit.order == 5
    omega = np.logspace(-6, 6, 200_001)
    x = 1j * omega
    loop_gain = problem.nominal_plant(x) * problem.controller(x)
    bound = 1.1 * np.abs(problem.sensitivity_weight(x) / (1 + loop_gain))
    ratio = np.abs(fit.system(x)) / bound
    assert ratio.min() >= 1.0 - 1e-9 and ratio.max() <= 1.0 + 1e-3
    check = check_performance_weight(problem.nominal_plant, problem.controller,
                                     problem.sensitivity_weight, fit.system, omega)
    assert check.holds


@pytest.mark.parametrize("make", [rigid_body_loop, dc_motor_loop])
def test_default_derived_weights_satisfy_23_and_27_and_keep_the_route_through_29_tight(make):
    """The default rational weights: certified, checked on a dense grid, and the (29)
    route with them at least 0.9 of the route with the bounds themselves as data."""
    problem = make()
    derived = problem.derive_weights()
    assert derived.certified
    omega = np.logspace(-5, 6, 100_001)
    w_td, w_c = derived.problem.robustness_weight, derived.problem.performance_weight
    robust = check_robustness_weight(problem.nominal_plant, problem.controller,
                                     problem.uncertainty_weight, w_td, omega)
    perform = check_performance_weight(problem.nominal_plant, problem.controller,
                                       problem.sensitivity_weight, w_c, omega)
    assert robust.holds and robust.worst_ratio <= 1 / 1.1 * (1 + 1e-9)
    assert perform.holds and perform.worst_ratio <= 1 / 1.1 * (1 + 1e-9)
    structure = Structure(5, 2, 1)
    # at the same poles (those of the data design), so that only the weights differ:
    # the rational weights lie above the bounds, so their gamma is the lower one
    data = design(problem, structure, "socp", formulation="sufficient",
                  weights=dict(kind="data", points=400), pole_updates=0, hinf_start=False)
    poles = tuple(data.inner_design.details.poles)
    rational = design(problem, structure, "socp", formulation="sufficient", weights=derived,
                      poles=poles)
    assert 0.9 * data.inner_gamma <= rational.inner_gamma <= data.inner_gamma * (1 + 1e-3)


def test_the_fitted_weights_of_a_loop_with_resonances_keep_the_route_through_29_tight():
    """HDD benchmark v2, q = 1: W_TD = W_T / |1 + L| carries the loop's resonances and
    needs a fit of order 10 (the fits of order 8 kept the route through (29) at
    0.87-0.89 of the same route on the bound data, below the 0.9 asked of a fit)."""
    from qconvex.cases import load_case

    case = load_case("hdd_nss_v2")
    problem = ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                                case.sensitivity_weight(1))
    derived = problem.derive_weights()
    assert derived.certified
    structure = Structure(5, 2, 1)
    rational = design(problem, structure, "socp", formulation="sufficient", weights=derived)
    data = design(problem, structure, "socp", formulation="sufficient", weights=dict(kind="data"))
    assert rational.gamma >= 0.9 * data.gamma

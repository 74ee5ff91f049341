"""The reference next to the sampled convex route: H-infinity synthesis, its limit, the LMI.

Every figure is checked against something computed another way: the continuous limit
as Ts -> 0, a dense grid of the unit circle, the SOCP on the same poles, a brute-force
scan of the one free coefficient, the impulse response of the z-domain filter.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.optimize

from qconvex import (InnerLoopProblem, Structure, design, design_orders, family_denominator, hinf_limit,
                     integral_weight, makeweight)
from qconvex.errors import InfeasibleError, InvalidOptionError, InvalidWeightError, SolverError
from qconvex.hinf.internal_model import CandidateError
from qconvex.hinf.riccati import DescriptorFilter
from qconvex.sampled import (
    SampledProblem,
    discrete_integral_weight,
    evaluate_sampled,
    make_delta_filter,
    sampled_gridded_gamma,
    tustin_weight,
)
from qconvex.evaluation import GAMMA_TOLERANCE
from qconvex.sampled.delta import Z_STRUCTURE_TOLERANCE
from qconvex.sampled.results import sampled_design_from_dict, sampled_design_to_dict
from qconvex.sampled.frequency import delta_variable
from qconvex.sampled.hinf import STRUCTURAL_ZERO_TOLERANCE, SYNTHESIS_ROLL_OFF, w_to_delta_descriptor

W_TD = makeweight(0.01, 300.0, 4.0)


def tustin_problem(ts: float, q: int = 1) -> SampledProblem:
    return SampledProblem(tustin_weight(integral_weight(q, 5.0), ts), tustin_weight(W_TD, ts), ts)


def circle_grid(ts: float, points: int = 20_000) -> np.ndarray:
    """A dense grid of the whole circle: log-spaced from 1e-2 rad/s and uniform, Nyquist included."""
    nyquist = math.pi / ts
    return np.unique(np.concatenate([np.logspace(-2, math.log10(nyquist), points),
                                     np.linspace(0.0, nyquist, points + 1)[1:]]))


def impulse_start(q_filter: control.TransferFunction, samples: int) -> np.ndarray:
    """The first samples of the impulse response of Q(z), by long division of its z-coefficients."""
    num = np.asarray(q_filter.num[0][0], dtype=float)
    den = np.asarray(q_filter.den[0][0], dtype=float)
    num = np.concatenate([np.zeros(den.size - num.size), num])   # same length, descending
    out = []
    remainder = num.copy()
    for _ in range(samples):
        value = remainder[0] / den[0]
        out.append(value)
        remainder = np.concatenate([(remainder - value * den)[1:], [0.0]])
    return np.array(out)


# -- the structure in samples -----------------------------------------------------------


@pytest.mark.parametrize("k, q", [(1, 0), (2, 1), (3, 1)])
def test_hinf_structure_in_samples_is_exact(k, q):
    ts = 1e-3
    problem = tustin_problem(ts, q)
    result = design(problem, Structure(k + q, k, q), method="hinf")
    f = result.delta_filter
    assert f.relative_degree == k and f.internal_model_order >= q and f.is_stable
    # a_i = b_i bit for bit in delta, and (N - M)^(j)(1) = 0 to rounding in z
    assert np.array_equal(f.numerator[:q + 1], f.denominator[:q + 1])
    assert np.all(f.z_structure_residuals() <= Z_STRUCTURE_TOLERANCE)
    # k samples of delay: the impulse response starts at sample k, and Q~(w) vanishes
    # k times at w = 2/Ts
    start = impulse_start(result.q_filter, k + 1)
    scale = np.max(np.abs(impulse_start(result.q_filter, 4 * f.order)))
    assert np.all(np.abs(start[:k]) <= 1e-12 * scale) and abs(start[k]) > 1e-6 * scale
    image = f.w_plane()
    root = 2.0 / ts
    numerator = np.polynomial.polynomial.Polynomial(image.numerator)
    for _ in range(k):
        value = numerator(root)
        assert abs(value) <= 1e-9 * np.sum(np.abs(numerator.coef) * root ** np.arange(numerator.coef.size))
        numerator = numerator // np.polynomial.polynomial.Polynomial([-root, 1.0])
    # 1 - Q has q + 1 zeros at z = 1: the sensitivity numerator's leading zeros are exact
    assert not np.any(f.sensitivity_numerator()[:q + 1])


def test_a_full_order_sampled_hinf_design_reports_the_order_of_its_filter():
    problem = tustin_problem(1e-3, 0)
    asked = Structure(2, 2, 0)
    result = design(problem, asked, method="hinf")
    order = result.delta_filter.order
    assert order > asked.order   # full order: the weights' states
    assert result.structure == Structure(order, 2, 0) and result.requested_structure == asked
    again = sampled_design_from_dict(sampled_design_to_dict(result))
    assert again.structure == result.structure and again.requested_structure == asked


def test_orders_of_a_sampled_problem_start_from_the_best_design_below():
    """design_orders on Q(z): each order embeds the one below with a cancelling pair
    placed stably in the delta plane, so gamma never decreases with n; the full-order
    H-infinity filter as a start is embedded too when it is of lower order."""
    ts = 1e-3
    problem = tustin_problem(ts, 0)
    designs = design_orders(problem, [2, 3, 4], 2, 0, time_limit=30)
    gammas = [d.gamma for d in designs]
    assert all(b >= a * (1 - 10 * GAMMA_TOLERANCE) for a, b in zip(gammas, gammas[1:])), gammas
    assert all(d.delta_filter.is_stable and d.structure.order == n
               for d, n in zip(designs, (2, 3, 4)))
    full = design(problem, Structure(2, 2, 0), method="hinf")
    above = design(problem, Structure(full.delta_filter.order + 1, 2, 0), "socp",
                   extra_starts=[full], time_limit=30)
    assert above.gamma >= full.gamma * (1 - 10 * GAMMA_TOLERANCE)


def test_reduced_and_raised_hinf_filters_have_the_structure_in_samples():
    ts = 1e-3
    problem = tustin_problem(ts)
    full = design(problem, Structure(3, 2, 1), method="hinf")
    for n in (full.delta_filter.order - 1, full.delta_filter.order + 1):
        structure = Structure(n, 2, 1)
        reduced = design(problem, structure, method="hinf", reduce_order=True)
        assert reduced.delta_filter.has_structure(structure) and reduced.delta_filter.is_stable
        assert np.array_equal(reduced.delta_filter.numerator[:2], reduced.delta_filter.denominator[:2])
        if n > full.delta_filter.order:   # the embedding M z / N z is the full-order filter
            # the same transfer function, certified on a realisation with one more state:
            # equal to the evaluator's accuracy (measured 2.9e-9 apart with OpenBLAS Haswell)
            assert reduced.gamma >= full.gamma * (1 - 10 * GAMMA_TOLERANCE)


def test_w_to_delta_descriptor_is_the_same_filter():
    # Q~(w) = P~(w) Y(w): Y = 1/(w' + 2), P~ = (c - w)/(c + w), in w' = w / w0
    ts, w0 = 1e-3, 300.0
    c = 2.0 / ts / w0
    # x1' = -2 x1 + w (Y), x2' = -c x2 + x1, v = -x1 + 2 c x2 = P~ x1 (P~ = -1 + 2c/(w' + c))
    a = np.array([[-2.0, 0.0], [1.0, -c]])
    b = np.array([[1.0], [0.0]])
    cv = np.array([[-1.0, 2.0 * c]])
    descriptor = DescriptorFilter(np.eye(2), a, b, cv, 0.0, w0)
    delta = w_to_delta_descriptor(descriptor, ts)
    omega = np.array([1.0, 100.0, 1000.0, 3000.0])
    x = delta_variable(omega, ts) / w0
    nu = (2.0 / ts) * np.tan(omega * ts / 2.0) / w0
    for point_d, point_w in zip(x, nu):
        in_delta = (delta.c @ np.linalg.solve(point_d * delta.e - delta.a, delta.b))[0, 0] + delta.d
        in_w = (cv @ np.linalg.solve(1j * point_w * np.eye(2) - a, b))[0, 0]
        assert in_delta == pytest.approx(in_w, rel=1e-12)
    # a filter without the zero at w = 2/Ts is refused
    with pytest.raises(CandidateError, match="lacks the zeros"):
        w_to_delta_descriptor(DescriptorFilter(np.eye(1), -np.ones((1, 1)), np.ones((1, 1)),
                                               np.ones((1, 1)), 0.0, w0), ts)
    assert STRUCTURAL_ZERO_TOLERANCE < 1e-6


# -- the limit ----------------------------------------------------------------------------


def test_the_discrete_limit_bounds_every_verified_sampled_design():
    ts = 1e-3
    problem = tustin_problem(ts)
    limit = hinf_limit(problem, 2)
    assert limit.upper_certified and limit.gamma <= limit.upper
    assert limit.design.is_discrete and limit.internal_model_order == 1
    assert limit.gap < 1e-3
    designs = [
        design(problem, Structure(4, 2, 1), method="socp"),
        design(problem, Structure(5, 2, 1), method="socp", pole_updates=2),
        design(problem, Structure(4, 2, 1), method="lmi"),
        design(problem, Structure(4, 2, 1), method="hinf", reduce_order=True),
        design(problem, Structure(3, 2, 1), method="butterworth"),
        design(problem, Structure(5, 3, 1), method="socp"),     # relative degree 3 >= 2
        design(problem, Structure(3, 2, 1), method="bessel"),
    ]
    omega = circle_grid(ts)
    for result in designs:
        # the dense grid of the circle bounds the certified gamma from above, and the
        # limit bounds both (to the Riccati test's accuracy, 1e-7 relative)
        gridded = sampled_gridded_gamma(problem, result.delta_filter, omega)
        assert result.gamma <= gridded * (1 + 1e-9)
        assert gridded <= limit.upper * (1 + 1e-7), result.method
    # the sampled socp with the limit's poles and n = k + q + 2 reaches it
    assert designs[1].gamma >= 0.999 * limit.gamma


def test_the_sampled_limit_approaches_the_continuous_one_as_ts_shrinks():
    continuous = hinf_limit(InnerLoopProblem(integral_weight(0, 5.0), W_TD), 1)
    gaps = []
    for ts in (1e-3, 1e-4, 1e-5):
        sampled = hinf_limit(SampledProblem(tustin_weight(integral_weight(0, 5.0), ts),
                                            tustin_weight(W_TD, ts), ts), 1)
        assert sampled.gamma <= sampled.upper
        # the sampled optimum pays for one sample of delay: it stays below the continuous one
        assert sampled.upper <= continuous.upper * (1 + 1e-7)
        gaps.append(1.0 - sampled.gamma / continuous.gamma)
    # first order in Ts (a delay of about Ts against a bandwidth of a few hundred rad/s)
    assert gaps[0] > 5 * gaps[1] > 25 * gaps[2] > 0
    assert gaps[2] < 5e-3


def test_hinf_gamma_against_a_dense_circle_grid():
    ts = 2e-4
    problem = tustin_problem(ts)
    result = design(problem, Structure(3, 1, 1), method="hinf")
    gridded = sampled_gridded_gamma(problem, result.delta_filter, circle_grid(ts))
    assert result.gamma <= gridded * (1 + 1e-9)
    assert gridded <= result.gamma * (1 + 1e-4)          # the grid finds the binding frequency
    assert result.claimed_gamma * (1 - 1e-3) <= result.gamma <= result.bracket.upper


# -- the LMI --------------------------------------------------------------------------------


def test_lmi_and_socp_agree_on_the_same_poles():
    ts = 1e-3
    problem = tustin_problem(ts)
    structure = Structure(5, 2, 1)
    poles = design(problem, Structure(5, 2, 1), method="socp", poles="hinf").delta_filter.poles()
    socp = design(problem, structure, method="socp", poles=poles, tolerance=1e-6)
    lmi = design(problem, structure, method="lmi", poles=poles, tolerance=1e-6, warm_start=False)
    # the SOCP's gamma is certified within its certificate tolerance (1e-6) of its gridded
    # optimum; the LMI's is limited by the accuracy of the SDP's numerator (Clarabel
    # reports inaccurate solutions near the optimum; measured 6e-5 below the SOCP here),
    # the tolerance of the continuous comparison (tests/test_lmi.py)
    assert lmi.gamma == pytest.approx(socp.gamma, rel=2e-3)
    warm = design(problem, structure, method="lmi", poles=poles, tolerance=1e-6)
    assert warm.gamma >= socp.gamma * (1 - 1e-9)          # it starts from the SOCP's filter
    assert lmi.details.cone_form == "lmi" and lmi.delta_filter.has_structure(structure)
    # the same fixed denominator (the poles include a double pole at z = 0: compare coefficients)
    np.testing.assert_allclose(lmi.delta_filter.denominator, socp.delta_filter.denominator, rtol=1e-12)


def test_lmi_matches_brute_force_on_a_one_parameter_case():
    ts = 1e-3
    problem = SampledProblem(tustin_weight(integral_weight(0, 5.0), ts), tustin_weight(W_TD, ts), ts)
    structure = Structure(3, 2, 0)
    den = family_denominator("binomial", 3, 300.0)

    def gamma(b1: float) -> float:
        return evaluate_sampled(problem, make_delta_filter(den, [b1], structure, ts)).gamma

    scan = np.linspace(-3 * den[1], 3 * den[1], 120)
    best = int(np.argmax([gamma(b) for b in scan]))
    brute = -scipy.optimize.minimize_scalar(
        lambda b: -gamma(b), bounds=(scan[best - 1], scan[best + 1]), method="bounded",
        options={"xatol": 1e-10 * den[1]}).fun
    result = design(problem, structure, method="lmi", poles="binomial", bandwidth=300.0,
                    tolerance=1e-6, warm_start=False)
    assert result.gamma == pytest.approx(brute, rel=2e-5)
    assert result.gamma <= brute * (1 + 1e-6)


# -- options and errors ----------------------------------------------------------------------


def test_sampled_hinf_options_and_errors():
    ts = 1e-3
    problem = tustin_problem(ts)
    with pytest.raises(InvalidOptionError, match="do not apply"):
        design(problem, Structure(3, 2, 1), method="hinf", pseudo_plant_pole=10.0)
    grid_only = SampledProblem(discrete_integral_weight(0, 5.0, ts), W_TD, ts, grid_points=200)
    with pytest.raises(InvalidWeightError, match="rational"):
        hinf_limit(grid_only, 1)
    # the regularised Q of (8) keeps the zeros of 1 - Q near -lambda: against the exact
    # integrators of W_C its gamma is 0, as in continuous time
    with pytest.raises((InfeasibleError, SolverError), match="zeros at z = 1|verification"):
        design(problem, Structure(3, 2, 1), method="hinf", internal_model="regularised")
    details = design(problem, Structure(3, 2, 1), method="hinf").details
    assert "((c - s)/(c + s))^2" in details.pseudo_plant
    assert details.pseudo_plant_relative_degree == SYNTHESIS_ROLL_OFF
    assert details.central_controller


def test_plots_of_a_sampled_design_end_at_the_nyquist_frequency():
    """Beyond pi / Ts a response on the circle repeats (aliased values, not a roll-off)."""
    from qconvex.plotting import default_frequencies
    ts = 1e-3
    result = design(tustin_problem(ts, 0), Structure(2, 2, 0), method="binomial")
    grid = default_frequencies([result])
    assert grid[-1] == pytest.approx(math.pi / ts, rel=1e-12) and grid[0] < 1e-2 * grid[-1]

"""Parts of the H-infinity route against independent formulas.

The generalised plant against the transfer functions of (6), the Riccati controller
against the level-1 bound on a dense grid, the assembly (10') against polynomial
algebra done by hand, and the pseudo-plant rules.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg

from qconvex import InnerLoopProblem, InvalidStructureError, Structure, integral_weight, makeweight
from qconvex.hinf.generalized_plant import build_generalized_plant
from qconvex.hinf.internal_model import (CandidateError, FilterRoots, filter_roots, integrator_filter,
                                         nearest_conjugate_closed, projected_filter,
                                         regularised_filter)
from qconvex.hinf.pseudo_plant import (default_pseudo_plant, inverse_magnitude,
                                       pseudo_plant_relative_degree, validate_pseudo_plant)
from qconvex.hinf.riccati import RICCATI_NOISE, DescriptorFilter, riccati_test
from qconvex.hinf.synthesis import setup_synthesis

S = control.tf("s")
LAMBDA = 1e-3
EFFORT = 1e-2
W0 = 40.0


@pytest.fixture(scope="module")
def setting():
    wc, wtd = integral_weight(1, 7.0), makeweight(0.01, 150.0, 5.0)
    problem = InnerLoopProblem(wc, wtd)
    pseudo = default_pseudo_plant(1, 30.0)
    plant = build_generalized_plant(problem, pseudo, W0, LAMBDA, EFFORT)
    regularised = (7.0 / (S + LAMBDA)) ** 2
    return problem, pseudo, plant, regularised, wtd


def _transfer(m, omega):
    """[z; v] from [w, u] of the balanced plant matrices at s = j omega (rad/s)."""
    x = 1j * omega / W0
    resolvent = np.linalg.solve(x * np.eye(m.n_states) - m.a, np.hstack([m.b1, m.b2]))
    z = m.c1 @ resolvent + np.hstack([m.d11, m.d12])
    v = m.cv @ resolvent + np.array([[0.0, m.dv]])
    return z, v


def test_generalized_plant_realises_the_rows_of_6(setting):
    """z = [g W_C,l (w - P~ u); W_TD P~ u; eps u], v = P~ u, after balancing."""
    _, pseudo, plant, regularised, wtd = setting
    gamma = 3.0
    m = plant.matrices(gamma)
    for omega in (0.01, 1.0, 37.0, 900.0):
        z, v = _transfer(m, omega)
        s = 1j * omega
        p, wc, wt = pseudo.system(s), regularised(s), wtd(s)
        expected = np.array([[gamma * wc, -gamma * wc * p], [0.0, wt * p], [0.0, EFFORT]])
        assert np.allclose(z, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
        assert np.allclose(v, [[0.0, p]], rtol=1e-9)


def _boundary(plant, central=True):
    low, high = 1e-3, 1e7
    for _ in range(80):
        middle = math.sqrt(low * high)
        low, high = (middle, high) if riccati_test(plant.matrices(middle), central).feasible else (low, middle)
    return low


@pytest.mark.parametrize("central", [True, False])
def test_controller_meets_the_level_one_bound_on_a_dense_grid(setting, central):
    """|g W_C,l (1-Q)|^2 + |W_TD Q|^2 + eps^2 |Q / P~|^2 < 1 (u = Y w = Q / P~ w)."""
    _, pseudo, plant, regularised, wtd = setting
    gamma = 0.9 * _boundary(plant)
    test = riccati_test(plant.matrices(gamma), central)
    assert test.feasible and test.margin > 0
    omega = np.logspace(-5, 7, 3000)
    q = test.filter.response(omega)
    s = 1j * omega
    stacked = (np.abs(gamma * regularised(s) * (1 - q)) ** 2 + np.abs(wtd(s) * q) ** 2
               + (EFFORT * np.abs(q / pseudo.system(s))) ** 2)
    assert stacked.max() < 1.0
    assert stacked.max() > 0.5  # the bound is nearly active: not a trivial filter
    assert (test.filter.d != 0.0) is False  # Q strictly proper in both cases


def test_verdict_is_monotone_and_the_margin_vanishes_at_the_boundary(setting):
    _, _, plant, _, _ = setting
    boundary = _boundary(plant)
    margins = [riccati_test(plant.matrices(boundary * (1 - d))).margin for d in (1e-2, 1e-3, 1e-4)]
    assert margins[0] > margins[1] > margins[2] > 0
    above = riccati_test(plant.matrices(boundary * (1 + 1e-3)))
    assert not above.feasible and above.certain
    far = riccati_test(plant.matrices(boundary * 10))
    assert not far.feasible and far.certain


@pytest.mark.parametrize("q", [1, 2])
def test_near_kernel_of_x_is_not_taken_for_the_boundary(q):
    """W_TD improper by k = 2, no effort row: X >= 0 is nearly singular at every gamma.

    SciPy's ``solve_continuous_are`` finds lambda_min(X) below 1e-12 ||X|| too, so
    the margin of U1'U2 is inside the noise band far from the optimum.  The
    verdict must still be "feasible", and the filter must meet the level-1 bound
    on a dense grid (no eps term: the plant has no effort row).
    """
    wc, wtd = integral_weight(q, 1.0), makeweight(0.01, 15.0, 5.0) * (1 + S / 2000) ** 2
    problem = InnerLoopProblem(wc, wtd)
    setup = setup_synthesis(problem, Structure(2 + q, 2, q))
    plant = setup.plant
    assert plant.control_effort == 0.0 and plant.pseudo_plant.relative_degree == 2
    boundary = _boundary(plant, setup.central)
    assert boundary > 10.0  # a classical filter of this structure already verifies above 20
    gamma = 0.5 * boundary
    m = plant.matrices(gamma)
    b, d = np.hstack([m.b1, m.b2]), np.hstack([m.d11, m.d12])
    x = scipy.linalg.solve_continuous_are(m.a, b, m.c1.T @ m.c1, d.T @ d - np.diag([1.0, 0.0]),
                                          s=m.c1.T @ d)
    eigenvalues = np.linalg.eigvalsh(0.5 * (x + x.T))
    assert abs(eigenvalues[0]) < 1e-12 * eigenvalues[-1]
    test = riccati_test(m, setup.central)
    assert abs(test.margin) < RICCATI_NOISE
    assert test.feasible and test.certain
    # from 0.1 rad/s up: below, 1 - Q hinges on the cluster of q + 1 zeros near -lambda,
    # which double precision resolves only to ~eps^(1/(q+1)) (the exact check of the final
    # filter, with (10), is evaluate's, in test_hinf.py)
    omega = np.logspace(-1, 7, 3000)
    f = test.filter
    response = f.response(omega)
    # 1 - Q = 1 / (1 + c (s'E - A - bc)^-1 b): no cancellation where 1 - Q ~ (s/lambda)^(q+1)
    loop = DescriptorFilter(f.e, f.a + f.b @ f.c, f.b, f.c, f.d, f.frequency_scale)
    sensitivity = 1.0 / (1.0 + loop.response(omega))
    s = 1j * omega
    regularised = (1.0 / (s + plant.regularisation)) ** (q + 1)
    stacked = np.abs(gamma * regularised * sensitivity) ** 2 + np.abs(wtd(s) * response) ** 2
    assert 0.5 < stacked.max() < 1.0
    above = riccati_test(plant.matrices(boundary * (1 + 1e-3)), setup.central)
    assert not above.feasible and above.certain


def test_noncentral_controller_adds_exactly_one_relative_degree(setting):
    """Central: Q = P~ Y with Y strictly proper (rel 2); non-central Y biproper (rel 1)."""
    _, _, plant, _, _ = setting
    gamma = 0.5 * _boundary(plant)
    central = filter_roots(riccati_test(plant.matrices(gamma), True).filter, 2)
    other = filter_roots(riccati_test(plant.matrices(gamma), False).filter, 1)
    assert central.relative_degree == 2 and other.relative_degree == 1
    with pytest.raises(CandidateError, match="relative degree"):
        filter_roots(riccati_test(plant.matrices(gamma), True).filter, 1)


def _roots_of(numerator, denominator, w0=1.0):
    """FilterRoots of M/N given in descending coefficients of s' (hand-built)."""
    n_minus_m = np.polysub(denominator, numerator)
    return FilterRoots(np.roots(denominator), np.roots(numerator), np.roots(n_minus_m),
                       float(numerator[0] / denominator[0]), w0)


def test_integrator_filter_replaces_s_plus_lambda_by_s():
    """N - M = (s + l)^2 R  ->  M / (M + s^2 R), a_0, a_1 = b_0, b_1 exactly."""
    lam = 1e-3
    r = np.poly([-2.0, -5.0])                    # R, monic
    m = 3.0 * np.poly([-4.0])                     # M, degree 1
    n = np.polyadd(np.polymul(np.poly([-lam, -lam]), r), m)
    result, moved = integrator_filter(_roots_of(m, n), internal_model_order=1)
    expected_den = np.polyadd(np.concatenate([r, [0.0, 0.0]]), m)[::-1]
    expected_num = m[::-1]
    assert np.allclose(result.denominator, expected_den / expected_den[0], rtol=1e-9)
    assert np.allclose(result.numerator, expected_num / expected_den[0], rtol=1e-9)
    assert np.array_equal(result.numerator[:2], result.denominator[:2])
    assert result.relative_degree == 3
    assert np.allclose(np.sort(moved.real), [-lam, -lam], rtol=1e-3)


def test_integrator_filter_scales_the_variable_back():
    """Roots given in s' = s / w0 give the same filter in s as roots given in s."""
    r, m = np.poly([-2.0, -5.0]), 3.0 * np.poly([-4.0])
    n = np.polyadd(np.polymul(np.poly([-1e-3]), r), m)
    in_s, _ = integrator_filter(_roots_of(m, n), 0)
    w0 = 10.0
    scaled = FilterRoots(np.roots(n) / w0, np.roots(m) / w0, np.roots(np.polysub(n, m)) / w0,
                         float(m[0] / n[0]) / w0 ** 2, w0)  # deg M - deg N = -2
    in_scaled, _ = integrator_filter(scaled, 0)
    assert np.allclose(in_scaled.denominator, in_s.denominator, rtol=1e-9)
    assert np.allclose(in_scaled.numerator, in_s.numerator, rtol=1e-9)


def test_projected_filter_keeps_the_poles_and_copies_a_into_b():
    """The fallback form of (10): N from the synthesised poles, b_i := a_i for i <= q;
    1 - Q then has q + 1 zeros at s = 0 and the poles (hence stability) are those of
    the synthesis, even where the zeros of 1 - Q near s = 0 are not at -lambda."""
    m = 3.0 * np.poly([-4.0, 9.0])                 # a right-half-plane zero, as measured
    n = np.poly([-1.0, -2.0 + 1j, -2.0 - 1j, -7.0]).real
    roots = _roots_of(m, n)
    result = projected_filter(roots, 1)
    assert result.internal_model_order == 1 and result.relative_degree == 2
    assert np.allclose(np.sort_complex(result.poles()), np.sort_complex(np.roots(n)), rtol=1e-12)
    expected = (m / n[-1])[::-1]                   # ascending, a_0 = 1
    assert result.numerator[:2].tolist() == result.denominator[:2].tolist()
    assert np.allclose(result.numerator[2:], expected[2:], rtol=1e-12)


def test_regularised_filter_keeps_every_zero_of_the_sensitivity():
    r, m = np.poly([-2.0, -5.0]), 3.0 * np.poly([-4.0])
    n = np.polyadd(np.polymul(np.poly([-1e-2]), r), m)
    result = regularised_filter(_roots_of(m, n))
    assert np.allclose(result.denominator, n[::-1] / n[-1], rtol=1e-9)
    assert result.internal_model_order == -1


def test_integrator_filter_does_not_split_a_conjugate_pair():
    m = np.poly([-4.0])
    n = np.polyadd(np.poly([-1.0 + 0.1j, -1.0 - 0.1j, -3.0]).real, m)
    roots = _roots_of(m, n)
    # the q + 1 = 1 zero nearest the origin would be one root of the pair: the real
    # zero is moved instead, and the pair stays in R = (s + 0.5)^2 + 0.01
    close = FilterRoots(roots.poles, roots.zeros,
                        np.array([-0.5 + 0.1j, -0.5 - 0.1j, -3.0]), roots.gain, 1.0)
    result, moved = integrator_filter(close, 0)
    assert moved.tolist() == [-3.0]
    expected = np.polyadd(np.concatenate([np.poly([-0.5 + 0.1j, -0.5 - 0.1j]).real, [0.0]]), m)
    assert np.allclose(result.denominator, expected[::-1] / expected[-1], rtol=1e-12)
    assert result.internal_model_order == 0


@pytest.mark.parametrize("count, expected", [
    (1, [-2e-9]),                                   # the real root, not half of the pair
    (2, [-1e-9 + 1e-9j, -1e-9 - 1e-9j]),            # the pair, nearer than the second real root
    (3, [-2e-9, -1e-9 + 1e-9j, -1e-9 - 1e-9j]),
    (4, [-2e-9, -1e-9 + 1e-9j, -1e-9 - 1e-9j, -5.0]),
])
def test_nearest_conjugate_closed_takes_real_roots_and_pairs_whole(count, expected):
    roots = np.array([-5.0, -1e-9 + 1e-9j, -2e-9, -1e-9 - 1e-9j, -7.0 + 1j, -7.0 - 1j])
    chosen, rest = nearest_conjugate_closed(roots, count)
    assert sorted(chosen.tolist(), key=lambda z: (z.real, z.imag)) == \
        sorted(expected, key=lambda z: (z.real, z.imag))
    assert chosen.size + rest.size == roots.size
    assert sorted(chosen.tolist(), key=lambda z: (z.real, z.imag)) == \
        sorted(np.conj(chosen).tolist(), key=lambda z: (z.real, z.imag))


@pytest.mark.parametrize("roots, count, message", [
    (np.array([-1.0 + 1j, -1.0 - 1j, -2.0 + 1j, -2.0 - 1j]), 1, "no conjugate-closed set of 1"),
    (np.array([-1.0 + 1j, -2.0 - 1j]), 2, "not closed under conjugation"),
])
def test_nearest_conjugate_closed_rejects_impossible_sets(roots, count, message):
    with pytest.raises(CandidateError, match=message):
        nearest_conjugate_closed(roots, count)


def test_default_pseudo_plant_and_its_inverse():
    pseudo = default_pseudo_plant(2, 10.0)
    omega = np.array([0.0, 10.0, 1e3])
    assert np.allclose(np.abs(pseudo.system(1j * omega)), 1 / inverse_magnitude(pseudo, omega))
    assert pseudo.dc_gain == pytest.approx(1.0)
    assert pseudo.relative_degree == 2
    assert default_pseudo_plant(0, 10.0).describe() == "P~ = 1"
    with pytest.raises(ValueError, match="pseudo_plant_pole must be finite"):
        default_pseudo_plant(1, -1.0)
    with pytest.raises(ValueError, match="relative degree must be an integer"):
        default_pseudo_plant(-1, 1.0)


def test_user_pseudo_plant_validation():
    user = validate_pseudo_plant((S + 20.0) / (S + 2.0) ** 2)
    assert user.relative_degree == 1 and user.pole is None
    with pytest.raises(InvalidStructureError, match="improper"):
        validate_pseudo_plant((S + 1.0) ** 2 / (S + 2.0))
    with pytest.raises(InvalidStructureError, match="rational"):
        validate_pseudo_plant(control.frd([1.0, 1.0], [1.0, 2.0]))


@pytest.mark.parametrize("k, excess, biproper, expected", [
    (1, 0, False, (0, True)),   # P~ = 1, central controller strictly proper
    (2, 0, False, (1, True)),
    (2, 1, True, (1, True)),    # kp >= 1: D12'D11 = 0 even with a biproper W_C
    (1, 0, True, (1, False)),   # P~ = 1 and biproper W_C: D_Y != 0, so kp = k
    (1, 1, False, (1, False)),  # W_TD improper by k: W_TD P~ needs kp = k
])
def test_pseudo_plant_relative_degree_rules(k, excess, biproper, expected):
    assert pseudo_plant_relative_degree(k, excess, biproper) == expected


def test_improper_w_td_is_absorbed_into_w_td_p():
    """W_TD = 0.05 (s/10 + 0.2) is improper by 1: with kp = 1, W_TD P~ is biproper, no eps."""
    problem = InnerLoopProblem(integral_weight(0, 7.0), 0.05 * (S / 10 + 0.2))
    plant = build_generalized_plant(problem, default_pseudo_plant(1, 30.0), W0, LAMBDA, 0.0)
    assert plant.control_effort == 0.0
    m = plant.matrices(1.0)
    assert m.d12[1, 0] == pytest.approx(0.05 / 10 * 30.0)  # (W_TD P~)(inf)
    with pytest.raises(InvalidStructureError, match="W_TD P~ is improper"):
        build_generalized_plant(problem, default_pseudo_plant(0, 30.0), W0, LAMBDA, 0.0)


def test_integrators_need_a_regularisation():
    problem = InnerLoopProblem(integral_weight(0, 7.0), makeweight(0.01, 150.0, 5.0))
    with pytest.raises(ValueError, match="needs a regularisation"):
        build_generalized_plant(problem, default_pseudo_plant(1, 30.0), W0, None, EFFORT)


def test_structure_of_reduced_filter_from_the_fit():
    """fit_numerator keeps a_i = b_i and deg M = n - k for any fixed stable N_r."""
    from qconvex.hinf.reduction import fit_numerator

    problem = InnerLoopProblem(integral_weight(1, 7.0), makeweight(0.01, 150.0, 5.0))
    structure = Structure(5, 2, 1)
    denominator = np.real(np.poly([-0.5, -1.0, -2.0 + 1j, -2.0 - 1j, -4.0]))[::-1]
    result = fit_numerator(problem, denominator, structure, 20.0, 50.0, np.logspace(-2, 4, 200))
    assert (result.order, result.relative_degree) == (5, 2)
    assert np.array_equal(result.numerator[:2], result.denominator[:2])
    expected_poles = np.sort_complex(np.array([-0.5, -1.0, -2.0 + 1j, -2.0 - 1j, -4.0]) * 20.0)
    assert np.allclose(np.sort_complex(result.poles()), expected_poles, rtol=1e-8)

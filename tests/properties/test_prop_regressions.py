"""Regression tests: one per failure class the property tests found (each failed before its fix).

Every test names the property and the example that found the failure; the log of
the thorough profile is in ``tests/properties/FAILURES.md``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from qconvex import (InnerLoopProblem, Structure, design, evaluate, integral_weight, makeweight,
                     stacked_responses)
from qconvex.evaluation import GAMMA_TOLERANCE
from qconvex.errors import InfeasibleError, TimeLimitError
from qconvex.families import classical_filter
from qconvex.qfilter import FilterCoefficients
from qconvex.results import Status

s = control.tf("s")


def test_evaluate_survives_a_norm_beyond_ab13dds_overflow_threshold():
    """binomial route, Omega(6, 4, 2): the bandwidth scan reached w_b = 5.6e-6 rad/s,
    where ||W_C (1 - Q)||_inf = 7.6e19; AB13DD returned inf and the level-set check
    crashed with numpy's LinAlgError ("Array must not contain infs or NaNs")."""
    performance = integral_weight(2, 8.70964)
    robustness = (0.000121339 * control.tf([1 / 0.00557186**2, 2 * 0.05 / 0.00557186, 1], [1])
                  * (s / 0.0121339 + 1) / (s / 0.539511 + 1))
    problem = InnerLoopProblem(performance, robustness)
    q_filter = classical_filter("binomial", Structure(6, 4, 2), 5.57186e-06)
    result = evaluate(problem, q_filter)
    omega = np.logspace(-10, 2, 20_001)
    sampled = np.abs(stacked_responses(problem, q_filter, omega)[0]).max()
    assert 1e19 < sampled < 1e20
    assert result.performance_norm == pytest.approx(sampled, rel=1e-6)
    assert result.performance_norm >= sampled * (1 - 1e-10)
    assert result.feasible and 0 < result.gamma <= 1 / sampled * (1 + 1e-10)


def test_evaluate_survives_a_pole_that_ab13dd_takes_for_the_imaginary_axis(oracle):
    """binomial route, Omega(2, 2, 0): the scan reached a filter scaled to 1.7e9 rad/s;
    W_C's pole at 1.3e-4 rad/s is then -8e-14 in the scaled variable, AB13DD
    returned an infinite norm for the stable row W_C (1 - Q) (also after scaling its
    outputs), and the design failed."""
    performance = integral_weight(0, 0.01) * control.tf([1 / 0.010023052380778994, 1],
                                                        [1 / 0.00013458603540559484, 1])
    robustness = 0.0037844258471709355 * (s / 2.128139045982711e-06 + 1) / (s / 0.00021281390459827114 + 1)
    problem = InnerLoopProblem(performance, robustness)
    q_filter = FilterCoefficients(np.array([1.0]), np.array([1.0, 1.19668541e-09, 3.58013992e-19]))
    result = evaluate(problem, q_filter)
    dense = oracle.dense_gamma(problem, q_filter, 1e-8, 1e12, points=200_000)
    assert result.feasible
    assert result.robustness_norm == pytest.approx(dense.robustness_peak, rel=1e-9)
    assert dense.gamma * (1 - 1e-6) <= result.gamma <= dense.gamma * (1 + 1e-10)


def _first_order(zero: float, pole: float) -> control.TransferFunction:
    return control.tf([1 / zero, 1], [1 / pole, 1])


def test_riccati_verdicts_with_a_tiny_control_effort_row():
    """hinf route, Omega(4, 3, 0): the effort row eps = 2.9e-10 (W_C corners 1.5e-4 to
    15 rad/s) made R22 = eps^2 negligible next to R11; every gamma above 400.75 was
    rejected "with certainty" and all candidates were unstable (SolverError), while
    a binomial filter of the same relative degree verifies at gamma = 810."""
    problem = InnerLoopProblem(
        integral_weight(0, 0.013995873225726178) * _first_order(0.00018879913490962925, 0.00014927944095789958),
        0.0005035006087879048 * (s / 0.007655966069112562 + 1))
    classical = design(problem, Structure(3, 3, 0), method="binomial")
    assert classical.gamma > 800
    # the effort row of that run (the default corner now gives 9e-9, see #18)
    result = design(problem, Structure(4, 3, 0), method="hinf", control_effort=2.9e-10)
    assert result.details.control_effort < 1e-9
    assert result.gamma > classical.gamma
    assert result.claimed_gamma > classical.gamma and result.bracket.upper >= result.gamma


def test_hinf_candidates_with_rounding_sized_imaginary_gain():
    """hinf route, Omega(5, 3, 2): every candidate failed with "the gain of Q is not
    real (relative imaginary part 1.40e-06)" against a tolerance of 1e-6 (before the
    Riccati second opinion, the route even raised a false InfeasibleError)."""
    problem = InnerLoopProblem(integral_weight(2, 0.041783036664662175),
                               makeweight(0.00016368165214278085, 0.00042756288615158623,
                                          67.2981361838245, order=2))
    result = design(problem, Structure(5, 3, 2), method="hinf")
    assert result.gamma >= (1 - 1e-3) * result.claimed_gamma
    assert result.gamma <= result.bracket.upper


def test_hinf_certified_bound_is_dropped_when_the_relaxed_verdicts_contradict_the_synthesis():
    """hinf route, Omega(5, 4, 1): the relaxed problem (a relaxation of the synthesis
    problem) rejected gamma = 0.0548482 "with certainty" although the synthesis
    problem accepted 0.0548854; before the Riccati second opinion its "certified"
    bound was 5e-32, far below the SOCP's verified 0.053."""
    from qconvex.hinf.synthesis import SearchSettings, setup_synthesis, synthesize
    from qconvex.limits import Deadline

    problem = InnerLoopProblem(
        makeweight(18.450154191794738, 0.13458603540559483, 0.029313779244195474, order=1),
        0.0011271974561755105 * (s / 4.8194779762512724e-05 + 1)
        * control.tf([1 / 6.966265141107688e-05**2, 2 * 0.3 / 6.966265141107688e-05, 1], [1])
        / (s / 0.46357633186152414 + 1) / (s / 0.685679641012629 + 1))
    structure = Structure(5, 4, 1)
    result = synthesize(problem, setup_synthesis(problem, structure), SearchSettings(), Deadline(10.0))
    known = max(result.boundary.lower, result.best.verified_gamma if result.best else 0.0)
    assert result.certified_upper is None or result.certified_upper >= known
    socp = design(problem, structure, method="socp", poles="binomial", bandwidth=3e-4)
    assert result.certified_upper is None or result.certified_upper >= socp.gamma


JOINT_LIKE = InnerLoopProblem(integral_weight(1, 1.0), makeweight(0.01, 50.0, 3.0, order=2))


@pytest.mark.parametrize("method", ["socp", "lmi"])
@pytest.mark.parametrize("time_limit", [0.01, 0.1, 0.3])
def test_convex_routes_with_a_short_time_limit_return_or_raise_a_typed_error(method, time_limit):
    """socp/lmi, the bounded-run-time property: when the H-infinity start and the
    first family's scan used up the time limit, the second family's scan tried no
    bandwidth and bandwidth_search crashed with ValueError (max() of an empty
    sequence); without any verified filter the route called the problem infeasible."""
    try:
        result = design(JOINT_LIKE, Structure(5, 2, 1), method=method, time_limit=time_limit)
    except TimeLimitError as error:
        assert error.status is Status.TIME_LIMIT and error.statistics is not None
        assert "time limit" in str(error)
        return
    assert result.gamma > 0


def test_socp_reports_time_limit_when_the_bandwidth_scan_was_cut_short(monkeypatch):
    """socp: the deadline passed before the families' scan; the route returned the
    design at the H-infinity poles with status CONVERGED (and skipped the pole
    updates), hiding that the search had been cut short."""
    import qconvex.routes.pole_choice as pole_choice

    original = pole_choice.bandwidth_search

    def expire_then_scan(problem, structure, family, settings, deadline, *args, **kwargs):
        deadline.time_limit = 1e-9
        return original(problem, structure, family, settings, deadline, *args, **kwargs)

    monkeypatch.setattr(pole_choice, "bandwidth_search", expire_then_scan)
    # without the embedded full-order filter, which reaches the bound here and skips the scan
    monkeypatch.setattr(pole_choice, "_full_order_start", lambda *args: (None, 0))
    result = design(JOINT_LIKE, Structure(5, 2, 1), method="socp", time_limit=60.0)
    assert result.details.pole_source == "hinf start" and result.gamma > 0
    assert result.statistics.status is Status.TIME_LIMIT
    assert "time limit" in result.statistics.message


def test_socp_keeps_the_bandwidth_scan_design_when_time_runs_out_after_the_scan(monkeypatch):
    """socp, "return what is known": the deadline expired between the bandwidth scan
    and the re-solve of its winner at the full tolerance; the re-solve found no
    filter and the route raised TimeLimitError, discarding the scan's verified design."""
    import qconvex.routes.pole_choice as pole_choice

    original = pole_choice.bandwidth_search
    scans = []

    def scan_then_expire(problem, structure, family, settings, deadline, *args, **kwargs):
        search = original(problem, structure, family, settings, deadline, *args, **kwargs)
        scans.append(search)
        if len(scans) == 2:
            deadline.time_limit = 1e-9   # the limit passes right after the last scan
        return search

    monkeypatch.setattr(pole_choice, "bandwidth_search", scan_then_expire)
    result = design(JOINT_LIKE, Structure(5, 2, 1), method="socp", hinf_start=False, time_limit=60.0)
    assert result.statistics.status is Status.TIME_LIMIT
    # the scans rank on the base grid and its windows (screened figures, upper bounds
    # of the certified ones); their best filter is returned, certified
    best_scan = max(max(search.gammas) for search in scans)
    assert best_scan * (1 - 1e-3) <= result.gamma <= best_scan * (1 + 1e-9)
    assert result.details.certified
    assert "bandwidth search" in result.statistics.message


def test_pole_updates_cut_by_the_deadline_report_time_limit(monkeypatch):
    """socp pole updates: a convex-concave step cut short by the deadline returned no
    step, and update_poles reported CONVERGED ("found no higher gamma")."""
    import qconvex.convex.poles as poles
    from qconvex.convex.parametrization import ScaledFilter
    from qconvex.families import family_denominator
    from qconvex.limits import Deadline
    from qconvex.routes.socp import SocpRoute

    structure = Structure(5, 2, 1)
    settings = SocpRoute().fixed_pole_settings()
    deadline = Deadline(60.0)
    start = poles.design_fixed_poles(
        JOINT_LIKE, ScaledFilter.from_denominator(family_denominator("binomial", 5, 20.0), structure),
        settings, deadline)

    def step_cut_by_the_deadline(problem, current, frequencies, settings, trust_radius, deadline):
        deadline.time_limit = 1e-9
        return None, frequencies, 0

    monkeypatch.setattr(poles, "_checked_step", step_cut_by_the_deadline)
    record = poles.update_poles(JOINT_LIKE, start, settings, deadline, 5, 0.9, 1e-3)
    assert record.status is Status.TIME_LIMIT and record.n_updates == 0
    assert record.result.verified_gamma == start.verified_gamma


PEAKED_PROBLEM = InnerLoopProblem(
    integral_weight(2, 0.022490546058357805),
    0.00010519618738232224 * (s / 6.807693586937413e-05 + 1) / (s / 1.9953848777458363 + 1))


@pytest.mark.parametrize("numerator, denominator", [
    ([1.0, 37.33989413006697, 201.4449606871723, 580.6227233184977],
     [1.0, 37.33989413006697, 201.4449606871723, 607.8947597208679, 785.9554395293848,
      0.0007261813718144862]),
    ([1.0, 6.214189037985079, 19.889567103343367],
     [1.0, 6.214189037985079, 19.889567103343367, 28.20901254363853, 0.9521556814905086,
      0.2979012827094087, 9.476855041709312e-07]),
])
def test_certified_gamma_is_not_above_a_dense_grid_when_the_stacked_gain_has_two_peaks(
        oracle, numerator, denominator):
    """socp route, Omega(5, 2, 2) and Omega(6, 4, 2): the certified gamma of (29) was
    1e-3 and 3e-4 above the dense-grid value.  AB13DD returned the stacked gain at
    w = 0 and the level-set check missed the higher of two peaks (0.25 and 0.70
    rad/s) because the Hamiltonian's eigenvalues lay far off the imaginary axis."""
    q_filter = FilterCoefficients(np.array(numerator), np.array(denominator))
    result = evaluate(PEAKED_PROBLEM, q_filter)
    dense = oracle.dense_gamma(PEAKED_PROBLEM, q_filter, 1e-9, 1e9, points=200_000)
    assert result.gamma <= dense.gamma * (1 + 1e-9)
    assert result.gamma >= dense.gamma * (1 - 1e-6)


def test_fixed_poles_without_free_coefficients_are_evaluated_not_solved():
    """socp, thorough profile: n = k + q with fixed binomial poles (no free numerator
    coefficient) and an improper W_TD = 5e-4 (s/2.67e-6 + 1)^2: the one-variable cone
    solve ended AlmostSolved and the route raised SolverError instead of the typed
    InfeasibleError.  The poles fix the filter, so it is evaluated exactly when the cone
    solve fails (the message then says so); where Clarabel proves the bound infeasible
    itself (OpenBLAS's Sandybridge and Prescott kernels) its own message names the
    peak.  Either way the error is the typed InfeasibleError with the peak 1.5."""
    s = control.tf("s")
    corner = 2.6730064086633115e-06
    problem = InnerLoopProblem(integral_weight(1, 0.01),
                               5.000000000000001 * 0.0001 * (s / corner + 1) * (s / corner + 1))
    with pytest.raises(InfeasibleError, match=r"fix the whole filter .* = 1\.5 >= 1|peaks at >= 1\.5 > 1"):
        design(problem, Structure(3, 2, 1), "socp", poles="binomial", bandwidth=8.4527884516029e-05)
    # a feasible n = k + q design is the family filter itself, with its exact gamma
    feasible = InnerLoopProblem(integral_weight(1, 1.0), makeweight(0.01, 100.0, 4.0))
    result = design(feasible, Structure(3, 2, 1), "socp", poles="binomial", bandwidth=30.0)
    exact = evaluate(feasible, classical_filter("binomial", Structure(3, 2, 1), 30.0))
    # two evaluations of one filter (its coefficients assembled two ways) agree to the
    # evaluator's bracket width
    assert result.gamma == pytest.approx(exact.gamma, rel=GAMMA_TOLERANCE)


def test_bandwidth_search_looks_below_its_band_when_nothing_there_is_feasible():
    """socp, ci profile after the strategies changed: Omega(2, 2 - 1, 1) with an improper
    W_TD of gain 2.4e7 s (corners 2.9e-6 .. 1e-2 rad/s): no family bandwidth of the
    scan band (a decade beyond the corners) met ||W_TD Q|| < 1 and the route raised
    InfeasibleError, but bandwidths near 3e-9 rad/s are feasible.  The search now
    tries up to LOW_BANDWIDTH_DECADES below its band before giving up."""
    performance = control.tf([9.05732601e-01, 1.02801630e-04],
                             [5.29663444e+03, 1.07311896e+00, 1.40571442e-05, 4.76430987e-11])
    robustness = control.tf([6.90239804e+14, 1.17837519e+10, 6.28936529e+04, 9.97700064e-02],
                            [2.84942671e+07, 2.13520086e+03, 1.00000000e+00])
    problem = InnerLoopProblem(performance, robustness)
    result = design(problem, Structure(2, 1, 1), "socp")
    assert result.gamma > 0 and result.details.bandwidth < 2.9e-6 / 10.0
    assert evaluate(problem, result.q_filter).robustness_norm < 1.0


def _omega_532_problem() -> InnerLoopProblem:
    return InnerLoopProblem(integral_weight(2, 0.041783036664662175),
                            makeweight(0.00016368165214278085, 0.00042756288615158623,
                                       67.2981361838245, order=2))


def test_every_feasible_riccati_verdict_has_a_stable_closed_loop():
    """hinf route, Omega(5, 3, 2) (#16): with OpenBLAS's Haswell, Sandybridge and
    Prescott kernels the unscaled pencil (||D12|| = 3e-9) accepted every gamma from 0.68
    to 1.0 times the optimum with closed loops whose poles reached +760 rad/s, and no
    candidate verified.  A feasible verdict must come with a stable closed loop (the
    level-1 controller of a stabilising X >= 0 stabilises); the test then falls back to
    the scaled pencil.  Checked here on the closed loop itself, independently of the
    kernel that produced the subspace."""
    import scipy.linalg
    from qconvex.hinf.riccati import riccati_test
    from qconvex.hinf.synthesis import setup_synthesis

    setup = setup_synthesis(_omega_532_problem(), Structure(5, 3, 2))
    feasible = 0
    for gamma in 8.404e-8 * np.linspace(0.5, 1.0, 26):
        test = riccati_test(setup.plant.matrices(gamma), setup.central)
        if test.feasible:
            feasible += 1
            poles = scipy.linalg.eigvals(test.filter.a, test.filter.e)
            assert np.all(poles[np.isfinite(poles)].real < 0.0), gamma
        else:
            assert test.reason in ("at the boundary", "unstable closed loop",
                                   "X not positive semidefinite", "imaginary-axis eigenvalues"), test.reason
    assert feasible >= 10   # the optimum is 8.31e-8: most of the band below it is feasible


def test_hinf_designs_when_the_effort_row_of_a_high_order_pseudo_plant_is_tiny():
    """hinf route, Omega(7, 4, 1) (#18): the effort row reached |W_TD| at 1e3 times
    the highest corner for every pseudo plant, so for rel(P~) = 3 eps was 9.4e-16
    (R22 = 1e-31 next to R11 ~ 1): the Riccati test rejected every gamma down to 4e-34
    (a false InfeasibleError) on a problem where the SOCP verifies 4.1e-4.  The corner
    now sits at 1e3^(1/rel(P~)) times the highest corner."""
    problem = InnerLoopProblem(
        integral_weight(1, 0.041495404263436286),
        makeweight(0.00013489628825916533, 0.0008452788451602897, 2.0092314171986563, order=1))
    structure = Structure(7, 4, 1)
    result = design(problem, structure, method="hinf")
    assert result.details.control_effort > 1e-12
    socp = design(problem, structure, method="socp", poles="binomial", bandwidth=1e-4)
    assert max(result.gamma, socp.gamma) <= result.bracket.upper
    assert result.coefficients.relative_degree == 4 and result.coefficients.internal_model_order == 1


def test_hinf_through_29_on_a_loop_whose_derived_performance_weight_has_no_integrator():
    """hinf route through (29), a DC motor with an integrator under a lead controller,
    Omega(5, 2, 1) (#17): the derived W_C had no integrator, so no zero of 1 - Q sat
    near s = 0 and (10) moved the zero nearest s = 0, one root of a complex pair: every
    candidate failed with "a root set of Q is not closed under conjugation".  The
    synthesis now gives W_C the missing integral factors and (10) moves real zeros and
    pairs whole."""
    from qconvex import ClosedLoopProblem

    problem = ClosedLoopProblem(50 / (s * (0.02 * s + 1)), 0.5 * (s / 10 + 1) / (s / 100 + 1),
                                makeweight(0.1, 150.0, 4.0, order=2), 1 / ((s + 1e-3) * (s + 2e-3)))
    structure = Structure(5, 2, 1)
    result = design(problem, structure, method="hinf")
    assert result.gamma > 0.0
    assert result.coefficients.internal_model_order == 1
    assert result.coefficients.relative_degree == 2


def test_hinf_designs_when_the_zero_of_1_minus_q_nearest_zero_is_not_at_minus_lambda():
    """hinf_limit(problem, 3) with a low-pass W_C (#19): the synthesis with the added
    integral factor (s + mu)/s put the zero of 1 - Q nearest s = 0 at -mu, not -lambda,
    so (10) moved it and every candidate had a pole at +9e-6 rad/s (SolverError).  The
    projected form of (10) keeps the synthesised poles and verifies."""
    from qconvex import hinf_limit

    problem = InnerLoopProblem(
        makeweight(17.179083871575877, 0.01383566378971781, 0.0014723403830078118, order=1),
        makeweight(0.00014757065332758945, 0.00018923436186449755, 31.76938385983653, order=1))
    limit = hinf_limit(problem, 3)
    assert limit.gamma > 0.0 and limit.design.coefficients.internal_model_order == 0
    assert limit.gamma <= limit.upper
    classical = design(problem, Structure(3, 3, 0), method="binomial")
    assert classical.gamma <= limit.upper


def test_sampled_socp_bound_is_never_below_its_verified_design():
    """socp sampled (with the sampled H-infinity start), Omega(3, 2, 0), time_limit = 0.5:
    |W_TD| rises from 0.01 to 1.1e8 (at z = -1); with the all-pass pseudo plant alone the
    synthesis' Riccati verdicts were noise, its "certified" bound 1.5e-6 stopped the pole
    search and was reported as design.bracket.upper below the verified gamma 7e-4."""
    from qconvex import hinf_limit
    from qconvex.sampled import SampledProblem, tustin_weight

    ts = 0.0007380038265374092
    first_order = lambda z, p: (s / z + 1) / (s / p + 1)  # noqa: E731
    w = 1.2416523075924109
    performance = (integral_weight(0, 61.80164001384158) * first_order(12.161860006463678, 1.0185913880541169)
                   * first_order(0.6194410750767811, 0.7498942093324558))
    robustness = (0.01 * (s**2 / w**2 + 2 * 0.05 * s / w + 1) * (s / 0.760326276940182 + 1)
                  / (s / 851.3757085324668 + 1) / (s / 176.246805758933 + 1) / (s / 85137.57085324668 + 1))
    problem = SampledProblem(tustin_weight(performance, ts), tustin_weight(robustness, ts), ts)
    structure = Structure(3, 2, 0)
    families = design(problem, structure, method="socp", hinf_start=False)
    result = design(problem, structure, method="socp")
    assert result.bracket.upper is None or result.gamma <= result.bracket.upper * (1 + 1e-6)
    assert result.gamma >= families.gamma * (1 - 1e-3)
    # the synthesis with the roll-off factor comes near the SOCP's figure (0.0616); with
    # |W_TD(-1)| = 1.1e8 its verified full-order gamma depends on the BLAS kernel
    # (0.0612 with AVX-512 kernels, 0.0515 with OpenBLAS Haswell), so the assertion is
    # that it is of the SOCP's size: before the fix the full-order Q verified at 2.5e-6
    limit = hinf_limit(problem, 2, 0)
    assert limit.gamma >= 0.5 * families.gamma
    assert not limit.upper_certified or limit.upper >= families.gamma * (1 - 1e-6)

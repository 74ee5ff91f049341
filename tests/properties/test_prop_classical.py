"""Property tests of the classical routes (binomial, Butterworth, Bessel) on random problems.

See ``checks.py`` for the properties and ``strategies.py`` for the problems.
"""

from __future__ import annotations

import control
import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qconvex import InnerLoopProblem, Structure, design
from qconvex.errors import InfeasibleError, TimeLimitError
from qconvex.families import FAMILIES, classical_filter

from checks import check_design, check_search_error, check_time, log, run
from strategies import Case, examples, infeasible_cases, inner_loop_cases, performance_weights, sampled_cases

#: Time limits of the bounded-run-time property (s).
TIME_LIMITS = st.sampled_from([0.2, 1.0, 3.0])


@settings(max_examples=examples(10))
@given(case=inner_loop_cases(classical=True), family=st.sampled_from(FAMILIES), time_limit=TIME_LIMITS)
def test_classical_designs_on_random_problems(case, family, time_limit):
    outcome = run(design, case.problem, case.structure, method=family, time_limit=time_limit)
    log("classical", family, case, outcome, time_limit=time_limit)
    if outcome.error is not None:
        # the problems are feasible for every family at a low bandwidth (strategies.py):
        # only running out of time is an acceptable failure
        check_time(outcome, time_limit)
        check_search_error(outcome, time_limit, (TimeLimitError,))
        return
    check_design(case, outcome, time_limit)
    scan = outcome.result.details.scan_gammas
    assert outcome.result.gamma >= max(scan) * (1 - 1e-12)   # the best verified point is returned


@settings(max_examples=examples(6))
@given(case=sampled_cases(classical=True), family=st.sampled_from(FAMILIES), time_limit=TIME_LIMITS)
def test_classical_sampled_designs_on_random_problems(case, family, time_limit):
    outcome = run(design, case.problem, case.structure, method=family, time_limit=time_limit)
    if outcome.error is not None:
        log("classical sampled", family, case, outcome, time_limit=time_limit)
        check_time(outcome, time_limit)
        # a family bandwidth must stay inside the delta disc (|1 + Ts p| < 1): at a
        # coarse sampling time the bandwidth that q and k need may not exist
        check_search_error(outcome, time_limit, (TimeLimitError, InfeasibleError))
        return
    note = check_design(case, outcome, time_limit)
    log("classical sampled", family, case, outcome, time_limit=time_limit, note=note)


@settings(max_examples=examples(4))
@given(case=st.one_of(infeasible_cases(classical=True), infeasible_cases(classical=True, sampled=True)),
       family=st.sampled_from(FAMILIES))
def test_classical_routes_reject_an_infeasible_robustness_bound(case, family):
    """|W_TD(0)| >= 1 (|W_TD(z = 1)| >= 1): no filter of any structure meets ||W_TD Q|| < 1."""
    outcome = run(design, case.problem, case.structure, method=family, time_limit=2.0)
    log("classical infeasible", family, case, outcome)
    assert outcome.error is not None, "a design was returned for an infeasible problem"
    check_search_error(outcome, 2.0, (InfeasibleError,))
    assert "W_TD" in str(outcome.error)


@st.composite
def constant_bound_cases(draw):
    """W_TD = c < 1 constant with c times the family's peak of |Q| >= 1 (q >= 1).

    The peak of |Q| of a classical filter does not depend on its bandwidth, so no
    bandwidth meets ||W_TD Q||_inf < 1 although |W_TD(0)| < 1 passes the structure check.
    """
    family = draw(st.sampled_from(FAMILIES))
    q = draw(st.integers(1, 2))
    k = draw(st.integers(1, 4))
    structure = Structure(k + q, k, q)
    omega = np.logspace(-3, 3, 60_001)
    peak = float(np.abs(classical_filter(family, structure, 1.0).response(omega)).max())
    level = draw(st.floats(1.0 / peak * 1.001, 0.999))
    assume(level * peak >= 1.0)
    weight, text, corners, _ = draw(performance_weights(q))
    problem = InnerLoopProblem(weight, control.tf([level], [1.0]))
    return family, Case(problem, structure, f"W_C = {text}; W_TD = {level!r} (peak {peak:.4f})",
                        tuple(corners))


@settings(max_examples=examples(4))
@given(data=constant_bound_cases())
def test_classical_routes_report_a_family_that_cannot_meet_the_bound(data):
    family, case = data
    outcome = run(design, case.problem, case.structure, method=family, time_limit=5.0)
    log("classical constant bound", family, case, outcome)
    assert outcome.error is not None, "a design was returned although no bandwidth is feasible"
    check_search_error(outcome, 5.0, (InfeasibleError, TimeLimitError))

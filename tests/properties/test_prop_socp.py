"""Property tests of the SOCP route on random continuous and sampled problems.

See ``checks.py`` for the properties and ``strategies.py`` for the problems.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qconvex import InnerLoopProblem, design, evaluate
from qconvex.errors import InfeasibleError, TimeLimitError
from qconvex.families import FAMILIES, classical_filter

from checks import check_against_limit, check_design, check_search_error, check_time, log, run
from strategies import Case, examples, infeasible_cases, inner_loop_cases, sampled_cases

#: Time limits of the bounded-run-time property (s).
TIME_LIMITS = st.sampled_from([0.5, 2.0, 4.0])


@settings(max_examples=examples(8))
@given(case=inner_loop_cases(), time_limit=TIME_LIMITS)
def test_socp_designs_on_random_problems(case, time_limit):
    outcome = run(design, case.problem, case.structure, method="socp", time_limit=time_limit)
    if outcome.error is not None:
        log("socp", "socp", case, outcome, time_limit=time_limit)
        check_time(outcome, time_limit)
        check_search_error(outcome, time_limit, (TimeLimitError,))
        return
    check_design(case, outcome, time_limit)
    result = outcome.result
    if result.details.certified and result.statistics.status.value == "converged":
        # the certificate loop ends when the verified gamma is within the tolerance
        # of the gridded one
        assert result.claimed_gamma <= result.gamma / (1 - 1e-3) * (1 + 1e-9)
    limit = check_against_limit(case, result)
    log("socp", "socp", case, outcome, time_limit=time_limit, limit=limit)


@settings(max_examples=examples(6))
@given(case=sampled_cases(), time_limit=TIME_LIMITS)
def test_socp_sampled_designs_on_random_problems(case, time_limit):
    outcome = run(design, case.problem, case.structure, method="socp", time_limit=time_limit)
    if outcome.error is not None:
        log("socp sampled", "socp", case, outcome, time_limit=time_limit)
        check_time(outcome, time_limit)
        check_search_error(outcome, time_limit, (TimeLimitError,))
        return
    note = check_design(case, outcome, time_limit)
    # the sampled limit (the H-infinity synthesis on the circle) bounds the design
    limit = check_against_limit(case, outcome.result)
    log("socp sampled", "socp", case, outcome, time_limit=time_limit, note=note, limit=limit)


@settings(max_examples=examples(4))
@given(case=st.one_of(infeasible_cases(), infeasible_cases(sampled=True)),
       method=st.sampled_from(["socp", "lmi", "hinf"]))
def test_every_method_rejects_an_infeasible_robustness_bound(case, method):
    """|W_TD(0)| >= 1 (|W_TD(z = 1)| >= 1): no filter of any structure meets ||W_TD Q|| < 1."""
    outcome = run(design, case.problem, case.structure, method=method, time_limit=2.0)
    log("infeasible", method, case, outcome)
    assert outcome.error is not None, "a design was returned for an infeasible problem"
    check_search_error(outcome, 2.0, (InfeasibleError,))


@st.composite
def fixed_pole_infeasible_cases(draw):
    """Poles fixed with no free numerator coefficient (n = k + q): Q is unique, and W_TD
    is scaled so that ||W_TD Q||_inf >= 1 exactly while |W_TD(0)| < 1."""
    case = draw(inner_loop_cases(classical=True))
    family = draw(st.sampled_from(FAMILIES))
    corner = float(np.min(case.problem.characteristic_frequencies()))
    bandwidth = corner * 10.0 ** draw(st.floats(0.0, 3.0))
    q_filter = classical_filter(family, case.structure, bandwidth)
    base = evaluate(case.problem, q_filter).robustness_norm
    margin = draw(st.floats(1.001, 3.0))
    low = case.problem.robustness_at_zero()
    assume(low * margin / base < 0.5)
    scale = margin / base
    problem = InnerLoopProblem(case.problem.performance_weight,
                               control.tf([scale], [1.0]) * case.problem.robustness_weight)
    return (family, bandwidth,
            Case(problem, case.structure, f"{scale!r} * ({case.text}); poles {family} at {bandwidth!r}",
                 case.corners))


@settings(max_examples=examples(4))
@given(data=fixed_pole_infeasible_cases(), method=st.sampled_from(["socp", "lmi"]))
def test_fixed_poles_that_cannot_meet_the_bound_are_reported(data, method):
    family, bandwidth, case = data
    outcome = run(design, case.problem, case.structure, method=method, poles=family,
                  bandwidth=bandwidth, time_limit=4.0)
    log("fixed poles infeasible", method, case, outcome)
    assert outcome.error is not None, "a design was returned although ||W_TD Q||_inf >= 1"
    check_search_error(outcome, 4.0, (InfeasibleError, TimeLimitError))

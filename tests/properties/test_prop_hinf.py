"""Property tests of the H-infinity route and of hinf_limit on random problems.

See ``checks.py`` for the properties and ``strategies.py`` for the problems (W_C with
q + 1 integrators or none, as the route needs).
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from qconvex import Structure, design
from qconvex.errors import SolverError, TimeLimitError

from checks import check_against_limit, check_design, check_search_error, check_time, log, run
from strategies import examples, inner_loop_cases, sampled_cases

#: Time limits of the bounded-run-time property (s).
TIME_LIMITS = st.sampled_from([0.5, 2.0, 4.0])


@settings(max_examples=examples(10))
@given(case=inner_loop_cases(hinf=True), reduce_order=st.booleans(), time_limit=TIME_LIMITS)
def test_hinf_designs_on_random_problems(case, reduce_order, time_limit):
    outcome = run(design, case.problem, case.structure, method="hinf", reduce_order=reduce_order,
                  time_limit=time_limit)
    log("hinf", "hinf", case, outcome, time_limit=time_limit, reduce_order=reduce_order)
    if outcome.error is not None:
        check_time(outcome, time_limit)
        # a SolverError carries the certified bracket: the synthesis found no candidate
        # that survives verification (see FAILURES.md for the remaining class)
        check_search_error(outcome, time_limit, (TimeLimitError, SolverError))
        return
    result = outcome.result
    full_order = result.details.full_order
    # with reduce_order the filter has the structure's n, below or above the full order
    check_design(case, outcome, time_limit, honours_order=reduce_order)
    if not reduce_order:
        assert result.coefficients.order == full_order
    if result.details.relaxed_upper is not None:
        # the certified bound holds for the full-order filter too
        assert result.details.full_order_gamma <= result.details.relaxed_upper * (1 + 1e-6)


@settings(max_examples=examples(6))
@given(case=inner_loop_cases(hinf=True))
def test_hinf_limit_succeeds_wherever_the_hinf_design_does(case):
    """hinf_limit(problem, k, q) is the full-order design of Omega(k + q, k, q): it
    succeeds exactly where the route designs that structure, with the same verified
    figure, and its certified bound covers the design.  With the default q
    ((integrators of W_C) - 1, at least 0) the same holds for that q."""
    from qconvex import hinf_limit

    k, q = case.structure.relative_degree, case.structure.internal_model_order
    default = max(getattr(case.problem.performance, "integrators", 0) - 1, 0)
    calls = {q: (q,)} | ({default: ()} if default != q else {})   # q -> hinf_limit's q argument
    for order, argument in calls.items():
        outcome = run(design, case.problem, Structure(k + order, k, order), method="hinf")
        log("hinf_limit", "hinf", case, outcome, internal_model_order=order)
        limit = run(hinf_limit, case.problem, k, *argument)
        log("hinf_limit", "hinf_limit", case, limit, internal_model_order=order)
        if outcome.error is not None:
            # no failure of its own, and none hidden: the same typed error
            assert type(limit.error) is type(outcome.error), (limit.error, outcome.error)
            continue
        assert limit.error is None, f"hinf_limit failed where design succeeded: {limit.error}"
        assert limit.result.gamma == outcome.result.gamma
        if limit.result.upper_certified:
            assert outcome.result.gamma <= limit.result.upper * (1 + 1e-6)


@settings(max_examples=examples(5))
@given(case=sampled_cases(), reduce_order=st.booleans(), time_limit=TIME_LIMITS)
def test_hinf_sampled_designs_on_random_problems(case, reduce_order, time_limit):
    """The synthesis on the circle (w-plane image): structure in samples, verified gamma,
    the certified bound over it, and the sampled limit over the design."""
    outcome = run(design, case.problem, case.structure, method="hinf", reduce_order=reduce_order,
                  time_limit=time_limit)
    if outcome.error is not None:
        log("hinf sampled", "hinf", case, outcome, time_limit=time_limit, reduce_order=reduce_order)
        check_time(outcome, time_limit)
        check_search_error(outcome, time_limit, (TimeLimitError, SolverError))
        return
    note = check_design(case, outcome, time_limit, honours_order=reduce_order)
    result = outcome.result
    if result.details.relaxed_upper is not None:
        assert result.details.full_order_gamma <= result.details.relaxed_upper * (1 + 1e-6)
    limit = check_against_limit(case, result)
    log("hinf sampled", "hinf", case, outcome, time_limit=time_limit, reduce_order=reduce_order,
        note=note, limit=limit)

"""Property tests of the H-infinity route and of hinf_limit on random problems.

See ``checks.py`` for the properties and ``strategies.py`` for the problems (W_C with
q + 1 integrators or none, as the route needs).
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from qconvex import design
from qconvex.errors import InvalidStructureError, SolverError, TimeLimitError

from checks import check_design, check_search_error, check_time, log, run
from strategies import examples, inner_loop_cases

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
        if reduce_order and isinstance(outcome.error, InvalidStructureError):
            # documented: a full-order Q of order below n has nothing to reduce
            assert "nothing to reduce" in str(outcome.error)
            return
        # a SolverError carries the certified bracket: the synthesis found no candidate
        # that survives verification (clustered roots of a full-order Q over many decades)
        check_search_error(outcome, time_limit, (TimeLimitError, SolverError))
        return
    result = outcome.result
    full_order = result.details.full_order
    check_design(case, outcome, time_limit, honours_order=reduce_order)
    if not reduce_order:
        assert result.coefficients.order == full_order
    if result.details.relaxed_upper is not None:
        # the certified bound holds for the full-order filter too
        assert result.details.full_order_gamma <= result.details.relaxed_upper * (1 + 1e-6)

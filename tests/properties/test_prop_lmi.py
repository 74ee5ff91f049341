"""Property tests of the LMI route on random problems (see ``checks.py``, ``strategies.py``)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from qconvex import design
from qconvex.errors import TimeLimitError

from checks import check_against_limit, check_design, check_search_error, check_time, log, run
from strategies import examples, inner_loop_cases

#: Time limits of the bounded-run-time property (s).
TIME_LIMITS = st.sampled_from([0.5, 2.0, 4.0])


@settings(max_examples=examples(5))
@given(case=inner_loop_cases(max_order=6), time_limit=TIME_LIMITS)
def test_lmi_designs_on_random_problems(case, time_limit):
    outcome = run(design, case.problem, case.structure, method="lmi", time_limit=time_limit)
    if outcome.error is not None:
        log("lmi", "lmi", case, outcome, time_limit=time_limit)
        check_time(outcome, time_limit)
        check_search_error(outcome, time_limit, (TimeLimitError,))
        return
    check_design(case, outcome, time_limit)
    limit = check_against_limit(case, outcome.result)
    log("lmi", "lmi", case, outcome, time_limit=time_limit, limit=limit)

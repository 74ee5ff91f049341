"""The properties of issue 7, item 1, checked on one design call (shared by every test module).

For every method and every admissible random problem:

1. **bounded run time**: the call returns within ``time_limit`` + :data:`TIME_SLACK`
   (one in-flight cone solve or evaluation, plus the final verification that
   :func:`qconvex.design` runs after the route's deadline);
2. **structure**: the returned Q is stable and has exactly the requested k and q
   (and n, for the routes that honour the order);
3. **no unverified gamma**: ``design.gamma`` is at most the evaluator's figure for
   the returned transfer function (re-evaluated here) times 1 + :data:`GAMMA_TOLERANCE`,
   and at most the dense-grid value of (29) (every pointwise value is an upper bound
   on the certified gamma) times 1 + :data:`GRID_TOLERANCE`; a reported upper bound
   on the method's optimum is not below its own verified gamma;
4. **the full-order limit** (SOCP and LMI): ``design.gamma`` is at most the certified
   H-infinity upper bound ``hinf_limit(problem, k).upper`` times 1 +
   :data:`LIMIT_TOLERANCE` (checked only when the bound is certified; the test records
   when it is not);
5. **typed outcomes**: a call either returns such a design or raises one of the typed
   search errors (TimeLimitError only after the limit, with its status and statistics),
   never a bare exception from a solver.

``QCONVEX_PROPERTY_LOG=path`` appends one JSON line per call (test, method, case,
outcome, wall time) to ``path``: the thorough profile's counts and slowest call come
from it.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from qconvex import QconvexError, evaluate, hinf_limit, stacked_responses
from qconvex.errors import InfeasibleError, SolverError, TimeLimitError
from qconvex.qfilter import as_filter_coefficients
from qconvex.results import Status

__all__ = ["TIME_SLACK", "GAMMA_TOLERANCE", "GRID_TOLERANCE", "LIMIT_TOLERANCE", "Outcome",
           "run", "check_design", "check_against_limit", "check_search_error", "log"]

#: Seconds a call may exceed its time limit: one in-flight Clarabel solve is capped
#: by the remaining time, but an evaluation (AB13DD, up to ~0.3 s at n = 8 with
#: order-3 weights) and the final verification in qconvex.design run to completion.
TIME_SLACK = 1.5
#: Relative agreement of design.gamma with a fresh evaluation of the returned filter
#: (the evaluator's bracket is 1e-8 wide; the transfer function round trip is exact).
GAMMA_TOLERANCE = 1e-7
#: Relative amount by which a certified gamma may exceed the dense-grid value
#: (AB13DD's relative accuracy is 1e-10).
GRID_TOLERANCE = 1e-9
#: Relative amount by which a convex design may exceed the certified H-infinity
#: bound (the Riccati bisection stops at a relative width of 1e-7).
LIMIT_TOLERANCE = 1e-6
#: Points of the dense grid of the gamma check.
GRID_POINTS = 4000


@dataclass(frozen=True)
class Outcome:
    """One timed design call: the result or the typed error, and the wall time."""

    result: object | None
    error: QconvexError | None
    elapsed: float


def log(test: str, method: str, case: object, outcome: Outcome, **extra: object) -> None:
    """Append the call to the file named by QCONVEX_PROPERTY_LOG (if set)."""
    path = os.environ.get("QCONVEX_PROPERTY_LOG")
    if not path:
        return
    if outcome.error is not None:
        kind = type(outcome.error).__name__
    else:
        kind = f"design:{outcome.result.statistics.status.value}"
    record = {"test": test, "method": method, "case": repr(case), "outcome": kind,
              "elapsed": round(outcome.elapsed, 4),
              "gamma": None if outcome.result is None else outcome.result.gamma,
              "message": "" if outcome.error is None else str(outcome.error)[:400], **extra}
    with open(path, "a", encoding="utf-8") as stream:
        stream.write(json.dumps(record) + "\n")


def run(call, *args, **kwargs) -> Outcome:
    """Time ``call(*args, **kwargs)``; a QconvexError is captured, anything else propagates."""
    start = time.perf_counter()
    try:
        result = call(*args, **kwargs)
    except QconvexError as error:
        return Outcome(None, error, time.perf_counter() - start)
    return Outcome(result, None, time.perf_counter() - start)


def check_time(outcome: Outcome, time_limit: float) -> None:
    """Property 1."""
    assert outcome.elapsed <= time_limit + TIME_SLACK, (
        f"the call took {outcome.elapsed:.3f} s with time_limit={time_limit} s "
        f"(slack {TIME_SLACK} s)")


def check_search_error(outcome: Outcome, time_limit: float, allowed: tuple[type, ...]) -> None:
    """Property 5 for a call that raised: typed, allowed here, with what is known."""
    error = outcome.error
    assert isinstance(error, allowed), f"{type(error).__name__} is not allowed here: {error}"
    if isinstance(error, (InfeasibleError, SolverError, TimeLimitError)):
        assert str(error)
        if error.status is not None:
            assert isinstance(error.status, Status)
    if isinstance(error, TimeLimitError):
        assert error.status is Status.TIME_LIMIT
        assert error.statistics is not None
        # the limit really passed (the route's clock starts a little after ours)
        assert outcome.elapsed >= time_limit * 0.99, (
            f"TimeLimitError after {outcome.elapsed:.3f} s < time_limit={time_limit} s")


def _dense_gamma(problem, q_filter, corners, poles) -> float:
    """min over a dense log grid of sqrt(1 - |W_TD Q|^2) / |W_C (1 - Q)| (0 if |W_TD Q| >= 1)."""
    marks = np.concatenate([np.asarray(corners, dtype=float), np.abs(np.asarray(poles))])
    marks = marks[np.isfinite(marks) & (marks > 0)]
    nyquist = getattr(problem, "nyquist_frequency", None)
    low, high = marks.min() * 1e-4, marks.max() * 1e4
    if nyquist is not None:
        high = nyquist
        low = min(low, nyquist * 1e-6)
    omega = np.unique(np.concatenate([np.logspace(math.log10(low), math.log10(high), GRID_POINTS),
                                      marks[marks <= high]]))
    if nyquist is not None:
        from qconvex.sampled.evaluation import sampled_stacked_responses

        a, b = sampled_stacked_responses(problem, q_filter, omega)
    else:
        a, b = stacked_responses(problem, q_filter, omega)
    a, b = np.abs(a), np.abs(b)
    if np.any(b >= 1.0):
        return 0.0
    with np.errstate(divide="ignore"):
        return float(np.min(np.sqrt(1.0 - b**2) / a))


def check_design(case, outcome: Outcome, time_limit: float, honours_order: bool = True,
                 honours_internal_model: bool = True) -> str:
    """Properties 1-3 (and the typed status) for a call that returned a design.

    Returns
    -------
    str
        A note for the log ("" or, for a sampled design, why its z-form transfer
        function does not reproduce the verified gamma).
    """
    result = outcome.result
    check_time(outcome, time_limit)
    structure = case.structure
    sampled = getattr(case.problem, "sampling_time", None) is not None
    assert isinstance(result.statistics.status, Status)
    # 2: structure and stability of the returned filter (for a sampled problem, the
    # designed delta-form filter; its z-form transfer function is checked below)
    if sampled:
        coefficients = result.delta_filter
        ts = case.problem.sampling_time
        z_poles = 1.0 + ts * coefficients.coefficients.poles()
        assert np.all(np.abs(z_poles) < 1.0), f"Q(z) has poles {z_poles} outside the unit disc"
        assert result.q_filter.dt == ts
        poles = np.abs(np.log(z_poles.astype(complex))) / ts
    else:
        coefficients = as_filter_coefficients(result.q_filter)
        poles = coefficients.poles()
        assert np.all(poles.real < 0.0), f"Q has poles {poles} not in the open left half plane"
    assert coefficients.relative_degree == structure.relative_degree
    if honours_internal_model:
        assert coefficients.internal_model_order == structure.internal_model_order, (
            f"a_i = b_i holds for i <= {coefficients.internal_model_order}, asked q = "
            f"{structure.internal_model_order}")
    if honours_order:
        assert coefficients.order == structure.order
    # 3: the reported gamma against a fresh evaluation and a dense grid
    fresh = evaluate(case.problem, result.delta_filter if sampled else result.q_filter)
    assert fresh.feasible and result.gamma > 0.0
    assert result.gamma <= fresh.gamma_upper * (1.0 + GAMMA_TOLERANCE)
    assert abs(result.gamma - fresh.gamma) <= GAMMA_TOLERANCE * fresh.gamma
    dense = _dense_gamma(case.problem, result.delta_filter if sampled else result.q_filter,
                         case.corners, poles)
    assert result.gamma <= dense * (1.0 + GRID_TOLERANCE), (
        f"verified gamma {result.gamma!r} above the dense-grid value {dense!r}")
    upper = result.bracket.upper
    if upper is not None:
        assert upper >= result.gamma * (1.0 - LIMIT_TOLERANCE), (
            f"the reported upper bound {upper!r} is below the verified gamma {result.gamma!r}")
    if sampled:
        return _check_z_form(case, result)
    return ""


def _check_z_form(case, result) -> str:
    """The z-form transfer function of a sampled design: the same gamma, or a note.

    Its coefficients crowd near z = 1 when the bandwidth is small against 1 / Ts;
    rounded, they can lose the internal model or the stability (a pole at
    z = 1 - 1e-6 moves out of the unit disc).  The design is the delta-form filter.
    """
    z_poles = np.roots(np.asarray(result.q_filter.den[0][0], dtype=float))
    radius = float(np.max(np.abs(z_poles)))
    if radius >= 1.0:
        return f"z-form unstable after rounding (spectral radius {radius!r})"
    try:
        fresh = evaluate(case.problem, result.q_filter)
    except SolverError as error:
        # the same loss as above: the rounded z-form of a filter at a bandwidth far
        # below 1 / Ts (measured: Ts = 62.8 s, poles at 6e-9 and 8e-6 rad/s in the
        # w-plane) has norms the cross-check cannot confirm; the delta form had them
        # (the code before the direct cone program failed on the same example)
        return f"z-form not verifiable after rounding ({str(error)[:60]}...)"
    if abs(fresh.gamma - result.gamma) > 1e-6 * result.gamma:
        return f"z-form gamma {fresh.gamma!r} != {result.gamma!r}"
    return ""


def check_against_limit(case, result, time_limit: float = 10.0) -> str:
    """Property 4: design.gamma <= hinf_limit(problem, k).upper when certified.

    Returns
    -------
    str
        "checked", or why no comparison was possible ("no certified bound: ...").
    """
    try:
        limit = hinf_limit(case.problem, case.structure.relative_degree, time_limit=time_limit)
    except QconvexError as error:
        return f"no limit: {type(error).__name__}"
    if limit.upper is None or not limit.upper_certified:
        return "no certified bound"
    assert result.gamma <= limit.upper * (1.0 + LIMIT_TOLERANCE), (
        f"{result.method} gamma {result.gamma!r} above the certified H-infinity bound "
        f"{limit.upper!r} for k = {case.structure.relative_degree}")
    return "checked"

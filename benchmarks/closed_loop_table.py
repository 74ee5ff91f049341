"""The closed-loop problem (20): every route as a fraction of the certified limit of (20).

Run:  python benchmarks/closed_loop_table.py [--q 0 1] [--extra 0 2 4] [--family] [case ...]

For each case (default: every built-in case, and two loops that are not built in: a
rigid body under a PD loop and a DC motor with an integrator under a lead controller),
each internal-model order q (default 0 and 1) and each structure n = k + q + extra
(default extra = 0, 2, 4), the table prints, for every route:

* gamma(20): the verified gamma of (20) (``qconvex.evaluate(problem, Q)``) on
  continuous frequency, whatever route made Q, and ``/limit``: that figure over the
  certified upper bound of ``qconvex.hinf_limit(problem, k, q)`` (the full-order
  H-infinity synthesis of (20) itself: its ``upper`` bounds the gamma of (20) of every
  stable Q of relative degree >= k), so 1.000 is the best any filter can do;
* gamma(29): for the routes through (29), the verified gamma of (29) on the derived
  weights (the figure the route optimised);
* ||W_T T||: ||W_T T||_inf of (16);
* with ``--family``: the plant-family figures of the built-in cases (stable count over
  the perturbation set by the Nyquist criterion with the exact delay, worst small-gain
  figure max_w |Delta_i T|);
* time: seconds of the design (weight derivation included for the (29) routes).

Routes: ``socp (20)``, the direct SOCP of (20); ``socp (29) fit`` and ``socp (29) data``,
the SOCP on (29) with the certified rational weights and with the bounds themselves as
data (:func:`qconvex.closed_loop.derive_weights`); ``hinf (29)``, the paper's route
(full order; ``reduced`` to n for n > k + q); ``hinf (20)``, the full-order synthesis
of (20) itself (the limit's own filter) and ``hinf (20) reduced`` to n; ``binomial
(29)`` at n = k + q; ``socp (20) all starts``, the direct SOCP started also from every
other route's filter of order <= n and from the best such design of the lower n
(``extra_starts``): at least every route, non-decreasing in n.
"""

from __future__ import annotations

import argparse
import time

import control

import qconvex as qc
from qconvex.cases import CASE_NAMES, load_case

s = control.tf("s")


def rigid_body(q: int) -> qc.ClosedLoopProblem:
    """A rigid body 1/(0.01 s^2) under a filtered PD loop, W_SD integral (not a built-in case)."""
    return qc.ClosedLoopProblem(1 / (0.01 * s**2), 1.0 + 0.14 * s / (s / 500 + 1),
                                qc.makeweight(0.05, 200.0, 3.0, order=1), qc.integral_weight(q, 2.0))


def dc_motor(q: int) -> qc.ClosedLoopProblem:
    """A DC motor 50/(s (0.02 s + 1)) under a lead controller, W_SD with q + 1 slow poles."""
    sensitivity = 1 / (s + 1e-3)
    for index in range(q):
        sensitivity = sensitivity / (s + (index + 2) * 1e-3)
    return qc.ClosedLoopProblem(50 / (s * (0.02 * s + 1)), 0.5 * (s / 10 + 1) / (s / 100 + 1),
                                qc.makeweight(0.1, 150.0, 4.0, order=2), sensitivity)


USER_LOOPS = {"rigid_body_pd": rigid_body, "dc_motor_lead": dc_motor}


def problem_of(name: str, q: int) -> tuple[qc.ClosedLoopProblem, int, object]:
    if name in USER_LOOPS:
        return USER_LOOPS[name](q), 2, None
    case = load_case(name)
    return (qc.ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                                 case.sensitivity_weight(q)), case.relative_degree, case)


def print_row(label, result, limit, elapsed, case=None, problem=None) -> None:
    inner = "-" if getattr(result, "inner_gamma", None) is None else f"{result.inner_gamma:.4g}"
    fraction = "-" if limit is None or not limit.upper else f"{result.gamma / limit.upper:.4f}"
    line = (f"  {label:<22} {result.coefficients.order:>2} {result.gamma:>10.5g} {fraction:>7} "
            f"{inner:>10} {result.robust_stability_norm:>8.4f}")
    if case is not None:
        family = qc.check_plant_family(problem, result.q_filter, case.perturbed_plants, delay=case.delay)
        line += f" {family.stable_count:>3}/{len(family.checks):<3} {family.worst_small_gain:>7.3f}"
    print(line + f" {elapsed:>6.1f}", flush=True)


def run(name: str, q: int, extras: tuple[int, ...], family: bool) -> None:
    problem, k, case = problem_of(name, q)
    print(f"\n=== {name}, q = {q}: {problem.precondition}", flush=True)
    start = time.perf_counter()
    try:
        limit = qc.hinf_limit(problem, k, q, time_limit=60.0)
        print(f"    limit of (20): gamma {limit.gamma:.6g} (full order {limit.design.coefficients.order}), "
              f"upper {limit.upper:.6g} ({'certified' if limit.upper_certified else 'synthesis problem'}), "
              f"{time.perf_counter() - start:.1f} s")
    except qc.QconvexError as error:
        limit = None
        print(f"    limit of (20) failed: {type(error).__name__}: {str(error)[:100]}")
    start = time.perf_counter()
    fitted = problem.derive_weights()
    fit_time = time.perf_counter() - start
    start = time.perf_counter()
    data = problem.derive_weights(kind="data")
    data_time = time.perf_counter() - start
    print(f"    weights: {fitted.description} ({fit_time:.1f} s); {data.description}")
    header = (f"  {'route':<22} {'n':>2} {'gamma(20)':>10} {'/limit':>7} {'gamma(29)':>10} "
              f"{'||W_T T||':>8}" + (f" {'stable':>7} {'max|dT|':>7}" if family and case else "")
              + f" {'time':>6}")
    best_below = None
    for extra in sorted(extras):
        structure = qc.Structure(k + q + extra, k, q)
        print(f"\n  {structure}\n{header}\n  " + "-" * (len(header) - 2))
        runs = []
        if extra == 0:
            runs.append(("binomial (29)", "binomial", dict(weights=fitted), fit_time))
        runs += [("hinf (29)", "hinf", dict(weights=fitted), fit_time)]
        if extra > 0:
            runs.append(("hinf (29) reduced", "hinf", dict(weights=fitted, reduce_order=True), fit_time))
            runs.append(("hinf (20) reduced", "hinf", dict(formulation="direct", reduce_order=True), 0.0))
        runs += [
            ("socp (29) fit", "socp", dict(formulation="sufficient", weights=fitted), fit_time),
            ("socp (29) data", "socp", dict(formulation="sufficient", weights=data), data_time),
            ("socp (20)", "socp", {}, 0.0),
        ]
        found = []
        for label, method, options, extra_time in runs:
            start = time.perf_counter()
            try:
                result = qc.design(problem, structure, method, **options)
            except qc.QconvexError as error:
                print(f"  {label:<22} failed: {type(error).__name__}: {str(error)[:90]}")
                continue
            found.append(result)
            print_row(label, result, limit, time.perf_counter() - start + extra_time,
                      case if family else None, problem)
        # every other route's filter and the best lower-order one as starts: the direct
        # design at least as good as every route and non-decreasing in n
        starts = [r for r in found if r.coefficients.order <= structure.order]
        starts += [best_below] if best_below is not None else []
        start = time.perf_counter()
        try:
            result = qc.design(problem, structure, "socp", extra_starts=starts)
        except qc.QconvexError as error:
            print(f"  {'socp (20) all starts':<22} failed: {type(error).__name__}: {str(error)[:90]}")
        else:
            print_row("socp (20) all starts", result, limit, time.perf_counter() - start,
                      case if family else None, problem)
            if best_below is None or result.gamma >= best_below.gamma:
                best_below = result
    if limit is not None:
        print_row("hinf (20) full order", limit.design, limit, limit.statistics.wall_time,
                  case if family else None, problem)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=list(CASE_NAMES) + list(USER_LOOPS))
    parser.add_argument("--q", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--extra", nargs="+", type=int, default=[0, 2, 4])
    parser.add_argument("--family", action="store_true", help="plant-family checks (built-in cases)")
    options = parser.parse_args()
    for name in options.cases:
        for q in options.q:
            run(name, q, tuple(options.extra), options.family)


if __name__ == "__main__":
    main()

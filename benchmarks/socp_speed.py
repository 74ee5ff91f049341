"""Benchmark (a): speed of design(method="socp") against a hand-written cvxpy bisection.

For the built-in two-inertia joint (q = 1, k = 2) and n = 4, 6, 8, with the same fixed
binomial poles for both (bandwidth chosen once by a bandwidth search, not timed):

* ``design(problem, structure, method="socp", poles="binomial", bandwidth=...)``:
  1000-point starting grid, gamma to 1e-3 relative, continuous certificate, the
  median of REPEATS runs (design() includes its own final verification);
* the baseline a user would write: bisection on gamma, each step a cvxpy
  feasibility problem ||[gamma W_C (1 - Q); W_TD Q]||_2 <= 1 at all 1000 grid
  points, rebuilt and solved with Clarabel, bracket doubled from gamma = 1 until
  infeasible, stopped at 1e-3 relative width; a solver failure counts as
  infeasible, as in a hand-written loop (same exact (29) forms and frequency
  scaling as the library, so the comparison is about the algorithm, not about
  conditioning); its final filter is verified with the same evaluator ("verified"),
  and so, for fairness, is every feasible iterate ("best iter", a figure a plain
  loop would not know).

Then runs benchmark (b) (``socp_vs_limit.py``).  Run: ``python benchmarks/socp_speed.py``
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import cvxpy as cp
import numpy as np

from qconvex import Structure, design, evaluate, family_denominator
from qconvex.cases import load_case
from qconvex.convex.frequency_data import affine_rows, apply_step
from qconvex.convex.parametrization import ScaledFilter
from qconvex.grids import frequency_grid

REPEATS = 7
TOLERANCE = 1e-3
GRID_POINTS = 1000


def baseline(problem, structure, bandwidth):
    """Plain bisection, cvxpy problem rebuilt at every step; returns (gamma, filter, steps)."""
    start = ScaledFilter.from_denominator(
        family_denominator("binomial", structure.order, bandwidth), structure)
    omega = frequency_grid(problem, GRID_POINTS, include=np.abs(start.poles()))
    rows = affine_rows(problem, start, omega)

    def feasible(gamma):
        x = cp.Variable(rows.n_variables)
        u = rows.performance + rows.performance_matrix @ x
        v = rows.robustness + rows.robustness_matrix @ x
        stacked = cp.vstack([gamma * cp.real(u), gamma * cp.imag(u), cp.real(v), cp.imag(v)])
        problem_ = cp.Problem(cp.Minimize(0), [cp.norm(stacked, 2, axis=0) <= 1])
        try:
            problem_.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return False, None  # what a hand-written loop does: not optimal = infeasible
        return problem_.status == cp.OPTIMAL, x.value

    steps = 0
    lo, hi, best = 0.0, 1.0, None
    iterates = []
    while True:  # bracket by doubling
        ok, x = feasible(hi)
        steps += 1
        if not ok:
            break
        lo, best, hi = hi, x, 2 * hi
        iterates.append(x)
    while hi - lo > TOLERANCE * hi:
        mid = 0.5 * (lo + hi)
        ok, x = feasible(mid)
        steps += 1
        if ok:
            lo, best = mid, x
            iterates.append(x)
        else:
            hi = mid
    def verified(x):
        return evaluate(problem, apply_step(start, x, free_denominator=False).coefficients()).gamma

    return verified(best), max(verified(x) for x in iterates), steps


def run():
    case = load_case("two_inertia_joint")
    q, k = 1, case.relative_degree
    problem = case.inner_loop_problem(q)
    print(f"(a) design(method='socp') vs rebuilt-cvxpy bisection; two_inertia_joint, k={k}, q={q}, "
          f"{GRID_POINTS}-point grid, gamma to {TOLERANCE:g}; cores: {os.cpu_count()}")
    header = (f"{'n':>2} {'bandwidth':>9} | {'socp median (ms)':>16} {'min':>6} {'max':>6} "
              f"{'solves':>6} {'grid':>5} {'verified':>10} | {'baseline (s)':>12} {'steps':>5} "
              f"{'verified':>10} {'best iter':>10} | {'speed-up':>8}")
    print(header)
    print("-" * len(header))
    for n in (4, 6, 8):
        structure = Structure(n, k, q)
        chosen = design(problem, structure, method="socp", poles="binomial")
        bandwidth = chosen.details.bandwidth
        times, result = [], None
        for _ in range(REPEATS):
            start = time.perf_counter()
            result = design(problem, structure, method="socp", poles="binomial",
                            bandwidth=bandwidth, grid_points=GRID_POINTS, tolerance=TOLERANCE)
            times.append(time.perf_counter() - start)
        start = time.perf_counter()
        base_gamma, base_best, steps = baseline(problem, structure, bandwidth)
        base_time = time.perf_counter() - start
        median = statistics.median(times)
        print(f"{n:>2} {bandwidth:9.4g} | {median * 1e3:16.1f} {min(times) * 1e3:6.1f} "
              f"{max(times) * 1e3:6.1f} {result.statistics.n_solves:6d} {result.details.grid_size:5d} "
              f"{result.gamma:10.6g} | {base_time:12.2f} {steps:5d} {base_gamma:10.6g} {base_best:10.6g} | "
              f"{base_time / median:7.1f}x")


if __name__ == "__main__":
    run()
    if "--speed-only" not in sys.argv:
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import socp_vs_limit

        socp_vs_limit.run()

"""Benchmark (b): verified gamma of the convex routes as a fraction of the H-infinity limit.

For the built-in two-inertia joint (k = 2, q = 0 and 1) and n = k + q + 1 ... k + q + 4:

* socp, family poles with bandwidth search (``pole_updates=0``);
* socp with the default pole search and convex-concave pole updates;
* lmi with the default pole choice;

each as a fraction of the full-order H-infinity limit ``qconvex.hinf_limit(problem, k)``
(contract: ``.gamma`` verified achieved, ``.upper`` upper bound on the full-order
optimum).  If ``hinf_limit`` is not available yet, the gammas are printed and the
fractions are marked pending.

Run: ``python benchmarks/socp_vs_limit.py``
"""

from __future__ import annotations

import time

import qconvex
from qconvex import Structure, design
from qconvex.cases import load_case

TIME_LIMIT = 60.0


def limit_for(problem, k):
    """(gamma, upper) of the H-infinity limit, or None when the route is not there."""
    hinf_limit = getattr(qconvex, "hinf_limit", None)
    if hinf_limit is None:
        return None
    limit = hinf_limit(problem, k)
    return limit.gamma, limit.upper


def run(orders_above: int = 4) -> None:
    case = load_case("two_inertia_joint")
    k = case.relative_degree
    print("\n(b) verified gamma / full-order H-infinity limit (two_inertia_joint, k = 2)")
    header = f"{'q':>2} {'n':>2} | {'socp family':>12} {'socp update':>12} {'lmi':>12} | " \
             f"{'limit':>10} {'fam/lim':>7} {'upd/lim':>7} {'lmi/lim':>7} | times (s)"
    print(header)
    print("-" * len(header))
    for q in (0, 1):
        problem = case.inner_loop_problem(q)
        limit = limit_for(problem, k)
        for n in range(k + q + 1, k + q + 1 + orders_above):
            structure = Structure(n, k, q)
            values, times = [], []
            for method, options in (("socp", dict(pole_updates=0)), ("socp", {}), ("lmi", {})):
                start = time.perf_counter()
                try:
                    values.append(design(problem, structure, method=method,
                                         time_limit=TIME_LIMIT, **options).gamma)
                except qconvex.QconvexError as error:
                    print(f"   {method} {options} failed: {type(error).__name__}: {error}")
                    values.append(float("nan"))
                times.append(time.perf_counter() - start)
            if limit is None:
                fractions = "pending" + " " * 17
                limit_text = "pending"
            else:
                fractions = " ".join(f"{v / limit[0]:7.3f}" for v in values)
                limit_text = f"{limit[0]:.5g}"
            print(f"{q:>2} {n:>2} | " + " ".join(f"{v:12.5g}" for v in values)
                  + f" | {limit_text:>10} {fractions} | " + " ".join(f"{t:.1f}" for t in times))
    if limit_for(case.inner_loop_problem(0), k) is None:
        print("qconvex.hinf_limit is not on this branch yet: fractions pending")


if __name__ == "__main__":
    run()

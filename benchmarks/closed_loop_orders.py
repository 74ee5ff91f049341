"""How the direct (20) SOCP approaches the limit of (20) as the filter order grows.

Run:  python benchmarks/closed_loop_orders.py [case:q ...] [--extra 0 8] [--time-limit 300]

For each problem (a built-in case or a loop of ``closed_loop_table.py`` with its q;
default the three HDD cases with q = 0 and 1) the direct SOCP of (20) is designed at
every order n = k + q + extra for extra in the given range (default 0 to 8) by
:func:`qconvex.design_orders` (each order started also from the best design of the
order below, so gamma is non-decreasing in n).  Printed per order: the verified gamma
of (20), its fraction of the certified upper bound of ``qconvex.hinf_limit`` on (20)
(the optimum over all stable Q of relative degree >= k), and the seconds of that
order's design.  The order of the limit's own filter is printed with the limit.

A fraction that keeps rising with n says that a gap at a low order is the order's
(a filter of that order cannot follow the optimal Q), not the search's; the random
multi-start check of ``closed_loop_multistart.py`` asks the second question directly.
"""

from __future__ import annotations

import argparse
import time

import qconvex as qc
from closed_loop_table import problem_of

DEFAULT_PROBLEMS = ["hdd_nss_v1:0", "hdd_nss_v1:1", "hdd_nss_v2:0", "hdd_nss_v2:1",
                    "hdd_fpw:0", "hdd_fpw:1"]


def run(name: str, q: int, extras: range, time_limit: float) -> None:
    problem, k, _ = problem_of(name, q)
    start = time.perf_counter()
    limit = qc.hinf_limit(problem, k, q)
    limit_time = time.perf_counter() - start
    print(f"{name} q={q} k={k}: limit of (20) {limit.upper:.6g} (verified {limit.gamma:.6g}, "
          f"its filter of order {limit.design.coefficients.order}; {limit_time:.1f} s)")
    orders = [k + q + extra for extra in extras]
    times: list[float] = []
    best: qc.Design | None = None
    for n in orders:  # design_orders, one order at a time so that each is timed
        start = time.perf_counter()
        starts = (best,) if best is not None else ()
        found = qc.design(problem, qc.Structure(n, k, q), "socp", extra_starts=starts,
                          time_limit=time_limit)
        times.append(time.perf_counter() - start)
        if best is None or found.gamma >= best.gamma:
            best = found
        print(f"  n={n:>2} (k+q+{n - k - q}): gamma(20) {found.gamma:12.6g}  "
              f"/limit {found.gamma / limit.upper:.4f}  {times[-1]:6.1f} s  "
              f"{found.status.name}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*", default=DEFAULT_PROBLEMS,
                        help="case:q (a built-in case or a loop of closed_loop_table.py)")
    parser.add_argument("--extra", nargs=2, type=int, default=[0, 8], metavar=("FIRST", "LAST"),
                        help="n - k - q from FIRST to LAST")
    parser.add_argument("--time-limit", type=float, default=300.0,
                        help="seconds per design (default 300)")
    arguments = parser.parse_args()
    extras = range(arguments.extra[0], arguments.extra[1] + 1)
    for item in arguments.problems:
        name, q = item.split(":")
        run(name, int(q), extras, arguments.time_limit)


if __name__ == "__main__":
    main()

"""Benchmark (b): verified gamma of the convex routes as a fraction of the H-infinity limit.

For the built-in two-inertia joint (k = 2, q = 0, 1, 2) and n = k + q + 1 ... k + q + 4:

* ``family``: socp, family poles with bandwidth search (``pole_updates=0``,
  ``hinf_start=False``);
* ``fam+upd``: socp, the family start with convex-concave pole updates (the default
  before the H-infinity start, ``hinf_start=False``);
* ``hinf``: socp with ``poles="hinf"``, the poles of the full-order H-infinity Q without
  its artefacts, reduced to order n (no updates);
* ``hinf+upd``: the same start with the default number of pole updates;
* ``default``: socp with the default search (H-infinity start and families, the better
  one gets the updates, both skipped near the certified bound);
* ``lmi``: lmi with the default pole choice;

each as a fraction of the verified full-order H-infinity limit
``qconvex.hinf_limit(problem, k).gamma`` and of its certified upper bound ``.upper``
(which bounds every filter of relative degree k), with the time of each design
(same process, one after the other).

Run: ``python benchmarks/socp_vs_limit.py``  (about four minutes on 2 cores)
"""

from __future__ import annotations

import math
import time

import qconvex
from qconvex import Structure, design, hinf_limit
from qconvex.cases import load_case
from qconvex.routes.socp import DEFAULT_POLE_UPDATES

TIME_LIMIT = 60.0
VARIANTS = (
    ("family", "socp", dict(pole_updates=0, hinf_start=False)),
    ("fam+upd", "socp", dict(hinf_start=False)),
    ("hinf", "socp", dict(poles="hinf")),
    ("hinf+upd", "socp", dict(poles="hinf", pole_updates=DEFAULT_POLE_UPDATES)),
    ("default", "socp", {}),
    ("lmi", "lmi", {}),
)


def _cell(value: float, reference: float | None) -> str:
    if not (math.isfinite(value) and value > 0) or reference is None:
        return "-"
    return f"{value / reference:.4f}"


def run(orders_above: int = 4) -> None:
    case = load_case("two_inertia_joint")
    k = case.relative_degree
    names = [name for name, _, _ in VARIANTS]
    print("(b) verified gamma / full-order H-infinity limit (two_inertia_joint, k = 2)\n")
    print("Each cell: gamma / limit.gamma  (gamma / limit.upper); '-' = the variant raised "
          "(InfeasibleError: the reduced H-infinity poles admit no ||W_TD Q|| < 1).\n")
    header = ["q", "n", "limit.gamma", "limit.upper"] + names
    rows, times = [], []
    for q in (0, 1, 2):
        problem = case.inner_loop_problem(q)
        start = time.perf_counter()
        limit = hinf_limit(problem, k)
        limit_time = time.perf_counter() - start
        for n in range(k + q + 1, k + q + 1 + orders_above):
            structure = Structure(n, k, q)
            cells, spent = [], []
            for name, method, options in VARIANTS:
                start = time.perf_counter()
                try:
                    value = design(problem, structure, method=method, time_limit=TIME_LIMIT,
                                   **options).gamma
                except qconvex.QconvexError:
                    value = math.nan
                spent.append(time.perf_counter() - start)
                cells.append(f"{_cell(value, limit.gamma)} ({_cell(value, limit.upper)})")
            rows.append([str(q), str(n), f"{limit.gamma:.6g}", f"{limit.upper:.6g}"] + cells)
            times.append([str(q), str(n), f"{limit_time:.2f}"] + [f"{t:.1f}" for t in spent])
            print(" ".join(rows[-1]), "|", " ".join(times[-1][2:]), flush=True)
    print()
    _table(header, rows)
    print("Time of each design [s] (hinf_limit: the full-order H-infinity search alone):\n")
    _table(["q", "n", "hinf_limit"] + names, times)


def _table(header: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"
    print(line(header))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(line(r))
    print()


if __name__ == "__main__":
    run()

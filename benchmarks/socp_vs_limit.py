"""Benchmark (b): verified gamma of the convex routes as a fraction of the H-infinity limit.

For each built-in case (``--case NAME``, repeatable; default: every case of
:data:`qconvex.cases.CASE_NAMES`), q = 0, 1, 2 and n = k + q + 1 ... k + q + 4:

* ``family``: socp, family poles with bandwidth search (``pole_updates=0``,
  ``hinf_start=False``);
* ``fam+ccp``: the best family start with convex-concave pole updates
  (``hinf_start=False, pole_search="convex-concave", pole_starts=1``: the default of
  the code before the trust-region search);
* ``fam+tr``: the family starts with the trust-region pole search
  (``hinf_start=False``);
* ``hinf``: socp with ``poles="hinf"``, the poles of the full-order H-infinity Q without
  its artefacts, reduced to order n (no updates);
* ``hinf+tr``: the same start with the trust-region pole search;
* ``default``: socp with the default search (H-infinity, reduced H-infinity and
  family starts, the best ``pole_starts`` refined by the trust-region search);
* ``warm``: the default, with the best design of order n - 1 of this column as an extra
  start (``extra_starts``, as :func:`qconvex.design_orders` does): never below order
  n - 1;
* ``lmi``: lmi with the default pole choice;

each as a fraction of the verified full-order H-infinity limit
``qconvex.hinf_limit(problem, k).gamma`` (``--upper``: also of its certified upper bound
``.upper``, which bounds every filter of relative degree k), with the time of each design
(same process, one after the other).  ``--variants a,b`` runs a subset.

Run: ``python benchmarks/socp_vs_limit.py [--case two_inertia_joint] [--variants default,lmi]``
"""

from __future__ import annotations

import argparse
import math
import time

import qconvex
from qconvex import Structure, design, hinf_limit
from qconvex.cases import CASE_NAMES, load_case

TIME_LIMIT = 60.0
#: Accepted trust-region steps allowed from given poles (the steps bound them anyway).
GIVEN_POLE_STEPS = 60
VARIANTS = (
    ("family", "socp", dict(pole_updates=0, hinf_start=False)),
    ("fam+ccp", "socp", dict(hinf_start=False, pole_search="convex-concave", pole_starts=1)),
    ("fam+tr", "socp", dict(hinf_start=False)),
    ("hinf", "socp", dict(poles="hinf")),
    ("hinf+tr", "socp", dict(poles="hinf", pole_updates=GIVEN_POLE_STEPS)),
    ("default", "socp", {}),
    ("warm", "socp", {"warm": True}),
    ("lmi", "lmi", {}),
)


def _cell(value: float, reference: float | None) -> str:
    if not (math.isfinite(value) and value > 0) or reference is None:
        return "-"
    return f"{value / reference:.4f}"


def run(cases: tuple[str, ...] = ("two_inertia_joint",), variants: tuple[str, ...] | None = None,
        orders_above: int = 4, upper: bool = False, time_limit: float = TIME_LIMIT) -> None:
    chosen = [v for v in VARIANTS if variants is None or v[0] in variants]
    names = [name for name, _, _ in chosen]
    print("(b) verified gamma / full-order H-infinity limit; '-' = the variant raised "
          "(e.g. InfeasibleError: the reduced H-infinity poles admit no ||W_TD Q|| < 1).")
    print("Each cell: gamma / limit.gamma" + ("  (gamma / limit.upper)" if upper else "") + "\n")
    header = ["case", "q", "n", "limit.gamma", "limit.upper"] + names
    rows, times = [], []
    for case_name in cases:
        case = load_case(case_name)
        k = case.relative_degree
        for q in (0, 1, 2):
            problem = case.inner_loop_problem(q)
            start = time.perf_counter()
            limit = hinf_limit(problem, k)
            limit_time = time.perf_counter() - start
            best: dict[str, object] = {}  # the best design so far of each warm variant
            for n in range(k + q + 1, k + q + 1 + orders_above):
                structure = Structure(n, k, q)
                cells, spent = [], []
                for name, method, options in chosen:
                    options = dict(options)
                    if options.pop("warm", False) and name in best:
                        options["extra_starts"] = [best[name]]
                    start = time.perf_counter()
                    try:
                        found = design(problem, structure, method=method, time_limit=time_limit,
                                       **options)
                        value = found.gamma
                        if name not in best or value >= best[name].gamma:
                            best[name] = found
                    except qconvex.QconvexError:
                        value = math.nan
                    spent.append(time.perf_counter() - start)
                    cell = _cell(value, limit.gamma)
                    if upper:
                        cell += f" ({_cell(value, limit.upper)})"
                    cells.append(cell)
                rows.append([case_name, str(q), str(n), f"{limit.gamma:.6g}",
                             f"{limit.upper:.6g}"] + cells)
                times.append([case_name, str(q), str(n), f"{limit_time:.2f}"]
                             + [f"{t:.1f}" for t in spent])
                print(" ".join(rows[-1]), "|", " ".join(times[-1][3:]), flush=True)
    print()
    _table(header, rows)
    print("Time of each design [s] (hinf_limit: the full-order H-infinity search alone):\n")
    _table(["case", "q", "n", "hinf_limit"] + names, times)


def _table(header: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"
    print(line(header))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(line(r))
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=CASE_NAMES,
                        help="a built-in case (repeatable; default: all)")
    parser.add_argument("--variants", default=None,
                        help="comma-separated subset of " + ",".join(v[0] for v in VARIANTS))
    parser.add_argument("--upper", action="store_true", help="also print gamma / limit.upper")
    parser.add_argument("--time-limit", type=float, default=TIME_LIMIT,
                        help="time_limit of each design (s)")
    args = parser.parse_args()
    variants = None if args.variants is None else tuple(args.variants.split(","))
    run(tuple(args.case) if args.case else CASE_NAMES, variants, upper=args.upper,
        time_limit=args.time_limit)


if __name__ == "__main__":
    main()

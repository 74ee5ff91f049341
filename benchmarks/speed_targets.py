"""Benchmark (c): the speed of fixed-order design against the full-order reference.

Three measurements, each as ratios in one run (the machine may be shared):

* ``design``: for every built-in case and q = 0, 1, 2, the default
  ``design(problem, Structure(k + q + 2, k, q), method="socp")`` against
  ``hinf_limit(problem, k)`` on the same problem: the wall time of each (median of
  ``--repeats`` runs, alternating), their ratio, the verified gamma and its fraction
  of the limit; then the median and the largest ratio;
* ``evaluate``: ``qconvex.evaluate`` on (29) for fixed-pole SOCP filters of every
  case, q = 0, 1, 2 and n = k + q + 1 .. min(8, k + q + 4) (designed first, untimed):
  the median time of each and the median over all;
* ``lmi``: the same as ``design`` for ``method="lmi"`` (it shares the pole choice);
* ``cli``: the wall time of ``qconvex demo`` and of ``qconvex compare --case all``
  (each once, in a temporary directory, in subprocesses as a user runs them).

Run: ``python benchmarks/speed_targets.py [design] [evaluate] [lmi] [cli] [--repeats 3]``
(default: design and evaluate).  Set ``OPENBLAS_NUM_THREADS=1`` to compare with
the library's own thread limit.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any, Iterator

from qconvex import InnerLoopProblem, Structure, design, evaluate, hinf_limit
from qconvex.cases import CASE_NAMES, load_case


def _timed(function, repeats: int) -> tuple[float, object]:
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value


def default_rows() -> Iterator[tuple[str, int, InnerLoopProblem, Structure]]:
    """(case, q, problem (29), Structure(k + q + 2, k, q)) of every built-in case, q = 0, 1, 2."""
    for name in CASE_NAMES:
        case = load_case(name)
        k = case.relative_degree
        for q in (0, 1, 2):
            yield name, q, case.inner_loop_problem(q), Structure(k + q + 2, k, q)


def fixed_pole_filters() -> Iterator[tuple[str, int, int, InnerLoopProblem, Any]]:
    """(case, q, n, problem (29), Q) of the evaluate timings: fixed-pole SOCP filters
    (binomial poles, no pole update) of every case, q = 0, 1, 2 and
    n = k + q + 1 .. min(8, k + q + 4), designed here (untimed)."""
    for name in CASE_NAMES:
        case = load_case(name)
        k = case.relative_degree
        for q in (0, 1, 2):
            problem = case.inner_loop_problem(q)
            for n in range(k + q + 1, min(8, k + q + 4) + 1):
                q_filter = design(problem, Structure(n, k, q), method="socp", poles="binomial",
                                  pole_updates=0).q_filter
                yield name, q, n, problem, q_filter


def run_design(method: str, repeats: int) -> None:
    print(f"default {method} at n = k + q + 2 against hinf_limit(problem, k); wall time, "
          f"median of {repeats}")
    header = (f"{'case':<22}{'q':>2}{'n':>3} | {'limit (s)':>9} {'design (s)':>10} "
              f"{'ratio':>6} | {'gamma':>12} {'/limit':>7}")
    print(header)
    print("-" * len(header))
    ratios = []
    for name, q, problem, structure in default_rows():
        k = structure.relative_degree
        limit_times, design_times = [], []
        limit = result = None
        for _ in range(repeats):  # alternate, so that load hits both alike
            t, limit = _timed(lambda: hinf_limit(problem, k), 1)
            limit_times.append(t)
            t, result = _timed(lambda: design(problem, structure, method=method), 1)
            design_times.append(t)
        lt, dt = statistics.median(limit_times), statistics.median(design_times)
        ratios.append(dt / lt)
        print(f"{name:<22}{q:>2}{structure.order:>3} | {lt:9.3f} {dt:10.3f} {dt / lt:6.1f} | "
              f"{result.gamma:12.6g} {result.gamma / limit.gamma:7.4f}", flush=True)
    print(f"\nratio design / hinf_limit: median {statistics.median(ratios):.2f}, "
          f"max {max(ratios):.2f}\n")


def run_evaluate(repeats: int) -> None:
    print(f"evaluate() on (29), fixed-pole SOCP filters (binomial poles); median of {repeats}")
    times = []
    rows = []
    for name, q, n, problem, q_filter in fixed_pole_filters():
        t, evaluation = _timed(lambda: evaluate(problem, q_filter), repeats)
        times.append(t)
        rows.append((name, q, n, t, evaluation.gamma))
    for name, q, n, t, gamma in rows:
        print(f"{name:<22}{q:>2}{n:>3} | {t * 1e3:7.2f} ms | gamma {gamma:.10g}")
    print(f"\nevaluate: median {statistics.median(times) * 1e3:.2f} ms, "
          f"max {max(times) * 1e3:.2f} ms over {len(times)} filters\n")


def run_cli() -> None:
    print("command-line jobs, wall time of one run each")
    commands = (["demo", "--quiet"], ["compare", "--case", "all", "--quiet"])
    with tempfile.TemporaryDirectory() as directory:
        for arguments in commands:
            start = time.perf_counter()
            completed = subprocess.run(
                [sys.executable, "-c", "import sys; from qconvex.cli import main; sys.exit(main())",
                 *arguments], cwd=directory, capture_output=True, text=True)
            elapsed = time.perf_counter() - start
            outcome = "ok" if completed.returncode == 0 else f"exit {completed.returncode}"
            print(f"qconvex {' '.join(arguments):<30} {elapsed:8.1f} s  ({outcome})", flush=True)
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", nargs="*", default=["design", "evaluate"],
                        choices=["design", "evaluate", "lmi", "cli"])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for part in args.parts:
        if part == "evaluate":
            run_evaluate(max(args.repeats, 5))
        elif part == "cli":
            run_cli()
        else:
            run_design("socp" if part == "design" else "lmi", args.repeats)


if __name__ == "__main__":
    main()

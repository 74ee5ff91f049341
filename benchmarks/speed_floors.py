"""Benchmark: where the time of a default design and of an evaluation goes, and its floor.

``speed_targets.py`` measures the speed of fixed-order design against the full-order
reference; this benchmark splits the two largest costs into the part that the
method's guarantees need and the rest, so that a target can be checked against what
is possible at all:

* ``design``: for every built-in case and q = 0, 1, 2, the default
  ``design(problem, Structure(k + q + 2, k, q), method="socp")`` against
  ``hinf_limit(problem, k)``.  The time of the trust-region pole searches (all
  starts) is measured inside the design, and so is the verified gamma of the best
  start before any search.  Columns: the time ratio design / limit, the ratio
  without the searches (what a design that stops at its starts would cost), and the
  best start's gamma as a fraction of the default's (what it would give up).
* ``evaluate``: ``qconvex.evaluate`` on (29) for the fixed-pole SOCP filters of
  ``speed_targets.py evaluate`` (the same rows, from its generators).  The time
  inside SLICOT AB13DD and inside the level tests (the Hamiltonian eigenvalue
  problems that certify each norm, ``qconvex.norms._level_candidates``) is measured
  per evaluation: their sum is the time an evaluation with the same certificate
  would take if every other step (the rows' realisations, the exact samples, the
  polishing, the cross-checks) were free.

The instrumentation wraps the measured functions in this process only (the design
and the evaluation run unchanged; the figures are the same bit for bit).

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/speed_floors.py [design] [evaluate] [--repeats 5]``
(default: both; ``--repeats`` is the number of timed runs of each evaluation).
"""

from __future__ import annotations

import argparse
import statistics
import time
from contextlib import contextmanager
from typing import Callable, Iterator

import qconvex.norms as norms
import qconvex.routes.pole_choice as pole_choice
from qconvex import design, evaluate, hinf_limit
from speed_targets import default_rows, fixed_pole_filters


class _Stopwatch:
    """Time and calls spent in the wrapped functions since the last reset, and values
    the wrappers record (the gammas of the starts handed to the pole search)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.records: list[float] = []

    def reset(self) -> None:
        self.seconds.clear()
        self.calls.clear()
        self.records.clear()

    def wrap(self, label: str, function: Callable) -> Callable:
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start
                self.calls[label] = self.calls.get(label, 0) + 1
        return timed


@contextmanager
def _patched(module: object, name: str, replacement: Callable) -> Iterator[None]:
    original = getattr(module, name)
    setattr(module, name, replacement)
    try:
        yield
    finally:
        setattr(module, name, original)


def run_design() -> None:
    print("default socp at n = k + q + 2 against hinf_limit(problem, k): time split")
    header = (f"{'case':<22}{'q':>2}{'n':>3} | {'limit (s)':>9} {'design (s)':>10} "
              f"{'search (s)':>10} | {'ratio':>6} {'no search':>9} | {'best start':>10}")
    print(header)
    print("-" * len(header))
    watch = _Stopwatch()
    original = pole_choice.search_poles

    def search(problem, start, *args, **kwargs):
        watch.records.append(start.verified_gamma)
        return original(problem, start, *args, **kwargs)

    ratios, floors, fractions, shares = [], [], [], []
    with _patched(pole_choice, "search_poles", watch.wrap("search", search)):
        for name, q, problem, structure in default_rows():
            start = time.perf_counter()
            hinf_limit(problem, structure.relative_degree)
            limit_time = time.perf_counter() - start
            watch.reset()
            start = time.perf_counter()
            result = design(problem, structure, method="socp")
            design_time = time.perf_counter() - start
            searched = watch.seconds.get("search", 0.0)
            best_start = max(watch.records, default=result.gamma)
            ratios.append(design_time / limit_time)
            floors.append((design_time - searched) / limit_time)
            fractions.append(best_start / result.gamma)
            shares.append(searched / design_time)
            print(f"{name:<22}{q:>2}{structure.order:>3} | {limit_time:9.3f} "
                  f"{design_time:10.3f} {searched:10.3f} | {ratios[-1]:6.1f} "
                  f"{floors[-1]:9.1f} | {fractions[-1]:10.4f}", flush=True)
    below = sum(fraction < 0.999 for fraction in fractions)
    print(f"\nratio design / hinf_limit: median {statistics.median(ratios):.2f}, "
          f"max {max(ratios):.2f}; without the pole searches: median "
          f"{statistics.median(floors):.2f}, max {max(floors):.2f}")
    print(f"pole searches: median {100 * statistics.median(shares):.0f} % of a design; "
          f"the best start alone is below 0.999 of the default on {below} of "
          f"{len(fractions)} rows (median {statistics.median(fractions):.4f}, "
          f"min {min(fractions):.4f})\n")


def run_evaluate(repeats: int) -> None:
    print("evaluate() on (29), fixed-pole SOCP filters: time split (ms), median of "
          f"{repeats} for the total")
    header = (f"{'case':<22}{'q':>2}{'n':>3} | {'total':>7} {'AB13DD':>7} {'levels':>7} "
              f"{'floor':>7} | {'norms':>5}")
    print(header)
    print("-" * len(header))
    watch = _Stopwatch()
    totals, floors = [], []
    with _patched(norms, "_ab13dd", watch.wrap("ab13dd", norms._ab13dd)), \
            _patched(norms, "_level_candidates",
                     watch.wrap("levels", norms._level_candidates)):
        for name, q, n, problem, q_filter in fixed_pole_filters():
            times, splits = [], []
            for _ in range(repeats):
                watch.reset()
                start = time.perf_counter()
                evaluate(problem, q_filter)
                times.append(time.perf_counter() - start)
                splits.append((watch.seconds.get("ab13dd", 0.0),
                               watch.seconds.get("levels", 0.0),
                               watch.calls.get("ab13dd", 0)))
            total = statistics.median(times)
            ab13dd = statistics.median(split[0] for split in splits)
            levels = statistics.median(split[1] for split in splits)
            totals.append(total)
            floors.append(ab13dd + levels)
            print(f"{name:<22}{q:>2}{n:>3} | {total * 1e3:7.2f} {ab13dd * 1e3:7.2f} "
                  f"{levels * 1e3:7.2f} {(ab13dd + levels) * 1e3:7.2f} | "
                  f"{splits[0][2]:5d}", flush=True)
    print(f"\nevaluate: median {statistics.median(totals) * 1e3:.2f} ms; AB13DD and the level "
          f"tests alone: median {statistics.median(floors) * 1e3:.2f} ms, max "
          f"{max(floors) * 1e3:.2f} ms over {len(totals)} filters\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", nargs="*", default=["design", "evaluate"],
                        choices=["design", "evaluate"])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    for part in args.parts:
        if part == "design":
            run_design()
        else:
            run_evaluate(args.repeats)


if __name__ == "__main__":
    main()

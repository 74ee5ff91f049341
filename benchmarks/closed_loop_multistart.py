"""Global check of the direct (20) SOCP: many random pole starts against the default.

Run:  python benchmarks/closed_loop_multistart.py [case:q:extra ...] [--starts 24]

For each problem (a built-in case or a loop of ``closed_loop_table.py``, its q, and
n = k + q + extra; default hdd_nss_v1:0:4, two_inertia_joint:1:4, hdd_nss_v1:1:4) the
default ``design(problem, Structure(n, k, q), "socp")`` is compared with one design
whose pole search refines, besides its family starts, ``--starts`` seeded random pole
sets (log-uniform magnitudes over the characteristic frequencies of the rows of (20),
widened by 3 on each side, damping 0.2-0.95 for pairs).  Both as fractions of the
certified upper bound of ``qconvex.hinf_limit`` on (20): when the random starts find
nothing better than the default, the gap to the limit is the order's, not the
search's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import qconvex as qc
from closed_loop_table import problem_of


def random_poles(rng: np.random.Generator, n: int, low: float, high: float) -> list[complex]:
    """n stable poles, closed under conjugation, magnitudes log-uniform in [low, high]."""
    poles: list[complex] = []
    while len(poles) < n:
        w = 10 ** rng.uniform(np.log10(low), np.log10(high))
        if n - len(poles) >= 2 and rng.random() < 0.6:
            zeta = rng.uniform(0.2, 0.95)
            pole = w * (-zeta + 1j * np.sqrt(1 - zeta**2))
            poles += [pole, pole.conjugate()]
        else:
            poles.append(complex(-w))
    return poles


def run(name: str, q: int, extra: int, starts: int, seed: int = 0) -> None:
    problem, k, _ = problem_of(name, q)
    structure = qc.Structure(k + q + extra, k, q)
    limit = qc.hinf_limit(problem, k, q)
    start = time.perf_counter()
    default = qc.design(problem, structure, "socp")
    default_time = time.perf_counter() - start
    corners = problem.rows.characteristic_frequencies()
    rng = np.random.default_rng(seed)
    pole_sets = [random_poles(rng, structure.order, corners[0] / 3, corners[-1] * 3)
                 for _ in range(starts)]
    start = time.perf_counter()
    multi = qc.design(problem, structure, "socp", extra_starts=pole_sets, hinf_start=False,
                      sufficient_start=False, time_limit=600.0)
    multi_time = time.perf_counter() - start
    print(f"{name} q={q} {structure}: default {default.gamma:.6g} "
          f"({default.gamma / limit.upper:.4f}, {default_time:.0f} s); {starts} random starts "
          f"{multi.gamma:.6g} ({multi.gamma / limit.upper:.4f}, {multi_time:.0f} s); "
          f"limit upper {limit.upper:.6g}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*",
                        default=["hdd_nss_v1:0:4", "two_inertia_joint:1:4", "hdd_nss_v1:1:4"])
    parser.add_argument("--starts", type=int, default=24)
    options = parser.parse_args()
    for entry in options.problems:
        name, q, extra = entry.split(":")
        run(name, int(q), int(extra), options.starts)


if __name__ == "__main__":
    main()

"""Benchmark (c): is the default pole choice a local optimum or the order's limit?

An independent global check of the pole search on single structures: a scrambled
Sobol sample of the pole parameters (quadratic factors, log w in the weights' band
widened by a decade on each side, log zeta in [log 0.05, log 5], and a real pole
for odd n), each point solved as a fixed-pole SOCP on a 200-point grid; the best
``--top`` points are certified and refined by the trust-region pole search
(:func:`qconvex.convex.pole_search.search_poles`).  The table lists the verified
gamma of each refined start (as a fraction of the verified H-infinity limit), the
distinct local optima found, and the default design for comparison.

The sample is seeded (``--seed``), so a run is reproducible.  It takes a few minutes
per structure on 2 cores.

Run: ``python benchmarks/pole_landscape.py [--case two_inertia_joint --q 1 --n 5]``
(default: the joint at n = k + q + 1, q = 0, 1, 2, and at (n, q) = (5, 1)).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import scipy.stats.qmc

from qconvex import Structure, design, hinf_limit
from qconvex.cases import CASE_NAMES, load_case
from qconvex.convex.certificate import FixedPoleSettings, design_fixed_poles
from qconvex.convex.frequency_data import affine_rows
from qconvex.convex.gamma_search import GammaSearchSettings, search_gamma
from qconvex.convex.pole_gradient import filter_at
from qconvex.convex.pole_parameters import PoleParameters
from qconvex.convex.pole_search import search_poles
from qconvex.convex.socp import SolverSettings, solve_peak
from qconvex.grids import frequency_grid
from qconvex.limits import Deadline

SAMPLE_GRID_POINTS = 200
SAMPLE_TOLERANCE = 1e-2
DAMPING_RANGE = (0.05, 5.0)
DEFAULT_STRUCTURES = ((0, 3), (1, 4), (2, 5), (1, 5))


def sampled_gamma(problem, structure, parameters, omega) -> float:
    """Gridded fixed-pole optimum (0 when the robustness bound is infeasible)."""
    rows = affine_rows(problem, filter_at(parameters, structure), omega)
    rows_t = rows.transformed(rows.conditioning_transform())
    result = search_gamma(lambda g: solve_peak(rows_t, g, SolverSettings()),
                          rows_t.achieved_gamma,
                          GammaSearchSettings(tolerance=SAMPLE_TOLERANCE), Deadline(None))
    return result.lower


def landscape(case_name: str, q: int, n: int, samples: int, top: int, seed: int) -> None:
    case = load_case(case_name)
    k = case.relative_degree
    problem = case.inner_loop_problem(q)
    structure = Structure(n, k, q)
    limit = hinf_limit(problem, k).gamma
    corners = problem.characteristic_frequencies()
    low, high = math.log(corners[0] / 10.0), math.log(corners[-1] * 10.0)
    lower, upper = [], []
    for _ in range(n // 2):
        lower += [low, math.log(DAMPING_RANGE[0])]
        upper += [high, math.log(DAMPING_RANGE[1])]
    if n % 2:
        lower.append(low)
        upper.append(high)
    points = scipy.stats.qmc.scale(scipy.stats.qmc.Sobol(n, seed=seed).random(samples),
                                   lower, upper)
    omega = frequency_grid(problem, SAMPLE_GRID_POINTS, 3.0)
    start = time.perf_counter()
    values = np.array([sampled_gamma(problem, structure, PoleParameters(n, x), omega)
                       for x in points])
    sample_time = time.perf_counter() - start
    print(f"\n{case_name}, Omega({n}, {k}, {q}): {samples} Sobol points in {sample_time:.0f} s, "
          f"{np.mean(values > 0):.0%} feasible, best sample {values.max() / limit:.4f} of the "
          f"limit {limit:.6g}")
    settings = FixedPoleSettings()
    finals = []
    for index in np.argsort(-values, kind="stable")[:top]:
        if values[index] <= 0:
            break
        parameters = PoleParameters(n, points[index])
        start_design = design_fixed_poles(problem, filter_at(parameters, structure), settings,
                                          Deadline(None))
        if start_design.coefficients is None:
            continue
        found = search_poles(problem, start_design, settings, Deadline(None))
        finals.append(found.result.verified_gamma / limit)
        poles = np.sort_complex(found.result.filter.poles())
        print(f"  start {start_design.verified_gamma / limit:.4f} -> {finals[-1]:.4f}  poles "
              + " ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in poles))
    search_time = time.perf_counter() - start - sample_time
    start = time.perf_counter()
    default = design(problem, structure, method="socp")
    default_time = time.perf_counter() - start
    distinct = sorted(set(round(f, 3) for f in finals), reverse=True)
    print(f"  distinct local optima (3 digits): {distinct}")
    print(f"  best of the multi-start: {max(finals):.4f} ({search_time:.0f} s); "
          f"default design: {default.gamma / limit:.4f} ({default_time:.1f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="two_inertia_joint", choices=CASE_NAMES)
    parser.add_argument("--q", type=int, default=None)
    parser.add_argument("--n", type=int, default=None)
    parser.add_argument("--samples", type=int, default=1024)
    parser.add_argument("--top", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    structures = DEFAULT_STRUCTURES if args.q is None or args.n is None else ((args.q, args.n),)
    for q, n in structures:
        landscape(args.case, q, n, args.samples, args.top, args.seed)


if __name__ == "__main__":
    main()

"""Designing against the plant set itself against designing against one covering W_T.

Run:  python benchmarks/plant_set.py [--cases NAME ...] [--q 1] [--extra 2] [--scaling]

For each built-in case with its perturbation set (the plants, with the case's delay),
q and structure n = k + q + extra, two direct SOCP designs of (20) with the default
pole search:

* ``W_T``: the case's covering weight W_T of (15), ``ClosedLoopProblem(Pn, C, W_T, W_SD)``;
* ``plant set``: ``PlantSetProblem(Pn, C, plants, W_SD, delay)``, one row per plant (on
  a grid, the envelope max_i |Delta_i| as W_T).

Both filters are then checked on every plant: the gamma of the plant set (the
smallest over the plants of the gamma of [gamma W_SD S; Delta_i T]), the gamma of (20)
with W_T, the worst small-gain figure max_i ||Delta_i T|| and the stability of the
loop with DOB around every plant (Nyquist, exact delay).  ``--scaling``: the time of
one plant-set design for m = 1, 10, 30, 100 plants (the HDD benchmark's 30 plants,
widened to 100 by seeded gain variations of +-3 %) against the W_T design's time in
the same run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import qconvex as qc
from qconvex.cases import load_case

CASES = ("two_inertia_joint", "hdd_nss_v1", "hdd_nss_v2", "hdd_fpw", "rotary_flexible_link")


def compare(name: str, q: int, extra: int) -> None:
    case = load_case(name)
    k = case.relative_degree
    structure = qc.Structure(k + q + extra, k, q)
    covering = qc.ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                                    case.sensitivity_weight(q))
    plant_set = qc.PlantSetProblem(case.nominal_plant, case.controller, case.perturbed_plants,
                                   case.sensitivity_weight(q), delay=case.delay,
                                   labels=case.perturbation_labels)
    print(f"\n=== {name}, {structure}, {len(case.perturbed_plants)} plants, delay {case.delay:g} s "
          f"({plant_set!r})", flush=True)
    print(f"  {'design':<10} {'gamma set':>10} {'gamma (20)':>10} {'max|dT|':>8} {'stable':>7} {'time':>6}")
    for label, problem in (("W_T", covering), ("plant set", plant_set)):
        start = time.perf_counter()
        try:
            result = qc.design(problem, structure, "socp", **({"family": dict(duration=None)}
                                                            if problem is plant_set else {}))
        except qc.QconvexError as error:
            print(f"  {label:<10} failed: {type(error).__name__}: {str(error)[:100]}")
            continue
        elapsed = time.perf_counter() - start
        on_set = qc.evaluate(plant_set, result.q_filter)
        on_covering = qc.evaluate(covering, result.q_filter)
        family = qc.check_plant_family(covering, result.q_filter, case.perturbed_plants, delay=case.delay)
        print(f"  {label:<10} {on_set.gamma:>10.5g} {on_covering.gamma:>10.5g} "
              f"{max(on_set.robust_stability_norms):>8.4f} {family.stable_count:>3}/{len(family.checks):<3} "
              f"{elapsed:>6.1f}", flush=True)


def scaling(q: int = 1, extra: int = 2, seed: int = 0) -> None:
    case = load_case("hdd_nss_v1")
    k = case.relative_degree
    structure = qc.Structure(k + q + extra, k, q)
    rng = np.random.default_rng(seed)
    plants = list(case.perturbed_plants)
    while len(plants) < 100:
        plants.append(case.perturbed_plants[len(plants) % len(case.perturbed_plants)]
                      * float(rng.uniform(0.97, 1.03)))
    covering = qc.ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                                    case.sensitivity_weight(q))
    start = time.perf_counter()
    qc.design(covering, structure, "socp")
    baseline = time.perf_counter() - start
    print(f"\n=== time per plant-set design against m (hdd_nss_v1, {structure}); W_T design "
          f"{baseline:.2f} s in the same run")
    print(f"  {'m':>4} {'time':>7} {'ratio':>6} {'gamma set':>10}")
    for m in (1, 10, 30, 100):
        problem = qc.PlantSetProblem(case.nominal_plant, case.controller, plants[:m],
                                     case.sensitivity_weight(q), delay=case.delay)
        start = time.perf_counter()
        result = qc.design(problem, structure, "socp", family=dict(duration=None))
        elapsed = time.perf_counter() - start
        print(f"  {m:>4} {elapsed:>7.2f} {elapsed / baseline:>6.2f} {result.gamma:>10.5g}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", default=list(CASES))
    parser.add_argument("--q", type=int, default=1)
    parser.add_argument("--extra", type=int, default=2)
    parser.add_argument("--scaling", action="store_true")
    options = parser.parse_args()
    for name in options.cases:
        compare(name, options.q, options.extra)
    if options.scaling:
        scaling(options.q, options.extra)


if __name__ == "__main__":
    main()

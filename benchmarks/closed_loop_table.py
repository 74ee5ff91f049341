"""The closed-loop problem (20) per method: direct SOCP against the routes through (29).

Run:  python benchmarks/closed_loop_table.py [case ...]     (about 3 minutes on one core)

Cases (default): ``two_inertia_joint`` and ``hdd_nss_v1`` (DESIGN.md section 4), each
with its outer controller C, uncertainty bound W_T (15) and W_SD = (w_s / s)^(q+1) of
(19), q = 1.  For each structure (the classical n = k + q, and n = k + q + 2) and each
method the table prints:

* gamma(20): the verified gamma of (20) (``qconvex.evaluate(problem, Q)``), on
  continuous frequency, whatever route made Q;
* gamma(29): for the routes through (29), the verified gamma of (29) on the derived
  weights (the figure the route optimised);
* ||W_T T||: ||W_T T||_inf of (16) (< 1: robustly stable for every |Delta| <= |W_T|);
* stable: loops with DOB internally stable over the case's perturbation set, by the
  Nyquist criterion with the exact delay (qconvex.closed_loop.plant_family); a "*" marks a filter
  for which the state-space eigenvalues (Pade delay of order 6) disagree for some
  plant (their step/noise figures are then missing: "nan"); max|dT|: the worst
  small-gain figure max_w |Delta_i(jw) T(jw)| of (14) over the set (exact delay,
  2000-point grid);
* |S| dB: 20 log10 |S(j w_d)| of (18) at w_d = w_c / 10 (w_c: crossover of L), the
  attenuation of a low-frequency input disturbance relative to the open plant;
  |1-Q| dB: 20 log10 |1 - Q(j w_d)|, what the DOB adds to the loop without it;
* d peak: the worst (over the set) peak output error after a unit step input
  disturbance, relative to the loop without DOB (ratio); n rms: the worst RMS output
  error under unit-RMS sensor noise held pi / (100 w_c) (seed 0), also as a ratio;
* time: seconds of the design (weight derivation included for the (29) routes).

Methods: ``binomial`` (classical, n = k + q only, through (29)); ``hinf`` (the
paper's H-infinity synthesis through (29), full order; the order column says it;
"reduced": balanced truncation to n and re-verification, for n > k + q);
``socp (29) fit``: the SOCP on (29) with the certified rational weights of
:mod:`qconvex.closed_loop.derived_weights`; ``socp (29) data``: the SOCP on (29) with the bound
data 1.1/E and 1.1 |W_SD S0| as weights; ``socp (20)``: the direct SOCP of (20);
``socp (20) same poles``: the direct SOCP at the poles the ``socp (29) fit`` design
ended with (conservatism of (29) at equal poles, no pole search; only for
n > k + q, where the numerator has free coefficients).
"""

from __future__ import annotations

import sys
import time

import qconvex as qc
from qconvex.cases import load_case

#: q of W_SD and of the structures.
INTERNAL_MODEL_ORDER = 1
#: Poles of the fitted W_TD per case (the lowest order whose fit is tight; see
#: benchmarks/weight_fitting.py for the joint).
ROBUSTNESS_ORDER = {"two_inertia_joint": 3, "hdd_nss_v1": 4, "hdd_nss_v2": 6, "hdd_fpw": 4,
                    "rotary_flexible_link": 3}
DEFAULT_CASES = ("two_inertia_joint", "hdd_nss_v1")


def row(name, problem, case, result, baseline, elapsed):
    family = qc.check_plant_family(problem, result.q_filter, case.perturbed_plants, delay=case.delay)
    attenuation = qc.low_frequency_attenuation(problem, result.q_filter)
    inner = "-" if result.inner_gamma is None else f"{result.inner_gamma:.4g}"
    d_ratio = family.worst_disturbance_peak / baseline.worst_disturbance_peak \
        if family.worst_disturbance_peak is not None else float("nan")
    n_ratio = family.worst_noise_rms / baseline.worst_noise_rms \
        if family.worst_noise_rms is not None else float("nan")
    print(f"  {name:<24} {result.coefficients.order:>2} {result.gamma:>10.4g} {inner:>10} "
          f"{result.robust_stability_norm:>8.4f} {family.stable_count:>3}/{len(family.checks):<2}"
          f"{'*' if family.disagreements else ' '} "
          f"{family.worst_small_gain:>7.3f} {attenuation.sensitivity_db:>7.1f} "
          f"{attenuation.observer_db:>7.1f} {d_ratio:>7.3f} {n_ratio:>7.3f} {elapsed:>6.1f}")
    return result


def run_case(name: str) -> None:
    case = load_case(name)
    q = INTERNAL_MODEL_ORDER
    problem = qc.ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                                   case.sensitivity_weight(q))
    crossover = problem.crossover_frequency()
    print(f"\n=== {case.title} ({name}), q = {q}, {len(case.perturbed_plants)} plants, "
          f"delay {case.delay:g} s")
    print(f"    {problem.precondition}; w_c = {crossover:.4g} rad/s, w_d = {crossover / 10:.4g} rad/s")
    start = time.perf_counter()
    fitted = problem.derive_weights(robustness_order=ROBUSTNESS_ORDER.get(name, 4))
    fit_time = time.perf_counter() - start
    start = time.perf_counter()
    data = problem.derive_weights(kind="data")
    data_time = time.perf_counter() - start
    print(f"    derived weights: {fitted.description} ({fit_time:.1f} s); {data.description} "
          f"({data_time:.2f} s)")
    baseline = qc.check_plant_family(problem, None, case.perturbed_plants, delay=case.delay)
    print(f"    without DOB: {baseline.stable_count}/{len(baseline.checks)} stable, worst d peak "
          f"{baseline.worst_disturbance_peak:.4g}, worst n rms {baseline.worst_noise_rms:.4g}")
    k = case.relative_degree
    header = (f"  {'method':<24} {'n':>2} {'gamma(20)':>10} {'gamma(29)':>10} {'||W_T T||':>8} "
              f"{'stable':>7} {'max|dT|':>7} {'|S| dB':>7} {'|1-Q|dB':>7} {'d peak':>7} "
              f"{'n rms':>7} {'time':>6}")
    for extra in (0, 2):
        structure = qc.Structure(k + q + extra, k, q)
        print(f"\n  {structure}")
        print(header)
        print("  " + "-" * (len(header) - 2))
        runs = []
        if extra == 0:
            runs.append(("binomial (29) fit", "binomial", dict(weights=fitted), fit_time))
        runs.append(("hinf (29) fit", "hinf", dict(weights=fitted), fit_time))
        if extra > 0:
            runs.append(("hinf (29) fit, reduced", "hinf", dict(weights=fitted, reduce_order=True),
                         fit_time))
        runs += [
            ("socp (29) fit", "socp", dict(formulation="sufficient", weights=fitted), fit_time),
            ("socp (29) data", "socp", dict(formulation="sufficient", weights=data), data_time),
            ("socp (20)", "socp", {}, 0.0),
        ]
        fit_design = None
        for label, method, options, extra_time in runs:
            start = time.perf_counter()
            try:
                result = qc.design(problem, structure, method, **options)
            except qc.QconvexError as error:
                print(f"  {label:<24} failed: {type(error).__name__}: {str(error)[:90]}")
                continue
            elapsed = time.perf_counter() - start + extra_time
            row(label, problem, case, result, baseline, elapsed)
            if label == "socp (29) fit":
                fit_design = result
        if fit_design is not None and extra > 0:  # n = k + q: no free numerator, same filter
            poles = fit_design.details.poles
            start = time.perf_counter()
            result = qc.design(problem, structure, "socp", poles=poles)
            row("socp (20) same poles", problem, case, result, baseline, time.perf_counter() - start)


def main(argv: list[str]) -> None:
    names = tuple(argv) or DEFAULT_CASES
    print(__doc__.split("\n\n")[0])
    for name in names:
        run_case(name)


if __name__ == "__main__":
    main(sys.argv[1:])

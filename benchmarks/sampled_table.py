"""Sampled-data DOBs: discrete Q(z) for the HDD benchmark, verified in z.

Run:  python benchmarks/sampled_table.py          (about fifteen minutes on 2 cores)
      python benchmarks/sampled_table.py D        (section D alone, about ten minutes)

Prints
  A. HDD NSS/MSS benchmark v1 and v2 (Ts = 37.9 us, Td = 10 us), q = 0, 1, 2, order
     n = k + q + 2: the continuous SOCP design (reference); that design discretised
     (Tustin, ZOH) and evaluated on the sampled problem; sampled SOCP designs with
     Tustin weights (certified on the unit circle) for k = 2 (the case's k) and
     k = 1 (the relative degree of the ZOH-sampled Pn, the smallest causal choice);
     and a sampled-data design whose W_TD also covers the exact discrete
     uncertainty of the 30/54 sampled plants (grid only).  A2: the inner-loop
     robust-stability check (12), max over the sampled plants and the circle of
     |Delta_d Q|, for every discrete filter of A1;
  B. the Ts -> 0 limit: sampled designs with the continuous design's poles approach it;
  C. the evaluator: accuracy against a dense unit-circle grid and SLICOT AB13DD
     (dico='D'), and speed as a ratio to the continuous evaluator in this process;
  D. the reference next to the convex route on the circle: the sampled limit
     (hinf_limit on the SampledProblem: the H-infinity synthesis on the w-plane image,
     verified gamma and certified bound on the whole circle), and the sampled socp
     (default search), lmi (delta-operator bounded-real lemma at the socp's poles) and
     hinf (full order and reduced to n) as fractions of that bound, next to the
     continuous limit and the continuous socp as a fraction of it, with the time of
     each: the HDD cases at Ts = 37.9 us, the joint at Ts = 0.1, 0.2, 0.5 ms.

Every gamma printed as "verified" comes from the sampled evaluator
(qconvex.evaluate on a SampledProblem) or, for the continuous reference, from
qconvex.evaluate on the case's problem.
"""

from __future__ import annotations

import math
import sys
import time

import control
import numpy as np
import slycot

from qconvex import Structure, design, evaluate, hinf_limit
from qconvex.cases import load_case
from qconvex.export import discretize
from qconvex.sampled import (
    SampledProblem,
    check_plant_family,
    discrete_integral_weight,
    as_delta_filter,
    evaluate_sampled,
    sampled_gridded_gamma,
    sampled_multiplicative_errors,
    sampled_plant,
    sampled_stacked_responses,
    tustin_weight,
)

CASES = ("hdd_nss_v1", "hdd_nss_v2")
ORDER_OFFSET = 2
#: Margin of the sampled-data W_TD over the sampled plants' uncertainty envelope.
COVER = 1.1
#: Uniform points on (0, pi/Ts] of the design grid (8 rad/s apart) and of the check
#: grid (2 rad/s apart: four times finer, so (12) is also checked between design points).
DESIGN_UNIFORM_POINTS = 10_000
CHECK_UNIFORM_POINTS = 40_000


def table(header, rows):
    widths = [max(len(str(r[i])) for r in [header] + rows) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(str(c).ljust(w) for c, w in zip(r, widths)) + " |"
    print(line(header))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(line(r))
    print()


def fmt(value, digits=4):
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    return f"{value:.{digits}g}"


def tustin_problem(case, q):
    """The case's (29) with both weights discretised by Tustin: certified on the circle."""
    continuous = case.inner_loop_problem(q)
    ts = case.sampling_time
    return SampledProblem(tustin_weight(continuous.performance_weight, ts),
                          tustin_weight(continuous.robustness_weight, ts), ts)


def grid_only_problem(case, q):
    """W_C = margin (w_s / delta)^(q+1) (discrete integrators) and W_TD(j w) on a grid."""
    ts = case.sampling_time
    performance = case.performance_margin * discrete_integral_weight(q, case.sensitivity_crossover, ts)
    return SampledProblem(performance, case.robustness_weight, ts)


def circle_grid(case, plants, uniform, nyquist_included):
    """Uniform points on (0, pi/Ts], a log grid, and every sampled plant's pole angles."""
    ts = case.sampling_time
    nyquist = math.pi / ts
    angles = []
    for plant in plants:
        poles = np.linalg.eigvals(np.asarray(plant.A, dtype=float))
        angles.extend(np.abs(np.angle(poles[np.abs(poles) > 0])) / ts)
    grid = np.concatenate([np.linspace(0, nyquist, uniform + 1)[1:],
                           np.logspace(0, math.log10(nyquist), uniform // 10), angles])
    top = nyquist if nyquist_included else nyquist * (1 - 1.0 / uniform)
    return np.unique(grid[(grid > 0) & (grid <= top)])


def sampled_data_problem(case, q, grid, envelope):
    """Discrete integral W_C and W_TD = max(|W_TD(jw)|, COVER max_i |Delta_d,i|) on a grid.

    Delta_d,i = P_d,i / Pn_d - 1 with the exact ZOH equivalents of P_i e^(-s Td) and
    Pn: the sampled plant family's uncertainty, which the continuous W_TD does not
    cover near Nyquist (Pn_d has its sampling zero at z = -0.993).
    """
    ts = case.sampling_time
    values = np.maximum(np.abs(case.robustness_weight(1j * grid)), COVER * envelope)
    performance = case.performance_margin * discrete_integral_weight(q, case.sensitivity_crossover, ts)
    return SampledProblem(performance, control.frd(values, grid), ts)


class FamilyCheck:
    """(12) for many filters: the sampled plants' errors on the check grid, computed once.

    The peak equals check_plant_family(...).peak (asserted once per case).
    """

    def __init__(self, case, grid):
        self.case, self.grid = case, grid
        self.errors = sampled_multiplicative_errors(case.perturbed_plants, case.nominal_plant,
                                                    case.sampling_time, grid, delay=case.delay)

    def peak(self, q_filter):
        f = as_delta_filter(q_filter, self.case.sampling_time)
        return float(np.max(np.abs(self.errors * f.response(self.grid)[None, :])))

    def verify(self, q_filter):
        reference = check_plant_family(q_filter, self.case.perturbed_plants, self.case.nominal_plant,
                                       self.case.sampling_time, self.grid, delay=self.case.delay).peak
        assert abs(reference - self.peak(q_filter)) <= 1e-12 * reference


def zoh_label(evaluation):
    """gamma, with the reason when it is 0 (ZOH keeps q = 0 only; |Q| changes near Nyquist)."""
    if evaluation.gamma > 0:
        return fmt(evaluation.gamma)
    if evaluation.internal_model_order < 0 or "integrators" in evaluation.message:
        return f"0 (q={evaluation.internal_model_order})"
    return f"0 (|W_TD Q|={evaluation.robustness_norm:.3g})"


def section_a():
    print("## A. HDD benchmark, discrete Q(z) at Ts = 37.9 us (Td = 10 us in the plants)\n")
    print("A1, verified gamma of (29).  cont: continuous design (method='socp', default search), "
          "verified on the case's problem.  Tustin(Qc), ZOH(Qc): that filter discretised and "
          "evaluated on the sampled problem with Tustin weights (W_C, W_TD discretised by "
          "qconvex.sampled.tustin_weight; Tustin(Qc) has k = 0 in z).  k=2, k=1: designed in delta "
          "on that problem, certified on the unit circle.  sd k=1: designed with W_C = "
          "margin (w_s/delta)^(q+1) and W_TD = max(|W_TD(jw)|, 1.1 max_i |Delta_d,i|) on "
          f"{DESIGN_UNIFORM_POINTS} + frequencies (grid only).\n")
    rows, checks = [], []
    designs = {}
    for name in CASES:
        case = load_case(name)
        ts = case.sampling_time
        sampled_plants = [sampled_plant(p, ts, case.delay) for p in case.perturbed_plants]
        design_grid = circle_grid(case, sampled_plants, DESIGN_UNIFORM_POINTS, nyquist_included=False)
        envelope = np.max(np.abs(sampled_multiplicative_errors(
            case.perturbed_plants, case.nominal_plant, ts, design_grid, delay=case.delay)), axis=0)
        check = FamilyCheck(case, circle_grid(case, sampled_plants, CHECK_UNIFORM_POINTS, nyquist_included=True))
        for q in (0, 1, 2):
            structure = case.structures(q)[ORDER_OFFSET]
            n = structure.order
            one_sample = Structure(n, 1, q)
            start = time.perf_counter()
            continuous = design(case.inner_loop_problem(q), structure, method="socp")
            t_cont = time.perf_counter() - start
            problem = tustin_problem(case, q)
            tustin_q = discretize(continuous.q_filter, ts, method="tustin").transfer_function
            zoh_q = discretize(continuous.q_filter, ts, method="zoh").transfer_function
            timed = {}
            for label, (prob, struct, extra) in {
                "k=2": (problem, structure, {}),
                "k=1": (problem, one_sample, {}),
                "sd k=1": (sampled_data_problem(case, q, design_grid, envelope), one_sample, {}),
            }.items():
                start = time.perf_counter()
                timed[label] = (design(prob, struct, method="socp", **extra), time.perf_counter() - start)
            designs[(name, q)] = timed["k=2"][0]
            rows.append([
                name, q, n, fmt(continuous.gamma), fmt(t_cont, 2),
                fmt(evaluate_sampled(problem, tustin_q).gamma), zoh_label(evaluate_sampled(problem, zoh_q)),
                *[item for label in ("k=2", "k=1", "sd k=1")
                  for item in (fmt(timed[label][0].gamma), fmt(timed[label][1], 2))],
            ])
            if q == 0:
                check.verify(timed["sd k=1"][0].q_filter)
            checks.append([
                name, q, fmt(check.peak(tustin_q), 3), fmt(check.peak(zoh_q), 3),
                *[fmt(check.peak(timed[label][0].delta_filter), 3) for label in ("k=2", "k=1", "sd k=1")],
                fmt(timed["sd k=1"][0].delta_filter.spectral_radius, 6),
            ])
    table(["case", "q", "n", "cont", "t [s]", "Tustin(Qc)", "ZOH(Qc)", "k=2", "t [s]", "k=1", "t [s]",
           "sd k=1", "t [s]"], rows)
    print(f"A2, inner-loop robust stability (12): max_i max_w |Delta_d,i Q| on {CHECK_UNIFORM_POINTS} + "
          "frequencies of the circle (four times finer than the design grid, Nyquist and every "
          "sampled plant's resonance included); < 1 means the sampled inner loop is robustly stable "
          "for the whole plant set.\n")
    table(["case", "q", "Tustin(Qc)", "ZOH(Qc)", "k=2", "k=1", "sd k=1", "sd max|z_p|"], checks)
    return designs


def section_b():
    print("## B. Ts -> 0: sampled designs approach the continuous design (hdd_nss_v1, q = 1)\n")
    case = load_case("hdd_nss_v1")
    q = 1
    structure = case.structures(q)[ORDER_OFFSET]
    continuous_problem = case.inner_loop_problem(q)
    continuous = design(continuous_problem, structure, method="socp")
    poles = continuous.coefficients.poles()
    # the continuous design's poles, fixed, as delta-poles: only Ts changes
    reference = design(continuous_problem, structure, method="socp", poles=poles).gamma
    rows = []
    for divisor in (1, 4, 16, 64, 256):
        ts = case.sampling_time / divisor
        problem = SampledProblem(tustin_weight(continuous_problem.performance_weight, ts),
                                 tustin_weight(continuous_problem.robustness_weight, ts), ts)
        result = design(problem, structure, method="socp", poles=poles)
        rows.append([f"Ts/{divisor}", fmt(ts * 1e6, 4), fmt(np.max(np.abs(poles)) * ts, 3),
                     fmt(result.gamma, 6), fmt(abs(result.gamma / reference - 1), 3)])
    print(f"continuous gamma with the same (fixed) poles: {reference:.6g}\n")
    table(["Ts", "Ts [us]", "max|p| Ts", "sampled gamma", "|gamma/gamma_c - 1|"], rows)


def _ab13dd(system):
    a, b, c, d = (np.asarray(m, dtype=float) for m in control.ssdata(system))
    n = a.shape[0]
    value, _ = slycot.ab13dd("D", "I", "N", "D", n, 1, 1, a, np.eye(n), b, c, d, 1e-10)
    return float(value)


def section_c(designs):
    print("## C. The sampled evaluator: accuracy and speed (the k = 2 designs of section A)\n")
    rows = []
    speed = []
    for (name, q), result in designs.items():
        case = load_case(name)
        problem = result.problem
        q_filter = result.delta_filter
        nyquist = math.pi / case.sampling_time
        omega = np.unique(np.concatenate([np.logspace(0, math.log10(nyquist), 400_000), [nyquist]]))
        a, b = sampled_stacked_responses(problem, q_filter, omega)
        with np.errstate(divide="ignore"):
            gridded = float(np.min(np.sqrt(np.maximum(1 - np.abs(b) ** 2, 0)) / np.abs(a)))
        evaluation = result.evaluation
        at_binding = sampled_gridded_gamma(problem, q_filter, [evaluation.binding_frequency])
        q_tf = result.q_filter
        weight = problem.robustness_weight.system
        robustness_series = control.series(control.ss(q_tf), control.ss(weight))
        robustness_product = control.ss(weight * q_tf)
        rows.append([
            name, q, fmt(evaluation.gamma, 10), fmt(gridded, 10), fmt((gridded - evaluation.gamma) / gridded, 2),
            fmt((evaluation.gamma_upper - evaluation.gamma) / evaluation.gamma_upper, 2),
            fmt(evaluation.binding_frequency, 6), fmt((at_binding - evaluation.gamma) / at_binding, 2),
            fmt(evaluation.robustness_norm, 10), fmt(_ab13dd(robustness_series), 10),
            fmt(_ab13dd(robustness_product), 10),
        ])
        structure = result.structure
        continuous_q = design(case.inner_loop_problem(q), structure, method="socp",
                              poles=q_filter.poles()).q_filter
        continuous_problem = case.inner_loop_problem(q)
        reps = 5
        t0 = time.perf_counter()
        for _ in range(reps):
            evaluate(problem, q_filter)
        t_sampled = (time.perf_counter() - t0) / reps
        t0 = time.perf_counter()
        for _ in range(reps):
            evaluate(continuous_problem, continuous_q)
        t_continuous = (time.perf_counter() - t0) / reps
        speed.append([name, q, fmt(t_sampled * 1e3, 3), fmt(t_continuous * 1e3, 3),
                      fmt(t_sampled / t_continuous, 3)])
    table(["case", "q", "certified gamma", "grid min (400k pts)", "rel gap", "bracket", "binding w", "gap there",
           "||W_TD Q|| (ours)", "AB13DD series", "AB13DD z-product"], rows)
    print("'bracket': the evaluator's own relative bracket width (gamma_upper - gamma) / gamma_upper; "
          "'gap there': (ratio at its binding frequency - certified gamma) / ratio.  The bracket "
          "closes to 1e-8 unless ||W_TD Q|| is within about 1e-3 of 1: the chord lower bound then "
          "loses the norm accuracy (1e-10) divided by 1 - ||W_TD Q||^2, the same in the continuous "
          "evaluator, and the gap to the grid is that width.  "
          "'AB13DD z-product': the same norm on control.ss(W_TD * Q), the z-companion form of the "
          "product (low where that form is ill-conditioned).\n")
    print("Speed of one evaluation (mean of 5): sampled evaluator vs the continuous evaluator on the "
          "case's problem with a filter of the same order, in this process.\n")
    table(["case", "q", "sampled [ms]", "continuous [ms]", "ratio"], speed)


def joint_problem(case, q, ts):
    """The joint's (29) on the circle: Tustin images of W_C and of W_TD / (1 + s Ts/10)^2.

    The joint's W_TD = W_E (1 + s/2000)^2 is improper (Tustin would put poles at
    z = -1).  Rolled off at p = 10/Ts, five times 2/Ts, its Tustin image keeps the
    continuous magnitude at the warped frequency, |W_TD,d(e^(j w Ts))| =
    |W_TD(j nu)| with nu = (2/Ts) tan(w Ts / 2) >= w, up to about 0.87 of Nyquist
    (nu = p), and saturates at (p / 2000)^2 |W_E(inf)| there.  (With p = 20/Ts at
    Ts = 0.1 ms, |W_TD,d(-1)| = 4e4, the Riccati test of the synthesis rejected every
    gamma down to 1e-27; p = 10/Ts gives 1e4.)
    """
    s = control.tf("s")
    roll = 10.0 / ts
    robustness = case.robustness_weight / (s / roll + 1) ** 2
    return SampledProblem(tustin_weight(case.performance_weight(q), ts), tustin_weight(robustness, ts), ts)


def _timed(function, *args, **kwargs):
    start = time.perf_counter()
    try:
        result = function(*args, **kwargs)
    except Exception as error:  # noqa: BLE001 - a failed route is a table entry
        return f"{type(error).__name__}", time.perf_counter() - start
    return result, time.perf_counter() - start


def _fraction(result, bound):
    if isinstance(result, str) or bound is None:
        return result if isinstance(result, str) else "-"
    return fmt(result.gamma / bound, 4)


def section_d():
    print("## D. The reference next to the convex route on the circle: fractions of the sampled limit\n")
    print("Sampled limit: hinf_limit(SampledProblem, k) (H-infinity synthesis on the exact w-plane "
          "image, P~ = ((2/Ts - w)/(2/Ts + w))^k; verified gamma, and the certified upper bound on "
          "every stable Q(z) of relative degree >= k on the whole circle).  socp: the sampled "
          "default search (H-infinity start, early stop at the bound); lmi: the delta-operator "
          "bounded-real LMI at the socp's poles (grid-free numerator; its time excludes the "
          "pole search); hinf: the full-order filter (order in brackets) and the filter reduced "
          "to n (reduce_order=True).  Fractions are gamma / (sampled upper bound); the continuous "
          "columns are the case's continuous problem: its limit (gamma) and its socp design as a "
          "fraction of the continuous upper bound.  Times in seconds.\n")
    rows = []
    runs = [(name, None, q) for name in CASES for q in (0, 1, 2)]
    runs += [("two_inertia_joint", ts, 1) for ts in (1e-4, 2e-4, 5e-4)]
    continuous_cache = {}
    for name, ts, q in runs:
        case = load_case(name)
        structure = case.structures(q)[ORDER_OFFSET]
        k = structure.relative_degree
        if ts is None:
            ts = case.sampling_time
            problem = tustin_problem(case, q)
        else:
            problem = joint_problem(case, q, ts)
        key = (name, q)
        if key not in continuous_cache:
            continuous = case.inner_loop_problem(q)
            c_limit, t_c_limit = _timed(hinf_limit, continuous, k, q)
            c_socp, t_c_socp = _timed(design, continuous, structure, method="socp")
            continuous_cache[key] = (c_limit, t_c_limit, c_socp, t_c_socp)
        c_limit, t_c_limit, c_socp, t_c_socp = continuous_cache[key]
        c_upper = None if isinstance(c_limit, str) else c_limit.upper
        limit, t_limit = _timed(hinf_limit, problem, k, q)
        upper = None if isinstance(limit, str) else limit.upper
        socp, t_socp = _timed(design, problem, structure, method="socp")
        if isinstance(socp, str):
            lmi, t_lmi = "no poles", 0.0
        else:
            lmi, t_lmi = _timed(design, problem, structure, method="lmi",
                                poles=socp.delta_filter.poles())
        full, t_full = _timed(design, problem, structure, method="hinf")
        reduced, t_reduced = _timed(design, problem, structure, method="hinf", reduce_order=True)
        full_text = _fraction(full, upper) + ("" if isinstance(full, str) else f" [{full.delta_filter.order}]")
        rows.append([
            name, fmt(ts * 1e6, 4), str(structure).replace("Omega", ""),
            fmt(None if isinstance(c_limit, str) else c_limit.gamma, 5), _fraction(c_socp, c_upper),
            fmt(t_c_socp, 2),
            limit if isinstance(limit, str) else fmt(limit.gamma, 5),
            "-" if upper is None else fmt(upper, 5), fmt(t_limit, 2),
            _fraction(socp, upper), fmt(t_socp, 2), _fraction(lmi, upper), fmt(t_lmi, 2),
            full_text, fmt(t_full, 2), _fraction(reduced, upper), fmt(t_reduced, 2),
        ])
    table(["case", "Ts [us]", "(n, k, q)", "cont limit", "cont socp", "t", "limit", "upper", "t",
           "socp", "t", "lmi", "t", "hinf full", "t", "hinf n", "t"], rows)


def main() -> int:
    start = time.perf_counter()
    if sys.argv[1:] == ["D"]:
        section_d()
        print(f"total time {time.perf_counter() - start:.1f} s")
        return 0
    designs = section_a()
    section_b()
    section_c(designs)
    section_d()
    print(f"total time {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""H-infinity route: claimed vs verified gamma, orders, time, and its numerical traps.

Run:  python benchmarks/hinf_table.py            (about a minute on 2 cores)

Prints
  A. built-in cases, q = 0, 1, 2: Riccati-claimed and verified gamma of the full-order
     Q, the certified upper bound, the Q order before and after reduction (with the
     reduced verified gamma), and the time of the whole gamma search;
  B. the paper-literal reference: a gamma bisection that trusts SLICOT SB10FD's
     success flag, on the same generalised plant with P~ of relative degree k, and
     what its filters verify to;
  C. ablations behind the defaults: lambda of (8), eps of the effort row, the pole
     p of P~, and the plant balancing;
  D. speed of a full gamma search on a 12-state generalised plant, as a ratio to
     one python-control ``hinfsyn`` call on the same plant (same process).

Every gamma printed as "verified" comes from qconvex.evaluate on the user's problem.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
import warnings

import control
import numpy as np
import slycot

import qconvex
from qconvex import InnerLoopProblem, Structure, evaluate, integral_weight, makeweight
from qconvex.cases import CASE_NAMES, load_case
from qconvex.hinf.internal_model import CandidateError, filter_roots, integrator_filter
from qconvex.hinf.riccati import DescriptorFilter
from qconvex.hinf.synthesis import REGULARISATION_RATIO, setup_synthesis

S = control.tf("s")


def table(header, rows):
    widths = [max(len(str(r[i])) for r in [header] + rows) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(str(c).ljust(w) for c, w in zip(r, widths)) + " |"
    print(line(header))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(line(r))
    print()


def section_a():
    print("## A. Built-in cases: full-order H-infinity Q and its reduction\n")
    rows = []
    for name in CASE_NAMES:
        case = load_case(name)
        k = case.relative_degree
        for q in (0, 1, 2):
            problem = case.inner_loop_problem(q)
            start = time.perf_counter()
            full = qconvex.design(problem, Structure(k + q, k, q), method="hinf")
            elapsed = time.perf_counter() - start
            d = full.details
            reduced_text = []
            for structure in case.structures(q):
                if structure.order >= full.coefficients.order:
                    continue
                try:
                    reduced = qconvex.design(problem, structure, method="hinf", reduce_order=True)
                    reduced_text.append(f"n={structure.order}: {reduced.gamma:.5g}")
                except qconvex.QconvexError as error:
                    reduced_text.append(f"n={structure.order}: {type(error).__name__}")
            best_classical = qconvex.design(problem, Structure(k + q, k, q), method="butterworth").gamma
            rows.append((
                name, q, k, f"{full.claimed_gamma:.7g}", f"{full.gamma:.7g}",
                f"{1 - full.gamma / full.claimed_gamma:.1e}", f"{full.bracket.upper:.7g}",
                d.full_order, "; ".join(reduced_text), f"{best_classical:.5g}",
                f"{elapsed:.3f}", d.riccati_tests, f"{d.fastest_pole:.2g}",
            ))
    table(("case", "q", "k", "gamma claimed (Riccati)", "gamma verified", "rel. gap",
           "certified upper", "Q order", "reduced: verified gamma", "Butterworth n=k+q",
           "search time [s]", "Riccati tests", "fastest pole [rad/s]"), rows)


def _sb10fd_feasible(matrices, k_states):
    """SB10FD at level 1 on the Youla-form plant; its controller, or None on failure."""
    m = matrices
    n = m.n_states
    b = np.hstack([m.b1, m.b2])
    c = np.vstack([m.c1, np.zeros((1, n))])
    d = np.block([[m.d11, m.d12], [np.ones((1, 1)), np.zeros((1, 1))]])
    try:
        ak, bk, ck, dk, _ = slycot.sb10fd(n, 2, c.shape[0], 1, 1, 1.0, m.a, b, c, d)
    except Exception:
        return None
    return ak, bk, ck, dk


def _slicot_filter(matrices, controller, q, k):
    """Q = v / w of the plant closed by SLICOT's controller u = K w, then (10), verified."""
    m = matrices
    ak, bk, ck, dk = controller
    n, nk = m.n_states, ak.shape[0]
    a = np.block([[m.a, m.b2 @ ck], [np.zeros((nk, n)), ak]])
    b = np.vstack([m.b1 + m.b2 @ dk, bk])
    c = np.hstack([m.cv, m.dv * ck])
    descriptor = DescriptorFilter(np.eye(n + nk), a, b, c, float(m.dv * dk[0, 0]), m.frequency_scale)
    roots = filter_roots(descriptor, k)
    return integrator_filter(roots, q)[0]


def section_b():
    print("## B. Paper-literal reference: bisection on SLICOT SB10FD's success flag\n")
    print("Same Youla-form plant, P~ = 1/(s/p+1)^k (the paper's relative degree k), eps as the\n"
          "route's default; 'verified' builds Q from SB10FD's controller, applies (10) and runs\n"
          "evaluate.  k of the verified filter is k + 1 (SB10FD's controller is strictly proper).\n")
    rows = []
    for name in CASE_NAMES:
        case = load_case(name)
        k = case.relative_degree
        for q in (0, 1, 2):
            problem = case.inner_loop_problem(q)
            structure = Structure(k + q, k, q)
            ours = qconvex.design(problem, structure, method="hinf")
            setup = setup_synthesis(problem, structure, pseudo_plant=1 / (S / ours.details.frequency_scale + 1) ** k)
            plant = setup.plant
            low, high = ours.claimed_gamma / 1e2, ours.claimed_gamma * 1e2
            start = time.perf_counter()
            for _ in range(60):
                middle = math.sqrt(low * high)
                if _sb10fd_feasible(plant.matrices(middle), None) is not None:
                    low = middle
                else:
                    high = middle
            elapsed = time.perf_counter() - start
            verified = []
            for fraction in (0.0, 1e-3, 1e-2, 1e-1):
                gamma = low * (1 - fraction)
                controller = _sb10fd_feasible(plant.matrices(gamma), None)
                if controller is None:
                    verified.append("SB10FD rejects")
                    continue
                try:
                    filt = _slicot_filter(plant.matrices(gamma), controller, q, k + 1)
                    verified.append(f"{evaluate(problem, filt).gamma:.5g}")
                except (CandidateError, ValueError) as error:
                    verified.append(f"failed ({str(error)[:30]})")
            rows.append((name, q, f"{low:.6g}", " / ".join(verified), f"{ours.gamma:.6g}",
                         f"{ours.bracket.upper:.6g}", f"{elapsed:.3f}"))
    print("(bisection bracket: [claim/100, claim*100] around qconvex's claim; a claim at the top\n"
          "of the bracket means SB10FD accepted every gamma tried)\n")
    table(("case", "q", "SB10FD bisection claim", "verified at claim x (1, 1-1e-3, 1-1e-2, 1-1e-1)",
           "qconvex verified", "certified upper", "SB10FD bisection time [s]"), rows)


def section_c():
    print("## C. Ablations behind the defaults (two_inertia_joint, k = 2)\n")
    case = load_case("two_inertia_joint")
    for q in (1, 2):
        problem = case.inner_loop_problem(q)
        structure = Structure(2 + q, 2, q)
        lowest = problem.characteristic_frequencies()[0]
        rows = []
        for ratio in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
            try:
                d = qconvex.design(problem, structure, method="hinf", regularisation=ratio * lowest)
                rows.append((f"{ratio:.0e}" + (" (default)" if ratio == REGULARISATION_RATIO else ""),
                             f"{d.claimed_gamma:.7g}", f"{d.gamma:.7g}",
                             f"{1 - d.gamma / d.claimed_gamma:.1e}"))
            except qconvex.QconvexError as error:
                rows.append((f"{ratio:.0e}", "-", type(error).__name__, "-"))
        print(f"lambda / lowest corner, q = {q}:\n")
        table(("lambda ratio", "gamma claimed", "gamma verified", "rel. gap"), rows)
    problem = case.inner_loop_problem(2)
    structure = Structure(4, 2, 2)
    default = qconvex.design(problem, structure, method="hinf")
    rows = []
    for eps in sorted({1e-2, 1e-3, 1e-4, default.details.control_effort, 1e-5, 1e-6, 1e-7},
                      reverse=True):
        d = qconvex.design(problem, structure, method="hinf", control_effort=eps)
        upper = "-" if d.bracket.upper is None else f"{d.bracket.upper:.7g}"
        rows.append((f"{eps:.2e}" + (" (default)" if eps == default.details.control_effort else ""),
                     f"{d.claimed_gamma:.7g}", f"{d.gamma:.7g}", upper,
                     f"{d.details.fastest_pole:.2g}"))
    print("eps of the control-effort row, q = 2 (certified upper: no eps, relaxed P~; the\n"
          "joint's W_TD is improper by k, so W_TD P~ is biproper and the default is eps = 0):\n")
    table(("eps", "gamma claimed", "gamma verified", "certified upper", "fastest pole [rad/s]"), rows)
    rows = []
    for p in (0.5, 5.0, 50.0, 500.0, 5000.0):
        d = qconvex.design(problem, structure, method="hinf", pseudo_plant_pole=p)
        rows.append((p, f"{d.claimed_gamma:.7g}", f"{d.gamma:.7g}", f"{d.details.control_effort:.2e}"))
    print("pole p of P~ = 1/(s/p + 1)^kp, q = 2 (eps, when needed, follows p through |P~^-1|):\n")
    table(("p [rad/s]", "gamma claimed", "gamma verified", "eps"), rows)
    # Balancing: TB01ID on the plant and the symplectic balancing of the pencil, on/off.
    from qconvex.hinf import generalized_plant as gp
    from qconvex.hinf.riccati import riccati_test

    rows = []
    for q in (0, 1, 2):
        problem = case.inner_loop_problem(q)
        setup = setup_synthesis(problem, Structure(2 + q, 2, q))
        plant = setup.plant

        def unbalanced(gamma):
            c1 = np.vstack([gamma * plant.c_performance, plant.c_other])
            d11 = np.concatenate([[gamma * plant.d_performance[0, 0]], np.zeros(plant.c_other.shape[0])])
            d12 = np.concatenate([[gamma * plant.d_performance[0, 1]], plant.d_other[:, 0]])
            return gp.PlantMatrices(plant.a, plant.b1, plant.b2, c1, d11.reshape(-1, 1),
                                    d12.reshape(-1, 1), plant.cv, plant.dv, gamma, plant.frequency_scale)

        for state_label, build in (("TB01ID", plant.matrices), ("none", unbalanced)):
            for pencil in (True, False):
                low, high = 1e-3, 1e7
                for _ in range(70):
                    middle = math.sqrt(low * high)
                    ok = riccati_test(build(middle), setup.central, balance=pencil).feasible
                    low, high = (middle, high) if ok else (low, middle)
                rejections = sum(not riccati_test(build(low * f), setup.central, balance=pencil).feasible
                                 for f in np.linspace(0.5, 0.999, 20))
                test = riccati_test(build(low * (1 - 1e-4)), setup.central, balance=pencil)
                try:
                    roots = filter_roots(test.filter, 2)
                    verified = f"{evaluate(problem, integrator_filter(roots, q)[0]).gamma:.7g}"
                except (CandidateError, AttributeError, ValueError) as error:
                    verified = f"failed: {str(error)[:40]}"
                rows.append((q, state_label, "on" if pencil else "off", f"{low:.7g}", rejections, verified))
    print("Balancing (lambda, eps at their defaults): boundary found by bisection, the number\n"
          "of 20 gammas in [0.5, 0.999] x boundary that the test then rejects (0 = consistent),\n"
          "and the verified gamma of (10) built at boundary x (1 - 1e-4):\n")
    table(("q", "state balancing", "pencil balancing", "Riccati boundary", "rejections below",
           "verified gamma"), rows)


def section_c_descriptor():
    print("Controller from the explicit X = U2 U1^-1 (A + B2 F with F = G U1^-1) against the\n"
          "descriptor form (E = U1), two_inertia_joint, q = 1: verified gamma of (10) built at\n"
          "boundary x (1 - backoff):\n")
    from qconvex.hinf.riccati import riccati_test

    case = load_case("two_inertia_joint")
    problem = case.inner_loop_problem(1)
    setup = setup_synthesis(problem, Structure(3, 2, 1))
    plant = setup.plant
    low, high = 1e-3, 1e7
    for _ in range(80):
        middle = math.sqrt(low * high)
        feasible = riccati_test(plant.matrices(middle), setup.central).feasible
        low, high = (middle, high) if feasible else (low, middle)
    rows = []
    for backoff in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10):
        test = riccati_test(plant.matrices(low * (1 - backoff)), setup.central)
        f = test.filter
        inverse = np.linalg.inv(f.e)
        explicit = DescriptorFilter(np.eye(f.n_states), f.a @ inverse, f.b, f.c @ inverse, f.d,
                                    f.frequency_scale)
        cells = [f"{backoff:.0e}", f"{np.linalg.cond(f.e):.1e}"]
        for descriptor in (f, explicit):
            try:
                roots = filter_roots(descriptor, 2)
                cells.append(f"{evaluate(problem, integrator_filter(roots, 1)[0]).gamma:.7g}")
            except (CandidateError, ValueError) as error:
                cells.append(f"failed: {str(error)[:36]}")
        rows.append(tuple(cells))
    table(("backoff", "cond(U1)", "verified, descriptor", "verified, explicit X"), rows)


def _twelve_state_problem():
    """W_C: 3 integrators x 2nd-order roll-off (5 states); W_TD: two resonance peaks and
    a high-pass (6 states); P~ of relative degree 1: 12 states in all."""
    wc = integral_weight(2, 7.0) * (1 / ((S / 900.0) ** 2 + 1.4 * S / 900.0 + 1))
    peak1 = (S**2 + 2 * 0.3 * 110 * S + 110**2) / (S**2 + 2 * 0.02 * 110 * S + 110**2)
    peak2 = (S**2 + 2 * 0.3 * 430 * S + 430**2) / (S**2 + 2 * 0.02 * 430 * S + 430**2)
    wtd = makeweight(0.01, 150.0, 5.0) * peak1 * peak2 * (0.5 * S + 60) / (S + 60)
    return InnerLoopProblem(wc, wtd)


def section_d():
    print("## D. Speed: full gamma search on a 12-state generalised plant\n")
    problem = _twelve_state_problem()
    structure = Structure(4, 2, 2)
    times, result = [], None
    for _ in range(5):
        start = time.perf_counter()
        result = qconvex.design(problem, structure, method="hinf")
        times.append(time.perf_counter() - start)
    plant = setup_synthesis(problem, structure).plant
    pseudo = plant.pseudo_plant
    # SLICOT's rank test (A4) fails for lambda at the route's default; the baseline only
    # times one synthesis of a plant of the same size, so it uses lambda = 0.1 rad/s.
    wc_reg = integral_weight(2, 7.0, 0.1) * (1 / ((S / 900.0) ** 2 + 1.4 * S / 900.0 + 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        augmented = control.augw(pseudo.system, 0.5 * result.gamma * wc_reg,
                                 control.tf([plant.control_effort], [1.0]), problem.robustness_weight)
    baseline = []
    for _ in range(5):
        start = time.perf_counter()
        control.hinfsyn(augmented, 1, 1)
        baseline.append(time.perf_counter() - start)
    median, base = statistics.median(times), statistics.median(baseline)
    table(("generalised plant states", "Riccati tests", "gamma claimed", "gamma verified",
           "full search median [s]", "one hinfsyn call [s]", "ratio search / hinfsyn"),
          [(plant.n_states, result.details.riccati_tests, f"{result.claimed_gamma:.6g}",
            f"{result.gamma:.6g}", f"{median:.3f}", f"{base:.3f}", f"{median / base:.3f}")])


def main() -> int:
    print(f"qconvex {qconvex.__version__}, python-control {control.__version__}, "
          f"slycot {slycot.__version__}\n")
    section_a()
    section_b()
    section_c()
    section_c_descriptor()
    section_d()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Closed-loop analysis: accuracy, a flexible-joint table and speed against python-control.

Run:  python benchmarks/closed_loop.py            (about half a minute on one core)

A. Accuracy on a plant with modes from 1 to 1e5 rad/s: ||W_T T||_inf (16), ||S||_inf
   and ||T||_inf by qconvex (sections cascade + AB13DD) and by the naive route
   (python-control transfer-function algebra, then control.linfnorm), against a
   reference from the factored closed form on a dense grid refined by a bounded
   scalar search around every candidate peak.
B. The built-in two-inertia joint (``qconvex.cases``): Butterworth Q in
   Omega(3, 2, 1) over bandwidth: ||W_TD Q|| (25), ||W_T T|| (16), stability over
   the perturbation set, step-disturbance and sensor-noise figures on the elastic
   plant; plus an overestimated-inertia nominal model that a 4th-order Q destabilises.
C. Speed of the internal-stability check over the joint's perturbation set: qconvex
   ``loop_stability`` against a python-control ``interconnect`` baseline built from
   the same transfer functions, in the same process (ratio reported).
"""

from __future__ import annotations

import time

import control
import numpy as np
import scipy.optimize

from qconvex import (
    DobLoop,
    Structure,
    classical_filter,
    evaluate,
    loop_peaks,
    loop_stability,
    robust_stability_norm,
)
from qconvex.cases import load_case

s = control.tf("s")

# --- A. accuracy ------------------------------------------------------------
POLES = np.array([1e2, 1e3, 1e4, 1e5])
ZEROS = 0.7 * POLES
WC = 3.0


def wide_plant():
    plant = 1 / (s * (s + 1))
    for p, z in zip(POLES, ZEROS):
        plant = plant * (s**2 + 0.02 * z * s + z**2) / (s**2 + 0.04 * p * s + p**2) * (p**2 / z**2)
    return plant


def wide_values(w):
    x = 1j * np.asarray(w, dtype=float)
    loop = 1 / (x * (x + 1))
    for p, z in zip(POLES, ZEROS):
        loop = loop * (x**2 + 0.02 * z * x + z**2) / (x**2 + 0.04 * p * x + p**2) * (p**2 / z**2)
    loop = loop * WC**2 * (1 + 1.4 * x / WC) / (x / (30 * WC) + 1)
    tau = 1 / 300.0
    q = (1 + 3 * tau * x) / (tau * x + 1) ** 3
    return loop, q


def reference_peak(function, candidates):
    grid = np.logspace(-3, 7, 1_000_001)
    values = function(grid)
    best = float(values.max())
    starts = [float(grid[int(np.argmax(values))])] + [c for c in candidates if np.isfinite(c) and c > 0]
    for start in starts:
        result = scipy.optimize.minimize_scalar(
            lambda x: -float(function(np.array([np.exp(x)]))[0]),
            bounds=(np.log(start) - 0.01, np.log(start) + 0.01), method="bounded",
            options={"xatol": 1e-13},
        )
        best = max(best, -float(result.fun))
    return best


def naive_norm(system):
    start = time.perf_counter()
    try:
        value, frequency = control.linfnorm(control.ss(system))
        return float(value), float(frequency), time.perf_counter() - start
    except Exception as error:  # report, do not hide
        return float("nan"), float("nan"), f"failed: {error}"


def accuracy_table():
    controller = WC**2 * (1 + 1.4 * s / WC) / (s / (30 * WC) + 1)
    q_filter = classical_filter("binomial", Structure(3, 2, 1), 300.0)
    plant = wide_plant()
    loop = plant * controller
    q_tf = q_filter.to_transfer_function()
    weights = {
        "W_T T, W_T = 0.2 (s/30+1)/(s/3e5+1)": (0.2 * (s / 30 + 1) / (s / 3e5 + 1),
                                              lambda x: 0.2 * (x / 30 + 1) / (x / 3e5 + 1)),
        "W_T T, W_T = 1e-4 (s/10+1)^2 (peak at 1e5)": (1e-4 * (s / 10 + 1) ** 2,
                                                      lambda x: 1e-4 * (x / 10 + 1) ** 2),
    }
    print("A. accuracy, plant with modes 1 .. 1e5 rad/s (relative error against the reference)")
    print(f"{'quantity':<44} {'reference':>12} {'qconvex':>10} {'t [ms]':>7} {'naive TF':>10} {'t [ms]':>7}")
    rows = []
    for label, (weight, values) in weights.items():
        start = time.perf_counter()
        mine = robust_stability_norm(plant, controller, q_filter, weight)
        elapsed = time.perf_counter() - start
        naive = naive_norm(weight * (loop + q_tf) / (1 + loop))

        def function(w, values=values):
            gain, q = wide_values(w)
            return np.abs(values(1j * w) * (gain + q) / (1 + gain))

        rows.append((label, function, mine.norm, mine.peak_frequency, elapsed, naive))
    start = time.perf_counter()
    peaks = loop_peaks(plant, controller, q_filter)
    elapsed = time.perf_counter() - start
    for label, which, value, frequency, naive_system in (
        ("||S||_inf", "S", peaks.sensitivity_peak, peaks.sensitivity_peak_frequency, (1 - q_tf) / (1 + loop)),
        ("||T||_inf", "T", peaks.complementary_peak, peaks.complementary_peak_frequency, (loop + q_tf) / (1 + loop)),
    ):
        def function(w, which=which):
            gain, q = wide_values(w)
            return np.abs(((1 - q) if which == "S" else (gain + q)) / (1 + gain))

        rows.append((label, function, value, frequency, elapsed / 2, naive_norm(naive_system)))
    for label, function, value, frequency, elapsed, naive in rows:
        candidates = [frequency] + ([naive[1]] if np.isfinite(naive[1]) else [])
        if np.isinf(frequency):
            reference = value  # limit at infinity, checked in the tests
        else:
            reference = reference_peak(function, candidates)
        naive_text = (f"{abs(naive[0] / reference - 1):>10.1e} {1e3 * naive[2]:>7.1f}"
                      if not isinstance(naive[2], str) else f"{naive[2]:>18}")
        print(f"{label:<44} {reference:>12.8g} {abs(value / reference - 1):>10.1e} "
              f"{1e3 * elapsed:>7.1f} {naive_text}")


# --- B. the flexible joint --------------------------------------------------


def joint_table():
    case = load_case("two_inertia_joint")
    pn, c, wt = case.nominal_plant, case.controller, case.uncertainty_weight
    problem = case.inner_loop_problem(1)
    print()
    print("B. two_inertia_joint, Butterworth Q in Omega(3, 2, 1); step d = 1 (3 s), noise RMS 1e-4, Ts = 1e-4 (1 s)")
    print(f"{'w_b':>6} {'||W_TD Q||':>10} {'||W_T T||':>10} {'(16)':>5} {'set stable':>10} "
          f"{'max Re':>8} {'step peak':>10} {'step RMS':>9} {'noise RMS':>10}")
    for bandwidth in (5.0, 10.0, 20.0, 30.0, 50.0, 100.0, 200.0):
        q_filter = classical_filter("butterworth", Structure(3, 2, 1), bandwidth)
        robustness = evaluate(problem, q_filter).robustness_norm
        test = robust_stability_norm(pn, c, q_filter, wt)
        reports = [loop_stability(pn, c, q_filter, plant=p) for p in case.perturbed_plants]
        loop = DobLoop(pn, c, q_filter, plant=case.true_plant)
        step = loop.simulate_step_disturbance(3.0)
        noise = loop.simulate_sensor_noise(1.0, rms=1e-4, sample_time=1e-4, seed=0)
        print(f"{bandwidth:>6g} {robustness:>10.4f} {test.norm:>10.4f} {str(test.robustly_stable):>5} "
              f"{str(all(r.stable for r in reports)):>10} {max(r.spectral_abscissa for r in reports):>8.3f} "
              f"{step.peak_error:>10.4f} {step.rms_error:>9.4f} {noise.rms_error:>10.3e}")
    without = DobLoop(pn, c, None, plant=case.true_plant).simulate_step_disturbance(3.0)
    print(f"{'no DOB':>6} {'':>10} {'':>10} {'':>5} {'':>10} {'':>8} "
          f"{without.peak_error:>10.4f} {without.rms_error:>9.4f}")
    print()
    print("   nominal inertia overestimated x10 (Pn = Kt/(10 J s^2 + D s), PD retuned), elastic true plant:")
    inertia = 10 * (2.07e-4 + 1.20 / 100**2)
    damping = 8.1e-3 + 12.0 / 100**2
    nominal = control.tf([0.372], [inertia, damping, 0.0])
    kp, kd = inertia * 20.0**2 / 0.372, 2 * 0.7 * 20.0 * inertia / 0.372
    controller = kp + kd * s / (s / 200.0 + 1)
    for order in (3, 4):
        cells = []
        for bandwidth in (100.0, 300.0, 1000.0):
            q_filter = classical_filter("binomial", Structure(order, order - 1, 1), bandwidth)
            report = loop_stability(nominal, controller, q_filter, plant=case.true_plant)
            cells.append(f"w_b={bandwidth:g}: {'stable' if report.stable else 'UNSTABLE'} "
                         f"(max Re {report.spectral_abscissa:.3g})")
        print(f"   binomial n={order}, k={order - 1}, q=1:  " + ";  ".join(cells))


# --- C. speed ---------------------------------------------------------------


def baseline_poles(nominal, controller, q_filter, plant):
    """python-control interconnect of the same blocks (Q Pn^-1 by TF algebra)."""
    q_tf = q_filter.to_transfer_function()
    blocks = [
        control.ss(plant, inputs="up", outputs="y", name="P"),
        control.ss(controller, inputs="e", outputs="uc", name="C"),
        control.ss(q_tf, inputs="u", outputs="g", name="Q"),
        control.ss(control.minreal(q_tf / nominal, verbose=False), inputs="y", outputs="f", name="F"),
        control.summing_junction(["uc", "-f", "g"], "u", name="sum_u"),
        control.summing_junction(["u", "d"], "up", name="sum_p"),
        control.summing_junction(["r", "-y"], "e", name="sum_e"),
    ]
    closed = control.interconnect(blocks, inplist=["r", "d"], outlist=["y"])
    return np.linalg.eigvals(closed.A)


def speed_table(repeats=20):
    case = load_case("two_inertia_joint")
    pn, c = case.nominal_plant, case.controller
    q_filter = classical_filter("butterworth", Structure(3, 2, 1), 20.0)
    plants = case.perturbed_plants
    start = time.perf_counter()
    for _ in range(repeats):
        mine = [loop_stability(pn, c, q_filter, plant=p).spectral_abscissa for p in plants]
    mine_time = (time.perf_counter() - start) / repeats
    start = time.perf_counter()
    for _ in range(repeats):
        base = [float(baseline_poles(pn, c, q_filter, p).real.max()) for p in plants]
    base_time = (time.perf_counter() - start) / repeats
    print()
    print(f"C. internal stability of the {len(plants)}-plant joint set, {repeats} repeats")
    print(f"   qconvex loop_stability      {1e3 * mine_time:8.2f} ms per set")
    print(f"   python-control interconnect {1e3 * base_time:8.2f} ms per set   "
          f"(ratio baseline/qconvex = {base_time / mine_time:.2f})")
    print(f"   max |difference| of the spectral abscissae: {max(abs(a - b) for a, b in zip(mine, base)):.2e} rad/s")


if __name__ == "__main__":
    accuracy_table()
    joint_table()
    speed_table()

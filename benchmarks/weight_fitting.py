"""Certified weights of (23) and (27): tightness on the two-inertia joint, and cost.

Run:  python benchmarks/weight_fitting.py          (well under a minute on one core)

A. Two-inertia joint (qconvex.cases "two_inertia_joint"), robustness weight W_TD of
   (23) with margin 0.1 (target m = 1.1 / E): the fitted W_TD of order 2, 3, 4, with
   the plain objective (floor 0) and the default floor, against the case's hand fit
   W_TD = W_E (1 + s/2000)^2, whose order-3 part W_E is the one fitted to (23) (the
   squared factor is a sensor-noise roll-off).  Tightness is log10(|W_TD| / m) on the
   default fit grid (400 log-spaced points over the loop's corners widened by two
   decades); "act." restricts it to the frequencies where m >= 0.1, where |W_TD Q| < 1
   actually constrains Q.  Every weight is certified on continuous frequency and
   checked on a 1e6-point grid (E from python-control).
B. The same for the performance weight W_C of (27), q = 1 (W_SD = 1/s^2), orders 0..2,
   against the case's W_C = 1.2 W_SD.
C. Cost of the continuous-frequency certificate of the hand-fitted W_TD against a
   1e6-point grid evaluation of (23) in python-control (the baseline, in the same
   process; the grid is not a proof).
D. A harder loop: double integrator, lead controller (crossover 1000 rad/s), W_T with
   three lightly damped (zeta = 0.01) modes near 26, 52 and 77 krad/s: orders 2..8.
"""

from __future__ import annotations

import math
import time

import control
import numpy as np

from qconvex import (
    bound_data,
    certify_robustness_weight,
    performance_weight_from_sensitivity,
    robustness_weight_from_bound,
)
from qconvex.cases import load_case
from qconvex.closed_loop.weight_fitting import ROBUSTNESS_FLOOR, tightness

MARGIN = 0.1
DENSE = np.logspace(-4, 7, 1_000_000)
ACTIVE_LEVEL = 0.1


def dense_margin_e(case, weight):
    loop = case.loop_gain(1j * DENSE)
    e = np.abs(1 + loop) / np.abs(case.uncertainty_weight(1j * DENSE)) - np.abs(loop)
    return float(np.min(e * np.abs(weight(1j * DENSE))) - 1.0)


def part_a(case):
    print("A. two-inertia joint, W_TD of (23), margin 0.1 (m = 1.1/E)")
    s = control.tf("s")
    hand_23 = control.minreal(case.robustness_weight / (1 + s / 2000) ** 2, verbose=False)
    fits = {}
    for floor in (0.0, ROBUSTNESS_FLOOR):
        for order in (2, 3, 4):
            start = time.perf_counter()
            fit = robustness_weight_from_bound(case.nominal_plant, case.controller,
                                               case.uncertainty_weight, order, margin=MARGIN, floor=floor)
            fits[floor, order] = (fit, time.perf_counter() - start)
    band = fits[0.0, 2][0].tightness.band
    omega = np.logspace(math.log10(band[0]), math.log10(band[1]), fits[0.0, 2][0].tightness.points)
    target = (1 + MARGIN) * bound_data(case.nominal_plant, case.controller, omega,
                                       uncertainty_weight=case.uncertainty_weight).inverse_e
    active = target >= ACTIVE_LEVEL
    print(f"   grid: {omega.size} points in [{omega[0]:.4g}, {omega[-1]:.4g}] rad/s; 'active': the "
          f"{int(active.sum())} points with m >= {ACTIVE_LEVEL} ([{omega[active][0]:.4g}, "
          f"{omega[active][-1]:.4g}] rad/s)")
    print(f"{'weight':>22} {'max':>7} {'mean':>7} {'act.max':>7} {'act.mean':>8} {'cert':>7} "
          f"{'worst margin':>12} {'at rad/s':>10} {'dense min':>10} {'|W(0)|':>8} {'time s':>6}")
    rows = [("hand W_E (23 part)", hand_23, None, None),
            ("hand W_TD (roll-off)", case.robustness_weight, None, None)]
    rows += [(f"order {n}, floor {floor:g}", fit.system, fit, elapsed)
             for (floor, n), (fit, elapsed) in fits.items()]
    for name, weight, fit, elapsed in rows:
        full = tightness(weight, omega, target)
        part = tightness(weight, omega[active], target[active])
        if fit is None:
            start = time.perf_counter()
            certificate = certify_robustness_weight(case.nominal_plant, case.controller,
                                                    case.uncertainty_weight, weight, MARGIN)
            elapsed = time.perf_counter() - start
        else:
            certificate = fit.certificate
        print(f"{name:>22} {full.maximum:7.4f} {full.mean:7.4f} {part.maximum:7.4f} {part.mean:8.4f} "
              f"{certificate.status.value:>7} {certificate.worst_margin:12.6f} "
              f"{certificate.worst_frequency:10.4g} {dense_margin_e(case, weight):10.6f} "
              f"{abs(weight(0j)):8.2g} {elapsed:6.2f}")
    for (floor, n), (fit, _) in fits.items():
        if floor:
            print(f"   order {n}, floor {floor:g}: zeros {np.round(fit.zeros, 4)}, poles "
                  f"{np.round(fit.poles, 3)}, gain {fit.gain:.5g}; refinements {fit.refinements}, "
                  f"gain raises {fit.gain_raises}, local fits {fit.fits}")


def part_b(case, q=1):
    print(f"\nB. two-inertia joint, W_C of (27), q = {q}, margin 0.1 (m = 1.1 |W_SD S0|)")
    sensitivity_weight = case.sensitivity_weight(q)
    print(f"{'weight':>10} {'max':>8} {'mean':>8} {'cert':>8} {'worst margin':>13} {'at rad/s':>10} {'time s':>7}")
    first = None
    for order in (0, 1, 2):
        start = time.perf_counter()
        fit = performance_weight_from_sensitivity(case.nominal_plant, case.controller,
                                                  sensitivity_weight, order, margin=MARGIN)
        elapsed = time.perf_counter() - start
        first = first or fit
        c = fit.certificate
        print(f"{'order ' + str(order):>10} {fit.tightness.maximum:8.4f} {fit.tightness.mean:8.4f} "
              f"{c.status.value:>8} {c.worst_margin:13.6f} {c.worst_frequency:10.4g} {elapsed:7.2f}")
    omega = np.logspace(math.log10(first.tightness.band[0]), math.log10(first.tightness.band[1]),
                        first.tightness.points)
    target = (1 + MARGIN) * bound_data(case.nominal_plant, case.controller, omega,
                                       sensitivity_weight=sensitivity_weight).sensitivity_bound
    paper = tightness(case.performance_weight(q), omega, target)
    print(f"{'1.2 W_SD':>10} {paper.maximum:8.4f} {paper.mean:8.4f}   (the case's W_C, made for "
          f"margin 0.064: min {paper.minimum:.4f} against the 1.1 target)")


def part_c(case):
    print("\nC. cost: certificate of the hand W_TD vs a 1e6-point grid check in python-control")
    repeats = 5
    start = time.perf_counter()
    for _ in range(repeats):
        dense_margin_e(case, case.robustness_weight)
    grid_time = (time.perf_counter() - start) / repeats
    start = time.perf_counter()
    for _ in range(repeats):
        certificate = certify_robustness_weight(case.nominal_plant, case.controller,
                                                case.uncertainty_weight, case.robustness_weight, MARGIN)
    certificate_time = (time.perf_counter() - start) / repeats
    print(f"   1e6-point grid: {grid_time * 1e3:.1f} ms; certificate: {certificate_time * 1e3:.1f} ms "
          f"({certificate.intervals} intervals); ratio certificate/grid = {certificate_time / grid_time:.3f}")


def part_d():
    print("\nD. double integrator + lead, W_T with three modes (zeta 0.01), margin 0.1")
    s = control.tf("s")
    wc = 1000.0
    plant = 1 / s**2
    controller = (wc**2 / 3) * (1 + s / (wc / 3)) / (1 + s / (3 * wc))
    uncertainty = 0.05 + 0 * s
    for frequency, amplitude in ((4100, 0.02), (8200, 0.03), (12300, 0.02)):
        w = 2 * np.pi * frequency
        uncertainty = uncertainty + amplitude * s**2 / (s**2 + 2 * 0.01 * w * s + w**2)
    uncertainty = control.minreal(uncertainty, verbose=False)
    omega = np.logspace(0, 7, 1_000_000)
    loop = (plant * controller)(1j * omega)
    e = np.abs(1 + loop) / np.abs(uncertainty(1j * omega)) - np.abs(loop)
    print(f"{'order':>6} {'max':>7} {'mean':>7} {'act.max':>7} {'act.mean':>8} {'cert':>7} "
          f"{'worst margin':>12} {'dense min':>10} {'refine':>6} {'fits':>5} {'time s':>6}")
    for order in (2, 4, 6, 8):
        start = time.perf_counter()
        fit = robustness_weight_from_bound(plant, controller, uncertainty, order, margin=MARGIN)
        elapsed = time.perf_counter() - start
        dense = float(np.min(e * np.abs(fit.system(1j * omega))) - 1)
        grid = np.logspace(math.log10(fit.tightness.band[0]), math.log10(fit.tightness.band[1]),
                           fit.tightness.points)
        target = (1 + MARGIN) * bound_data(plant, controller, grid, uncertainty_weight=uncertainty).inverse_e
        active = target >= ACTIVE_LEVEL
        part = tightness(fit.system, grid[active], target[active])
        print(f"{order:6d} {fit.tightness.maximum:7.4f} {fit.tightness.mean:7.4f} {part.maximum:7.4f} "
              f"{part.mean:8.4f} {fit.certificate.status.value:>7} {fit.certificate.worst_margin:12.6f} "
              f"{dense:10.6f} {fit.refinements:6d} {fit.fits:5d} {elapsed:6.2f}")


if __name__ == "__main__":
    joint = load_case("two_inertia_joint")
    part_a(joint)
    part_b(joint)
    part_c(joint)
    part_d()

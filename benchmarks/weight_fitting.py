"""Certified weights of (23) and (27): tightness on the two-inertia joint, and cost.

Run:  python benchmarks/weight_fitting.py          (well under a minute on one core)

A. Two-inertia joint (qconvex.cases "two_inertia_joint"), robustness weight W_TD of
   (23) with margin 0.1 (target m = 1.1 / E): the fitted W_TD of order 2, 3, 4 against
   the case's hand-fitted W_TD = 0.8 s (s + 175) / (s^2 + 13.2 s + 12100).  Tightness
   is log10(|W_TD| / m) on the default fit grid (400 log-spaced points over the loop's
   corners widened by two decades); "active" restricts it to the frequencies where
   m >= 0.1, where |W_TD Q| < 1 actually constrains Q.  Every weight is certified on
   continuous frequency and checked on a 1e6-point grid (E from python-control).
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
from qconvex.weight_fitting import tightness

MARGIN = 0.1
DENSE = np.logspace(-4, 7, 1_000_000)
ACTIVE_LEVEL = 0.1


def dense_margin_e(case, weight):
    loop = case.loop_gain(1j * DENSE)
    e = np.abs(1 + loop) / np.abs(case.uncertainty_weight(1j * DENSE)) - np.abs(loop)
    return float(np.min(e * np.abs(weight(1j * DENSE))) - 1.0)


def part_a(case):
    print("A. two-inertia joint, W_TD of (23), margin 0.1 (m = 1.1/E)")
    print(f"{'weight':>10} {'max':>8} {'mean':>8} {'act.max':>8} {'act.mean':>8} "
          f"{'cert':>8} {'worst margin':>13} {'at rad/s':>10} {'dense min':>10} {'time s':>7}")
    fits = {}
    for order in (2, 3, 4):
        start = time.perf_counter()
        fits[order] = robustness_weight_from_bound(
            case.nominal_plant, case.controller, case.uncertainty_weight, order, margin=MARGIN)
        fits[order] = (fits[order], time.perf_counter() - start)
    grid = fits[2][0].tightness.band
    omega = np.logspace(math.log10(grid[0]), math.log10(grid[1]), fits[2][0].tightness.points)
    target = (1 + MARGIN) * bound_data(case.nominal_plant, case.controller, omega,
                                       uncertainty_weight=case.uncertainty_weight).inverse_e
    active = target >= ACTIVE_LEVEL
    rows = [("hand", case.robustness_weight, None, None)]
    rows += [(f"order {n}", fit.system, fit, elapsed) for n, (fit, elapsed) in fits.items()]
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
        print(f"{name:>10} {full.maximum:8.4f} {full.mean:8.4f} {part.maximum:8.4f} {part.mean:8.4f} "
              f"{certificate.status.value:>8} {certificate.worst_margin:13.6f} "
              f"{certificate.worst_frequency:10.4g} {dense_margin_e(case, weight):10.6f} {elapsed:7.2f}")
    print(f"   grid: {omega.size} points in [{omega[0]:.4g}, {omega[-1]:.4g}] rad/s; active band "
          f"(m >= {ACTIVE_LEVEL}): [{omega[active][0]:.4g}, {omega[active][-1]:.4g}] rad/s")
    for n, (fit, _) in fits.items():
        print(f"   order {n}: zeros {np.round(fit.zeros, 4)}, poles {np.round(fit.poles, 3)}, "
              f"gain {fit.gain:.5g}; refinements {fit.refinements}, gain raises {fit.gain_raises}, "
              f"local fits {fit.fits}")
    band = omega[active]
    band_grid = np.logspace(math.log10(band[0]), math.log10(band[-1]), omega.size)
    print(f"\n   fitted on the active band only (frequencies = {band_grid.size} points in "
          f"[{band_grid[0]:.4g}, {band_grid[-1]:.4g}] rad/s); |W_TD(0)| must stay < 1 for (29)")
    print(f"{'weight':>10} {'max':>8} {'mean':>8} {'act.max':>8} {'act.mean':>8} {'cert':>8} "
          f"{'|W_TD(0)|':>10} {'time s':>7}")
    hand_part = tightness(case.robustness_weight, omega[active], target[active])
    print(f"{'hand':>10} {tightness(case.robustness_weight, omega, target).maximum:8.4f} "
          f"{tightness(case.robustness_weight, omega, target).mean:8.4f} {hand_part.maximum:8.4f} "
          f"{hand_part.mean:8.4f} {'proven':>8} {abs(case.robustness_weight(0j)):10.3g} {'':>7}")
    for order in (2, 3, 4):
        start = time.perf_counter()
        fit = robustness_weight_from_bound(case.nominal_plant, case.controller, case.uncertainty_weight,
                                           order, margin=MARGIN, frequencies=band_grid)
        elapsed = time.perf_counter() - start
        full = tightness(fit.system, omega, target)
        part = tightness(fit.system, omega[active], target[active])
        print(f"{'order ' + str(order):>10} {full.maximum:8.4f} {full.mean:8.4f} {part.maximum:8.4f} "
              f"{part.mean:8.4f} {fit.certificate.status.value:>8} {abs(fit.system(0j)):10.3g} {elapsed:7.2f}")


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
    print(f"{'1.2 W_SD':>10} {paper.maximum:8.4f} {paper.mean:8.4f}   (the case's W_C; min "
          f"{paper.minimum:.4f})")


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
    print(f"{'order':>6} {'max':>8} {'mean':>8} {'cert':>8} {'worst margin':>13} {'dense min':>10} "
          f"{'refine':>6} {'fits':>5} {'time s':>7}")
    for order in (2, 4, 6, 8):
        start = time.perf_counter()
        fit = robustness_weight_from_bound(plant, controller, uncertainty, order, margin=MARGIN)
        elapsed = time.perf_counter() - start
        dense = float(np.min(e * np.abs(fit.system(1j * omega))) - 1)
        print(f"{order:6d} {fit.tightness.maximum:8.4f} {fit.tightness.mean:8.4f} "
              f"{fit.certificate.status.value:>8} {fit.certificate.worst_margin:13.6f} {dense:10.6f} "
              f"{fit.refinements:6d} {fit.fits:5d} {elapsed:7.2f}")


if __name__ == "__main__":
    joint = load_case("two_inertia_joint")
    part_a(joint)
    part_b(joint)
    part_c(joint)
    part_d()

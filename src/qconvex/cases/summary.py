"""The consistency figures of a case, as a table: ``python -m qconvex.cases.summary [--no-designs] [NAME ...]``.

For each case: its crossover and phase margin, sup |1/(1 + L)| against the margin
of W_C (27), the coverage margin of W_T (15) (min over w of |W_T| / max_i |Delta_i|,
the delay applied), ||W_T T0||_inf (the precondition of section 2.3), the margin
of (23) (min over w of E |W_TD|, > 1 means |W_TD^-1| < E) and |W_TD(0)|; and the
verified gamma of the Butterworth filter Omega(k + q, k, q) for each q of the case.

The figures are computed on a dense grid (with every plant's resonance frequency
added); ||W_T T0||_inf is the Hamiltonian-method norm of :func:`qconvex.norms.hinf_norm`
(AB13DD with the core's check of its answer).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from ..norms import hinf_norm
from ..realization import Realization
from .base import BenchmarkCase

__all__ = ["CaseSummary", "summarize", "summary_grid", "format_summaries", "main"]

#: Default grid of :func:`summary_grid` (rad/s): 1e-3..1e7, 20000 points.
GRID_RANGE = (-3.0, 7.0)
GRID_POINTS = 20001


@dataclass(frozen=True)
class CaseSummary:
    """Consistency figures of one case (see the module docstring).

    Attributes
    ----------
    name : str
    plants : int
        Size of the perturbation set.
    delay : float
        Td (s).
    crossover : float
        Where |L(jw)| = 1 (rad/s), the highest such frequency.
    phase_margin : float
        180 + arg L(j crossover), degrees.
    sensitivity_peak : float
        sup |1 / (1 + L)| on the grid.
    performance_margin : float
        The case's margin of W_C over W_SD (must exceed ``sensitivity_peak``).
    coverage_margin : float
        min |W_T| / max_i |Delta_i| (>= 1: (15) holds).
    precondition_norm : float
        ||W_T T0||_inf (< 1 required).
    robustness_margin : float
        min E(w) |W_TD(jw)| (> 1: (23) holds).
    robustness_at_zero : float
        |W_TD(0)|.
    """

    name: str
    plants: int
    delay: float
    crossover: float
    phase_margin: float
    sensitivity_peak: float
    performance_margin: float
    coverage_margin: float
    precondition_norm: float
    robustness_margin: float
    robustness_at_zero: float


def summary_grid(case: BenchmarkCase) -> NDArray[np.float64]:
    """A log grid over GRID_RANGE with |Im p| of every lightly damped pole of the set added.

    Parameters
    ----------
    case : BenchmarkCase
    """
    grid = np.logspace(*GRID_RANGE, GRID_POINTS)
    extra = [np.abs(plant.poles().imag) for plant in case.perturbed_plants]
    extra = [values[values > 0] for values in extra]
    return np.unique(np.concatenate([grid, *extra]))


def _crossover(case: BenchmarkCase, grid: NDArray[np.float64]) -> float:
    level = np.log(np.abs(case.loop_gain(1j * grid)))
    index = int(np.flatnonzero((level[:-1] > 0) & (level[1:] <= 0))[-1])
    if level[index + 1] == 0.0:
        return float(grid[index + 1])
    return float(np.exp(scipy.optimize.brentq(
        lambda x: math.log(abs(case.loop_gain(1j * math.exp(x)))),
        math.log(grid[index]), math.log(grid[index + 1]), xtol=1e-14)))


def summarize(case: BenchmarkCase) -> CaseSummary:
    """The consistency figures of a case.

    Parameters
    ----------
    case : BenchmarkCase

    Returns
    -------
    CaseSummary
    """
    grid = summary_grid(case)
    s = 1j * grid
    loop = case.loop_gain(s)
    crossover = _crossover(case, grid)
    t0 = control.feedback(case.loop_gain, 1)
    product = control.ss(control.minreal(case.uncertainty_weight * t0, verbose=False))
    precondition = hinf_norm(Realization(product.A, product.B, product.C, product.D)).value
    coverage = np.abs(case.uncertainty_weight(s)) / case.uncertainty_envelope(grid)
    return CaseSummary(
        name=case.name,
        plants=len(case.perturbed_plants),
        delay=case.delay,
        crossover=crossover,
        phase_margin=float(180.0 + np.degrees(np.angle(case.loop_gain(1j * crossover)))),
        sensitivity_peak=float(np.max(1.0 / np.abs(1.0 + loop))),
        performance_margin=case.performance_margin,
        coverage_margin=float(coverage.min()),
        precondition_norm=float(precondition),
        robustness_margin=float(np.min(case.robustness_bound(grid) * np.abs(case.robustness_weight(s)))),
        robustness_at_zero=float(abs(case.robustness_weight(0j))),
    )


def format_summaries(summaries: Sequence[CaseSummary]) -> str:
    """A Markdown table of case summaries.

    Parameters
    ----------
    summaries : sequence of CaseSummary
    """
    header = ("case", "plants", "Td [s]", "wc [rad/s]", "PM [deg]", "sup|S0| / margin",
              "(15) cover", "||W_T T0||", "(23) margin", "|W_TD(0)|")
    rows = [header] + [(
        item.name, str(item.plants), f"{item.delay:g}", f"{item.crossover:.4g}",
        f"{item.phase_margin:.1f}", f"{item.sensitivity_peak:.3f} / {item.performance_margin:g}",
        f"{item.coverage_margin:.3f}", f"{item.precondition_norm:.3f}",
        f"{item.robustness_margin:.3f}", f"{item.robustness_at_zero:.3g}",
    ) for item in summaries]
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = ["| " + " | ".join(cell.ljust(w) for cell, w in zip(row, widths)) + " |" for row in rows]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the summary table and the Butterworth gammas of every (or the named) case.

    Parameters
    ----------
    argv : sequence of str, optional
        Case names (default: all of :data:`qconvex.cases.CASE_NAMES`), optionally
        preceded by ``--no-designs`` to print the consistency table only.
    """
    from ..pipeline import design
    from ..structure import Structure
    from . import CASE_NAMES, load_case

    arguments = list(argv or ())
    designs = "--no-designs" not in arguments
    names = [name for name in arguments if name != "--no-designs"] or list(CASE_NAMES)
    cases = [load_case(name) for name in names]
    print(format_summaries([summarize(case) for case in cases]))
    if not designs:
        return 0
    print("\n| case | q | structure | gamma (verified, butterworth) | bandwidth [rad/s] |")
    print("|---|---|---|---|---|")
    for case in cases:
        k = case.relative_degree
        for q in case.internal_model_orders:
            result = design(case.inner_loop_problem(q), Structure(k + q, k, q), method="butterworth")
            print(f"| {case.name} | {q} | {result.structure} | {result.gamma:.5g} | "
                  f"{result.details.bandwidth:.4g} |")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))

"""The benchmark-case record shared by all built-in cases.

A case holds everything the paper's Section 2 needs: the nominal plant Pn, the
elastic "true" plant(s) it approximates, an outer controller C designed for Pn, the
multiplicative-uncertainty bound W_T of (15) that covers every true plant, and the
sensitivity weight W_SD of (19).  It also holds inner-loop weights for problem (29)
that satisfy the sufficient conditions (23) and (27): W_TD with
|W_TD^-1| < E(w) = |W_T^-1 (1 + L)| - |L|, and W_C = margin * W_SD with
margin > sup |1 / (1 + L)|, so that |W_SD / (1 + L)| < |W_C| everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from ..problem import InnerLoopProblem
from ..structure import Structure
from ..weights import integral_weight

__all__ = ["BenchmarkCase"]


@dataclass(frozen=True, repr=False)
class BenchmarkCase:
    """A DOB design case: plant family, outer loop and weights.

    Attributes
    ----------
    name : str
        Identifier used by :func:`qconvex.cases.load_case`.
    title : str
        One-line description.
    source : str
        Where the plant data come from.
    nominal_plant : control.TransferFunction
        Pn, the model inverted by the DOB (relative degree ``relative_degree``,
        minimum phase).
    true_plant : control.TransferFunction
        The elastic model with nominal parameters (Pn is its rigid-body part).
    perturbed_plants : tuple of control.TransferFunction
        The perturbation set, ``true_plant`` included; W_T covers all of them.
    perturbation_labels : tuple of str
        One label per perturbed plant.
    controller : control.TransferFunction
        Outer controller C, designed for Pn, with ||W_T T0||_inf < 1.
    uncertainty_weight : control.TransferFunction
        W_T of (15): |P/Pn - 1| <= |W_T| for every perturbed plant.
    robustness_weight : control.TransferFunction
        W_TD satisfying (23) with a margin.
    sensitivity_crossover : float
        W_SD = (w_s / s)^(q+1) with this w_s (rad/s).
    performance_margin : float
        W_C = performance_margin * W_SD; exceeds sup |1/(1 + L)| so (27) holds.
    relative_degree : int
        Relative degree of Pn, the smallest admissible k.
    delay : float
        Input-output delay (s) of the true and perturbed plants, e.g. computation and
        hold of a sampled servo.  The rational plants are delay-free; use
        :meth:`plant_response` for responses that include it.
    """

    name: str
    title: str
    source: str
    nominal_plant: control.TransferFunction
    true_plant: control.TransferFunction
    perturbed_plants: tuple
    perturbation_labels: tuple
    controller: control.TransferFunction
    uncertainty_weight: control.TransferFunction
    robustness_weight: control.TransferFunction
    sensitivity_crossover: float
    performance_margin: float
    relative_degree: int
    delay: float = 0.0
    notes: str = field(default="")

    def plant_response(self, plant: control.TransferFunction, omega: np.ndarray) -> np.ndarray:
        """P(jw) e^(-jw delay) of a true or perturbed plant at frequencies omega (rad/s)."""
        omega = np.asarray(omega, dtype=float)
        return plant(1j * omega) * np.exp(-1j * omega * self.delay)

    def sensitivity_weight(self, internal_model_order: int) -> control.TransferFunction:
        """W_SD of (19): (w_s / s)^(q+1), exact integrators."""
        return integral_weight(internal_model_order, self.sensitivity_crossover)

    def performance_weight(self, internal_model_order: int) -> control.TransferFunction:
        """W_C of (29): performance_margin * W_SD, which satisfies (27)."""
        return self.performance_margin * self.sensitivity_weight(internal_model_order)

    def inner_loop_problem(self, internal_model_order: int) -> InnerLoopProblem:
        """Problem (29) for internal-model order q: W_C with q + 1 integrators, W_TD."""
        return InnerLoopProblem(self.performance_weight(internal_model_order), self.robustness_weight)

    def structures(self, internal_model_order: int) -> tuple[Structure, ...]:
        """Suggested structures: n = k + q (classical) up to k + q + 4."""
        k, q = self.relative_degree, internal_model_order
        return tuple(Structure(k + q + extra, k, q) for extra in range(5))

    @property
    def loop_gain(self) -> control.TransferFunction:
        """L = Pn C."""
        return self.nominal_plant * self.controller

    def __repr__(self) -> str:
        return f"BenchmarkCase({self.name!r}: {self.title})"

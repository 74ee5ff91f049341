"""The benchmark-case record shared by all built-in cases.

A case holds everything the paper's Section 2 needs: the nominal plant Pn, the
elastic "true" plant(s) it approximates, an outer controller C designed for Pn, the
multiplicative-uncertainty bound W_T of (15) that covers every true plant, and the
sensitivity weight W_SD of (19).  It also holds inner-loop weights for problem (29)
that satisfy the sufficient conditions (23) and (27): W_TD with
|W_TD^-1| < E(w) = |W_T^-1 (1 + L)| - |L|, and W_C = margin * W_SD with
margin > sup |1 / (1 + L)|, so that |W_SD / (1 + L)| < |W_C| everywhere.

Delays
------
Plants with a transport delay (the hard-disk drives, e^(-Td s)) keep it out of the
rational objects: ``true_plant`` and ``perturbed_plants`` are the delay-free rational
parts and :attr:`BenchmarkCase.delay` holds Td.  Every frequency-domain check that
involves a true or perturbed plant goes through :meth:`BenchmarkCase.plant_response`,
which multiplies by e^(-j w Td) exactly, so W_T of (15) covers the delayed plants:

    |P(jw) e^(-j w Td) / Pn(jw) - 1| <= |W_T(jw)|   for every plant of the set.

The nominal plant Pn, the controller and the weights are delay-free (the DOB inverts
a rational Pn; the delay is part of the uncertainty W_T covers).  Sampled-data design
(zero-order hold, ``sampling_time``) is not part of these continuous-time cases.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..problem import InnerLoopProblem
from ..structure import Structure
from ..weights import integral_weight

__all__ = ["BenchmarkCase", "DEFAULT_ORDER_OFFSETS", "DEFAULT_INTERNAL_MODEL_ORDERS"]

#: Orders above the classical n = k + q offered by :meth:`BenchmarkCase.structures`.
DEFAULT_ORDER_OFFSETS: tuple[int, ...] = (0, 1, 2, 3, 4)
#: Internal-model orders q a case is built (and tested) for.
DEFAULT_INTERNAL_MODEL_ORDERS: tuple[int, ...] = (0, 1, 2)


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
        minimum phase, delay-free).
    true_plant : control.TransferFunction
        The elastic model with nominal parameters (Pn is its rigid-body or
        reduced-order part), without the delay.
    perturbed_plants : tuple of control.TransferFunction
        The perturbation set, ``true_plant`` included, without the delay; W_T covers
        all of them with the delay applied (:meth:`plant_response`).
    perturbation_labels : tuple of str
        One label per perturbed plant.
    controller : control.TransferFunction
        Outer controller C, designed for Pn, with ||W_T T0||_inf < 1.
    uncertainty_weight : control.TransferFunction
        W_T of (15): |P e^(-s Td)/Pn - 1| <= |W_T| for every perturbed plant.
    robustness_weight : control.TransferFunction
        W_TD satisfying (23) with a margin.
    sensitivity_crossover : float
        W_SD = (w_s / s)^(q+1) with this w_s (rad/s).
    performance_margin : float
        W_C = performance_margin * W_SD; exceeds sup |1/(1 + L)| so (27) holds.
    relative_degree : int
        Relative degree of Pn, the smallest admissible k.
    delay : float
        Input-output delay Td >= 0 (s) of the true and perturbed plants (transport
        delay, or computation and hold of a sampled servo).  The rational plants are
        delay-free; :meth:`plant_response` includes it.
    notes : str
        Free-text remarks (assumptions, conservatism).
    sampling_time : float or None
        The benchmark's sampling period (s), for reference; the case itself is
        continuous time.
    order_offsets : tuple of int
        n - (k + q) of the structures offered by :meth:`structures`.
    internal_model_orders : tuple of int
        The q the case is built and tested for.

    Raises
    ------
    ValueError
        If the perturbation set and its labels differ in length, or a number is out
        of range.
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
    sampling_time: float | None = None
    order_offsets: tuple[int, ...] = DEFAULT_ORDER_OFFSETS
    internal_model_orders: tuple[int, ...] = DEFAULT_INTERNAL_MODEL_ORDERS

    def __post_init__(self) -> None:
        if len(self.perturbed_plants) != len(self.perturbation_labels):
            raise ValueError(
                f"case {self.name!r}: {len(self.perturbed_plants)} perturbed plants but "
                f"{len(self.perturbation_labels)} labels; give one label per plant"
            )
        if not (np.isfinite(self.delay) and self.delay >= 0):
            raise ValueError(f"case {self.name!r}: delay must be finite and >= 0 s, got {self.delay!r}")
        if self.sampling_time is not None and not (np.isfinite(self.sampling_time) and self.sampling_time > 0):
            raise ValueError(
                f"case {self.name!r}: sampling_time must be None or finite and > 0 s, "
                f"got {self.sampling_time!r}"
            )
        for label, value in (("sensitivity_crossover", self.sensitivity_crossover),
                             ("performance_margin", self.performance_margin)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"case {self.name!r}: {label} must be finite and > 0, got {value!r}")
        if not self.order_offsets or min(self.order_offsets) < 0:
            raise ValueError(
                f"case {self.name!r}: order_offsets must be non-empty and >= 0, got {self.order_offsets!r}"
            )

    def sensitivity_weight(self, internal_model_order: int) -> control.TransferFunction:
        """W_SD of (19): (w_s / s)^(q+1), exact integrators.

        Parameters
        ----------
        internal_model_order : int
            q >= 0.
        """
        return integral_weight(internal_model_order, self.sensitivity_crossover)

    def performance_weight(self, internal_model_order: int) -> control.TransferFunction:
        """W_C of (29): performance_margin * W_SD, which satisfies (27).

        Parameters
        ----------
        internal_model_order : int
            q >= 0.
        """
        return self.performance_margin * self.sensitivity_weight(internal_model_order)

    def inner_loop_problem(self, internal_model_order: int) -> InnerLoopProblem:
        """Problem (29) for internal-model order q: W_C with q + 1 integrators, W_TD.

        Parameters
        ----------
        internal_model_order : int
            q >= 0.

        Examples
        --------
        >>> from qconvex.cases import load_case
        >>> load_case("hdd_fpw").inner_loop_problem(1).performance.integrators
        2
        """
        return InnerLoopProblem(self.performance_weight(internal_model_order), self.robustness_weight)

    def structures(self, internal_model_order: int) -> tuple[Structure, ...]:
        """Suggested structures Omega(k + q + o, k, q) for o in ``order_offsets``.

        o = 0 is the classical filter (binomial, Butterworth, Bessel); larger orders
        leave numerator coefficients free for the optimising methods.

        Parameters
        ----------
        internal_model_order : int
            q >= 0.
        """
        k, q = self.relative_degree, internal_model_order
        return tuple(Structure(k + q + extra, k, q) for extra in self.order_offsets)

    @property
    def loop_gain(self) -> control.TransferFunction:
        """L = Pn C (delay-free: the outer loop is designed on Pn)."""
        return self.nominal_plant * self.controller

    def plant_response(self, plant: control.TransferFunction, omega: ArrayLike) -> NDArray[np.complex128]:
        """P(jw) e^(-j w Td): the frequency response of a true or perturbed plant.

        Parameters
        ----------
        plant : control.TransferFunction
            One of ``true_plant`` / ``perturbed_plants`` (the delay-free rational part).
        omega : array_like
            Frequencies in rad/s.

        Returns
        -------
        ndarray of complex

        Notes
        -----
        The delay is applied exactly, e^(-j w Td) = cos(w Td) - j sin(w Td); the nominal
        plant Pn is delay-free, evaluate it directly as ``nominal_plant(1j * omega)``.
        """
        omega = np.asarray(omega, dtype=float)
        return plant(1j * omega) * np.exp(-1j * omega * self.delay)

    def multiplicative_errors(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Delta_i(jw) = P_i(jw) e^(-j w Td) / Pn(jw) - 1 for every perturbed plant.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.

        Returns
        -------
        ndarray of complex, shape (len(perturbed_plants), len(omega))
        """
        omega = np.asarray(omega, dtype=float)
        nominal = self.nominal_plant(1j * omega)
        return np.array([self.plant_response(plant, omega) / nominal - 1.0
                         for plant in self.perturbed_plants])

    def uncertainty_envelope(self, omega: ArrayLike) -> NDArray[np.float64]:
        """max_i |Delta_i(jw)|, the quantity W_T bounds in (15).

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        return np.max(np.abs(self.multiplicative_errors(omega)), axis=0)

    def robustness_bound(self, omega: ArrayLike) -> NDArray[np.float64]:
        """E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)| of (23); |W_TD^-1| must stay below it.

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        s = 1j * np.asarray(omega, dtype=float)
        loop = self.loop_gain(s)
        return np.abs(1.0 + loop) / np.abs(self.uncertainty_weight(s)) - np.abs(loop)

    def __repr__(self) -> str:
        return f"BenchmarkCase({self.name!r}: {self.title})"

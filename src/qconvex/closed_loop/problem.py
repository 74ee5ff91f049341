"""The closed-loop Q-filter problem (20): Pn, C, W_T and W_SD, checked at construction.

:class:`ClosedLoopProblem` factors Pn and C (:mod:`qconvex.closed_loop.factors`),
checks that C stabilises Pn and that Pn is minimum phase (its zeros are poles of
Q Pn^-1), forms the rows of (20) in the stacked form of (29)
(:class:`~qconvex.closed_loop.rows.ClosedLoopRows`) and checks the precondition
||W_T T0||_inf < 1 of section 2.3 on continuous frequency (Hamiltonian method on the
realisation of c = W_T T0); a failure raises :class:`qconvex.InfeasibleError` naming
the norm and the frequency, unless ``require_precondition=False`` (then only the
direct route of (20) is available).

Frequency-response data
-----------------------
Pn, C, W_T and W_SD may each be ``control.FrequencyResponseData`` on one common grid
(FRF-based design).  The rows are then data (:class:`qconvex.weights.FrequencyDataWeight`):
the gridded methods work on them directly, the evaluation is made at the data
frequencies only (``exact`` False), the precondition is checked there, and the
internal stability of the outer loop cannot be verified from data (it is assumed, and
:class:`~qconvex.closed_loop.ClosedLoopEvaluation` says so).  The H-infinity route
needs rational weights: :meth:`ClosedLoopProblem.derive_weights` fits them to the data
(valid at the data frequencies only).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2, equations (13)-(29).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InfeasibleError, InvalidGridError, InvalidStructureError, InvalidWeightError
from ..evaluation import evaluate
from ..formatting import frequency_text
from ..norms import hinf_norm
from ..problem import InnerLoopProblem
from ..structure import Structure
from ..weights import (
    FrequencyDataWeight,
    RationalWeight,
    Weight,
    validate_frequencies,
    validate_weight,
)
from .derived_weights import DerivedWeights, derive_weights
from .factors import Factors, OuterLoop, factors, unstable
from .loop import DobLoop
from .rows import ClosedLoopRows, Precondition, product_weight

__all__ = ["ClosedLoopProblem", "DATA_GRID_TOLERANCE"]


#: Relative tolerance of the frequency match between frequency-response data inputs.
DATA_GRID_TOLERANCE = 1e-12


def _data_values(system: object, role: str) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """Frequencies and values of a SISO frequency-response data object."""
    if system.ninputs != 1 or system.noutputs != 1:
        raise InvalidStructureError(
            f"{role} must be SISO, got {system.noutputs} outputs x {system.ninputs} inputs"
        )
    frequencies = validate_frequencies(np.asarray(system.omega, dtype=float), f"{role} frequencies")
    values = np.asarray(system.frdata, dtype=complex).reshape(-1)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise InvalidGridError(
            f"{role} has a non-finite value {values[bad[0]]} at {frequencies[bad[0]]:.6g} "
            "rad/s; repair or drop that sample"
        )
    return frequencies, values


def _common_grid(grids: list[tuple[str, NDArray[np.float64]]]) -> NDArray[np.float64]:
    """The one grid shared by every frequency-data input, or raise naming the culprit."""
    name, first = grids[0]
    for other_name, other in grids[1:]:
        if other.shape != first.shape or not np.allclose(other, first, rtol=DATA_GRID_TOLERANCE, atol=0):
            raise InvalidGridError(
                f"{name} and {other_name} are frequency-response data on different grids; "
                "resample them on one set of frequencies"
            )
    return first.copy()


@dataclass(frozen=True, repr=False)
class ClosedLoopProblem:
    """The closed-loop Q-filter problem (20): Pn, C, W_T (15) and W_SD (19).

    Parameters
    ----------
    nominal_plant : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        Pn: SISO, continuous, proper; minimum phase (its zeros are poles of Q Pn^-1).
        Integrators allowed.
    controller : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        The outer controller C (proper); it must stabilise Pn.
    uncertainty_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_T of (15), |Delta(jw)| <= |W_T(jw)|: stable, no integrators, |W_T(0)| < 1;
        may grow like s^e with e <= the relative degree of L (W_T T0 proper) and
        e <= k (W_T T proper).
    sensitivity_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_SD of (19): stable and proper up to exact integrators (e.g.
        ``integral_weight(q, w_s)``); the integrators not cancelled by those of L
        must be at most q + 1.
    require_precondition : bool, optional
        Raise when ||W_T T0||_inf >= 1 (default).  With False the problem is built
        anyway (the direct route of (20) still works; :meth:`derive_weights` raises).

    Attributes
    ----------
    rows : ClosedLoopRows
        (20) in the stacked form of (29) (see the module notes).
    precondition : Precondition
        ||W_T T0||_inf and its verdict.

    Raises
    ------
    InvalidStructureError
        If a system is not SISO continuous proper, Pn is not minimum phase, or the
        loop is ill posed.
    InvalidWeightError
        If a weight is not admissible (unstable, integrators in W_T, improper W_SD,
        W_T T0 improper).
    InvalidGridError
        If frequency-response data inputs are on different grids or not finite.
    UnstableLoopError
        If C does not stabilise Pn (rational inputs).
    InfeasibleError
        If ||W_T T0||_inf >= 1 and ``require_precondition`` is True: E(w) of (23) is
        not positive at the reported frequency, so no W_TD satisfies (23).

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> problem.precondition.holds, problem.rows.performance.integrators
    (True, 0)
    """

    nominal_plant: object
    controller: object
    uncertainty_weight: object
    sensitivity_weight: object
    require_precondition: bool = True
    rows: ClosedLoopRows = field(init=False, compare=False)
    precondition: Precondition = field(init=False, compare=False)
    _nominal: Factors | None = field(init=False, compare=False)
    _loop: OuterLoop | None = field(init=False, compare=False)
    _data_gain: FrequencyDataWeight | None = field(init=False, compare=False)

    def __post_init__(self) -> None:
        uncertainty = validate_weight(self.uncertainty_weight, "uncertainty_weight W_T",
                                      allow_integrators=False, allow_improper=True)
        sensitivity = validate_weight(self.sensitivity_weight, "sensitivity_weight W_SD",
                                      allow_integrators=True, allow_improper=False)
        inputs = (("nominal_plant Pn", self.nominal_plant), ("controller C", self.controller))
        data = [(role, value) for role, value in inputs
                if isinstance(value, control.FrequencyResponseData)]
        data_gain = None
        if data or uncertainty.is_frequency_data or sensitivity.is_frequency_data:
            nominal, data_gain, rows, precondition = _data_problem(inputs, uncertainty, sensitivity)
            loop = None
        else:
            nominal, loop, rows, precondition = _rational_problem(inputs, uncertainty, sensitivity)
        object.__setattr__(self, "_data_gain", data_gain)
        object.__setattr__(self, "_nominal", nominal)
        object.__setattr__(self, "_loop", loop)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "precondition", precondition)
        if self.require_precondition and not precondition.holds:
            raise InfeasibleError(
                f"the precondition of section 2.3 fails: ||W_T T0||_inf = {precondition.norm:.6g} "
                f">= 1 at {frequency_text(precondition.peak_frequency)}, so E(w) = "
                "|W_T^-1 (1 + L)| - |L| <= 0 there and no W_TD satisfies (23).  Lower the "
                "outer-loop bandwidth or the uncertainty weight until ||W_T T0||_inf < 1 "
                "(or pass require_precondition=False to solve (20) directly anyway)"
            )

    # -- properties ----------------------------------------------------------

    @property
    def is_frequency_data(self) -> bool:
        """True when an input is frequency-response data (the rows are data)."""
        return self.rows.is_frequency_data

    @property
    def nominal_relative_degree(self) -> int | None:
        """Relative degree of Pn (None for frequency data): the smallest admissible k."""
        return None if self._nominal is None else self._nominal.relative_degree

    @property
    def outer_loop(self) -> OuterLoop | None:
        """L = Pn C by its factors, stable (None for frequency data)."""
        return self._loop

    @property
    def loop_integrators(self) -> int | None:
        """Exact integrators of L = Pn C (None for frequency data)."""
        return None if self._loop is None else self._loop.integrators

    @property
    def outer_closed_loop_poles(self) -> NDArray[np.complex128] | None:
        """Poles of 1 / (1 + L) (rad/s; None for frequency data)."""
        return None if self._loop is None else self._loop.closed_loop_poles.copy()

    def data_frequencies(self) -> NDArray[np.float64] | None:
        """The data frequencies (rad/s) of a frequency-data problem, else None."""
        return self.rows.data_frequencies()

    def characteristic_frequencies(self) -> NDArray[np.float64]:
        """Pole/zero magnitudes and 0 dB crossings of the rows' weights (rad/s)."""
        return self.rows.characteristic_frequencies()

    def frequency_band(self, decades: float = 2.0) -> tuple[float, float]:
        """A band covering :meth:`characteristic_frequencies` with ``decades`` of margin.

        Parameters
        ----------
        decades : float, optional
            Margin on each side, in decades.
        """
        return self.rows.frequency_band(decades)

    def loop_gain(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """L(jw) = Pn(jw) C(jw) at the given frequencies (data frequencies for data).

        Parameters
        ----------
        omega : array_like
            Frequencies in rad/s.
        """
        omega = np.asarray(omega, dtype=float)
        if self._loop is None:
            assert self._data_gain is not None
            return self._data_gain.response(omega)
        return self._loop.factors.response(omega)

    def crossover_frequency(self) -> float:
        """The highest frequency (rad/s) where |L(jw)| falls through 1, on the problem's band.

        Found on a log grid of 100 points per decade over :meth:`frequency_band` (the
        data frequencies for data) and refined by log-linear interpolation.

        Raises
        ------
        ValueError
            If |L| does not cross 1 in the band.
        """
        data = self.data_frequencies()
        if data is None:
            low, high = self.frequency_band(2.0)
            data = np.logspace(np.log10(low), np.log10(high),
                               int(np.ceil(100 * np.log10(high / low))) + 1)
        level = np.log(np.abs(self.loop_gain(data)))
        down = np.flatnonzero((level[:-1] >= 0.0) & (level[1:] < 0.0))
        if down.size == 0:
            raise ValueError("|L(jw)| does not fall through 1 on the problem's band")
        i = int(down[-1])
        x0, x1 = np.log(data[i]), np.log(data[i + 1])
        return float(np.exp(x0 + (x1 - x0) * level[i] / (level[i] - level[i + 1])))

    # -- checks ----------------------------------------------------------------

    def check_structure(self, structure: Structure) -> None:
        """Check that (20) is well posed for a structure, before any design.

        Parameters
        ----------
        structure : Structure
            The Omega(n, k, q) to be designed.

        Raises
        ------
        InvalidStructureError
            If k is below the relative degree of Pn (Pn^-1 Q improper), W_T grows
            faster than Q decays (W_T T improper), or W_SD keeps more integrators
            after those of L than 1 - Q has zeros at s = 0.
        InfeasibleError
            If |W_T(0)| >= 1: T(0) = 1 for every Q of (2), so ||W_T T||_inf >= 1.
        """
        k, q = structure.relative_degree, structure.internal_model_order
        degree = self.nominal_relative_degree
        if degree is not None and k < degree:
            raise InvalidStructureError(
                f"Pn has relative degree {degree} but {structure} has k={k}: Pn^-1 Q is "
                f"improper and the DOB cannot be built.  Use relative_degree >= {degree}"
            )
        excess = self.rows.robustness.excess
        if excess > k:
            raise InvalidStructureError(
                f"W_T grows like s^{excess} but {structure} has relative degree k={k}: "
                f"W_T T = W_T (L + Q) / (1 + L) is improper.  Use relative_degree >= {excess} "
                "or a proper uncertainty weight"
            )
        left = self.rows.performance.integrators
        if left > q + 1:
            raise InvalidStructureError(
                f"W_SD has {left} integrators at s = 0 that L does not cancel, but {structure} "
                f"gives 1 - Q only q + 1 = {q + 1} zeros there, so W_SD S is unbounded.  Use "
                f"internal_model_order >= {left - 1}"
            )
        if not self.is_frequency_data:
            low = self.rows.robustness_at_zero()
            if low is not None and low >= 1.0:
                raise InfeasibleError(
                    f"|W_T(0)| = {low:.6g} >= 1, but T(0) = 1 for every Q in Omega(n, k, q) "
                    "(Q(0) = 1), so ||W_T T||_inf < 1 (16) is impossible.  Lower the "
                    "uncertainty weight at low frequency below 1"
                )

    # -- loops -------------------------------------------------------------

    def loop(self, q_filter: object | None, plant: object | None = None) -> DobLoop:
        """The loop with DOB (:class:`qconvex.DobLoop`) for Q, around Pn or a true plant.

        Parameters
        ----------
        q_filter : control.TransferFunction, FilterCoefficients or None
            Q (None: the loop without DOB).
        plant : control.TransferFunction or control.StateSpace, optional
            The true plant P (default Pn).

        Raises
        ------
        InvalidStructureError
            For a frequency-data problem (a loop in state space needs models).
        """
        if self.is_frequency_data:
            raise InvalidStructureError(
                "the problem is given by frequency-response data: the loop in state space "
                "(stability, simulation) needs rational Pn and C"
            )
        return DobLoop(self.nominal_plant, self.controller, q_filter, plant)

    # -- the route through (29) ----------------------------------------------

    def derive_weights(self, **options: Any) -> DerivedWeights:
        """W_TD and W_C satisfying (23) and (27) strictly; see :func:`qconvex.closed_loop.derive_weights`.

        Parameters
        ----------
        **options
            ``kind`` ("rational" or "data"), ``margin``, orders and fit settings of
            :func:`qconvex.closed_loop.derive_weights`.

        Returns
        -------
        DerivedWeights
        """
        return derive_weights(self, **options)

    def inner_loop_problem(self, **options: Any) -> InnerLoopProblem:
        """Problem (29) with the derived weights (:meth:`derive_weights` ``.problem``).

        Parameters
        ----------
        **options
            As :meth:`derive_weights`.

        Returns
        -------
        InnerLoopProblem
        """
        return self.derive_weights(**options).problem

    def evaluate(self, q_filter: object, **options: Any) -> Any:
        """:func:`qconvex.closed_loop.evaluate_closed_loop` of this problem.

        Parameters
        ----------
        q_filter : control.TransferFunction, control.StateSpace or FilterCoefficients
            Q.
        **options
            ``tolerance``, ``max_iterations`` of :func:`qconvex.closed_loop.evaluate_closed_loop`.

        Returns
        -------
        ClosedLoopEvaluation
            Through :func:`qconvex.evaluate`, with which
            :mod:`qconvex.closed_loop.evaluation` registers the evaluator of (20).
        """
        return evaluate(self, q_filter, **options)

    def __repr__(self) -> str:
        kind = "frequency data" if self.is_frequency_data else "rational"
        return f"ClosedLoopProblem({kind}, ||W_T T0||_inf={self.precondition.norm:.4g})"

    def __str__(self) -> str:
        lines = ["ClosedLoopProblem (20)", f"  precondition        {self.precondition}"]
        if self._loop is not None:
            lines += [
                f"  Pn relative degree  {self.nominal_relative_degree}",
                f"  L integrators       {self.loop_integrators}",
                f"  outer loop poles    {self._loop.closed_loop_poles.size} (stable)",
            ]
        else:
            lines.append(f"  data frequencies    {self.data_frequencies().size}")
        lines.append(f"  W_SD S integrators  {self.rows.performance.integrators} (need q + 1 >= this)")
        return "\n".join(lines)


def _rational_problem(inputs, uncertainty: Weight, sensitivity: Weight):
    """Factors, rows and precondition of a problem given by models."""
    (nominal_role, nominal_system), (controller_role, controller_system) = inputs
    nominal = factors(nominal_system, nominal_role)
    controller = factors(controller_system, controller_role)
    bad = nominal.zeros[unstable(nominal.zeros)]
    if bad.size:
        raise InvalidStructureError(
            f"nominal_plant Pn is not minimum phase: zero at {bad[0]:.6g} (Re >= 0); the zeros "
            "of Pn are poles of Q Pn^-1, so the DOB would be unstable.  Use a minimum-phase "
            "nominal model"
        )
    loop = OuterLoop(nominal, controller).require_stable()
    assert isinstance(uncertainty, RationalWeight) and isinstance(sensitivity, RationalWeight)
    if uncertainty.excess > loop.relative_degree:
        raise InvalidWeightError(
            f"uncertainty_weight W_T grows like s^{uncertainty.excess} but L = Pn C has relative "
            f"degree {loop.relative_degree}: W_T T0 is improper and ||W_T T0||_inf infinite; "
            "use a proper W_T (add poles above the band)"
        )
    rows = ClosedLoopRows(
        performance=product_weight(sensitivity, loop.sensitivity_factors),
        robustness=product_weight(uncertainty, loop.sensitivity_factors),
        offset=product_weight(uncertainty, loop.complementary_factors),
    )
    offset = rows.offset
    assert isinstance(offset, RationalWeight)
    magnitudes = np.abs(np.concatenate([offset.poles, offset.zeros]))
    magnitudes = magnitudes[magnitudes > 0]
    w0 = float(np.exp(np.mean(np.log(magnitudes)))) if magnitudes.size else 1.0
    norm = hinf_norm(offset.realization(w0))
    precondition = Precondition(norm.value, norm.peak_frequency * w0, bool(norm.value < 1.0), True)
    return nominal, loop, rows, precondition


def _data_problem(inputs, uncertainty: Weight, sensitivity: Weight):
    """Rows and precondition of a problem with frequency-response data inputs."""
    grids = []
    for role, value in inputs:
        if isinstance(value, control.FrequencyResponseData):
            grids.append((role, _data_values(value, role)[0]))
    for role, weight in (("uncertainty_weight W_T", uncertainty),
                         ("sensitivity_weight W_SD", sensitivity)):
        if weight.is_frequency_data:
            grids.append((role, weight.frequencies))
    omega = _common_grid(grids)
    values = []
    for role, value in inputs:
        if isinstance(value, control.FrequencyResponseData):
            values.append(_data_values(value, role)[1])
        else:
            values.append(factors(value, role).response(omega))
    gain = values[0] * values[1]
    one_plus = 1.0 + gain
    if np.any(one_plus == 0.0):
        index = int(np.flatnonzero(one_plus == 0.0)[0])
        raise InvalidStructureError(
            f"1 + L = 0 at the data frequency {omega[index]:.6g} rad/s: the outer loop has a "
            "closed-loop pole on the imaginary axis"
        )
    s0, t0 = 1.0 / one_plus, gain / one_plus
    w_t = uncertainty.response(omega)
    w_sd = sensitivity.response(omega)

    def data(values_: NDArray[np.complex128]) -> FrequencyDataWeight:
        return FrequencyDataWeight(omega.copy(), values_, control.frd(values_, omega))

    rows = ClosedLoopRows(performance=data(w_sd * s0), robustness=data(w_t * s0), offset=data(w_t * t0))
    magnitude = np.abs(w_t * t0)
    index = int(np.argmax(magnitude))
    precondition = Precondition(float(magnitude[index]), float(omega[index]),
                                bool(magnitude[index] < 1.0), False)
    nominal = None
    if not isinstance(inputs[0][1], control.FrequencyResponseData):
        nominal = factors(inputs[0][1], inputs[0][0])
    return nominal, data(gain), rows, precondition

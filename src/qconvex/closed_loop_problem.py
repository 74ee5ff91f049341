"""The closed-loop Q-filter problem of the paper's Section 2: (20), its precondition, its evaluation.

    maximise gamma  subject to
        || [ gamma W_SD (1 - Q) / (1 + L) ;  W_T (L + Q) / (1 + L) ] ||_inf < 1,     (20)
        Q in Omega(n, k, q), the loop with DOB internally stable,

with L = Pn C, W_T the multiplicative-uncertainty bound (15) and W_SD the sensitivity
weight (19).  The first row is gamma W_SD S with S of (18); the second is W_T T with T
of (13), whose norm below 1 is the robust-stability test (16).

The rows in the form of (29)
----------------------------
With S0 = 1 / (1 + L) and T0 = L / (1 + L), W_T (L + Q) / (1 + L) = W_T T0 + W_T S0 Q,
so (20) reads

    || [gamma W_A (1 - Q); W_B Q + c] ||_inf < 1,   W_A = W_SD S0,  W_B = W_T S0,  c = W_T T0:

problem (29) with W_C -> W_SD / (1 + L), W_TD -> W_T / (1 + L) and a constant part c in
the second row (:class:`ClosedLoopRows`, a :class:`qconvex.problem.StackedProblem`).
Both rows are affine in Q: on a frequency grid (20) is a second-order cone program
and needs no triangle inequality (22) (the direct SOCP route), and on continuous
frequency the exact evaluator of (29) applies unchanged (:func:`evaluate_closed_loop`).

Exact factors
-------------
W_A, W_B and c are formed from poles and zeros, never from values of 1 / (1 + L):

    S0 = prod(s - p_L) / prod(s - p_cl) / (1 + L(inf)),
    T0 = g_L prod(s - z_L) / prod(s - p_cl) / (1 + L(inf)),

with p_L, z_L, g_L the poles (exact integrators included, as exact zeros of S0 at
s = 0), zeros and gain of L, and p_cl the closed-loop poles: the eigenvalues of the
unity-feedback loop around a cascade-of-sections realisation of L (so lightly damped
modes of Pn and C never meet in one polynomial).  The exact integrators of W_SD
cancel against the exact zeros of S0 symbolically; the integrators left over meet the
q + 1 zeros of 1 - Q = (N - M) / N exactly as in the evaluator of (29).

Precondition (section 2.3)
--------------------------
E(w) = |W_T^-1 (1 + L)| - |L| of (23) is positive at every frequency iff
||W_T T0||_inf < 1 (T0 = L / (1 + L), the loop without DOB).  Without it no W_TD
satisfies (23), so the paper's route through (29) does not exist.  It is checked at
construction on continuous frequency (Hamiltonian method on the realisation of c)
and a failure raises :class:`qconvex.InfeasibleError` naming the norm and the
frequency, unless ``require_precondition=False`` (then only the direct route of (20)
is available).  The outer loop must also be internally stable (C stabilises Pn) and
Pn minimum phase (its zeros are poles of Q Pn^-1).

Frequency-response data
-----------------------
Pn, C, W_T and W_SD may each be ``control.FrequencyResponseData`` on one common grid
(FRF-based design).  The rows are then data (:class:`qconvex.weights.FrequencyDataWeight`):
the gridded methods work on them directly, the evaluation is made at the data
frequencies only (``exact`` False), the precondition is checked there, and the
internal stability of the outer loop cannot be verified from data (it is assumed, and
:class:`ClosedLoopEvaluation` says so).  The H-infinity route needs rational weights:
:meth:`ClosedLoopProblem.derive_weights` fits them to the data (valid at the data
frequencies only).

References
----------
R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing Closed
Robust Stability", Section 2, equations (13)-(29)
(``shared/seeds/000_48af9a1c3d18e8cc.txt``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .closed_loop import DobLoop, UnstableLoopError, _Factors, _factors, _unstable
from .errors import InfeasibleError, InvalidGridError, InvalidStructureError, InvalidWeightError
from .evaluation import GAMMA_TOLERANCE, MAX_GAMMA_ITERATIONS, Evaluation, evaluate
from .norms import hinf_norm
from .problem import StackedProblem
from .qfilter import as_filter_coefficients
from .realization import zpk_cascade
from .structure import Structure
from .weights import (
    FrequencyDataWeight,
    RationalWeight,
    Weight,
    validate_frequencies,
    validate_weight,
)

if TYPE_CHECKING:  # pragma: no cover
    from .derived_weights import DerivedWeights
    from .problem import InnerLoopProblem

__all__ = [
    "ClosedLoopProblem",
    "ClosedLoopRows",
    "ClosedLoopEvaluation",
    "Precondition",
    "evaluate_closed_loop",
    "nominal_loop_poles",
]

#: Relative tolerance of the frequency match between frequency-response data inputs.
DATA_GRID_TOLERANCE = 1e-12


# ---------------------------------------------------------------------------
# The rows of (20) as a stacked problem
# ---------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class ClosedLoopRows(StackedProblem):
    """Problem (20) in the stacked form of (29): W_A = W_SD S0, W_B = W_T S0, c = W_T T0.

    Built by :class:`ClosedLoopProblem` (``problem.rows``); every gridded method and
    the exact evaluator read (20) through this object.

    Attributes
    ----------
    performance : RationalWeight or FrequencyDataWeight
        W_A = W_SD / (1 + L): the first row is W_A (1 - Q) = W_SD S, S of (18).
    robustness : RationalWeight or FrequencyDataWeight
        W_B = W_T / (1 + L).
    offset : RationalWeight or FrequencyDataWeight
        c = W_T T0 = W_T L / (1 + L) (proper); the second row is W_B Q + c = W_T T.
    """

    ROW_LABELS: ClassVar[tuple[str, str]] = ("W_SD S", "W_T T")
    WEIGHT_LABELS: ClassVar[tuple[str, str]] = ("W_SD / (1 + L)", "W_T / (1 + L)")
    EQUATION: ClassVar[str] = "(20)"

    performance: Weight
    robustness: Weight
    offset: Weight

    @property
    def robustness_offset(self) -> Weight:
        """c = W_T T0, the part of W_T T that does not depend on Q."""
        return self.offset

    def __repr__(self) -> str:
        kind = "frequency data" if self.is_frequency_data else "rational"
        return f"ClosedLoopRows({kind}, {self.EQUATION})"


# ---------------------------------------------------------------------------
# The outer loop from its factors (rational) or its values (data)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _OuterLoop:
    """L = Pn C by its factors, and the closed-loop poles of 1 + L."""

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    closed_loop_poles: NDArray[np.complex128]

    @property
    def relative_degree(self) -> int:
        return int(self.poles.size - self.zeros.size)

    @property
    def integrators(self) -> int:
        return int(np.count_nonzero(self.poles == 0))

    @property
    def feedthrough(self) -> float:
        """L(inf): the gain of a biproper L, 0 for a strictly proper one."""
        return self.gain if self.relative_degree == 0 else 0.0

    @property
    def sensitivity_factors(self) -> tuple[NDArray, NDArray, float]:
        """(zeros, poles, gain) of S0 = 1 / (1 + L)."""
        return self.poles, self.closed_loop_poles, 1.0 / (1.0 + self.feedthrough)

    @property
    def complementary_factors(self) -> tuple[NDArray, NDArray, float]:
        """(zeros, poles, gain) of T0 = L / (1 + L)."""
        return self.zeros, self.closed_loop_poles, self.gain / (1.0 + self.feedthrough)


def _outer_loop(nominal: _Factors, controller: _Factors) -> _OuterLoop:
    """Factor L = Pn C (exact s^j cancelled) and compute the poles of 1 + L.

    Raises
    ------
    InvalidStructureError
        If 1 + L(inf) = 0 (the loop is not well posed).
    UnstableLoopError
        If the outer loop is not stable (C does not stabilise Pn), also through an
        exact cancellation of an integrator by a zero at s = 0 (a hidden mode).
    """
    zeros = np.concatenate([nominal.zeros, controller.zeros])
    poles = np.concatenate([nominal.poles, controller.poles])
    if min(np.count_nonzero(zeros == 0), np.count_nonzero(poles == 0)):
        raise UnstableLoopError(
            "a zero at s = 0 of Pn or C cancels an integrator of the other: the outer loop "
            "has a hidden mode at s = 0 and is not internally stable; remove the cancellation"
        )
    gain = nominal.gain * controller.gain
    feedthrough = gain if poles.size == zeros.size else 0.0
    if abs(1.0 + feedthrough) <= 1e-12 * max(1.0, abs(feedthrough)):
        raise InvalidStructureError(
            f"the loop is not well posed: 1 + L(inf) = {1.0 + feedthrough:.3g}; make the "
            "plant or the controller strictly proper"
        )
    real = zpk_cascade(zeros, poles, gain)
    # unity feedback e = r - L e: x' = (A - B C / (1 + D)) x + ...
    a = real.a - real.b @ real.c / (1.0 + float(real.d[0, 0]))
    closed = np.linalg.eigvals(a).astype(complex) if a.size else np.zeros(0, dtype=complex)
    unstable = closed[_unstable(closed)]
    if unstable.size:
        raise UnstableLoopError(
            f"the outer loop is not stable: 1 + Pn C has a closed-loop pole at "
            f"{unstable[0]:.6g} (Re >= 0).  (20) and the weights (23), (27) presume that C "
            "stabilises Pn; redesign C first"
        )
    return _OuterLoop(zeros, poles, gain, closed)


def _product(weight: RationalWeight, factors: tuple[NDArray, NDArray, float]) -> RationalWeight:
    """W times a factored system, the integrators of W cancelled against its zeros at 0."""
    zeros, poles, gain = factors
    z = np.concatenate([weight.zeros, zeros]).astype(complex)
    p = np.concatenate([weight.poles, poles]).astype(complex)
    integrators = weight.integrators
    cancel = min(integrators, int(np.count_nonzero(z == 0)))
    z = np.delete(z, np.flatnonzero(z == 0)[:cancel])
    integrators -= cancel
    g = float(weight.gain * gain)
    system = control.zpk(z, np.concatenate([p, np.zeros(integrators)]), g)
    return RationalWeight(z, p, g, integrators, system)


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


# ---------------------------------------------------------------------------
# Precondition
# ---------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class Precondition:
    """The precondition ||W_T T0||_inf < 1 of section 2.3 (E(w) > 0 for every w).

    Attributes
    ----------
    norm : float
        ||W_T T0||_inf, T0 = L / (1 + L) (the largest value at the data frequencies
        for frequency-response data).
    peak_frequency : float or None
        Where it peaks (rad/s; inf: the limit at infinite frequency).
    holds : bool
        ``norm < 1``.
    exact : bool
        True: on continuous frequency; False: at the data frequencies only.
    """

    norm: float
    peak_frequency: float | None
    holds: bool
    exact: bool

    def __bool__(self) -> bool:
        return self.holds

    def __repr__(self) -> str:
        return f"Precondition(norm={self.norm:.6g}, holds={self.holds})"

    def __str__(self) -> str:
        where = _frequency_text(self.peak_frequency)
        scope = "continuous frequency" if self.exact else "data frequencies only"
        return (f"||W_T T0||_inf = {self.norm:.6g} at {where} ({scope}): "
                + ("holds (E(w) > 0)" if self.holds else "FAILS (E(w) <= 0 there)"))


def _frequency_text(value: float | None) -> str:
    if value is None:
        return "-"
    return "w -> infinity" if math.isinf(value) else f"{value:.6g} rad/s"


# ---------------------------------------------------------------------------
# The problem
# ---------------------------------------------------------------------------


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
    _nominal: _Factors | None = field(init=False, compare=False)
    _loop: _OuterLoop | None = field(init=False, compare=False)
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
                f">= 1 at {_frequency_text(precondition.peak_frequency)}, so E(w) = "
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
        value = np.full(omega.shape, self._loop.gain, dtype=complex)
        x = 1j * omega
        for index in range(max(self._loop.zeros.size, self._loop.poles.size)):
            if index < self._loop.zeros.size:
                value = value * (x - self._loop.zeros[index])
            if index < self._loop.poles.size:
                value = value / (x - self._loop.poles[index])
        return value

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

    def derive_weights(self, **options: Any) -> "DerivedWeights":
        """W_TD and W_C satisfying (23) and (27) strictly; see :func:`qconvex.derived_weights.derive_weights`.

        Parameters
        ----------
        **options
            ``kind`` ("rational" or "data"), ``margin``, orders and fit settings of
            :func:`qconvex.derived_weights.derive_weights`.

        Returns
        -------
        DerivedWeights
        """
        from .derived_weights import derive_weights

        return derive_weights(self, **options)

    def inner_loop_problem(self, **options: Any) -> "InnerLoopProblem":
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

    def evaluate(self, q_filter: object, **options: Any) -> "ClosedLoopEvaluation":
        """:func:`evaluate_closed_loop` of this problem.

        Parameters
        ----------
        q_filter : control.TransferFunction, control.StateSpace or FilterCoefficients
            Q.
        **options
            ``tolerance``, ``max_iterations`` of :func:`evaluate_closed_loop`.
        """
        return evaluate_closed_loop(self, q_filter, **options)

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
    nominal = _factors(nominal_system, nominal_role)
    controller = _factors(controller_system, controller_role)
    bad = nominal.zeros[_unstable(nominal.zeros)]
    if bad.size:
        raise InvalidStructureError(
            f"nominal_plant Pn is not minimum phase: zero at {bad[0]:.6g} (Re >= 0); the zeros "
            "of Pn are poles of Q Pn^-1, so the DOB would be unstable.  Use a minimum-phase "
            "nominal model"
        )
    loop = _outer_loop(nominal, controller)
    assert isinstance(uncertainty, RationalWeight) and isinstance(sensitivity, RationalWeight)
    if uncertainty.excess > loop.relative_degree:
        raise InvalidWeightError(
            f"uncertainty_weight W_T grows like s^{uncertainty.excess} but L = Pn C has relative "
            f"degree {loop.relative_degree}: W_T T0 is improper and ||W_T T0||_inf infinite; "
            "use a proper W_T (add poles above the band)"
        )
    rows = ClosedLoopRows(
        performance=_product(sensitivity, loop.sensitivity_factors),
        robustness=_product(uncertainty, loop.sensitivity_factors),
        offset=_product(uncertainty, loop.complementary_factors),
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
            values.append(_factors(value, role).response(omega))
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
        nominal = _factors(inputs[0][1], inputs[0][0])
    return nominal, data(gain), rows, precondition


# ---------------------------------------------------------------------------
# Evaluation of (20)
# ---------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class ClosedLoopEvaluation:
    """What a Q-filter achieves on the closed-loop problem (20), evaluated independently.

    Attributes
    ----------
    gamma : float
        The verified gamma of (20): the largest gamma (to ``gamma_upper``) with
        ||[gamma W_SD S; W_T T]||_inf <= 1, certified on continuous frequency
        (data frequencies only for frequency data); 0 when the loop with DOB is not
        internally stable or ||W_T T||_inf >= 1.
    gamma_upper : float
        Upper end of the bracket on gamma.
    robust_stability_norm : float
        ||W_T T||_inf of (16), T = (L + Q) / (1 + L) of (13) (inf when unstable).
    robust_stability_peak_frequency : float or None
        Where it peaks (rad/s).
    robustly_stable : bool
        Internally stable and ||W_T T||_inf < 1: the loop with DOB is stable for every
        multiplicative perturbation with |Delta| <= |W_T| (14)-(16).
    sensitivity_norm : float
        ||W_SD S||_inf, S = (1 - Q) / (1 + L) of (18) (so (19) holds for gamma below
        its inverse).
    sensitivity_peak_frequency : float or None
        Where it peaks (rad/s).
    binding_frequency : float or None
        Where the stacked bound of (20) is tight at ``gamma``.
    internally_stable : bool
        The nominal loop with DOB is internally stable (:func:`qconvex.loop_stability`);
        for frequency data: Q is stable, the outer loop is assumed stable.
    spectral_abscissa : float
        Largest real part of the poles of the loop with DOB (of Q for frequency data).
    stability_verified : bool
        False for frequency data (the outer loop's stability is not in the data).
    nominal_norm : float
        ||W_T T0||_inf of the loop without DOB (the precondition).
    feasible : bool
        gamma > 0.
    exact : bool
        True: continuous frequency; False: data frequencies only.
    message : str
        Why the filter is infeasible, or notes.
    rows : Evaluation
        The evaluation of the stacked rows (:class:`ClosedLoopRows`), with the norms
        of Q and 1 - Q and the structure found in the coefficients.
    """

    gamma: float
    gamma_upper: float
    robust_stability_norm: float
    robust_stability_peak_frequency: float | None
    robustly_stable: bool
    sensitivity_norm: float
    sensitivity_peak_frequency: float | None
    binding_frequency: float | None
    internally_stable: bool
    spectral_abscissa: float
    stability_verified: bool
    nominal_norm: float
    feasible: bool
    exact: bool
    message: str
    rows: Evaluation

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("gamma of (20) (verified)", f"{self.gamma:.6g}"),
            ("||W_T T||_inf (16)", f"{self.robust_stability_norm:.6g}"
             + _at(self.robust_stability_peak_frequency)),
            ("robustly stable", str(self.robustly_stable)),
            ("||W_SD S||_inf (19)", f"{self.sensitivity_norm:.6g}" + _at(self.sensitivity_peak_frequency)),
            ("||W_T T0||_inf", f"{self.nominal_norm:.6g}"),
            ("binding frequency", _frequency_text(self.binding_frequency)),
            ("internally stable", f"{self.internally_stable}"
             + ("" if self.stability_verified else " (outer loop assumed: data)")),
            ("evaluated on", "continuous frequency" if self.exact else "data frequencies only"),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"ClosedLoopEvaluation(gamma={self.gamma:.6g}, "
                f"robust_stability_norm={self.robust_stability_norm:.6g}, feasible={self.feasible})")

    def __str__(self) -> str:
        return self.summary()


def _at(value: float | None) -> str:
    return "" if value is None else f" at {_frequency_text(value)}"


def evaluate_closed_loop(
    problem: ClosedLoopProblem,
    q_filter: object,
    *,
    tolerance: float = GAMMA_TOLERANCE,
    max_iterations: int = MAX_GAMMA_ITERATIONS,
) -> ClosedLoopEvaluation:
    """Evaluate a Q-filter on (20) and (16), whatever produced it.

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn, C, W_T and W_SD.
    q_filter : control.TransferFunction, control.StateSpace or FilterCoefficients
        Q = M / N.
    tolerance : float, optional
        Relative width of the gamma bracket (as :func:`qconvex.evaluate`).
    max_iterations : int, optional
        Bound on the stacked-norm computations.

    Returns
    -------
    ClosedLoopEvaluation
        ``gamma`` is the verified gamma of (20); ``robust_stability_norm`` is
        ||W_T T||_inf of (16).

    Raises
    ------
    InvalidStructureError
        If Q is not a SISO continuous proper filter, its relative degree is below
        that of Pn (no DOB), or W_T T is improper.

    Notes
    -----
    Internal stability of the loop with DOB is checked first: (20) says nothing about
    an unstable loop, whose gamma is reported as 0 with the reason.  The verdict comes
    from the exact factorisation of the nominal loop's characteristic polynomial,
    N^2 Nn (Dn Dc + Nn Nc) (:func:`nominal_loop_poles`), cross-checked by the
    eigenvalues of the state-space interconnection (:func:`qconvex.loop_stability`);
    a disagreement is reported in ``message``.  Then the rows
    A = W_SD (1 - Q) / (1 + L) and B = W_T T0 + W_T S0 Q (:class:`ClosedLoopRows`)
    go through the bracketing iteration of :func:`qconvex.evaluate` (Newton from
    above on f(u) = sup u |A|^2 + |B|^2, chords from below), on realisations in
    which the zeros of 1 - Q and of 1 / (1 + L) at s = 0 cancel the integrators of
    W_SD exactly.

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, Structure, classical_filter, evaluate, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> result = evaluate(problem, classical_filter("binomial", Structure(3, 2, 1), 50.0))
    >>> result.robustly_stable and result.gamma > 0
    True
    """
    coefficients = as_filter_coefficients(q_filter)
    degree = problem.nominal_relative_degree
    if degree is not None and coefficients.relative_degree < degree:
        raise InvalidStructureError(
            f"Q has relative degree {coefficients.relative_degree} but Pn has relative degree "
            f"{degree}: Pn^-1 Q is improper and the DOB cannot be built"
        )
    rows = evaluate(problem.rows, coefficients, tolerance=tolerance, max_iterations=max_iterations)
    notes: list[str] = []
    if problem.is_frequency_data:
        stable, abscissa, verified = rows.stable, rows.spectral_abscissa, False
        notes.append("frequency-response data: evaluated at the data frequencies only; the "
                     "outer loop's internal stability is assumed")
    else:
        stable, abscissa, note = _internal_stability(problem, coefficients)
        verified = True
        if note:
            notes.append(note)
    if not stable:
        reason = (f"the loop with DOB is not internally stable (pole with real part "
                  f"{abscissa:.6g} rad/s): (20) and (16) say nothing about it")
        return ClosedLoopEvaluation(
            gamma=0.0, gamma_upper=0.0, robust_stability_norm=math.inf,
            robust_stability_peak_frequency=None, robustly_stable=False,
            sensitivity_norm=math.inf, sensitivity_peak_frequency=None, binding_frequency=None,
            internally_stable=False, spectral_abscissa=abscissa, stability_verified=verified,
            nominal_norm=problem.precondition.norm, feasible=False, exact=rows.exact,
            message="; ".join([reason] + notes), rows=rows,
        )
    if rows.message:
        notes.insert(0, rows.message)
    return ClosedLoopEvaluation(
        gamma=rows.gamma, gamma_upper=rows.gamma_upper,
        robust_stability_norm=rows.robustness_norm,
        robust_stability_peak_frequency=rows.robustness_peak_frequency,
        robustly_stable=bool(rows.robustness_norm < 1.0),
        sensitivity_norm=rows.performance_norm,
        sensitivity_peak_frequency=rows.performance_peak_frequency,
        binding_frequency=rows.binding_frequency, internally_stable=True,
        spectral_abscissa=abscissa, stability_verified=verified,
        nominal_norm=problem.precondition.norm, feasible=rows.feasible, exact=rows.exact,
        message="; ".join(notes), rows=rows,
    )


def nominal_loop_poles(problem: ClosedLoopProblem, q_filter: object) -> NDArray[np.complex128]:
    """The poles of the nominal loop with DOB from its exact factorisation (rad/s).

    Parameters
    ----------
    problem : ClosedLoopProblem
        A rational problem (Pn, C).
    q_filter : control.TransferFunction or FilterCoefficients
        Q = M / N.

    Returns
    -------
    ndarray of complex
        The roots of N (twice), the zeros of Pn and the poles of 1 / (1 + L).

    Notes
    -----
    With P = Pn the characteristic polynomial of the loop of :class:`qconvex.DobLoop`
    is N (N - M) Dn Dc Nn + N Nn (Nc N Nn + Dc M Dn) = N^2 Nn (Dn Dc + Nn Nc): the DOB
    pair Q, Q Pn^-1 contributes N twice, the zeros of Pn appear as poles of Q Pn^-1,
    and Dn Dc + Nn Nc is the outer loop.  Each factor is computed apart (N in its
    scaled variable, the outer loop from its cascade realisation), so the verdict does
    not depend on the conditioning of the full interconnection.
    """
    if problem._nominal is None or problem._loop is None:
        raise InvalidStructureError("nominal_loop_poles needs a rational Pn and C")
    roots = as_filter_coefficients(q_filter).poles()
    return np.concatenate([roots, roots, problem._nominal.zeros, problem._loop.closed_loop_poles])


def _internal_stability(problem: ClosedLoopProblem, q_filter: object) -> tuple[bool, float, str]:
    """Internal stability of the nominal loop with DOB: (stable, max Re pole, note).

    The verdict is that of the exact factorisation (:func:`nominal_loop_poles`); the
    eigenvalues of the state-space interconnection (:func:`qconvex.loop_stability`)
    are computed as a cross-check and a disagreement is reported in the note: for
    filters whose poles span many decades (pole updates can push poles to 1e8 rad/s)
    the 2n + ... states of the interconnection, with Q's poles twice, are too badly
    conditioned for the eigenvalues (measured: a spurious pole at +35.6 rad/s on the
    rotary flexible link with Q poles from 0.05 to 1.9e8 rad/s).
    """
    poles = nominal_loop_poles(problem, q_filter)
    unstable = _unstable(poles)
    stable = not bool(np.any(unstable))
    abscissa = float(np.max(poles.real)) if poles.size else -math.inf
    try:
        cross = problem.loop(q_filter).stability()
    except InvalidStructureError as error:
        return stable, abscissa, f"state-space cross-check of stability not possible: {error}"
    if cross.stable != stable:
        return stable, abscissa, (
            f"the state-space interconnection's eigenvalues (max Re {cross.spectral_abscissa:.4g} "
            f"rad/s) disagree with the exact factorisation N^2 Nn (Dn Dc + Nn Nc) (max Re "
            f"{abscissa:.4g} rad/s): they are inaccurate for this filter, whose poles span "
            f"{_span(q_filter):.1f} decades; the factorisation decides")
    return stable, abscissa, ""


def _span(q_filter: object) -> float:
    magnitudes = np.abs(as_filter_coefficients(q_filter).poles())
    magnitudes = magnitudes[magnitudes > 0]
    return float(np.log10(magnitudes.max() / magnitudes.min())) if magnitudes.size else 0.0

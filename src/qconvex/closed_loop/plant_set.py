"""Designing Q against a set of plants: one robust-stability row per plant instead of W_T.

The paper covers every perturbed plant P_i = Pn (1 + Delta_i) (11) by one weight,
|Delta_i(jw)| <= |W_T(jw)| (15), and asks ||W_T T||_inf < 1 (16).  A servo engineer
often has the plants themselves (models of several configurations, or measured
frequency responses).  :class:`PlantSetProblem` designs against them directly: the
problem is (20) with one stacked row per plant,

    maximise gamma  subject to  || [gamma W_SD S ; Delta_i T] ||_inf < 1  for every i,

S of (18), T of (13) and Delta_i = P_i e^(-s Td) / Pn - 1 (11).  For every i the row
Delta_i T < 1 is the small-gain condition (14) for that plant, which guarantees the
stability of the loop with DOB around P_i when Delta_i is stable (the plants share
the unstable poles of Pn, integrators included; this is checked for rational plants,
and the plant-family check verifies the stability itself with the Nyquist criterion).

One cone per frequency
----------------------
At one frequency the m rows ask gamma^2 |W_SD S|^2 + |Delta_i|^2 |T|^2 <= 1 for every
i, i.e. with the envelope D(w) = max_i |Delta_i(jw)| one row gamma^2 |W_SD S|^2 +
D^2 |T|^2 <= 1: only the magnitudes of the perturbations enter, and their envelope is
the tightest W_T there is (a rational covering weight must lie above it everywhere
and is smooth).  So the plant-set problem on a grid is exactly (20) with the envelope
as zero-phase frequency data for W_T, and the direct SOCP of (20) solves it with one
cone per frequency whatever m is; the cost in m is the envelope and the verification.

Verification
------------
The design is made on a grid (the loop's band, with points added around every plant
resonance).  It is then verified plant by plant: for rational plants without delay
(Delta_i rational and stable) the gamma of each row on continuous frequency with the
exact evaluator of (20) (W_T := Delta_i), the design's gamma being the smallest.  For
plants with a delay or given as frequency responses the rows are verified on a grid
only (the design grid with ``VERIFICATION_REFINEMENT`` - 1 log-midpoints in each
step; for measured plants their data frequencies), and the design says so.  Where the
verified gamma falls below the grid's figure (lightly damped resonances between grid
points), the binding frequencies are added to the design grid and the design repeated
(``max_refinements``).  A plant equal to Pn (Delta = 0) adds only the performance row.  Either way the loop with
DOB around every plant is checked by :func:`qconvex.check_plant_family` (the Nyquist
criterion with the exact delay, the small-gain peak (14) and the time-domain errors).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.1, equations (11)-(16), and (20).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, the small-gain theorem.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import pipeline
from ..errors import InfeasibleError, InvalidWeightError
from ..evaluation import register_evaluator
from ..qfilter import FilterCoefficients, as_filter_coefficients
from ..results import SolverStatistics, Status
from ..structure import Structure
from ..weights import validate_frequencies, validate_weight
from .design import ClosedLoopDesign
from .evaluation import evaluate_closed_loop
from .factors import factors
from .plant_family import PlantFamilyReport, check_plant_family
from .problem import ClosedLoopProblem

__all__ = ["PlantSetProblem", "PlantSetDesign", "PlantSetEvaluation", "design_plant_set",
           "evaluate_plant_set", "DEFAULT_GRID_POINTS", "VERIFICATION_REFINEMENT"]

#: Log-spaced points of the default design grid (before the resonance points).
DEFAULT_GRID_POINTS = 600
#: Decades of the default grid beyond the loop's characteristic frequencies.
DEFAULT_GRID_DECADES = 2.0
#: Points added around each lightly damped plant pole or zero: its frequency times
#: 1 +- RESONANCE_OFFSETS x its damping (the peak of |Delta_i| sits within a few
#: damping widths of the pole).
RESONANCE_OFFSETS = (-3.0, -1.5, -0.75, -0.25, 0.0, 0.25, 0.75, 1.5, 3.0)
#: Damping below which a pole or zero pair counts as a resonance.
RESONANCE_DAMPING = 0.3
#: Grid-only verification: the design grid refined this many times (log-midpoints).
VERIFICATION_REFINEMENT = 4
#: The W_T of the row of a plant equal to Pn (Delta = 0 is no admissible weight).
ZERO_PERTURBATION = 1e-12
#: Bound on the re-designs after a continuous-frequency verification found a lower gamma.
DEFAULT_MAX_REFINEMENTS = 4
#: Relative amount by which the continuous gamma may fall below the grid's before the
#: grid is refined (the grid's gamma bounds the continuous one from above).
REFINEMENT_TOLERANCE = 1e-3


@dataclass(frozen=True, repr=False)
class PlantSetProblem:
    """The closed-loop problem (20) with one robust-stability row per plant.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (rational, minimum phase; the outer loop with C must be stable).
    controller : control.TransferFunction or control.StateSpace
        C.
    plants : sequence of control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        P_1..P_m: models (delay-free rational parts when ``delay`` > 0) or measured
        frequency responses (on frequencies that then make the design grid).
    sensitivity_weight : control.TransferFunction or control.StateSpace
        W_SD of (19).
    delay : float, optional
        Td >= 0 (s): every rational plant is P_i e^(-s Td).
    frequencies : array_like, optional
        The design grid (rad/s); default ``DEFAULT_GRID_POINTS`` log-spaced points over
        the loop's band plus points around every plant resonance, or the data
        frequencies of frequency-response plants.
    labels : sequence of str, optional
        One name per plant.

    Raises
    ------
    InvalidWeightError
        If a rational plant's perturbation Delta_i = P_i / Pn - 1 is unstable (P_i has
        an unstable pole that Pn does not have: the small-gain condition (14) needs
        Delta_i stable), or the plants mix frequency responses on different grids.
    ValueError
        For an empty plant set, mismatched labels or a negative delay.

    Notes
    -----
    See the module notes: on the grid the problem is (20) with the envelope
    max_i |Delta_i(jw)| as W_T (:attr:`envelope_problem`); each plant's own row is
    :meth:`plant_problem`.

    Examples
    --------
    >>> import control
    >>> from qconvex import Structure, design, integral_weight
    >>> s = control.tf('s')
    >>> problem = PlantSetProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                           [1.2 / s**2, 0.8 / s**2 / (s / 300 + 1)], integral_weight(1, 1.0))
    >>> result = design(problem, Structure(4, 2, 1), "socp", poles="binomial", bandwidth=100.0)
    >>> result.verified_on, len(result.plant_gammas), result.family.all_stable
    ('continuous frequency', 2, True)
    """

    nominal_plant: object
    controller: object
    plants: Sequence[object]
    sensitivity_weight: object
    delay: float = 0.0
    frequencies: ArrayLike | None = None
    labels: Sequence[str] | None = None
    errors: tuple[NDArray[np.complex128], ...] = field(init=False, repr=False, compare=False)
    grid: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    rational_errors: tuple[object, ...] | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        plants = tuple(self.plants)
        if not plants:
            raise ValueError("plants must contain at least one plant")
        object.__setattr__(self, "plants", plants)
        labels = tuple(self.labels) if self.labels is not None \
            else tuple(f"plant {i}" for i in range(len(plants)))
        if len(labels) != len(plants):
            raise ValueError(f"{len(plants)} plants but {len(labels)} labels; give one label per plant")
        object.__setattr__(self, "labels", labels)
        if not (isinstance(self.delay, (int, float)) and math.isfinite(self.delay) and self.delay >= 0):
            raise ValueError(f"delay must be finite and >= 0 s, got {self.delay!r}")
        # the nominal loop (Pn minimum phase, C stabilising) is checked by ClosedLoopProblem
        nominal = self.nominal_problem()
        data = [plant for plant in plants if isinstance(plant, control.FrequencyResponseData)]
        grid = self._grid(nominal, plants, data)
        object.__setattr__(self, "grid", grid)
        rational = None if data or self.delay > 0 else tuple(
            _rational_error(self.nominal_plant, plant, label) for plant, label in zip(plants, labels))
        object.__setattr__(self, "rational_errors", rational)
        object.__setattr__(self, "errors", tuple(self.error_response(i, grid) for i in range(len(plants))))

    # -- the perturbations ------------------------------------------------------------

    def _grid(self, nominal: ClosedLoopProblem, plants: tuple, data: list) -> NDArray[np.float64]:
        if data:
            grid = np.asarray(data[0].omega, dtype=float)
            for other in data[1:]:
                if other.omega.shape != grid.shape or not np.allclose(other.omega, grid, rtol=1e-12, atol=0):
                    raise InvalidWeightError("the frequency-response plants are given on different "
                                             "grids; resample them on one set of frequencies")
            if self.frequencies is not None:
                raise ValueError("frequencies are the data's own for frequency-response plants")
            return validate_frequencies(grid, "plant data frequencies")
        if self.frequencies is not None:
            return validate_frequencies(self.frequencies, "frequencies")
        low, high = nominal.rows.frequency_band(DEFAULT_GRID_DECADES)
        marks: list[float] = []
        for index, plant in enumerate(plants):
            factored = factors(plant, f"plant {index}")
            for root in np.concatenate([factored.poles, factored.zeros]):
                magnitude = abs(root)
                if magnitude == 0:
                    continue
                damping = -root.real / magnitude
                low, high = min(low, magnitude / 100.0), max(high, magnitude * 100.0)
                if 0 < damping < RESONANCE_DAMPING:
                    marks.extend(magnitude * (1.0 + offset * damping) for offset in RESONANCE_OFFSETS)
        grid = np.logspace(math.log10(low), math.log10(high), DEFAULT_GRID_POINTS)
        return np.unique(np.concatenate([grid, np.asarray(marks, dtype=float)]))

    def error_response(self, index: int, omega: ArrayLike) -> NDArray[np.complex128]:
        """Delta_i(jw) = P_i(jw) e^(-jw Td) / Pn(jw) - 1 at the given frequencies (rad/s).

        Parameters
        ----------
        index : int
            The plant.
        omega : array_like
            Frequencies (rad/s); for a frequency-response plant, its data frequencies.

        Returns
        -------
        ndarray of complex
        """
        omega = np.asarray(omega, dtype=float)
        plant = self.plants[index]
        x = 1j * omega
        nominal = np.asarray(self.nominal_plant(x), dtype=complex)
        if isinstance(plant, control.FrequencyResponseData):
            values = np.asarray(plant.fresp, dtype=complex).reshape(-1)
            if values.size != omega.size:
                raise ValueError("a frequency-response plant is known at its data frequencies only")
        else:
            values = np.asarray(plant(x), dtype=complex) * np.exp(-x * self.delay)
        return values / nominal - 1.0

    def envelope(self, omega: ArrayLike | None = None) -> NDArray[np.float64]:
        """max_i |Delta_i(jw)| on the design grid (or at the given frequencies).

        Parameters
        ----------
        omega : array_like, optional
            Frequencies (rad/s); default the design grid.

        Returns
        -------
        ndarray
        """
        if omega is None:
            return np.max(np.abs(np.vstack(self.errors)), axis=0)
        omega = np.asarray(omega, dtype=float)
        return np.max(np.abs(np.vstack([self.error_response(i, omega) for i in range(len(self.plants))])),
                      axis=0)

    @property
    def exact(self) -> bool:
        """True when every perturbation is rational (no delay, no data): verification on
        continuous frequency."""
        return self.rational_errors is not None

    # -- the problems the design and the verification read -----------------------------

    def envelope_problem(self, omega: ArrayLike | None = None) -> ClosedLoopProblem:
        """(20) on a grid with W_T = the envelope as zero-phase data (see the module notes).

        Parameters
        ----------
        omega : array_like, optional
            The grid; default the design grid.

        Returns
        -------
        ClosedLoopProblem
        """
        grid = self.grid if omega is None else validate_frequencies(omega, "frequencies")
        weight = control.frd(self.envelope(grid).astype(complex), grid)
        return ClosedLoopProblem(self.nominal_plant, self.controller, weight, self.sensitivity_weight,
                                 require_precondition=False)

    def nominal_problem(self) -> ClosedLoopProblem:
        """The nominal loop with W_T = 1: what the plant-family check reads.

        Its ``coverage`` column then reads max_w |Delta_i(jw)|, the peak of each
        perturbation.

        Returns
        -------
        ClosedLoopProblem
        """
        return ClosedLoopProblem(self.nominal_plant, self.controller, control.tf([1.0], [1.0]),
                                 self.sensitivity_weight, require_precondition=False)

    def plant_problem(self, index: int) -> ClosedLoopProblem:
        """(20) for one plant, W_T := Delta_i (rational; only when :attr:`exact`).

        Parameters
        ----------
        index : int

        Returns
        -------
        ClosedLoopProblem
        """
        if self.rational_errors is None:
            raise ValueError("the perturbations are not rational (delay or data): there is no "
                             "continuous-frequency problem per plant")
        return ClosedLoopProblem(self.nominal_plant, self.controller, self.rational_errors[index],
                                 self.sensitivity_weight, require_precondition=False)

    def check_structure(self, structure: Structure) -> None:
        """As :meth:`ClosedLoopProblem.check_structure`.

        Parameters
        ----------
        structure : Structure
        """
        self.envelope_problem().check_structure(structure)

    def __repr__(self) -> str:
        scope = "rational" if self.exact else ("delay" if self.delay > 0 else "frequency data")
        return f"PlantSetProblem({len(self.plants)} plants, {scope}, {self.grid.size} grid points)"


def _rational_error(nominal: object, plant: object, label: str) -> control.TransferFunction:
    """Delta_i = P_i / Pn - 1 as a stable transfer function (the small-gain condition needs it).

    A plant equal to Pn (Delta = 0) gets Delta = ZERO_PERTURBATION: its row is then the
    performance row alone, to within ZERO_PERTURBATION^2 relative.
    """
    error = control.minreal(control.tf(plant) / control.tf(nominal) - 1, verbose=False)
    if not np.any(np.asarray(error.num[0][0], dtype=float)):
        return control.tf([ZERO_PERTURBATION], [1.0])
    try:
        validate_weight(error, f"the perturbation Delta of {label}", allow_integrators=False,
                        allow_improper=True)
    except InvalidWeightError as failure:
        raise InvalidWeightError(
            f"{label}: Delta = P / Pn - 1 is not stable ({failure}); the small-gain condition (14) "
            "needs every perturbation stable: the plants must share the unstable poles and "
            "integrators of Pn"
        ) from failure
    return error


@dataclass(frozen=True, repr=False)
class PlantSetEvaluation:
    """What a Q-filter achieves on every plant's row of a :class:`PlantSetProblem`.

    Attributes
    ----------
    gamma : float
        The smallest of ``plant_gammas`` (0 when some row has ||Delta_i T|| >= 1).
    plant_gammas : tuple of float
        Per plant, the largest gamma with ||[gamma W_SD S; Delta_i T]||_inf <= 1.
    robust_stability_norms : tuple of float
        ||Delta_i T||_inf per plant.
    binding_frequencies : tuple of float
        Where each row binds (rad/s).
    binding_plant : str
        The plant whose row decides ``gamma``.
    verified_on : str
        "continuous frequency" or "a grid of N points".
    """

    gamma: float
    plant_gammas: tuple[float, ...]
    robust_stability_norms: tuple[float, ...]
    binding_frequencies: tuple[float, ...]
    binding_plant: str
    verified_on: str

    def __repr__(self) -> str:
        return (f"PlantSetEvaluation(gamma={self.gamma:.6g}, plants={len(self.plant_gammas)}, "
                f"binding={self.binding_plant!r}, on {self.verified_on})")


def evaluate_plant_set(problem: PlantSetProblem, q_filter: object, *,
                       tolerance: float | None = None, max_iterations: int | None = None,
                       grid: ArrayLike | None = None) -> PlantSetEvaluation:
    """Evaluate a Q-filter on every plant's row of a plant-set problem.

    Parameters
    ----------
    problem : PlantSetProblem
    q_filter : control.TransferFunction or FilterCoefficients
    tolerance, max_iterations : optional
        Passed to the exact evaluator of (20) (rational perturbations).
    grid : array_like, optional
        For perturbations known on a grid only (delay, data): the design grid whose
        refinement is evaluated; default the problem's.

    Returns
    -------
    PlantSetEvaluation

    See Also
    --------
    qconvex.evaluate : lands here for a PlantSetProblem.
    """
    coefficients = as_filter_coefficients(q_filter)
    options = {name: value for name, value in (("tolerance", tolerance), ("max_iterations", max_iterations))
               if value is not None}
    gammas, norms, binding = [], [], []
    omega = problem.grid if grid is None else validate_frequencies(grid, "grid")
    if problem.exact:
        for index in range(len(problem.plants)):
            evaluation = evaluate_closed_loop(problem.plant_problem(index), coefficients, **options)
            gammas.append(evaluation.gamma)
            norms.append(evaluation.robust_stability_norm)
            binding.append(evaluation.binding_frequency or float(omega[0]))
        scope = "continuous frequency"
    else:
        measured = any(isinstance(plant, control.FrequencyResponseData) for plant in problem.plants)
        points = omega if measured else _verification_grid(omega)
        x = 1j * points
        loop = np.asarray(problem.nominal_plant(x) * problem.controller(x), dtype=complex)
        q = coefficients.response(points)
        complementary = (loop + q) / (1.0 + loop)
        performance = np.abs(np.asarray(problem.sensitivity_weight(x), dtype=complex)
                             * coefficients.sensitivity_response(points) / (1.0 + loop))
        for index in range(len(problem.plants)):
            row = np.abs(problem.error_response(index, points) * complementary)
            with np.errstate(divide="ignore", invalid="ignore"):
                pointwise = np.where(row < 1.0, np.sqrt(1.0 - row**2) / performance, 0.0)
            where = int(np.argmin(pointwise))
            gammas.append(float(pointwise[where]) if np.all(row < 1.0) else 0.0)
            norms.append(float(row.max()))
            binding.append(float(points[where]))
        scope = f"a grid of {points.size} points"
    weakest = int(np.argmin(gammas))
    return PlantSetEvaluation(float(min(gammas)), tuple(float(g) for g in gammas),
                              tuple(float(v) for v in norms), tuple(float(f) for f in binding),
                              problem.labels[weakest], scope)


@dataclass(frozen=True, repr=False)
class PlantSetDesign:
    """A Q-filter designed against a plant set, verified plant by plant.

    Attributes
    ----------
    method : str
        The route of the design on the grid.
    structure : Structure
        Omega(n, k, q).
    q_filter : control.TransferFunction
        Q.
    gamma : float
        The verified gamma: the smallest over the plants of the gamma of their rows.
    plant_gammas : tuple of float
        The gamma of each plant's row [gamma W_SD S; Delta_i T].
    robust_stability_norms : tuple of float
        ||Delta_i T||_inf per plant (< 1: the small-gain condition (14) holds).
    binding_plant : str
        The plant whose row decides gamma.
    verified_on : str
        "continuous frequency" (rational perturbations) or "a grid of N points".
    family : PlantFamilyReport or None
        Stability of the loop with DOB around every plant (Nyquist, exact delay), the
        small-gain peaks and the time-domain errors; None for measured plants
        (frequency responses: no model to check or simulate).
    grid_design : ClosedLoopDesign
        The design on the grid (the envelope problem), with its own figures.
    grid_size : int
        Frequencies of the final design grid.
    refinements : int
        Re-designs after the continuous-frequency verification.
    statistics : SolverStatistics
        Time (verification included), solves, status.
    problem : PlantSetProblem
    """

    method: str
    structure: Structure
    q_filter: control.TransferFunction
    gamma: float
    plant_gammas: tuple[float, ...]
    robust_stability_norms: tuple[float, ...]
    binding_plant: str
    verified_on: str
    family: PlantFamilyReport | None
    grid_design: ClosedLoopDesign
    grid_size: int
    refinements: int
    statistics: SolverStatistics
    problem: PlantSetProblem = field(compare=False)

    @property
    def coefficients(self) -> FilterCoefficients:
        """Ascending numerator and denominator coefficients of Q."""
        return as_filter_coefficients(self.q_filter)

    @property
    def status(self) -> Status:
        """The search status."""
        return self.statistics.status

    def summary(self) -> str:
        """A short table: gamma, the binding plant, stability over the set, time."""
        rows = [
            ("method", f"{self.method} (plant set, {len(self.plant_gammas)} plants)"),
            ("structure", str(self.structure)),
            ("gamma (verified)", f"{self.gamma:.6g} on {self.verified_on}"),
            ("binding plant", self.binding_plant),
            ("max ||Delta_i T||_inf", f"{max(self.robust_stability_norms):.6g}"),
            ("stable with DOB", "not checked (measured plants)" if self.family is None else
             f"{sum(c.internally_stable for c in self.family.checks)}/{len(self.family.checks)} "
             "(Nyquist, exact delay)"),
            ("grid", f"{self.grid_size} points, {self.refinements} refinement(s)"),
            ("status", self.statistics.status.value),
            ("time", f"{self.statistics.wall_time:.3g} s"),
        ]
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"PlantSetDesign(method={self.method!r}, structure={self.structure}, "
                f"gamma={self.gamma:.6g}, plants={len(self.plant_gammas)})")

    def __str__(self) -> str:
        return self.summary()


def design_plant_set(
    problem: PlantSetProblem,
    structure: Structure,
    method: str,
    *,
    max_refinements: int = DEFAULT_MAX_REFINEMENTS,
    family: dict[str, Any] | None = None,
    **options: object,
) -> PlantSetDesign:
    """Design Q against every plant of the set and verify it plant by plant.

    Parameters
    ----------
    problem : PlantSetProblem
    structure : Structure
        Omega(n, k, q).
    method : str
        A method that solves (20) directly on a grid (``"socp"``).
    max_refinements : int, optional
        Bound on the re-designs after a continuous-frequency verification.
    family : dict, optional
        Keyword arguments of :func:`qconvex.check_plant_family` (e.g. ``duration``).
    **options
        The route's options (``poles``, ``bandwidth``, ``time_limit``, ...).

    Returns
    -------
    PlantSetDesign
        ``gamma`` is the smallest verified gamma of the plants' rows.

    Raises
    ------
    InfeasibleError
        If no filter of the structure meets |Delta_i T| < 1 for every plant on the grid
        (e.g. |Delta_i(0)| >= 1: T(0) = 1 for every Q of (2)), or the design fails its
        verification.
    ValueError
        For a method that does not solve (20) directly.

    See Also
    --------
    qconvex.design : the entry point that lands here.
    qconvex.check_plant_family : the check of any filter against a plant family.
    """
    route = pipeline.route_class(method)
    if not route.solves_closed_loop:
        raise ValueError(f"method {method!r} does not solve (20) on a grid; use method='socp'")
    if isinstance(max_refinements, bool) or not isinstance(max_refinements, int) or max_refinements < 0:
        raise ValueError(f"max_refinements must be an integer >= 0, got {max_refinements!r}")
    start = time.perf_counter()
    at_zero = float(np.max(np.abs([error[0] for error in problem.errors])))
    if at_zero >= 1.0 and problem.grid[0] <= 1e-6 * problem.grid[-1]:
        raise InfeasibleError(
            f"|Delta_i| = {at_zero:.6g} >= 1 at the lowest frequency: T(0) = 1 for every Q of (2) "
            "(Q(0) = 1), so no filter meets the small-gain condition (14) for that plant")
    grid = problem.grid
    refinements = 0
    n_solves = 0
    while True:
        grid_design = pipeline.design(problem.envelope_problem(grid), structure, method,
                                      formulation="direct", **options)
        n_solves += grid_design.statistics.n_solves
        evaluation = evaluate_plant_set(problem, grid_design.coefficients, grid=grid)
        if refinements >= max_refinements \
                or evaluation.gamma >= grid_design.gamma * (1.0 - REFINEMENT_TOLERANCE):
            break
        refinements += 1
        grid = np.unique(np.concatenate([grid, _refinement(evaluation.binding_frequencies, grid)]))
    weakest = evaluation.plant_gammas.index(evaluation.gamma)
    if not evaluation.gamma > 0.0:
        raise InfeasibleError(
            f"the design on the grid fails the verification of plant {evaluation.binding_plant!r} "
            f"after {refinements} grid refinement(s): "
            f"||Delta T||_inf = {evaluation.robust_stability_norms[weakest]:.6g}",
            status=Status.INFEASIBLE)
    measured = any(isinstance(plant, control.FrequencyResponseData) for plant in problem.plants)
    report = None if measured else check_plant_family(
        problem.nominal_problem(), grid_design.coefficients, problem.plants,
        labels=problem.labels, delay=problem.delay, **(family or {}))
    statistics = SolverStatistics(time.perf_counter() - start, n_solves,
                                  grid_design.statistics.n_iterations, grid_design.statistics.status,
                                  grid_design.statistics.message)
    return PlantSetDesign(
        method=method, structure=structure, q_filter=grid_design.q_filter, gamma=evaluation.gamma,
        plant_gammas=evaluation.plant_gammas, robust_stability_norms=evaluation.robust_stability_norms,
        binding_plant=evaluation.binding_plant, verified_on=evaluation.verified_on, family=report,
        grid_design=grid_design, grid_size=int(grid.size), refinements=refinements,
        statistics=statistics, problem=problem,
    )


def _verification_grid(grid: NDArray[np.float64]) -> NDArray[np.float64]:
    """The design grid with VERIFICATION_REFINEMENT log-midpoints between its points."""
    if grid.size < 2:
        return grid
    logs = np.log(grid)
    steps = np.linspace(0.0, 1.0, VERIFICATION_REFINEMENT + 1)[1:-1]
    inner = (logs[:-1, None] + np.outer(np.diff(logs), steps)).ravel()
    return np.unique(np.concatenate([grid, np.exp(inner)]))


def _refinement(binding: Sequence[float], grid: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points around the binding frequencies, a fraction of the local grid step apart."""
    added = []
    logs = np.log(grid)
    for frequency in binding:
        if not (math.isfinite(frequency) and frequency > 0):
            continue
        index = int(np.clip(np.searchsorted(grid, frequency), 1, grid.size - 1))
        step = logs[index] - logs[index - 1]
        added.extend(frequency * math.exp(offset * step) for offset in (-0.5, -0.25, 0.0, 0.25, 0.5))
    return np.asarray(added, dtype=float)


pipeline.register_designer(PlantSetProblem, design_plant_set)
register_evaluator(PlantSetProblem, evaluate_plant_set)

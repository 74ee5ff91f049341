"""The sampled inner-loop problem (29): weights on the unit circle, sampling time Ts.

    maximise gamma  subject to  sup_{0 <= w <= pi/Ts} || [gamma W_C (1 - Q); W_TD Q](e^(j w Ts)) || < 1,
                                Q(z) in Omega(n, k, q) (in the delta operator), Q stable.

:class:`SampledProblem` is the discrete counterpart of
:class:`qconvex.InnerLoopProblem`; ``qconvex.design(problem, structure, ...)`` and
``qconvex.evaluate(problem, q)`` recognise it (there is no ``sampling_time`` option:
the sampling time belongs to the problem, and every weight is checked against it).

Its bilinear image :attr:`SampledProblem.w_plane` is a continuous-time problem (29)
in w = (2 / Ts)(z - 1)/(z + 1): the unit circle becomes the imaginary axis, so the
continuous evaluator certifies sampled designs (:mod:`qconvex.sampled.evaluation`).

Weights (see :mod:`qconvex.sampled.weights`): discrete rational weights with
``dt = Ts`` give a **certified** problem; a continuous-time weight (evaluated at
s = j w) or frequency data makes it **grid only**, defined on ``grid`` (default: a
log grid of ``grid_points`` frequencies below Nyquist).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
.. [2] R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall, 1990 (the delta operator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from ..errors import InfeasibleError, InvalidGridError, InvalidStructureError
from ..grids import MAX_GRID_SPACING_DECADES, validate_grid
from ..problem import InnerLoopProblem
from ..structure import Structure
from ..weights import validate_weight
from .domain import SampledDomain
from .frequency import check_sampling_time, nyquist_frequency, sampled_grid, validate_sampled_grid
from ..hinf.synthesis import ExactImage
from .hinf import hinf_image
from .weights import SampledWeight, delta_rational_weight, validate_sampled_weight, weight_kind

__all__ = ["SampledProblem", "WPlaneProblem", "DATA_GRID_POINTS", "DATA_GRID_DECADES"]

#: Default number of frequencies of the grid of a grid-only problem.
DATA_GRID_POINTS = 1000
#: Decades the default data grid reaches below the weights' lowest corner frequency.
DATA_GRID_DECADES = 3.0
#: Lowest frequency, as a fraction of Nyquist, of a data grid when no weight has a corner.
FALLBACK_LOW_FRACTION = 1e-5
#: Lowest frequency (rad/s) searched for 0 dB crossings of a weight.
CROSSOVER_SEARCH_LOW = 1e-12
#: Log-spaced points of that search (per decade: about 50).
CROSSOVER_SEARCH_POINTS_PER_DECADE = 50


@dataclass(frozen=True)
class WPlaneProblem(InnerLoopProblem):
    """Problem (29) in the w-plane, built from already validated internal weights.

    The bilinear image of a :class:`SampledProblem` (a continuous-time problem in
    the variable w): ``performance_weight`` and ``robustness_weight`` are
    :class:`qconvex.weights.RationalWeight` or ``FrequencyDataWeight`` objects, not
    python-control systems, and are used as they are.
    """

    def __post_init__(self) -> None:
        object.__setattr__(self, "performance", self.performance_weight)
        object.__setattr__(self, "robustness", self.robustness_weight)

    def with_performance_weight(self, weight: object) -> "WPlaneProblem":
        """The image with W_C replaced by ``weight`` (a validated RationalWeight).

        Parameters
        ----------
        weight : RationalWeight
            The new W_C in w (the H-infinity synthesis adds integral factors).
        """
        return WPlaneProblem(weight, self.robustness_weight)


@dataclass(frozen=True)
class SampledProblem:
    """Problem (29) for a sampled Q(z): W_C, W_TD and the sampling time Ts.

    Parameters
    ----------
    performance_weight : DeltaWeight, control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_C: discrete (``dt = Ts``; exact integrators at z = 1 allowed, e.g.
        :func:`~qconvex.sampled.discrete_integral_weight`, or a DeltaWeight from
        :func:`~qconvex.sampled.tustin_weight`), continuous (evaluated at s = j w on
        the grid; integrators at s = 0 allowed), or frequency data.
    robustness_weight : same types
        W_TD: stable; discrete, continuous (may be improper: only its values on the
        grid are used), or frequency data.
    sampling_time : float
        Ts in seconds.
    grid : sequence of float, optional
        The frequencies (rad/s, below pi/Ts) of a grid-only problem; default: the
        frequency-data weights' frequencies, or :data:`DATA_GRID_POINTS` log-spaced
        points.  Ignored (must be None) when both weights are discrete rational.
    grid_points : int, optional
        Size of the default grid of a grid-only problem.

    Raises
    ------
    ValueError
        If Ts is not finite and positive.
    InvalidWeightError
        If a weight has another sampling time, is unstable, non-causal, zero, or has
        a forbidden integrator.
    InvalidGridError
        If a grid point or a data frequency is not below the Nyquist frequency, or a
        grid is given for a problem with two rational discrete weights.

    Examples
    --------
    >>> from qconvex.sampled import SampledProblem, discrete_integral_weight, tustin_weight
    >>> from qconvex import makeweight
    >>> Ts = 1e-4
    >>> problem = SampledProblem(discrete_integral_weight(0, 50.0, Ts),
    ...                          tustin_weight(makeweight(0.1, 500.0, 5.0), Ts), Ts)
    >>> problem.is_frequency_data, round(problem.nyquist_frequency, 3)
    (False, 31415.927)
    """

    #: Names used in messages, as :class:`qconvex.problem.StackedProblem` declares them.
    ROW_LABELS: ClassVar[tuple[str, str]] = ("W_C (1 - Q)", "W_TD Q")
    WEIGHT_LABELS: ClassVar[tuple[str, str]] = ("W_C", "W_TD")
    EQUATION: ClassVar[str] = "(29) on the unit circle"

    performance_weight: object
    robustness_weight: object
    sampling_time: float
    grid: tuple[float, ...] | None = None
    grid_points: int = DATA_GRID_POINTS
    performance: SampledWeight = field(init=False, repr=False, compare=False)
    robustness: SampledWeight = field(init=False, repr=False, compare=False)
    w_plane: WPlaneProblem = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ts = check_sampling_time(self.sampling_time)
        object.__setattr__(self, "sampling_time", ts)
        roles = (("performance_weight W_C", self.performance_weight, True),
                 ("robustness_weight W_TD", self.robustness_weight, False))
        kinds = [weight_kind(system, role, ts) for role, system, _ in roles]
        grid = self._data_grid(kinds)
        weights = [validate_sampled_weight(system, role, ts, allow_integrators=integrators, grid=grid)
                   for role, system, integrators in roles]
        object.__setattr__(self, "performance", weights[0])
        object.__setattr__(self, "robustness", weights[1])
        if grid is not None:
            object.__setattr__(self, "grid", tuple(float(w) for w in grid))
        self.data_frequencies()  # both data weights on one grid
        object.__setattr__(self, "w_plane", WPlaneProblem(weights[0].w_plane(), weights[1].w_plane()))

    def _data_grid(self, kinds: list[str]) -> NDArray[np.float64] | None:
        """The grid of a grid-only problem (None for two discrete rational weights)."""
        ts = self.sampling_time
        systems = (self.performance_weight, self.robustness_weight)
        if all(kind in ("discrete", "delta") for kind in kinds):
            if self.grid is not None:
                raise InvalidGridError(
                    "both weights are discrete rational, so the problem is defined on the whole "
                    "unit circle; drop grid= (give grid=... to design(method='socp') instead)"
                )
            return None
        if self.grid is not None:
            return validate_sampled_grid(self.grid, ts, "grid", allow_nyquist=False)
        data = [system for system, kind in zip(systems, kinds) if kind == "data"]
        if data:
            return validate_sampled_grid(np.asarray(data[0].omega, dtype=float), ts,
                                         "frequency-data weight frequencies", allow_nyquist=False)
        corners: list[float] = []
        for system, kind in zip(systems, kinds):
            if kind == "continuous":
                weight = validate_weight(system, "weight", allow_integrators=True, allow_improper=True)
                corners.extend(weight.corner_frequencies.tolist())
            else:
                corners.extend(validate_sampled_weight(
                    system, "weight", ts, allow_integrators=True).corner_frequencies.tolist())
        nyquist = nyquist_frequency(ts)
        corners = [c for c in corners if 0 < c < nyquist]
        low = min(corners) * 10.0 ** (-DATA_GRID_DECADES) if corners else FALLBACK_LOW_FRACTION * nyquist
        return sampled_grid(ts, low, self.grid_points, include=corners, include_nyquist=False)

    # -- the interface of StackedProblem, read by the gridded methods ------------------
    #
    # SampledProblem provides what qconvex.problem.StackedProblem declares (labels,
    # robustness_offset, data frequencies, characteristic frequencies, band) without
    # being one: the core evaluator evaluates a StackedProblem on the imaginary axis,
    # and hands every other problem type to its own evaluator.

    @property
    def robustness_offset(self) -> None:
        """c of the row W_TD Q + c: None (problem (29) has c = 0)."""
        return None

    def hinf_image(self, structure: Structure) -> ExactImage:
        """The exact w-plane image the H-infinity route synthesises on.

        Parameters
        ----------
        structure : Structure
            Its k samples of delay become the zeros of the pseudo plant at w = 2/Ts.

        Returns
        -------
        qconvex.hinf.synthesis.ExactImage
            See :mod:`qconvex.sampled.hinf`.
        """
        return hinf_image(self, structure)

    @property
    def delta_plane(self) -> WPlaneProblem:
        """Both weights as rational functions of delta (requires rational weights).

        The convex routes' realisations are polynomials of the filter in delta; the
        grid-free LMI realises the rows from these weights in the delta operator
        (:mod:`qconvex.convex.lmi_discrete`).  An exact zero at z = -1 is the zero
        delta = -2/Ts of Ts (delta + 2/Ts).

        Raises
        ------
        InvalidWeightError
            If a weight is data or continuous time (the problem is grid only).
        """
        return WPlaneProblem(*(delta_rational_weight(weight, label) for weight, label
                               in ((self.performance, "W_C"), (self.robustness, "W_TD"))))

    @property
    def domain(self) -> SampledDomain:
        """The evaluation domain delta(e^(j w Ts)) read by the gridded methods."""
        return SampledDomain(self.sampling_time)

    @property
    def nyquist_frequency(self) -> float:
        """pi / Ts in rad/s."""
        return nyquist_frequency(self.sampling_time)

    @property
    def is_frequency_data(self) -> bool:
        """True when the problem is grid only (a weight is data or continuous time)."""
        return self.performance.is_frequency_data or self.robustness.is_frequency_data

    def data_frequencies(self) -> NDArray[np.float64] | None:
        """The grid of a grid-only problem, or None.

        Raises
        ------
        ValueError
            If two frequency-data weights are on different grids.
        """
        grids = [w.frequencies for w in (self.performance, self.robustness) if w.is_frequency_data]
        if not grids:
            return None
        if len(grids) == 2 and (grids[0].shape != grids[1].shape
                                or not np.allclose(grids[0], grids[1], rtol=1e-12, atol=0)):
            raise ValueError(
                "W_C and W_TD are frequency data on different grids; resample them on one set "
                "of frequencies below pi/Ts"
            )
        return grids[0].copy()

    def characteristic_frequencies(self) -> NDArray[np.float64]:
        """Sorted frequencies in (0, pi/Ts] that set the problem's scale.

        The corner frequencies |log z_i| / Ts of both weights' poles and zeros and the
        frequencies where a rational weight crosses 0 dB on the unit circle; for
        frequency data, the data's range.
        """
        values: list[float] = []
        for weight in (self.performance, self.robustness):
            values.extend(weight.corner_frequencies.tolist())
            if not weight.is_frequency_data:
                values.extend(_unit_crossings(weight, self.nyquist_frequency))
        result = np.unique(np.asarray(values, dtype=float))
        return result[np.isfinite(result) & (result > 0) & (result <= self.nyquist_frequency)]

    def frequency_band(self, decades: float = 2.0) -> tuple[float, float]:
        """(lowest characteristic frequency / 10^decades, pi / Ts).

        Parameters
        ----------
        decades : float, optional
            Margin below the lowest characteristic frequency.
        """
        corners = self.characteristic_frequencies()
        nyquist = self.nyquist_frequency
        low = corners[0] if corners.size else nyquist * FALLBACK_LOW_FRACTION
        return float(min(low, nyquist) * 10.0 ** (-decades)), nyquist

    def robustness_at_zero(self) -> float | None:
        """|W_TD(z = 1)| for a rational weight (the lowest data frequency for data)."""
        weight = self.robustness
        if weight.is_frequency_data:
            return float(abs(weight.values[0]))
        return float(abs(weight.response(np.array([0.0]))[0]))

    def check_structure(self, structure: Structure) -> None:
        """Check that the sampled (29) is well posed for a structure.

        Parameters
        ----------
        structure : Structure
            Omega(n, k, q) in the delta operator (k = relative degree in z, samples).

        Raises
        ------
        InvalidStructureError
            If W_C has more integrators at z = 1 than 1 - Q has zeros there (r > q + 1).
        InfeasibleError
            If |W_TD(z = 1)| >= 1: every Q of the structure has Q(1) = 1.
        """
        q = structure.internal_model_order
        integrators = self.performance.integrators
        if integrators > q + 1:
            raise InvalidStructureError(
                f"W_C has {integrators} integrators at z = 1 but {structure} gives 1 - Q only "
                f"q + 1 = {q + 1} zeros there, so W_C (1 - Q) is unbounded.  Use "
                f"internal_model_order >= {integrators - 1}"
            )
        low = self.robustness_at_zero()
        if low is not None and low >= 1.0:
            raise InfeasibleError(
                f"|W_TD(z = 1)| = {low:.6g} >= 1, but every Q in Omega(n, k, q) has Q(1) = 1, so "
                "||W_TD Q||_inf < 1 is impossible.  Lower the robustness weight at low frequency"
            )

    def frequency_grid(self, points: int = 1000, decades: float = 3.0,
                       include: ArrayLike = ()) -> NDArray[np.float64]:
        """A log grid from the band's low end to pi/Ts (Nyquist included), with the corners.

        Parameters
        ----------
        points : int, optional
            Log-spaced points.
        decades : float, optional
            Margin below the lowest characteristic frequency.
        include : array_like, optional
            Further frequencies (those above Nyquist are dropped).

        Returns
        -------
        ndarray
            For a grid-only problem: its grid.
        """
        data = self.data_frequencies()
        if data is not None:
            return data
        low, _ = self.frequency_band(decades)
        extra = np.asarray(include, dtype=float).ravel()
        extra = extra[np.isfinite(extra) & (extra > 0)]
        if extra.size:
            low = min(low, extra.min() / 10.0)
        return sampled_grid(self.sampling_time, low, points,
                            include=np.concatenate([self.characteristic_frequencies(), extra]))

    def validate_grid(self, grid: ArrayLike,
                      max_spacing_decades: float = MAX_GRID_SPACING_DECADES) -> NDArray[np.float64]:
        """Check a user grid: below Nyquist, covering the corners (as :func:`qconvex.grids.validate_grid`).

        Parameters
        ----------
        grid : array_like
            Frequencies in rad/s.
        max_spacing_decades : float, optional
            Largest log10 step allowed around a corner frequency.

        Raises
        ------
        InvalidGridError
            Above Nyquist, not a data frequency (grid-only problems), or missing a corner.
        """
        omega = validate_sampled_grid(grid, self.sampling_time, "grid")
        return validate_grid(self, omega, max_spacing_decades)

    def __repr__(self) -> str:
        kind = "grid only" if self.is_frequency_data else "rational"
        return f"SampledProblem(Ts={self.sampling_time:.6g} s, {kind})"


def _unit_crossings(weight: SampledWeight, nyquist: float) -> list[float]:
    """Frequencies in (0, pi/Ts) where |W(e^(j w Ts))| crosses 1, on a log grid, refined."""
    decades = math.log10(nyquist / CROSSOVER_SEARCH_LOW)
    grid = np.logspace(math.log10(CROSSOVER_SEARCH_LOW), math.log10(nyquist),
                       int(decades * CROSSOVER_SEARCH_POINTS_PER_DECADE) + 2)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        level = np.log(np.abs(weight.response(grid)))
    finite = np.isfinite(level)
    crossings: list[float] = []
    changes = finite[:-1] & finite[1:] & (np.sign(level[:-1]) * np.sign(level[1:]) < 0)
    for index in np.flatnonzero(changes):
        root = scipy.optimize.brentq(
            lambda x: float(np.log(np.abs(weight.response(np.array([math.exp(x)]))[0]))),
            math.log(grid[index]), math.log(grid[index + 1]), xtol=1e-12,
        )
        crossings.append(float(math.exp(root)))
    return crossings

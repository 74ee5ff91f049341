"""From (20) to (29): the inner-loop weights W_TD and W_C of a closed-loop problem.

Section 2.3 replaces the closed-loop problem (20) by the inner-loop problem (29) with
two weights that satisfy, strictly and at every frequency,

    (23)  |W_TD^-1(jw)| < E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,
    (27)  |W_SD(jw) / (1 + L(jw))| < |W_C(jw)|.

Then every Q with ||W_TD Q||_inf < 1 (25) satisfies (16) (through the triangle
inequality (22)), and gamma ||W_C (1 - Q)||_inf < 1 (28) implies (19).

Two kinds of derived weights (:func:`derive_weights`):

* ``kind="rational"``: stable, minimum-phase rational weights of a chosen order,
  fitted from above to (1 + margin) / E and (1 + margin) |W_SD / (1 + L)| and
  *certified* on continuous frequency against the true E(w) and |W_SD S0| by
  :mod:`qconvex.closed_loop.weight_fitting` (a fit that violated the inequality between grid
  points is refined or raised, never returned).  The H-infinity route needs them.
  For a frequency-data problem the fit (:func:`qconvex.closed_loop.weight_fitting.fit_upper_bound`)
  holds at the data frequencies only, and the record says so.
* ``kind="data"``: the bounds themselves on a grid, as zero-phase frequency-data
  weights, |W_TD| = (1 + margin) / E and |W_C| = (1 + margin) |W_SD S0|; the gridded
  methods (``method="socp"``) use them directly (no fit, no fitting error, but (29)
  is then only defined at the grid frequencies).

What the route through (29) guarantees
--------------------------------------
For a Q with value gamma in (29): |W_TD Q| < 1 gives (16) through (22)-(25), and
gamma |W_C (1 - Q)| < 1 gives gamma |W_SD S| < 1, (19) through (27)-(28): the paper's
claim, separately for the two rows.  The stacked (20) at the same gamma is not implied
in general.  With a = |W_T T0|, x = |W_TD Q|, y = gamma |W_C (1 - Q)| (x^2 + y^2 <= 1)
and the margin m of both inequalities,

    |W_T T| <= a + |W_T S0| |Q| <= a + (1 - a) x / (1 + m),    gamma |W_SD S| <= y / (1 + m),

so (20) holds at gamma wherever (y / (1 + m))^2 + (a + (1 - a) x / (1 + m))^2 <= 1 for
every such (x, y); at x = 0, y = 1 this asks a^2 <= 1 - 1 / (1 + m)^2 (a <= 0.417 for
m = 0.1), and intermediate (x, y) ask more.  The triangle inequality (22) is rarely
tight, and on the built-in cases every (29) design measured had a gamma of (20) above
its gamma of (29) (``benchmarks/closed_loop_table.py``); the tests check both the
separate claim and this measurement.

E is evaluated as (1 - |W_T T0|) / |W_T S0| from the exact factors of the closed-loop
rows (:class:`qconvex.closed_loop.rows.ClosedLoopRows`), so the integrators of L
and W_SD cancel analytically and nothing is lost where |L| is large.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, equations (21)-(29).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InfeasibleError
from ..grids import frequency_grid
from ..problem import InnerLoopProblem
from ..weights import validate_frequencies, validate_weight
from . import weight_fitting
from .rows import ClosedLoopRows, Precondition
from .weight_fitting import FittedWeight

__all__ = ["DerivedWeights", "ClosedLoopData", "derive_weights", "low_frequency_slope", "KINDS",
           "DEFAULT_MARGIN", "DEFAULT_ROBUSTNESS_ORDER", "DEFAULT_PERFORMANCE_ORDER",
           "DEFAULT_DATA_POINTS"]

#: The kinds of derived weights.
KINDS = ("rational", "data")
#: Default relative margin of (23) and (27) (the weight-fitting module's).
DEFAULT_MARGIN = weight_fitting.DEFAULT_MARGIN
#: Number of poles of a W_TD fitted to frequency data when none is given (a rational
#: problem's fits choose their orders and structure from the bounds themselves:
#: :mod:`qconvex.closed_loop.weight_fitting.loop_weights`).
DEFAULT_ROBUSTNESS_ORDER = 4
#: Poles of a W_C fitted to frequency data besides its integrators when none is given
#: (0: W_C = c W_SD for an integral W_SD, the paper's choice).
DEFAULT_PERFORMANCE_ORDER = 0
#: Default size of the grid of ``kind="data"`` weights for a rational problem.
DEFAULT_DATA_POINTS = 1000
#: Margin (decades) of that grid beyond the problem's characteristic frequencies.
DEFAULT_DATA_DECADES = 3.0
#: Decades at the low end of frequency data over which the slope of |W_SD S0| is
#: read to choose the integrators of a W_C fitted to data.
SLOPE_DECADES = 0.5


class ClosedLoopData(Protocol):
    """What :func:`derive_weights` reads of a :class:`qconvex.ClosedLoopProblem`.

    Attributes
    ----------
    nominal_plant, controller, uncertainty_weight, sensitivity_weight : object
        Pn, C, W_T and W_SD as given.
    rows : ClosedLoopRows
        The rows of (20) in the stacked form of (29).
    precondition : Precondition
        ||W_T T0||_inf and its verdict.
    """

    nominal_plant: object
    controller: object
    uncertainty_weight: object
    sensitivity_weight: object
    rows: ClosedLoopRows
    precondition: Precondition

    @property
    def is_frequency_data(self) -> bool:
        """True when an input is frequency-response data."""

    def data_frequencies(self) -> NDArray[np.float64] | None:
        """The data frequencies of a frequency-data problem, else None."""


@dataclass(frozen=True, repr=False)
class DerivedWeights:
    """The weights of (29) derived from a closed-loop problem, and how.

    Attributes
    ----------
    kind : str
        "rational" (fitted) or "data" (bounds on a grid).
    problem : InnerLoopProblem
        Problem (29) with W_C and W_TD.
    margin : float
        Relative margin: |W_TD| E >= 1 + margin and |W_C| >= (1 + margin) |W_SD S0|.
    robustness_fit, performance_fit : FittedWeight or None
        The fits and their certificates (kind "rational").
    frequencies : ndarray or None
        The grid of the data weights (kind "data").
    certified : bool
        True when (23) and (27) are proven on continuous frequency (rational fits of
        a rational problem); False for data weights and for fits to data.
    wall_time : float
        Seconds spent deriving them.
    """

    kind: str
    problem: InnerLoopProblem
    margin: float
    robustness_fit: FittedWeight | None
    performance_fit: FittedWeight | None
    frequencies: NDArray[np.float64] | None
    certified: bool
    wall_time: float

    @property
    def description(self) -> str:
        """One line: kind, orders, margin and what is guaranteed where."""
        if self.kind == "data":
            return (f"bound data on {self.frequencies.size} frequencies, margin {self.margin:g} "
                    "(holds at those frequencies)")
        power = self.performance_fit.integrators
        origin = (f"{power} integrators" if power >= 0 else f"{-power} zeros at s = 0")
        orders = (f"W_TD order {self.robustness_fit.order}, W_C order "
                  f"{self.performance_fit.order} + {origin}")
        scope = "certified on continuous frequency" if self.certified else "fit to data"
        return f"rational fits ({orders}), margin {self.margin:g}, {scope}"

    def __repr__(self) -> str:
        return f"DerivedWeights(kind={self.kind!r}, certified={self.certified})"

    def __str__(self) -> str:
        return self.description


def derive_weights(
    problem: ClosedLoopData,
    *,
    kind: str | None = None,
    margin: float = DEFAULT_MARGIN,
    robustness_order: int | None = None,
    robustness_excess: int | None = None,
    performance_order: int | None = None,
    performance_integrators: int | None = None,
    frequencies: ArrayLike | None = None,
    points: int | None = None,
    time_limit: float | None = weight_fitting.DEFAULT_TIME_LIMIT,
) -> DerivedWeights:
    """W_TD and W_C satisfying (23) and (27) strictly, for the route through (29).

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn, C, W_T and W_SD; its precondition ||W_T T0||_inf < 1 must hold.
    kind : {"rational", "data"}, optional
        Default "rational" for a rational problem, "data" for frequency data.
    margin : float, optional
        Relative margin of both inequalities.
    robustness_order, robustness_excess : int, optional
        Poles of the fitted W_TD, and numerator degree minus poles (an improper W_TD,
        up to k, is allowed by (29)).  Default for a rational problem: the order the
        fit chooses and the excess of 1/E at high frequency; for frequency data
        ``DEFAULT_ROBUSTNESS_ORDER`` and 0.
    performance_order : int, optional
        Poles of the fitted W_C besides its integrators.  Default for a rational
        problem: W_C follows the slopes of |W_SD S0| at both ends (integrators or
        exact zeros at s = 0, roll-off) at the order the fit chooses; for frequency
        data ``DEFAULT_PERFORMANCE_ORDER`` with the integrators of W_SD.
    performance_integrators : int, optional
        Exact integrators of a W_C fitted to data; default: those of W_SD when W_SD
        is rational (as for a rational problem, and as the H-infinity route needs:
        q + 1), else the low-frequency slope of |W_SD S0| in the data, rounded
        (:func:`low_frequency_slope`).  For a rational problem they are those of W_SD
        and this must be None.
    frequencies : array_like, optional
        The fit grid, or the grid of the data weights; default: the data
        frequencies of a data problem, else the weight-fitting defaults (rational) or
        ``DEFAULT_DATA_POINTS`` log-spaced points over the problem's band (data).
    points : int, optional
        Size of the default grid.
    time_limit : float or None, optional
        Seconds for each fit.

    Returns
    -------
    DerivedWeights

    Raises
    ------
    InfeasibleError
        If ||W_T T0||_inf >= 1 (no W_TD satisfies (23)), or a fit cannot be certified
        (the message of :mod:`qconvex.closed_loop.weight_fitting` says why).
    ValueError
        For an unknown kind or inconsistent options.
    TimeLimitError
        If a fit ran out of time.

    See Also
    --------
    qconvex.robustness_weight_from_bound, qconvex.performance_weight_from_sensitivity : the rational fits.
    qconvex.bound_data : the data weights.

    Notes
    -----
    Data weights: |W_TD(jw)| = (1 + margin) |W_T S0| / (1 - |W_T T0|) = (1 + margin) / E
    and |W_C(jw)| = (1 + margin) |W_SD S0|, zero phase, at every grid frequency.

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> derived = derive_weights(problem, kind="data", points=200)
    >>> derived.problem.is_frequency_data, derived.frequencies.size >= 200
    (True, True)
    """
    start = time.perf_counter()
    if kind is None:
        kind = "data" if problem.is_frequency_data else "rational"
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a finite number >= 0, got {margin!r}")
    if not problem.precondition.holds:
        raise InfeasibleError(
            f"no W_TD satisfies (23): {problem.precondition}.  The route through (29) needs "
            "||W_T T0||_inf < 1; solve (20) directly (method='socp') or redesign C"
        )
    if performance_integrators is not None and not problem.is_frequency_data:
        raise ValueError("performance_integrators is for fits to frequency data; a fitted W_C "
                         "keeps the integrators of W_SD")
    if kind == "data":
        omega = _data_grid(problem, frequencies, points)
        robustness, performance = _bounds(problem, omega, margin)
        inner = InnerLoopProblem(control.frd(performance, omega), control.frd(robustness, omega))
        return DerivedWeights("data", inner, float(margin), None, None, omega, False,
                              time.perf_counter() - start)
    if problem.is_frequency_data:
        robustness_fit, performance_fit = _fit_data(
            problem, margin,
            DEFAULT_ROBUSTNESS_ORDER if robustness_order is None else robustness_order,
            0 if robustness_excess is None else robustness_excess,
            DEFAULT_PERFORMANCE_ORDER if performance_order is None else performance_order,
            performance_integrators, frequencies, time_limit)
        certified = False
    else:
        grid = {} if frequencies is None else {"frequencies": frequencies}
        if points is not None:
            grid["points"] = points
        robustness_fit = weight_fitting.robustness_weight_from_bound(
            problem.nominal_plant, problem.controller, problem.uncertainty_weight,
            robustness_order, margin=margin, excess=robustness_excess, time_limit=time_limit,
            **grid)
        performance_fit = weight_fitting.performance_weight_from_sensitivity(
            problem.nominal_plant, problem.controller, problem.sensitivity_weight,
            performance_order, margin=margin, time_limit=time_limit, **grid)
        certified = robustness_fit.certified and performance_fit.certified
    inner = InnerLoopProblem(performance_fit.system, robustness_fit.system)
    return DerivedWeights("rational", inner, float(margin), robustness_fit, performance_fit,
                          None, certified, time.perf_counter() - start)


def _data_grid(problem: ClosedLoopData, frequencies: ArrayLike | None,
               points: int | None) -> NDArray[np.float64]:
    """The grid of data weights: given, the data's own, or log-spaced over the band."""
    data = problem.data_frequencies()
    if frequencies is not None:
        omega = validate_frequencies(frequencies, "frequencies")
        if data is not None and np.setdiff1d(omega, data).size:
            raise ValueError("frequencies of a frequency-data problem must be data frequencies")
        return omega
    if data is not None:
        return data
    return frequency_grid(problem.rows, DEFAULT_DATA_POINTS if points is None else points,
                          DEFAULT_DATA_DECADES)


def _bounds(problem: ClosedLoopData, omega: NDArray[np.float64],
            margin: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(1 + margin) / E and (1 + margin) |W_SD S0| at the grid frequencies."""
    rows = problem.rows
    main = np.abs(rows.robustness.response(omega))      # |W_T S0|
    offset = np.abs(rows.offset.response(omega))        # |W_T T0| < 1
    sensitivity = np.abs(rows.performance.response(omega))  # |W_SD S0|
    return (1.0 + margin) * main / (1.0 - offset), (1.0 + margin) * sensitivity


def low_frequency_slope(omega: NDArray[np.float64], magnitude: NDArray[np.float64]) -> int:
    """The integer r with |m(w)| ~ w^-r at the lowest data frequencies (r >= 0).

    The least-squares slope of log|m| against log w over the lowest
    ``SLOPE_DECADES`` decades of the data (at least two points), rounded to the
    nearest integer and floored at 0: the number of integrators a rational upper
    bound needs to follow the data to w -> 0.
    """
    x = np.log10(omega)
    use = x <= x[0] + SLOPE_DECADES
    if np.count_nonzero(use) < 2:
        use = np.arange(omega.size) < 2
    slope = np.polyfit(x[use], np.log10(magnitude[use]), 1)[0]
    return max(int(round(-slope)), 0)


def _fit_data(problem: ClosedLoopData, margin: float, robustness_order: int,
              robustness_excess: int, performance_order: int, performance_integrators: int | None,
              frequencies: ArrayLike | None, time_limit: float | None,
              ) -> tuple[FittedWeight, FittedWeight]:
    """Rational upper bounds of the data bounds (valid at the data frequencies only)."""
    omega = _data_grid(problem, frequencies, None)
    robustness, performance = _bounds(problem, omega, margin)
    if performance_integrators is None:
        sensitivity = validate_weight(problem.sensitivity_weight, "sensitivity_weight W_SD",
                                      allow_integrators=True, allow_improper=False)
        performance_integrators = sensitivity.integrators if not sensitivity.is_frequency_data \
            else low_frequency_slope(omega, performance)
    robustness_fit = weight_fitting.fit_upper_bound(
        omega, robustness, robustness_order, excess=robustness_excess, time_limit=time_limit)
    performance_fit = weight_fitting.fit_upper_bound(
        omega, performance, performance_order, integrators=performance_integrators,
        time_limit=time_limit)
    return robustness_fit, performance_fit

"""The exact evaluator: the verified gamma of (29) on continuous frequency.

This module is the yardstick of the project: every design's gamma is the figure it
computes, whatever produced the filter.

Notes
-----
Write A(s) = W_C(s) (1 - Q(s)) and B(s) = W_TD(s) Q(s).  For a stable Q, (29) holds
with value gamma iff

    f(u) = sup_w  u |A(jw)|^2 + |B(jw)|^2  <=  1,      u = gamma^2.

f is a supremum of functions affine in u, hence convex and increasing, with
f(0) = ||B||_inf^2.  The largest admissible u is therefore

    u* = inf_w  g(w),   g(w) = (1 - |B(jw)|^2) / |A(jw)|^2,

and it is bracketed by two sequences that need only H-infinity norms:

* upper bounds: g(w) at any frequency is an upper bound on u*; taking w at the peak
  of the stacked system [sqrt(u) A; B] is exactly a Newton step on f(u) = 1 from
  the right (the active frequency's slope |A|^2 is a subgradient), so the upper
  bounds decrease monotonically and quickly to u*;
* lower bounds: by convexity f lies below its chord from (0, f(0)) to (u, f(u)),
  so u (1 - f(0)) / (f(u) - f(0)) is certified feasible.

Each f(u) is computed by the Hamiltonian method (SLICOT AB13DD, see
:mod:`qconvex.norms`) on a frequency-scaled realisation in which 1 - Q enters as
s^(q+1) R(s) / N(s) with the integrators of W_C cancelled exactly.  The reported
``gamma`` is the certified lower end of the bracket (its relative width is below
``tolerance``).

For frequency-data weights the problem is only defined at the data frequencies and
the same quantities are computed there (``exact`` is False).

The iteration needs only realisations of A and B and their values at a frequency,
so it serves every :class:`qconvex.problem.StackedProblem`: for the closed-loop
rows of (20), A = W_SD (1 - Q) / (1 + L) and B = W_T T0 + (W_T / (1 + L)) Q, the
constant part W_T T0 realised in parallel with the weighted Q.

This module is one algorithm and reads best whole: the bracketing iteration, the
realisations it runs on (with the exact cancellation of the zeros of 1 - Q) and the
cross-check against exact pointwise values that guards every reported figure share
their rows and tolerances.

Problems that are not a StackedProblem bring their own evaluator, registered with
:func:`register_evaluator` by the package that defines them: the closed-loop problem
(20) (:mod:`qconvex.closed_loop.evaluation`) and the sampled problem on the unit
circle (:mod:`qconvex.sampled.evaluation`); both reduce to this iteration.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
.. [2] N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the
   H-infinity-norm of a transfer function matrix", Systems & Control Letters 14,
   1990 (the Hamiltonian method of SLICOT AB13DD, :mod:`qconvex.norms`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidStructureError, SolverError
from .formatting import at_frequency, frequency_text
from .norms import NORM_TOLERANCE, hinf_norm
from .problem import StackedProblem
from .qfilter import FilterCoefficients, as_filter_coefficients
from . import polynomial
from .realization import (Realization, add_to_output, companion, companion_outputs, parallel,
                          series, weighted_outputs)
from .structure import Structure
from .weights import RationalWeight

__all__ = ["Evaluation", "evaluate", "stacked_responses", "gridded_gamma", "candidate_gamma",
           "candidate_evaluation",
           "register_evaluator", "grid_gamma", "Evaluator"]

#: The evaluator of a problem family: ``evaluator(problem, q_filter, tolerance=...,
#: max_iterations=...)``, returning its evaluation (with ``gamma`` and ``feasible``).
Evaluator = Callable[..., Any]

#: Relative width of the gamma bracket at which :func:`evaluate` stops.
GAMMA_TOLERANCE = 1e-8
#: Relative width of the gamma bracket below which :func:`evaluate` adds no note
#: (narrower than the six digits a summary prints).
BRACKET_NOTE_THRESHOLD = 1e-6
#: Newton/secant steps allowed in :func:`evaluate` before it reports the bracket.
MAX_GAMMA_ITERATIONS = 60
#: A Newton step that lowers the upper bound on u* by less than this fraction of the
#: tolerance ends the Newton steps: near u* the peaks repeat (measured: four norms for
#: gains of 1e-15 on the two-inertia joint, Omega(7, 2, 2)).
NEWTON_PROGRESS = 0.1
#: Safety factor of the last probe below the upper bound (see :func:`_gamma_bracket`).
PROBE_SAFETY = 2.0
#: How far a computed f(u*) is expected to exceed 1 (relative): the inflation of f
#: by the norm's accuracy (4e-10) and a norm error of half its bound.  The first
#: norm is taken ``PROBE_SAFETY`` times this (over the slope of f) below the
#: pointwise bound; a larger error only costs the norms of the chord and Newton
#: steps that follow.
NORM_EXCESS = 5.0 * NORM_TOLERANCE
#: Log-spaced exact samples per decade of the cross-check (:func:`_cross_check`).
CROSS_CHECK_SAMPLES_PER_DECADE = 10
#: Relative slack of the cross-check: the norms are accurate to 1e-10, the pointwise
#: values to rounding; a larger contradiction is a failed norm computation.
CROSS_CHECK_SLACK = 1e-7
#: Sampled local minima of the pointwise gamma within this relative distance of the
#: best are refined by the cross-check (several basins of nearly equal depth).
CROSS_CHECK_BASIN = 0.05
#: At most this many basins are refined per evaluation.
CROSS_CHECK_REFINEMENTS = 6
#: Points of the fine sampling of each basin and of each zoom stage.
CROSS_CHECK_BASIN_POINTS = 48
#: Zoom stages around the best fine sample (each narrows the interval 23-fold).
CROSS_CHECK_ZOOMS = 3


#: What the errors of an inconsistent evaluation advise.
_UNVERIFIABLE_REMEDY = ("try other poles (distinct rather than repeated, a narrower spread) or "
                        "weights with fewer decades between their corners")

#: The evaluators of the problem types that are not a StackedProblem, by type.
_EVALUATORS: dict[type, Evaluator] = {}


@dataclass(frozen=True, repr=False)
class Evaluation:
    """What a Q-filter achieves on problem (29), evaluated independently.

    Attributes
    ----------
    gamma : float
        The verified gamma: largest gamma (to ``gamma_upper``) with
        ||[gamma W_C (1 - Q); W_TD Q]||_inf <= 1.  0 when no gamma works.
    gamma_upper : float
        Upper end of the bracket on gamma (equal to ``gamma`` up to the tolerance).
    robustness_norm : float
        ||W_TD Q||_inf (inf for an unstable Q).
    robustness_peak_frequency : float or None
        Where it peaks (rad/s; inf means the limit at infinite frequency).
    performance_norm : float
        ||W_C (1 - Q)||_inf.
    performance_peak_frequency : float or None
        Where it peaks (rad/s).
    binding_frequency : float or None
        Where the stacked bound of (29) is tight at ``gamma``.
    sensitivity_peak : float
        ||1 - Q||_inf.
    q_peak : float
        ||Q||_inf.
    stable : bool
        All poles of Q in the open left half plane.
    spectral_abscissa : float
        Largest real part of the poles of Q (rad/s).
    order, relative_degree, internal_model_order : int
        The structure found in the coefficients: n = deg N, k = deg N - deg M, and the
        largest q with a_i = b_i exactly for i <= q (-1 if a_0 != b_0).
    feasible : bool
        Stable, ||W_TD Q||_inf < 1 and W_C (1 - Q) bounded, so gamma > 0.
    exact : bool
        True: computed on continuous frequency; False: only at the data frequencies
        of frequency-response weights.
    message : str
        Why the filter is infeasible, or notes on the evaluation.
    """

    gamma: float
    gamma_upper: float
    robustness_norm: float
    robustness_peak_frequency: float | None
    performance_norm: float
    performance_peak_frequency: float | None
    binding_frequency: float | None
    sensitivity_peak: float
    q_peak: float
    stable: bool
    spectral_abscissa: float
    order: int
    relative_degree: int
    internal_model_order: int
    feasible: bool
    exact: bool
    message: str = ""

    @property
    def structure(self) -> Structure | None:
        """The Omega(n, k, q) found in the coefficients (None if q < 0 or k < 1)."""
        if self.relative_degree < 1 or self.internal_model_order < 0:
            return None
        return Structure(self.order, self.relative_degree, self.internal_model_order)

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("gamma (verified)", f"{self.gamma:.6g}"),
            ("||W_TD Q||_inf", f"{self.robustness_norm:.6g}" + at_frequency(self.robustness_peak_frequency)),
            ("||W_C (1-Q)||_inf", f"{self.performance_norm:.6g}" + at_frequency(self.performance_peak_frequency)),
            ("binding frequency", frequency_text(self.binding_frequency)),
            ("||1-Q||_inf, ||Q||_inf", f"{self.sensitivity_peak:.4g}, {self.q_peak:.4g}"),
            ("stable", f"{self.stable} (max Re pole {self.spectral_abscissa:.4g})"),
            ("structure found", f"n={self.order}, k={self.relative_degree}, q={self.internal_model_order}"),
            ("evaluated on", "continuous frequency" if self.exact else "data frequencies only"),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return f"Evaluation(gamma={self.gamma:.6g}, robustness_norm={self.robustness_norm:.6g}, feasible={self.feasible})"

    def __str__(self) -> str:
        return self.summary()


def register_evaluator(problem_type: type, evaluator: Evaluator) -> None:
    """Let :func:`evaluate` hand problems of ``problem_type`` to ``evaluator``.

    Parameters
    ----------
    problem_type : type
        A problem class that is not a :class:`StackedProblem` (its subclasses are
        included).
    evaluator : callable
        ``evaluator(problem, q_filter, tolerance=..., max_iterations=...)``.

    Notes
    -----
    The problem families register at import (:mod:`qconvex.closed_loop.evaluation`,
    :mod:`qconvex.sampled.evaluation`), so that this module need not know them.
    """
    _EVALUATORS[problem_type] = evaluator


def stacked_responses(
    problem: StackedProblem, q_filter: object, omega: ArrayLike
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """W_C(jw) (1 - Q(jw)) and W_TD(jw) Q(jw) at the given frequencies, exactly.

    1 - Q is evaluated from (N - M) / N with its zeros at s = 0 cancelled against the
    integrators of W_C, so the values are accurate down to w = 0.  For a problem
    with a constant row part c (the closed-loop form of (20)) the second row is
    W_B Q + c.

    Parameters
    ----------
    problem : StackedProblem
        (29) (an :class:`InnerLoopProblem`) or another stacked problem.
    q_filter : control.TransferFunction or FilterCoefficients
    omega : array_like
        Frequencies in rad/s (for frequency-data weights: data frequencies).

    Returns
    -------
    performance_row, robustness_row : ndarray of complex

    See Also
    --------
    gridded_gamma : the gamma of (29) from these rows on a grid.
    """
    coefficients = as_filter_coefficients(q_filter)
    omega = np.asarray(omega, dtype=float)
    j0 = _sensitivity_zeros(coefficients)
    performance = problem.performance.response(omega, s_power=j0) * \
        coefficients.sensitivity_response(omega, s_power=-j0)
    robustness = problem.robustness.response(omega) * coefficients.response(omega)
    offset = problem.robustness_offset
    if offset is not None:
        robustness = robustness + offset.response(omega)
    return performance, robustness


def gridded_gamma(problem: StackedProblem, q_filter: object, omega: ArrayLike) -> float:
    """The gamma of (29) checked only at the given frequencies (an upper bound).

    Parameters
    ----------
    problem : StackedProblem
        The weights W_C and W_TD (or another stacked problem).
    q_filter : control.TransferFunction or FilterCoefficients
        The filter Q = M / N.
    omega : array_like
        Frequencies in rad/s (for frequency-data weights: data frequencies).

    Returns
    -------
    float
        min over the grid of sqrt(1 - |W_TD Q|^2) / |W_C (1 - Q)|, or 0 if
        |W_TD Q| >= 1 at a grid point.  Every grid gives an upper bound on the
        gamma that :func:`evaluate` certifies on continuous frequency.

    See Also
    --------
    evaluate : the certified gamma on continuous frequency.
    stacked_responses : the rows it is computed from.
    """
    performance, robustness = stacked_responses(problem, q_filter, omega)
    return grid_gamma(np.abs(performance), np.abs(robustness))[0]


def sampled_upper_bound(problem: StackedProblem, q_filter: object) -> float:
    """An upper bound on the gamma :func:`evaluate` certifies, from a few samples.

    The smallest pointwise gamma of the rows at the evaluator's own sample
    frequencies (0, the weights' corners, the filter's pole magnitudes and a log grid
    a decade beyond them): every pointwise value bounds the gamma of (29) on
    continuous frequency from above.  For screening search candidates before their
    (much dearer) evaluation; nan when nothing finite can be sampled.

    Parameters
    ----------
    problem : StackedProblem
        With rational weights (frequency-data weights are evaluated at their data
        frequencies only, where this is not a bound).
    q_filter : control.TransferFunction or FilterCoefficients

    Returns
    -------
    float
    """
    coefficients = as_filter_coefficients(q_filter)
    samples = _pointwise_samples(problem, coefficients, coefficients.poles())
    if samples is None:
        return math.nan
    return grid_gamma(samples[1], samples[2])[0]


def candidate_gamma(problem: StackedProblem, q_filter: object) -> float:
    """The verified gamma of a search candidate, 0 when it cannot be verified.

    For the searches (bandwidth scans, pole and reduction searches, the H-infinity
    candidates): a candidate whose norms the evaluator cannot compute consistently
    (:class:`qconvex.SolverError`, e.g. the cross-check of :func:`evaluate` on a
    realisation whose poles span too many decades) is not accepted, and the search
    goes on.  The design a route returns is evaluated again by
    :func:`qconvex.design`, where such a failure is an error.

    Parameters
    ----------
    problem : StackedProblem
    q_filter : control.TransferFunction or FilterCoefficients

    Returns
    -------
    float
        ``evaluate(problem, q_filter).gamma``, or 0.0 on SolverError.
    """
    try:
        return candidate_evaluation(problem, q_filter).gamma
    except SolverError:
        return 0.0


def candidate_evaluation(problem: StackedProblem | Any, q_filter: object) -> Evaluation | Any:
    """:func:`evaluate` for a search candidate: the same certified gamma and row norms.

    On a :class:`StackedProblem` the reported peaks ||Q||_inf and ||1 - Q||_inf are
    not computed (nan), which the searches never read; other problem types are
    evaluated in full by their registered evaluator.  The design a route returns is
    evaluated in full by :func:`qconvex.design`.

    Raises
    ------
    SolverError
        As :func:`evaluate`.
    """
    if isinstance(problem, StackedProblem):
        return _evaluate_stacked(problem, q_filter, GAMMA_TOLERANCE, MAX_GAMMA_ITERATIONS,
                                 peaks=False)
    return evaluate(problem, q_filter)


def _pointwise_gammas(a: NDArray, b: NDArray) -> NDArray[np.float64]:
    """sqrt(1 - b^2) / a, the gamma of (29) at each frequency (0 where b >= 1)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.sqrt(1.0 - b**2) / a
    return np.where(b >= 1.0, 0.0, values)


def grid_gamma(a: NDArray, b: NDArray) -> tuple[float, int]:
    """min over a grid of sqrt(1 - b^2) / a and where (0 and the worst b if b >= 1 somewhere).

    Parameters
    ----------
    a, b : ndarray
        |A| and |B| of the stacked rows at the grid frequencies.
    """
    if np.any(b >= 1.0):
        return 0.0, int(np.argmax(b))
    bound = _pointwise_gammas(a, b)
    index = int(np.argmin(bound))
    return float(bound[index]), index


def _sensitivity_zeros(coefficients: FilterCoefficients) -> int:
    difference = coefficients.sensitivity_numerator()
    nonzero = np.flatnonzero(difference)
    if nonzero.size == 0:
        raise InvalidStructureError(
            "M = N: Q = 1 and 1 - Q is identically zero, so Q is not a DOB Q-filter "
            "(it needs relative degree k >= 1)"
        )
    return int(nonzero[0])


def evaluate(
    problem: StackedProblem | Any,
    q_filter: object,
    *,
    tolerance: float = GAMMA_TOLERANCE,
    max_iterations: int = MAX_GAMMA_ITERATIONS,
) -> Evaluation | Any:
    """Evaluate a Q-filter on problem (29) independently of how it was designed.

    Parameters
    ----------
    problem : StackedProblem
        The weights W_C and W_TD of (29) (an :class:`InnerLoopProblem`), or another
        stacked problem, || [gamma W_A (1 - Q); W_B Q + c] || < 1 (the closed-loop
        rows of (20)).  A :class:`qconvex.ClosedLoopProblem` is evaluated by
        :func:`qconvex.closed_loop.evaluate_closed_loop` (the verified gamma of
        (20) and ||W_T T||_inf of (16), after an internal-stability check), and any
        other registered problem type by its evaluator (:func:`register_evaluator`).
    q_filter : control.TransferFunction, control.StateSpace or FilterCoefficients
        The filter Q = M / N.
    tolerance : float, optional
        Relative width of the gamma bracket at which the iteration stops.
    max_iterations : int, optional
        Bound on the number of stacked-norm computations.

    Returns
    -------
    Evaluation or ClosedLoopEvaluation
        ``gamma`` is certified: ||[gamma W_C (1 - Q); W_TD Q]||_inf <= 1 holds on
        continuous frequency up to the relative accuracy of AB13DD (1e-10).  A
        ClosedLoopEvaluation for a ClosedLoopProblem, a SampledEvaluation for a
        SampledProblem.

    Raises
    ------
    InvalidStructureError
        If Q is not a SISO continuous proper filter, or W_TD Q is improper (W_TD
        grows faster than Q decays).

    See Also
    --------
    gridded_gamma : the same gamma at given frequencies only (an upper bound).
    stacked_responses : the two rows of (29) at given frequencies.
    qconvex.design : designs whose gamma is this figure.

    Notes
    -----
    See the module docstring for the bracketing iteration (Newton from above on the
    convex function f(u), chord from below).  An unstable Q has infinite norms and
    gamma = 0.  A :class:`qconvex.sampled.SampledProblem` is evaluated on the unit
    circle by :func:`qconvex.sampled.evaluate_sampled` (Q(z) with dt = Ts, or delta
    coefficients), which returns a :class:`qconvex.sampled.SampledEvaluation`.

    Examples
    --------
    >>> import control
    >>> from qconvex import InnerLoopProblem, evaluate
    >>> s = control.tf('s')
    >>> problem = InnerLoopProblem(1 / s, 0.5 * s / (s + 100))
    >>> result = evaluate(problem, 10 / (s + 10))
    >>> round(result.robustness_norm, 6)
    0.045455
    """
    if not isinstance(problem, StackedProblem):
        return _evaluate_other(problem, q_filter, tolerance, max_iterations)
    return _evaluate_stacked(problem, q_filter, tolerance, max_iterations, peaks=True)


def _evaluate_stacked(problem: StackedProblem, q_filter: object, tolerance: float,
                      max_iterations: int, peaks: bool) -> Evaluation:
    """:func:`evaluate` on a stacked problem; ``peaks`` False skips ||Q|| and ||1 - Q||.

    The two peaks are reported figures only: gamma, the two row norms, the binding
    frequency and the cross-check do not use them.  The searches' candidates
    (:func:`candidate_gamma`) skip them (``sensitivity_peak`` and ``q_peak`` are then
    nan): two of the five to ten H-infinity norms of an evaluation.
    """
    coefficients = as_filter_coefficients(q_filter)
    n, k, q = coefficients.order, coefficients.relative_degree, coefficients.internal_model_order
    weight_label, row_label = problem.WEIGHT_LABELS[1], problem.ROW_LABELS[1]
    if problem.robustness.excess > k:
        raise InvalidStructureError(
            f"{weight_label} grows like s^{problem.robustness.excess} but the Q-filter has "
            f"relative degree {k}: {row_label} is improper and ||{row_label}||_inf is infinite"
        )
    poles = coefficients.poles()
    abscissa = float(np.max(poles.real))
    stable = bool(abscissa < 0.0)
    found = dict(order=n, relative_degree=k, internal_model_order=q)
    if not stable:
        return Evaluation(
            gamma=0.0, gamma_upper=0.0, robustness_norm=math.inf,
            robustness_peak_frequency=None, performance_norm=math.inf,
            performance_peak_frequency=None, binding_frequency=None,
            sensitivity_peak=math.inf, q_peak=math.inf, stable=False,
            spectral_abscissa=abscissa, feasible=False, exact=not problem.is_frequency_data,
            message=f"Q is unstable (pole with real part {abscissa:.6g})", **found,
        )
    if problem.is_frequency_data:
        return _evaluate_on_data(problem, coefficients, abscissa, found)

    j0 = _sensitivity_zeros(coefficients)
    performance_weight = problem.performance
    robustness_weight = problem.robustness
    assert isinstance(performance_weight, RationalWeight)
    assert isinstance(robustness_weight, RationalWeight)
    w0 = coefficients.frequency_scale
    q_norm = hinf_norm(coefficients.q_realization(w0)).value if peaks else math.nan
    sensitivity_norm = hinf_norm(coefficients.sensitivity_realization(w0, 0)).value \
        if peaks else math.nan

    # the rows' parts are realised once: each row, and the column of the stacked norms
    denominator = polynomial.scale_variable(coefficients.denominator, w0)
    robustness_parts = _robustness_parts(problem, coefficients, w0)
    offset = _offset_realization(problem, w0)
    robustness_row = _row(robustness_parts, denominator, offset)
    robustness = hinf_norm(robustness_row)
    robustness_peak = robustness.peak_frequency * w0
    r = performance_weight.integrators
    common = dict(
        robustness_norm=robustness.value, robustness_peak_frequency=robustness_peak,
        sensitivity_peak=sensitivity_norm, q_peak=q_norm, stable=True,
        spectral_abscissa=abscissa, exact=True, **found,
    )
    if r > j0:
        return Evaluation(
            gamma=0.0, gamma_upper=0.0, performance_norm=math.inf,
            performance_peak_frequency=0.0, binding_frequency=0.0, feasible=False,
            message=(f"{problem.WEIGHT_LABELS[0]} has {r} integrators but 1 - Q has only "
                     f"{j0} zeros at s = 0: {problem.ROW_LABELS[0]} is unbounded"),
            **common,
        )
    performance_parts = _performance_parts(performance_weight, coefficients, w0, j0)
    performance_row = _row(performance_parts, denominator)
    performance = hinf_norm(performance_row)
    performance_peak = performance.peak_frequency * w0
    if robustness.value >= 1.0:
        return Evaluation(
            gamma=0.0, gamma_upper=0.0, performance_norm=performance.value,
            performance_peak_frequency=performance_peak, binding_frequency=robustness_peak,
            feasible=False,
            message=(f"||{row_label}||_inf = {robustness.value:.6g} >= 1: no gamma "
                     f"satisfies {problem.EQUATION}"),
            **common,
        )
    # the rows' peaks join the samples: gamma often binds in a narrow valley next to
    # the peak of |W_TD Q| (1 - |B|^2 small), between the grid's samples
    samples = _pointwise_samples(problem, coefficients, poles,
                                 (robustness_peak, performance_peak))
    bound = None if samples is None else _refined_grid_gamma(problem, coefficients, *samples)
    lower, upper, binding = _gamma_bracket(
        problem, coefficients, performance_row, robustness_row,
        _column(performance_parts, robustness_parts, denominator, offset), w0,
        performance.value, performance.peak_frequency, robustness.value,
        tolerance, max_iterations, bound, samples,
    )
    if samples is not None:
        _cross_check(problem, poles, samples, bound, robustness.value, performance.value, lower)
    # gamma is the certified lower end; a bracket narrower than the printed digits
    # (the chords stop at the norm's accuracy) is no news for the reader
    message = "" if upper - lower <= max(tolerance, BRACKET_NOTE_THRESHOLD) * upper else (
        f"gamma certified within [{lower:.6g}, {upper:.6g}] (relative width "
        f"{(upper - lower) / upper:.2g}); gamma is the lower end"
    )
    return Evaluation(
        gamma=lower, gamma_upper=upper, performance_norm=performance.value,
        performance_peak_frequency=performance_peak, binding_frequency=binding,
        feasible=lower > 0.0, message=message, **common,
    )


def _pointwise_samples(problem: StackedProblem, coefficients: FilterCoefficients,
                       poles: NDArray[np.complex128], extra: tuple[float, ...] = ()
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
    """(omega, |A|, |B|): the rows evaluated exactly (:func:`stacked_responses`) at 0,
    at every weight corner and filter pole magnitude, at the ``extra`` frequencies
    (finite positive ones; the rows' peak frequencies) and on a log grid a decade
    beyond the corners and poles; None when there is nothing finite to sample."""
    corners = [weight.corner_frequencies for weight in problem._weights()]
    marks = np.concatenate(corners + [np.abs(poles)])
    marks = marks[np.isfinite(marks) & (marks > 0.0)]
    if marks.size == 0:
        return None
    low, high = math.log10(marks.min()) - 1.0, math.log10(marks.max()) + 1.0
    grid = np.logspace(low, high, int(CROSS_CHECK_SAMPLES_PER_DECADE * (high - low)) + 2)
    added = np.asarray(extra, dtype=float)
    added = added[np.isfinite(added) & (added > 0.0)]
    omega = np.unique(np.concatenate([[0.0], marks, grid, added]))
    with np.errstate(all="ignore"):
        rows = stacked_responses(problem, coefficients, omega)
    a, b = np.abs(rows[0]), np.abs(rows[1])
    keep = np.isfinite(a) & np.isfinite(b)
    if not np.any(keep):
        return None
    return omega[keep], a[keep], b[keep]


def _cross_check(problem: StackedProblem, poles: NDArray[np.complex128],
                 samples: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
                 bound: tuple[float, float], robustness: float, performance: float,
                 gamma: float) -> None:
    """Raise SolverError if the Hamiltonian figures contradict exact pointwise values.

    ``samples`` are the rows at the frequencies of :func:`_pointwise_samples`, and
    ``bound`` the smallest pointwise gamma of (29) near them
    (:func:`_refined_grid_gamma`, which bounds the true gamma from above).  A norm
    below a value its row attains, or a certified gamma above that bound, can only
    come from a failed norm computation on an ill-conditioned realisation; it is an
    error, never a reported figure (no unverified claims).  Measured cost: 1.0 ms of
    a 25 ms evaluation (two-inertia joint, n = 6, machine under load): 4 %.
    """
    omega, a, b = samples
    contradictions = []
    for label, values, norm in ((problem.ROW_LABELS[1], b, robustness),
                                (problem.ROW_LABELS[0], a, performance)):
        index = int(np.argmax(values))
        if values[index] > norm * (1.0 + CROSS_CHECK_SLACK):
            contradictions.append(f"|{label}| = {values[index]:.10g} at {omega[index]:.6g} rad/s "
                                  f"exceeds its computed norm {norm:.10g}")
    value, where = bound
    if gamma > 0.0 and gamma > value * (1.0 + CROSS_CHECK_SLACK):
        contradictions.append(f"the certified gamma {gamma:.10g} exceeds {value:.10g}, the "
                              f"gamma of {problem.EQUATION} at {where:.6g} rad/s")
    if contradictions:
        spread = np.abs(poles)
        raise SolverError(
            "the evaluation is inconsistent: " + "; ".join(contradictions)
            + f"; the norm computation failed on an ill-conditioned realisation (filter poles "
            f"from {spread.min():.3g} to {spread.max():.3g} rad/s): this filter cannot be "
            f"verified in double precision; {_UNVERIFIABLE_REMEDY}"
        )


def _refined_grid_gamma(problem: StackedProblem, coefficients: FilterCoefficients,
                        omega: NDArray[np.float64], a: NDArray[np.float64],
                        b: NDArray[np.float64]) -> tuple[float, float]:
    """The smallest pointwise gamma of (29) near the sampled local minima, and where.

    Every sampled local minimum within ``CROSS_CHECK_BASIN`` of the best (at most
    ``CROSS_CHECK_REFINEMENTS`` of them, best first) is sampled finely between its
    neighbours, and each basin's best fine sample is refined by zooming in on it
    (vectorised samples, no scalar search, all basins in one call per stage): the
    pointwise gamma can have several basins of nearly equal depth, and the sampled
    best need not lie in the deepest (measured: an 8-fold pole at 9.12e-5 rad/s,
    sampled best 0.0019152 at 5.3e-5 rad/s, true minimum 0.0019037 at 9.67e-5
    rad/s).  Every pointwise value bounds the true gamma from above.
    """
    bound, index = grid_gamma(a, b)
    where = float(omega[index])
    if bound <= 0.0 or omega.size < 3:
        return bound, where
    values = _pointwise_gammas(a, b)
    values = np.where(np.isfinite(values), values, np.inf)
    inner = np.flatnonzero((values[1:-1] <= values[:-2]) & (values[1:-1] <= values[2:])) + 1
    inner = inner[values[inner] <= bound * (1.0 + CROSS_CHECK_BASIN)]
    inner = inner[np.argsort(values[inner])][:CROSS_CHECK_REFINEMENTS]
    if inner.size == 0:
        return bound, where

    def pointwise(frequencies: NDArray[np.float64]) -> NDArray[np.float64]:
        with np.errstate(all="ignore"):
            rows = stacked_responses(problem, coefficients, frequencies)
            found = _pointwise_gammas(np.abs(rows[0]), np.abs(rows[1]))
        return np.where(np.isfinite(found), found, np.inf)

    # one vectorised fine sampling of every basin (between the neighbours of its
    # sampled minimum; omega[0] = 0 is replaced by a decade below), then zoom stages
    # around each basin's best fine sample (all basins in one call per stage: the
    # deepest basin need not hold the best fine sample, measured on a valley 1 %
    # wide beside the peak of |W_TD Q|)
    lows = np.where(omega[inner - 1] > 0.0, omega[inner - 1], omega[inner] / 10.0)
    highs = omega[inner + 1]
    points = CROSS_CHECK_BASIN_POINTS
    steps = np.linspace(0.0, 1.0, points)
    fine = 10.0 ** (np.log10(lows)[:, None] + np.outer(np.log10(highs) - np.log10(lows), steps))
    fine_values = pointwise(fine.ravel()).reshape(fine.shape)
    best = int(np.argmin(fine_values))
    if fine_values.flat[best] < bound:
        bound, where = float(fine_values.flat[best]), float(fine.flat[best])
    basins = np.arange(inner.size)
    centre = np.log10(fine[basins, np.argmin(fine_values, axis=1)])
    span = np.log10(highs / lows) / (points - 1)
    offsets = np.linspace(-1.0, 1.0, points)
    for _ in range(CROSS_CHECK_ZOOMS):
        zoom = 10.0 ** (centre[:, None] + span[:, None] * offsets)
        zoom_values = pointwise(zoom.ravel()).reshape(zoom.shape)
        best = int(np.argmin(zoom_values))
        if zoom_values.flat[best] < bound:
            bound, where = float(zoom_values.flat[best]), float(zoom.flat[best])
        centre = np.log10(zoom[basins, np.argmin(zoom_values, axis=1)])
        span = 2.0 * span / (points - 1)
    return bound, where


def _evaluate_other(problem: object, q_filter: object, tolerance: float,
                    max_iterations: int) -> Any:
    """Evaluate a problem that is not a :class:`StackedProblem` with its registered
    evaluator: the closed loop (20), or a sampled problem (29) on the unit circle."""
    for problem_type, evaluator in _EVALUATORS.items():
        if isinstance(problem, problem_type):
            return evaluator(problem, q_filter, tolerance=tolerance, max_iterations=max_iterations)
    raise TypeError(
        "problem must be an InnerLoopProblem, a ClosedLoopProblem, a "
        f"qconvex.sampled.SampledProblem or another StackedProblem, got {type(problem).__name__}"
    )


def _robustness_parts(problem: StackedProblem, coefficients: FilterCoefficients, w0: float
                      ) -> tuple[Realization, NDArray[np.float64]]:
    """(W_B (s' + 1)^-e, the numerator M (s' + 1)^e in s'): the two parts of the row W_B Q
    in s' = s / w0, W_B possibly improper by e <= k: W_B gets e = max(excess, 0) poles at
    s' = -1 and Q's numerator the matching factor (s' + 1)^e."""
    weight = problem.robustness
    assert isinstance(weight, RationalWeight)
    extra = max(weight.excess, 0)
    numerator = np.convolve(polynomial.scale_variable(coefficients.numerator, w0),
                            _binomial_row(extra))
    return weight.realization(w0, extra_poles=extra), numerator


def _offset_realization(problem: StackedProblem, w0: float) -> Realization | None:
    """The constant row part c of W_B Q + c (proper) in s', or None."""
    offset = problem.robustness_offset
    if offset is None:
        return None
    assert isinstance(offset, RationalWeight) and offset.excess <= 0
    return offset.realization(w0)


def _performance_parts(weight: RationalWeight, coefficients: FilterCoefficients, w0: float,
                       j0: int) -> tuple[Realization, NDArray[np.float64]]:
    """(W_C s^j0 made proper, the numerator R (s' + 1)^e in s'): the two parts of the
    row W_C (1 - Q) in s' = s / w0, with 1 - Q = s^j0 R(s) / N(s).

    The j0 zeros of 1 - Q at s = 0 are handed to the weight, W_C(s) s^j0 (its r
    integrators cancelled exactly), and the cascade pairs them with the weight's
    slowest poles; the filter part is the proper R / N.  Realising W_C alone and
    multiplying by s^(j0 - r) R / N instead loses the weight's low-frequency gain:
    for the regularised weight (8), (w_c / (s + lambda))^(q+1) with lambda small,
    the poles at -lambda and the zeros at 0 sit in different blocks and the series
    realisation was wrong by orders of magnitude (q = 2, lambda = 1e-3 w_c / 10^4).
    When W_C s^j0 is improper (a biproper W_C with integrators) it gets e poles at
    s' = -1 and R / N the factor (s' + 1)^e, as the W_TD Q row does.
    """
    weight_part, extra = weight.power_realization(w0, j0)
    reduced = polynomial.scale_variable(coefficients.sensitivity_numerator()[j0:], w0)
    return weight_part, np.convolve(reduced, _binomial_row(extra))


def _row(parts: tuple[Realization, NDArray[np.float64]], denominator: NDArray[np.float64],
         offset: Realization | None = None) -> Realization:
    """One row from its parts: the weight part, then numerator / denominator in
    companion form, and ``offset`` in parallel."""
    weight_part, numerator = parts
    row = series([weight_part, companion(numerator, denominator)])
    return row if offset is None else parallel(row, offset)


def _column(performance: tuple[Realization, NDArray[np.float64]],
            robustness: tuple[Realization, NDArray[np.float64]], denominator: NDArray[np.float64],
            offset: Realization | None = None) -> Realization:
    """The column [W_A (1 - Q); W_B Q + c] from the rows' parts with the filter's states
    shared: the two numerators over the denominator as one companion form with two
    outputs, each followed by its weight part, and ``offset`` in parallel on the second.

    The same transfer matrix as stacking the two rows, with n states fewer (the
    denominator N is realised once): measured on the 60 benchmark evaluations of (29),
    16.8 against 11.3 states and 2.66 against 1.67 ms per stacked norm.
    """
    column = companion_outputs([performance[1], robustness[1]], denominator)
    joint = weighted_outputs(column, [performance[0], robustness[0]])
    return joint if offset is None else add_to_output(joint, offset, 1)


def _binomial_row(power: int) -> NDArray[np.float64]:
    """Ascending coefficients of (s + 1)^power."""
    return np.array([math.comb(power, i) for i in range(power + 1)], dtype=float)


def _row_values(
    problem: StackedProblem,
    coefficients: FilterCoefficients,
    performance_row: Realization,
    robustness_row: Realization,
    w0: float,
    frequency_scaled: float,
) -> tuple[float, float]:
    """|A(jw)| and |B(jw)| at a scaled frequency (w = inf uses the feedthrough)."""
    if math.isinf(frequency_scaled):
        return float(abs(performance_row.d[0, 0])), float(abs(robustness_row.d[0, 0]))
    omega = np.array([frequency_scaled * w0])
    a, b = stacked_responses(problem, coefficients, omega)
    return float(abs(a[0])), float(abs(b[0]))


def _gamma_bracket(
    problem: StackedProblem,
    coefficients: FilterCoefficients,
    performance_row: Realization,
    robustness_row: Realization,
    stacked_rows: Realization,
    w0: float,
    performance_norm: float,
    performance_peak_scaled: float,
    robustness_norm: float,
    tolerance: float,
    max_iterations: int,
    pointwise: tuple[float, float] | None = None,
    samples: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> tuple[float, float, float]:
    """Bracket u* = gamma*^2 by Newton steps from above and chords from below.

    ``stacked_rows`` realises the column [A; B] of the two rows
    (:func:`_column`); its first output is scaled by sqrt(u) for each
    stacked norm.

    ``pointwise`` = (gamma, frequency in rad/s): a pointwise value of the gamma of
    (29) (:func:`_refined_grid_gamma`), an upper bound on gamma* from which the
    Newton steps start.  The first norm is taken just below it, by
    ``PROBE_SAFETY * NORM_EXCESS`` over the slope 1 - |B|^2 of f at the pointwise
    binding frequency: where the bound is the minimum, f(u) <= 1 holds there with
    the norm's error and this one norm closes the bracket; where that margin is
    wider than the tolerance (a flat f) the first norm is at the bound itself
    (measured on 60 fixed-pole SOCP filters of the built-in cases, with the rows'
    peaks among the samples: 321 norms against 366, reported gammas within
    [-1.4e-9, 6.9e-9] of the bracket started at the bound).  When
    ||B|| is close to 1 the chord is weak (its lower end lies about
    (f(u) - 1) / (1 - f(0)) below u); after the Newton steps, one probe just below
    the upper bound, where f(u) <= 1 is predicted from the slope of f at the
    binding frequency, raises the lower end (and closes the bracket when the norm's
    accuracy allows it).
    ``samples`` = (omega, |A|, |B|) of :func:`_pointwise_samples`: every stacked norm
    is checked against the gains it attains there (a norm below one of them is a
    failed norm computation, :class:`SolverError`): started at the pointwise bound, a
    norm too low would otherwise certify the bound itself.

    Returns (gamma_lower, gamma_upper, binding frequency in rad/s).
    """
    f0 = robustness_norm**2
    _, b = _row_values(problem, coefficients, performance_row, robustness_row, w0,
                       performance_peak_scaled)
    u_upper = (1.0 - b**2) / performance_norm**2
    u_lower = 0.0
    binding = performance_peak_scaled
    u = u_upper
    if pointwise is not None and 0.0 < pointwise[0] and pointwise[0] ** 2 <= u_upper:
        u_upper, binding = pointwise[0] ** 2, pointwise[1] / w0
        # the first norm just below the pointwise bound, where f(u) <= 1 is expected
        # to hold with the norm's error (f rises with slope 1 - |B|^2 at the binding
        # frequency): when the bound is the minimum, this one norm closes the bracket
        _, b_pointwise = _row_values(problem, coefficients, performance_row, robustness_row,
                                     w0, binding)
        eps = _probe_margin(NORM_EXCESS, 1.0 - b_pointwise**2)
        # only where that closes the bracket: a flatter f is better bracketed by the
        # chord and the probe, whose margin uses the norm's measured excess
        u = u_upper * (1.0 - eps) if eps <= 2.0 * tolerance else u_upper
    # AB13DD's norm is accurate to a relative NORM_TOLERANCE; inflate f(u) by that
    # much before using it in the (certified) chord bound.
    inflate = (1.0 + 2.0 * NORM_TOLERANCE) ** 2
    probed = False
    for _ in range(max_iterations):
        stacked = stacked_rows.scale_outputs([math.sqrt(u), 1.0])
        result = hinf_norm(stacked)
        if samples is not None:
            _check_stacked_norm(problem, u, result.value, samples)
        f = result.value**2 * inflate
        if f <= 1.0:
            u_lower = max(u_lower, u)
        else:
            u_lower = max(u_lower, u * (1.0 - f0) / (f - f0))
        if u_upper - u_lower <= 2.0 * tolerance * u_upper or probed:
            break
        a, b = _row_values(problem, coefficients, performance_row, robustness_row, w0,
                           result.peak_frequency)
        candidate = (1.0 - b**2) / a**2 if a > 0 else math.inf
        if candidate < u_upper * (1.0 - NEWTON_PROGRESS * tolerance):
            u = u_upper = candidate
            binding = result.peak_frequency
            continue
        u_upper = min(u_upper, candidate)
        # Newton has converged and the chord is weak (1 - f0 small): one probe at
        # u_upper (1 - eps), eps chosen from the local slope 1 - |B|^2 of f at the
        # binding frequency so that f(u) <= 1 holds there, when that lower end would
        # be higher than the chord's; then the bracket is reported
        eps = _probe_margin(f - 1.0, 1.0 - b**2)
        if not (0.0 < eps < 1.0 and u_upper * (1.0 - eps) > u_lower):
            break
        u, probed = u_upper * (1.0 - eps), True
    return math.sqrt(u_lower), math.sqrt(u_upper), binding * w0


def _probe_margin(excess: float, slope: float) -> float:
    """The relative distance below an upper bound on u* at which f(u) <= 1 holds with
    a computed f that may exceed its true value by ``excess``: ``PROBE_SAFETY`` times
    the excess over ``slope`` = 1 - |B|^2 at the binding frequency (the slope of f in
    u, relative to u); inf where the slope is not positive."""
    return PROBE_SAFETY * excess / slope if slope > 0.0 else math.inf


def _check_stacked_norm(problem: StackedProblem, u: float, value: float,
                        samples: tuple[NDArray[np.float64], NDArray[np.float64],
                                       NDArray[np.float64]]) -> None:
    """Raise SolverError if ||[sqrt(u) A; B]||_inf = ``value`` is below a gain that
    the stacked rows attain at a sampled frequency (see :func:`_gamma_bracket`)."""
    omega, a, b = samples
    gains = np.sqrt(u * a**2 + b**2)
    index = int(np.argmax(gains))
    if gains[index] > value * (1.0 + CROSS_CHECK_SLACK):
        raise SolverError(
            f"the evaluation is inconsistent: the stacked rows of {problem.EQUATION} at "
            f"gamma = {math.sqrt(u):.10g} reach {gains[index]:.10g} at {omega[index]:.6g} "
            f"rad/s, above their computed norm {value:.10g}; the norm computation failed "
            "on an ill-conditioned realisation: this filter cannot be verified in double "
            f"precision; {_UNVERIFIABLE_REMEDY}"
        )


def _evaluate_on_data(
    problem: StackedProblem,
    coefficients: FilterCoefficients,
    abscissa: float,
    found: dict,
) -> Evaluation:
    """Evaluation at the data frequencies of frequency-response weights."""
    omega = problem.data_frequencies()
    performance, robustness = stacked_responses(problem, coefficients, omega)
    a, b = np.abs(performance), np.abs(robustness)
    gamma, index = grid_gamma(a, b)
    q_values = np.abs(coefficients.response(omega))
    s_values = np.abs(coefficients.sensitivity_response(omega))
    feasible = gamma > 0.0
    return Evaluation(
        gamma=gamma, gamma_upper=gamma,
        robustness_norm=float(b.max()), robustness_peak_frequency=float(omega[np.argmax(b)]),
        performance_norm=float(a.max()), performance_peak_frequency=float(omega[np.argmax(a)]),
        binding_frequency=float(omega[index]), sensitivity_peak=float(s_values.max()),
        q_peak=float(q_values.max()), stable=True, spectral_abscissa=abscissa,
        feasible=feasible, exact=False,
        message=("evaluated only at the weights' data frequencies"
                 + ("" if feasible else "; |W_TD Q| >= 1 at a data frequency")),
        **found,
    )

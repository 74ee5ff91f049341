"""The certificate: margin(w) >= mu proven on the whole axis by interval bisection.

Frequencies up to a split frequency (the geometric mean of the extreme corner
frequencies) are handled in the chart t = w, the rest in the chart t = 1/w; both
cover a closed interval [0, t_max], so w = 0 and w -> infinity are proven too.  On
each interval the margin is bounded from below by the larger of the natural
enclosure and the mean-value form (the package notes); intervals neither proven nor
violated are bisected up to a depth, an interval budget and a time limit
(:func:`certify`).  The smallest sampled margins are polished by a bounded local
search, so a failed certificate reports the worst frequency found.

This module is one algorithm (the partition, the bisection and the search for the
worst point share their intervals and bounds) and reads best whole.

References
----------
.. [1] R. E. Moore, R. B. Kearfott and M. J. Cloud, *Introduction to Interval
   Analysis*, SIAM, 2009, ch. 6 (mean-value form).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from enum import Enum

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from ..formatting import frequency_text
from ..limits import check_time_limit
from .charts import Chart, FloatArray
from .inequality import MagnitudeInequality, margin_values

__all__ = ["MagnitudeCertificate", "CertificateStatus", "certify", "DEFAULT_MAX_DEPTH",
           "DEFAULT_MAX_INTERVALS", "DEFAULT_TIME_LIMIT", "ROUNDING_SLACK", "FACTORISATION_SAFETY"]


#: Relative slack on every enclosure for floating-point rounding (a few hundred
#: rounding errors of products of up to a few hundred factors).
ROUNDING_SLACK = 1e-12


#: Multiplier of the measured factored-versus-coefficient discrepancy added to the slack.
FACTORISATION_SAFETY = 10.0


#: Default bisection depth (a depth-60 interval is 2^-60 of its initial width).
DEFAULT_MAX_DEPTH = 60


#: Default bound on the number of intervals examined.
DEFAULT_MAX_INTERVALS = 200_000


#: Default time limit of one certificate (seconds).
DEFAULT_TIME_LIMIT = 30.0


#: Initial log-spaced intervals per decade between the corner frequencies.
INITIAL_INTERVALS_PER_DECADE = 8


#: The initial partition extends this many decades beyond the extreme corners.
OUTER_DECADES = 3.0


#: An interval [0, t] touching w = 0 or w = inf is split at t / ZERO_SPLIT_RATIO.
ZERO_SPLIT_RATIO = 16.0


#: A geometric bisection is used while t2 / t1 exceeds this ratio, else arithmetic.
GEOMETRIC_SPLIT_RATIO = 2.0


#: Function evaluations of the local search that polishes the worst margin found.
POLISH_EVALUATIONS = 80


#: Bisection levels still run after the first counterexample (to find others), before
#: the search stops: near a crossing margin(w) = mu the proven side needs ever
#: finer intervals, so refining to the depth limit there would be wasted work.
LEVELS_AFTER_VIOLATION = 6


#: Times the polishing bracket may move when the minimum lies at its edge.
POLISH_EXTENSIONS = 8


#: A polished minimum this close to its bracket's edge (relative) moves the bracket.
POLISH_EDGE = 1e-3


#: Number of the smallest sampled margins that are polished.
POLISHED_CANDIDATES = 3


class CertificateStatus(str, Enum):
    """Outcome of :func:`certify`."""

    #: margin(w) > mu proven on every interval of a partition of [0, inf].
    PROVEN = "proven"
    #: A frequency with margin(w) <= mu was found: the inequality is false.
    VIOLATED = "violated"
    #: Neither: a depth, interval or time limit stopped the bisection first.
    UNDECIDED = "undecided"


@dataclass(frozen=True, repr=False)
class MagnitudeCertificate:
    """The result of :func:`certify`: a proof (or refutation) of (*) on [0, inf].

    Attributes
    ----------
    proven : bool
        True iff margin(w) > ``required_margin`` holds for every w >= 0 (limits included).
    status : CertificateStatus
        PROVEN, VIOLATED (a counterexample was found) or UNDECIDED (limits reached).
    required_margin : float
        mu of (*).
    worst_margin : float
        Smallest margin(w) found at an evaluated frequency (an attained value, so an
        upper bound on the true infimum; refined by a local search).
    worst_frequency : float
        Where it was found (rad/s; ``inf`` is the limit w -> infinity).
    margin_lower_bound : float
        Certified: margin(w) >= this for every w (the minimum of the interval bounds).
    intervals : int
        Number of intervals of the final partition of [0, inf].
    evaluations : int
        Number of interval enclosures computed.
    unproven_intervals : tuple of (float, float)
        Frequency intervals (rad/s, merged) on which the bound was not proven.
    depth : int
        Deepest bisection level reached.
    slack : float
        Relative inflation of every enclosure (rounding plus measured factorisation error).
    elapsed : float
        Seconds spent.
    description : str
        The inequality's description.
    message : str
        Why it is not proven, or empty.
    """

    proven: bool
    status: CertificateStatus
    required_margin: float
    worst_margin: float
    worst_frequency: float
    margin_lower_bound: float
    intervals: int
    evaluations: int
    unproven_intervals: tuple
    depth: int
    slack: float
    elapsed: float
    description: str = ""
    message: str = ""

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("inequality", self.description or "-"),
            ("status", self.status.value),
            ("required margin", f"{self.required_margin:.6g}"),
            ("worst margin found", f"{self.worst_margin:.6g} at {frequency_text(self.worst_frequency)}"),
            ("certified lower bound", f"{self.margin_lower_bound:.6g}"),
            ("intervals / enclosures", f"{self.intervals} / {self.evaluations}"),
            ("unproven intervals", str(len(self.unproven_intervals))),
            ("depth, slack, time", f"{self.depth}, {self.slack:.2g}, {self.elapsed:.3g} s"),
        ]
        if self.message:
            rows.append(("message", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"MagnitudeCertificate(status={self.status.value!r}, worst_margin="
                f"{self.worst_margin:.6g} at {frequency_text(self.worst_frequency)}, "
                f"intervals={self.intervals})")

    def __str__(self) -> str:
        return self.summary()


def _interval_product(
    x_lo: FloatArray, x_hi: FloatArray, y_lo: FloatArray, y_hi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """[x] * [y] elementwise (NaN where an infinity meets a zero)."""
    products = np.stack([x_lo * y_lo, x_lo * y_hi, x_hi * y_lo, x_hi * y_hi])
    return np.min(products, axis=0), np.max(products, axis=0)


@dataclass(frozen=True)
class _Bounds:
    lower: FloatArray      # certified lower bound of margin on each interval
    sample: FloatArray     # margin at the sample point
    centre: FloatArray     # the sample point (chart variable)


def _bound_intervals(charts: list[Chart], t1: FloatArray, t2: FloatArray, slack: float) -> _Bounds:
    """Lower bounds of margin over [t1, t2] (natural and mean-value forms) and centre samples."""
    main, offsets = charts[0], charts[1:]
    up, down = 1.0 + slack, 1.0 - slack
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        la_lo, la_hi = main.log_range(t1, t2)
        a_lo, a_hi = np.exp(la_lo) * down, np.exp(la_hi) * up
        b_ranges = [chart.log_range(t1, t2) for chart in offsets]
        b_lo = [np.exp(lo) * down for lo, _ in b_ranges]
        b_hi = [np.exp(hi) * up for _, hi in b_ranges]
        sum_lo = np.sum(b_lo, axis=0) if offsets else np.zeros(t1.shape)
        sum_hi = np.sum(b_hi, axis=0) if offsets else np.zeros(t1.shape)
        numerator_lo = 1.0 - sum_hi
        natural = np.where(numerator_lo >= 0, numerator_lo / a_hi, numerator_lo / a_lo) - 1.0
        natural = np.where(np.isnan(natural), -np.inf, natural)

        centre = 0.5 * (t1 + t2)
        a_c = np.exp(main.log_value(centre))
        b_c = [np.exp(chart.log_value(centre)) for chart in offsets]
        sum_c = np.sum(b_c, axis=0) if offsets else np.zeros(t1.shape)
        sample = (1.0 - sum_c) / a_c - 1.0
        numerator_c = 1.0 - sum_c * up
        sample_lo = np.where(numerator_c >= 0, numerator_c / (a_c * up), numerator_c / (a_c * down)) - 1.0

        lower = natural
        usable = (t1 > 0) & (a_lo > 0) & np.isfinite(a_hi)
        if np.any(usable):
            index = np.flatnonzero(usable)
            s1, s2 = t1[index], t2[index]
            da_lo, da_hi = main.log_derivative_range(s1, s2)
            x_lo, x_hi = _interval_product(1.0 - sum_hi[index], 1.0 - sum_lo[index], da_lo, da_hi)
            for chart, lo_i, hi_i in zip(offsets, b_lo, b_hi):
                db_lo, db_hi = chart.log_derivative_range(s1, s2)
                p_lo, p_hi = _interval_product(lo_i[index], hi_i[index], db_lo, db_hi)
                x_lo, x_hi = x_lo + p_lo, x_hi + p_hi
            d_lo, d_hi = _interval_product(x_lo, x_hi, 1.0 / a_hi[index], 1.0 / a_lo[index])
            slope = np.maximum(np.abs(d_lo), np.abs(d_hi)) * up
            mean_value = sample_lo[index] - slope * 0.5 * (s2 - s1)
            mean_value = np.where(np.isfinite(mean_value), mean_value, -np.inf)
            lower = lower.copy()
            lower[index] = np.maximum(lower[index], mean_value)
    return _Bounds(lower, sample, centre)


def _initial_partition(charts: list[Chart], t_max: float) -> FloatArray:
    """Breakpoints 0 < t_0 < ... < t_max: log-spaced over the corners, plus resonances."""
    corners = np.concatenate([np.abs(chart.points) for chart in charts])
    peaks = np.concatenate([chart.points.real for chart in charts])
    corners = corners[(corners > 0) & (corners < t_max)]
    low = (corners.min() if corners.size else t_max) / 10.0**OUTER_DECADES
    decades = math.log10(t_max / low)
    count = max(2, int(math.ceil(decades * INITIAL_INTERVALS_PER_DECADE)) + 1)
    points = np.logspace(math.log10(low), math.log10(t_max), count)
    points[-1] = t_max
    peaks = peaks[(peaks > low) & (peaks < t_max)]
    return np.unique(np.concatenate([[0.0], points, peaks]))


def _slack(inequality: MagnitudeInequality, rounding_slack: float) -> float:
    """Relative inflation: rounding plus the factorisation errors of all terms."""
    error = sum(term.log_error for term in inequality.terms)
    # a log-error e is a relative error of exp(e) - 1
    return rounding_slack + FACTORISATION_SAFETY * math.expm1(error)


def _check_limits(margin: float, max_depth: int, max_intervals: int, rounding_slack: float) -> None:
    if not (math.isfinite(margin) and margin > -1.0):
        raise ValueError(f"margin must be finite and > -1, got {margin!r}")
    for name, value, minimum in (("max_depth", max_depth, 0), ("max_intervals", max_intervals, 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if not (math.isfinite(rounding_slack) and 0 <= rounding_slack < 1e-3):
        raise ValueError(f"rounding_slack must be in [0, 1e-3), got {rounding_slack!r}")


def certify(
    inequality: MagnitudeInequality,
    margin: float = 0.0,
    *,
    max_depth: int = DEFAULT_MAX_DEPTH,
    max_intervals: int = DEFAULT_MAX_INTERVALS,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    rounding_slack: float = ROUNDING_SLACK,
) -> MagnitudeCertificate:
    """Prove or refute margin(w) > ``margin`` for every w in [0, inf] (normal form (*)).

    Parameters
    ----------
    inequality : MagnitudeInequality
        The terms A, B_i of margin(w) = (1 - sum |B_i|) / |A| - 1.
    margin : float, optional
        mu, the required margin (0: the plain strict inequality).
    max_depth : int, optional
        Maximum number of bisections of an initial interval.
    max_intervals : int, optional
        Maximum number of interval enclosures.
    time_limit : float or None, optional
        Seconds (checked between bisection levels).
    rounding_slack : float, optional
        Relative inflation of the enclosures for floating-point rounding.

    Returns
    -------
    MagnitudeCertificate
        ``proven`` is True only if every interval of a partition of [0, inf] has a
        certified lower bound above ``margin``.

    Raises
    ------
    ValueError
        For an invalid margin, limit or slack.

    See Also
    --------
    qconvex.magnitude_bounds.norm_inequality, qconvex.magnitude_bounds.upper_bound_inequality : inequalities to certify.

    Notes
    -----
    See the module docstring: natural and mean-value enclosures of (*) on intervals
    of the charts t = w on [0, w_s] and t = 1/w on [0, 1/w_s], adaptive bisection of
    the intervals that are neither proven (lower bound > mu) nor refuted (the margin
    at the interval's centre is <= mu).  The worst sampled margin is polished by a
    bounded scalar search around the smallest samples.

    Examples
    --------
    >>> import control
    >>> from qconvex.magnitude_bounds import FactoredMagnitude, norm_inequality
    >>> G = FactoredMagnitude.from_system(control.tf([100], [1, 2, 100]))   # peak 5.03
    >>> certify(norm_inequality(G.scaled(0.19))).proven    # 0.19 * 5.03 < 1
    True
    >>> certify(norm_inequality(G.scaled(0.2))).status.value
    'violated'
    """
    _check_limits(margin, max_depth, max_intervals, rounding_slack)
    time_limit = check_time_limit(time_limit)
    start = time.perf_counter()
    slack = _slack(inequality, rounding_slack)
    split = inequality.split_frequency()
    charts = ([t.low_chart() for t in inequality.terms], [t.high_chart() for t in inequality.terms])
    t_max = (split, 1.0 / split)

    # pending leaves: chart id, t1, t2, depth
    ids, lows, highs = [], [], []
    for chart_id in (0, 1):
        breakpoints = _initial_partition(charts[chart_id], t_max[chart_id])
        ids.append(np.full(breakpoints.size - 1, chart_id))
        lows.append(breakpoints[:-1])
        highs.append(breakpoints[1:])
    chart_of = np.concatenate(ids)
    t1 = np.concatenate(lows)
    t2 = np.concatenate(highs)
    depth = np.zeros(t1.size, dtype=int)

    final: list[tuple[NDArray, FloatArray, FloatArray, FloatArray, NDArray]] = []  # id, t1, t2, lower, proven
    samples: list[tuple[NDArray, FloatArray, FloatArray, FloatArray, FloatArray]] = []  # id, t, value, t1, t2
    evaluations = 0
    deepest = 0
    level = 0
    violation_level: int | None = None
    stop_message = ""
    while t1.size:
        lower = np.empty(t1.size)
        sample = np.empty(t1.size)
        centre = np.empty(t1.size)
        for chart_id in (0, 1):
            index = np.flatnonzero(chart_of == chart_id)
            if index.size:
                bounds = _bound_intervals(charts[chart_id], t1[index], t2[index], slack)
                lower[index], sample[index], centre[index] = bounds.lower, bounds.sample, bounds.centre
        evaluations += t1.size
        deepest = max(deepest, int(depth.max()))
        samples.append((chart_of, centre, sample, t1, t2))
        proven = lower > margin
        violated = sample <= margin
        if violation_level is None and np.any(violated):
            violation_level = level
        settled = proven | violated
        final.append((chart_of[settled], t1[settled], t2[settled], lower[settled], proven[settled]))
        open_ = ~settled
        if not np.any(open_):
            break
        can_split = open_ & (depth < max_depth)
        reason = ""
        if not np.all(can_split[open_]):
            reason = f"depth limit {max_depth} reached"
        if evaluations + 2 * int(np.sum(can_split)) > max_intervals:
            can_split[:] = False
            reason = f"interval limit {max_intervals} reached"
        elif time_limit is not None and time.perf_counter() - start > time_limit:
            can_split[:] = False
            reason = f"time limit {time_limit} s reached"
        elif violation_level is not None and level >= violation_level + LEVELS_AFTER_VIOLATION:
            can_split[:] = False
            reason = f"stopped {LEVELS_AFTER_VIOLATION} levels after the first counterexample"
        stuck = open_ & ~can_split
        if np.any(stuck):
            stop_message = reason
            final.append((chart_of[stuck], t1[stuck], t2[stuck], lower[stuck], np.zeros(int(stuck.sum()), bool)))
        if not np.any(can_split):
            break
        a, b = t1[can_split], t2[can_split]
        middle = np.where(
            a == 0, b / ZERO_SPLIT_RATIO,
            np.where(b > GEOMETRIC_SPLIT_RATIO * a, np.sqrt(a * np.maximum(b, 0)), 0.5 * (a + b)),
        )
        chart_of = np.repeat(chart_of[can_split], 2)
        t1 = np.column_stack([a, middle]).ravel()
        t2 = np.column_stack([middle, b]).ravel()
        depth = np.repeat(depth[can_split] + 1, 2)
        level += 1

    final_id = np.concatenate([f[0] for f in final])
    final_t1 = np.concatenate([f[1] for f in final])
    final_t2 = np.concatenate([f[2] for f in final])
    final_lower = np.concatenate([f[3] for f in final])
    final_proven = np.concatenate([f[4] for f in final])

    worst_margin, worst_frequency = _worst_sample(charts, t_max, samples)
    all_proven = bool(np.all(final_proven))
    if all_proven:
        status, message = CertificateStatus.PROVEN, ""
    elif worst_margin <= margin:
        status = CertificateStatus.VIOLATED
        message = (f"margin {worst_margin:.6g} <= required {margin:.6g} at "
                   f"{frequency_text(worst_frequency)}")
    else:
        status = CertificateStatus.UNDECIDED
        message = (f"{stop_message or 'limits reached'}: {int(np.sum(~final_proven))} intervals "
                   f"not proven (worst margin found {worst_margin:.6g} at "
                   f"{frequency_text(worst_frequency)}, required > {margin:.6g})")
    unproven = _frequency_intervals(final_id[~final_proven], final_t1[~final_proven], final_t2[~final_proven])
    return MagnitudeCertificate(
        proven=all_proven,
        status=status,
        required_margin=float(margin),
        worst_margin=float(worst_margin),
        worst_frequency=float(worst_frequency),
        margin_lower_bound=float(np.min(final_lower)),
        intervals=int(final_t1.size),
        evaluations=int(evaluations),
        unproven_intervals=unproven,
        depth=deepest,
        slack=float(slack),
        elapsed=time.perf_counter() - start,
        description=inequality.description,
        message=message,
    )


def _to_frequency(chart_id: int, t: float) -> float:
    if chart_id == 0:
        return float(t)
    return math.inf if t == 0 else 1.0 / float(t)


def _worst_sample(
    charts: tuple[list[Chart], list[Chart]],
    t_max: tuple[float, float],
    samples: list,
) -> tuple[float, float]:
    """Smallest margin over the samples, the limits w = 0, inf, and a local polish."""
    ids = np.concatenate([s[0] for s in samples])
    points = np.concatenate([s[1] for s in samples])
    values = np.concatenate([s[2] for s in samples])
    lefts = np.concatenate([s[3] for s in samples])
    rights = np.concatenate([s[4] for s in samples])
    values = np.where(np.isnan(values), np.inf, values)
    best_value, best_frequency = math.inf, math.nan
    for chart_id in (0, 1):
        limit = float(margin_values(charts[chart_id], np.zeros(1))[0])
        if not math.isnan(limit) and limit < best_value:
            best_value, best_frequency = limit, _to_frequency(chart_id, 0.0)
    order = np.argsort(values)
    seen: list[tuple[int, float]] = []
    for index in order[: 4 * POLISHED_CANDIDATES]:
        chart_id, left, right = int(ids[index]), float(lefts[index]), float(rights[index])
        if values[index] < best_value:
            best_value, best_frequency = float(values[index]), _to_frequency(chart_id, points[index])
        if any(c == chart_id and abs(p - points[index]) <= (right - left) for c, p in seen):
            continue
        if len(seen) >= POLISHED_CANDIDATES:
            continue
        seen.append((chart_id, float(points[index])))
        chart = charts[chart_id]

        def objective(t: float, chart: list[Chart] = chart) -> float:
            value = float(margin_values(chart, np.array([t]))[0])
            return value if math.isfinite(value) else (-1e300 if value < 0 else 1e300)

        width = right - left
        low, high = max(0.0, left - width), min(t_max[chart_id], right + width)
        for _ in range(POLISH_EXTENSIONS):
            if not high > low:
                break
            result = scipy.optimize.minimize_scalar(
                objective, bounds=(low, high), method="bounded",
                options={"xatol": 1e-14 * max(high, 1e-300), "maxiter": POLISH_EVALUATIONS},
            )
            x = float(result.x)
            value = float(margin_values(chart, np.array([x]))[0])
            if not math.isnan(value) and value < best_value:
                best_value, best_frequency = value, _to_frequency(chart_id, x)
            span = high - low
            at_low = x - low < POLISH_EDGE * span and low > 0.0
            at_high = high - x < POLISH_EDGE * span and high < t_max[chart_id]
            if not (at_low or at_high):
                break
            # the minimum lies beyond the bracket: move the bracket there, twice as wide
            low, high = max(0.0, x - span), min(t_max[chart_id], x + span)
    return best_value, best_frequency


def _frequency_intervals(ids: NDArray, t1: FloatArray, t2: FloatArray) -> tuple:
    """Chart intervals as merged frequency intervals (rad/s), sorted."""
    pairs = []
    for chart_id, a, b in zip(ids, t1, t2):
        if chart_id == 0:
            pairs.append((float(a), float(b)))
        else:
            pairs.append((1.0 / float(b), math.inf if a == 0 else 1.0 / float(a)))
    pairs.sort()
    merged: list[list[float]] = []
    for a, b in pairs:
        if merged and a <= merged[-1][1] * (1 + 1e-12):
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return tuple((a, b) for a, b in merged)

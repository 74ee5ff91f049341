"""Reduction of the full-order H-infinity Q to the requested order n, k and q exact.

The synthesised Q = P~ Y has order order(P~) + order(Y), where Y, the Youla parameter
of the central controller, has the order of the generalised plant (the weights and
P~), not n.  The
reduction keeps the structure Omega(n, k, q) exact by construction: it chooses a
denominator N_r of degree n, copies a_0..a_q into b_0..b_q (7) and fits the free
coefficients b_{q+1}..b_{n-k}.

Denominators
------------
* **Balanced truncation** of the full-order Q to order n (SLICOT AB09AD,
  square-root method), with its poles scaled by a factor alpha;
* a **Butterworth** denominator of bandwidth alpha w0 as a fallback pole set.

The scale alpha is scanned on a log grid and refined around the best point.  The second set exists because truncated
poles keep what dominates Q in the Hankel sense, which need not be what makes it
feasible: measured on the two-inertia joint (q = 0), the full-order Q is close to
1 except for a notch at the resonance of W_TD and rolls off only near 1e5 rad/s;
an order-2 filter cannot notch, and the scaled truncated poles reached gamma 7.3
where a Butterworth shape reaches 17.3.

Numerator
---------
For a fixed N_r both rows of (29) are affine in b:

    gamma W_C (1 - Q_r) = gamma [W_C s^(q+1)] (sum_{i>q} (a_i - b_i) s^(i-q-1)) / N_r,
    W_TD Q_r            = W_TD (sum_{i<=q} a_i s^i + sum_{i>q} b_i s^i) / N_r,

(the zeros at s = 0 cancelled exactly), so b minimising the largest stacked
magnitude on a grid is a convex Chebyshev problem, solved approximately by
Lawson's iteration (iteratively reweighted least squares).  The weight gamma of the
W_C row is taken from REDUCTION_WEIGHTS times the full-order verified gamma.

Orders above the full order
---------------------------
A filter of Omega(n_f, k, q) is the limit of filters of Omega(n, k, q), n > n_f, in
which n - n_f poles and zeros cancel.  :func:`raise_order` multiplies M and N of the
full-order Q by (1 + s / p)^(n - n_f) with p far above the band (N - M keeps its
q + 1 zeros at s = 0 and the relative degree stays k), and refits the numerator for
that denominator as above; the best verified of these is returned, so the raised
filter is never worse than the full-order one.

Other domains
-------------
:func:`fit_numerator` and :func:`raise_order` evaluate the rows at the problem's
evaluation variable (:mod:`qconvex.domains`: s = j w, or delta(e^(j w Ts)) for a
sampled problem, whose filters are polynomials in delta) on the problem's own
grid, and :func:`raise_order` takes the added poles where the caller puts them (a
sampled problem: z = 0, delta = -1/Ts, the fastest stable pole); the reduction of
a sampled filter itself is :func:`qconvex.sampled.hinf.reduce_sampled_filter`.

Selection
---------
Candidates are ranked by the gamma of (29) on the fit grid
(:func:`qconvex.gridded_gamma`, cheap); alpha is refined around the best one by a
bounded Brent search on the verified gamma (:func:`qconvex.evaluate`), the best few
scan points are evaluated too, and the best verified filter is returned.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", structure (2) and (7).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, balanced truncation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import slycot
from numpy.typing import NDArray

from ..domains import domain_of
from ..evaluation import candidate_gamma, gridded_gamma
from ..families import family_denominator
from ..limits import Deadline, DeadlineExpired
from ..problem import StackedProblem
from ..qfilter import FilterCoefficients, make_q_filter
from ..structure import Structure
from .internal_model import CandidateError

__all__ = ["ReducedFilter", "reduce_filter", "raise_order", "balanced_denominator", "fit_numerator",
           "fit_grid",
           "REDUCTION_WEIGHTS", "RAISED_POLE_RATIO"]

#: Multiples of the full-order gamma used as the weight of the W_C row in the fit.
REDUCTION_WEIGHTS = (1.0, 0.1, 0.01)
#: Lawson iterations of the minimax numerator fit.
LAWSON_ITERATIONS = 25
#: Points of the fit grid (before the weights' corners are merged in).
FIT_GRID_POINTS = 300
#: Decades of the fit grid below (and, in continuous time, above) the band.
FIT_GRID_DECADES = 3.0
#: The pole scale alpha is scanned over 10^ALPHA_RANGE[0] .. 10^ALPHA_RANGE[1].
ALPHA_RANGE = (-3.0, 1.0)
#: Points of the alpha scan.
ALPHA_SCAN_POINTS = 25
#: Tolerance (in log alpha) and steps of the refinement around the best scan point.
ALPHA_TOLERANCE = 1e-3
ALPHA_REFINE_STEPS = 20
#: Candidates (best gridded gamma first) evaluated on continuous frequency.
VERIFIED_CANDIDATES = 4
#: Pole sets tried.
POLE_SETS = ("balanced truncation", "butterworth")
#: The poles added by :func:`raise_order` sit at this multiple of the larger of the
#: fastest pole of the full-order Q and the highest characteristic frequency.
RAISED_POLE_RATIO = 1e2


@dataclass(frozen=True)
class ReducedFilter:
    """The reduced filter and what the reduction did.

    Attributes
    ----------
    filter : FilterCoefficients
        Q_r in Omega(n, k, q).
    gamma : float
        Its verified gamma (0 if no candidate is feasible).
    hankel_singular_values : tuple of float
        Hankel singular values of the full-order Q (scaled realisation); empty for
        :func:`raise_order`.
    pole_set : str
        "balanced truncation", "butterworth" or, from :func:`raise_order`,
        "full order + cancelling pairs" or "full order + added poles" (refitted).
    pole_scale : float
        alpha (for :func:`raise_order`: the added poles' frequency p / w0).
    fit_weight : float
        The gamma of the W_C row in the fit of the chosen filter.
    """

    filter: FilterCoefficients
    gamma: float
    hankel_singular_values: tuple[float, ...]
    pole_set: str
    pole_scale: float
    fit_weight: float


def balanced_denominator(coefficients: FilterCoefficients, order: int, w0: float) -> tuple[NDArray, NDArray]:
    """Monic denominator (ascending, in s' = s / w0) of the order-n balanced truncation.

    Returns
    -------
    denominator : ndarray
        Ascending coefficients, leading one 1.
    hankel_singular_values : ndarray

    Raises
    ------
    CandidateError
        If AB09AD fails or returns fewer than ``order`` states.
    """
    system = coefficients.q_realization(w0)
    n = system.n_states
    try:
        nr, a_r, _, _, hsv = slycot.ab09ad("C", "B", "N", n, 1, 1, system.a.copy(),
                                           system.b.copy(), system.c.copy(), nr=order, tol=0.0)
    except Exception as error:  # slycot raises its own error classes
        raise CandidateError(f"balanced truncation (AB09AD) failed: {error}") from error
    if nr != order:
        raise CandidateError(
            f"balanced truncation gave order {nr} < n = {order} (the full-order Q is only "
            f"of minimal order {nr})"
        )
    poles = np.linalg.eigvals(a_r[:nr, :nr])
    return np.real(np.poly(poles))[::-1].copy(), np.asarray(hsv, dtype=float)


def _scaled_poles(denominator: NDArray, factor: float) -> NDArray:
    """Ascending monic coefficients whose roots are those of ``denominator`` times factor."""
    n = denominator.size - 1
    return denominator * factor ** (n - np.arange(n + 1))


def fit_numerator(problem: StackedProblem, denominator: NDArray, structure: Structure,
                  w0: float, weight_gamma: float, omega: NDArray) -> FilterCoefficients:
    """Lawson minimax fit of b_{q+1}..b_m for a fixed N_r (see the module notes).

    Parameters
    ----------
    denominator : ndarray
        Ascending coefficients of N_r in s' = s / w0 (degree n, stable).
    weight_gamma : float
        gamma of the W_C row.
    omega : ndarray
        Fit grid (rad/s).

    Returns
    -------
    FilterCoefficients
        Assembled by :func:`qconvex.make_q_filter`, a_0 = 1 (coefficients in the
        problem's variable: s, or delta for a sampled problem).
    """
    q, m, n = structure.internal_model_order, structure.numerator_degree, structure.order
    x = domain_of(problem).variable(omega) / w0
    n_r = np.polyval(denominator[::-1], x)
    free = list(range(q + 1, m + 1))
    wc_lifted = weight_gamma * problem.performance.response(omega, s_power=q + 1) / w0 ** (q + 1)
    wtd = problem.robustness.response(omega)
    fixed_m = sum(denominator[i] * x**i for i in range(q + 1))
    fixed_s = sum(denominator[i] * x ** (i - q - 1) for i in range(q + 1, n + 1))
    offset = problem.robustness_offset
    row_offset = offset.response(omega) if offset is not None else 0.0   # c of W_B Q + c
    constant = np.concatenate([wc_lifted * fixed_s / n_r, wtd * fixed_m / n_r + row_offset])
    beta = np.zeros(len(free))
    if free:
        columns = np.vstack([
            np.stack([-wc_lifted * x ** (i - q - 1) / n_r for i in free], axis=1),
            np.stack([wtd * x**i / n_r for i in free], axis=1),
        ])
        scale = np.linalg.norm(columns, axis=0)
        scale[scale == 0] = 1.0
        weights = np.full(x.size, 1.0 / x.size)
        for _ in range(LAWSON_ITERATIONS):
            root = np.sqrt(np.concatenate([weights, weights]))
            lhs = root[:, None] * columns / scale
            rhs = -root * constant
            solution, *_ = np.linalg.lstsq(np.vstack([lhs.real, lhs.imag]),
                                           np.concatenate([rhs.real, rhs.imag]), rcond=None)
            beta = solution / scale
            residual = columns @ beta + constant
            error = np.hypot(np.abs(residual[:x.size]), np.abs(residual[x.size:]))
            total = float(np.sum(weights * error))
            if not (np.isfinite(total) and total > 0):
                break
            weights = weights * error / total
    den_s = denominator / w0 ** np.arange(n + 1)
    free_s = beta / w0 ** np.arange(q + 1, m + 1)
    return make_q_filter(den_s / den_s[0], free_s / den_s[0], structure)


def _refine(problem: StackedProblem, top: tuple, bases: dict, structure: Structure, w0: float,
            omega: NDArray, scales: NDArray, deadline: Deadline | None) -> tuple | None:
    """Bounded Brent search on log(alpha) around the best scan point (verified gamma)."""
    _, pole_set, alpha, weight, _ = top
    step = float(np.log(scales[1] / scales[0]))
    found: list[tuple] = []

    def negative_gamma(log_alpha: float) -> float:
        if deadline is not None:
            deadline.check()
        try:
            candidate = fit_numerator(problem, _scaled_poles(bases[pole_set], np.exp(log_alpha)),
                                      structure, w0, weight, omega)
        except ValueError:
            return 0.0
        value = candidate_gamma(problem, candidate)
        found.append((value, pole_set, float(np.exp(log_alpha)), weight, candidate))
        return -value

    centre = float(np.log(alpha))
    try:
        scipy.optimize.minimize_scalar(negative_gamma, bounds=(centre - step, centre + step),
                                       method="bounded",
                                       options={"xatol": ALPHA_TOLERANCE, "maxiter": ALPHA_REFINE_STEPS})
    except DeadlineExpired:
        pass
    return max(found, key=lambda item: item[0]) if found else None


def reduce_filter(problem: StackedProblem, full: FilterCoefficients, full_gamma: float,
                  structure: Structure, deadline: Deadline | None = None) -> ReducedFilter:
    """Reduce the full-order Q to Omega(n, k, q) (see the module docstring).

    Parameters
    ----------
    problem : StackedProblem
    full : FilterCoefficients
        The verified full-order filter (order > n).
    full_gamma : float
        Its verified gamma.
    structure : Structure
        Omega(n, k, q) of the result.
    deadline : Deadline, optional
        Stops the scan (the candidates found so far are verified and returned).

    Returns
    -------
    ReducedFilter
        The best verified candidate (``gamma`` 0 when none is feasible; the caller
        reports it).

    Raises
    ------
    CandidateError
        If balanced truncation fails or no candidate could be built.
    DeadlineExpired
        If the deadline expired before the scan met a candidate.
    """
    w0 = full.frequency_scale
    truncated, hsv = balanced_denominator(full, structure.order, w0)
    butterworth = family_denominator("butterworth", structure.order, 1.0)  # in s', bandwidth w0
    butterworth = butterworth / butterworth[-1]
    bases = {"balanced truncation": truncated, "butterworth": butterworth}
    omega = fit_grid(problem, np.abs(full.poles()))
    scales = 10.0 ** np.linspace(ALPHA_RANGE[0], ALPHA_RANGE[1], ALPHA_SCAN_POINTS)
    screened: list[tuple[float, str, float, float, FilterCoefficients]] = []
    try:
        for pole_set in POLE_SETS:
            for factor in REDUCTION_WEIGHTS:
                weight = factor * full_gamma
                for alpha in scales:
                    if deadline is not None:
                        deadline.check()
                    try:
                        candidate = fit_numerator(problem, _scaled_poles(bases[pole_set], alpha),
                                                  structure, w0, weight, omega)
                    except ValueError:
                        continue
                    value = gridded_gamma(problem, candidate, omega)
                    if value > 0.0:
                        screened.append((value, pole_set, float(alpha), weight, candidate))
    except DeadlineExpired:
        if not screened:
            raise  # the time limit, not the reduction, ended the scan before any candidate
    if not screened:
        raise CandidateError(
            "no reduced candidate meets ||W_TD Q_r|| < 1 on the fit grid (pole sets "
            f"{POLE_SETS}, scales 1e{ALPHA_RANGE[0]:g}..1e{ALPHA_RANGE[1]:g} w0)"
        )
    screened.sort(key=lambda item: -item[0])
    refined = _refine(problem, screened[0], bases, structure, w0, omega, scales, deadline)
    if refined is not None:
        screened.insert(0, refined)
    best: ReducedFilter | None = None
    for _, pole_set, alpha, weight, candidate in screened[:VERIFIED_CANDIDATES]:
        gamma = candidate_gamma(problem, candidate)
        if best is None or gamma > best.gamma:
            best = ReducedFilter(candidate, gamma, tuple(float(v) for v in hsv), pole_set, alpha, weight)
    assert best is not None
    return best


def fit_grid(problem: StackedProblem, include: NDArray) -> NDArray[np.float64]:
    """The grid of the numerator fits: :data:`FIT_GRID_POINTS` log points in the problem's domain."""
    return domain_of(problem).frequency_grid(problem, FIT_GRID_POINTS, FIT_GRID_DECADES, include=include)


def raise_order(problem: StackedProblem, full: FilterCoefficients, full_gamma: float,
                structure: Structure, deadline: Deadline | None = None,
                added_pole: float | None = None) -> ReducedFilter:
    """A filter of the larger order n from the full-order Q (see the module docstring).

    Parameters
    ----------
    problem : StackedProblem
    full : FilterCoefficients
        The verified full-order filter (order n_f < n).
    full_gamma : float
        Its verified gamma.
    structure : Structure
        Omega(n, k, q) of the result, with the full filter's k and q.
    deadline : Deadline, optional
        Stops the numerator refits (the exact embedding is always returned).
    added_pole : float, optional
        p (rad/s) of the factors (1 + s/p); default RAISED_POLE_RATIO times the larger
        of the fastest pole and the highest characteristic frequency (a sampled
        problem passes 1 / Ts: 1 + Ts delta = z, cancelling pairs at z = 0).

    Returns
    -------
    ReducedFilter
        The better verified of the embedding M c / N c, c = (1 + s/p)^(n - n_f), whose
        gamma is the full-order one, and the refits of the numerator for N c.
    """
    extra = structure.order - full.order
    if extra <= 0:
        raise ValueError(f"raise_order needs n > {full.order}, got {structure}")
    w0 = full.frequency_scale
    corners = problem.characteristic_frequencies()
    fastest = max(float(np.max(np.abs(full.poles()))), float(corners[-1]) if corners.size else w0)
    pole = RAISED_POLE_RATIO * fastest if added_pole is None else float(added_pole)
    factor = np.ones(1)
    for _ in range(extra):
        factor = np.convolve(factor, [1.0, 1.0 / pole])
    q = structure.internal_model_order
    denominator = np.convolve(full.denominator, factor)
    numerator = np.convolve(full.numerator, factor)
    embedded = make_q_filter(denominator, numerator[q + 1:], structure)
    best = ReducedFilter(embedded, candidate_gamma(problem, embedded), (),
                         "full order + cancelling pairs", pole / w0, full_gamma)
    omega = fit_grid(problem, np.abs(full.poles()))
    scaled = denominator * w0 ** np.arange(denominator.size)
    scaled = scaled / scaled[-1]
    try:
        for factor_gamma in REDUCTION_WEIGHTS:
            if deadline is not None:
                deadline.check()
            try:
                candidate = fit_numerator(problem, scaled, structure, w0, factor_gamma * full_gamma, omega)
            except ValueError:
                continue
            gamma = candidate_gamma(problem, candidate)
            if gamma > best.gamma:
                best = ReducedFilter(candidate, gamma, (), "full order + added poles", pole / w0,
                                     factor_gamma * full_gamma)
    except DeadlineExpired:
        pass
    return best

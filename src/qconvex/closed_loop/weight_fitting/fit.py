"""The fit of a stable, minimum-phase upper bound |W(jw)| >= m(w), certified between grid points.

With d_k = log|W(jw_k)| - log m(w_k) on a grid, the fit solves

    minimise  sum_k c_k d_k   subject to   d_k >= 0 on the grid,

c_k the trapezoid weights of the grid in log w (the integral of log(|W|/m) over log
frequency), over the parameters of :class:`~qconvex.closed_loop.weight_fitting.shape.Shape`.
With a floor f > 0, d_k in the objective is replaced by
log(|W_k|^2 + f^2)/2 - log(m_k^2 + f^2)/2, so that decades where both |W| and m are
far below f do not dominate the integral; the constraints d_k >= 0 are unchanged.  The
problem is solved by SLSQP with analytic gradients, started from several points: a
chain that raises the order one step at a time from the best constant weight
(inserting a cancelling pole-zero pair, so each order starts as good as the previous
one), and model-based starts, each with and without a preliminary least-squares fit
of log|W| to log m.  The best is certified on continuous frequency
(:func:`qconvex.magnitude_bounds.certify`); if the certificate finds a violation
between grid points, its frequency is added to the grid and the fit is repeated
(``max_refinements``), and as a last resort the gain is raised by exactly the missing
factor (``max_gain_raises``), then certified again (:func:`fit_and_certify`).

The order
---------
``order=None`` lets the chain choose it: the chain is run up to ``max_order`` poles and
the lowest order whose objective, as a mean log ratio over the band, is within
``ORDER_TOLERANCE`` decades of the best order's is kept (then polished from the
model-based starts of that order and certified).  The exponent of s in the weight
(``integrators``: r > 0 integrators, r < 0 exact zeros at s = 0) and the excess of
zeros over poles are set by the caller from the target's slopes at both ends, so the
log ratio stays bounded at both ends of the band and the objective measures the
band, not its ends; ``excess`` < 0 (a roll-off) makes the chain start with -excess
poles.

This module is one algorithm (the search, the repair loop and the plain data fit
share their grid, objective and candidates) and reads best whole.

References
----------
.. [1] D. Kraft, "A software package for sequential quadratic programming", DFVLR
   report 88-28, 1988 (SLSQP, through ``scipy.optimize.minimize``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import control
import numpy as np
import scipy.optimize
import scipy.special
from numpy.typing import ArrayLike

from ...errors import InfeasibleError, InvalidGridError, TimeLimitError
from ...formatting import frequency_text
from ...limits import Deadline, check_time_limit
from ...magnitude_bounds import (
    DEFAULT_TIME_LIMIT as CERTIFICATE_TIME_LIMIT,
    FactoredMagnitude,
    MagnitudeCertificate,
    MagnitudeInequality,
    certify,
)
from ...weights import validate_frequencies
from .fitted import FittedWeight, check_target, log_weights, tightness_of
from .shape import PARAMETER_DECADES, Shape
from .arrays import ComplexArray, FloatArray

__all__ = [
    "fit_upper_bound",
    "fit_and_certify",
    "check_order",
    "check_asymptotes",
    "model_starts",
    "fit_grid",
    "DEFAULT_POINTS",
    "DEFAULT_DECADES",
    "DEFAULT_MAX_REFINEMENTS",
    "DEFAULT_MAX_GAIN_RAISES",
    "DEFAULT_TIME_LIMIT",
]


#: Default number of log-spaced points of a fit grid.
DEFAULT_POINTS = 400


#: Default decades by which a fit grid extends beyond the loop's corner frequencies.
DEFAULT_DECADES = 2.0


#: Default bound on grid refinements after a continuous-frequency violation.
DEFAULT_MAX_REFINEMENTS = 6


#: Default bound on the final gain raises.
DEFAULT_MAX_GAIN_RAISES = 4


#: Default time limit of one fit (seconds), certificates included.
DEFAULT_TIME_LIMIT = 120.0


#: Relative amount by which the grid target is raised so that the fitted weight has
#: room between grid points and the strict certificate can succeed.
FIT_PAD = 1e-4


#: Relative pad of a plain data fit: absorbs the rounding between the fitted factored
#: form and the returned coefficients, so that |W| >= m holds at the grid points however
#: the TransferFunction is evaluated.
DATA_PAD = 1e-9


#: Extra relative factor on a gain raise beyond the exact missing factor.
GAIN_RAISE_PAD = 1e-6


#: Iteration limit of each SLSQP run and of each least-squares run (function evaluations).
SLSQP_ITERATIONS = 200


LEAST_SQUARES_EVALUATIONS = 400


#: SLSQP tolerance on the objective (mean log ratio, in nepers; far below what matters).
SLSQP_TOLERANCE = 1e-7


#: Points added around each violating frequency, as fractions of the local grid step.
REFINEMENT_OFFSETS = (-0.5, -0.25, 0.0, 0.25, 0.5)


#: With ``order=None``: the lowest order whose mean log10 ratio is within this of the
#: best order's is chosen (0.005 decades: 1.2 %, far below the margin of (23), (27)).
ORDER_TOLERANCE = 0.005


#: With ``order=None``: the highest order the chain tries (besides its base poles).
#: Measured on the HDD benchmark v2, q = 1 (W_TD = W_T / |1 + L| with the loop's
#: resonances): order 8 kept the SOCP through (29) at 0.87-0.89 of the same route
#: on the bound data, order 10 at 0.96-0.97.  (Stopping the chain at a plateau of two
#: steps was tried: it lost the joint's better order-5 fit after a plateau at 4.)
DEFAULT_MAX_ORDER = 10


@dataclass(frozen=True, eq=False)
class _Problem:
    """Grid data of one fit: frequencies, log target, objective weights and floor.

    The objective weights are the trapezoid weights in log w of the caller's grid;
    points added by a refinement carry weight 0 (they only add constraints), so the
    objective stays the integral over the caller's band.  With a floor f > 0 the
    integrand is log(|W|, f) - log(m, f), where log(x, f) = log(x^2 + f^2) / 2 is a
    smooth log max(x, f): magnitudes well below the floor do not count.
    """

    omega: FloatArray
    log_target: FloatArray
    weights: FloatArray
    log_floor: float = -math.inf

    @classmethod
    def build(cls, omega: FloatArray, log_target: FloatArray,
              objective_grid: FloatArray | None = None, floor: float = 0.0) -> "_Problem":
        log_floor = math.log(floor) if floor > 0 else -math.inf
        if objective_grid is None:
            return cls(omega, log_target, log_weights(omega), log_floor)
        weights = np.zeros(omega.size)
        index = np.searchsorted(omega, objective_grid)
        weights[index] = log_weights(objective_grid)
        return cls(omega, log_target, weights, log_floor)

    def floored(self, log_value: FloatArray) -> FloatArray:
        """log(x, f) of the class notes, from log x."""
        if self.log_floor == -math.inf:
            return log_value
        return 0.5 * np.logaddexp(2.0 * log_value, 2.0 * self.log_floor)

    def slope(self, log_value: FloatArray) -> FloatArray | float:
        """d log(x, f) / d log x = x^2 / (x^2 + f^2)."""
        if self.log_floor == -math.inf:
            return 1.0
        return scipy.special.expit(2.0 * (log_value - self.log_floor))

    def objective(self, log_weight: FloatArray) -> float:
        """sum_k c_k (log(|W_k|, f) - log(m_k, f))."""
        return float(self.weights @ (self.floored(log_weight) - self.floored(self.log_target)))


@dataclass(frozen=True, eq=False)
class _Candidate:
    """A fitted shape with its exact gain (min_k d_k = 0) and its objective."""

    shape: Shape
    theta: FloatArray
    log_gain: float
    objective: float

    def log_ratio(self, problem: _Problem) -> FloatArray:
        value, _ = self.shape.log_magnitude(self.theta, problem.omega, jacobian=False)
        return self.log_gain + value - problem.log_target


def _exact_gain(problem: _Problem, shape: Shape, theta: FloatArray) -> _Candidate:
    """The smallest gain with d_k >= 0 on the grid, and the objective it gives."""
    value, _ = shape.log_magnitude(theta, problem.omega, jacobian=False)
    log_gain = float(np.max(problem.log_target - value))
    return _Candidate(shape, theta.copy(), log_gain, problem.objective(log_gain + value))


def _least_squares(problem: _Problem, shape: Shape, theta: FloatArray) -> FloatArray:
    """Fit log(|W|, f) to log(m, f) in weighted least squares (two-sided), gain free."""
    omega = problem.omega
    root = np.sqrt(problem.weights)
    lower, upper = shape.bounds(omega)
    interior = 1e-9 * (upper - lower)
    start_value, _ = shape.log_magnitude(theta, omega, jacobian=False)
    x0 = np.concatenate([[problem.weights @ (problem.log_target - start_value)],
                         np.clip(theta, lower + interior, upper - interior)])
    target = problem.floored(problem.log_target)

    def residual(x: FloatArray) -> FloatArray:
        value, _ = shape.log_magnitude(x[1:], omega, jacobian=False)
        return root * (problem.floored(x[0] + value) - target)

    def jacobian(x: FloatArray) -> FloatArray:
        value, matrix = shape.log_magnitude(x[1:], omega)
        slope = root * problem.slope(x[0] + value)
        return slope[:, None] * np.column_stack([np.ones(omega.size), matrix])

    result = scipy.optimize.least_squares(
        residual, x0, jac=jacobian, method="trf",
        bounds=(np.concatenate([[-np.inf], lower]), np.concatenate([[np.inf], upper])),
        max_nfev=LEAST_SQUARES_EVALUATIONS,
    )
    return np.clip(result.x[1:], lower, upper)


def _one_sided(problem: _Problem, shape: Shape, theta: FloatArray) -> FloatArray:
    """SLSQP: minimise the objective subject to d_k >= 0 (gain and shape together)."""
    omega = problem.omega
    lower, upper = shape.bounds(omega)
    start = _exact_gain(problem, shape, np.clip(theta, lower, upper))
    x0 = np.concatenate([[start.log_gain], start.theta])

    def objective(x: FloatArray) -> tuple[float, FloatArray]:
        value, matrix = shape.log_magnitude(x[1:], omega)
        log_weight = x[0] + value
        weights = problem.weights * problem.slope(log_weight)
        return problem.objective(log_weight), np.concatenate([[np.sum(weights)], weights @ matrix])

    def constraint(x: FloatArray) -> FloatArray:
        value, _ = shape.log_magnitude(x[1:], omega, jacobian=False)
        return x[0] + value - problem.log_target

    def constraint_jacobian(x: FloatArray) -> FloatArray:
        _, matrix = shape.log_magnitude(x[1:], omega)
        return np.column_stack([np.ones(omega.size), matrix])

    bounds = [(None, None)] + list(zip(lower, upper))
    result = scipy.optimize.minimize(
        objective, x0, jac=True, method="SLSQP", bounds=bounds,
        constraints=[{"type": "ineq", "fun": constraint, "jac": constraint_jacobian}],
        options={"maxiter": SLSQP_ITERATIONS, "ftol": SLSQP_TOLERANCE},
    )
    x = result.x if np.all(np.isfinite(result.x)) else x0
    return np.clip(x[1:], lower, upper)


def _polish(problem: _Problem, shape: Shape, theta: FloatArray, least_squares_first: bool) -> _Candidate:
    """One local optimisation from theta; the result always has its exact gain."""
    if shape.size == 0:
        return _exact_gain(problem, shape, theta)
    if least_squares_first:
        theta = _least_squares(problem, shape, theta)
    candidate = _exact_gain(problem, shape, _one_sided(problem, shape, theta))
    start = _exact_gain(problem, shape, theta)
    return candidate if candidate.objective <= start.objective else start


def _search(
    problem: _Problem,
    order: int | None,
    excess: int,
    integrators: int,
    initial: Sequence[tuple[ArrayLike, ArrayLike]] | Callable[[int], Sequence[tuple[ArrayLike, ArrayLike]]],
    deadline: Deadline,
    max_order: int = DEFAULT_MAX_ORDER,
) -> tuple[_Candidate, int, int]:
    """Best local optimum over the order chain and the given starts.

    The chain starts from the best weight with the fewest poles (a constant, or
    ``excess`` fast zeros, or -``excess`` poles for a roll-off) and raises the order by
    one pole and one zero at a time, inserting the new pair as a cancelling real pair
    (so the start is as good as the previous order) at the frequency of the largest
    log ratio and at the band's centre.  With ``order=None`` the order is chosen as in
    the module notes (up to ``max_order``); ``initial`` may then be a function of the
    order.  Returns (best, fits, order).
    """
    omega = problem.omega
    root_floor = omega[0] / 10.0**PARAMETER_DECADES
    base = max(0, -excess)
    top = max(base, max_order) if order is None else order
    if top < base:
        raise ValueError(f"a weight with excess {excess} needs at least {base} poles, got order {order}")
    centre = math.sqrt(omega[0] * omega[-1])
    shape = Shape.of_degrees(base + excess, base, integrators)
    theta = shape.parameters_from_roots(np.full(base + excess, -omega[-1]), np.full(base, -centre),
                                        root_floor, shape.bounds(omega))
    assert theta is not None
    current = _polish(problem, shape, theta, least_squares_first=base > 0)
    fits = 1
    chain = {base: current}
    for step in range(base + 1, top + 1):
        if deadline.expired():
            break
        ratio = current.log_ratio(problem)
        places = (float(omega[int(np.argmax(ratio))]), centre)
        zeros, poles, _ = current.shape.roots(current.theta)
        shape = Shape.of_degrees(step + excess, step, integrators)
        best: _Candidate | None = None
        for place in places:
            theta = shape.parameters_from_roots(
                np.append(zeros, -place), np.append(poles, -place), root_floor, shape.bounds(omega))
            if theta is None:  # pragma: no cover - the root counts match by construction
                continue
            for least_squares_first in (False, True):
                candidate = _polish(problem, shape, theta, least_squares_first)
                fits += 1
                if best is None or candidate.objective < best.objective:
                    best = candidate
        assert best is not None
        current = best
        chain[step] = current
    if order is None:
        width = float(np.sum(problem.weights)) * math.log(10.0)
        means = {step: candidate.objective / width for step, candidate in chain.items()}
        lowest = min(means.values())
        order = min(step for step, mean in means.items() if mean <= lowest + ORDER_TOLERANCE)
    starts = initial(order) if callable(initial) else initial
    final_shape = Shape.of_degrees(order + excess, order, integrators)
    candidates = [chain[order]] if order in chain else []
    for start_zeros, start_poles in starts:
        if deadline.expired():
            break
        theta = final_shape.parameters_from_roots(start_zeros, start_poles, root_floor, final_shape.bounds(omega))
        if theta is None:
            continue
        for least_squares_first in (False, True):
            candidates.append(_polish(problem, final_shape, theta, least_squares_first))
            fits += 1
    if not candidates:
        raise TimeLimitError(
            f"the time limit of {deadline.time_limit} s was reached before a weight of order "
            f"{order} was fitted; raise time_limit or lower the order"
        )
    return _best(candidates), fits, order


def _best(candidates: Sequence[_Candidate]) -> _Candidate:
    return min(candidates, key=lambda item: item.objective)


def _system(candidate: _Candidate, extra_gain: float = 1.0) -> tuple[control.TransferFunction, ComplexArray, ComplexArray, float]:
    """The weight as a TransferFunction, with its roots and leading gain."""
    zeros, poles, scale = candidate.shape.roots(candidate.theta)
    gain = math.exp(candidate.log_gain + scale) * extra_gain
    numerator = gain * np.real(np.poly(zeros)) if zeros.size else np.array([gain])
    denominator = np.real(np.poly(poles)) if poles.size else np.array([1.0])
    power = candidate.shape.integrators   # > 0: integrators, < 0: exact zeros at s = 0
    if power > 0:
        denominator = np.concatenate([denominator, np.zeros(power)])
    elif power < 0:
        numerator = np.concatenate([numerator, np.zeros(-power)])
    return control.tf(numerator, denominator), zeros, poles, gain


def check_order(order: int, excess: int, integrators: int) -> None:
    for name, value in (("order", order), ("excess", excess), ("integrators", integrators)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {value!r}")


def check_asymptotes(high_power: int, order: int | None, excess: int, integrators: int, role: str) -> None:
    """Can W = g s^-r (order + excess zeros)/(order poles) bound a target ~ w^high as w -> inf?

    At w -> 0 no check is needed: the targets of (23) and (27) behave like w^nu with
    nu >= -r there (W_T has no integrators, S0 vanishes at the integrators of L, and
    W_C keeps the r integrators of W_SD), and W ~ g w^-r.
    """
    if excess - integrators < high_power:
        degree = f"order + {excess}" if order is None else str(order + excess)
        raise InfeasibleError(
            f"the requested {role} of order {order if order is not None else 'chosen by the fit'} "
            f"with numerator degree {degree} "
            f"behaves like w^{excess - integrators} as w -> infinity, but its target grows like "
            f"w^{high_power}, so no gain reaches the margin: use excess >= "
            f"{high_power + integrators} (an improper W_TD is allowed up to the relative "
            "degree k of (2))"
        )


def model_starts(model: control.TransferFunction | None, order: int, excess: int,
                  omega: FloatArray) -> list[tuple[ComplexArray, ComplexArray]]:
    """Roots of a balanced truncation of ``model`` to ``order``, padded to the shape."""
    if model is None:
        return []
    try:
        states = control.ss(model)
        full_order = states.nstates
        if full_order > order and order > 0:
            states = control.balred(states, order, method="truncate")
        elif full_order > order:
            return []
        zeros = np.asarray(control.zeros(states), dtype=complex)
        poles = np.asarray(control.poles(states), dtype=complex)
    except Exception:  # a model that balred cannot reduce only loses one start
        return []
    zeros = zeros[np.isfinite(zeros)]
    centre = math.sqrt(omega[0] * omega[-1])
    missing = order - poles.size
    poles = np.concatenate([poles, np.full(max(missing, 0), -centre)])
    zeros = np.concatenate([zeros, np.full(max(missing, 0), -centre)])
    extra = order + excess - zeros.size
    if extra < 0:
        return []
    zeros = np.concatenate([zeros, np.full(extra, -10.0 * omega[-1])])
    return [(zeros, poles)]


def _default_grid(corners: FloatArray, points: int, decades: float) -> FloatArray:
    corners = corners[np.isfinite(corners) & (corners > 0)]
    if corners.size == 0:
        corners = np.array([1.0])
    low = math.log10(corners.min()) - decades
    high = math.log10(corners.max()) + decades
    return np.logspace(low, high, points)


def fit_grid(frequencies: ArrayLike | None, corners: FloatArray, points: int, decades: float) -> FloatArray:
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InvalidGridError(f"points must be an integer >= 2, got {points!r}")
    if not (math.isfinite(decades) and decades >= 0):
        raise InvalidGridError(f"decades must be finite and >= 0, got {decades!r}")
    if frequencies is None:
        return _default_grid(corners, points, decades)
    return validate_frequencies(frequencies, "frequencies")


def _refinement_points(omega: FloatArray, certificate: MagnitudeCertificate) -> FloatArray:
    """Frequencies to add after a failed certificate: around the worst point and the unproven intervals."""
    centres = [certificate.worst_frequency]
    for low, high in certificate.unproven_intervals[:8]:
        if math.isfinite(high) and low > 0:
            centres.append(math.sqrt(low * high))
    log_omega = np.log(omega)
    added: list[float] = []
    for centre in centres:
        if not (math.isfinite(centre) and centre > 0):
            continue
        index = int(np.clip(np.searchsorted(omega, centre), 1, omega.size - 1))
        step = log_omega[index] - log_omega[index - 1]
        added.extend(centre * math.exp(offset * step) for offset in REFINEMENT_OFFSETS)
    return np.array(added)


def fit_and_certify(
    *,
    omega: FloatArray,
    log_target: Callable[[FloatArray], FloatArray],
    order: int | None,
    excess: int,
    integrators: int,
    margin: float,
    initial: Sequence[tuple[ArrayLike, ArrayLike]] | Callable[[int], Sequence[tuple[ArrayLike, ArrayLike]]],
    inequality_of: Callable[[control.TransferFunction], MagnitudeInequality] | None,
    max_refinements: int,
    max_gain_raises: int,
    time_limit: float | None,
    description: str,
    floor: float = 0.0,
    max_order: int = DEFAULT_MAX_ORDER,
) -> FittedWeight:
    """Fit on the grid, then certify, refine the grid, raise the gain; see the module notes.

    ``order=None`` chooses the order (up to ``max_order``), see the module notes.
    """
    floor = _check_floor(floor)
    for name, value in (("max_refinements", max_refinements), ("max_gain_raises", max_gain_raises)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    deadline = Deadline(check_time_limit(time_limit))
    original = omega
    original_target = log_target(original)
    # the pad gives the strict continuous certificate room; plain data fits need none
    pad = math.log1p(FIT_PAD if inequality_of is not None else DATA_PAD)
    problem = _Problem.build(omega, original_target + pad, floor=floor)
    candidate, fits, order = _search(problem, order, excess, integrators, initial, deadline, max_order)
    system = _system(candidate)[0]
    certificate: MagnitudeCertificate | None = None
    refinements = 0
    raises = 0
    extra_gain = 1.0
    if inequality_of is not None:
        certificate = certify(inequality_of(system), margin, time_limit=_remaining(deadline))
        while not certificate.proven and refinements < max_refinements and not deadline.expired():
            added = _refinement_points(problem.omega, certificate)
            if added.size == 0:
                break
            omega = np.unique(np.concatenate([problem.omega, added]))
            problem = _Problem.build(omega, log_target(omega) + pad, original, floor)
            refined = _polish(problem, candidate.shape, candidate.theta, least_squares_first=False)
            fits += 1
            refinements += 1
            candidate = refined
            system = _system(candidate)[0]
            certificate = certify(inequality_of(system), margin, time_limit=_remaining(deadline))
        while not certificate.proven and raises < max_gain_raises:
            worst = certificate.worst_margin
            if not worst > -1.0:
                raise InfeasibleError(
                    f"the fitted {description} cannot satisfy the bound at "
                    f"{frequency_text(certificate.worst_frequency)} by any gain "
                    f"(margin {worst:.6g}): {certificate.message}"
                )
            factor = (1.0 + margin) / (1.0 + min(worst, margin)) * (1.0 + GAIN_RAISE_PAD)
            if worst >= margin:  # undecided: nudge the gain so the bound is not touched
                factor = 1.0 + max(GAIN_RAISE_PAD, 10.0 * certificate.slack) * 10.0 ** raises
            extra_gain *= factor
            raises += 1
            system = _system(candidate, extra_gain)[0]
            certificate = certify(inequality_of(system), margin, time_limit=_remaining(deadline))
        if not certificate.proven:
            raise InfeasibleError(
                f"could not certify the fitted {description} of order {order} with margin "
                f"{margin:g} on continuous frequency after {refinements} refinements and "
                f"{raises} gain raises: {certificate.message}"
            )
    system, zeros, poles, gain = _system(candidate, extra_gain)
    final_ratio = np.log(FactoredMagnitude.from_system(system).magnitude(original)) - original_target
    return FittedWeight(
        system=system, zeros=zeros, poles=poles, gain=gain, integrators=integrators,
        order=order, excess=excess, margin=margin,
        tightness=tightness_of(final_ratio, original), certificate=certificate,
        frequencies=problem.omega.copy(), refinements=refinements, gain_raises=raises,
        fits=fits, elapsed=deadline.elapsed(), description=description,
    )


def _check_floor(floor: float) -> float:
    if isinstance(floor, bool) or not isinstance(floor, (int, float, np.floating)) \
            or not math.isfinite(floor) or floor < 0:
        raise ValueError(f"floor must be a finite number >= 0, got {floor!r}")
    return float(floor)


def _remaining(deadline: Deadline) -> float | None:
    """Time for one certificate: what is left, but at least its own default share."""
    if deadline.time_limit is None:
        return CERTIFICATE_TIME_LIMIT
    return max(min(deadline.remaining(), CERTIFICATE_TIME_LIMIT), 1.0)


def fit_upper_bound(
    frequencies: ArrayLike,
    target: ArrayLike,
    order: int,
    *,
    excess: int = 0,
    integrators: int = 0,
    initial: Sequence[tuple[ArrayLike, ArrayLike]] = (),
    floor: float = 0.0,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> FittedWeight:
    """Fit a stable, minimum-phase W with |W(jw_k)| >= m_k on a grid, as tightly as possible.

    Parameters
    ----------
    frequencies : array_like
        Positive, strictly increasing frequencies (rad/s).
    target : array_like
        m(w_k) > 0 (include any margin in it).
    order : int
        Number of poles of W other than the integrators.
    excess : int, optional
        Numerator degree minus ``order`` (> 0 for an improper high-pass weight).
    integrators : int, optional
        Exact poles at s = 0 of W (W = F / s^integrators).
    initial : sequence of (zeros, poles), optional
        Further starting points (roots of a weight of the requested degrees).
    floor : float, optional
        Magnitude below which the tightness does not count in the objective (0: the
        plain integral of log(|W|/m)); see Notes.
    time_limit : float or None, optional
        Seconds.

    Returns
    -------
    FittedWeight
        ``certificate`` is None: plain data say nothing between the grid points.

    Raises
    ------
    InvalidGridError
        For unusable frequencies or target data.
    ValueError
        For a negative order, excess or integrator count.
    TimeLimitError
        If no fit was completed in time.

    See Also
    --------
    robustness_weight_from_bound : the same fit, certified against (23).

    Notes
    -----
    Minimises the trapezoid integral of log(|W|/m) over log w subject to |W| >= m at
    every grid point (module notes); the gain is the smallest that satisfies the bound
    at the grid points, raised by the relative pad ``DATA_PAD`` against rounding.  With
    a floor f > 0 the integrand is log(|W|^2 + f^2)/2 - log(m^2 + f^2)/2, a smooth
    log max(|W|, f) - log max(m, f).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.logspace(-1, 3, 200)
    >>> m = np.abs(10 / (1j * w + 10))
    >>> fit = fit_upper_bound(w, m, 1)
    >>> bool(np.all(np.abs(fit.system(1j * w)) >= m)), fit.tightness.maximum < 1e-3
    (True, True)
    """
    omega = validate_frequencies(frequencies, "frequencies")
    values = check_target(target, omega)
    check_order(order, excess, integrators)
    table = dict(zip(omega.tolist(), np.log(values).tolist()))

    def log_target(points: FloatArray) -> FloatArray:
        return np.array([table[value] for value in points.tolist()])

    return fit_and_certify(
        omega=omega, log_target=log_target, order=order, excess=excess,
        integrators=integrators, margin=0.0, initial=initial, inequality_of=None,
        max_refinements=0, max_gain_raises=0, time_limit=time_limit,
        description="upper bound of magnitude data", floor=floor,
    )

"""Where the fixed poles of the convex routes come from: given, family + bandwidth search, update.

With N fixed, (29) is convex in the numerator, but the result depends mostly on N
(measured on the built-in cases: the best binomial poles reach 0.84-0.95 of the
H-infinity limit, the reduced H-infinity poles 0.988-0.998).  This module provides

* :func:`denominator_from_poles` and :func:`denominator_from_coefficients`: checked
  user input (stable, conjugate-closed, a_0 normalised to 1);
* :func:`bandwidth_search`: the best bandwidth of a named family (binomial,
  Butterworth, Bessel) for the fixed-pole SOCP, by a log-spaced scan and a bounded
  Brent refinement of the verified gamma; :func:`scale_search`, the same for the
  common scale of a given pole set;
* :func:`update_poles`: convex-concave pole updates that raise gamma (the default
  pole search is the trust-region search of :mod:`.pole_search`).

The poles of the H-infinity design reduced to order n are in
:mod:`.hinf_poles` (``poles="hinf"``, and starts of the default search).

Notes
-----
**Pole update** (convex-concave procedure, after Karimi and Galdos' frequency-domain
fixed-structure design).  Let N_k be the current stable denominator.  With N also a
variable (a_0 fixed as the normalisation), the constraint at each grid frequency

    || [gamma W_C (N - M); W_TD M] || / |N_k|  <=  Re(N / N_k) - (1 - t)

is a second-order cone in (N, M, t) (the rows of
:func:`.frequency_data.affine_rows` with ``free_denominator=True``).  Because
Re(N / N_k) <= |N / N_k|, t <= 1 implies || [gamma W_C (1 - Q); W_TD Q] || <= 1 for
Q = M / N at that frequency; at N = N_k the two sides coincide, so (N_k, M_k) is
feasible and an update never lowers gamma.  a_i = b_i (i <= q) stays linear.  A trust
region |N / N_k - 1| <= r < 1 on the grid and at infinite frequency, and the linear
constraints Re(N / N_k) >= 1 - r on a dense log grid reaching three decades past
the grid and the poles, keep Re(N / N_k) > 0 on the imaginary axis, so N has as many
unstable zeros as N_k (none) by the argument principle (for a sampled problem: on the
unit circle, the problem's :mod:`domain <qconvex.domains>`); stability is checked on the
roots anyway, and a step whose filter fails that check is discarded by the search.  Each
update runs the gamma search of :mod:`.gamma_search` on this program, then the new
poles are re-solved and certified by :func:`.certificate.design_fixed_poles`; the
update stops when the verified gamma no longer grows by ``update_tolerance``.

References
----------
.. [1] A. Karimi and G. Galdos, "Fixed-order H-infinity controller design for
   nonparametric models by convex optimization", Automatica 46 (2010) 1388-1394, the convex-concave pole update.
.. [2] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, section 4.4.2.
"""

from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..domains import domain_of
from ..errors import InvalidStructureError
from ..families import FAMILIES, family_denominator
from ..limits import Deadline
from ..problem import StackedProblem
from ..results import Status
from ..structure import Structure
from .certificate import (FixedPoleResult, FixedPoleSettings, local_minima, base_grid,
                          design_fixed_poles)
from .frequency_data import affine_rows, apply_step, denominator_rows
from .gamma_search import GammaSearchSettings, search_gamma
from .parametrization import ScaledFilter
from .socp import solve_peak

__all__ = [
    "denominator_from_poles",
    "denominator_from_coefficients",
    "BandwidthSearch",
    "bandwidth_search",
    "scale_search",
    "PoleUpdates",
    "update_poles",
]


def denominator_from_poles(poles: ArrayLike, structure: Structure) -> NDArray[np.float64]:
    """Ascending real coefficients of prod(1 - s / p) (a_0 = 1) from n stable poles.

    Raises
    ------
    InvalidStructureError
        If the number of poles is not n, a pole is not strictly stable, or the set
        is not closed under conjugation.
    """
    values = np.asarray(poles, dtype=complex).ravel()
    if values.size != structure.order:
        raise InvalidStructureError(
            f"{structure} needs n = {structure.order} poles, got {values.size}"
        )
    if not np.all(np.isfinite(values)) or np.any(values.real >= 0.0):
        raise InvalidStructureError(
            f"fixed poles must be finite with negative real parts, got {values.tolist()}"
        )
    conjugates = np.sort_complex(np.conj(values))
    if not np.allclose(np.sort_complex(values), conjugates, rtol=1e-9, atol=0.0):
        raise InvalidStructureError(
            f"fixed poles must come in complex-conjugate pairs, got {values.tolist()}"
        )
    scale = np.exp(np.mean(np.log(np.abs(values))))
    monic = np.real(np.poly(values / scale))[::-1]  # ascending, in s / scale
    ascending = monic / monic[0]
    return polynomial.scale_variable(ascending, 1.0 / scale)


def denominator_from_coefficients(denominator: ArrayLike, structure: Structure) -> NDArray[np.float64]:
    """Check a user denominator (ascending a_0..a_n, stable) and normalise a_0 = 1.

    Raises
    ------
    InvalidStructureError
        If the length is not n + 1, a_0 or a_n is zero, or N is not stable.
    """
    den = polynomial.as_coefficients(denominator, "denominator")
    if den.size != structure.order + 1 or den[0] == 0.0 or den[-1] == 0.0:
        raise InvalidStructureError(
            f"denominator must have n + 1 = {structure.order + 1} ascending coefficients "
            f"with a_0 != 0 and a_n != 0 for {structure}, got {den.tolist()}"
        )
    den = den / den[0]
    scaled = ScaledFilter.from_denominator(den, structure)
    if not scaled.is_stable():
        raise InvalidStructureError(
            f"the fixed denominator must be stable; its poles are {scaled.poles().tolist()}"
        )
    return den


@dataclass(frozen=True)
class BandwidthSearch:
    """The best bandwidth of a family for the fixed-pole design.

    Attributes
    ----------
    family : str
        Denominator family ("poles" for :func:`scale_search`).
    bandwidth : float
        Best bandwidth (rad/s; for :func:`scale_search`, the geometric mean pole
        magnitude of the best scaled set).
    result : FixedPoleResult
        The fixed-pole design at that bandwidth (scan accuracy).
    bandwidths, gammas : tuple of float
        Every bandwidth tried and its verified gamma (0 where infeasible).
    n_solves : int
        Cone solves spent.
    status : Status
        CONVERGED, or TIME_LIMIT when the deadline cut the scan.
    """

    family: str
    bandwidth: float
    result: FixedPoleResult | None
    bandwidths: tuple[float, ...]
    gammas: tuple[float, ...]
    n_solves: int
    status: Status


def bandwidth_search(
    problem: StackedProblem,
    structure: Structure,
    family: str,
    settings: FixedPoleSettings,
    deadline: Deadline,
    scan_points: int,
    scan_decades: float,
    tolerance: float,
    refine: bool = True,
) -> BandwidthSearch:
    """Scan and refine the bandwidth of a family's poles for the largest verified gamma.

    Parameters
    ----------
    problem, structure
        The design problem.
    family : {"binomial", "butterworth", "bessel"}
        Denominator family (:func:`qconvex.family_denominator`).
    settings : FixedPoleSettings
        Settings of each fixed-pole design (use a loose tolerance for speed).
    deadline : Deadline
        Wall-clock budget.
    scan_points : int
        Log-spaced scan points over the weights' characteristic frequencies widened
        by ``scan_decades`` on each side.
    scan_decades : float
        Widening of the scan band.
    tolerance : float
        Relative bandwidth tolerance of the Brent refinement.
    refine : bool, optional
        Refine the best scan point (False: the scan alone, for a start that a pole
        search will move anyway).

    Returns
    -------
    BandwidthSearch
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown pole family {family!r}; choose one of {FAMILIES}")
    corners = problem.characteristic_frequencies()
    if corners.size == 0:
        corners = np.array([1.0])
    low, high = corners[0] * 10.0 ** (-scan_decades), corners[-1] * 10.0**scan_decades

    def denominator_at(bandwidth: float) -> NDArray[np.float64]:
        return family_denominator(family, structure.order, bandwidth)

    search = _scan(problem, structure, family, denominator_at, low, high, settings, deadline,
                   scan_points, tolerance, refine)
    if search.result is not None or search.status is Status.TIME_LIMIT:
        return search
    # no scanned bandwidth meets ||W_TD Q||_inf < 1: a lower one may (Q then rolls off
    # before W_TD rises; measured on a random problem of the property tests: an
    # improper W_TD of gain 2.4e7 s, feasible only 1.5 decades below the scan)
    lower = _scan(problem, structure, family, denominator_at, low * 10.0 ** (-LOW_BANDWIDTH_DECADES),
                  low, settings, deadline, scan_points, tolerance, refine)
    tried = sorted(zip(search.bandwidths + lower.bandwidths, search.gammas + lower.gammas))
    return dataclasses.replace(
        lower, bandwidths=tuple(b for b, _ in tried), gammas=tuple(g for _, g in tried),
        n_solves=search.n_solves + lower.n_solves)


def scale_search(
    problem: StackedProblem,
    structure: Structure,
    poles: ArrayLike,
    settings: FixedPoleSettings,
    deadline: Deadline,
    scan_points: int,
    scale_range: tuple[float, float],
    tolerance: float,
    refine: bool = True,
) -> BandwidthSearch:
    """The best common scaling of a pole set, as :func:`bandwidth_search` for a family.

    Parameters
    ----------
    problem, structure
        The design problem.
    poles : array_like
        n stable, conjugate-closed poles (rad/s): the shape.
    settings : FixedPoleSettings
        Settings of each fixed-pole design (use a loose tolerance for speed).
    deadline : Deadline
        Wall-clock budget.
    scan_points : int
        Log-spaced scan points of the scale.
    scale_range : (float, float)
        Smallest and largest factor applied to the poles.
    tolerance : float
        Relative tolerance of the Brent refinement.
    refine : bool, optional
        Refine the best scan point.

    Returns
    -------
    BandwidthSearch
        ``family`` is "poles" and ``bandwidth`` the geometric mean magnitude of the
        best scaled poles (rad/s).
    """
    shape = np.asarray(poles, dtype=complex)
    centre = float(np.exp(np.mean(np.log(np.abs(shape)))))
    return _scan(problem, structure, "poles",
                 lambda bandwidth: denominator_from_poles(shape * (bandwidth / centre), structure),
                 centre * scale_range[0], centre * scale_range[1], settings, deadline,
                 scan_points, tolerance, refine)


def _scan(problem: StackedProblem, structure: Structure, family: str,
          denominator_at: Callable[[float], NDArray], low: float, high: float,
          settings: FixedPoleSettings, deadline: Deadline, scan_points: int,
          tolerance: float, refine: bool) -> BandwidthSearch:
    """Log scan of a bandwidth over [low, high] and a bounded Brent refinement."""
    tried: dict[float, tuple[float, FixedPoleResult | None]] = {}
    count = [0]

    def gamma_at(log_bandwidth: float) -> float:
        if deadline.expired():
            return 0.0
        bandwidth = float(math.exp(log_bandwidth))
        start = ScaledFilter.from_denominator(denominator_at(bandwidth), structure)
        result = design_fixed_poles(problem, start, settings, deadline)
        count[0] += result.n_solves
        tried[bandwidth] = (result.verified_gamma, result)
        return result.verified_gamma

    grid = np.linspace(math.log(low), math.log(high), scan_points)
    values = np.array([gamma_at(x) for x in grid])
    best = int(np.argmax(values))
    status = Status.CONVERGED
    if refine and values[best] > 0.0 and not deadline.expired():
        left = grid[max(best - 1, 0)]
        right = grid[min(best + 1, grid.size - 1)]
        scipy.optimize.minimize_scalar(
            lambda x: -gamma_at(x), bounds=(left, right), method="bounded",
            options={"xatol": tolerance, "maxiter": scan_points},
        )
    if deadline.expired():
        status = Status.TIME_LIMIT
    if not tried:  # the deadline had passed before the first bandwidth
        return BandwidthSearch(family=family, bandwidth=math.sqrt(low * high), result=None,
                               bandwidths=(), gammas=(), n_solves=0, status=Status.TIME_LIMIT)
    ordered = sorted(tried.items())
    bandwidth, (gamma, result) = max(tried.items(), key=lambda item: item[1][0])
    return BandwidthSearch(
        family=family, bandwidth=bandwidth, result=result if gamma > 0 else None,
        bandwidths=tuple(b for b, _ in ordered), gammas=tuple(g for _, (g, _) in ordered),
        n_solves=count[0], status=status,
    )


@dataclass(frozen=True)
class PoleUpdates:
    """The record of the convex-concave pole updates.

    Attributes
    ----------
    result : FixedPoleResult
        The certified fixed-pole design at the final poles.
    gamma_path : tuple of float
        Verified gamma before the first update and after each accepted one.
    n_updates : int
        Accepted updates.
    n_solves : int
        Cone solves spent (updates and re-solves).
    status : Status
        CONVERGED (no further gain), ITERATION_LIMIT, TIME_LIMIT or STALLED.
    message : str
        Why it stopped.
    """

    result: FixedPoleResult
    gamma_path: tuple[float, ...]
    n_updates: int
    n_solves: int
    status: Status
    message: str = field(default="")


#: Factor by which the trust radius shrinks when a pole-update step finds nothing
#: (at most twice per update).
STALL_SHRINK = 3.0
#: Decades below the scan band that :func:`bandwidth_search` tries when no bandwidth
#: of the band meets the robustness bound.
LOW_BANDWIDTH_DECADES = 4.0


def _update_step(problem: StackedProblem, current: ScaledFilter, frequencies: NDArray,
                 settings: FixedPoleSettings, search: GammaSearchSettings, trust_radius: float,
                 deadline: Deadline) -> tuple[ScaledFilter | None, int]:
    """One convex-concave step about ``current``; returns the new filter and solves."""
    n = current.structure.order
    rows = affine_rows(problem, current, frequencies, free_denominator=True)
    transform = rows.conditioning_transform()
    rows_t = rows.transformed(transform)
    # rho(inf) - 1 = da'_n / a'_n, in the coordinates y
    leading = transform[n - 1, :] / current.denominator[-1]
    cone_form = settings.cone_form

    domain = domain_of(problem)

    def achieved(y: NDArray) -> float:
        candidate = apply_step(current, transform @ y, free_denominator=True)
        if not domain.is_stable(candidate.poles()):
            return 0.0
        return rows_t.achieved_gamma(y, cone_form)

    start_gamma = rows_t.achieved_gamma(np.zeros(rows_t.n_variables), cone_form)
    stability = domain.stability_grid(frequencies, current.poles())
    # rho only: the weights need not be known on the stability grid (frequency data)
    stability_rows = (denominator_rows(current, domain.variable(stability)) @ transform).real
    result = search_gamma(
        lambda g: solve_peak(rows_t, g, settings.solver, cone_form, trust_radius=trust_radius,
                             leading_row=leading, time_limit=deadline.remaining(),
                             stability_rows=stability_rows),
        achieved, search, deadline, lower=start_gamma, best=np.zeros(rows_t.n_variables),
    )
    if result.best is None or not result.lower > start_gamma:
        return None, result.n_solves
    candidate = apply_step(current, transform @ result.best, free_denominator=True)
    # re-scale the variable for the new poles (a_0 unchanged, so a_i = b_i is kept)
    return ScaledFilter.from_denominator(candidate.coefficients().denominator, current.structure,
                                         candidate.coefficients().numerator[
                                             current.structure.internal_model_order + 1:]), \
        result.n_solves


#: Frequencies of an active grid kept for the next update: those where the filter's
#: admissible gamma is within this factor of its gridded gamma (the rest is re-added
#: by the certificate if needed; this keeps the programs small).
NEAR_ACTIVE_FACTOR = 2.0


def _near_active(problem: StackedProblem, result: FixedPoleResult) -> NDArray[np.float64]:
    """The frequencies of ``result.active_grid`` that are near-binding for its filter."""
    omega = result.active_grid
    rows = affine_rows(problem, result.filter, omega)
    ratios = rows.ratios(np.zeros(rows.n_variables))
    keep = ratios <= NEAR_ACTIVE_FACTOR * max(result.gridded_gamma, np.min(ratios))
    return omega[keep]


def _checked_step(problem: StackedProblem, current: ScaledFilter, frequencies: NDArray,
                  settings: FixedPoleSettings, trust_radius: float,
                  deadline: Deadline) -> tuple[ScaledFilter | None, NDArray, int]:
    """A convex-concave step whose result holds on the base grid (cutting planes)."""
    solves = 0
    radius = trust_radius
    for _ in range(settings.max_refinements):
        step, spent = _update_step(problem, current, frequencies, settings, settings.search,
                                   radius, deadline)
        if step is None and radius > trust_radius / STALL_SHRINK**2 and not deadline.expired():
            # a stalled or fruitless step: retry once in a smaller trust region
            radius /= STALL_SHRINK
            solves += spent
            continue
        solves += spent
        if step is None or deadline.expired():
            return step, frequencies, solves
        gridded = affine_rows(problem, step, frequencies).achieved_gamma(
            np.zeros(step.structure.free_coefficients), settings.cone_form)
        omega = base_grid(problem, settings, step.poles())
        rows = affine_rows(problem, step, omega)
        ratios = rows.ratios(np.zeros(rows.n_variables), settings.cone_form)
        worst = local_minima(ratios, gridded * (1.0 - settings.certificate_tolerance),
                              settings.max_added)
        if worst.size == 0:
            return step, frequencies, solves
        frequencies = np.unique(np.concatenate([frequencies, omega[worst]]))
    return None, frequencies, solves


def update_poles(
    problem: StackedProblem,
    start: FixedPoleResult,
    settings: FixedPoleSettings,
    deadline: Deadline,
    max_updates: int,
    trust_radius: float,
    update_tolerance: float,
) -> PoleUpdates:
    """Raise gamma by convex-concave pole updates from a certified fixed-pole design.

    Parameters
    ----------
    problem : StackedProblem
        The weights.
    start : FixedPoleResult
        A certified design (its filter is the first linearisation point).
    settings : FixedPoleSettings
        Settings of the update searches and of the certified re-solves.
    deadline : Deadline
        Wall-clock budget.
    max_updates : int
        Bound on the number of updates.
    trust_radius : float
        r in (0, 1) of |N / N_k - 1| <= r.
    update_tolerance : float
        Relative gain in verified gamma below which the updates stop.

    Returns
    -------
    PoleUpdates
        The best certified design found (never worse than ``start``).
    """
    best = start
    path = [start.verified_gamma]
    solves = 0
    accepted = 0
    status, message = Status.ITERATION_LIMIT, f"max_pole_updates={max_updates} reached"
    frequencies = _near_active(problem, best)
    retried = False
    while accepted < max_updates:
        if deadline.expired():
            status, message = Status.TIME_LIMIT, f"time limit of {deadline.time_limit} s reached"
            break
        step, frequencies, spent = _checked_step(problem, best.filter, frequencies, settings,
                                                 trust_radius, deadline)
        solves += spent
        if step is None:
            if deadline.expired():
                status, message = Status.TIME_LIMIT, f"time limit of {deadline.time_limit} s reached"
            else:
                status, message = Status.CONVERGED, "the convex-concave step found no higher gamma"
            break
        grid = base_grid(problem, settings, step.poles())
        result = design_fixed_poles(problem, step, settings, deadline, grid=grid,
                                    active=frequencies)
        solves += result.n_solves
        if result.verified_gamma <= best.verified_gamma:
            if deadline.expired():
                status, message = Status.TIME_LIMIT, f"time limit of {deadline.time_limit} s reached"
                break
            if retried:
                status, message = Status.CONVERGED, "the updated poles gave no higher verified gamma"
                break
            # the step exploited frequencies the certificate has now found: retry once
            frequencies = np.unique(np.concatenate([frequencies, result.active_grid]))
            retried = True
            continue
        retried = False
        gain = result.verified_gamma / best.verified_gamma - 1.0
        best = result
        accepted += 1
        path.append(result.verified_gamma)
        frequencies = _near_active(problem, best)
        if gain < update_tolerance:
            status, message = Status.CONVERGED, f"gain {gain:.2g} below update_tolerance"
            break
    return PoleUpdates(result=best, gamma_path=tuple(path), n_updates=accepted, n_solves=solves,
                       status=status, message=message)

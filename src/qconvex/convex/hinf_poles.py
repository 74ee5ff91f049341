"""Fixed poles from the H-infinity design: the full-order Q reduced to order n.

The full-order H-infinity Q of (29) (paper Section 1, :mod:`qconvex.hinf`) reaches
the physical limit for its relative degree; its poles are therefore a natural start
for the fixed-pole convex routes (with the optimal poles the SOCP's numerator can
only match or beat the H-infinity numerator at order n).  Two things stand in the
way, and the rules below handle them.

Artefact poles
--------------
Some poles of the synthesised Q belong to the synthesis, not to the problem:

* at the optimum gamma* one pole of Q is at infinity (U1 is singular,
  :mod:`qconvex.hinf.riccati`); the filter is built slightly inside the boundary,
  where that pole is finite but far out (measured on the two-inertia joint:
  1.6e5-2.4e5 rad/s for q = 0, 1, 2, against 7500 rad/s for the highest corner of
  the weights, while the next pole sits at 2100 rad/s);
* a control-effort row eps |u| puts poles near the frequency where it takes over
  (measured: around 1e6 rad/s).

Kept as fixed poles they make the robustness bound ||W_TD Q|| < 1 infeasible at any
order below the full one (measured: every order, q = 0, 1, 2, when n < full order),
since between the slow poles and the artefact Q rolls off too slowly for an
improper W_TD.  **Rule**: a pole faster than ``ARTEFACT_RATIO`` times the highest
characteristic frequency of the weights is an artefact.  Its modes are split off
(ordered real Schur form and a Sylvester equation, i.e. a modal decomposition);
the remaining slow part, of order r, is what is reduced.  When n > r, the n - r
missing poles are *moved* to that threshold, ARTEFACT_RATIO x highest corner: real
poles faster than everything the weights describe, where the SOCP can still use
them for roll-off.

A sampled problem (a :mod:`domain <qconvex.domains>` with a ``sampling_time``:
filters in the delta operator, stable inside the disc |1 + Ts p| < 1) caps the
threshold at 1 / Ts: a delta-pole beyond it is a z-pole left of z = 0 (the
synthesis' runaway pole sits near z = -1), and the moved poles go to z = 0, the
fastest stable pole; its balanced truncation is the discrete-time one.

Reduction to order n
--------------------
* n >= r: the r slow poles, plus the moved ones;
* n < r: balanced truncation (SLICOT AB09AD) of the slow part to order n.  The
  numerator is not reused: the SOCP chooses the best one for the fixed poles.

Measured on the two-inertia joint (``benchmarks/socp_vs_limit.py``): for n >= r the
SOCP at these poles reaches 0.999-1.000 of the verified H-infinity limit, above the
family start with pole updates; for n < r the truncated poles make the robustness
bound infeasible (Hankel-norm closeness of Q says nothing about |W_TD Q| where
|W_TD| is large), so there the default search keeps the families.

This module is an algorithm: it does not import the routes.  The synthesis it starts
from is handed in (``synthesise``, :class:`qconvex.routes.hinf.HinfRoute` in
:mod:`qconvex.routes.pole_choice`).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1 (the full-order H-infinity Q-filter).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996 (balanced truncation; SLICOT AB09AD).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import scipy.linalg
import slycot
from numpy.typing import ArrayLike, NDArray

from ..domains import domain_of
from ..errors import SolverError
from ..limits import Deadline
from ..problem import InnerLoopProblem
from ..qfilter import FilterCoefficients
from ..results import GammaBracket, Status
from ..structure import Structure

__all__ = ["HinfPoles", "hinf_poles", "split_artefacts", "drop_fastest", "ARTEFACT_RATIO", "Synthesis"]

#: The full-order H-infinity synthesis :func:`hinf_poles` starts from:
#: ``synthesise(problem, structure, deadline)`` returns an outcome with ``filter``
#: (FilterCoefficients), ``upper_bound``, ``n_solves`` and ``details.full_order_gamma``,
#: as :meth:`qconvex.routes.hinf.HinfRoute.solve` does (the route layer passes it in).
Synthesis = Callable[[InnerLoopProblem, Structure, Deadline], Any]

#: A pole of the H-infinity Q faster than this times the highest characteristic
#: frequency of the weights is a synthesis artefact (see the module notes).  Measured
#: on the two-inertia joint: the artefacts sit 21-32 times above the highest corner,
#: the fastest genuine pole 3.6 times below it.
ARTEFACT_RATIO = 10.0


@dataclass(frozen=True)
class HinfPoles:
    """The n fixed poles taken from the full-order H-infinity Q.

    Attributes
    ----------
    poles : ndarray of complex
        The n poles (rad/s), stable and closed under conjugation.
    reduction : str
        "slow poles" (n = r), "slow poles + moved" (n > r) or "balanced truncation" (n < r).
    full_order_poles : tuple of complex
        Poles of the full-order Q (rad/s).
    artefacts : tuple of complex
        The poles classed as artefacts (rad/s).
    threshold : float
        ARTEFACT_RATIO x the highest characteristic frequency (rad/s; the frequency
        scale of Q when the weights have none); the moved poles sit there.
    slow_order : int
        r, the order of the full-order Q without its artefacts.
    slow_poles : tuple of complex
        Those r poles (rad/s).
    limit_gamma : float
        Verified gamma of the full-order Q (the H-infinity limit for k).
    upper : float or None
        Certified upper bound on the gamma of every stable Q of relative degree >= k
        (None when the H-infinity route has none).
    riccati_tests : int
        Riccati tests the H-infinity search spent.
    full_filter : FilterCoefficients or None
        The full-order Q itself (a start of the pole search for n >= its order:
        embedded exactly, where a fixed-pole program at its poles may lose it to
        the conditioning of poles spread over many decades).
    """

    poles: NDArray[np.complex128]
    reduction: str
    full_order_poles: tuple[complex, ...]
    artefacts: tuple[complex, ...]
    threshold: float
    slow_order: int
    limit_gamma: float
    upper: float | None
    riccati_tests: int
    slow_poles: tuple[complex, ...] = ()
    full_filter: FilterCoefficients | None = None


def split_artefacts(coefficients: FilterCoefficients, threshold: float) -> tuple[
        NDArray, NDArray, NDArray, NDArray]:
    """The slow part (poles with |p| <= threshold) of a filter, by modal decomposition.

    Parameters
    ----------
    coefficients : FilterCoefficients
        The filter Q.
    threshold : float
        rad/s.

    Returns
    -------
    a, b, c : ndarray
        Realisation of the slow part in s' = s / w0 (w0 = ``coefficients.frequency_scale``).
    artefacts : ndarray of complex
        The poles above the threshold (rad/s).

    Notes
    -----
    With the ordered real Schur form Z' A Z = [[T11, T12], [0, T22]] (slow block
    first), X solving T11 X - X T22 = -T12 block-diagonalises A, and the slow part
    is (T11, B1 - X B2, C1) with [B1; B2] = Z'B and [C1, C2] = C Z.
    """
    w0 = coefficients.frequency_scale
    system = coefficients.q_realization(w0)
    limit = float(threshold) / w0
    t, z, slow = scipy.linalg.schur(system.a, output="real",
                                    sort=lambda re, im: bool(np.hypot(re, im) <= limit))
    bz, cz = z.T @ system.b, system.c @ z
    t11, t12, t22 = t[:slow, :slow], t[:slow, slow:], t[slow:, slow:]
    artefacts = np.linalg.eigvals(t22) * w0 if slow < t.shape[0] else np.zeros(0, dtype=complex)
    if slow == 0 or slow == t.shape[0]:
        return t11, bz[:slow], cz[:, :slow], artefacts
    x = scipy.linalg.solve_sylvester(t11, -t22, -t12)
    return t11, bz[:slow] - x @ bz[slow:], cz[:, :slow], artefacts


def _truncated_poles(a: NDArray, b: NDArray, c: NDArray, order: int,
                     step: float | None = None) -> NDArray:
    """Poles (in s') of the order-n balanced truncation of (a, b, c) (SLICOT AB09AD).

    ``step``: for a delta-operator realisation, Ts / (the scale of s'): the
    truncation is then the discrete-time one of (I + step a, step b, c), and its
    z-poles are returned as (z - 1) / step.
    """
    n = a.shape[0]
    dico = "C" if step is None else "D"
    if step is not None:
        a, b = np.eye(n) + step * a, step * b
    try:
        nr, a_r, *_ = slycot.ab09ad(dico, "B", "N", n, 1, 1, a.copy(), b.copy(), c.copy(),
                                    nr=order, tol=0.0)
    except Exception as error:  # slycot raises its own error classes
        raise SolverError(f"balanced truncation (AB09AD) of the H-infinity Q failed: {error}",
                          bracket=GammaBracket(0.0, None), status=Status.SOLVER_FAILED) from error
    if nr != order:
        raise SolverError(
            f"balanced truncation of the H-infinity Q gave order {nr}, not n = {order} (the "
            f"slow part is of minimal order {nr})",
            bracket=GammaBracket(0.0, None), status=Status.SOLVER_FAILED,
        )
    poles = np.linalg.eigvals(a_r[:nr, :nr])
    return poles if step is None else (poles - 1.0) / step


def hinf_poles(problem: InnerLoopProblem, structure: Structure, deadline: Deadline,
               artefact_ratio: float = ARTEFACT_RATIO, *, synthesise: Synthesis) -> HinfPoles:
    """The n poles of the full-order H-infinity Q without artefacts, reduced to order n.

    Parameters
    ----------
    problem : InnerLoopProblem
        Rational weights (the H-infinity route needs states).
    structure : Structure
        Omega(n, k, q): the synthesis uses k and q, the reduction n.
    deadline : Deadline
        Budget of the H-infinity search.
    artefact_ratio : float, optional
        See :data:`ARTEFACT_RATIO`.
    synthesise : callable
        The full-order H-infinity synthesis (:data:`Synthesis`), run at
        Omega(k + q, k, q).

    Returns
    -------
    HinfPoles

    Raises
    ------
    InfeasibleError, SolverError, TimeLimitError
        When the H-infinity search finds no verified filter (as ``method="hinf"``),
        or the balanced truncation fails.
    InvalidStructureError, InvalidWeightError
        When the H-infinity route cannot take the problem (e.g. frequency-data
        weights, or fewer than q + 1 integrators in W_C).

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, integral_weight, makeweight
    >>> from qconvex.limits import Deadline
    >>> from qconvex.routes.hinf import HinfRoute
    >>> problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> start = hinf_poles(problem, Structure(3, 2, 0), Deadline(10.0), synthesise=HinfRoute().solve)
    >>> start.poles.size, bool(all(start.poles.real < 0))
    (3, True)
    """
    if not (np.isfinite(artefact_ratio) and artefact_ratio > 0):
        raise ValueError(f"artefact_ratio must be finite and > 0, got {artefact_ratio!r}")
    k, q, n = structure.relative_degree, structure.internal_model_order, structure.order
    full = synthesise(problem, Structure(k + q, k, q), deadline)
    coefficients = full.filter
    corners = problem.characteristic_frequencies()
    top = float(corners[-1]) if corners.size else coefficients.frequency_scale
    threshold = artefact_ratio * top
    sampling_time = getattr(domain_of(problem), "sampling_time", None)
    if sampling_time is not None:
        threshold = min(threshold, 1.0 / sampling_time)   # z = 0 (see the module notes)
    a, b, c, artefacts = split_artefacts(coefficients, threshold)
    w0 = coefficients.frequency_scale
    r = a.shape[0]
    slow_poles = np.linalg.eigvals(a) * w0 if r else np.zeros(0, dtype=complex)
    if n >= r:
        poles = np.concatenate([slow_poles, np.full(n - r, -threshold, dtype=complex)])
        reduction = "slow poles" if n == r else "slow poles + moved"
    else:
        step = None if sampling_time is None else sampling_time * w0
        poles = _truncated_poles(a, b, c, n, step) * w0
        reduction = "balanced truncation"
    return HinfPoles(
        poles=poles, reduction=reduction,
        full_order_poles=tuple(complex(p) for p in coefficients.poles()),
        artefacts=tuple(complex(p) for p in artefacts), threshold=float(threshold),
        slow_order=r, limit_gamma=float(full.details.full_order_gamma),
        upper=full.upper_bound, riccati_tests=int(full.n_solves),
        slow_poles=tuple(complex(p) for p in slow_poles), full_filter=coefficients,
    )


def drop_fastest(poles: ArrayLike, order: int) -> NDArray[np.complex128]:
    """The ``order`` slowest of the poles: the fastest are dropped one at a time.

    Dropping one pole of a complex pair leaves its partner as a real pole at the
    pair's magnitude.  This is the start of the default pole search for n < r (see
    Notes).

    Parameters
    ----------
    poles : array_like
        Stable, conjugate-closed poles (rad/s), at least ``order`` of them.
    order : int
        n >= 1.

    Returns
    -------
    ndarray of complex
        n stable, conjugate-closed poles.

    Notes
    -----
    For n < r, balanced truncation keeps the Hankel-dominant modes of Q, but
    ||W_TD Q|| < 1 lives where |W_TD| is large, above the band, and the truncated
    poles violate it (measured: infeasible on the two-inertia joint, every q).  The
    fastest poles of the H-infinity Q mostly shape that roll-off (several sit at
    zeros of W_TD); dropping them and scaling the rest down
    (:func:`qconvex.convex.poles.scale_search`) gives a feasible start near the
    optimum of order n: measured on the joint, (n, k, q) = (5, 2, 1), it leads the
    pole search to 0.973 of the H-infinity limit, against 0.830 for the former
    default (family start with convex-concave updates).

    Examples
    --------
    >>> drop_fastest([-1.0, -10.0 + 10.0j, -10.0 - 10.0j], 2).tolist()
    [(-14.142135623730951+0j), (-1+0j)]
    """
    values = [complex(p) for p in np.asarray(poles, dtype=complex).ravel()]
    if not 1 <= order <= len(values):
        raise ValueError(f"order must be in [1, {len(values)}], got {order!r}")
    values.sort(key=lambda p: (-abs(p), p.imag))
    while len(values) > order:
        dropped = values.pop(0)
        if dropped.imag != 0.0:
            partner = min(range(len(values)), key=lambda i: abs(values[i] - dropped.conjugate()))
            values[partner] = complex(-abs(values[partner]), 0.0)
            values.sort(key=lambda p: (-abs(p), p.imag))
    return np.array(values, dtype=complex)

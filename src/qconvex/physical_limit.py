"""The physical limit: the full-order H-infinity optimum of (29) for a relative degree.

With a stable pseudo plant the H-infinity synthesis ranges over every stable Q of
relative degree >= k (Q = P~ Y, Y stable: :mod:`qconvex.hinf.pseudo_plant`), so its
optimum bounds the gamma of any fixed-order filter of Omega(n, k, q), whatever n and
q.  :func:`hinf_limit` runs the H-infinity route
at full order and returns both ends of what is known:

* ``gamma``: the verified gamma of (29) that the full-order Q reaches on the user's
  original problem (exact integrators), from :func:`qconvex.evaluate`;
* ``upper``: the smallest gamma the Riccati test declared infeasible for the
  *relaxed* problem (see below), an upper bound on gamma for every stable Q of
  relative degree >= k on the original problem.

What ``upper`` bounds, precisely
--------------------------------
The relaxed problem is (6) with the pseudo plant 1/(s/p + 1)^e, e = max(excess of
W_TD, 0) <= k, no control-effort row, and W_C regularised as in (8),
|W_C,lambda(jw)| <= |W_C(jw)|.  Its Q = P~ Y range over all stable Q of relative
degree >= e, a superset of those of relative degree >= k, and any Q feasible for
the original problem at gamma is feasible for the regularised one.  Hence the
optimum of (29) over stable Q of relative degree >= k, and with it the gamma of
every filter in every Omega(n, k, q), is < ``upper`` (up to the numerical accuracy
of the Riccati test, whose verdicts are trusted only outside noise; see
:mod:`qconvex.hinf.riccati`).  When W_TD is strictly proper and W_C strictly proper
the relaxed problem has D12 = 0 and no certified bound exists: ``upper`` then falls
back to the synthesis problem's bound and ``upper_certified`` is False.

Other problem families
----------------------
A problem family registers how its limit is designed (:func:`register_limit_family`):
the closed-loop problem (20) (:mod:`qconvex.closed_loop`) asks the H-infinity route
for ``formulation="direct"``, the full-order synthesis of (20) itself, a
model-matching problem like (29); its ``upper`` bounds the gamma of (20) of every
stable Q of relative degree >= k for the whole loop, so every route of that family,
through (29) or not, is measured against it.  The sampled problem
(:mod:`qconvex.sampled`) synthesises on its exact w-plane image with the pseudo
plant ((2/Ts - w)/(2/Ts + w))^k (:mod:`qconvex.sampled.hinf`); its ``upper`` bounds
every stable Q(z) of relative degree >= k in samples on the whole unit circle.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Sections 1 and 2.
.. [2] K. Glover and J. C. Doyle, "State-space formulae for all stabilizing
   controllers that satisfy an H-infinity-norm bound and relations to risk
   sensitivity", Systems & Control Letters 11 (1988) 167-172.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from .pipeline import design
from .problem import InnerLoopProblem
from .results import Design, SolverStatistics
from .structure import Structure
from .weights import RationalWeight

__all__ = ["HinfLimit", "hinf_limit", "LimitFamily", "register_limit_family"]


@dataclass(frozen=True)
class LimitFamily:
    """How :func:`hinf_limit` designs the limit of one problem family.

    Attributes
    ----------
    default_internal_model_order : callable
        problem -> q when the caller gives none.
    design_options : mapping
        Options added to the call of :func:`qconvex.design` (e.g. the closed-loop
        ``formulation="direct"``).
    equation : str
        The paper's equation whose limit it is, for summaries.
    """

    default_internal_model_order: Callable[[Any], int]
    design_options: Mapping[str, object] = field(default_factory=dict)
    equation: str = "(29)"


def _inner_loop_internal_model_order(problem: InnerLoopProblem) -> int:
    """(Integrators of W_C) - 1, at least 0: q + 1 integral factors in W_C."""
    performance = problem.performance
    integrators = performance.integrators if isinstance(performance, RationalWeight) else 0
    return max(integrators - 1, 0)


_FAMILIES: dict[type, LimitFamily] = {InnerLoopProblem: LimitFamily(_inner_loop_internal_model_order)}


def register_limit_family(problem_type: type, family: LimitFamily) -> None:
    """Tell :func:`hinf_limit` how to design the limit of ``problem_type`` (families call this)."""
    _FAMILIES[problem_type] = family


def _family(problem: object) -> LimitFamily:
    for problem_type in type(problem).__mro__:
        if problem_type in _FAMILIES:
            return _FAMILIES[problem_type]
    raise TypeError(
        f"hinf_limit takes an InnerLoopProblem or a registered problem family "
        f"({', '.join(t.__name__ for t in _FAMILIES)}), got {type(problem).__name__}"
    )


@dataclass(frozen=True, repr=False)
class HinfLimit:
    """The full-order H-infinity optimum of (29) for one relative degree.

    Attributes
    ----------
    gamma : float
        Verified gamma of (29) of the full-order Q (``design.gamma``).
    upper : float or None
        Upper bound on gamma over all stable Q of relative degree >= k on the
        original problem (see the module notes); None if no rejected gamma was found.
    upper_certified : bool
        True when ``upper`` is the relaxed (certified) bound; False when it is the
        synthesis problem's bound (with the control-effort row), which bounds that
        problem only.
    claimed_gamma : float
        The Riccati optimum of the synthesis problem (largest gamma accepted).
    relative_degree : int
        k.
    internal_model_order : int
        q of the structure used (q + 1 = number of integrators of W_C, at least 0).
    design : Design or ClosedLoopDesign
        The design of the full-order Q (a ClosedLoopDesign for a closed-loop problem,
        whose gamma is that of (20)).
    statistics : SolverStatistics
        Time, Riccati tests, status of the search.
    equation : str
        The problem whose limit it is: "(29)", or "(20)" for a closed-loop problem.
    """

    gamma: float
    upper: float | None
    upper_certified: bool
    claimed_gamma: float
    relative_degree: int
    internal_model_order: int
    design: Any
    statistics: SolverStatistics
    equation: str = "(29)"

    @property
    def gap(self) -> float | None:
        """(upper - gamma) / upper: how far the verified figure is from the bound."""
        if self.upper is None or self.upper == 0:
            return None
        return (self.upper - self.gamma) / self.upper

    def summary(self) -> str:
        """A short table."""
        rows = [
            ("limit of", self.equation),
            ("relative degree k, q", f"{self.relative_degree}, {self.internal_model_order}"),
            ("gamma (verified)", f"{self.gamma:.7g}"),
            ("gamma (Riccati claim)", f"{self.claimed_gamma:.7g}"),
            ("upper bound", "-" if self.upper is None else
             f"{self.upper:.7g} ({'certified' if self.upper_certified else 'synthesis problem'})"),
            ("full order", str(self.design.coefficients.order)),
            ("time", f"{self.statistics.wall_time:.3g} s"),
            ("status", self.statistics.status.value),
        ]
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        upper = "None" if self.upper is None else f"{self.upper:.6g}"
        return (f"HinfLimit(k={self.relative_degree}, gamma={self.gamma:.6g}, upper={upper}, "
                f"claimed_gamma={self.claimed_gamma:.6g})")

    def __str__(self) -> str:
        return self.summary()


def hinf_limit(
    problem: object,
    relative_degree: int,
    internal_model_order: int | None = None,
    **options: object,
) -> HinfLimit:
    """The full-order H-infinity optimum of (29): the upper limit for relative degree k.

    Parameters
    ----------
    problem : InnerLoopProblem, ClosedLoopProblem or qconvex.sampled.SampledProblem
        Rational weights W_C (q + 1 integrators, or none) and W_TD; or a closed-loop
        problem (Pn, C, W_T, W_SD), whose limit is that of (20) itself (default q:
        (integrators of W_SD) - 1, at least 0); or a sampled problem with discrete
        rational weights, whose limit holds on the unit circle (k in samples;
        default q: (integrators of W_C at z = 1) - 1, at least 0).
    relative_degree : int
        k >= 1.
    internal_model_order : int, optional
        q; default: (number of integrators of W_C) - 1, at least 0.
    **options
        Options of :class:`qconvex.routes.hinf.HinfRoute` (``reduce_order`` is not
        accepted: the limit is the full-order filter).

    Returns
    -------
    HinfLimit

    Raises
    ------
    InfeasibleError, SolverError, TimeLimitError
        As :func:`qconvex.design` with ``method="hinf"`` (they carry the bracket).
    TypeError
        For ``reduce_order`` or an unknown option.

    See Also
    --------
    qconvex.design : ``method="hinf"``, the route it runs at full order.

    Examples
    --------
    >>> import control
    >>> from qconvex import InnerLoopProblem, hinf_limit
    >>> s = control.tf("s")
    >>> limit = hinf_limit(InnerLoopProblem(2 / s, 0.05 * s), relative_degree=1)
    >>> abs(limit.gamma - 10.0) < 1e-2 and limit.upper >= 10.0  # gamma* = 1/(a c) = 10
    True
    """
    if "reduce_order" in options:
        raise TypeError("hinf_limit returns the full-order filter; reduce_order is not an option")
    family = _family(problem)
    if internal_model_order is None:
        internal_model_order = family.default_internal_model_order(problem)
    k, q = int(relative_degree), int(internal_model_order)
    structure = Structure(k + q, k, q)
    result = design(problem, structure, method="hinf", **{**family.design_options, **options})
    details = result.details
    certified = getattr(details, "relaxed_upper", None)
    upper = certified if certified is not None else getattr(details, "riccati_upper", None)
    return HinfLimit(
        gamma=result.gamma, upper=upper, upper_certified=certified is not None,
        claimed_gamma=float(result.claimed_gamma), relative_degree=k, internal_model_order=q,
        design=result, statistics=result.statistics, equation=family.equation,
    )

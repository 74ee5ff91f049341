"""The route interface every design method implements.

A route is a small frozen dataclass: its fields are the method's settings (with
their defaults defined once, here or in the route), and :meth:`Route.solve` takes
the data (problem and structure) and returns a :class:`RouteOutcome`.  Verification
is *not* a route's job: :func:`qconvex.design` evaluates every outcome with the
independent evaluator, checks the structure and builds the :class:`Design`.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import ClassVar, Mapping

from ..limits import Deadline
from ..problem import InnerLoopProblem
from ..qfilter import FilterCoefficients
from ..results import RouteDetails, Status
from ..structure import Structure

__all__ = ["Route", "RouteOutcome"]


@dataclass(frozen=True)
class RouteOutcome:
    """What a route found, before independent verification.

    Attributes
    ----------
    filter : FilterCoefficients
        The best filter found (the one to verify and return).
    claimed_gamma : float or None
        The route's own figure for it (gridded gamma, Riccati gamma), if any.
    upper_bound : float or None
        An upper bound on the route's optimum, if the route knows one.
    n_solves, n_iterations : int
        Work done.
    status : Status
        How the search ended.
    message : str
        Details on the status.
    details : RouteDetails
        Route-specific record.
    """

    filter: FilterCoefficients
    claimed_gamma: float | None
    upper_bound: float | None
    n_solves: int
    n_iterations: int
    status: Status
    message: str
    details: RouteDetails


@dataclass(frozen=True)
class Route(abc.ABC):
    """A design method for problem (29) (subclass and add to ``qconvex.pipeline.ROUTES``).

    Attributes
    ----------
    name : str
        The ``method=`` string.
    honours_order : bool
        Whether the returned filter has exactly the requested order n (the
        full-order H-infinity route does not; it honours k and q only).
    requires_classical_structure : bool
        Whether the method only fits structures with n = k + q (no free numerator
        coefficient), as the classical filters.
    honours_internal_model : bool
        Whether the returned filter has a_i = b_i for i <= q (the regularised
        H-infinity filter of (8) does not; its design reports the q it has).
    designs_sampled : bool
        Whether the route designs sampled filters Q(z) in the delta operator for a
        :class:`qconvex.sampled.SampledProblem` (everything it evaluates goes through
        the problem; the LMI takes the problem's rows in delta, the H-infinity
        synthesis its exact w-plane image).
    solves_closed_loop : bool
        Whether the route solves the closed-loop problem (20) directly, on its rows
        :class:`qconvex.closed_loop.rows.ClosedLoopRows` (a constant part W_T T0 in
        the robustness row); the others go through (29) with derived weights.
    closed_loop_formulation : str
        The ``formulation=`` a closed-loop design takes when none is given:
        ``"direct"`` for the routes made for (20) on a grid, ``"sufficient"`` for the
        others (the H-infinity route solves (20) directly only when asked, the
        paper's route through (29) being its reference).
    needs_rational_weights : bool
        Whether the route needs rational weights (state-space models); the others
        also take frequency-response data.

    renamed_options : mapping
        Old option names still accepted by :func:`qconvex.pipeline.make_route`, with
        a DeprecationWarning, mapped to their current names.

    The first two flags may be overridden by an instance property (read as
    ``route.honours_order``), when they depend on the route's options.
    """

    name: ClassVar[str]
    honours_order: ClassVar[bool] = True
    honours_internal_model: ClassVar[bool] = True
    requires_classical_structure: ClassVar[bool] = False
    designs_sampled: ClassVar[bool] = False
    solves_closed_loop: ClassVar[bool] = False
    closed_loop_formulation: ClassVar[str] = "sufficient"
    needs_rational_weights: ClassVar[bool] = False
    renamed_options: ClassVar[Mapping[str, str]] = {}

    @abc.abstractmethod
    def solve(self, problem: InnerLoopProblem, structure: Structure, deadline: Deadline) -> RouteOutcome:
        """Search for the best filter of ``structure`` on ``problem`` within ``deadline``."""

"""The fixed-pole convex route of (29): gridded SOCP, gamma search, certificate, pole choice.

``design(problem, structure, method="socp", poles=..., **options)``:

1. the denominator N is fixed (given poles, a given polynomial, a named family at
   a bandwidth, or ``poles="hinf"``: the poles of the full-order H-infinity Q
   without its artefacts, reduced to order n, :mod:`qconvex.convex.hinf_poles`) or
   chosen (the default pole search of :mod:`qconvex.routes.pole_choice`);
2. the free numerator coefficients b_{q+1}..b_m are found by one cone program per
   grid, "minimise 1/gamma^2" (:mod:`qconvex.convex.direct`: two second-order cones
   per grid frequency for the stacked norm of (29), or separate cones), backed by the
   gamma search of :mod:`qconvex.convex.gamma_search` on the peak program of
   :mod:`qconvex.convex.socp` when it does not end solved, in the well-conditioned
   coordinates of :mod:`qconvex.convex.parametrization`;
3. the grid is refined until the continuous-frequency gamma (the exact evaluator)
   is within ``certificate_tolerance`` of the gridded one
   (:mod:`qconvex.convex.certificate`);
4. the filter is assembled with :func:`qconvex.make_q_filter` (a_i = b_i bit for
   bit) and :func:`qconvex.design` verifies it.

The poles are chosen by :mod:`qconvex.routes.pole_choice` (shared with
``method="lmi"``), the options are :class:`~qconvex.routes.convex_common.ConvexRouteOptions`.

References
----------
.. [1] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, section 4.4.2.
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..limits import Deadline
from ..problem import StackedProblem
from ..structure import Structure
from .base import RouteOutcome
from .convex_common import HINF_POLES, POLE_SEARCHES, ConvexRouteOptions, SocpDetails
from .pole_choice import PoleChoice, choose_poles

__all__ = ["SocpRoute", "SocpDetails", "PoleChoice", "choose_poles", "ConvexRouteOptions",
           "HINF_POLES", "POLE_SEARCHES"]


@dataclass(frozen=True)
class SocpRoute(ConvexRouteOptions):
    """Fixed-pole gridded SOCP with gamma search and continuous certificate.

    See :class:`ConvexRouteOptions` for the options and the module docstring for
    the method.

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(1, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> result = design(problem, Structure(4, 2, 1), method="socp", poles="binomial",
    ...                 bandwidth=20.0)
    >>> result.gamma > 300 and result.details.certified
    True
    """

    name: ClassVar[str] = "socp"
    designs_sampled: ClassVar[bool] = True
    solves_closed_loop: ClassVar[bool] = True
    closed_loop_formulation: ClassVar[str] = "direct"

    def solve(self, problem: StackedProblem, structure: Structure, deadline: Deadline) -> RouteOutcome:
        """Choose or fix the poles, solve and certify; see the module docstring.

        ``problem`` is (29) or any other stacked problem (the closed-loop rows of
        (20) are solved directly this way).
        """
        choice = choose_poles(self, problem, structure, deadline)
        result = choice.result
        note = "" if result.certified else (
            "frequency-data weights: solved and verified only at the data frequencies; no "
            "certificate between them is possible")
        details = SocpDetails(
            cone_form=self.cone_form, pole_source=choice.source, family=choice.family,
            bandwidth=choice.bandwidth, poles=tuple(complex(p) for p in result.filter.poles()),
            gridded_gamma=result.gridded_gamma, grid_size=int(result.active_grid.size),
            base_grid_size=result.base_grid_size, n_refinements=result.n_refinements,
            certified=result.certified, upper_bound=result.upper, gamma_path=choice.gamma_path,
            n_pole_updates=choice.n_updates, scan_bandwidths=choice.scan_bandwidths,
            scan_gammas=choice.scan_gammas, note=note, hinf_start_gamma=choice.hinf_start_gamma,
            hinf_note=choice.hinf_note, pole_search=choice.pole_search,
            start_sources=choice.start_sources, start_gammas=choice.start_gammas,
        )
        return RouteOutcome(
            filter=result.coefficients, claimed_gamma=result.gridded_gamma,
            upper_bound=choice.upper_bound(result.upper),
            n_solves=choice.n_solves, n_iterations=len(choice.gamma_path),
            status=choice.status, message=choice.message, details=details,
        )

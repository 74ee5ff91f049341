"""The grid-free convex route of (29): bounded-real LMI with fixed poles, gamma search.

``design(problem, structure, method="lmi", poles=..., **options)`` takes the same
pole options as ``method="socp"`` (:class:`qconvex.routes.convex_common.ConvexRouteOptions`).
The poles are fixed or chosen exactly as there (the bandwidth search and the pole
updates use the SOCP, whose solves are much cheaper than the SDP's); the free
numerator is then found by the gamma search on the KYP SDP of
:mod:`qconvex.convex.lmi`, with every candidate verified by the exact evaluator.
With ``warm_start=True`` the certified SOCP filter at the same poles is the first
lower bound, so the LMI only has to close the bracket.  Rational weights only.

A sampled problem (:class:`qconvex.sampled.SampledProblem`, filters in the delta
operator) is solved with the discrete bounded-real lemma written in delta
(:mod:`qconvex.convex.lmi_discrete`), its rows realised from the weights as rational
functions of delta (the problem's ``delta_plane``): grid-free on the whole unit circle.

References
----------
.. [1] P. Gahinet and P. Apkarian, "A linear matrix inequality approach to
   H-infinity control", International Journal of Robust and Nonlinear Control 4
   (1994) 421-448.
.. [2] S. Boyd, L. El Ghaoui, E. Feron and V. Balakrishnan, *Linear Matrix
   Inequalities in System and Control Theory*, SIAM, 1994 (the bounded-real lemma).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InvalidWeightError, SolverError, TimeLimitError
from ..domains import domain_of
from ..limits import Deadline
from ..problem import InnerLoopProblem
from ..results import GammaBracket, Status
from ..structure import Structure
from ..convex.frequency_data import affine_rows, apply_step
from ..convex.gamma_search import GammaSearchSettings, search_gamma
from ..convex.lmi import LmiProgram, affine_realization, exact_gamma
from ..convex.lmi_discrete import DeltaLmiProgram
from ..convex.parametrization import ScaledFilter
from ..convex.socp import SolverSettings
from .base import RouteOutcome
from .convex_common import ConvexRouteOptions, SocpDetails
from .pole_choice import choose_poles

__all__ = ["LmiRoute"]

#: Points of the log grid on which the LMI's orthonormal coordinates are built.
BASIS_GRID_POINTS = 200


@dataclass(frozen=True)
class LmiRoute(ConvexRouteOptions):
    """Fixed-pole bounded-real LMI (KYP) design, grid-free, with gamma search.

    Parameters
    ----------
    warm_start : bool, optional
        Start the gamma search from the certified SOCP filter at the same poles.
    (all options of :class:`~qconvex.routes.convex_common.ConvexRouteOptions`; only the
    "stacked" cone form exists for the LMI)

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> result = design(problem, Structure(3, 2, 0), method="lmi", poles="binomial",
    ...                 bandwidth=20.0)
    >>> result.gamma > 0
    True
    """

    name: ClassVar[str] = "lmi"
    needs_rational_weights: ClassVar[bool] = True
    designs_sampled: ClassVar[bool] = True
    warm_start: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.cone_form != "stacked":
            raise ValueError("method='lmi' solves the stacked norm of (29) only; "
                             f"got cone_form={self.cone_form!r}")

    def solve(self, problem: InnerLoopProblem, structure: Structure, deadline: Deadline) -> RouteOutcome:
        """Fix or choose the poles, then bisect on the KYP SDP; see the module docstring."""
        if problem.is_frequency_data:
            raise InvalidWeightError(
                "method='lmi' needs rational weights (the KYP lemma needs a state-space "
                "model); these weights are frequency-response data: use method='socp'"
            )
        choice = choose_poles(self, problem, structure, deadline)
        fixed = choice.result
        denominator = ScaledFilter(structure, fixed.filter.frequency_scale,
                                   fixed.filter.denominator,
                                   np.zeros(structure.free_coefficients))
        domain = domain_of(problem)
        omega = domain.frequency_grid(problem, BASIS_GRID_POINTS, self.grid_decades,
                                      include=np.abs(denominator.poles()))
        transform = affine_rows(problem, denominator, omega).conditioning_transform()
        solver = SolverSettings(max_iterations=self.solver_max_iterations,
                                time_limit=self.solver_time_limit)
        sampling_time = getattr(domain, "sampling_time", None)
        if sampling_time is None:
            program = LmiProgram(affine_realization(problem, denominator, transform), solver)
        else:  # delta operator: the rows realised in delta, the discrete bounded-real lemma
            system = affine_realization(problem.delta_plane, denominator, transform)
            program = DeltaLmiProgram(system, sampling_time * denominator.frequency_scale, solver)
        lower, best = 0.0, None
        if self.warm_start and fixed.coefficients is not None:
            best = np.linalg.solve(transform, fixed.filter.free_numerator) \
                if structure.free_coefficients else np.zeros(0)
            lower = exact_gamma(problem, denominator, transform, best)
        search = search_gamma(
            lambda g: program.solve(g, time_limit=deadline.remaining()),
            lambda y: exact_gamma(problem, denominator, transform, y),
            GammaSearchSettings(tolerance=self.tolerance, max_solves=self.max_solves),
            deadline, lower=lower, best=best,
        )
        if search.best is None or search.lower <= 0.0:
            bracket = GammaBracket(0.0, search.upper)
            error = TimeLimitError if search.status is Status.TIME_LIMIT else SolverError
            raise error(
                f"the LMI gamma search found no verified filter ({search.status.value}: "
                f"{search.message}; solve statuses {search.outcomes[-3:]})",
                bracket=bracket, status=search.status,
            )
        status, message, upper = search.status, search.message, search.upper
        if status is Status.STALLED and fixed.status is Status.CONVERGED:
            # The SOCP at the same poles converged on its grid: its gridded optimum
            # bounds the fixed-pole optimum (a grid relaxes the continuous constraint)
            # to the search tolerance (certified when its duals gave ``fixed.upper``).
            # An LMI stalled within that tolerance of it stalled at the optimum itself.
            bound = fixed.upper if fixed.upper is not None else fixed.gridded_gamma
            if search.lower >= bound * (1.0 - self.tolerance):
                status = Status.CONVERGED
                message = (f"at the fixed-pole optimum: the SOCP at the same poles bounds it by "
                           f"{bound:.6g} (tolerance {self.tolerance:g}); the LMI's solves "
                           f"there were inaccurate ({message})")
                if fixed.upper is not None:
                    upper = fixed.upper if upper is None else min(upper, fixed.upper)
        final = apply_step(denominator, transform @ search.best, free_denominator=False)
        feasible = [g for g, t in zip(search.gammas, search.peaks) if t <= 1.0]
        claimed = max(feasible) if feasible else search.lower
        details = SocpDetails(
            cone_form="lmi", pole_source=choice.source, family=choice.family,
            bandwidth=choice.bandwidth, poles=tuple(complex(p) for p in final.poles()),
            gridded_gamma=claimed, grid_size=0, base_grid_size=0, n_refinements=0,
            certified=True, upper_bound=upper, gamma_path=choice.gamma_path,
            n_pole_updates=choice.n_updates, scan_bandwidths=choice.scan_bandwidths,
            scan_gammas=choice.scan_gammas,
            note=f"SOCP at the same poles: verified {fixed.verified_gamma:.6g}",
            hinf_start_gamma=choice.hinf_start_gamma, hinf_note=choice.hinf_note,
        )
        return RouteOutcome(
            filter=final.coefficients(), claimed_gamma=claimed,
            upper_bound=choice.upper_bound(upper),
            n_solves=choice.n_solves + search.n_solves, n_iterations=search.n_solves,
            status=status, message=message, details=details,
        )

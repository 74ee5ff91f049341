"""What the two convex routes share: their options and the record of their design.

``method="socp"`` (:mod:`qconvex.routes.socp`) and ``method="lmi"``
(:mod:`qconvex.routes.lmi`) fix the denominator of Q and optimise the numerator; they
take the same options (:class:`ConvexRouteOptions`: the pole choice, the grid, the
gamma search, the solver's limits) and record their design the same way
(:class:`SocpDetails`).

References
----------
.. [1] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, section 4.4.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Mapping

import numpy as np

from ..convex.certificate import FixedPoleSettings
from ..convex.frequency_data import CONE_FORMS
from ..convex.gamma_search import GammaSearchSettings
from ..convex.pole_search import PoleSearchSettings
from ..convex.socp import SolverSettings
from ..families import FAMILIES
from ..results import RouteDetails
from .base import Route

__all__ = ["ConvexRouteOptions", "SocpDetails", "HINF_POLES", "DEFAULT_FAMILIES", "POLE_SEARCHES",
           "DEFAULT_POLE_UPDATES"]


#: The pole source "the poles of the H-infinity design reduced to order n".
HINF_POLES = "hinf"


#: Families whose bandwidth is searched when no poles are given.
DEFAULT_FAMILIES = ("binomial", "butterworth")


#: The pole-search methods: trust-region steps (:mod:`qconvex.convex.pole_search`,
#: the default) or convex-concave updates (:func:`qconvex.convex.poles.update_poles`).
POLE_SEARCHES = ("trust-region", "convex-concave")


#: Convex-concave updates made by default when no poles are given (0 when poles are
#: given; the trust-region search is bounded by ``pole_steps`` instead).
DEFAULT_POLE_UPDATES = 10


@dataclass(frozen=True)
class SocpDetails(RouteDetails):
    """Record of a fixed-pole convex design.

    Attributes
    ----------
    cone_form : str
        "stacked" (one cone per frequency) or "separate" (|W_TD Q| and
        gamma |W_C (1 - Q)| bounded separately); "lmi" for the grid-free route.
        (Earlier versions wrote it as ``formulation``; such files
        load, see ``renamed_fields``.)
    pole_source : str
        "poles", "denominator", "family" (given bandwidth), "bandwidth search",
        "hinf" (``poles="hinf"``), "hinf start" (the default search's best start was
        the H-infinity poles), "hinf reduced" (their n slowest, scaled, for n < r) or
        "hinf reduced + far" (their n - 1 slowest and a pole far above the band), or
        "extra start i: ..." (the i-th of ``extra_starts``).
    family : str or None
        The family of the starting poles.
    bandwidth : float or None
        Its bandwidth (rad/s).
    poles : tuple of complex
        The final poles of Q (rad/s).
    gridded_gamma : float
        The solver's gamma on the final grid (for the LMI: its own bisection figure).
    grid_size : int
        Frequencies in the final solving grid (0 for the LMI).
    base_grid_size : int
        Size of the base grid checked with numpy.
    n_refinements : int
        Certificate rounds of the final design.
    certified : bool
        True when verified on continuous frequency (False for frequency data).
    upper_bound : float or None
        Certified upper bound on the optimum for the final poles.
    gamma_path : tuple of float
        Verified gamma after the bandwidth search and after each pole update.
    n_pole_updates : int
        Accepted pole updates.
    scan_bandwidths, scan_gammas : tuple of float
        The bandwidth scan of the winning family (verified gamma; 0 = infeasible).
    note : str
        Remarks (frequency data, stopping reasons).
    hinf_start_gamma : float or None
        Verified gamma of the fixed-pole design at the H-infinity poles (0 when they
        make the robustness bound infeasible; None when not tried or the H-infinity
        route failed, see ``hinf_note``).
    hinf_note : str
        How the H-infinity poles were obtained (reduction, artefacts), or why not.
    pole_search : str
        The pole-search method ("trust-region", "convex-concave"), "" when the poles
        stayed fixed.
    start_sources : tuple of str
        The starts refined by the pole search, best first (e.g. "hinf start",
        "bandwidth search: binomial").
    start_gammas : tuple of float
        The verified gamma each of them reached (same order).
    """

    renamed_fields: ClassVar[Mapping[str, str]] = {"formulation": "cone_form"}

    cone_form: str
    pole_source: str
    family: str | None
    bandwidth: float | None
    poles: tuple[complex, ...]
    gridded_gamma: float
    grid_size: int
    base_grid_size: int
    n_refinements: int
    certified: bool
    upper_bound: float | None
    gamma_path: tuple[float, ...] = field(default=())
    n_pole_updates: int = 0
    scan_bandwidths: tuple[float, ...] = field(default=())
    scan_gammas: tuple[float, ...] = field(default=())
    note: str = ""
    hinf_start_gamma: float | None = None
    hinf_note: str = ""
    pole_search: str = ""
    start_sources: tuple[str, ...] = field(default=())
    start_gammas: tuple[float, ...] = field(default=())


@dataclass(frozen=True)
class ConvexRouteOptions(Route):
    """Options shared by the convex routes (``method="socp"`` and ``method="lmi"``).

    Parameters
    ----------
    poles : None, str or sequence of complex, optional
        None: search (the H-infinity poles if ``hinf_start``, and a bandwidth search
        over ``families``; the best ``pole_starts`` starts get the pole search); a family name
        ("binomial", "butterworth", "bessel") at ``bandwidth`` (searched if None);
        "hinf": the poles of the full-order H-infinity Q without its artefacts,
        reduced to order n (:mod:`qconvex.convex.hinf_poles`); or the n poles of Q
        (rad/s, stable, conjugate pairs).
    denominator : sequence of float, optional
        N as ascending coefficients a_0..a_n (stable); overrides ``poles``.
    bandwidth : float, optional
        Bandwidth (rad/s) of a family given by ``poles``.
    families : tuple of str, optional
        Families searched when ``poles`` is None.
    hinf_start : bool, optional
        With ``poles=None``, also try the H-infinity poles as a start (default
        True).  When their design is within ``tolerance`` of the certified
        H-infinity bound, no family can do better and the bandwidth search is
        skipped; when the H-infinity route fails, the families alone are used.
        Not used for the closed-loop rows of (20) (their constant part W_T T0 is
        outside the H-infinity synthesis of (29)).
    pole_search : {"trust-region", "convex-concave"}, optional
        How the poles are moved (see :data:`POLE_SEARCHES`).
    pole_updates : int, optional
        Bound on the accepted pole steps (trust region) or updates (convex-concave);
        0 keeps the poles (default: see Notes).
    pole_steps : int, optional
        Bound on the trust-region steps per start, accepted or not.
    pole_starts : int, optional
        With ``poles=None``: how many of the starts (best verified gamma first) the
        pole search refines.
    pole_radius : float, optional
        Initial trust radius of the trust-region steps (natural-log units of the
        pole parameters, :mod:`qconvex.convex.pole_parameters`).
    trust_radius : float, optional
        r in (0, 1) of the convex-concave trust region |N / N_k - 1| <= r.
    update_tolerance : float, optional
        Relative gain below which the pole search stops (default 1e-4).  Measured at
        n = k + q + 2 on the built-in cases, q = 0, 1, 2: against 1e-3, gamma 0.9996
        to 1.11 times as high (the searches from the family starts no longer stop on
        the slow ridges of hdd_fpw q = 1, hdd_nss_v2 q = 0, or of the joint q = 1
        under OpenBLAS Sandybridge kernels), in 1.07 times the total time.
    cone_form : {"stacked", "separate"}, optional
        Cone form of (29) on the grid (SOCP and pole search): one second-order cone
        per frequency for the stacked norm, or |W_TD Q| and gamma |W_C (1 - Q)|
        bounded by separate cones.  (Its old name ``formulation=`` is still
        accepted, with a DeprecationWarning: ``formulation`` is the closed-loop
        keyword "direct" | "sufficient" of :func:`qconvex.closed_loop.design_closed_loop`.)
    grid : sequence of float, optional
        Base grid (rad/s); default ``grid_points`` log-spaced points.
    grid_points : int, optional
        Size of the default base grid.
    grid_decades : float, optional
        Margin of the default grid beyond the weights' corners.
    initial_points : int, optional
        Size of the first (coarse) solving grid.
    tolerance : float, optional
        Relative tolerance of the gamma search.
    certificate_tolerance : float, optional
        Allowed relative gap between verified and gridded gamma (default: tolerance).
    max_solves : int, optional
        Cone solves per gamma search (the fallback of the direct fixed-pole
        program, and the LMI's search).
    max_refinements : int, optional
        Certificate rounds per fixed-pole design.
    solver_max_iterations : int, optional
        Clarabel iteration cap per solve.
    solver_time_limit : float, optional
        Clarabel time cap per solve (s).
    scan_points : int, optional
        Bandwidth scan points.
    scan_decades : float, optional
        Scan band: characteristic frequencies widened by this on each side.
    time_limit : float or None, optional
        Seconds for the whole design.
    extra_starts : sequence, optional
        With the poles searched: more starts for the pole search, each a pole set
        (n stable poles in rad/s, conjugate pairs; other counts are adapted: the
        slowest kept, or padded above the fastest) or a filter (a
        ``control.TransferFunction``, :class:`qconvex.FilterCoefficients` or a
        :class:`qconvex.Design`, whose ``q_filter`` is used).  A filter of order
        m <= n with relative degree k and a_i = b_i for i <= q is embedded with
        n - m cancelling pole-zero pairs (:mod:`qconvex.convex.starts`), so the
        design is never below its verified gamma: the best design of order n - 1
        as a start makes order n at least as good.  Each start gets its certified
        fixed-pole design and is refined by the pole search like the others, besides
        the ``pole_starts`` best of the search's own starts.

    Notes
    -----
    With ``poles`` None the pole search runs by default (trust region: bounded by
    ``pole_steps`` per start; convex-concave: ``DEFAULT_POLE_UPDATES`` updates);
    given poles stay fixed unless ``pole_updates`` asks for steps.

    The default search is deterministic (no randomness, no decision on the clock
    unless ``time_limit`` is hit: then the best verified design so far is returned
    with status TIME_LIMIT).
    """

    renamed_options: ClassVar[Mapping[str, str]] = {"formulation": "cone_form"}

    poles: object = None
    denominator: tuple[float, ...] | None = None
    bandwidth: float | None = None
    families: tuple[str, ...] = DEFAULT_FAMILIES
    hinf_start: bool = True
    pole_search: str = "trust-region"
    pole_updates: int | None = None
    pole_steps: int = 60
    pole_starts: int = 3
    pole_radius: float = 0.5
    trust_radius: float = 0.9
    update_tolerance: float = 1e-4
    cone_form: str = "stacked"
    grid: tuple[float, ...] | None = None
    grid_points: int = 1000
    grid_decades: float = 3.0
    initial_points: int = 40
    tolerance: float = 1e-3
    certificate_tolerance: float | None = None
    max_solves: int = 40
    max_refinements: int = 30
    solver_max_iterations: int = 100
    solver_time_limit: float = 10.0
    scan_points: int = 9
    scan_decades: float = 1.0
    time_limit: float | None = 60.0
    extra_starts: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "extra_starts", _normalised_starts(self.extra_starts))
        if self.extra_starts and (self.denominator is not None or self.poles == HINF_POLES
                                  or (self.poles is not None and not isinstance(self.poles, str))
                                  or (isinstance(self.poles, str) and self.bandwidth is not None)):
            raise ValueError("extra_starts are starts of the pole search: they need the poles "
                             "searched (poles=None, or a family without a bandwidth)")
        if self.poles is not None and not isinstance(self.poles, str):
            object.__setattr__(self, "poles", tuple(complex(p) for p in np.ravel(self.poles)))
        if isinstance(self.poles, str) and self.poles not in FAMILIES + (HINF_POLES,):
            raise ValueError(f"unknown pole family {self.poles!r}; choose one of {FAMILIES}, "
                             f"{HINF_POLES!r} (the reduced H-infinity poles) or give the poles "
                             "as numbers")
        if self.poles == HINF_POLES and self.bandwidth is not None:
            raise ValueError("bandwidth applies to a pole family, not to poles='hinf'")
        if not isinstance(self.hinf_start, bool):
            raise ValueError(f"hinf_start must be True or False, got {self.hinf_start!r}")
        if self.denominator is not None:
            object.__setattr__(self, "denominator", tuple(float(a) for a in self.denominator))
        if self.grid is not None:
            object.__setattr__(self, "grid", tuple(float(w) for w in self.grid))
        object.__setattr__(self, "families", tuple(self.families))
        for family in self.families:
            if family not in FAMILIES:
                raise ValueError(f"unknown pole family {family!r} in families; choose from {FAMILIES}")
        if not self.families:
            raise ValueError("families must name at least one family")
        if self.bandwidth is not None and not (math.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise ValueError(f"bandwidth must be finite and > 0 rad/s, got {self.bandwidth!r}")
        if self.pole_updates is not None and self.pole_updates < 0:
            raise ValueError(f"pole_updates must be >= 0, got {self.pole_updates!r}")
        if self.pole_search not in POLE_SEARCHES:
            raise ValueError(f"pole_search must be one of {POLE_SEARCHES}, got {self.pole_search!r}")
        if self.pole_starts < 1:
            raise ValueError(f"pole_starts must be >= 1, got {self.pole_starts!r}")
        self.pole_search_settings()
        if not 0 < self.trust_radius < 1:
            raise ValueError(f"trust_radius must be in (0, 1), got {self.trust_radius!r}")
        if self.cone_form not in CONE_FORMS:
            raise ValueError(f"cone_form must be one of {CONE_FORMS}, got {self.cone_form!r}")
        if self.grid_points < 2 or self.initial_points < 2:
            raise ValueError("grid_points and initial_points must be >= 2, got "
                             f"{self.grid_points!r} and {self.initial_points!r}")
        if self.scan_points < 3:
            raise ValueError(f"scan_points must be >= 3, got {self.scan_points!r}")
        if self.max_refinements < 1:
            raise ValueError(f"max_refinements must be >= 1, got {self.max_refinements!r}")
        if self.certificate_tolerance is not None and not 0 < self.certificate_tolerance < 1:
            raise ValueError(
                f"certificate_tolerance must be in (0, 1), got {self.certificate_tolerance!r}")
        # remaining checks (tolerance, limits) are made by the settings objects
        self.fixed_pole_settings()

    def fixed_pole_settings(self, tolerance: float | None = None) -> FixedPoleSettings:
        """The settings of the certified fixed-pole design for these options."""
        tol = self.tolerance if tolerance is None else tolerance
        certificate = self.certificate_tolerance if self.certificate_tolerance is not None else tol
        if tolerance is not None:
            certificate = max(certificate, tolerance)
        return FixedPoleSettings(
            cone_form=self.cone_form, grid_points=self.grid_points,
            grid_decades=self.grid_decades, grid=self.grid, initial_points=self.initial_points,
            certificate_tolerance=certificate, max_refinements=self.max_refinements,
            search=GammaSearchSettings(tolerance=tol, max_solves=self.max_solves),
            solver=SolverSettings(max_iterations=self.solver_max_iterations,
                                  time_limit=self.solver_time_limit),
        )

    def pole_search_settings(self) -> PoleSearchSettings:
        """The settings of the trust-region pole search for these options."""
        return PoleSearchSettings(
            max_steps=self.pole_steps, max_accepted=self.pole_updates,
            initial_radius=self.pole_radius, max_radius=max(self.pole_radius, 2.0),
            min_radius=min(self.pole_radius, 1e-3), tolerance=self.update_tolerance)

    def number_of_updates(self) -> int | None:
        """Bound on the pole steps (0: keep the poles; None: no bound beyond pole_steps).

        See Notes of the class.
        """
        if self.pole_updates is not None:
            return self.pole_updates
        if self.poles is not None or self.denominator is not None:
            return 0
        return None if self.pole_search == "trust-region" else DEFAULT_POLE_UPDATES


def _normalised_starts(starts: object) -> tuple:
    """``extra_starts`` as a tuple: pole sets as tuples of complex, filters as given."""
    if starts is None:
        return ()
    if hasattr(starts, "q_filter") or hasattr(starts, "ninputs") or \
            type(starts).__name__ == "FilterCoefficients":
        raise ValueError("extra_starts must be a sequence of starts (pole sets or filters); "
                         "wrap a single filter in a list")
    normalised = []
    for entry in starts:
        if hasattr(entry, "q_filter") or hasattr(entry, "ninputs") or \
                hasattr(entry, "numerator"):
            normalised.append(entry)
        else:
            normalised.append(tuple(complex(p) for p in np.ravel(entry)))
    return tuple(normalised)

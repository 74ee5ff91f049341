"""The "max gamma" of (1)/(29): a bounded gamma search with verified candidates.

Three steps, each bounded in steps and time:

1. **Boundary.**  The Riccati test of :mod:`qconvex.hinf.riccati` is monotone in
   gamma (larger gamma weights W_C more).  Starting from ``initial_gamma`` the
   search multiplies or divides by ``bracket_factor`` until it holds a feasible
   ``lower`` and a rejected ``upper`` gamma (at most ``max_bracket_steps`` steps),
   then bisects log(gamma) until upper / lower - 1 <= ``gamma_tolerance``.  Every
   Riccati test costs one QZ decomposition of a 2 n x 2 n pencil (about 1 ms for
   n = 6 on the reference machine), so the whole search takes a few tens of ms.
2. **Candidates.**  The filter is built slightly inside the boundary, at
   gamma_s = lower (1 - backoff g^j), j = 0, 1, ... (g = BACKOFF_GROWTH): at the boundary itself U1 is
   singular and one pole of Q is at infinity (measured: the fastest pole of Q grows
   like 1 / (lower - gamma_s)).  Each candidate is turned into coefficients
   (:mod:`qconvex.hinf.internal_model`), checked for its relative degree and
   internal model, and evaluated on the user's original problem with
   :func:`qconvex.evaluate`; the search stops at the first candidate whose verified
   gamma is within ``acceptance`` of gamma_s, or once the verified gamma falls
   again, and returns the best one.
3. **Certified bound.**  The same boundary search on the *relaxed* problem (pseudo
   plant of relative degree e = max(excess of W_TD, 0), no control-effort row) gives
   the smallest gamma the Riccati test rejects for all stable Q of relative degree
   >= e on the regularised problem: since |W_C,lambda| <= |W_C| it bounds every
   stable Q of relative degree >= k on the original problem too.

Problems synthesised through an exact image
-------------------------------------------
A problem whose H-infinity synthesis runs on an exactly equivalent continuous-time
problem (a sampled problem (29) and its bilinear w-plane image) hands the synthesis
an :class:`ExactImage`: the image problem (what the generalised plant and the
Riccati test see), a pseudo plant whose zeros carry the structure's relative
degree (``structural_pseudo_plant`` of :func:`setup_synthesis`: central controller,
and the relaxed bound's pseudo plant too, since it parametrises exactly the stable
Q of that relative degree), the map of the synthesised descriptor Q into the
original problem's variable, and the original problem, on which every candidate is
verified.  Steps 1-3 are unchanged; nothing of this package knows the original
problem's type.

Nothing here trusts the solver's success flag alone: a gamma counts as reached only
through a verified filter.  The module is one algorithm (the three steps share the
set-up of the synthesis, its settings and its record of candidates) and reads best
whole.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, equations (3)-(10).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, H-infinity synthesis.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import control
import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidStructureError, SolverError
from ..evaluation import evaluate
from ..limits import Deadline, DeadlineExpired
from ..problem import StackedProblem
from ..qfilter import FilterCoefficients
from ..results import Status
from ..structure import Structure
from ..weights import RationalWeight, validate_weight
from .generalized_plant import GeneralizedPlant, build_generalized_plant, rational_weights
from .internal_model import (CandidateError, filter_roots, integrator_filter, projected_filter,
                             regularised_filter)
from .pseudo_plant import (PseudoPlant, default_pseudo_plant, inverse_magnitude,
                           pseudo_plant_relative_degree, validate_pseudo_plant)
from .riccati import DescriptorFilter, RiccatiTest, riccati_test

__all__ = [
    "SearchSettings",
    "BoundarySearch",
    "Candidate",
    "SynthesisSetup",
    "SynthesisResult",
    "ExactImage",
    "riccati_boundary",
    "setup_synthesis",
    "synthesize",
    "REGULARISATION_RATIO",
    "EFFORT_INFLUENCE",
    "INTERNAL_MODELS",
]

#: Default lambda of (8) as a fraction of the lowest characteristic frequency.
#: Measured on the two-inertia joint, q = 2 (benchmark section C): relative gap
#: between the Riccati gamma and the verified gamma of (10) 3.3e-2, 4.3e-3, 7.8e-4,
#: 5.1e-4 for ratios 1e-2, 1e-3, 1e-4, 1e-5, and 4.9e-4 at 1e-6 and 1e-7 (the rest
#: is the backoff); the Riccati verdicts stayed consistent throughout.
REGULARISATION_RATIO = 1e-5
#: The control-effort row eps |u| = eps |P~^-1 Q| stays below EFFORT_INFLUENCE wherever
#: |Q| may be of order one, and below EFFORT_INFLUENCE |W_TD Q| where the robustness row
#: holds |Q| below 1 / |W_TD|: eps = EFFORT_INFLUENCE min max(1, |W_TD|) / |P~^-1| over
#: the band (from a hundredth of the lowest to the highest characteristic frequency), the
#: largest eps (the best conditioned Riccati pencil) that keeps the row negligible.
#: History: the row first reached |W_TD| at a fixed 1e3 times the highest corner, which
#: for rel(P~) = 1 and |W_TD| >= 1 there is the same eps.  Measured then on the
#: delay-free two-inertia joint (rel(P~) = 1, q = 2): eps = 1.5e-4, the Riccati claim
#: 0.065 % below the certified bound; eps = 1e-7 gave a filter with a pole at 4e8 rad/s,
#: eps = 1e-2 cost 4 %.  For rel(P~) = 3 that corner gave eps = 1e-15 on random
#: problems (R22 = eps^2 lost next to R11: false InfeasibleErrors down to gamma = 1e-34,
#: unstable and complex-gain candidates); a corner at 1e3^(1/rel(P~)) times the highest
#: one gave eps = 2.6, and the row, not W_TD, then bounded |Q(0)| = 1.
EFFORT_INFLUENCE = 1e-3
#: Points of the log grid on which the minimum defining eps is taken.
_EFFORT_GRID_POINTS = 400
#: Growth of the backoff from one candidate to the next.  Measured (q = 2, k = 1):
#: the verified gamma first rises with the backoff (the runaway pole of Q comes
#: down from ~1e7 rad/s) and then falls with it; tenfold steps overshot the peak.
BACKOFF_GROWTH = math.sqrt(10.0)
#: Internal-model treatments: (10) with integrators, or the regularised Q of (8).
INTERNAL_MODELS = ("integrators", "regularised")
#: mu of the integral factors (s + mu) / s added to a W_C with fewer than q + 1
#: integrators, as a fraction of the first 0 dB crossing of W_TD (above which |Q|
#: must fall below one, so the bandwidth of Q lies below it).  Below mu the factor
#: asks |1 - Q| to fall like w^(q+1), which the internal model (7) gives anyway; the
#: closer mu sits to the band, the more it costs.  Measured with the full-order
#: synthesis of (20) on the built-in loops (the rows W_SD S0 lose the integrators of
#: W_SD to the zeros of S0): verified gamma / certified bound 0.9965, 0.9995, 0.99998
#: (joint, q = 0) and 0.9921, 0.9990, 0.9997 (joint, q = 1) for ratios 1e-2, 1e-3,
#: 1e-4; 1e-5 gained below 1e-4 more.
INTEGRATOR_ZERO_RATIO = 1e-4
#: With integral factors added to W_C: lambda is at most this times mu, and otherwise
#: REGULARISATION_RATIO times the lowest corner of the user's problem (not of the
#: augmented one, whose lowest corner mu would put lambda at 1e-5 mu, 1e-9 of the
#: crossing of W_TD, for no gain: the limits of (20) on the built-in loops came out the
#: same to five digits with either).
ADDED_REGULARISATION_RATIO = 1e-2
#: delta of the relaxation that moves zeros at s = 0 common to W_A and W_B to -delta
#: (see ``_relaxed_plant``), as a fraction of the lowest characteristic frequency: as
#: delta -> 0 the relaxed optimum tends to the original one from above, but the
#: Riccati margins lose accuracy with delta.  Measured on a DC motor loop (W_SD S0 and
#: W_T S0 both vanish at s = 0; verified limit 13192.6): certified bounds 13204.6,
#: 13206.3, 13194.0, 13205.6 for 1e-1 .. 1e-4; at 1e-5 the margins of feasible gammas
#: fell to -8e-8 and the bound was lost.
ORIGIN_ZERO_SHIFT = 1e-2
#: Points of the log grid used to locate the 0 dB crossing of W_TD (initial gamma).
_CROSSING_GRID_POINTS = 400


@dataclass(frozen=True)
class SearchSettings:
    """Bounds of the gamma search (see the module docstring).

    Attributes
    ----------
    gamma_bracket : tuple of float or None
        Initial (low, high) guess; the search widens it if needed.
    gamma_tolerance : float
        Relative width upper / lower - 1 at which the bisection stops.
    bracket_factor : float
        Step factor of the bracket search.
    max_bracket_steps : int
        Steps allowed to find a feasible and a rejected gamma.
    max_tests : int
        Riccati tests allowed in one boundary search.
    backoff : float
        First relative distance of the candidate gamma below the boundary.
    max_backoff_steps : int
        Candidates tried (the backoff grows by BACKOFF_GROWTH each time).
    acceptance : float
        A candidate whose verified gamma is within this relative distance of its
        synthesis gamma ends the candidate loop.
    """

    gamma_bracket: tuple[float, float] | None = None
    gamma_tolerance: float = 1e-7
    bracket_factor: float = 10.0
    max_bracket_steps: int = 30
    max_tests: int = 120
    backoff: float = 1e-4
    max_backoff_steps: int = 8
    acceptance: float = 2e-4


@dataclass(frozen=True)
class BoundarySearch:
    """Result of the Riccati boundary search.

    Attributes
    ----------
    lower : float or None
        Largest gamma the Riccati test accepted (None: none accepted).
    upper : float or None
        Smallest gamma it rejected with certainty (an upper bound on the optimum of
        the searched problem); None if no rejection was certain.
    rejected : float or None
        Smallest gamma rejected for any reason (including numerical noise).
    tests : int
        Riccati tests run.
    status : Status
        CONVERGED, ITERATION_LIMIT, TIME_LIMIT or INFEASIBLE (nothing accepted).
    message : str
        Details.
    """

    lower: float | None
    upper: float | None
    rejected: float | None
    tests: int
    status: Status
    message: str


@dataclass(frozen=True)
class Candidate:
    """One verified attempt: the filter built at ``synthesis_gamma``.

    Attributes
    ----------
    synthesis_gamma : float
        gamma_s of the Riccati solution used.
    verified_gamma : float
        gamma of (29) from :func:`qconvex.evaluate` on the original problem (0 if
        the candidate failed).
    filter : FilterCoefficients or None
        The filter (None if it could not be built).
    message : str
        Why it failed, or "".
    fastest_pole : float
        Largest pole magnitude of the synthesised Q (rad/s; nan if unknown).
    moved_zeros : tuple of complex
        Zeros of 1 - Q moved to s = 0 by (10) (rad/s).
    """

    synthesis_gamma: float
    verified_gamma: float
    filter: FilterCoefficients | None
    message: str
    fastest_pole: float = math.nan
    moved_zeros: tuple[complex, ...] = field(default=())


@dataclass(frozen=True)
class SynthesisSetup:
    """The resolved settings of one synthesis (defaults filled in).

    Attributes
    ----------
    plant : GeneralizedPlant
        The generalised plant of (6).
    central : bool
        Whether the central controller is used (else the non-central one).
    relative_degree, internal_model_order : int
        k and q of the structure.
    internal_model : str
        "integrators" ((10)) or "regularised".
    initial_gamma : float
        Where the bracket search starts.
    added_integrators : int
        Integral factors (s + mu) / s given to W_C for the synthesis only, so that it
        carries the q + 1 that (10) needs (0 when W_C has them).
    integrator_zero : float or None
        mu (rad/s) of those factors (None when none were added).
    """

    plant: GeneralizedPlant
    central: bool
    relative_degree: int
    internal_model_order: int
    internal_model: str
    initial_gamma: float
    added_integrators: int = 0
    integrator_zero: float | None = None
    relaxed_pseudo_plant: PseudoPlant | None = None


@dataclass(frozen=True)
class ExactImage:
    """A problem synthesised through an exactly equivalent continuous-time problem.

    See "Problems synthesised through an exact image" in the module notes; the
    sampled problem (29) builds one (:mod:`qconvex.sampled.hinf`).

    Attributes
    ----------
    problem : StackedProblem
        The image: rational continuous-time weights, the same H-infinity norms as
        the original for every filter.
    original : object
        The problem the candidates are verified on (:func:`qconvex.evaluate`
        dispatches on its type) and the reduction works on.
    pseudo_plant : PseudoPlant
        Stable, with zeros that carry the structure's relative degree in the
        original problem: the synthesis' pseudo plant.
    relaxed_pseudo_plant : PseudoPlant
        Stable; Q = P~ Y, Y stable, ranges over exactly the filters of relative
        degree >= k in the original problem: the certified bound's pseudo plant
        (it may be ``pseudo_plant`` itself, or lack its roll-off).
    to_original : callable
        DescriptorFilter (Q in the image's scaled variable) -> DescriptorFilter (Q in
        the original's scaled variable, same frequency scale), strictly proper with
        the structure's relative degree.
    reduce, raise_order : callable
        ``(original, full, full_gamma, structure, deadline) -> ReducedFilter`` for
        ``reduce_order=True`` below and above the full order (as
        :func:`qconvex.hinf.reduction.reduce_filter` and ``raise_order``).
    description : str
        One line for the design's record.
    """

    problem: StackedProblem
    original: object
    pseudo_plant: PseudoPlant
    relaxed_pseudo_plant: PseudoPlant
    to_original: Callable[[DescriptorFilter], DescriptorFilter]
    reduce: Callable[..., object]
    raise_order: Callable[..., object]
    description: str = ""


@dataclass(frozen=True)
class SynthesisResult:
    """Everything the gamma search found.

    Attributes
    ----------
    setup : SynthesisSetup
        The settings used.
    boundary : BoundarySearch
        The Riccati boundary of the synthesis problem.
    candidates : tuple of Candidate
        Every candidate tried, in order.
    best : Candidate or None
        The candidate with the largest verified gamma (None if none verified).
    relaxed : BoundarySearch or None
        The boundary of the relaxed problem (certified upper bound), if computed.
    status : Status
        How the search ended.
    message : str
        Details.
    """

    setup: SynthesisSetup
    boundary: BoundarySearch
    candidates: tuple[Candidate, ...]
    best: Candidate | None
    relaxed: BoundarySearch | None
    status: Status
    message: str
    image: ExactImage | None = None

    @property
    def riccati_tests(self) -> int:
        """Riccati tests run in all searches (candidates included)."""
        relaxed = self.relaxed.tests if self.relaxed is not None else 0
        return self.boundary.tests + relaxed + len(self.candidates)

    @property
    def certified_upper(self) -> float | None:
        """Upper bound on every stable Q of relative degree >= k (original problem)."""
        return self.relaxed.upper if self.relaxed is not None else None


def _frequency_scale(problem: StackedProblem) -> float:
    corners = problem.characteristic_frequencies()
    if corners.size == 0:
        return 1.0
    return float(np.exp(np.mean(np.log(corners))))


def _robustness_crossing(problem: StackedProblem, w0: float) -> float:
    """The first 0 dB crossing of |W_TD| on a log grid of the problem's band (w0 if none)."""
    low, high = problem.frequency_band(2.0)
    omega = np.logspace(np.log10(low), np.log10(high), _CROSSING_GRID_POINTS)
    above = np.flatnonzero(np.abs(problem.robustness.response(omega)) >= 1.0)
    return float(omega[above[0]]) if above.size else w0


def _initial_gamma(problem: StackedProblem, w0: float) -> float:
    """1 / |W_C(j w_t)| at the first 0 dB crossing w_t of W_TD (w0 if none).

    Problem (29) forces |Q| < 1 where |W_TD| > 1, so there |1 - Q| is of order one
    and gamma of order 1 / |W_C|: a starting point within a decade or two.
    """
    crossing = _robustness_crossing(problem, w0)
    performance = abs(problem.performance.response(np.array([crossing]))[0])
    if not (np.isfinite(performance) and performance > 0):
        return 1.0
    return 1.0 / performance


def _control_effort(problem: StackedProblem, pseudo_plant: PseudoPlant) -> float:
    """eps = EFFORT_INFLUENCE min max(1, |W_TD|) / |P~^-1| over the band (see the constant)."""
    corners = problem.characteristic_frequencies()
    low, top = (float(corners[0]) / 100.0, float(corners[-1])) if corners.size else (0.01, 1.0)
    omega = np.logspace(np.log10(low), np.log10(top), _EFFORT_GRID_POINTS)
    level = np.maximum(1.0, np.abs(problem.robustness.response(omega)))
    ratio = level / inverse_magnitude(pseudo_plant, omega)
    return float(EFFORT_INFLUENCE * np.min(ratio))


def setup_synthesis(
    problem: StackedProblem,
    structure: Structure,
    *,
    pseudo_plant: object = None,
    pseudo_plant_pole: float | None = None,
    regularisation: float | None = None,
    control_effort: float | None = None,
    frequency_scale: float | None = None,
    internal_model: str = "integrators",
    gamma_bracket: tuple[float, float] | None = None,
    structural_pseudo_plant: PseudoPlant | None = None,
    relaxed_pseudo_plant: PseudoPlant | None = None,
) -> SynthesisSetup:
    """Resolve the defaults and build the generalised plant of (6).

    Parameters
    ----------
    problem : StackedProblem
        Problem (29) (an InnerLoopProblem), or another stacked problem with rational
        rows (the closed-loop rows of (20), whose robustness row has a constant part c).
    structure : Structure
        k and q are used; n is not.
    pseudo_plant : control.TransferFunction, optional
        A user P~ (stable, minimum phase) of relative degree k - 1 (central
        controller) or k (non-central controller).  Default: 1/(s/p + 1)^kp with kp
        from :func:`~qconvex.hinf.pseudo_plant.pseudo_plant_relative_degree`.
    pseudo_plant_pole : float, optional
        p of the default P~ (rad/s); default: the frequency scale.
    regularisation : float, optional
        lambda of (8) (rad/s); default REGULARISATION_RATIO x lowest corner.
    control_effort : float, optional
        eps; default from EFFORT_INFLUENCE when W_TD P~ is strictly proper, else 0.
    frequency_scale : float, optional
        w0 (rad/s); default: geometric mean of the characteristic frequencies.
    internal_model : {"integrators", "regularised"}
        (10) or the regularised Q.
    gamma_bracket : tuple of float, optional
        Initial guess; its geometric mean starts the search.
    structural_pseudo_plant : PseudoPlant, optional
        A stable pseudo plant (not necessarily minimum phase) whose zeros carry the
        structure's relative degree, used as it is with the central controller and
        for the relaxed bound (an :class:`ExactImage`'s).  Excludes ``pseudo_plant``
        and ``pseudo_plant_pole``.
    relaxed_pseudo_plant : PseudoPlant, optional
        With ``structural_pseudo_plant``: the relaxed bound's pseudo plant (default:
        the structural one).

    Notes
    -----
    Under the (10) treatment a W_C with r < q + 1 integrators (a low-pass weight, or
    a weight fitted to the bound (27)) gets q + 1 - r integral factors (s + mu) / s
    for the synthesis, mu = INTEGRATOR_ZERO_RATIO times the first 0 dB crossing of
    W_TD: without them the pseudo controller has no poles near s = 0 for (10) to
    move.  The candidates are verified, and the certified bound computed, on the
    user's W_C.

    Raises
    ------
    InvalidStructureError
        For an unusable pseudo plant.
    InvalidWeightError
        For frequency-data weights.
    ValueError
        For invalid option values.
    """
    performance, robustness = rational_weights(problem)
    k, q = structure.relative_degree, structure.internal_model_order
    if internal_model not in INTERNAL_MODELS:
        raise ValueError(f"internal_model must be one of {INTERNAL_MODELS}, got {internal_model!r}")
    w0 = _positive("frequency_scale", frequency_scale) if frequency_scale is not None \
        else _frequency_scale(problem)
    added = q + 1 - _net_integrators(performance) if internal_model == "integrators" else 0
    mu = None
    corners = problem.characteristic_frequencies()   # those of the user's problem
    if added > 0:
        # (10) turns the regularised integrators of W_C into the q + 1 zeros of 1 - Q at
        # s = 0: a W_C with fewer gets the missing ones as (s + mu) / s for the synthesis
        mu = INTEGRATOR_ZERO_RATIO * _robustness_crossing(problem, w0)
        problem = _with_integral_factors(problem, added, mu)
        performance, robustness = rational_weights(problem)
    r = performance.integrators
    lowest = float(corners[0]) if corners.size else w0
    if mu is not None:
        # the added factors (s + mu) / (s + lambda) need lambda well below mu
        lowest = min(lowest, ADDED_REGULARISATION_RATIO / REGULARISATION_RATIO * mu)
    lam = _positive("regularisation", regularisation) if regularisation is not None \
        else REGULARISATION_RATIO * lowest
    performance_biproper = performance.excess == 0  # W_C(inf) != 0, integrators or not
    if structural_pseudo_plant is not None:
        if pseudo_plant is not None or pseudo_plant_pole is not None:
            raise ValueError("a structural pseudo plant excludes pseudo_plant and pseudo_plant_pole")
        plant_model, kp, central = structural_pseudo_plant, structural_pseudo_plant.relative_degree, True
    elif pseudo_plant is None:
        kp, central = pseudo_plant_relative_degree(k, robustness.excess, performance_biproper)
        pole = _positive("pseudo_plant_pole", pseudo_plant_pole) if pseudo_plant_pole is not None else w0
        plant_model = default_pseudo_plant(kp, pole)
    else:
        if pseudo_plant_pole is not None:
            raise ValueError("give either pseudo_plant or pseudo_plant_pole, not both")
        plant_model = validate_pseudo_plant(pseudo_plant)
        kp = plant_model.relative_degree
        central_possible = kp >= 1 or not performance_biproper
        if kp == k - 1 and central_possible:
            central = True
        elif kp == k:
            central = False
        else:
            raise InvalidStructureError(
                f"pseudo_plant has relative degree {kp}; for {structure} it needs k - 1 = {k - 1} "
                f"(central controller{'' if central_possible else ', impossible with a biproper W_C'}) "
                f"or k = {k} (non-central controller)"
            )
    if control_effort is None:
        strictly_proper = robustness.excess < kp
        effort = _control_effort(problem, plant_model) if strictly_proper else 0.0
    else:
        if not (np.isfinite(control_effort) and control_effort >= 0):
            raise ValueError(f"control_effort must be finite and >= 0, got {control_effort!r}")
        effort = float(control_effort)
    plant = build_generalized_plant(problem, plant_model, w0, lam if r else None, effort)
    if gamma_bracket is not None:
        low, high = _bracket(gamma_bracket)
        initial = math.sqrt(low * high)
    else:
        initial = _initial_gamma(problem, w0)
    relaxed_model = None
    if structural_pseudo_plant is not None:
        relaxed_model = relaxed_pseudo_plant if relaxed_pseudo_plant is not None \
            else structural_pseudo_plant
    return SynthesisSetup(plant, central, k, q, internal_model, initial, max(added, 0), mu,
                          relaxed_model)


def _with_integral_factors(problem: StackedProblem, count: int, zero: float) -> StackedProblem:
    """The problem with W_C multiplied by ((s + zero) / s)^count (for the synthesis only).

    The factor is at least one at every frequency and tends to one above ``zero``, so a
    filter feasible for the augmented problem at gamma is feasible for the original one
    at gamma too; the returned filter is verified on the original problem.
    """
    s = control.tf("s")
    factor = ((s + zero) / s) ** count
    weight = validate_weight(problem.performance.system * factor, problem.WEIGHT_LABELS[0],
                             allow_integrators=True, allow_improper=False)
    return problem.with_performance_weight(weight)


def _net_integrators(weight: RationalWeight) -> int:
    """Integrators minus exact zeros at s = 0: the power of 1/s of the weight near s = 0."""
    return weight.integrators - int(np.count_nonzero(weight.zeros == 0))


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
            or not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _bracket(bracket: tuple[float, float]) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in bracket)
    except (TypeError, ValueError) as error:
        raise ValueError(f"gamma_bracket must be (low, high), got {bracket!r}") from error
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
        raise ValueError(f"gamma_bracket must satisfy 0 < low < high, got {bracket!r}")
    return low, high


class _Tester:
    """Counts Riccati tests, tracks the bracket and enforces the limits."""

    def __init__(self, plant: GeneralizedPlant, central: bool, max_tests: int,
                 deadline: Deadline) -> None:
        self.plant, self.central = plant, central
        self.max_tests, self.deadline = max_tests, deadline
        self.tests = 0
        self.lower: float | None = None
        self.upper: float | None = None
        self.rejected: float | None = None

    def __call__(self, gamma: float) -> bool:
        self.deadline.check()
        if self.tests >= self.max_tests:
            raise _TestBudget()
        self.tests += 1
        result = riccati_test(self.plant.matrices(gamma), self.central)
        if result.feasible:
            self.lower = gamma if self.lower is None else max(self.lower, gamma)
            return True
        self.rejected = gamma if self.rejected is None else min(self.rejected, gamma)
        if result.certain:
            self.upper = gamma if self.upper is None else min(self.upper, gamma)
        return False


class _TestBudget(Exception):
    """Internal: the Riccati test budget is spent."""


def riccati_boundary(
    plant: GeneralizedPlant,
    central: bool,
    initial_gamma: float,
    settings: SearchSettings,
    deadline: Deadline,
    known_feasible: float | None = None,
) -> BoundarySearch:
    """Bracket and bisect the largest gamma the Riccati test accepts.

    Parameters
    ----------
    plant : GeneralizedPlant
    central : bool
        Passed to :func:`~qconvex.hinf.riccati.riccati_test` (the verdict does not
        depend on it).
    initial_gamma : float
        Start of the bracket search.
    settings : SearchSettings
    deadline : Deadline
    known_feasible : float, optional
        A gamma known to be feasible (used as the lower end at once).

    Returns
    -------
    BoundarySearch
        Never raises on limits: the status says which limit stopped it.
    """
    tester = _Tester(plant, central, settings.max_tests, deadline)
    factor = settings.bracket_factor
    if settings.gamma_bracket is not None:
        first = _bracket(settings.gamma_bracket)
    else:
        first = (initial_gamma,)
    status, message = Status.CONVERGED, ""
    try:
        if known_feasible is not None:
            tester(known_feasible)
        for gamma in first:
            tester(gamma)
        down_steps = 0
        while tester.lower is None and down_steps < settings.max_bracket_steps:
            down_steps += 1
            tester(min(first) / factor**down_steps)
        up_steps = 0
        while tester.lower is not None and tester.rejected is None \
                and up_steps < settings.max_bracket_steps:
            tester(tester.lower * factor)
            up_steps += 1
        if tester.lower is None:
            return BoundarySearch(None, tester.upper, tester.rejected, tester.tests, Status.INFEASIBLE,
                                  f"the Riccati test rejected every gamma down to "
                                  f"{min(first) / factor**down_steps:.3g}")
        if tester.rejected is None:
            return BoundarySearch(tester.lower, None, None, tester.tests, Status.ITERATION_LIMIT,
                                  f"no rejected gamma up to {tester.lower:.3g} after "
                                  f"{settings.max_bracket_steps} bracket steps: the optimum "
                                  "looks unbounded (does W_TD limit the bandwidth of Q?)")
        while True:
            if tester.rejected <= tester.lower:
                status = Status.STALLED
                message = (f"inconsistent Riccati verdicts: gamma {tester.rejected:.8g} rejected "
                           f"at or below the accepted {tester.lower:.8g}")
                break
            if tester.rejected / tester.lower - 1.0 <= settings.gamma_tolerance:
                break
            tester(math.sqrt(tester.lower * tester.rejected))
        _probe_certain_rejection(tester, settings)
    except DeadlineExpired as stop:
        status, message = Status.TIME_LIMIT, str(stop)
    except _TestBudget:
        status, message = Status.ITERATION_LIMIT, f"max_tests={settings.max_tests} Riccati tests spent"
    if tester.lower is None:
        return BoundarySearch(None, tester.upper, tester.rejected, tester.tests,
                              Status.INFEASIBLE if status is Status.CONVERGED else status,
                              message or "no gamma accepted")
    return BoundarySearch(tester.lower, tester.upper, tester.rejected, tester.tests, status, message)


def _probe_certain_rejection(tester: _Tester, settings: SearchSettings) -> None:
    """Step above the bracket until a rejection is certain (``upper`` is an upper bound).

    Next to the optimum the verdicts are uncertain ("at the boundary"), so a bisection
    can end with no certain rejection at all.  Measured on the two-inertia joint
    (q = 2, effort row eps = 1e-5): the claim fell inside the band of uncertain verdicts of
    the relaxed problem, 1.1e-6 relative wide, and the certified bound came out None.
    The probe tests top (1 + d) with d = gamma_tolerance, growing by bracket_factor,
    at most max_bracket_steps times.
    """
    if tester.upper is not None or tester.lower is None:
        return
    top = max(tester.lower, tester.rejected or tester.lower)
    step = settings.gamma_tolerance
    for _ in range(settings.max_bracket_steps):
        tester(top * (1.0 + step))
        if tester.upper is not None:
            return
        step *= settings.bracket_factor


def _candidate(problem: StackedProblem, setup: SynthesisSetup, gamma: float,
               to_original: Callable[[DescriptorFilter], DescriptorFilter] | None = None) -> Candidate:
    """Build and verify the filter of the Riccati solution at ``gamma``.

    ``to_original`` maps the synthesised Q into the variable of ``problem`` (an
    :class:`ExactImage`'s map; None: the synthesis problem itself).

    Under the (10) treatment two constructions are tried: the integrator filter (10')
    and, when that one fails verification (gamma 0), the projected filter (the
    synthesised poles, a_i copied into b_i for i <= q), which is stable by
    construction.  (Also trying it when (10') verifies below ``acceptance`` cost the
    0.5 s time limits of random k = 4 problems their designs, for no better filter.)
    """
    test: RiccatiTest = riccati_test(setup.plant.matrices(gamma), setup.central)
    if not test.feasible or test.filter is None:
        return Candidate(gamma, 0.0, None, f"Riccati test: {test.reason}")
    try:
        descriptor = test.filter if to_original is None else to_original(test.filter)
        roots = filter_roots(descriptor, setup.relative_degree)
    except CandidateError as error:
        return Candidate(gamma, 0.0, None, str(error))
    fastest = roots.fastest_pole()
    q = setup.internal_model_order
    if setup.internal_model == "integrators":
        constructions = [lambda: integrator_filter(roots, q),
                         lambda: (projected_filter(roots, q), np.zeros(0))]
    else:
        constructions = [lambda: (regularised_filter(roots), np.zeros(0))]
    best: Candidate | None = None
    for construct in constructions:
        candidate = _verified(problem, setup, gamma, construct, fastest)
        if best is None or candidate.verified_gamma > best.verified_gamma:
            best = candidate
        if best.verified_gamma > 0.0:
            break
    assert best is not None
    return best


def _verified(problem: StackedProblem, setup: SynthesisSetup, gamma: float,
              construct: Callable[[], tuple[FilterCoefficients, NDArray]], fastest: float) -> Candidate:
    """One construction of the filter, checked for its relative degree and evaluated."""
    try:
        coefficients, moved = construct()
    except CandidateError as error:
        return Candidate(gamma, 0.0, None, str(error), fastest)
    moved_zeros = tuple(complex(z) for z in moved)
    if coefficients.relative_degree != setup.relative_degree:
        return Candidate(gamma, 0.0, None,
                         f"relative degree {coefficients.relative_degree} != k = "
                         f"{setup.relative_degree}", fastest, moved_zeros)
    try:
        evaluation = evaluate(problem, coefficients)
    except SolverError as error:
        return Candidate(gamma, 0.0, None, f"not verifiable: {error}", fastest, moved_zeros)
    message = "" if evaluation.feasible else evaluation.message
    return Candidate(gamma, evaluation.gamma, coefficients, message, fastest, moved_zeros)


def _relaxed_plant(problem: StackedProblem, setup: SynthesisSetup) -> GeneralizedPlant | None:
    """The plant whose Riccati bound covers every stable Q of relative degree >= k.

    Where W_A and W_B share zeros at s = 0 (the closed-loop rows of (20) when L has
    more integrators than W_SD: both rows vanish there whatever Q), the plant has an
    invariant zero at s = 0 and the Riccati verdicts are noise (a pair of pencil
    eigenvalues at the origin).  The relaxation then also moves the common zeros to
    -delta on the path of u only: since s Q = (s + delta) [s Q / (s + delta)] with the
    bracket stable and of the same relative degree, every pair (W_A Q, W_B Q) of the
    original problem is a pair (W_A' Q', W_B' Q') of the relaxed one, whose optimum
    therefore bounds the original's (``ORIGIN_ZERO_SHIFT``).
    """
    performance, robustness = rational_weights(problem)
    plant = setup.plant
    excess = max(robustness.excess, 0)
    common = min(_zeros_at_origin(performance), _zeros_at_origin(robustness))
    if setup.relaxed_pseudo_plant is not None:
        return _structural_relaxed_plant(problem, setup, performance, robustness, common)
    if plant.control_effort == 0.0 and plant.pseudo_plant.relative_degree == excess \
            and setup.added_integrators == 0 and common == 0:
        return plant
    biproper_wc = performance.excess == 0
    if robustness.excess < 0 and not biproper_wc:
        return None  # D12 = 0 without an effort row: no certified bound
    relaxed = default_pseudo_plant(excess, plant.pseudo_plant.pole or plant.frequency_scale)
    return _plant_without_effort_row(problem, plant, relaxed, performance, robustness, common)


def _structural_relaxed_plant(problem: StackedProblem, setup: SynthesisSetup,
                              performance: RationalWeight, robustness: RationalWeight,
                              common: int) -> GeneralizedPlant | None:
    """The relaxed plant with the structural pseudo plant (an :class:`ExactImage`'s).

    Q = P~ Y with that P~ is every stable Q of the structure's relative degree, so the
    relaxation only drops the control-effort row and the added integral factors
    (and moves common zeros at s = 0 as in :func:`_relaxed_plant`).  None when D12 is
    rank deficient without the effort row.
    """
    plant, relaxed = setup.plant, setup.relaxed_pseudo_plant
    assert relaxed is not None
    if plant.control_effort == 0.0 and plant.pseudo_plant is relaxed \
            and setup.added_integrators == 0 and common == 0:
        return plant
    kp = relaxed.relative_degree
    if robustness.excess < kp and (performance.excess != 0 or kp > 0):
        return None  # D12 = 0 without an effort row: no certified bound
    return _plant_without_effort_row(problem, plant, relaxed, performance, robustness, common)


def _plant_without_effort_row(problem: StackedProblem, plant: GeneralizedPlant, pseudo_plant: object,
                              performance: RationalWeight, robustness: RationalWeight,
                              common: int) -> GeneralizedPlant | None:
    """The generalised plant of the relaxed bound: no control-effort row, the
    ``common`` zeros at s = 0 of both rows moved to -ORIGIN_ZERO_SHIFT times the
    lowest corner on the path of u; None when it cannot be built."""
    control_weights = None
    if common:
        corners = problem.characteristic_frequencies()
        shift = ORIGIN_ZERO_SHIFT * (float(corners[0]) if corners.size else plant.frequency_scale)
        control_weights = (_shifted_origin_zeros(performance, common, shift),
                           _shifted_origin_zeros(robustness, common, shift))
    try:
        return build_generalized_plant(problem, pseudo_plant, plant.frequency_scale,
                                       plant.regularisation, 0.0, control_weights)
    except (InvalidStructureError, ValueError):
        return None


def _zeros_at_origin(weight: RationalWeight) -> int:
    """Exact zeros at s = 0 left after the integrators (0 if the weight has integrators)."""
    return max(-_net_integrators(weight), 0)


def _shifted_origin_zeros(weight: RationalWeight, count: int, shift: float) -> RationalWeight:
    """The weight with ``count`` of its exact zeros at s = 0 moved to s = -shift."""
    zeros = np.array(weight.zeros, dtype=complex)
    at_origin = np.flatnonzero(zeros == 0)[:count]
    zeros[at_origin] = -shift
    s = control.tf("s")
    system = weight.system * ((s + shift) / s) ** count
    return dataclasses.replace(weight, zeros=zeros, system=system)


def _consistent_bound(relaxed: BoundarySearch, boundary: BoundarySearch,
                      best: Candidate | None) -> BoundarySearch:
    """The relaxed boundary, with its bound dropped when it contradicts what is known.

    The relaxed problem is a relaxation of the synthesis problem, so its optimum is
    at least every gamma the synthesis problem accepts and every verified gamma.  A
    certain rejection below either (measured on random problems: 0.0548482 rejected
    against an accepted 0.0548854, and a rejection at 5e-32 before the Riccati test
    had its second opinion) shows that its verdicts are numerical noise there; no
    certified bound is then reported.
    """
    if relaxed.upper is None:
        return relaxed
    known = [boundary.lower or 0.0, best.verified_gamma if best is not None else 0.0]
    if relaxed.upper >= max(known):
        return relaxed
    return BoundarySearch(
        relaxed.lower, None, relaxed.rejected, relaxed.tests, Status.STALLED,
        f"inconsistent relaxed verdicts: gamma {relaxed.upper:.8g} rejected with certainty "
        f"below the known feasible {max(known):.8g}; no certified upper bound",
    )


def synthesize(
    problem: StackedProblem,
    setup: SynthesisSetup,
    settings: SearchSettings,
    deadline: Deadline,
    certify_upper: bool = True,
    image: ExactImage | None = None,
) -> SynthesisResult:
    """Run the boundary search, the verified candidates and the certified bound.

    Parameters
    ----------
    problem : StackedProblem
        The synthesis problem (``image.problem`` for an exact image).
    setup : SynthesisSetup
        From :func:`setup_synthesis` on ``problem``.
    settings : SearchSettings
    deadline : Deadline
    certify_upper : bool, optional
        Compute the certified upper bound (the relaxed boundary search).
    image : ExactImage, optional
        The candidates are mapped (``image.to_original``) and verified on
        ``image.original``.

    Returns
    -------
    SynthesisResult
        ``best`` is None when no candidate passed verification (the caller raises
        with the bracket); limits end the search with the best result so far.
    """
    boundary = riccati_boundary(setup.plant, setup.central, setup.initial_gamma, settings, deadline)
    candidates: list[Candidate] = []
    status, message = boundary.status, boundary.message
    if boundary.lower is not None:
        try:
            best_so_far = 0.0
            for step in range(settings.max_backoff_steps):
                fraction = settings.backoff * BACKOFF_GROWTH**step
                if fraction >= 1.0:
                    break
                deadline.check()
                gamma = boundary.lower * (1.0 - fraction)
                candidate = _candidate(problem, setup, gamma) if image is None else \
                    _candidate(image.original, setup, gamma, image.to_original)
                candidates.append(candidate)
                if candidate.verified_gamma >= (1.0 - settings.acceptance) * gamma:
                    break
                if 0.0 < candidate.verified_gamma < best_so_far:
                    break  # past the peak: more backoff only loses gamma
                best_so_far = max(best_so_far, candidate.verified_gamma)
        except DeadlineExpired as stop:
            status, message = Status.TIME_LIMIT, str(stop)
    verified = [c for c in candidates if c.filter is not None and c.verified_gamma > 0.0]
    best = max(verified, key=lambda c: c.verified_gamma) if verified else None
    relaxed = None
    if certify_upper and boundary.lower is not None and not deadline.expired():
        relaxed_plant = _relaxed_plant(problem, setup)
        if relaxed_plant is not None:
            relaxed_settings = SearchSettings(
                gamma_tolerance=settings.gamma_tolerance, bracket_factor=settings.bracket_factor,
                max_bracket_steps=settings.max_bracket_steps, max_tests=settings.max_tests,
            )
            relaxed = riccati_boundary(relaxed_plant, True, boundary.lower, relaxed_settings,
                                       deadline, known_feasible=boundary.lower)
            relaxed = _consistent_bound(relaxed, boundary, best)
    if best is None and status is Status.CONVERGED:
        status = Status.SOLVER_FAILED
        message = "no candidate passed verification: " + "; ".join(
            f"gamma_s={c.synthesis_gamma:.6g}: {c.message or 'gamma 0'}" for c in candidates)
    return SynthesisResult(setup, boundary, tuple(candidates), best, relaxed, status, message, image)

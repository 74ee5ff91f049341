"""The paper's H-infinity Q-filter synthesis (Section 1), the reference route.

``design(problem, structure, method="hinf", **options)`` solves the pseudo-loop
problem (6) for the largest gamma by the bounded search of
:mod:`qconvex.hinf.synthesis`, builds Q = P~ K~ (1 + P~ K~)^-1 (4) from the
Riccati solution, applies the internal-model approximation (10), and returns the
best *verified* filter.

What the returned filter honours
--------------------------------
* the relative degree k and the internal-model order q of the structure, exactly
  (a_i = b_i bit for bit, by (10'), see :mod:`qconvex.hinf.internal_model`);
* **not** the order n by default: the synthesised Q has the order of the
  generalised plant (order(P~) + order(W_C) + order(W_TD), after cancellations),
  as in the paper.  With ``reduce_order=True`` it is brought to order n
  (:mod:`qconvex.hinf.reduction`: reduced when n is below the full order, raised by
  cancelling pole-zero pairs and a refitted numerator when n is above it) and
  re-verified.
* W_C with fewer than q + 1 integrators (a low-pass weight, a fitted weight) is
  given the missing integral factors (s + mu) / s for the synthesis only
  (:func:`qconvex.hinf.synthesis.setup_synthesis`); the filter is verified on the
  user's W_C.
* with ``internal_model="regularised"`` the Q of the regularised problem (8) is
  returned as synthesised: its 1 - Q has zeros near -lambda instead of s = 0, so it
  does not honour q (``design.evaluation.internal_model_order`` says which q it
  has), and against exact integrators of W_C its verified gamma is 0 (``design``
  then raises InfeasibleError).

Sampled problems
----------------
A problem with an exact continuous-time image (a method ``hinf_image(structure)``
returning a :class:`qconvex.hinf.synthesis.ExactImage`, as
:class:`qconvex.sampled.SampledProblem` has) is synthesised on the image with the
image's structural pseudo plant, and every candidate is mapped back and verified on
the problem itself (:mod:`qconvex.sampled.hinf`); ``pseudo_plant`` and
``pseudo_plant_pole`` do not apply there, the other options refer to the image.

Figures in the Design
---------------------
``design.gamma`` is the verified gamma (the evaluator's).  ``design.claimed_gamma``
is the Riccati optimum (the largest gamma the Riccati test accepted for the
synthesis problem).  ``design.bracket.upper`` is the certified upper bound for every
stable Q of relative degree >= k on the original problem (the relaxed Riccati bound,
:mod:`qconvex.hinf.synthesis`), or None where none is available.  ``details``
(:class:`HinfDetails`) holds the synthesis gamma, the Riccati bracket, lambda, eps,
P~, the moved zeros of (10), the orders before and after reduction and every
candidate tried.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, equations (3)-(10).
.. [2] K. Glover and J. C. Doyle, "State-space formulae for all stabilizing
   controllers that satisfy an H-infinity-norm bound and relations to risk
   sensitivity", Systems & Control Letters 11 (1988) 167-172.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from ..errors import InfeasibleError, InvalidOptionError, SolverError, TimeLimitError
from ..hinf.internal_model import CandidateError
from ..hinf.reduction import raise_order, reduce_filter
from ..hinf.synthesis import (INTERNAL_MODELS, ExactImage, SearchSettings, SynthesisResult,
                              setup_synthesis, synthesize)
from ..limits import Deadline, DeadlineExpired
from ..problem import StackedProblem
from ..results import GammaBracket, RouteDetails, SolverStatistics, Status
from ..structure import Structure
from .base import Route, RouteOutcome

__all__ = ["HinfRoute", "HinfDetails"]


@dataclass(frozen=True)
class HinfDetails(RouteDetails):
    """Record of an H-infinity synthesis.

    Attributes
    ----------
    pseudo_plant : str
        Description of P~.
    pseudo_plant_relative_degree : int
        rel(P~) (k - 1 with the central controller, k with the non-central one).
    central_controller : bool
        Whether the central controller was used.
    frequency_scale : float
        w0 (rad/s) of the scaled variable s' = s / w0.
    regularisation : float or None
        lambda of (8) (rad/s); None when W_C has no integrators.
    control_effort : float
        eps of the control-effort row (0: none needed).
    generalized_plant_order : int
        States of the generalised plant of (6).
    synthesis_gamma : float
        gamma at which the returned Q was synthesised (slightly inside the boundary).
    riccati_lower : float
        Largest gamma the Riccati test accepted for the synthesis problem (the claim).
    riccati_upper : float or None
        Smallest gamma it rejected with certainty (outside numerical noise): an upper
        bound for the synthesis problem, which has the control-effort row.
    relaxed_upper : float or None
        Certified upper bound (relaxed problem), also ``design.bracket.upper``.
    internal_model : str
        "integrators" ((10)) or "regularised".
    moved_zeros : tuple of complex
        The zeros of 1 - Q that (10) moved to s = 0 (rad/s; approximate -lambda).
    internal_model_change : float
        Relative change verified / synthesis gamma - 1 of the returned full-order Q
        (the effect of (10), of the backoff and of rounding).
    fastest_pole : float
        Largest pole magnitude of the synthesised Q (rad/s).
    full_order : int
        Order of the full-order (synthesised) Q.
    full_order_gamma : float
        Its verified gamma.
    returned_order : int
        Order of the returned Q (= full_order unless reduced).
    riccati_tests : int
        Riccati tests run (boundary searches and candidates).
    candidate_gammas, candidate_verified : tuple of float
        Synthesis and verified gamma of every candidate tried.
    hankel_singular_values : tuple of float
        Of the full-order Q, when reduced (empty otherwise).
    reduction_pole_set : str
        Denominator family of the reduced filter ("" when not reduced).
    reduction_pole_scale : float or None
        Its scale factor alpha (None when not reduced).
    """

    pseudo_plant: str
    pseudo_plant_relative_degree: int
    central_controller: bool
    frequency_scale: float
    regularisation: float | None
    control_effort: float
    generalized_plant_order: int
    synthesis_gamma: float
    riccati_lower: float
    riccati_upper: float | None
    relaxed_upper: float | None
    internal_model: str
    moved_zeros: tuple[complex, ...]
    internal_model_change: float
    fastest_pole: float
    full_order: int
    full_order_gamma: float
    returned_order: int
    riccati_tests: int
    candidate_gammas: tuple[float, ...] = field(default=())
    candidate_verified: tuple[float, ...] = field(default=())
    hankel_singular_values: tuple[float, ...] = field(default=())
    reduction_pole_set: str = ""
    reduction_pole_scale: float | None = None

    def rows(self) -> list[tuple[str, str]]:
        """The summary rows, with what the reduction does (and does not) promise."""
        rows = super().rows()
        if self.returned_order < self.full_order:
            rows.append(("reduction", (
                f"order {self.full_order} -> {self.returned_order}: the full-order filter is "
                "truncated and its numerator refitted, which does not maximise gamma at the "
                "new order, so gamma need not grow with n; method='socp' optimises the "
                "filter at order n (its default poles start from this one)")))
        elif self.returned_order > self.full_order:
            rows.append(("reduction", (
                f"order {self.full_order} -> {self.returned_order}: raised by cancelling "
                "pole-zero pairs or a refitted numerator, never below the full-order gamma")))
        return rows


@dataclass(frozen=True)
class HinfRoute(Route):
    """H-infinity synthesis of the Q-filter via the pseudo plant (3)-(6), (8)-(10).

    Parameters
    ----------
    pseudo_plant : control.TransferFunction, optional
        A user P~ (stable, minimum phase) of relative degree k - 1 or k.
        Default: 1/(s/p + 1)^(k-1) (see :mod:`qconvex.hinf.pseudo_plant`).
    pseudo_plant_pole : float, optional
        p of the default P~ (rad/s); default: the frequency scale w0.
    regularisation : float, optional
        lambda of (8) (rad/s); default 1e-5 x the lowest characteristic frequency
        (:data:`qconvex.hinf.synthesis.REGULARISATION_RATIO`).
    control_effort : float, optional
        eps of the control-effort row, needed when W_TD P~ is strictly proper; default
        such that eps |P~^-1| stays below 1e-3 |W_TD| up to the highest characteristic
        frequency (:data:`qconvex.hinf.synthesis.EFFORT_INFLUENCE`).
    frequency_scale : float, optional
        w0 (rad/s); default: geometric mean of the characteristic frequencies.
    internal_model : {"integrators", "regularised"}, optional
        Apply (10) (default; a_i = b_i exactly for i <= q) or return the regularised Q.
    reduce_order : bool, optional
        Return a filter of the structure's order n, reduced or raised from the full
        order (default False: the full-order filter).
    gamma_bracket : tuple of float, optional
        Initial (low, high) guess of the gamma bracket (widened when needed).
    gamma_tolerance : float, optional
        Relative width of the Riccati bracket at which the bisection stops.
    bracket_factor : float, optional
        Step factor of the bracket search.
    max_bracket_steps : int, optional
        Bracket steps allowed in each direction.
    max_iterations : int, optional
        Riccati tests allowed per boundary search.
    backoff : float, optional
        First relative distance below the Riccati boundary at which Q is built.
    max_backoff_steps : int, optional
        Candidates tried (the backoff grows by sqrt(10) each time).
    acceptance : float, optional
        Relative gap between verified and synthesis gamma that ends the candidates.
    certify_upper : bool, optional
        Compute the certified upper bound (one more boundary search).
    time_limit : float or None, optional
        Seconds for the whole search.
    """

    name: ClassVar[str] = "hinf"
    needs_rational_weights: ClassVar[bool] = True
    designs_sampled: ClassVar[bool] = True
    solves_closed_loop: ClassVar[bool] = True
    pseudo_plant: object = None
    pseudo_plant_pole: float | None = None
    regularisation: float | None = None
    control_effort: float | None = None
    frequency_scale: float | None = None
    internal_model: str = "integrators"
    reduce_order: bool = False
    gamma_bracket: tuple[float, float] | None = None
    gamma_tolerance: float = 1e-7
    bracket_factor: float = 10.0
    max_bracket_steps: int = 30
    max_iterations: int = 120
    backoff: float = 1e-4
    max_backoff_steps: int = 8
    acceptance: float = 2e-4
    certify_upper: bool = True
    time_limit: float | None = 10.0

    def __post_init__(self) -> None:
        if self.internal_model not in INTERNAL_MODELS:
            raise ValueError(f"internal_model must be one of {INTERNAL_MODELS}, got {self.internal_model!r}")
        if not isinstance(self.reduce_order, bool):
            raise ValueError(f"reduce_order must be True or False, got {self.reduce_order!r}")
        if self.reduce_order and self.internal_model != "integrators":
            raise ValueError("reduce_order=True needs internal_model='integrators' (the reduction "
                             "keeps q exact, which the regularised Q does not have)")
        for name in ("gamma_tolerance", "backoff", "acceptance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0 < value < 1):
                raise ValueError(f"{name} must be in (0, 1), got {value!r}")
        if not (isinstance(self.bracket_factor, (int, float)) and self.bracket_factor > 1):
            raise ValueError(f"bracket_factor must be > 1, got {self.bracket_factor!r}")
        for name in ("max_bracket_steps", "max_iterations", "max_backoff_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")

    @property
    def honours_order(self) -> bool:  # type: ignore[override]
        """Only the reduced filter has the structure's order n."""
        return self.reduce_order

    @property
    def honours_internal_model(self) -> bool:
        """The regularised filter does not honour q (its 1 - Q has no zeros at 0)."""
        return self.internal_model == "integrators"

    def settings(self) -> SearchSettings:
        """The search bounds of this route."""
        return SearchSettings(
            gamma_bracket=self.gamma_bracket, gamma_tolerance=self.gamma_tolerance,
            bracket_factor=self.bracket_factor, max_bracket_steps=self.max_bracket_steps,
            max_tests=self.max_iterations, backoff=self.backoff,
            max_backoff_steps=self.max_backoff_steps, acceptance=self.acceptance,
        )

    def synthesize(self, problem: StackedProblem, structure: Structure, deadline: Deadline) -> SynthesisResult:
        """Run the synthesis (without reduction); see :func:`qconvex.hinf.synthesis.synthesize`."""
        image = _exact_image(problem, structure)
        if image is not None:
            if self.pseudo_plant is not None or self.pseudo_plant_pole is not None:
                raise InvalidOptionError(
                    f"pseudo_plant and pseudo_plant_pole do not apply to a {type(problem).__name__}: "
                    f"its synthesis uses the exact pseudo plant of its image ({image.description})")
            setup = setup_synthesis(
                image.problem, structure, regularisation=self.regularisation,
                control_effort=self.control_effort, frequency_scale=self.frequency_scale,
                internal_model=self.internal_model, gamma_bracket=self.gamma_bracket,
                structural_pseudo_plant=image.pseudo_plant,
                relaxed_pseudo_plant=image.relaxed_pseudo_plant,
            )
            return synthesize(image.problem, setup, self.settings(), deadline, self.certify_upper,
                              image=image)
        setup = setup_synthesis(
            problem, structure, pseudo_plant=self.pseudo_plant,
            pseudo_plant_pole=self.pseudo_plant_pole, regularisation=self.regularisation,
            control_effort=self.control_effort, frequency_scale=self.frequency_scale,
            internal_model=self.internal_model, gamma_bracket=self.gamma_bracket,
        )
        return synthesize(problem, setup, self.settings(), deadline, self.certify_upper)

    def solve(self, problem: StackedProblem, structure: Structure, deadline: Deadline) -> RouteOutcome:
        """Synthesise, verify, optionally reduce; see the module docstring."""
        result = self.synthesize(problem, structure, deadline)
        best = result.best
        bracket = GammaBracket(0.0, result.certified_upper)
        statistics = SolverStatistics(deadline.elapsed(), result.riccati_tests,
                                      result.boundary.tests, result.status, result.message)
        if best is None or best.filter is None:
            text = (f"H-infinity search for {structure} found no verified filter "
                    f"(Riccati bracket {result.boundary.lower}, {result.boundary.rejected}; "
                    f"{result.status.value}): {result.message}")
            if result.boundary.lower is None and result.boundary.status is Status.INFEASIBLE:
                raise InfeasibleError(text, bracket=bracket, status=Status.INFEASIBLE,
                                      statistics=statistics)
            if result.status is Status.TIME_LIMIT:
                raise TimeLimitError(text, bracket=bracket, status=result.status, statistics=statistics)
            raise SolverError(text, bracket=bracket, status=result.status, statistics=statistics)
        coefficients, gamma = best.filter, best.verified_gamma
        status, message = result.status, result.message
        hsv: tuple[float, ...] = ()
        pole_set, pole_scale = "", None
        if self.reduce_order and coefficients.order != structure.order:
            # to order n: balanced truncation below the full order, cancelling pole-zero
            # pairs (and a refitted numerator) above it
            image = result.image
            if image is None:
                change = reduce_filter if coefficients.order > structure.order else raise_order
            else:
                change = image.reduce if coefficients.order > structure.order else image.raise_order
            try:
                reduced = change(problem, coefficients, gamma, structure, deadline)
            except CandidateError as error:
                raise SolverError(f"order reduction to {structure} failed: {error}",
                                  bracket=GammaBracket(gamma, result.certified_upper),
                                  status=Status.SOLVER_FAILED, statistics=statistics) from error
            except DeadlineExpired as stop:
                raise TimeLimitError(
                    f"the time limit ended the order reduction to {structure} before it met a "
                    f"candidate ({stop}); the full-order filter (order {coefficients.order}) "
                    f"verified at gamma {gamma:.6g}: raise time_limit or use reduce_order=False",
                    bracket=GammaBracket(gamma, result.certified_upper), status=Status.TIME_LIMIT,
                    statistics=statistics) from stop
            hsv = reduced.hankel_singular_values
            pole_set, pole_scale = reduced.pole_set, reduced.pole_scale
            coefficients = reduced.filter
        notes = [message] if message else []
        if coefficients.order != structure.order:
            notes.append(f"full-order Q of order {coefficients.order}: the structure's n = "
                         f"{structure.order} is not honoured (reduce_order=True reduces it)")
        if self.internal_model == "regularised":
            notes.append(f"regularised filter of (8): a_i = b_i holds only for i <= "
                         f"{coefficients.internal_model_order}, not for i <= q = "
                         f"{structure.internal_model_order}")
        message = "; ".join(notes)
        details = HinfDetails(
            pseudo_plant=result.setup.plant.pseudo_plant.describe(),
            pseudo_plant_relative_degree=result.setup.plant.pseudo_plant.relative_degree,
            central_controller=result.setup.central,
            frequency_scale=result.setup.plant.frequency_scale,
            regularisation=result.setup.plant.regularisation,
            control_effort=result.setup.plant.control_effort,
            generalized_plant_order=result.setup.plant.n_states,
            synthesis_gamma=best.synthesis_gamma,
            riccati_lower=float(result.boundary.lower),
            riccati_upper=result.boundary.upper,
            relaxed_upper=result.certified_upper,
            internal_model=self.internal_model,
            moved_zeros=best.moved_zeros,
            internal_model_change=best.verified_gamma / best.synthesis_gamma - 1.0,
            fastest_pole=best.fastest_pole,
            full_order=best.filter.order,
            full_order_gamma=best.verified_gamma,
            returned_order=coefficients.order,
            riccati_tests=result.riccati_tests,
            candidate_gammas=tuple(c.synthesis_gamma for c in result.candidates),
            candidate_verified=tuple(c.verified_gamma for c in result.candidates),
            hankel_singular_values=hsv,
            reduction_pole_set=pole_set,
            reduction_pole_scale=pole_scale,
        )
        return RouteOutcome(
            filter=coefficients, claimed_gamma=float(result.boundary.lower),
            upper_bound=result.certified_upper, n_solves=result.riccati_tests,
            n_iterations=result.boundary.tests, status=status, message=message, details=details,
        )


def _exact_image(problem: object, structure: Structure) -> ExactImage | None:
    """The problem's exact continuous-time image for the synthesis, if it has one."""
    build = getattr(problem, "hinf_image", None)
    return None if build is None else build(structure)

"""W_TD and W_C of (23) and (27) from the outer loop: rational fits, certified.

:func:`robustness_weight_from_bound` fits a W_TD above the target m = (1 + margin) /
E(w) and :func:`performance_weight_from_sensitivity` a W_C above (1 + margin) |W_SD S0|,
both with the
fit of :mod:`qconvex.closed_loop.weight_fitting.fit`, started also from a balanced
truncation of the loop function that dominates the target (W_T S0 for (23), the
non-integral part of W_SD S0 for (27)), and certified on continuous frequency against
the true E(w) and |W_SD S0| (:mod:`qconvex.closed_loop.weight_fitting.inequalities`).

Structure and order
-------------------
By default (``order=None``) both follow the target.  The order is chosen by the fit
(the lowest within 0.005 decades of the best, up to eight poles).  W_C takes the
target's slopes at both ends: |W_SD S0| ~ w^a as w -> 0, where a = (integrators of L)
- (integrators of W_SD), so W_C gets -a integrators when a < 0 and a exact zeros at
s = 0 when a > 0 (an L with integrators makes |W_SD S0| vanish at s = 0, and a W_C
keeping the integrators of W_SD would lie decades above it there); and ~ w^b as
w -> inf (b = the excess of W_SD), so W_C rolls off as fast.  Measured on a DC motor
with an integrator under a lead controller (W_SD with two poles near s = 0): the
W_C of the former default, order 0 with the integrators of W_SD, was a constant
up to 8.5 decades above the bound; the slope-matched fit at the chosen order 5
lies on it.  W_TD takes the excess of the target at high frequency (that of W_T:
an improper W_T gives an improper W_TD).  With an explicit ``order`` the former
structure is kept (W_C with the integrators of W_SD and as many zeros as poles, W_TD
with ``excess``).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, equations (21)-(28).
"""

from __future__ import annotations

import math

import control
import numpy as np
from numpy.typing import ArrayLike

from ...errors import InfeasibleError
from ...magnitude_bounds import FactoredMagnitude, MagnitudeInequality
from .bound_data import check_margin
from .fit import (
    DEFAULT_DECADES,
    DEFAULT_MAX_GAIN_RAISES,
    DEFAULT_MAX_REFINEMENTS,
    DEFAULT_POINTS,
    DEFAULT_TIME_LIMIT,
    check_asymptotes,
    check_order,
    fit_and_certify,
    fit_grid,
    model_starts,
)
from .fitted import FittedWeight
from .inequalities import (
    CERTIFICATE_TIME_LIMIT,
    DEFAULT_MARGIN,
    check_precondition,
    outer_loop,
    factored_sensitivity_weight,
    factored_uncertainty_weight,
)
from .arrays import FloatArray

__all__ = ["robustness_weight_from_bound", "performance_weight_from_sensitivity", "ROBUSTNESS_FLOOR",
           "loop_model"]


#: Default floor of the W_TD objective: magnitudes well below it do not count in the
#: tightness being minimised.  |Q| is at most about 1 (Q(0) = 1), so where |W_TD|
#: < 0.1 the bound |W_TD Q| < 1 of (25) is slack whatever the fit; without a floor
#: the decades where 1/E is tiny (below the loop's crossover) dominate the integral.
ROBUSTNESS_FLOOR = 0.1


def robustness_weight_from_bound(
    plant: object,
    controller: object,
    uncertainty_weight: object,
    order: int | None = None,
    *,
    margin: float = DEFAULT_MARGIN,
    excess: int | None = None,
    floor: float = ROBUSTNESS_FLOOR,
    frequencies: ArrayLike | None = None,
    points: int = DEFAULT_POINTS,
    decades: float = DEFAULT_DECADES,
    max_refinements: int = DEFAULT_MAX_REFINEMENTS,
    max_gain_raises: int = DEFAULT_MAX_GAIN_RAISES,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> FittedWeight:
    """A rational W_TD of a chosen order with E(w) |W_TD(jw)| > 1 + margin for all w, certified.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (SISO, continuous, proper; C stabilises Pn; integrators allowed).
    uncertainty_weight : control.TransferFunction or control.StateSpace
        W_T of (15), stable (improper allowed).
    order : int, optional
        Number of poles of W_TD; default: chosen by the fit (module notes).
    margin : float, optional
        Relative margin of (23): the target is m = (1 + margin) / E(w).
    excess : int, optional
        Numerator degree minus ``order`` (W_TD may be improper by up to k, (29));
        default: the excess of the target at high frequency, at least 0.
    floor : float, optional
        Magnitude below which the tightness of W_TD does not count in the objective
        (see :func:`fit_upper_bound` and ``ROBUSTNESS_FLOOR``); 0 minimises the plain
        integral of log(|W_TD| / m) over the grid.
    frequencies : array_like, optional
        The fit grid; default ``points`` log-spaced frequencies over the loop's and
        W_T's corner frequencies widened by ``decades``.  The objective is the
        integral of log(|W_TD| / m) over this grid's band (points added by a
        refinement only add constraints): a grid restricted to the band where m is
        not negligible gives a tighter fit there, but outside it W_TD is only held
        above m by the certificate (|W_TD(0)| may then exceed 1, which (29) rejects).
    points : int, optional
        Size of the default grid.
    decades : float, optional
        Widening of the default grid.
    max_refinements, max_gain_raises : int, optional
        Bounds on the continuous-frequency repair steps (module notes).
    time_limit : float or None, optional
        Seconds for the fit (each certificate has its own bounded budget).

    Returns
    -------
    FittedWeight
        ``system`` is W_TD; ``certificate`` proves (23) with ``margin`` on continuous
        frequency against the true E(w) (not the grid data); ``tightness`` is
        log10(|W_TD| E / (1 + margin)) on the grid.

    Raises
    ------
    InvalidWeightError
        For inadmissible systems.
    InfeasibleError
        If C does not stabilise Pn; if ||W_T T0||_inf >= 1 (E(w) <= 0: the message
        says where); if the requested order/excess cannot bound 1/E asymptotically;
        if (1 + margin)/E(0) >= 1 (then |W_TD(0)| >= 1 and no Q with Q(0) = 1 meets
        (25)); or if the fit could not be certified.
    TimeLimitError
        If no fit was completed in time.

    See Also
    --------
    performance_weight_from_sensitivity : the W_C of (27).
    certify_robustness_weight : the certificate for any given W_TD.
    qconvex.closed_loop.derive_weights : both fits for a ClosedLoopProblem.

    Notes
    -----
    (23) reads |W_TD^-1| < E = |W_T^-1 (1 + L)| - |L|; with margin, E |W_TD| >= 1 + margin,
    certified in the form (1 + margin) |W_T S0 / W_TD| + |W_T T0| <= 1.

    Examples
    --------
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> fit = robustness_weight_from_bound(case.nominal_plant, case.controller,
    ...                                    case.uncertainty_weight, 3, points=200)
    >>> fit.certified
    True
    """
    margin = check_margin(margin)
    loop = outer_loop(plant, controller)
    uncertainty = factored_uncertainty_weight(uncertainty_weight)
    check_precondition(loop, uncertainty, CERTIFICATE_TIME_LIMIT)
    main = uncertainty * loop.sensitivity_magnitude()
    offset = uncertainty * loop.complementary_magnitude()
    if excess is None:
        excess = max(main.high_frequency_power, 0)
    check_order(0 if order is None else order, excess, 0)
    check_asymptotes(main.high_frequency_power, order, excess, 0, "robustness weight W_TD")
    if main.low_frequency_power == 0:
        dc_target = (1.0 + margin) * main.low_frequency_coefficient / (
            1.0 - float(offset.magnitude(np.zeros(1))[0]))
        if dc_target >= 1.0:
            raise InfeasibleError(
                f"(23) with margin {margin:g} forces |W_TD(0)| >= (1 + margin)/E(0) = "
                f"{dc_target:.6g} >= 1, but every Q of (2) has Q(0) = 1, so ||W_TD Q||_inf < 1 "
                "(25) is impossible: add an integrator to C or lower W_T at low frequency"
            )
    corners = np.concatenate([loop.corner_frequencies(), uncertainty.corner_frequencies])
    omega = fit_grid(frequencies, corners, points, decades)
    scale = math.log1p(margin)

    def log_target(points_: FloatArray) -> FloatArray:
        return scale + main.log_magnitude(points_) - np.log1p(-offset.magnitude(points_))

    model = loop_model(plant, controller, uncertainty_weight)

    def inequality_of(system: control.TransferFunction) -> MagnitudeInequality:
        weight = FactoredMagnitude.from_system(system)
        return MagnitudeInequality(main * weight.inverse(), (offset,), "(23): E(w) |W_TD(jw)| >= 1 + margin")

    return fit_and_certify(
        omega=omega, log_target=log_target, order=order, excess=excess, integrators=0,
        margin=margin, initial=lambda chosen: model_starts(model, chosen, excess, omega),
        inequality_of=inequality_of, max_refinements=max_refinements,
        max_gain_raises=max_gain_raises, time_limit=time_limit,
        description="robustness weight W_TD of (23)", floor=floor,
    )


def performance_weight_from_sensitivity(
    plant: object,
    controller: object,
    sensitivity_weight: object,
    order: int | None = None,
    *,
    margin: float = DEFAULT_MARGIN,
    floor: float = 0.0,
    frequencies: ArrayLike | None = None,
    points: int = DEFAULT_POINTS,
    decades: float = DEFAULT_DECADES,
    max_refinements: int = DEFAULT_MAX_REFINEMENTS,
    max_gain_raises: int = DEFAULT_MAX_GAIN_RAISES,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
) -> FittedWeight:
    """A rational W_C with |W_C| > (1 + margin) |W_SD / (1 + L)| for all w (27), certified.

    By default W_C = s^a F with F stable, minimum phase and proper, a and the roll-off of
    F taken from the slopes of |W_SD S0| at both ends and the order of F chosen by the
    fit (module notes).  With an explicit ``order`` the exact integrators of W_SD (its
    q + 1 integral factors) are kept as exact integrators of W_C: W_C = F / s^(q+1)
    with F biproper of ``order`` poles.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (C stabilises Pn).
    sensitivity_weight : control.TransferFunction or control.StateSpace
        W_SD of (19), e.g. ``integral_weight(q, w_s)``.
    order : int, optional
        Number of poles of F (W_C then has ``order`` + q + 1 poles); default: the
        slope-matched structure at the order the fit chooses.
    margin : float, optional
        Relative margin: the target is (1 + margin) |W_SD S0|.
    floor : float, optional
        As for :func:`fit_upper_bound`; 0 (the default) because W_C (1 - Q) matters at
        every frequency below the crossover, where |W_C| is large.
    frequencies, points, decades, max_refinements, max_gain_raises, time_limit
        As for :func:`robustness_weight_from_bound`.

    Returns
    -------
    FittedWeight
        ``system`` is W_C; ``integrators`` its power of 1/s (q + 1 with an explicit
        order; negative for exact zeros at s = 0); ``certificate`` proves (27) with
        the margin on continuous frequency.

    Raises
    ------
    InvalidWeightError
        For inadmissible systems.
    InfeasibleError
        If C does not stabilise Pn, or the fit could not be certified.
    TimeLimitError
        If no fit was completed in time.

    See Also
    --------
    robustness_weight_from_bound : the W_TD of (23).
    certify_performance_weight : the certificate for any given W_C.

    Notes
    -----
    With S0 = 1/(1 + L), (27) is |W_SD S0| < |W_C|; certified as (1 + margin)
    |W_SD S0 / W_C| <= 1, the integrators of W_SD and W_C cancelling analytically.
    Order 0 gives W_C = c W_SD with c = (1 + margin) sup |W_SD s^(q+1) S0| / |W_SD s^(q+1)|
    when W_SD is a pure integral weight (the paper's choice W_C = 1.2 W_SD).

    Examples
    --------
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> fit = performance_weight_from_sensitivity(case.nominal_plant, case.controller,
    ...                                           case.sensitivity_weight(1), 0, points=200)
    >>> fit.integrators, fit.certified
    (2, True)
    """
    margin = check_margin(margin)
    check_order(0 if order is None else order, 0, 0)
    loop = outer_loop(plant, controller)
    sensitivity, integrators = factored_sensitivity_weight(sensitivity_weight)
    main = sensitivity * loop.sensitivity_magnitude()
    excess = 0
    if order is None:
        # the slopes of the target at both ends (module notes)
        integrators = -main.low_frequency_power
        excess = main.high_frequency_power - main.low_frequency_power
    check_asymptotes(main.high_frequency_power, order, excess, integrators, "performance weight W_C")
    corners = np.concatenate([loop.corner_frequencies(), sensitivity.corner_frequencies])
    omega = fit_grid(frequencies, corners, points, decades)
    scale = math.log1p(margin)

    def log_target(points_: FloatArray) -> FloatArray:
        return scale + main.log_magnitude(points_)

    shift = control.tf([1, 0], [1]) ** integrators if integrators >= 0 \
        else control.tf([1], [1, 0]) ** (-integrators)
    model = loop_model(plant, controller, control.tf(sensitivity_weight) * shift)

    def inequality_of(system: control.TransferFunction) -> MagnitudeInequality:
        weight = FactoredMagnitude.from_system(system)
        return MagnitudeInequality(main * weight.inverse(), (),
                                   "(27): |W_C(jw)| >= (1 + margin) |W_SD(jw) / (1 + L(jw))|")

    return fit_and_certify(
        omega=omega, log_target=log_target, order=order, excess=excess, integrators=integrators,
        margin=margin, initial=lambda chosen: model_starts(model, chosen, excess, omega),
        inequality_of=inequality_of, max_refinements=max_refinements,
        max_gain_raises=max_gain_raises, time_limit=time_limit,
        description="performance weight W_C of (27)", floor=floor,
    )


def loop_model(plant: object, controller: object,
                weight: object | None) -> control.TransferFunction | None:
    """weight * S0 (or S0) as a TransferFunction, for the model-based starting point."""
    try:
        loop = control.tf(plant) * control.tf(controller)
        sensitivity = control.tf(loop.den[0][0], np.polyadd(loop.den[0][0], loop.num[0][0]))
        model = sensitivity if weight is None else control.tf(weight) * sensitivity
        return control.minreal(model, verbose=False)
    except Exception:  # only a starting point is lost
        return None

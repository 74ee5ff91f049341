"""(23) and (27) in the normal form of the magnitude certificates, and their certificates.

The paper (Section 2.3) replaces the closed-loop problem (20) by the inner-loop
problem (29) through two weights that must satisfy, strictly and for every w,

    (23)  |W_TD^-1(jw)| < E(w) := |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,    L = Pn C,
    (27)  |W_SD(jw) / (1 + L(jw))| < |W_C(jw)|.

E(w) > 0 for all w requires ||W_T T0||_inf < 1 with T0 = L / (1 + L).  With
S0 = 1 / (1 + L), E = (1 - |W_T T0|) / |W_T S0|, which is how it is evaluated here (no
cancellation at low frequency, where both terms of E grow like |L|): (23) with a
margin m is (1 + m) |W_T S0 / W_TD| + |W_T T0| <= 1, and (27) is
(1 + m) |W_SD S0 / W_C| <= 1, both in the form A + sum B_i <= 1 that
:func:`qconvex.magnitude_bounds.certify` proves on continuous frequency.  |S0| and |T0|
are the factored magnitudes of :class:`~qconvex.closed_loop.factors.OuterLoop`, so the
integrators of L and W_SD cancel analytically.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, equations (21)-(28).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InfeasibleError, InvalidWeightError
from ...formatting import frequency_text
from ...magnitude_bounds import (
    DEFAULT_TIME_LIMIT as CERTIFICATE_TIME_LIMIT,
    FactoredMagnitude,
    MagnitudeCertificate,
    MagnitudeInequality,
    certify,
    norm_inequality,
)
from ...weights import RationalWeight, validate_weight
from ..factors import OuterLoop, factors, unstable

__all__ = [
    "DEFAULT_MARGIN",
    "CERTIFICATE_TIME_LIMIT",
    "outer_loop",
    "factored_uncertainty_weight",
    "factored_sensitivity_weight",
    "check_precondition",
    "robustness_inequality",
    "performance_inequality",
    "certify_robustness_weight",
    "certify_performance_weight",
]


#: Default relative margin of (23) and (27): E |W_TD| >= 1.1 and |W_C| >= 1.1 |W_SD S0|.
DEFAULT_MARGIN = 0.1


def outer_loop(plant: object, controller: object) -> OuterLoop:
    """L = Pn C for the fits, checked: C stabilises Pn (1 + L has its roots in Re < 0).

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (SISO, continuous, proper).

    Returns
    -------
    OuterLoop

    Raises
    ------
    InvalidWeightError
        For a system that is not SISO, continuous, proper, finite and nonzero.
    InfeasibleError
        If 1 + L is identically zero or has a root with Re >= 0 (the roots of the
        characteristic polynomial Dn Dc + Nn Nc, which the magnitudes of S0 and T0 use).
    """
    loop = OuterLoop(factors(plant, "plant Pn", InvalidWeightError),
                     factors(controller, "controller C", InvalidWeightError))
    characteristic = loop.characteristic
    if characteristic.size < 2 and not np.any(characteristic):
        raise InfeasibleError("1 + L is identically zero: the loop is not well posed")
    poles = np.roots(characteristic[::-1])
    bad = poles[unstable(poles)]
    if bad.size or characteristic[0] == 0:
        pole = bad[0] if bad.size else 0.0
        raise InfeasibleError(
            f"the outer loop is not stable: 1 + Pn C has a closed-loop pole at {pole:.6g} "
            "(Re >= 0).  (23) and (27) presume that C stabilises Pn; redesign C"
        )
    return loop


def factored_uncertainty_weight(system: object) -> FactoredMagnitude:
    """|W_T(jw)| factored, for the certificates (W_T stable, rational, maybe improper).

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        W_T of (15).

    Raises
    ------
    InvalidWeightError
        For an inadmissible or frequency-data W_T.
    """
    weight = validate_weight(system, "uncertainty_weight W_T", allow_integrators=False, allow_improper=True)
    if not isinstance(weight, RationalWeight):
        raise InvalidWeightError(
            "uncertainty_weight W_T must be rational (TransferFunction/StateSpace) for a "
            "continuous-frequency bound; for measured data use bound_data on its grid"
        )
    return FactoredMagnitude.from_system(weight.system)


def factored_sensitivity_weight(system: object) -> tuple[FactoredMagnitude, int]:
    """|W_SD(jw)| factored and its number of exact integrators.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        W_SD of (19) (stable up to exact integrators, proper).

    Raises
    ------
    InvalidWeightError
        For an inadmissible or frequency-data W_SD.
    """
    weight = validate_weight(system, "sensitivity_weight W_SD", allow_integrators=True, allow_improper=False)
    if not isinstance(weight, RationalWeight):
        raise InvalidWeightError(
            "sensitivity_weight W_SD must be rational (TransferFunction/StateSpace); "
            "for measured data use bound_data on its grid"
        )
    return FactoredMagnitude.from_system(weight.system), weight.integrators


def check_precondition(loop: OuterLoop, uncertainty: FactoredMagnitude, time_limit: float | None) -> None:
    """Prove ||W_T T0||_inf < 1 (E(w) > 0 for all w) or raise, saying where it fails."""
    product = uncertainty * loop.complementary_magnitude()
    certificate = certify(
        norm_inequality(product, "||W_T T0||_inf < 1 (E(w) > 0)"), 0.0, time_limit=time_limit
    )
    if certificate.proven:
        return
    where = frequency_text(certificate.worst_frequency)
    peak = 1.0 / (1.0 + certificate.worst_margin) if certificate.worst_margin > -1 else math.inf
    if certificate.worst_margin <= 0:
        raise InfeasibleError(
            f"||W_T T0||_inf >= 1: |W_T T0| = {peak:.6g} at {where}, so E(w) = "
            "|W_T^-1 (1 + L)| - |L| <= 0 there and no W_TD satisfies (23).  Lower the "
            "outer-loop bandwidth or the uncertainty weight until ||W_T T0||_inf < 1"
        )
    raise InfeasibleError(
        f"could not prove ||W_T T0||_inf < 1 (E(w) > 0): |W_T T0| reaches {peak:.6g} at "
        f"{where} ({certificate.message}); the loop is too close to the bound"
    )


def robustness_inequality(
    plant: object, controller: object, uncertainty_weight: object, robustness_weight: object
) -> MagnitudeInequality:
    """(23) in the normal form of :mod:`qconvex.magnitude_bounds`: margin(w) = E(w) |W_TD(jw)| - 1.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C (SISO, continuous, proper; C must stabilise Pn).
    uncertainty_weight : control.TransferFunction or control.StateSpace
        W_T of (15) (stable; may be improper).
    robustness_weight : control.TransferFunction or control.StateSpace
        W_TD.

    Returns
    -------
    MagnitudeInequality
        A = W_T S0 / W_TD, B_1 = W_T T0.

    Raises
    ------
    InvalidWeightError
        For inadmissible systems.
    InfeasibleError
        If C does not stabilise Pn.

    Notes
    -----
    E = |W_T^-1 (1 + L)| - |L| = |1 + L| (1 - |W_T T0|) / |W_T|, so
    E |W_TD| - 1 = (1 - |W_T T0|) / |W_T S0 / W_TD| - 1.
    """
    loop = outer_loop(plant, controller)
    uncertainty = factored_uncertainty_weight(uncertainty_weight)
    robustness = FactoredMagnitude.from_system(
        validate_weight(robustness_weight, "robustness_weight W_TD", allow_integrators=False,
                        allow_improper=True).system
    )
    main = uncertainty * loop.sensitivity_magnitude() * robustness.inverse()
    return MagnitudeInequality(main, (uncertainty * loop.complementary_magnitude(),),
                               "(23): E(w) |W_TD(jw)| >= 1 + margin")


def performance_inequality(
    plant: object, controller: object, sensitivity_weight: object, performance_weight: object
) -> MagnitudeInequality:
    """(27) in normal form: margin(w) = |W_C (1 + L) / W_SD| - 1.

    Parameters
    ----------
    plant, controller : control.TransferFunction or control.StateSpace
        Pn and C.
    sensitivity_weight : control.TransferFunction or control.StateSpace
        W_SD of (19) (stable up to exact integrators, proper).
    performance_weight : control.TransferFunction or control.StateSpace
        W_C.

    Returns
    -------
    MagnitudeInequality
        A = W_SD S0 / W_C (exact integrators cancel analytically).
    """
    loop = outer_loop(plant, controller)
    sensitivity, _ = factored_sensitivity_weight(sensitivity_weight)
    performance = FactoredMagnitude.from_system(
        validate_weight(performance_weight, "performance_weight W_C", allow_integrators=True,
                        allow_improper=False).system
    )
    main = sensitivity * loop.sensitivity_magnitude() * performance.inverse()
    return MagnitudeInequality(main, (), "(27): |W_C(jw)| >= (1 + margin) |W_SD(jw) / (1 + L(jw))|")


def certify_robustness_weight(
    plant: object,
    controller: object,
    uncertainty_weight: object,
    robustness_weight: object,
    margin: float = 0.0,
    *,
    time_limit: float | None = CERTIFICATE_TIME_LIMIT,
) -> MagnitudeCertificate:
    """Certificate of (23) with a margin, E(w) |W_TD(jw)| > 1 + margin for all w.

    Parameters
    ----------
    plant, controller, uncertainty_weight, robustness_weight : control.TransferFunction
        Pn, C, W_T and W_TD (see :func:`robustness_inequality`).
    margin : float, optional
        Required relative margin (0: plain strict (23)).
    time_limit : float or None, optional
        Seconds for the certificate.

    Returns
    -------
    MagnitudeCertificate

    See Also
    --------
    certify_performance_weight : (27).
    qconvex.check_robustness_weight : the same condition on a grid.

    Examples
    --------
    >>> from qconvex.cases import load_case
    >>> case = load_case("two_inertia_joint")
    >>> certificate = certify_robustness_weight(case.nominal_plant, case.controller,
    ...     case.uncertainty_weight, case.robustness_weight, margin=0.1)
    >>> certificate.proven, round(certificate.worst_margin, 3)
    (True, 0.107)
    """
    inequality = robustness_inequality(plant, controller, uncertainty_weight, robustness_weight)
    return certify(inequality, margin, time_limit=time_limit)


def certify_performance_weight(
    plant: object,
    controller: object,
    sensitivity_weight: object,
    performance_weight: object,
    margin: float = 0.0,
    *,
    time_limit: float | None = CERTIFICATE_TIME_LIMIT,
) -> MagnitudeCertificate:
    """Certificate of (27) with a margin, |W_C| > (1 + margin) |W_SD / (1 + L)| for all w.

    Parameters
    ----------
    plant, controller, sensitivity_weight, performance_weight : control.TransferFunction
        Pn, C, W_SD and W_C (see :func:`performance_inequality`).
    margin : float, optional
        Required relative margin.
    time_limit : float or None, optional
        Seconds for the certificate.

    Returns
    -------
    MagnitudeCertificate

    See Also
    --------
    certify_robustness_weight : (23).
    qconvex.check_performance_weight : the same condition on a grid.
    """
    inequality = performance_inequality(plant, controller, sensitivity_weight, performance_weight)
    return certify(inequality, margin, time_limit=time_limit)

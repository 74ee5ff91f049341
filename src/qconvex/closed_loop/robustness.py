"""The robust-stability test (14)/(16) of the loop with DOB, and its precondition.

With P = Pn (1 + Delta), Delta stable (11), the paper's Fig. 2 closes Delta around
T = (L + Q) / (1 + L) (13); by the small-gain theorem the internally stable loop stays
stable for every Delta with |Delta(jw)| <= |W_T(jw)| (15) iff ||W_T T||_inf < 1 (16).
Section 2.3 asks for the conventional test ||W_T T0||_inf < 1 of the loop without DOB
first: it is exactly E(w) > 0 of (23).  Both norms are computed on continuous
frequency by the Hamiltonian method, on the realisations of
:mod:`qconvex.closed_loop.responses`, after the internal-stability check of
:class:`~qconvex.closed_loop.DobLoop`; an improper W_T (growing like s^e) is handled
by realising (s + 1)^e T exactly from the Markov parameters of T.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.2, equations (11)-(16), and Section 2.3.
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996 (the small-gain theorem, robust stability under multiplicative
   uncertainty).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidStructureError, InvalidWeightError
from ..formatting import at_frequency
from ..norms import hinf_norm
from ..realization import Realization, series
from ..weights import RationalWeight, validate_weight
from .factors import unscaled
from .loop import DobLoop
from .responses import complementary_realization, loop_scale

__all__ = ["RobustStability", "robust_stability_norm", "MARKOV_TOLERANCE"]


#: Markov parameters that the relative degree says are zero must be below this
#: relative size (|C A^i B| <= tol ||C A^i|| ||B||) before they are dropped.
MARKOV_TOLERANCE = 1e-9


@dataclass(frozen=True, repr=False)
class RobustStability:
    """The robust-stability test (14)/(16) of the loop with DOB, on continuous frequency.

    Attributes
    ----------
    norm : float
        ||W_T T||_inf; ``inf`` when the loop is not internally stable (then no
        norm is meaningful, see ``internally_stable`` and ``message``).
    peak_frequency : float or None
        Where it peaks (rad/s; inf: the limit at infinite frequency).
    robustly_stable : bool
        Internally stable and ``norm < 1``: stable for every multiplicative
        perturbation (11) with |Delta(jw)| <= |W_T(jw)| (15).
    internally_stable : bool
        The nominal loop with DOB (P = Pn) is internally stable.
    spectral_abscissa : float
        max Re of its closed-loop poles (rad/s).
    nominal_norm : float
        ||W_T T0||_inf of the loop without DOB, T0 = L / (1 + L) (section 2.3);
        ``inf`` when that loop is unstable.
    nominal_peak_frequency : float or None
        Where it peaks (rad/s).
    precondition_holds : bool
        The loop without DOB is stable and ``nominal_norm < 1``, so that E(w) > 0
        at every frequency and (23) can be met by some W_TD.
    outer_loop_stable : bool
        The loop without DOB is internally stable.
    message : str
        Why a figure is missing or a test fails.
    """

    norm: float
    peak_frequency: float | None
    robustly_stable: bool
    internally_stable: bool
    spectral_abscissa: float
    nominal_norm: float
    nominal_peak_frequency: float | None
    precondition_holds: bool
    outer_loop_stable: bool
    message: str = ""

    def __repr__(self) -> str:
        return (f"RobustStability(norm={self.norm:.6g}, robustly_stable={self.robustly_stable}, "
                f"nominal_norm={self.nominal_norm:.6g})")

    def __str__(self) -> str:
        rows = [
            ("||W_T T||_inf  (16)", f"{self.norm:.6g}" + at_frequency(self.peak_frequency)),
            ("robustly stable", str(self.robustly_stable)),
            ("internally stable", f"{self.internally_stable} (max Re pole {self.spectral_abscissa:.4g} rad/s)"),
            ("||W_T T0||_inf (2.3)", f"{self.nominal_norm:.6g}" + at_frequency(self.nominal_peak_frequency)),
            ("precondition < 1", str(self.precondition_holds)),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def _times_binomial(real: Realization, power: int, relative_degree: int) -> Realization:
    """Realisation of (s + 1)^power G for G of relative degree >= power.

    Notes
    -----
    For G = C (sI - A)^-1 B with C A^i B = 0 for i < rho - 1 (relative degree rho),
    s^j G = C A^j (sI - A)^-1 B + [j = rho] C A^(rho-1) B for j <= rho, so
    (s + 1)^e G has output matrix sum_j binom(e, j) C A^j and feedthrough
    C A^(e-1) B when e = rho.  The Markov parameters assumed zero are checked.
    """
    if power == 0:
        return real
    rows = [real.c]
    for _ in range(power):
        rows.append(rows[-1] @ real.a)
    scale_b = float(np.linalg.norm(real.b))
    dropped = [i for i in range(power) if i != relative_degree - 1]
    for i in dropped:
        markov = float(abs((rows[i] @ real.b)[0, 0]))
        if markov > MARKOV_TOLERANCE * float(np.linalg.norm(rows[i])) * scale_b:
            raise InvalidStructureError(
                f"internal check failed: the relative degree {relative_degree} assumed "
                f"for a loop function is not met (Markov parameter {i} = {markov:.3g})"
            )
    if real.d[0, 0] != 0.0:
        raise InvalidStructureError("internal check failed: a strictly proper loop function has D != 0")
    c = sum(math.comb(power, j) * rows[j] for j in range(power + 1))
    d = rows[power - 1] @ real.b if power == relative_degree else np.zeros((1, 1))
    return Realization(real.a, real.b, c, d)


def _weighted_norm(
    weight: RationalWeight, real: Realization, relative_degree: int, w0: float
) -> tuple[float, float]:
    """||W G||_inf and its peak frequency (rad/s) for G realised in s."""
    excess = max(weight.excess, 0)
    scaled = _times_binomial(unscaled(real, w0), excess, relative_degree)
    result = hinf_norm(series([scaled, weight.realization(w0, extra_poles=excess)]))
    return result.value, result.peak_frequency * w0


def _uncertainty_weight(uncertainty_weight: object) -> RationalWeight:
    weight = validate_weight(uncertainty_weight, "uncertainty_weight W_T",
                             allow_integrators=False, allow_improper=True)
    if not isinstance(weight, RationalWeight):
        raise InvalidWeightError(
            "uncertainty_weight W_T is frequency-response data: the continuous-frequency "
            "norm ||W_T T||_inf needs a rational weight; fit one, or check (23) on the "
            "data's frequencies with inner_loop_bound / check_robustness_weight"
        )
    return weight


def robust_stability_norm(
    nominal_plant: object,
    controller: object,
    q_filter: object | None,
    uncertainty_weight: object,
) -> RobustStability:
    """The robust-stability test ||W_T T||_inf < 1 of (14)/(16), and ||W_T T0||_inf.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper, minimum phase).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    q_filter : control.TransferFunction, FilterCoefficients or None
        Q; None tests the loop without DOB (then T = T0).
    uncertainty_weight : control.TransferFunction or control.StateSpace
        W_T of (15): stable, rational; may grow like s^e (improper) as long as
        W_T T is proper.

    Returns
    -------
    RobustStability
        Both norms on continuous frequency (Hamiltonian method, SLICOT AB13DD, on
        the realisations of :func:`loop_complementary_sensitivity`), internal
        stability of both loops, and the verdicts.  An internally unstable loop
        gets ``norm = inf`` and ``robustly_stable = False`` with a message: T of an
        unstable loop has no meaningful finite norm.

    Raises
    ------
    InvalidWeightError
        If W_T is not admissible, is frequency data, or grows faster than T (or T0)
        decays, so that W_T T is improper.
    InvalidStructureError
        As :class:`DobLoop`.

    See Also
    --------
    qconvex.loop_stability : internal stability alone.
    qconvex.inner_loop_bound : E(w) of (23), positive iff ||W_T T0||_inf < 1.

    Notes
    -----
    With P = Pn (1 + Delta), Delta stable (11), Fig. 2 closes Delta around
    T = (L + Q) / (1 + L) (13); by the small-gain theorem the internally stable loop
    stays stable for every Delta with |Delta(jw)| <= |W_T(jw)| (15) iff
    ||W_T T||_inf < 1 (16).  Section 2.3 asks for the conventional test
    ||W_T T0||_inf < 1 of the loop without DOB first: it is exactly E(w) > 0 of (23).

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> result = robust_stability_norm(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1),
    ...                                0.2 * (s / 5 + 1) / (s / 500 + 1))
    >>> result.robustly_stable, round(result.norm, 4)
    (True, 0.4325)
    """
    weight = _uncertainty_weight(uncertainty_weight)
    loop = DobLoop(nominal_plant, controller, q_filter)
    stability = loop.stability()
    outer_stable = loop.without_observer().is_stable()
    loop_degree = loop.outer_loop.nominal.relative_degree + loop.outer_loop.controller.relative_degree
    degree = loop_degree if loop.filter_coefficients is None else min(loop_degree, loop.filter_coefficients.relative_degree)
    excess = max(weight.excess, 0)
    if excess > degree:
        raise InvalidWeightError(
            f"uncertainty_weight W_T grows like s^{excess} but T = (L + Q)/(1 + L) has "
            f"relative degree {degree} (L: {loop_degree}"
            + ("" if loop.filter_coefficients is None else f", Q: {loop.filter_coefficients.relative_degree}")
            + "): W_T T is improper and ||W_T T||_inf is infinite; use a proper W_T "
            "(add poles above the band)"
        )
    w0 = loop_scale(loop)
    notes: list[str] = []
    nominal_norm, nominal_peak = math.inf, None
    if outer_stable:
        nominal_norm, nominal_peak = _weighted_norm(
            weight, complementary_realization(loop, without_observer=True), loop_degree, w0)
    else:
        notes.append("the loop without DOB is unstable: ||W_T T0||_inf is not defined")
    norm, peak = math.inf, None
    if stability.stable:
        norm, peak = _weighted_norm(weight, complementary_realization(loop), degree, w0)
    else:
        notes.append(
            f"the loop with DOB is not internally stable (pole with real part "
            f"{stability.spectral_abscissa:.6g} rad/s): ||W_T T||_inf is not a robustness figure")
    robust = bool(stability.stable and norm < 1.0)
    if stability.stable and not robust:
        notes.append(f"||W_T T||_inf = {norm:.6g} >= 1: (16) fails")
    precondition = bool(outer_stable and nominal_norm < 1.0)
    if outer_stable and not precondition:
        notes.append(f"||W_T T0||_inf = {nominal_norm:.6g} >= 1: E(w) of (23) is not positive everywhere")
    return RobustStability(
        norm=norm, peak_frequency=peak, robustly_stable=robust,
        internally_stable=stability.stable, spectral_abscissa=stability.spectral_abscissa,
        nominal_norm=nominal_norm, nominal_peak_frequency=nominal_peak,
        precondition_holds=precondition, outer_loop_stable=outer_stable,
        message="; ".join(notes),
    )

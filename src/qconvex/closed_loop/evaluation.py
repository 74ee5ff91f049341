"""The verified gamma of the closed-loop problem (20) and its robust-stability norm (16).

:func:`evaluate_closed_loop` checks the internal stability of the loop with DOB first
((20) says nothing about an unstable loop, whose gamma is reported as 0 with the
reason): the verdict comes from the exact factorisation of the nominal loop's
characteristic polynomial, N^2 Nn (Dn Dc + Nn Nc) (:func:`nominal_loop_poles`),
cross-checked by the eigenvalues of the state-space interconnection of
:class:`~qconvex.closed_loop.DobLoop`.  Then the rows of
:class:`~qconvex.closed_loop.rows.ClosedLoopRows` go through the bracketing iteration
of :func:`qconvex.evaluate` unchanged.  This module registers the evaluator, so that
``qconvex.evaluate(closed_loop_problem, q)`` lands here.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2, equations (13)-(20).

See Also
--------
qconvex.evaluation : the yardstick of (29) that evaluates the rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidStructureError
from ..evaluation import GAMMA_TOLERANCE, MAX_GAMMA_ITERATIONS, Evaluation, evaluate, register_evaluator
from ..formatting import at_frequency, frequency_text
from ..qfilter import as_filter_coefficients
from .factors import unstable
from .problem import ClosedLoopProblem

__all__ = ["ClosedLoopEvaluation", "evaluate_closed_loop", "nominal_loop_poles"]


@dataclass(frozen=True, repr=False)
class ClosedLoopEvaluation:
    """What a Q-filter achieves on the closed-loop problem (20), evaluated independently.

    Attributes
    ----------
    gamma : float
        The verified gamma of (20): the largest gamma (to ``gamma_upper``) with
        ||[gamma W_SD S; W_T T]||_inf <= 1, certified on continuous frequency
        (data frequencies only for frequency data); 0 when the loop with DOB is not
        internally stable or ||W_T T||_inf >= 1.
    gamma_upper : float
        Upper end of the bracket on gamma.
    robust_stability_norm : float
        ||W_T T||_inf of (16), T = (L + Q) / (1 + L) of (13) (inf when unstable).
    robust_stability_peak_frequency : float or None
        Where it peaks (rad/s).
    robustly_stable : bool
        Internally stable and ||W_T T||_inf < 1: the loop with DOB is stable for every
        multiplicative perturbation with |Delta| <= |W_T| (14)-(16).
    sensitivity_norm : float
        ||W_SD S||_inf, S = (1 - Q) / (1 + L) of (18) (so (19) holds for gamma below
        its inverse).
    sensitivity_peak_frequency : float or None
        Where it peaks (rad/s).
    binding_frequency : float or None
        Where the stacked bound of (20) is tight at ``gamma``.
    internally_stable : bool
        The nominal loop with DOB is internally stable (:func:`qconvex.loop_stability`);
        for frequency data: Q is stable, the outer loop is assumed stable.
    spectral_abscissa : float
        Largest real part of the poles of the loop with DOB (of Q for frequency data).
    stability_verified : bool
        False for frequency data (the outer loop's stability is not in the data).
    nominal_norm : float
        ||W_T T0||_inf of the loop without DOB (the precondition).
    feasible : bool
        gamma > 0.
    exact : bool
        True: continuous frequency; False: data frequencies only.
    message : str
        Why the filter is infeasible, or notes.
    rows : Evaluation
        The evaluation of the stacked rows (:class:`ClosedLoopRows`), with the norms
        of Q and 1 - Q and the structure found in the coefficients.
    """

    gamma: float
    gamma_upper: float
    robust_stability_norm: float
    robust_stability_peak_frequency: float | None
    robustly_stable: bool
    sensitivity_norm: float
    sensitivity_peak_frequency: float | None
    binding_frequency: float | None
    internally_stable: bool
    spectral_abscissa: float
    stability_verified: bool
    nominal_norm: float
    feasible: bool
    exact: bool
    message: str
    rows: Evaluation

    def summary(self) -> str:
        """A short human-readable table."""
        rows = [
            ("gamma of (20) (verified)", f"{self.gamma:.6g}"),
            ("||W_T T||_inf (16)", f"{self.robust_stability_norm:.6g}"
             + at_frequency(self.robust_stability_peak_frequency)),
            ("robustly stable", str(self.robustly_stable)),
            ("||W_SD S||_inf (19)", f"{self.sensitivity_norm:.6g}" + at_frequency(self.sensitivity_peak_frequency)),
            ("||W_T T0||_inf", f"{self.nominal_norm:.6g}"),
            ("binding frequency", frequency_text(self.binding_frequency)),
            ("internally stable", f"{self.internally_stable}"
             + ("" if self.stability_verified else " (outer loop assumed: data)")),
            ("evaluated on", "continuous frequency" if self.exact else "data frequencies only"),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"ClosedLoopEvaluation(gamma={self.gamma:.6g}, "
                f"robust_stability_norm={self.robust_stability_norm:.6g}, feasible={self.feasible})")

    def __str__(self) -> str:
        return self.summary()


def evaluate_closed_loop(
    problem: ClosedLoopProblem,
    q_filter: object,
    *,
    tolerance: float = GAMMA_TOLERANCE,
    max_iterations: int = MAX_GAMMA_ITERATIONS,
) -> ClosedLoopEvaluation:
    """Evaluate a Q-filter on (20) and (16), whatever produced it.

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn, C, W_T and W_SD.
    q_filter : control.TransferFunction, control.StateSpace or FilterCoefficients
        Q = M / N.
    tolerance : float, optional
        Relative width of the gamma bracket (as :func:`qconvex.evaluate`).
    max_iterations : int, optional
        Bound on the stacked-norm computations.

    Returns
    -------
    ClosedLoopEvaluation
        ``gamma`` is the verified gamma of (20); ``robust_stability_norm`` is
        ||W_T T||_inf of (16).

    Raises
    ------
    InvalidStructureError
        If Q is not a SISO continuous proper filter, its relative degree is below
        that of Pn (no DOB), or W_T T is improper.

    See Also
    --------
    qconvex.evaluate : the same through the registry, and the evaluator of (29) it uses on the rows.
    nominal_loop_poles : the exact factorisation behind the stability verdict.

    Notes
    -----
    Internal stability of the loop with DOB is checked first: (20) says nothing about
    an unstable loop, whose gamma is reported as 0 with the reason.  The verdict comes
    from the exact factorisation of the nominal loop's characteristic polynomial,
    N^2 Nn (Dn Dc + Nn Nc) (:func:`nominal_loop_poles`), cross-checked by the
    eigenvalues of the state-space interconnection (:func:`qconvex.loop_stability`);
    a disagreement is reported in ``message``.  Then the rows
    A = W_SD (1 - Q) / (1 + L) and B = W_T T0 + W_T S0 Q (:class:`ClosedLoopRows`)
    go through the bracketing iteration of :func:`qconvex.evaluate` (Newton from
    above on f(u) = sup u |A|^2 + |B|^2, chords from below), on realisations in
    which the zeros of 1 - Q and of 1 / (1 + L) at s = 0 cancel the integrators of
    W_SD exactly.

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, Structure, classical_filter, evaluate, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> result = evaluate(problem, classical_filter("binomial", Structure(3, 2, 1), 50.0))
    >>> result.robustly_stable and result.gamma > 0
    True
    """
    coefficients = as_filter_coefficients(q_filter)
    degree = problem.nominal_relative_degree
    if degree is not None and coefficients.relative_degree < degree:
        raise InvalidStructureError(
            f"Q has relative degree {coefficients.relative_degree} but Pn has relative degree "
            f"{degree}: Pn^-1 Q is improper and the DOB cannot be built"
        )
    rows = evaluate(problem.rows, coefficients, tolerance=tolerance, max_iterations=max_iterations)
    notes: list[str] = []
    if problem.is_frequency_data:
        stable, abscissa, verified = rows.stable, rows.spectral_abscissa, False
        notes.append("frequency-response data: evaluated at the data frequencies only; the "
                     "outer loop's internal stability is assumed")
    else:
        stable, abscissa, note = _internal_stability(problem, coefficients)
        verified = True
        if note:
            notes.append(note)
    if not stable:
        reason = (f"the loop with DOB is not internally stable (pole with real part "
                  f"{abscissa:.6g} rad/s): (20) and (16) say nothing about it")
        return ClosedLoopEvaluation(
            gamma=0.0, gamma_upper=0.0, robust_stability_norm=math.inf,
            robust_stability_peak_frequency=None, robustly_stable=False,
            sensitivity_norm=math.inf, sensitivity_peak_frequency=None, binding_frequency=None,
            internally_stable=False, spectral_abscissa=abscissa, stability_verified=verified,
            nominal_norm=problem.precondition.norm, feasible=False, exact=rows.exact,
            message="; ".join([reason] + notes), rows=rows,
        )
    if rows.message:
        notes.insert(0, rows.message)
    return ClosedLoopEvaluation(
        gamma=rows.gamma, gamma_upper=rows.gamma_upper,
        robust_stability_norm=rows.robustness_norm,
        robust_stability_peak_frequency=rows.robustness_peak_frequency,
        robustly_stable=bool(rows.robustness_norm < 1.0),
        sensitivity_norm=rows.performance_norm,
        sensitivity_peak_frequency=rows.performance_peak_frequency,
        binding_frequency=rows.binding_frequency, internally_stable=True,
        spectral_abscissa=abscissa, stability_verified=verified,
        nominal_norm=problem.precondition.norm, feasible=rows.feasible, exact=rows.exact,
        message="; ".join(notes), rows=rows,
    )


def nominal_loop_poles(problem: ClosedLoopProblem, q_filter: object) -> NDArray[np.complex128]:
    """The poles of the nominal loop with DOB from its exact factorisation (rad/s).

    Parameters
    ----------
    problem : ClosedLoopProblem
        A rational problem (Pn, C).
    q_filter : control.TransferFunction or FilterCoefficients
        Q = M / N.

    Returns
    -------
    ndarray of complex
        The roots of N (twice), the zeros of Pn and the poles of 1 / (1 + L).

    Notes
    -----
    With P = Pn the characteristic polynomial of the loop of :class:`qconvex.DobLoop`
    is N (N - M) Dn Dc Nn + N Nn (Nc N Nn + Dc M Dn) = N^2 Nn (Dn Dc + Nn Nc): the DOB
    pair Q, Q Pn^-1 contributes N twice, the zeros of Pn appear as poles of Q Pn^-1,
    and Dn Dc + Nn Nc is the outer loop.  Each factor is computed apart (N in its
    scaled variable, the outer loop from its cascade realisation), so the verdict does
    not depend on the conditioning of the full interconnection.
    """
    loop = problem.outer_loop
    if loop is None:
        raise InvalidStructureError("nominal_loop_poles needs a rational Pn and C")
    roots = as_filter_coefficients(q_filter).poles()
    return np.concatenate([roots, roots, loop.nominal.zeros, loop.closed_loop_poles])


def _internal_stability(problem: ClosedLoopProblem, q_filter: object) -> tuple[bool, float, str]:
    """Internal stability of the nominal loop with DOB: (stable, max Re pole, note).

    The verdict is that of the exact factorisation (:func:`nominal_loop_poles`); the
    eigenvalues of the state-space interconnection (:func:`qconvex.loop_stability`)
    are computed as a cross-check and a disagreement is reported in the note: for
    filters whose poles span many decades (pole updates can push poles to 1e8 rad/s)
    the 2n + ... states of the interconnection, with Q's poles twice, are too badly
    conditioned for the eigenvalues (measured: a spurious pole at +35.6 rad/s on the
    rotary flexible link with Q poles from 0.05 to 1.9e8 rad/s).
    """
    poles = nominal_loop_poles(problem, q_filter)
    failing = unstable(poles)
    stable = not bool(np.any(failing))
    abscissa = float(np.max(poles.real)) if poles.size else -math.inf
    try:
        cross = problem.loop(q_filter).stability()
    except InvalidStructureError as error:
        return stable, abscissa, f"state-space cross-check of stability not possible: {error}"
    if cross.stable != stable:
        return stable, abscissa, (
            f"the state-space interconnection's eigenvalues (max Re {cross.spectral_abscissa:.4g} "
            f"rad/s) disagree with the exact factorisation N^2 Nn (Dn Dc + Nn Nc) (max Re "
            f"{abscissa:.4g} rad/s): they are inaccurate for this filter, whose poles span "
            f"{_span(q_filter):.1f} decades; the factorisation decides")
    return stable, abscissa, ""


def _span(q_filter: object) -> float:
    magnitudes = np.abs(as_filter_coefficients(q_filter).poles())
    magnitudes = magnitudes[magnitudes > 0]
    return float(np.log10(magnitudes.max() / magnitudes.min())) if magnitudes.size else 0.0


register_evaluator(ClosedLoopProblem, evaluate_closed_loop)

"""The exact evaluator of sampled designs: the verified gamma of (29) on the unit circle.

Notes
-----
The bilinear map w = (2 / Ts)(z - 1)/(z + 1) sends the unit circle onto the imaginary
axis (e^(j w Ts) -> j nu, nu = (2 / Ts) tan(w Ts / 2)) and the open unit disc onto the
open left half plane, so for every stable G(z)

    sup_{0 <= w <= pi/Ts} |G(e^(j w Ts))| = sup_{nu >= 0} |G~(j nu)|,   G~(w) = G(z(w)).

The sampled problem (29) is therefore *exactly* a continuous-time problem (29) in w:
the filter's image :meth:`DeltaFilter.w_plane` (coefficients mapped in exact
arithmetic, a_i = b_i kept bit for bit, so 1 - Q~ = w^(q+1) R~ / N~ exactly) and the
weights' images (:meth:`DeltaWeight.w_plane`: poles and zeros mapped, integrators
kept at w = 0).  :func:`evaluate_sampled` hands that problem to
:func:`qconvex.evaluate` - the same Hamiltonian norms (AB13DD, with the core's check
against missed peaks) and the same certified gamma bracket (Newton steps from above,
chords from below), not a second implementation - and maps the frequencies back,
nu = inf being the Nyquist frequency pi / Ts.

The result is certified on the whole unit circle when both weights are discrete
rational; for grid-only problems (frequency data, or a continuous-time weight
evaluated at s = j w) it holds at the grid frequencies only (``exact`` is False).

:func:`sampled_stacked_responses` evaluates the two rows directly on the unit circle
in the delta operator (no w-plane), as the gridded design and the tests use them.

References
----------
.. [1] N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the
   H-infinity-norm of a transfer function matrix", Systems & Control Letters 14
   (1990) 287-293 (SLICOT AB13DD).
.. [2] R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall, 1990 (the delta operator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import polynomial
from ..evaluation import GAMMA_TOLERANCE, MAX_GAMMA_ITERATIONS, Evaluation, evaluate, grid_gamma, register_evaluator
from .delta import STRUCTURE_TOLERANCE, as_delta_filter
from .frequency import from_w_plane_frequency
from .problem import SampledProblem

__all__ = ["SampledEvaluation", "evaluate_sampled", "sampled_stacked_responses", "sampled_gridded_gamma"]


@dataclass(frozen=True, repr=False)
class SampledEvaluation(Evaluation):
    """What a sampled Q(z) achieves on the sampled problem (29).

    The fields of :class:`qconvex.Evaluation`, with frequencies in rad/s on the unit
    circle (w in (0, pi/Ts]; pi/Ts where the continuous evaluator says "infinity"),
    ``stable`` meaning every pole of Q(z) inside the unit circle, and
    ``spectral_abscissa`` = max Re(log z_p) / Ts (< 0 iff stable).

    Attributes
    ----------
    sampling_time : float
        Ts in seconds.
    spectral_radius : float
        max |z_p| over the poles of Q(z).
    snapped_mismatch : float
        For a filter given by z-coefficients: the largest relative change made to
        b_i (i <= q) to make a_i = b_i exact (0 for filters designed in delta).
    """

    sampling_time: float = math.nan
    spectral_radius: float = math.nan
    snapped_mismatch: float = 0.0

    @property
    def nyquist_frequency(self) -> float:
        """pi / Ts in rad/s."""
        return math.pi / self.sampling_time

    def summary(self) -> str:
        """A short human-readable table (the continuous one, plus Ts and |z_p|)."""
        rows = super().summary().splitlines()
        extra = [
            f"{'sampling time':<22}  Ts = {self.sampling_time:.6g} s "
            f"(Nyquist {self.nyquist_frequency:.6g} rad/s)",
            f"{'spectral radius':<22}  {self.spectral_radius:.10g}",
        ]
        text = "\n".join(rows[:1] + extra + rows[1:])
        return text.replace("continuous frequency", "the whole unit circle")

    def __repr__(self) -> str:
        return (f"SampledEvaluation(gamma={self.gamma:.6g}, robustness_norm={self.robustness_norm:.6g}, "
                f"feasible={self.feasible}, Ts={self.sampling_time:.6g})")


def _to_circle(value: float | None, sampling_time: float) -> float | None:
    if value is None:
        return None
    return float(from_w_plane_frequency(np.array([value]), sampling_time)[0])


def evaluate_sampled(
    problem: SampledProblem,
    q_filter: object,
    *,
    tolerance: float = GAMMA_TOLERANCE,
    max_iterations: int = MAX_GAMMA_ITERATIONS,
    structure_tolerance: float = STRUCTURE_TOLERANCE,
) -> SampledEvaluation:
    """Evaluate a sampled Q-filter on problem (29) on the unit circle, independently.

    Parameters
    ----------
    problem : SampledProblem
        The weights and the sampling time.
    q_filter : DeltaFilter, control.TransferFunction or control.StateSpace
        Q(z), with ``dt = Ts``.
    tolerance : float, optional
        Relative width of the gamma bracket at which the iteration stops.
    max_iterations : int, optional
        Bound on the number of stacked-norm computations.
    structure_tolerance : float, optional
        For z-coefficient filters: see :func:`~qconvex.sampled.as_delta_filter`.

    Returns
    -------
    SampledEvaluation
        ``gamma`` is certified on the whole unit circle (to the relative accuracy of
        the Hamiltonian norms, 1e-10) when the problem is rational; at the grid
        frequencies only otherwise (``exact`` False).

    Raises
    ------
    InvalidStructureError
        If Q is not a SISO causal filter with ``dt = Ts``, or Q = 1.
    TypeError
        If ``problem`` is not a SampledProblem.

    See Also
    --------
    qconvex.evaluate : the continuous evaluator it runs in the w-plane.

    Notes
    -----
    See the module notes: the w-plane image of the problem is evaluated by
    :func:`qconvex.evaluate`.  An unstable Q has infinite norms and gamma = 0.

    Examples
    --------
    >>> import control
    >>> from qconvex.sampled import SampledProblem, discrete_integral_weight, evaluate_sampled
    >>> Ts, p = 0.01, 0.9
    >>> problem = SampledProblem(discrete_integral_weight(0, 1.0, Ts), control.tf([0.5], [1.0], Ts), Ts)
    >>> result = evaluate_sampled(problem, control.tf([1 - p], [1.0, -p], Ts))
    >>> round(result.gamma, 6)   # closed form sqrt(1 - 0.5^2) (1 - p) / (w_c Ts)
    8.660254
    """
    if not isinstance(problem, SampledProblem):
        raise TypeError(f"problem must be a SampledProblem, got {type(problem).__name__}")
    ts = problem.sampling_time
    f = as_delta_filter(q_filter, ts, structure_tolerance)
    w_filter = f.w_plane()
    result = evaluate(problem.w_plane, w_filter, tolerance=tolerance, max_iterations=max_iterations)
    z_poles = f.z_poles()
    radius = float(np.max(np.abs(z_poles)))
    with np.errstate(divide="ignore"):
        abscissa = float(np.max(np.log(np.abs(z_poles)))) / ts
    stable = result.stable and radius < 1.0
    message = result.message.replace("s = 0", "z = 1")
    if not stable:
        message = f"Q(z) is unstable (spectral radius {radius:.10g} >= 1)"
    if f.snapped_mismatch > 0.0:
        message = (message + "; " if message else "") + (
            f"b_i set to a_i for i <= {f.internal_model_order} (relative change "
            f"{f.snapped_mismatch:.2g}) to make the internal model exact")
    values = dict(
        gamma=result.gamma if stable else 0.0,
        gamma_upper=result.gamma_upper if stable else 0.0,
        robustness_norm=result.robustness_norm if stable else math.inf,
        robustness_peak_frequency=_to_circle(result.robustness_peak_frequency, ts) if stable else None,
        performance_norm=result.performance_norm if stable else math.inf,
        performance_peak_frequency=_to_circle(result.performance_peak_frequency, ts) if stable else None,
        binding_frequency=_to_circle(result.binding_frequency, ts) if stable else None,
        sensitivity_peak=result.sensitivity_peak if stable else math.inf,
        q_peak=result.q_peak if stable else math.inf,
        stable=stable,
        spectral_abscissa=abscissa,
        order=f.order,
        relative_degree=f.relative_degree,
        internal_model_order=f.internal_model_order,
        feasible=result.feasible and stable,
        exact=result.exact,
        message=message,
    )
    return SampledEvaluation(**values, sampling_time=ts, spectral_radius=radius,
                             snapped_mismatch=f.snapped_mismatch)


def sampled_stacked_responses(
    problem: SampledProblem, q_filter: object, omega: ArrayLike
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """W_C (1 - Q) and W_TD Q at e^(j w Ts), directly in the delta operator.

    1 - Q is evaluated from (N - M) / N with its zeros at delta = 0 cancelled against
    the integrators of W_C, so the values are accurate down to w = 0.

    Parameters
    ----------
    problem : SampledProblem
        The weights.
    q_filter : DeltaFilter or control.TransferFunction
        Q(z).
    omega : array_like
        Frequencies in rad/s (<= pi/Ts; data frequencies for a grid-only problem).

    Returns
    -------
    performance_row, robustness_row : ndarray of complex
    """
    f = as_delta_filter(q_filter, problem.sampling_time)
    omega = np.asarray(omega, dtype=float)
    j0 = polynomial.origin_multiplicity(f.sensitivity_numerator())
    performance = problem.performance.response(omega, s_power=j0) * f.sensitivity_response(omega, s_power=-j0)
    robustness = problem.robustness.response(omega) * f.response(omega)
    return performance, robustness


def sampled_gridded_gamma(problem: SampledProblem, q_filter: object, omega: ArrayLike) -> float:
    """The gamma of the sampled (29) checked only at the given frequencies (an upper bound).

    Parameters
    ----------
    problem : SampledProblem
        The weights.
    q_filter : DeltaFilter or control.TransferFunction
        Q(z).
    omega : array_like
        Frequencies in rad/s.

    Returns
    -------
    float
        min over the grid of sqrt(1 - |W_TD Q|^2) / |W_C (1 - Q)| (0 if |W_TD Q| >= 1
        somewhere).
    """
    performance, robustness = sampled_stacked_responses(problem, q_filter, omega)
    return grid_gamma(np.abs(performance), np.abs(robustness))[0]


register_evaluator(SampledProblem, evaluate_sampled)

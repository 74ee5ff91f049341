"""The paper's H-infinity synthesis of (29) on the unit circle, through the w-plane.

``qconvex.design(sampled_problem, structure, method="hinf")`` and
``qconvex.hinf_limit(sampled_problem, k)`` run the H-infinity route of
:mod:`qconvex.hinf` (pseudo plant (3)-(5), generalised plant (6), Riccati test,
internal model (8)-(10)) on the sampled problem's exact bilinear image, and verify
every filter on the sampled problem itself.  This module supplies what that
synthesis needs as data (:class:`qconvex.hinf.synthesis.ExactImage`).

Why the w-plane and not a discrete-time synthesis
-------------------------------------------------
Two exact routes were open: SLICOT's discrete-time H-infinity synthesis (SB10DD,
through slycot) on the z-domain generalised plant, or the continuous synthesis on
the bilinear image w = (2 / Ts)(z - 1)/(z + 1).  The w-plane is used because

* it is exact: the map sends the unit circle onto the imaginary axis
  (e^(j w Ts) -> j nu, nu = (2 / Ts) tan(w Ts / 2)) and the open unit disc onto the
  open left half plane, so every H-infinity norm of (29), every stability verdict
  and the optimum are the same in both planes (Zhou, Doyle & Glover, ch. 21);
* it reuses the project's synthesis unchanged - the Youla form of the generalised
  plant, the Riccati test with its noise rules and second opinion, the certified
  relaxed bound, the internal-model approximation (10) - instead of a second
  implementation with its own numerical rules; the sampled evaluator already
  certifies designs through the same image (:mod:`qconvex.sampled.evaluation`);
* the structure in samples has an exact form there.  A stable Q(z) of relative
  degree >= k (k samples of delay) is Q(z) = z^-k R(z) with R stable and proper,
  and z^-1 = (2/Ts - w)/(2/Ts + w), so

      Q~(w) = P~(w) Y(w),   P~(w) = ((2/Ts - w)/(2/Ts + w))^k,   Y stable, proper,

  parametrises exactly the stable Q with relative degree >= k in samples:
  :func:`qconvex.hinf.pseudo_plant.all_pass_pseudo_plant`, a stable pseudo plant
  whose zeros at w = 2/Ts (z = infinity), not its roll-off, carry k.  With it, the
  relaxed problem of the certified bound (no control-effort row, regularised W_C)
  ranges over exactly the Q(z) of relative degree >= k, so
  ``hinf_limit(sampled_problem, k).upper`` bounds every sampled filter of every
  Omega(n, k, q) on the whole circle.  The synthesis itself uses
  P~(w) = ((2/Ts - w)/(2/Ts + w))^k / (w/p + 1) (p the image's frequency scale,
  :data:`SYNTHESIS_ROLL_OFF`), whose Q also vanish at z = -1 (Nyquist): a Tustin
  image of a rising W_TD is largest there, and without the factor W_TD P~ reaches
  it undamped (measured: Riccati verdicts that were noise for |W_TD(-1)| = 1e8, as
  in continuous time for a biproper pseudo plant); the bound keeps the exact all-pass
  P~;
* the delta operator keeps its advantage: the SB10DD route would work on
  z-coefficients, whose poles crowd near z = 1 for fast sampling.

Back to the delta operator, exactly
-----------------------------------
The Riccati solution is a descriptor Q~ = c (w E - A)^-1 b + d (in w' = w / w0).
With w = delta / (1 + alpha delta), alpha = Ts / 2, it is the descriptor system in
delta (:func:`w_to_delta_descriptor`)

    E_d = E - alpha A,   c_d = c (I + alpha E_d^-1 A),   d_d = d + alpha c E_d^-1 b = Q~(2/Ts),

whose feedthrough is the structural zero Q~(2/Ts) = 0 (checked to rounding, then
set to 0): Q(delta) is strictly proper with relative degree k in delta, i.e. in
samples.  Its poles, zeros and the zeros of 1 - Q come from the generalised
eigenvalues as in continuous time (:func:`qconvex.hinf.internal_model.filter_roots`:
the k zeros of Q~ at w = 2/Ts are the zeros of Q at delta = infinity), and (10)
is applied in delta (:func:`~qconvex.hinf.internal_model.integrator_filter`): the
q + 1 zeros of 1 - Q nearest delta = 0 (z = 1) move there, and the filter is
assembled with :func:`qconvex.make_q_filter`, so deg M = n - k and a_i = b_i for
i <= q hold exactly in delta - the structure in samples of the sampled SOCP.  The
verification is :func:`qconvex.sampled.evaluate_sampled` on the whole circle.

Reduction
---------
``reduce_order=True`` (:func:`reduce_sampled_filter`): denominators from the
balanced truncation of Q~(w) (continuous balanced truncation in the w-plane: the
bilinear map preserves the Hankel singular values and stability) and a Butterworth
set, both scaled in the w-plane (so they stay stable) and mapped to delta, the
numerator fitted in delta on the circle (:func:`qconvex.hinf.reduction.fit_numerator`),
the best verified filter returned.  Above the full order
(:func:`raise_sampled_order`) M and N are multiplied by z^(n - n_f) = (1 + Ts delta)^(n - n_f):
cancelling pairs at z = 0, then the numerator is refitted.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, equations (3)-(10), problem (29).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996 (the bilinear transformation between discrete and continuous time,
   H-infinity synthesis, balanced truncation).
.. [3] R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall, 1990 (the delta operator).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize
import slycot
from numpy.typing import NDArray

from .. import polynomial
from ..evaluation import candidate_gamma, grid_gamma
from ..families import family_denominator
from ..hinf.internal_model import CandidateError
from ..hinf.pseudo_plant import all_pass_pseudo_plant
from ..hinf.reduction import (ALPHA_RANGE, ALPHA_REFINE_STEPS, ALPHA_SCAN_POINTS, ALPHA_TOLERANCE,
                              REDUCTION_WEIGHTS, VERIFIED_CANDIDATES, ReducedFilter, fit_grid,
                              fit_numerator, raise_order)
from ..hinf.riccati import DescriptorFilter
from ..hinf.synthesis import ExactImage
from ..limits import Deadline, DeadlineExpired
from ..qfilter import FilterCoefficients
from ..structure import Structure
from .delta import DeltaFilter

__all__ = ["hinf_image", "w_to_delta_descriptor", "reduce_sampled_filter", "raise_sampled_order",
           "delta_denominator_from_w_poles", "STRUCTURAL_ZERO_TOLERANCE", "SYNTHESIS_ROLL_OFF"]

#: |Q~(2/Ts)| (the feedthrough of Q in delta) above which a synthesised filter lacks
#: the structural zeros of P~ (measured: 1e-16..1e-13 on the HDD and joint cases;
#: Q is of order one in the band).
STRUCTURAL_ZERO_TOLERANCE = 1e-8
#: Relative degree in w of the roll-off factor 1/(w/p + 1) of the synthesis' pseudo
#: plant (p: the image's frequency scale), as in the continuous default 1/(s/p + 1)^kp.
#: It keeps W_TD P~ small at w = infinity (z = -1), where a Tustin image of a rising
#: W_TD is largest.  Measured on the synthesis (verified gamma of the full-order Q):
#: a random problem with |W_TD| rising from 0.01 to 1.1e8 gave 1.5e-9 (k = 1) and
#: 2.5e-6 (k = 2) with the all-pass P~ alone, whose Riccati verdicts were noise, and
#: 0.0735 and 0.0612 with the factor (the sampled socp: 0.0616 at k = 2); on the HDD
#: (q = 1), the joint at 0.2 ms and a small Tustin problem the factor changed the
#: verified gamma by -2e-4 .. +3e-4.
SYNTHESIS_ROLL_OFF = 1
#: Pole sets of the sampled reduction (scaled in the w-plane, mapped to delta); the
#: "+ z^k" sets are of order n - k, with k poles at z = 0 added unscaled.
POLE_SETS = ("balanced truncation", "butterworth", "balanced truncation + z^k", "butterworth + z^k")


def w_to_delta_descriptor(descriptor: DescriptorFilter, sampling_time: float) -> DescriptorFilter:
    """The descriptor Q~(w) as a descriptor Q(delta), w = delta / (1 + (Ts/2) delta).

    Parameters
    ----------
    descriptor : DescriptorFilter
        Q~ in w' = w / w0 (from the Riccati test on the w-plane image).
    sampling_time : float
        Ts in seconds.

    Returns
    -------
    DescriptorFilter
        Q in delta' = delta / w0 (same w0), with d = 0: see the module notes.

    Raises
    ------
    CandidateError
        If E - alpha A is singular (a pole at w = 2/Ts) or |Q~(2/Ts)| exceeds
        :data:`STRUCTURAL_ZERO_TOLERANCE` (the filter lacks the structural zeros).

    Examples
    --------
    One sample of delay, Ts = 0.5: z^-1 = (4 - w)/(4 + w) = -1 + 8/(w + 4) in the
    w-plane is 2/(delta + 2) = 4/(2 delta + 4) in delta.

    >>> import numpy as np
    >>> one = np.ones((1, 1))
    >>> delay = DescriptorFilter(one, -4 * one, one, 8 * one, -1.0, 1.0)
    >>> d = w_to_delta_descriptor(delay, 0.5)
    >>> d.e.item(), d.a.item(), d.c.item(), d.d
    (2.0, -4.0, 4.0, 0.0)
    """
    alpha = 0.5 * float(sampling_time) * descriptor.frequency_scale
    e, a, b, c = descriptor.e, descriptor.a, descriptor.b, descriptor.c
    e_delta = e - alpha * a
    try:
        solved_a = np.linalg.solve(e_delta, a)
        solved_b = np.linalg.solve(e_delta, b)
    except np.linalg.LinAlgError as error:
        raise CandidateError("Q~ has a pole at w = 2/Ts: E - alpha A is singular") from error
    c_delta = c + alpha * (c @ solved_a)
    feedthrough = float(descriptor.d + alpha * (c @ solved_b)[0, 0])
    size = max(1.0, abs(descriptor.d), abs(alpha * float((c @ solved_b)[0, 0])))
    if not (np.all(np.isfinite(c_delta)) and abs(feedthrough) <= STRUCTURAL_ZERO_TOLERANCE * size):
        raise CandidateError(
            f"Q~(2/Ts) = {feedthrough:.3g}: the synthesised filter lacks the zeros of P~ at "
            "w = 2/Ts (relative degree in samples)")
    return DescriptorFilter(e_delta, a.copy(), b.copy(), c_delta, 0.0, descriptor.frequency_scale)


def hinf_image(problem: object, structure: Structure) -> ExactImage:
    """The exact w-plane image of a sampled problem (29) for the H-infinity synthesis.

    Parameters
    ----------
    problem : SampledProblem
        Rational discrete weights (a grid-only problem's image has frequency data,
        which the synthesis refuses with a clear error).
    structure : Structure
        k samples of delay become k zeros of P~ at w = 2/Ts.

    Returns
    -------
    ExactImage
    """
    ts = problem.sampling_time
    corner = 2.0 / ts
    k = structure.relative_degree
    image = problem.w_plane
    corners = image.characteristic_frequencies()
    scale = float(np.exp(np.mean(np.log(corners)))) if corners.size else corner
    return ExactImage(
        problem=image, original=problem,
        pseudo_plant=all_pass_pseudo_plant(k, corner, roll_off=SYNTHESIS_ROLL_OFF, roll_off_pole=scale),
        relaxed_pseudo_plant=all_pass_pseudo_plant(k, corner),
        to_original=lambda descriptor: w_to_delta_descriptor(descriptor, ts),
        reduce=reduce_sampled_filter, raise_order=raise_sampled_order,
        description=f"w-plane image, P~(w) = ((2/Ts - w)/(2/Ts + w))^{k}, 2/Ts = {corner:.6g} rad/s",
    )


def delta_denominator_from_w_poles(poles: NDArray, sampling_time: float, scale: float) -> NDArray[np.float64]:
    """Ascending monic coefficients, in delta' = delta / scale, of the delta images of w-poles.

    A w-plane pole p (Re p < 0) is the delta-pole p / (1 - (Ts/2) p), stable in the
    delta disc.

    Parameters
    ----------
    poles : ndarray
        Conjugate-closed w-plane poles (rad/s).
    sampling_time : float
        Ts in seconds.
    scale : float
        The frequency scale of delta'.
    """
    alpha = 0.5 * float(sampling_time)
    delta = np.asarray(poles, dtype=complex) / (1.0 - alpha * np.asarray(poles, dtype=complex))
    return np.real(np.poly(delta / scale))[::-1].copy()


def _w_plane_truncation(full: DeltaFilter, order: int) -> tuple[NDArray, NDArray]:
    """Poles (rad/s) of the order-n balanced truncation of Q~(w), and its Hankel singular values."""
    image = full.w_plane()
    scale = image.frequency_scale
    system = image.q_realization(scale)
    n = system.n_states
    try:
        nr, a_r, _, _, hsv = slycot.ab09ad("C", "B", "N", n, 1, 1, system.a.copy(), system.b.copy(),
                                           system.c.copy(), nr=order, tol=0.0)
    except Exception as error:  # slycot raises its own error classes
        raise CandidateError(f"balanced truncation (AB09AD) of Q~(w) failed: {error}") from error
    if nr != order:
        raise CandidateError(f"balanced truncation of Q~(w) gave order {nr} < n = {order}")
    return np.linalg.eigvals(a_r[:nr, :nr]) * scale, np.asarray(hsv, dtype=float)


def _gridded_gamma(problem: object, f: DeltaFilter, omega: NDArray) -> float:
    """The sampled gamma of (29) on a grid (as :func:`qconvex.sampled.sampled_gridded_gamma`).

    Written out here because the sampled evaluator's module builds on the problem,
    which builds on this module.
    """
    j0 = polynomial.origin_multiplicity(f.sensitivity_numerator())
    performance = problem.performance.response(omega, s_power=j0) * f.sensitivity_response(omega, s_power=-j0)
    robustness = problem.robustness.response(omega) * f.response(omega)
    return grid_gamma(np.abs(performance), np.abs(robustness))[0]


def reduce_sampled_filter(problem: object, full: FilterCoefficients, full_gamma: float,
                          structure: Structure, deadline: Deadline | None = None) -> ReducedFilter:
    """Reduce a full-order sampled Q (delta coefficients) to Omega(n, k, q) in samples.

    See the module notes ("Reduction").  The structure is exact by construction
    (:func:`qconvex.make_q_filter` in delta); every candidate is verified on the
    unit circle.

    Parameters
    ----------
    problem : SampledProblem
    full : FilterCoefficients
        The verified full-order filter, delta coefficients, order > n.
    full_gamma : float
        Its verified gamma.
    structure : Structure
        Omega(n, k, q) in delta.
    deadline : Deadline, optional
        Stops the scan (the candidates found so far are verified and returned).

    Returns
    -------
    ReducedFilter
        The best verified candidate (``gamma`` 0 when none is feasible).

    Raises
    ------
    CandidateError
        If the balanced truncation fails or no candidate is feasible on the fit grid.
    """
    ts = problem.sampling_time
    n, k = structure.order, structure.relative_degree
    f = DeltaFilter(full, ts)
    truncated, hsv = _w_plane_truncation(f, n)
    image_scale = f.w_plane().frequency_scale
    bases = {"balanced truncation": truncated,
             "butterworth": _butterworth_poles(n, image_scale)}
    if n > k:
        bases["balanced truncation + z^k"] = _w_plane_truncation(f, n - k)[0]
        bases["butterworth + z^k"] = _butterworth_poles(n - k, image_scale)
    w0 = full.frequency_scale
    omega = fit_grid(problem, np.abs(full.poles()))
    scales = 10.0 ** np.linspace(ALPHA_RANGE[0], ALPHA_RANGE[1], ALPHA_SCAN_POINTS)
    deadbeat = np.full(k, -2.0 / ts, dtype=complex)      # w-images of z = 0

    def fitted(pole_set: str, alpha: float, weight: float) -> FilterCoefficients | None:
        poles = bases[pole_set] * alpha
        if pole_set.endswith("+ z^k"):
            poles = np.concatenate([poles, deadbeat])
        denominator = delta_denominator_from_w_poles(poles, ts, w0)
        try:
            return fit_numerator(problem, denominator, structure, w0, weight, omega)
        except ValueError:
            return None

    screened: list[tuple[float, str, float, float, FilterCoefficients]] = []
    try:
        for pole_set in (name for name in POLE_SETS if name in bases):
            for factor in REDUCTION_WEIGHTS:
                for alpha in scales:
                    if deadline is not None:
                        deadline.check()
                    candidate = fitted(pole_set, float(alpha), factor * full_gamma)
                    if candidate is None:
                        continue
                    value = _gridded_gamma(problem, DeltaFilter(candidate, ts), omega)
                    if value > 0.0:
                        screened.append((value, pole_set, float(alpha), factor * full_gamma, candidate))
    except DeadlineExpired:
        pass
    if not screened:
        raise CandidateError("no reduced sampled candidate meets ||W_TD Q_r|| < 1 on the fit grid")
    screened.sort(key=lambda item: -item[0])
    verified: list[tuple[float, str, float, float, FilterCoefficients]] = []
    _, pole_set, alpha, weight, _ = screened[0]
    step = float(np.log(scales[1] / scales[0]))

    def negative_gamma(log_alpha: float) -> float:
        if deadline is not None:
            deadline.check()
        candidate = fitted(pole_set, float(np.exp(log_alpha)), weight)
        if candidate is None:
            return 0.0
        value = candidate_gamma(problem, candidate)
        verified.append((value, pole_set, float(np.exp(log_alpha)), weight, candidate))
        return -value

    try:
        centre = math.log(alpha)
        scipy.optimize.minimize_scalar(negative_gamma, bounds=(centre - step, centre + step),
                                       method="bounded",
                                       options={"xatol": ALPHA_TOLERANCE, "maxiter": ALPHA_REFINE_STEPS})
    except DeadlineExpired:
        pass
    for _, name, scale, fit_weight, candidate in screened[:VERIFIED_CANDIDATES]:
        verified.append((candidate_gamma(problem, candidate), name, scale, fit_weight, candidate))
    gamma, name, scale, fit_weight, candidate = max(verified, key=lambda item: item[0])
    return ReducedFilter(candidate, gamma, tuple(float(v) for v in hsv), name, scale, fit_weight)


def _butterworth_poles(order: int, bandwidth: float) -> NDArray[np.complex128]:
    """Poles of the Butterworth polynomial of the order at the bandwidth (rad/s)."""
    return np.roots(family_denominator("butterworth", order, bandwidth)[::-1]).astype(complex)


def raise_sampled_order(problem: object, full: FilterCoefficients, full_gamma: float,
                        structure: Structure, deadline: Deadline | None = None) -> ReducedFilter:
    """A sampled filter of the larger order n: cancelling pairs at z = 0, then refits.

    :func:`qconvex.hinf.reduction.raise_order` with the added factors 1 + Ts delta = z
    (poles at z = 0, the fastest stable ones; M z^e / N z^e is the full-order filter).

    Parameters
    ----------
    problem : SampledProblem
    full : FilterCoefficients
        Delta coefficients of the full-order filter (order < n).
    full_gamma : float
        Its verified gamma.
    structure : Structure
        Omega(n, k, q) in delta.
    deadline : Deadline, optional

    Returns
    -------
    ReducedFilter
    """
    return raise_order(problem, full, full_gamma, structure, deadline,
                       added_pole=1.0 / problem.sampling_time)


"""H-infinity norms on continuous frequency (Hamiltonian method, SLICOT AB13DD).

AB13DD implements the Bruinsma-Steinbuch / Boyd-Balakrishnan iteration: the level
set of sigma_max(G(jw)) = gamma is read off the imaginary-axis eigenvalues of a
Hamiltonian matrix, so the peak is found on continuous frequency, not on a grid,
to a relative accuracy ``tol``.

References
----------
N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the H-infinity norm of
a transfer function matrix", Systems & Control Letters 14 (1990) 287-293.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import slycot
from numpy.typing import NDArray

from .errors import SolverError
from .realization import Realization

__all__ = ["NormResult", "hinf_norm", "NORM_TOLERANCE"]

#: Relative accuracy asked of AB13DD for every norm in the library.
NORM_TOLERANCE = 1e-10
#: Relative margin above AB13DD's value at which :func:`hinf_norm` checks, with its
#: own Hamiltonian, that no frequency has a larger gain.
CHECK_MARGIN = 1e-7
#: Hamiltonian eigenvalues with |Re| <= this * |eigenvalue| give candidate peak
#: frequencies.  Loose on purpose: each candidate's gain is evaluated, not trusted,
#: and near a flat peak the crossing pair is perturbed far off the axis (measured:
#: |Re| / |eigenvalue| = 7e-3 at a level 1e-8 below the peak).
NEAR_AXIS_TOLERANCE = 0.1
#: A value within this relative distance of sigma_max(D) is checked at the coarse
#: level ``CHECK_MARGIN`` first; further above it the requested accuracy alone.
COARSE_LEVEL_CLEARANCE = 1e-3
#: Bound on the level-set (Bruinsma-Steinbuch) steps of the check.
MAX_LEVEL_STEPS = 50
#: Log-spaced sample frequencies per decade for the check's starting lower bound.
SAMPLES_PER_DECADE = 8
#: Local maxima of the sampled gain within this relative distance of the best sample
#: are polished by a bounded search.  Measured on a random SOCP design (stacked row,
#: poles from 7e-3 to 2.5e5 in the scaled variable): AB13DD returned the gain at
#: w = 0 and the level-set step missed a second peak 3e-4 above the one it found
#: (its Hamiltonian eigenvalues lay at |Re| / |eigenvalue| = 0.65 and 0.13, far off
#: the axis), so the certified gamma of (29) came out 1e-3 too high; the missed
#: peak's nearest samples were 2e-3 below the best one.
POLISH_WINDOW = 1e-2
#: Bound on the Newton steps of :func:`_polish_many` per peak.  From a sample within
#: one step of a smooth peak the steps converge quadratically: measured on the rows
#: of the built-in cases (n <= 8), 3-6 steps to |dx| < ``POLISH_STEP_TOLERANCE``.
POLISH_STEPS = 30
#: Newton steps (in x = log w) below which a peak counts as polished: the gain is
#: then stationary to about |g''| dx^2 / g ~ 1e-18 relative, far below NORM_TOLERANCE.
POLISH_STEP_TOLERANCE = 1e-9
#: A peak also counts as polished when the Newton step's predicted rise of the
#: squared gain is below this fraction of ``tol`` (relative): a further step would
#: change the value by less than a tenth of the norm's accuracy.
POLISH_GAIN_TOLERANCE = 0.1
#: Quarterings of a Newton step that did not raise the gain, before that peak stops.
POLISH_BACKTRACKS = 6


@dataclass(frozen=True)
class NormResult:
    """The H-infinity norm of a stable system and the frequency where it peaks.

    Attributes
    ----------
    value : float
        sup_w sigma_max(G(jw)).
    peak_frequency : float
        A frequency (in the realisation's variable) where the supremum is attained;
        ``inf`` when the supremum is the limit at infinite frequency.
    """

    value: float
    peak_frequency: float


def hinf_norm(system: Realization, tol: float = NORM_TOLERANCE) -> NormResult:
    """H-infinity norm of a stable continuous-time realisation.

    Parameters
    ----------
    system : Realization
        A stable realisation (all eigenvalues of A in the open left half plane; the
        callers check this on the Q-filter and weights before calling).
    tol : float, optional
        Relative accuracy of the norm, passed to AB13DD.

    Returns
    -------
    NormResult

    Raises
    ------
    SolverError
        If AB13DD reports a failure (for example no convergence of the QR algorithm).

    Notes
    -----
    AB13DD's answer is checked and, where it falls short, raised to a gain that is
    attained (:func:`_check_peak`): sampled gains, Hamiltonian level-set steps and
    a final polish of the peak frequency.  The value returned is never below
    AB13DD's.
    """
    n = system.n_states
    p, m = system.d.shape
    if n == 0:
        value = float(np.linalg.svd(system.d, compute_uv=False)[0])
        return NormResult(value, 0.0)
    value, frequency = _ab13dd(system, tol)
    if not math.isfinite(value):
        value, frequency = _beyond_ab13dd(system, tol)
    value, frequency, evaluated = _check_peak(system, value, frequency, tol)
    # AB13DD may report a finite frequency when the supremum is the limit at
    # infinite frequency (seen for s/(s+1): frequency 0).  Check the reported
    # frequency against the norm and fall back to infinity when D attains it (a
    # value the check evaluated at its frequency is attained there already).
    attained = _gain(system, frequency) if np.isfinite(frequency) and not evaluated else value
    if attained < value * (1.0 - 1e3 * tol):
        feedthrough = float(np.linalg.svd(system.d, compute_uv=False)[0])
        if feedthrough >= value * (1.0 - 1e3 * tol):
            frequency = float("inf")
    return NormResult(value, frequency)


def _ab13dd(system: Realization, tol: float) -> tuple[float, float]:
    """AB13DD's norm and peak frequency (|w|) of a stable realisation with n > 0 states."""
    n = system.n_states
    p, m = system.d.shape
    jobd = "Z" if not np.any(system.d) else "D"
    try:
        value, frequency = slycot.ab13dd(
            "C", "I", "S", jobd, n, m, p,
            np.asfortranarray(system.a), np.eye(n), np.asfortranarray(system.b),
            np.asfortranarray(system.c), np.asfortranarray(system.d), tol,
        )
    except Exception as error:  # slycot raises its own SlycotError subclasses
        raise SolverError(
            f"SLICOT AB13DD failed to compute an H-infinity norm of a {n}-state "
            f"system: {error}"
        ) from error
    return float(value), abs(float(frequency))


def _beyond_ab13dd(system: Realization, tol: float) -> tuple[float, float]:
    """A starting value for :func:`_check_peak` when AB13DD reports an infinite norm.

    The callers pass stable systems, so an infinite answer is AB13DD's, for two
    measured reasons: a gain above its overflow threshold (a row W_C (1 - Q) of gain
    7.6e19 came back as inf, 7.6e18 finite), and a pole that is tiny next to the
    others (a weight's pole at 1.3e-4 rad/s beside a filter scaled to 1.7e9 rad/s is
    -8e-14 in the scaled variable, which AB13DD takes for the imaginary axis).  The
    norm is homogeneous, so AB13DD is asked again with the outputs scaled by the
    largest sampled gain; if it still fails, the start is 0 and the sampled gains and
    level-set steps of :func:`_check_peak` find the peak.

    Raises
    ------
    SolverError
        If the realisation is not finite (nothing to check).
    """
    matrices = (system.a, system.b, system.c, system.d)
    if not all(np.all(np.isfinite(matrix)) for matrix in matrices):
        raise SolverError(f"the {system.n_states}-state realisation has non-finite entries: "
                          "its H-infinity norm is undefined")
    eigenvalues = np.linalg.eigvals(system.a)
    scale = float(np.max(_gains(system, np.concatenate([[0.0], np.abs(eigenvalues)]))))
    if math.isfinite(scale) and scale > 0.0:
        value, frequency = _ab13dd(system.scale_outputs([1.0 / scale] * system.d.shape[0]), tol)
        if math.isfinite(value):
            return value * scale, frequency
    return 0.0, 0.0


def _check_peak(system: Realization, value: float, frequency: float, tol: float
                ) -> tuple[float, float, bool]:
    """Guard against AB13DD stopping below the true peak; return the improved value.

    Returns (value, frequency, whether the value is a gain evaluated at that frequency
    here, rather than AB13DD's own figure).

    Measured with slycot 0.7.1: for 1 - Q of the binomial filter in Omega(5, 3, 2)
    (w_b = 30 rad/s) AB13DD returns sigma_max(D) = 1 although |1 - Q| peaks at 1.953
    near 39 rad/s (python-control's linfnorm gives the same 1.0); for a stacked row
    [gamma W_C (1 - Q); W_TD Q] with poles spread over six decades (D = 0) it
    returned 1.4e-7 below the peak (1.5e-9 below when told JOBD = 'D').
    This check only ever raises the value to a gain actually attained: it samples
    the gain at the natural frequencies of A and on a log grid, polishes the sampled
    peaks near the best one together with AB13DD's frequency, then takes the
    Hamiltonian of a level just above the value (its eigenvalues on the imaginary
    axis are the frequencies where sigma_max(G(jw)) equals the level).  Near-axis
    eigenvalues, with the midpoints between them, are candidate frequencies
    (Bruinsma-Steinbuch steps); the search stops when none of them crosses the
    level, and a peak found by these steps is polished as well.  The level is the
    requested accuracy (2 ``tol`` above the value), preceded by the coarse
    ``CHECK_MARGIN`` only when the value is within ``COARSE_LEVEL_CLEARANCE`` of
    sigma_max(D), where the fine level's Hamiltonian is ill-conditioned.  AB13DD's
    own peak is not polished when no sample lies above it (it is resolved to the
    requested accuracy, and the level test checks it).  Measured on the 366 norms
    of 60 evaluations of (29): one Hamiltonian and 0.3 polishes per norm on
    average (1.7 and 1.3 before), 1.5 ms per norm against 3.1 ms, the same values
    to 1e-14.
    """
    d_norm = float(np.linalg.svd(system.d, compute_uv=False)[0])
    eigenvalues = np.linalg.eigvals(system.a)
    magnitudes = np.abs(eigenvalues)
    # A is stable, so no eigenvalue is zero, but one far below the others can be
    # computed as 0 (a pole at -lambda = -1e-8 rad/s next to poles at 1e6 rad/s in
    # an ill-conditioned cascade: math domain error); the band spans the nonzero
    # magnitudes with a decade to spare.
    nonzero = magnitudes[magnitudes > 0.0]
    if nonzero.size == 0:
        nonzero = np.ones(1)
    low, high = nonzero.min() / 10.0, nonzero.max() * 10.0
    decades = max(math.log10(high / low), 1.0)
    grid = np.logspace(math.log10(low), math.log10(high), int(SAMPLES_PER_DECADE * decades) + 2)
    candidates = np.concatenate([[0.0], magnitudes, np.abs(eigenvalues.imag), grid])
    gains = _gains(system, candidates)
    best = int(np.argmax(gains))
    # AB13DD's peak stands when no sample is above it: its value is then the gain at
    # its frequency to its accuracy, and the sampled maximum whose neighbours enclose
    # that frequency is the same peak
    resolved = 0.0 < frequency < math.inf and not gains[best] > value
    evaluated = False
    if gains[best] > value:
        value, frequency, evaluated = float(gains[best]), float(candidates[best]), True
    # Every other local maximum of the sampled gain near the best is polished (one
    # batched search), and so is the best sample when AB13DD's answer fell below it:
    # the level-set step below cannot be trusted to find a second peak when the
    # Hamiltonian is ill-conditioned (see POLISH_WINDOW), nor to resolve a flat peak
    # to 1e-10.
    sampled = gains[-grid.size:]
    interior = np.flatnonzero((sampled[1:-1] >= sampled[:-2]) & (sampled[1:-1] >= sampled[2:])) + 1
    interior = interior[sampled[interior] >= (1.0 - POLISH_WINDOW) * gains[best]]
    if resolved:
        interior = interior[~((grid[interior - 1] < frequency) & (frequency < grid[interior + 1]))]
    starts = grid[interior]
    if 0.0 < frequency < math.inf and not resolved:
        starts = np.append(starts, frequency)
    polished = np.empty(0)
    if starts.size:
        peaks, polished = _polish_many(system, starts, tol)
        top = int(np.argmax(peaks))
        if peaks[top] > value:
            value, frequency, evaluated = float(peaks[top]), float(polished[top]), True
    if d_norm > value:
        value, frequency, evaluated = d_norm, math.inf, False
    # A level just above sigma_max(D) makes the Hamiltonian ill-conditioned (its
    # R = D^T D - level^2 I is nearly singular): there a coarse level comes first.
    # Elsewhere both levels are conditioned alike and the requested one suffices.
    coarse = value <= d_norm * (1.0 + COARSE_LEVEL_CLEARANCE)
    stepped = False
    for margin in ((CHECK_MARGIN, 2.0 * tol) if coarse else (2.0 * tol,)):
        for _ in range(MAX_LEVEL_STEPS):
            points = _level_candidates(system, value * (1.0 + margin))
            if points.size == 0:
                break
            gains = _gains(system, points)
            best = int(np.argmax(gains))
            if not gains[best] > value * (1.0 + 0.5 * margin):
                # no crossing of the level: a candidate's gain is at most the value
                # up to rounding (near-axis eigenvalues of a flat peak), and is kept
                # when it is above it
                if gains[best] > value:
                    value, frequency, evaluated = float(gains[best]), float(points[best]), True
                break
            value, frequency, stepped = float(gains[best]), float(points[best]), True
            evaluated = True
    if stepped and 0.0 < frequency < math.inf and frequency not in polished:
        # a peak the level-set steps found is polished too
        peaks, wheres = _polish_many(system, np.array([frequency]), tol)
        if peaks[0] > value:
            value, frequency = float(peaks[0]), float(wheres[0])
    return value, frequency, evaluated


def _polish(system: Realization, frequency: float, tol: float) -> tuple[float, float]:
    """The largest gain found by a bounded scalar search over one sample step around
    ``frequency`` (the reference of :func:`_polish_many`, and its fallback for systems
    with several inputs and several outputs)."""
    centre, width = math.log(frequency), math.log(10.0) / SAMPLES_PER_DECADE
    result = scipy.optimize.minimize_scalar(
        lambda x: -float(_gains(system, np.array([math.exp(x)]))[0]),
        bounds=(centre - width, centre + width), method="bounded",
        options={"xatol": tol},
    )
    return float(-result.fun), float(math.exp(result.x))


def _polish_many(system: Realization, frequencies: NDArray[np.float64],
                 tol: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The largest gains found near several frequencies at once, and where.

    For a system with one input or one output, sigma_max(G(jw))^2 = g(w) is the sum
    of |G_i(jw)|^2, a smooth function whose first two derivatives in x = log w follow
    from the resolvent R = (jw I - A)^-1 (dG/dw = -j C R^2 B, d2G/dw2 = -2 C R^3 B).
    Every peak takes safeguarded Newton steps on dg/dx = 0 inside one sample step
    (ln 10 / ``SAMPLES_PER_DECADE``) around its start, all peaks in one batched
    evaluation per step: a trial is kept only where the gain rose, and otherwise the
    step is quartered.  Each value returned is a gain evaluated at the frequency
    returned (attained, never extrapolated) and at least the gain at the start.
    Systems with several inputs and outputs use the scalar search :func:`_polish`.
    """
    frequencies = np.asarray(frequencies, dtype=float)
    p, m = system.d.shape
    if system.n_states == 0 or min(p, m) > 1:
        found = [_polish(system, float(w), tol) for w in frequencies]
        return np.array([v for v, _ in found]), np.array([w for _, w in found])
    width = math.log(10.0) / SAMPLES_PER_DECADE
    centre = np.log(frequencies)
    low, high = centre - width, centre + width
    x = centre.copy()
    g, gx, gxx = _log_derivatives(system, x)
    best_g, best_x = g.copy(), x.copy()
    step = np.zeros_like(x)
    active = np.ones(x.size, dtype=bool)
    for _ in range(POLISH_STEPS):
        newton = np.where(gxx < 0.0, -gx / np.where(gxx < 0.0, gxx, -1.0),
                          np.sign(gx) * width / 4.0)
        step = np.where(active, np.clip(newton, low - x, high - x), 0.0)
        # stationary where the step is tiny or Newton's predicted rise of g,
        # -gx^2 / (2 gxx), is far below the accuracy asked of the norm
        flat = (gxx < 0.0) & (0.5 * gx * newton <= POLISH_GAIN_TOLERANCE * tol * g)
        active &= (np.abs(step) > POLISH_STEP_TOLERANCE) & ~flat
        if not np.any(active):
            break
        for _ in range(POLISH_BACKTRACKS):
            trial = np.where(active, x + step, x)
            tg, tgx, tgxx = _log_derivatives(system, trial)
            better = active & (tg >= g) & np.isfinite(tg)
            x = np.where(better, trial, x)
            g, gx, gxx = (np.where(better, tg, g), np.where(better, tgx, gx),
                          np.where(better, tgxx, gxx))
            rose = better & (g > best_g)
            best_g, best_x = np.where(rose, g, best_g), np.where(rose, x, best_x)
            pending = active & ~better
            if not np.any(pending):
                break
            step = np.where(pending, step / 4.0, 0.0)
            active &= ~pending | (np.abs(step) > POLISH_STEP_TOLERANCE)
        else:
            active &= ~pending
    where = np.exp(best_x)
    # the value is the gain evaluated (SVD) at the frequency returned: attained
    return _gains(system, where), where


def _log_derivatives(system: Realization, x: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """g = sum |G(jw)|^2 and dg/dx, d2g/dx2 at w = exp(x) (one input or one output)."""
    w = np.exp(x)
    n = system.n_states
    shifted = 1j * w[:, None, None] * np.eye(n) - system.a
    with np.errstate(all="ignore"):
        resolvent = np.linalg.inv(shifted)
        first = resolvent @ system.b
        second = resolvent @ first
        third = resolvent @ second
        response = system.c @ first + system.d
        d1 = -1j * (system.c @ second)
        d2 = -2.0 * (system.c @ third)
        g = np.sum(np.abs(response) ** 2, axis=(1, 2))
        gw = 2.0 * np.sum((np.conj(response) * d1).real, axis=(1, 2))
        gww = 2.0 * np.sum(np.abs(d1) ** 2 + (np.conj(response) * d2).real, axis=(1, 2))
    # chain rule for x = log w: d/dx = w d/dw
    gx = w * gw
    gxx = w * gw + w**2 * gww
    bad = ~(np.isfinite(g) & np.isfinite(gx) & np.isfinite(gxx))
    return np.where(bad, 0.0, g), np.where(bad, 0.0, gx), np.where(bad, 0.0, gxx)


def _level_candidates(system: Realization, level: float) -> NDArray[np.float64]:
    """Frequencies where sigma_max(G(jw)) may equal ``level``, from the Hamiltonian.

    Requires level > sigma_max(D).  With R = D^T D - level^2 I and
    S = D D^T - level^2 I, jw is an eigenvalue of
    [[A - B R^-1 D^T C, -level B R^-1 B^T], [level C^T S^-1 C, -A^T + C^T D R^-1 B^T]]
    iff level is a singular value of G(jw) (A without imaginary eigenvalues).
    Returns |Im| of the near-axis eigenvalues and the midpoints between them.
    """
    a, b, c, d = system.a, system.b, system.c, system.d
    n = a.shape[0]
    p, m = d.shape
    hamiltonian = np.empty((2 * n, 2 * n))
    if np.any(d):
        r_inv = np.linalg.inv(d.T @ d - level**2 * np.eye(m))
        s_inv = np.linalg.inv(d @ d.T - level**2 * np.eye(p))
        hamiltonian[:n, :n] = a - b @ r_inv @ d.T @ c
        hamiltonian[:n, n:] = -level * b @ r_inv @ b.T
        hamiltonian[n:, :n] = level * c.T @ s_inv @ c
        hamiltonian[n:, n:] = -a.T + c.T @ d @ r_inv @ b.T
    else:  # R = S = -level^2 I
        hamiltonian[:n, :n] = a
        hamiltonian[:n, n:] = (b @ b.T) / level
        hamiltonian[n:, :n] = -(c.T @ c) / level
        hamiltonian[n:, n:] = -a.T
    eigenvalues = np.linalg.eigvals(hamiltonian)
    near = (np.abs(eigenvalues.real) <= NEAR_AXIS_TOLERANCE * np.abs(eigenvalues)) \
        & (eigenvalues.imag > 0)
    crossings = np.sort(eigenvalues.imag[near])
    return np.concatenate([crossings, crossings * 0.5, crossings * 2.0,
                           0.5 * (crossings[:-1] + crossings[1:]),
                           np.sqrt(crossings[:-1] * crossings[1:])])


def _gains(system: Realization, frequencies: NDArray[np.float64]) -> NDArray[np.float64]:
    """sigma_max(G(jw)) at many frequencies (batched solves)."""
    n = system.n_states
    shifted = 1j * np.asarray(frequencies, dtype=float)[:, None, None] * np.eye(n) - system.a
    with np.errstate(all="ignore"):
        response = system.c @ np.linalg.solve(shifted, np.broadcast_to(system.b, (len(frequencies),) + system.b.shape)) + system.d
    values = np.linalg.svd(response, compute_uv=False)[:, 0]
    return np.where(np.isfinite(values), values, 0.0)


def _gain(system: Realization, frequency: float) -> float:
    """sigma_max(G(j frequency))."""
    response = system.frequency_response([1j * frequency])[0]
    return float(np.linalg.svd(response, compute_uv=False)[0])

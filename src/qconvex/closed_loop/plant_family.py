"""Checking a Q-filter against the real plant family: stability, (14), time-domain errors.

The weights of (15) and (20) describe the plant family only through the bound
|Delta(jw)| <= |W_T(jw)|.  This module checks a designed Q against the plants
themselves (for example the elastic models whose rigid-body part is Pn, with their
parameter perturbations and a transport delay).  For each plant P_i:

* **internal stability** of the loop with DOB around P_i, by the Nyquist criterion
  with the exact delay: with P_i = Pn (1 + Delta_i) and Delta_i stable (P_i has no
  unstable pole that Pn does not share), the loop is the nominal loop (internally
  stable, :func:`qconvex.closed_loop.nominal_loop_poles`) closed by Delta_i
  around T (Fig. 2), so its unstable poles are the clockwise encirclements of the
  origin by 1 + T(jw) Delta_i(jw) (:func:`nyquist_unstable_poles`).  As a cross-check
  (and the verdict when the criterion does not apply), the eigenvalues of the
  state-space interconnection (:class:`qconvex.DobLoop`), with the delay replaced by
  its Pade approximant of order ``pade_order`` (all-pass: |P_i| exact, the phase
  approximated above about ``pade_order / Td`` rad/s).  The two are reported apart:
  for filters with poles spanning many decades the interconnection's eigenvalues are
  not reliable (measured: spurious unstable poles for a Q with a pole at 7e9 rad/s);
* **robust stability (14)**: max_w |Delta_i(jw) T(jw)| on a dense frequency grid, with
  the exact delay, Delta_i = P_i e^(-jw Td) / Pn - 1 (11) and T the nominal T of (13).
  Below 1 means the small-gain condition (14) holds for this perturbation on the
  grid; it is sufficient for, not equivalent to, internal stability;
* **coverage (15)**: max_w |Delta_i(jw)| / |W_T(jw)| on the grid (<= 1: W_T covers P_i);
* the **time-domain responses** of (17) (:mod:`qconvex.closed_loop.simulation`, exact for the
  piecewise-constant inputs): a step input disturbance d (peak and RMS of the output
  error e = -y) and band-limited white sensor noise (peak and RMS of e), with a fixed
  seed so that every plant and every filter sees the same noise.

Low-frequency disturbance attenuation
-------------------------------------
:func:`low_frequency_attenuation` reports, at a stated frequency w_d (default one
tenth of the outer loop's crossover frequency w_c, |L(j w_c)| = 1),

    sensitivity_db = 20 log10 |S(j w_d)|,     S = (1 - Q) / (1 + L) of (18),
    observer_db    = 20 log10 |1 - Q(j w_d)| = 20 log10 |S(j w_d) / S0(j w_d)|,

the first being the attenuation of an input disturbance relative to the open plant
(y = Pn S d, (17)), the second what the DOB adds to the loop without it.  Both are
computed from (N - M) / N and the factors of L, accurate however small |S| is.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.2, equations (11)-(16).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, the Nyquist criterion and robust stability.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidStructureError
from ..qfilter import as_filter_coefficients
from ..weights import validate_frequencies
from .evaluation import nominal_loop_poles
from .factors import UnstableLoopError, factors, roots, unstable
from .problem import ClosedLoopProblem
from .simulation import simulate_sensor_noise, simulate_step_disturbance

__all__ = [
    "PlantCheck",
    "PlantFamilyReport",
    "check_plant_family",
    "nyquist_unstable_poles",
    "Attenuation",
    "low_frequency_attenuation",
    "DEFAULT_PADE_ORDER",
    "DEFAULT_GRID_POINTS",
    "DURATION_PERIODS",
    "NOISE_BANDWIDTH_FACTOR",
    "ATTENUATION_FRACTION",
]

#: Order of the Pade approximant of a delay in the state-space checks.
DEFAULT_PADE_ORDER = 6
#: Points of the log grid on which (14) and (15) are evaluated.
DEFAULT_GRID_POINTS = 2000
#: Default simulated time, in periods 2 pi / w_c of the outer crossover frequency.
DURATION_PERIODS = 5.0
#: Default noise bandwidth, as a multiple of w_c: sample time pi / (factor w_c).
NOISE_BANDWIDTH_FACTOR = 100.0
#: Default attenuation frequency w_d as a fraction of the crossover frequency w_c.
ATTENUATION_FRACTION = 0.1
#: Largest step of arg(1 + T Delta) between neighbouring sweep points (rad).
NYQUIST_MAX_STEP = math.pi / 8
#: Bisection rounds of the Nyquist sweep.
NYQUIST_REFINEMENTS = 40
#: Decades the Nyquist sweep starts below the grid.
NYQUIST_LOW_DECADES = 3.0
#: Relative distance at which an unstable pole of P counts as shared by Pn.
NYQUIST_POLE_MATCH = 1e-9
#: Largest distance of the encirclement count from an integer.
NYQUIST_INTEGER_TOLERANCE = 0.05
#: Roots with damping below this get extra sweep points around their frequency.
RESONANCE_DAMPING = 0.3
#: Offsets (in units of zeta |r|) of those points.
RESONANCE_OFFSETS = (-4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0)


@dataclass(frozen=True, repr=False)
class PlantCheck:
    """The checks of one plant of the family (see the module notes).

    Attributes
    ----------
    label : str
        The plant's name.
    internally_stable : bool
        The loop with DOB (or without, when the report has no Q) around the plant is
        internally stable: the Nyquist verdict (exact delay) when it applies, else the
        state-space one.
    unstable_poles : int or None
        Closed-loop poles in the right half plane by the Nyquist criterion (None when
        it does not apply: Delta unstable, nominal loop unstable, or the sweep could
        not be resolved).
    state_space_stable : bool
        The verdict of the state-space interconnection (Pade delay).
    spectral_abscissa : float
        Largest real part of the state-space closed-loop poles (rad/s).
    small_gain_peak : float
        max over the grid of |Delta(jw) T(jw)|, (14) (exact delay).
    small_gain_frequency : float
        Where it peaks (rad/s).
    coverage : float or None
        max over the grid of |Delta(jw)| / |W_T(jw)| (<= 1: (15) holds on the grid).
    disturbance_peak, disturbance_rms : float or None
        Peak and RMS of the output error after a step input disturbance (None when
        the loop is unstable).
    noise_peak, noise_rms : float or None
        Peak and RMS of the output error under the sensor noise (None when unstable).
    """

    label: str
    internally_stable: bool
    unstable_poles: int | None
    state_space_stable: bool
    spectral_abscissa: float
    small_gain_peak: float
    small_gain_frequency: float
    coverage: float | None
    disturbance_peak: float | None
    disturbance_rms: float | None
    noise_peak: float | None
    noise_rms: float | None

    @property
    def small_gain_holds(self) -> bool:
        """max |Delta T| < 1 on the grid: (14) for this perturbation."""
        return self.small_gain_peak < 1.0

    @property
    def verdicts_agree(self) -> bool:
        """The Nyquist and state-space verdicts agree (True when Nyquist does not apply)."""
        return self.unstable_poles is None or (self.unstable_poles == 0) == self.state_space_stable

    def __repr__(self) -> str:
        return (f"PlantCheck({self.label!r}, stable={self.internally_stable}, "
                f"small_gain_peak={self.small_gain_peak:.4g})")


@dataclass(frozen=True, repr=False)
class PlantFamilyReport:
    """The checks of a Q-filter (or of the loop without DOB) over a plant family.

    Attributes
    ----------
    checks : tuple of PlantCheck
        One per plant, in the order given.
    with_observer : bool
        True when a Q-filter was checked, False for the loop without DOB.
    delay : float
        The plants' delay Td (s).
    pade_order : int
        Order of its Pade approximant in the state-space checks (0 without delay).
    grid_size : int
        Frequencies of the (14)/(15) grid.
    duration : float
        Simulated time (s).
    disturbance_amplitude : float
        Height of the step disturbance.
    noise_rms, noise_sample_time : float
        RMS and hold time (s) of the sensor noise samples.
    seed : int
        Seed of the noise.
    state_space_consistent : bool
        The state-space loop around Pn has the stability verdict of the exact
        factorisation of the nominal loop (:func:`qconvex.closed_loop.nominal_loop_poles`).
        False warns that the interconnection is too badly conditioned for this Q (poles
        spanning many decades): the per-plant stability verdicts and simulations are
        then not reliable.
    """

    checks: tuple[PlantCheck, ...]
    with_observer: bool
    delay: float
    pade_order: int
    grid_size: int
    duration: float
    disturbance_amplitude: float
    noise_rms: float
    noise_sample_time: float
    seed: int
    state_space_consistent: bool = True

    @property
    def all_stable(self) -> bool:
        """Every plant's loop is internally stable."""
        return all(check.internally_stable for check in self.checks)

    @property
    def stable_count(self) -> int:
        """Number of plants whose loop is internally stable."""
        return sum(check.internally_stable for check in self.checks)

    @property
    def disagreements(self) -> int:
        """Plants whose Nyquist and state-space stability verdicts differ."""
        return sum(not check.verdicts_agree for check in self.checks)

    @property
    def small_gain_holds(self) -> bool:
        """(14) holds on the grid for every plant."""
        return all(check.small_gain_holds for check in self.checks)

    @property
    def worst_small_gain(self) -> float:
        """max over the plants of max |Delta T|."""
        return max(check.small_gain_peak for check in self.checks)

    def _worst(self, name: str) -> float | None:
        values = [getattr(check, name) for check in self.checks]
        if any(value is None for value in values):
            return None
        return max(values)

    @property
    def worst_disturbance_peak(self) -> float | None:
        """Largest step-disturbance peak error over the plants (None if one is unstable)."""
        return self._worst("disturbance_peak")

    @property
    def worst_noise_rms(self) -> float | None:
        """Largest sensor-noise RMS error over the plants (None if one is unstable)."""
        return self._worst("noise_rms")

    def summary(self) -> str:
        """A table with one row per plant."""
        header = (f"{'plant':<22} {'stable':>6} {'max|dT|':>9} {'|d|/|W_T|':>9} "
                  f"{'d peak':>10} {'d rms':>10} {'n peak':>10} {'n rms':>10}")
        lines = [header, "-" * len(header)]
        for check in self.checks:
            verdict = ("yes" if check.internally_stable else "NO") + ("" if check.verdicts_agree else "*")
            lines.append(
                f"{check.label[:22]:<22} {verdict:>6} "
                f"{check.small_gain_peak:>9.4g} {_number(check.coverage):>9} "
                f"{_number(check.disturbance_peak):>10} {_number(check.disturbance_rms):>10} "
                f"{_number(check.noise_peak):>10} {_number(check.noise_rms):>10}"
            )
        what = "with DOB" if self.with_observer else "without DOB"
        lines.append(
            f"{what}: {self.stable_count}/{len(self.checks)} stable; step d = "
            f"{self.disturbance_amplitude:g}, noise rms {self.noise_rms:g} held {self.noise_sample_time:.3g} s, "
            f"{self.duration:.3g} s simulated"
            + (f"; delay {self.delay:.3g} s (Pade {self.pade_order} in the state-space checks)"
               if self.delay else "")
        )
        if self.disagreements:
            lines.append(f"WARNING: for {self.disagreements} plant(s) the state-space eigenvalues "
                         "contradict the Nyquist criterion (exact delay), which decides; their "
                         "simulations are missing or unreliable")
        if not self.state_space_consistent:
            lines.append("WARNING: the state-space loop around Pn disagrees with the exact "
                         "factorisation of its characteristic polynomial: the stability verdicts "
                         "and simulations above are numerically unreliable for this Q")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"PlantFamilyReport({len(self.checks)} plants, stable={self.stable_count}, "
                f"worst_small_gain={self.worst_small_gain:.4g})")

    def __str__(self) -> str:
        return self.summary()


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"


def _pade(delay: float, order: int) -> control.TransferFunction:
    numerator, denominator = control.pade(delay, order)
    return control.tf(numerator, denominator)


def check_plant_family(
    problem: ClosedLoopProblem,
    q_filter: object | None,
    plants: Sequence[object],
    *,
    labels: Sequence[str] | None = None,
    delay: float = 0.0,
    pade_order: int = DEFAULT_PADE_ORDER,
    frequencies: ArrayLike | None = None,
    duration: float | None = None,
    disturbance_amplitude: float = 1.0,
    noise_rms: float = 1.0,
    noise_sample_time: float | None = None,
    seed: int = 0,
) -> PlantFamilyReport:
    """Stability, (14), (15) and the time-domain errors of a Q over a family of plants.

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn, C and W_T (rational).
    q_filter : control.TransferFunction, FilterCoefficients or None
        Q; None checks the loop without DOB (T = T0), the baseline.
    plants : sequence of control.TransferFunction
        The true or perturbed plants (delay-free rational parts).
    labels : sequence of str, optional
        One name per plant (default "plant 0", "plant 1", ...).
    delay : float, optional
        Td >= 0 (s): every plant is P_i e^(-s Td) (exact in (14)/(15), Pade in the
        state-space checks).
    pade_order : int, optional
        Order of the Pade approximant (>= 1).
    frequencies : array_like, optional
        The grid of (14)/(15); default ``DEFAULT_GRID_POINTS`` log-spaced points over
        the problem's band widened by a decade and by the filter's poles.
    duration : float, optional
        Simulated time (s); default ``DURATION_PERIODS`` periods of the outer
        crossover frequency.
    disturbance_amplitude : float, optional
        Step height of the input disturbance.
    noise_rms : float, optional
        RMS of the sensor noise samples.
    noise_sample_time : float, optional
        Hold time of the noise samples (s); default pi / (NOISE_BANDWIDTH_FACTOR w_c).
    seed : int, optional
        Seed of the noise (the same noise for every plant).

    Returns
    -------
    PlantFamilyReport

    Raises
    ------
    InvalidStructureError
        For a frequency-data problem, an unusable plant, or Q incompatible with Pn.
    ValueError
        For mismatched labels, a negative delay, or a bad Pade order or noise setting.

    See Also
    --------
    low_frequency_attenuation : the disturbance rejection the filter gives at low frequency.
    qconvex.sampled.check_plant_family : the same for a sampled Q(z).

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, Structure, classical_filter, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> report = check_plant_family(problem, classical_filter("binomial", Structure(3, 2, 1), 50.0),
    ...                             [1 / s**2, 1.03 / s**2], duration=2.0)
    >>> report.all_stable, report.small_gain_holds
    (True, True)
    """
    if problem.is_frequency_data:
        raise InvalidStructureError(
            "check_plant_family needs a rational Pn and C (state-space loops and simulations)")
    plants = tuple(plants)
    if not plants:
        raise ValueError("plants must contain at least one plant")
    names = tuple(labels) if labels is not None else tuple(f"plant {i}" for i in range(len(plants)))
    if len(names) != len(plants):
        raise ValueError(f"{len(plants)} plants but {len(names)} labels; give one label per plant")
    if not (math.isfinite(delay) and delay >= 0):
        raise ValueError(f"delay must be finite and >= 0 s, got {delay!r}")
    if isinstance(pade_order, bool) or not isinstance(pade_order, int) or pade_order < 1:
        raise ValueError(f"pade_order must be an integer >= 1, got {pade_order!r}")
    coefficients = None if q_filter is None else as_filter_coefficients(q_filter)
    crossover = problem.crossover_frequency()
    span = DURATION_PERIODS * 2.0 * math.pi / crossover if duration is None else float(duration)
    hold = math.pi / (NOISE_BANDWIDTH_FACTOR * crossover) if noise_sample_time is None \
        else float(noise_sample_time)
    omega = _grid(problem, coefficients, frequencies)
    nominal = problem.nominal_plant(1j * omega)
    gain = problem.loop_gain(omega)
    if coefficients is None:
        complementary = gain / (1.0 + gain)
    else:
        complementary = (gain + coefficients.response(omega)) / (1.0 + gain)
    weight = np.abs(problem.uncertainty_weight(1j * omega)) if not isinstance(
        problem.uncertainty_weight, control.FrequencyResponseData) else None
    pade = _pade(delay, pade_order) if delay > 0 else None
    nominal_poles = problem.outer_closed_loop_poles if coefficients is None \
        else nominal_loop_poles(problem, coefficients)
    nominal_stable = not bool(np.any(unstable(nominal_poles)))
    checks = []
    for name, plant in zip(names, plants):
        error = plant(1j * omega) * np.exp(-1j * omega * delay) / nominal - 1.0
        small_gain = np.abs(error * complementary)
        peak = int(np.argmax(small_gain))
        coverage = None if weight is None else float(np.max(np.abs(error) / weight))
        loop = problem.loop(coefficients, plant if pade is None else plant * pade)
        stability = loop.stability()
        unstable_poles = None
        if nominal_stable:
            unstable_poles = nyquist_unstable_poles(problem, coefficients, plant, delay, omega)
        stable = stability.stable if unstable_poles is None else unstable_poles == 0
        figures: list[float | None] = [None] * 4
        if stability.stable:
            try:
                step = simulate_step_disturbance(loop, span, amplitude=disturbance_amplitude)
                noise = simulate_sensor_noise(loop, span, rms=noise_rms, sample_time=hold, seed=seed)
                figures = [step.peak_error, step.rms_error, noise.peak_error, noise.rms_error]
            except UnstableLoopError:  # pragma: no cover - stability was checked above
                pass
        checks.append(PlantCheck(
            label=str(name), internally_stable=stable, unstable_poles=unstable_poles,
            state_space_stable=stability.stable, spectral_abscissa=stability.spectral_abscissa,
            small_gain_peak=float(small_gain[peak]), small_gain_frequency=float(omega[peak]),
            coverage=coverage, disturbance_peak=figures[0], disturbance_rms=figures[1],
            noise_peak=figures[2], noise_rms=figures[3],
        ))
    consistent = problem.loop(coefficients).is_stable() == nominal_stable
    return PlantFamilyReport(
        state_space_consistent=consistent,
        checks=tuple(checks), with_observer=coefficients is not None, delay=float(delay),
        pade_order=pade_order if delay > 0 else 0, grid_size=int(omega.size), duration=span,
        disturbance_amplitude=float(disturbance_amplitude), noise_rms=float(noise_rms),
        noise_sample_time=hold, seed=int(seed),
    )


def nyquist_unstable_poles(
    problem: ClosedLoopProblem,
    q_filter: object | None,
    plant: object,
    delay: float = 0.0,
    frequencies: ArrayLike | None = None,
) -> int | None:
    """Unstable closed-loop poles of the loop with DOB around a plant, by the Nyquist criterion.

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn and C (rational); the nominal loop with this Q must be internally stable.
    q_filter : control.TransferFunction, FilterCoefficients or None
        Q (None: the loop without DOB, T = T0).
    plant : control.TransferFunction or control.StateSpace
        The true plant P (delay-free rational part).
    delay : float, optional
        Td >= 0 (s): the plant is P e^(-s Td), exactly.
    frequencies : array_like, optional
        Starting grid of the sweep (refined as needed); default: the grid of
        :func:`check_plant_family`.

    Returns
    -------
    int or None
        The number of closed-loop poles with Re >= 0; None when the criterion does
        not apply (P has an unstable pole that Pn does not share, so Delta is
        unstable) or the sweep could not be resolved (a step of arg(1 + T Delta)
        stayed above pi / 8 after ``NYQUIST_REFINEMENTS`` bisections, 1 + T Delta
        passed through 0, or |T Delta| >= 1 at the top of the sweep).

    Notes
    -----
    With P = Pn (1 + Delta) the loop of Fig. 2 is the internally stable nominal loop
    with Delta closed around T (13); for stable Delta its unstable poles are the zeros
    of 1 + T Delta in the closed right half plane, i.e. the clockwise encirclements of
    the origin by 1 + T(jw) Delta(jw) as w runs over the real axis:
    Z = -(change of arg over w in [0, inf)) / pi by conjugate symmetry.  The sweep
    runs from three decades below the grid (arg at w = 0 is 0 or pi) to where
    |T Delta| < 1 (beyond it 1 + T Delta cannot encircle the origin, whatever the
    delay's phase does), and adds points around every lightly damped pole and zero
    of P, Pn, C and Q so that no resonance is stepped over.
    """
    if problem.is_frequency_data:
        raise InvalidStructureError("nyquist_unstable_poles needs a rational Pn and C")
    coefficients = None if q_filter is None else as_filter_coefficients(q_filter)
    loop = problem.outer_loop
    assert loop is not None
    nominal = loop.nominal
    plant_factors = factors(plant, "plant P")
    shared = nominal.poles[unstable(nominal.poles)].tolist()
    for pole in plant_factors.poles[unstable(plant_factors.poles)]:
        match = [i for i, other in enumerate(shared)
                 if abs(other - pole) <= NYQUIST_POLE_MATCH * max(abs(pole), 1.0)]
        if not match:
            return None  # Delta = P / Pn - 1 has this unstable pole
        shared.pop(match[0])

    def return_difference(w: NDArray[np.float64]) -> NDArray[np.complex128]:
        gain = problem.loop_gain(w)
        q_values = 0.0 if coefficients is None else coefficients.response(w)
        complementary = (gain + q_values) / (1.0 + gain)
        error = plant_factors.response(w) * np.exp(-1j * w * delay) / nominal.response(w) - 1.0
        return 1.0 + complementary * error

    marks = [plant_factors.poles, plant_factors.zeros, nominal.poles, nominal.zeros,
             loop.factors.poles, loop.factors.zeros, loop.closed_loop_poles]
    if coefficients is not None:
        marks += [coefficients.poles(), roots(coefficients.numerator)]
    base = validate_frequencies(frequencies, "frequencies") if frequencies is not None \
        else _grid(problem, coefficients, None)
    omega = np.unique(np.concatenate([
        np.logspace(math.log10(base[0]) - NYQUIST_LOW_DECADES, math.log10(base[0]), 31), base,
        _resonance_points(np.concatenate(marks)),
    ]))
    omega = omega[(omega > 0) & np.isfinite(omega)]
    values = return_difference(omega)
    for _ in range(NYQUIST_REFINEMENTS):
        if np.any(values == 0.0):
            return None
        steps = np.abs(np.angle(values[1:] / values[:-1]))
        bad = np.flatnonzero(steps > NYQUIST_MAX_STEP)
        if bad.size == 0:
            break
        middle = np.sqrt(omega[bad] * omega[bad + 1])
        omega = np.insert(omega, bad + 1, middle)
        values = np.insert(values, bad + 1, return_difference(middle))
    else:
        return None
    if not abs(values[-1] - 1.0) < 1.0:
        return None  # |T Delta| >= 1 at the top: the tail could still encircle
    # arg from w = 0 (1 + T Delta real there: arg 0 or pi) to the first point, along
    # the sweep, and from the last point to w = inf (where 1 + T Delta -> 1)
    head = float(np.angle(values[0] / np.sign(values[0].real)))
    change = head + float(np.sum(np.angle(values[1:] / values[:-1]))) - float(np.angle(values[-1]))
    count = -change / math.pi
    rounded = int(round(count))
    if abs(count - rounded) > NYQUIST_INTEGER_TOLERANCE:
        return None
    return max(rounded, 0)


def _resonance_points(roots: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Frequencies around the lightly damped roots: |r| (1 + zeta k), k in RESONANCE_OFFSETS."""
    roots = roots[np.abs(roots) > 0]
    magnitude = np.abs(roots)
    damping = np.abs(roots.real) / magnitude
    light = damping < RESONANCE_DAMPING
    points = magnitude[light, None] * (1.0 + damping[light, None] * np.asarray(RESONANCE_OFFSETS)[None, :])
    return points[points > 0].ravel()


def _grid(problem: ClosedLoopProblem, coefficients, frequencies: ArrayLike | None) -> NDArray[np.float64]:
    if frequencies is not None:
        return validate_frequencies(frequencies, "frequencies")
    low, high = problem.frequency_band(1.0)
    if coefficients is not None:
        magnitudes = np.abs(coefficients.poles())
        low, high = min(low, magnitudes.min() / 10.0), max(high, magnitudes.max() * 10.0)
    return np.logspace(math.log10(low), math.log10(high), DEFAULT_GRID_POINTS)


@dataclass(frozen=True)
class Attenuation:
    """Low-frequency disturbance attenuation at w_d (see the module notes).

    Attributes
    ----------
    frequency : float
        w_d (rad/s).
    crossover_frequency : float
        w_c of the outer loop (rad/s), |L(j w_c)| = 1.
    sensitivity_db : float
        20 log10 |S(j w_d)|, S of (18).
    observer_db : float
        20 log10 |1 - Q(j w_d)|: the DOB's contribution (S / S0).
    """

    frequency: float
    crossover_frequency: float
    sensitivity_db: float
    observer_db: float


def low_frequency_attenuation(
    problem: ClosedLoopProblem,
    q_filter: object,
    frequency: float | None = None,
) -> Attenuation:
    """|S(j w_d)| of (18) and |1 - Q(j w_d)| in dB at a low frequency w_d.

    Parameters
    ----------
    problem : ClosedLoopProblem
        Pn and C (L).
    q_filter : control.TransferFunction or FilterCoefficients
        Q.
    frequency : float, optional
        w_d (rad/s); default ``ATTENUATION_FRACTION`` times the outer crossover
        frequency.

    Returns
    -------
    Attenuation

    Notes
    -----
    1 - Q = (N - M) / N from the coefficients (exact zeros at s = 0), so the
    figure is accurate when |1 - Q| is tiny (q >= 1 gives |1 - Q| ~ w^(q+1)).

    Examples
    --------
    >>> import control
    >>> from qconvex import ClosedLoopProblem, Structure, classical_filter, integral_weight
    >>> s = control.tf('s')
    >>> problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
    ...                             0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    >>> result = low_frequency_attenuation(problem, classical_filter("binomial", Structure(3, 2, 1), 50.0), 1.0)
    >>> round(result.observer_db, 2)
    -58.42
    """
    coefficients = as_filter_coefficients(q_filter)
    crossover = problem.crossover_frequency()
    w = ATTENUATION_FRACTION * crossover if frequency is None else float(frequency)
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"frequency must be finite and > 0 rad/s, got {frequency!r}")
    omega = np.array([w])
    observer = abs(coefficients.sensitivity_response(omega)[0])
    sensitivity = observer / abs(1.0 + problem.loop_gain(omega)[0])
    return Attenuation(w, crossover, 20.0 * math.log10(sensitivity), 20.0 * math.log10(observer))

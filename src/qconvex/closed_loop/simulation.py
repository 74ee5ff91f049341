"""Time-domain simulation of the loop with DOB (paper Fig. 1).

The loop is the state-space interconnection of :class:`qconvex.closed_loop.DobLoop`
(inputs r, d, n; outputs y, u, d_hat):

    y = P (u + d),   d_hat = Q (Pn^-1 (y + n) - u),   u = C (r - y - n) - d_hat.

Inputs are held constant between the samples of a uniform time grid, and the
closed loop is discretised *exactly* for such inputs (zero-order hold,
x_{k+1} = e^{A h} x_k + int_0^h e^{A s} ds B w_k), so the samples are the exact
continuous-time response whatever the stiffness of the loop (modes of 1e5 rad/s and
more cost nothing extra); only what happens between samples is not reported.

Two experiments of the paper's Section 2.2, eq. (17), are provided:

* :func:`simulate_step_disturbance`: a step input disturbance d (the response is
  Pn S d with S of (18); zero steady-state error for q >= 0 with the DOB);
* :func:`simulate_sensor_noise`: band-limited white sensor noise n, i.e.
  independent Gaussian samples of a given RMS held for a sample time (the
  response of the true output is -T n with T of (13)); drawn from a seeded
  :class:`numpy.random.Generator`.

Both return a :class:`SimulationResult` with the signals and the peak and RMS of
the output error e = r - y (r = 0 here, so e = -y: the deviation of the true plant
output caused by the disturbance or the noise).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.2, equation (17).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..realization import Realization
from .factors import UnstableLoopError
from .interconnection import LOOP_INPUTS, LoopStability

__all__ = [
    "SimulatedLoop",
    "SimulationResult",
    "simulate",
    "simulate_step_disturbance",
    "simulate_sensor_noise",
    "band_limited_noise",
    "DEFAULT_POINTS",
    "DEFAULT_STEPS_PER_SAMPLE",
]

#: Number of time samples of a step-disturbance simulation (including t = 0).
DEFAULT_POINTS = 2001
#: Simulation steps per noise sample in :func:`simulate_sensor_noise`.
DEFAULT_STEPS_PER_SAMPLE = 4


class SimulatedLoop(Protocol):
    """What the simulations read of a loop: a :class:`qconvex.closed_loop.DobLoop`.

    Attributes
    ----------
    realization : Realization
        The closed loop in state space, inputs (r, d, n), outputs (y, u, d_hat).
    """

    realization: Realization

    def stability(self) -> LoopStability:
        """Internal stability of the loop (the eigenvalues of its A)."""


def _frozen(values: ArrayLike) -> NDArray[np.float64]:
    array = np.array(values, dtype=float, copy=True)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, repr=False)
class SimulationResult:
    """Signals of one simulation of the loop with DOB, and the output-error figures.

    Attributes
    ----------
    kind : str
        What was simulated ("step disturbance", "sensor noise", "custom input").
    t : ndarray
        Sample times (s), uniform, starting at 0.
    y : ndarray
        True plant output y = P (u + d).
    u : ndarray
        Plant input (control signal) u = C (r - y - n) - d_hat.
    d_hat : ndarray
        Disturbance estimate of the DOB (zeros without DOB).
    reference, disturbance, noise : ndarray
        The applied inputs r, d, n (held constant from each sample to the next).
    peak_error : float
        max_k |e(t_k)|, e = r - y.
    peak_time : float
        Where it occurs (s).
    rms_error : float
        sqrt(mean_k e(t_k)^2) over the samples.
    spectral_abscissa : float
        max Re of the closed-loop poles (rad/s); < 0 for a stable loop.

    Notes
    -----
    The arrays are read-only copies.
    """

    kind: str
    t: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64]
    d_hat: NDArray[np.float64]
    reference: NDArray[np.float64]
    disturbance: NDArray[np.float64]
    noise: NDArray[np.float64]
    peak_error: float
    peak_time: float
    rms_error: float
    spectral_abscissa: float

    @property
    def error(self) -> NDArray[np.float64]:
        """The output error e = r - y."""
        return self.reference - self.y

    @property
    def final_error(self) -> float:
        """e at the last sample (the steady-state error if the run is long enough)."""
        return float(self.reference[-1] - self.y[-1])

    @property
    def measured_output(self) -> NDArray[np.float64]:
        """y + n, the signal the controller and the DOB see."""
        return self.y + self.noise

    def __repr__(self) -> str:
        return (f"SimulationResult({self.kind!r}, samples={self.t.size}, "
                f"peak_error={self.peak_error:.6g}, rms_error={self.rms_error:.6g})")

    def __str__(self) -> str:
        rows = [
            ("simulated", f"{self.kind}, t = 0 .. {self.t[-1]:.6g} s, {self.t.size} samples"),
            ("peak |e|", f"{self.peak_error:.6g} at t = {self.peak_time:.6g} s"),
            ("RMS e", f"{self.rms_error:.6g}"),
            ("final e", f"{self.final_error:.6g}"),
            ("RMS u", f"{float(np.sqrt(np.mean(self.u**2))):.6g}"),
            ("loop", ("stable" if self.spectral_abscissa < 0 else "UNSTABLE")
             + f" (max Re pole {self.spectral_abscissa:.4g} rad/s)"),
        ]
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _count(name: str, value: int, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _generator(seed: int | np.random.Generator) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(
            f"seed must be an int or a numpy.random.Generator, got {seed!r}; "
            "unseeded noise is not reproducible"
        )
    return np.random.default_rng(int(seed))


def band_limited_noise(
    rms: float, samples: int, seed: int | np.random.Generator
) -> NDArray[np.float64]:
    """Independent Gaussian samples of standard deviation ``rms`` (white noise samples).

    Held for one sample time each, they are band-limited white noise: flat power
    spectral density rms^2 * Ts up to about 1 / (2 Ts) Hz, RMS ``rms``.

    Parameters
    ----------
    rms : float
        Standard deviation (> 0).
    samples : int
        Number of samples (>= 1).
    seed : int or numpy.random.Generator
        Seed of a new ``numpy.random.default_rng`` or a generator to draw from.

    Returns
    -------
    ndarray

    Raises
    ------
    ValueError
        For a non-positive RMS, a bad sample count or seed.

    Examples
    --------
    >>> band_limited_noise(0.1, 3, seed=1).round(6).tolist()
    [0.034558, 0.082162, 0.033044]
    """
    level = _positive("rms", rms)
    count = _count("samples", samples, 1)
    return level * _generator(seed).standard_normal(count)


def _discretise(a: NDArray, b: NDArray, step: float) -> tuple[NDArray, NDArray]:
    """Exact zero-order-hold discretisation: expm of [[A, B], [0, 0]] h.

    The block is balanced first, M = T M_b T^-1 with T diagonal (powers of two), and
    expm(M) = T expm(M_b) T^-1: an interconnection with widely different feedthroughs
    can have ||A h|| near 1e16 while its balanced form has ~1e2 (measured on a DOB loop
    with an H-infinity Q), and scaling-and-squaring on the raw matrix then returned a
    Phi with spectral radius above 1 for a stable loop.
    """
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a * step
    block[:n, n:] = b * step
    balanced, (scale, _) = scipy.linalg.matrix_balance(block, permute=False, separate=True)
    exponential = scale[:, None] * scipy.linalg.expm(balanced) / scale[None, :]
    return exponential[:n, :n], exponential[:n, n:]


def simulate(
    loop: SimulatedLoop,
    t: ArrayLike,
    *,
    reference: ArrayLike | None = None,
    disturbance: ArrayLike | None = None,
    noise: ArrayLike | None = None,
    allow_unstable: bool = False,
    kind: str = "custom input",
) -> SimulationResult:
    """Response of the loop, from rest, to inputs held constant between samples.

    Parameters
    ----------
    loop : DobLoop
        The loop (true plant, nominal plant, controller, Q).
    t : array_like
        Uniform sample times starting at 0 (s), at least two.
    reference, disturbance, noise : array_like, optional
        r, d, n at the sample times (one value per sample, held until the next
        sample); omitted inputs are zero.
    allow_unstable : bool, optional
        Simulate an internally unstable loop instead of raising.
    kind : str, optional
        Label stored in the result.

    Returns
    -------
    SimulationResult

    Raises
    ------
    UnstableLoopError
        If the loop is not internally stable and ``allow_unstable`` is False.
    ValueError
        If the time grid is not uniform from 0, or an input has the wrong length
        or non-finite values.

    See Also
    --------
    simulate_step_disturbance, simulate_sensor_noise : the paper's two experiments.

    Notes
    -----
    x_{k+1} = Phi x_k + Gamma w_k with Phi = e^{A h}, Gamma = int_0^h e^{A s} ds B
    (exact for piecewise-constant w), outputs z_k = C x_k + D w_k.
    """
    times = np.array(t, dtype=float, copy=True).reshape(-1)
    if times.size < 2 or not np.all(np.isfinite(times)) or times[0] != 0.0:
        raise ValueError("t must hold at least two finite sample times starting at 0")
    step = float(times[1])
    if not step > 0 or not np.allclose(np.diff(times), step, rtol=1e-9, atol=0.0):
        raise ValueError(f"t must be uniformly spaced and increasing, got first step {step!r}")
    inputs = np.zeros((times.size, len(LOOP_INPUTS)))
    for column, (name, values) in enumerate(
        (("reference", reference), ("disturbance", disturbance), ("noise", noise))
    ):
        if values is None:
            continue
        array = np.asarray(values, dtype=float).reshape(-1)
        if array.size != times.size or not np.all(np.isfinite(array)):
            raise ValueError(
                f"{name} must have one finite value per sample ({times.size}), got "
                f"{array.size} values"
            )
        inputs[:, column] = array
    stability = loop.stability()
    if not stability.stable and not allow_unstable:
        raise UnstableLoopError(
            f"the loop is not internally stable (pole with real part "
            f"{stability.spectral_abscissa:.6g} rad/s): its response grows without bound; "
            "pass allow_unstable=True to simulate it anyway"
        )
    real = loop.realization
    phi, gamma = _discretise(real.a, real.b, step)
    state = np.zeros(real.n_states)
    states = np.empty((times.size, real.n_states))
    for index in range(times.size):
        states[index] = state
        state = phi @ state + gamma @ inputs[index]
    outputs = states @ real.c.T + inputs @ real.d.T
    error = inputs[:, 0] - outputs[:, 0]
    peak = int(np.argmax(np.abs(error)))
    return SimulationResult(
        kind=kind, t=_frozen(times), y=_frozen(outputs[:, 0]), u=_frozen(outputs[:, 1]),
        d_hat=_frozen(outputs[:, 2]), reference=_frozen(inputs[:, 0]),
        disturbance=_frozen(inputs[:, 1]), noise=_frozen(inputs[:, 2]),
        peak_error=float(abs(error[peak])), peak_time=float(times[peak]),
        rms_error=float(np.sqrt(np.mean(error**2))),
        spectral_abscissa=stability.spectral_abscissa,
    )


def simulate_step_disturbance(
    loop: SimulatedLoop,
    duration: float,
    *,
    amplitude: float = 1.0,
    points: int = DEFAULT_POINTS,
    allow_unstable: bool = False,
) -> SimulationResult:
    """Response to a step input disturbance d(t) = amplitude, t >= 0 (r = n = 0).

    Parameters
    ----------
    loop : DobLoop
        The loop.
    duration : float
        Simulated time (s), > 0.
    amplitude : float, optional
        Step height (finite, nonzero).
    points : int, optional
        Number of uniform samples on [0, duration] (>= 2).
    allow_unstable : bool, optional
        Simulate an internally unstable loop instead of raising.

    Returns
    -------
    SimulationResult
        y is Pn S d for P = Pn, (17)-(18); e = -y.

    Raises
    ------
    UnstableLoopError
        For an unstable loop unless ``allow_unstable``.
    ValueError
        For a non-positive duration, a zero or non-finite amplitude, or points < 2.

    See Also
    --------
    simulate_sensor_noise : the noise experiment of (17).
    simulate : any inputs.

    Notes
    -----
    With q >= 0 (Q(0) = 1) the DOB makes S(0) Pn(0) = 0 for plants of type <= 1 and a
    controller without integrator, so the steady-state error vanishes; without the
    DOB it is Pn(0) / (1 + L(0)) times the step (for Pn = 1/(J s), C = Kp: 1/Kp).

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> from qconvex import DobLoop
    >>> loop = DobLoop(1 / s, control.tf(2.0, 1), 1 / (0.1 * s + 1))
    >>> result = simulate_step_disturbance(loop, 10.0)
    >>> abs(result.final_error) < 1e-8, round(result.peak_error, 4)
    (True, 0.0669)
    """
    span = _positive("duration", duration)
    if isinstance(amplitude, bool) or not isinstance(amplitude, numbers.Real) \
            or not math.isfinite(amplitude) or amplitude == 0:
        raise ValueError(f"amplitude must be a finite nonzero number, got {amplitude!r}")
    count = _count("points", points, 2)
    times = np.linspace(0.0, span, count)
    return simulate(loop, times, disturbance=np.full(count, float(amplitude)),
                    allow_unstable=allow_unstable, kind="step disturbance")


def simulate_sensor_noise(
    loop: SimulatedLoop,
    duration: float,
    *,
    rms: float,
    sample_time: float,
    seed: int | np.random.Generator,
    steps_per_sample: int = DEFAULT_STEPS_PER_SAMPLE,
    allow_unstable: bool = False,
) -> SimulationResult:
    """Response to band-limited white sensor noise n (r = d = 0).

    Parameters
    ----------
    loop : DobLoop
        The loop.
    duration : float
        Simulated time (s), at least one sample time; the run covers
        round(duration / sample_time) noise samples.
    rms : float
        RMS (standard deviation) of the noise samples, > 0.
    sample_time : float
        Ts (s): the noise is a new independent Gaussian sample every Ts, held in
        between (flat spectrum up to about 1 / (2 Ts) Hz).
    seed : int or numpy.random.Generator
        Seed for ``numpy.random.default_rng``, or a generator; required, so that
        every run is reproducible.
    steps_per_sample : int, optional
        Output samples per noise sample (>= 1).
    allow_unstable : bool, optional
        Simulate an internally unstable loop instead of raising.

    Returns
    -------
    SimulationResult
        y is the true plant output, -T n for P = Pn (13), (17); e = -y.

    Raises
    ------
    UnstableLoopError
        For an unstable loop unless ``allow_unstable``.
    ValueError
        For non-positive rms, sample_time or duration, duration < sample_time, a
        bad ``steps_per_sample`` or seed.

    See Also
    --------
    simulate_step_disturbance : the disturbance experiment of (17).
    band_limited_noise : the noise samples.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> from qconvex import DobLoop
    >>> loop = DobLoop(1 / s, control.tf(2.0, 1), 1 / (0.1 * s + 1))
    >>> a = simulate_sensor_noise(loop, 1.0, rms=0.01, sample_time=1e-3, seed=7)
    >>> b = simulate_sensor_noise(loop, 1.0, rms=0.01, sample_time=1e-3, seed=7)
    >>> a.rms_error == b.rms_error
    True
    """
    span = _positive("duration", duration)
    period = _positive("sample_time", sample_time)
    substeps = _count("steps_per_sample", steps_per_sample, 1)
    if period > span:
        raise ValueError(f"duration {span!r} s is shorter than one sample_time {period!r} s")
    samples = round(span / period)
    values = band_limited_noise(rms, samples, seed)
    held = np.repeat(values, substeps)
    times = np.arange(held.size) * (period / substeps)
    return simulate(loop, times, noise=held, allow_unstable=allow_unstable, kind="sensor noise")

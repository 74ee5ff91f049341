"""The feedback loop with a disturbance observer: paper Section 2 without an optimiser.

The loop of the paper's Fig. 1 (survey ``001``, section 1, for the structure):

    y_m   = y + n                        measured output (n: sensor noise)
    y     = P (u + d)                    true plant P, input disturbance d
    d_hat = Q (Pn^-1 y_m - u)            the DOB, nominal plant Pn, Q-filter Q
    u     = C (r - y_m) - d_hat          outer controller C

With L = Pn C and P = Pn the loop has

    S  = (1 - Q) / (1 + L)               sensitivity, (18)
    T  = (L + Q) / (1 + L)               complementary sensitivity, (13)
    T0 = L / (1 + L)                     the same loop without DOB (section 2.3)

and (17): y = T0 r + Pn S d - T n (the sign of the noise term is the paper's
convention for xi).  For a multiplicative uncertainty P = Pn (1 + Delta) with
|Delta(jw)| <= |W_T(jw)| (11), (15), the loop is robustly stable when it is
internally stable and ||W_T T||_inf < 1, (14)/(16).  Section 2.3 replaces (16) by
the inner-loop bounds (23)-(25) through

    E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,   |W_TD^-1(jw)| < E(w),      (23)

and (19) by (28) through |W_SD / (1 + L)| < |W_C| (27).

What this module provides
-------------------------
* :class:`DobLoop`: the interconnection above in state space (so that internal
  stability is the eigenvalues of the closed-loop A), with ``poles()``,
  ``stability()``, ``is_stable()``, ``state_space()`` and the simulations of
  :mod:`qconvex.simulation`; :func:`loop_stability` for a given true plant.
* :func:`loop_sensitivity`, :func:`loop_complementary_sensitivity`: S (18) and T (13)
  as well-conditioned python-control state-space models;
  :func:`loop_frequency_response`: L, S, T at given frequencies, exactly;
  :func:`loop_peaks`: ||S||_inf and ||T||_inf on continuous frequency.
* :func:`robust_stability_norm`: ||W_T T||_inf (16) and ||W_T T0||_inf on continuous
  frequency, after checking internal stability.
* :func:`inner_loop_bound`: E(w) of (23); :func:`check_robustness_weight` and
  :func:`check_performance_weight`: the conditions of (23) and (27) on a grid.

Numerical choices
-----------------
* 1 - Q is always formed from the coefficients as (N - M) / N
  (:meth:`FilterCoefficients.sensitivity_realization`), never as 1 - M/N.
* Plants and controllers are realised as cascades of first- and second-order
  sections from their poles and zeros (:func:`qconvex.realization.zpk_cascade`), so
  modes from 1 to 1e5 rad/s do not meet in one companion matrix; Q is realised in
  its own scaled variable.  T is realised directly as y_L + Q e (e the loop error),
  not as 1 - S, so its feedthrough is an exact zero when L and Q are strictly proper.
* The DOB is realised as the two filters an implementation uses, Q acting on u and
  Q Pn^-1 acting on y_m.  Pn^-1 Q must be proper (relative degree of Q >= that of
  Pn) and, because the zeros of Pn are poles of Q Pn^-1, Pn must be minimum phase.
  The pair duplicates the poles of Q: for P = Pn the closed-loop poles are the
  roots of N (twice: once as loop poles, once as the modes the two filters cancel),
  the zeros of Pn and the roots of 1 + L.

References
----------
R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing Closed
Robust Stability", Section 2, equations (11)-(28)
(``shared/seeds/000_48af9a1c3d18e8cc.txt``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from . import polynomial
from .errors import InvalidStructureError, InvalidWeightError, QconvexError
from .norms import hinf_norm
from .qfilter import FilterCoefficients, as_filter_coefficients
from .realization import Realization, series, zpk_cascade
from .weights import (
    STABILITY_MARGIN,
    RationalWeight,
    validate_frequencies,
    validate_weight,
)

if TYPE_CHECKING:  # pragma: no cover
    from .simulation import SimulationResult

__all__ = [
    "DobLoop",
    "LoopStability",
    "LoopFrequencyResponse",
    "LoopPeaks",
    "RobustStability",
    "BoundCheck",
    "UnstableLoopError",
    "loop_stability",
    "loop_sensitivity",
    "loop_complementary_sensitivity",
    "loop_frequency_response",
    "loop_peaks",
    "robust_stability_norm",
    "inner_loop_bound",
    "check_robustness_weight",
    "check_performance_weight",
    "LOOP_INPUTS",
    "LOOP_OUTPUTS",
]

#: External inputs of :meth:`DobLoop.state_space`: reference, input disturbance,
#: sensor noise.
LOOP_INPUTS: tuple[str, ...] = ("r", "d", "n")
#: Outputs of :meth:`DobLoop.state_space`: true plant output, plant input (control
#: signal), disturbance estimate.
LOOP_OUTPUTS: tuple[str, ...] = ("y", "u", "d_hat")

#: An algebraic loop (feedthrough around a feedback path) is rejected as ill-posed
#: when the matrix I - D K that resolves it has a condition number above this.
ALGEBRAIC_LOOP_CONDITION = 1e12
#: Markov parameters that the relative degree says are zero must be below this
#: relative size (|C A^i B| <= tol ||C A^i|| ||B||) before they are dropped.
MARKOV_TOLERANCE = 1e-9


class UnstableLoopError(QconvexError, ValueError):
    """The loop with DOB is not internally stable where stability is required."""


# ---------------------------------------------------------------------------
# SISO systems known by their poles and zeros
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Factors:
    """A proper SISO rational system gain * prod(s - z) / prod(s - p)."""

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    role: str

    @property
    def relative_degree(self) -> int:
        return int(self.poles.size - self.zeros.size)

    def response(self, omega: NDArray[np.float64]) -> NDArray[np.complex128]:
        """Value at s = j omega from the factors (no polynomial is expanded)."""
        s = 1j * np.asarray(omega, dtype=float)
        value = np.full(s.shape, self.gain, dtype=complex)
        # Alternate zeros and poles so that partial products stay near |value|.
        for index in range(max(self.zeros.size, self.poles.size)):
            if index < self.zeros.size:
                value = value * (s - self.zeros[index])
            if index < self.poles.size:
                value = value / (s - self.poles[index])
        return value

    def realization(self) -> Realization:
        """Cascade of balanced first/second-order sections (in s, rad/s)."""
        return zpk_cascade(self.zeros, self.poles, self.gain)


def _roots(coefficients: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Roots of an ascending polynomial: exact zeros at s = 0, the rest scaled.

    The variable is scaled by the geometric mean of the root magnitudes before
    ``numpy.roots``, as :meth:`FilterCoefficients.poles` does.
    """
    j0 = polynomial.origin_multiplicity(coefficients)
    reduced = polynomial.trim(coefficients[j0:])
    degree = reduced.size - 1
    if degree == 0:
        return np.zeros(j0, dtype=complex)
    scale = float((abs(reduced[0]) / abs(reduced[-1])) ** (1.0 / degree))
    roots = np.roots(polynomial.scale_variable(reduced, scale)[::-1]) * scale
    return np.concatenate([np.zeros(j0, dtype=complex), roots.astype(complex)])


def _factors(system: object, role: str) -> _Factors:
    """Validate a SISO, continuous-time, proper python-control system; factor it.

    Raises
    ------
    InvalidStructureError
        If the object is not a SISO continuous-time TransferFunction/StateSpace with
        finite coefficients, is zero, or is improper.
    """
    if not isinstance(system, (control.TransferFunction, control.StateSpace)):
        raise InvalidStructureError(
            f"{role} must be a python-control TransferFunction or StateSpace, got "
            f"{type(system).__name__}; build one with control.tf(...) or control.ss(...)"
        )
    if system.ninputs != 1 or system.noutputs != 1:
        raise InvalidStructureError(
            f"{role} must be SISO, got {system.noutputs} outputs x {system.ninputs} inputs"
        )
    if not system.isctime():
        raise InvalidStructureError(f"{role} must be continuous time (dt = 0), got dt = {system.dt}")
    transfer = control.tf(system)
    numerator = polynomial.from_descending(transfer.num[0][0])
    denominator = polynomial.from_descending(transfer.den[0][0])
    for name, coefficients in (("numerator", numerator), ("denominator", denominator)):
        if not np.all(np.isfinite(coefficients)):
            raise InvalidStructureError(f"{role} has non-finite {name} coefficients {coefficients}")
    if not np.any(numerator):
        raise InvalidStructureError(f"{role} is identically zero")
    if not np.any(denominator):
        raise InvalidStructureError(f"{role} has a zero denominator")
    # Cancel exact common factors s^j (a user's s/(s^2 + s) is 1/(s + 1)).
    cancelled = min(polynomial.origin_multiplicity(numerator),
                    polynomial.origin_multiplicity(denominator))
    numerator, denominator = numerator[cancelled:], denominator[cancelled:]
    if numerator.size > denominator.size:
        raise InvalidStructureError(
            f"{role} is improper: numerator degree {numerator.size - 1} > denominator "
            f"degree {denominator.size - 1}; add poles above the band (for example a "
            "filtered derivative kd s / (s / wf + 1))"
        )
    return _Factors(
        zeros=_roots(numerator), poles=_roots(denominator),
        gain=float(numerator[-1] / denominator[-1]), role=role,
    )


def _readonly(values: ArrayLike, dtype: type = float) -> NDArray:
    """A read-only copy, so that frozen results hold frozen arrays."""
    array = np.array(values, dtype=dtype, copy=True)
    array.setflags(write=False)
    return array


def _scaled(real: Realization, w0: float) -> Realization:
    """Realisation in s (rad/s) of a realisation given in s' = s / w0."""
    return Realization(real.a * w0, real.b * w0, real.c, real.d)


def _unscaled(real: Realization, w0: float) -> Realization:
    """Realisation in s' = s / w0 of a realisation given in s."""
    return Realization(real.a / w0, real.b / w0, real.c, real.d)


def _unstable(poles: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Poles that count as unstable: Re(p) >= -STABILITY_MARGIN |p| (so s = 0 counts)."""
    return poles.real >= -STABILITY_MARGIN * np.abs(poles)


# ---------------------------------------------------------------------------
# The interconnection in state space
# ---------------------------------------------------------------------------


def _interconnect(
    blocks: list[Realization],
    connection: NDArray[np.float64],
    external: NDArray[np.float64],
    output_blocks: NDArray[np.float64],
    output_external: NDArray[np.float64],
) -> Realization:
    """Close SISO blocks o_i = G_i v_i with v = K o + H w; outputs z = E o + F w.

    Notes
    -----
    With the blocks stacked, x' = A x + B v and o = C x + D v.  Substituting v gives
    (I - D K) o = C x + D H w, solved once (the algebraic loops through
    feedthrough terms; balanced first, see the code); then A_cl = A + B K Co,
    B_cl = B (K Do + H) with o = Co x + Do w.
    """
    a = scipy.linalg.block_diag(*[block.a for block in blocks])
    b = scipy.linalg.block_diag(*[block.b for block in blocks])
    c = scipy.linalg.block_diag(*[block.c for block in blocks])
    d = scipy.linalg.block_diag(*[block.d for block in blocks])
    n_states = sum(block.n_states for block in blocks)
    a = a.reshape(n_states, n_states)
    b = b.reshape(n_states, len(blocks))
    c = c.reshape(len(blocks), n_states)
    resolve = np.eye(len(blocks)) - d @ connection
    # Judge and solve I - D K after a diagonal similarity T^-1 (I - D K) T (exact
    # powers of two): the feedthroughs of C and Q Pn^-1 can differ by many decades
    # (measured: 4e3 and 3e9 with a fast Q), which makes the raw condition number
    # huge for a unit triangular, perfectly well-posed loop.
    balanced, (scale, _) = scipy.linalg.matrix_balance(resolve, permute=False, separate=True)
    condition = np.linalg.cond(balanced)
    if not condition < ALGEBRAIC_LOOP_CONDITION:
        raise InvalidStructureError(
            "the loop is not well posed: the feedthrough terms of the plant, controller "
            f"and Q-filter form an algebraic loop with condition number {condition:.3g} "
            "(for example 1 + L(inf) = 0); make the plant or the controller strictly proper"
        )
    column = scale[:, None]
    c_out = column * np.linalg.solve(balanced, c / column)
    d_out = column * np.linalg.solve(balanced, d @ external / column)
    a_cl = a + b @ connection @ c_out
    b_cl = b @ (connection @ d_out + external)
    c_cl = output_blocks @ c_out
    d_cl = output_blocks @ d_out + output_external
    return Realization(a_cl, b_cl, c_cl, d_cl)


@dataclass(frozen=True, repr=False)
class LoopStability:
    """Internal stability of the loop: the eigenvalues of its closed-loop A.

    Attributes
    ----------
    poles : ndarray of complex
        Eigenvalues of the closed-loop A matrix (rad/s), largest real part first.
    spectral_abscissa : float
        max Re(poles) (rad/s); -inf for a loop without states.
    stable : bool
        True when every pole has Re(p) < -STABILITY_MARGIN |p|.
    unstable_poles : ndarray of complex
        The poles that fail that test.
    with_observer : bool
        True for the loop with DOB, False for the loop without it.

    Notes
    -----
    The arrays are read-only copies.  A pole of Q appears twice (Q and Q Pn^-1 are
    realised apart, see :class:`DobLoop`); such a double pole is computed to about
    sqrt(machine epsilon) relative accuracy, which never decides stability unless Q
    itself is nearly marginal.
    """

    poles: NDArray[np.complex128]
    spectral_abscissa: float
    stable: bool
    unstable_poles: NDArray[np.complex128]
    with_observer: bool

    def __bool__(self) -> bool:
        return self.stable

    def __repr__(self) -> str:
        return (f"LoopStability(stable={self.stable}, "
                f"spectral_abscissa={self.spectral_abscissa:.6g}, poles={self.poles.size})")

    def __str__(self) -> str:
        what = "loop with DOB" if self.with_observer else "loop without DOB"
        verdict = "internally stable" if self.stable else (
            f"NOT internally stable ({self.unstable_poles.size} pole(s) with Re >= 0)")
        lines = [
            f"{what}: {verdict}",
            f"  closed-loop poles   {self.poles.size}",
            f"  max Re(pole)        {self.spectral_abscissa:.6g} rad/s",
        ]
        if self.unstable_poles.size:
            shown = ", ".join(f"{p:.4g}" for p in self.unstable_poles[:4])
            lines.append(f"  unstable poles      {shown}")
        return "\n".join(lines)


@dataclass(frozen=True, repr=False)
class DobLoop:
    """The feedback loop with disturbance observer of the paper's Fig. 1.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn.  SISO, continuous time, proper and minimum phase (its zeros become poles
        of Q Pn^-1).
    controller : control.TransferFunction or control.StateSpace
        The outer controller C; proper.
    q_filter : control.TransferFunction, FilterCoefficients or None
        Q = M / N with relative degree >= that of Pn (Pn^-1 Q proper).  None gives
        the loop without DOB (d_hat = 0).
    plant : control.TransferFunction or control.StateSpace, optional
        The true plant P; proper, any zeros and poles.  Default: P = Pn.

    Every system is factored into poles, zeros and gain from its transfer function
    (a StateSpace is converted by ``control.tf`` first); give high-order plants as
    transfer functions, e.g. from ``control.zpk``, to keep their factors.

    Attributes
    ----------
    realization : Realization
        The closed loop in state space: inputs :data:`LOOP_INPUTS` (r, d, n), outputs
        :data:`LOOP_OUTPUTS` (y, u, d_hat), time in seconds.

    Raises
    ------
    InvalidStructureError
        If a system is not SISO continuous-time proper, Pn is not minimum phase, the
        relative degree of Q is below that of Pn, or the loop is ill-posed.

    Notes
    -----
    The loop equations are y = P (u + d), d_hat = Q Pn^-1 (y + n) - Q u and
    u = C (r - y - n) - d_hat.  The blocks P, C, Q and Q Pn^-1 are realised apart
    (cascades of sections; Q in its scaled variable) and connected in state space.
    Eliminating the signals, the closed-loop characteristic polynomial is

        N_Q * [ (N - M) Dp Dc Nn + Np Nc N Nn + Np Dc M Dn ],

    with P = Np/Dp, Pn = Nn/Dn, C = Nc/Dc, Q = M/N; the leading N_Q = N is the pair
    of DOB filters cancelling each other's poles.  For P = Pn the bracket is
    Nn N (Dn Dc + Nn Nc): Q's poles, Pn's zeros and the outer loop's poles.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> loop = DobLoop(1 / (0.01 * s), control.tf(2.0, 1), 1 / (0.05 * s + 1))
    >>> loop.is_stable()
    True
    >>> sorted(round(float(p.real), 3) for p in loop.poles())
    [-200.0, -20.0, -20.0]
    """

    nominal_plant: object
    controller: object
    q_filter: object | None
    plant: object | None = None
    realization: Realization = field(init=False, compare=False)
    _nominal: _Factors = field(init=False, compare=False)
    _controller: _Factors = field(init=False, compare=False)
    _plant: _Factors = field(init=False, compare=False)
    _filter: FilterCoefficients | None = field(init=False, compare=False)

    def __post_init__(self) -> None:
        nominal = _factors(self.nominal_plant, "nominal_plant Pn")
        controller = _factors(self.controller, "controller C")
        plant = nominal if self.plant is None else _factors(self.plant, "plant P")
        coefficients = None
        if self.q_filter is not None:
            coefficients = as_filter_coefficients(self.q_filter)
            _check_observer(nominal, coefficients)
        object.__setattr__(self, "_nominal", nominal)
        object.__setattr__(self, "_controller", controller)
        object.__setattr__(self, "_plant", plant)
        object.__setattr__(self, "_filter", coefficients)
        object.__setattr__(self, "realization", self._interconnection())

    # -- structure ---------------------------------------------------------

    @property
    def has_observer(self) -> bool:
        """True when the loop has a DOB (``q_filter`` is not None)."""
        return self._filter is not None

    @property
    def filter_coefficients(self) -> FilterCoefficients | None:
        """Q as :class:`FilterCoefficients` (None without DOB)."""
        return self._filter

    def with_plant(self, plant: object) -> "DobLoop":
        """The same Pn, C and Q around another true plant P.

        Parameters
        ----------
        plant : control.TransferFunction or control.StateSpace
            The true plant P; proper, any zeros and poles.
        """
        return replace(self, plant=plant)

    def without_observer(self) -> "DobLoop":
        """The same loop with the DOB removed (d_hat = 0): the loop of T0, S0."""
        return replace(self, q_filter=None)

    def _q_blocks(self) -> tuple[Realization, Realization]:
        """Realisations (in s) of Q and of Q Pn^-1."""
        coefficients = self._filter
        assert coefficients is not None
        w0 = coefficients.frequency_scale
        q_block = _scaled(coefficients.q_realization(w0), w0)
        nominal = self._nominal
        inverse = _Factors(
            zeros=np.concatenate([_roots(coefficients.numerator), nominal.poles]),
            poles=np.concatenate([coefficients.poles(), nominal.zeros]),
            gain=float(coefficients.numerator[-1] / coefficients.denominator[-1] / nominal.gain),
            role="Q Pn^-1",
        )
        return q_block, inverse.realization()

    def _interconnection(self) -> Realization:
        # Block outputs o = [y (P), u_c (C), f (Q Pn^-1), g (Q)]; inputs w = [r, d, n].
        # Block inputs: v_P = u + d, v_C = r - y - n, v_F = y + n, v_Q = u, where
        # u = u_c - d_hat and d_hat = f - g.
        blocks = [self._plant.realization(), self._controller.realization()]
        if self._filter is None:
            connection = np.array([[0.0, 1.0], [-1.0, 0.0]])
            external = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, -1.0]])
            outputs = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
        else:
            blocks.extend(reversed(self._q_blocks()))
            connection = np.array([
                [0.0, 1.0, -1.0, 1.0],
                [-1.0, 0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, -1.0, 1.0],
            ])
            external = np.array([
                [0.0, 1.0, 0.0],
                [1.0, 0.0, -1.0],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 0.0],
            ])
            outputs = np.array([
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, -1.0, 1.0],
                [0.0, 0.0, 1.0, -1.0],
            ])
        return _interconnect(blocks, connection, external, outputs, np.zeros((3, 3)))

    # -- stability ---------------------------------------------------------

    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of the closed-loop A (rad/s), largest real part first."""
        values = np.linalg.eigvals(self.realization.a).astype(complex)
        return values[np.argsort(-values.real, kind="stable")]

    def stability(self) -> LoopStability:
        """Internal stability of the loop around the true plant.

        Returns
        -------
        LoopStability
            Poles, max real part and the verdict (Re(p) < -STABILITY_MARGIN |p| for
            every pole).
        """
        poles = self.poles()
        unstable = _unstable(poles)
        abscissa = float(poles.real.max()) if poles.size else -math.inf
        return LoopStability(
            poles=_readonly(poles, complex), spectral_abscissa=abscissa,
            stable=not bool(unstable.any()), unstable_poles=_readonly(poles[unstable], complex),
            with_observer=self.has_observer,
        )

    def is_stable(self) -> bool:
        """True when the loop is internally stable (see :meth:`stability`)."""
        return self.stability().stable

    def state_space(self) -> control.StateSpace:
        """The closed loop as a python-control StateSpace (inputs r, d, n; outputs y, u, d_hat)."""
        real = self.realization
        return control.ss(real.a, real.b, real.c, real.d,
                          inputs=list(LOOP_INPUTS), outputs=list(LOOP_OUTPUTS))

    # -- time domain (see qconvex.simulation) ------------------------------

    def simulate_step_disturbance(self, duration: float, **options: Any) -> "SimulationResult":
        """Response to a step input disturbance d; see :func:`qconvex.simulation.simulate_step_disturbance`.

        Parameters
        ----------
        duration : float
            Simulated time (s).
        **options
            The keyword arguments of :func:`qconvex.simulation.simulate_step_disturbance`.
        """
        from .simulation import simulate_step_disturbance

        return simulate_step_disturbance(self, duration, **options)

    def simulate_sensor_noise(self, duration: float, **options: Any) -> "SimulationResult":
        """Response to band-limited white sensor noise; see :func:`qconvex.simulation.simulate_sensor_noise`.

        Parameters
        ----------
        duration : float
            Simulated time (s).
        **options
            The keyword arguments of :func:`qconvex.simulation.simulate_sensor_noise`.
        """
        from .simulation import simulate_sensor_noise

        return simulate_sensor_noise(self, duration, **options)

    def __repr__(self) -> str:
        return (f"DobLoop(observer={self.has_observer}, true_plant_is_nominal={self.plant is None}, "
                f"states={self.realization.n_states})")

    def __str__(self) -> str:
        filter_text = "none" if self._filter is None else (
            f"n={self._filter.order}, k={self._filter.relative_degree}, "
            f"q={self._filter.internal_model_order}")
        lines = [
            "DobLoop",
            f"  nominal plant Pn    relative degree {self._nominal.relative_degree}, "
            f"{self._nominal.poles.size} poles",
            f"  controller C        relative degree {self._controller.relative_degree}",
            f"  Q-filter            {filter_text}",
            f"  true plant P        {'= Pn' if self.plant is None else f'{self._plant.poles.size} poles'}",
            f"  closed-loop states  {self.realization.n_states}",
        ]
        return "\n".join(lines) + "\n" + "\n".join("  " + line for line in str(self.stability()).splitlines())


def _check_observer(nominal: _Factors, coefficients: FilterCoefficients) -> None:
    """Pn^-1 Q proper and Pn minimum phase, or raise naming the degrees/zero."""
    k, r = coefficients.relative_degree, nominal.relative_degree
    if k < r:
        raise InvalidStructureError(
            f"Pn^-1 Q is improper: Q has relative degree k={k} but Pn has relative "
            f"degree {r}; the DOB needs a Q-filter with relative degree >= {r}"
        )
    bad = nominal.zeros[_unstable(nominal.zeros)]
    if bad.size:
        raise InvalidStructureError(
            f"nominal_plant Pn is not minimum phase: zero at {bad[0]:.6g} (Re >= 0); the "
            "zeros of Pn are poles of Q Pn^-1, so the DOB would be unstable.  Use a "
            "minimum-phase nominal model (move or drop the zero)"
        )


def loop_stability(
    nominal_plant: object,
    controller: object,
    q_filter: object | None,
    plant: object | None = None,
) -> LoopStability:
    """Internal stability of the loop with DOB around a given true plant.

    Parameters
    ----------
    nominal_plant, controller, q_filter, plant
        As for :class:`DobLoop` (``plant=None``: the nominal plant).

    Returns
    -------
    LoopStability
        The closed-loop poles (eigenvalues of the interconnection's A), the largest
        real part and the verdict.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    Notes
    -----
    Internal stability of the state-space interconnection is the paper's
    precondition for (14): the small-gain test ||W_T T||_inf < 1 only speaks about
    perturbations of an internally stable loop.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> result = loop_stability(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1),
    ...                         plant=(1 - 0.25 * s) / (s * (1 + 0.25 * s)))
    >>> result.stable
    False
    """
    return DobLoop(nominal_plant, controller, q_filter, plant).stability()


# ---------------------------------------------------------------------------
# S, T and T0 in state space
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _OuterLoop:
    """1/(1 + L) in state space: x' = A x + B w, e = Ce x + De w, y_L = Cy x + Dy w."""

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c_error: NDArray[np.float64]
    d_error: float
    c_output: NDArray[np.float64]
    d_output: float


def _outer_loop(loop: DobLoop) -> _OuterLoop:
    """The unity-feedback loop e = w - L e around L = Pn C (P = Pn)."""
    open_loop = series([loop._controller.realization(), loop._nominal.realization()])
    feedthrough = float(open_loop.d[0, 0])
    # 1 + L(inf) != 0: DobLoop's interconnection has already checked well-posedness
    # (for P = Pn its algebraic loop is singular exactly when 1 + L(inf) = 0).
    inverse = 1.0 / (1.0 + feedthrough)
    c_error = -open_loop.c * inverse
    return _OuterLoop(
        a=open_loop.a + open_loop.b @ c_error,
        b=open_loop.b * inverse,
        c_error=c_error,
        d_error=inverse,
        c_output=open_loop.c * inverse,
        d_output=feedthrough * inverse,
    )


def _sensitivity_realization(loop: DobLoop) -> Realization:
    """S = (1 - Q) / (1 + L) in s; (1 - Q) = (N - M) / N from the coefficients."""
    outer = _outer_loop(loop)
    error = Realization(outer.a, outer.b, outer.c_error, np.array([[outer.d_error]]))
    coefficients = loop._filter
    if coefficients is None:
        return error
    w0 = coefficients.frequency_scale
    return series([error, _scaled(coefficients.sensitivity_realization(w0, 0), w0)])


def _complementary_realization(loop: DobLoop, without_observer: bool = False) -> Realization:
    """T = y_L + Q e = (L + Q) / (1 + L) in s (T0 = y_L without the DOB)."""
    outer = _outer_loop(loop)
    coefficients = None if without_observer else loop._filter
    if coefficients is None:
        return Realization(outer.a, outer.b, outer.c_output, np.array([[outer.d_output]]))
    w0 = coefficients.frequency_scale
    q_block = _scaled(coefficients.q_realization(w0), w0)
    n1, n2 = outer.a.shape[0], q_block.n_states
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = outer.a
    a[n1:, :n1] = q_block.b @ outer.c_error
    a[n1:, n1:] = q_block.a
    b = np.vstack([outer.b, q_block.b * outer.d_error])
    c = np.hstack([outer.c_output + q_block.d @ outer.c_error, q_block.c])
    d = np.array([[outer.d_output + float(q_block.d[0, 0]) * outer.d_error]])
    return Realization(a, b, c, d)


def _to_state_space(real: Realization) -> control.StateSpace:
    return control.ss(real.a, real.b, real.c, real.d)


def loop_sensitivity(nominal_plant: object, controller: object, q_filter: object | None) -> control.StateSpace:
    """The sensitivity S = (1 - Q) / (1 + Pn C) of the loop with DOB, (18).

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper, minimum phase).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    q_filter : control.TransferFunction, FilterCoefficients or None
        Q; None gives S0 = 1 / (1 + L), the loop without DOB.

    Returns
    -------
    control.StateSpace
        A realisation of S: the loop 1 / (1 + L) (cascades of sections of Pn and C)
        in series with 1 - Q = (N - M) / N realised from the coefficients.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    Notes
    -----
    (18): S = S_DOB / (1 + L), S_DOB = 1 - Q; by (17) it is the transfer function
    from the input disturbance d to y divided by Pn.  For Q in Omega(n, k, q), S has
    a zero of order q + 1 (plus the integrators of L) at s = 0.  A state-space
    model computes those zeros by cancellation, so its values are accurate relative
    to the loop's O(1) values (about 1e-16 absolute), not relative to a tiny |S|
    near s = 0; :func:`loop_frequency_response` evaluates S from the factors and
    (N - M) / N with full relative accuracy there.  Norms (peaks) are unaffected.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> S = loop_sensitivity(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> round(float(abs(S(10j))), 6)  # closed form 0.1 s^2 / ((0.1 s + 1)(s + 1))
    0.703598
    """
    loop = DobLoop(nominal_plant, controller, q_filter)
    return _to_state_space(_sensitivity_realization(loop))


def loop_complementary_sensitivity(
    nominal_plant: object, controller: object, q_filter: object | None
) -> control.StateSpace:
    """The complementary sensitivity T = (Pn C + Q) / (1 + Pn C) of the loop with DOB, (13).

    Parameters
    ----------
    nominal_plant, controller, q_filter
        As :func:`loop_sensitivity`; ``q_filter=None`` gives T0 = L / (1 + L).

    Returns
    -------
    control.StateSpace
        A realisation of T with the states of 1 / (1 + L) and of Q, output y_L + Q e
        (e the loop error), so S + T = 1 holds without forming T as 1 - S.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    Notes
    -----
    (13): T = (L + T_DOB) / (1 + L), T_DOB = Q.  It is the map from the output of
    Delta to its input in Fig. 2, hence the robust-stability test (14)/(16), and
    by (17) the map from sensor noise to the output.

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> T = loop_complementary_sensitivity(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> S = loop_sensitivity(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> bool(abs(S(3j) + T(3j) - 1) < 1e-12)
    True
    """
    loop = DobLoop(nominal_plant, controller, q_filter)
    return _to_state_space(_complementary_realization(loop))


@dataclass(frozen=True, repr=False)
class LoopFrequencyResponse:
    """L, S, T and T0 of the nominal loop at given frequencies.

    Attributes
    ----------
    omega : ndarray
        Frequencies (rad/s).
    loop_gain : ndarray of complex
        L(jw) = Pn(jw) C(jw).
    sensitivity : ndarray of complex
        S(jw) of (18), with 1 - Q from (N - M) / N.
    complementary_sensitivity : ndarray of complex
        T(jw) of (13).
    outer_complementary_sensitivity : ndarray of complex
        T0(jw) = L / (1 + L) (the loop without DOB).

    Notes
    -----
    The arrays are read-only copies.
    """

    omega: NDArray[np.float64]
    loop_gain: NDArray[np.complex128]
    sensitivity: NDArray[np.complex128]
    complementary_sensitivity: NDArray[np.complex128]
    outer_complementary_sensitivity: NDArray[np.complex128]

    def __repr__(self) -> str:
        return f"LoopFrequencyResponse({self.omega.size} frequencies)"

    def __str__(self) -> str:
        peak_s = int(np.argmax(np.abs(self.sensitivity)))
        peak_t = int(np.argmax(np.abs(self.complementary_sensitivity)))
        return "\n".join([
            f"loop frequency response on {self.omega.size} frequencies "
            f"({self.omega[0]:.4g} .. {self.omega[-1]:.4g} rad/s)",
            f"  max |S|   {abs(self.sensitivity[peak_s]):.6g} at {self.omega[peak_s]:.6g} rad/s (grid)",
            f"  max |T|   {abs(self.complementary_sensitivity[peak_t]):.6g} at "
            f"{self.omega[peak_t]:.6g} rad/s (grid)",
        ])


def loop_frequency_response(
    nominal_plant: object, controller: object, q_filter: object | None, omega: ArrayLike
) -> LoopFrequencyResponse:
    """L, S (18), T (13) and T0 of the nominal loop at the given frequencies.

    Parameters
    ----------
    nominal_plant, controller, q_filter
        As :func:`loop_sensitivity` (``q_filter=None``: S = S0 and T = T0).
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    LoopFrequencyResponse

    Raises
    ------
    InvalidGridError
        If ``omega`` is not a valid grid.
    InvalidStructureError
        As :class:`DobLoop`.

    Notes
    -----
    Evaluated from the factors (poles, zeros) of Pn and C and from the coefficients
    of Q: S = S_Q / (1 + L) with S_Q = (N - M)(jw) / N(jw), T = (L + Q) / (1 + L).
    """
    grid = validate_frequencies(omega, "omega")
    loop = DobLoop(nominal_plant, controller, q_filter)
    return _responses(loop, grid)


def _loop_gain(nominal: _Factors, controller: _Factors, omega: NDArray[np.float64]) -> NDArray[np.complex128]:
    return nominal.response(omega) * controller.response(omega)


def _responses(loop: DobLoop, omega: NDArray[np.float64]) -> LoopFrequencyResponse:
    gain = _loop_gain(loop._nominal, loop._controller, omega)
    one_plus = 1.0 + gain
    t0 = gain / one_plus
    coefficients = loop._filter
    if coefficients is None:
        s, t = 1.0 / one_plus, t0
    else:
        s = coefficients.sensitivity_response(omega) / one_plus
        t = (gain + coefficients.response(omega)) / one_plus
    return LoopFrequencyResponse(
        _readonly(omega), _readonly(gain, complex), _readonly(s, complex),
        _readonly(t, complex), _readonly(t0, complex),
    )


@dataclass(frozen=True, repr=False)
class LoopPeaks:
    """||S||_inf and ||T||_inf of the nominal loop, on continuous frequency.

    Attributes
    ----------
    sensitivity_peak : float
        ||S||_inf, S of (18) (S0 = 1/(1 + L) without DOB); ``inf`` for a loop that
        is not internally stable.
    sensitivity_peak_frequency : float or None
        Where it peaks (rad/s; inf: the limit at infinite frequency).
    complementary_peak : float
        ||T||_inf, T of (13) (T0 without DOB); ``inf`` for an unstable loop.
    complementary_peak_frequency : float or None
        Where it peaks (rad/s).
    internally_stable : bool
        The nominal loop (P = Pn) is internally stable.
    message : str
        Why the peaks are missing.
    """

    sensitivity_peak: float
    sensitivity_peak_frequency: float | None
    complementary_peak: float
    complementary_peak_frequency: float | None
    internally_stable: bool
    message: str = ""

    def __repr__(self) -> str:
        return (f"LoopPeaks(sensitivity_peak={self.sensitivity_peak:.6g}, "
                f"complementary_peak={self.complementary_peak:.6g})")

    def __str__(self) -> str:
        rows = [
            ("||S||_inf (18)", f"{self.sensitivity_peak:.6g}" + _at(self.sensitivity_peak_frequency)),
            ("||T||_inf (13)", f"{self.complementary_peak:.6g}" + _at(self.complementary_peak_frequency)),
            ("internally stable", str(self.internally_stable)),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def loop_peaks(nominal_plant: object, controller: object, q_filter: object | None) -> LoopPeaks:
    """The peaks ||S||_inf and ||T||_inf of the nominal loop with DOB.

    Parameters
    ----------
    nominal_plant, controller, q_filter
        As :func:`loop_sensitivity` (``q_filter=None``: S0 and T0).

    Returns
    -------
    LoopPeaks
        Norms by the Hamiltonian method (SLICOT AB13DD) on the realisations of
        :func:`loop_sensitivity` and :func:`loop_complementary_sensitivity`, after
        checking internal stability.

    Raises
    ------
    InvalidStructureError
        As :class:`DobLoop`.

    Notes
    -----
    ||S||_inf is the usual robustness/waterbed figure of the loop (its inverse is the
    distance of the loop's Nyquist plot from -1 when Q = 0); ||T||_inf bounds the
    noise amplification of (17).

    Examples
    --------
    >>> import control
    >>> s = control.tf('s')
    >>> peaks = loop_peaks(1 / s, control.tf(1.0, 1), 1 / (0.1 * s + 1))
    >>> round(peaks.sensitivity_peak, 6), round(peaks.complementary_peak, 6)
    (1.0, 1.060222)
    """
    loop = DobLoop(nominal_plant, controller, q_filter)
    stability = loop.stability()
    if not stability.stable:
        return LoopPeaks(
            math.inf, None, math.inf, None, False,
            message=(f"the loop is not internally stable (pole with real part "
                     f"{stability.spectral_abscissa:.6g} rad/s): no peak is meaningful"),
        )
    w0 = _loop_scale(loop)
    sensitivity = hinf_norm(_unscaled(_sensitivity_realization(loop), w0))
    complementary = hinf_norm(_unscaled(_complementary_realization(loop), w0))
    return LoopPeaks(
        sensitivity.value, sensitivity.peak_frequency * w0,
        complementary.value, complementary.peak_frequency * w0, True,
    )


# ---------------------------------------------------------------------------
# Robust stability (14)/(16) and its precondition
# ---------------------------------------------------------------------------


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
            ("||W_T T||_inf  (16)", f"{self.norm:.6g}" + _at(self.peak_frequency)),
            ("robustly stable", str(self.robustly_stable)),
            ("internally stable", f"{self.internally_stable} (max Re pole {self.spectral_abscissa:.4g} rad/s)"),
            ("||W_T T0||_inf (2.3)", f"{self.nominal_norm:.6g}" + _at(self.nominal_peak_frequency)),
            ("precondition < 1", str(self.precondition_holds)),
        ]
        if self.message:
            rows.append(("note", self.message))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def _at(frequency: float | None) -> str:
    if frequency is None:
        return ""
    return " at infinity" if math.isinf(frequency) else f" at {frequency:.6g} rad/s"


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
    scaled = _times_binomial(_unscaled(real, w0), excess, relative_degree)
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


def _loop_scale(loop: DobLoop) -> float:
    """A frequency (rad/s) where the loop's dynamics sit, for scaling realisations."""
    if loop._filter is not None:
        return loop._filter.frequency_scale
    values = np.abs(np.concatenate([loop._nominal.poles, loop._nominal.zeros,
                                    loop._controller.poles, loop._controller.zeros]))
    values = values[values > 0]
    return float(np.exp(np.mean(np.log(values)))) if values.size else 1.0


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
    loop_degree = loop._nominal.relative_degree + loop._controller.relative_degree
    degree = loop_degree if loop._filter is None else min(loop_degree, loop._filter.relative_degree)
    excess = max(weight.excess, 0)
    if excess > degree:
        raise InvalidWeightError(
            f"uncertainty_weight W_T grows like s^{excess} but T = (L + Q)/(1 + L) has "
            f"relative degree {degree} (L: {loop_degree}"
            + ("" if loop._filter is None else f", Q: {loop._filter.relative_degree}")
            + "): W_T T is improper and ||W_T T||_inf is infinite; use a proper W_T "
            "(add poles above the band)"
        )
    w0 = _loop_scale(loop)
    notes: list[str] = []
    nominal_norm, nominal_peak = math.inf, None
    if outer_stable:
        nominal_norm, nominal_peak = _weighted_norm(
            weight, _complementary_realization(loop, without_observer=True), loop_degree, w0)
    else:
        notes.append("the loop without DOB is unstable: ||W_T T0||_inf is not defined")
    norm, peak = math.inf, None
    if stability.stable:
        norm, peak = _weighted_norm(weight, _complementary_realization(loop), degree, w0)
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


# ---------------------------------------------------------------------------
# The derived inner-loop weights (23), (27) on a grid
# ---------------------------------------------------------------------------


def inner_loop_bound(
    nominal_plant: object, controller: object, uncertainty_weight: object, omega: ArrayLike
) -> NDArray[np.float64]:
    """E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)| of (23), vectorised.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    uncertainty_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_T of (15) (frequency data: ``omega`` must be its data frequencies).
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    ndarray
        E at each frequency; ``inf`` where W_T(jw) = 0.  E > 0 everywhere is
        equivalent to |W_T T0| < 1 (section 2.3).

    Raises
    ------
    InvalidGridError
        If ``omega`` is not a valid grid, or not the data frequencies of a
        frequency-data W_T.
    InvalidStructureError, InvalidWeightError
        For inadmissible systems or weight.

    Notes
    -----
    Evaluated as E = (1 + 2 Re L + |L|^2 (1 - |W_T|^2)) / (|W_T| (|1 + L| + |W_T| |L|)),
    the same number as (23) without the cancellation of |1 + L| / |W_T| - |L| where
    |L| is large (low frequency with integrators in L).

    Examples
    --------
    >>> import control, numpy as np
    >>> s = control.tf('s')
    >>> E = inner_loop_bound(1 / s, control.tf(1.0, 1), 0.5 + 0 * s, [1.0])
    >>> bool(abs(E[0] - (2 * np.sqrt(2) - 1)) < 1e-12)
    True
    """
    grid = validate_frequencies(omega, "omega")
    nominal = _factors(nominal_plant, "nominal_plant Pn")
    control_factors = _factors(controller, "controller C")
    weight = validate_weight(uncertainty_weight, "uncertainty_weight W_T",
                             allow_integrators=False, allow_improper=True)
    gain = _loop_gain(nominal, control_factors, grid)
    magnitude = np.abs(weight.response(grid))
    absolute = np.abs(gain)
    numerator = 1.0 + 2.0 * gain.real + absolute**2 * (1.0 - magnitude**2)
    denominator = magnitude * (np.abs(1.0 + gain) + magnitude * absolute)
    bound = np.full(grid.shape, math.inf)
    nonzero = magnitude > 0.0
    bound[nonzero] = numerator[nonzero] / denominator[nonzero]
    return bound


@dataclass(frozen=True, repr=False)
class BoundCheck:
    """A frequency-wise condition |required(jw)| < limit(w) checked on a grid.

    Attributes
    ----------
    equation : str
        The paper's equation, e.g. "(23)".
    statement : str
        The condition in words, e.g. "|W_TD^-1(jw)| < E(w)".
    omega : ndarray
        The grid (rad/s).
    required : ndarray
        The left-hand side at each frequency.
    limit : ndarray
        The right-hand side at each frequency.
    ratio : ndarray
        required / limit (inf where limit <= 0 and required > 0).
    holds : bool
        max(ratio) < 1: the condition holds at every grid frequency.
    worst_ratio : float
        max(ratio).
    worst_frequency : float
        Where it occurs (rad/s).

    Notes
    -----
    A grid check only: between grid points the condition is not verified.  The
    continuous-frequency fit of derived weights is a separate step.  The arrays are
    read-only copies.
    """

    equation: str
    statement: str
    omega: NDArray[np.float64]
    required: NDArray[np.float64]
    limit: NDArray[np.float64]
    ratio: NDArray[np.float64]
    holds: bool
    worst_ratio: float
    worst_frequency: float

    def __bool__(self) -> bool:
        return self.holds

    def __repr__(self) -> str:
        return (f"BoundCheck({self.equation}, holds={self.holds}, "
                f"worst_ratio={self.worst_ratio:.6g})")

    def __str__(self) -> str:
        margin = -20.0 * math.log10(self.worst_ratio) if 0 < self.worst_ratio < math.inf else (
            math.inf if self.worst_ratio == 0 else -math.inf)
        return "\n".join([
            f"{self.equation} {self.statement}: {'holds' if self.holds else 'FAILS'} on "
            f"{self.omega.size} grid frequencies ({self.omega[0]:.4g} .. {self.omega[-1]:.4g} rad/s)",
            f"  worst ratio   {self.worst_ratio:.6g} at {self.worst_frequency:.6g} rad/s "
            f"(margin {margin:.3g} dB)",
            "  grid check only: not verified between grid points",
        ])


def _bound_check(
    equation: str, statement: str, omega: NDArray[np.float64],
    required: NDArray[np.float64], limit: NDArray[np.float64],
) -> BoundCheck:
    ratio = np.full(omega.shape, math.inf)
    positive = limit > 0.0
    with np.errstate(over="ignore"):
        ratio[positive] = required[positive] / limit[positive]
    ratio[~positive & (required == 0.0)] = 0.0
    index = int(np.argmax(ratio))
    worst = float(ratio[index])
    return BoundCheck(
        equation=equation, statement=statement, omega=_readonly(omega),
        required=_readonly(required), limit=_readonly(limit), ratio=_readonly(ratio),
        holds=bool(worst < 1.0), worst_ratio=worst, worst_frequency=float(omega[index]),
    )


def check_robustness_weight(
    nominal_plant: object,
    controller: object,
    uncertainty_weight: object,
    robustness_weight: object,
    omega: ArrayLike,
) -> BoundCheck:
    """Check |W_TD^-1(jw)| < E(w) of (23) on a frequency grid.

    Parameters
    ----------
    nominal_plant, controller, uncertainty_weight
        As :func:`inner_loop_bound`.
    robustness_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_TD, the robustness weight of problem (29) (may be improper).
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    BoundCheck
        ``required`` = |W_TD^-1|, ``limit`` = E.

    Raises
    ------
    InvalidGridError, InvalidStructureError, InvalidWeightError
        As :func:`inner_loop_bound`, or for an inadmissible W_TD.

    Notes
    -----
    (23) with (22): if |W_TD^-1| < E then every Q with ||W_TD Q||_inf < 1 (25)
    satisfies (21), hence the closed-loop test (16).  Checked at the grid
    frequencies only.

    Examples
    --------
    >>> import control, numpy as np
    >>> s = control.tf('s')
    >>> check = check_robustness_weight(1 / s, control.tf(1.0, 1), 0.1 * (s + 1),
    ...                                 0.2 * (s + 1), np.logspace(-2, 3, 200))
    >>> check.holds
    True
    """
    grid = validate_frequencies(omega, "omega")
    bound = inner_loop_bound(nominal_plant, controller, uncertainty_weight, grid)
    weight = validate_weight(robustness_weight, "robustness_weight W_TD",
                             allow_integrators=False, allow_improper=True)
    magnitude = np.abs(weight.response(grid))
    required = np.full(grid.shape, math.inf)
    nonzero = magnitude > 0.0
    required[nonzero] = 1.0 / magnitude[nonzero]
    return _bound_check("(23)", "|W_TD^-1(jw)| < E(w)", grid, required, bound)


def check_performance_weight(
    nominal_plant: object,
    controller: object,
    sensitivity_weight: object,
    performance_weight: object,
    omega: ArrayLike,
) -> BoundCheck:
    """Check |W_SD(jw) / (1 + L(jw))| < |W_C(jw)| of (27) on a frequency grid.

    Parameters
    ----------
    nominal_plant : control.TransferFunction or control.StateSpace
        Pn (proper).
    controller : control.TransferFunction or control.StateSpace
        C (proper).
    sensitivity_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_SD of (19); integrators allowed.
    performance_weight : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        W_C of (28)/(29); integrators allowed.
    omega : array_like
        Positive, strictly increasing frequencies (rad/s).

    Returns
    -------
    BoundCheck
        ``required`` = |W_SD / (1 + L)|, ``limit`` = |W_C|.

    Raises
    ------
    InvalidGridError, InvalidStructureError, InvalidWeightError
        For an invalid grid, systems or weights.

    Notes
    -----
    (27) makes (28), ||gamma W_C (1 - Q)||_inf < 1, sufficient for (19)/(26).
    Checked at the grid frequencies only.

    Examples
    --------
    >>> import control, numpy as np
    >>> s = control.tf('s')
    >>> check = check_performance_weight(1 / s, control.tf(1.0, 1), 1 / s, 1 / s,
    ...                                  np.logspace(-2, 2, 100))
    >>> check.holds, round(check.worst_ratio, 6)
    (True, 0.99995)
    """
    grid = validate_frequencies(omega, "omega")
    nominal = _factors(nominal_plant, "nominal_plant Pn")
    control_factors = _factors(controller, "controller C")
    sensitivity = validate_weight(sensitivity_weight, "sensitivity_weight W_SD",
                                  allow_integrators=True, allow_improper=False)
    performance = validate_weight(performance_weight, "performance_weight W_C",
                                  allow_integrators=True, allow_improper=False)
    gain = _loop_gain(nominal, control_factors, grid)
    required = np.abs(sensitivity.response(grid) / (1.0 + gain))
    limit = np.abs(performance.response(grid))
    return _bound_check("(27)", "|W_SD(jw) / (1 + L(jw))| < |W_C(jw)|", grid, required, limit)

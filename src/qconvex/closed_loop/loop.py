"""The feedback loop with a disturbance observer: :class:`DobLoop` and its stability.

The loop of the paper's Fig. 1:

    y_m   = y + n                        measured output (n: sensor noise)
    y     = P (u + d)                    true plant P, input disturbance d
    d_hat = Q (Pn^-1 y_m - u)            the DOB, nominal plant Pn, Q-filter Q
    u     = C (r - y_m) - d_hat          outer controller C

:class:`DobLoop` realises it in state space (the blocks apart, connected by
:func:`~qconvex.closed_loop.interconnection.interconnect`), so that internal
stability is the eigenvalues of the closed-loop A; :func:`loop_stability` gives the
verdict for a given true plant.  The DOB is realised as the two filters an
implementation uses, Q acting on u and Q Pn^-1 acting on y_m: Pn^-1 Q must be
proper (relative degree of Q >= that of Pn) and, because the zeros of Pn are poles of
Q Pn^-1, Pn must be minimum phase.  The pair duplicates the poles of Q: for P = Pn
the closed-loop poles are the roots of N (twice), the zeros of Pn and the roots of
1 + L.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.1, Fig. 1 and equations (11)-(14).

See Also
--------
qconvex.closed_loop.responses : S, T and T0 of this loop.
qconvex.closed_loop.simulation : its time responses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidStructureError
from ..qfilter import FilterCoefficients, as_filter_coefficients
from ..realization import Realization
from .factors import Factors, OuterLoop, factors, readonly, roots, scaled, unstable
from .interconnection import LOOP_INPUTS, LOOP_OUTPUTS, LoopStability, interconnect
from .simulation import SimulationResult, simulate_sensor_noise, simulate_step_disturbance

__all__ = ["DobLoop", "loop_stability", "check_observer"]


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
    _nominal: Factors = field(init=False, compare=False)
    _controller: Factors = field(init=False, compare=False)
    _plant: Factors = field(init=False, compare=False)
    _filter: FilterCoefficients | None = field(init=False, compare=False)
    _outer: OuterLoop = field(init=False, compare=False)

    def __post_init__(self) -> None:
        nominal = factors(self.nominal_plant, "nominal_plant Pn")
        controller = factors(self.controller, "controller C")
        plant = nominal if self.plant is None else factors(self.plant, "plant P")
        coefficients = None
        if self.q_filter is not None:
            coefficients = as_filter_coefficients(self.q_filter)
            check_observer(nominal, coefficients)
        object.__setattr__(self, "_nominal", nominal)
        object.__setattr__(self, "_controller", controller)
        object.__setattr__(self, "_plant", plant)
        object.__setattr__(self, "_filter", coefficients)
        object.__setattr__(self, "_outer", OuterLoop(nominal, controller))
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

    @property
    def outer_loop(self) -> OuterLoop:
        """L = Pn C, the loop without DOB, by its factors (:class:`OuterLoop`)."""
        return self._outer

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
        q_block = scaled(coefficients.q_realization(w0), w0)
        nominal = self._nominal
        inverse = Factors(
            zeros=np.concatenate([roots(coefficients.numerator), nominal.poles]),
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
        return interconnect(blocks, connection, external, outputs, np.zeros((3, 3)))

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
        failing = unstable(poles)
        abscissa = float(poles.real.max()) if poles.size else -math.inf
        return LoopStability(
            poles=readonly(poles, complex), spectral_abscissa=abscissa,
            stable=not bool(failing.any()), unstable_poles=readonly(poles[failing], complex),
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

    # -- time domain (see qconvex.closed_loop.simulation) ------------------

    def simulate_step_disturbance(self, duration: float, **options: Any) -> SimulationResult:
        """Response to a step input disturbance d; see :func:`qconvex.closed_loop.simulation.simulate_step_disturbance`.

        Parameters
        ----------
        duration : float
            Simulated time (s).
        **options
            The keyword arguments of :func:`qconvex.closed_loop.simulation.simulate_step_disturbance`.
        """
        return simulate_step_disturbance(self, duration, **options)

    def simulate_sensor_noise(self, duration: float, **options: Any) -> SimulationResult:
        """Response to band-limited white sensor noise; see :func:`qconvex.closed_loop.simulation.simulate_sensor_noise`.

        Parameters
        ----------
        duration : float
            Simulated time (s).
        **options
            The keyword arguments of :func:`qconvex.closed_loop.simulation.simulate_sensor_noise`.
        """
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


def check_observer(nominal: Factors, coefficients: FilterCoefficients) -> None:
    """Pn^-1 Q proper and Pn minimum phase, or raise naming the degrees/zero."""
    k, r = coefficients.relative_degree, nominal.relative_degree
    if k < r:
        raise InvalidStructureError(
            f"Pn^-1 Q is improper: Q has relative degree k={k} but Pn has relative "
            f"degree {r}; the DOB needs a Q-filter with relative degree >= {r}"
        )
    bad = nominal.zeros[unstable(nominal.zeros)]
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

    See Also
    --------
    robust_stability_norm : the small-gain test (16) on the stable loop.
    qconvex.closed_loop.check_plant_family : stability against each real plant.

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

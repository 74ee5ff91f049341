"""The generalised plant of the pseudo-loop problem (6), in Youla form.

With a stable pseudo plant P~ every stabilising pseudo controller is
K~ = Y (1 - P~ Y)^-1 with Y stable, and (4) becomes Q = P~ Y.  Problem (6) at a
fixed gamma is then the standard problem

    || [ gamma W_C,lambda (1 - P~ Y) ;  W_TD P~ Y ;  eps Y ] ||_inf < 1,   Y stable,

with exogenous input w, control u = Y w, and measurement y = w.  Its generalised
plant (states of P~ and W_TD P~, then those of W_C,lambda) is

    x' = A x + B1 w + B2 u,
    z  = [gamma W_C,lambda (w - P~ u);  W_TD P~ u;  eps u] = C1 x + D11 w + D12 u,
    y  = w,

and v = P~ u = Cv x + Dv u is the filter output (Q = v / w in closed loop).  This is
the paper's plant of (6) with the pseudo error w - P~ u replaced by w as the
measurement; since P~ is stable both describe the same closed loops, and with y = w
the Y-Riccati equation has the solution 0, so the X-Riccati equation alone decides
(see :mod:`qconvex.hinf.riccati`).

Numerical choices (measured in ``benchmarks/hinf_table.py`` and the tests):

* everything is realised in s' = s / w0 (w0 = the problem's frequency scale), each
  weight as a cascade of first- and second-order sections;
* the integrators of W_C are regularised as in (8): 1/s -> 1/(s + lambda);
* [P~; W_TD P~] is realised jointly and made minimal (SLICOT TB01PD), so the
  shared poles of P~ appear once;
* at each gamma the triple (A, [B1 B2], [C1; Cv]) is balanced by a diagonal
  similarity (SLICOT TB01ID), on top of the symplectic balancing of the Hamiltonian
  pencil in :mod:`qconvex.hinf.riccati`.  Measured on the two-inertia joint
  (``benchmarks/hinf_table.py``, section C; the model with the 0.2 ms delay and
  W_TD improper by k): with neither, the Riccati boundary came out at 0.090
  instead of 1496.9 (q = 1) and 2.80 instead of 30562 (q = 2), with inconsistent
  verdicts below it; with the pencil balancing alone at 1232 and 6225 (consistent
  but wrong); with TB01ID, with or without the pencil balancing, the verdicts and
  the filters were right down to lambda = 1e-7 times the lowest corner frequency.
  (On the earlier, delay-free model the pencil balancing alone gave the right
  verdicts but filters with a complex gain for q >= 1.)
* a stacked problem with a constant part c in the robustness row, W_B Q + c (the
  closed-loop problem (20): c = W_T T0, see :mod:`qconvex.problem`), gets c as one
  more block driven by w: the second output is W_B P~ u + c w, so D11 = [gamma
  W_A(inf); c(inf); 0] and the states of c follow those of W_A.  Everything else,
  the Riccati test, the candidates and the certified bound, is unchanged: (20) is a
  model-matching problem like (29);
* D12 = [0; (W_TD P~)(inf); eps] must have full rank (SLICOT's assumption (A2)).
  When W_TD P~ is strictly proper a control-effort row eps u is added: it is the
  weight eps |P~^-1| on |Q| (since u = Y w = (Q / P~) w), negligible below its
  corner frequency w_eps where eps |P~^-1(j w_eps)| reaches |W_TD|.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, equation (6).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, the Youla parametrisation and the generalised plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import slycot
from numpy.typing import NDArray

from ..errors import InvalidStructureError, InvalidWeightError, SolverError
from ..problem import StackedProblem
from ..realization import Realization, stack_outputs, zpk_cascade
from ..weights import RationalWeight
from .pseudo_plant import PseudoPlant

__all__ = ["PlantMatrices", "GeneralizedPlant", "build_generalized_plant", "rational_weights"]

#: TB01ID's bound on the norm reduction per iteration (SLICOT's own default).
_BALANCING_MAX_REDUCTION = 10.0


@dataclass(frozen=True)
class PlantMatrices:
    """The generalised plant at one gamma, in s' and balanced coordinates.

    Attributes
    ----------
    a, b1, b2, c1, d11, d12, cv, dv : ndarray
        x' = a x + b1 w + b2 u,  z = c1 x + d11 w + d12 u,  v = cv x + dv u.
    gamma : float
        The performance scaling of the first output row.
    frequency_scale : float
        w0 (rad/s) of s' = s / w0.
    """

    a: NDArray[np.float64]
    b1: NDArray[np.float64]
    b2: NDArray[np.float64]
    c1: NDArray[np.float64]
    d11: NDArray[np.float64]
    d12: NDArray[np.float64]
    cv: NDArray[np.float64]
    dv: float
    gamma: float
    frequency_scale: float

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.a.shape[0])


@dataclass(frozen=True)
class GeneralizedPlant:
    """The gamma-independent parts of the generalised plant of (6), in s' = s / w0.

    Attributes
    ----------
    a, b1, b2 : ndarray
        State matrices (unbalanced).
    c_performance, d_performance : ndarray
        Row of W_C,lambda (w - P~ u) for gamma = 1: output matrix (1, n) and
        feedthrough (1, 2) from [w, u].
    c_other, d_other : ndarray
        Rows W_TD P~ u (+ c w) and eps u: output matrix (r, n) and feedthrough from
        u (r, 1).
    cv : ndarray
        Output matrix of v = P~ u.
    dv : float
        P~(inf).
    frequency_scale : float
        w0 (rad/s) of s' = s / w0.
    regularisation : float or None
        lambda of (8) used for the integrators of W_C (None without integrators).
    control_effort : float
        eps of the control-effort row (0: no such row).
    pseudo_plant : PseudoPlant
        P~.
    offset_feedthrough : float
        c(inf), the feedthrough from w to the robustness row (0 without an offset c).
    """

    a: NDArray[np.float64]
    b1: NDArray[np.float64]
    b2: NDArray[np.float64]
    c_performance: NDArray[np.float64]
    d_performance: NDArray[np.float64]
    c_other: NDArray[np.float64]
    d_other: NDArray[np.float64]
    cv: NDArray[np.float64]
    dv: float
    frequency_scale: float
    regularisation: float | None
    control_effort: float
    pseudo_plant: PseudoPlant = field(repr=False)
    offset_feedthrough: float = 0.0

    @property
    def n_states(self) -> int:
        """Number of states of the generalised plant."""
        return int(self.a.shape[0])

    def matrices(self, gamma: float) -> PlantMatrices:
        """The plant with performance scaling ``gamma``, balanced by TB01ID.

        Notes
        -----
        The diagonal similarity x = T x_b changes neither the closed loops nor the
        Riccati verdict; it makes the Hamiltonian pencil well scaled.  It depends
        on gamma, so it is recomputed at every gamma.
        """
        c1 = np.vstack([gamma * self.c_performance, self.c_other])
        d11 = np.concatenate([[gamma * self.d_performance[0, 0]], np.zeros(self.c_other.shape[0])])
        d11[1] = self.offset_feedthrough
        d12 = np.concatenate([[gamma * self.d_performance[0, 1]], self.d_other[:, 0]])
        a, b1, b2, cv = self.a, self.b1, self.b2, self.cv
        n = self.n_states
        outputs = np.vstack([c1, cv])
        _, a, b, c, _ = slycot.tb01id(
            n, 2, outputs.shape[0], _BALANCING_MAX_REDUCTION,
            a.copy(), np.hstack([b1, b2]), outputs.copy(), job="A",
        )
        return PlantMatrices(
            a=a, b1=b[:, :1], b2=b[:, 1:2], c1=c[:-1], d11=d11.reshape(-1, 1),
            d12=d12.reshape(-1, 1), cv=c[-1:], dv=self.dv, gamma=float(gamma),
            frequency_scale=self.frequency_scale,
        )


def rational_weights(problem: StackedProblem) -> tuple[RationalWeight, RationalWeight]:
    """The two weights, checked to be rational (the H-infinity route needs states).

    The offset c of the robustness row, when the problem has one, is checked too
    (:func:`rational_offset`).

    Raises
    ------
    InvalidWeightError
        If a weight is frequency-response data.
    """
    performance, robustness = problem.performance, problem.robustness
    offset = problem.robustness_offset
    named = [(performance, problem.WEIGHT_LABELS[0]), (robustness, problem.WEIGHT_LABELS[1])]
    if offset is not None:
        named.append((offset, "the constant part of the robustness row"))
    for weight, name in named:
        if weight.is_frequency_data:
            raise InvalidWeightError(
                f"method 'hinf' needs rational weights, but {name} is frequency-response "
                "data; fit a rational weight (e.g. qconvex.makeweight) or use a gridded method"
            )
    assert isinstance(performance, RationalWeight) and isinstance(robustness, RationalWeight)
    return performance, robustness


def _weight_realization(weight: RationalWeight, w0: float, extra_poles: NDArray,
                        extra_zeros: NDArray, extra_gain: float) -> Realization:
    """Cascade realisation in s' of weight * extra_gain * prod(s - z_x) / prod(s - p_x).

    The weight's integrators are *not* included; the caller passes their
    regularised poles -lambda among ``extra_poles``.
    """
    zeros = np.concatenate([weight.zeros, extra_zeros])
    poles = np.concatenate([weight.poles, extra_poles])
    gain = weight.gain * extra_gain * w0 ** (zeros.size - poles.size)
    return zpk_cascade(zeros / w0, poles / w0, gain)


def _minimal(system: Realization) -> Realization:
    """Minimal realisation of a single-input system (SLICOT TB01PD)."""
    n, p = system.n_states, system.c.shape[0]
    if n == 0:
        return system
    width = max(1, p)
    b = np.zeros((n, width))
    b[:, :1] = system.b
    a_r, b_r, c_r, n_r = slycot.tb01pd(n, 1, p, system.a.copy(), b, system.c.copy(),
                                       job="M", equil="S", tol=0.0)
    return Realization(a_r[:n_r, :n_r].copy(), b_r[:n_r, :1].copy(), c_r[:p, :n_r].copy(),
                       system.d.copy())


def build_generalized_plant(
    problem: StackedProblem,
    pseudo_plant: PseudoPlant,
    frequency_scale: float,
    regularisation: float | None,
    control_effort: float,
    control_weights: tuple[RationalWeight, RationalWeight] | None = None,
) -> GeneralizedPlant:
    """Assemble the generalised plant of (6) (Youla form, see the module notes).

    Parameters
    ----------
    problem : StackedProblem
        Rational weights W_C (integrators allowed) and W_TD (improper by e allowed).
    pseudo_plant : PseudoPlant
        P~ with rel(P~) >= e, so that W_TD P~ is proper.
    frequency_scale : float
        w0 in rad/s.
    regularisation : float or None
        lambda > 0 of (8); required when W_C has integrators.
    control_effort : float
        eps >= 0 of the control-effort row (0 omits the row).
    control_weights : (RationalWeight, RationalWeight), optional
        W_A and W_B on the path of u only, with W_A on that of w unchanged:
        rows gamma (W_A w - W_A' P~ u) and W_B' P~ u + c w.  Used for a relaxation that
        moves a zero at s = 0 common to W_A and W_B (see
        :func:`qconvex.hinf.synthesis.setup_synthesis`); default: W_A and W_B.

    Returns
    -------
    GeneralizedPlant

    Raises
    ------
    InvalidStructureError
        If W_TD P~ is improper, or D12 would be rank deficient (eps = 0 with
        W_TD P~ strictly proper).
    InvalidWeightError
        For frequency-data weights.
    SolverError
        If the plant has no state (constant weights and P~ = 1): no finite optimum.
    """
    performance, robustness = rational_weights(problem)
    w0 = float(frequency_scale)
    kp = pseudo_plant.relative_degree
    if robustness.excess > kp:
        raise InvalidStructureError(
            f"W_TD grows like s^{robustness.excess} but the pseudo plant has relative degree "
            f"{kp}: W_TD P~ is improper; use a pseudo plant of relative degree >= "
            f"{robustness.excess}"
        )
    integrators = performance.integrators
    if integrators and not (regularisation is not None and regularisation > 0):
        raise ValueError(
            f"W_C has {integrators} integrator(s): the H-infinity route needs a regularisation "
            f"lambda > 0 as in (8), got {regularisation!r}"
        )
    lam = float(regularisation) if integrators else 0.0
    control_performance, control_robustness = control_weights or (performance, robustness)
    plant_block = pseudo_plant.realization(w0)
    robust_block = _weight_realization(control_robustness, w0, pseudo_plant.poles,
                                       pseudo_plant.zeros, pseudo_plant.gain)
    joint = _minimal(stack_outputs([plant_block, robust_block]))
    weight_block = _regularised_realization(performance, w0, lam)
    # with a separate W_A' on the path of u, W_A is driven by w alone
    split = control_weights is not None
    control_block = _regularised_realization(control_performance, w0, lam) if split \
        else zpk_cascade(np.zeros(0, dtype=complex), np.zeros(0, dtype=complex), 0.0)
    offset_block = _offset_realization(problem, w0)
    nj, nc, nu, no = (joint.n_states, weight_block.n_states, control_block.n_states,
                      offset_block.n_states)
    n = nj + nc + nu + no
    if n == 0:
        raise SolverError(
            "the generalised plant has no state (constant weights and P~ = 1): problem (29) "
            "has no finite optimum; give W_TD a high-frequency rise or W_C a roll-off"
        )
    cp, dp = joint.c[0:1], float(joint.d[0, 0])
    ct, dt = joint.c[1:2], float(joint.d[1, 0])
    weights, controls = slice(nj, nj + nc), slice(nj + nc, nj + nc + nu)
    offsets = slice(nj + nc + nu, n)
    a = np.zeros((n, n))
    a[:nj, :nj] = joint.a
    a[weights, weights] = weight_block.a
    a[controls, controls] = control_block.a
    a[offsets, offsets] = offset_block.a
    b1 = np.zeros((n, 1))
    b1[weights] = weight_block.b
    b1[offsets] = offset_block.b
    b2 = np.zeros((n, 1))
    b2[:nj] = joint.b
    dc = float(weight_block.d[0, 0])
    if split:
        # gamma (W_A w - W_A' v), v = P~ u = cp x + dp u drives W_A'
        a[controls, :nj] = control_block.b @ cp
        b2[controls] = control_block.b * dp
        du = float(control_block.d[0, 0])
        c_performance = np.hstack([-du * cp, weight_block.c, -control_block.c, np.zeros((1, no))])
        d_performance = np.array([[dc, -du * dp]])
    else:
        # gamma W_A (w - v): one block driven by the pseudo error
        a[weights, :nj] = -weight_block.b @ cp
        b2[weights] = -weight_block.b * dp
        c_performance = np.hstack([-dc * cp, weight_block.c, np.zeros((1, no))])
        d_performance = np.array([[dc, -dc * dp]])
    rows = [np.hstack([ct, np.zeros((1, nc + nu)), offset_block.c])]
    feedthrough = [dt]
    if control_effort > 0.0:
        rows.append(np.zeros((1, n)))
        feedthrough.append(float(control_effort))
    elif dt == 0.0 and dc * dp == 0.0:
        raise InvalidStructureError(
            "D12 is rank deficient: W_TD P~ is strictly proper and control_effort = 0.  Use "
            "control_effort > 0 (the default) or a pseudo plant of relative degree equal to "
            "the excess of W_TD"
        )
    return GeneralizedPlant(
        a=a, b1=b1, b2=b2, c_performance=c_performance, d_performance=d_performance,
        c_other=np.vstack(rows), d_other=np.array(feedthrough).reshape(-1, 1),
        cv=np.hstack([cp, np.zeros((1, nc + nu + no))]), dv=dp, frequency_scale=w0,
        regularisation=lam if integrators else None, control_effort=float(control_effort),
        pseudo_plant=pseudo_plant, offset_feedthrough=float(offset_block.d[0, 0]),
    )


def _regularised_realization(weight: RationalWeight, w0: float, lam: float) -> Realization:
    """Cascade realisation in s' of a weight whose integrators 1/s become 1/(s + lambda) (8)."""
    return _weight_realization(weight, w0, np.full(weight.integrators, -lam, dtype=complex),
                               np.zeros(0, dtype=complex), 1.0)


def _offset_realization(problem: StackedProblem, w0: float) -> Realization:
    """Cascade realisation in s' of the robustness row's constant part c (empty without one).

    Raises
    ------
    InvalidWeightError
        If c is not stable and proper (the closed-loop rows' c = W_T T0 is, when the
        outer loop is stable and W_T proper).
    """
    offset = problem.robustness_offset
    if offset is None:
        return zpk_cascade(np.zeros(0, dtype=complex), np.zeros(0, dtype=complex), 0.0)
    if offset.integrators or offset.excess > 0:
        raise InvalidWeightError(
            f"the constant part c of the robustness row must be stable and proper for the "
            f"H-infinity route (it has {offset.integrators} integrator(s) and grows like "
            f"s^{max(offset.excess, 0)}); use a proper W_T"
        )
    return _weight_realization(offset, w0, np.zeros(0, dtype=complex), np.zeros(0, dtype=complex), 1.0)

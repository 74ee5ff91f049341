"""The Riccati test of the pseudo-loop problem (6) and its controller, in descriptor form.

For the generalised plant of :mod:`qconvex.hinf.generalized_plant` the measurement
is y = w and A is stable, so the controller can rebuild the state exactly and the
problem is a full-information H-infinity problem: one Riccati equation decides.

Notes
-----
With B = [B1 B2], D = [D11 D12], R = D'D - diag(1, 0), S = C1' D, the level-1 problem
is solvable iff (Glover & Doyle 1988; Zhou, Doyle & Glover, Robust and Optimal
Control, ch. 16-17)

1. nabla = R11 - R12 R21 / R22 < 0 (the feedthrough condition), and
2. A'X + XA - (XB + S) R^-1 (B'X + S') + C1'C1 = 0 has a stabilising X >= 0.

X is read off the stable deflating subspace [U1; U2] of the extended Hamiltonian
pencil (the form SciPy's ``solve_continuous_are`` uses, with its symplectic
balancing): X = U2 U1^-1.  Near the optimal gamma U1 becomes singular (X blows up,
one controller pole runs to infinity), which is where the controller built from
X explicitly loses all accuracy.  Here X is never formed:

* X >= 0 iff U1' U2 = U1' X U1 >= 0 (a congruence); its smallest eigenvalue,
  relative to its norm, is the test's ``margin``: it is continuous in gamma and
  crosses zero linearly at the optimum (measured), so the verdict is reliable down
  to a margin of :data:`RICCATI_NOISE`.
* A margin inside the noise band (or a negative one above -:data:`NEAR_KERNEL_BAND`)
  has two causes, told apart by cond(U1).  Near the
  optimum U1 is nearly singular (X blows up; cond(U1) grows like the inverse
  distance to the optimum) and the verdict is left open ("at the boundary").  But
  X >= 0 may also have a *near-kernel*: a state whose cost-to-go is zero to working
  precision, with U1 well conditioned.  This happens when (A, B2, C1, D12) has
  near-invariant zeros, e.g. when W_TD P~ is biproper (no control-effort row) and
  the W_C row is tiny at the zeros of W_TD: measured on the two-inertia joint (W_TD
  improper by k = 2, zeros at -1500 and -2000 rad/s, so P~ has relative degree k and
  no effort row), X has eigenvalues 1e-11, 1e-14 and 1e-17 times ||X|| at every
  gamma up to the optimum (SciPy's ``solve_continuous_are`` agrees), margins of
  +-1e-16 with cond(U1) below 300 for q = 1 and 2, and every gamma was declared
  "at the boundary".  Since X(gamma) is nondecreasing in gamma and X(0) >= 0, the
  stabilising X can stop being positive semidefinite only by blowing up (U1
  singular) - past the optimum its smallest eigenvalue is of the order of -||X||
  (measured: -0.2 to -1) - so where cond(U1) <= :data:`TRUSTED_CONDITION` the
  test forms X = U2 U1^-1 (relative accuracy about cond(U1) x unit roundoff) and
  accepts when lambda_min(X) >= -RICCATI_NOISE cond(U1) ||X||.
* with [w*; u*] = F x, F = G U1^-1, G = -R^-1 (B'U2 + S'U1), completing the square
  gives d/dt(x'Xx) + |z|^2 - |w|^2 = nabla |w - w*|^2 + R22 |u - u* + (R21/R22)(w - w*)|^2,
  so every controller u = u* + (phi - R21/R22)(w - w*) with phi^2 < -nabla / R22
  meets the bound; phi = 0 is the central one.  As x = U1 xi, the closed loop from
  w to v = P~ u is the descriptor system

      U1 xi' = (A U1 + B2 G_x) xi + (B1 + B2 F_w) w,   v = (Cv U1 + Dv G_x) xi + Dv F_w w,

  with G_x = G_u - (phi - R21/R22) G_w and F_w = phi - R21/R22: no inverse of U1.

A feasible verdict also needs the closed loop to be stable: a stabilising X >= 0
makes every controller of the level-1 family stabilising (Zhou, Doyle & Glover,
ch. 16), so finite poles of (A U1 + B2 G_x, U1) in the closed right half-plane
mean that the deflating subspace was computed inaccurately, and the verdict is
"unstable closed loop", not certain.  Measured on a random problem with a control-effort row
of ||D12|| = 3e-9 (Omega(5, 3, 2), gamma near 8e-8): with OpenBLAS's Haswell
kernels the unscaled pencil accepted every gamma from 0.68 to 1.0 times the
optimum with a margin of -3e-16 (a "near-kernel") and closed loops with poles up to
+760; the test with u scaled to ||D12|| = 1 accepted them with stable loops, on
every kernel alike.

The central controller has F_w = -R21/R22 = -(D12'D12)^-1 D12'D11, which is 0 when
D12'D11 = 0: then Y is strictly proper and Q = P~ Y has relative degree rel(P~) + 1.

References
----------
.. [1] K. Glover and J. C. Doyle, "State-space formulae for all stabilizing
   controllers that satisfy an H-infinity-norm bound and relations to risk
   sensitivity", Systems & Control Letters 11 (1988) 167-172.
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, the full-information H-infinity problem and its Riccati equation.
.. [3] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, (6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .generalized_plant import PlantMatrices

__all__ = ["DescriptorFilter", "RiccatiTest", "riccati_test", "RICCATI_NOISE", "NEAR_KERNEL_BAND",
           "TRUSTED_CONDITION", "NONCENTRAL_FRACTION"]

#: Margins (relative smallest eigenvalue of U1'U2) below this are numerical noise:
#: a thousand times the unit roundoff (measured noise at the optimum: 1e-16..1e-14).
RICCATI_NOISE = 1e3 * np.finfo(float).eps
#: Negative margins down to -NEAR_KERNEL_BAND are checked for a near-kernel of X >= 0
#: (forming X where cond(U1) allows) before they count as a rejection, and only a
#: margin below it is a certain one.  Measured on the closed-loop rows of (20) (the
#: two-inertia joint, 16 states): feasible gammas at margins -1.7e-11 .. -3e-15, the
#: first infeasible one at -4.8e-4; sqrt(unit roundoff) lies between by decades.
NEAR_KERNEL_BAND = math.sqrt(np.finfo(float).eps)
#: Largest cond(U1) at which X = U2 U1^-1 is formed to settle a margin inside the
#: noise band: X is then accurate to about sqrt(unit roundoff) relative, far below
#: the O(1) relative negative eigenvalue X has past the optimum.
TRUSTED_CONDITION = 1.0 / math.sqrt(np.finfo(float).eps)
#: phi / sqrt(-nabla / R22) of the non-central controller (any value in (0, 1) meets
#: the bound at the same gamma; one half keeps away from both ends).
NONCENTRAL_FRACTION = 0.5


@dataclass(frozen=True)
class DescriptorFilter:
    """Q = c (s' e - a)^-1 b + d in the scaled variable s' = s / w0.

    Attributes
    ----------
    e, a, b, c : ndarray
        Descriptor matrices (e = U1 is invertible away from the optimum).
    d : float
        Feedthrough.
    frequency_scale : float
        w0 in rad/s.
    """

    e: NDArray[np.float64]
    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c: NDArray[np.float64]
    d: float
    frequency_scale: float

    @property
    def n_states(self) -> int:
        """Number of (descriptor) states."""
        return int(self.a.shape[0])

    def response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """Q(j omega) for omega in rad/s (for checks)."""
        values = []
        for point in np.atleast_1d(np.asarray(omega, dtype=float)) / self.frequency_scale:
            x = np.linalg.solve(1j * point * self.e - self.a, self.b)
            values.append((self.c @ x)[0, 0] + self.d)
        return np.array(values)


@dataclass(frozen=True)
class RiccatiTest:
    """The verdict of the Riccati test at one gamma.

    Attributes
    ----------
    gamma : float
        The performance scaling tested.
    feasible : bool
        True when a controller meeting the level-1 bound exists (margin above noise).
    certain : bool
        Whether the verdict is outside numerical noise (an infeasible verdict with
        ``certain`` is what makes gamma an upper bound).
    reason : str
        "feasible", "feedthrough condition", "imaginary-axis eigenvalues",
        "X not positive semidefinite", "at the boundary", "unstable closed loop" or
        "QZ reordering failed".
    margin : float
        lambda_min(U1'U2) / ||U1'U2|| (nan when the pencil test failed first).  A
        feasible verdict can have a margin inside the noise band when X has a
        near-kernel (see the module notes).
    filter : DescriptorFilter or None
        The closed-loop Q when feasible.
    """

    gamma: float
    feasible: bool
    certain: bool
    reason: str
    margin: float
    filter: DescriptorFilter | None = None


def _failure(gamma: float, reason: str, certain: bool, margin: float = math.nan) -> RiccatiTest:
    return RiccatiTest(gamma, False, certain, reason, margin)


def _stable_subspace(h: NDArray, j: NDArray, n: int, m: int, balance: bool):
    """Balanced, compressed extended pencil; returns (U1, U2, stable count) or None."""
    size = 2 * n + m
    scale = np.ones(size)
    if balance:
        magnitude = np.abs(h) + np.abs(j)
        np.fill_diagonal(magnitude, 0.0)
        _, (scale, _) = scipy.linalg.matrix_balance(magnitude, separate=True, permute=False)
        # Symplectic balancing (Benner): diag(D, D^-1) on the Hamiltonian part keeps the
        # stable subspace Lagrangian; powers of two, so no rounding.
        exponent = np.log2(scale)
        half = np.round((exponent[n:2 * n] - exponent[:n]) / 2.0)
        scale = 2.0 ** np.concatenate([half, -half, exponent[2 * n:]])
        elementwise = scale[:, None] / scale[None, :]
        h, j = h * elementwise, j * elementwise
    # Deflate the m infinite eigenvalues (the R block) by a QR step.
    q, _ = np.linalg.qr(h[:, 2 * n:], mode="complete")
    compressor = q[:, m:].T
    hc, jc = compressor @ h[:, :2 * n], compressor @ j[:, :2 * n]
    try:
        _, _, alpha, beta, _, z = scipy.linalg.ordqz(hc, jc, sort="lhp", output="real",
                                                   check_finite=False)
    except (ValueError, np.linalg.LinAlgError):
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        eigenvalues = alpha / beta
    stable = int(np.sum(np.isfinite(eigenvalues) & (eigenvalues.real < 0.0)))
    undo = 1.0 / scale[:size - m]
    u1 = z[:n, :n] * undo[:n, None]
    u2 = z[n:2 * n, :n] * undo[n:2 * n, None]
    return u1, u2, stable


def _semidefinite_with_near_kernel(u1: NDArray, u2: NDArray) -> bool:
    """Whether X = U2 U1^-1 is accurately formed and positive semidefinite to its accuracy.

    Called only when the margin is inside the noise band: True means that band comes
    from a near-kernel of X >= 0, not from the optimum (see the module notes).
    """
    condition = float(np.linalg.cond(u1))
    if not condition <= TRUSTED_CONDITION:
        return False
    x = np.linalg.solve(u1.T, u2.T).T
    eigenvalues = np.linalg.eigvalsh(0.5 * (x + x.T))
    size = float(np.max(np.abs(eigenvalues)))
    return bool(size > 0.0 and eigenvalues[0] >= -RICCATI_NOISE * condition * size)


def riccati_test(plant: PlantMatrices, central: bool = True, balance: bool = True) -> RiccatiTest:
    """Decide whether the level-1 problem is solvable at ``plant.gamma``; build Q if so.

    Parameters
    ----------
    plant : PlantMatrices
        The generalised plant at one gamma.
    central : bool, optional
        Build the central controller (phi = 0) or the non-central one with
        phi = NONCENTRAL_FRACTION * sqrt(-nabla / R22), whose nonzero feedthrough
        gives Q the relative degree rel(P~) exactly.
    balance : bool, optional
        Symplectic balancing of the pencil (switch off only to measure its effect).

    Returns
    -------
    RiccatiTest
        With ``filter`` set when feasible.

    Notes
    -----
    See the module docstring for the conditions and the descriptor controller.

    The verdict does not depend on the scale of the control input u, but its
    numerics do: R22 = ||D12||^2 enters the pencil next to R11 = |D11|^2 - 1 of order
    one, and a tiny control-effort row or a large W_TD P~(inf) makes the R block
    nearly singular.  Measured on random problems: with ||D12|| = 2.9e-10 (eps of
    the effort row, W_C corners 1.5e-4..15 rad/s) every gamma above 400.75 was
    rejected "with certainty" although verified filters reach 1367; with
    ||D12|| = 2.3e7 the relaxed problem was rejected down to gamma = 5e-32.  So a
    verdict other than "feasible" is checked by a second test with u scaled to
    ||D12|| = 1 (an equivalence transformation of the pencil): the first feasible
    verdict is returned, and a rejection is certain only when both are.  (Scaling
    always is not better: on the two-inertia joint, ||D12|| = 1.1e-3, the scaled
    test sees the near-kernel of X at a margin of 8.7e-14 and turns "feasible" into
    "at the boundary" 6e-5 below the optimum.)
    """
    first = _single_test(plant, central, balance, 1.0)
    sigma = float(np.linalg.norm(plant.d12))
    if first.feasible or not sigma > 0.0 or sigma == 1.0:
        return first
    second = _single_test(plant, central, balance, sigma)
    if second.feasible:
        return second
    if first.certain and not second.certain:
        return second
    return first


def _single_test(plant: PlantMatrices, central: bool, balance: bool, input_scale: float) -> RiccatiTest:
    """One Riccati test with the control input u = u' / input_scale (see riccati_test)."""
    a, b1, c1 = plant.a, plant.b1, plant.c1
    b2, d12, dv = plant.b2 / input_scale, plant.d12 / input_scale, plant.dv / input_scale
    n, m = a.shape[0], 2
    b = np.hstack([b1, b2])
    d = np.hstack([plant.d11, d12])
    r = d.T @ d - np.diag([1.0, 0.0])
    s = c1.T @ d
    if not r[1, 1] > 0.0:
        return _failure(plant.gamma, "D12 rank deficient", True)
    nabla = r[0, 0] - r[0, 1] * r[1, 0] / r[1, 1]
    if not nabla < 0.0:
        return _failure(plant.gamma, "feedthrough condition", True)
    zeros = np.zeros((n, n))
    h = np.block([[a, zeros, b], [-c1.T @ c1, -a.T, -s], [s.T, b.T, r]])
    j = scipy.linalg.block_diag(np.eye(2 * n), np.zeros((m, m)))
    result = _stable_subspace(h, j, n, m, balance)
    if result is None:
        return _failure(plant.gamma, "QZ reordering failed", False)
    u1, u2, stable = result
    if stable != n:
        return _failure(plant.gamma, "imaginary-axis eigenvalues", True)
    product = u1.T @ u2
    product = 0.5 * (product + product.T)
    size = float(np.linalg.norm(product, 2))
    margin = float(np.linalg.eigvalsh(product)[0] / size) if size > 0 else 0.0
    if margin <= -RICCATI_NOISE:
        # past the optimum lambda_min(U1'U2) is of the order of -||U1'U2||; a small
        # negative margin may be a near-kernel of X >= 0 instead (measured: -1.7e-11 on
        # the 16-state closed-loop rows of (20), cond(U1) = 256, X >= 0 to its accuracy)
        near_kernel = margin > -NEAR_KERNEL_BAND and _semidefinite_with_near_kernel(u1, u2)
        if not near_kernel:
            return _failure(plant.gamma, "X not positive semidefinite", margin <= -NEAR_KERNEL_BAND,
                            margin)
    elif margin < RICCATI_NOISE and not _semidefinite_with_near_kernel(u1, u2):
        return _failure(plant.gamma, "at the boundary", False, margin)
    g = -np.linalg.solve(r, b.T @ u2 + s.T @ u1)
    g_w, g_u = g[0:1], g[1:2]
    phi = 0.0 if central else NONCENTRAL_FRACTION * math.sqrt(-nabla / r[1, 1])
    shift = phi - r[1, 0] / r[1, 1]
    g_x = g_u - shift * g_w
    descriptor = DescriptorFilter(
        e=u1, a=a @ u1 + b2 @ g_x, b=b1 + b2 * shift, c=plant.cv @ u1 + dv * g_x,
        d=float(dv * shift), frequency_scale=plant.frequency_scale,
    )
    if not _internally_stable(descriptor):
        # a stabilising X >= 0 makes the level-1 controller stabilising: an unstable
        # closed loop shows that this pencil's subspace was computed inaccurately
        return _failure(plant.gamma, "unstable closed loop", False, margin)
    return RiccatiTest(plant.gamma, True, True, "feasible", margin, descriptor)


def _internally_stable(descriptor: DescriptorFilter) -> bool:
    """Whether every finite pole of the closed loop (a, e) lies in the open left half-plane."""
    try:
        poles = scipy.linalg.eigvals(descriptor.a, descriptor.e, check_finite=False)
    except (ValueError, np.linalg.LinAlgError):
        return False
    poles = poles[np.isfinite(poles)]
    return bool(np.all(poles.real < 0.0))

"""The grid-free fixed-pole design of the sampled (29): the bounded-real lemma in delta.

Notes
-----
A sampled problem's filter Q = M(delta) / N(delta) and its weights are rational
functions of the delta operator delta = (z - 1) / Ts, so the two rows of (29) have
a realisation in delta with fixed (A, B) and output matrices affine in the free
numerator coordinates y: exactly the continuous construction of
:mod:`qconvex.convex.lmi` (the weights taken as rational functions of delta:
:attr:`qconvex.sampled.SampledProblem.delta_plane`), in the scaled variable
delta' = delta / w0,

    delta' x = A x + B u,   y = C(y) x + D(y) u,   z = 1 + T delta',  T = Ts w0,

i.e. x[k+1] = (I + T A) x[k] + T B u[k].  The discrete bounded-real lemma says
||G||_inf <= t on the unit circle iff some P_z = P_z^T >= 0 satisfies

    [ A_z' P_z A_z - P_z   A_z' P_z B_z     C' ]
    [ B_z' P_z A_z         B_z' P_z B_z - t I  D' ]  <=  0,      A_z = I + T A,  B_z = T B,
    [ C                    D                 -t I ]

and with P_z = P / T it reads, in the delta realisation,

    [ A'P + P A + T A'P A   P B + T A'P B    C(y)' ]
    [ B'P + T B'P A         T B'P B - t I    D(y)' ]  <=  0,     P >= 0,
    [ C(y)                  D(y)             -t I  ]

jointly linear in (P, y, t).  As T -> 0 it becomes the continuous KYP lemma of
:mod:`qconvex.convex.lmi` (the delta operator's unification of the two, Middleton
and Goodwin); for finite T it certifies the whole unit circle, Nyquist included,
with no grid.  Minimising t at fixed gamma is the same always-feasible "minimise
the peak" program as the SOCP's, so the gamma search of :mod:`.gamma_search`
applies unchanged, and the achieved gamma of every solution is the sampled
evaluator's.

References
----------
.. [1] S. Boyd, L. El Ghaoui, E. Feron and V. Balakrishnan, *Linear Matrix
   Inequalities in System and Control Theory*, SIAM, 1994 (the bounded-real lemma,
   continuous and discrete time).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996 (the discrete-time bounded-real lemma).
.. [3] R. H. Middleton and G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall, 1990 (the delta operator).
.. [4] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from .lmi import AffineRealization, LmiProgram, output_rows
from .socp import SolverSettings

__all__ = ["DeltaLmiProgram"]


class DeltaLmiProgram(LmiProgram):
    """min t s.t. the delta-operator bounded-real LMI of the module notes (gamma a parameter).

    Parameters
    ----------
    system : AffineRealization
        The stacked rows, realised in delta' = delta / w0.
    step : float
        T = Ts w0 (z = 1 + T delta').
    settings : SolverSettings
        Clarabel iteration and time caps.

    Notes
    -----
    :meth:`solve` is the continuous program's (:class:`qconvex.convex.lmi.LmiProgram`,
    whose module this one leaves untouched); only the constraint differs.

    Examples
    --------
    A first-order row 1 / (delta' + 1) at T = 1 is 1 / z on the circle: norm 1.

    >>> import numpy as np
    >>> one = np.ones((1, 1))
    >>> system = AffineRealization(-one, one, np.vstack([one, 0 * one]), np.zeros((2, 1)),
    ...                            np.zeros((1, 2, 1)), np.zeros((1, 2, 1)))
    >>> program = DeltaLmiProgram(system, 1.0, SolverSettings())
    >>> round(program.solve(1.0).t, 5)
    1.0
    """

    def __init__(self, system: AffineRealization, step: float, settings: SolverSettings) -> None:
        # the attributes LmiProgram.solve reads (gamma, y, t, problem, settings), with
        # the delta-operator constraint instead of the continuous one
        if not (np.isfinite(step) and step > 0):
            raise ValueError(f"step T = Ts w0 must be finite and > 0, got {step!r}")
        self.system = system
        self.settings = settings
        self.step = float(step)
        nx = system.a.shape[0]
        p = system.c.shape[0]
        self.gamma = cp.Parameter(nonneg=True, value=0.0)
        self.y = cp.Variable(p)
        self.t = cp.Variable()
        self.p_matrix = cp.Variable((nx, nx), symmetric=True)
        c, d = output_rows(system, self.gamma, self.y)
        a, b, P, T = system.a, system.b, self.p_matrix, self.step
        lmi = cp.bmat([
            [a.T @ P + P @ a + T * (a.T @ P @ a), P @ b + T * (a.T @ P @ b), c.T],
            [b.T @ P + T * (b.T @ P @ a), T * (b.T @ P @ b) - self.t * np.eye(1), d.T],
            [c, d, -self.t * np.eye(2)],
        ])
        # the block matrix is symmetric; cvxpy needs that visible in the expression
        self.problem = cp.Problem(cp.Minimize(self.t), [(lmi + lmi.T) / 2 << 0, P >> 0])

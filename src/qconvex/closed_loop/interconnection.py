"""The loop of Fig. 1 as a state-space interconnection of SISO blocks.

The blocks (the true plant P, the controller C and the two filters of the DOB, Q on
the control signal and Q Pn^-1 on the measurement) are realised apart and closed by
:func:`interconnect`: o_i = G_i v_i with v = K o + H w, outputs z = E o + F w.  The
closed loop's A matrix decides internal stability (:class:`LoopStability`), which is
the paper's precondition for the small-gain test (14): ||W_T T||_inf < 1 speaks only
about perturbations of an internally stable loop.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.1 (Fig. 1 and Fig. 2).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996 (internal stability of feedback interconnections).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import InvalidStructureError
from ..realization import Realization

__all__ = ["interconnect", "LoopStability", "LOOP_INPUTS", "LOOP_OUTPUTS",
           "ALGEBRAIC_LOOP_CONDITION"]


#: External inputs of :meth:`DobLoop.state_space`: reference, input disturbance,
#: sensor noise.
LOOP_INPUTS: tuple[str, ...] = ("r", "d", "n")


#: Outputs of :meth:`DobLoop.state_space`: true plant output, plant input (control
#: signal), disturbance estimate.
LOOP_OUTPUTS: tuple[str, ...] = ("y", "u", "d_hat")


#: An algebraic loop (feedthrough around a feedback path) is rejected as ill-posed
#: when the matrix I - D K that resolves it has a condition number above this.
ALGEBRAIC_LOOP_CONDITION = 1e12


def interconnect(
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

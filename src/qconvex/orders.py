"""Designs of increasing order, each started from the best one below it.

A filter of Omega(n - 1, k, q) is the limit of filters of Omega(n, k, q) with a
cancelling pole-zero pair (:mod:`qconvex.convex.starts`), so the optimum of (29) does
not decrease with n.  A search started only from its own starts need not see that;
:func:`design_orders` hands each order the best design so far as an extra start of
the pole search (``extra_starts``), so the verified gamma it returns never decreases
with n (up to the evaluator's tolerance, about 1e-8 relative: the embedded filter is
the same transfer function, certified on a realisation with one more state).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", structure (2) and problem (29).
"""

from __future__ import annotations

from typing import Any, Sequence

from .pipeline import design
from .results import Design
from .structure import Structure

__all__ = ["design_orders"]


def design_orders(problem: Any, orders: Sequence[int], relative_degree: int,
                  internal_model_order: int, method: str = "socp", **options: object
                  ) -> list[Design]:
    """Design every order of ``orders`` (ascending), each warm-started from the previous.

    Parameters
    ----------
    problem : InnerLoopProblem, ClosedLoopProblem or another problem ``design`` takes
        The problem, (29) or the closed loop (20).
    orders : sequence of int
        The orders n, ascending.
    relative_degree, internal_model_order : int
        k and q of Omega(n, k, q).
    method : {"socp", "lmi"}, optional
        A route with the default pole search (it takes ``extra_starts``).
    **options
        Route options; ``extra_starts`` given here are used at every order, before
        the best lower-order design.

    Returns
    -------
    list of Design
        One per order; ``designs[i].gamma >= designs[i - 1].gamma`` up to the
        evaluator's tolerance.

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(0, 1.0), makeweight(0.01, 50.0, 3.0, order=2))
    >>> low, high = design_orders(problem, [3, 4], 2, 0, time_limit=30)
    >>> high.gamma >= low.gamma * (1 - 1e-8)
    True
    """
    orders = [int(n) for n in orders]
    if any(b <= a for a, b in zip(orders, orders[1:])):
        raise ValueError(f"orders must be strictly increasing, got {orders}")
    given = tuple(options.pop("extra_starts", ()) or ())
    designs: list[Design] = []
    best: Design | None = None
    for n in orders:
        structure = Structure(n, relative_degree, internal_model_order)
        starts = given + ((best,) if best is not None else ())
        found = design(problem, structure, method=method, extra_starts=starts, **options)
        designs.append(found)
        if best is None or found.gamma >= best.gamma:
            best = found
    return designs

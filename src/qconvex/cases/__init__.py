"""Built-in DOB design cases (plants, outer controllers and weights), importable as data.

>>> from qconvex.cases import load_case, CASE_NAMES
>>> case = load_case("two_inertia_joint")
>>> problem = case.inner_loop_problem(1)
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Callable, Mapping

from .base import BenchmarkCase
from .two_inertia_joint import two_inertia_joint

__all__ = ["BenchmarkCase", "load_case", "CASE_NAMES"]

_FACTORIES: Mapping[str, Callable[[], BenchmarkCase]] = MappingProxyType({
    "two_inertia_joint": two_inertia_joint,
})

#: Names accepted by :func:`load_case`.
CASE_NAMES: tuple[str, ...] = tuple(_FACTORIES)


def load_case(name: str) -> BenchmarkCase:
    """Build a built-in case by name.

    Parameters
    ----------
    name : str
        One of :data:`CASE_NAMES`.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    if name not in _FACTORIES:
        raise ValueError(f"unknown case {name!r}; choose one of {CASE_NAMES}")
    return _FACTORIES[name]()

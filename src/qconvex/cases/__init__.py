"""Built-in DOB design cases (plants, outer controllers and weights), importable as data.

=======================  ===========================================================
name                     plant
=======================  ===========================================================
``two_inertia_joint``    ZFA01 robot joint (ARCS6), motor side, 9 plants, Td = 0.2 ms
``hdd_nss_v1``           NSS/MSS HDD benchmark v1 (Hirata & Hara), 30 plants, Td = 10 us
``hdd_nss_v2``           NSS/MSS HDD benchmark v2, 54 plants, Td = 10 us
``hdd_fpw``              Franklin-Powell-Workman HDD (MathWorks), 27 plants, Td = 10 us
``rotary_flexible_link`` Quanser SRV02 rotary flexible link, voltage input, 9 plants
=======================  ===========================================================

>>> from qconvex.cases import load_case, CASE_NAMES
>>> case = load_case("two_inertia_joint")
>>> problem = case.inner_loop_problem(1)
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Callable, Mapping

from ..errors import UnknownNameError, did_you_mean
from .base import BenchmarkCase
from .hdd_fpw import hdd_fpw
from .hdd_nss import hdd_nss_v1, hdd_nss_v2
from .rotary_flexible_link import rotary_flexible_link
from .two_inertia_joint import two_inertia_joint

__all__ = ["BenchmarkCase", "load_case", "CASE_NAMES"]

_FACTORIES: Mapping[str, Callable[[], BenchmarkCase]] = MappingProxyType({
    "two_inertia_joint": two_inertia_joint,
    "hdd_nss_v1": hdd_nss_v1,
    "hdd_nss_v2": hdd_nss_v2,
    "hdd_fpw": hdd_fpw,
    "rotary_flexible_link": rotary_flexible_link,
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
        raise UnknownNameError(f"unknown case {name!r}{did_you_mean(name, CASE_NAMES)}; "
                               f"choose one of {CASE_NAMES}")
    return _FACTORIES[name]()

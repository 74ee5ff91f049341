"""JSON round trip of designs: bit-exact coefficients, explicit non-finite values.

Floats are written with Python's shortest round-trip representation, so a filter
read back has the same coefficients bit for bit (and a_i = b_i still holds exactly).
JSON has no infinity or NaN, so non-finite floats are written as the strings
"inf", "-inf" and "nan"; complex numbers as {"real": x, "imag": y}.
"""

from __future__ import annotations

import dataclasses
import json
import math
from enum import Enum
from typing import Any

import control
import numpy as np

from .evaluation import Evaluation
from .problem import InnerLoopProblem
from .results import Design, GammaBracket, RouteDetails, SolverStatistics, Status
from .structure import Structure

__all__ = ["design_to_dict", "design_to_json", "design_from_dict", "design_from_json",
           "weight_to_dict", "weight_from_dict", "to_jsonable", "detail_types"]

FORMAT_VERSION = 1


def detail_types() -> dict[str, type[RouteDetails]]:
    """The route detail classes known to the reader, by class name."""
    from .routes.classical import ClassicalDetails
    from .routes.hinf import HinfDetails
    from .routes.socp import SocpDetails

    types: dict[str, type[RouteDetails]] = {"RouteDetails": RouteDetails}
    for cls in (ClassicalDetails, SocpDetails, HinfDetails):
        types[cls.__name__] = cls
    return types



def to_jsonable(value: Any) -> Any:
    """Convert dataclasses, enums, arrays, tuples and non-finite floats for JSON."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    if isinstance(value, (complex, np.complexfloating)):
        return {"real": to_jsonable(value.real), "imag": to_jsonable(value.imag)}
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    return value


def _from_jsonable(value: Any) -> Any:
    """Inverse of :func:`to_jsonable` for plain data (lists become tuples)."""
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return float(value)
    if isinstance(value, dict):
        if set(value) == {"real", "imag"}:
            return complex(_from_jsonable(value["real"]), _from_jsonable(value["imag"]))
        return {k: _from_jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return tuple(_from_jsonable(v) for v in value)
    return value


def weight_to_dict(system: Any) -> dict:
    """A python-control weight as a dict (transfer-function coefficients or data)."""
    if isinstance(system, control.FrequencyResponseData):
        values = np.asarray(system.frdata).reshape(-1)
        return {"type": "frequency_data", "frequencies": to_jsonable(np.asarray(system.omega)),
                "values": to_jsonable(values)}
    transfer = control.tf(system)
    return {"type": "transfer_function",
            "numerator": to_jsonable(np.asarray(transfer.num[0][0], dtype=float)),
            "denominator": to_jsonable(np.asarray(transfer.den[0][0], dtype=float))}


def weight_from_dict(data: dict) -> Any:
    """Inverse of :func:`weight_to_dict`."""
    data = _from_jsonable(data)
    if data["type"] == "frequency_data":
        return control.frd(np.array(data["values"], dtype=complex), np.array(data["frequencies"]))
    if data["type"] == "transfer_function":
        return control.tf(list(data["numerator"]), list(data["denominator"]))
    raise ValueError(f"unknown weight type {data['type']!r}; expected 'transfer_function' or 'frequency_data'")


def design_to_dict(design: Design) -> dict:
    """A JSON-ready dict of a design, its problem and its evaluation."""
    transfer = design.q_filter
    return {
        "format": "qconvex.design",
        "version": FORMAT_VERSION,
        "method": design.method,
        "structure": to_jsonable(design.structure),
        "q_filter": {
            "numerator": to_jsonable(np.asarray(transfer.num[0][0], dtype=float)),
            "denominator": to_jsonable(np.asarray(transfer.den[0][0], dtype=float)),
            "order": "descending powers of s",
        },
        "gamma": to_jsonable(design.gamma),
        "claimed_gamma": to_jsonable(design.claimed_gamma),
        "bracket": to_jsonable(design.bracket),
        "statistics": to_jsonable(design.statistics),
        "evaluation": to_jsonable(design.evaluation),
        "details": {"type": type(design.details).__name__, **to_jsonable(design.details)},
        "problem": {
            "performance_weight": weight_to_dict(design.problem.performance_weight),
            "robustness_weight": weight_to_dict(design.problem.robustness_weight),
        },
    }


def design_to_json(design: Design, path: str | None = None) -> str:
    """JSON text of :func:`design_to_dict`; written to ``path`` when given."""
    text = json.dumps(design_to_dict(design), indent=2, allow_nan=False)
    if path is not None:
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text + "\n")
    return text


def design_from_dict(data: dict) -> Design:
    """Rebuild a :class:`Design` from :func:`design_to_dict` output.

    Parameters
    ----------
    data : dict
        The dict written by :func:`design_to_dict` (or parsed from its JSON).

    Returns
    -------
    Design
        With bit-identical filter coefficients; the evaluation, statistics and
        details are restored as stored (not recomputed).

    Raises
    ------
    ValueError
        If the dict is not a qconvex design of a known format version.
    """
    if data.get("format") != "qconvex.design" or data.get("version") != FORMAT_VERSION:
        raise ValueError(
            f"not a qconvex design (format={data.get('format')!r}, version={data.get('version')!r}); "
            f"expected format 'qconvex.design' version {FORMAT_VERSION}"
        )
    problem = InnerLoopProblem(
        weight_from_dict(data["problem"]["performance_weight"]),
        weight_from_dict(data["problem"]["robustness_weight"]),
    )
    q = data["q_filter"]
    q_filter = control.tf(list(_from_jsonable(q["numerator"])), list(_from_jsonable(q["denominator"])))
    statistics = _from_jsonable(data["statistics"])
    statistics["status"] = Status(statistics["status"])
    details_data = dict(_from_jsonable(data["details"]))
    details_class = detail_types().get(details_data.pop("type"), RouteDetails)
    known = {f.name for f in dataclasses.fields(details_class)}
    details = details_class(**{k: v for k, v in details_data.items() if k in known})
    bracket = _from_jsonable(data["bracket"])
    return Design(
        method=data["method"],
        structure=Structure(**data["structure"]),
        q_filter=q_filter,
        evaluation=Evaluation(**_from_jsonable(data["evaluation"])),
        statistics=SolverStatistics(**statistics),
        bracket=GammaBracket(**bracket),
        claimed_gamma=_from_jsonable(data["claimed_gamma"]),
        details=details,
        problem=problem,
    )


def design_from_json(text: str) -> Design:
    """Rebuild a design from JSON text.

    Parameters
    ----------
    text : str
        JSON text written by :func:`design_to_json` (or ``Design.to_json``).

    Returns
    -------
    Design

    Raises
    ------
    ValueError
        If the text is not JSON (``json.JSONDecodeError``) or not a qconvex design
        of a known format version.
    """
    return design_from_dict(json.loads(text))

"""JSON-ready values: bit-exact floats, explicit non-finite values, python-control weights.

Floats are written with Python's shortest round-trip representation, so a filter
read back has the same coefficients bit for bit (and a_i = b_i still holds exactly).
JSON has no infinity or NaN, so non-finite floats are written as the strings
"inf", "-inf" and "nan"; complex numbers as {"real": x, "imag": y}.  Weights are
stored as transfer-function coefficients or frequency data.

Examples
--------
>>> import json, math
>>> json.dumps(to_jsonable({"gamma": math.inf, "pole": complex(-1.0, 2.0)}))
'{"gamma": "inf", "pole": {"real": -1.0, "imag": 2.0}}'
"""

from __future__ import annotations

import dataclasses
import json
import math
from enum import Enum
from typing import Any

import control
import numpy as np

__all__ = ["to_jsonable", "from_jsonable", "weight_to_dict", "weight_from_dict", "json_text"]


def json_text(data: Any, path: str | None = None) -> str:
    """JSON text of JSON-ready data (indented, no NaN); also written to ``path`` when given.

    Parameters
    ----------
    data : object
        Output of :func:`to_jsonable` (or any JSON-ready value).
    path : str, optional
        File to write the text to (with a final newline).
    """
    text = json.dumps(data, indent=2, allow_nan=False)
    if path is not None:
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text + "\n")
    return text


def to_jsonable(value: Any) -> Any:
    """Convert dataclasses, enums, arrays, tuples and non-finite floats for JSON.

    Parameters
    ----------
    value : object
        Any nesting of dataclasses, enums, numbers, arrays, lists, tuples and dicts.

    See Also
    --------
    from_jsonable : the inverse for plain data.
    """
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


def from_jsonable(value: Any) -> Any:
    """Inverse of :func:`to_jsonable` for plain data (lists become tuples).

    Parameters
    ----------
    value : object
        Parsed JSON.

    Examples
    --------
    >>> from_jsonable(to_jsonable([1.5, float("inf"), complex(0, 1)]))
    (1.5, inf, 1j)
    """
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return float(value)
    if isinstance(value, dict):
        if set(value) == {"real", "imag"}:
            return complex(from_jsonable(value["real"]), from_jsonable(value["imag"]))
        return {k: from_jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return tuple(from_jsonable(v) for v in value)
    return value


def weight_to_dict(system: Any) -> dict:
    """A python-control weight as a dict (transfer-function coefficients or data).

    Parameters
    ----------
    system : control.TransferFunction, control.StateSpace or control.FrequencyResponseData
        The weight.

    See Also
    --------
    weight_from_dict : the inverse.
    """
    if isinstance(system, control.FrequencyResponseData):
        values = np.asarray(system.frdata).reshape(-1)
        return {"type": "frequency_data", "frequencies": to_jsonable(np.asarray(system.omega)),
                "values": to_jsonable(values)}
    transfer = control.tf(system)
    return {"type": "transfer_function",
            "numerator": to_jsonable(np.asarray(transfer.num[0][0], dtype=float)),
            "denominator": to_jsonable(np.asarray(transfer.den[0][0], dtype=float))}


def weight_from_dict(data: dict) -> Any:
    """Inverse of :func:`weight_to_dict`.

    Parameters
    ----------
    data : dict
        The dict written by :func:`weight_to_dict` (or its parsed JSON).
    """
    data = from_jsonable(data)
    if data["type"] == "frequency_data":
        return control.frd(np.array(data["values"], dtype=complex), np.array(data["frequencies"]))
    if data["type"] == "transfer_function":
        return control.tf(list(data["numerator"]), list(data["denominator"]))
    raise ValueError(f"unknown weight type {data['type']!r}; expected 'transfer_function' or 'frequency_data'")

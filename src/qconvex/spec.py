"""Design specifications from TOML (the CLI's ``qconvex design spec.toml``).

A specification names the problem, the structure, the method and its options::

    method = "butterworth"

    [structure]
    order = 3
    relative_degree = 2
    internal_model_order = 1

    [problem]                      # either a built-in case ...
    case = "two_inertia_joint"     # (W_C and W_TD of the case for the structure's q)

    # ... or the two weights of (29), each one of:
    # [problem.performance_weight]
    # type = "integral"            # integral_weight: internal_model_order, crossover_frequency, regularisation
    # [problem.robustness_weight]
    # type = "makeweight"          # makeweight: dc_gain, crossover_frequency, high_frequency_gain, order
    # type = "transfer_function"   # numerator = [...], denominator = [...] (descending powers of s)

    [options]                      # keyword options of the method's route
    scan_points = 41

    [output]                       # optional
    json = "design.json"
    figure = "design.png"

Every malformed field raises :class:`~qconvex.errors.InvalidSpecError` naming the field
(as a dotted path) and the expected form.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from typing import Any, Mapping

import control

from .cases import CASE_NAMES, load_case
from .errors import InvalidSpecError, QconvexError, did_you_mean
from .problem import InnerLoopProblem
from .structure import Structure
from .weights import integral_weight, makeweight

__all__ = ["DesignSpec", "design_spec_from_mapping", "load_design_spec", "read_toml",
           "require", "parse_structure", "parse_problem", "parse_weight"]

_WEIGHT_TYPES = ("integral", "makeweight", "transfer_function")


def read_toml(path: str) -> dict:
    """Read a TOML file, turning syntax errors into InvalidSpecError."""
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError as error:
        raise InvalidSpecError(f"spec file {path!r} not found") from error
    except tomllib.TOMLDecodeError as error:
        raise InvalidSpecError(f"spec file {path!r} is not valid TOML: {error}") from error


def require(data: Mapping[str, Any], key: str, kind: type | tuple, path: str, expected: str) -> Any:
    """The field ``key`` of ``data``, checked against ``kind``.

    Raises
    ------
    InvalidSpecError
        If the field is missing or of the wrong type; the message names
        ``path.key`` and ``expected``.
    """
    where = f"{path}.{key}" if path else key
    if key not in data:
        raise InvalidSpecError(f"missing field '{where}': expected {expected}")
    value = data[key]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if isinstance(value, bool) and bool not in kinds:
        raise InvalidSpecError(f"field '{where}' = {value!r}: expected {expected}")
    if not isinstance(value, kinds):
        raise InvalidSpecError(f"field '{where}' = {value!r}: expected {expected}")
    return value


def _table(data: Mapping[str, Any], key: str, path: str) -> Mapping[str, Any]:
    return require(data, key, dict, path, "a table")


def _numbers(data: Mapping[str, Any], key: str, path: str) -> list[float]:
    values = require(data, key, list, path, "a list of numbers")
    if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise InvalidSpecError(f"field '{path}.{key}' = {values!r}: expected a non-empty list of numbers")
    return [float(v) for v in values]


def parse_weight(data: Mapping[str, Any], path: str) -> control.TransferFunction:
    """A weight from its spec table (see the module docstring)."""
    kind = require(data, "type", str, path, f"one of {_WEIGHT_TYPES}")
    number = (int, float)
    try:
        if kind == "integral":
            return integral_weight(
                require(data, "internal_model_order", int, path, "an integer >= 0"),
                float(data.get("crossover_frequency", 1.0)),
                float(data.get("regularisation", 0.0)),
            )
        if kind == "makeweight":
            return makeweight(
                float(require(data, "dc_gain", number, path, "a number >= 0")),
                float(require(data, "crossover_frequency", number, path, "a number > 0 (rad/s)")),
                float(require(data, "high_frequency_gain", number, path, "a number >= 0")),
                int(data.get("order", 1)),
            )
        if kind == "transfer_function":
            return control.tf(_numbers(data, "numerator", path), _numbers(data, "denominator", path))
    except QconvexError as error:
        if isinstance(error, InvalidSpecError):
            raise
        raise InvalidSpecError(f"table '{path}': {error}") from error
    raise InvalidSpecError(f"field '{path}.type' = {kind!r}: expected one of {_WEIGHT_TYPES}")


def parse_structure(data: Mapping[str, Any], path: str = "structure") -> Structure:
    """Structure from a table with order, relative_degree, internal_model_order."""
    values = [require(data, key, int, path, "an integer")
              for key in ("order", "relative_degree", "internal_model_order")]
    try:
        return Structure(*values)
    except QconvexError as error:
        raise InvalidSpecError(f"table '{path}': {error}") from error


def parse_problem(data: Mapping[str, Any], internal_model_order: int, path: str = "problem") -> InnerLoopProblem:
    """InnerLoopProblem from a ``case`` name or two weight tables."""
    if "case" in data:
        name = require(data, "case", str, path, f"one of {CASE_NAMES}")
        if name not in CASE_NAMES:
            raise InvalidSpecError(f"field '{path}.case' = {name!r}{did_you_mean(name, CASE_NAMES)}: "
                                   f"expected one of {CASE_NAMES}")
        return load_case(name).inner_loop_problem(internal_model_order)
    if "performance_weight" not in data or "robustness_weight" not in data:
        raise InvalidSpecError(
            f"table '{path}' needs either 'case' or both 'performance_weight' and 'robustness_weight'"
        )
    performance = parse_weight(_table(data, "performance_weight", path), f"{path}.performance_weight")
    robustness = parse_weight(_table(data, "robustness_weight", path), f"{path}.robustness_weight")
    try:
        return InnerLoopProblem(performance, robustness)
    except QconvexError as error:
        raise InvalidSpecError(f"table '{path}': {error}") from error


@dataclass(frozen=True)
class DesignSpec:
    """One design: problem, structure, method, route options and output paths."""

    problem: InnerLoopProblem
    structure: Structure
    method: str
    options: Mapping[str, Any] = field(default_factory=dict)
    json_path: str | None = None
    figure_path: str | None = None


def design_spec_from_mapping(data: Mapping[str, Any]) -> DesignSpec:
    """Validate a parsed TOML mapping and build a :class:`DesignSpec`.

    Raises
    ------
    InvalidSpecError
        Naming the first malformed field and the expected form.
    """
    from .pipeline import ROUTES, available_methods

    known = {"method", "structure", "problem", "options", "output"}
    unknown = sorted(set(data) - known)
    if unknown:
        hints = "".join(did_you_mean(name, known) for name in unknown)
        raise InvalidSpecError(f"unknown top-level field(s) {unknown}{hints}; expected {sorted(known)}")
    method = require(data, "method", str, "", f"one of {available_methods()}")
    if method.strip().lower() not in ROUTES:
        raise InvalidSpecError(f"field 'method' = {method!r}{did_you_mean(method, ROUTES)}: "
                               f"expected one of {available_methods()}")
    method = method.strip().lower()
    structure = parse_structure(_table(data, "structure", ""))
    problem = parse_problem(_table(data, "problem", ""), structure.internal_model_order)
    options = dict(data.get("options", {}))
    output = data.get("output", {})
    if not isinstance(output, dict):
        raise InvalidSpecError(f"field 'output' = {output!r}: expected a table with 'json' and/or 'figure'")
    for key in output:
        if key not in ("json", "figure") or not isinstance(output[key], str):
            raise InvalidSpecError(f"field 'output.{key}': expected 'json' or 'figure' with a file path")
    return DesignSpec(problem, structure, method, options, output.get("json"), output.get("figure"))


def load_design_spec(path: str) -> DesignSpec:
    """Read and validate a TOML design spec file."""
    return design_spec_from_mapping(read_toml(path))

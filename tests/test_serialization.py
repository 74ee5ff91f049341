"""JSON round trip of designs: bit-identical coefficients, explicit non-finite values."""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest

from qconvex import (
    InnerLoopProblem,
    Structure,
    design,
    design_from_dict,
    design_from_json,
    evaluate,
    frequency_data_weight,
    integral_weight,
    makeweight,
)
from qconvex.serialization import FORMAT_VERSION, to_jsonable, weight_from_dict, weight_to_dict

s = control.tf("s")
ROBUST = makeweight(0.01, 100.0, 4.0)


def strict_loads(text: str):
    """json.loads that refuses the non-standard NaN/Infinity tokens."""
    def refuse(token):
        raise AssertionError(f"non-standard JSON constant {token}")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def q2_design():
    problem = InnerLoopProblem(integral_weight(2, 10.0), ROBUST)
    return design(problem, Structure(4, 2, 2), method="bessel", scan_points=13, tolerance=1e-3)


def test_round_trip_is_bit_exact(q2_design) -> None:
    text = q2_design.to_json()
    data = strict_loads(text)
    assert data["format"] == "qconvex.design" and data["version"] == FORMAT_VERSION
    assert data["q_filter"]["order"] == "descending powers of s"
    back = design_from_json(text)
    for attribute in ("num", "den"):
        original = np.asarray(getattr(q2_design.q_filter, attribute)[0][0])
        restored = np.asarray(getattr(back.q_filter, attribute)[0][0])
        assert original.dtype == restored.dtype and np.array_equal(original, restored)
        assert original.tobytes() == restored.tobytes()
    assert back.coefficients.internal_model_order >= 2  # a_i = b_i still exact
    assert back.gamma == q2_design.gamma
    assert back.evaluation == q2_design.evaluation
    assert back.statistics == q2_design.statistics
    assert back.bracket == q2_design.bracket
    assert back.details == q2_design.details and type(back.details) is type(q2_design.details)
    assert back.structure == q2_design.structure and back.method == q2_design.method
    assert back.claimed_gamma == q2_design.claimed_gamma
    # the problem comes back too, and re-evaluating the restored filter on it agrees
    for name in ("performance_weight", "robustness_weight"):
        original, restored = getattr(q2_design.problem, name), getattr(back.problem, name)
        np.testing.assert_array_equal(np.asarray(original.num[0][0]), np.asarray(restored.num[0][0]))
        np.testing.assert_array_equal(np.asarray(original.den[0][0]), np.asarray(restored.den[0][0]))
    assert evaluate(back.problem, back.q_filter).gamma == q2_design.gamma
    # and a second trip gives the same text
    assert back.to_json() == text


def test_dict_round_trip_and_file(q2_design, tmp_path) -> None:
    data = q2_design.to_dict()
    json.dumps(data, allow_nan=False)
    assert design_from_dict(data).gamma == q2_design.gamma
    path = tmp_path / "design.json"
    text = q2_design.to_json(str(path))
    assert path.read_text(encoding="utf-8") == text + "\n"
    assert type(q2_design).from_dict(strict_loads(path.read_text())).gamma == q2_design.gamma


def test_non_finite_values_are_strings() -> None:
    """W_TD = c (s + a) with k = 1: ||W_TD Q|| is attained at infinite frequency."""
    problem = InnerLoopProblem(integral_weight(0, 10.0), 0.01 * (s + 1))
    result = design(problem, Structure(1, 1, 0), method="binomial", bandwidth=30.0)
    assert result.evaluation.robustness_peak_frequency == math.inf
    text = result.to_json()
    data = strict_loads(text)
    assert data["evaluation"]["robustness_peak_frequency"] == "inf"
    assert data["bracket"]["upper"] is None
    back = design_from_json(text)
    assert back.evaluation.robustness_peak_frequency == math.inf
    assert back.evaluation == result.evaluation


def test_to_jsonable_special_values() -> None:
    assert to_jsonable(math.inf) == "inf" and to_jsonable(-math.inf) == "-inf" and to_jsonable(math.nan) == "nan"
    assert to_jsonable(np.float64(1.5)) == 1.5 and to_jsonable(np.int64(3)) == 3 and to_jsonable(np.bool_(True)) is True
    assert to_jsonable(complex(1.0, -math.inf)) == {"real": 1.0, "imag": "-inf"}
    assert to_jsonable(np.array([1.0, math.nan])) == [1.0, "nan"]
    assert to_jsonable((1, (2.0, math.inf))) == [1, [2.0, "inf"]]
    assert to_jsonable(Structure(3, 2, 1)) == {"order": 3, "relative_degree": 2, "internal_model_order": 1}
    json.dumps(to_jsonable({"a": [math.nan, complex(0, 1)]}), allow_nan=False)


def test_frequency_data_weight_round_trip() -> None:
    omega = np.logspace(-2, 5, 120)
    data = frequency_data_weight(omega, ROBUST(1j * omega))
    encoded = json.loads(json.dumps(weight_to_dict(data), allow_nan=False))
    restored = weight_from_dict(encoded)
    np.testing.assert_array_equal(restored.omega, omega)
    np.testing.assert_array_equal(np.asarray(restored.frdata).reshape(-1), np.asarray(data.frdata).reshape(-1))
    problem = InnerLoopProblem(integral_weight(0, 10.0), data)
    result = design(problem, Structure(2, 2, 0), method="binomial", bandwidth=30.0)
    back = design_from_json(result.to_json())
    assert back.gamma == result.gamma and not back.evaluation.exact
    assert back.problem.is_frequency_data


def test_statespace_weight_is_stored_as_transfer_function() -> None:
    problem = InnerLoopProblem(control.ss(integral_weight(0, 10.0)), ROBUST)
    result = design(problem, Structure(1, 1, 0), method="binomial", bandwidth=30.0)
    back = design_from_json(result.to_json())
    assert isinstance(back.problem.performance_weight, control.TransferFunction)
    assert back.gamma == result.gamma


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.update(format="something.else"), r"not a qconvex design \(format='something\.else'"),
        (lambda d: d.pop("format"), r"not a qconvex design \(format=None"),
        (lambda d: d.update(version=FORMAT_VERSION + 1), rf"version={FORMAT_VERSION + 1}\); expected format "
                                                         rf"'qconvex\.design' version {FORMAT_VERSION}"),
        (lambda d: d["problem"]["robustness_weight"].update(type="zpk"), r"unknown weight type 'zpk'"),
    ],
)
def test_invalid_format_is_rejected(q2_design, mutate, match: str) -> None:
    data = json.loads(q2_design.to_json())
    mutate(data)
    with pytest.raises(ValueError, match=match):
        design_from_dict(data)


def test_invalid_json_text_is_rejected() -> None:
    with pytest.raises(json.JSONDecodeError):
        design_from_json("{not json")
    with pytest.raises(ValueError, match=r"not a qconvex design"):
        design_from_json("{}")


def test_unknown_details_type_falls_back_to_base_class(q2_design) -> None:
    data = json.loads(q2_design.to_json())
    data["details"]["type"] = "SomeFutureDetails"
    back = design_from_dict(data)
    assert type(back.details).__name__ == "RouteDetails"
    assert dataclasses.fields(back.details) == ()
    assert back.gamma == q2_design.gamma

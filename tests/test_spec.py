"""TOML design specs: valid specs build the right problem; bad ones name the field."""

from __future__ import annotations

import pytest

from qconvex import InvalidSpecError, Structure, evaluate
from qconvex.cases import load_case
from qconvex.spec import design_spec_from_mapping, load_design_spec

BASE = {
    "method": "butterworth",
    "structure": {"order": 3, "relative_degree": 2, "internal_model_order": 1},
    "problem": {"case": "two_inertia_joint"},
}


def test_case_spec_builds_the_case_problem_for_the_structure_q():
    spec = design_spec_from_mapping(BASE)
    assert spec.structure == Structure(3, 2, 1)
    assert spec.problem.performance.integrators == 2
    reference = load_case("two_inertia_joint").inner_loop_problem(1)
    from qconvex import classical_filter
    q = classical_filter("butterworth", spec.structure, 20.0)
    assert evaluate(spec.problem, q).gamma == evaluate(reference, q).gamma


def test_weight_tables_build_the_weights(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(
        'method = "binomial"\n'
        "[structure]\norder = 2\nrelative_degree = 2\ninternal_model_order = 0\n"
        '[problem.performance_weight]\ntype = "transfer_function"\nnumerator = [1.0]\ndenominator = [1.0, 0.0]\n'
        '[problem.robustness_weight]\ntype = "makeweight"\ndc_gain = 0.01\ncrossover_frequency = 50.0\n'
        "high_frequency_gain = 3.0\n"
        "[options]\nscan_points = 11\n"
        '[output]\njson = "x.json"\n'
    )
    spec = load_design_spec(str(path))
    assert spec.problem.performance.integrators == 1
    assert abs(spec.problem.robustness.response([50.0])[0]) == pytest.approx(1.0, rel=1e-12)
    assert spec.options == {"scan_points": 11} and spec.json_path == "x.json"


def _with(**changes):
    data = {key: (dict(value) if isinstance(value, dict) else value) for key, value in BASE.items()}
    for path, value in changes.items():
        keys = path.split("__")
        target = data
        for key in keys[:-1]:
            target = target.setdefault(key, {})
        if value is None:
            target.pop(keys[-1], None)
        else:
            target[keys[-1]] = value
    return data


@pytest.mark.parametrize("data, message", [
    (_with(method=None), "missing field 'method'"),
    (_with(method="magic"), "field 'method' = 'magic': expected one of"),
    (_with(structure__order="three"), "field 'structure.order' = 'three': expected an integer"),
    (_with(structure__internal_model_order=2, structure__order=3),
     "table 'structure': internal_model_order q=2 violates q <= n - k"),
    (_with(problem={"case": "moon"}), "field 'problem.case' = 'moon'"),
    (_with(problem={"performance_weight": {"type": "integral", "internal_model_order": 1}}),
     "needs either 'case' or both"),
    (_with(problem={"performance_weight": {"type": "spline"}, "robustness_weight": {"type": "integral"}}),
     "field 'problem.performance_weight.type' = 'spline': expected one of"),
    (_with(problem={"performance_weight": {"type": "integral", "internal_model_order": 1},
                    "robustness_weight": {"type": "transfer_function", "numerator": [1.0],
                                          "denominator": [1.0, -1.0]}}),
     "table 'problem': robustness_weight W_TD has a pole at 1"),
    (_with(problem={"performance_weight": {"type": "integral", "internal_model_order": 1},
                    "robustness_weight": {"type": "makeweight", "dc_gain": 0.1}}),
     "missing field 'problem.robustness_weight.crossover_frequency'"),
    (_with(output="here"), "field 'output' = 'here'"),
    (_with(colour="red"), r"unknown top-level field\(s\) \['colour'\]"),
])
def test_bad_design_specs_name_the_field(data, message):
    with pytest.raises(InvalidSpecError, match=message):
        design_spec_from_mapping(data)


def test_invalid_toml_and_missing_files_are_reported(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("method = \n")
    with pytest.raises(InvalidSpecError, match="is not valid TOML"):
        load_design_spec(str(path))
    with pytest.raises(InvalidSpecError, match="not found"):
        load_design_spec(str(tmp_path / "absent.toml"))

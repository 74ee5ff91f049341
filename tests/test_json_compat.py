"""Designs written to JSON by earlier versions still load, bit for bit.

``tests/data/design_*.json`` were written by the package before its layout change
(the flat modules, the SOCP's cone form stored as ``details.formulation``).  Each
must load with the current reader: the same filter coefficients bit for bit, the
same verified gamma, and route details of the same class with the same values.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from qconvex import design_from_json
from qconvex.sampled import sampled_design_from_dict

DATA = pathlib.Path(__file__).parent / "data"
CONTINUOUS = ["socp", "socp_separate", "butterworth", "hinf", "lmi"]


def _stored(name: str) -> dict:
    return json.loads((DATA / f"design_{name}.json").read_text())


@pytest.mark.parametrize("name", CONTINUOUS)
def test_a_design_written_before_the_layout_change_loads(name: str) -> None:
    data = _stored(name)
    design = design_from_json((DATA / f"design_{name}.json").read_text())
    assert design.method == data["method"]
    assert design.gamma == data["gamma"] and design.claimed_gamma == data["claimed_gamma"]
    assert np.asarray(design.q_filter.num[0][0]).tolist() == data["q_filter"]["numerator"]
    assert np.asarray(design.q_filter.den[0][0]).tolist() == data["q_filter"]["denominator"]
    assert type(design.details).__name__ == data["details"]["type"]
    assert json.loads(design.to_json())["q_filter"] == data["q_filter"]
    stored = {k: v for k, v in data["details"].items() if k != "type"}
    if "formulation" in stored:  # the SOCP's cone form, renamed cone_form
        assert design.details.cone_form == stored.pop("formulation")
    written = json.loads(design.to_json())["details"]
    assert {k: written[k] for k in stored} == stored


def test_the_sampled_design_written_before_the_layout_change_loads() -> None:
    data = _stored("sampled_socp")
    design = sampled_design_from_dict(data)
    assert design.is_discrete and design.gamma == data["gamma"]
    assert design.delta_filter.numerator.tolist() == data["delta_filter"]["numerator"]
    assert design.delta_filter.denominator.tolist() == data["delta_filter"]["denominator"]
    assert type(design.details).__name__ == data["details"]["type"] == "SocpDetails"
    assert design.details.cone_form == data["details"]["formulation"] == "stacked"

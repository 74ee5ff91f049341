"""JSON round trip of designs: bit-exact coefficients, explicit non-finite values.

Floats are written with Python's shortest round-trip representation, so a filter
read back has the same coefficients bit for bit (and a_i = b_i still holds exactly).
JSON has no infinity or NaN, so non-finite floats are written as the strings
"inf", "-inf" and "nan"; complex numbers as {"real": x, "imag": y}
(:mod:`qconvex.jsonable`).  The dict form of a design, format ``"qconvex.design"``
version :data:`FORMAT_VERSION`, is that of :func:`qconvex.results.design_to_dict`;
sampled designs have their own format (:func:`qconvex.sampled.sampled_design_to_dict`).

Files written by earlier versions load: route details are found by their class
name and read renamed fields under their current names
(:func:`qconvex.results.details_from_dict`).

Examples
--------
>>> from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
>>> problem = InnerLoopProblem(integral_weight(0), makeweight(0.01, 100.0, 4.0))
>>> result = design(problem, Structure(2, 2, 0), method="binomial")
>>> design_from_json(design_to_json(result)).q_filter.den[0][0].tolist() == result.q_filter.den[0][0].tolist()
True
"""

from __future__ import annotations

import json

from .jsonable import json_text, to_jsonable, weight_from_dict, weight_to_dict
from .results import FORMAT_VERSION, Design, design_from_dict, design_to_dict, detail_types

__all__ = ["design_to_dict", "design_to_json", "design_from_dict", "design_from_json",
           "weight_to_dict", "weight_from_dict", "to_jsonable", "detail_types", "FORMAT_VERSION"]


def design_to_json(design: Design, path: str | None = None) -> str:
    """JSON text of :func:`design_to_dict`; written to ``path`` when given.

    Parameters
    ----------
    design : Design
        The design.
    path : str, optional
        File to write the text to (with a final newline).

    See Also
    --------
    design_from_json : the inverse.
    """
    return json_text(design_to_dict(design), path)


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

    See Also
    --------
    design_to_json : the inverse.
    """
    return design_from_dict(json.loads(text))

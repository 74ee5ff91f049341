"""Determinism (issue 7, item 4): the same inputs give the same Q and gamma, bit for bit.

Two checks per method: two designs in one process (no hidden state carried between
calls, no unseeded randomness), and the same design in a fresh interpreter with a
different ``PYTHONHASHSEED`` (no dependence on the order of sets or dicts of
strings).  The fresh interpreter prints the coefficients as ``float.hex``, so the
comparison is exact.  No time limit is set: a search that stops on a deadline is
the one documented source of run-to-run variation.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

#: Each entry builds a problem and designs one filter; ``result`` is a Design.
#: The same source runs in this process and in the fresh interpreter.
SCRIPTS = {
    "binomial": """
from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
problem = InnerLoopProblem(integral_weight(1, 5.0), makeweight(0.01, 300.0, 4.0))
result = design(problem, Structure(3, 2, 1), method="binomial")
""",
    "hinf": """
from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
problem = InnerLoopProblem(integral_weight(1, 5.0), makeweight(0.01, 300.0, 4.0))
result = design(problem, Structure(4, 2, 1), method="hinf", reduce_order=True)
""",
    "socp": """
from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
problem = InnerLoopProblem(integral_weight(1, 5.0), makeweight(0.01, 300.0, 4.0))
result = design(problem, Structure(4, 2, 1), method="socp")
""",
    "lmi": """
import warnings
from qconvex import InnerLoopProblem, Structure, design, integral_weight, makeweight
warnings.simplefilter("ignore", UserWarning)   # cvxpy's "solution may be inaccurate"
problem = InnerLoopProblem(integral_weight(0, 5.0), makeweight(0.01, 300.0, 4.0))
result = design(problem, Structure(3, 2, 0), method="lmi", poles="binomial", bandwidth=200.0)
""",
    "closed-loop socp (20)": """
from qconvex import ClosedLoopProblem, Structure, design
from qconvex.cases import load_case
joint = load_case("two_inertia_joint")
problem = ClosedLoopProblem(joint.nominal_plant, joint.controller, joint.uncertainty_weight,
                            joint.sensitivity_weight(1))
result = design(problem, Structure(3, 2, 1), method="socp", poles="binomial", bandwidth=20.0)
""",
    "sampled socp": """
from qconvex import Structure, design, integral_weight, makeweight
from qconvex.sampled import SampledProblem, tustin_weight
ts = 1e-3
problem = SampledProblem(tustin_weight(integral_weight(0, 5.0), ts),
                         tustin_weight(makeweight(0.01, 300.0, 4.0), ts), ts)
result = design(problem, Structure(3, 2, 0), method="socp", poles="binomial", bandwidth=300.0)
""",
}

FINGERPRINT = """
import json
coefficients = result.coefficients
print(json.dumps({"numerator": [float(x).hex() for x in coefficients.numerator],
                  "denominator": [float(x).hex() for x in coefficients.denominator],
                  "gamma": float(result.gamma).hex()}))
"""


def _fingerprint_here(source: str) -> dict:
    namespace: dict = {}
    exec(source, namespace)  # noqa: S102 - the test's own fixed source
    coefficients = namespace["result"].coefficients
    return {"numerator": [float(x).hex() for x in coefficients.numerator],
            "denominator": [float(x).hex() for x in coefficients.denominator],
            "gamma": float(namespace["result"].gamma).hex()}


def _fingerprint_in_fresh_interpreter(source: str, hash_seed: str) -> dict:
    environment = dict(os.environ, PYTHONHASHSEED=hash_seed)
    completed = subprocess.run([sys.executable, "-c", source + FINGERPRINT], env=environment,
                               capture_output=True, text=True, timeout=300, check=True)
    return json.loads(completed.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("method", list(SCRIPTS))
def test_same_inputs_give_the_same_filter_bit_for_bit(method: str) -> None:
    source = SCRIPTS[method]
    first = _fingerprint_here(source)
    assert float.fromhex(first["gamma"]) > 0.0
    assert _fingerprint_here(source) == first
    assert _fingerprint_in_fresh_interpreter(source, hash_seed="12345") == first

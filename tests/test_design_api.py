"""design(): exact structure of every returned filter, verification, and clear errors."""

from __future__ import annotations

import control
import numpy as np
import pytest

import qconvex
from qconvex import (
    Design,
    InfeasibleError,
    InnerLoopProblem,
    InvalidStructureError,
    Status,
    Structure,
    available_methods,
    design,
    evaluate,
    integral_weight,
    makeweight,
)
from qconvex.pipeline import ROUTES, make_route

s = control.tf("s")
ROBUST = makeweight(0.01, 100.0, 4.0)
METHODS = ("binomial", "butterworth", "bessel")
STRUCTURES = [Structure(1, 1, 0), Structure(2, 2, 0), Structure(2, 1, 1), Structure(3, 2, 1),
              Structure(3, 1, 2), Structure(4, 2, 2)]


@pytest.fixture(scope="module")
def designs() -> dict:
    """One design per (method, structure), W_C with q + 1 exact integrators.

    A coarse scan and a loose bandwidth tolerance keep this fast; the structure and
    verification checks do not depend on how well the bandwidth is tuned.
    """
    results = {}
    for structure in STRUCTURES:
        problem = InnerLoopProblem(integral_weight(structure.internal_model_order, 10.0), ROBUST)
        for method in METHODS:
            results[method, structure] = design(problem, structure, method=method, scan_points=13,
                                                tolerance=1e-3)
    return results


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("structure", STRUCTURES, ids=str)
def test_returned_filter_has_the_exact_structure(designs, method: str, structure: Structure) -> None:
    result = designs[method, structure]
    # read the coefficients back from the python-control object: descending powers
    numerator = np.asarray(result.q_filter.num[0][0], dtype=float)
    denominator = np.asarray(result.q_filter.den[0][0], dtype=float)
    assert numerator[0] != 0.0 and denominator[0] != 0.0  # no leading zeros
    b, a = numerator[::-1], denominator[::-1]  # ascending: b_0.., a_0..
    n, k, q = structure.order, structure.relative_degree, structure.internal_model_order
    assert a.size - 1 == n
    assert a.size - b.size == k  # exact relative degree
    for i in range(q + 1):
        assert b[i] == a[i], f"a_{i} != b_{i}: {a[i]!r} vs {b[i]!r}"  # bit for bit
    assert result.coefficients.internal_model_order >= q
    assert result.coefficients.has_structure(structure)
    assert result.structure == structure and result.method == method


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("structure", STRUCTURES, ids=str)
def test_reported_gamma_is_the_independent_evaluation(designs, method: str, structure: Structure) -> None:
    result = designs[method, structure]
    again = evaluate(result.problem, result.q_filter)
    assert result.gamma == again.gamma > 0
    assert result.evaluation == again
    assert result.robustness_norm == again.robustness_norm < 1
    assert result.evaluation.exact and result.evaluation.feasible
    assert result.status in (Status.CONVERGED, Status.ITERATION_LIMIT)
    assert result.bracket.lower == result.gamma


def test_design_properties(designs) -> None:
    result = designs["binomial", Structure(3, 2, 1)]
    f = result.coefficients
    sensitivity = result.sensitivity
    np.testing.assert_array_equal(np.asarray(sensitivity.num[0][0])[::-1], f.sensitivity_numerator())
    omega = np.logspace(-1, 3, 9)
    values = np.array([complex(result.q_state_space(1j * w)) for w in omega])
    np.testing.assert_allclose(values, f.response(omega), rtol=1e-9)
    text = result.summary()
    for expected in ("method", "binomial", "Omega(n=3, k=2, q=1)", "gamma (verified)", f"{result.gamma:.6g}",
                     "bandwidth", "status"):
        assert expected in text
    assert "scan bandwidths" not in text
    assert repr(result).startswith("Design(method='binomial', structure=Omega(n=3, k=2, q=1), gamma=")
    assert str(result) == text
    assert isinstance(result, Design)


def test_docstring_example_of_design() -> None:
    problem = InnerLoopProblem(integral_weight(0), makeweight(0.01, 100.0, 4.0))
    result = design(problem, Structure(2, 2, 0), method="binomial")
    assert result.gamma > 0 and result.q_filter.den[0][0].size == 3


def test_available_methods_and_routes() -> None:
    assert available_methods() == tuple(ROUTES)
    assert set(METHODS) <= set(available_methods())
    with pytest.raises(TypeError):
        ROUTES["new"] = object  # read-only mapping
    route = make_route("bessel", {"scan_points": 11, "max_evaluations": 30})
    assert route.scan_points == 11 and route.name == "bessel"


def test_design_does_not_modify_inputs() -> None:
    performance, robust = integral_weight(1, 10.0), makeweight(0.01, 100.0, 4.0)
    before = [np.array(x) for x in (performance.num[0][0], performance.den[0][0], robust.num[0][0])]
    design(InnerLoopProblem(performance, robust), Structure(2, 1, 1), method="binomial")
    after = [np.array(x) for x in (performance.num[0][0], performance.den[0][0], robust.num[0][0])]
    for old, new in zip(before, after):
        np.testing.assert_array_equal(old, new)


# ---------------------------------------------------------------------------- errors


GOOD = InnerLoopProblem(integral_weight(0, 10.0), ROBUST)


def test_unknown_method() -> None:
    with pytest.raises(ValueError, match=r"unknown method 'socp-magic'; choose one of \('binomial'"):
        design(GOOD, Structure(2, 2, 0), method="socp-magic")


def test_unknown_option_lists_the_valid_ones() -> None:
    with pytest.raises(TypeError, match=r"design\(method='binomial'\) got unknown option\(s\) \['bandwith'\] "
                                        r"\(did you mean 'bandwidth'\?\); valid options: \['bandwidth', 'bandwidth_range'"):
        design(GOOD, Structure(2, 2, 0), method="binomial", bandwith=10.0)


def test_problem_and_structure_types() -> None:
    with pytest.raises(TypeError, match=r"problem must be an InnerLoopProblem, got tuple"):
        design((integral_weight(0), ROBUST), Structure(2, 2, 0), method="binomial")
    with pytest.raises(TypeError, match=r"structure must be a Structure, got tuple"):
        design(GOOD, (2, 2, 0), method="binomial")


def test_robustness_weight_at_low_frequency_too_large() -> None:
    problem = InnerLoopProblem(integral_weight(0, 10.0), makeweight(1.2, 100.0, 4.0, crossover_gain=2.0))
    with pytest.raises(InfeasibleError, match=r"\|W_TD\(0\)\| = 1\.2 >= 1, but every Q in Omega\(n, k, q\) "
                                              r"has Q\(0\) = 1"):
        problem.check_structure(Structure(2, 2, 0))
    with pytest.raises(InfeasibleError, match=r"\|W_TD\(0\)\| = 1\.2 >= 1"):
        design(problem, Structure(2, 2, 0), method="binomial")


def test_robustness_weight_exactly_one_at_dc() -> None:
    problem = InnerLoopProblem(integral_weight(0, 10.0), control.tf([1.0], [1.0]))
    with pytest.raises(InfeasibleError, match=r"\|W_TD\(0\)\| = 1 >= 1"):
        design(problem, Structure(1, 1, 0), method="binomial")


def test_improper_robustness_row_is_rejected_before_design() -> None:
    problem = InnerLoopProblem(integral_weight(0, 10.0), 0.01 * (s / 50 + 1) ** 2)
    with pytest.raises(InvalidStructureError, match=r"W_TD grows like s\^2 but Omega\(n=1, k=1, q=0\) has "
                                                    r"relative degree k=1: W_TD Q is improper.*relative_degree >= 2"):
        problem.check_structure(Structure(1, 1, 0))
    with pytest.raises(InvalidStructureError, match=r"W_TD grows like s\^2"):
        design(problem, Structure(1, 1, 0), method="binomial")
    # k = 2 is fine and the W_TD Q row is biproper
    assert design(problem, Structure(2, 2, 0), method="binomial").gamma > 0


def test_too_many_integrators_for_the_internal_model_order() -> None:
    problem = InnerLoopProblem(integral_weight(2, 10.0), ROBUST)  # 3 integrators
    with pytest.raises(InvalidStructureError, match=r"W_C has 3 integrators at s = 0 but Omega\(n=2, k=1, q=1\) "
                                                    r"gives 1 - Q only q \+ 1 = 2 zeros.*internal_model_order >= 2"):
        problem.check_structure(Structure(2, 1, 1))
    with pytest.raises(InvalidStructureError, match=r"W_C has 3 integrators"):
        design(problem, Structure(2, 1, 1), method="binomial")
    # the regularised weight (8) is accepted for the same structure
    regularised = InnerLoopProblem(integral_weight(2, 10.0, regularisation=0.1), ROBUST)
    assert design(regularised, Structure(2, 1, 1), method="binomial").gamma > 0


def test_error_classes_subclass_the_builtins() -> None:
    assert issubclass(qconvex.InvalidStructureError, ValueError)
    assert issubclass(qconvex.InvalidWeightError, ValueError)
    assert issubclass(qconvex.InvalidGridError, ValueError)
    assert issubclass(qconvex.InfeasibleError, ValueError)
    assert issubclass(qconvex.SolverError, RuntimeError)
    assert issubclass(qconvex.TimeLimitError, TimeoutError)
    for cls in (qconvex.InvalidStructureError, qconvex.InfeasibleError, qconvex.SolverError, qconvex.TimeLimitError):
        assert issubclass(cls, qconvex.QconvexError)
    error = qconvex.SolverError("boom", status=Status.SOLVER_FAILED)
    assert error.status is Status.SOLVER_FAILED and error.bracket is None and error.statistics is None


# ------------------------------------------------- design() verifies what routes return


from dataclasses import dataclass  # noqa: E402
from types import MappingProxyType  # noqa: E402
from typing import ClassVar  # noqa: E402

import qconvex.pipeline as pipeline_module  # noqa: E402
from qconvex import SolverError, make_q_filter  # noqa: E402
from qconvex.qfilter import FilterCoefficients  # noqa: E402
from qconvex.results import RouteDetails  # noqa: E402
from qconvex.routes.base import Route, RouteOutcome  # noqa: E402



@dataclass(frozen=True)
class _FakeRoute(Route):
    """A route returning a fixed (possibly wrong) filter, to test design()'s checks."""

    name: ClassVar[str] = "fake"
    kind: str = "wrong_q"
    time_limit: float | None = None

    def solve(self, problem, structure, deadline) -> RouteOutcome:
        if self.kind == "solver_error":
            raise SolverError("the fake solver failed")
        if self.kind == "wrong_q":  # a_1 != b_1 although q = 1 is requested
            f = FilterCoefficients(np.array([1.0, 0.29]), np.array([1.0, 0.3, 0.03, 0.001]))
        elif self.kind == "wrong_k":
            f = make_q_filter(np.array([1.0, 0.3, 0.03, 0.001]), [0.01], Structure(3, 1, 1))
        else:  # "unstable": right structure, pole in the right half plane
            f = make_q_filter(np.array([1.0, -0.3, 0.03]), [], Structure(2, 2, 0))
        return RouteOutcome(f, claimed_gamma=123.0, upper_bound=None, n_solves=1, n_iterations=1,
                            status=Status.CONVERGED, message="", details=RouteDetails())


@pytest.fixture()
def fake_route(monkeypatch):
    monkeypatch.setattr(pipeline_module, "ROUTES", MappingProxyType({**pipeline_module.ROUTES, "fake": _FakeRoute}))


@pytest.mark.parametrize(
    ("kind", "structure", "match"),
    [
        ("wrong_q", Structure(3, 2, 1), r"method 'fake' returned a filter outside Omega\(n=3, k=2, q=1\): "
                                        r"a_i = b_i holds only for i <= 0 < q = 1"),
        ("wrong_k", Structure(3, 2, 1), r"relative degree 1 != k = 2"),
    ],
)
def test_a_route_returning_the_wrong_structure_is_reported(fake_route, kind, structure, match) -> None:
    problem = InnerLoopProblem(integral_weight(1, 10.0), ROBUST)
    with pytest.raises(InvalidStructureError, match=match):
        design(problem, structure, method="fake", kind=kind)


def test_a_route_returning_an_unstable_filter_fails_verification(fake_route) -> None:
    with pytest.raises(InfeasibleError, match=r"method 'fake' returned a filter that fails verification: "
                                              r"Q is unstable") as caught:
        design(GOOD, Structure(2, 2, 0), method="fake", kind="unstable")
    assert caught.value.status is Status.INFEASIBLE
    assert caught.value.statistics.n_solves == 1


def test_a_solver_error_gets_statistics(fake_route) -> None:
    with pytest.raises(SolverError, match=r"the fake solver failed") as caught:
        design(GOOD, Structure(2, 2, 0), method="fake", kind="solver_error")
    assert caught.value.statistics is not None
    assert caught.value.statistics.status is Status.SOLVER_FAILED


def test_design_plot_smoke(designs) -> None:
    figure = designs["bessel", Structure(3, 1, 2)].plot()
    axes = figure.get_axes()
    assert len(axes) == 2
    assert axes[0].get_ylabel() == "|Q(jω)| [dB]" and axes[1].get_ylabel() == "|1 − Q(jω)| [dB]"
    assert axes[1].get_xlabel() == "frequency ω [rad/s]"
    assert figure.legends and not axes[0].get_legend()  # the legend is outside the axes

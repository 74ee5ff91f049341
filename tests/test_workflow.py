"""The research workflow: typed errors and one-line CLI errors, honest labels, a quiet
console, sweeps over the user's own problems that stream to a store and resume.

Designs here are small (binomial filters with a short bandwidth scan, fixed poles)
so that the module runs in seconds.
"""

from __future__ import annotations

import concurrent.futures
import functools
import io
import json
import math
import sys
import warnings
from pathlib import Path

import control
import pytest

import qconvex
from qconvex import (ClosedLoopProblem, InnerLoopProblem, Structure, design, integral_weight,
                     makeweight)
from qconvex.cases import load_case
from qconvex.cli import format_table, main
from qconvex.compare import Comparison, ComparisonRow, Variant, compare
from qconvex.errors import did_you_mean
from qconvex.pipeline import make_route, run_route
from qconvex.progress import ProgressBar, progress_enabled
from qconvex.routes.classical import BinomialRoute
from qconvex.sweep import SweepRow, SweepSpec, SweepStore, SweepTable, sweep, sweep_jobs

GOOD = InnerLoopProblem(integral_weight(0, 10.0), makeweight(0.01, 100.0, 4.0))
#: Options that make a binomial design take a few tenths of a second.
QUICK = {"scan_points": (5,), "max_evaluations": (12,)}
#: The same as keyword options of design().
QUICK_OPTIONS = {name: values[0] for name, values in QUICK.items()}


# ------------------------------------------------------------------ API errors


@pytest.mark.parametrize("call, error, builtin, message", [
    (lambda: design(GOOD, Structure(2, 2, 0), method="socpp"), qconvex.UnknownNameError, ValueError,
     r"unknown method 'socpp' \(did you mean 'socp'\?\); choose one of"),
    (lambda: design(GOOD, Structure(2, 2, 0), method="binomial", time_limt=5),
     qconvex.UnknownOptionError, TypeError,
     r"got unknown option\(s\) \['time_limt'\] \(did you mean 'time_limit'\?\); valid options"),
    (lambda: design(GOOD, Structure(2, 2, 0), method="binomial", time_limit=0),
     qconvex.InvalidOptionError, ValueError, r"time_limit must be a positive number of seconds or None, "
                                             r"got 0; give a finite number"),
    (lambda: design(GOOD, Structure(2, 2, 0), method="binomial", bandwidth_range=(5.0, 1.0)),
     qconvex.InvalidOptionError, ValueError, r"design\(method='binomial'\): bandwidth_range must be"),
    (lambda: design(GOOD, (2, 2, 0), method="binomial"), qconvex.InvalidArgumentError, TypeError,
     r"structure must be a Structure, got tuple"),
    (lambda: design("joint", Structure(2, 2, 0), method="binomial"), qconvex.InvalidArgumentError,
     TypeError, r"problem must be an InnerLoopProblem, got str"),
    (lambda: load_case("two_inertia"), qconvex.UnknownNameError, ValueError,
     r"unknown case 'two_inertia' \(did you mean 'two_inertia_joint'\?\)"),
    (lambda: make_route("socp", {"cone_form": "diagonal"}), qconvex.InvalidOptionError, ValueError,
     r"design\(method='socp'\): "),
])
def test_every_deliberate_error_is_a_qconvex_error_with_its_builtin(call, error, builtin, message):
    with pytest.raises(error, match=message) as caught:
        call()
    assert isinstance(caught.value, qconvex.QconvexError) and isinstance(caught.value, builtin)


def test_closed_loop_option_errors_are_qconvex_errors():
    s = control.tf("s")
    problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
                                0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    with pytest.raises(qconvex.InvalidOptionError, match="formulation must be one of"):
        design(problem, Structure(4, 2, 1), "socp", formulation="paper")
    with pytest.raises(qconvex.InvalidOptionError,
                       match=r"method 'binomial' goes through \(29\): use formulation='sufficient'"):
        design(problem, Structure(4, 2, 1), "binomial", formulation="direct")


def test_method_names_are_case_insensitive():
    result = design(GOOD, Structure(2, 2, 0), method=" Binomial", **QUICK_OPTIONS)
    assert result.method == "binomial"
    assert qconvex.pipeline.route_class("SOCP").name == "socp"


def test_did_you_mean_suggests_only_near_misses():
    assert did_you_mean("butterwort", ["butterworth", "bessel"]) == " (did you mean 'butterworth'?)"
    assert did_you_mean("TIME_LIMT", ["time_limit"]) == " (did you mean 'time_limit'?)"
    assert did_you_mean("wobble", ["time_limit", "tolerance"]) == ""
    assert did_you_mean(3, ["time_limit"]) == ""


# --------------------------------------------------------------------- the CLI


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _spec(tmp_path: Path, options: str = "", method: str = "binomial") -> Path:
    spec = tmp_path / "spec.toml"
    spec.write_text(f'method = "{method}"\n[structure]\norder = 2\nrelative_degree = 2\n'
                    'internal_model_order = 0\n[problem]\ncase = "two_inertia_joint"\n'
                    f'[options]\nscan_points = 5\nmax_evaluations = 12\n{options}')
    return spec


def test_design_with_a_zero_time_limit_exits_2_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["design", str(_spec(tmp_path, "time_limit = 0\n"))]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("qconvex design: error: invalid spec ")
    assert "[options] time_limit must be a positive number of seconds or None, got 0" in line


def test_design_with_a_misspelt_method_suggests_the_name(tmp_path, capsys):
    assert main(["design", str(_spec(tmp_path, method="binomal"))]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "field 'method' = 'binomal' (did you mean 'binomial'?)" in line


def test_a_missing_spec_file_is_one_line(tmp_path, capsys):
    assert main(["design", str(tmp_path / "nope.toml")]) == 2
    assert "not found" in _one_error_line(capsys.readouterr().err)


def test_compare_with_a_zero_time_limit_exits_2_before_any_worker(tmp_path, capsys):
    code = main(["compare", "--case", "hdd_fpw", "--methods", "binomial", "--internal-model-orders", "0",
                 "--time-limit", "0", "--output", str(tmp_path), "--workers", "2"])
    assert code == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("qconvex compare: error: time_limit must be a positive number")
    assert not (tmp_path / "comparison.md").exists()


def _raise_in_worker(job):
    raise qconvex.InvalidWeightError(f"W_TD of {job.case} is unstable (a pole at s = 3)\nfix it")


def test_an_error_raised_in_a_worker_process_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    import qconvex.compare

    monkeypatch.setattr(qconvex.compare, "run_comparison_job", _raise_in_worker)
    code = main(["compare", "--case", "hdd_fpw", "two_inertia_joint", "--methods", "binomial",
                 "--internal-model-orders", "0", "--output", str(tmp_path), "--workers", "2", "--quiet"])
    assert code == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("qconvex compare: error: W_TD of ") and line.endswith("(a pole at s = 3) fix it")


def test_demo_suggests_a_method_for_a_near_miss(tmp_path, capsys):
    assert main(["demo", "--output", str(tmp_path), "--methods", "binomal"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "unknown method(s) ['binomal'] (did you mean 'binomial'?)" in line


def test_a_search_that_finds_no_design_exits_1_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "spec.toml"
    spec.write_text('method = "binomial"\n[structure]\norder = 2\nrelative_degree = 2\n'
                    'internal_model_order = 0\n[problem.performance_weight]\ntype = "integral"\n'
                    'internal_model_order = 0\n[problem.robustness_weight]\ntype = "transfer_function"\n'
                    'numerator = [2.0]\ndenominator = [1.0]\n'
                    '[options]\nscan_points = 5\nmax_evaluations = 12\n')
    assert main(["design", str(spec)]) == 1
    assert _one_error_line(capsys.readouterr().err).startswith("qconvex design: no design: InfeasibleError")


def test_design_writes_into_the_working_directory_or_output(tmp_path, capsys, monkeypatch):
    specs = tmp_path / "examples"
    specs.mkdir()
    spec = _spec(specs)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["design", str(spec)]) == 0
    assert (work / "spec.design.json").exists() and (work / "spec.design.png").exists()
    assert not (specs / "spec.design.json").exists()
    assert main(["design", str(spec), "--output", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "spec.design.json").exists()
    assert "wrote " + str(tmp_path / "out" / "spec.design.png") in capsys.readouterr().out


def test_sweep_command_streams_to_a_store_and_resumes(tmp_path, capsys):
    spec = tmp_path / "sweep.toml"
    spec.write_text('cases = ["two_inertia_joint", "hdd_fpw"]\nmethods = ["binomial"]\n'
                    'internal_model_orders = [0]\n[options]\nscan_points = [5]\nmax_evaluations = [12]\n')
    store = tmp_path / "rows.jsonl"
    arguments = ["sweep", str(spec), "--serial", "--store", str(store), "--output", str(tmp_path), "--quiet"]
    assert main(arguments) == 0
    assert len(store.read_text().splitlines()) == 2
    capsys.readouterr()
    assert main(arguments) == 0
    out = capsys.readouterr().out
    assert f"2 rows, 2 taken from {store}" in out
    assert len(store.read_text().splitlines()) == 2  # nothing run again
    assert (tmp_path / "sweep.sweep.csv").exists()


# ----------------------------------------------------------------------- labels


@pytest.fixture(scope="module")
def full_order_hinf():
    return design(load_case("two_inertia_joint").inner_loop_problem(1), Structure(5, 2, 1), method="hinf")


def test_a_design_reports_the_structure_of_the_filter_it_returns(full_order_hinf):
    result = full_order_hinf
    order = result.coefficients.order
    assert order > 5
    assert result.structure == Structure(order, 2, 1)
    assert result.requested_structure == Structure(5, 2, 1)
    summary = result.summary()
    assert f"structure                     Omega(n={order}, k=2, q=1)" in summary
    assert f"Omega(n=5, k=2, q=1) (n = 5 not honoured: the filter has order {order})" in summary
    restored = qconvex.design_from_json(result.to_json())
    assert restored.structure == result.structure and restored.requested_structure == Structure(5, 2, 1)


def test_a_direct_hinf_design_of_20_reports_the_order_of_its_filter():
    s = control.tf("s")
    problem = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
                                0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    result = design(problem, Structure(3, 2, 1), "hinf", formulation="direct")
    assert result.structure.order == result.coefficients.order > 3


def test_tables_and_legends_show_the_order_of_the_returned_filter(full_order_hinf):
    from qconvex.plotting import design_label

    order = full_order_hinf.coefficients.order
    table = format_table([full_order_hinf])
    assert "| order " in table.splitlines()[0]
    assert f"{order}* (asked 5)" in table and "full-order H-infinity synthesis" in table
    assert design_label(full_order_hinf).startswith(f"hinf Ω({order}, 2, 1) [full order; n = 5 asked]")


def test_compare_rows_carry_the_returned_and_the_requested_structure():
    result = compare(["two_inertia_joint"], [1], [Variant("hinf (full order)", "hinf")], max_workers=1,
                     progress_bar=False)
    (row,) = result.rows
    assert row.requested_structure == "Omega(n=5, k=2, q=1)"
    assert row.structure == f"Omega(n={row.order}, k=2, q=1)" and row.order > 5
    assert f"| {row.order} (asked 5) |" in result.to_markdown()


def test_a_column_that_does_not_apply_is_na_with_a_footnote():
    row = ComparisonRow(case="two_inertia_joint", internal_model_order=1, label="socp (20) direct",
                        method="socp", structure="Omega(n=5, k=2, q=1)", order=5, gamma_29=0.0,
                        robustness_norm=28350.6, gamma_20=3617.0, robust_stability_norm=0.9997,
                        status="converged")
    text = Comparison((row,)).to_markdown()
    assert "| n/a¹ | 3617 |" in text
    assert "¹ gamma (29) n/a: ||W_TD Q||_inf >= 1" in text
    assert "| 0 | 3617 |" not in text


# ---------------------------------------------------------------- a quiet console


class _WarningRoute(BinomialRoute):
    """A binomial route whose solver warns (as cvxpy does) and deprecates something."""

    def solve(self, problem, structure, deadline):
        for _ in range(3):
            warnings.warn("Solution may be inaccurate. Try another solver.", UserWarning)
        warnings.warn("an old keyword", DeprecationWarning)
        return super().solve(problem, structure, deadline)


def test_solver_warnings_go_to_the_statistics_not_the_console():
    route = _WarningRoute(**QUICK_OPTIONS)
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        _, statistics = run_route(route, GOOD, Structure(2, 2, 0))
    assert statistics.warnings == ("Solution may be inaccurate. Try another solver. (x3)",)
    assert [str(w.message) for w in shown] == ["an old keyword"]  # other warnings still reach the caller


def test_an_lmi_design_at_the_fixed_pole_optimum_is_converged_and_quiet():
    problem = load_case("two_inertia_joint").inner_loop_problem(0)
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        result = design(problem, Structure(4, 2, 0), method="lmi", time_limit=30.0)
    assert not [w for w in shown if issubclass(w.category, UserWarning)]
    assert result.status.value == "converged", result.statistics.message
    socp = design(problem, Structure(4, 2, 0), method="socp", time_limit=30.0)
    assert result.gamma == pytest.approx(socp.gamma, rel=1e-3)


def test_a_converged_classical_design_carries_no_bracket_note():
    problem = load_case("two_inertia_joint").inner_loop_problem(1)
    result = design(problem, Structure(3, 2, 1), method="butterworth")
    assert result.status.value == "converged"
    assert result.evaluation.message == "" and "did not close" not in result.summary()


def test_the_reduced_hinf_summary_says_why_gamma_need_not_grow_with_n():
    problem = load_case("two_inertia_joint").inner_loop_problem(0)
    result = design(problem, Structure(4, 2, 0), method="hinf", reduce_order=True)
    assert "does not maximise gamma at the new order, so gamma need not grow with n" in result.summary()


def test_a_sweep_table_explains_a_reduced_hinf_that_gets_worse_with_n():
    def row(index, order, gamma):
        return SweepRow(index=index, problem="hdd_nss_v1", kind="(29)", parameters=(), method="hinf",
                        order=order, relative_degree=2, internal_model_order=0,
                        options=(("reduce_order", True),), gamma=gamma, claimed_gamma=None,
                        robustness_norm=0.99, result_order=float(order), status="converged",
                        n_solves=50, wall_time=0.1)

    text = SweepTable((row(0, 4, 0.748), row(1, 5, 0.617))).to_markdown()
    assert "gamma falls from 0.748 at n = 4 to 0.617 at n = 5" in text
    assert "does not maximise gamma at order n" in text


# ---------------------------------------------------------------------- sweeps

#: Problems built by the counting factory (the test's record of designs run).
BUILT: list[dict] = []
#: Build number at which the counting factory interrupts (None: never).
INTERRUPT_AT: list[int | None] = [None]


def counting_joint(corner, q):
    """A user problem factory that counts its calls (and can simulate a Ctrl-C)."""
    BUILT.append({"corner": corner, "q": q})
    if INTERRUPT_AT[0] is not None and len(BUILT) == INTERRUPT_AT[0]:
        raise KeyboardInterrupt
    return InnerLoopProblem(integral_weight(q, 10.0), makeweight(0.01, corner, 4.0, order=2))


def logging_joint(corner, q, log=""):
    """A user problem factory that appends a line to ``log`` per call (any process)."""
    with open(log, "a", encoding="utf-8") as handle:
        handle.write(f"{corner} {q}\n")
    return InnerLoopProblem(integral_weight(q, 10.0), makeweight(0.01, corner, 4.0, order=2))


def _study(**changes) -> SweepSpec:
    values = dict(problems={"joint": counting_joint}, methods=("binomial",), internal_model_orders=(0, 1),
                  relative_degrees=(2,), parameters={"corner": (100.0, 300.0)}, options=QUICK,
                  time_limit=20.0)
    values.update(changes)
    return SweepSpec(**values)


def _same(table_a: SweepTable, table_b: SweepTable) -> bool:
    return json.dumps(table_a.records(include_time=False), default=str) == \
        json.dumps(table_b.records(include_time=False), default=str)


def test_a_factory_with_a_parameter_axis_gives_one_row_per_combination():
    BUILT.clear()
    INTERRUPT_AT[0] = None
    table = sweep(_study(), parallel=False)
    assert [(row.problem, dict(row.parameters)["corner"], row.internal_model_order) for row in table.rows] == \
        [("joint", 100.0, 0), ("joint", 100.0, 1), ("joint", 300.0, 0), ("joint", 300.0, 1)]
    assert BUILT == [{"corner": 100.0, "q": 0}, {"corner": 100.0, "q": 1},
                     {"corner": 300.0, "q": 0}, {"corner": 300.0, "q": 1}]
    assert all(row.succeeded and row.gamma > 0 for row in table.rows)
    # a larger corner frequency of W_TD leaves more room: gamma grows with it
    assert table.rows[2].gamma > table.rows[0].gamma
    assert "| corner |" in table.to_markdown().splitlines()[0]
    assert "parameter.corner" in table.records()[0]


def test_an_interrupted_sweep_resumes_from_its_store_and_skips_the_done_rows(tmp_path):
    store = tmp_path / "study.jsonl"
    BUILT.clear()
    INTERRUPT_AT[0] = 3  # Ctrl-C while the third problem is being built
    with pytest.raises(KeyboardInterrupt):
        sweep(_study(), parallel=False, store=store)
    assert len(store.read_text().splitlines()) == 2
    BUILT.clear()
    INTERRUPT_AT[0] = None
    resumed = sweep(_study(), parallel=False, store=store)
    assert resumed.resumed == 2 and len(resumed.rows) == 4
    assert BUILT == [{"corner": 300.0, "q": 0}, {"corner": 300.0, "q": 1}]  # only the rows not done
    BUILT.clear()
    again = sweep(_study(), parallel=False, store=store)
    assert BUILT == [] and again.resumed == 4
    assert _same(again, sweep(_study(), parallel=False))


def test_a_parallel_sweep_on_two_workers_resumes_too(tmp_path):
    log = tmp_path / "built.txt"
    factory = functools.partial(logging_joint, log=str(log))
    store = tmp_path / "study.jsonl"
    first = sweep(_study(problems={"joint": factory}, parameters={"corner": (100.0,)}), parallel=False,
                  store=store)
    assert len(first.rows) == 2 and len(log.read_text().splitlines()) == 2
    table = sweep(_study(problems={"joint": factory}, parameters={"corner": (100.0, 300.0, 1000.0)}),
                  max_workers=2, store=store)
    assert table.resumed == 2 and len(table.rows) == 6
    assert sorted(log.read_text().splitlines()[2:]) == ["1000.0 0", "1000.0 1", "300.0 0", "300.0 1"]
    assert len(store.read_text().splitlines()) == 6


def test_a_line_cut_by_an_interruption_is_run_again(tmp_path):
    store = tmp_path / "study.jsonl"
    BUILT.clear()
    sweep(_study(parameters={"corner": (100.0,)}), parallel=False, store=store)
    lines = store.read_text().splitlines()
    store.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    BUILT.clear()
    table = sweep(_study(parameters={"corner": (100.0,)}), parallel=False, store=store)
    assert table.resumed == 1 and BUILT == [{"corner": 100.0, "q": 1}]


def test_failed_rows_have_nan_figures_everywhere(tmp_path):
    # |W_TD(0)| = 2 >= 1 for the second corner: no Q of (2) can meet ||W_TD Q|| < 1
    def joint(corner, q):
        robustness = makeweight(0.01, corner, 4.0, order=2) if corner < 200 else control.tf([2.0], [1.0])
        return InnerLoopProblem(integral_weight(q, 10.0), robustness)

    table = sweep(_study(problems={"joint": joint}, internal_model_orders=(0,)), parallel=False,
                  store=tmp_path / "s.jsonl")
    good, bad = table.rows
    assert good.succeeded and not bad.succeeded
    assert bad.error.startswith("InfeasibleError: |W_TD(0)| = 2 >= 1")
    assert all(math.isnan(value) for value in (bad.gamma, bad.robustness_norm, bad.result_order))
    assert bad.status == "infeasible"
    assert json.loads(table.to_json())[1]["gamma"] is None
    assert table.to_csv().splitlines()[2].split(",")[8] == "nan"
    markdown = table.to_markdown()
    assert "| n/a | n/a | failed [e1] |" in markdown and "e1 row 1: InfeasibleError" in markdown
    restored = sweep(_study(problems={"joint": joint}, internal_model_orders=(0,)), parallel=False,
                     store=tmp_path / "s.jsonl")
    assert restored.resumed == 2 and math.isnan(restored.rows[1].gamma) and not restored.rows[1].succeeded


def test_a_sweep_takes_problem_objects_of_every_kind():
    from qconvex.sampled import SampledProblem, discrete_integral_weight, tustin_weight

    ts = 1e-3
    sampled = SampledProblem(discrete_integral_weight(0, 5.0, ts),
                             tustin_weight(makeweight(0.01, 300.0, 4.0), ts), ts)
    table = sweep(SweepSpec({"inner": GOOD, "sampled": sampled, "case": "hdd_fpw"}, ("binomial",),
                            relative_degrees=(2,), options=QUICK), parallel=False)
    assert [(row.problem, row.kind) for row in table.rows] == [
        ("inner", "(29)"), ("sampled", "(29) sampled"), ("case", "(29)")]
    assert all(row.succeeded for row in table.rows)
    s = control.tf("s")
    closed = ClosedLoopProblem(1 / s**2, (20 * s + 100) / (s / 200 + 1),
                               0.05 * (s / 10 + 1) / (s / 2000 + 1), integral_weight(1, 1.0))
    (row,) = sweep(SweepSpec([closed], ("socp",), (1,), extra_orders=(1,),
                             options={"poles": ("binomial",), "bandwidth": (100.0,)}), parallel=False).rows
    assert row.problem == "ClosedLoopProblem[0]" and row.kind == "(20)" and row.relative_degree == 2
    assert row.gamma == pytest.approx(design(closed, Structure(4, 2, 1), "socp", poles="binomial",
                                             bandwidth=100.0).gamma)


@pytest.mark.parametrize("changes, message", [
    ({"parameters": {"corners": (1.0,)}}, r"parameter axis 'corners' is taken by no problem factory "
                                          r"\(did you mean 'corner'\?\)"),
    ({"parameters": {}}, r"problem factory 'joint' needs parameter\(s\) \['corner'\]"),
    ({"problems": ["two_inertia_jiont"]}, r"problem 'two_inertia_jiont' is not a built-in case "
                                          r"\(did you mean 'two_inertia_joint'\?\)"),
    ({"problems": [GOOD, GOOD], "parameters": {}}, None),
    ({"problems": [42]}, r"problem 42 \(entry 0\) is not a case name"),
    ({"methods": ("Binomal",)}, r"unknown method\(s\) \['Binomal'\] \(did you mean 'binomial'\?\)"),
    ({"time_limit": 0}, r"field 'time_limit': time_limit must be a positive number"),
])
def test_bad_study_specs_are_rejected_before_any_design(changes, message):
    if message is None:  # two objects get distinct names
        assert {job.problem for job in sweep_jobs(_study(**changes))} == \
            {"InnerLoopProblem[0]", "InnerLoopProblem[1]"}
        return
    with pytest.raises(qconvex.InvalidSpecError, match=message):
        sweep_jobs(_study(**changes))


def test_to_dataframe_without_pandas_says_what_to_install(monkeypatch):
    table = SweepTable(())
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(qconvex.MissingDependencyError, match=r"pip install 'qconvex\[tables\]'") as caught:
        table.to_dataframe()
    assert isinstance(caught.value, ModuleNotFoundError)


def test_to_dataframe_has_nan_for_failed_rows():
    pandas = pytest.importorskip("pandas")
    row = SweepRow(index=0, problem="p", kind="(29)", parameters=(("corner", 1.0),), method="binomial",
                   order=2, relative_degree=2, internal_model_order=0, options=(), gamma=math.nan,
                   claimed_gamma=math.nan, robustness_norm=math.nan, result_order=math.nan,
                   status="error", n_solves=0, wall_time=0.0, error="InfeasibleError: no")
    frame = SweepTable((row,)).to_dataframe()
    assert pandas.isna(frame.loc[0, "gamma"]) and frame.loc[0, "parameter.corner"] == 1.0


# -------------------------------------------------------- progress and workers


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bars_only_on_a_terminal_and_not_when_quiet():
    assert progress_enabled(None, io.StringIO()) is False
    assert progress_enabled(None, _Terminal()) is True
    assert progress_enabled(False, _Terminal()) is False


def test_a_progress_bar_goes_to_stderr(capsys):
    table = sweep(_study(problems=["two_inertia_joint"], parameters={}, internal_model_orders=(0,)),
                  parallel=False, progress=True)
    captured = capsys.readouterr()
    assert len(table.rows) == 1 and "sweep" in captured.err and "1/1" in captured.err
    assert captured.out == ""
    with ProgressBar(2, "quiet", enabled=False) as bar:
        bar.update()
    assert capsys.readouterr().err == ""


def _blas_threads(_: object = None) -> list[int]:
    from threadpoolctl import threadpool_info

    return [pool["num_threads"] for pool in threadpool_info() if pool.get("user_api") == "blas"]


def test_worker_processes_run_blas_on_one_thread():
    from qconvex.workers import submit, worker_pool

    pool = worker_pool(1)
    try:
        threads = submit(pool, _blas_threads, None).result(timeout=60)
    finally:
        pool.shutdown()
    assert threads and set(threads) == {1}


INTERRUPTED_STUDY = '''
import os, sys, time
from qconvex import InnerLoopProblem, integral_weight, makeweight
from qconvex.sweep import SweepSpec, sweep


def slow(index, q):
    if index >= 2 and os.environ.get("STUDY_SLOW"):
        time.sleep(60)  # a design that would keep the workers busy long after Ctrl-C
    return InnerLoopProblem(integral_weight(q, 10.0), makeweight(0.01, 100.0 + index, 4.0))


if __name__ == "__main__":
    spec = SweepSpec({"slow": slow}, ("binomial",), relative_degrees=(2,),
                     parameters={"index": tuple(range(6))},
                     options={"scan_points": (5,), "max_evaluations": (12,)})
    table = sweep(spec, max_workers=2, store="study.jsonl")
    print(f"rows {len(table.rows)} resumed {table.resumed}")
'''


def test_ctrl_c_stops_a_parallel_sweep_at_once_and_the_rerun_resumes(tmp_path):
    import os
    import signal
    import subprocess
    import time

    script = tmp_path / "study.py"
    script.write_text(INTERRUPTED_STUDY)
    store = tmp_path / "study.jsonl"
    env = {**os.environ, "STUDY_SLOW": "1"}
    process = subprocess.Popen([sys.executable, str(script)], cwd=tmp_path, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not store.exists() or len(store.read_text().splitlines()) < 2):
        time.sleep(0.1)
    assert store.exists() and len(store.read_text().splitlines()) == 2
    time.sleep(0.5)  # the two workers are now in the slow designs
    interrupted = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=30)
    assert time.monotonic() - interrupted < 15  # the workers were stopped, not waited for
    assert process.returncode != 0 and "KeyboardInterrupt" in err
    assert "Exception ignored" not in err, err   # the pool ended cleanly
    assert len(store.read_text().splitlines()) == 2
    rerun = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                           timeout=120, env={k: v for k, v in os.environ.items() if k != "STUDY_SLOW"})
    assert rerun.returncode == 0, rerun.stderr
    assert "rows 6 resumed 2" in rerun.stdout
    assert len(store.read_text().splitlines()) == 6


#: The modules of the entry point and the tools: every error they raise on purpose is
#: a QconvexError (the algorithms' internal checks are not reached with user input).
ENTRY_MODULES = ("pipeline", "limits", "results", "plotting", "progress", "workers", "sweep", "compare",
                 "spec", "cli", "cases/__init__", "closed_loop/design", "sampled/design")


@pytest.mark.parametrize("module", ENTRY_MODULES)
def test_the_entry_modules_raise_no_bare_builtin_error(module):
    source = (Path(qconvex.__file__).parent / f"{module}.py").read_text(encoding="utf-8")
    bare = [line.strip() for line in source.splitlines()
            if line.strip().startswith(("raise ValueError(", "raise TypeError(", "raise RuntimeError("))]
    assert bare == []


def test_no_solver_warning_reaches_the_console_of_demo_or_compare(tmp_path, capfd):
    """The LMI's inaccurate solves at the optimum make cvxpy warn: neither the demo (in
    this process) nor compare (in a worker process) shows it.  The compare pool starts
    after an LMI design in this process: a worker forked from it would hang on its LMI
    solve (the workers come from a fork server instead)."""
    assert main(["demo", "--output", str(tmp_path / "demo"), "--internal-model-orders", "0",
                 "--methods", "lmi", "--quiet"]) == 0
    out, err = capfd.readouterr()
    assert "Warning" not in err and "inaccurate" not in err + out
    assert "| lmi    | Omega(n=4, k=2, q=0) | 4     |" in out and "converged" in out
    assert main(["compare", "--case", "two_inertia_joint", "--internal-model-orders", "0", "--methods",
                 "lmi", "--output", str(tmp_path / "compare"), "--workers", "2", "--quiet"]) == 0
    out, err = capfd.readouterr()
    assert "Warning" not in err and "inaccurate" not in err + out


UNGUARDED_SCRIPT = """
print("top level runs", flush=True)
from qconvex import InnerLoopProblem, integral_weight, makeweight
from qconvex.sweep import SweepSpec, sweep

def joint(corner, q):
    return InnerLoopProblem(integral_weight(q, 10.0), makeweight(0.01, corner, 4.0, order=2))

table = sweep(SweepSpec({"joint": joint}, ("binomial",), relative_degrees=(2,),
                        parameters={"corner": (100.0, 300.0)},
                        options={"scan_points": (5,), "max_evaluations": (12,)}), max_workers=2)
print("gammas", [round(row.gamma, 3) for row in table.rows])
"""


def test_a_script_without_a_main_guard_sweeps_in_parallel_and_runs_once(tmp_path):
    import subprocess

    script = tmp_path / "study.py"
    script.write_text(UNGUARDED_SCRIPT)
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("top level runs") == 1  # the workers did not re-run the script
    gammas = json.loads(result.stdout.split("gammas", 1)[1].strip())
    assert len(gammas) == 2 and gammas[1] > gammas[0] > 0

"""The method comparison: rows verified independently, reports and figures written."""

from __future__ import annotations

import csv
import io
import json

import pytest

from qconvex import evaluate
from qconvex.cli import main
from qconvex.compare import Comparison, Variant, compare, comparison_jobs, closed_loop_problem_of
from qconvex.cases import load_case

CHEAP = (Variant("butterworth", "butterworth", classical=True),
         Variant("socp fixed", "socp", (("poles", "butterworth"),)),
         Variant("broken", "socp", (("poles", "butterworth"), ("bandwidth", 1e5))))


@pytest.fixture(scope="module")
def comparison() -> Comparison:
    return compare(["two_inertia_joint"], [1], CHEAP, max_workers=1)


def test_every_row_is_the_independent_evaluation_of_its_filter(comparison):
    import control

    case = load_case("two_inertia_joint")
    for row in comparison.rows:
        if not row.succeeded:
            continue
        q_filter = control.tf(list(row.numerator), list(row.denominator))
        assert row.gamma_29 == evaluate(case.inner_loop_problem(1), q_filter).gamma
        assert row.gamma_20 == evaluate(closed_loop_problem_of("two_inertia_joint", 1), q_filter).gamma
        assert row.robust_stability_norm < 1.0


def test_a_failed_design_is_a_row_with_its_error(comparison):
    labels = [row.label for row in comparison.rows]
    assert labels == ["butterworth", "socp fixed", "broken"]
    broken = comparison.rows[2]
    assert not broken.succeeded and broken.error.startswith(("InfeasibleError", "SolverError"))
    assert broken.gamma_29 is None
    assert "- broken (n=5, k=2, q=1)" in comparison.to_markdown().replace("Omega", "")


def test_the_free_numerator_beats_the_classical_filter(comparison):
    classical, fixed = comparison.rows[0], comparison.rows[1]
    assert fixed.gamma_29 > classical.gamma_29


def test_reports_are_written(tmp_path, comparison):
    paths = comparison.write(tmp_path)
    names = {path.name for path in paths}
    assert {"comparison.md", "comparison.csv", "comparison.json", "two_inertia_joint_q1.png"} <= names
    records = list(csv.DictReader(io.StringIO((tmp_path / "comparison.csv").read_text())))
    assert len(records) == 3 and records[0]["label"] == "butterworth"
    data = json.loads((tmp_path / "comparison.json").read_text())
    assert data[1]["numerator"] and data[2]["error"]
    assert (tmp_path / "figures" / "two_inertia_joint_q1.png").stat().st_size > 20_000


def test_jobs_reject_unknown_cases():
    with pytest.raises(ValueError, match=r"unknown case\(s\) \['moon'\]"):
        comparison_jobs(["moon"])


def test_compare_command(tmp_path, capsys):
    code = main(["compare", "--case", "two_inertia_joint", "--internal-model-orders", "0",
                 "--methods", "binomial", "--output", str(tmp_path), "--workers", "1"])
    out = capsys.readouterr().out
    assert code == 0 and "[1/1] two_inertia_joint q=0 binomial" in out
    assert (tmp_path / "comparison.md").exists()


def test_compare_command_rejects_unknown_labels(tmp_path, capsys):
    assert main(["compare", "--methods", "magic", "--output", str(tmp_path)]) == 2
    assert "unknown method label(s) ['magic']" in capsys.readouterr().err


def test_every_gamma_is_a_fraction_of_the_certified_limits_of_29_and_20():
    """The limit rows carry the certified bounds of hinf_limit on (29) and on (20);
    every row's fractions are its gammas over them, and none exceeds 1."""
    from qconvex import hinf_limit

    variants = (Variant("butterworth", "butterworth", classical=True),
                Variant("socp (20) direct", "socp", (("poles", "butterworth"),), closed_loop=True),
                Variant("limit (29)", "hinf", limit=True),
                Variant("limit (20)", "hinf", closed_loop=True, limit=True))
    result = compare(["two_inertia_joint"], [1], variants, max_workers=1)
    rows = {row.label: row for row in result.rows}
    assert all(row.succeeded for row in rows.values())
    case = load_case("two_inertia_joint")
    upper_29 = hinf_limit(case.inner_loop_problem(1), 2, 1).upper
    upper_20 = hinf_limit(closed_loop_problem_of("two_inertia_joint", 1), 2, 1).upper
    assert rows["limit (29)"].upper_bound == pytest.approx(upper_29, rel=1e-9)
    assert rows["limit (20)"].upper_bound == pytest.approx(upper_20, rel=1e-9)
    for row in rows.values():
        assert row.fraction_29 == pytest.approx(row.gamma_29 / upper_29, rel=1e-9)
        assert row.fraction_20 == pytest.approx(row.gamma_20 / upper_20, rel=1e-9)
        assert row.fraction_29 <= 1.0 and row.fraction_20 <= 1.0
    # the limit of (20) is the best filter for the whole loop: no route beats it
    assert rows["limit (20)"].fraction_20 >= rows["socp (20) direct"].fraction_20
    assert "/limit (20)" in result.to_markdown()


@pytest.mark.parametrize("workers", [1, 2])
def test_figures_drawn_while_the_designs_run_are_the_groups_figures(tmp_path, workers):
    """compare(figures=...) draws each (case, q) figure once its rows are in (in a
    worker when there are several), with the same rows as a comparison without."""
    cheap = CHEAP[:2]
    drawn = compare(["two_inertia_joint", "hdd_fpw"], [0, 1], cheap, max_workers=workers,
                    figures=tmp_path / "figures")
    plain = compare(["two_inertia_joint", "hdd_fpw"], [0, 1], cheap, max_workers=1)
    assert [row.gamma_29 for row in drawn.rows] == [row.gamma_29 for row in plain.rows]
    expected = [tmp_path / "figures" / f"{case}_q{q}.png"
                for case in ("two_inertia_joint", "hdd_fpw") for q in (0, 1)]
    assert list(drawn.figure_paths) == expected
    assert all(path.stat().st_size > 20_000 for path in expected)
    assert plain.figure_paths == ()
    # write(..., figures=False) leaves them to compare
    written = drawn.write(tmp_path, figures=False)
    assert [path.name for path in written] == ["comparison.md", "comparison.csv", "comparison.json"]


def test_a_figure_that_cannot_be_drawn_leaves_the_rows(tmp_path, monkeypatch):
    import qconvex.compare as compare_module

    def broken(*args, **kwargs):
        raise ValueError("no canvas")

    monkeypatch.setattr(compare_module, "plot_comparison", broken)
    with pytest.warns(RuntimeWarning, match="could not be drawn .*no canvas"):
        result = compare(["two_inertia_joint"], [1], CHEAP[:1], max_workers=1,
                         figures=tmp_path / "figures")
    assert result.figure_paths == () and result.rows[0].succeeded

"""The command-line interface runs the README's main job."""

from __future__ import annotations

import pytest

from qconvex.cli import main


def test_demo_prints_a_verified_table_and_writes_the_figure(tmp_path, capsys):
    code = main(["demo", "--output", str(tmp_path), "--internal-model-orders", "0", "1",
                 "--methods", "binomial", "butterworth"])
    out = capsys.readouterr().out
    assert code == 0
    assert "| binomial    | Omega(n=2, k=2, q=0)" in out
    assert "| butterworth | Omega(n=3, k=2, q=1)" in out
    figure = tmp_path / "two_inertia_joint_bode.png"
    assert figure.stat().st_size > 10_000


def test_demo_designs_in_workers_equal_the_designs_in_this_process():
    from qconvex.cli import demo_designs
    methods = ["binomial", "butterworth"]
    serial, serial_failures = demo_designs("hdd_fpw", [0, 1], methods, progress=False,
                                           max_workers=1)
    pooled, pooled_failures = demo_designs("hdd_fpw", [0, 1], methods, progress=False,
                                           max_workers=2)
    assert serial_failures == pooled_failures == []
    # the same order (q, then method) and the same filters bit for bit
    assert [(d.method, d.structure) for d in pooled] == [(d.method, d.structure) for d in serial]
    for one, other in zip(serial, pooled):
        assert one.gamma == other.gamma
        assert one.coefficients.denominator.tolist() == other.coefficients.denominator.tolist()


@pytest.mark.parametrize("command", [["demo"], ["compare", "--case", "hdd_fpw"]])
def test_a_worker_count_below_one_is_a_user_error(tmp_path, capsys, command):
    assert main(command + ["--output", str(tmp_path), "--workers", "0"]) == 2
    assert "max_workers must be an integer >= 1" in capsys.readouterr().err


def test_sweep_and_compare_reject_a_worker_count_below_one():
    from qconvex.compare import compare
    from qconvex.errors import InvalidOptionError
    from qconvex.sweep import SweepSpec, sweep
    with pytest.raises(InvalidOptionError, match="max_workers must be an integer >= 1"):
        sweep(SweepSpec("two_inertia_joint", ("binomial",), (0,)), max_workers=-1)
    with pytest.raises(InvalidOptionError, match="got 0"):
        compare(["hdd_fpw"], [0], max_workers=0)


def test_demo_rejects_an_unknown_method(tmp_path, capsys):
    assert main(["demo", "--output", str(tmp_path), "--methods", "magic"]) == 2
    assert "unknown method(s) ['magic']" in capsys.readouterr().err


def test_unknown_command_exits_with_usage():
    with pytest.raises(SystemExit):
        main(["nope"])


def test_design_command_writes_json_and_figure(tmp_path, capsys):
    import json
    from pathlib import Path

    from qconvex import design_from_dict

    spec = Path(__file__).parents[1] / "examples" / "design_butterworth.toml"
    out_json, out_png = tmp_path / "d.json", tmp_path / "d.png"
    assert main(["design", str(spec), "--json", str(out_json), "--figure", str(out_png)]) == 0
    assert "gamma (verified)" in capsys.readouterr().out
    restored = design_from_dict(json.loads(out_json.read_text()))
    assert restored.method == "butterworth" and restored.gamma > 0
    assert out_png.stat().st_size > 10_000


def test_design_command_rejects_a_bad_spec_clearly(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('method = "butterworth"\n[structure]\norder = 3\nrelative_degree = 4\n'
                    'internal_model_order = 0\n[problem]\ncase = "two_inertia_joint"\n')
    assert main(["design", str(spec)]) == 2
    err = capsys.readouterr().err
    assert "invalid spec" in err and "relative_degree k=4 violates k <= n" in err


def test_design_command_rejects_an_unknown_option(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('method = "binomial"\n[structure]\norder = 2\nrelative_degree = 2\n'
                    'internal_model_order = 0\n[problem]\ncase = "two_inertia_joint"\n[options]\nwobble = 1\n')
    assert main(["design", str(spec)]) == 2
    assert "unknown option(s) ['wobble']" in capsys.readouterr().err


def test_sweep_command_prints_and_writes_the_table(tmp_path, capsys):
    spec = tmp_path / "sweep.toml"
    spec.write_text('case = "two_inertia_joint"\nmethods = ["binomial"]\ninternal_model_orders = [0, 1]\n')
    csv_path = tmp_path / "t.csv"
    assert main(["sweep", str(spec), "--serial", "--csv", str(csv_path)]) == 0
    assert capsys.readouterr().out.count("| binomial |") == 2
    assert csv_path.read_text().count("\n") == 3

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


def test_demo_rejects_an_unknown_method(tmp_path, capsys):
    assert main(["demo", "--output", str(tmp_path), "--methods", "magic"]) == 2
    assert "unknown method(s) ['magic']" in capsys.readouterr().err


def test_unknown_command_exits_with_usage():
    with pytest.raises(SystemExit):
        main(["nope"])

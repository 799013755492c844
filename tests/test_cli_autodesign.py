"""Tests of the ``flexjoint autodesign`` and ``flexjoint config --autodesign`` commands."""

import json
import tomllib

import pytest

from flexjoint.autodesign.spec import parse_autodesign
from flexjoint.cli.main import main


def test_config_autodesign_prints_the_default(capsys):
    assert main(["config", "--autodesign"]) == 0
    spec = parse_autodesign(tomllib.loads(capsys.readouterr().out))
    assert spec.rise_time_max == 0.2 and spec.overshoot_max == 0.005


def test_autodesign_bad_config_exits_2(tmp_path, capsys):
    f = tmp_path / "a.toml"
    f.write_text("[drive]\ntorque_limit = 0\n")
    assert main(["autodesign", str(f), "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "drive.torque_limit" in capsys.readouterr().err


@pytest.mark.slow
def test_impossible_rise_time_exits_1_naming_the_spec_and_the_torque(tmp_path, capsys):
    import time

    out = tmp_path / "o"
    t0 = time.perf_counter()
    argv = ["autodesign", "--set", "position.requirements.rise_time_max=0.005", "-q"]
    assert main([*argv, "--out", str(out)]) == 1
    seconds = time.perf_counter() - t0
    printed = capsys.readouterr().out
    assert "INFEASIBLE: binding spec rise_time" in printed
    # bang-bang estimate (flexjoint.autodesign.bounds): 1.2229 x 0.1 x 0.06984 / (1.00092 x
    # 0.005^2) = 341 N m; the fastest rise time under 25 N m is 0.0185 s
    assert "needs about 341 N m at Jl,max" in printed and "the limit is 25 N m" in printed
    assert "relax rise_time_max to at least 0.0185 s" in printed
    rec = json.loads((out / "autodesign.json").read_text())
    assert rec["met"] is False and rec["binding"] == "rise_time"
    assert rec["search"]["runs"] <= 3  # the bound rules the spec out: a short search
    assert (out / "controller.json").exists()  # the closest result is written
    md = (out / "autodesign.md").read_text()  # and the report shows it, with its figures
    assert "closest result** (binding spec: rise_time)" in md
    assert "](autodesign_step.svg)" in md and (out / "autodesign_step.svg").exists()
    assert seconds < 120.0  # never a hang (generous: the machine is shared)


def test_robot_benchmark_takes_no_config_exits_2(tmp_path, capsys):
    argv = ["autodesign", "--robot-benchmark", "--set", "range.points=3", "-q"]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert "--robot-benchmark" in capsys.readouterr().err


def test_autodesign_help_lists_schedule_and_robot_benchmark(capsys):
    with pytest.raises(SystemExit):
        main(["autodesign", "--help"])
    out = capsys.readouterr().out
    assert "--schedule" in out and "--robot-benchmark" in out


def test_polish_only_with_robot_benchmark_exits_2(tmp_path, capsys):
    assert main(["autodesign", "--polish", "3", "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "--polish" in capsys.readouterr().err
    argv = ["autodesign", "--robot-benchmark", "--polish", "-1", "-q"]
    assert main([*argv, "--out", str(tmp_path / "p")]) == 2

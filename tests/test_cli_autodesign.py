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
def test_impossible_rise_time_exits_1_naming_the_spec(tmp_path, capsys):
    from flexjoint.autodesign.spec import DEFAULT_AUTODESIGN_TOML

    text = DEFAULT_AUTODESIGN_TOML.replace("rise_time_max = 0.2", "rise_time_max = 0.005")
    text = text.replace("max_runs = 16", "max_runs = 3")
    f = tmp_path / "a.toml"
    f.write_text(text)
    out = tmp_path / "o"
    assert main(["autodesign", str(f), "--out", str(out), "-q"]) == 1
    printed = capsys.readouterr().out
    assert "INFEASIBLE" in printed
    rec = json.loads((out / "autodesign.json").read_text())
    assert rec["met"] is False and rec["binding"] in rec["limits"]
    assert (out / "controller.json").exists()  # the closest result is written

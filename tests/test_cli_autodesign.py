"""Tests of the ``flexjoint autodesign`` and ``flexjoint config --autodesign`` commands."""

import tomllib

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

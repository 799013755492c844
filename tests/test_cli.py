"""Command line: help on every command, clear one-line errors, exit codes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from flexjoint.cli import main


@pytest.mark.parametrize("cmd", [[], ["design"], ["reproduce"], ["config"], ["export"]])
def test_help_on_every_command(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*cmd, "--help"])
    assert exc.value.code == 0
    assert "usage: flexjoint" in capsys.readouterr().out


def test_config_prints_the_default(capsys):
    assert main(["config"]) == 0
    assert 'parameter_set = "comau_axis1"' in capsys.readouterr().out


def test_design_missing_config_is_one_line_error(capsys):
    assert main(["design", "does-not-exist.toml", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: config: file not found: does-not-exist.toml"


def test_design_bad_field_names_the_field(tmp_path, capsys):
    from flexjoint.config import default_config_text

    p = tmp_path / "c.toml"
    p.write_text(default_config_text().replace("Kt = 1.0536", "Kt = -1.0"))
    assert main(["design", str(p), "--quiet"]) == 2
    assert "error: blocks.Kt: must be > 0, got -1" in capsys.readouterr().err


def test_design_nan_value_is_named(tmp_path, capsys):
    from flexjoint.config import default_config_text

    cfg = tmp_path / "c.toml"
    cfg.write_text(default_config_text().replace("Kt = 1.0536", "Kt = nan"))
    assert main(["design", str(cfg), "--quiet"]) == 2
    assert "blocks.Kt: must be a number, got NaN" in capsys.readouterr().err


def test_entry_point_bad_input_prints_no_traceback(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("name = 'x'\n[plant]\nparameter_set = 'comau_axis1'\n")
    proc = subprocess.run(
        [sys.executable, "-m", "flexjoint.cli", "design", str(cfg), "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("error: blocks.Kt: missing")

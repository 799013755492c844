"""Command line: help on every command, clear one-line errors, exit codes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from flexjoint.cli import main


@pytest.mark.parametrize(
    "cmd", [[], ["design"], ["reproduce"], ["config"], ["export"], ["benchmark"], ["analyze"]]
)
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
    from flexjoint.design.config import default_config_text

    p = tmp_path / "c.toml"
    p.write_text(default_config_text().replace("Kt = 1.0536", "Kt = -1.0"))
    assert main(["design", str(p), "--quiet"]) == 2
    assert "error: blocks.Kt: must be > 0, got -1" in capsys.readouterr().err


def test_design_nan_value_is_named(tmp_path, capsys):
    from flexjoint.design.config import default_config_text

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


def test_design_out_is_a_file_fails_before_designing(tmp_path, capsys):
    target = tmp_path / "afile"
    target.write_text("x")
    assert main(["design", "--out", str(target), "--quiet"]) == 2
    assert f"error: --out: {target} exists and is not a directory" in capsys.readouterr().err


def test_unexpected_exception_is_one_line_exit_3(monkeypatch, capsys, tmp_path):
    import flexjoint.design.config

    def boom(*_a, **_k):
        raise ZeroDivisionError("synthetic")

    monkeypatch.setattr(flexjoint.design.config, "default_config", boom)
    monkeypatch.delenv("FLEXJOINT_DEBUG", raising=False)
    assert main(["design", "--quiet", "--out", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: internal: ZeroDivisionError: synthetic")


@pytest.mark.slow
def test_missed_requirement_exits_1_and_names_it(tmp_path, capsys):
    from flexjoint.design.config import default_config_text

    cfg = tmp_path / "c.toml"
    text = default_config_text().replace(
        "[velocity.requirements]\novershoot_max = 0.1\nrise_time_max = 0.5",
        "[velocity.requirements]\novershoot_max = 0.1\nrise_time_max = 0.01",
    )
    assert "rise_time_max = 0.01" in text
    cfg.write_text(text)
    assert main(["design", str(cfg), "--quiet", "--no-figures", "--out", str(tmp_path / "o")]) == 1
    out = capsys.readouterr().out
    assert "requirements MISSED (velocity rise_time = " in out
    assert (tmp_path / "o" / "metrics.json").is_file()  # the outputs say what was missed


def test_reproduce_input_error_exits_2_naming_the_field(tmp_path, monkeypatch, capsys):
    # an InputError raised inside a chapter keeps its type and field through
    # reproduce (it used to become a TypeError: exit 3 instead of 2)
    from flexjoint.errors import InputError
    from flexjoint.study import chapter2

    def bad():
        raise InputError("params.Jm", "must be > 0, got -1")

    monkeypatch.setattr(chapter2, "chapter2", bad)
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: params.Jm: reproduction of chapter 2 failed: must be > 0, got -1"
    assert "\n" not in err and not (tmp_path / "r" / "claims.json").exists()


def test_with_context_keeps_the_error_class():
    from flexjoint.errors import SynthesisError, VerificationError, with_context

    for cls in (SynthesisError, VerificationError):
        e = with_context(cls("gamma"), "velocity loop")
        assert type(e) is cls and str(e) == "velocity loop: gamma"

"""`flexjoint studio`: argument checks and light imports (the app itself: test_studio_browser)."""

from __future__ import annotations

import subprocess
import sys

from flexjoint.cli import main


def test_help_does_not_import_panel():
    code = (
        "import sys\n"
        "from flexjoint.cli.main import build_parser\n"
        "build_parser()\n"
        "print(sorted(m for m in ('panel', 'bokeh') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_studio_help_lists_the_port(capsys):
    try:
        main(["studio", "--help"])
    except SystemExit as exc:
        assert exc.code == 0
    assert "--port" in capsys.readouterr().out


def test_missing_config_exits_2_naming_the_file(capsys, tmp_path):
    assert main(["studio", str(tmp_path / "nope.toml"), "--no-browser"]) == 2
    assert "config: file not found" in capsys.readouterr().err


def test_bad_port_exits_2(capsys):
    assert main(["studio", "--port", "70000", "--no-browser"]) == 2
    assert "--port: must be in [0, 65535]" in capsys.readouterr().err


def test_invalid_config_exits_2_naming_the_field(capsys, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[plant]\nparameter_set = "comau_axis1"\n')
    assert main(["studio", str(p), "--no-browser"]) == 2
    assert "blocks.Kt" in capsys.readouterr().err

"""``flexjoint design`` with a ``[structure]`` table."""

from __future__ import annotations

import json

import pytest

from flexjoint.cli import main

STRUCTURE = """
[structure]
blocks = ["pi", "lowpass"]
inertias = [463.214956910686]
restarts = 1
[structure.fixed]
"lowpass.wc" = 800.0
"""


def test_design_bad_structure_table_fails_before_designing(tmp_path, capsys):
    from flexjoint.design.config import default_config_text

    p = tmp_path / "c.toml"
    p.write_text(default_config_text() + STRUCTURE.replace('"lowpass"]', '"lowpas"]'))
    assert main(["design", str(p), "--quiet", "--out", str(tmp_path / "out")]) == 2
    assert "error: structure.blocks: unknown block 'lowpas'" in capsys.readouterr().err


@pytest.mark.slow
def test_design_with_structure_writes_structured_json(tmp_path, capsys):
    from flexjoint.design.config import default_config_text

    p = tmp_path / "c.toml"
    p.write_text(default_config_text() + STRUCTURE)
    out = tmp_path / "out"
    assert main(["design", str(p), "--quiet", "--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "structured velocity controller: pi(" in text and "ratio = " in text
    d = json.loads((out / "structured.json").read_text())
    assert d["parameters"]["lowpass.wc"] == 800.0 and d["stable"] == [True]
    assert d["ratio"] < 1.25


@pytest.mark.parametrize(
    ("sets", "field"),
    [
        (["--set", "solver.bogus=1"], "solver.bogus"),
        (["--set", "solver.relax=1.05", "--set", "position.post.kc=-2"], "position.post.kc"),
        (["--set", "nokey"], "--set"),
    ],
)
def test_design_bad_set_exits_2_naming_the_field(tmp_path, capsys, sets, field):
    out = tmp_path / "out"
    assert main(["design", "--quiet", "--no-figures", "--out", str(out), *sets]) == 2
    assert f"error: {field}" in capsys.readouterr().err
    assert not out.exists()  # refused before anything is designed or written

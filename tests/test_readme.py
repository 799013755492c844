"""The README's Python tour runs as written (examples are tests)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_python_tour_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "the README has a Python tour"
    namespace: dict = {}
    exec(compile(blocks[0], str(README), "exec"), namespace)  # noqa: S102
    # the tour ends with the default nested design, which must meet its requirements
    assert namespace["d"].passed
    assert namespace["r"].verification.passed


def test_readme_starts_with_the_two_commands():
    text = README.read_text(encoding="utf-8")
    first = re.search(r"```bash\n(.*?)```", text, re.S).group(1).strip().splitlines()
    assert len(first) == 2
    assert "flexjoint design" in first[0]
    assert "pytest" in first[1]
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert first[1] in ci  # CI runs exactly the README's test command

"""Docstring completeness: every public function documents its parameters and shows an example.

Public means: listed in the module's ``__all__`` (or, without ``__all__``, not
starting with an underscore), in a module whose name does not start with an
underscore. Such a function needs a numpydoc ``Parameters`` section when it
takes arguments, and an ``Examples`` section with a doctest (``>>>``); the
doctests themselves run with the suite (``--doctest-modules``). The ``cli``
package is exempt: its functions are argparse glue documented by ``--help``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "flexjoint"


def _public_modules() -> list[Path]:
    out = []
    for f in sorted(SRC.rglob("*.py")):
        rel = f.relative_to(SRC)
        if rel.parts[0] == "cli" or any(
            p.startswith("_") and p != "__init__.py" for p in rel.parts
        ):
            continue
        out.append(f)
    return out


def _public_functions(tree: ast.Module) -> list[ast.FunctionDef]:
    names = None
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            try:
                names = set(ast.literal_eval(node.value))
            except ValueError:  # computed (e.g. the lazy API's sorted(...)): no functions
                names = set()
    return [
        n
        for n in tree.body
        if isinstance(n, ast.FunctionDef)
        and not n.name.startswith("_")
        and (names is None or n.name in names)
    ]


def _problems(fn: ast.FunctionDef) -> list[str]:
    doc = ast.get_docstring(fn) or ""
    args = [a.arg for a in fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs]
    args += [a.arg for a in (fn.args.vararg, fn.args.kwarg) if a is not None]
    out = []
    if args and "Parameters\n    ---" not in "\n    " + doc.replace("\n", "\n    "):
        out.append("no Parameters section")
    if "Examples\n" not in doc or ">>>" not in doc.split("Examples\n", 1)[-1]:
        out.append("no Examples section with a doctest")
    return out


@pytest.mark.parametrize("path", _public_modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_public_functions_are_documented(path):
    tree = ast.parse(path.read_text())
    missing = {fn.name: _problems(fn) for fn in _public_functions(tree)}
    assert not {k: v for k, v in missing.items() if v}


def test_checker_flags_a_bare_function():
    # the check above can fail
    (fn,) = ast.parse('def f(x):\n    """Nothing."""\n').body
    assert _problems(fn) == ["no Parameters section", "no Examples section with a doctest"]
    ok = ast.parse(
        'def g(x):\n    """Doc.\n\n    Parameters\n    ----------\n    x : int\n\n'
        '    Examples\n    --------\n    >>> g(1)\n    """\n'
    ).body[0]
    assert _problems(ok) == []

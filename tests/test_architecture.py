"""The package layout: no import cycles, small modules, few foundations, a curated API."""

from __future__ import annotations

import ast
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "flexjoint"

#: Modules allowed directly under ``src/flexjoint/`` (docs/ARCHITECTURE.md says why).
FOUNDATIONS = {
    "__init__.py",
    "_jsonfields.py",
    "backends.py",
    "controller_file.py",
    "errors.py",
    "factored.py",
    "fileio.py",
    "lti.py",
    "zpk.py",
}
#: The largest module the project accepts (lines).
MAX_MODULE_LINES = 800


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for f in SRC.rglob("*.py"):
        parts = list(f.relative_to(SRC.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (f, is_pkg)
    return out


def _import_graph() -> dict[str, set[str]]:
    """Every intra-package import, at module level or inside functions."""
    mods = _modules()
    edges: dict[str, set[str]] = defaultdict(set)
    for name, (f, is_pkg) in mods.items():
        pkg = name if is_pkg else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                cands = [target] + [f"{target}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                cands = [a.name for a in node.names]
            else:
                continue
            for cand in cands:
                # a submodule import implies its package's __init__ (Python runs it)
                c = cand
                while c and c not in mods:
                    c = c.rpartition(".")[0]
                if c and c != name and not name.startswith(c + "."):
                    edges[name].add(c)
    return edges


def _cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph, or None (iterative depth-first search)."""
    state: dict[str, int] = {}
    for start in sorted(edges):
        if state.get(start):
            continue
        stack = [(start, iter(sorted(edges[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, iter(sorted(edges.get(nxt, ())))))
                path.append(nxt)
    return None


def test_import_graph_has_no_module_cycle():
    assert _cycle(_import_graph()) is None


def test_import_graph_has_no_package_cycle():
    # packages (and foundations) as nodes: the arrows between stages point one way
    pk: dict[str, set[str]] = defaultdict(set)
    for a, targets in _import_graph().items():
        for b in targets:
            pa, pb = a.split(".")[:2], b.split(".")[:2]
            if pa != pb and len(pb) == 2:
                pk[".".join(pa)].add(".".join(pb))
    assert _cycle(pk) is None


def test_cycle_detector_finds_a_cycle():
    # the check above can fail: a two-module loop is found
    assert _cycle({"a": {"b"}, "b": {"a"}}) in (["a", "b", "a"], ["b", "a", "b"])
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_modules_are_small():
    sizes = {f: len(f.read_text().splitlines()) for f in SRC.rglob("*.py")}
    big = {str(f.relative_to(SRC)): n for f, n in sizes.items() if n > MAX_MODULE_LINES}
    assert not big


def test_only_foundations_directly_under_the_package():
    top = {f.name for f in SRC.glob("*.py")}
    assert top <= FOUNDATIONS, sorted(top - FOUNDATIONS)


def test_every_package_says_what_it_is_for():
    for init in SRC.rglob("__init__.py"):
        if init.parent.name in {"configs", "data"}:
            continue
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and "TODO" not in doc and len(doc.splitlines()[0]) > 20, init


def test_import_flexjoint_is_light():
    # the curated API is lazy: importing the package loads no heavy dependency
    code = (
        "import sys, flexjoint; "
        "print(sorted(m for m in ('control', 'cvxpy', 'scipy', 'matplotlib', 'panel', 'bokeh') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_curated_api_resolves_and_is_documented():
    import flexjoint as fj

    doc = fj.__doc__
    for name in fj.__all__:
        assert callable(getattr(fj, name)), name
        assert f"``{name}" in doc, name
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        _ = fj.nonexistent


def test_cli_parser_is_light():
    # `flexjoint --help` builds every subcommand's parser: none may import a heavy
    # dependency at module level (it would take seconds before the help appears)
    code = (
        "import sys, importlib; importlib.import_module('flexjoint.cli.main').build_parser(); "
        "print(sorted(m for m in ('control', 'cvxpy', 'scipy', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

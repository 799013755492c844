"""flexjoint.robustness.fingerprint: the digest follows the code, not file names or lines."""

import sys
import types

import pytest

from flexjoint.robustness.fingerprint import code_fingerprint

NAME = "flexjoint._fingerprint_probe"


def _module(src, filename):
    m = types.ModuleType(NAME)
    exec(compile(src, filename, "exec"), m.__dict__)  # noqa: S102
    for obj in vars(m).values():
        if isinstance(obj, (types.FunctionType, type)):
            obj.__module__ = NAME
    return m


def _digest(monkeypatch, src, filename="a.py"):
    monkeypatch.setitem(sys.modules, NAME, _module(src, filename))
    return code_fingerprint()[NAME]


SRC = """
LIMIT = 1e10

def f(x, k=2):
    return k * x + len({1, 2})

class C:
    def g(self):
        return 3.5
"""


def test_code_fingerprint_ignores_file_and_lines(monkeypatch):
    ref = _digest(monkeypatch, SRC)
    assert _digest(monkeypatch, "\n\n\n" + SRC, filename="/elsewhere/b.py") == ref


def test_code_fingerprint_sees_code_constants_and_defaults(monkeypatch):
    ref = _digest(monkeypatch, SRC)
    for old, new in (
        ("return k * x", "return k + x"),  # bytecode
        ("LIMIT = 1e10", "LIMIT = 1e11"),  # module constant
        ("k=2", "k=3"),  # default argument
        ("return 3.5", "return 3.25"),  # method constant
    ):
        assert _digest(monkeypatch, SRC.replace(old, new)) != ref, old


@pytest.mark.slow  # two fresh interpreters import flexjoint: ~3-6 s
def test_code_fingerprint_independent_of_hash_seed(monkeypatch):
    # `x in {...}` compiles to a frozenset constant, whose iteration order follows the
    # hash seed (seeds 1 and 12345 order these five strings differently); interpreters
    # with either seed must give the digest of this process
    import os
    import subprocess

    src = SRC + "\ndef h(x):\n    return x in {'alpha', 'beta', 'gamma', 'delta', 'eps'}\n"
    here = _digest(monkeypatch, src)
    script = (
        "import sys, types\n"
        "from flexjoint.robustness.fingerprint import code_fingerprint\n"
        f"m = types.ModuleType({NAME!r})\n"
        "exec(compile(sys.argv[1], 'c.py', 'exec'), m.__dict__)\n"
        "for o in vars(m).values():\n"
        "    if isinstance(o, (types.FunctionType, type)): o.__module__ = m.__name__\n"
        "sys.modules[m.__name__] = m\n"
        f"print(code_fingerprint()[{NAME!r}])\n"
    )
    for seed in ("1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = subprocess.run(
            [sys.executable, "-c", script, src], capture_output=True, text=True, env=env, check=True
        )
        assert out.stdout.strip() == here, seed


def test_fingerprint_follows_wrapped_functions_containers_and_data():
    # review: lru_cache / contextmanager bodies and dict constants were not hashed
    import types

    from flexjoint.robustness.fingerprint import _object_keys

    src1 = (
        "import functools, contextlib\nTABLE = {'a': 1.0}\n"
        "@functools.lru_cache\ndef f(x):\n    return x + 1\n"
        "@contextlib.contextmanager\ndef cm():\n    yield 1\n"
    )

    def keys(src):
        g = {"__name__": "flexjoint.fake"}
        exec(compile(src, "x", "exec"), g)  # noqa: S102
        return {n: [k for k in _object_keys(n, o, "flexjoint.fake")] for n, o in g.items()}

    base = keys(src1)
    for old, new, name in (("x + 1", "x + 2", "f"), ("yield 1", "yield 2", "cm"),
                           ("'a': 1.0", "'a': 2.0", "TABLE")):  # fmt: skip
        assert keys(src1.replace(old, new))[name] != base[name], name
    assert "flexjoint:data" in code_fingerprint()  # the package's TOML data files
    assert types is not None


def test_fingerprint_does_not_depend_on_which_lazy_names_were_used():
    # flexjoint.robustness loads its names on first use (PEP 562); a process that
    # used robustness.PARAMETERS (a tuple, hashed as a constant) must still
    # fingerprint like a Dask worker that never touched it
    import flexjoint.robustness as rb
    from flexjoint.robustness.fingerprint import code_fingerprint

    before = code_fingerprint(["flexjoint.robustness"])["flexjoint.robustness"]
    assert rb.PARAMETERS and rb.UncertainBox
    assert code_fingerprint()["flexjoint.robustness"] == before

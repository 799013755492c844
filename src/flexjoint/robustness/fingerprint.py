"""Fingerprint of the flexjoint code a process has loaded (to compare processes).

Two processes give bitwise identical batch results only if they run the same
code. :func:`code_fingerprint` digests, per loaded ``flexjoint`` module, the
bytecode, names and constants of the functions and classes it defines and its
module-level constants — deterministic across processes, hash seeds and
install paths (no file names, no line numbers). A Dask worker that was started
before the code was edited or reinstalled has another fingerprint than a fresh
client (see :mod:`flexjoint.robustness.distributed`).

Examples
--------
>>> a = code_fingerprint(["flexjoint.robustness.sweep"])
>>> a == code_fingerprint()   # deterministic
True
"""

from __future__ import annotations

import hashlib
import importlib
import sys
import types
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["code_fingerprint"]


def _const_key(c: Any) -> str:
    if isinstance(c, types.CodeType):
        return _code_key(c)
    if isinstance(c, (frozenset, set)):  # iteration order depends on the hash seed
        return "{" + ",".join(sorted(_const_key(x) for x in c)) + "}"
    if isinstance(c, (tuple, list)):
        return "(" + ",".join(_const_key(x) for x in c) + ")"
    if isinstance(c, dict):
        items = sorted((_const_key(k), _const_key(v)) for k, v in c.items())
        return "{" + ",".join(f"{k}:{v}" for k, v in items) + "}"
    if isinstance(c, np.ndarray):
        return f"array{c.dtype}{c.shape}:{hashlib.sha256(np.ascontiguousarray(c)).hexdigest()}"
    if c is None or isinstance(c, (bool, int, float, complex, str, bytes)):
        return repr(c)
    f = _unwrap(c)
    if isinstance(f, types.FunctionType):
        return _code_key(f.__code__)
    if isinstance(c, type):
        return f"{c.__module__}.{c.__qualname__}"
    # any other object: its type only (its repr may hold a memory address)
    return f"<{type(c).__module__}.{type(c).__qualname__}>"


def _unwrap(obj: Any) -> Any:
    # lru_cache / functools.wraps / contextmanager wrappers keep the real function
    # in __wrapped__
    seen = 0
    while hasattr(obj, "__wrapped__") and seen < 10:
        obj, seen = obj.__wrapped__, seen + 1
    return obj


def _code_key(code: types.CodeType) -> str:
    # deterministic across processes and install paths (no file names, no line numbers)
    consts = ",".join(_const_key(c) for c in code.co_consts)
    return f"{code.co_code.hex()}|{code.co_names}|{code.co_varnames}|{consts}"


_PLAIN = (int, float, complex, str, bytes, tuple, frozenset, list, dict, np.ndarray)


def _object_keys(name: str, obj: Any, module: str) -> Iterator[str]:
    fn = _unwrap(obj)
    if isinstance(fn, types.FunctionType):
        if fn.__module__ == module:
            yield f"{name}:{_code_key(fn.__code__)}:{_const_key(fn.__defaults__)}"
    elif isinstance(obj, type):
        if obj.__module__ == module:
            for k, v in sorted(vars(obj).items()):
                f = v.fget if isinstance(v, property) else _unwrap(getattr(v, "__func__", v))
                if isinstance(f, types.FunctionType):
                    yield f"{name}.{k}:{_code_key(f.__code__)}"
                elif isinstance(v, _PLAIN) and not k.startswith("__"):
                    # (dunder data such as __slotnames__ is added at run time by pickling)
                    yield f"{name}.{k}={_const_key(v)}"
    elif isinstance(obj, _PLAIN):
        yield f"{name}={_const_key(obj)}"


def _data_files() -> Iterator[str]:
    """Digests of the package data files (printed study data, parameter sets, configs)."""
    import flexjoint

    root = Path(flexjoint.__file__).resolve().parent
    for path in sorted(root.rglob("*.toml")):
        rel = path.relative_to(root).as_posix()
        yield f"{rel}:{hashlib.sha256(path.read_bytes()).hexdigest()}"


def code_fingerprint(modules: Iterable[str] = ()) -> dict[str, str]:
    """Digest of the code of every loaded ``flexjoint`` module (after importing ``modules``).

    Covers the bytecode, names and constants of the functions and classes
    defined in each module (wrapped ones — ``lru_cache``, ``contextmanager`` —
    through ``__wrapped__``), its module-level constants (numbers, strings,
    containers, arrays) and, under ``"flexjoint:data"``, the package's TOML
    data files — not file names or line numbers, so identical code installed
    elsewhere gives the same digest. Module-level containers are taken as
    constants: run-time state must live in objects (hashed by type only).

    Parameters
    ----------
    modules : iterable of str
        Modules to import first (e.g. the modules a Dask task runs), so that
        they are covered even when nothing has imported them yet.

    Returns
    -------
    dict of str to str
        Module name -> 16 hexadecimal digits of its SHA-256 digest, for every
        loaded ``flexjoint`` module, plus ``"flexjoint:data"`` for the data
        files.

    Examples
    --------
    >>> fp = code_fingerprint(["flexjoint.robustness.batch"])
    >>> len(fp["flexjoint.robustness.batch"]), "flexjoint:data" in fp
    (16, True)
    >>> fp == code_fingerprint()  # deterministic: the same code gives the same digests
    True
    """
    for m in modules:
        importlib.import_module(m)
    out = {}
    for name, mod in sorted(sys.modules.items()):
        if mod is None or not (name == "flexjoint" or name.startswith("flexjoint.")):
            continue
        h = hashlib.sha256()
        for k, obj in sorted(vars(mod).items()):
            if k.startswith("__"):  # __builtins__, __spec__, __file__, ...
                continue
            for key in _object_keys(k, obj, name):
                h.update(key.encode("utf-8", "backslashreplace"))
                h.update(b"\0")
        out[name] = h.hexdigest()[:16]
    data = hashlib.sha256("\0".join(_data_files()).encode())
    out["flexjoint:data"] = data.hexdigest()[:16]
    return out

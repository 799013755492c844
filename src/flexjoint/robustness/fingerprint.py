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
from typing import Any

__all__ = ["code_fingerprint"]


def _const_key(c: Any) -> str:
    if isinstance(c, types.CodeType):
        return _code_key(c)
    if isinstance(c, (frozenset, set)):  # iteration order depends on the hash seed
        return "{" + ",".join(sorted(_const_key(x) for x in c)) + "}"
    if isinstance(c, tuple):
        return "(" + ",".join(_const_key(x) for x in c) + ")"
    return repr(c)


def _code_key(code: types.CodeType) -> str:
    # deterministic across processes and install paths (no file names, no line numbers)
    consts = ",".join(_const_key(c) for c in code.co_consts)
    return f"{code.co_code.hex()}|{code.co_names}|{code.co_varnames}|{consts}"


def _object_keys(name: str, obj: Any, module: str) -> Iterator[str]:
    if isinstance(obj, types.FunctionType):
        if obj.__module__ == module:
            yield f"{name}:{_code_key(obj.__code__)}:{_const_key(obj.__defaults__)}"
    elif isinstance(obj, type):
        if obj.__module__ == module:
            for k, v in sorted(vars(obj).items()):
                f = v.fget if isinstance(v, property) else getattr(v, "__func__", v)
                if isinstance(f, types.FunctionType):
                    yield f"{name}.{k}:{_code_key(f.__code__)}"
                elif isinstance(v, (int, float, str, tuple)):
                    yield f"{name}.{k}={_const_key(v)}"
    elif isinstance(obj, (int, float, complex, str, bytes, tuple, frozenset)):
        yield f"{name}={_const_key(obj)}"


def code_fingerprint(modules: Iterable[str] = ()) -> dict[str, str]:
    """Digest of the code of every loaded ``flexjoint`` module (after importing ``modules``).

    Covers the bytecode, names and constants of the functions and classes
    defined in each module and its module-level constants — not file names or
    line numbers, so identical code installed elsewhere gives the same digest.

    Examples
    --------
    >>> fp = code_fingerprint(["flexjoint.robustness.batch"])
    >>> len(fp["flexjoint.robustness.batch"])
    16
    """
    for m in modules:
        importlib.import_module(m)
    out = {}
    for name, mod in sorted(sys.modules.items()):
        if mod is None or not (name == "flexjoint" or name.startswith("flexjoint.")):
            continue
        h = hashlib.sha256()
        for k, obj in sorted(vars(mod).items()):
            for key in _object_keys(k, obj, name):
                h.update(key.encode("utf-8", "backslashreplace"))
                h.update(b"\0")
        out[name] = h.hexdigest()[:16]
    return out

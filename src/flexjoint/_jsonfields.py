"""Readers of JSON fields that name the offending field's path (private helpers).

Used by :mod:`flexjoint.controller_file`: every check raises
:class:`~flexjoint.errors.InputError` with the dotted / indexed path of the
field (``velocity.zpk.poles[3]``) and what would be allowed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

__all__ = [
    "check_header",
    "frozen_array",
    "json_object",
    "number",
    "optional_number",
    "read_json_object",
    "roots",
    "string",
]


def read_json_object(path: str | Path, field_name: str = "path") -> dict[str, Any]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(field_name, f"cannot read {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(field_name, f"{p} is not UTF-8 text") from None
    try:
        rec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(field_name, f"{p} is not valid JSON: {exc}") from None
    if not isinstance(rec, dict):
        raise InputError(field_name, f"{p} must hold a JSON object, got {type(rec).__name__}")
    return rec


def json_object(field_name: str, v: Any, what: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise InputError(field_name, f"missing ({what})" if v is None else f"must be {what}")
    return v


def number(field_name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(field_name, f"must be a finite number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise InputError(field_name, f"must be a finite number, got {v!r}")
    return x


def optional_number(field_name: str, v: Any) -> float | None:
    return None if v is None else number(field_name, v)


def string(field_name: str, v: Any) -> str:
    if not isinstance(v, str):
        raise InputError(field_name, f"must be a string, got {v!r}")
    return v


def roots(field_name: str, v: Any) -> np.ndarray:
    if not isinstance(v, list):
        raise InputError(field_name, f"must be a list of [re, im] pairs, got {v!r}")
    out = []
    for i, r in enumerate(v):
        if not (isinstance(r, list) and len(r) == 2):
            raise InputError(f"{field_name}[{i}]", f"must be an [re, im] pair, got {r!r}")
        out.append(complex(number(f"{field_name}[{i}]", r[0]), number(f"{field_name}[{i}]", r[1])))
    arr = np.array(out, dtype=complex)
    pos = np.sort_complex(arr[arr.imag > 0])
    neg = np.sort_complex(np.conj(arr[arr.imag < 0]))
    if pos.size != neg.size or np.any(np.abs(pos - neg) > 1e-9 * (1 + np.abs(pos))):
        raise InputError(field_name, "complex roots must come in conjugate pairs")
    arr.setflags(write=False)
    return arr


def frozen_array(a: Any, dtype: type) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


def check_header(
    rec: Mapping[str, Any],
    fmt: str,
    formats: Mapping[str, tuple[int, ...]],
    *,
    legacy: bool,
    legacy_version: int = 0,
) -> int:
    """The ``version`` of a record of format ``fmt`` (one of ``formats``: name ->
    supported versions); ``legacy_version`` for a record without ``format`` and
    ``version`` when ``legacy`` is allowed."""
    supported = formats[fmt]
    if "format" not in rec and "version" not in rec and legacy:
        return legacy_version
    if "format" not in rec:
        raise InputError("format", f"missing (must be {fmt!r})")
    if rec["format"] != fmt:
        other = f" (a {rec['format']} file)" if rec["format"] in formats else ""
        raise InputError("format", f"must be {fmt!r}, got {rec['format']!r}{other}")
    if "version" not in rec:
        raise InputError("version", f"missing (this flexjoint reads {fmt} versions {supported})")
    v = rec["version"]
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise InputError("version", f"must be an integer >= 1, got {v!r}")
    if v not in supported:
        raise InputError(
            "version",
            f"unsupported {fmt} version {v}: this flexjoint reads versions "
            f"{', '.join(map(str, supported))}; a newer flexjoint wrote this file",
        )
    return v

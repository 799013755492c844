"""The C99 header of a discrete controller: text and atomic writer.

:func:`c_header_text` renders a self-contained header (coefficient array,
state struct, init and step functions) implementing the cascade of
:class:`flexjoint.discrete.sections.SOS` in direct form II transposed,
operation for operation as :func:`flexjoint.discrete.sections.sos_filter`;
:func:`export_c_header` writes it atomically.
"""

from __future__ import annotations

import json
import keyword
import re
import textwrap
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fileio import atomic_write_text, json_ready
from .sections import SOS

__all__ = ["c_header_text", "export_c_header"]


_C_KEYWORDS = set(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while _Bool _Complex _Imaginary".split()
)


def _c_name(name: Any) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,40}", name):
        raise InputError(
            "name", f"must be a C identifier ([A-Za-z_][A-Za-z0-9_]*, <= 41 chars), got {name!r}"
        )
    if name in _C_KEYWORDS or keyword.iskeyword(name):
        raise InputError("name", f"must not be a C keyword, got {name!r}")
    return name


def _c_double(x: float) -> str:
    s = repr(float(x))  # shortest round-trip decimal: a valid C double literal
    return s if any(c in s for c in ".en") else s + ".0"


def _comment(text: str) -> str:
    return text.replace("*/", "* /").replace("/*", "/ *")


def c_header_text(sos: SOS, meta: dict[str, Any], name: str = "flexjoint_ctrl") -> str:
    """The text of the C99 header written by :func:`export_c_header`.

    Parameters
    ----------
    sos : SOS
        The second-order sections and sample time to export.
    meta : dict
        Provenance written into the leading comment, one ``key: JSON value`` line
        per entry.
    name : str
        C prefix of every identifier; a C identifier of at most 41 characters
        that is not a keyword.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> "double k_step(k_state *s, double e)" in c_header_text(s, {}, name="k")
    True
    """
    if not isinstance(sos, SOS):
        raise InputError("sos", f"must be an SOS, got {type(sos).__name__}")
    name = _c_name(name)
    guard = f"{name.upper()}_H"
    N = f"{name.upper()}_N_SECTIONS"
    meta_lines: list[str] = []
    for key, value in json_ready(meta).items():
        meta_lines += textwrap.wrap(
            f"{key}: {json.dumps(value)}", 88, subsequent_indent="    ", break_long_words=False
        )
    rows = ",\n".join("    {" + ", ".join(_c_double(c) for c in row) + "}" for row in sos.sections)
    lines = [
        f"/* {name}.h - discrete controller exported by flexjoint (self-contained C99).",
        " *",
        f" * Cascade of {sos.n_sections} second-order sections, direct form II transposed,",
        " * double precision. Row i of the coefficient array: {b0, b1, b2, a0 = 1, a1, a2},",
        " *   H_i(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2).",
        " * Per sample and section, in order (x: section input, y: section output):",
        " *   y  = b0*x + w1;  w1 = b1*x - a1*y + w2;  w2 = b2*x - a2*y;",
        " * the output of section i is the input of section i + 1.",
        f" * Sample rate {sos.fs!r} Hz (dt = {sos.dt!r} s). Call {name}_step once per sample",
        " * with the loop error e; it returns the controller output u.",
        " * Bit-for-bit agreement with the Python reference needs IEEE double arithmetic",
        " * without contraction into fused multiply-adds (e.g. -ffp-contract=off).",
        " *",
        *textwrap.wrap(
            _comment(f"Pairing and ordering: {sos.pairing}."),
            88,
            initial_indent=" * ",
            subsequent_indent=" *   ",
        ),
        " *",
        " * Metadata:",
        *(" *   " + _comment(line) for line in meta_lines),
        " */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        f"#define {N} {sos.n_sections}",
        f"#define {name.upper()}_FS {_c_double(sos.fs)}",
        f"#define {name.upper()}_DT {_c_double(sos.dt)}",
        "",
        f"static const double {name}_sos[{N}][6] = {{",
        rows,
        "};",
        "",
        "typedef struct {",
        f"    double w[{N}][2]; /* DF2T state (w1, w2) of every section */",
        f"}} {name}_state;",
        "",
        "/* Zero the state (call once before the first step, or to reset). */",
        f"static inline void {name}_init({name}_state *s)",
        "{",
        "    int i;",
        f"    for (i = 0; i < {N}; ++i) {{",
        "        s->w[i][0] = 0.0;",
        "        s->w[i][1] = 0.0;",
        "    }",
        "}",
        "",
        "/* One sample: loop error e in, controller output u out. */",
        f"static inline double {name}_step({name}_state *s, double e)",
        "{",
        "    double x = e;",
        "    int i;",
        f"    for (i = 0; i < {N}; ++i) {{",
        f"        const double *c = {name}_sos[i];",
        "        const double y = c[0] * x + s->w[i][0];",
        "        s->w[i][0] = c[1] * x - c[4] * y + s->w[i][1];",
        "        s->w[i][1] = c[2] * x - c[5] * y;",
        "        x = y;",
        "    }",
        "    return x;",
        "}",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)


def export_c_header(
    sos: SOS, meta: dict[str, Any], path: str | Path, name: str = "flexjoint_ctrl"
) -> Path:
    """Write a self-contained C99 header (atomically).

    Contents: ``NAME_N_SECTIONS``, ``NAME_FS``, ``NAME_DT``,
    ``static const double NAME_sos[N][6]`` (round-trip decimal literals), the
    state struct ``NAME_state``, ``void NAME_init(NAME_state *s)`` and
    ``double NAME_step(NAME_state *s, double e)``, which implements the same
    DF2T recursion as :func:`sos_filter`, operation for operation; ``meta``
    goes into the leading comment.

    Parameters
    ----------
    sos : SOS
        The second-order sections and sample time to export.
    meta : dict
        Provenance written into the leading comment.
    path : str or pathlib.Path
        Destination ``.h`` file.
    name : str
        C prefix of every identifier (see :func:`c_header_text`).

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> p = export_c_header(s, {}, pathlib.Path(tempfile.mkdtemp()) / "k.h", name="k")
    >>> "static const double k_sos[K_N_SECTIONS][6]" in p.read_text()
    True
    """
    if not isinstance(meta, dict):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    return atomic_write_text(path, c_header_text(sos, meta, name))

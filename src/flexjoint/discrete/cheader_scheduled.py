"""The C99 header of a scheduled controller: the table, the interpolation, the fixed position loop.

:func:`scheduled_header_text` renders a self-contained header for a
:class:`flexjoint.discrete.scheduled.ScheduledTable`: the table (``p`` values and
``A, B, C, D`` per row as ``static const double``), a state struct, ``init`` and
``step(state, e, Jl)`` of the velocity controller doing exactly what
:meth:`~flexjoint.discrete.scheduled.ScheduledTable.step` does, and the fixed
position controller as second-order sections (direct form II transposed, the
recursion of :func:`flexjoint.discrete.sections.sos_filter`).
"""

from __future__ import annotations

import json
import textwrap
from typing import Any

from ..errors import InputError
from ..fileio import json_ready
from .cheader import _c_double, _c_name, _comment
from .scheduled import TABLE_CONVENTIONS, ScheduledTable

__all__ = ["scheduled_header_text"]


def _wrap(text: str) -> list[str]:
    return textwrap.wrap(
        _comment(text), 88, initial_indent=" * ", subsequent_indent=" *   ", break_long_words=False
    )


def _vec(v: Any) -> str:
    return "{" + ", ".join(_c_double(x) for x in v) + "}"


def scheduled_header_text(
    tab: ScheduledTable, meta: dict[str, Any], name: str = "flexjoint_schedule"
) -> str:
    """The text of the scheduled controller's C99 header.

    Identifiers (``NAME`` the prefix): ``NAME_N_ROWS``, ``NAME_N_STATES``,
    ``NAME_FS``, ``NAME_DT``, ``NAME_JL_MIN``, ``NAME_JL_MAX``, the tables
    ``NAME_p``, ``NAME_A``, ``NAME_B``, ``NAME_C``, ``NAME_D``; ``NAME_velocity_state``,
    ``NAME_velocity_init``, ``double NAME_velocity_step(NAME_velocity_state *s,
    double e, double Jl)``; ``NAME_position_sos``, ``NAME_position_state``,
    ``NAME_position_init``, ``double NAME_position_step(NAME_position_state *s, double e)``.

    Parameters
    ----------
    tab : ScheduledTable
        The table (with its measured checks, written into the comment).
    meta : dict
        Provenance, one ``key: JSON value`` line per entry in the leading comment.
    name : str
        C prefix, a C identifier of at most 41 characters that is not a keyword.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> from flexjoint.discrete.sections import SOS
    >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
    ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
    ...                    np.zeros(2), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
    >>> "double k_velocity_step(k_velocity_state *s, double e, double Jl)" in (
    ...     scheduled_header_text(t, {}, name="k"))
    True
    """
    if not isinstance(tab, ScheduledTable):
        raise InputError("table", f"must be a ScheduledTable, got {type(tab).__name__}")
    if not isinstance(meta, dict):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    name = _c_name(name)
    U = name.upper()
    NR, NS, NP = f"{U}_N_ROWS", f"{U}_N_STATES", f"{U}_N_POSITION_SECTIONS"
    c = tab.checks
    if c is not None:
        err = (
            f"Measured (relative frequency-response differences up to {c.max_fraction:g} x "
            f"Nyquist): interpolation error {c.interpolation_error:.3g} (largest, at Jl = "
            f"{c.interpolation_error_jl:.6g} kg m^2; interpolated vs discretised exactly at "
            "the midpoints in p between rows and at the design inertias); table rows vs the "
            f"continuous controller {c.discretisation_error:.3g} (at Jl = "
            f"{c.discretisation_error_jl:.6g}); position controller "
            f"{c.position_discretisation_error:.3g}; fastest pole {c.nyquist_ratio:.3g} x Nyquist."
        )
    else:
        err = "Interpolation error: not measured (table read from a file without checks)."
    meta_lines: list[str] = []
    for key, value in json_ready(meta).items():
        meta_lines += textwrap.wrap(
            f"{key}: {json.dumps(value)}", 88, subsequent_indent="    ", break_long_words=False
        )
    A = ",\n".join("    {" + ", ".join(_vec(r) for r in Ak) + "}" for Ak in tab.A.tolist())
    B = ",\n".join("    " + _vec(r) for r in tab.B.tolist())
    C = ",\n".join("    " + _vec(r) for r in tab.C.tolist())
    sos = ",\n".join("    " + _vec(r) for r in tab.position.sections.tolist())
    lo, hi = tab.jl_range
    lines = [
        f"/* {name}.h - scheduled discrete controller exported by flexjoint (self-contained C99).",
        " *",
        f" * Design {tab.name!r}; sample rate {tab.fs!r} Hz (dt = {tab.dt!r} s), method "
        f"{tab.method}" + (f", prewarp {tab.prewarp!r} rad/s." if tab.prewarp else "."),
        " *",
        " * Velocity controller (follows the link inertia Jl [kg m^2], in "
        f"[{lo:.12g}, {hi:.12g}]):",
        *_wrap("Signals: " + TABLE_CONVENTIONS["velocity"] + "."),
        f" * Call {name}_velocity_step once per sample with e and the current Jl; it returns u.",
        *_wrap(
            f"Table: {tab.n_rows} rows at p = 1/Jl uniform in [1/Jl_max, 1/Jl_min] ({name}_p, "
            "increasing), each the realisation discretised at that p, all in one state "
            f"basis ({TABLE_CONVENTIONS['basis']})."
        ),
        *_wrap(
            "Interpolation (per sample): p = 1/Jl; "
            + TABLE_CONVENTIONS["interpolation"]
            + "; the segment is found by bisection."
        ),
        *_wrap("Outside the range: " + TABLE_CONVENTIONS["clamp"] + "."),
        *_wrap("Per sample: " + TABLE_CONVENTIONS["step"] + "."),
        *_wrap(err),
        " *",
        *_wrap(
            "Position controller (fixed): " + TABLE_CONVENTIONS["position"] + "; a cascade of "
            f"{tab.position.n_sections} second-order sections, direct form II transposed, "
            "rows {b0, b1, b2, 1, a1, a2}:"
        ),
        " *   y = b0*x + w1;  w1 = b1*x - a1*y + w2;  w2 = b2*x - a2*y  (per section, in order).",
        " *",
        " * This header does not clip: the caller applies Kt and the torque limit to u.",
        " * Agreement with the Python reference to rounding needs IEEE double arithmetic",
        " * without contraction into fused multiply-adds (e.g. -ffp-contract=off).",
        " *",
        " * Metadata:",
        *(" *   " + _comment(line) for line in meta_lines),
        " */",
        f"#ifndef {U}_H",
        f"#define {U}_H",
        "",
        f"#define {NR} {tab.n_rows}",
        f"#define {NS} {tab.n_states}",
        f"#define {NP} {tab.position.n_sections}",
        f"#define {U}_FS {_c_double(tab.fs)}",
        f"#define {U}_DT {_c_double(tab.dt)}",
        f"#define {U}_JL_MIN {_c_double(lo)}",
        f"#define {U}_JL_MAX {_c_double(hi)}",
        "",
        "/* p = 1/Jl of the rows [1/(kg m^2)], increasing */",
        f"static const double {name}_p[{NR}] = {_vec(tab.p.tolist())};",
        f"static const double {name}_A[{NR}][{NS}][{NS}] = {{",
        A,
        "};",
        f"static const double {name}_B[{NR}][{NS}] = {{",
        B,
        "};",
        f"static const double {name}_C[{NR}][{NS}] = {{",
        C,
        "};",
        f"static const double {name}_D[{NR}] = {_vec(tab.D.tolist())};",
        "",
        "typedef struct {",
        f"    double x[{NS}]; /* velocity-controller state */",
        f"}} {name}_velocity_state;",
        "",
        "/* Zero the state (call once before the first step, or to reset). */",
        f"static inline void {name}_velocity_init({name}_velocity_state *s)",
        "{",
        "    int i;",
        f"    for (i = 0; i < {NS}; ++i) {{",
        "        s->x[i] = 0.0;",
        "    }",
        "}",
        "",
        "/* One sample: velocity error e [rad/s] and link inertia Jl [kg m^2] in, u out. */",
        f"static inline double {name}_velocity_step({name}_velocity_state *s, double e, double Jl)",
        "{",
        "    const double p = 1.0 / Jl;",
        "    double t, u, xn[" + NS + "];",
        "    int k, lo, hi, i, j;",
        f"    if (!(p > {name}_p[0])) {{",
        "        k = 0;",
        "        t = 0.0;",
        f"    }} else if (!(p < {name}_p[{NR} - 1])) {{",
        f"        k = {NR} - 2;",
        "        t = 1.0;",
        "    } else {",
        "        lo = 0;",
        f"        hi = {NR} - 1;",
        "        while (hi - lo > 1) {",
        "            const int mid = lo + (hi - lo) / 2;",
        f"            if ({name}_p[mid] <= p) {{",
        "                lo = mid;",
        "            } else {",
        "                hi = mid;",
        "            }",
        "        }",
        "        k = lo;",
        f"        t = (p - {name}_p[k]) / ({name}_p[k + 1] - {name}_p[k]);",
        "    }",
        f"    u = ({name}_D[k] + t * ({name}_D[k + 1] - {name}_D[k])) * e;",
        f"    for (j = 0; j < {NS}; ++j) {{",
        f"        u += ({name}_C[k][j] + t * ({name}_C[k + 1][j] - {name}_C[k][j])) * s->x[j];",
        "    }",
        f"    for (i = 0; i < {NS}; ++i) {{",
        f"        double acc = ({name}_B[k][i] + t * ({name}_B[k + 1][i] - {name}_B[k][i])) * e;",
        f"        for (j = 0; j < {NS}; ++j) {{",
        f"            acc += ({name}_A[k][i][j] + t * ({name}_A[k + 1][i][j] - {name}_A[k][i][j]))"
        " * s->x[j];",
        "        }",
        "        xn[i] = acc;",
        "    }",
        f"    for (i = 0; i < {NS}; ++i) {{",
        "        s->x[i] = xn[i];",
        "    }",
        "    return u;",
        "}",
        "",
        f"static const double {name}_position_sos[{NP}][6] = {{",
        sos,
        "};",
        "",
        "typedef struct {",
        f"    double w[{NP}][2]; /* DF2T state (w1, w2) of every section */",
        f"}} {name}_position_state;",
        "",
        "/* Zero the state (call once before the first step, or to reset). */",
        f"static inline void {name}_position_init({name}_position_state *s)",
        "{",
        "    int i;",
        f"    for (i = 0; i < {NP}; ++i) {{",
        "        s->w[i][0] = 0.0;",
        "        s->w[i][1] = 0.0;",
        "    }",
        "}",
        "",
        "/* One sample: position error e = r - qm [rad] in, velocity reference r_v out. */",
        f"static inline double {name}_position_step({name}_position_state *s, double e)",
        "{",
        "    double x = e;",
        "    int i;",
        f"    for (i = 0; i < {NP}; ++i) {{",
        f"        const double *c = {name}_position_sos[i];",
        "        const double y = c[0] * x + s->w[i][0];",
        "        s->w[i][0] = c[1] * x - c[4] * y + s->w[i][1];",
        "        s->w[i][1] = c[2] * x - c[5] * y;",
        "        x = y;",
        "    }",
        "    return x;",
        "}",
        "",
        f"#endif /* {U}_H */",
        "",
    ]
    return "\n".join(lines)

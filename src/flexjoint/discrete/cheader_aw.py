"""The C99 header of a discrete state-space controller with anti-windup and its
Python reference.

The second-order-section header of :mod:`flexjoint.discrete.cheader` has no
place for the anti-windup term (its states are not the controller's), so a
controller with an anti-windup gain ``L`` is exported in state space::

    u   = C x + D e                         (the command)
    u_a = min(max(u, -U_MAX), U_MAX)        (the applied torque)
    x   = A x + B e + L (u_a - u)

**The header clips the torque itself**: ``NAME_step(s, e)`` returns the
clipped ``u_a`` (``NAME_U_MAX``, the limit of the design) and updates the
state with it. A drive whose actual applied torque differs (a current limit,
a torque ramp, another saturation downstream) uses the two-phase form:
``u = NAME_output(s, e)`` (the command, no state change), then, once the
applied torque is known, ``NAME_update(s, e, u_applied)``; ``NAME_step`` is
exactly ``NAME_output`` followed by ``NAME_update`` with the clipped value.
Both sides compute operation for operation the same sums (row by row, in
index order, ``D e`` last in ``u``; ``B e`` first, then ``L d``, then ``A x`` in
the update), so :func:`antiwindup_filter` reproduces the compiled C to
round-off (bit for bit without fused multiply-adds, e.g. ``-ffp-contract=off``).
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..errors import InputError, check_positive
from ..fileio import atomic_write_text, json_ready
from .cheader import _c_double, _c_name, _comment

__all__ = ["antiwindup_filter", "antiwindup_header_text", "export_antiwindup_header"]


def _parts(K: control.StateSpace, gain: Any) -> tuple[np.ndarray, ...]:
    if not isinstance(K, control.StateSpace) or not K.isdtime(strict=True):
        raise InputError("controller", "must be a discrete-time control.StateSpace (dt > 0)")
    if K.ninputs != 1 or K.noutputs != 1:
        raise InputError("controller", f"must be SISO, got {K.ninputs} x {K.noutputs}")
    n = K.nstates
    A = np.asarray(K.A, float).reshape(n, n)
    B = np.asarray(K.B, float).reshape(n)
    C = np.asarray(K.C, float).reshape(n)
    D = float(np.asarray(K.D)[0, 0])
    g = np.zeros(n) if gain is None else np.asarray(gain, float).reshape(-1)
    if g.size != n or not np.all(np.isfinite(g)):
        raise InputError("antiwindup.gain", f"must be {n} finite numbers, got {g.size}")
    return A, B, C, D, g


def antiwindup_filter(
    K: control.StateSpace, gain: Any, e: Any, limit: float, *, applied: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Run the controller with anti-windup on a sequence of errors (the C header's arithmetic).

    Parameters
    ----------
    K : control.StateSpace
        Discrete SISO controller ``e -> u``.
    gain : array_like or None
        Anti-windup gain ``L`` (one entry per state); None: zeros.
    e : array_like
        Loop errors, one per sample.
    limit : float
        Torque limit ``U_MAX`` (> 0; ``inf``: no clipping).
    applied : array_like, optional
        Applied torques to update with instead of the clipped command (the
        two-phase ``NAME_output`` / ``NAME_update`` form).

    Returns
    -------
    command : numpy.ndarray
        ``u = C x + D e`` per sample.
    applied : numpy.ndarray
        The torque the state was updated with (the clipped command by default).

    Examples
    --------
    A discrete integrator ``x[k+1] = x + e``, ``u = x`` at +-1 with back-calculation 0.5:

    >>> K = control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 1.0)
    >>> cmd, app = antiwindup_filter(K, [0.5], [2.0, 2.0, 2.0, -1.0], 1.0)
    >>> cmd.tolist(), app.tolist()
    ([0.0, 2.0, 3.5, 4.25], [0.0, 1.0, 1.0, 1.0])
    """
    A, B, C, D, g = _parts(K, gain)
    lim = check_positive("limit", limit)
    ev = np.asarray(e, float).reshape(-1)
    ext = None if applied is None else np.asarray(applied, float).reshape(-1)
    if ext is not None and ext.size != ev.size:
        raise InputError("applied", f"must have {ev.size} samples, got {ext.size}")
    n = A.shape[0]
    x = [0.0] * n
    Al, Bl, Cl, gl = A.tolist(), B.tolist(), C.tolist(), g.tolist()
    cmd = np.empty(ev.size)
    app = np.empty(ev.size)
    for k, ek in enumerate(ev.tolist()):
        u = 0.0
        for j in range(n):
            u = u + Cl[j] * x[j]
        u = u + D * ek
        if ext is not None:
            ua = float(ext[k])
        else:
            ua = lim if u > lim else (-lim if u < -lim else u)
        d = ua - u
        xn = [0.0] * n
        for i in range(n):
            acc = Bl[i] * ek + gl[i] * d
            row = Al[i]
            for j in range(n):
                acc = acc + row[j] * x[j]
            xn[i] = acc
        x = xn
        cmd[k], app[k] = u, ua
    return cmd, app


def antiwindup_header_text(
    K: control.StateSpace,
    gain: Any,
    limit: float,
    meta: dict[str, Any],
    name: str = "flexjoint_ctrl",
) -> str:
    """The C99 header of a state-space controller with anti-windup (module docstring).

    Parameters
    ----------
    K : control.StateSpace
        Discrete SISO controller ``e -> u``.
    gain : array_like or None
        Anti-windup gain ``L``; None: zeros (a plain clipped controller).
    limit : float
        ``NAME_U_MAX`` (> 0, finite).
    meta : dict
        Provenance written into the leading comment.
    name : str
        C prefix of every identifier.

    Returns
    -------
    str

    Examples
    --------
    >>> K = control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.0005)
    >>> text = antiwindup_header_text(K, [0.5], 20.0, {}, name="k")
    >>> "double k_step(k_state *s, double e)" in text, "#define K_U_MAX 20.0" in text
    (True, True)
    """
    A, B, C, D, g = _parts(K, gain)
    lim = check_positive("limit", limit)
    if not math.isfinite(lim):
        raise InputError("limit", "must be finite (the header clips the torque)")
    name = _c_name(name)
    P = name.upper()
    n = A.shape[0]
    nn = max(n, 1)  # C forbids zero-length arrays
    meta_lines: list[str] = []
    for key, value in json_ready(meta).items():
        meta_lines += textwrap.wrap(
            f"{key}: {json.dumps(value)}", 88, subsequent_indent="    ", break_long_words=False
        )

    def vec(v: np.ndarray) -> str:
        return "{" + ", ".join(_c_double(c) for c in (v if v.size else [0.0])) + "}"

    rows = ",\n".join("    " + vec(r) for r in (A if n else np.zeros((1, 1))))
    lines = [
        f"/* {name}.h - discrete controller with anti-windup, exported by flexjoint (C99).",
        " *",
        f" * State space, {n} states, double precision, sample time {K.dt!r} s. Per sample:",
        " *   u   = C x + D e;                      (the command)",
        f" *   u_a = clip(u, -{P}_U_MAX, {P}_U_MAX);  (the output applied)",
        " *   x   = A x + B e + L (u_a - u);        (anti-windup gain L)",
        f" * {name}_step(s, e) CLIPS THE TORQUE ITSELF and returns u_a. If the torque actually",
        " * applied differs (another limit downstream), call",
        f" * u = {name}_output(s, e), apply it, then {name}_update(s, e, u_applied).",
        " * Sums are formed in index order (C x then + D e; B e + L d, then + A x),",
        " * as in the Python reference flexjoint.discrete.cheader_aw.antiwindup_filter;",
        " * bit-for-bit agreement needs no fused multiply-adds (e.g. -ffp-contract=off).",
        " *",
        " * Metadata:",
        *(" *   " + _comment(line) for line in meta_lines),
        " */",
        f"#ifndef {P}_H",
        f"#define {P}_H",
        "",
        f"#define {P}_N_STATES {n}",
        f"#define {P}_DT {_c_double(K.dt)}",
        f"#define {P}_U_MAX {_c_double(lim)}",
        "",
        f"static const double {name}_A[{nn}][{nn}] = {{",
        rows,
        "};",
        f"static const double {name}_B[{nn}] = {vec(B)};",
        f"static const double {name}_C[{nn}] = {vec(C)};",
        f"static const double {name}_L[{nn}] = {vec(g)};",
        f"static const double {name}_D = {_c_double(D)};",
        "",
        "typedef struct {",
        f"    double x[{nn}]; /* controller state */",
        f"}} {name}_state;",
        "",
        "/* Zero the state (call once before the first step, or to reset). */",
        f"static inline void {name}_init({name}_state *s)",
        "{",
        "    int i;",
        f"    for (i = 0; i < {nn}; ++i) {{",
        "        s->x[i] = 0.0;",
        "    }",
        "}",
        "",
        "/* The torque command u = C x + D e of this sample (the state is not changed). */",
        f"static inline double {name}_output(const {name}_state *s, double e)",
        "{",
        "    double u = 0.0;",
        "    int j;",
        f"    for (j = 0; j < {P}_N_STATES; ++j) {{",
        f"        u = u + {name}_C[j] * s->x[j];",
        "    }",
        f"    return u + {name}_D * e;",
        "}",
        "",
        "/* The state update with the torque actually applied this sample. */",
        f"static inline void {name}_update({name}_state *s, double e, double u_applied)",
        "{",
        f"    double xn[{nn}];",
        f"    const double d = u_applied - {name}_output(s, e);",
        "    int i, j;",
        f"    for (i = 0; i < {P}_N_STATES; ++i) {{",
        f"        double acc = {name}_B[i] * e + {name}_L[i] * d;",
        f"        for (j = 0; j < {P}_N_STATES; ++j) {{",
        f"            acc = acc + {name}_A[i][j] * s->x[j];",
        "        }",
        "        xn[i] = acc;",
        "    }",
        f"    for (i = 0; i < {P}_N_STATES; ++i) {{",
        "        s->x[i] = xn[i];",
        "    }",
        "}",
        "",
        f"/* One sample: loop error e in, the clipped torque (+-{P}_U_MAX) out. */",
        f"static inline double {name}_step({name}_state *s, double e)",
        "{",
        f"    const double u = {name}_output(s, e);",
        f"    const double ua = u > {P}_U_MAX ? {P}_U_MAX : (u < -{P}_U_MAX ? -{P}_U_MAX : u);",
        f"    {name}_update(s, e, ua);",
        "    return ua;",
        "}",
        "",
        f"#endif /* {P}_H */",
        "",
    ]
    return "\n".join(lines)


def export_antiwindup_header(
    K: control.StateSpace,
    gain: Any,
    limit: float,
    meta: dict[str, Any],
    path: str | Path,
    name: str = "flexjoint_ctrl",
) -> Path:
    """Write :func:`antiwindup_header_text` atomically.

    Parameters
    ----------
    K : control.StateSpace
        Discrete SISO controller ``e -> u``.
    gain : array_like or None
        Anti-windup gain ``L``.
    limit : float
        ``NAME_U_MAX`` (N m).
    meta : dict
        Provenance for the leading comment.
    path : str or pathlib.Path
        Destination ``.h`` file.
    name : str
        C prefix of every identifier.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> K = control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.0005)
    >>> p = export_antiwindup_header(K, [0.5], 20.0, {}, pathlib.Path(tempfile.mkdtemp()) / "k.h",
    ...                              name="k")
    >>> "k_update(k_state *s, double e, double u_applied)" in p.read_text()
    True
    """
    if not isinstance(meta, dict):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    return atomic_write_text(path, antiwindup_header_text(K, gain, limit, meta, name))

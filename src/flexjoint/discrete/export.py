"""Second-order sections and export of discrete controllers (docs/method.md#discretisation).

* :func:`to_sos` — real second-order sections of a discrete SISO controller,
  from its poles, zeros and gain, with a stated pairing and ordering;
* :func:`sos_filter` — the reference difference equation (direct form II
  transposed, float64), the exact recursion the C header implements;
* :func:`export_json`, :func:`export_c_header` — coefficient files (the C
  header is self-contained C99: coefficient array, state struct, init and
  step functions), written atomically;
* :func:`load_controller_json` — a loop controller from the ``controller.json``
  written by ``flexjoint design``;
* :func:`export_controller` — the whole ``flexjoint export`` job.

Section format: one row ``[b0, b1, b2, 1, a1, a2]`` per section (SciPy's
``sos`` layout), ``H_i(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``,
cascaded in row order. Difference equation of one section (input ``x``,
output ``y``, state ``w1, w2``)::

    y  = b0 x + w1
    w1 = b1 x - a1 y + w2
    w2 = b2 x - a2 y
"""

from __future__ import annotations

import json
import keyword
import math
import re
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..errors import InputError, VerificationError
from ..fileio import atomic_write_json, atomic_write_text, json_ready
from ..lti import frequency_response, to_zpk, zpk_ss

__all__ = [
    "FORMAT_NAME",
    "FORMATS",
    "INTEGRATOR_TOL",
    "LOOPS",
    "LoadedController",
    "SOS",
    "ExportResult",
    "c_header_text",
    "export_c_header",
    "export_controller",
    "export_json",
    "load_controller_json",
    "load_sos_json",
    "sos_filter",
    "to_sos",
]

#: ``format`` field of the exported JSON.
FORMAT_NAME = "flexjoint-sos"
#: Discrete poles within this distance of ``z = 1`` are set to exactly 1.
INTEGRATOR_TOL = 1e-12
#: Relative tolerance of the SOS-vs-model frequency-response self-check.
SOS_VERIFY_RTOL = 1e-6
#: Loops of a ``controller.json``.
LOOPS = ("velocity", "position")
#: Relative tolerance of the zpk-vs-ss consistency check of a controller.json.
ZPK_SS_RTOL = 1e-6

_PAIRING = (
    "poles within INTEGRATOR_TOL of z = 1 are set to exactly 1 (integrators); "
    "each complex-conjugate pole pair forms one section; real poles are sorted in "
    "descending order, the largest one forms a first-order section when their number "
    "is odd, and the rest are paired outermost-in (largest with smallest) so that the "
    "two roots of a quadratic are far apart; zeros are grouped the same way; each zero "
    "pair goes to the nearest free two-pole section, a single zero to the nearest "
    "section with room; sections are ordered by increasing pole radius (the poles "
    "closest to the unit circle last); numerators are monic times |k|^(1/n), the sign "
    "of k on the first section"
)
_DF2T = "y = b0*x + w1; w1 = b1*x - a1*y + w2; w2 = b2*x - a2*y (per section, in order)"


@dataclass(frozen=True)
class SOS:
    """Second-order sections of a discrete SISO filter.

    Parameters
    ----------
    sections : numpy.ndarray
        ``(n, 6)`` rows ``[b0, b1, b2, 1, a1, a2]``, real and finite.
    dt : float
        Sample period (s).
    pairing : str
        How roots were grouped and sections ordered.

    Examples
    --------
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> s.n_sections, s.fs
    (1, 100.0)
    """

    sections: np.ndarray
    dt: float
    pairing: str = field(default="given", repr=False)

    def __post_init__(self) -> None:
        arr = np.array(self.sections, dtype=float, copy=True)
        if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] < 1:
            raise InputError("sections", f"must have shape (n >= 1, 6), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError("sections", "must contain finite numbers only")
        if not np.all(arr[:, 3] == 1.0):
            raise InputError("sections", "a0 (column 3) must be exactly 1 in every section")
        dt = float(self.dt)
        if not (math.isfinite(dt) and dt > 0):
            raise InputError("dt", f"must be finite and > 0, got {self.dt!r}")
        arr.setflags(write=False)
        object.__setattr__(self, "sections", arr)
        object.__setattr__(self, "dt", dt)

    @property
    def n_sections(self) -> int:
        """Number of sections."""
        return int(self.sections.shape[0])

    @property
    def fs(self) -> float:
        """Sample rate (Hz)."""
        return 1.0 / self.dt

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Complex response at ``exp(j omega dt)`` (omega in rad/s)."""
        zi = np.exp(-1j * np.asarray(omega, dtype=float) * self.dt)
        h = np.ones(zi.shape, dtype=complex)
        for b0, b1, b2, _a0, a1, a2 in self.sections:
            h *= (b0 + b1 * zi + b2 * zi**2) / (1.0 + a1 * zi + a2 * zi**2)
        return h


# --------------------------------------------------------------------------- pairing
def _split(roots: np.ndarray) -> tuple[list[complex], list[float]]:
    """Complex roots (one per conjugate pair, imag > 0) and real roots."""
    tol = 1e-9
    cplx_pos = [r for r in roots if r.imag > tol * (1 + abs(r))]
    cplx_neg = [r for r in roots if r.imag < -tol * (1 + abs(r))]
    real = [float(r.real) for r in roots if abs(r.imag) <= tol * (1 + abs(r))]
    if len(cplx_pos) != len(cplx_neg):
        raise InputError("Kd", "complex roots must come in conjugate pairs")
    left = list(cplx_neg)
    for r in cplx_pos:
        d = [abs(r - np.conj(q)) for q in left]
        i = int(np.argmin(d))
        if d[i] > 1e-6 * (1 + abs(r)):
            raise InputError("Kd", f"complex root {r} has no conjugate partner")
        left.pop(i)
    return [complex(r.real, r.imag) for r in cplx_pos], real


def _groups(roots: np.ndarray) -> list[tuple[complex, ...]]:
    cplx, real = _split(roots)
    out: list[tuple[complex, ...]] = [(r, r.conjugate()) for r in cplx]
    real = sorted(real, reverse=True)
    if len(real) % 2:
        out.append((complex(real.pop(0)),))
    while real:
        out.append((complex(real.pop(0)), complex(real.pop(-1))))
    return out


def _poly(group: tuple[complex, ...]) -> np.ndarray:
    """Monic real polynomial of the roots, highest power first."""
    if len(group) == 2 and group[0].imag != 0:
        r = group[0]
        return np.array([1.0, -2.0 * r.real, r.real**2 + r.imag**2])
    if len(group) == 2:
        a, b = group[0].real, group[1].real
        return np.array([1.0, -(a + b), a * b])
    if len(group) == 1:
        return np.array([1.0, -group[0].real])
    return np.array([1.0])


def _dist(g: tuple[complex, ...], h: tuple[complex, ...]) -> float:
    return min(abs(a - b) for a in g for b in h)


def _sections(k: float, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    p = np.where(np.abs(p - 1.0) <= INTEGRATOR_TOL, 1.0 + 0j, p)
    pg = _groups(p) or [()]
    zg = _groups(z)
    assigned: list[list[tuple[complex, ...]]] = [[] for _ in pg]
    for g in sorted((g for g in zg if len(g) == 2), key=lambda g: -abs(g[0])):
        free = [i for i, s in enumerate(pg) if len(s) == 2 and not assigned[i]]
        i = min(free, key=lambda i: _dist(g, pg[i]))
        assigned[i].append(g)
    for g in (g for g in zg if len(g) == 1):
        room = [i for i, s in enumerate(pg) if sum(map(len, assigned[i])) < len(s)]
        i = min(room, key=lambda i: _dist(g, pg[i]))
        assigned[i].append(g)
    order = sorted(range(len(pg)), key=lambda i: max((abs(r) for r in pg[i]), default=0.0))
    n = len(pg)
    scale = abs(k) ** (1.0 / n)
    rows = []
    for j, i in enumerate(order):
        den = _poly(pg[i])
        num = np.array([1.0])
        for g in assigned[i]:
            num = np.convolve(num, _poly(g))
        b = np.zeros(3)
        b[len(den) - len(num) : len(den)] = num  # z^-1 form: delay by the degree gap
        a = np.zeros(3)
        a[: len(den)] = den
        b = b * scale * (math.copysign(1.0, k) if j == 0 else 1.0)
        rows.append([b[0], b[1], b[2], 1.0, a[1], a[2]])
    return np.array(rows, dtype=float)


def to_sos(Kd: control.LTI) -> SOS:
    """Real second-order sections of a discrete SISO model.

    Poles, zeros and gain come from :func:`flexjoint.lti.to_zpk` (eigenvalues
    and invariant zeros of the realisation; no pair is cancelled). Pairing
    and ordering:

    * poles within :data:`INTEGRATOR_TOL` of ``z = 1`` are set to exactly 1, so
      an integrator stays an integrator (``a1 = -1`` in its own section or
      ``1 + a1 + a2 = 0`` exactly in a pair);
    * each complex-conjugate pair forms one section with real coefficients
      ``[1, -2 Re p, |p|^2]``;
    * real poles are sorted in descending order; when their number is odd the
      largest forms a first-order section; the rest are paired outermost-in
      (largest with smallest), which keeps the two roots of each quadratic
      far apart (close real roots in one quadratic are ill-conditioned);
    * zeros are grouped the same way; every zero pair goes to the nearest free
      two-pole section, a single zero to the nearest section with room;
      sections with fewer zeros than poles get leading ``b`` zeros (delays);
    * sections are ordered by increasing pole radius (poles closest to the
      unit circle last, as in SciPy's ``zpk2sos``);
    * numerators are monic times ``|k|^(1/n)``, the sign of ``k`` on the first.

    The result is verified: its frequency response must match ``Kd``'s to
    :data:`SOS_VERIFY_RTOL` (relative to the peak) on a grid up to Nyquist.

    Raises
    ------
    InputError
        ``Kd`` not a discrete SISO LTI model, improper, or with unpaired
        complex roots.
    VerificationError
        The sections do not reproduce ``Kd``.

    Examples
    --------
    >>> Kd = control.ss([[0.5]], [[1.0]], [[0.25]], [[1.0]], 0.01)  # (z - 0.25)/(z - 0.5)
    >>> to_sos(Kd).sections.round(12).tolist()
    [[1.0, -0.25, 0.0, 1.0, -0.5, 0.0]]
    """
    if not isinstance(Kd, control.LTI) or not Kd.isdtime(strict=True):
        raise InputError("Kd", "must be a discrete-time python-control LTI model (dt > 0)")
    if Kd.ninputs != 1 or Kd.noutputs != 1:
        raise InputError("Kd", "must be SISO")
    k, z, p = to_zpk(Kd, cancel_rtol=0.0)
    if len(z) > len(p):
        raise InputError("Kd", f"is improper: {len(z)} zeros > {len(p)} poles")
    if not (np.isfinite(k) and np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
        raise InputError("Kd", "has non-finite poles, zeros or gain")
    sos = SOS(_sections(float(k), z, p), float(Kd.dt), pairing=_PAIRING)
    w = np.linspace(0.0, math.pi / sos.dt, 257)[1:-1]
    ref = frequency_response(Kd, w)
    got = sos.frequency_response(w)
    err = float(np.max(np.abs(got - ref)) / max(float(np.max(np.abs(ref))), 1e-300))
    if not err <= SOS_VERIFY_RTOL:
        raise VerificationError(
            f"second-order sections do not reproduce the model: relative difference {err:.3g}"
        )
    return sos


# --------------------------------------------------------------------------- filter
def _as_sections(sos: SOS | np.ndarray) -> np.ndarray:
    return sos.sections if isinstance(sos, SOS) else SOS(np.asarray(sos), 1.0).sections


def sos_filter(sos: SOS | np.ndarray, u: np.ndarray) -> np.ndarray:
    """Reference difference equation: the cascade in direct form II
    transposed, float64, zero initial state.

    Evaluates, per sample and section in order, ``y = b0 x + w1;
    w1 = b1 x - a1 y + w2; w2 = b2 x - a2 y`` with IEEE double arithmetic
    in exactly this operation order (the order of the exported C code).

    Examples
    --------
    >>> sos_filter(np.array([[1.0, 0.0, 0.0, 1.0, -0.5, 0.0]]), [1.0, 0.0, 0.0]).tolist()
    [1.0, 0.5, 0.25]
    """
    sec = [tuple(float(c) for c in row) for row in _as_sections(sos)]
    x_in = np.asarray(u, dtype=float).reshape(-1)
    if not np.all(np.isfinite(x_in)):
        raise InputError("u", "must contain finite numbers only")
    w1 = [0.0] * len(sec)
    w2 = [0.0] * len(sec)
    out = np.empty(x_in.size)
    for n, xn in enumerate(x_in.tolist()):
        x = xn
        for i, (b0, b1, b2, _a0, a1, a2) in enumerate(sec):
            y = b0 * x + w1[i]
            w1[i] = b1 * x - a1 * y + w2[i]
            w2[i] = b2 * x - a2 * y
            x = y
        out[n] = x
    return out


# --------------------------------------------------------------------------- files
def _json_record(sos: SOS, meta: dict[str, Any]) -> dict[str, Any]:
    return {
        "format": FORMAT_NAME,
        "version": 1,
        "form": "cascade of second-order sections, direct form II transposed",
        "transfer_function": "H(z) = prod_i (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)",
        "difference_equation": _DF2T,
        "dt": sos.dt,
        "fs": sos.fs,
        "n_sections": sos.n_sections,
        "sos_columns": ["b0", "b1", "b2", "a0", "a1", "a2"],
        "sos": sos.sections.tolist(),
        "pairing": sos.pairing,
        "meta": json_ready(meta),
    }


def export_json(sos: SOS, meta: dict[str, Any], path: str | Path) -> Path:
    """Write the sections and ``meta`` as JSON (atomically).

    Layout: ``format``, ``version``, ``form``, ``difference_equation``,
    ``dt``, ``fs``, ``n_sections``, ``sos`` (rows ``[b0, b1, b2, 1, a1, a2]``,
    floats written with round-trip precision), ``pairing`` and ``meta``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> p = export_json(s, {"loop": "velocity"}, pathlib.Path(tempfile.mkdtemp()) / "k.json")
    >>> load_sos_json(p).sections.tolist() == s.sections.tolist()
    True
    """
    if not isinstance(sos, SOS):
        raise InputError("sos", f"must be an SOS, got {type(sos).__name__}")
    if not isinstance(meta, dict):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    return atomic_write_json(path, _json_record(sos, meta))


def load_sos_json(path: str | Path) -> SOS:
    """Read the sections back from a file written by :func:`export_json`.

    Examples
    --------
    >>> load_sos_json("/nonexistent.json")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: path: cannot read /nonexistent.json: No such file or directory
    """
    rec = _read_json(path)
    if rec.get("format") != FORMAT_NAME:
        raise InputError("format", f"must be {FORMAT_NAME!r}, got {rec.get('format')!r}")
    for key in ("sos", "dt"):
        if key not in rec:
            raise InputError(key, "missing")
    try:
        arr = np.array(rec["sos"], dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError("sos", f"must be a list of 6-number rows ({exc})") from None
    return SOS(arr, rec["dt"], pairing=str(rec.get("pairing", "given")))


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

    Examples
    --------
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

    Examples
    --------
    >>> import tempfile, pathlib
    >>> s = SOS(np.array([[0.5, 0.5, 0.0, 1.0, -0.5, 0.0]]), dt=0.01)
    >>> p = export_c_header(s, {}, pathlib.Path(tempfile.mkdtemp()) / "k.h", name="k")
    >>> "static const double k_sos[K_N_SECTIONS][6]" in p.read_text()
    True
    """
    if not isinstance(meta, dict):
        raise InputError("meta", f"must be a dict, got {type(meta).__name__}")
    return atomic_write_text(path, c_header_text(sos, meta, name))


# --------------------------------------------------------------------------- controller.json
@dataclass(frozen=True)
class LoadedController:
    """One loop controller of a ``controller.json`` (continuous time).

    ``K`` is a balanced cascade realisation of the ``zpk`` entry (whose gain
    already includes ``kc``).
    """

    loop: str
    gain: float
    zeros: np.ndarray
    poles: np.ndarray
    K: control.StateSpace = field(repr=False)
    name: str = ""
    kc: float | None = None


def _read_json(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError("path", f"cannot read {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError("path", f"{p} is not UTF-8 text") from None
    try:
        rec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError("path", f"{p} is not valid JSON: {exc}") from None
    if not isinstance(rec, dict):
        raise InputError("path", f"{p} must hold a JSON object, got {type(rec).__name__}")
    return rec


def _number(field_name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(field_name, f"must be a finite number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise InputError(field_name, f"must be a finite number, got {v!r}")
    return x


def _roots(field_name: str, v: Any) -> np.ndarray:
    if not isinstance(v, list):
        raise InputError(field_name, f"must be a list of [re, im] pairs, got {v!r}")
    out = []
    for i, r in enumerate(v):
        if not (isinstance(r, list) and len(r) == 2):
            raise InputError(f"{field_name}[{i}]", f"must be an [re, im] pair, got {r!r}")
        out.append(
            complex(_number(f"{field_name}[{i}]", r[0]), _number(f"{field_name}[{i}]", r[1]))
        )
    arr = np.array(out, dtype=complex)
    pos = np.sort_complex(arr[arr.imag > 0])
    neg = np.sort_complex(np.conj(arr[arr.imag < 0]))
    if pos.size != neg.size or np.any(np.abs(pos - neg) > 1e-9 * (1 + np.abs(pos))):
        raise InputError(field_name, "complex roots must come in conjugate pairs")
    return arr


def _ss_entry(field_name: str, v: Any) -> control.StateSpace | None:
    if v is None:
        return None
    if not isinstance(v, dict) or not all(k in v for k in "ABCD"):
        raise InputError(field_name, "must be an object with A, B, C, D")
    try:
        mats = [np.array(v[k], dtype=float) for k in "ABCD"]
    except (TypeError, ValueError):
        raise InputError(field_name, "A, B, C, D must be numeric matrices") from None
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise InputError(field_name, "A, B, C, D must be finite")
    try:
        return control.ss(*mats)
    except (ValueError, TypeError) as exc:
        raise InputError(field_name, f"inconsistent matrix sizes ({exc})") from None


def load_controller_json(path: str | Path, loop: str = "velocity") -> LoadedController:
    """A loop controller from the ``controller.json`` of ``flexjoint design``.

    Reads ``<loop>.zpk`` (``gain``, ``zeros`` and ``poles`` as ``[re, im]``
    pairs, ``K(s) = gain prod(s - z) / prod(s - p)``, Kc included). When the
    balanced ``<loop>.ss`` is present too, the two must agree (frequency
    response, relative :data:`ZPK_SS_RTOL`), so an edited file cannot carry two
    different controllers.

    Raises
    ------
    InputError
        Unreadable or non-JSON file, unknown ``loop``, missing keys,
        non-finite numbers, unpaired complex roots, an improper controller,
        or ``zpk`` and ``ss`` that disagree; the field is named
        (e.g. ``velocity.zpk.gain``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "c.json"
    >>> _ = p.write_text('{"velocity": {"zpk": {"gain": 2.0, "zeros": [], "poles": [[0, 0]]}}}')
    >>> c = load_controller_json(p, "velocity")
    >>> c.gain, c.poles.tolist(), c.K.nstates
    (2.0, [0j], 1)
    """
    if loop not in LOOPS:
        raise InputError("loop", f"must be one of {', '.join(LOOPS)}, got {loop!r}")
    rec = _read_json(path)
    if loop not in rec:
        raise InputError(loop, f"missing in {path} (the file has: {', '.join(map(str, rec))})")
    lr = rec[loop]
    if not isinstance(lr, dict) or "zpk" not in lr or not isinstance(lr["zpk"], dict):
        raise InputError(f"{loop}.zpk", "missing (an object with gain, zeros, poles)")
    z_rec = lr["zpk"]
    for key in ("gain", "zeros", "poles"):
        if key not in z_rec:
            raise InputError(f"{loop}.zpk.{key}", "missing")
    k = _number(f"{loop}.zpk.gain", z_rec["gain"])
    z = _roots(f"{loop}.zpk.zeros", z_rec["zeros"])
    p = _roots(f"{loop}.zpk.poles", z_rec["poles"])
    if z.size > p.size:
        raise InputError(f"{loop}.zpk", f"improper controller: {z.size} zeros > {p.size} poles")
    K = zpk_ss(k, z, p) if p.size else control.ss([], [], [], [[k]])
    ss = _ss_entry(f"{loop}.ss", lr.get("ss"))
    if ss is not None:
        if ss.ninputs != 1 or ss.noutputs != 1:
            raise InputError(f"{loop}.ss", "must be SISO")
        mags = np.abs(np.concatenate([z, p]))
        w0 = float(np.exp(np.mean(np.log(mags[mags > 0])))) if np.any(mags > 0) else 1.0
        w = w0 * np.array([0.0137, 0.137, 1.37, 13.7])
        a, b = frequency_response(K, w), frequency_response(ss, w)
        if np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)) > ZPK_SS_RTOL:
            raise InputError(f"{loop}.ss", f"disagrees with {loop}.zpk (two different controllers)")
    kc = lr.get("kc")
    return LoadedController(
        loop=loop,
        gain=k,
        zeros=z,
        poles=p,
        K=K,
        name=str(rec.get("name", "")),
        kc=None if kc is None else _number(f"{loop}.kc", kc),
    )


# --------------------------------------------------------------------------- job
#: Output formats of :func:`export_controller`.
FORMATS = ("json", "c")


@dataclass(frozen=True)
class ExportResult:
    """One exported loop: file, sections and the discretisation checks."""

    loop: str
    path: Path
    sos: SOS
    nyquist_ratio: float
    comparison: Any  # flexjoint.discrete.discretise.FrequencyComparison
    meta: dict[str, Any] = field(repr=False)


def export_controller(
    path: str | Path,
    fs: float,
    fmt: str = "json",
    *,
    loops: tuple[str, ...] = LOOPS,
    method: str = "tustin",
    prewarp: float | None = None,
    out: str | Path = ".",
    max_fraction: float = 0.2,
    allow_fast_poles: bool = False,
) -> list[ExportResult]:
    """Discretise the loop controllers of a ``controller.json`` and export them.

    For each loop: :func:`load_controller_json`, :func:`flexjoint.discrete.discretise.discretize`,
    :func:`flexjoint.discrete.discretise.compare_discrete` up to ``max_fraction`` of
    Nyquist, :func:`to_sos`, then ``<out>/flexjoint_<loop>.json`` (``fmt="json"``)
    or ``<out>/flexjoint_<loop>.h`` with C prefix ``flexjoint_<loop>`` (``fmt="c"``).
    ``allow_fast_poles`` is passed to :func:`~flexjoint.discrete.discretise.discretize`.
    Every file is rendered before the first is written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "c.json").write_text(
    ...     '{"velocity": {"zpk": {"gain": 50.0, "zeros": [[-1, 0]], "poles": [[0, 0], [-80, 0]]}}}'
    ... )
    >>> r = export_controller(d / "c.json", 1000.0, "c", loops=("velocity",), out=d)
    >>> r[0].path.name, r[0].sos.n_sections
    ('flexjoint_velocity.h', 1)
    """
    from .. import __version__
    from .discretise import compare_discrete, discretize, nyquist_ratio

    if fmt not in FORMATS:
        raise InputError("format", f"must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if isinstance(loops, str) or not loops or any(lp not in LOOPS for lp in loops):
        raise InputError("loop", f"must be a non-empty selection of {', '.join(LOOPS)}")
    conventions = _read_json(path).get("conventions", {})
    out = Path(out)
    results: list[ExportResult] = []
    texts: list[tuple[Path, str]] = []
    for loop in loops:
        c = load_controller_json(path, loop)
        Kd = discretize(c.K, fs, method=method, prewarp=prewarp, allow_fast_poles=allow_fast_poles)
        cmp = compare_discrete(c.K, Kd, max_fraction)
        sos = to_sos(Kd)
        meta = {
            "flexjoint_version": __version__,
            "source": str(path),
            "design_name": c.name,
            "loop": loop,
            "signals": "input: loop error e; output: controller output u",
            "convention": conventions.get(loop, "") if isinstance(conventions, dict) else "",
            "fs_hz": sos.fs,
            "dt_s": sos.dt,
            "method": method,
            "prewarp_rad_s": prewarp,
            "continuous_zpk": {
                "gain": c.gain,
                "zeros": c.zeros.tolist(),
                "poles": c.poles.tolist(),
                "kc": c.kc,
                "note": "gain includes kc",
            },
            "nyquist_ratio": nyquist_ratio(c.K, fs),
            "frequency_check": cmp.to_dict(),
        }
        name = f"flexjoint_{loop}"
        if fmt == "json":
            target = out / f"{name}.json"
            text = json.dumps(json_ready(_json_record(sos, meta)), indent=2, allow_nan=False)
        else:
            target = out / f"{name}.h"
            text = c_header_text(sos, meta, name)
        texts.append((target, text.rstrip("\n") + "\n"))
        results.append(ExportResult(loop, target, sos, meta["nyquist_ratio"], cmp, meta))
    for target, text in texts:
        atomic_write_text(target, text)
    return results

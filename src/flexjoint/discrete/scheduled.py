"""A discrete velocity controller that follows the link inertia: the scheduling table.

The standard form (6.6) has a realisation whose matrices are affine in
``p = 1/Jl`` in one fixed state basis
(:meth:`flexjoint.schedule.standard_form.StandardForm.affine_controller`; states
``[x_F, xi]``: the prefilter in controllable canonical form, then the 2-state
zero dynamics of the plant inverse). :func:`scheduled_table` discretises that
realisation at ``points`` values of ``p`` uniformly spread over
``[1/Jl_max, 1/Jl_min]`` (ends included), every row in that same basis (no
per-row balancing, so the rows can be interpolated), and measures

* the interpolation error: the largest relative difference of the frequency
  response, up to ``max_fraction`` of Nyquist, between the controller
  interpolated from the table and the one discretised exactly at the same
  inertia, at the midpoints (in ``p``) between rows and at the design grid's
  inertias;
* the discretisation error: the same difference between each row and the
  continuous controller at its inertia.

The drive runs :meth:`ScheduledTable.step` (the exported C header does exactly
the same operations): ``p = 1/Jl``, the segment ``P[k] <= p < P[k+1]`` of the
table, ``t = (p - P[k]) / (P[k+1] - P[k])``, every entry of ``A, B, C, D``
interpolated as ``M[k] + t (M[k+1] - M[k])``, then ``u = C x + D e`` and
``x <- A x + B e``. An inertia outside the range is clamped to the nearest
end (``p <= P[0]``, also a NaN ``Jl``: the row of ``Jl_max``; ``p >= P[-1]``:
the row of ``Jl_min``).

The position controller does not depend on ``Jl``: it is discretised as the
fixed export does (:func:`flexjoint.discrete.discretise.discretize`, then second
order sections, :func:`flexjoint.discrete.sections.to_sos`).

The table as JSON (``"format": "flexjoint.scheduled-table", "version": 1``;
``docs/controller-file.md``): :func:`write_scheduled_table`,
:func:`read_scheduled_table`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np
import scipy.signal as sg

from .. import _jsonfields as jf
from ..controller_file import CONVENTIONS, FORMATS, sos_record
from ..errors import InputError, check_range
from ..fileio import atomic_write_bytes, json_ready
from ..lti import frequency_response
from .discretise import METHODS, compare_discrete, discretize, nyquist_ratio
from .sections import SOS, to_sos

__all__ = [
    "DEFAULT_POINTS",
    "MAX_POINTS",
    "TABLE_FORMAT",
    "TABLE_VERSION",
    "ScheduledTable",
    "TableChecks",
    "read_scheduled_table",
    "scheduled_table",
    "scheduled_table_bytes",
    "write_scheduled_table",
]

#: ``format`` of the exported scheduling table.
TABLE_FORMAT = "flexjoint.scheduled-table"
#: Current ``version`` of the exported scheduling table.
TABLE_VERSION = 1
#: Default number of table rows.
DEFAULT_POINTS = 17
#: Largest number of table rows.
MAX_POINTS = 1025
#: Roots below this fraction of the band's top are treated as zero (the
#: integrator) when the frequency grid is built.
_ZERO_ROOT = 1e-9
_FORMATS = {**FORMATS, TABLE_FORMAT: (TABLE_VERSION,)}
#: What the numbers of the table mean (written into the JSON and the header).
TABLE_CONVENTIONS = {
    "velocity": CONVENTIONS["velocity"]
    + "; e = Gr r_v - Gs Gf qm' [rad/s] in, u out; the torque command is Kt u [N m], "
    "its limit is applied by the caller (the table does not clip)",
    "position": CONVENTIONS["position"] + "; e = r - qm [rad] in, r_v [rad/s] out",
    "p": "p = 1/Jl [1/(kg m^2)], Jl the link inertia [kg m^2]; rows uniform in p, increasing",
    "step": "u = C x + D e; x <- A x + B e (x before the update in u)",
    "interpolation": "k: P[k] <= p < P[k+1]; t = (p - P[k]) / (P[k+1] - P[k]); "
    "M = M[k] + t (M[k+1] - M[k]) for each entry of A, B, C, D",
    "clamp": "p <= P[0] (Jl >= Jl_max, or Jl NaN): row 0 (t = 0); "
    "p >= P[-1] (Jl <= Jl_min): t = 1 on the last segment",
    "basis": "states [x_F (prefilter, controllable canonical form), xi (zero dynamics)] "
    "of StandardForm.affine_controller, the same at every row",
}


# --------------------------------------------------------------------------- checks
@dataclass(frozen=True)
class TableChecks:
    """What :func:`scheduled_table` measured (relative frequency-response differences
    up to ``max_fraction`` of Nyquist; see ``definitions``)."""

    interpolation_error: float
    interpolation_error_jl: float
    interpolation_points: tuple[tuple[float, float], ...]
    discretisation_error: float
    discretisation_error_jl: float
    position_discretisation_error: float
    nyquist_ratio: float
    max_fraction: float
    definitions: Mapping[str, str] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON friendly)."""
        return {
            "interpolation_error": self.interpolation_error,
            "interpolation_error_jl": self.interpolation_error_jl,
            "interpolation_points": [list(x) for x in self.interpolation_points],
            "discretisation_error": self.discretisation_error,
            "discretisation_error_jl": self.discretisation_error_jl,
            "position_discretisation_error": self.position_discretisation_error,
            "nyquist_ratio": self.nyquist_ratio,
            "max_fraction_of_nyquist": self.max_fraction,
            "definitions": dict(self.definitions),
        }


_CHECK_DEFS = {
    "interpolation_error": "max over the evaluation inertias and a log frequency grid up to "
    "max_fraction*pi*fs of |K_interp(e^{jw dt}) - K_exact(e^{jw dt})| / |K_exact(e^{jw dt})|, "
    "K_exact the realisation discretised at that inertia",
    "interpolation_points": "[Jl, error] at the midpoints in p between rows and at the design "
    "grid's inertias",
    "discretisation_error": "max over the rows of |K_row(e^{jw dt}) - K_c(jw)| / |K_c(jw)| on "
    "the same band, K_c the continuous controller at the row's inertia",
    "position_discretisation_error": "the fixed export's compare_discrete of the position "
    "controller",
    "nyquist_ratio": "largest controller pole modulus over pi*fs (rows and position)",
}


# --------------------------------------------------------------------------- table
def _locate(P: Sequence[float], Jl: float) -> tuple[int, float]:
    """Segment ``k`` and fraction ``t`` of ``p = 1/Jl`` (the C header's rule, op for op)."""
    p = 1.0 / Jl if Jl != 0 else math.copysign(math.inf, Jl)
    n = len(P)
    if not p > P[0]:
        return 0, 0.0
    if not p < P[n - 1]:
        return n - 2, 1.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = lo + (hi - lo) // 2
        if P[mid] <= p:
            lo = mid
        else:
            hi = mid
    return lo, (p - P[lo]) / (P[lo + 1] - P[lo])


@dataclass(frozen=True, eq=False)
class ScheduledTable:
    """The discrete scheduled velocity controller and the fixed position controller.

    Parameters
    ----------
    name : str
        Design name.
    fs : float
        Sample rate [Hz].
    method : str
        ``"tustin"`` or ``"zoh"``.
    prewarp : float or None
        Tustin prewarping frequency [rad/s].
    jl_range : tuple of float
        ``(Jl_min, Jl_max)`` [kg m^2].
    p : numpy.ndarray
        ``(N,)`` increasing values of ``1/Jl``, ``p[0] = 1/Jl_max``, ``p[-1] = 1/Jl_min``.
    A, B, C, D : numpy.ndarray
        ``(N, n, n)``, ``(N, n)``, ``(N, n)``, ``(N,)``: the discrete matrices per row.
    position : SOS
        The position controller (second-order sections, same ``dt``).
    checks : TableChecks or None
        The measured errors.

    Examples
    --------
    >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
    ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
    ...                    np.zeros(2), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
    >>> t.step((1.0,), 0.0, 1.0 / 0.75)  # halfway: A = 0.6, u = C x
    ((0.6,), 1.0)
    """

    name: str
    fs: float
    method: str
    prewarp: float | None
    jl_range: tuple[float, float]
    p: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    position: SOS
    checks: TableChecks | None = None

    def __post_init__(self) -> None:
        p = jf.frozen_array(self.p, float)
        N = p.size
        if p.ndim != 1 or N < 2 or np.any(np.diff(p) <= 0) or p[0] <= 0:
            raise InputError("p", "must be >= 2 increasing positive values of 1/Jl")
        A = jf.frozen_array(self.A, float)
        n = A.shape[1] if A.ndim == 3 else -1
        shapes = {"A": (N, n, n), "B": (N, n), "C": (N, n), "D": (N,)}
        for k, shape in shapes.items():
            arr = A if k == "A" else jf.frozen_array(getattr(self, k), float)
            if arr.shape != shape or n < 0:
                raise InputError(k, f"must have shape {shape}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise InputError(k, "must be finite")
            object.__setattr__(self, k, arr)
        object.__setattr__(self, "p", p)
        # plain-float copies for the reference recursion (same numbers as the arrays)
        object.__setattr__(
            self,
            "_rows",
            (p.tolist(), A.tolist(), self.B.tolist(), self.C.tolist(), self.D.tolist()),
        )

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return 1.0 / self.fs

    @property
    def n_rows(self) -> int:
        """Number of table rows."""
        return int(self.p.size)

    @property
    def n_states(self) -> int:
        """Number of velocity-controller states."""
        return int(self.A.shape[1])

    def matrices(self, Jl: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """The interpolated ``(A, B, C, D)`` at ``Jl`` (the rule of :meth:`step`).

        Parameters
        ----------
        Jl : float
            Link inertia [kg m^2] (clamped to the range).

        Returns
        -------
        (A, B, C, D)
            ``(n, n)``, ``(n,)``, ``(n,)`` arrays and a float.

        Examples
        --------
        >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
        ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
        ...                    np.zeros(2), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
        >>> float(t.matrices(10.0)[0][0, 0])  # clamped to Jl_max = 2
        0.5
        """
        k, t = _locate(self._rows[0], float(Jl))  # type: ignore[attr-defined]
        A, B, C, D = self.A, self.B, self.C, self.D
        return (
            A[k] + t * (A[k + 1] - A[k]),
            B[k] + t * (B[k + 1] - B[k]),
            C[k] + t * (C[k + 1] - C[k]),
            float(D[k] + t * (D[k + 1] - D[k])),
        )

    def step(self, state: Sequence[float], e: float, Jl: float) -> tuple[tuple[float, ...], float]:
        """One sample of the velocity controller, operation for operation as the C header.

        Parameters
        ----------
        state : sequence of float
            The ``n`` states (zeros at start).
        e : float
            Velocity-loop error [rad/s].
        Jl : float
            Current link inertia [kg m^2] (clamped to the range, see the module).

        Returns
        -------
        (new_state, u) : (tuple of float, float)
            The updated state and the controller output of this sample.

        Examples
        --------
        >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
        ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
        ...                    np.array([0.0, 1.0]), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
        >>> t.step((0.0,), 2.0, 1.0)  # Jl = 1: the last row, u = D e
        ((2.0,), 2.0)
        """
        P, A, B, C, D = self._rows  # type: ignore[attr-defined]
        k, t = _locate(P, float(Jl))
        x = [float(v) for v in state]
        e = float(e)
        n = len(x)
        A0, A1, B0, B1, C0, C1 = A[k], A[k + 1], B[k], B[k + 1], C[k], C[k + 1]
        u = (D[k] + t * (D[k + 1] - D[k])) * e
        for j in range(n):
            u += (C0[j] + t * (C1[j] - C0[j])) * x[j]
        new = []
        for i in range(n):
            acc = (B0[i] + t * (B1[i] - B0[i])) * e
            a0, a1 = A0[i], A1[i]
            for j in range(n):
                acc += (a0[j] + t * (a1[j] - a0[j])) * x[j]
            new.append(acc)
        return tuple(new), u

    def simulate(self, e_seq: Sequence[float], jl_seq: Sequence[float]) -> np.ndarray:
        """Run :meth:`step` from the zero state over an error and an inertia sequence.

        Parameters
        ----------
        e_seq : sequence of float
            Velocity-loop error per sample [rad/s].
        jl_seq : sequence of float
            Link inertia per sample [kg m^2], same length.

        Returns
        -------
        numpy.ndarray
            The controller output ``u`` per sample.

        Examples
        --------
        >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
        ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
        ...                    np.zeros(2), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
        >>> t.simulate([1.0, 0.0, 0.0], [2.0, 2.0, 2.0]).tolist()
        [0.0, 1.0, 0.5]
        """
        e = np.asarray(e_seq, dtype=float)
        jl = np.asarray(jl_seq, dtype=float)
        if e.ndim != 1 or jl.shape != e.shape:
            raise InputError("jl_seq", f"must have the shape of e_seq {e.shape}, got {jl.shape}")
        x: tuple[float, ...] = (0.0,) * self.n_states
        out = np.empty(e.size)
        for i, (ei, ji) in enumerate(zip(e.tolist(), jl.tolist(), strict=True)):
            x, out[i] = self.step(x, ei, ji)
        return out


def _discrete_rows(
    Ks: Sequence[control.StateSpace], fs: float, method: str, prewarp: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discretise in the given basis (python-control's ``sample`` formulas, no balancing)."""
    dt = 1.0 / fs
    h = dt if prewarp is None else 2.0 * math.tan(prewarp * dt / 2.0) / prewarp
    scipy_method = "bilinear" if method == "tustin" else "zoh"
    rows = [sg.cont2discrete((K.A, K.B, K.C, K.D), h, method=scipy_method)[:4] for K in Ks]
    A = np.array([r[0] for r in rows])
    B = np.array([r[1][:, 0] for r in rows])
    C = np.array([r[2][0, :] for r in rows])
    D = np.array([float(r[3][0, 0]) for r in rows])
    return A, B, C, D


def _band(Kc: control.StateSpace, w_hi: float, n: int = 2000) -> np.ndarray:
    """Log grid to ``w_hi`` from a decade below the slowest non-zero root (and the roots)."""
    roots = np.concatenate([np.linalg.eigvals(Kc.A), control.zeros(Kc)])
    m = np.abs(roots)
    m = m[m > _ZERO_ROOT * w_hi]
    w_lo = min([0.1 * x for x in m if x < w_hi] + [1e-4 * w_hi])
    w = np.logspace(math.log10(w_lo), math.log10(w_hi), n)
    return np.unique(np.concatenate([w, [x for x in m if w_lo < x < w_hi]]))


def _rel(ref: control.StateSpace, other: control.StateSpace, w: np.ndarray) -> float:
    g0 = frequency_response(ref, w)
    g1 = frequency_response(other, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(g1 - g0) / np.abs(g0)
    return float(np.max(np.where(np.isfinite(rel), rel, np.inf)))


def scheduled_table(
    sf: Any,
    fs: float,
    *,
    method: str = "tustin",
    prewarp: float | None = None,
    points: int = DEFAULT_POINTS,
    max_fraction: float = 0.2,
    allow_fast_poles: bool = False,
) -> ScheduledTable:
    """Discretise a ``schedule.json``'s controllers into a scheduling table.

    Parameters
    ----------
    sf : flexjoint.schedule.file.ScheduleFile
        The schedule (standard form with ``"linear-inv"`` gains, affine in ``p``).
    fs : float
        Sample rate [Hz].
    method : {"tustin", "zoh"}
        Discretisation method (both loops).
    prewarp : float, optional
        Tustin prewarping frequency [rad/s] in ``(0, pi fs)``.
    points : int
        Table rows, in ``[2, MAX_POINTS]``, uniform in ``p = 1/Jl`` (ends included).
    max_fraction : float
        The measured errors are taken up to this fraction of Nyquist, in ``(0, 1)``.
    allow_fast_poles : bool
        As :func:`flexjoint.discrete.discretise.discretize`: by default a pole at
        or beyond Nyquist (at any row, or of the position controller) is refused.

    Returns
    -------
    ScheduledTable
        With :class:`TableChecks`.

    Raises
    ------
    InputError
        ``points``, ``fs`` (also: too slow for a controller pole), ``method``,
        ``prewarp``, ``max_fraction``, ``standard_form.interpolation`` (not affine
        in ``p``), ``schedule``.

    Examples
    --------
    >>> from flexjoint.controller_file import BlocksRecord, LoopController, PlantRecord
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.schedule.file import ScheduleFile
    >>> from flexjoint.schedule.standard_form import StandardForm
    >>> from flexjoint.zpk import Zpk
    >>> p = load_parameter_set("comau_axis1")
    >>> f = StandardForm((-0.7,), (0.0, -800.0, -0.2439), (122.0, 1648.0), (2e4, 2e4))
    >>> sf = ScheduleFile("x", "standard", (122.0, 1648.0), f,
    ...                   LoopController("position", Zpk(20.0, [-30.0], [-300.0])),
    ...                   BlocksRecord(Kt=1.0), PlantRecord(parameters={k: getattr(p, k)
    ...                   for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")}))
    >>> tab = scheduled_table(sf, 2000.0, points=9)
    >>> tab.n_rows, tab.n_states, tab.checks.interpolation_error < 5e-3
    (9, 5, True)
    """
    # duck-typed: flexjoint.schedule imports the design job, which imports this package
    if not all(hasattr(sf, k) for k in ("form", "range", "params_at", "position", "plant")):
        raise InputError("schedule", f"must be a ScheduleFile, got {type(sf).__name__}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)):
        raise InputError("points", f"must be an integer in [2, {MAX_POINTS}], got {points!r}")
    if not 2 <= int(points) <= MAX_POINTS:
        raise InputError("points", f"must be an integer in [2, {MAX_POINTS}], got {points}")
    if method not in METHODS:
        raise InputError("method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    max_fraction = check_range("max_fraction", max_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
    jl_min, jl_max = (float(x) for x in sf.range)
    if not jl_min < jl_max:
        raise InputError("range", f"must be an interval Jl_min < Jl_max, got {sf.range}")
    ref = float(np.clip(float(sf.plant.parameters.get("Jl", jl_min)), jl_min, jl_max))
    try:
        ac = sf.form.affine_controller(sf.params_at(ref))
    except InputError as exc:
        if exc.field == "interpolation":
            raise InputError("standard_form.interpolation", exc.message) from None
        raise
    P = np.linspace(1.0 / jl_max, 1.0 / jl_min, int(points))
    P[0], P[-1] = 1.0 / jl_max, 1.0 / jl_min
    conts = [ac.at(float(x)) for x in P]
    ratio = 0.0
    for K in conts:  # the fixed export's guard (fs, prewarp, poles beyond Nyquist)
        discretize(K, fs, method=method, prewarp=prewarp, allow_fast_poles=allow_fast_poles)
        ratio = max(ratio, nyquist_ratio(K, fs))
    fs = float(fs)
    A, B, C, D = _discrete_rows(conts, fs, method, prewarp)
    dt = 1.0 / fs
    w_hi = max_fraction * math.pi * fs

    def row_ss(i: int) -> control.StateSpace:
        return control.ss(A[i], B[i][:, None], C[i][None, :], [[D[i]]], dt)

    disc = [_rel(Kc, row_ss(i), _band(Kc, w_hi)) for i, Kc in enumerate(conts)]
    # interpolation: midpoints in p between rows, and the design grid's inertias
    eval_jl = sorted(
        {1.0 / (0.5 * (P[i] + P[i + 1])) for i in range(P.size - 1)}
        | {float(j) for j in sf.form.jl if jl_min <= j <= jl_max}
    )
    exact = _discrete_rows([ac.at(1.0 / j) for j in eval_jl], fs, method, prewarp)
    tab0 = ScheduledTable(
        sf.name,
        fs,
        method,
        prewarp,
        (jl_min, jl_max),
        P,
        A,
        B,
        C,
        D,
        SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), dt),
    )
    interp = []
    for i, j in enumerate(eval_jl):
        Ai, Bi, Ci, Di = tab0.matrices(j)
        Ke = control.ss(
            exact[0][i], exact[1][i][:, None], exact[2][i][None, :], [[exact[3][i]]], dt
        )
        Ki = control.ss(Ai, Bi[:, None], Ci[None, :], [[Di]], dt)
        interp.append((float(j), _rel(Ke, Ki, _band(ac.at(1.0 / j), w_hi))))
    Kp = sf.position.K
    Kpd = discretize(Kp, fs, method=method, prewarp=prewarp, allow_fast_poles=allow_fast_poles)
    pos_cmp = compare_discrete(Kp, Kpd, max_fraction)
    ratio = max(ratio, nyquist_ratio(Kp, fs))
    ki = int(np.argmax([e for _, e in interp]))
    kd = int(np.argmax(disc))
    checks = TableChecks(
        interpolation_error=interp[ki][1],
        interpolation_error_jl=interp[ki][0],
        interpolation_points=tuple(interp),
        discretisation_error=float(disc[kd]),
        discretisation_error_jl=float(1.0 / P[kd]),
        position_discretisation_error=pos_cmp.max_rel_diff,
        nyquist_ratio=ratio,
        max_fraction=max_fraction,
        definitions=_CHECK_DEFS,
    )
    return ScheduledTable(
        sf.name, fs, method, prewarp, (jl_min, jl_max), P, A, B, C, D, to_sos(Kpd), checks
    )


# --------------------------------------------------------------------------- JSON
def _record(tab: ScheduledTable, meta: Mapping[str, Any]) -> dict[str, Any]:
    pos = sos_record(tab.position, {})
    return json_ready(
        {
            "format": TABLE_FORMAT,
            "version": TABLE_VERSION,
            "name": tab.name,
            "conventions": TABLE_CONVENTIONS,
            "fs": tab.fs,
            "dt": tab.dt,
            "method": tab.method,
            "prewarp": tab.prewarp,
            "range": list(tab.jl_range),
            "n_rows": tab.n_rows,
            "n_states": tab.n_states,
            "velocity": {
                "p": tab.p.tolist(),
                "A": tab.A.tolist(),
                "B": tab.B.tolist(),
                "C": tab.C.tolist(),
                "D": tab.D.tolist(),
            },
            "position": {k: pos[k] for k in ("form", "difference_equation", "n_sections", "sos")},
            "checks": tab.checks.to_dict() if tab.checks is not None else None,
            "meta": dict(meta),
        }
    )


def scheduled_table_bytes(tab: ScheduledTable, meta: Mapping[str, Any] | None = None) -> bytes:
    """The bytes of the table's JSON (indented strict JSON, round-trip floats).

    Parameters
    ----------
    tab : ScheduledTable
        The table.
    meta : mapping, optional
        Free provenance.

    Returns
    -------
    bytes

    Examples
    --------
    >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
    ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
    ...                    np.zeros(2), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
    >>> scheduled_table_bytes(t).splitlines()[1]
    b'  "format": "flexjoint.scheduled-table",'
    """
    rec = _record(tab, meta or {})
    return (json.dumps(rec, indent=2, allow_nan=False) + "\n").encode("utf-8")


def write_scheduled_table(
    tab: ScheduledTable, path: str | Path, meta: Mapping[str, Any] | None = None
) -> Path:
    """Write the table's JSON atomically.

    Parameters
    ----------
    tab : ScheduledTable
        The table.
    path : str or pathlib.Path
        Target file.
    meta : mapping, optional
        Free provenance.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> t = ScheduledTable("x", 100.0, "tustin", None, (1.0, 2.0), np.array([0.5, 1.0]),
    ...                    np.array([[[0.5]], [[0.7]]]), np.ones((2, 1)), np.ones((2, 1)),
    ...                    np.zeros(2), SOS(np.array([[1.0, 0, 0, 1, 0, 0]]), 0.01))
    >>> q = write_scheduled_table(t, pathlib.Path(tempfile.mkdtemp()) / "t.json")
    >>> read_scheduled_table(q).A.tolist()
    [[[0.5]], [[0.7]]]
    """
    return atomic_write_bytes(path, scheduled_table_bytes(tab, meta))


def _array(where: str, v: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(where, f"must be a numeric array of shape {shape}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InputError(where, f"must be a finite array of shape {shape}, got {arr.shape}")
    return arr


def _checks(v: Any) -> TableChecks | None:
    if not isinstance(v, dict):
        return None
    try:
        return TableChecks(
            interpolation_error=jf.number("checks.interpolation_error", v["interpolation_error"]),
            interpolation_error_jl=float(v["interpolation_error_jl"]),
            interpolation_points=tuple(
                (float(a), float(b)) for a, b in v.get("interpolation_points", [])
            ),
            discretisation_error=float(v["discretisation_error"]),
            discretisation_error_jl=float(v["discretisation_error_jl"]),
            position_discretisation_error=float(v["position_discretisation_error"]),
            nyquist_ratio=float(v["nyquist_ratio"]),
            max_fraction=float(v["max_fraction_of_nyquist"]),
            definitions=dict(v.get("definitions", {})),
        )
    except (KeyError, TypeError, ValueError):
        raise InputError("checks", "malformed (see docs/controller-file.md)") from None


def read_scheduled_table(path: str | Path) -> ScheduledTable:
    """Read and validate a ``flexjoint.scheduled-table`` JSON file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    ScheduledTable

    Raises
    ------
    InputError
        Unreadable file, wrong ``format``/``version``, or a malformed field named
        by its path (``velocity.A``, ``position.sos[0][3]``).

    Examples
    --------
    >>> read_scheduled_table("/nonexistent.json")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: path: cannot read /nonexistent.json: No such file or directory
    """
    rec = jf.read_json_object(path)
    jf.check_header(rec, TABLE_FORMAT, _FORMATS, legacy=False)
    fs = jf.number("fs", rec.get("fs"))
    if fs <= 0:
        raise InputError("fs", f"must be > 0, got {fs}")
    method = jf.string("method", rec.get("method"))
    if method not in METHODS:
        raise InputError("method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    rng = rec.get("range")
    if not (isinstance(rng, list) and len(rng) == 2):
        raise InputError("range", "must be [Jl_min, Jl_max]")
    vel = jf.json_object("velocity", rec.get("velocity"), "an object with p, A, B, C, D")
    p = np.array(vel.get("p", []), dtype=float) if isinstance(vel.get("p"), list) else None
    if p is None or p.ndim != 1 or p.size < 2:
        raise InputError("velocity.p", "must be a list of >= 2 numbers")
    N = p.size
    A0 = vel.get("A")
    n = len(A0[0]) if isinstance(A0, list) and A0 and isinstance(A0[0], list) else 0
    A = _array("velocity.A", A0, (N, n, n))
    B = _array("velocity.B", vel.get("B"), (N, n))
    C = _array("velocity.C", vel.get("C"), (N, n))
    D = _array("velocity.D", vel.get("D"), (N,))
    pos = jf.json_object("position", rec.get("position"), "an object with sos")
    rows = pos.get("sos")
    if not isinstance(rows, list) or not rows:
        raise InputError("position.sos", "must be a non-empty list of 6-number rows")
    sos = np.empty((len(rows), 6))
    for i, row in enumerate(rows):
        if not (isinstance(row, list) and len(row) == 6):
            raise InputError(f"position.sos[{i}]", f"must be a row of 6 numbers, got {row!r}")
        for j, c in enumerate(row):
            sos[i, j] = jf.number(f"position.sos[{i}][{j}]", c)
        if sos[i, 3] != 1.0:
            raise InputError(f"position.sos[{i}][3]", f"a0 must be exactly 1, got {row[3]!r}")
    prewarp = jf.optional_number("prewarp", rec.get("prewarp"))
    try:
        return ScheduledTable(
            name=str(rec.get("name", "")),
            fs=fs,
            method=method,
            prewarp=prewarp,
            jl_range=(jf.number("range[0]", rng[0]), jf.number("range[1]", rng[1])),
            p=p,
            A=A,
            B=B,
            C=C,
            D=D,
            position=SOS(sos, 1.0 / fs),
            checks=_checks(rec.get("checks")),
        )
    except InputError as exc:
        if exc.field in ("p", "A", "B", "C", "D"):
            raise InputError(f"velocity.{exc.field}", exc.message) from None
        raise

"""Frozen-inertia checks of a scheduled design between and beyond its grid points.

For every link inertia ``Jl`` of a dense log-spaced set (and, with an
uncertainty box over the other parameters, for every corner at a few
inertias), the nested loop is closed on the physics plant with the scheduled
controllers *frozen* at that ``Jl``: the velocity controller
``sched.form.controller(params)`` (the standard form (6.6) at the nominal joint
at ``Jl``; the schedule only knows ``Jl``), the position controller fixed.
Everything is batched:

* stability (closed loop and velocity loop) and the position step metrics
  from :func:`flexjoint.robustness.batch.evaluate` with a
  :class:`~flexjoint.robustness.batch.StackedController` (one velocity
  controller per point; the residues use each point's velocity-loop poles);
* the link step metrics (``Kr q = qm − Kr δ`` in the engine's state order
  ``[δ, qm', q', qm, x_v, x_p]``, scaled like the engine's states) from
  :func:`flexjoint.analysis.modal.batch_step_metrics` on the eigenvectors;
* the margins of the position loop ``L_p = Gc_p T_v / s`` and of the velocity
  loop ``L_v = Gs Gf Kt Gc_v Gp`` from their exact frequency responses
  (closed-form plant, controllers from their roots) with the batched
  crossover search :func:`flexjoint.robustness.margins.margins_from_response`.

:func:`frozen_check_reference` computes the same numbers point by point with
python-control (:meth:`ScheduledDesign.nested_at`, ``minreal_ss`` and
:func:`flexjoint.analysis.metrics.step_metrics` / ``loop_margins``), an
independent path used by the tests.

Examples
--------
>>> s = design_schedule(None)  # doctest: +SKIP
>>> chk = frozen_check(s)  # doctest: +SKIP
>>> chk.passed()  # doctest: +SKIP
True
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis.loops import nested_loop
from ..analysis.metrics import loop_margins, step_metrics
from ..analysis.modal import batch_step_metrics
from ..design.schema import Requirements
from ..errors import InputError
from ..lti import minreal_ss
from ..models import motor_to_link_ss, motorlink_ss
from ..robustness.batch import StackedController, evaluate, nested_matrices
from ..robustness.margins import POINTS_PER_DECADE, margins_from_response, motor_speed_response
from ..robustness.sweep import corners
from ..robustness.uncertain import PARAMETERS, UncertainBox
from ..zpk import Zpk
from .design import ScheduledDesign

__all__ = [
    "BOX_WITHOUT_JL",
    "METRICS",
    "FrozenCheck",
    "WorstPoint",
    "frozen_check",
    "frozen_check_reference",
]

#: The Table 5.1 uncertainty box without its ``Jl`` row (the schedule follows
#: ``Jl``): ``uncertainty`` spec for :meth:`UncertainBox.from_spec`.
BOX_WITHOUT_JL: dict[str, dict[str, float]] = {
    "Jm": {"rel": 0.05},
    "Kt": {"rel": 0.05},
    "Kr": {"rel": 0.1},
    "d": {"rel": 0.3},
    "fm": {"rel": 0.1},
    "f": {"low": 0.05, "high": 0.1},
}
#: Metric arrays of a :class:`FrozenCheck` and whether the worst is the largest.
METRICS: dict[str, bool] = {
    "overshoot": True,
    "rise_time": True,
    "settling_time": True,
    "link_overshoot": True,
    "link_rise_time": True,
    "link_settling_time": True,
    "phase_margin": False,
    "gain_margin": False,
    "velocity_phase_margin": False,
    "velocity_gain_margin": False,
}
#: Settling band of the frozen check (5 %).
BAND = 0.05
MARGINS_METHOD = (
    "batched exact frequency responses (closed-form plant, controllers from their roots), "
    "crossovers bracketed on a log grid and bisected (robustness.margins.margins_from_response)"
)


@dataclass(frozen=True)
class WorstPoint:
    """The worst point of one metric: its value and where it is.

    Examples
    --------
    >>> WorstPoint("link_overshoot", 0.0079, 499, 1647.77, {"Kr": 172.2}).describe()
    'link_overshoot = 0.0079 at Jl = 1647.77 (Kr = 172.2)'
    """

    metric: str
    value: float
    index: int
    jl: float
    params: dict[str, float] = field(default_factory=dict)

    def describe(self) -> str:
        """One line: the metric, its value, the inertia and the box parameters."""
        where = f"Jl = {self.jl:.6g}"
        extra = {k: v for k, v in self.params.items() if k != "Jl"}
        if extra:
            where += " (" + ", ".join(f"{k} = {v:.6g}" for k, v in extra.items()) + ")"
        return f"{self.metric} = {self.value:.6g} at {where}"


@dataclass(frozen=True)
class FrozenCheck:
    """Per-point results of :func:`frozen_check` (arrays of shape ``(N,)``).

    Metrics are NaN at unstable points. Overshoots are fractions, times in
    seconds, phase margins in degrees, gain margins absolute (``inf``: no phase
    crossover). ``values`` holds every plant parameter per point; ``box_names``
    the parameters varied by a box (empty for the nominal sweep).
    """

    jl: np.ndarray
    values: dict[str, np.ndarray] = field(repr=False)
    box_names: tuple[str, ...]
    stable: np.ndarray
    velocity_stable: np.ndarray
    overshoot: np.ndarray
    rise_time: np.ndarray
    settling_time: np.ndarray
    link_overshoot: np.ndarray
    link_rise_time: np.ndarray
    link_settling_time: np.ndarray
    phase_margin: np.ndarray
    gain_margin: np.ndarray
    velocity_phase_margin: np.ndarray
    velocity_gain_margin: np.ndarray
    fallback: np.ndarray
    requirements: Requirements = field(default_factory=Requirements)
    link_requirements: Requirements | None = None
    timings: dict[str, float] = field(default_factory=dict)
    method: str = "batch"

    @property
    def n(self) -> int:
        """Number of points."""
        return int(self.jl.size)

    def worst(self) -> dict[str, WorstPoint]:
        """The worst stable point of every metric (largest time/overshoot, smallest margin).

        Examples
        --------
        >>> chk = frozen_check(design_schedule(None), [200.0, 800.0])  # doctest: +SKIP
        >>> chk.worst()["overshoot"].jl  # doctest: +SKIP
        800.0
        """
        out = {}
        ok = self.stable & self.velocity_stable
        for name, largest in METRICS.items():
            x = np.where(ok, getattr(self, name), np.nan)
            if np.all(np.isnan(x)):
                continue
            i = int(np.nanargmax(x) if largest else np.nanargmin(x))
            params = {k: float(self.values[k][i]) for k in self.box_names}
            out[name] = WorstPoint(name, float(x[i]), i, float(self.jl[i]), params)
        return out

    def failures(
        self, requirements: Requirements | None = None, link: Requirements | None = None
    ) -> list[str]:
        """What fails (empty: every point passes), one line per failed requirement."""
        req = self.requirements if requirements is None else requirements
        lreq = self.link_requirements if link is None else link
        out = []
        bad = np.nonzero(~(self.stable & self.velocity_stable))[0]
        if bad.size:
            out.append(f"{bad.size} unstable point(s), first at Jl = {self.jl[bad[0]]:.6g}")
        checks = [
            ("overshoot", req.overshoot_max),
            ("rise_time", req.rise_time_max),
            ("settling_time", req.settling_time_max),
        ]
        if lreq is not None:
            checks += [
                ("link_overshoot", lreq.overshoot_max),
                ("link_rise_time", lreq.rise_time_max),
                ("link_settling_time", lreq.settling_time_max),
            ]
        for name, limit in checks:
            if limit is None:
                continue
            x = getattr(self, name)
            over = np.nonzero((self.stable & self.velocity_stable) & ~(x <= limit))[0]
            if over.size:
                i = over[np.argmax(np.nan_to_num(x[over], nan=np.inf))]
                out.append(
                    f"{name} > {limit:g} at {over.size} point(s); worst {x[i]:.6g} "
                    f"at Jl = {self.jl[i]:.6g}"
                )
        return out

    def passed(
        self, requirements: Requirements | None = None, link: Requirements | None = None
    ) -> bool:
        """Every point stable and within the position (and link) requirements.

        Parameters
        ----------
        requirements, link : Requirements, optional
            Default: the config's position requirements and link requirements.

        Returns
        -------
        bool

        Examples
        --------
        >>> frozen_check(design_schedule(None)).passed()  # doctest: +SKIP
        True
        """
        return not self.failures(requirements, link)

    def columns(self) -> dict[str, np.ndarray]:
        """Flat columns: ``Jl``, the box parameters, ``stable``, the metrics, ``fallback``."""
        out: dict[str, np.ndarray] = {"Jl": self.jl}
        out.update({k: self.values[k] for k in self.box_names})
        out["stable"] = self.stable & self.velocity_stable
        out.update({k: getattr(self, k) for k in METRICS})
        out["fallback"] = self.fallback
        return out

    def table_csv(self) -> str:
        """The per-point table as CSV text (full float precision).

        Examples
        --------
        >>> chk = frozen_check(design_schedule(None), [300.0])  # doctest: +SKIP
        >>> chk.table_csv().splitlines()[0]  # doctest: +SKIP
        'Jl,stable,overshoot,rise_time,...'
        """
        cols = self.columns()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(list(cols))
        for i in range(self.n):
            w.writerow([_cell(c[i]) for c in cols.values()])
        return buf.getvalue()

    def summary(self) -> list[str]:
        """Short report lines: the points, stability, the worst of each metric, timings."""
        lo, hi = float(self.jl.min()), float(self.jl.max())
        kind = f"box over {list(self.box_names)}, " if self.box_names else ""
        lines = [f"frozen check ({self.method}): {self.n} points, {kind}Jl in [{lo:g}, {hi:g}]"]
        ok = self.stable & self.velocity_stable
        lines.append(
            "stable at every point" if ok.all() else f"UNSTABLE at {int((~ok).sum())} point(s)"
        )
        for wp in self.worst().values():
            lines.append("worst " + wp.describe())
        fails = self.failures()
        lines.append("requirements met" if not fails else "FAILED: " + "; ".join(fails))
        if self.timings:
            lines.append("time: " + ", ".join(f"{k} {v:.3g} s" for k, v in self.timings.items()))
        return lines


def _cell(x: Any) -> str:
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    return repr(float(x))


# --------------------------------------------------------------------------- inputs
def _inertias(sched: ScheduledDesign, jl: Any) -> np.ndarray:
    lo, hi = sched.settings.range
    if jl is None:
        return np.geomspace(lo, hi, sched.settings.check_points)
    try:
        x = np.atleast_1d(np.asarray(jl, dtype=float)).reshape(-1)
    except (TypeError, ValueError):
        raise InputError("jl", f"must be a list of inertias, got {jl!r}") from None
    if x.size == 0:
        raise InputError("jl", "needs at least one inertia")
    if not np.all(np.isfinite(x)) or np.any(x < lo * (1 - 1e-9)) or np.any(x > hi * (1 + 1e-9)):
        raise InputError("jl", f"every inertia must lie in the scheduled range [{lo:g}, {hi:g}]")
    return x


def _nominal_values(sched: ScheduledDesign, jl: np.ndarray) -> dict[str, np.ndarray]:
    p = sched.config.params
    nom = {k: getattr(p, k) for k in PARAMETERS if k != "Kt"}
    nom["Kt"] = sched.config.blocks.Kt
    out = {k: np.full(jl.size, float(v)) for k, v in nom.items()}
    out["Jl"] = jl.copy()
    return out


def _box_values(
    sched: ScheduledDesign, box: Any, points: Any
) -> tuple[np.ndarray, dict[str, np.ndarray], tuple[str, ...]]:
    if not isinstance(box, UncertainBox):
        raise InputError("box", f"must be an UncertainBox, got {type(box).__name__}")
    if "Jl" in box.names:
        raise InputError("box", "must not vary Jl (the schedule follows it; give jl instead)")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InputError("box_jl_points", f"must be an integer >= 2, got {points!r}")
    lo, hi = sched.settings.range
    jl = np.geomspace(lo, hi, int(points))
    c = corners(box).values
    m = next(iter(c.values())).size
    vals = {k: np.tile(np.asarray(c[k], dtype=float), jl.size) for k in PARAMETERS}
    vals["Jl"] = np.repeat(jl, m)
    return vals["Jl"], vals, box.names


# --------------------------------------------------------------------------- batch path
def _stacked_roots(Ks: Sequence[Zpk]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nz, npl = len(Ks[0].zeros), len(Ks[0].poles)
    for i, K in enumerate(Ks):
        if len(K.zeros) != nz or len(K.poles) != npl:
            raise InputError(f"Gc_v[{i}]", "the frozen controllers must share one structure")
    g = np.array([K.gain for K in Ks], dtype=float)
    z = np.array([np.asarray(K.zeros, dtype=complex) for K in Ks]).reshape(len(Ks), nz)
    p = np.array([np.asarray(K.poles, dtype=complex) for K in Ks]).reshape(len(Ks), npl)
    return g, z, p


def _eval_roots(g: Any, z: np.ndarray, p: np.ndarray, s: np.ndarray) -> np.ndarray:
    out = g * np.ones(s.shape, dtype=complex)
    for k in range(z.shape[-1]):
        out = out * (s - z[..., k])
    for k in range(p.shape[-1]):
        out = out / (s - p[..., k])
    return out


def _margins(
    values: dict[str, np.ndarray],
    roots: tuple[np.ndarray, np.ndarray, np.ndarray],
    Kp: Zpk,
    g: float,
    Gr: float,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    gv, zv, pv = roots
    N = gv.size
    kz, kp = np.asarray(Kp.zeros, dtype=complex), np.asarray(Kp.poles, dtype=complex)
    r = np.abs(np.concatenate([zv.ravel(), pv.ravel(), kz, kp]))
    wn = np.sqrt(values["K"] / values["Jl"])
    r = np.concatenate([r[r > 0], wn, values["d"] / values["Jl"]])
    r = r[r > 0]
    lo, hi = 1e-3 * float(r.min()), 1e3 * float(r.max())
    W = max(50, int(POINTS_PER_DECADE * math.log10(hi / lo)))
    w = np.logspace(math.log10(lo), math.log10(hi), W)

    def F(idx: np.ndarray, ww: np.ndarray) -> np.ndarray:
        s = 1j * ww
        v = {k: values[k][idx] for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d", "Kt")}
        Kv = _eval_roots(gv[idx], zv[idx], pv[idx], s)
        return v["Kt"] * Kv * motor_speed_response(v, s)

    def Lp(idx: np.ndarray, ww: np.ndarray) -> np.ndarray:
        f = F(idx, ww)
        return (
            _eval_roots(Kp.gain, kz[None, :], kp[None, :], 1j * ww)
            * (Gr * f / (1 + g * f))
            / (1j * ww)
        )

    def Lv(idx: np.ndarray, ww: np.ndarray) -> np.ndarray:
        return g * F(idx, ww)

    return margins_from_response(Lp, w, N), margins_from_response(Lv, w, N)


def _link_metrics(values: dict[str, np.ndarray], M: Any, ok: np.ndarray) -> dict[str, np.ndarray]:
    N = ok.size
    out = {k: np.full(N, np.nan) for k in ("overshoot", "rise_time", "settling_time")}
    out["fallback"] = np.zeros(N, dtype=bool)
    n = M.A.shape[1]
    Kr = values["Kr"]
    for kr in np.unique(Kr[ok]):
        idx = np.nonzero(ok & (Kr == kr))[0]
        C = np.zeros(n)
        C[3], C[0] = 1.0, -kr  # Kr q = qm - Kr delta, in the engine's scaled states
        m = batch_step_metrics(M.A[idx], M.B[idx], C * M.scale, 0.0, settling_bands=(BAND,))
        out["overshoot"][idx] = m.overshoot
        out["rise_time"][idx] = m.rise_time
        out["settling_time"][idx] = m.settling_times[BAND]
        out["fallback"][idx] = m.fallback
    return out


def _check(
    sched: ScheduledDesign,
    jl: np.ndarray,
    values: dict[str, np.ndarray],
    names: tuple[str, ...],
    t0: float,
) -> FrozenCheck:
    cfg, blocks = sched.config, sched.config.blocks
    Kp = sched.position.controller
    t = time.perf_counter()
    uniq, inv = np.unique(jl, return_inverse=True)
    Ku = [sched.velocity_controller(float(x)) for x in uniq]
    stacked = StackedController.from_controllers(Ku).take(inv)
    roots = tuple(r[inv] for r in _stacked_roots(Ku))
    timings = {"controllers": time.perf_counter() - t}
    t = time.perf_counter()
    kw = {"Gs": blocks.Gs, "Kd": blocks.Kd, "Gr": blocks.Gr}
    res = evaluate(values, stacked, Kp, settling_bands=(BAND,), **kw)
    timings["engine"] = time.perf_counter() - t
    t = time.perf_counter()
    M = nested_matrices(values, stacked, Kp, **kw)
    ok = res.stable & res.velocity_stable
    link = _link_metrics(values, M, ok)
    timings["link"] = time.perf_counter() - t
    t = time.perf_counter()
    mp, mv = _margins(values, roots, Kp, 1.0 / blocks.Kd, blocks.Gr)
    timings["margins"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    def masked(x: np.ndarray) -> np.ndarray:
        return np.where(ok, x, np.nan)

    return FrozenCheck(
        jl=jl,
        values=values,
        box_names=names,
        stable=res.stable,
        velocity_stable=res.velocity_stable,
        overshoot=res.overshoot,
        rise_time=res.rise_time,
        settling_time=res.settling_times[BAND],
        link_overshoot=link["overshoot"],
        link_rise_time=link["rise_time"],
        link_settling_time=link["settling_time"],
        phase_margin=masked(mp["phase_margin"]),
        gain_margin=masked(mp["gain_margin"]),
        velocity_phase_margin=masked(mv["phase_margin"]),
        velocity_gain_margin=masked(mv["gain_margin"]),
        fallback=res.fallback | link["fallback"],
        requirements=cfg.position.requirements,
        link_requirements=cfg.position.link_requirements,
        timings=timings,
        method="batch",
    )


def frozen_check(
    sched: ScheduledDesign,
    jl: Sequence[float] | np.ndarray | None = None,
    *,
    box: UncertainBox | None = None,
    box_jl_points: int = 9,
) -> FrozenCheck:
    """Stability, step metrics and margins of the frozen scheduled loop, batched.

    Parameters
    ----------
    sched : ScheduledDesign
        The scheduled design (:func:`~flexjoint.schedule.design.design_schedule`).
    jl : sequence of float, optional
        Inertias [kg m^2] inside the scheduled range; default
        ``settings.check_points`` log-spaced over ``settings.range``. Not with
        ``box``.
    box : UncertainBox, optional
        Uncertainty over the parameters other than ``Jl`` (e.g.
        ``UncertainBox.from_spec(params, Kt, BOX_WITHOUT_JL)``): every corner at
        ``box_jl_points`` log-spaced inertias; the controllers are still
        scheduled on the nominal joint at each ``Jl``.
    box_jl_points : int
        Inertias per corner (>= 2, ends of the range included).

    Returns
    -------
    FrozenCheck

    Raises
    ------
    InputError
        ``jl`` outside the scheduled range or given with ``box``, a ``box`` that
        varies ``Jl`` or is not an :class:`UncertainBox`, a bad ``box_jl_points``.

    Examples
    --------
    >>> s = design_schedule(None)  # doctest: +SKIP
    >>> chk = frozen_check(s)  # doctest: +SKIP
    >>> chk.n, chk.passed()  # doctest: +SKIP
    (500, True)
    """
    if not isinstance(sched, ScheduledDesign):
        raise InputError("sched", f"must be a ScheduledDesign, got {type(sched).__name__}")
    t0 = time.perf_counter()
    if box is not None:
        if jl is not None:
            raise InputError("jl", "give jl or box (whose inertias are box_jl_points), not both")
        x, values, names = _box_values(sched, box, box_jl_points)
    else:
        x = _inertias(sched, jl)
        values, names = _nominal_values(sched, x), ()
    return _check(sched, x, values, names, t0)


# --------------------------------------------------------------------------- reference
def frozen_check_reference(
    sched: ScheduledDesign,
    jl: Sequence[float] | np.ndarray | None = None,
    *,
    values: Mapping[str, Any] | None = None,
    minimal: bool | None = None,
) -> FrozenCheck:
    """The frozen check point by point with python-control (the tests' reference).

    At each inertia: :meth:`ScheduledDesign.nested_at` (with ``values``: the
    loop closed on that row's plant and ``Kt``, the controller scheduled on the
    nominal joint at the row's ``Jl``), ``step_metrics`` of the position and
    link closed loops, ``loop_margins`` of ``L_p`` and ``L_v``.

    On the nominal joint the plant inverse in the velocity controller cancels
    the plant exactly and the closed loops are reduced by ``minreal_ss``; off
    the nominal joint (box rows) the cancellations are only near, and
    ``minreal_ss`` would remove nearly cancelled modes that still act (measured:
    rise times off by up to 2e-7 relative), so the full interconnection is used.

    Parameters
    ----------
    sched : ScheduledDesign
    jl : sequence of float, optional
        Inertias (as :func:`frozen_check`); ignored with ``values``.
    values : mapping, optional
        Per-point plant parameters (every name of
        :data:`~flexjoint.robustness.uncertain.PARAMETERS`), e.g.
        ``FrozenCheck.values`` of a box check.
    minimal : bool, optional
        Reduce the closed loops with ``minreal_ss`` (default: on the nominal
        rows only, see above).

    Returns
    -------
    FrozenCheck
        ``method = "reference"``.

    Examples
    --------
    >>> s = design_schedule(None)  # doctest: +SKIP
    >>> frozen_check_reference(s, [463.2]).stable.tolist()  # doctest: +SKIP
    [True]
    """
    if not isinstance(sched, ScheduledDesign):
        raise InputError("sched", f"must be a ScheduledDesign, got {type(sched).__name__}")
    t0 = time.perf_counter()
    if values is None:
        x = _inertias(sched, jl)
        vals, names = _nominal_values(sched, x), ()
    else:
        vals = {k: np.asarray(values[k], dtype=float).reshape(-1) for k in PARAMETERS}
        x = _inertias(sched, vals["Jl"])
        names = tuple(k for k in PARAMETERS if k != "Jl" and np.ptp(vals[k]) > 0)
    N = x.size
    cols = {k: np.full(N, np.nan) for k in METRICS}
    stable = np.zeros(N, dtype=bool)
    vstable = np.zeros(N, dtype=bool)
    nominal = _nominal_values(sched, x)
    for i in range(N):
        is_nominal = all(vals[k][i] == nominal[k][i] for k in PARAMETERS)
        reduce = is_nominal if minimal is None else bool(minimal)
        if is_nominal:
            nl = sched.nested_at(float(x[i]))
        else:
            p = sched.config.params.replace(
                **{k: float(vals[k][i]) for k in PARAMETERS if k != "Kt"}
            )
            blocks = dataclasses.replace(sched.config.blocks, Kt=float(vals["Kt"][i]))
            nl = nested_loop(
                motorlink_ss(p, "qm_dot"),
                sched.velocity_controller(float(x[i])).to_ss(),
                sched.position.controller.to_ss(),
                blocks,
                Gpl=motor_to_link_ss(p),
                link_scale=p.Kr,
            )
        stable[i], vstable[i] = nl.stable, nl.velocity.stable
        if not nl.stable:
            continue
        T, TL = (minreal_ss(t) if reduce else t for t in (nl.position.T, nl.link))
        mp = step_metrics(T, settling_bands=(BAND,))
        ml = step_metrics(TL, settling_bands=(BAND,))
        lp, lv = loop_margins(nl.position.L), loop_margins(nl.velocity.L)
        for key, val in (
            ("overshoot", mp.overshoot),
            ("rise_time", mp.rise_time),
            ("settling_time", mp.settling_time),
            ("link_overshoot", ml.overshoot),
            ("link_rise_time", ml.rise_time),
            ("link_settling_time", ml.settling_time),
            ("phase_margin", lp.phase_margin),
            ("gain_margin", lp.gain_margin),
            ("velocity_phase_margin", lv.phase_margin),
            ("velocity_gain_margin", lv.gain_margin),
        ):
            cols[key][i] = val
    cfg = sched.config
    return FrozenCheck(
        jl=x,
        values=vals,
        box_names=names,
        stable=stable,
        velocity_stable=vstable,
        fallback=np.zeros(N, dtype=bool),
        requirements=cfg.position.requirements,
        link_requirements=cfg.position.link_requirements,
        timings={"total": time.perf_counter() - t0},
        method="reference",
        **cols,
    )

"""The robustness engine's worst-case search inside the box and the inertia range.

The check set of :mod:`flexjoint.autodesign.job` holds the corners of the box
at three inertias and a grid of inertias at the nominal box; a design can still
miss a spec in between (e.g. at a corner of the box at an inertia between the
grid's ends).  This module runs
:func:`flexjoint.robustness.sweep.worst_case` (every corner of the box
*including* the inertia, then a batched compass search from the worst corners)
on the design's per-plant spec violation

    v(plant) = max over specs of (value - limit) / limit   (floors: (limit - value) / limit)

evaluated with :func:`flexjoint.autodesign.evaluate.evaluate_controllers`, the
same batched engine that judges the check set (one call per compass iteration
for all starts).  The inertia is searched on a logarithmic coordinate: the
search's linear ``Jl`` column ``Jl_min + u (Jl_max - Jl_min)`` is read as
``Jl_min (Jl_max / Jl_min)^u`` (the loop changes fastest at small inertias).

Every plant the search evaluated is kept: its metrics join the check set's, so
the final objective is the worst over the check set *and* the search, and the
report can set the search's worst values against the corners' (see
docs/autodesign.md#worst-case-search and docs/method.md#robustness).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from .evaluate import PlantSet, WorstCase, evaluate_controllers
from .search import METRIC_OF
from .spec import MIN_SPECS, AutodesignSpec

__all__ = [
    "SEARCH_MAX_ITER",
    "SEARCH_STARTS",
    "SEARCH_TOL",
    "WorstCaseSearch",
    "join_worst_cases",
    "plant_violations",
    "search_worst_case",
    "spec_worst",
    "with_search",
]

#: Compass searches started from the worst corners.
SEARCH_STARTS = 3
#: Initial compass step (unit-cube coordinates) and the step at which a search stops.
SEARCH_STEP = 0.25
SEARCH_TOL = 1.0 / 32.0
#: Compass iterations at most (each evaluates ``2 k`` neighbours of every active start).
SEARCH_MAX_ITER = 12
#: Plant parameters a search may vary (``Kt`` is the actuator gain).
_PARAMS = ("Jm", "Jl", "fm", "f", "K", "Kr", "d")


@dataclass(frozen=True)
class WorstCaseSearch:
    """What the search found and every plant it evaluated.

    Parameters
    ----------
    plants : PlantSet
        Every plant evaluated (the ``2^k + 1`` corners and centre first, in
        that order, then the compass points), labelled ``search: Jl=...``.
    metrics : WorstCase
        Their metrics (rows of ``plants``).
    corners : int
        How many of the first rows are corners (the centre follows them).
    point : dict
        The worst plant found: parameter -> value.
    value : float
        Its spec violation (``> 0``: a spec missed; ``nan`` if unstable).
    unstable : bool
        The search ended at an unstable closed loop.
    evaluations, iterations : int
        Plants evaluated, compass iterations.
    cpu_seconds, seconds : float
        CPU and wall time.
    """

    plants: PlantSet
    metrics: WorstCase
    corners: int
    point: dict[str, float]
    value: float
    unstable: bool
    evaluations: int
    iterations: int
    cpu_seconds: float
    seconds: float

    def worst(self, spec: AutodesignSpec, part: str = "all") -> dict[str, tuple[float, str]]:
        """Worst value of every spec over the corners (``part="corners"``) or every
        evaluated plant (``"all"``), in the units of the limits.

        Parameters
        ----------
        spec : AutodesignSpec
            The limits.
        part : {"all", "corners"}
            Which plants.

        Returns
        -------
        dict
            ``spec -> (worst value, plant)``.

        Examples
        --------
        >>> r = None  # a search needs a design; see tests/test_autodesign_worstcase.py
        """
        wc = self.metrics if part == "all" else _rows(self.metrics, np.arange(self.corners))
        return spec_worst(spec, wc)

    def summary(self, spec: AutodesignSpec) -> dict[str, Any]:
        """JSON-ready record: the point, the counts, the worst values of the
        corners against those of the whole search.

        Parameters
        ----------
        spec : AutodesignSpec
            The limits.

        Returns
        -------
        dict

        Examples
        --------
        >>> r = None  # a search needs a design; see tests/test_autodesign_worstcase.py
        """
        corners, every = self.worst(spec, "corners"), self.worst(spec, "all")
        return {
            "point": self.point,
            "violation": None if math.isnan(self.value) else self.value,
            "unstable": self.unstable,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "corners": self.corners,
            "cpu_seconds": self.cpu_seconds,
            "seconds": self.seconds,
            "worst": {
                k: {"corners": corners[k][0], "search": v, "plant": w}
                for k, (v, w) in every.items()
            },
        }


def _scaled(spec: AutodesignSpec, name: str, wc: WorstCase) -> np.ndarray | None:
    a = getattr(wc, METRIC_OF[name])
    if a is None:
        return None
    a = np.asarray(a, float)
    if name == "peak_torque":
        return a * spec.step_amplitude
    if name == "ramp_error":
        return a * spec.ramp_speed
    return a


def spec_worst(spec: AutodesignSpec, wc: WorstCase) -> dict[str, tuple[float, str]]:
    """Worst value of every spec over the plants of ``wc`` (as
    :func:`flexjoint.autodesign.search.objective` reports them).

    Parameters
    ----------
    spec : AutodesignSpec
        The limits.
    wc : WorstCase
        Per-plant metrics.

    Returns
    -------
    dict
        ``spec -> (worst value, plant)``.

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> a = np.array([0.1, 0.15])
    >>> wc = WorstCase(("p", "q"), a > 0, -a, a / 100, a, a / 100, a, a, a, a, a)
    >>> spec_worst(default_autodesign(), wc)["rise_time"]
    (0.15, 'q')
    """
    out = {}
    for name in spec.limits():
        v = _scaled(spec, name, wc)
        if v is None:
            out[name] = (math.nan, "")
            continue
        lowest = name in MIN_SPECS
        if lowest:
            i = int(np.argmin(np.where(np.isnan(v), -np.inf, v)))
        else:
            i = int(np.argmax(np.where(np.isnan(v), np.inf, v)))
        out[name] = (float(v[i]), wc.labels[i])
    return out


def plant_violations(spec: AutodesignSpec, wc: WorstCase) -> np.ndarray:
    """The spec violation of every plant (module docstring): the elementwise form
    of :func:`flexjoint.autodesign.search.relative_violation`, ``nan`` where the
    closed loop is unstable.

    Parameters
    ----------
    spec : AutodesignSpec
        The limits.
    wc : WorstCase
        Per-plant metrics.

    Returns
    -------
    numpy.ndarray
        ``(N,)``; ``> 0`` where a spec is missed.

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> a = np.array([0.1, 0.3])
    >>> z = 0 * a
    >>> wc = WorstCase(("p", "q"), a > 0, -a, z, a, z, z, z, z, z, z)
    >>> plant_violations(default_autodesign(), wc).round(3).tolist()  # rise time vs 0.2 s
    [-0.5, 0.5]
    """
    out = np.full(len(wc.labels), -np.inf)
    for name, lim in spec.limits().items():
        v = _scaled(spec, name, wc)
        if v is None:
            continue
        floor = name in MIN_SPECS
        with np.errstate(invalid="ignore"):
            rel = (lim - v) / lim if floor else (v - lim) / lim
        rel = np.where(np.isfinite(v), rel, 1e3)
        if floor:
            rel = np.where(v == np.inf, -1.0, rel)  # no crossover: no margin to lose
        out = np.maximum(out, rel)
    return np.where(np.asarray(wc.stable, bool), out, np.nan)


def _rows(wc: WorstCase, idx: np.ndarray) -> WorstCase:
    kw: dict[str, Any] = {}
    for f in fields(WorstCase):
        v = getattr(wc, f.name)
        if f.name == "labels":
            kw[f.name] = tuple(v[i] for i in idx)
        elif f.name == "extra":
            kw[f.name] = dict(v)
        else:
            kw[f.name] = None if v is None else np.asarray(v)[idx]
    return WorstCase(**kw)


def join_worst_cases(a: WorstCase, b: WorstCase) -> WorstCase:
    """The metrics of two plant sets as one (rows of ``a``, then of ``b``).

    Parameters
    ----------
    a, b : WorstCase
        Per-plant metrics; a metric missing from either (``None``) is ``None``.

    Returns
    -------
    WorstCase

    Examples
    --------
    >>> a = np.array([0.1])
    >>> wc = WorstCase(("p",), a > 0, -a, a, a, a, a, a, a, a, a)
    >>> j = join_worst_cases(wc, wc)
    >>> j.labels, j.overshoot.tolist()
    (('p', 'p'), [0.1, 0.1])
    """
    kw: dict[str, Any] = {}
    for f in fields(WorstCase):
        u, v = getattr(a, f.name), getattr(b, f.name)
        if f.name == "labels":
            kw[f.name] = tuple(u) + tuple(v)
        elif f.name == "extra":
            kw[f.name] = {**v, **u}
        elif u is None or v is None:
            kw[f.name] = None
        else:
            kw[f.name] = np.concatenate([np.asarray(u), np.asarray(v)])
    return WorstCase(**kw)


def _box(spec: AutodesignSpec) -> Any:
    from ..robustness.uncertain import UncertainBox

    ranges = {n: {"low": lo, "high": hi} for n, (lo, hi) in sorted(spec.box.items())}
    if spec.jl_max > spec.jl_min:
        ranges["Jl"] = {"low": spec.jl_min, "high": spec.jl_max}
    if not ranges:
        return None
    return UncertainBox.from_spec(spec.params, spec.kt, ranges)


def _log_jl(spec: AutodesignSpec, jl: np.ndarray) -> np.ndarray:
    """The search's linear inertia coordinate read as a logarithmic one."""
    if spec.jl_max <= spec.jl_min:
        return np.asarray(jl, float)
    u = (np.asarray(jl, float) - spec.jl_min) / (spec.jl_max - spec.jl_min)
    return spec.jl_min * (spec.jl_max / spec.jl_min) ** np.clip(u, 0.0, 1.0)


def _plants(spec: AutodesignSpec, values: Mapping[str, np.ndarray], names: tuple) -> PlantSet:
    n = len(values["Jl"])
    jl = _log_jl(spec, values["Jl"])
    params, labels = [], []
    for i in range(n):
        ch = {k: float(values[k][i]) for k in _PARAMS if k != "Jl"}
        params.append(spec.params.replace(Jl=float(jl[i]), **ch))
        shown = {"Jl": float(jl[i])} | {k: float(values[k][i]) for k in names if k != "Jl"}
        labels.append("search: " + " ".join(f"{k}={v:.6g}" for k, v in shown.items()))
    return PlantSet(tuple(params), np.asarray(values["Kt"], float), tuple(labels))


def search_worst_case(
    spec: AutodesignSpec,
    Kv: control.LTI,
    Kp: control.LTI,
    blocks: LoopBlocks,
    *,
    starts: int = SEARCH_STARTS,
    tol: float = SEARCH_TOL,
    max_iter: int = SEARCH_MAX_ITER,
    progress: Callable[[str], None] | None = None,
) -> WorstCaseSearch | None:
    """Maximise the spec violation over the box and the inertia range (module docstring).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem (its box, inertia range and limits).
    Kv, Kp : control.LTI
        Velocity and position controllers (``Kc`` included).
    blocks : LoopBlocks
        Sensor and filter blocks (``Kt`` comes from the box).
    starts : int
        Compass searches, started from the worst corners.
    tol : float
        Smallest compass step (unit-cube coordinates).
    max_iter : int
        Compass iterations at most.
    progress : callable, optional
        One line when done.

    Returns
    -------
    WorstCaseSearch or None
        ``None`` when nothing is uncertain (no box and a single inertia).

    Examples
    --------
    >>> from flexjoint.autodesign.spec import load_autodesign
    >>> s = load_autodesign(None, ["range.Jl_max=122.082355609927"])
    >>> from dataclasses import replace
    >>> search_worst_case(replace(s, box={}), 1.0, 1.0, LoopBlocks(Kt=1.0)) is None
    True
    """
    from ..robustness.sweep import worst_case

    box = _box(spec)
    if box is None:
        return None
    t0, c0 = time.perf_counter(), time.process_time()
    batches: list[tuple[PlantSet, WorstCase]] = []

    def metric(values: Mapping[str, np.ndarray]) -> np.ndarray:
        ps = _plants(spec, values, box.names)
        wc = evaluate_controllers(ps, Kv, Kp, blocks, ramp_speed=1.0)
        batches.append((ps, wc))
        return plant_violations(spec, wc)

    res = worst_case(box, metric, starts=starts, step=SEARCH_STEP, tol=tol, max_iter=max_iter)
    ps = batches[0][0]
    wc = batches[0][1]
    for p, w in batches[1:]:
        ps = PlantSet(ps.params + p.params, np.concatenate([ps.kt, p.kt]), ps.labels + p.labels)
        wc = join_worst_cases(wc, w)
    point = dict(res.point)
    if "Jl" in box.names:
        point["Jl"] = float(_log_jl(spec, np.array([point["Jl"]]))[0])
    out = WorstCaseSearch(
        plants=ps,
        metrics=wc,
        corners=2**box.k,
        point=point,
        value=res.value,
        unstable=res.unstable,
        evaluations=res.evaluations,
        iterations=res.iterations,
        cpu_seconds=time.process_time() - c0,
        seconds=time.perf_counter() - t0,
    )
    if progress is not None:
        progress(
            f"worst-case search: {out.evaluations} plants, {out.iterations} compass iterations, "
            f"worst violation {out.value:.4g} ({out.cpu_seconds:.1f} s CPU)"
        )
    return out


def with_search(
    plants: PlantSet, wc: WorstCase, found: WorstCaseSearch | None
) -> tuple[PlantSet, WorstCase]:
    """The check set and its metrics with every plant the search evaluated appended.

    Parameters
    ----------
    plants : PlantSet
        The check set.
    wc : WorstCase
        Its metrics.
    found : WorstCaseSearch or None
        Of :func:`search_worst_case` (``None``: nothing appended).

    Returns
    -------
    PlantSet, WorstCase

    Examples
    --------
    >>> a = np.array([0.1])
    >>> wc = WorstCase(("p",), a > 0, -a, a, a, a, a, a, a, a, a)
    >>> ps = PlantSet((None,), np.ones(1), ("p",))
    >>> with_search(ps, wc, None)[0] is ps
    True
    """
    if found is None:
        return plants, wc
    p = found.plants
    joined = PlantSet(
        plants.params + p.params, np.concatenate([plants.kt, p.kt]), plants.labels + p.labels
    )
    return joined, join_worst_cases(wc, found.metrics)

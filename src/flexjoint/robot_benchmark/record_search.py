"""A deterministic search of a benchmark design's constants against the
benchmark score itself (the recipe of :mod:`.record`).

* :func:`coordinate_search`: a coordinate search in the logarithms of the
  constants, each step tried up and down, a successful step doubled while it
  keeps improving, every step halved after a sweep without improvement;
  deterministic (no random numbers: the same inputs give the same result),
  within bounds, at most ``budget`` evaluations.
* The objective of :func:`search_design`: the benchmark total
  (:func:`.scoring.run_benchmark`, one noise seed) over the nominal model and
  an *active set* of the two model sets' models (:func:`active_models`: the
  fewest models whose worst measures give each set's criterion within 1 %),
  refreshed from a full benchmark after every sweep that moved (the set only
  grows). A design error or a missed requirement counts as ``inf``, and so
  does a design whose linearised loop with one of the benchmark's two
  stability checks (loop gain x 2.5, delay x 4) has a pole on or outside the
  unit circle (:func:`checks_linearly_stable`, a few eigenvalues: the
  simulated checks come with the full benchmarks).
* The result is the point with the best *full* benchmark total seen (every
  requirement met on the nominal model, both sets and the stability checks).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..errors import FlexjointError, InputError, check_range
from .model import model_from_multipliers
from .scoring import (
    GROUP_WEIGHTS,
    MEASURES,
    BenchmarkResult,
    criterion,
    requirement_misses,
    run_benchmark,
)
from .simulate import closed_loop_discrete

__all__ = [
    "STEP",
    "DesignSearch",
    "SearchTrace",
    "active_models",
    "checks_linearly_stable",
    "coordinate_search",
    "search_design",
    "subset_total",
]

#: First step of each constant (a factor: the search works on logarithms).
STEP = 1.25


@dataclass
class SearchTrace:
    """Result of :func:`coordinate_search`: best point ``x``, its value ``f``,
    the final ``steps``, the number of evaluations ``evals`` and the
    ``history`` of ``(x, f)`` evaluated."""

    x: dict[str, float]
    f: float
    steps: dict[str, float]
    evals: int
    history: list[tuple[dict[str, float], float]] = field(default_factory=list)


def coordinate_search(
    f: Callable[[dict[str, float]], float],
    x0: Mapping[str, float],
    *,
    bounds: Mapping[str, tuple[float, float]],
    steps: Mapping[str, float] | None = None,
    budget: int = 50,
    sweeps: int | None = None,
    min_step: float = 1.02,
    fx0: float | None = None,
) -> SearchTrace:
    """Deterministic coordinate search in the logarithms of positive parameters.

    Each parameter in turn is multiplied and divided by its step; a success is
    kept and the step doubled in that direction while it keeps improving; after
    a sweep without success every step is square-rooted (halved in the
    logarithm). Stops after ``budget`` evaluations, ``sweeps`` sweeps, or when
    every step is below ``min_step``.

    Parameters
    ----------
    f : callable
        Objective of a parameter dict (``inf`` for an infeasible point).
    x0 : mapping
        Start point (every value inside ``bounds``, > 0).
    bounds : mapping
        ``(low, high)`` per parameter, ``0 < low < high``.
    steps : mapping, optional
        First step factor per parameter (> 1); default :data:`STEP`.
    budget : int
        Maximum number of evaluations of ``f`` (>= 1).
    sweeps : int, optional
        Maximum number of sweeps over the parameters.
    min_step : float
        Smallest step factor (> 1).
    fx0 : float, optional
        ``f(x0)`` when already known (saves an evaluation).

    Returns
    -------
    SearchTrace

    Examples
    --------
    >>> fq = lambda p: (math.log(p["a"]) - 1.0) ** 2 + (math.log(p["b"]) + 0.5) ** 2
    >>> r = coordinate_search(fq, {"a": 1.0, "b": 1.0}, bounds={"a": (0.1, 10), "b": (0.1, 10)},
    ...                       budget=200, min_step=1.001)
    >>> round(math.log(r.x["a"]), 2), round(math.log(r.x["b"]), 2)
    (1.0, -0.5)
    """
    if not isinstance(budget, int) or budget < 1:
        raise InputError("budget", f"must be an integer >= 1, got {budget!r}")
    keys = list(x0)
    for k in keys:
        lo, hi = bounds[k]
        check_range(f"x0.{k}", x0[k], lo, hi)
    st = {k: float((steps or {}).get(k, STEP)) for k in keys}
    history: list[tuple[dict[str, float], float]] = []
    cache: dict[tuple, float] = {}

    def ev(x: dict[str, float]) -> float:
        key = tuple(round(math.log(x[k]), 12) for k in keys)
        if key not in cache:
            cache[key] = float(f(x))
            history.append((dict(x), cache[key]))
        return cache[key]

    x = {k: float(x0[k]) for k in keys}
    fx = float(fx0) if fx0 is not None else ev(x)
    if fx0 is not None:
        cache[tuple(round(math.log(x[k]), 12) for k in keys)] = fx
    n_sweeps = 0
    while len(history) < budget and (sweeps is None or n_sweeps < sweeps):
        n_sweeps += 1
        improved = False
        for k in keys:
            lo, hi = bounds[k]
            for sign in (1.0, -1.0):
                s = st[k]
                y = {**x, k: min(hi, max(lo, x[k] * s**sign))}
                if y[k] == x[k] or len(history) >= budget:
                    continue
                fy = ev(y)
                if not fy < fx:
                    continue
                x, fx, improved = y, fy, True
                while len(history) < budget:  # keep going, twice as far
                    s = s * s
                    y = {**x, k: min(hi, max(lo, x[k] * s**sign))}
                    if y[k] == x[k]:
                        break
                    fy = ev(y)
                    if not fy < fx:
                        break
                    x, fx = y, fy
                break
        if not improved:
            st = {k: math.sqrt(v) for k, v in st.items()}
            if all(v < min_step for v in st.values()):
                break
    return SearchTrace(x, fx, st, len(history), history)


def active_models(result: BenchmarkResult, *, rel: float = 0.01) -> dict[str, list[int]]:
    """The fewest models of each set whose worst measures give its criterion within ``rel``.

    Greedy: starting from no model, add the model that raises the criterion
    of the chosen models' worst measures (:func:`.scoring.criterion`) the
    most, until it reaches ``(1 - rel)`` times the whole set's.

    Parameters
    ----------
    result : BenchmarkResult
        A benchmark run with both model sets (all ten models each).
    rel : float
        Relative shortfall allowed, in ``[0, 1)``.

    Returns
    -------
    dict
        ``{"set1": [...], "set2": [...]}``, 0-based model indices.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.scoring import GroupResult
    >>> ms = [{"measures": {k: float(i == 3) for k in MEASURES}} for i in range(10)]
    >>> g = GroupResult("set1", {k: 1.0 for k in MEASURES}, 1.0, [], ms)
    >>> r = BenchmarkResult({"set1": g, "set2": g}, {}, None, [], 0.0)
    >>> active_models(r)
    {'set1': [3], 'set2': [3]}
    """
    rel = check_range("rel", rel, 0.0, 1.0, hi_open=True)
    out: dict[str, list[int]] = {}
    for name in ("set1", "set2"):
        g = result.groups[name]
        rows = [np.array([m["measures"][k] for k in MEASURES], float) for m in g.models]
        rows = [np.where(np.isfinite(r), r, 1e9) for r in rows]
        target = (1.0 - rel) * criterion(dict(zip(MEASURES, np.max(rows, axis=0), strict=True)))
        chosen: list[int] = []
        worst = np.full(len(MEASURES), -np.inf)
        while len(chosen) < len(rows):

            def gain(i: int, worst: np.ndarray = worst, rows: list = rows) -> float:
                w = np.maximum(worst, rows[i])
                return criterion(dict(zip(MEASURES, w, strict=True)))

            i = max((j for j in range(len(rows)) if j not in chosen), key=gain)
            chosen.append(i)
            worst = np.maximum(worst, rows[i])
            if criterion(dict(zip(MEASURES, worst, strict=True))) >= target:
                break
        out[name] = sorted(chosen)
    return out


#: The benchmark's two stability checks on the nominal model (:func:`.scoring.run_benchmark`).
CHECKS = ({"Gain": 2.5}, {"Delay": 4.0})


def checks_linearly_stable(controller: control.StateSpace) -> bool:
    """Whether the linearised sampled loops of the two stability checks are stable.

    The nominal model with the loop gain x 2.5 and with the delay x 4, each
    at ``k1`` and at ``k1_low`` (:func:`.simulate.closed_loop_discrete`):
    every pole strictly inside the unit circle. Part of the scorer's
    criterion (which also simulates the checks), cheap enough for a search.

    Parameters
    ----------
    controller : control.StateSpace
        Discrete controller ``e -> u`` (``dt = 0.5 ms``).

    Returns
    -------
    bool

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> checks_linearly_stable(example_pid()), checks_linearly_stable(20 * example_pid())
    (True, False)
    """
    for mult in CHECKS:
        m = model_from_multipliers(mult)
        for k in (m.params.k1, m.params.k1_low):
            if not np.max(np.abs(closed_loop_discrete(controller, m, k).poles())) < 1.0:
                return False
    return True


#: What a design callable of :func:`search_design` returns: the discrete
#: controller, its anti-windup gain (or None) and its own torque limit [N m].
Design = tuple[control.StateSpace, "np.ndarray | None", float]


@dataclass
class DesignSearch:
    """Result of :func:`search_design`: the chosen ``parameters``, their full
    benchmark ``result``, the ``start`` point and its full total, the number
    of designs scored on the active set (``evals``) and of full benchmarks
    (``full_runs``), the final ``active`` model sets, the wall time and a
    ``log`` of lines."""

    parameters: dict[str, float]
    result: BenchmarkResult
    start: dict[str, float]
    start_total: float
    evals: int
    full_runs: int
    active: dict[str, list[int]]
    seconds: float
    log: list[str]


def _score(
    design: Callable[[dict[str, float]], Design],
    p: Mapping[str, float],
    seed: int,
    *,
    precheck: bool = False,
    **kw: Any,
) -> BenchmarkResult | None:
    try:
        K, aw, limit = design(dict(p))
        if precheck and not checks_linearly_stable(K):
            return None
        return run_benchmark(K, seed=seed, antiwindup=aw, torque_limit=limit, **kw)
    except FlexjointError:  # e.g. a controller pole beyond the Nyquist frequency
        return None


def subset_total(result: BenchmarkResult, active: Mapping[str, list[int]]) -> float:
    """The total of a full benchmark result restricted to the ``active`` models.

    What :func:`.scoring.run_benchmark` with ``subset=active`` returns, from the
    per-model measures already computed (``inf`` when a requirement is missed).

    Parameters
    ----------
    result : BenchmarkResult
        A full benchmark run (nominal and both sets, all models).
    active : mapping
        0-based model indices per set (:func:`active_models`).

    Returns
    -------
    float

    Examples
    --------
    >>> from flexjoint.robot_benchmark.scoring import GroupResult
    >>> ms = [{"measures": {k: float(i == 3) for k in MEASURES}} for i in range(10)]
    >>> ms = [m | {"stability": {"stable": True}} for m in ms]
    >>> g = GroupResult("set1", {k: 1.0 for k in MEASURES}, 1.0, [], ms)
    >>> r = BenchmarkResult({"nominal": g, "set1": g, "set2": g}, {}, None, [], 0.0)
    >>> round(subset_total(r, {"set1": [3], "set2": [0]}), 3)  # 0.6 + 1.0 on set 1's K
    48.298
    """
    total = 0.0
    for name, weight in GROUP_WEIGHTS.items():
        g = result.groups[name]
        models = g.models if name == "nominal" else [g.models[i] for i in active[name]]
        if any(not m["stability"]["stable"] for m in models):
            return math.inf
        worst = {k: max(m["measures"][k] for m in models) for k in MEASURES}
        if requirement_misses(worst, name):
            return math.inf
        total += weight * criterion(worst)
    return total


def search_design(
    design: Callable[[dict[str, float]], Design],
    start: Mapping[str, float],
    *,
    bounds: Mapping[str, tuple[float, float]],
    steps: Mapping[str, float] | None = None,
    budget: int = 60,
    seed: int = 0,
    min_step: float = 1.02,
    progress: Callable[[str], None] | None = None,
) -> DesignSearch:
    """Choose a design's constants by the search of the module docstring.

    Parameters
    ----------
    design : callable
        Parameter dict -> ``(controller, antiwindup gain or None, torque
        limit)``; may raise a :class:`~flexjoint.errors.FlexjointError` (the
        point then counts as infeasible).
    start : mapping
        Start point (positive values inside ``bounds``); it must meet every
        requirement.
    bounds : mapping
        ``(low, high)`` per parameter of ``start``.
    steps : mapping, optional
        First step factor per parameter (> 1; default :data:`STEP`).
    budget : int
        Designs scored on the active set, at most (>= 1; a full benchmark
        after every sweep that moved comes on top).
    seed : int
        Measurement-noise seed of every benchmark run.
    min_step : float
        Smallest step factor (> 1): the search stops there.
    progress : callable, optional
        Called with one line per design scored and per sweep.

    Returns
    -------
    DesignSearch

    Raises
    ------
    InputError
        ``start`` when the start point misses a requirement.

    Examples
    --------
    A search scores dozens of designs on the 55 s scenario (minutes;
    :func:`.record.best_record` runs one):

    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> pid = lambda p: (example_pid(KI=p["KI"]), None, 20.0)
    >>> box = {"KI": (10.0, 90.0)}
    >>> s = search_design(pid, {"KI": 30.0}, bounds=box, budget=2)  # doctest: +SKIP
    >>> s.evals, s.result.passed  # doctest: +SKIP
    (2, True)
    """
    t0 = time.perf_counter()
    say = progress or (lambda _m: None)
    x = {k: float(v) for k, v in start.items()}
    unknown = sorted(set(x) - set(bounds))
    if unknown:
        raise InputError(f"start.{unknown[0]}", f"has no bounds; bounded: {sorted(bounds)}")
    log: list[str] = []

    def note(msg: str) -> None:
        log.append(msg)
        say(msg)

    full = _score(design, x, seed)
    if full is None or full.total is None:
        raise InputError("start", "the start point misses a requirement; choose another")
    best_x, best = dict(x), full
    start_total = float(full.total)
    note(f"start {_fmt(x)}: total {start_total:.2f}")
    active = active_models(full)
    note(f"active models (0-based): set1 {active['set1']}, set2 {active['set2']}")
    evals, full_runs = 0, 1
    steps = {k: float((steps or {}).get(k, STEP)) for k in x}
    fx = subset_total(full, active)
    while evals < budget:

        def objective(p: dict[str, float], active: dict = active) -> float:
            r = _score(design, p, seed, precheck=True, subset=active, checks=False)
            v = math.inf if r is None or r.total is None else float(r.total)
            say(f"  {_fmt(p)}: active-set total {v:.2f}")
            return v

        tr = coordinate_search(
            objective,
            x,
            bounds=bounds,
            steps=steps,
            budget=budget - evals,
            sweeps=1,
            min_step=min_step,
            fx0=fx,
        )
        evals += tr.evals
        steps = tr.steps
        if tr.x != x:
            x, fx = tr.x, tr.f
            full = _score(design, x, seed)
            full_runs += 1
            total = None if full is None else full.total
            note(
                f"sweep: {_fmt(x)}: active-set total {fx:.2f}, full "
                + (f"{total:.2f}" if total is not None else _missed(full))
            )
            if total is not None and total < best.total:  # type: ignore[operator]
                best_x, best = dict(x), full  # type: ignore[assignment]
            if full is not None and all(g in full.groups for g in ("set1", "set2")):
                grown = active_models(full)
                active = {n: sorted(set(active[n]) | set(grown[n])) for n in active}
                fx = subset_total(full, active)
        elif all(v < min_step for v in steps.values()) or tr.evals == 0:
            break
    note(f"best {_fmt(best_x)}: total {best.total:.2f} ({evals} designs on the active set)")
    return DesignSearch(
        best_x, best, dict(start), start_total, evals, full_runs, active,
        time.perf_counter() - t0, log,
    )  # fmt: skip


def _missed(full: BenchmarkResult | None) -> str:
    if full is None:
        return "misses a requirement (design error)"
    return "misses " + "; ".join(full.misses[:2])


def _fmt(p: Mapping[str, float]) -> str:
    return ", ".join(f"{k} {v:.4g}" for k, v in p.items())

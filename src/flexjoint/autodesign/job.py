"""The autodesign job: search, verify the best design on the full set, write the files.

Outputs (atomic, :mod:`flexjoint.fileio`): the design job's ``controller.json``,
``metrics.json`` and ``report.html`` (read by ``flexjoint simulate``,
``export``, ``analyze``), plus ``autodesign.json`` (the search path, the
verification set's worst cases, the saturated rated step, the verdict) and
``autodesign.md`` (the path table and the report of :mod:`.report`, with its
``autodesign_*.svg`` figures).  The final check adds the plants of the worst-case
search (:mod:`.worstcase`) to :func:`check_set`.  The closest result is
written also when the specs are not met; the verdict then names the binding
spec.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.loops import LoopBlocks, nested_loop
from ..analysis.metrics import step_metrics
from ..design.job import NestedDesign
from ..design.output import write_design
from ..errors import FlexjointError
from ..fileio import atomic_write_files, json_ready
from ..models import motor_to_link_ss, motorlink_ss
from .bounds import torque_bound
from .evaluate import PlantSet, WorstCase, evaluate_controllers, plant_set
from .report import render_report
from .search import METRIC_OF, SearchResult, objective, relative_violation, run_search
from .spec import MIN_SPECS, AutodesignSpec
from .worstcase import search_worst_case, with_search

__all__ = ["AutodesignResult", "autodesign", "check_set", "search_set", "write_autodesign"]

#: Search rounds: after each, the worst plants of the check set join the search set.
MAX_ROUNDS = 3
#: Synthesis runs when the torque bound already rules the rise-time spec out.
INFEASIBLE_RUNS = 3
#: Inertias of the final check with the nominal box (log-spaced over the range).
CHECK_INERTIAS = 200


@dataclass(frozen=True)
class AutodesignResult:
    """The outcome: the search, the full-set check and the verdict."""

    search: SearchResult
    design: NestedDesign | None
    check: WorstCase | None
    violation: float
    binding: str
    worst: dict[str, tuple[float, str]]
    saturated: dict[str, Any]
    statement: str
    worst_case_search: Any = None
    checked: Any = None

    @property
    def met(self) -> bool:
        """Every spec met on the full check set."""
        return self.design is not None and self.violation <= 0.0


def search_set(spec: AutodesignSpec) -> Any:
    """The plants the search starts with: the corners of the box's ``Kt``, ``Kr``
    and ``d`` rows (loop gain and resonance damping) at the ends and the middle
    of the inertia range, plus ``points`` log-spaced inertias at the nominal box.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.

    Returns
    -------
    PlantSet

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> len(search_set(default_autodesign()))
    29
    """
    sub = {k: v for k, v in spec.box.items() if k in ("Kt", "Kr", "d")}
    ends = [spec.jl_min, math.sqrt(spec.jl_min * spec.jl_max), spec.jl_max]
    a = plant_set(spec.params, spec.kt, ends, sub)
    b = plant_set(spec.params, spec.kt, np.geomspace(spec.jl_min, spec.jl_max, spec.points))
    return _join(a, b)


def _join(a: PlantSet, b: PlantSet) -> PlantSet:
    return PlantSet(a.params + b.params, np.concatenate([a.kt, b.kt]), a.labels + b.labels)


def _worst_plants(spec: AutodesignSpec, ps: PlantSet, wc: WorstCase) -> PlantSet:
    """The plant of the worst value of every violated spec (and unstable plants)."""
    idx: list[int] = list(np.flatnonzero(~wc.stable)[:4])
    for name, lim in spec.limits().items():
        v = np.asarray(getattr(wc, METRIC_OF[name]), float)
        if name == "peak_torque":
            v = v * spec.step_amplitude
        if name in MIN_SPECS:
            i = int(np.argmin(np.where(np.isnan(v), -np.inf, v)))
        else:
            i = int(np.argmax(np.where(np.isfinite(v), v, np.inf)))
        if relative_violation(name, float(v[i]), lim) > 0 and i not in idx:
            idx.append(i)
    return PlantSet(tuple(ps.params[i] for i in idx), ps.kt[idx], tuple(ps.labels[i] for i in idx))


def check_set(spec: AutodesignSpec, n: int = CHECK_INERTIAS) -> Any:
    """Every corner of the box at the range's ends and middle, plus ``n``
    log-spaced inertias at the nominal box.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.
    n : int
        Log-spaced inertias.

    Returns
    -------
    PlantSet

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> len(check_set(default_autodesign(), 10))
    202
    """
    ends = [spec.jl_min, math.sqrt(spec.jl_min * spec.jl_max), spec.jl_max]
    a = plant_set(spec.params, spec.kt, ends, spec.box)
    b = plant_set(spec.params, spec.kt, np.geomspace(spec.jl_min, spec.jl_max, n), None)
    return _join(a, b)


def _saturated(
    spec: AutodesignSpec, d: NestedDesign, wc: WorstCase, ps: PlantSet | None = None
) -> dict[str, Any]:
    """The rated step under the torque limit at the plant of the largest linear torque
    (``ps``: the plants of ``wc``, default :func:`check_set`)."""
    from ..simulate.loop import NestedControllers
    from ..simulate.nested import SimulationSettings, simulate_nested

    i = int(np.argmax(np.where(np.isfinite(wc.peak_torque_unit), wc.peak_torque_unit, -1)))
    ps = check_set(spec) if ps is None else ps
    c = NestedControllers(
        params=ps.params[i],
        blocks=LoopBlocks(Kt=float(ps.kt[i])),
        velocity=d.velocity.controller.to_ss(),
        position=d.position.controller.to_ss(),
        name=spec.name,
    )
    st = SimulationSettings(
        amplitude=spec.step_amplitude, duration=3.0, torque_limit=spec.torque_limit
    )
    r = simulate_nested(c, st)
    m = r.motor_metrics
    return {
        "plant": ps.labels[i],
        "amplitude": spec.step_amplitude,
        "torque_limit": spec.torque_limit,
        "max_abs_torque_command": r.max_abs_torque_command,
        "max_abs_torque": r.max_abs_torque,
        "time_in_saturation": r.time_in_saturation,
        "overshoot": None if m is None else m.overshoot,
        "rise_time": None if m is None else m.rise_time,
    }


def _statement(spec: AutodesignSpec, viol: float, binding: str, worst: dict) -> str:
    if viol <= 0.0:
        return "every spec met at every check plant"
    bound = torque_bound(spec)
    physics = f"; physical bound: {bound.sentence()}"
    lim = spec.limits()
    if binding in worst and binding in lim:
        val, where = worst[binding]
        missed = [
            f"{k} {v:.4g} {'<' if k in MIN_SPECS else '>'} {lim[k]:.4g}"
            for k, (v, _w) in worst.items()
            if k in lim and relative_violation(k, v, lim[k]) > 0 and k != binding
        ]
        op = "<" if binding in MIN_SPECS else ">"
        also = f"; also missed: {', '.join(missed)}" if missed else ""
        if not bound.feasible:
            return (
                f"INFEASIBLE: binding spec rise_time (position.requirements.rise_time_max = "
                f"{bound.rise_time:.4g} s) against the torque limit (drive.torque_limit = "
                f"{bound.torque_limit:.4g} N m): {bound.sentence()}; relax rise_time_max to "
                f"at least {bound.fastest_rise_time:.3g} s or torque_limit to at least "
                f"{bound.torque_needed:.3g} N m. Closest result: {binding} = {val:.4g} {op} "
                f"{lim[binding]:.4g} at {where}{also}"
            )
        return (
            f"INFEASIBLE with the searched shapes: {binding} = {val:.4g} {op} {lim[binding]:.4g} "
            f"at {where} (binding spec of the closest result; relaxing it to {val:.4g} would "
            f"remove this violation){also}{physics}"
        )
    return f"INFEASIBLE: {binding} (no stable design found){physics}"


def _binding(spec: AutodesignSpec, viol: float, binding: str) -> str:
    """``rise_time`` when the torque bound rules it out, else the search's binding spec."""
    if viol > 0.0 and not torque_bound(spec).feasible:
        return "rise_time"
    return binding


def _nested(spec: AutodesignSpec, res: SearchResult) -> NestedDesign:
    cfg = res.config
    p = spec.params
    nl = nested_loop(
        motorlink_ss(p),
        res.velocity.controller.to_ss(),
        res.position.controller.to_ss(),
        cfg.blocks,
        Gpl=motor_to_link_ss(p),
        link_scale=p.Kr,
    )
    link_m = step_metrics(nl.link) if nl.stable and nl.link is not None else None
    return NestedDesign(cfg, res.velocity, res.position, nl, link_m)


def autodesign(
    spec: AutodesignSpec,
    *,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> AutodesignResult:
    """Search, then check the best design on :func:`check_set`.

    When the torque bound (:func:`flexjoint.autodesign.bounds.torque_bound`)
    shows the rise-time spec impossible under the torque limit, only
    :data:`INFEASIBLE_RUNS` runs look for the closest result.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem (:func:`flexjoint.autodesign.spec.default_autodesign`).
    seed : int
        Seed of the search.
    progress : callable, optional
        Progress lines.

    Returns
    -------
    AutodesignResult

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> r = autodesign(default_autodesign())  # doctest: +SKIP
    """
    say = progress or (lambda _m: None)
    bound = torque_bound(spec)
    max_runs = spec.max_runs
    if not bound.feasible:
        # no controller can meet the rise time under the torque limit: a short search for
        # the closest result only
        max_runs = min(max_runs, INFEASIBLE_RUNS)
        say(f"infeasible by the torque bound: {bound.sentence()}; {max_runs} runs only")
    plants = search_set(spec)
    full = check_set(spec)
    path: list[Any] = []
    start, res, wc, d, found, checked = None, None, None, None, None, full
    t_total = t_wall = 0.0  # CPU seconds (the budget's clock) and wall seconds
    for rnd in range(MAX_ROUNDS):
        left = max_runs - len(path)
        if left <= 0:
            break
        budget = spec.time_budget - t_total
        if budget <= 0:
            break
        res = run_search(spec, plants, seed=seed + rnd, progress=say, start=start,
                         max_runs=left, budget=budget)  # fmt: skip
        base = len(path)
        path.extend(dc_replace(c, index=base + i) for i, c in enumerate(res.path))
        t_total += res.extra["cpu_seconds"]
        t_wall += res.seconds
        if res.velocity is None or res.position is None or res.config is None:
            break
        d = _nested(spec, res)
        say(f"round {rnd}: checking the best design on {len(full)} plants")
        Kv, Kp = d.velocity.controller.to_ss(), d.position.controller.to_ss()
        wc = evaluate_controllers(full, Kv, Kp, d.config.blocks)
        # the robustness engine's search between the corners and the grid joins the check
        found = search_worst_case(spec, Kv, Kp, d.config.blocks, progress=say)
        checked, wc = with_search(full, wc, found)
        viol, binding, worst = objective(spec, wc)
        if viol <= 0.0 or res.best is None or res.best.violation > 0.0:
            break
        extra = _worst_plants(spec, checked, wc)
        say(f"round {rnd}: {binding} missed on the check set; adding {len(extra)} worst plants")
        plants = _join(plants, extra)
        start = res.best.theta
    if res is None or d is None or wc is None:
        empty = SearchResult(tuple(path), None, None, None, None, len(path), t_wall, seed,
                             "no candidate could be synthesised",
                             extra={"cpu_seconds": t_total})  # fmt: skip
        text = "INFEASIBLE: no candidate could be synthesised; " + torque_bound(spec).sentence()
        return AutodesignResult(empty, None, None, math.inf, "synthesis", {}, {}, text)
    res = SearchResult(tuple(path), res.best, res.velocity, res.position, res.config,
                       len(path), t_wall, seed, res.stopped,
                       extra={"cpu_seconds": t_total})  # fmt: skip
    viol, binding, worst = objective(spec, wc)
    try:
        sat = _saturated(spec, d, wc, checked) if wc.stable.all() else {}
    except FlexjointError as exc:
        sat = {"error": str(exc)}
    text = _statement(spec, viol, binding, worst)
    return AutodesignResult(
        res, d, wc, viol, _binding(spec, viol, binding), worst, sat, text, found, checked
    )


def _record(spec: AutodesignSpec, r: AutodesignResult) -> dict[str, Any]:
    s = r.search
    return {
        "format": "flexjoint.autodesign",
        "version": 1,
        "name": spec.name,
        "met": r.met,
        "statement": r.statement,
        "violation": r.violation if math.isfinite(r.violation) else None,
        "binding": r.binding,
        "limits": spec.limits(),
        "worst": {k: {"value": v, "plant": w} for k, (v, w) in r.worst.items()},
        "check_plants": None if r.check is None else len(r.check.labels),
        "torque_bound": dataclasses.asdict(torque_bound(spec)),
        "saturated_rated_step": r.saturated,
        "worst_case_search": None
        if r.worst_case_search is None
        else r.worst_case_search.summary(spec),
        "search": {
            "seed": s.seed,
            "runs": s.runs,
            "stopped": s.stopped,
            "path": [
                {
                    "run": c.index,
                    "theta": c.theta,
                    "gamma_velocity": c.gamma_v,
                    "gamma_position": c.gamma_p,
                    "violation": c.violation if math.isfinite(c.violation) else None,
                    "binding": c.binding,
                    "worst": {k: v[0] for k, v in c.worst.items()},
                    "error": c.error,
                }
                for c in s.path
            ],
        },
    }


def _markdown(spec: AutodesignSpec, r: AutodesignResult) -> str:
    lines = [
        f"# autodesign: {spec.name}",
        "",
        r.statement,
        "",
        "## Worst case on the check set",
        "",
    ]
    lines += ["| spec | limit | worst value | at |", "|---|---|---|---|"]
    for k, lim in spec.limits().items():
        v, w = r.worst.get(k, (math.nan, ""))
        lines.append(f"| {k} | {'>=' if k in MIN_SPECS else '<='} {lim:.4g} | {v:.4g} | {w} |")
    lines += ["", "## Search path", "", "| run | gamma_v | gamma_p | violation | binding | theta |"]
    lines.append("|---|---|---|---|---|---|")
    for c in r.search.path:
        th = ", ".join(f"{k}={v:.4g}" for k, v in c.theta.items())
        lines.append(
            f"| {c.index} | {c.gamma_v:.4g} | {c.gamma_p:.4g} | {c.violation:.4g} | "
            f"{c.binding} | {th} |"
        )
    cpu = r.search.extra.get("cpu_seconds", math.nan)
    lines += ["", f"Search stopped: {r.search.stopped} ({r.search.seconds:.1f} s wall, "
              f"{cpu:.1f} s CPU)."]  # fmt: skip
    if r.saturated:
        lines.append(f"Saturated rated step: {json.dumps(json_ready(r.saturated))}")
    return "\n".join(lines) + "\n"


def write_autodesign(
    spec: AutodesignSpec,
    r: AutodesignResult,
    out_dir: str | Path,
    *,
    figures: bool = False,
    plots: bool = True,
) -> dict[str, Path]:
    """Write the design files (if any design) and ``autodesign.json`` / ``autodesign.md``
    with the report's figures (:mod:`flexjoint.autodesign.report`).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.
    r : AutodesignResult
        Of :func:`autodesign`.
    out_dir : str or Path
        Output directory.
    figures : bool
        Render the design job's figures.
    plots : bool
        Draw the report's figures (``autodesign_*.svg``, linked from ``autodesign.md``).

    Returns
    -------
    dict of str to Path

    Examples
    --------
    >>> r = None  # a run takes tens of seconds; see tests/test_autodesign_job.py
    """
    paths: dict[str, Path] = {}
    if r.design is not None:
        paths.update(write_design(r.design, out_dir, figures=figures))
    rec = json.dumps(json_ready(_record(spec, r)), indent=2, allow_nan=False) + "\n"
    more, svgs = render_report(spec, r, figures=plots)
    md = (_markdown(spec, r) + more).encode()
    # the report and the figures it links: one atomic set
    paths.update(atomic_write_files(out_dir, {"autodesign.json": rec.encode(), "autodesign.md": md,
                                              **svgs}))  # fmt: skip
    return paths

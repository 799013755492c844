"""Search over weight shapes and gains: specs in, the best nested controller found out.

Each synthesis run designs both loops with the design job's
:func:`flexjoint.design.job.design_loop` (mixed-sensitivity synthesis,
independent verification, the study's post-processing) on *reduced* plants,
and every candidate is judged on the full plants (the study's chapter-6 rule:
design on reduced plants, verify on the original ones):

* velocity loop: the rigid plant ``Kt Gs Gf / (J s + J sigma_v)`` with ``J`` the
  motor plus reflected link inertia at a point of the range (``j_frac``: 0 at
  ``Jl,min``, 1 at ``Jl,max``, log-interpolated).  Motor-speed feedback is
  collocated, so a PI-like controller is safe over the range; the synthesis
  plant's pole at ``-sigma_v`` (instead of the physical friction pole at
  ``-0.0666 rad/s``) becomes the controller's zero, which keeps the controller
  from cancelling the slow physical pole (a slow pole of the load response);
  weights: ``WS`` (1.12) with crossover ``omega_v`` and ``a = 1e-4``, ``W1mod``
  (1.27) with ``lambda = omega_v / 10``, ``W2mod = 1/Tp0`` (1.28);
* position loop: the rigid velocity closed loop times ``1/(s + sigma_p)`` (the
  integrator moved off the axis for the same reason); ``W1 = (s + z_lag)(s +
  omega_p) / (Sp0 (s + sigma_p)(s + p_lag))``: ``|WS^-1|`` rises to ``Sp0``
  (1.11) at ``omega_p``, with a lag pair whose pole ``p_lag = a z_lag omega_p /
  Sp0`` follows from the ramp spec ``a = S*(0) = e_r / R0`` (docs/method.md#specs)
  scaled by ``a_scale``; ``W2mod = 1/Tp0`` on ``T``; ``1/kmax`` on ``K S`` (the
  controller's high-frequency gain, i.e. noise and torque).

The gains ``Kc_v``, ``Kc_p`` multiply the post-processed controllers.  The
objective is the worst normalised spec violation ``max (value - limit) /
limit`` over the search plant set (:mod:`flexjoint.autodesign.evaluate`).  The
method: from the start derived from the specs, a rule step on the binding spec
(the H-infinity shaping rules: overshoot -> a lower lag zero, link overshoot or
torque -> a lower bandwidth, rise time -> a higher one, load recovery -> a
faster velocity zero, ...) while it improves, otherwise a seeded random step in
log-parameters around the best candidate; deterministic for a given seed.
Every candidate is recorded.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks, nested_loop, velocity_loop
from ..design.job import LoopDesign, design_loop
from ..design.schema import DesignConfig, LoopSpec, PostProcessing
from ..errors import FlexjointError
from ..lti import minreal_ss, zpk
from ..models import motorlink_ss
from ..shaping.specs import Specs, constraints
from ..shaping.weights import ws_weight
from .evaluate import PlantSet, WorstCase, evaluate_controllers
from .spec import MIN_SPECS, AutodesignSpec

__all__ = [
    "PARAMS",
    "Candidate",
    "SearchResult",
    "objective",
    "relative_violation",
    "run_search",
    "synthesize",
]

#: Free parameters and their bounds (rad/s, or -- for gains and fractions).
PARAMS: dict[str, tuple[float, float]] = {
    "j_frac": (0.0, 1.0),
    "sigma_v": (2.0, 80.0),
    "omega_v": (20.0, 400.0),
    "kc_v": (0.3, 5.0),
    "sigma_p": (0.5, 20.0),
    "omega_p": (1.0, 60.0),
    "z_lag": (0.002, 3.0),
    "a_scale": (0.05, 1.0),
    "kmax": (3.0, 300.0),
    "kc_p": (0.2, 5.0),
}
#: Metrics of :class:`WorstCase` each spec is judged on.
METRIC_OF = {
    "overshoot": "overshoot",
    "rise_time": "rise_time",
    "ramp_error": "ramp_error_unit",
    "link_overshoot": "link_overshoot",
    "load_recovery": "load_recovery",
    "load_peak_motor": "load_peak_motor",
    "peak_torque": "peak_torque_unit",
    "velocity_phase_margin": "velocity_pm",
    "velocity_gain_margin": "velocity_gm_db",
    "velocity_noise_gain": "noise_velocity",
    "position_phase_margin": "position_pm",
    "position_gain_margin": "position_gm_db",
    "position_noise_gain": "noise_position",
}
#: The rule step on the binding spec: parameter -> factor.
RULES: dict[str, dict[str, float]] = {
    "overshoot": {"z_lag": 0.6},
    "link_overshoot": {"omega_p": 0.85, "z_lag": 0.8},
    "rise_time": {"omega_p": 1.06, "kc_p": 1.03},
    "peak_torque": {"omega_p": 0.8, "kmax": 0.7},
    "load_recovery": {"sigma_v": 1.3, "z_lag": 1.2},
    "load_peak_motor": {"omega_v": 1.2},
    "ramp_error": {"a_scale": 0.6},
    "velocity_phase_margin": {"omega_v": 0.85, "kc_v": 0.9},
    "velocity_gain_margin": {"omega_v": 0.85, "kc_v": 0.9},
    "velocity_noise_gain": {"omega_v": 0.85},
    "position_phase_margin": {"omega_p": 0.9, "z_lag": 0.8},
    "position_gain_margin": {"omega_p": 0.9},
    "position_noise_gain": {"kmax": 0.7},
    "stability": {"kc_v": 0.8, "omega_p": 0.8},
    "synthesis": {"omega_p": 0.9, "kmax": 1.2},
}


@dataclass(frozen=True)
class Candidate:
    """One synthesis run of the search and its worst-case metrics."""

    index: int
    theta: dict[str, float]
    gamma_v: float
    gamma_p: float
    worst: dict[str, tuple[float, str]]
    violation: float
    binding: str
    error: str = ""
    move: str = ""


@dataclass(frozen=True)
class SearchResult:
    """The path of the search and its best design (``None`` if every run failed)."""

    path: tuple[Candidate, ...]
    best: Candidate | None
    velocity: LoopDesign | None
    position: LoopDesign | None
    config: DesignConfig | None
    runs: int
    seconds: float
    seed: int
    stopped: str
    extra: dict[str, Any] = field(default_factory=dict)


def start_point(spec: AutodesignSpec) -> dict[str, float]:
    """The starting shapes, derived from the specs (docs/method.md#specs).

    ``omega_p = 2 omega_c`` (the crossover of the rise-time and overshoot
    constraints, (1.11) and section "specs"), ``z_lag = overshoot x omega_p``
    (a lag pair's zero contributes an overshoot of about ``z_lag / omega_c``),
    the velocity loop ten times faster, its zero at ``omega_v / 5``.

    Parameters
    ----------
    spec : AutodesignSpec
        The problem.

    Returns
    -------
    dict

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> round(start_point(default_autodesign())["omega_p"], 2)  # 2 x omega_c of (1.11)
    10.85
    """
    tr = spec.rise_time_max or 0.2
    ov = spec.overshoot_max or 0.01
    wc = constraints(Specs(max(ov, 1e-4), tr, 3 * tr)).omega_c
    wp = 2.0 * wc
    return _clip(
        {
            "j_frac": 1.0,
            "sigma_v": 20.0,
            "omega_v": 10.0 * wp,
            "kc_v": 1.0,
            "sigma_p": 2.0,
            "omega_p": wp,
            "z_lag": ov * wp,
            "a_scale": 0.5,
            "kmax": 30.0,
            "kc_p": 1.0,
        }
    )


def synthesize(
    spec: AutodesignSpec, theta: dict[str, float], solver: str = "central"
) -> tuple[LoopDesign, LoopDesign, DesignConfig]:
    """Both loops for the shape parameters ``theta`` (module docstring).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem (specs give ``Sp0``, ``Tp0``, ``a``).
    theta : dict
        Values of :data:`PARAMS`.
    solver : str
        Synthesis solver.

    Returns
    -------
    velocity, position : LoopDesign
    config : DesignConfig
        The loops' weights as a design config (what the output files record).

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> s = default_autodesign()
    >>> v, p, cfg = synthesize(s, start_point(s))  # doctest: +SKIP
    """
    p = spec.params
    blocks = LoopBlocks(Kt=spec.kt)
    Gp = motorlink_ss(p)
    tr = spec.rise_time_max or 0.2
    ov = spec.overshoot_max or 0.01
    j0, j1 = p.Jm + spec.jl_min / p.Kr**2, p.Jm + spec.jl_max / p.Kr**2
    J = j0 * (j1 / j0) ** theta["j_frac"]
    Gr = control.ss(zpk(blocks.loop_gain / J, [], [-theta["sigma_v"]]))
    cv = constraints(Specs(0.05, tr / 4, tr))
    a_v, wv = 1e-4, theta["omega_v"]
    Wv = ws_weight(a_v, a_v * wv**2 / cv.Sp0, cv.Sp0)
    vs = LoopSpec(
        W1=Wv,
        lam=wv / 10.0,
        W2=1.0 / cv.Tp0,
        post=PostProcessing(integrator=True, fast_pole=800.0, kc=theta["kc_v"]),
    )
    cfg = DesignConfig(p, blocks, vs, vs, solver=solver, relax=1.02, name=spec.name)
    v = design_loop("velocity", Gr, lambda K: (velocity_loop(Gp, K.to_ss(), blocks), None), vs, cfg)
    Kv = v.controller.to_ss()
    Trig = minreal_ss(control.feedback(control.series(control.ss(Kv), Gr), 1))
    Gpos = control.series(Trig, control.ss(zpk(1.0, [], [-theta["sigma_p"]])))
    ramp = spec.ramp_error_max if spec.ramp_error_max is not None else 1e-2
    cp = constraints(Specs(ov, tr, 3 * tr, ramp_error=ramp, R0=spec.ramp_speed))
    a_p = (cp.S0_bound if cp.S0_bound is not None else 1e-2) * theta["a_scale"]
    zl, wp = theta["z_lag"], theta["omega_p"]
    Wp = zpk(1.0 / cp.Sp0, [-zl, -wp], [-theta["sigma_p"], -a_p * zl * wp / cp.Sp0])
    ps = LoopSpec(
        W1=Wp,
        lam=1.0,
        W2=1.0 / cp.Tp0,
        W3=1.0 / theta["kmax"],
        post=PostProcessing(cancel_rtol=1e-4, kc=theta["kc_p"]),
    )
    cfg = DesignConfig(p, blocks, vs, ps, solver=solver, relax=1.02, name=spec.name)
    pos = design_loop(
        "position",
        Gpos,
        lambda K: (nested_loop(Gp, Kv, K.to_ss(), blocks).position, None),
        ps,
        cfg,
    )
    return v, pos, cfg


def objective(
    spec: AutodesignSpec, wc: WorstCase
) -> tuple[float, str, dict[str, tuple[float, str]]]:
    """Worst normalised violation, the binding spec and the worst value per spec.

    Parameters
    ----------
    spec : AutodesignSpec
        The limits (the torque on the rated step: ``peak_torque_unit x amplitude``).
    wc : WorstCase
        Metrics of :func:`flexjoint.autodesign.evaluate.evaluate_controllers`.

    Returns
    -------
    violation : float
        ``max (value - limit) / limit``; ``<= 0``: every spec met on the set.
    binding : str
        The spec with the largest violation.
    worst : dict
        ``spec -> (worst value, plant)``.

    Examples
    --------
    >>> import numpy as np
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> a = np.array([0.1])
    >>> z = 0 * a
    >>> wc = WorstCase(("p",), np.array([True]), -a, z, a, z, a, z, 1e-4 + z, z, 0.5 + z)
    >>> v, binding, _ = objective(default_autodesign(), wc)
    >>> binding, round(v, 3)  # rise time 0.1 s against 0.2 s: the first of the closest
    ('rise_time', -0.5)
    """
    worst: dict[str, tuple[float, str]] = {}
    best_v, binding = -math.inf, ""
    for name, lim in spec.limits().items():
        if getattr(wc, METRIC_OF[name]) is None:
            worst[name] = (math.nan, "")  # not computed (no stable plant)
            continue
        val, where = wc.worst(METRIC_OF[name], lowest=name in MIN_SPECS)
        if name == "peak_torque":
            val *= spec.step_amplitude
        if name == "ramp_error":
            val *= spec.ramp_speed
        worst[name] = (val, where)
        v = relative_violation(name, val, lim)
        if v > best_v:
            best_v, binding = v, name
    if not wc.stable.all():
        best_v, binding = max(best_v, 1e3 + float(wc.slowest_pole.max())), "stability"
    return float(best_v), binding, worst


def relative_violation(name: str, value: float, limit: float) -> float:
    """``(value - limit) / limit`` for a ceiling, ``(limit - value) / limit`` for a floor
    (:data:`flexjoint.autodesign.spec.MIN_SPECS`); ``> 0``: missed; ``1e3`` if not finite.

    Parameters
    ----------
    name : str
        The spec (a key of ``AutodesignSpec.limits``).
    value, limit : float
        Worst value and limit.

    Returns
    -------
    float

    Examples
    --------
    >>> relative_violation("overshoot", 0.75, 0.5), relative_violation(
    ...     "position_phase_margin", 30.0, 40.0)
    (0.5, 0.25)
    """
    floor = name in MIN_SPECS
    if floor and value == math.inf:
        return -1.0  # no crossover: no margin to lose
    if not math.isfinite(value):
        return 1e3
    return (limit - value) / limit if floor else (value - limit) / limit


def _violated(spec: AutodesignSpec, c: Candidate) -> list[str]:
    """The specs ``c`` misses (with a rule), worst first; ``stability``/``synthesis`` alone."""
    if c.binding in ("stability", "synthesis"):
        return [c.binding]
    lim = spec.limits()
    v = {n: relative_violation(n, x, lim[n]) for n, (x, _w) in c.worst.items() if n in lim}
    return [n for n in sorted(v, key=lambda n: -v[n]) if v[n] > 0 and n in RULES]


def _clip(theta: dict[str, float]) -> dict[str, float]:
    return {k: float(min(max(v, PARAMS[k][0]), PARAMS[k][1])) for k, v in theta.items()}


def _random_step(
    theta: dict[str, float], rng: np.random.Generator, step: float
) -> dict[str, float]:
    out = {}
    for k in sorted(theta):
        if k == "j_frac":
            out[k] = theta[k] + 0.2 * step * rng.standard_normal()
        else:
            out[k] = theta[k] * math.exp(step * rng.standard_normal())
    return _clip(out)


def run_search(
    spec: AutodesignSpec,
    plants: PlantSet,
    *,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    solver: str = "central",
    start: dict[str, float] | None = None,
    max_runs: int | None = None,
    budget: float | None = None,
) -> SearchResult:
    """Rule steps on the binding spec, seeded random steps otherwise (module docstring).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem (its ``max_runs`` and ``time_budget`` bound the search).
    plants : PlantSet
        The search set.
    seed : int
        Seed of the random steps.
    progress : callable, optional
        Called with one line per candidate.
    solver : str
        Synthesis solver.
    start : dict, optional
        Starting point (default :func:`start_point`).
    max_runs : int, optional
        Overrides ``spec.max_runs``.
    budget : float, optional
        Overrides ``spec.time_budget`` (CPU seconds of this process).

    Returns
    -------
    SearchResult

    Examples
    --------
    >>> from flexjoint.autodesign.spec import default_autodesign
    >>> res = run_search(default_autodesign(), None)  # doctest: +SKIP
    """
    say = progress or (lambda _m: None)
    rng = np.random.default_rng(seed)
    t0, c0 = time.perf_counter(), time.process_time()
    runs = spec.max_runs if max_runs is None else max_runs
    budget = spec.time_budget if budget is None else budget
    theta = _clip(dict(start) if start is not None else start_point(spec))
    best: Candidate | None = None
    best_loops: tuple[Any, Any, Any] = (None, None, None)
    path: list[Candidate] = []
    step, move = 0.3, "start"
    tried: set[str] = set()
    stopped = f"{runs} synthesis runs used"
    blocks = LoopBlocks(Kt=spec.kt)
    for k in range(runs):
        # CPU time of this process, not wall time: on a loaded machine a wall-clock budget
        # would cut the search at a load-dependent run (and change the result)
        if k and time.process_time() - c0 > budget:
            stopped = f"time budget {budget:.3g} CPU s used after {k} runs"
            break
        todo = [] if best is None else [n for n in _violated(spec, best) if n not in tried]
        if k == 0:
            trial = theta
        elif todo:
            rule = RULES[todo[0]]
            tried.add(todo[0])
            trial = _clip({n: v * rule.get(n, 1.0) for n, v in best.theta.items()})
            move = f"rule on {todo[0]}: " + ", ".join(f"{n} x{f:g}" for n, f in rule.items())
        else:
            trial = _random_step(best.theta if best is not None else theta, rng, step)
            move = f"random step (scale {step:.3g})"
        try:
            v, pos, cfg = synthesize(spec, trial, solver)
            wc = evaluate_controllers(
                plants, v.controller.to_ss(), pos.controller.to_ss(), blocks, ramp_speed=1.0
            )
            viol, binding, worst = objective(spec, wc)
            c = Candidate(
                k, trial, v.synthesis.gamma, pos.synthesis.gamma, worst, viol, binding, move=move
            )
        except (FlexjointError, np.linalg.LinAlgError) as exc:
            # LinAlgError: a numerical failure inside a solver (reported, not hidden)
            v = pos = cfg = None
            c = Candidate(
                k, trial, math.nan, math.nan, {}, math.inf, "synthesis",
                f"{type(exc).__name__}: {exc}"[:300], move,
            )  # fmt: skip
        path.append(c)
        say(
            f"run {k}: violation {c.violation:.4g} (binding: {c.binding}; {move})"
            + (f" [{c.error[:80]}]" if c.error else "")
        )
        if best is None or c.violation < best.violation:
            best, best_loops = c, (v, pos, cfg)
            tried = set()
        elif move.startswith("random"):
            step = max(0.05, step * 0.7)
        if best.violation <= 0.0:
            stopped = f"every spec met on the search set after {k + 1} runs"
            break
    return SearchResult(
        path=tuple(path),
        best=best if best is not None and math.isfinite(best.violation) else None,
        velocity=best_loops[0],
        position=best_loops[1],
        config=best_loops[2],
        runs=len(path),
        seconds=time.perf_counter() - t0,
        seed=seed,
        stopped=stopped,
        extra={"cpu_seconds": time.process_time() - c0},
    )

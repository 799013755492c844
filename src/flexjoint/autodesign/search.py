"""Search over weight shapes and gains: specs in, the best nested controller found out.

Starting weights come from the specs (docs/method.md#specs, #weights):
``Sp0``, ``Tp0`` from the overshoot, ``a = S*(0)`` from the ramp error, the
Butterworth ``WS`` (1.12) with its free ``omega1``, ``W1mod`` (1.27) with its
``lambda``, ``W2mod = 1/Tp0`` (1.28).  Each synthesis run designs both loops
with the design job's :func:`flexjoint.design.job.design_loop` (synthesis,
verification, post-processing).  The free parameters are

* ``sigma_v``, ``sigma_p``: the synthesis plant of each loop has its slowest
  pole (velocity: the friction pole, ``-0.0666 rad/s`` on the COMAU axis;
  position: the integrator) moved to ``-sigma``. A mixed-sensitivity
  controller cancels the stable poles of the plant it is designed on; this
  keeps it from cancelling a slow physical pole (which would stay a slow
  closed-loop pole of the load-disturbance response) -- the controllers are
  always judged on the true plants;
* ``lambda_v``, ``lambda_p`` (1.27), ``omega1_p`` (1.12), and the gains
  ``Kc_v``, ``Kc_p``.

The objective is the worst normalised spec violation ``max (value - limit) /
limit`` over the search plant set (:mod:`flexjoint.autodesign.evaluate`); the
method is a seeded (1+1) random search in log-parameters with step halving,
deterministic for a given seed.  Every candidate is recorded.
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
from ..lti import Zpk, minreal_ss, zpk
from ..models import motorlink_ss
from ..shaping.specs import Specs, constraints
from ..shaping.weights import ws_weight
from .evaluate import PlantSet, WorstCase, evaluate_controllers
from .spec import AutodesignSpec

__all__ = ["Candidate", "SearchResult", "PARAMS", "objective", "run_search", "synthesize"]

#: Free parameters and their bounds (rad/s, or -- for gains).
PARAMS: dict[str, tuple[float, float]] = {
    "sigma_v": (0.5, 50.0),
    "lambda_v": (0.1, 20.0),
    "kc_v": (0.3, 10.0),
    "omega1_p": (1e-3, 0.05),
    "lambda_p": (0.1, 20.0),
    "sigma_p": (0.2, 20.0),
    "kc_p": (0.1, 5.0),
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
}
#: Velocity-loop target: this much faster than the position rise time.
VELOCITY_SPEEDUP = 3.0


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


def _shift_slowest(G: control.LTI, sigma: float) -> control.StateSpace:
    """``G`` with its slowest pole moved to ``-sigma`` (zeros and gain kept)."""
    z = Zpk.from_lti(G)
    poles = np.array(z.poles, dtype=complex)
    i = int(np.argmin(np.abs(poles)))
    poles[i] = -sigma
    return Zpk(z.gain, z.zeros, poles).to_ss()


def _start(spec: AutodesignSpec) -> dict[str, float]:
    """The starting point: shapes derived from the specs (docs/method.md#specs)."""
    tr = spec.rise_time_max or 0.2
    cp = constraints(Specs(spec.overshoot_max or 0.01, tr, 3 * tr))
    wc = cp.omega_c
    return {
        "sigma_v": 5.0,
        "lambda_v": 2.0,
        "kc_v": 1.2,
        "omega1_p": 5e-3,
        "lambda_p": max(0.1, min(20.0, wc / 2.0)),
        "sigma_p": 2.0,
        "kc_p": 1.0,
    }


def synthesize(
    spec: AutodesignSpec, theta: dict[str, float], solver: str = "central"
) -> tuple[LoopDesign, LoopDesign, DesignConfig]:
    """Both loops for the shape parameters ``theta`` on the nominal plant.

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
    >>> v, p, cfg = synthesize(s, _start(s))  # doctest: +SKIP
    """
    p = spec.params
    blocks = LoopBlocks(Kt=spec.kt)
    Gp = motorlink_ss(p)
    tr = spec.rise_time_max or 0.2
    ov = spec.overshoot_max or 0.01
    cv = constraints(Specs(max(ov, 0.05), tr / VELOCITY_SPEEDUP, tr))
    a_v = 1e-4
    Wv = ws_weight(a_v, 3e-4, cv.Sp0)
    Gsv = minreal_ss(control.ss(_shift_slowest(Gp, theta["sigma_v"])) * blocks.loop_gain)
    vs = LoopSpec(
        W1=Wv,
        lam=theta["lambda_v"],
        W2=1.0 / cv.Tp0,
        post=PostProcessing(integrator=True, fast_pole=800.0, kc=theta["kc_v"]),
    )
    cfg = DesignConfig(p, blocks, vs, vs, solver=solver, relax=1.02, name=spec.name)
    v = design_loop(
        "velocity", Gsv, lambda K: (velocity_loop(Gp, K.to_ss(), blocks), None), vs, cfg
    )
    Tv = minreal_ss(v.loop.T)
    Gpos = control.series(Tv, control.ss(zpk(1.0, [], [-theta["sigma_p"]])))
    ramp = spec.ramp_error_max if spec.ramp_error_max is not None else 1e-3
    cp = constraints(Specs(ov, tr, 3 * tr, ramp_error=ramp, R0=spec.ramp_speed))
    a_p = cp.S0_bound if cp.S0_bound is not None else 1e-3
    Wp = ws_weight(a_p, theta["omega1_p"], cp.Sp0)
    ps = LoopSpec(
        W1=Wp,
        lam=theta["lambda_p"],
        W2=1.0 / cp.Tp0,
        post=PostProcessing(cancel_rtol=1e-4, fast_pole=900.0, kc=theta["kc_p"]),
    )
    Kv = v.controller.to_ss()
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
        val, where = wc.worst(METRIC_OF[name])
        if name == "peak_torque":
            val *= spec.step_amplitude
        if name == "ramp_error":
            val *= spec.ramp_speed
        worst[name] = (val, where)
        v = (val - lim) / lim if math.isfinite(val) else 1e3
        if v > best_v:
            best_v, binding = v, name
    if not wc.stable.all():
        best_v, binding = max(best_v, 1e3 + float(wc.slowest_pole.max())), "stability"
    return float(best_v), binding, worst


def _clip(theta: dict[str, float]) -> dict[str, float]:
    return {k: float(min(max(v, PARAMS[k][0]), PARAMS[k][1])) for k, v in theta.items()}


def run_search(
    spec: AutodesignSpec,
    plants: PlantSet,
    *,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    solver: str = "central",
) -> SearchResult:
    """Seeded (1+1) random search over :data:`PARAMS` (module docstring).

    Parameters
    ----------
    spec : AutodesignSpec
        The problem (its ``max_runs`` and ``time_budget`` bound the search).
    plants : PlantSet
        The search set.
    seed : int
        Seed of the perturbations.
    progress : callable, optional
        Called with one line per candidate.
    solver : str
        Synthesis solver.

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
    t0 = time.perf_counter()
    theta = _clip(_start(spec))
    best: Candidate | None = None
    best_loops: tuple[Any, Any, Any] = (None, None, None)
    path: list[Candidate] = []
    step = 0.5
    stopped = f"max_runs = {spec.max_runs} synthesis runs used"
    blocks = LoopBlocks(Kt=spec.kt)
    for k in range(spec.max_runs):
        if k and time.perf_counter() - t0 > spec.time_budget:
            stopped = f"time budget {spec.time_budget:g} s used after {k} runs"
            break
        base = theta if best is None else best.theta
        if k == 0:
            trial = theta
        else:
            trial = _clip({n: v * math.exp(step * rng.standard_normal()) for n, v in base.items()})
        try:
            v, pos, cfg = synthesize(spec, trial, solver)
            wc = evaluate_controllers(
                plants, v.controller.to_ss(), pos.controller.to_ss(), blocks,
                ramp_speed=1.0,
            )  # fmt: skip
            viol, binding, worst = objective(spec, wc)
            c = Candidate(k, trial, v.synthesis.gamma, pos.synthesis.gamma, worst, viol, binding)
        except FlexjointError as exc:
            v = pos = cfg = None
            c = Candidate(k, trial, math.nan, math.nan, {}, math.inf, "synthesis", str(exc)[:300])
        path.append(c)
        say(
            f"run {k}: violation {c.violation:.4g} (binding: {c.binding})"
            + (f" [{c.error[:80]}]" if c.error else "")
        )
        if best is None or c.violation < best.violation:
            best, best_loops = c, (v, pos, cfg)
        else:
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
    )

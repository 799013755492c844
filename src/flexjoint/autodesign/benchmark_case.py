"""Automatic design for the four-mass robot-axis benchmark (docs/robot-benchmark.md).

The benchmark is a regulator problem on one measured signal (the motor angle),
so the design is one discrete controller ``e = -qm -> u`` rather than the
nested loops of the motor-link joint.  Its requirements are the specs
(:func:`benchmark_specs`): the settling times ``Ts1..Ts4`` below 3 s (nominal
model, model set 1) and 4 s (set 2), the torque noise below 5 N m, stability of
every model of both sets and of the nominal model with the loop gain x 2.5 and
the delay x 4, all under the +-20 N m saturation.

The controller structure is H-infinity loop shaping with a PID-shaped weight
(:mod:`flexjoint.robot_benchmark.hinf_design`), but every shape parameter is
*derived* from the plant and the specs and then searched, never hand-chosen:

* ``wc`` -- the crossover: half the lowest resonance of the linear model at the
  low (small-deflection) stiffness, where the rigid-body gain ``1/(J s^2)``
  crosses with the derivative gain ``KD = J wc``;
* ``zd_ratio`` -- the PD zero ``KP/KD = zd_ratio wc`` (0.5: a phase lead of
  about 63 degrees at crossover);
* ``zi`` -- the integral zero ``KI/KP``: the integral mode must shrink the
  error from the peak of a load step to the settling band within the settling
  time, ``zi = ln(peak / band) / Ts_max`` with ``peak/band = 100``;
* ``k1_factor`` -- the design stiffness: the geometric middle of ``k1_low`` and
  ``k1`` (``sqrt(1/6)``), since the spring moves between the two;
* ``damping_factor`` -- the design model's dampings ``d1..d3`` raised until its
  lightest mode has a damping ratio of 0.7, so the central controller does not
  place poles on lightly damped anti-resonances that move across the models.

Every candidate is synthesised with :func:`flexjoint.synthesis.hinfsyn`, its
four-block norm re-measured on the state-space closed loop
(:func:`flexjoint.synthesis.verify.closed_loop`, :func:`flexjoint.lti.hinf_norm`)
and its internal stability read from that closed loop's poles; it is then judged
in stages: the linearised sampled loops of all 23 benchmark plants (both
stiffnesses, fast), then the benchmark scorer on the nominal model, then the
scorer on the nominal model and both sets.  A rule step acts on the binding
requirement, a seeded random step otherwise (deterministic for a seed).  The
search stops at the first design meeting every requirement (or after
``max_runs`` synthesis runs); optional polish runs then take coordinate steps
that are kept only if every requirement stays met and the benchmark total
drops.  The result is the benchmark scorer's verdict.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..discrete.discretise import DiscretisationWarning, discretize
from ..errors import FlexjointError, InputError, check_range
from ..fileio import atomic_write_files, json_ready
from ..lti import hinf_norm
from ..models import fourmass_linear, load_parameter_set
from ..robot_benchmark.hinf_design import PID_GAINS, loop_shaping_plant, shaping_weight
from ..robot_benchmark.model import TORQUE_LIMIT, model_from_multipliers, nominal_model
from ..robot_benchmark.scenario import SAMPLE_TIME
from ..robot_benchmark.scoring import REQUIREMENTS, BenchmarkResult, load_model_sets, run_benchmark
from ..robot_benchmark.simulate import closed_loop_discrete
from ..synthesis import hinfsyn
from ..synthesis.verify import closed_loop, stability_verdict

__all__ = [
    "BENCHMARK_PARAMS",
    "BenchmarkAutoResult",
    "BenchmarkCandidate",
    "BenchmarkSpecs",
    "autodesign_benchmark",
    "benchmark_specs",
    "benchmark_start_point",
    "linear_screen",
    "requirement_violation",
    "synthesize_benchmark",
    "write_benchmark_autodesign",
]

#: Free parameters of the search and their bounds (rad/s, or -- for ratios and factors).
BENCHMARK_PARAMS: dict[str, tuple[float, float]] = {
    "wc": (3.0, 80.0),
    "zd_ratio": (0.05, 2.0),
    "zi": (0.05, 20.0),
    "k1_factor": (1.0 / 6.0, 1.0),
    "damping_factor": (1.0, 100.0),
}
#: Rule steps on the binding requirement: parameter -> factor.
BENCHMARK_RULES: dict[str, dict[str, float]] = {
    "settling": {"zi": 1.4, "wc": 1.08},
    "torque_noise": {"wc": 0.85},
    "stability": {"damping_factor": 1.5, "wc": 0.9},
    "synthesis": {"damping_factor": 1.3},
}
#: Coordinate steps after the first design meeting every requirement (kept if the total drops).
POLISH_MOVES: tuple[tuple[str, float], ...] = (
    ("wc", 1.15), ("zi", 1.3), ("damping_factor", 1.5), ("zd_ratio", 0.8),
    ("wc", 1 / 1.15), ("zi", 1 / 1.3), ("damping_factor", 1 / 1.5), ("zd_ratio", 1.25),
)  # fmt: skip
#: Design delay: the loop delay plus half a sample of the zero-order hold [s].
DESIGN_DELAY = 0.5e-3 + 0.5 * SAMPLE_TIME
#: Damping ratio the design model's lightest mode is raised to (module docstring).
DESIGN_DAMPING_RATIO = 0.7
#: Error reduction the integral mode needs within the settling time (peak / band).
PEAK_TO_BAND = 100.0
#: Violation of an unstable loop: this plus the largest closed-loop pole modulus.
UNSTABLE = 1e3


@dataclass(frozen=True)
class BenchmarkSpecs:
    """The benchmark's requirements as autodesign specs (:func:`benchmark_specs`).

    Parameters
    ----------
    settling_time_max : dict
        ``group -> Ts_max`` [s] for ``nominal``, ``set1``, ``set2``.
    settling_band : dict
        ``group -> band`` [mm] of the settling times.
    torque_noise_max : float
        Peak-to-peak torque noise ceiling [N m].
    torque_limit : float
        Saturation of the torque [N m] (the simulation applies it).
    max_runs : int
        Synthesis runs of the search.
    seed : int
        Noise seed of the benchmark scenario.
    """

    settling_time_max: dict[str, float]
    settling_band: dict[str, float]
    torque_noise_max: float
    torque_limit: float = TORQUE_LIMIT
    max_runs: int = 12
    seed: int = 0


def benchmark_specs(max_runs: int = 12, seed: int = 0) -> BenchmarkSpecs:
    """The benchmark's requirements (:data:`flexjoint.robot_benchmark.scoring.REQUIREMENTS`).

    Parameters
    ----------
    max_runs : int
        Synthesis runs of the search, in [1, 200].
    seed : int
        Noise seed of the scenario (>= 0).

    Returns
    -------
    BenchmarkSpecs

    Examples
    --------
    >>> s = benchmark_specs()
    >>> s.settling_time_max, s.torque_noise_max, s.torque_limit
    ({'nominal': 3.0, 'set1': 3.0, 'set2': 4.0}, 5.0, 20.0)
    >>> benchmark_specs(max_runs=0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: max_runs: must be an integer in [1, 200], got 0
    """
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or not 1 <= max_runs <= 200:
        raise InputError("max_runs", f"must be an integer in [1, 200], got {max_runs!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", f"must be an integer >= 0, got {seed!r}")
    noise = {v[2] for v in REQUIREMENTS.values()}
    return BenchmarkSpecs(
        settling_time_max={g: float(v[1]) for g, v in REQUIREMENTS.items()},
        settling_band={g: float(v[0]) for g, v in REQUIREMENTS.items()},
        torque_noise_max=float(min(noise)),
        max_runs=max_runs,
        seed=seed,
    )


def _design_params(damping_factor: float) -> Any:
    p = load_parameter_set("benchmark_nominal")
    f = damping_factor
    return p, p.replace(d1=p.d1 * f, d2=p.d2 * f, d3=p.d3 * f)


def _min_damping(k1_factor: float, damping_factor: float) -> float:
    p, pd = _design_params(damping_factor)
    ev = np.linalg.eigvals(fourmass_linear(pd, k1=p.k1 * k1_factor).A)
    ev = ev[np.abs(ev) > 1e-6]
    return float(np.min(-ev.real / np.abs(ev)))


def benchmark_start_point(specs: BenchmarkSpecs) -> dict[str, float]:
    """The starting shape derived from the plant and the specs (module docstring).

    Parameters
    ----------
    specs : BenchmarkSpecs
        The requirements (the nominal settling time gives ``zi``).

    Returns
    -------
    dict
        Values of :data:`BENCHMARK_PARAMS`.

    Examples
    --------
    >>> th = benchmark_start_point(benchmark_specs())
    >>> round(th["wc"], 1), round(th["zi"], 2), round(th["k1_factor"], 3)
    (27.7, 1.54, 0.408)
    """
    p = load_parameter_set("benchmark_nominal")
    ev = np.linalg.eigvals(fourmass_linear(p, k1=p.k1_low).A)
    w_res = float(np.min(np.abs(ev[np.abs(ev.imag) > 1e-6])))
    kf = math.sqrt(p.k1_low / p.k1)
    damping = 1.0
    while damping < BENCHMARK_PARAMS["damping_factor"][1] and (
        _min_damping(kf, damping) < DESIGN_DAMPING_RATIO
    ):
        damping *= 1.25
    return _clip(
        {
            "wc": 0.5 * w_res,
            "zd_ratio": 0.5,
            "zi": math.log(PEAK_TO_BAND) / specs.settling_time_max["nominal"],
            "k1_factor": kf,
            "damping_factor": damping,
        }
    )


def _clip(theta: dict[str, float]) -> dict[str, float]:
    return {
        k: float(min(max(v, BENCHMARK_PARAMS[k][0]), BENCHMARK_PARAMS[k][1]))
        for k, v in theta.items()
    }


@dataclass(frozen=True)
class BenchmarkCandidate:
    """One synthesis run: the shape, the verified norm and the benchmark verdict.

    ``gamma`` is the synthesis' verified norm, ``gamma_check`` the four-block
    norm re-measured here; ``violation`` the worst normalised requirement miss
    (``<= 0``: every requirement met), ``binding`` the requirement behind it,
    ``stage`` how far the candidate got (``synthesis``, ``linear``,
    ``nominal``, ``full``), ``total`` the benchmark total when every requirement
    is met.
    """

    index: int
    theta: dict[str, float]
    gamma: float
    gamma_check: float
    violation: float
    binding: str
    stage: str
    total: float | None = None
    move: str = ""
    error: str = ""
    controller: control.StateSpace | None = field(default=None, repr=False, compare=False)
    result: BenchmarkResult | None = field(default=None, repr=False, compare=False)


def synthesize_benchmark(theta: dict[str, float]) -> tuple[control.StateSpace, float, float]:
    """The discrete controller for the shape ``theta``, with its norm re-measured.

    ``W1 = KP + KI/(s + eps) + KD s/(tau s + 1)`` with ``KD = J wc`` (``J`` the
    four inertias), ``KP = zd_ratio wc KD``, ``KI = zi KP``; the design plant is
    the linear model at ``k1_factor k1`` with dampings x ``damping_factor`` and
    a second-order Padé delay of :data:`DESIGN_DELAY`; the four-block problem is
    solved by :func:`hinfsyn` (``"central"``), the controller ``-W1 K_inf``
    discretised by Tustin at ``1/Ts``.

    Parameters
    ----------
    theta : dict
        Values of :data:`BENCHMARK_PARAMS` (each checked against its bounds).

    Returns
    -------
    controller : control.StateSpace
        Discrete, ``e -> u``, ``dt = 0.5 ms``.
    gamma : float
        The synthesis' verified four-block norm.
    gamma_check : float
        The same norm re-measured here on the state-space closed loop.

    Raises
    ------
    FlexjointError
        If the closed loop is not internally stable or the re-measured norm
        exceeds ``gamma`` by more than 1e-4 relative.

    Examples
    --------
    >>> K, g, g2 = synthesize_benchmark(benchmark_start_point(benchmark_specs()))
    >>> K.dt, bool(abs(g2 - g) <= 1e-4 * g)
    (0.0005, True)
    """
    for k, (lo, hi) in BENCHMARK_PARAMS.items():
        if k not in theta:
            raise InputError(f"theta.{k}", "missing")
        check_range(f"theta.{k}", theta[k], lo, hi)
    p, pd = _design_params(theta["damping_factor"])
    J = p.Jm + p.J1 + p.J2 + p.J3
    kd = J * theta["wc"]
    kp = theta["zd_ratio"] * theta["wc"] * kd
    ki = theta["zi"] * kp
    g = PID_GAINS
    W1 = shaping_weight(1.0, 1e-3, (kp / g["KP"], ki / g["KI"], kd / g["KD"]))
    G = fourmass_linear(pd, k1=p.k1 * theta["k1_factor"])[0, 0]
    num, den = control.pade(DESIGN_DELAY, 2)
    G = control.series(G, control.ss(control.tf(num, den)))
    P = loop_shaping_plant(control.ss(control.series(W1, G)))
    res = hinfsyn(P, solver="central", relax=1.05)  # verified inside; re-measured below
    T = closed_loop(P, res.controller)
    stable, why = stability_verdict(np.asarray(T.A, float))
    if not stable:
        raise FlexjointError(f"four-block closed loop not internally stable ({why})")
    g_check = float(hinf_norm(T).value)
    if g_check > res.gamma * (1 + 1e-4):
        raise FlexjointError(f"re-measured norm {g_check:.6g} > synthesis norm {res.gamma:.6g}")
    K_ct = -control.ss(control.series(res.controller, W1))
    with warnings.catch_warnings():
        # a fast controller pole near Nyquist: the scorer judges the discrete controller itself
        warnings.simplefilter("ignore", DiscretisationWarning)
        Kd = discretize(K_ct, 1.0 / SAMPLE_TIME, "tustin")
    return Kd, float(res.gamma), g_check


def linear_screen(controller: control.StateSpace) -> tuple[float, str]:
    """Largest pole modulus of the linearised sampled loops of all 23 benchmark plants.

    The nominal model, its loop gain x 2.5 and delay x 4 variants and both model
    sets, each at ``k1`` and ``k1_low`` (saturation ignored): the linear half of
    the scorer's stability criterion, without the 55 s simulations.

    Parameters
    ----------
    controller : control.StateSpace
        Discrete ``e -> u``.

    Returns
    -------
    radius : float
        ``< 1``: every linearised loop stable.
    plant : str
        The plant of the largest modulus.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> r, where = linear_screen(example_pid())
    >>> bool(r < 1.0)
    True
    """
    models = [nominal_model(), model_from_multipliers({"Gain": 2.5}, name="nominal gain_x2.5"),
              model_from_multipliers({"Delay": 4.0}, name="nominal delay_x4")]  # fmt: skip
    for group, rows in load_model_sets().items():
        models += [model_from_multipliers(m, name=f"{group} model {i + 1}")
                   for i, m in enumerate(rows)]  # fmt: skip
    worst, where = -1.0, ""
    for m in models:
        for label, k in (("k1", m.params.k1), ("k1_low", m.params.k1_low)):
            r = float(np.max(np.abs(closed_loop_discrete(controller, m, k).poles())))
            if r > worst:
                worst, where = r, f"{m.name} at {label}"
    return worst, where


def requirement_violation(
    specs: BenchmarkSpecs, result: BenchmarkResult
) -> tuple[float, str, list[str]]:
    """Worst normalised miss of the requirements on the groups a scorer run covered.

    Parameters
    ----------
    specs : BenchmarkSpecs
        The limits.
    result : BenchmarkResult
        Of :func:`flexjoint.robot_benchmark.scoring.run_benchmark`.

    Returns
    -------
    violation : float
        ``max(Ts / Ts_max - 1, noise / noise_max - 1)`` over the groups;
        :data:`UNSTABLE` + 1 for an unstable run; ``<= 0``: all met.
    binding : str
        ``settling``, ``torque_noise`` or ``stability`` (with the group).
    misses : list of str
        The scorer's own missed-requirement messages.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.scoring import GroupResult, MEASURES
    >>> m = {k: 0.0 for k in MEASURES} | {"Ts2": 3.6, "torque_noise": 1.0}
    >>> r = BenchmarkResult({"nominal": GroupResult("nominal", m, None, [], [])}, {}, None,
    ...                     [], 0.0)
    >>> v, b, _ = requirement_violation(benchmark_specs(), r)
    >>> round(v, 3), b  # 3.6 s against 3 s
    (0.2, 'settling (nominal Ts2)')
    """
    best, binding = -math.inf, ""
    for name, g in result.groups.items():
        ts = specs.settling_time_max[name]
        for k in ("Ts1", "Ts2", "Ts3", "Ts4"):
            v = g.measures[k] / ts - 1.0 if math.isfinite(g.measures[k]) else UNSTABLE
            if v > best:
                best, binding = v, f"settling ({name} {k})"
        v = g.measures["torque_noise"] / specs.torque_noise_max - 1.0
        if not math.isfinite(v):
            v = UNSTABLE
        if v > best:
            best, binding = v, f"torque_noise ({name})"
    unstable = [m for m in result.misses if m.startswith("stability")]
    if unstable:
        best, binding = UNSTABLE + 1.0, unstable[0]
    return float(best), binding, list(result.misses)


@dataclass(frozen=True)
class BenchmarkAutoResult:
    """The search path, the chosen design and the scorer's verdict on it.

    ``best`` is the candidate with the smallest violation (its ``controller``
    the discrete design and ``result`` the scorer's result on all three groups
    when it got that far); ``met`` says whether it meets every requirement;
    ``runs`` counts synthesis runs (``runs_to_met`` those up to the first design
    meeting every requirement, 0 if none), ``seconds``/``cpu_seconds`` the search time.
    """

    path: tuple[BenchmarkCandidate, ...]
    best: BenchmarkCandidate | None
    met: bool
    statement: str
    runs: int
    seconds: float
    cpu_seconds: float
    seed: int
    runs_to_met: int = 0


def _judge(
    specs: BenchmarkSpecs, k: int, theta: dict[str, float], move: str, workers: int | None
) -> BenchmarkCandidate:
    try:
        K, gamma, gcheck = synthesize_benchmark(theta)
    except (FlexjointError, np.linalg.LinAlgError) as exc:
        msg = f"{type(exc).__name__}: {exc}"[:300]
        return BenchmarkCandidate(k, theta, math.nan, math.nan, math.inf, "synthesis",
                                  "synthesis", move=move, error=msg)  # fmt: skip
    radius, where = linear_screen(K)
    if radius >= 1.0:
        return BenchmarkCandidate(k, theta, gamma, gcheck, UNSTABLE + radius,
                                  f"stability: {where} (linearised, |pole| {radius:.4g})",
                                  "linear", move=move, controller=K)  # fmt: skip
    kw = {"seed": specs.seed, "workers": workers, "torque_limit": specs.torque_limit}
    r = run_benchmark(K, groups=("nominal",), **kw)
    v, binding, _ = requirement_violation(specs, r)
    if v > 0.0:
        return BenchmarkCandidate(k, theta, gamma, gcheck, v, binding, "nominal", move=move,
                                  controller=K, result=r)  # fmt: skip
    r = run_benchmark(K, **kw)
    v, binding, _ = requirement_violation(specs, r)
    return BenchmarkCandidate(k, theta, gamma, gcheck, v, binding, "full", r.total, move,
                              controller=K, result=r)  # fmt: skip


def _met(c: BenchmarkCandidate | None) -> bool:
    """Every requirement met on the scorer's full run (with a total)."""
    return bool(
        c is not None and c.stage == "full" and c.violation <= 0.0 and c.result is not None
        and c.result.passed and c.total is not None
    )  # fmt: skip


def _better(c: BenchmarkCandidate, best: BenchmarkCandidate | None) -> bool:
    """Smaller violation; among designs meeting every requirement, the lower total."""
    if best is None:
        return True
    if _met(c) and _met(best):
        return c.total < best.total  # type: ignore[operator]
    if _met(best):
        return False
    return _met(c) or c.violation < best.violation


def _rule_of(binding: str) -> str:
    return binding.split(" ")[0].rstrip(":")


def autodesign_benchmark(
    specs: BenchmarkSpecs | None = None,
    *,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    workers: int | None = None,
    polish_runs: int = 0,
) -> BenchmarkAutoResult:
    """Search a controller for the four-mass benchmark from its requirements alone.

    Parameters
    ----------
    specs : BenchmarkSpecs, optional
        The requirements (default :func:`benchmark_specs`).
    seed : int
        Seed of the random steps (the scenario's noise seed is ``specs.seed``).
    progress : callable, optional
        Called with one line per candidate.
    workers : int, optional
        Worker processes of the scorer (:func:`run_benchmark`).
    polish_runs : int
        Coordinate steps (:data:`POLISH_MOVES`) after the first design meeting
        every requirement, each kept only if it meets them all with a lower
        benchmark total
        (0: stop at the first one; within ``specs.max_runs`` in all).

    Returns
    -------
    BenchmarkAutoResult

    Examples
    --------
    A run simulates the 55 s scenario on 23 plants per full evaluation (tens of
    seconds); see ``benchmarks/autodesign.py`` and tests/test_autodesign_benchmark_case.py:

    >>> r = autodesign_benchmark()  # doctest: +SKIP
    >>> r.met, r.best.total  # doctest: +SKIP
    """
    specs = specs or benchmark_specs()
    say = progress or (lambda _m: None)
    rng = np.random.default_rng(seed)
    t0, c0 = time.perf_counter(), time.process_time()
    theta = benchmark_start_point(specs)
    best: BenchmarkCandidate | None = None
    path: list[BenchmarkCandidate] = []
    tried: set[str] = set()
    step, move = 0.25, "start (derived from the plant and the specs)"
    polish = -1  # runs left after the first design meeting every requirement
    first_met = 0
    for k in range(specs.max_runs):
        if k:
            rule = _rule_of(best.binding) if best is not None else "synthesis"
            if _met(best):
                name, f = POLISH_MOVES[(k - first_met) % len(POLISH_MOVES)]
                theta = _clip({**best.theta, name: best.theta[name] * f})
                move = f"polish: {name} x{f:.3g}"
            elif rule in BENCHMARK_RULES and rule not in tried:
                tried.add(rule)
                f = BENCHMARK_RULES[rule]
                theta = _clip({n: v * f.get(n, 1.0) for n, v in best.theta.items()})
                move = f"rule on {rule}: " + ", ".join(f"{n} x{x:g}" for n, x in f.items())
            else:
                base = best.theta
                theta = _clip({n: base[n] * math.exp(step * rng.standard_normal())
                               for n in sorted(base)})  # fmt: skip
                move = f"random step (scale {step:.3g})"
        c = _judge(specs, k, theta, move, workers)
        path.append(c)
        say(f"benchmark run {k}: violation {c.violation:.4g} ({c.binding}; stage {c.stage}; "
            f"{move})" + (f" [{c.error[:80]}]" if c.error else ""))  # fmt: skip
        if _better(c, best):
            best, tried = c, set()
        elif move.startswith("random"):
            step = max(0.05, 0.7 * step)
        if _met(best) and polish < 0:
            polish, first_met = polish_runs, k + 1
        elif polish > 0:
            polish -= 1
        if polish == 0:
            break
    met = _met(best)
    if met:
        text = (f"every benchmark requirement met after {first_met} synthesis runs "
                f"({len(path)} in all); total {best.total:.2f}")  # fmt: skip
    elif best is None or not math.isfinite(best.violation):
        text = "INFEASIBLE: no candidate could be synthesised"
    else:
        text = (f"NOT MET after {len(path)} synthesis runs: binding {best.binding}, "
                f"violation {best.violation:.4g} (stage {best.stage})")  # fmt: skip
    return BenchmarkAutoResult(
        tuple(path), best, met, text, len(path),
        time.perf_counter() - t0, time.process_time() - c0, seed, first_met,
    )  # fmt: skip


def write_benchmark_autodesign(r: BenchmarkAutoResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``benchmark_controller.json`` (read by ``flexjoint benchmark``) and
    ``benchmark_autodesign.json`` (the path, the verdict, the scorer's result).

    Parameters
    ----------
    r : BenchmarkAutoResult
        Of :func:`autodesign_benchmark`.
    out_dir : str or Path
        Output directory.

    Returns
    -------
    dict of str to Path

    Examples
    --------
    >>> r = None  # a search takes tens of seconds; see tests/test_autodesign_benchmark_case.py
    """
    b = r.best
    files: dict[str, bytes] = {}
    if b is not None and b.controller is not None:
        K = b.controller
        ctrl = {
            "dt": float(K.dt),
            "ss": {k: np.asarray(getattr(K, k), float).tolist() for k in ("A", "B", "C", "D")},
            "provenance": {
                "method": "flexjoint autodesign for the four-mass benchmark: H-infinity loop "
                "shaping with a PID-shaped weight, shape searched from the requirements",
                "recipe": "flexjoint.autodesign.benchmark_case.autodesign_benchmark",
                "parameters": b.theta,
                "gamma": b.gamma,
                "gamma_remeasured": b.gamma_check,
                "met": r.met,
                "total": b.total,
                "convention": "e = r - qm_measured (r = 0) -> u",
            },
        }
        files["benchmark_controller.json"] = _json_bytes(ctrl)
    rec = {
        "format": "flexjoint.benchmark-autodesign",
        "version": 1,
        "met": r.met,
        "statement": r.statement,
        "runs": r.runs,
        "runs_to_met": r.runs_to_met,
        "seed": r.seed,
        "path": [
            {
                "run": c.index,
                "theta": c.theta,
                "gamma": c.gamma,
                "gamma_remeasured": c.gamma_check,
                "violation": c.violation if math.isfinite(c.violation) else None,
                "binding": c.binding,
                "stage": c.stage,
                "total": c.total,
                "move": c.move,
                "error": c.error,
            }
            for c in r.path
        ],  # fmt: skip
        "score": None if b is None or b.result is None else b.result.to_dict(),
    }
    files["benchmark_autodesign.json"] = _json_bytes(rec)
    return atomic_write_files(out_dir, files)


def _json_bytes(obj: Any) -> bytes:
    return (json.dumps(json_ready(obj), indent=2, allow_nan=False) + "\n").encode()

"""Scoring of the four-mass benchmark (docs/robot-benchmark.md#scoring), following the
package's ``CheckPerformance.m`` index for index, and the whole benchmark run.

Measures of one run (tool position ``z`` in mm, torque ``u`` in N m):

* ``e1..e8``: peak-to-peak of ``z`` over [0,5), [5,10.5), [10.5,16.5),
  [16.5,25), [27,32), [32,37), [37,43), [43,55) -- each window starts at the
  last sample *before* its start time, as the package's ``find(Time < T)``
  indices do;
* ``Ts1..Ts4``: settling times after 0.5 s, 6 s, 27.5 s, 32.5 s (windows up to
  5, 10.5, 32, 37 s): time from the window start to the sample after the last
  one outside the band (``|z| > tol``; for Ts3, Ts4 ``|z - z_final| > tol``);
* ``torque_noise``: the larger peak-to-peak of ``u`` over [24,25) and [54,55);
  ``max_torque``: ``max |u|``; ``rms_torque``: ``sqrt(int (u + a)^2 dt / 55)``
  with ``a`` the 3.5 N m motor step on [6,25) (``u`` is held, so the integral
  is an exact sum).

``K = 0.702 sum alpha_i m_i``; a model set scores its worst (largest) value of
each measure over its ten models; total ``0.6 K_nom + 1.0 K_set1 + 0.3 K_set2``.

Stability (the package leaves it to "manual inspection"; here it is a stated
criterion): a run is stable when (a) the simulation did not diverge (gear
deflection stayed below 1e3 rad, all signals finite) and (b) the linearised
sampled closed loop (:func:`.simulate.closed_loop_discrete`, saturation
ignored) has every pole strictly inside the unit circle both at the high
stiffness ``k1`` and at the low stiffness ``k1_low``, and (c) the motor did not
run away (``max |qm| <= 1e3`` rad: with the torque saturated a destabilised
loop can drift off without a large gear deflection).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
import tomllib
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

import control
import numpy as np

from ..errors import InputError, check_range
from ._threads import set_blas_threads, single_blas_thread
from .model import (
    MULTIPLIER_NAMES,
    TORQUE_LIMIT,
    BenchmarkModel,
    SimResult,
    model_from_multipliers,
    nominal_model,
)
from .scenario import SIM_TIME, Scenario, make_scenario
from .simulate import closed_loop_discrete, simulate

__all__ = [
    "ALPHA",
    "GAMMA",
    "GROUP_WEIGHTS",
    "MEASURES",
    "REQUIREMENTS",
    "BenchmarkResult",
    "GroupResult",
    "criterion",
    "load_model_sets",
    "measures",
    "requirement_misses",
    "run_benchmark",
    "stability",
]

MEASURES = (
    "e1", "e2", "e3", "e4", "e5", "e6", "e7", "e8",
    "Ts1", "Ts2", "Ts3", "Ts4", "torque_noise", "max_torque", "rms_torque",
)  # fmt: skip
#: weights alpha_i of the criterion (CheckPerformance.m alfa_1..alfa_15)
ALPHA = np.array([1, 2, 2, 4, 1, 2, 2, 4, 4, 4, 4, 4, 2, 2, 5], dtype=float)
#: scale of the criterion (CheckPerformance.m gamma)
GAMMA = 0.702
#: weights of nominal, set 1, set 2 in the total (SetParameters.m beta_*)
GROUP_WEIGHTS = {"nominal": 0.6, "set1": 1.0, "set2": 0.3}
#: (settling band [mm], max settling time [s], max torque noise [N m]) per group
REQUIREMENTS = {"nominal": (0.1, 3.0, 5.0), "set1": (0.1, 3.0, 5.0), "set2": (0.3, 4.0, 5.0)}

# (start, end) of the peak-to-peak windows; e1 starts at sample 0
_E_WINDOWS = ((0.0, 5.0), (5.0, 10.5), (10.5, 16.5), (16.5, 25.0),
              (27.0, 32.0), (32.0, 37.0), (37.0, 43.0), (43.0, 55.0))  # fmt: skip
# (start, end, relative to the final position)
_TS_WINDOWS = ((0.5, 5.0, False), (6.0, 10.5, False), (27.5, 32.0, True), (32.5, 37.0, True))
_NOISE_WINDOWS = ((24.0, 25.0), (54.0, 55.0))
#: motor angle [rad] beyond which a run counts as a runaway (unstable)
RUNAWAY_ANGLE = 1e3


def _last_before(t: np.ndarray, when: float) -> int:
    """0-based index of the last sample with ``t < when`` (Matlab ``find(Time < T)``)."""
    i = int(np.searchsorted(t, when - 1e-9 * max(1.0, abs(when)), side="left")) - 1
    if i < 0:
        raise InputError("t", f"no sample before t = {when} s")
    return i


def _settling(t: np.ndarray, z: np.ndarray, start: int, end: int, ref: float, tol: float) -> float:
    w = z[start : end + 1]
    bad = np.nonzero(np.abs(w - ref) > tol)[0]
    if not len(bad):
        return 0.0
    return float(t[start + int(bad[-1]) + 1] - t[start])


def measures(
    t: np.ndarray,
    z: np.ndarray,
    u: np.ndarray,
    rms_adjust: np.ndarray,
    *,
    tolerance: float,
    ts: float,
    sim_time: float = SIM_TIME,
) -> dict[str, float]:
    """The 15 measures of one run (module docstring for the definitions).

    Parameters
    ----------
    t, z : numpy.ndarray
        ``N + 1`` sample instants and tool positions [mm]; ``t`` must cover 55 s.
    u, rms_adjust : numpy.ndarray
        ``N`` held torques [N m] (on ``t[:-1]``) and the RMS adjustment step.
    tolerance : float
        Settling band [mm].
    ts : float
        Sample time [s] (the hold time of ``u``).

    Examples
    --------
    >>> t = np.arange(110001) * 5e-4
    >>> z = np.where(t < 1.0, 1.0, 0.0)  # back in the band at 1.0 s
    >>> m = measures(t, z, np.zeros(110000), np.zeros(110000), tolerance=0.1, ts=5e-4)
    >>> m["e1"], m["Ts1"], m["e2"]  # Ts1 counts from the sample before 0.5 s
    (1.0, 0.5005, 0.0)
    """
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    u = np.asarray(u, dtype=float)
    adj = np.asarray(rms_adjust, dtype=float)
    if len(z) != len(t) or len(u) != len(t) - 1 or len(adj) != len(u):
        raise InputError("measures", "need len(z) = len(t) = len(u) + 1 = len(rms_adjust) + 1")
    if t[-1] < sim_time - 1e-9:
        raise InputError("t", f"must cover the whole {sim_time:g} s scenario, ends at {t[-1]:g}")
    out: dict[str, float] = {}
    for i, (a, b) in enumerate(_E_WINDOWS, start=1):
        s = 0 if a == 0.0 else _last_before(t, a)
        out[f"e{i}"] = float(np.ptp(z[s : _last_before(t, b) + 1]))
    zf = float(z[-1])
    for i, (a, b, rel) in enumerate(_TS_WINDOWS, start=1):
        out[f"Ts{i}"] = _settling(
            t, z, _last_before(t, a), _last_before(t, b), zf if rel else 0.0, tolerance
        )
    tu = t[:-1]
    out["torque_noise"] = max(
        float(np.ptp(u[_last_before(tu, a) : _last_before(tu, b) + 1])) for a, b in _NOISE_WINDOWS
    )
    out["max_torque"] = float(np.max(np.abs(u)))
    out["rms_torque"] = math.sqrt(float(np.sum((u + adj) ** 2)) * ts / sim_time)
    return out


def criterion(m: dict[str, float]) -> float:
    """``K = 0.702 sum alpha_i m_i``.

    Parameters
    ----------
    m : dict of str to float
        The 15 measures of :data:`MEASURES` (peak-to-peak errors [mm],
        settling times [s], torques [N m]), e.g. from :func:`measures` or
        the worst over a model set.

    Returns
    -------
    float
        The criterion ``K`` (lower is better), weights :data:`ALPHA` and
        scale :data:`GAMMA`.

    Examples
    --------
    >>> round(criterion({k: 1.0 for k in MEASURES}), 4)  # 0.702 * 43
    30.186
    """
    return GAMMA * float(np.dot(ALPHA, [m[k] for k in MEASURES]))


def requirement_misses(m: dict[str, float], group: str) -> list[str]:
    """Requirements of ``group`` (``nominal``, ``set1``, ``set2``) that ``m`` misses.

    The settling times ``Ts1..Ts4`` must be below 3 s (nominal, set 1) or
    4 s (set 2) and the torque noise below 5 N m (:data:`REQUIREMENTS`).

    Parameters
    ----------
    m : dict of str to float
        The measures of :data:`MEASURES` (at least ``Ts1..Ts4`` [s] and
        ``torque_noise`` [N m]).
    group : str
        ``"nominal"``, ``"set1"`` or ``"set2"``.

    Returns
    -------
    list of str
        One message per missed requirement (empty: all met).

    Raises
    ------
    InputError
        If ``group`` is unknown.

    Examples
    --------
    >>> m = {k: 0.0 for k in MEASURES} | {"Ts2": 3.5}
    >>> requirement_misses(m, "nominal"), requirement_misses(m, "set2")
    (['nominal: Ts2 = 3.5 s (must be < 3 s)'], [])
    """
    if group not in REQUIREMENTS:
        raise InputError("group", f"unknown {group!r}; allowed: {sorted(REQUIREMENTS)}")
    _, ts_max, noise_max = REQUIREMENTS[group]
    miss = []
    for k in ("Ts1", "Ts2", "Ts3", "Ts4"):
        if not m[k] < ts_max:
            miss.append(f"{group}: {k} = {m[k]:.4g} s (must be < {ts_max:g} s)")
    if not m["torque_noise"] < noise_max:
        miss.append(
            f"{group}: torque noise = {m['torque_noise']:.4g} N m (must be < {noise_max:g} N m)"
        )
    return miss


def load_model_sets() -> dict[str, list[dict[str, float]]]:
    """The two model sets (``models/data/benchmark_sets.toml``) as multiplier dicts.

    Examples
    --------
    >>> s = load_model_sets()
    >>> len(s["set1"]), len(s["set2"]), s["set2"][4]["k2"]
    (10, 10, 2.6)
    """
    text = (resources.files("flexjoint.models") / "data" / "benchmark_sets.toml").read_text("utf-8")
    data = tomllib.loads(text)
    cols = data["columns"]
    if tuple(cols) != MULTIPLIER_NAMES:
        raise InputError("benchmark_sets.columns", f"must be {list(MULTIPLIER_NAMES)}")
    return {
        name: [dict(zip(cols, map(float, row), strict=True)) for row in data[name]["models"]]
        for name in ("set1", "set2")
    }


def stability(controller: control.StateSpace, model: BenchmarkModel, run: SimResult) -> dict:
    """The stated stability criterion (module docstring) for one run.

    Parameters
    ----------
    controller : control.StateSpace
        The discrete controller ``e -> u`` of the run.
    model : BenchmarkModel
        The plant of the run (its ``k1`` and ``k1_low`` give the two
        linearised loops).
    run : SimResult
        The simulated run (divergence, finiteness and the motor angle are
        checked on it).

    Returns
    -------
    dict
        ``stable`` (bool, the verdict), ``diverged``, ``runaway`` (bool) and
        ``spectral_radius`` (``{"k1": ..., "k1_low": ...}``, the largest pole
        modulus of each linearised sampled loop).

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> m = nominal_model()
    >>> r = simulate(example_pid(), m, make_scenario(0, duration=0.5))
    >>> stability(example_pid(), m, r)["stable"]
    True
    """
    radii = {}
    for label, k in (("k1", model.params.k1), ("k1_low", model.params.k1_low)):
        radii[label] = float(np.max(np.abs(closed_loop_discrete(controller, model, k).poles())))
    finite = bool(np.all(np.isfinite(run.z)) and np.all(np.isfinite(run.u)))
    runaway = bool(finite and np.max(np.abs(run.qm)) > RUNAWAY_ANGLE)
    ok = (not run.diverged) and finite and not runaway and all(r < 1.0 for r in radii.values())
    return {"stable": ok, "diverged": run.diverged, "runaway": runaway, "spectral_radius": radii}


@dataclass
class GroupResult:
    """Nominal model or one model set: worst measures, criterion, misses."""

    name: str
    measures: dict[str, float]
    K: float | None
    misses: list[str]
    models: list[dict[str, Any]]


@dataclass
class BenchmarkResult:
    """The whole benchmark: groups, stability checks, total (``None`` when a
    requirement is missed) and the list of missed requirements."""

    groups: dict[str, GroupResult]
    stability_checks: dict[str, dict]
    total: float | None
    misses: list[str]
    seconds: float
    runs: dict[str, SimResult] = field(default_factory=dict, repr=False)

    @property
    def passed(self) -> bool:
        """All requirements met."""
        return not self.misses

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (without the signals)."""
        return {
            "passed": self.passed,
            "total": self.total,
            "misses": self.misses,
            "groups": {
                k: {"K": g.K, "measures": g.measures, "misses": g.misses, "models": g.models}
                for k, g in self.groups.items()
            },
            "stability_checks": self.stability_checks,
            "seconds": self.seconds,
            "definitions": {
                "criterion": "K = 0.702 * sum(alpha_i * m_i), alpha = " + str(ALPHA.tolist()),
                "total": "0.6 K_nominal + 1.0 K_set1 + 0.3 K_set2",
                "model_set": "each measure is the worst (largest) over the ten models",
                "stable": "no divergence in simulation (gear deflection < 1e3 rad, finite "
                "signals, max |qm| <= 1e3 rad) and the linearised sampled closed loop at k1 "
                "and at k1_low has all poles inside the unit circle",
            },
        }


@lru_cache(maxsize=2)
def _scenario(seed: int) -> Scenario:
    """The benchmark scenario of ``seed`` (built once per process; forked
    workers inherit it)."""
    return make_scenario(seed)


def _score_one(job: tuple) -> tuple[dict[str, float] | None, dict, SimResult | None]:
    """One closed-loop run of the benchmark (module level, so that a worker
    process can run it): ``job = (controller matrices and anti-windup gain,
    model, tolerance or None for a stability check, seed, keep_run)``. Returns
    the measures (None for a stability check), the stability dict and the run
    if kept."""
    (A, B, C, D, dt, aw, limit), model, tol, seed, keep = job
    controller = control.ss(A, B, C, D, dt)
    sc = _scenario(seed)
    r = simulate(controller, model, sc, antiwindup=aw, torque_limit=limit)
    st = stability(controller, model, r)
    m = None if tol is None else measures(r.t, r.z, r.u, r.rms_adjust, tolerance=tol, ts=sc.ts)
    return m, st, (r if keep else None)


def _default_workers() -> int:
    if multiprocessing.current_process().daemon:  # a pool worker may not have children
        return 1
    return max(1, min(2, os.cpu_count() or 1))


def run_benchmark(
    controller: control.StateSpace,
    *,
    seed: int = 0,
    groups: Sequence[str] = ("nominal", "set1", "set2"),
    progress: Callable[[str], None] | None = None,
    keep_runs: bool = False,
    workers: int | None = None,
    antiwindup: np.ndarray | None = None,
    torque_limit: float = TORQUE_LIMIT,
    subset: dict[str, Sequence[int]] | None = None,
    checks: bool = True,
) -> BenchmarkResult:
    """Score ``controller`` on the benchmark: nominal model, stability checks
    (nominal with loop gain x 2.5 and with delay x 4), model sets 1 and 2.

    Every run uses the same scenario and noise seed (as the package does).
    The runs are independent and deterministic, so they run on ``workers``
    processes (default: 2, or 1 on a one-core machine; 1 runs them in this
    process) with exactly the results of a serial run.

    Parameters
    ----------
    controller : control.StateSpace
        Discrete controller ``e -> u`` with ``dt = 0.5 ms`` (any LTI object
        :func:`control.ss` accepts).
    seed : int
        Seed of the measurement noise (:func:`.scenario.make_scenario`).
    groups : sequence of str
        Groups to run, of ``"nominal"`` (with the two stability checks),
        ``"set1"``, ``"set2"``; the total needs all three.
    progress : callable, optional
        Called with a short message before each run.
    keep_runs : bool
        Keep every :class:`SimResult` in :attr:`BenchmarkResult.runs`.
    workers : int, optional
        Worker processes (>= 1); ``None``: 2, or 1 on a one-core machine.
    antiwindup : numpy.ndarray, optional
        Anti-windup gain of the controller's states while the torque is
        saturated (:func:`.simulate.simulate`); None: none.
    torque_limit : float
        The controller's own limit on its output [N m], in ``(0, 20]``: a
        controller that clips its command below the benchmark's +-20 N m
        saturation (the two in series are one saturation at the smaller
        limit); default the benchmark's 20.
    subset : dict, optional
        ``{"set1": [...], "set2": [...]}``: 0-based indices of the models of
        a set to run (a set not named runs all ten). The groups' worst
        measures, criteria and the total are then over those models only (a
        lower bound of the benchmark's; a design search uses it,
        :mod:`.record_search`).
    checks : bool
        Run the two stability checks with the nominal group (default; with
        ``False`` the total is computed without them, for a search).

    Returns
    -------
    BenchmarkResult
        Per-group worst measures, criteria and misses, the stability checks,
        the total (``None`` when a requirement is missed or a group was not
        run) and the wall time.

    Raises
    ------
    InputError
        On an unknown group or a bad ``workers``.

    Examples
    --------
    Every run simulates the whole 55 s scenario (the nominal group alone,
    three runs, takes about half a second; the full benchmark 23 runs), too
    slow for a doctest; the example PID scores 87.12 on the nominal model
    (docs/robot-benchmark.md):

    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> r = run_benchmark(example_pid(), groups=("nominal",))  # doctest: +SKIP
    >>> r.passed, round(r.groups["nominal"].K, 2), r.total  # doctest: +SKIP
    (True, 87.12, None)

    Bad input is rejected before any simulation:

    >>> run_benchmark(example_pid(), groups=("set3",))
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: groups: unknown 'set3'; allowed: ['nominal', 'set1', 'set2']
    """
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter()
    if workers is None:
        workers = _default_workers()
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError("workers", f"must be an integer >= 1, got {workers!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**32:
        raise InputError("seed", f"must be an integer in [0, {2**32 - 1}], got {seed!r}")
    if not isinstance(controller, control.StateSpace):
        controller = control.ss(controller)
    sets = load_model_sets()
    unknown = [g for g in groups if g not in REQUIREMENTS]
    if unknown:
        raise InputError("groups", f"unknown {unknown[0]!r}; allowed: {sorted(REQUIREMENTS)}")
    subset = dict(subset or {})
    for name, idx in subset.items():
        if name not in sets:
            raise InputError("subset", f"unknown set {name!r}; allowed: {sorted(sets)}")
        bad = [i for i in idx if not isinstance(i, (int, np.integer)) or not 0 <= i < 10]
        if bad or not idx:
            raise InputError(f"subset.{name}", f"must be model indices in [0, 9], got {idx!r}")
    _scenario(seed)  # built here, before the workers fork
    mats = tuple(np.asarray(v, dtype=float) for v in (controller.A, controller.B,
                                                        controller.C, controller.D))  # fmt: skip
    limit = check_range("torque_limit", torque_limit, 0.0, TORQUE_LIMIT, lo_open=True)
    aw = None if antiwindup is None else np.asarray(antiwindup, float)
    ctrl = (*mats, controller.dt, aw, limit)
    # the runs in the serial order: stability checks, then the groups' models
    jobs: list[tuple[str, str | None, BenchmarkModel]] = []
    if "nominal" in groups and checks:
        for label, mult in (("gain_x2.5", {"Gain": 2.5}), ("delay_x4", {"Delay": 4.0})):
            jobs.append((label, None, model_from_multipliers(mult, name=f"nominal {label}")))
    for group in groups:
        models = [nominal_model()] if group == "nominal" else [
            model_from_multipliers(mult, name=f"{group} model {i + 1}")
            for i, mult in enumerate(sets[group])
            if group not in subset or i in subset[group]
        ]  # fmt: skip
        jobs += [(model.name, group, model) for model in models]
    args = [
        (ctrl, model, None if group is None else REQUIREMENTS[group][0], seed, keep_runs)
        for _, group, model in jobs
    ]
    msgs = [
        f"stability check: nominal model with {label}" if group is None else f"simulating {label}"
        for label, group, _ in jobs
    ]
    outputs = []
    if workers == 1 or len(jobs) < 2:
        with single_blas_thread():
            for msg, arg in zip(msgs, args, strict=True):
                say(msg)
                outputs.append(_score_one(arg))
    else:
        with ProcessPoolExecutor(
            max_workers=min(workers, len(jobs)),
            mp_context=_context(),
            initializer=set_blas_threads,
            initargs=(1,),
        ) as ex:
            futures = [ex.submit(_score_one, arg) for arg in args]
            for msg, fut in zip(msgs, futures, strict=True):
                say(msg)
                outputs.append(fut.result())
    results: dict[str, GroupResult] = {}
    runs: dict[str, SimResult] = {}
    misses: list[str] = []
    checks: dict[str, dict] = {}
    per_group: dict[str, list] = {g: [] for g in groups}
    for (label, group, model), (m, st, r) in zip(jobs, outputs, strict=True):
        if keep_runs and r is not None:
            runs[label] = r
        if group is None:
            checks[label] = st
            if not st["stable"]:
                misses.append(f"stability: nominal model with {label} is not stable")
        else:
            per_group[group].append((model, m, st))
    for group in groups:
        per_model = []
        worst = {k: -math.inf for k in MEASURES}
        for model, m, st in per_group[group]:
            per_model.append({"name": model.name, "measures": m, "stability": st})
            if not st["stable"]:
                misses.append(f"stability: {model.name} is not stable")
            for k in MEASURES:
                v = m[k] if math.isfinite(m[k]) else math.inf
                worst[k] = max(worst[k], v)
        gm = requirement_misses(worst, group)
        misses += gm
        unstable = any(not pm["stability"]["stable"] for pm in per_model)
        K = None if (gm or unstable) else criterion(worst)
        results[group] = GroupResult(group, worst, K, gm, per_model)
    total = None
    if not misses and all(g in results for g in GROUP_WEIGHTS):
        total = sum(GROUP_WEIGHTS[g] * results[g].K for g in GROUP_WEIGHTS)  # type: ignore[operator]
    return BenchmarkResult(results, checks, total, misses, time.perf_counter() - t0, runs)


def _context() -> multiprocessing.context.BaseContext:
    """``fork`` where the platform has it (workers inherit the imported
    modules and the scenario: no start-up cost), else the default."""
    if "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context()

"""The benchmark record: flexjoint's best design for the four-mass benchmark,
designed with flexjoint's own tools from the benchmark alone, and its
controller file.

The design (:func:`design_record`, eight constants):

1. *H-infinity loop shaping* (:func:`.hinf_design.design_benchmark_controller`):
   the example PID's shape with its ``KP, KI, KD`` scaled (``kp_scale``,
   ``ki_scale``, ``kd_scale``) and the whole shape by ``gain``; the
   four-block robust stabilisation on the design model (stiffness
   ``k1_factor k1``, dampings x ``damping_factor``) with the tool's channels
   added (:func:`.hinf_design.tool_loop_shaping_plant`: the tool disturbance
   as an input, the tool position times ``tool_weight`` as an output: the
   benchmark is a regulator problem against tool-side loads); Tustin at 0.5 ms.
2. *Torque limit with anti-windup*: the controller clips its own command at
   ``torque_limit`` (below the plant's +-20 N m, so the limit is active
   during the large disturbances; the benchmark scores the peak torque with
   weight 2) and keeps its states consistent with the clipped torque by the
   conditioning technique (:func:`flexjoint.simulate.antiwindup.conditioning_gain`
   on the discrete controller, regularised ``D``).

The recipe (:func:`best_record`, what ``flexjoint benchmark --best`` runs):

1. *Start* (:func:`start_point`; rules stated from the model and the
   scenario, no searched number): the example PID's own shape (``gain = 1``,
   the three factors 1); the design stiffness the geometric mean of the
   gear's two slopes, ``sqrt(k1_low k1) = k1/sqrt(6)``; the dampings
   multiplied by the smallest factor that leaves no mode of that design model
   underdamped (:func:`overdamping_factor`: the central controller then puts
   no pole on a lightly damped anti-resonance, which the model sets would
   move); the own torque limit the largest step disturbance of the scenario
   plus the chirp amplitude, ``7 + 1.5 = 8.5 N m`` (enough to hold the 7 N m
   step while the chirp acts); the tool weight that expresses the tool
   position in motor radians (:func:`tool_weight_rule`, ``220/2150``).
2. *Search* (:func:`.record_search.search_design`): a deterministic
   coordinate search of the eight constants (logarithms, first steps
   :data:`STEPS`, bounds :data:`BOUNDS`) against the benchmark total itself (noise seed 0,
   the nominal model and the model sets' active models, refreshed from full
   benchmarks), ``budget`` designs at most (default :data:`BUDGET`).
3. The best point by full benchmark total is designed once more and scored.

No random numbers are drawn (the benchmark's noise has its fixed seed): the
same code gives the same record. Run time: about 5 s per design scored and
20 s per full benchmark on two cores, about eleven minutes at the default
budget (measured under load; docs/robot-benchmark.md#record).

:func:`record_controller_dict` writes the result in the controller JSON
format of :mod:`.controllers` (``ss`` plus the ``antiwindup`` object), which
``flexjoint benchmark CONTROLLER.json`` scores again.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..errors import InputError, check_range
from ..models import fourmass_linear, load_parameter_set
from ..models.fourmass import TOOL_WEIGHTS_MM
from ..simulate.antiwindup import AntiWindup, conditioning_gain, observer_gain
from .hinf_design import BenchmarkDesign, design_benchmark_controller
from .model import TORQUE_LIMIT
from .record_search import DesignSearch, search_design
from .scenario import CHIRP_AMPLITUDE, max_step_disturbance

__all__ = [
    "BOUNDS",
    "BUDGET",
    "STEPS",
    "RecordDesign",
    "best_record",
    "design_record",
    "overdamping_factor",
    "record_controller_dict",
    "start_point",
    "tool_weight_rule",
]

#: Search bounds of the eight constants (the ranges :func:`design_record`
#: accepts; the PID factors and the shape's scale within a decade either way).
BOUNDS: dict[str, tuple[float, float]] = {
    "gain": (0.1, 10.0),
    "ki_scale": (0.1, 30.0),
    "kp_scale": (0.1, 10.0),
    "kd_scale": (0.1, 10.0),
    "k1_factor": (1.0 / 6.0, 1.0),
    "damping_factor": (1.0, 100.0),
    "torque_limit": (1.0, TORQUE_LIMIT),
    "tool_weight": (0.01, 1.0),
}
#: First step factors of the search: 25 % on the design constants; 5 % (0.4 N m)
#: on the own torque limit, whose effect on the score is steep (the peak torque
#: counts with weight 2 in every group, and below the largest disturbance step
#: the settling times grow fast); 10 % on the tool weight, whose effect is steep
#: too (the norm grows with it, and 25 % above the start the loop with the
#: 2 ms delay check loses stability).
STEPS: dict[str, float] = {
    k: {"torque_limit": 1.05, "tool_weight": 1.1}.get(k, 1.25) for k in BOUNDS
}
#: Default number of designs :func:`best_record` scores on the active set.
BUDGET = 120
#: Anti-windup schemes :func:`design_record` accepts (the discrete controller's own).
RECORD_SCHEMES = ("conditioning", "observer", "none")


def overdamping_factor(k1_factor: float, *, tol: float = 1e-3) -> float:
    """Smallest multiplier of the dampings ``d1..d3`` leaving no mode underdamped.

    Bisection on the factor in ``[1, 100]`` for the nominal linear model at
    gear stiffness ``k1_factor k1``: every pole of ``u -> qm`` then has a
    damping ratio of at least 1 (up to ``1e-6``).

    Parameters
    ----------
    k1_factor : float
        Design gear stiffness as a fraction of ``k1``, in ``[1/6, 1]``.
    tol : float
        Relative accuracy of the factor (> 0).

    Returns
    -------
    float
        The factor (a hair above the threshold).

    Examples
    --------
    >>> f = overdamping_factor(1.0 / 6.0 ** 0.5)
    >>> bool(20.0 < f < 36.0)
    True
    """
    k1_factor = check_range("k1_factor", k1_factor, 1.0 / 6.0 - 1e-12, 1.0)
    p = load_parameter_set("benchmark_nominal")

    def overdamped(f: float) -> bool:
        pd = p.replace(d1=p.d1 * f, d2=p.d2 * f, d3=p.d3 * f)
        poles = control.ss(fourmass_linear(pd, k1=p.k1 * k1_factor)[0, 0]).poles()
        moving = poles[np.abs(poles) > 1e-6]
        return bool(np.all(np.abs(moving.imag) <= 1e-6 * np.abs(moving)))

    lo, hi = 1.0, 100.0
    if overdamped(lo):
        return lo
    if not overdamped(hi):
        raise InputError(
            "k1_factor", f"no damping factor <= 100 overdamps the model at {k1_factor}"
        )
    while hi / lo > 1.0 + tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if overdamped(mid) else (mid, hi)
    return hi


def tool_weight_rule() -> float:
    """The tool weight of the start point: the tool position in the motor angle's units.

    A rigid rotation ``q`` of the four masses moves the tool by
    ``sum(TOOL_WEIGHTS_MM) q = (20 + 600 + 1530)/220 q`` mm; the weight
    ``1/sum(TOOL_WEIGHTS_MM)`` [rad/mm] turns the tool output of
    :func:`.hinf_design.tool_loop_shaping_plant` into that angle, so that it
    counts like the measured motor angle of the four-block problem.

    Returns
    -------
    float
        ``220 / 2150`` [rad/mm].

    Examples
    --------
    >>> round(tool_weight_rule(), 5)
    0.10233
    """
    return float(1.0 / np.sum(TOOL_WEIGHTS_MM))


def start_point() -> dict[str, float]:
    """The search's start (rules: module docstring, recipe step 1).

    Returns
    -------
    dict
        The eight constants of :func:`design_record` (keys of :data:`BOUNDS`).

    Examples
    --------
    >>> p = start_point()
    >>> p["gain"], p["ki_scale"], round(p["k1_factor"], 4), p["torque_limit"]
    (1.0, 1.0, 0.4082, 8.5)
    """
    k1f = 1.0 / math.sqrt(6.0)  # sqrt(k1_low k1) / k1 with k1_low = k1 / 6
    return {
        "gain": 1.0,
        "ki_scale": 1.0,
        "kp_scale": 1.0,
        "kd_scale": 1.0,
        "k1_factor": k1f,
        "damping_factor": overdamping_factor(k1f),
        "torque_limit": max_step_disturbance() + CHIRP_AMPLITUDE,
        "tool_weight": tool_weight_rule(),
    }


@dataclass(frozen=True)
class RecordDesign:
    """Result of :func:`design_record`.

    ``design`` (the H-infinity design, its discrete ``controller``),
    ``antiwindup`` (the gain on the controller states; ``"none"``: zeros),
    ``torque_limit`` (N m, the controller's clip), ``parameters`` (the
    recipe's constants) and ``design_time_s``.
    """

    design: BenchmarkDesign
    antiwindup: AntiWindup
    torque_limit: float
    parameters: dict[str, Any]
    design_time_s: float

    @property
    def controller(self) -> control.StateSpace:
        """The discrete controller ``e -> u`` (``dt = 0.5 ms``)."""
        return self.design.controller


def design_record(*, antiwindup: str = "conditioning", **params: float) -> RecordDesign:
    """Design the record's controller from its eight constants (module docstring).

    Parameters
    ----------
    antiwindup : {"conditioning", "observer", "none"}
        Anti-windup scheme of the discrete controller.
    **params
        ``gain``, ``kp_scale``, ``ki_scale``, ``kd_scale``, ``k1_factor``,
        ``damping_factor``, ``torque_limit`` (in ``(0, 20]`` N m),
        ``tool_weight`` (``[0, 10]`` 1/mm; 0: the four-block problem); a
        constant not given is taken from :func:`start_point`.

    Returns
    -------
    RecordDesign

    Raises
    ------
    InputError
        An unknown key or a value out of range, named ``record.<key>``.

    Examples
    --------
    >>> rec = design_record()  # the start point
    >>> rec.controller.nstates, rec.antiwindup.scheme, rec.torque_limit
    (14, 'conditioning', 8.5)
    >>> design_record(torque_limit=25.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: record.torque_limit: must lie in (0, 20], got 25
    """
    t0 = time.perf_counter()
    unknown = sorted(set(params) - set(BOUNDS))
    if unknown:
        raise InputError(f"record.{unknown[0]}", f"unknown; allowed: {sorted(BOUNDS)}")
    p: dict[str, Any] = {**start_point(), **params}
    limit = check_range("record.torque_limit", p["torque_limit"], 0.0, TORQUE_LIMIT, lo_open=True)
    if antiwindup not in RECORD_SCHEMES:
        raise InputError(
            "record.antiwindup",
            f"must be one of {', '.join(RECORD_SCHEMES)}, got {antiwindup!r}",
        )
    d = design_benchmark_controller(
        gain=p["gain"],
        k1_factor=p["k1_factor"],
        damping_factor=p["damping_factor"],
        pid_scale=(float(p["kp_scale"]), float(p["ki_scale"]), float(p["kd_scale"])),
        tool_weight=p["tool_weight"],
    )
    K = d.controller
    A, B, C, D = K.A, K.B, K.C, K.D
    dt = float(K.dt)
    if antiwindup == "conditioning":
        gain, delta = conditioning_gain(A, B, C, D, dt=dt)
        aw = AntiWindup(
            "conditioning",
            gain,
            dt,
            f"conditioning (Hanus) on the error input, D_r = {delta:.4g} N m/rad",
            {"delta": delta},
        )
    elif antiwindup == "observer":
        gain, poles = observer_gain(A, B, C, dt=dt, rho=1.0)
        aw = AntiWindup(
            "observer",
            gain,
            dt,
            "observer form (rho = 1)",
            {"max_abs_pole": float(max(abs(poles)))},
        )
    else:
        aw = AntiWindup("none", np.zeros(K.nstates), dt, "no anti-windup")
    p = {k: float(v) for k, v in p.items()} | {"torque_limit": limit, "antiwindup": antiwindup}
    return RecordDesign(d, aw, limit, p, time.perf_counter() - t0)


def best_record(
    *,
    budget: int = BUDGET,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> tuple[RecordDesign, DesignSearch]:
    """Run the record's recipe (module docstring): start, search, final design.

    Parameters
    ----------
    budget : int
        Designs scored on the active set, at most (>= 1; default :data:`BUDGET`).
    seed : int
        Measurement-noise seed of every benchmark run of the search.
    progress : callable, optional
        Called with one line per design scored and per sweep.

    Returns
    -------
    tuple
        ``(record, search)``: the :class:`RecordDesign` at the best point and
        the :class:`~.record_search.DesignSearch` (its full benchmark result,
        the start's total, the log).

    Examples
    --------
    The search scores dozens of designs on the 55 s scenario (minutes):

    >>> rec, search = best_record(budget=2)  # doctest: +SKIP
    >>> search.result.passed, search.evals  # doctest: +SKIP
    (True, 2)
    """

    def design(p: dict[str, float]) -> tuple[control.StateSpace, np.ndarray, float]:
        rec = design_record(**p)
        return rec.controller, rec.antiwindup.gain, rec.torque_limit

    search = search_design(
        design,
        start_point(),
        bounds=BOUNDS,
        steps=STEPS,
        budget=budget,
        seed=seed,
        progress=progress,
    )
    return design_record(**search.parameters), search


def record_controller_dict(rec: RecordDesign, *, score: dict[str, Any] | None = None) -> dict:
    """The controller file of a :class:`RecordDesign` (format of :mod:`.controllers`).

    Parameters
    ----------
    rec : RecordDesign
        The design.
    score : dict, optional
        Figures to keep with it (e.g. the total and the PID's total of the same run).

    Returns
    -------
    dict
        ``dt``, ``ss`` (``A, B, C, D``), ``antiwindup`` (``gain``,
        ``torque_limit``, ``scheme``, ``note``) and ``provenance``.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import antiwindup_from_dict, controller_from_dict
    >>> rec = design_record()
    >>> data = record_controller_dict(rec)
    >>> K = controller_from_dict(data)
    >>> spec = antiwindup_from_dict(data, K.nstates)
    >>> K.nstates, spec.torque_limit, bool(np.allclose(spec.gain, rec.antiwindup.gain))
    (14, 8.5, True)
    """
    if not isinstance(rec, RecordDesign):
        raise InputError("record", f"must be a RecordDesign, got {type(rec).__name__}")
    K = rec.controller
    return {
        "dt": float(K.dt),
        "ss": {
            "A": np.asarray(K.A, float).tolist(),
            "B": np.asarray(K.B, float).tolist(),
            "C": np.asarray(K.C, float).tolist(),
            "D": np.asarray(K.D, float).tolist(),
        },
        "antiwindup": {
            "gain": rec.antiwindup.gain.tolist(),
            "torque_limit": rec.torque_limit,
            "scheme": rec.antiwindup.scheme,
            "note": rec.antiwindup.note,
        },
        "provenance": {
            "method": rec.design.method + ", own torque limit with anti-windup",
            "recipe": "flexjoint.robot_benchmark.record.design_record",
            "parameters": rec.parameters,
            "gamma": rec.design.gamma,
            "order": rec.design.order,
            "convention": "e = r - qm_measured (r = 0) -> u; u = clip(C x + D e, "
            "+-torque_limit); x[k+1] = A x + B e + gain (u - (C x + D e))",
            **({"score": score} if score else {}),
        },
    }

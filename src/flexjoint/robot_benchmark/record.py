"""The benchmark record: flexjoint's best design for the four-mass benchmark,
designed with flexjoint's own tools, and its controller file.

Recipe (:func:`design_record`; every step is code, but its eight constants are
the recorded result of a search, see step 3):

1. *H-infinity loop shaping* (:func:`.hinf_design.design_benchmark_controller`):
   the example PID's shape with its ``KP, KI, KD`` scaled (:data:`RECORD`
   ``kp_scale``, ``ki_scale``, ``kd_scale``; mainly a faster integral action:
   the settling after a disturbance is the integrator unwinding), the
   four-block robust stabilisation on the design model (stiffness
   ``k1_factor k1``, dampings x ``damping_factor``), Tustin at 0.5 ms.
2. *Torque limit with anti-windup*: the controller clips its own command at
   :data:`RECORD` ``torque_limit`` (below the plant's +-20 N m, so the limit
   is active during the large disturbances; the benchmark scores the peak
   torque with weight 2) and keeps its states consistent with the clipped
   torque by the conditioning technique
   (:func:`flexjoint.simulate.antiwindup.conditioning_gain` on the discrete
   controller, regularised ``D``).
3. The constants of :data:`RECORD` were chosen by scoring candidates with
   :func:`.scoring.run_benchmark` (a seeded random search, then a coordinate
   search from its best point) and are recorded here: ``flexjoint benchmark
   --best`` designs and scores with them but does not repeat that search
   (``benchmarks/benchmark_record.py`` repeats the random search part);
   docs/robot-benchmark.md#record gives the figures.

:func:`record_controller_dict` writes the result in the controller JSON
format of :mod:`.controllers` (``ss`` plus the ``antiwindup`` object), which
``flexjoint benchmark CONTROLLER.json`` scores again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..errors import InputError, check_range
from ..simulate.antiwindup import AntiWindup, conditioning_gain, observer_gain
from .hinf_design import BenchmarkDesign, design_benchmark_controller
from .model import TORQUE_LIMIT

__all__ = ["RECORD", "RecordDesign", "design_record", "record_controller_dict"]

#: The record's design constants (module docstring).
RECORD: dict[str, Any] = {
    "gain": 1.5465,  # the shaping weight's scale c (1.35 in the plain H-infinity design)
    "kp_scale": 0.8603,  # KP of the PID shape x this
    "ki_scale": 5.747,  # KI of the PID shape x this
    "kd_scale": 0.719,  # KD of the PID shape x this
    "k1_factor": 0.8868,  # design stiffness k1_factor * k1
    "damping_factor": 35.84,  # d1..d3 multiplier of the design model
    "torque_limit": 8.25,  # N m, the controller's own clip (<= 20)
    "antiwindup": "conditioning",
}
#: Anti-windup schemes :func:`design_record` accepts (the discrete controller's own).
RECORD_SCHEMES = ("conditioning", "observer", "none")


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


def design_record(**overrides: Any) -> RecordDesign:
    """Design the benchmark record (recipe: module docstring).

    Parameters
    ----------
    **overrides
        Replace entries of :data:`RECORD` (``gain``, ``kp_scale``, ``ki_scale``,
        ``kd_scale``, ``k1_factor``, ``damping_factor``, ``torque_limit`` in ``(0, 20]``,
        ``antiwindup`` one of ``conditioning``, ``observer``, ``none``).

    Returns
    -------
    RecordDesign

    Raises
    ------
    InputError
        An unknown key or a value out of range, named ``record.<key>``.

    Examples
    --------
    >>> rec = design_record()
    >>> rec.controller.nstates, rec.antiwindup.scheme, rec.torque_limit
    (14, 'conditioning', 8.25)
    >>> design_record(torque_limit=25.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: record.torque_limit: must lie in (0, 20], got 25
    """
    t0 = time.perf_counter()
    unknown = sorted(set(overrides) - set(RECORD))
    if unknown:
        raise InputError(f"record.{unknown[0]}", f"unknown; allowed: {sorted(RECORD)}")
    p = {**RECORD, **overrides}
    limit = check_range("record.torque_limit", p["torque_limit"], 0.0, TORQUE_LIMIT, lo_open=True)
    if p["antiwindup"] not in RECORD_SCHEMES:
        raise InputError(
            "record.antiwindup",
            f"must be one of {', '.join(RECORD_SCHEMES)}, got {p['antiwindup']!r}",
        )
    d = design_benchmark_controller(
        gain=p["gain"],
        k1_factor=p["k1_factor"],
        damping_factor=p["damping_factor"],
        pid_scale=(float(p["kp_scale"]), float(p["ki_scale"]), float(p["kd_scale"])),
    )
    K = d.controller
    A, B, C, D = K.A, K.B, K.C, K.D
    dt = float(K.dt)
    if p["antiwindup"] == "conditioning":
        gain, delta = conditioning_gain(A, B, C, D, dt=dt)
        aw = AntiWindup(
            "conditioning",
            gain,
            dt,
            f"conditioning (Hanus) on the error input, D_r = {delta:.4g} N m/rad",
            {"delta": delta},
        )
    elif p["antiwindup"] == "observer":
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
    return RecordDesign(d, aw, limit, {**p, "torque_limit": limit}, time.perf_counter() - t0)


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
    (14, 8.25, True)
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

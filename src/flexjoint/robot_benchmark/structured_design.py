"""A fixed-structure (PID) controller for the four-mass benchmark, tuned by H-infinity.

The same four-block loop-shaping problem as :mod:`.hinf_design` (the shaped
plant ``Pade G_qm W1`` with the example-PID shaping weight ``W1``;
docs/robot-benchmark.md#pid-reference), posed at several design gear
stiffnesses at once (``k1_low = k1/6``, the full-order design's ``0.4 k1``,
``k1``: the piecewise-linear gear spans them), and solved for a controller of
fixed structure with :func:`flexjoint.synthesis.structured.hinfstruct`:

* ``K_inf = -W1⁻¹ · PID``, so that the total controller ``-K_inf W1`` is the
  PID itself (``kp + ki/s + kd s wd/(s + wd)``, four parameters), the
  structure a drive runs;
* restart 0 starts from the shaping weight's own PID (the example PID scaled
  by ``gain``), the others around it (``spread``);
* the result is re-verified on every stiffness and compared with the
  full-order optimum there (central solver: the LMI solver does not converge
  on this stiff 12-state problem).

The returned discrete controller maps ``e = r - qm`` to the torque ``u``
(:mod:`.controllers`), like :func:`.hinf_design.design_benchmark_controller`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..discrete.discretise import DiscretisationWarning, discretize
from ..errors import InputError, check_range
from ..lti import as_ss
from ..models import fourmass_linear, load_parameter_set
from ..synthesis.plant import GeneralizedPlant
from ..synthesis.structured import StructuredResult, hinfstruct
from ..synthesis.tunable import PID, FixedBlock, Series, Structure
from .hinf_design import DEFAULTS, PID_GAINS, loop_shaping_plant, shaping_weight
from .scenario import SAMPLE_TIME

__all__ = ["K1_FACTORS", "StructuredBenchmarkDesign", "design_structured_pid", "fourblock_plants"]

#: Design gear stiffnesses (fractions of ``k1``): the soft segment, the full-order design's, ``k1``.
K1_FACTORS = (1.0 / 6.0, DEFAULTS["k1_factor"], 1.0)


def fourblock_plants(
    k1_factors: Sequence[float] = K1_FACTORS,
    *,
    gain: float = DEFAULTS["gain"],
    damping_factor: float = DEFAULTS["damping_factor"],
    delay: float = DEFAULTS["delay"],
    delays: Sequence[float] | None = None,
) -> tuple[list[GeneralizedPlant], control.StateSpace]:
    """The four-block generalised plants of :mod:`.hinf_design` at several stiffnesses.

    Parameters
    ----------
    k1_factors : sequence of float
        Design gear stiffnesses as fractions of ``k1``, each in ``[1/6, 1]``.
    gain : float
        Scale of the PID shaping weight (> 0).
    damping_factor : float
        Multiplier of the design model's dampings, in ``[1, 100]``.
    delay : float
        Loop delay [s] (second-order Padé), in ``[0, 5e-3]``.
    delays : sequence of float, optional
        Several loop delays instead of ``delay`` (each in ``[0, 5e-3]``): one
        plant per stiffness and delay (stiffness-major order).

    Returns
    -------
    tuple
        ``(plants, W1)``: one :class:`~flexjoint.synthesis.plant.GeneralizedPlant`
        per stiffness (and delay) and the shaping weight.

    Examples
    --------
    >>> P, W1 = fourblock_plants((0.4,))
    >>> len(P), P[0].nstates, W1.nstates
    (1, 12, 2)
    """
    ks = [
        check_range(f"k1_factors[{i}]", f, 1.0 / 6.0 - 1e-12, 1.0) for i, f in enumerate(k1_factors)
    ]
    damping_factor = check_range("damping_factor", damping_factor, 1.0, 100.0)
    if delays is None:
        dl = [check_range("delay", delay, 0.0, 5e-3)]
    else:
        dl = [check_range(f"delays[{i}]", d, 0.0, 5e-3) for i, d in enumerate(delays)]
        if not dl:
            raise InputError("delays", "needs at least one delay")
    W1 = shaping_weight(gain, DEFAULTS["integrator_pole"])
    p = load_parameter_set("benchmark_nominal")
    pd = p.replace(d1=p.d1 * damping_factor, d2=p.d2 * damping_factor, d3=p.d3 * damping_factor)
    plants = []
    for f in ks:
        G0 = fourmass_linear(pd, k1=p.k1 * f)[0, 0]
        for d in dl:
            G = G0
            if d > 0.0:
                num, den = control.pade(d, 2)
                G = control.series(G0, control.ss(control.tf(num, den)))
            plants.append(loop_shaping_plant(control.ss(control.series(W1, G))))
    return plants, W1


@dataclass(frozen=True, eq=False)
class StructuredBenchmarkDesign:
    """Result of :func:`design_structured_pid`.

    Attributes
    ----------
    controller : control.StateSpace
        Discrete PID (``dt = 0.5 ms``), ``e = r - qm`` to ``u``.
    continuous : control.StateSpace
        The continuous PID (two states).
    gains : dict
        ``kp, ki, kd, wd``.
    result : StructuredResult
        The tuner's verified result (γ per stiffness, full-order ``γ_opt``, ratio).
    parameters : dict
        The design's arguments.
    design_time_s : float
        Wall time.
    notes : list of str
        Discretisation warnings and the tuner's notes.
    """

    controller: control.StateSpace
    continuous: control.StateSpace
    gains: dict[str, float]
    result: StructuredResult
    parameters: dict[str, Any]
    design_time_s: float
    notes: list[str]


def design_structured_pid(
    *,
    k1_factors: Sequence[float] = K1_FACTORS,
    gain: float = DEFAULTS["gain"],
    restarts: int = 3,
    seed: int = 0,
    spread: float = 2.0,
    compare: bool = True,
    method: str = "tustin",
    delays: Sequence[float] | None = None,
    damping_factor: float = DEFAULTS["damping_factor"],
    wd_max: float | None = None,
) -> StructuredBenchmarkDesign:
    """Tune a PID on the benchmark's four-block problem at several stiffnesses.

    Parameters
    ----------
    k1_factors : sequence of float
        Design gear stiffnesses (fractions of ``k1``, each in ``[1/6, 1]``).
    gain : float
        Scale of the PID shaping weight (> 0).
    restarts, seed : int
        Seeded restarts of :func:`~flexjoint.synthesis.structured.hinfstruct`.
    spread : float
        Restarts after the first start around the shaping PID, factor ``> 1``.
    compare : bool
        Also compute the full-order optimum per stiffness (and the ratio).
    method : {"tustin", "zoh"}
        Discretisation at ``Ts = 0.5 ms``.
    delays : sequence of float, optional
        Loop delays [s] designed for at once (default: the design's 0.75 ms
        alone); e.g. ``(0.75e-3, 2.25e-3)`` adds the benchmark's "delay x 4"
        stability check (4 x 0.5 ms + half a sample).
    damping_factor : float
        Multiplier of the design model's dampings, in ``[1, 100]`` (the
        full-order design's 50 by default).
    wd_max : float, optional
        Upper bound [rad/s] of the derivative filter corner (limits the
        controller's high-frequency gain, hence the torque noise), > 1.

    Returns
    -------
    StructuredBenchmarkDesign

    Examples
    --------
    >>> d = design_structured_pid(k1_factors=(0.4,), restarts=1, compare=False)  # doctest: +SKIP
    >>> d.controller.dt, d.controller.nstates  # doctest: +SKIP
    (0.0005, 2)
    """
    t0 = time.perf_counter()
    if method not in ("tustin", "zoh"):
        raise InputError("method", f"must be 'tustin' or 'zoh', got {method!r}")
    plants, W1 = fourblock_plants(
        k1_factors, gain=gain, delays=delays, damping_factor=damping_factor
    )
    # K_inf = -W1^-1 PID: the total controller -K_inf W1 is the PID
    bounds = {} if wd_max is None else {"pid.wd": (1.0, check_range("wd_max", wd_max, 1.0, 1e8))}
    st = Structure(
        Series([PID(), FixedBlock(-as_ss(1 / control.tf(W1)), name="W1inv")]), bounds=bounds
    )
    g = PID_GAINS
    x0 = {
        "pid.kp": gain * g["KP"],
        "pid.ki": gain * g["KI"],
        "pid.kd": gain * g["KD"],
        "pid.wd": 1.0 / g["tau"],
    }
    res = hinfstruct(
        plants,
        st,
        restarts=restarts,
        seed=seed,
        x0=x0,
        spread=spread,
        compare=compare,
        compare_solver="central",
    )
    gains = {k.split(".", 1)[1]: v for k, v in res.values.items() if k.startswith("pid.")}
    A, B, C, D = (
        np.real(M) for M in PID().realize(np.array([gains[k] for k in ("kp", "ki", "kd", "wd")]))
    )
    K_ct = control.ss(A, B, C, D)
    notes = list(res.notes)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DiscretisationWarning)
        Kd = discretize(K_ct, 1.0 / SAMPLE_TIME, method)
    notes += [str(w.message) for w in caught if issubclass(w.category, DiscretisationWarning)]
    return StructuredBenchmarkDesign(
        controller=Kd,
        continuous=K_ct,
        gains=gains,
        result=res,
        parameters={
            "k1_factors": [float(f) for f in k1_factors],
            "gain": float(gain),
            "restarts": restarts,
            "seed": seed,
            "spread": float(spread),
            "delays": None if delays is None else [float(d) for d in delays],
            "damping_factor": float(damping_factor),
            "wd_max": None if wd_max is None else float(wd_max),
            "discretisation": method,
        },
        design_time_s=time.perf_counter() - t0,
        notes=notes,
    )

"""The benchmark plants and the closed-loop run, shared by the simulators.

A plant (:class:`BenchmarkModel`) is the four-mass model (2.1)-(2.4) of
:mod:`flexjoint.models.fourmass` with a loop gain and a loop delay; the model
sets vary it by multipliers (:func:`model_from_multipliers`). A run of the
loop on the sample grid is a :class:`SimResult`, made by the exact simulator
(:mod:`.simulate`) or by the ``solve_ivp`` reference (:mod:`.ivp`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache

import control
import numpy as np

from ..errors import InputError, check_positive
from ..models import FourMassParams, load_parameter_set

__all__ = [
    "MULTIPLIER_NAMES",
    "NOMINAL_DELAY",
    "TORQUE_LIMIT",
    "BenchmarkModel",
    "SimResult",
    "check_controller",
    "model_from_multipliers",
    "nominal_model",
]

#: saturation of the controller torque [N m] (the benchmark's, not the study's 25)
TORQUE_LIMIT = 20.0
#: nominal loop delay [s]
NOMINAL_DELAY = 0.5e-3
#: multiplier columns of a model-set row (the benchmark's model sets)
MULTIPLIER_NAMES = (
    "Jm", "Ja1", "Ja2", "Ja3", "k1", "k2", "k3", "d1", "d2", "d3",
    "fm", "fa1", "fa2", "fa3", "Gain", "Delay", "k1_low", "k1_pos",
)  # fmt: skip
_PARAM_OF = {"Ja1": "J1", "Ja2": "J2", "Ja3": "J3", "fa1": "f1", "fa2": "f2", "fa3": "f3"}


@dataclass(frozen=True)
class BenchmarkModel:
    """One plant of the benchmark: physical parameters, loop gain and delay.

    Examples
    --------
    >>> m = nominal_model()
    >>> m.gain, m.delay, m.params.k1_low
    (1.0, 0.0005, 16.666666666666668)
    """

    params: FourMassParams
    gain: float = 1.0
    delay: float = NOMINAL_DELAY
    name: str = "nominal"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", check_positive("model.gain", self.gain))
        object.__setattr__(
            self, "delay", check_positive("model.delay", self.delay, allow_zero=True)
        )


@lru_cache(maxsize=1)
def _nominal_params() -> FourMassParams:
    """``benchmark_nominal`` (read once: the parameters are frozen)."""
    return load_parameter_set("benchmark_nominal")


def nominal_model() -> BenchmarkModel:
    """The nominal benchmark plant (``benchmark_nominal`` parameters, gain 1, 0.5 ms).

    Examples
    --------
    >>> nominal_model().params.Jm
    0.005
    """
    return BenchmarkModel(_nominal_params())


def model_from_multipliers(mult: Mapping[str, float], name: str = "model") -> BenchmarkModel:
    """A benchmark plant from one model-set row of multipliers.

    Every key of :data:`MULTIPLIER_NAMES` may be given (missing ones are 1).
    As in the benchmark's ``MakeFourMassRobot.m``, ``k1_low`` multiplies the
    *nominal* low stiffness ``100/6`` (not ``k1/6`` of the varied ``k1``) and
    ``k1_pos`` scales the break point (and with it the segment width).

    Parameters
    ----------
    mult : Mapping of str to float
        Multipliers (>= 0) by name of :data:`MULTIPLIER_NAMES`: inertias
        ``Jm, Ja1..Ja3``, stiffnesses ``k1..k3``, dampings ``d1..d3``,
        frictions ``fm, fa1..fa3``, the loop ``Gain``, the ``Delay`` (times
        0.5 ms), ``k1_low`` and the break point ``k1_pos``.
    name : str
        Label of the plant (used in progress messages and reports).

    Returns
    -------
    BenchmarkModel
        The varied plant.

    Raises
    ------
    InputError
        On an unknown name, a negative or non-finite multiplier, or
        ``k1_low = 0``.

    Examples
    --------
    >>> m = model_from_multipliers({"k1": 1.15, "k1_low": 0.8, "k1_pos": 1.5, "Delay": 1.1})
    >>> round(m.params.k1, 6), round(m.params.k1_low, 6), m.params.break_point, m.delay
    (115.0, 13.333333, 0.096, 0.00055)
    """
    unknown = sorted(set(mult) - set(MULTIPLIER_NAMES))
    if unknown:
        raise InputError(f"multipliers.{unknown[0]}", f"unknown; allowed: {list(MULTIPLIER_NAMES)}")
    m = {k: check_positive(f"multipliers.{k}", v, allow_zero=True) for k, v in mult.items()}
    nom = _nominal_params()
    changes: dict[str, float] = {}
    for key in MULTIPLIER_NAMES[:14]:
        pname = _PARAM_OF.get(key, key)
        changes[pname] = getattr(nom, pname) * m.get(key, 1.0)
    k1_low = nom.k1_low * m.get("k1_low", 1.0)
    if k1_low <= 0:
        raise InputError("multipliers.k1_low", "must be > 0")
    changes["k1_low_ratio"] = changes["k1"] / k1_low
    changes["break_point"] = nom.break_point * m.get("k1_pos", 1.0)
    params = nom.replace(**changes)
    return BenchmarkModel(
        params, gain=m.get("Gain", 1.0), delay=NOMINAL_DELAY * m.get("Delay", 1.0), name=name
    )


@dataclass(frozen=True)
class SimResult:
    """One closed-loop run on the sample grid.

    ``t``, ``qm``, ``z`` (tool position, mm) and ``states`` have ``N + 1``
    samples; ``u`` (saturated controller torque, before the loop gain) and
    ``rms_adjust`` have ``N`` (held over each step). A diverged run is cut at
    the step it diverged (``diverged`` True, the rest NaN).
    """

    t: np.ndarray
    qm: np.ndarray
    z: np.ndarray
    u: np.ndarray
    states: np.ndarray
    rms_adjust: np.ndarray
    diverged: bool
    model: BenchmarkModel
    ts: float
    info: dict = field(default_factory=dict)


def check_controller(K: control.StateSpace, ts: float) -> control.StateSpace:
    """``K`` as a SISO discrete state space with sample time ``ts``.

    Parameters
    ----------
    K : control.StateSpace
        Controller ``e -> u`` (any LTI object :func:`control.ss` accepts).
    ts : float
        Required sample time [s].

    Returns
    -------
    control.StateSpace
        ``K`` itself, or its state-space form.

    Raises
    ------
    InputError
        If ``K`` is not SISO or not discrete with ``dt = ts``.

    Examples
    --------
    >>> from flexjoint.robot_benchmark.controllers import example_pid
    >>> check_controller(example_pid(), 0.5e-3).nstates
    2
    >>> check_controller(example_pid(), 1e-3)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: controller.dt: must be discrete with dt = 0.001 s, got 0.0005
    """
    if not isinstance(K, control.StateSpace):
        K = control.ss(K)
    if K.ninputs != 1 or K.noutputs != 1:
        raise InputError("controller", f"must be SISO (e -> u), got {K.ninputs}x{K.noutputs}")
    if not K.isdtime(strict=True) or not math.isclose(float(K.dt), ts, rel_tol=1e-9):
        raise InputError("controller.dt", f"must be discrete with dt = {ts:g} s, got {K.dt!r}")
    return K

"""flexjoint: robust H-infinity control of flexible robot joints.

``import flexjoint as fj`` gives the entry points a user needs; each is imported
on first use, so ``import flexjoint`` stays fast (it imports neither
python-control nor cvxpy).

Physics
    ``load_parameter_set(name)``, ``motorlink_ss(params)`` (torque -> motor
    speed), ``motor_to_link_ss(params)``, ``twomass_ss(params)``,
    ``fourmass_linear(params)``
Specs and weights (the study's section 1.3; ``docs/method.md#specs``)
    ``Specs``, ``constraints(specs)``, ``weights_from_constraints(c, ...)``
Synthesis (``docs/method.md#synthesis``)
    ``mixsyn(G, w1, w2=None, w3=None)`` weights ``[w1 S; w2 K S; w3 T]`` as
    python-control and MATLAB do; ``hinfsyn(P, nmeas, ncon)``
LTI helpers
    ``Zpk(gain, zeros, poles)`` (the one zero-pole-gain type), ``to_zpk(sys)``,
    ``hinf_norm(sys)``
Loops and analysis (``docs/method.md#loops``, ``#metrics``)
    ``LoopBlocks``, ``velocity_loop``, ``position_loop``, ``nested_loop``,
    ``step_metrics``, ``loop_margins``
Jobs
    ``load_config(path)``, ``default_config()``, ``design_nested(...)``,
    ``simulate_nested(...)``, ``analyze(...)``, ``reproduce(out_dir)``

Examples
--------
>>> import flexjoint as fj
>>> fj.motorlink_ss(fj.load_parameter_set("comau_axis1")).nstates
3
>>> sorted(fj.__all__)[:3]
['LoopBlocks', 'Specs', 'Zpk']
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Public name -> the module that defines it (imported on first access).
_API: dict[str, str] = {
    "load_parameter_set": "flexjoint.models",
    "motorlink_ss": "flexjoint.models",
    "motor_to_link_ss": "flexjoint.models",
    "twomass_ss": "flexjoint.models",
    "fourmass_linear": "flexjoint.models",
    "Specs": "flexjoint.shaping.specs",
    "constraints": "flexjoint.shaping.specs",
    "weights_from_constraints": "flexjoint.shaping.weights",
    "mixsyn": "flexjoint.synthesis",
    "hinfsyn": "flexjoint.synthesis",
    "Zpk": "flexjoint.zpk",
    "to_zpk": "flexjoint.lti",
    "hinf_norm": "flexjoint.lti",
    "LoopBlocks": "flexjoint.analysis.loops",
    "velocity_loop": "flexjoint.analysis.loops",
    "position_loop": "flexjoint.analysis.loops",
    "nested_loop": "flexjoint.analysis.loops",
    "step_metrics": "flexjoint.analysis.metrics",
    "loop_margins": "flexjoint.analysis.metrics",
    "load_config": "flexjoint.design.config",
    "default_config": "flexjoint.design.config",
    "design_nested": "flexjoint.design.job",
    "simulate_nested": "flexjoint.simulate.nested",
    "analyze": "flexjoint.robustness.analyze",
    "reproduce": "flexjoint.study.reproduce",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    """Import a curated entry point on first access (PEP 562)."""
    try:
        module = _API[name]
    except KeyError:
        raise AttributeError(f"module 'flexjoint' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))

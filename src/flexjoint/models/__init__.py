"""Physical joint models: parameters, state space and transfer functions.

Examples
--------
>>> from flexjoint.models import load_parameter_set, motorlink_ss
>>> motorlink_ss(load_parameter_set("comau_axis1")).nstates
3
"""

from .fourmass import TOOL_WEIGHTS_MM, fourmass_linear, gear_breakpoints, gear_torque
from .motorlink import motor_to_link_ss, motorlink_ss
from .params import (
    FourMassParams,
    MotorLinkParams,
    TwoMassParams,
    available_parameter_sets,
    load_parameter_set,
    params_from_dict,
)
from .twomass import twomass_matrices, twomass_ss

__all__ = [
    "TOOL_WEIGHTS_MM",
    "FourMassParams",
    "MotorLinkParams",
    "TwoMassParams",
    "available_parameter_sets",
    "fourmass_linear",
    "gear_breakpoints",
    "gear_torque",
    "load_parameter_set",
    "motor_to_link_ss",
    "motorlink_ss",
    "params_from_dict",
    "twomass_matrices",
    "twomass_ss",
]

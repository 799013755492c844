"""Robustness analysis at scale: uncertain parameters, sample sets, the batch engine.

* :mod:`.uncertain` — uncertain parameters of the motor-link plant and ``Kt``;
* :mod:`.sweep` — grids, corners, random and Latin-hypercube samples, worst case;
* :mod:`.batch` — nested closed loops of many samples at once: stability and
  exact step metrics, vectorised.

Examples
--------
>>> from flexjoint.robustness import UncertainBox, corners
>>> from flexjoint.models import load_parameter_set
>>> corners(UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Kt": {"rel": 0.3}})).n
2
"""

from .sweep import (
    Samples,
    WorstCase,
    corners,
    grid,
    latin_hypercube,
    random_samples,
    table_rows,
    worst_case,
)
from .uncertain import PARAMETERS, UncertainBox, UncertainParameter, is_physical

__all__ = [
    "PARAMETERS",
    "Samples",
    "UncertainBox",
    "UncertainParameter",
    "WorstCase",
    "corners",
    "grid",
    "is_physical",
    "latin_hypercube",
    "random_samples",
    "table_rows",
    "worst_case",
]

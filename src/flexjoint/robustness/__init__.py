"""Robustness analysis at scale: uncertain parameters, sample sets, the batch engine.

* :mod:`.uncertain` — uncertain parameters of the motor-link plant and ``Kt``;
* :mod:`.sweep` — grids, corners, random and Latin-hypercube samples, worst case;
* :mod:`.batch` — nested closed loops of many samples at once: stability and
  exact step metrics, vectorised;
* :mod:`.margins` — batched crossover / phase / gain / stability margins;
* :mod:`.tables` — study-form range tables, CSV and JSON;
* :mod:`.config`, :mod:`.analyze`, :mod:`.analysis_output` — the
  ``flexjoint analyze`` job: the ``[uncertainty]`` table, the run, its files;
* :mod:`.distributed` — where a sweep runs: in-process, threads, processes, a
  local Dask cluster or an existing one (optional extra ``flexjoint[dask]``);
* :mod:`.fingerprint` — code fingerprint that keeps Dask workers honest.

The study's chapter 5 (Table 5.1, corners) is recomputed with these tools in
:mod:`flexjoint.study.chapter5`.

Examples
--------
>>> from flexjoint.robustness import UncertainBox, corners
>>> from flexjoint.models import load_parameter_set
>>> corners(UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Kt": {"rel": 0.3}})).n
2
"""

from typing import Any

#: Public name -> submodule; imported on first use, so that importing the package
#: (e.g. for ``robustness.config`` in ``flexjoint --help``) loads no python-control.
_LAZY = {
    "BatchResult": "batch",
    "evaluate": "batch",
    "batch_loop_margins": "margins",
    "Samples": "sweep",
    "WorstCase": "sweep",
    "corners": "sweep",
    "grid": "sweep",
    "latin_hypercube": "sweep",
    "random_samples": "sweep",
    "table_rows": "sweep",
    "worst_case": "sweep",
    "PARAMETERS": "uncertain",
    "UncertainBox": "uncertain",
    "UncertainParameter": "uncertain",
    "is_physical": "uncertain",
}


def __getattr__(name: str) -> Any:
    import importlib

    if name in _LAZY:
        # not cached in globals(): the package's namespace then does not depend on
        # which names a process happened to use, so code fingerprints of a Dask
        # client and its workers agree (robustness.fingerprint)
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "PARAMETERS",
    "BatchResult",
    "Samples",
    "UncertainBox",
    "UncertainParameter",
    "WorstCase",
    "batch_loop_margins",
    "corners",
    "evaluate",
    "grid",
    "is_physical",
    "latin_hypercube",
    "random_samples",
    "table_rows",
    "worst_case",
]
